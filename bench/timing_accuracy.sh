#!/usr/bin/env bash
# Issue 21's clock-offset bar on the twin: for each true offset (default -8 -2 0 2 8 ms) and seed
# (default 10), `lscan simulate scan --sweep back_and_forth --clock-offset-ms X` renders a
# back-and-forth sweep over the prism whose sequence.yaml says 0, `lscan timing` estimates the
# offset, and `lscan pose` measures the prism with the recording at the true offset and at the
# estimate (`lscan timing --write`). Prints one line per recording, then
#   the median |offset error| (bar: <= 0.1 ms), the share of errors within 2 sigma (bar: >= 90 %),
#   the mean pose error (translation, mm) with the true and with the estimated offset (bar: the
#   estimate's within 10 % of the truth's), with PASS / FAIL. Exit code 0 only when all three hold.
#   bench/timing_accuracy.sh [BUILD_DIR] [--seeds N] [--offsets "A B ..."] [--speed MM_S]
#                            [--robot-drift-mm D] [--robot-drift-period-s P] [--jobs J]
#                            [--json FILE]
# Each recording (~100 MB at 100 mm/s) is deleted once measured. The sensor model is the twin's
# truth (truth.yaml), so that the offset is the only error source the bar compares.
# --robot-drift-mm (lscan timing's, the robot's slow error the residuals cannot show) defaults to
# the twin's own robot error: per axis 0.03 mm / sqrt(2) (the RMS of its sinusoid) in translation
# and 0.003 deg / sqrt(2) in rotation, which at the points' ~414 mm from the flange moves them by
# about 0.0125 mm per axis: sqrt(0.0212^2 + 0.0125^2) = 0.025 mm. --robot-drift-period-s (lscan
# timing's) defaults to the twin's drift period, 4 s: the two halves of a sweep at 100 mm/s are
# 1.7 s apart on average (0.4 s at the turn, 3.1 s at the start), where the twin's drift is anti-correlated (cos(2 pi 1.7 / 4) = -0.89).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="$here/../build"
if [[ $# -gt 0 && "$1" != --* ]]; then build=$1; shift; fi
seeds=10
offsets="-8 -2 0 2 8"
speed=100
drift=0.025
period=4
jobs=1
json=""
while [[ $# -gt 0 ]]; do
  case $1 in
    --seeds) seeds=$2; shift 2 ;;
    --offsets) offsets=$2; shift 2 ;;
    --speed) speed=$2; shift 2 ;;
    --robot-drift-mm) drift=$2; shift 2 ;;
    --robot-drift-period-s) period=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --json) json=$2; shift 2 ;;
    *) echo "timing_accuracy.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
lscan="$build/bin/lscan"
[[ -x "$lscan" ]] || { echo "timing_accuracy.sh: $lscan not built (ninja -C $build lscan)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$lscan" simulate model --out "$work/prism.stl" >/dev/null

# one OFFSET_MS SEED: one recording measured; prints a JSON line.
one() {
  local offset_ms=$1 seed=$2 seq="$work/seq_${1}_$2" t0 t1
  t0=$(date +%s.%N)
  "$lscan" simulate scan --out "$seq" --sweep back_and_forth --clock-offset-ms "$offset_ms" \
    --speed "$speed" --seed "$seed" -q >/dev/null
  "$lscan" timing "$seq" --calib "$seq/truth.yaml" --json -q --write --robot-drift-mm "$drift" \
    --robot-drift-period-s "$period" \
    >"$seq.timing.json"
  "$lscan" pose "$seq" --calib "$seq/truth.yaml" --model "$work/prism.stl" --json -q \
    >"$seq.pose_est.json" || true
  local true_ns
  true_ns=$(python3 -c "print(round($offset_ms * 1e6))")
  sed -i "s/^robot_clock_offset_ns: .*/robot_clock_offset_ns: $true_ns/" "$seq/sequence.yaml"
  "$lscan" pose "$seq" --calib "$seq/truth.yaml" --model "$work/prism.stl" --json -q \
    >"$seq.pose_true.json" || true
  t1=$(date +%s.%N)
  python3 - "$seq" "$offset_ms" "$seed" "$t0" "$t1" <<'PY'
import json, sys
seq, offset_ms, seed, t0, t1 = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
t = json.load(open(seq + ".timing.json"))
def pose(name):
    try:
        p = json.load(open(seq + name))
        return p.get("truth_translation_error_mm"), p.get("truth_rotation_error_deg")
    except Exception:
        return None, None
est_mm, est_deg = pose(".pose_est.json")
true_mm, true_deg = pose(".pose_true.json")
print(json.dumps({"offset_ms": offset_ms, "seed": seed, "estimate_ms": t["offset_ms"],
                  "error_ms": t["offset_ms"] - offset_ms, "sigma_ms": t["sigma_ms"],
                  "sigma_noise_ms": t["sigma_noise_ms"], "sigma_drift_ms": t["sigma_drift_ms"],
                  "sigma_independent_ms": t["sigma_independent_ms"],
                  "residual_before_mm": t["residual_before_mm"],
                  "residual_after_mm": t["residual_after_mm"], "conditioning": t["conditioning"],
                  "effective_points": t["effective_points"], "used_points": t["used_points"],
                  "pose_error_estimated_mm": est_mm, "pose_error_true_mm": true_mm,
                  "pose_rot_error_estimated_deg": est_deg, "pose_rot_error_true_deg": true_deg,
                  "seconds": t1 - t0}))
PY
  rm -rf "$seq"
}
export -f one
export lscan work speed drift period

cases=()
for o in $offsets; do for s in $(seq 1 "$seeds"); do cases+=("$o $s"); done; done
total=${#cases[@]}
echo "timing_accuracy: $total recordings (offsets $offsets ms x $seeds seeds, back and forth at $speed mm/s, robot drift $drift mm, period $period s), $jobs at a time" >&2
printf '%s\n' "${cases[@]}" |
  xargs -P "$jobs" -I{} bash -c 'one {} >"$work/r_$(echo {} | tr " " _).json" 2>"$work/r_$(echo {} | tr " " _).err" || echo "{\"failed\": \"{}\"}" >"$work/r_$(echo {} | tr " " _).json"; echo "  done: {}" >&2'
cat "$work"/r_*.json >"$work/all.jsonl"
python3 - "$work/all.jsonl" "$json" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
failed = [r for r in rows if "failed" in r]
ok = [r for r in rows if "failed" not in r]
print(f"{'offset ms':>9} {'seed':>4} {'estimate':>9} {'error ms':>9} {'1-sigma':>8} {'res before':>10} "
      f"{'res after':>9} {'cond':>5} {'pose err est/true mm':>21} {'s':>5}")
for r in sorted(ok, key=lambda r: (r["offset_ms"], r["seed"])):
    pe, pt = r["pose_error_estimated_mm"], r["pose_error_true_mm"]
    pose = f"{pe:.4f} / {pt:.4f}" if pe is not None and pt is not None else "not registered"
    print(f"{r['offset_ms']:>9.1f} {r['seed']:>4} {r['estimate_ms']:>9.4f} {r['error_ms']:>+9.4f} "
          f"{r['sigma_ms']:>8.4f} {r['residual_before_mm']:>10.4f} {r['residual_after_mm']:>9.4f} "
          f"{r['conditioning']:>5.3f} {pose:>21} {r['seconds']:>5.0f}")
for f in failed:
    print(f"FAILED: offset/seed {f['failed']}")
abs_err = [abs(r["error_ms"]) for r in ok]
within = [abs(r["error_ms"]) <= 2 * r["sigma_ms"] for r in ok]
med = statistics.median(abs_err) if abs_err else float("nan")
cov = sum(within) / len(within) if within else 0.0
both = [r for r in ok if r["pose_error_estimated_mm"] is not None and r["pose_error_true_mm"] is not None]
pe = statistics.mean(r["pose_error_estimated_mm"] for r in both) if both else float("nan")
pt = statistics.mean(r["pose_error_true_mm"] for r in both) if both else float("nan")
bars = {
    "median_abs_error_ms": (med, med <= 0.1),
    "coverage_2sigma": (cov, cov >= 0.9),
    "pose_error_ratio": (pe / pt if pt > 0 else float("nan"), both and pe <= 1.1 * pt),
}
print(f"recordings: {len(ok)} measured, {len(failed)} failed")
print(f"median |offset error|: {med:.4f} ms (bar <= 0.1 ms): {'PASS' if bars['median_abs_error_ms'][1] else 'FAIL'}")
print(f"  mean |error| {statistics.mean(abs_err):.4f} ms, max {max(abs_err):.4f} ms, median 1-sigma "
      f"{statistics.median(r['sigma_ms'] for r in ok):.4f} ms (noise "
      f"{statistics.median(r.get('sigma_noise_ms', r['sigma_ms']) for r in ok):.4f} ms, drift "
      f"{statistics.median(r.get('sigma_drift_ms', 0.0) for r in ok):.4f} ms; independent points: "
      f"{statistics.median(r['sigma_independent_ms'] for r in ok):.4f} ms)" if ok else "")
print(f"2-sigma coverage: {100 * cov:.1f} % (bar >= 90 %): {'PASS' if bars['coverage_2sigma'][1] else 'FAIL'}")
print(f"pose error (translation, mean of {len(both)}): {pe:.4f} mm at the estimate, {pt:.4f} mm at the "
      f"true offset, ratio {bars['pose_error_ratio'][0]:.3f} (bar <= 1.10): "
      f"{'PASS' if bars['pose_error_ratio'][1] else 'FAIL'}")
if sys.argv[2]:
    json.dump({"rows": rows, "median_abs_error_ms": med, "coverage_2sigma": cov,
               "pose_error_estimated_mm": pe, "pose_error_true_mm": pt}, open(sys.argv[2], "w"), indent=1)
sys.exit(0 if all(v[1] for v in bars.values()) and not failed else 1)
PY
