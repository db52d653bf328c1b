#!/usr/bin/env bash
# Issue 4's calibration benchmark: over N seeds (default 20) the twin renders the paper's
# calibration dataset, lscan calibrates it (closed form and joint refinement) and a plain OpenCV
# implementation of the paper's method runs on the same data; prints the median errors against
# truth, the targets with PASS/FAIL, the 2-sigma coverage of the stated uncertainties and the
# compute time per dataset. Exit code 0 only when every target holds.
#   bench/calibration_accuracy.sh [BUILD_DIR] [--seeds N] [--json] [--fix-k3 0|1] ...
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../build}"
if [[ $# -gt 0 && "$1" != --* ]]; then shift; else build="$here/../build"; fi
exe="$build/bin/calibration_accuracy"
if [[ ! -x "$exe" ]]; then
  echo "calibration_accuracy.sh: $exe not built (cmake --build $build --target calibration_accuracy)" >&2
  exit 2
fi
exec "$exe" "$@"
