#!/usr/bin/env bash
# Maps the governor space of the nominal load acceptance: runs the nominal case over a grid of the
# servo constant B, the servo time D, the sleeve damping f and the flyweight coefficient b_gov, and
# counts the points inside all four published windows (spec section 7 / issue 4): droop 7.8-9.2 %,
# speed minimum at cycle 21-27, equilibrium at cycle 40-60, final fuel 25-29 mg (spec §7: 27 ± 2).
# Usage: scripts/governor_grid.sh [MODEL.json] [OUT] [GRID.json]   (default: the shipped E-6 model;
# relative paths are taken from the current directory, like the other scripts)
# GRID.json (optional, a file or an inline JSON object) replaces the default grid: model pointers
# to lists of values, e.g. '{"/governor/servo_B": [0.43, 0.44], "/governor/servo_D_s": [0.1]}'.
# Two further keys vary the fuel-pump constants: "pump/a_N" (speed coefficient) and "pump/h0_mm"
# (no-delivery rack). With either, each point's pump table is rebuilt from the jerk-pump form of
# physics.md 6.3 on the model's own table axes, m_f = m_max (h - h0)/(h_full - h0) [1 + a_N (N -
# 1500)/1500] clipped at 0, with m_max = /injection/full_load_fuel_mg and h_full the rack at which
# the model's own table delivers m_max at 1500 rpm (12 mm for the E-6; its stop is at 13 mm)
# (a missing one of the two keys takes the shipped table's value: a_N 0.1, h0 1 mm).
# Writes OUT/grid.csv (one row per point, with the window check) and prints the best points.
# About 720 runs, 1.5 min on one core. See docs/transient.md ("the published windows"). The default
# grid (no pump/ keys) is also the study file models/ricardo-e6/studies/governor_grid.json, run by
# `idisim study` on all cores (docs/studies.md); this script remains for the pump/ keys.
# IDISIM_BIN (environment) names another idisim binary (default build/src/idisim).
set -euo pipefail
CALLER=$PWD  # relative paths given on the command line are taken from the caller's directory
from_caller() { case "$1" in /*) printf '%s' "$1" ;; *) printf '%s' "$CALLER/$1" ;; esac; }
cd "$(dirname "$0")/.."
BIN=${IDISIM_BIN:-build/src/idisim}
MODEL=models/ricardo-e6/engine.json
if [ -n "${1:-}" ]; then MODEL=$(from_caller "$1"); fi
OUT=results/governor-grid
if [ -n "${2:-}" ]; then OUT=$(from_caller "$2"); fi
GRID=${3:-}
if [ -n "$GRID" ] && [ -f "$CALLER/$GRID" ]; then GRID=$(from_caller "$GRID"); fi
SC=models/ricardo-e6/scenarios/nominal.json
mkdir -p "$OUT"
python3 - "$BIN" "$SC" "$MODEL" "$OUT" "$GRID" <<'PY'
import csv, itertools, json, os, shutil, subprocess, sys
bin_, sc, model, out, grid_arg = sys.argv[1:6]
grid = {
    "/governor/servo_B": [0.38, 0.40, 0.42, 0.44, 0.46, 0.48, 0.50, 0.52],
    "/governor/servo_D_s": [0.06, 0.08, 0.10, 0.12, 0.14, 0.16],
    "/governor/damping_N_s_m": [300, 450, 600, 700, 800],
    "/governor/centrifugal_b_kg": [0.05, 0.10, 0.20],
}
if grid_arg:
    grid = json.load(open(grid_arg)) if os.path.isfile(grid_arg) else json.loads(grid_arg)
windows = {"speed_droop_pct": (7.8, 9.2), "min_speed_cycle": (21, 27),
           "equilibrium_cycle": (40, 60), "final_fuel_mg": (25.0, 29.0)}
keys = list(grid)
import atexit, tempfile
scratch = tempfile.mkdtemp(prefix=".grid-", dir=out)  # ours alone (runs, pump models); removed at the end
atexit.register(shutil.rmtree, scratch, True)
run_dir = os.path.join(scratch, "run")
pump_keys = [k for k in keys if k.startswith("pump/")]
for k in pump_keys:
    if k not in ("pump/a_N", "pump/h0_mm"):
        sys.exit(f"governor grid: unknown pump key {k} (pump/a_N, pump/h0_mm)")
base_model = json.load(open(model)) if pump_keys else None
def full_load_rack(model):
    # The rack at which the table delivers the full-load fuel at 1500 rpm (linear in the row).
    fp, m_max = model["fuel_pump"], model["injection"]["full_load_fuel_mg"]
    if 1500 not in fp["speed_rpm"]:
        sys.exit("governor grid: the pump table has no 1500 rpm row (needed for pump/ keys)")
    row, racks = fp["fuel_mg"][fp["speed_rpm"].index(1500)], fp["rack_mm"]
    for k in range(len(racks) - 1):
        if row[k] <= m_max <= row[k + 1] and row[k + 1] > row[k]:
            return racks[k] + (m_max - row[k]) / (row[k + 1] - row[k]) * (racks[k + 1] - racks[k])
    sys.exit(f"governor grid: the pump table never delivers the full-load fuel {m_max} mg at 1500 rpm")

for h0 in grid.get("pump/h0_mm", []):  # checked before any run
    h_full = full_load_rack(base_model)
    if not 0 <= h0 < h_full:
        sys.exit(f"governor grid: pump/h0_mm = {h0}: violated constraint 0 <= h0_mm < {h_full:g} "
                 "(the full-load rack of the pump table)")

def pump_model(a_n, h0_mm):
    # The model file with its pump table rebuilt from the jerk form (see the header).
    m = json.loads(json.dumps(base_model))
    fp, m_max = m["fuel_pump"], m["injection"]["full_load_fuel_mg"]
    h_full = full_load_rack(base_model)
    fp["fuel_mg"] = [[max(0.0, m_max * (h - h0_mm) / (h_full - h0_mm) *
                          (1 + a_n * (n - 1500.0) / 1500.0)) for h in fp["rack_mm"]]
                     for n in fp["speed_rpm"]]
    path = os.path.join(scratch, "pump_model.json")
    with open(path, "w") as f:
        json.dump(m, f)
    return path

rows, inside = [], []
points = list(itertools.product(*grid.values()))
for n, vals in enumerate(points, 1):
    point = dict(zip(keys, vals))
    run_model = model
    if pump_keys:
        run_model = pump_model(point.get("pump/a_N", 0.1), point.get("pump/h0_mm", 1.0))
    args = [bin_, "transient", sc, "--model", run_model, "--out", run_dir, "--no-plot"]
    for k, v in point.items():
        if not k.startswith("pump/"):
            args += ["--set", f"{k}={v}"]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode == 3:  # diverged: a result without figures
        print(f"governor grid: point {point} diverged", file=sys.stderr)
        rows.append(list(vals) + [None] * len(windows) + ["diverged", 99, 0])
        shutil.rmtree(run_dir, ignore_errors=True)
        continue
    if done.returncode != 0:  # e.g. a value out of range: report it, keep the grid going
        print(f"governor grid: point {dict(zip(keys, vals))} failed: {done.stderr.strip()}",
              file=sys.stderr)
        rows.append(list(vals) + [None] * len(windows) + ["error", 99, 0])
        continue
    s = json.load(open(os.path.join(run_dir, "summary.json")))
    shutil.rmtree(run_dir)
    got = {k: s[k] for k in windows}
    ok = s["converged"] and all(got[k] is not None and lo <= got[k] <= hi
                                for k, (lo, hi) in windows.items())
    # Worst window violation in units of the window's half-width (<= 1 inside).
    worst = max(abs(got[k] - 0.5 * (lo + hi)) / (0.5 * (hi - lo)) if got[k] is not None else 99
                for k, (lo, hi) in windows.items()) if s["converged"] else 99
    rows.append(list(vals) + [got[k] for k in windows] + [s["stop_reason"], round(worst, 4), int(ok)])
    if ok:
        inside.append(rows[-1])
    if n % 50 == 0:
        print(f"governor grid: {n}/{len(points)}, {len(inside)} inside", file=sys.stderr)
cols = [k.rsplit("/", 1)[-1] for k in keys] + list(windows) + \
       ["stop_reason", "worst_window_ratio", "inside_all_windows"]
tmp = os.path.join(out, "grid.csv.tmp")
with open(tmp, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(cols)
    w.writerows(rows)
os.replace(tmp, os.path.join(out, "grid.csv"))
print(f"governor grid: {len(inside)} of {len(points)} points inside all four windows "
      f"({os.path.join(out, 'grid.csv')})")
best = sorted(rows, key=lambda r: r[-2])[:5]
print("closest points (worst window ratio; <= 1 is inside):")
for r in best:
    print("  " + ", ".join(f"{c} {v:.4g}" if isinstance(v, float) else f"{c} {v}"
                           for c, v in zip(cols, r[:len(keys) + 4])) + f"; ratio {r[-2]}")
PY
