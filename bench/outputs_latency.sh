#!/usr/bin/env bash
# The line's outputs, measured: `lscan run` on the live twin cell in real time for DURATION
# seconds, twice with the same seed: with every output on (the part log, MQTT QoS 1 to a mosquitto
# broker this script starts on a free loopback port, the Modbus TCP server) and with the part log
# alone. lscan itself measures, per part, from the moment its pose is ready to the part log's
# commit, to the Modbus registers holding it and to the broker's PUBACK, and the line's latency
# from the end of the sweep to the pose; this prints those p50 / p99 for both runs, with the pose
# covariance's time (computed after the pose, on a thread of its own, before the outputs see the
# part: the outputs' latencies count from its end) from the part JSON lines.
# Beside each run a probe measures the disk the part log is on: once a second, one SQLite
# transaction of one event row in a database of its own in the same directory, in WAL mode with
# synchronous FULL (what the line's sweep_start event costs, an fsync each), and prints how often
# and how long such a commit stalled (> 5 ms and > 20 ms) with its p50 / p99 / max.
#
# usage: bench/outputs_latency.sh [DURATION_S] [LSCAN] [SYNC] [BASELINE_LSCAN]
#   DURATION_S      default 600 (each run)
#   LSCAN           default build/bin/lscan
#   SYNC            the part log's results.database_sync: full (default) or normal
#   BASELINE_LSCAN  optional: another lscan, run a third time with the same seed: its end of
#                   sweep -> pose latency. BASELINE_CONFIG=outputs runs it with every output on
#                   (an lscan with `results:`), the default without `results:` (one from before
#                   the outputs)
# The runs' files stay in $BENCH_DIR (a fresh temp dir by default).
set -euo pipefail
duration=${1:-600}
lscan=$(realpath "${2:-build/bin/lscan}")
sync=${3:-full}
baseline=${4:+$(realpath "$4")}
src=$(cd "$(dirname "$0")/.." && pwd)
dir=${BENCH_DIR:-$(mktemp -d /tmp/lscan-outputs.XXXXXX)}
mkdir -p "$dir"
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
mqtt_port=$(free_port)
modbus_port=$(free_port)

cat > "$dir/mosquitto.conf" <<CONF
listener $mqtt_port 127.0.0.1
allow_anonymous true
CONF
mosquitto -c "$dir/mosquitto.conf" 2> "$dir/mosquitto.log" &
broker=$!
trap 'kill $broker 2>/dev/null || true' EXIT

# The line: on-site calibration on the twin (once, then read), the paper's rig, an endless cell.
write_line() {  # $1: name, $2: results body
  cat > "$dir/$1.yaml" <<YAML
format_version: 1
model: $src/models/prism.stl
registration: $src/config/registration.yaml
calibration:
  mode: $3
  file: calib.yaml
twin:
  seed: 7
line:
  stats_interval_s: 30
results:
  database: $1.db
  database_sync: $sync
$2
YAML
}
write_line outputs "  cell_id: bench
  mqtt:
    enabled: true
    port: $mqtt_port
  modbus:
    enabled: true
    port: $modbus_port" on_site
write_line log_only "  cell_id: bench" file
sed '/^results:/,$d' "$dir/log_only.yaml" > "$dir/baseline.yaml"

# The disk probe (see above) until $dir/$1.probe-stop exists; one commit time (ms) a line.
probe() {  # $1: name
  python3 - "$dir/$1.probe.db" "$dir/$1.probe-stop" > "$dir/$1.probe.ms" <<'PY'
import os, sqlite3, sys, time
db = sqlite3.connect(sys.argv[1], isolation_level=None)
db.execute("PRAGMA journal_mode = WAL")
db.execute("PRAGMA synchronous = FULL")
db.execute("CREATE TABLE IF NOT EXISTS events(seq INTEGER PRIMARY KEY AUTOINCREMENT, "
           "unix_ns INTEGER NOT NULL, run INTEGER NOT NULL, kind TEXT NOT NULL, detail TEXT NOT NULL)")
while not os.path.exists(sys.argv[2]):
    t0 = time.perf_counter()
    db.execute("BEGIN IMMEDIATE")
    db.execute("INSERT INTO events(unix_ns, run, kind, detail) VALUES (?, 1, 'sweep_start', 'part 1')",
               (time.time_ns(),))
    db.execute("COMMIT")
    print(f"{(time.perf_counter() - t0) * 1e3:.3f}", flush=True)
    time.sleep(1.0)
PY
}
# p50 / p99 / max of a file of numbers, and how many exceed 5 and 20.
summary() {  # $1: file, $2: unit
  python3 - "$1" "$2" <<'PY'
import math, sys
v = sorted(float(x) for x in open(sys.argv[1]) if x.strip())
u = sys.argv[2]
if not v:
    print("none"); sys.exit()
at = lambda p: v[min(len(v), max(1, math.ceil(p * len(v)))) - 1]
print(f"p50 {at(0.5):.3f} {u}, p99 {at(0.99):.3f} {u}, max {v[-1]:.3f} {u} ({len(v)}); "
      f"> 5 {u}: {sum(x > 5 for x in v)}, > 20 {u}: {sum(x > 20 for x in v)}")
PY
}

run() {  # $1: name, $2: the binary (default LSCAN), $3: the config (default $1)
  rm -f "$dir/$1.probe-stop"
  probe "$1" &
  local probe_pid=$!
  "${2:-$lscan}" run --config "$dir/${3:-$1}.yaml" --duration-s "$duration" --out "$dir/$1.jsonl" \
    2> "$dir/$1.stderr"
  touch "$dir/$1.probe-stop"
  wait "$probe_pid"
  local pose outputs
  pose=$(grep -o 'latency end of sweep -> pose p50 [0-9.]* ms, p99 [0-9.]* ms' "$dir/$1.stderr" |
         sed 's/latency end of sweep -> pose //')
  outputs=$(grep -o 'pose -> part log commit .*' "$dir/$1.stderr" || echo "(no outputs)")
  echo "$1: $(wc -l < "$dir/$1.jsonl") parts in ${duration} s; end of sweep -> pose $pose"
  echo "  $outputs"
  grep -o '"covariance_ms": [0-9.]*' "$dir/$1.jsonl" | sed 's/.*: //' > "$dir/$1.covariance.ms" || true
  echo "  pose covariance (after the pose, before the outputs): $(summary "$dir/$1.covariance.ms" ms)"
  echo "  disk probe, one SQLite event commit (fsync): $(summary "$dir/$1.probe.ms" ms)"
  echo "  load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
}
echo "load average at the start: $(cut -d' ' -f1-3 /proc/loadavg)"
run outputs
run log_only
if [ -n "$baseline" ]; then
  if [ "${BASELINE_CONFIG:-}" = outputs ]; then
    # The same outputs, its own part log (a fresh database and ports are the same config's).
    sed "s|database: outputs.db|database: baseline.db|" "$dir/outputs.yaml" > "$dir/baseline.yaml"
  fi
  run baseline "$baseline"
fi
echo "files: $dir (database_sync: $sync)"
