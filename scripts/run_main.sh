#!/usr/bin/env bash
# The main job: set-up, calibrate the E-6 on the shipped traces, export the parameter file, run
# the nominal transient with it, simulate the nominal steady points, and run the studies as study
# files through `idisim study` (docs/studies.md): the publication's single-cylinder studies, the
# four-cylinder faulty-injector study with the calibrated cylinder, and the ensemble of the
# nominal transient over the calibration's covariance. Results in results/.
set -euo pipefail
CALLER=$PWD  # relative paths given on the command line are taken from the caller's directory
from_caller() { case "$1" in /*) printf '%s' "$1" ;; *) printf '%s' "$CALLER/$1" ;; esac; }
cd "$(dirname "$0")/.."
scripts/setup.sh
BIN=build/src/idisim
OUT=results
if [ -n "${1:-}" ]; then OUT=$(from_caller "$1"); fi
mkdir -p "$OUT"
echo "main job: calibrating the E-6 (calibration/ricardo-e6/steady.json, 4-fold cross-validation)" >&2
# A gate that fails (docs/calibration.md, Verdict) exits 3 and stops the job here: no transient runs
# on a failed calibration.
"$BIN" calibrate calibration/ricardo-e6/steady.json --cross-validate 4 --out "$OUT/calibration"
MODEL="$OUT/calibration/calibrated.json"
echo "main job: nominal transient with $MODEL" >&2
"$BIN" transient models/ricardo-e6/scenarios/nominal.json --model "$MODEL" --out "$OUT/transient"
for point in "motored 0" "load15 4.5" "load100 30"; do
  set -- $point
  "$BIN" simulate "$MODEL" --speed-rpm 1500 --fuel-mg "$2" --out "$OUT/e6-$1"
done
echo "main job: the publication's studies (models/ricardo-e6/studies/publication.json)" >&2
"$BIN" study models/ricardo-e6/studies/publication.json --out "$OUT/studies"
echo "main job: four-cylinder faulty-injector study, cylinder constants from $MODEL" >&2
"$BIN" study models/ricardo-e6-4cyl/studies/faulty_injector.json --cylinder-model "$MODEL" \
  --out "$OUT/four-cylinder"
echo "main job: the nominal transient over the calibration's covariance (ensemble)" >&2
"$BIN" study models/ricardo-e6/studies/nominal_ensemble.json --model "$MODEL" --out "$OUT/ensemble"
python3 - "$OUT" <<'PY'
import csv, json, os, sys
out = sys.argv[1]
lines = ["# idisim main job", ""]
cal = os.path.join(out, "calibration", "report.json")
if os.path.exists(cal):
    r = json.load(open(cal))
    tdc = [n for n in r.get("nuisances", []) if n.get("nuisance") == "tdc_offset_deg"]
    lines += ["## Calibration (calibration/ricardo-e6/steady.json)", "",
              f"Status **{r['status']}**" + (" (" + "; ".join(r["failures"]) + ")" if r["failures"] else "") +
              "; " + ", ".join(f"{n['name']} = {n['value']:+.3f} deg" for n in tdc) +
              " (synthetic truth +0.40 deg, one session).", "",
              "As run (the calibrated file as `idisim simulate` runs it: its own gas exchange, only the peg fitted, on the compression; the verdict gates on these):", "",
              "| point | RMS [bar] | IMEP error at own TDC [%] | IMEP error at the session TDC [%] | p_max error [bar] | CA50 error [deg] | IVC pressure: fitted / model's own [bar] |",
              "|---|---|---|---|---|---|---|"]
    f = lambda v, fmt: "n/a" if v is None else format(v, fmt)
    for p in r.get("operating_points", []):
        a = p.get("as_run", p)
        lines.append(f"| {p['name']} | {a['rms_bar']:.3f} | {a['imep_error_own_tdc_pct']:.2f} | {a['imep_error_pct']:.2f} | {a['pmax_error_bar']:.2f} | {f(a['ca50_error_deg'], '+.2f')} | {f(p.get('p_ivc_bar'), '.3f')} / {f(p.get('p_ivc_model_bar'), '.3f')} |")
    lines += ["", "The closed-cycle fit (IVC state and pegging as fitted):", "",
              "| point | RMS [bar] | IMEP error at own TDC [%] | IMEP error at the session TDC [%] | p_max error [bar] |",
              "|---|---|---|---|---|"]
    for p in r.get("operating_points", []):
        lines.append(f"| {p['name']} | {p['rms_bar']:.3f} | {p['imep_error_own_tdc_pct']:.2f} | {p['imep_error_pct']:.2f} | {p['pmax_error_bar']:.2f} |")
    cv = r.get("cross_validation")
    if cv:
        lines += ["", f"Held out ({cv['folds']}-fold cross-validation: each fired point predicted as run by a fit without it, only its peg refitted):", "",
                  "| point | RMS [bar] | IMEP error at own TDC [%] | IMEP error at the session TDC [%] | p_max error [bar] | CA50 error [deg] |", "|---|---|---|---|---|---|"]
        f = lambda v, fmt: "n/a" if v is None else format(v, fmt)
        for p in cv["points"]:
            lines.append(f"| {p['name']} | {f(p['rms_bar'], '.3f')} | {f(p['imep_error_own_tdc_pct'], '.2f')} | {f(p['imep_error_pct'], '.2f')} | {f(p['pmax_error_bar'], '.2f')} | {f(p['ca50_error_deg'], '+.2f')} |")
    lines.append("")
t = json.load(open(os.path.join(out, "transient", "summary.json")))
num = lambda v, fmt: "n/a" if v is None else format(v, fmt)
lines += ["## Nominal transient", "",
          f"- model: {t['provenance']['model_file']}",
          f"- speed droop {num(t['speed_droop_pct'], '.2f')} %, minimum {num(t['min_speed_rpm'], '.1f')} rpm at cycle {t['min_speed_cycle']}",
          ("- recovery period " + (f"{t['recovery_period_s']:.2f} s" if t['recovery_period_s'] is not None else "n/a (no equilibrium)") +
           f", final speed {num(t['final_speed_rpm'], '.1f')} rpm, final fuel {num(t['final_fuel_mg'], '.2f')} mg"),
          (f"- equilibrium (spec section 6 stop test met for good) at cycle {t['equilibrium_cycle']}, {t['equilibrium_time_s']:.2f} s"
           if t['equilibrium_cycle'] is not None else "- no equilibrium"),
          f"- {t['cycles']} cycles simulated, {t['stop_reason']}, real-time factor {t['timing']['real_time_factor']:.1f}"]
iso = t["iso8528_5"]
if iso["graded"]:
    g1 = iso["classes"][0]
    lines.append(f"- ISO 8528-5 class {iso['class']}: dip {num(iso['frequency_dip_pct'], '.2f')} %, steady-state change "
                 f"{num(iso['steady_state_change_pct'], '.2f')} %, recovery into the G1 band {num(g1['recovery_time_s'], '.2f')} s "
                 "(limits and definition: summary.json /iso8528_5, docs/transient.md)")
else:
    lines.append(f"- ISO 8528-5: not graded ({iso['reason']})")
lines.append("")
# Against the published behaviour of the nominal case (spec section 7, windows of issue 4).
rows = [r for r in csv.DictReader(open(os.path.join(out, "transient", "cycles.csv"))) if int(r["cycle"]) >= 1]
fuel_peak = max(rows, key=lambda r: float(r["fuel_mg"]))["cycle"] if rows else "-"
lags = rows and int(fuel_peak) > t["min_speed_cycle"]
def row(name, published, lo, hi, v, fmt):
    ok = v is not None and lo <= v <= hi
    return f"| {name} | {published} | {'-' if v is None else format(v, fmt)} | {'inside' if ok else '**outside**'} |"
lines += ["| figure | published (window) | idisim | |", "|---|---|---|---|",
          row("speed droop [%]", "8.5 ± 0.7", 7.8, 9.2, t["speed_droop_pct"], ".2f"),
          row("cycle of the speed minimum", "23-25 ± 2", 21, 27, t["min_speed_cycle"], "d"),
          row("equilibrium cycle", "≈ 50 ± 10", 40, 60, t["equilibrium_cycle"], "d"),
          row("final fuel [mg]", "27 ± 2", 25.0, 29.0, t["final_fuel_mg"], ".2f"),
          f"| fuel lags speed | yes | fuel peak at cycle {fuel_peak}, speed minimum at cycle {t['min_speed_cycle']} | {'inside' if lags else '**outside**'} |",
          "", "Why the engine sits at the edge of these windows (Millington-Hartless friction): docs/transient.md.", "",
          "## Steady points", "", "| run | fuel mg | IMEP net bar | p_max bar | cycles |", "|---|---|---|---|---|"]
for d in sorted(os.listdir(out)):
    f = os.path.join(out, d, "summary.json")
    if d.startswith("e6-") and os.path.exists(f):
        s = json.load(open(f))
        lines.append(f"| {d} | {s['fuel_mg']:.1f} | {s['imep_net_bar']:.2f} | {s['pmax_main_bar']:.1f} | {s['cycles_to_converge']} |")
f = lambda v, fmt: "-" if v in (None, "") else format(float(v), fmt)
st = os.path.join(out, "studies", "results.csv")
if os.path.exists(st):
    lines += ["", "## Parametric studies (models/ricardo-e6/studies/publication.json, E-6 model as shipped)", "",
              "| study | value | droop [%] | recovery [s] | min rpm (cycle) | final fuel [mg] | equilibrium cycle | result |",
              "|---|---|---|---|---|---|---|---|"]
    for r in csv.DictReader(open(st)):
        lines.append(f"| {r['design']} | {r['run']} | {f(r['speed_droop_pct'], '.2f')} | {f(r['recovery_period_s'], '.2f')} | "
                     f"{f(r['min_speed_rpm'], '.0f')} ({r['min_speed_cycle'] or '-'}) | {f(r['final_fuel_mg'], '.1f')} | "
                     f"{r['equilibrium_cycle'] or '-'} | {r['stop_reason'] or r['run_status']} |")
    lines += ["", "Plots: studies/plots/<study>_overlay.png (speed and fuel per cycle) and studies/plots/<study>_kpi.png (droop and recovery period against the parameter)."]
fc = os.path.join(out, "four-cylinder", "results.csv")
if os.path.exists(fc):
    lines += ["", "## Four-cylinder engine: faulty injector on cylinder 3 (models/ricardo-e6-4cyl, cylinder constants from the main job's model)", "",
              "| run | cyl 3 SOI [deg BTDC] | load | droop [%] | final speed [rpm] | total fuel [mg] | cyl 3 bmep [bar] | result |",
              "|---|---|---|---|---|---|---|---|"]
    for r in csv.DictReader(open(fc)):
        scp = " (single-cylinder philosophy)" if r.get("single_cylinder_philosophy") == "true" else ""
        lines.append(f"| {r['design']}/{r['run']}{scp} | {float(r['/cylinders/2/static_injection_deg_btdc']):g} | "
                     f"{r['/load/type']} {100 * float(r['/load/final_fraction']):.0f} % | "
                     f"{f(r['speed_droop_pct'], '.2f')} | {f(r['final_speed_rpm'], '.0f')} | {f(r['final_total_fuel_mg'], '.1f')} | "
                     f"{f(r['cyl3_final_bmep_bar'], '.2f')} | {r['stop_reason'] or r['run_status']} |")
    lines += ["", "Plots: four-cylinder/plots/soi_80_linear_overlay.png and four-cylinder/runs/<study>/<run>/transient.png."]
ens = os.path.join(out, "ensemble", "ensembles", "calibration.json")
if os.path.exists(ens):
    e = json.load(open(ens))
    lines += ["", f"## The nominal transient with the calibration's uncertainty ({e['samples']} draws, seed {e['seed']})", "",
              "Drawn: " + ", ".join(f"{p['name']} = {p['value']:.6g} ± {p['sigma']:.3g}" for p in e["parameters"]) +
              f" (multivariate normal with the covariance of {e['from']}).", "",
              "| figure | nominal | mean ± σ (draws) | 5 / 50 / 95 % (draws) | σ linearised (J Σ Jᵀ) |", "|---|---|---|---|---|"]
    names = {"speed_droop_pct": "speed droop [%]", "recovery_period_s": "recovery period [s]",
             "min_speed_cycle": "cycle of the speed minimum", "final_fuel_mg": "final fuel [mg]",
             "equilibrium_cycle": "equilibrium cycle"}
    for k in e["kpis"]:
        if k["kpi"] not in names:
            continue
        m, l = k["monte_carlo"], k.get("linearised", {})
        lines.append(f"| {names[k['kpi']]} | {f(k['nominal'], '.4g')} | {f(m['mean'], '.4g')} ± {f(m['std'], '.2g')} | "
                     f"{f(m['q05'], '.4g')} / {f(m['q50'], '.4g')} / {f(m['q95'], '.4g')} | {f(l.get('std'), '.2g')} |")
    lines += ["", "Band: ensemble/plots/calibration_band.png; every KPI: ensemble/ensembles/calibration_kpis.csv."]
tmp = os.path.join(out, "SUMMARY.md.tmp")
open(tmp, "w").write("\n".join(lines) + "\n")
os.replace(tmp, os.path.join(out, "SUMMARY.md"))
PY
echo "main job: done; see $OUT/SUMMARY.md, $OUT/transient/transient.png" >&2
