#!/usr/bin/env bash
# `make bench`: runs every benchmark that is built, medians of repeated runs.
set -euo pipefail
build=${1:-build}
ran=0
for b in "$build"/bench/*_bench; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
  ran=1
done
if [ "$ran" -eq 0 ]; then
  echo "bench: no benchmarks built in $build/bench" >&2
  exit 1
fi
