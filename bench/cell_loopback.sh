#!/usr/bin/env bash
# The real cell's inputs on loopback beside the in-process twin (docs/formats.md, "Devices of a
# real cell"): the same twin cell (config/cell.yaml) run
#   1. in process:   lscan run --config config/cell.yaml
#   2. over the wire: lscan simulate cell --serve config/cell.yaml (the fake GigE Vision camera and
#      the RTDE controller on 127.0.0.1) and lscan run with config/cell-loopback.yaml's devices,
# each for DURATION_S seconds (default 60). Prints frames sent (rendered by the fake camera) and
# received, incomplete and dropped frames, the robot clock fit's residual, parts registered and
# the end-of-sweep-to-pose latency p50 / p99 of both runs.
# LOSS_PERMILLE=10: the served camera loses 1 % of its GVSP packets (--camera-packet-loss; Aravis'
# fake camera does not resend them), and the in-process run is skipped (SKIP_INPROC=1 also skips
# it). Then also: parts whose sweep is complete and that registered.
# Usage: bench/cell_loopback.sh [DURATION_S]   (LSCAN=path/to/lscan, default build/bin/lscan)
# The first run calibrates on site (config/cell.yaml) and writes build/line/calib.yaml, which the
# loopback run reads.
set -euo pipefail
cd "$(dirname "$0")/.."
LSCAN=${LSCAN:-build/bin/lscan}
# GVCP's port 3956 is one per machine: the lock the fake-camera tests hold, for the whole run.
if [ -z "${LSCAN_GVCP_LOCKED:-}" ]; then
  LSCAN_GVCP_LOCKED=1 exec flock /tmp/lscan-gvcp-127.0.0.1.lock "$0" "$@"
fi
DURATION_S=${1:-60}
LOSS_PERMILLE=${LOSS_PERMILLE:-0}
SKIP_INPROC=${SKIP_INPROC:-0}
[ "$LOSS_PERMILLE" != 0 ] && SKIP_INPROC=1
work=$(mktemp -d /tmp/lscan_cell_loopback_bench.XXXXXX)
serve_pid=""
cleanup() {
  if [ -n "$serve_pid" ]; then kill "$serve_pid" 2>/dev/null || true; wait "$serve_pid" 2>/dev/null || true; fi
}
trap cleanup EXIT

echo "# load: $(uptime)"
if [ "$SKIP_INPROC" = 0 ]; then
  echo "in process: $LSCAN run --config config/cell.yaml --duration-s $DURATION_S"
  "$LSCAN" run --config config/cell.yaml --duration-s "$DURATION_S" --out "$work/inproc.jsonl" \
    2> "$work/inproc.err"
fi

# The cell starts 1 s after the loopback run first starts the camera (its model prepared).
"$LSCAN" simulate cell --serve config/cell.yaml --rtde-port 0 --start-when-streaming --start-s 1 \
  --camera-packet-loss "$LOSS_PERMILLE" > "$work/serve.out" 2> "$work/serve.err" &
serve_pid=$!
for _ in $(seq 100); do grep -q rtde_port "$work/serve.out" 2>/dev/null && break; sleep 0.1; done
port=$(sed -n 's/.*"rtde_port": \([0-9]*\).*/\1/p' "$work/serve.out")
# cell-loopback.yaml with the served port and absolute paths.
cfg=$(pwd)/config
sed -e "s|^  port: 30004 |  port: $port |" \
    -e "s|\.\./build/line/calib.yaml|$cfg/../build/line/calib.yaml|" \
    -e "s|\.\./models/prism.stl|$cfg/../models/prism.stl|" \
    -e "s|^registration: registration.yaml|registration: $cfg/registration.yaml|" \
    config/cell-loopback.yaml > "$work/loop.yaml"
echo "loopback:   $LSCAN run --config config/cell-loopback.yaml (RTDE port $port) --duration-s $DURATION_S"
"$LSCAN" run --config "$work/loop.yaml" --duration-s "$DURATION_S" --out "$work/loop.jsonl" \
  2> "$work/loop.err"
kill "$serve_pid"; wait "$serve_pid" 2>/dev/null || true; serve_pid=""

summary() { grep -a "stopped by" "$1" | tail -1 | sed 's/^lscan run: //'; }
echo
[ "$SKIP_INPROC" = 0 ] && echo "in process: $(summary "$work/inproc.err")"
echo "loopback:   $(summary "$work/loop.err")"
echo "served:     $(grep -a "stopped:" "$work/serve.err" | sed 's/^lscan simulate cell: //')"
echo "camera:     $(grep -a "^lscan run: at the end: camera: " "$work/loop.err" | tail -1 | sed 's/^lscan run: at the end: //')"
echo "robot:      $(grep -a "^lscan run: robot " "$work/loop.err" | tail -1 | sed 's/^lscan run: //')"
ok() { grep -c '"status": "ok"' "$1" || true; }
if [ "$SKIP_INPROC" = 0 ]; then
  echo "parts ok:   in process $(ok "$work/inproc.jsonl") of $(wc -l < "$work/inproc.jsonl"), loopback $(ok "$work/loop.jsonl") of $(wc -l < "$work/loop.jsonl")"
else
  echo "parts ok:   loopback $(ok "$work/loop.jsonl") of $(wc -l < "$work/loop.jsonl")"
fi
complete=$(grep -c '"sweep_complete": true' "$work/loop.jsonl" || true)
complete_ok=$(grep '"sweep_complete": true' "$work/loop.jsonl" | grep -c '"status": "ok"' || true)
echo "complete sweeps: $complete, of them registered $complete_ok (camera packet loss $LOSS_PERMILLE per thousand)"
echo "not registered, why: $(grep -v '"status": "ok"' "$work/loop.jsonl" | sed -n 's/.*"reason": "\([^"]*\)".*/\1/p' | cut -c1-60 | sort | uniq -c | tr '\n' ';')"
echo "# load: $(uptime)"
echo "(logs in $work)"
trap - EXIT
