#!/usr/bin/env bash
# `make demo` (after the Makefile's install + build steps): the paper's whole study (section IV)
# on the built-in digital twin of its rig, `lscan experiment paper`:
#   1. render the paper's 16-image calibration dataset (4 placements at pose I, 6 robot poses) and
#      calibrate camera, laser plane and hand-eye at once (closed form), then jointly refine;
#   2. render the accuracy-verification dataset (IV-C) and measure Table II;
#   3. scan the prism target on the rotary platform at 11 angles 10 deg apart, register every
#      cloud to the CAD model, compare the relative transforms with truth (Tables III-IV);
#   4. print the paper's figures, lscan's and the twin's truth side by side;
#   5. write BUILD_DIR/demo/: calib.yaml, calibration/, verification/, clouds/, PNG plots,
#      index.html, results.json.
# LSCAN_DEMO_SEED picks the twin's seed (default 1); LSCAN_DEMO_QUICK=1 runs 3 pose trials.
set -euo pipefail
build=${1:-build}
lscan="$build/bin/lscan"
out="$build/demo"
seed=${LSCAN_DEMO_SEED:-1}
quick=()
if [[ "${LSCAN_DEMO_QUICK:-0}" == 1 ]]; then quick=(--quick); fi

rm -rf "$out"
"$lscan" experiment paper --out "$out" --seed "$seed" "${quick[@]}"
echo
echo "demo: open $out/index.html (calib.yaml, clouds/, calibration/, verification/ beside it)"
