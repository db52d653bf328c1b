#!/usr/bin/env bash
# The line's web page end to end, in a real browser: `lscan run` on the live twin cell with its
# page on a free loopback port; the JSON API is read with curl and checked against the line's own
# JSON lines (a part's pose covariance with it); then headless Chromium (Debian's) loads the
# page, runs its scripts and dumps the DOM: no script error, the state reads "running", the last
# part shows the pose of its JSON line, the live view and the 3-D view have drawn (the page
# counts the non-background pixels of its WebGL canvas); a screenshot is written to
# BUILD/web/line-page.png. Bad requests are answered with their status codes; SIGTERM ends the
# line with exit 0.
# Usage: web_page_test.sh LSCAN SOURCE_DIR BUILD_DIR
set -uo pipefail
lscan=$1
src=$2
build=$3
here=$(cd "$(dirname "$0")" && pwd)
source "$here/../cli/lib.sh"
checks=0
chromium=${CHROMIUM:-/usr/bin/chromium}
[ -x "$chromium" ] || fail "no $chromium (scripts/install-deps.sh installs Debian's chromium)"

tmp=$(mktemp -d)
run_pid=""
cleanup() {
  [ -n "$run_pid" ] && kill "$run_pid" 2>/dev/null && wait "$run_pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT

# The twin's true sensor model would need the test to write YAML; on-site calibration on the twin
# shows the page's "calibrating" state as well.
cat >"$tmp/line.yaml" <<YAML
format_version: 1
model: $src/models/prism.stl
calibration:
  mode: on_site
  file: calib.yaml
twin:
  seed: 4
  exchange_s: 0.3
results:
  database: parts.db
  cell_id: web-test
http:
  live_rate_hz: 5
  events_hz: 4
YAML

"$lscan" run --config "$tmp/line.yaml" --http-port 0 --out "$tmp/parts.jsonl" --duration-s 300 \
  2>"$tmp/run.log" &
run_pid=$!

url=""
for _ in $(seq 1 300); do
  url=$(sed -n 's/^lscan run: web page at \(http:[^ ]*\)$/\1/p' "$tmp/run.log" | head -n 1)
  [ -n "$url" ] && break
  kill -0 "$run_pid" 2>/dev/null || fail "lscan run ended: $(cat "$tmp/run.log")"
  sleep 0.1
done
[ -n "$url" ] || fail "no web page address printed: $(cat "$tmp/run.log")"
case "$url" in http://127.0.0.1:*) ;; *) fail "the page is not bound to loopback: $url" ;; esac
echo "ok: page at $url"
checks=$((checks + 1))

status=$(curl -sf "${url}api/status") || fail "GET /api/status failed"
state=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["state"])' "$status")
case "$state" in calibrating|running) ;; *) fail "state at start is '$state'" ;; esac
echo "ok: state at start: $state"
checks=$((checks + 1))

# Wait for two registered parts (the page then has a last part and a history).
registered() { if [ -f "$tmp/parts.jsonl" ]; then grep -c '"status": "ok"' "$tmp/parts.jsonl"; else echo 0; fi; }
for _ in $(seq 1 1200); do
  [ "$(registered)" -ge 2 ] && break
  kill -0 "$run_pid" 2>/dev/null || fail "lscan run ended: $(tail -n 5 "$tmp/run.log")"
  sleep 0.1
done
[ "$(registered)" -ge 2 ] || fail "no two registered parts"

# The API against the line's JSON lines.
curl -sf "${url}api/parts" >"$tmp/parts_api.json" || fail "GET /api/parts failed"
python3 - "$tmp/parts.jsonl" "$tmp/parts_api.json" "$url" <<'PY' || fail "API check"
import json, sys, urllib.request
lines = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
api = json.load(open(sys.argv[2]))
# The JSON lines were read after /api/parts: they hold its parts and maybe newer ones.
by_part = {l["part"]: l for l in lines}
assert len(api) >= 2, f"/api/parts has {len(api)} parts"
for p in api:
    r = p["report"]
    assert by_part.get(r["part"]) == r, f"part {r['part']} differs between /api/parts and its JSON line"
assert [l["part"] for l in lines[:len(api)]] == [p["report"]["part"] for p in api], "order differs"
ok = [l for l in lines if l["status"] == "ok"]
one = json.load(urllib.request.urlopen(sys.argv[3] + f"api/parts/{ok[0]['part']}"))
assert one["report"] == ok[0], "/api/parts/N differs from the JSON line"
# The pose's covariance with it: 36 numbers, symmetric, and positive per-axis sigmas.
C = one["report"]["covariance"]
assert len(C) == 36 and all(C[6 * i + j] == C[6 * j + i] for i in range(6) for j in range(6)), C
assert all(v > 0 for v in one["report"]["sigma"].values()), one["report"]["sigma"]
assert [p["seq"] for p in api] == list(range(1, len(api) + 1)), "seq is not 1, 2, ..."
since = json.load(urllib.request.urlopen(sys.argv[3] + "api/parts?since=1"))
assert [p["seq"] for p in since] == [p["seq"] for p in api][1:], "since=1 is not all but the first"
cloud = json.load(urllib.request.urlopen(sys.argv[3] + f"api/parts/{ok[-1]['part']}/cloud"))
n = len(cloud["points_mm"])
assert 1000 <= n <= 20000 and len(cloud["distance_mm"]) == n, f"cloud of {n} points"
d = sorted(abs(x) for x in cloud["distance_mm"] if x is not None)
median = d[len(d) // 2]
assert median < 0.1, f"median distance of the registered cloud to the model {median} mm"
model = json.load(urllib.request.urlopen(sys.argv[3] + "api/model"))
assert len(model["triangles"]) > 0 and len(model["vertices_mm"]) > 0
live = json.load(urllib.request.urlopen(sys.argv[3] + "api/live"))
assert live["width"] > 0 and len(live["pixels_base64"]) > 0
print(f"ok: API: {len(lines)} parts as the JSON lines, cloud of {n} points, median distance "
      f"{median:.4f} mm, live view {live['width']}x{live['height']} with {len(live['stripe_px'])} stripe points")
PY
checks=$((checks + 1))

code() { curl -s -o /dev/null -w '%{http_code}' "$@"; }
[ "$(code "${url}api/parts?since=abc")" = 400 ] || fail "since=abc is not 400"
[ "$(code "${url}api/parts/99999999")" = 404 ] || fail "an unknown part is not 404"
[ "$(code "${url}api/parts/99999999/cloud")" = 404 ] || fail "an unknown cloud is not 404"
[ "$(code "${url}no-such-page")" = 404 ] || fail "an unknown page is not 404"
echo "ok: bad requests: 400 / 404"
checks=$((checks + 1))

# The page in headless Chromium, driven over the DevTools protocol (drive_page.mjs): every console
# error and uncaught exception is recorded; the page must show the line's state and last part.
mkdir -p "$build/web"
node "$here/drive_page.mjs" "$chromium" "$url" "$build/web/line-page.png" 60 >"$tmp/page.json" \
  || fail "the page in Chromium: $(cat "$tmp/page.json")"
python3 - "$tmp/page.json" "$tmp/parts.jsonl" <<'PY' || fail "page check"
import json, sys
r = json.load(open(sys.argv[1]))
f = r["facts"]
lines = [json.loads(l) for l in open(sys.argv[2]) if l.strip()]
assert not r["errors"], f"the page logged errors: {r['errors']}"
assert f["console_errors"] == 0, f"script errors on the page: {f}"
assert f["state"] == "running", f"state reads '{f['state']}'"
assert f["connection"] == "live", f"event stream: {f['connection']}"
part = int(f["last_part"])
line = next(l for l in lines if l["part"] == part)
want = ", ".join(f"{v:.3f}" for v in line["translation_mm"])
assert f["translation"] == want, f"part {part}: the page shows {f['translation']}, its JSON line {want}"
assert f["cloud_points"] >= 1000, f"3-D view: {f}"
assert f["cloud_pixels"] >= 2000, f"3-D view drew too little: {f}"
assert f["live_views"] >= 1 and f["stripe_points"] > 100, f"live view: {f}"
print(f"ok: page: running, part {part} at {f['translation']} mm as its JSON line; 3-D view "
      f"{f['cloud_points']} points, {f['cloud_pixels']} pixels drawn; {f['live_views']} live views "
      f"({f['stripe_points']} stripe points); load {r['load_ms']} ms, first render "
      f"{r['first_render_ms']} ms")
PY
checks=$((checks + 1))
[ -s "$build/web/line-page.png" ] || fail "no screenshot written"
echo "ok: screenshot $build/web/line-page.png"
checks=$((checks + 1))

# The page's calibrate button: POST /api/calibrate; the line calibrates on site between parts
# (state "calibrating"), goes on running, and the part log holds the request.
reply=$(curl -sf -X POST -d '' "${url}api/calibrate") || fail "POST /api/calibrate failed"
grep -q '"accepted": true' <<<"$reply" || fail "calibration request not accepted: $reply"
python3 - "$url" <<'PY' || fail "the requested calibration did not run"
import json, sys, time, urllib.request
seen, t0 = [], time.time()
while time.time() - t0 < 240:
    state = json.load(urllib.request.urlopen(sys.argv[1] + "api/status"))["state"]
    if not seen or seen[-1] != state:
        seen.append(state)
    if "calibrating" in seen and state == "running":
        break
    time.sleep(0.2)
assert "calibrating" in seen and seen[-1] == "running", f"states seen: {seen}"
print(f"ok: calibrate button: states {' -> '.join(seen)}")
PY
checks=$((checks + 1))
sqlite3 "$tmp/parts.db" "select detail from events where kind = 'calibration_requested'" | grep -q "by the operator page" \
  || fail "the part log has no calibration request by the operator page"
echo "ok: the part log holds the page's calibration request"
checks=$((checks + 1))

kill -TERM "$run_pid"
wait "$run_pid"
rc=$?
run_pid=""
[ "$rc" -eq 0 ] || fail "lscan run exited $rc after SIGTERM: $(tail -n 5 "$tmp/run.log")"
grep -q "stopped by signal" "$tmp/run.log" || fail "no stop line: $(tail -n 3 "$tmp/run.log")"
echo "ok: SIGTERM: exit 0"
checks=$((checks + 1))
# Bad inputs: one error line, exit 1, no output file, before any scanning.
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 -c 'import socket, sys, time
s = socket.socket(); s.bind(("127.0.0.1", int(sys.argv[1]))); s.listen(1)
open(sys.argv[2], "w").close(); time.sleep(60)' "$port" "$tmp/holding" &
holder=$!
for _ in $(seq 1 100); do [ -e "$tmp/holding" ] && break; sleep 0.1; done
[ -e "$tmp/holding" ] || fail "the port holder did not start"
expect_error "port in use" "--http-port: the web page cannot listen on 127.0.0.1:$port" "$tmp/bad.jsonl" -- \
  "$lscan" run --config "$tmp/line.yaml" --http-port "$port" --out "$tmp/bad.jsonl" --duration-s 5
sed "s/^http:/http:\n  enabled: true\n  port: $port/" "$tmp/line.yaml" >"$tmp/busy.yaml"
expect_error "port in use (line.yaml)" "http.port" "$tmp/bad.jsonl" -- \
  "$lscan" run --config "$tmp/busy.yaml" --out "$tmp/bad.jsonl" --duration-s 5
kill "$holder"
sed "s/^http:/http:\n  enabled: true\n  prot: 8080/" "$tmp/line.yaml" >"$tmp/typo.yaml"
expect_error "unknown http key" "http.prot" "$tmp/bad.jsonl" -- \
  "$lscan" run --config "$tmp/typo.yaml" --out "$tmp/bad.jsonl" --duration-s 5
sed "s/^http:/http:\n  port: 70000/" "$tmp/line.yaml" >"$tmp/range.yaml"
expect_error "port out of range" "http.port" "$tmp/bad.jsonl" -- \
  "$lscan" run --config "$tmp/range.yaml" --out "$tmp/bad.jsonl" --duration-s 5
echo "web page: $checks checks passed"
