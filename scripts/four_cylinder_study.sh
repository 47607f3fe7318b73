#!/usr/bin/env bash
# The four-cylinder faulty-injector study (spec §5, §7): cylinder 3's static injection timing
# 38° (nominal) / 10° BTDC / 5° ATDC, load 15 -> 80 % linear and 15 -> 100 % rigid and linear,
# plus the single-cylinder philosophy for comparison. Runs the shipped scenarios of
# models/ricardo-e6-4cyl/scenarios/ and the remaining combinations with --set.
# Usage: scripts/four_cylinder_study.sh [OUT] [CYLINDER_MODEL.json]
#   OUT defaults to results/four-cylinder; CYLINDER_MODEL (e.g. a calibrated single-cylinder file)
#   supplies the cylinder constants through `idisim transient --cylinder-model`.
# Writes OUT/<run>/ (summary.json, cycles.csv, transient.png), OUT/four_cylinder.csv and
# OUT/faulty_injector.png.
set -euo pipefail
CALLER=$PWD  # relative paths given on the command line are taken from the caller's directory
from_caller() { case "$1" in /*) printf '%s' "$1" ;; *) printf '%s' "$CALLER/$1" ;; esac; }
cd "$(dirname "$0")/.."
BIN=build/src/idisim
OUT=results/four-cylinder
if [ -n "${1:-}" ]; then OUT=$(from_caller "$1"); fi
SC=models/ricardo-e6-4cyl/scenarios
CYL=()
if [ -n "${2:-}" ]; then CYL=(--cylinder-model "$(from_caller "$2")"); fi
mkdir -p "$OUT"
run() {  # name scenario --set args...
  local name=$1 scenario=$2; shift 2
  echo "four-cylinder study: $name" >&2
  "$BIN" transient "$SC/$scenario" ${CYL[@]+"${CYL[@]}"} "$@" --out "$OUT/$name" 2>"$OUT/$name.log" ||
    { cat "$OUT/$name.log" >&2; exit 1; }
}
run nominal nominal.json
run healthy_80_linear healthy_80_linear.json
run faulty_10btdc_80_linear faulty_10btdc_80_linear.json
run faulty_5atdc_80_linear faulty_5atdc_80_linear.json
run faulty_10btdc_100_rigid faulty_10btdc_100_rigid.json
run faulty_10btdc_100_linear faulty_10btdc_100_linear.json
run healthy_100_rigid nominal.json --set '/load/type="rigid"' --set /max_time_s=20
run faulty_5atdc_100_rigid faulty_10btdc_100_rigid.json --set /cylinders/2/static_injection_deg_btdc=-5
run faulty_5atdc_100_linear faulty_10btdc_100_linear.json --set /cylinders/2/static_injection_deg_btdc=-5
run healthy_80_linear_scp healthy_80_linear.json --set /multi_cylinder/single_cylinder_philosophy=true
run faulty_10btdc_80_linear_scp faulty_10btdc_80_linear.json --set /multi_cylinder/single_cylinder_philosophy=true
python3 - "$OUT" <<'PY'
import json, os, sys
out = sys.argv[1]
names = ["nominal", "healthy_80_linear", "faulty_10btdc_80_linear", "faulty_5atdc_80_linear",
         "healthy_100_rigid", "faulty_10btdc_100_rigid", "faulty_5atdc_100_rigid",
         "faulty_10btdc_100_linear", "faulty_5atdc_100_linear", "healthy_80_linear_scp",
         "faulty_10btdc_80_linear_scp"]
cols = ["run", "cyl3_soi_deg_btdc", "load_type", "final_load_target_pct", "single_cylinder_philosophy",
        "speed_droop_pct", "recovery_period_s", "min_speed_rpm", "final_speed_rpm", "final_load_pct",
        "final_total_fuel_mg", "stop_reason", "stalled", "cycles", "equilibrium_cycle", "real_time_factor"] + \
       [f"cyl{i}_final_bmep_bar" for i in range(1, 5)] + ["cyl3_final_brake_efficiency"]
rows = [",".join(cols)]
g = lambda v: "" if v is None else (f"{v:.6g}" if isinstance(v, float) else str(v).lower() if isinstance(v, bool) else str(v))
for n in names:
    s = json.load(open(os.path.join(out, n, "summary.json")))
    d = s["scenario_document"]
    c = s["cylinders"]
    rows.append(",".join(g(x) for x in [n, c[2]["static_injection_deg_btdc"], d["load"]["type"],
        100 * d["load"]["final_fraction"], s["single_cylinder_philosophy"], s["speed_droop_pct"],
        s["recovery_period_s"], s["min_speed_rpm"], s["final_speed_rpm"], s["final_load_pct"],
        s["final_total_fuel_mg"], s["stop_reason"], s["stalled"], s["cycles"], s["equilibrium_cycle"],
        s["real_time_factor"]] +
        [k.get("final_bmep_bar") for k in c] + [c[2].get("final_brake_efficiency")]))
tmp = os.path.join(out, "four_cylinder.csv.tmp")
open(tmp, "w").write("\n".join(rows) + "\n")
os.replace(tmp, os.path.join(out, "four_cylinder.csv"))
PY
if command -v gnuplot >/dev/null; then
  (cd "$OUT" && gnuplot <<'GP'
set datafile separator ','
set terminal pngcairo size 1200,900 noenhanced
set output 'faulty_injector.png'
set multiplot layout 2,2 title 'four-cylinder E-6, 15 -> 80 % linear load: cylinder 3 static injection timing'
set grid
set key bottom left
set xlabel 'cycle (0 = load change)'
set ylabel 'speed [rpm]'
plot 'healthy_80_linear/cycles.csv' using 1:3 with lines lw 2 title 'all at 38 deg BTDC', \
     'faulty_10btdc_80_linear/cycles.csv' using 1:3 with lines lw 2 title 'cyl 3 at 10 deg BTDC', \
     'faulty_5atdc_80_linear/cycles.csv' using 1:3 with lines lw 2 title 'cyl 3 at 5 deg ATDC', \
     'healthy_80_linear_scp/cycles.csv' using 1:3 with lines lw 1 dt 2 title 'all at 38, single-cylinder philosophy'
set ylabel 'total fuel, all cylinders [mg/cycle]'
plot 'healthy_80_linear/cycles.csv' using 1:19 with lines lw 2 title 'all at 38 deg BTDC', \
     'faulty_10btdc_80_linear/cycles.csv' using 1:19 with lines lw 2 title 'cyl 3 at 10 deg BTDC', \
     'faulty_5atdc_80_linear/cycles.csv' using 1:19 with lines lw 2 title 'cyl 3 at 5 deg ATDC'
set key top right
set ylabel 'bmep per cylinder, cyl 3 at 10 deg BTDC [bar]'
plot for [i=1:4] 'faulty_10btdc_80_linear/cycles.csv' using 1:(column(23+5*(i-1))) with lines lw (i==3?3:1) title sprintf('cyl %d', i)
set ylabel 'p_max per cylinder, cyl 3 at 10 deg BTDC [bar]'
plot for [i=1:4] 'faulty_10btdc_80_linear/cycles.csv' using 1:(column(25+5*(i-1))) with lines lw (i==3?3:1) title sprintf('cyl %d', i)
unset multiplot
GP
  ) || echo "four-cylinder study: comparison plot skipped (gnuplot failed)" >&2
fi
echo "four-cylinder study: $OUT/four_cylinder.csv, $OUT/faulty_injector.png" >&2
