#!/usr/bin/env bash
# Soak test of the production line: `lscan run` on the live twin cell for DURATION seconds (30
# minutes by default) in real time, and its resident memory (VmRSS from /proc) once the first part
# is done (the start: model, pipeline and buffers are then allocated) and at the end, sampled every
# 5 s. Memory must stay flat: the line allocates its buffers once.
#
# usage: bench/soak.sh [DURATION_S] [LSCAN] [LINE_YAML]
#   DURATION_S  default 1800
#   LSCAN       default build/bin/lscan
#   LINE_YAML   default config/line.yaml (on-site calibration on the twin, endless cell)
# Prints one summary line; the parts go to $SOAK_DIR/parts.jsonl (a fresh temp dir by default) and
# the RSS samples to $SOAK_DIR/rss.csv (seconds since the start, kB). Growth is also given for the
# second half alone: allocator warm-up shows in the first half, a leak in both.
set -euo pipefail
duration=${1:-1800}
lscan=${2:-build/bin/lscan}
config=${3:-config/line.yaml}
dir=${SOAK_DIR:-$(mktemp -d /tmp/lscan-soak.XXXXXX)}
mkdir -p "$dir"

rss_kb() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || true; }

"$lscan" run --config "$config" --duration-s "$duration" --out "$dir/parts.jsonl" \
  2> "$dir/stderr.log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true' INT TERM

# The start: after the first finished part.
while kill -0 "$pid" 2>/dev/null && [ ! -s "$dir/parts.jsonl" ]; do sleep 0.5; done
start_kb=$(rss_kb "$pid")
start_s=$SECONDS
echo "t_s,rss_kb" > "$dir/rss.csv"
echo "0,${start_kb:-0}" >> "$dir/rss.csv"
end_kb=$start_kb
max_kb=${start_kb:-0}
while kill -0 "$pid" 2>/dev/null; do
  now_kb=$(rss_kb "$pid")
  if [ -n "$now_kb" ]; then
    end_kb=$now_kb
    [ "$now_kb" -gt "$max_kb" ] && max_kb=$now_kb
    echo "$((SECONDS - start_s)),$now_kb" >> "$dir/rss.csv"
  fi
  sleep 5
done
set +e
wait "$pid"
code=$?
set -e
parts=$(wc -l < "$dir/parts.jsonl" 2>/dev/null || echo 0)
ok=$(grep -c '"status": "ok"' "$dir/parts.jsonl" 2>/dev/null || true)
if [ -z "$start_kb" ]; then
  echo "soak: lscan run ended (exit $code) before the first part; see $dir/stderr.log" >&2
  exit 1
fi
awk -v d="$duration" -v s="$((SECONDS - start_s))" -v p="$parts" -v ok="${ok:-0}" \
    -v a="$start_kb" -v b="$end_kb" -v m="$max_kb" -v c="$code" -v dir="$dir" 'BEGIN {
  printf "soak: %d s requested, %d s sampled, %d parts (%d ok), RSS start %.1f MB, end %.1f MB, " \
         "max %.1f MB, growth %+.1f MB (%+.2f %%), exit %d; parts and log in %s\n",
         d, s, p, ok, a / 1024, b / 1024, m / 1024, (b - a) / 1024, 100 * (b - a) / a, c, dir }'
# The second half: RSS at the first sample past half the sampled time, and at the end.
awk -F, 'NR == 1 { next } { t[NR] = $1; r[NR] = $2; n = NR }
  END { half = t[n] / 2; for (i = 2; i <= n; ++i) if (t[i] >= half) { h = r[i]; ht = t[i]; break }
        if (h > 0) printf "soak: second half (%d s .. %d s): RSS %.1f MB -> %.1f MB, %+.1f MB\n",
                          ht, t[n], h / 1024, r[n] / 1024, (r[n] - h) / 1024 }' "$dir/rss.csv"
tail -n 1 "$dir/stderr.log" >&2
exit "$code"
