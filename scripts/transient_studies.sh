#!/usr/bin/env bash
# The publication's parametric studies around the nominal transient (spec §7), one sweep each.
# Usage: scripts/transient_studies.sh [MODEL.json] [OUT]   (default: the shipped E-6 model)
# Writes OUT/<study>/<value>/ (summary.json, cycles.csv, transient.png) and OUT/studies.csv.
set -euo pipefail
CALLER=$PWD  # relative paths given on the command line are taken from the caller's directory
from_caller() { case "$1" in /*) printf '%s' "$1" ;; *) printf '%s' "$CALLER/$1" ;; esac; }
cd "$(dirname "$0")/.."
BIN=build/src/idisim
MODEL=models/ricardo-e6/engine.json
if [ -n "${1:-}" ]; then MODEL=$(from_caller "$1"); fi
OUT=results/studies
if [ -n "${2:-}" ]; then OUT=$(from_caller "$2"); fi
SC=models/ricardo-e6/scenarios/nominal.json
mkdir -p "$OUT"
echo "study,value,speed_droop_pct,recovery_period_s,min_speed_rpm,min_speed_cycle,final_speed_rpm,final_fuel_mg,cycles,equilibrium_cycle,stalled,diverged" > "$OUT/studies.csv.tmp"
run() {  # study value --set args...
  local study=$1 value=$2; shift 2
  local dir="$OUT/$study/$value"
  local rc=0
  mkdir -p "$OUT/$study"
  "$BIN" transient "$SC" --model "$MODEL" "$@" --out "$dir" 2>"$dir.log" || rc=$?
  # 3 = diverged: its summary is written (figures null) and the row says so; anything else stops.
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 3 ]; then cat "$dir.log" >&2; exit "$rc"; fi
  rm -f "$dir.log"
  python3 - "$dir/summary.json" "$study" "$value" >> "$OUT/studies.csv.tmp" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
f = lambda k: "" if s[k] is None else f"{s[k]:.6g}"
print(",".join([sys.argv[2], sys.argv[3], f("speed_droop_pct"), f("recovery_period_s"), f("min_speed_rpm"),
                "" if s["min_speed_cycle"] is None else str(s["min_speed_cycle"]), f("final_speed_rpm"),
                f("final_fuel_mg"), str(s["cycles"]),
                "" if s["equilibrium_cycle"] is None else str(s["equilibrium_cycle"]), str(s["stalled"]).lower(),
                str(s["diverged"]).lower()]))
PY
}
for v in 0.45 0.8 1.0; do run final_load "$v" --set /load/final_fraction=$v; done
for v in rigid linear quadratic; do run load_type "$v" --set "/load/type=\"$v\""; done
for v in 0 0.2 1.5; do run schedule_s "$v" --set /load/schedule_s=$v; done
for v in 0 0.5 1.0; do run c_fr "$v" --set /transient/c_fr=$v; done
for v in 0 4 8; do run c_comb "$v" --set /transient/c_fr=1 --set /transient/c_comb=$v; done
for v in 18 21.29 23; do run compression_ratio "$v" --set /geometry/compression_ratio=$v; done
# Not in the publication: the Millington-Hartless coefficients (spec eq. 7) scaled, which moves the
# final fuel (docs/transient.md, "the published windows").
for v in 1 0.75 0.5; do
  run friction_scale "$v" --set /friction/cr_coefficient_bar=$(python3 -c "print(0.123 * $v)") \
    --set /friction/speed_coefficient_bar_per_rpm=$(python3 -c "print(4.774e-4 * $v)")
done
mv "$OUT/studies.csv.tmp" "$OUT/studies.csv"
echo "studies: $OUT/studies.csv" >&2
