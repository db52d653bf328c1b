#!/usr/bin/env bash
# lscan scan and lscan config on a short twin recording, then every bad input of issue 5: a
# truncated frames.raw, frames of the wrong size, a robot stream that ends early, time stamps going
# backwards, all-black and all-saturated frames, an unknown cloud extension, a bad config file.
# Each is a clear error (exit 1, FILE:LINE: FIELD named, no output file) or a counted rejection
# with the rest of the cloud intact (docs/formats.md, "Configuration files", "lscan scan").
set -u
lscan=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
checks=0

source "$(dirname "$0")/lib.sh"

# cloud_by_frame PLY: "frame count" lines, and a digest of each frame's records, of a binary PLY
# written by lscan (x y z float32, frame uint32, line uint16, intensity uint8, width float32).
cloud_by_frame() {
  python3 - "$1" <<'PY'
import hashlib, struct, sys
data = open(sys.argv[1], "rb").read()
body = data[data.index(b"end_header\n") + len(b"end_header\n"):]
frames = {}
for i in range(0, len(body), 23):
    rec = body[i:i + 23]
    frames.setdefault(struct.unpack_from("<I", rec, 12)[0], []).append(rec)
for f in sorted(frames):
    print(f, len(frames[f]), hashlib.sha1(b"".join(frames[f])).hexdigest())
PY
}

# A short sweep (fast robot: about 30 frames), raw and PNG storage.
"$lscan" simulate scan --out "$tmp/seq" --seed 4 --speed 400 -q >/dev/null || fail "simulate scan"
calib=$tmp/seq/truth.yaml
frames=$(grep '^frame_count:' "$tmp/seq/sequence.yaml" | awk '{print $2}')
[ "$frames" -ge 20 ] || fail "short recording has $frames frames"

# No cloud filter, so that every frame's points depend on that frame only.
cat >"$tmp/nofilter.yaml" <<'EOF'
cloud_filter:
  outlier: none
EOF

# --- good runs ------------------------------------------------------------------------------
mkdir -p "$tmp/o"
"$lscan" scan "$tmp/seq" --calib "$calib" --out "$tmp/o/base.ply" --config "$tmp/nofilter.yaml" \
  --json -q >"$tmp/base.json" 2>"$tmp/base.err" || fail "scan: $(cat "$tmp/base.err")"
points=$(json_field "$tmp/base.json" points)
[ "$points" -gt 10000 ] || fail "scan: only $points points"
[ "$(json_field "$tmp/base.json" frames)" -eq "$frames" ] || fail "scan: frame count"
[ "$(json_field "$tmp/base.json" points_rejected.cloud_outlier)" -eq 0 ] || fail "outlier: none"
cloud_by_frame "$tmp/o/base.ply" >"$tmp/base.frames"
echo "ok: scan of $frames frames: $points points"
checks=$((checks + 1))

# The shipped config is the defaults: the same as no --config (statistical outlier removal on).
"$lscan" scan "$tmp/seq" --calib "$calib" --out "$tmp/o/a.pcd" --json -q --serial >"$tmp/a.json" ||
  fail "scan without --config"
"$lscan" scan "$tmp/seq" --calib "$calib" --out "$tmp/o/b.pcd" --json -q --serial \
  --config "$src/config/pipeline.yaml" >"$tmp/b.json" || fail "scan --config config/pipeline.yaml"
cmp -s "$tmp/o/a.pcd" "$tmp/o/b.pcd" || fail "config/pipeline.yaml differs from the defaults"
removed=$(json_field "$tmp/a.json" points_rejected.cloud_outlier)
echo "ok: --config config/pipeline.yaml = defaults ($removed cloud outliers removed)"
checks=$((checks + 1))

# config show: YAML that reads back, and JSON.
"$lscan" config show >"$tmp/show.yaml" || fail "config show"
sed -n '/^# pipeline.yaml/,/^$/p' "$tmp/show.yaml" | grep -v '^#' >"$tmp/shown_pipeline.yaml"
"$lscan" config show --pipeline "$tmp/shown_pipeline.yaml" >"$tmp/show2.yaml" ||
  fail "config show output does not read back"
diff <(grep -v '^# pipeline config' "$tmp/show.yaml") <(grep -v '^# pipeline config' "$tmp/show2.yaml") >/dev/null ||
  fail "config show: output read back differs"
"$lscan" config show --pipeline "$src/config/pipeline.yaml" \
  --registration "$src/config/registration.yaml" --json >"$tmp/show.json" || fail "config show --json"
python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); assert d["pipeline"]["profile_filter"]["max_step_px"] == 2; assert d["registration"]["icp"]["kernel"] == "tukey"' \
  "$tmp/show.json" || fail "config show --json content"
echo "ok: config show (YAML reads back, JSON)"
checks=$((checks + 1))

printf 'profile_filter:\n  max_deviation_px: 3\n  max_deviaton_px: 4\n' >"$tmp/typo.yaml"
expect_error "config: unknown key" "typo.yaml:3: profile_filter.max_deviaton_px: unknown key" \
  "$tmp/o/typo.ply" -- "$lscan" scan "$tmp/seq" --calib "$calib" --out "$tmp/o/typo.ply" \
  --config "$tmp/typo.yaml" -q
printf 'cloud_filter:\n  voxel_mm: -1\n' >"$tmp/range.yaml"
expect_error "config: out of range" "range.yaml:2: cloud_filter.voxel_mm: out of range: -1 (allowed: a number in [0, 1000])" \
  "$tmp/o/range.ply" -- "$lscan" scan "$tmp/seq" --calib "$calib" --out "$tmp/o/range.ply" \
  --config "$tmp/range.yaml" -q
printf 'execution:\n  threads: two\n' >"$tmp/type.yaml"
expect_error "config: wrong type" "type.yaml:2: execution.threads: expected an integer" \
  "$tmp/show_none" -- "$lscan" config show --pipeline "$tmp/type.yaml"
printf 'icp:\n  kernel: cauchy\n' >"$tmp/reg.yaml"
expect_error "registration config: unknown value" "reg.yaml:2: icp.kernel: unknown value 'cauchy'" \
  "$tmp/show_none" -- "$lscan" config show --registration "$tmp/reg.yaml"

expect_error "unknown cloud extension" "cloud.xyz: --out: unknown cloud file extension" \
  "$tmp/o/cloud.xyz" -- "$lscan" scan "$tmp/seq" --calib "$calib" --out "$tmp/o/cloud.xyz" -q

copy() { rm -rf "$tmp/$1"; cp -r "$tmp/seq" "$tmp/$1"; }
frame_bytes=$((1280 * 1024))

# --- errors in the recording ----------------------------------------------------------------
copy truncated
truncate -s $((frames * frame_bytes - frame_bytes / 2)) "$tmp/truncated/frames.raw"
expect_error "truncated frames.raw" "frames.raw" "$tmp/o/truncated.ply" -- \
  "$lscan" scan "$tmp/truncated" --calib "$calib" --out "$tmp/o/truncated.ply" -q

copy wrong_size
sed -i 's/^width: 1280/width: 1024/' "$tmp/wrong_size/sequence.yaml"
expect_error "frames of the wrong size (sequence.yaml)" "frames.raw" "$tmp/o/wrong_size.ply" -- \
  "$lscan" scan "$tmp/wrong_size" --calib "$calib" --out "$tmp/o/wrong_size.ply" -q

copy frames_back
# Line 7's time stamp before line 6's (frame ids stay in order).
python3 - "$tmp/frames_back/frames.csv" <<'PY'
import sys
lines = open(sys.argv[1]).read().splitlines()
a, b = lines[5].split(","), lines[6].split(",")
lines[5], lines[6] = a[0] + "," + b[1], b[0] + "," + a[1]
open(sys.argv[1], "w").write("\n".join(lines) + "\n")
PY
expect_error "frame time stamps going backwards" "frames.csv:7: column t_ns" \
  "$tmp/o/frames_back.ply" -- \
  "$lscan" scan "$tmp/frames_back" --calib "$calib" --out "$tmp/o/frames_back.ply" -q

copy robot_back
awk 'NR == 10 { r10 = $0; getline; print; print r10; next } { print }' \
  "$tmp/seq/robot.csv" >"$tmp/robot_back/robot.csv"
expect_error "robot time stamps going backwards" "robot.csv:11: column t_ns" \
  "$tmp/o/robot_back.ply" -- \
  "$lscan" scan "$tmp/robot_back" --calib "$calib" --out "$tmp/o/robot_back.ply" -q

# --- counted rejections, the rest of the output intact --------------------------------------
copy robot_short
rows=$(wc -l <"$tmp/seq/robot.csv")
head -n $((rows / 2)) "$tmp/seq/robot.csv" >"$tmp/robot_short/robot.csv"
"$lscan" scan "$tmp/robot_short" --calib "$calib" --out "$tmp/o/robot_short.ply" --json -q \
  --config "$tmp/nofilter.yaml" >"$tmp/robot_short.json" || fail "robot stream ending early"
after=$(json_field "$tmp/robot_short.json" frames_rejected.after_robot_end)
used=$(json_field "$tmp/robot_short.json" frames_used)
[ "$after" -gt 0 ] || fail "robot stream ending early: no frame rejected"
[ $((after + used)) -le "$frames" ] || fail "robot stream ending early: counts"
cloud_by_frame "$tmp/o/robot_short.ply" >"$tmp/robot_short.frames"
# Every frame that kept its pose has exactly the points of the full run.
while read -r f n digest; do
  grep -qx "$f $n $digest" "$tmp/base.frames" || fail "robot stream ending early: frame $f changed"
done <"$tmp/robot_short.frames"
echo "ok: robot stream ending early: $after frames rejected (after_robot_end), $used used, intact"
checks=$((checks + 1))

copy dark
python3 - "$tmp/dark/frames.raw" "$frame_bytes" <<'PY'
import sys
path, n = sys.argv[1], int(sys.argv[2])
with open(path, "r+b") as f:
    f.seek(5 * n); f.write(bytes(n))            # frame 5 all black
    f.seek(6 * n); f.write(b"\xff" * n)         # frame 6 all saturated
PY
"$lscan" scan "$tmp/dark" --calib "$calib" --out "$tmp/o/dark.ply" --json -q \
  --config "$tmp/nofilter.yaml" >"$tmp/dark.json" || fail "all-black / all-saturated frames"
cloud_by_frame "$tmp/o/dark.ply" >"$tmp/dark.frames"
grep -q '^5 ' "$tmp/base.frames" && grep -q '^6 ' "$tmp/base.frames" ||
  fail "frames 5 and 6 have no points in the intact recording: the test would prove nothing"
grep -q '^[56] ' "$tmp/dark.frames" && fail "points from the black or saturated frame"
grep -v '^[56] ' "$tmp/base.frames" | diff - "$tmp/dark.frames" >/dev/null ||
  fail "black / saturated frames changed the other frames' points"
no_peak=$(json_field "$tmp/dark.json" points_rejected.no_peak)
base_no_peak=$(json_field "$tmp/base.json" points_rejected.no_peak)
# Frame 5's points in the intact run all become no_peak lines (its other lines were rejected
# already, some of them as no_peak).
points5=$(awk '$1 == 5 {print $2}' "$tmp/base.frames")
[ "$no_peak" -ge $((base_no_peak + points5)) ] || fail "black frame: no_peak $no_peak"
python3 - "$tmp/dark.json" "$tmp/base.json" <<'PY' || fail "line accounting"
import json, sys
# Every line of every used frame is a point or a rejection with a reason (one candidate a line).
for path in sys.argv[1:]:
    d = json.load(open(path))
    rejected = sum(v for k, v in d.items() if k.startswith("points_rejected.") and
                   k != "points_rejected.cloud_outlier")
    assert d["lines"] == rejected + d["points_before_cloud_filter"], (path, d["lines"], rejected)
PY
echo "ok: all-black and all-saturated frames: counted rejections, other frames intact"
checks=$((checks + 1))

echo "scan_cli_test: $checks checks passed"
