#!/usr/bin/env bash
# The line's web page, measured (not a test): `lscan run` on the live twin cell, in real time.
#  1. end-of-sweep-to-pose latency and dropped frames with no client, then with 5 clients that do
#     what the page does (an event stream each, the live view fetched 4 times a second);
#     the status events and live views per second those clients received;
#  2. the page in headless Chromium: load and first render (3 loads);
#  3. with SOAK_S > 0, the page open in Chromium for SOAK_S seconds: lscan's RSS and the page's JS
#     heap sampled over the run (flat memory is the aim).
# Usage: bench/web_page_bench.sh [BUILD_DIR]; RUN_S (default 120) per latency run, SOAK_S
# (default 0; 1800 for the half-hour soak), PARTS (default "1 2 3": which of the above run).
set -euo pipefail
build=${1:-build}
lscan="$build/bin/lscan"
src=$(cd "$(dirname "$0")/.." && pwd)
run_s=${RUN_S:-120}
soak_s=${SOAK_S:-0}
parts=" ${PARTS:-1 2 3} "
chromium=${CHROMIUM:-/usr/bin/chromium}
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

cat >"$tmp/line.yaml" <<YAML
format_version: 1
model: $src/models/prism.stl
calibration:
  mode: on_site
  file: calib.yaml
twin:
  seed: 11
YAML
# One on-site calibration, then every run reads it.
"$lscan" run --config "$tmp/line.yaml" --duration-s 1 -q --out /dev/null
sed -i 's/  mode: on_site/  mode: file/' "$tmp/line.yaml"

start_line() {  # NAME SECONDS: lscan run in the background; sets run_pid and url
  "$lscan" run --config "$tmp/line.yaml" --http-port 0 --duration-s "$2" --out "$tmp/$1.jsonl" \
    2>"$tmp/$1.log" &
  run_pid=$!
  pids+=("$run_pid")
  url=""
  for _ in $(seq 1 300); do
    url=$(sed -n 's/^lscan run: web page at \(http:[^ ]*\)$/\1/p' "$tmp/$1.log" | head -n 1)
    [ -n "$url" ] && return 0
    sleep 0.1
  done
  echo "web_page_bench: no page address: $(cat "$tmp/$1.log")" >&2
  exit 1
}

latency() {  # JSONL LOG: p50 / p99 of latency_ms over registered parts, and the dropped frames
  python3 - "$1" "$2" <<'PY'
import json, re, sys
v = sorted(json.loads(l)["latency_ms"] for l in open(sys.argv[1]) if l.strip())
q = lambda p: v[min(len(v) - 1, max(0, int(round(p * len(v) + 0.5)) - 1))] if v else float("nan")
m = re.search(r"\((\d+) dropped\)", open(sys.argv[2]).read())
print(f"{len(v)} parts, latency p50 {q(0.5):.1f} ms, p99 {q(0.99):.1f} ms, "
      f"{m.group(1) if m else '?'} frames dropped")
PY
}

if [[ "$parts" == *" 1 "* ]]; then
echo "== 1. no client, $run_s s (load: $(cut -d' ' -f1-3 /proc/loadavg))"
start_line quiet "$run_s"
wait "$run_pid"
echo "   $(latency "$tmp/quiet.jsonl" "$tmp/quiet.log")"

echo "== 1. five clients (event stream + live view at 4 Hz each), $run_s s (load: $(cut -d' ' -f1-3 /proc/loadavg))"
start_line busy "$run_s"
for k in 1 2 3 4 5; do
  curl -sN "${url}api/events" >"$tmp/events-$k.txt" 2>/dev/null &
  pids+=($!)
  # The live view 4 times a second over one kept-alive connection, as the page fetches it.
  python3 - "$url" "$tmp/live-$k.txt" <<'PY' &
import http.client, sys, time, urllib.parse
u = urllib.parse.urlparse(sys.argv[1])
out = open(sys.argv[2], "w")
c = http.client.HTTPConnection(u.hostname, u.port, timeout=5)
while True:
    try:
        c.request("GET", "/api/live"); r = c.getresponse(); r.read()
        out.write(f"{r.status}\n"); out.flush()
    except Exception:
        break
    time.sleep(0.25)
PY
  pids+=($!)
done
wait "$run_pid"
echo "   $(latency "$tmp/busy.jsonl" "$tmp/busy.log")"
for k in 1 2 3 4 5; do
  events=$(grep -c '^event: status' "$tmp/events-$k.txt" || true)
  lives=$(grep -c '^200' "$tmp/live-$k.txt" || true)
  echo "   client $k: $(python3 -c "print(f'{$events / $run_s:.2f} status events/s, {$lives / $run_s:.2f} live views/s')")"
done

fi

if [[ "$parts" == *" 2 "* ]]; then
echo "== 2. the page in Chromium: load and first render"
start_line page 600
for k in 1 2 3; do
  node "$src/tests/web/drive_page.mjs" "$chromium" "$url" "$tmp/shot-$k.png" 60 >"$tmp/page-$k.json" || true
  python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print("   load %s ms, first render %s ms, errors %d" % (r["load_ms"], r["first_render_ms"], len(r["errors"])))' "$tmp/page-$k.json"
done
kill -TERM "$run_pid"; wait "$run_pid" || true
fi

if [[ "$parts" == *" 3 "* ]] && [ "$soak_s" -gt 0 ]; then
  echo "== 3. the page open for $soak_s s: lscan's RSS and the page's JS heap"
  start_line soak $((soak_s + 120))
  (while kill -0 "$run_pid" 2>/dev/null; do
     echo "$(date +%s) $(awk '/VmRSS/ {print $2}' /proc/$run_pid/status 2>/dev/null)" >>"$tmp/rss.txt"
     sleep ${RSS_EVERY_S:-30}
   done) &
  pids+=($!)
  node "$src/tests/web/drive_page.mjs" "$chromium" "$url" "$tmp/soak.png" 60 "$soak_s" >"$tmp/soak.json" || true
  kill -TERM "$run_pid"; wait "$run_pid" || true
  python3 - "$tmp/rss.txt" "$tmp/soak.json" "$tmp/soak.jsonl" <<'PY'
import json, sys
rss = [int(l.split()[1]) / 1024 for l in open(sys.argv[1]) if len(l.split()) == 2]
r = json.load(open(sys.argv[2]))
heap = r["facts"].get("heap_mb", []) if r.get("facts") else []
parts = sum(1 for l in open(sys.argv[3]) if l.strip())
h = len(rss) // 2
print(f"   {parts} parts; lscan RSS first {rss[0]:.1f} MB, after the first minute {rss[min(2, len(rss)-1)]:.1f} MB, "
      f"middle {rss[h]:.1f} MB, end {rss[-1]:.1f} MB ({len(rss)} samples)")
if heap:
    print(f"   page JS heap after GC: first {heap[0]} MB, middle {heap[len(heap)//2]} MB, end {heap[-1]} MB "
          f"({len(heap)} samples); page errors: {len(r['errors'])}; live views {r['facts'].get('live_views')}")
PY
fi
