#!/usr/bin/env bash
# Recovery rates of `idisim diagnose` on synthetic signals (docs/validation.md, "Faulty cylinder
# from the crank speed"): for each case and seed, `idisim synthesize-speed` makes the signal of the
# four-cylinder E-6 with the fault (60-2 wheel, one cycle, 0.05 % speed noise, 1500 rpm, 25.4 mg:
# 80 % of the healthy full-load torque) and `idisim diagnose` fits it from 24 mg and no fault.
# Usage: scripts/diagnose_rates.sh [OUT] [SEEDS] [JOBS] (SUMMARY_ONLY=1: only the table of what
# OUT holds; ONLY="case ...", FROM=N: some cases, seeds N..SEEDS). A benchmark, not a test.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/idisim-diagnose-rates}
seeds=${2:-100}
jobs=${3:-2}
bin=${IDISIM_BIN:-build/src/idisim}
model=models/ricardo-e6-4cyl/engine.json
inertia=${INERTIA:-0.8}
mkdir -p "$out"
cases="healthy: 10btdc:/cylinders/2/static_injection_deg_btdc=10 5atdc:/cylinders/2/static_injection_deg_btdc=-5 retard5:/cylinders/2/static_injection_deg_btdc=33 retard3:/cylinders/2/static_injection_deg_btdc=35 fuel90:/cylinders/2/fuel_delivery_factor=0.9"
jobsfile=$(mktemp "$out/jobs.XXXXXX")
trap 'rm -f "$jobsfile"' EXIT
: > "$jobsfile"
for c in $cases; do
  # ONLY="retard5 fuel90": those cases; FROM=N: seeds N..SEEDS (to continue a run)
  if [ -n "${ONLY:-}" ] && [[ " $ONLY " != *" ${c%%:*} "* ]]; then continue; fi
  for s in $(seq "${FROM:-1}" "$seeds"); do echo "$c $s" >> "$jobsfile"; done
done
run_one() {
  local name=${1%%:*} set=${1#*:} seed=$2 d="$out/${1%%:*}/$2"
  mkdir -p "$d"
  local sets=()
  [ -n "$set" ] && sets=(--set "$set")
  "$bin" synthesize-speed "$model" --inertia-kg-m2 "$inertia" --speed-rpm 1500 --fuel-mg 25.4 \
    "${sets[@]}" --speed-noise-pct 0.05 --seed "$seed" --out "$d/signal.csv" 2>/dev/null
  "$bin" diagnose "$model" "$d/signal.csv" --inertia-kg-m2 "$inertia" --fuel-mg 24 --no-plot \
    --out "$d/diag" 2>/dev/null || true
}
export -f run_one
export out bin model inertia
start=$(date +%s)
if [ -z "${SUMMARY_ONLY:-}" ]; then  # SUMMARY_ONLY=1: the table of the diagnoses OUT holds
  xargs -P "$jobs" -L 1 bash -c 'run_one "$0" "$1"' < "$jobsfile"
  echo "wall $(( $(date +%s) - start )) s for $(wc -l < "$jobsfile") diagnoses on $jobs jobs" >&2
fi
/usr/bin/python3 - "$out" "$seeds" <<'PY'
import json, os, sys, statistics
out, seeds = sys.argv[1], int(sys.argv[2])
truth = {"healthy": None, "10btdc": 28.0, "5atdc": 43.0, "retard5": 5.0, "retard3": 3.0, "fuel90": None}
label = {"healthy": "no fault", "10btdc": "cyl. 3 at 10° BTDC (28° retard)",
         "5atdc": "cyl. 3 at 5° ATDC (43° retard: does not fire)", "retard5": "cyl. 3 retarded 5°",
         "retard3": "cyl. 3 retarded 3°", "fuel90": "cyl. 3 delivers 10 % less"}
print("| case | cyl. 3 identified | another flagged | cyl. 3 timing from the file [°]: median (5–95 %) | within 1.5° | 2σ covers | against the median cylinder [°] | 2σ covers | wall [s] median |")
print("|---|---|---|---|---|---|---|---|---|")
for case, t in truth.items():
    rows = []
    for s in range(1, seeds + 1):
        p = os.path.join(out, case, str(s), "diag", "diagnosis.json")
        if os.path.exists(p):
            rows.append(json.load(open(p)))
    n = len(rows)
    if n == 0:
        continue
    c3 = [r["cylinders"][2] for r in rows]
    hit = sum(1 for r in rows if r["faulty_cylinder"] == 3)
    other = sum(1 for r in rows if any(c["flagged"] and c["cylinder"] != 3 for c in r["cylinders"]))
    def band(key):
        v = sorted(c[key] for c in c3)
        return f"{statistics.median(v):+.2f} ({v[int(0.05 * n)]:+.2f} … {v[min(n - 1, int(0.95 * n))]:+.2f})"
    def frac(ok):
        return f"{sum(1 for c in c3 if ok(c))}/{n}"
    if t is not None and case != "5atdc":
        within = frac(lambda c: abs(c["timing_offset_deg"] - t) <= 1.5)
        cover = frac(lambda c: abs(c["timing_offset_deg"] - t) <= 2 * c["timing_sigma_deg"])
        rcover = frac(lambda c: abs(c["timing_relative_deg"] - t) <= 2 * c["timing_relative_sigma_deg"])
    else:
        within = cover = rcover = "–"
    found = f"{hit}/{n}" if case != "healthy" else f"false alarm {sum(1 for r in rows if r['faulty_cylinder'])}/{n}"
    wall = statistics.median(r["timing"]["wall_s"] for r in rows)
    print(f"| {label[case]} | {found} | {other}/{n} | {band('timing_offset_deg')} | {within} | {cover} | {band('timing_relative_deg')} | {rcover} | {wall:.1f} |")
PY
