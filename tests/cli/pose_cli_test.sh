#!/usr/bin/env bash
# lscan pose on twin scans (a recording and its cloud, the relative transform of two platform
# angles against truth), then every bad input of issue 6: an empty or NaN-laden cloud, a model
# that is truncated, of an unknown format, of zero area or in metres, an unknown cloud format, a
# recording without --calib, and a scan of another object (exit 3, "not registered", no pose).
set -u
lscan=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
checks=0
model=$src/models/prism.stl

source "$(dirname "$0")/lib.sh"

# Two scans of the prism, the platform turned 30 and 40 degrees (the paper's 10 degree step).
"$lscan" simulate scan --out "$tmp/a" --seed 5 --angle 30 --speed 100 -q >/dev/null || fail "simulate a"
"$lscan" simulate scan --out "$tmp/b" --seed 6 --angle 40 --speed 100 -q >/dev/null || fail "simulate b"
"$lscan" pose "$tmp/a" --calib "$tmp/a/truth.yaml" --model "$model" --out "$tmp/pose_a.yaml" \
  --json -q >"$tmp/a.json" 2>"$tmp/a.err" || fail "pose a: $(cat "$tmp/a.err")"
[ "$(json_field "$tmp/a.json" registered)" = "True" ] || fail "a not registered"
err=$(json_field "$tmp/a.json" truth_translation_error_mm)
rot=$(json_field "$tmp/a.json" truth_rotation_error_deg)
# Measured 0.06-0.18 mm / 0.008-0.04 deg (0.47 mm when the statistical outlier filter ran: it
# removed most of the grazing walls that hold the horizontal position).
python3 -c "import sys; sys.exit(0 if float('$err') < 0.3 and float('$rot') < 0.1 else 1)" ||
  fail "a: error $err mm, $rot deg"
grep -q "^format: lscan-pose" "$tmp/pose_a.yaml" || fail "pose_a.yaml format"
echo "ok: a recording registered, $err mm / $rot deg from truth"
checks=$((checks + 1))

# The same scan as a cloud file (what lscan scan writes, here without its outlier filter, as
# `lscan pose --help` advises), human-readable output.
sed 's/^\(  outlier:\) statistical/\1 none/' "$src/config/pipeline.yaml" >"$tmp/pipeline.yaml"
grep -q "^  outlier: none" "$tmp/pipeline.yaml" || fail "pipeline.yaml: no outlier key to switch off"
"$lscan" scan "$tmp/b" --calib "$tmp/b/truth.yaml" --config "$tmp/pipeline.yaml" --out "$tmp/b.pcd" \
  -q >/dev/null || fail "scan b"
"$lscan" pose "$tmp/b.pcd" --model "$model" --truth "$tmp/b/truth.yaml" --out "$tmp/pose_b.yaml" \
  >"$tmp/b.txt" 2>&1 || fail "pose b: $(cat "$tmp/b.txt")"
for want in "T_base_object (4x4, mm)" "euler_zyx_deg" "axis_angle" "fitness" "time_ms: load"; do
  grep -qF "$want" "$tmp/b.txt" || fail "pose b output lacks '$want'"
done
echo "ok: a cloud file registered"
checks=$((checks + 1))

"$lscan" pose --relative "$tmp/pose_a.yaml" "$tmp/pose_b.yaml" --json >"$tmp/rel.json" ||
  fail "relative"
python3 - "$tmp/rel.json" <<'PY' || fail "relative errors too large: $(cat "$tmp/rel.json")"
import json, sys
r = json.load(open(sys.argv[1]))
pair = r["pairs"][0]
assert abs(pair["T_a_b_true"]["euler_zyx_deg"][2] - 10.0) < 1e-6, pair["T_a_b_true"]
# The issue's bounds (the paper: 1.855 mm, 0.64 deg); measured 0.24 mm, 0.026 deg.
assert pair["trans_error_e_mm"] < 0.5, pair
assert max(abs(v) for v in pair["rot_error_zyx_deg"]) < 0.1, pair
PY
echo "ok: relative transform of the 10 degree turn: $(python3 -c 'import json,sys; p=json.load(open(sys.argv[1]))["pairs"][0]; print("Trans-E %.3f mm, Rot %s deg" % (p["trans_error_e_mm"], p["rot_error_zyx_deg"]))' "$tmp/rel.json")"
checks=$((checks + 1))

mkdir -p "$tmp/o"
out=$tmp/o/pose.yaml
: >"$tmp/empty.pcd"
expect_exit "empty cloud" 1 "empty.pcd" "$out" -- "$lscan" pose "$tmp/empty.pcd" --model "$model" --out "$out"
python3 - "$tmp/nan.pcd" <<'PY'
import sys
rows = ["nan nan nan"] * 900 + ["1 2 3"] * 100
head = ("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %d\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA ascii\n" % (len(rows), len(rows)))
open(sys.argv[1], "w").write(head + "\n".join(rows) + "\n")
PY
expect_exit "NaN-laden cloud" 1 "NaN" "$out" -- "$lscan" pose "$tmp/nan.pcd" --model "$model" --out "$out"
echo "1 2 3" >"$tmp/cloud.xyz"
expect_exit "unknown cloud format" 1 "unknown cloud format" "$out" -- \
  "$lscan" pose "$tmp/cloud.xyz" --model "$model" --out "$out"
expect_exit "missing cloud" 1 "missing.pcd" "$out" -- "$lscan" pose "$tmp/missing.pcd" --model "$model" --out "$out"
head -c 1000 "$model" >"$tmp/truncated.stl"
expect_exit "truncated model" 1 "truncated.stl" "$out" -- "$lscan" pose "$tmp/b.pcd" --model "$tmp/truncated.stl" --out "$out"
cp "$model" "$tmp/model.xyz"
expect_exit "unknown model format" 1 "model.xyz" "$out" -- "$lscan" pose "$tmp/b.pcd" --model "$tmp/model.xyz" --out "$out"
printf 'solid flat\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 1\nvertex 2 2 2\nendloop\nendfacet\nendsolid flat\n' >"$tmp/zero.stl"
expect_exit "zero-area model" 1 "zero.stl" "$out" -- "$lscan" pose "$tmp/b.pcd" --model "$tmp/zero.stl" --out "$out"
# The prism in metres (every coordinate / 1000) read as millimetres.
python3 - "$model" "$tmp/metres.stl" <<'PY'
import struct, sys
data = bytearray(open(sys.argv[1], "rb").read())
n = struct.unpack_from("<I", data, 80)[0]
for i in range(n):
    base = 84 + 50 * i + 12
    vals = struct.unpack_from("<9f", data, base)
    struct.pack_into("<9f", data, base, *[v / 1000.0 for v in vals])
open(sys.argv[2], "wb").write(data)
PY
expect_exit "model in metres" 1 "metres" "$out" -- "$lscan" pose "$tmp/b.pcd" --model "$tmp/metres.stl" --out "$out"
"$lscan" pose "$tmp/b.pcd" --model "$tmp/metres.stl" --model-unit m -q >/dev/null 2>&1 ||
  fail "model in metres declared with --model-unit m"
checks=$((checks + 1))
echo "ok: model in metres declared with --model-unit m registers"
expect_exit "recording without --calib" 1 "--calib" "$out" -- "$lscan" pose "$tmp/a" --model "$model" --out "$out"
# Usage errors: CLI11's ValidationError exit code (105) as main() returns it from app.exit().
expect_exit "no model" 2 "--model" "$out" -- "$lscan" pose "$tmp/b.pcd" --out "$out"
expect_exit "relative with one input" 2 "at least two" "$out" -- "$lscan" pose --relative "$tmp/pose_a.yaml"
expect_exit "relative with a bad pose file" 1 "lscan-pose" "$out" -- \
  "$lscan" pose --relative "$tmp/pose_a.yaml" "$tmp/b/truth.yaml"

# Another object: a 70 x 45 x 30 mm box on the platform, scanned from above (its top, the lit
# parts of two sides, the platform around it).
python3 - "$tmp/box.pcd" <<'PY'
import random, sys
random.seed(3)
pts = []
for _ in range(20000):
    pts.append((random.uniform(-35, 35), random.uniform(-22.5, 22.5), 30.0))
for _ in range(4000):
    pts.append((35.0, random.uniform(-22.5, 22.5), random.uniform(0, 30)))
    pts.append((random.uniform(-35, 35), -22.5, random.uniform(0, 30)))
while len(pts) < 60000:
    x, y = random.uniform(-80, 80), random.uniform(-80, 80)
    if abs(x) > 36 or abs(y) > 23.5:
        pts.append((x, y, 0.0))
pts = [(x + 50 + random.gauss(0, 0.03), y - 200 + random.gauss(0, 0.03), z + 240 + random.gauss(0, 0.03)) for x, y, z in pts]
head = ("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %d\nHEIGHT 1\n"
        "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA ascii\n" % (len(pts), len(pts)))
open(sys.argv[1], "w").write(head + "\n".join("%.4f %.4f %.4f" % p for p in pts) + "\n")
PY
expect_exit "scan of another object" 3 "not registered" "$out" -- \
  "$lscan" pose "$tmp/box.pcd" --model "$model" --out "$out"
"$lscan" pose "$tmp/box.pcd" --model "$model" --json >"$tmp/box.json" 2>/dev/null
[ "$(json_field "$tmp/box.json" registered)" = "False" ] || fail "box: registered in JSON"
grep -q T_base_object "$tmp/box.json" && fail "box: a pose was printed"
checks=$((checks + 1))
echo "ok: another object: JSON says not registered, no pose"

echo "$checks passed, 0 failed"
