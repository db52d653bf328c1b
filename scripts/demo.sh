#!/usr/bin/env bash
# `make demo`: the paper's calibration study on the built-in digital twin of its rig.
#   1. render the paper's 16-image calibration dataset (4 placements at pose I, 6 robot poses),
#   2. calibrate camera, laser plane and hand-eye at once, then refine jointly with uncertainty,
#   3. compare the result with the twin's truth (which is the paper's eqs. 18-20),
#   4. render the accuracy-verification dataset (IV-C) and measure Table II,
#   5. render a sweep over the prism target (IV-D) and turn it into a point cloud in the base frame.
# Everything is written under BUILD_DIR/demo.
set -euo pipefail
build=${1:-build}
lscan="$build/bin/lscan"
out="$build/demo"
seed=${LSCAN_DEMO_SEED:-1}

rm -rf "$out"
mkdir -p "$out"
echo "== 1. the paper's calibration procedure on the twin (seed $seed)"
"$lscan" simulate calibration --out "$out/calibration" --seed "$seed"
echo
echo "== 2. simultaneous calibration, then joint refinement"
"$lscan" calibrate "$out/calibration" --out "$out/calib.yaml"
echo
echo "== 3. lscan's calibration (A) against the twin's truth = the paper's eqs. 18-20 (B)"
"$lscan" compare "$out/calib.yaml" "$out/calibration/truth.yaml"
echo
echo "== 4. accuracy verification (the paper's Table II: interval 0.125 mm, plane 0.210 mm)"
"$lscan" simulate verification --out "$out/verification" --seed "$((seed + 1))"
"$lscan" verify "$out/verification" --calib "$out/calib.yaml"
echo
echo "== 5. a sweep over the prism target on the rotary platform, through the frame pipeline"
"$lscan" simulate scan --out "$out/scan" --seed "$((seed + 2))"
"$lscan" scan "$out/scan" --calib "$out/calib.yaml" --out "$out/cloud.ply"
echo
echo "demo: outputs in $out (calib.yaml, cloud.ply, calibration/, verification/, scan/)"
