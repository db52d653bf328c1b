#!/usr/bin/env bash
# Eye-to-hand through the lscan command: `simulate calibration --mount eye_to_hand`, `calibrate`
# end to end against the twin's truth, and the bad inputs (unknown mount, fewer than 3 distinct
# robot rotations, the poses of a sensor on the arm, --report): exit 1, one clear error, no output.
set -u
lscan=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
checks=0

source "$(dirname "$0")/lib.sh"

"$lscan" simulate calibration --mount eye_to_hand --out "$tmp/e2h" --seed 4 -q >/dev/null ||
  fail "simulate --mount eye_to_hand"
grep -q '^mount: eye_to_hand$' "$tmp/e2h/dataset.yaml" || fail "dataset.yaml lacks mount"
grep -q '^T_base_cam:' "$tmp/e2h/truth.yaml" || fail "truth.yaml lacks T_base_cam"
grep -q '^T_end_board:' "$tmp/e2h/truth.yaml" || fail "truth.yaml lacks T_end_board"

"$lscan" calibrate "$tmp/e2h" --out "$tmp/out/calib.yaml" --json -q >"$tmp/calib.json" \
  2>"$tmp/calib.err" || fail "calibrate eye_to_hand: $(cat "$tmp/calib.err")"
grep -q '^mount: eye_to_hand' "$tmp/out/calib.yaml" || fail "the model lacks mount: eye_to_hand"
grep -q '^T_base_cam:' "$tmp/out/calib.yaml" || fail "the model lacks T_base_cam"
if grep -q '^T_end_cam:' "$tmp/out/calib.yaml"; then fail "the model has T_end_cam"; fi
# T_base_cam against the truth: the JSON's model.T_base_cam and truth.yaml's matrix.
python3 - "$tmp/calib.json" "$tmp/e2h/truth.yaml" <<'PY' || fail "T_base_cam is off the truth"
import json, math, re, sys
j = json.load(open(sys.argv[1]))
assert j["hand_eye"]["mount"] == "eye_to_hand", j["hand_eye"]
assert j["joint_refinement"]["converged"], j["joint_refinement"]
assert j["pose_set_check"] is None
m = j["model"]["T_base_cam"]
text = open(sys.argv[2]).read()
block = text[text.index("T_base_cam:"):]
data = re.search(r"data:\s*\[([^\]]*)\]", block, re.S).group(1)
t = [float(x) for x in data.replace("\n", " ").split(",")]
dt = math.sqrt(sum((m[i] - t[i]) ** 2 for i in (3, 7, 11)))
# Rotation angle of R_est^T R_true.
R = [[m[4 * r + c] for c in range(3)] for r in range(3)]
S = [[t[4 * r + c] for c in range(3)] for r in range(3)]
tr = sum(R[k][i] * S[k][i] for i in range(3) for k in range(3))
angle = math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1) / 2))))
print("[ measured ] lscan calibrate eye_to_hand: T_base_cam error %.4f deg / %.3f mm" % (angle, dt))
assert dt < 0.6 and angle < 0.1, (dt, angle)
PY
checks=$((checks + 1))
# `lscan info` reads the model; commands for a sensor on the arm refuse it naming `mount`.
"$lscan" info "$tmp/out/calib.yaml" >/dev/null 2>&1 || fail "lscan info on an eye_to_hand model"
"$lscan" simulate verification --out "$tmp/ver" --seed 1 -q >/dev/null || fail "simulate verification"
expect_error "verify refuses a fixed sensor" "mount" "$tmp/ver_out.json" -- \
  "$lscan" verify "$tmp/ver" --calib "$tmp/out/calib.yaml"

# An unknown mount: file, line and field.
cp -r "$tmp/e2h" "$tmp/bad_mount"
sed -i 's/^mount: eye_to_hand$/mount: eye_on_hand/' "$tmp/bad_mount/dataset.yaml"
line=$(grep -n '^mount:' "$tmp/bad_mount/dataset.yaml" | cut -d: -f1)
expect_error "unknown mount" "dataset.yaml:$line: mount: unknown mount 'eye_on_hand'" \
  "$tmp/out/bad_mount.yaml" -- "$lscan" calibrate "$tmp/bad_mount" --out "$tmp/out/bad_mount.yaml"

# Fewer than 3 distinct robot rotations: two views of the board (with the true camera, so that
# the camera stage runs).
cp -r "$tmp/e2h" "$tmp/two"
awk -F, 'NR == 1 || $1 == 4 || $1 == 6' "$tmp/e2h/captures.csv" >"$tmp/two/captures.csv"
expect_error "two robot rotations" "eye_to_hand needs at least 3 distinct robot rotations" \
  "$tmp/out/two.yaml" -- \
  "$lscan" calibrate "$tmp/two" --camera "$tmp/e2h/truth.yaml" --out "$tmp/out/two.yaml"

# The poses of a sensor on the arm (the twin's eye-in-hand dataset) said to be eye_to_hand.
"$lscan" simulate calibration --out "$tmp/eih" --seed 4 -q >/dev/null || fail "simulate"
echo "mount: eye_to_hand" >>"$tmp/eih/dataset.yaml"
expect_error "poses of a sensor on the arm" "do not fit a fixed camera" "$tmp/out/eih.yaml" -- \
  "$lscan" calibrate "$tmp/eih" --out "$tmp/out/eih.yaml"
out=$("$lscan" calibrate "$tmp/eih" --out "$tmp/out/eih.yaml" 2>&1)
grep -qF "read as a sensor on the arm (eye_in_hand) they fit with" <<<"$out" ||
  fail "the wrong-mount error lacks the eye_in_hand residuals: $out"

# --report does not support eye_to_hand yet: refused before any work.
expect_error "--report with eye_to_hand" "--report does not support eye_to_hand" \
  "$tmp/out/rep.yaml" -- \
  "$lscan" calibrate "$tmp/e2h" --out "$tmp/out/rep.yaml" --report "$tmp/out/rep"
[ ! -e "$tmp/out/rep" ] || fail "the refused report folder was written"

echo "eye_to_hand cli: $checks checks passed"
