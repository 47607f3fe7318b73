#!/usr/bin/env bash
# The main job: set-up, then the E-6 at its nominal points; results in results/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
BIN=build/src/idisim
OUT=${1:-results}
mkdir -p "$OUT"
for point in "motored 0" "load15 4.5" "load100 30"; do
  set -- $point
  "$BIN" simulate models/ricardo-e6/engine.json --speed-rpm 1500 --fuel-mg "$2" --out "$OUT/e6-$1"
done
"$BIN" simulate models/di-example/engine.json --out "$OUT/di-example"
python3 - "$OUT" <<'PY' 2>/dev/null || true
import json, sys, os
out = sys.argv[1]
rows = []
for d in sorted(os.listdir(out)):
    f = os.path.join(out, d, "summary.json")
    if os.path.exists(f):
        s = json.load(open(f))
        rows.append(f"| {d} | {s['fuel_mg']:.1f} | {s['imep_net_bar']:.2f} | {s['pmax_main_bar']:.1f} | {s['cycles_to_converge']} |")
open(os.path.join(out, "SUMMARY.md"), "w").write(
    "| run | fuel mg | IMEP net bar | p_max bar | cycles |\n|---|---|---|---|---|\n" + "\n".join(rows) + "\n")
PY
echo "main job: results in $OUT/ (summary.json, trace.csv, cycle.png per run; SUMMARY.md)" >&2
