#!/usr/bin/env bash
# A GigE Vision camera's stream as lscan's line receives it (build/bin/genicam_rate, i.e.
# apps/line/genicam_source), against Aravis' fake GigE Vision camera program on 127.0.0.1
# (arv-fake-gv-camera-0.8, its diagonal-ramp frames: the camera alone, without the twin's
# rendering):
#   1. full speed at 1280 x 1024: AcquisitionFrameRate raised step by step; frames/s received, and
#      whether any frame was incomplete (missing packets) or dropped by the line;
#   2. 1 % of the GVSP packets lost (the program's -r 10, per thousand) at 1280 x 1024 and at
#      320 x 240, with packet resends on and off: the share of frames that stayed incomplete
#      (never delivered), the missing and resent packet counts.
# Each measurement prints genicam_rate's JSON line. GVCP's port 3956 is one per machine: the
# script holds the lock the fake-camera tests hold (/tmp/lscan-gvcp-127.0.0.1.lock) for its run.
# Usage: bench/camera_rates.sh [SECONDS]   (default 10 per measurement; BIN=build/bin)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
SECONDS_EACH=${1:-10}
serial="LBENCH$$"
if [ -z "${LSCAN_GVCP_LOCKED:-}" ]; then
  LSCAN_GVCP_LOCKED=1 exec flock /tmp/lscan-gvcp-127.0.0.1.lock "$0" "$@"
fi
fake_pid=""
stop_fake() {
  if [ -n "$fake_pid" ]; then kill "$fake_pid" 2>/dev/null || true; wait "$fake_pid" 2>/dev/null || true; fi
  fake_pid=""
}
trap stop_fake EXIT
start_fake() {  # $1: lost packets per thousand
  arv-fake-gv-camera-0.8 -i 127.0.0.1 -s "$serial" -r "$1" > /dev/null 2>&1 &
  fake_pid=$!
  for _ in $(seq 100); do
    "$BIN/lscan" devices --json 2>/dev/null | grep -q "$serial" && return 0
    sleep 0.1
  done
  echo "camera_rates: the fake camera did not come up" >&2
  exit 1
}

echo "# load: $(uptime)"
echo "# 1. full speed at 1280x1024, no loss injected"
start_fake 0
for fps in 50 100 200 400 800; do
  "$BIN/genicam_rate" --id "Aravis-Fake-$serial" --width 1280 --height 1024 --fps "$fps" \
    --exposure-us 500 --seconds "$SECONDS_EACH"
done
stop_fake

echo "# 2. 1 % of GVSP packets lost"
start_fake 10
for size in "1280 1024" "320 240"; do
  set -- $size
  for resend in "" "--no-resend"; do
    "$BIN/genicam_rate" --id "Aravis-Fake-$serial" --width "$1" --height "$2" --fps 93 \
      --exposure-us 500 --seconds "$SECONDS_EACH" $resend
  done
done
stop_fake
echo "# load: $(uptime)"
