#!/usr/bin/env bash
# `make bench`: every Google Benchmark kernel that is built (build/bin/*_bench), medians of 5 runs
# reported with their spread. Machines are shared and noisy: compare ratios within one run.
set -euo pipefail
build=${1:-build}
ran=0
for b in "$build"/bin/*_bench; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
  ran=1
done
if [ "$ran" -eq 0 ]; then
  echo "bench: no benchmarks built in $build/bin" >&2
  exit 1
fi
