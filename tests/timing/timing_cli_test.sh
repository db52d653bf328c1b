#!/usr/bin/env bash
# lscan timing end to end on the twin: back-and-forth recordings whose sequence.yaml hides the
# true clock offset (simulate scan --clock-offset-ms) give it back within their 1-sigma bounds;
# --write stores it (the old value in a comment) and the recording then reads with it; every bad
# input is one clear error, exit 1, sequence.yaml untouched.
set -u
lscan=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
checks=0

source "$(dirname "$0")/../cli/lib.sh"

# estimate SEQ OUT: lscan timing --json into OUT.
estimate() {
  "$lscan" timing "$1" --calib "$1/truth.yaml" --json -q "${@:3}" >"$2" 2>"$2.err" ||
    fail "timing $1: $(cat "$2.err")"
}

# --- round trips -------------------------------------------------------------------------------
# Noise-free (no stripe noise, no robot error): the offset comes back to within 20 us. With the
# twin's default noise the robot's slow drift across the motion biases the estimate (up to about
# 1 ms at 100 mm/s on the prism, docs/formats.md "lscan timing"): bounded at 2 ms here.
for case in "-8 3 --noise-free 0.02" "2 5 --noise-free 0.02" "-2 7 --quiet 2.0"; do
  read -r offset_ms seed flag bound_ms <<<"$case"
  seq=$tmp/bf$seed
  "$lscan" simulate scan --out "$seq" --sweep back_and_forth --clock-offset-ms "$offset_ms" \
    --speed 100 --seed "$seed" "$flag" -q >/dev/null || fail "simulate back_and_forth $offset_ms ms"
  grep -q '^robot_clock_offset_ns: 0$' "$seq/sequence.yaml" || fail "sequence.yaml knows the offset"
  estimate "$seq" "$tmp/e$seed.json"
  python3 - "$tmp/e$seed.json" "$offset_ms" "$bound_ms" "$flag" <<'PY' || fail "offset $offset_ms ms not recovered"
import json, sys
e = json.load(open(sys.argv[1]))
truth, bound, flag = float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
err = e["offset_ms"] - truth
print(f"ok: offset {truth:+.1f} ms ({flag}): estimate {e['offset_ms']:+.4f} ms, error {err:+.4f} ms, "
      f"1-sigma {e['sigma_ms']:.4f} ms, residual {e['residual_before_mm']:.4f} -> "
      f"{e['residual_after_mm']:.4f} mm, conditioning {e['conditioning']:.3f}")
assert e["method"] == "back_and_forth"
assert e["sigma_ms"] > 0 and e["sigma_ms"] < 0.5, e
assert abs(err) < bound, e
if flag == "--noise-free":
    assert abs(err) < 3 * e["sigma_ms"] + 0.005, e
if truth != 0:
    assert e["residual_after_mm"] < 0.5 * e["residual_before_mm"], e
assert 0 < e["conditioning"] <= 1, e
assert e["effective_points"] <= e["used_points"], e
PY
  checks=$((checks + 1))
done

# --- --write: stored, the old value kept in a comment, and read back ----------------------------
seq=$tmp/bf7
estimate "$seq" "$tmp/w.json" --write
written=$(json_field "$tmp/w.json" offset_ns)
grep -q "^robot_clock_offset_ns: $written\$" "$seq/sequence.yaml" || fail "--write: value"
grep -q '^# robot_clock_offset_ns before lscan timing: 0$' "$seq/sequence.yaml" ||
  fail "--write: the old value is not in a comment"
ls -a "$seq" | grep -q '\.tmp' && fail "--write left a temporary file"
estimate "$seq" "$tmp/again.json"
python3 - "$tmp/again.json" "$written" <<'PY' || fail "the written offset does not read back"
import json, sys
e = json.load(open(sys.argv[1]))
assert abs(e["recorded_offset_ms"] - int(sys.argv[2]) * 1e-6) < 1e-9, e
# Starting at the estimate: the same estimate, and no improvement left in the residual.
assert abs(e["offset_ns"] - int(sys.argv[2])) < 20000, e
assert e["residual_before_mm"] <= e["residual_after_mm"] * 1.05, e
print(f"ok: --write: {sys.argv[2]} ns stored; read back, estimate {e['offset_ns']} ns")
PY
checks=$((checks + 1))
"$lscan" scan "$seq" --calib "$seq/truth.yaml" --out "$tmp/written.ply" -q >/dev/null ||
  fail "lscan scan cannot read the written sequence.yaml"
checks=$((checks + 1))

# --- bad inputs -------------------------------------------------------------------------------
"$lscan" simulate scan --out "$tmp/straight" --speed 400 --clock-offset-ms 2 -q >/dev/null ||
  fail "simulate straight"
"$lscan" simulate model --out "$tmp/prism.stl" >/dev/null || fail "simulate model"
sum_before=$(sha1sum "$tmp/straight/sequence.yaml")
expect_error "straight sweep, no model" "does not reverse" "$tmp/none" -- \
  "$lscan" timing "$tmp/straight" --calib "$tmp/straight/truth.yaml" --write -q
expect_error "constant speed with a model" "not observable" "$tmp/none" -- \
  "$lscan" timing "$tmp/straight" --calib "$tmp/straight/truth.yaml" --model "$tmp/prism.stl" \
  --write -q
[ "$(sha1sum "$tmp/straight/sequence.yaml")" = "$sum_before" ] || fail "a refusal changed sequence.yaml"
expect_error "missing sensor model" "nothing.yaml" "$tmp/none" -- \
  "$lscan" timing "$seq" --calib "$tmp/nothing.yaml" -q
echo "not: [yaml" >"$tmp/garbage.yaml"
expect_error "unreadable sensor model" "garbage.yaml" "$tmp/none" -- \
  "$lscan" timing "$seq" --calib "$tmp/garbage.yaml" -q
expect_error "not a recording" "sequence.yaml" "$tmp/none" -- \
  "$lscan" timing "$tmp" --calib "$seq/truth.yaml" -q
cp -r "$seq" "$tmp/norobot"
rm "$tmp/norobot/robot.csv"
expect_error "robot.csv missing" "robot.csv" "$tmp/none" -- \
  "$lscan" timing "$tmp/norobot" --calib "$seq/truth.yaml" --write -q
cp -r "$seq" "$tmp/badrobot"
sed -i '5s/.*/5,not,a,pose/' "$tmp/badrobot/robot.csv"
expect_error "robot.csv line 5" "robot.csv:5" "$tmp/none" -- \
  "$lscan" timing "$tmp/badrobot" --calib "$seq/truth.yaml" --write -q
# A ramp (changing speed) against a model: the joint fit is not in this version: refused.
"$lscan" simulate scan --out "$tmp/ramp" --sweep ramp --speed 300 --clock-offset-ms 1 -q >/dev/null ||
  fail "simulate ramp"
expect_error "ramp with a model" "not supported" "$tmp/none" -- \
  "$lscan" timing "$tmp/ramp" --calib "$tmp/ramp/truth.yaml" --model "$tmp/prism.stl" -q
expect_error "bad --clock-offset-ms" "--clock-offset-ms" "$tmp/badoffset" -- \
  "$lscan" simulate scan --out "$tmp/badoffset" --clock-offset-ms nan -q
echo "timing CLI: $checks checks passed"
