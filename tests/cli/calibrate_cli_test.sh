#!/usr/bin/env bash
# lscan calibrate / info / compare on a twin dataset, then each malformed input.
set -u
lscan=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
checks=0

source "$(dirname "$0")/lib.sh"

# A blank 8-bit gray PNG of the given size (python's zlib; no image library needed).
blank_png() {
  python3 - "$1" "$2" "$3" <<'PY'
import struct, sys, zlib
path, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
raw = b"".join(b"\x00" + bytes([40]) * w for _ in range(h))
def chunk(t, d):
    c = struct.pack(">I", len(d)) + t + d
    return c + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
png += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
open(path, "wb").write(png)
PY
}

"$lscan" simulate calibration --out "$tmp/ds" --seed 3 -q >/dev/null || fail "simulate"
# The twin refuses to write into a non-empty directory unless --force, and leaves it untouched.
before=$(cd "$tmp/ds" && find . -type f | sort | xargs sha1sum | sha1sum)
if out=$("$lscan" simulate calibration --out "$tmp/ds" --seed 4 -q 2>&1); then
  fail "simulate into a non-empty directory succeeded"
fi
grep -q "not empty" <<<"$out" || fail "simulate into a non-empty directory: $out"
after=$(cd "$tmp/ds" && find . -type f | sort | xargs sha1sum | sha1sum)
[ "$before" = "$after" ] || fail "a refused simulate changed the directory"
"$lscan" simulate calibration --out "$tmp/ds" --seed 3 --force -q >/dev/null || fail "simulate --force"
[ "$before" = "$(cd "$tmp/ds" && find . -type f | sort | xargs sha1sum | sha1sum)" ] ||
  fail "simulate --force with the same seed wrote different files"
"$lscan" calibrate "$tmp/ds" --out "$tmp/out/calib.yaml" --report "$tmp/out/report" --json -q \
  >"$tmp/calib.json" 2>"$tmp/calib.err" || fail "calibrate: $(cat "$tmp/calib.err")"
grep -q '"converged": true' "$tmp/calib.json" || fail "joint refinement did not converge"
# The robot's pose accuracy is estimated from the data (the twin's robot: 0.05 mm per axis).
python3 - "$tmp/calib.json" <<'PY' || fail "JSON robot_sigma"
import json, sys
r = json.load(open(sys.argv[1]))["joint_refinement"]["robot_sigma"]
assert r["estimated"] is True, r
assert 0.05 / 1.5 < r["translation_mm"] < 0.05 * 1.5, r
assert 0 < r["redundancy_translation"] and 0 < r["redundancy_rotation"], r
PY
# The report folder: both pages, every figure a PNG of the stated size, no temporary folder left.
for f in index.html report.md reprojection_per_view.png corner_residuals.png plane_residuals.png \
  plane_residual_vs_depth.png hand_eye_pairs.png; do
  [ -s "$tmp/out/report/$f" ] || fail "report lacks $f"
done
python3 - "$tmp/out/report" <<'PY' || fail "report PNGs"
import struct, sys, pathlib
for p in pathlib.Path(sys.argv[1]).glob("*.png"):
    head = p.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", p
    assert struct.unpack(">II", head[16:24]) == (900, 520), p
PY
grep -q '<img src="hand_eye_pairs.png"' "$tmp/out/report/index.html" || fail "index.html lacks a figure"
grep -q "Pose-set check" "$tmp/out/report/report.md" || fail "report.md lacks the pose-set check"
grep -q "closed form" "$tmp/out/report/report.md" || fail "report.md lacks the comparison"
grep -q '"pose_set_check": {"posed_views": 10, "placements": 1' "$tmp/calib.json" || fail "JSON lacks the pose-set check"
grep -q '"hand_eye_weak": false' "$tmp/calib.json" || fail "the twin's paper poses flagged as weak"
ls -a "$tmp/out" | grep -q 'report\.\(tmp\|old\)' && fail "temporary report folder left"
checks=$((checks + 1))
echo "ok: calibrate --report writes the report folder"
"$lscan" info "$tmp/out/calib.yaml" >/dev/null || fail "info on the written model"
"$lscan" compare "$tmp/out/calib.yaml" "$tmp/ds/truth.yaml" >"$tmp/compare.txt" || fail "compare"
grep -q "T_end_cam_translation_error_mm" "$tmp/compare.txt" || fail "compare output"
checks=$((checks + 1))
echo "ok: calibrate, info and compare on a twin dataset"

copy() { rm -rf "$tmp/$1"; cp -r "$tmp/ds" "$tmp/$1"; mkdir -p "$tmp/o_$1"; }

copy missing
rm "$tmp/missing/images/view05_board.png"
expect_error "missing image" "view05_board.png" "$tmp/o_missing/c.yaml" -- \
  "$lscan" calibrate "$tmp/missing" --out "$tmp/o_missing/c.yaml" -q

copy nan
sed -i '7s/,[^,]*$/,nan/' "$tmp/nan/captures.csv"
expect_error "NaN in a pose" "captures.csv:7" "$tmp/o_nan/c.yaml" -- \
  "$lscan" calibrate "$tmp/nan" --out "$tmp/o_nan/c.yaml" -q

copy fields
sed -i '8s/,[^,]*$//' "$tmp/fields/captures.csv"
expect_error "a pose with a missing field" "captures.csv:8" "$tmp/o_fields/c.yaml" -- \
  "$lscan" calibrate "$tmp/fields" --out "$tmp/o_fields/c.yaml" -q

copy unknown_key
echo "robot_pose_formt: axis_angle" >>"$tmp/unknown_key/dataset.yaml"
expect_error "unknown key in dataset.yaml" "robot_pose_formt" "$tmp/o_unknown_key/c.yaml" -- \
  "$lscan" calibrate "$tmp/unknown_key" --out "$tmp/o_unknown_key/c.yaml" -q

copy few_poses
# Keep robot poses on two of the six step-2 views (target 4): hand-eye needs three.
awk -F, 'BEGIN { OFS = "," } NR > 1 && $4 == 4 { n++; if (n > 2) for (i = 5; i <= 10; i++) $i = "" } { print }' \
  "$tmp/ds/captures.csv" >"$tmp/few_poses/captures.csv"
expect_error "fewer than 3 robot poses" "hand-eye calibration failed" "$tmp/o_few_poses/c.yaml" -- \
  "$lscan" calibrate "$tmp/few_poses" --out "$tmp/o_few_poses/c.yaml" --report "$tmp/o_few_poses/rep" -q
[ ! -e "$tmp/o_few_poses/rep" ] || fail "a failed calibration left a report folder"
ls -a "$tmp/o_few_poses" | grep -q 'rep\.' && fail "a failed calibration left a temporary report folder"

# --report naming an existing file: refused before any work, nothing written.
mkdir -p "$tmp/o_report_file" && echo x >"$tmp/o_report_file/rep"
expect_error "--report names a file" "rep: --report: exists and is not a directory" \
  "$tmp/o_report_file/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_report_file/c.yaml" --report "$tmp/o_report_file/rep" -q

copy no_board
for f in "$tmp"/no_board/images/*_board.png; do blank_png "$f" 1280 1024; done
expect_error "board found in no image" "camera calibration failed" "$tmp/o_no_board/c.yaml" -- \
  "$lscan" calibrate "$tmp/no_board" --out "$tmp/o_no_board/c.yaml" --report "$tmp/o_no_board/r" -q
[ ! -e "$tmp/o_no_board/r" ] || fail "a failed calibration left a report folder"

copy bad_png
echo "not a png" >"$tmp/bad_png/images/view02_board.png"
expect_error "unreadable image" "view02_board.png" "$tmp/o_bad_png/c.yaml" -- \
  "$lscan" calibrate "$tmp/bad_png" --out "$tmp/o_bad_png/c.yaml" -q

expect_error "no dataset" "dataset.yaml" "$tmp/o_none/c.yaml" -- \
  "$lscan" calibrate "$tmp/does_not_exist" --out "$tmp/o_none/c.yaml" -q

# Camera only (no laser images, no poses): a partial model without plane or hand-eye keys.
copy camera_only
awk -F, 'BEGIN { OFS = "," } NR > 1 { $3 = ""; for (i = 5; i <= 10; i++) $i = "" } { print }' \
  "$tmp/ds/captures.csv" >"$tmp/camera_only/captures.csv"
"$lscan" calibrate "$tmp/camera_only" --out "$tmp/o_camera_only/c.yaml" -q \
  --report "$tmp/o_camera_only/rep" >/dev/null || fail "camera-only calibration"
[ -s "$tmp/o_camera_only/rep/index.html" ] && [ -s "$tmp/o_camera_only/rep/reprojection_per_view.png" ] ||
  fail "camera-only report"
[ ! -e "$tmp/o_camera_only/rep/hand_eye_pairs.png" ] || fail "camera-only report has hand-eye pairs"
grep -q "T_end_cam" "$tmp/o_camera_only/c.yaml" && fail "camera-only model has a T_end_cam"
"$lscan" info "$tmp/o_camera_only/c.yaml" | grep -q "laser_plane: not calibrated" ||
  fail "info does not say the plane is missing"
checks=$((checks + 1))
echo "ok: camera-only dataset gives a camera-only model"

# Camera only without any pose key: dataset.yaml names no pose format or unit, captures.csv has
# no pose columns.
copy no_pose_keys
sed -i '/^robot_pose_/d' "$tmp/no_pose_keys/dataset.yaml"
awk -F, 'BEGIN { OFS = "," } { print $1, $2, "", $4 }' "$tmp/ds/captures.csv" |
  sed '1s/.*/view,board_image,laser_image,target/' >"$tmp/no_pose_keys/captures.csv"
"$lscan" calibrate "$tmp/no_pose_keys" --out "$tmp/o_no_pose_keys/c.yaml" -q >/dev/null ||
  fail "camera-only calibration without pose keys"
grep -q "camera_matrix" "$tmp/o_no_pose_keys/c.yaml" || fail "camera-only model lacks the camera"
checks=$((checks + 1))
echo "ok: a camera-only dataset needs no robot_pose_format or robot_pose_unit"

# The board found in too few views: every view is listed with its problem and board image.
copy few_views
for v in 00 01 02 03 05 06 07 08 09; do blank_png "$tmp/few_views/images/view${v}_board.png" 1280 1024; done
expect_error "too few usable views" "view 3 (images/view03_board.png): not found: no 11 x 8 chessboard" \
  "$tmp/o_few_views/c.yaml" -- "$lscan" calibrate "$tmp/few_views" --out "$tmp/o_few_views/c.yaml" -q
out=$("$lscan" calibrate "$tmp/few_views" --out "$tmp/o_few_views/c.yaml" -q 2>&1)
grep -qF "only 1 of 10 views usable (need 3)" <<<"$out" || fail "too few views: $out"
[ "$(grep -c '^  view [0-9]* (images/view[0-9]*_board.png): not found' <<<"$out")" -eq 9 ] ||
  fail "too few views: not every view listed: $out"

# Known intrinsics: the twin's truth.yaml (an lscan sensor model) and the same camera as an OpenCV
# FileStorage YAML with only the camera keys (what OpenCV's calibration sample writes).
"$lscan" calibrate "$tmp/ds" --out "$tmp/o_known/c.yaml" --camera "$tmp/ds/truth.yaml" --json -q \
  >"$tmp/known.json" || fail "calibrate --camera truth.yaml"
grep -q '"intrinsics_fixed": true' "$tmp/known.json" || fail "--camera: intrinsics not fixed"
"$lscan" compare "$tmp/o_known/c.yaml" "$tmp/ds/truth.yaml" | awk '$1 == "fx_px" && $4 != 0 { exit 1 }' ||
  fail "--camera: fx differs from the given camera"
# camera_file SOURCE DEST KEY...: an OpenCV FileStorage YAML with only the named top-level keys.
camera_file() {
  python3 - "$@" <<'PY'
import re, sys
src, dest, keep = sys.argv[1], sys.argv[2], sys.argv[3:]
blocks = re.split(r"\n(?=[A-Za-z_])", open(src).read().split("---", 1)[1].strip())
out = ["%YAML:1.0", "---"] + [b for b in blocks if b.split(":")[0] in keep]
open(dest, "w").write("\n".join(out) + "\n")
PY
}
camera_file "$tmp/ds/truth.yaml" "$tmp/opencv_camera.yaml" image_width image_height camera_matrix \
  distortion_coefficients || fail "writing the OpenCV camera file"
"$lscan" calibrate "$tmp/ds" --out "$tmp/o_known_cv/c.yaml" --camera "$tmp/opencv_camera.yaml" -q \
  >/dev/null || fail "calibrate --camera with an OpenCV FileStorage YAML"
checks=$((checks + 1))
echo "ok: --camera with an lscan sensor model and with an OpenCV camera file"

sed 's/^image_width: 1280/image_width: 640/' "$tmp/opencv_camera.yaml" >"$tmp/cam_640.yaml"
expect_error "--camera of another image size" "cam_640.yaml:3: image_width: the camera is for 640x1024 images, the dataset's are 1280x1024" \
  "$tmp/o_cam640/c.yaml" -- "$lscan" calibrate "$tmp/ds" --out "$tmp/o_cam640/c.yaml" --camera "$tmp/cam_640.yaml" -q
camera_file "$tmp/ds/truth.yaml" "$tmp/cam_nokey.yaml" image_width image_height distortion_coefficients
expect_error "--camera without camera_matrix" "camera_matrix" \
  "$tmp/o_camnokey/c.yaml" -- "$lscan" calibrate "$tmp/ds" --out "$tmp/o_camnokey/c.yaml" --camera "$tmp/cam_nokey.yaml" -q
expect_error "--camera file missing" "nope.yaml" \
  "$tmp/o_camnone/c.yaml" -- "$lscan" calibrate "$tmp/ds" --out "$tmp/o_camnone/c.yaml" --camera "$tmp/nope.yaml" -q
expect_error "--camera-prior without sigmas" "sigmas: no 1-sigma values" \
  "$tmp/o_prior_nosigma/c.yaml" -- "$lscan" calibrate "$tmp/ds" --out "$tmp/o_prior_nosigma/c.yaml" --camera-prior "$tmp/opencv_camera.yaml" -q
expect_exit "--fix with an unknown term" 2 "unknown term 'k9'" "$tmp/o_fix/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_fix/c.yaml" --fix k3,k9 -q
expect_exit "--fix p1 without p2" 2 "p1 and p2 are fixed together" "$tmp/o_fix/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_fix/c.yaml" --fix p1 -q
expect_exit "--robot-sigma with one number" 2 "expected MM,DEG" "$tmp/o_fix/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_fix/c.yaml" --robot-sigma 0.05 -q
expect_exit "--robot-sigma negative" 2 "expected MM,DEG" "$tmp/o_fix/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_fix/c.yaml" --robot-sigma 0.05,-1 -q
expect_exit "--robot-sigma not a number" 2 "expected MM,DEG" "$tmp/o_fix/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_fix/c.yaml" --robot-sigma 0.05,x -q
expect_exit "--robot-sigma half exact" 2 "both zero" "$tmp/o_fix/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_fix/c.yaml" --robot-sigma 0,0.005 -q
# An explicit robot accuracy is imposed, not estimated.
"$lscan" calibrate "$tmp/ds" --out "$tmp/o_robot/c.yaml" --robot-sigma 0.03,0.004 --json -q \
  >"$tmp/robot.json" || fail "calibrate --robot-sigma"
python3 - "$tmp/robot.json" <<'PY' || fail "--robot-sigma: not imposed"
import json, sys
r = json.load(open(sys.argv[1]))["joint_refinement"]["robot_sigma"]
assert r["estimated"] is False and r["translation_mm"] == 0.03, r
assert abs(r["rotation_deg"] - 0.004) < 1e-12, r
PY
checks=$((checks + 1))
echo "ok: --robot-sigma imposes the robot's accuracy"
expect_exit "--camera with --camera-prior" 2 "excludes" "$tmp/o_fix/c.yaml" -- \
  "$lscan" calibrate "$tmp/ds" --out "$tmp/o_fix/c.yaml" --camera "$tmp/ds/truth.yaml" --camera-prior "$tmp/out/calib.yaml" -q

# A prior from an earlier calibration (its own sigmas), and fixed terms: k2 and the tangential
# terms held at the prior's values.
"$lscan" calibrate "$tmp/ds" --out "$tmp/o_prior/c.yaml" --camera-prior "$tmp/out/calib.yaml" \
  --fix k2,k3,p1,p2 --json -q >"$tmp/prior.json" || fail "calibrate --camera-prior"
python3 - "$tmp/o_prior/c.yaml" "$tmp/out/calib.yaml" <<'PY' || fail "--camera-prior --fix k2: k2 moved"
import re, sys
def distortion(path):
    text = open(path).read()
    block = text[text.index("distortion_coefficients"):]
    return [float(x) for x in re.search(r"data: \[([^\]]*)\]", block, re.S).group(1).split(",")]
got, prior = distortion(sys.argv[1]), distortion(sys.argv[2])
assert got[1] == prior[1] and got[2] == prior[2] and got[3] == prior[3], (got, prior)
assert got[0] != prior[0], (got, prior)  # k1 is free
PY
grep -q '"converged": true' "$tmp/prior.json" || fail "--camera-prior: joint refinement did not converge"
checks=$((checks + 1))
echo "ok: --camera-prior with --fix holds the fixed terms at the prior's values"

# A square chessboard (8 x 8 inner corners): calibrated, its numbering made consistent from the
# robot motion; then view 7's robot pose tilted by 90 degrees: no numbering fits, an error naming it.
printf 'board:\n  square_rows: 9\n  square_cols: 9\n' >"$tmp/square.yaml"
"$lscan" simulate calibration --out "$tmp/square" --scenario "$tmp/square.yaml" --seed 3 -q >/dev/null ||
  fail "simulate a square board"
grep -q "inner_corners: \[8, 8\]" "$tmp/square/dataset.yaml" || fail "square dataset.yaml"
"$lscan" calibrate "$tmp/square" --out "$tmp/o_square/c.yaml" --json -q >"$tmp/square.json" ||
  fail "calibrate a square board"
grep -q '"renumbered": \[' "$tmp/square.json" || fail "square: JSON lacks the renumbered views"
"$lscan" compare "$tmp/o_square/c.yaml" "$tmp/square/truth.yaml" |
  awk '$1 == "T_end_cam_translation_error_mm" && $2 > 0.6 { exit 1 }' || fail "square: hand-eye error"
checks=$((checks + 1))
echo "ok: a square chessboard calibrates"
cp -r "$tmp/square" "$tmp/square_bad" && mkdir -p "$tmp/o_square_bad"
python3 - "$tmp/square/captures.csv" "$tmp/square_bad/captures.csv" 7 <<'PY' || fail "tilting a pose"
import math, sys
# tilt.py IN OUT VIEW: view VIEW's axis-angle pose turned by 90 deg about its flange x axis.
def mat(r):
    t = math.sqrt(sum(x * x for x in r))
    if t < 1e-15: return [[1,0,0],[0,1,0],[0,0,1]]
    k = [x / t for x in r]; c, s, v = math.cos(t), math.sin(t), 1 - math.cos(t)
    x, y, z = k
    return [[c + x*x*v, x*y*v - z*s, x*z*v + y*s], [y*x*v + z*s, c + y*y*v, y*z*v - x*s],
            [z*x*v - y*s, z*y*v + x*s, c + z*z*v]]
def vec(R):
    c = max(-1.0, min(1.0, (R[0][0] + R[1][1] + R[2][2] - 1) / 2)); t = math.acos(c)
    if t < 1e-12: return [0.0, 0.0, 0.0]
    w = [R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]]
    n = math.sqrt(sum(x * x for x in w))
    return [t * x / n for x in w]
def mul(A, B): return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
src, dst, view = sys.argv[1], sys.argv[2], sys.argv[3]
rows = open(src).read().splitlines()
out = [rows[0]]
for line in rows[1:]:
    f = line.split(",")
    if f[0] == view:
        R = mul(mat([float(x) for x in f[7:10]]), [[1, 0, 0], [0, 0, -1], [0, 1, 0]])
        f[7:10] = [repr(x) for x in vec(R)]
    out.append(",".join(f))
open(dst, "w").write("\n".join(out) + "\n")
PY
expect_error "square board with no consistent numbering" \
  "no consistent numbering of the board in target placement 4: with the closed-form hand-eye of the other views, the board's pose in the base frame in view 7 (90.0 deg)" \
  "$tmp/o_square_bad/c.yaml" -- "$lscan" calibrate "$tmp/square_bad" --out "$tmp/o_square_bad/c.yaml" -q

# Single-image colour stripes: one colour photo per laser view (green line), then the same key on
# the gray twin dataset: an error naming the line and the image, nothing written.
"$lscan" simulate calibration --out "$tmp/colour" --laser-colour green --seed 3 -q >/dev/null ||
  fail "simulate --laser-colour green"
grep -q "laser_colour: green" "$tmp/colour/dataset.yaml" || fail "colour dataset.yaml"
"$lscan" calibrate "$tmp/colour" --out "$tmp/o_colour/c.yaml" -q >"$tmp/colour.txt" ||
  fail "calibrate single-image colour stripes"
grep -q "laser plane: ok" "$tmp/colour.txt" || fail "colour: no laser plane"
checks=$((checks + 1))
echo "ok: single-image colour stripes calibrate"
copy gray_single
echo "laser_in_board_image: true" >>"$tmp/gray_single/dataset.yaml"
awk -F, 'BEGIN { OFS = "," } NR > 1 { $3 = "" } { print }' "$tmp/ds/captures.csv" >"$tmp/gray_single/captures.csv"
expect_error "laser_in_board_image with gray images" "captures.csv:2: board_image: 'images/view00_board.png' has no colour" \
  "$tmp/o_gray_single/c.yaml" -- "$lscan" calibrate "$tmp/gray_single" --out "$tmp/o_gray_single/c.yaml" -q

# A ChArUco board larger than the image (every view cut by the image edge): simulated from a
# scenario file, calibrated, hand-eye against truth; then an unknown dictionary name: one error
# naming dataset.yaml, its line and board.dictionary, exit 1, no output file.
printf 'board:\n  type: charuco\n  square_cols: 16\n  square_rows: 12\n  square_mm: 12\n  marker_mm: 9\n  dictionary: DICT_5X5_100\n' >"$tmp/charuco.yaml"
"$lscan" simulate calibration --out "$tmp/charuco" --scenario "$tmp/charuco.yaml" --seed 3 -q >/dev/null ||
  fail "simulate a ChArUco board"
grep -q "type: charuco" "$tmp/charuco/dataset.yaml" || fail "charuco dataset.yaml"
grep -q "squares: \[16, 12\]" "$tmp/charuco/dataset.yaml" || fail "charuco dataset.yaml squares"
"$lscan" calibrate "$tmp/charuco" --out "$tmp/o_charuco/c.yaml" -q >"$tmp/charuco.txt" ||
  fail "calibrate a ChArUco board cut by the image edge"
grep -q "laser plane: ok" "$tmp/charuco.txt" || fail "charuco: no laser plane"
"$lscan" compare "$tmp/o_charuco/c.yaml" "$tmp/charuco/truth.yaml" |
  awk '$1 == "T_end_cam_translation_error_mm" && $2 > 0.6 { exit 1 }' || fail "charuco: hand-eye error"
checks=$((checks + 1))
echo "ok: a ChArUco board cut by the image edge calibrates"
cp -r "$tmp/charuco" "$tmp/charuco_dict" && mkdir -p "$tmp/o_charuco_dict"
sed -i 's/DICT_5X5_100/DICT_5X5_99/' "$tmp/charuco_dict/dataset.yaml"
line=$(grep -n "dictionary:" "$tmp/charuco_dict/dataset.yaml" | cut -d: -f1)
expect_error "unknown ArUco dictionary" "dataset.yaml:$line: board.dictionary: unknown ArUco dictionary 'DICT_5X5_99'" \
  "$tmp/o_charuco_dict/c.yaml" -- "$lscan" calibrate "$tmp/charuco_dict" --out "$tmp/o_charuco_dict/c.yaml" -q

echo "$checks passed, 0 failed"
