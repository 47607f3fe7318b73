"""idisim from Python, as a notebook user would paste it (docs/python.md).

Calibrates the Ricardo E-6 on the shipped (synthetic) traces, simulates the calibrated model at
the nominal point, runs the nominal load-acceptance transient with it and, if matplotlib is
installed, plots the pressure trace and the speed. Every run also writes its files (and its
report.html) into a directory under OUT, as the command line does.

    PYTHONPATH=build/python python3 docs/examples/notebook.py

IDISIM_ROOT is the repository (default: the one this file is in), IDISIM_NOTEBOOK_OUT the output
directory (default: results/notebook). In a notebook, set both variables (or edit ROOT and OUT).
"""
import os

import idisim

ROOT = os.environ.get("IDISIM_ROOT") or os.path.abspath(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
OUT = os.environ.get("IDISIM_NOTEBOOK_OUT", "results/notebook")

# 1. Calibrate (idisim calibrate): the fitted constants, their sigma and the fit per point.
cal = idisim.calibrate(os.path.join(ROOT, "calibration/ricardo-e6/steady.json"),
                       out=os.path.join(OUT, "calibration"))
if cal["exit_code"] != 0:
    raise SystemExit("calibration failed; see " + cal["report_html"])
for p in cal["report"]["parameters"]:
    print("%-40s %10.5g +- %.2g" % (p["name"], p["value"], p["std_error"] or 0.0))
# The IMEP error is taken at the fitted TDC offset; "at the file's TDC" reads the trace on its own
# crank angle, before that offset (a motored trace's IMEP is small, so its relative error is large).
for p in cal["report"]["operating_points"]:
    print("%-12s RMS %.3f bar, IMEP error %+.2f %% (at the file's TDC %+.2f %%)"
          % (p["name"], p["rms_bar"], p["imep_error_pct"], p["imep_error_own_tdc_pct"]))

# 1b. Validate (idisim validate): predict the set with the calibrated model, refitting nothing of
#     the engine or the session (the session's TDC offset comes from the calibration).
val = idisim.validate(cal["calibrated_model"], os.path.join(ROOT, "measurements/ricardo-e6/set.json"),
                      out=os.path.join(OUT, "validation"))
for p in val["validation"]["operating_points"]:
    print("%-12s predicted: RMS %.3f bar, p_max error %+.2f bar" % (p["name"], p["rms_bar"],
                                                                     p["pmax_error_bar"]))

# 2. Simulate the calibrated model (idisim simulate) at full load.
model = idisim.load_model(cal["calibrated_model"])
run = idisim.simulate(model, out=os.path.join(OUT, "simulate"), speed_rpm=1500, fuel_mg=30)
s = run["summary"]
print("calibrated model at 1500 rpm, 30 mg: IMEP %.3f bar, p_max %.1f bar at %.1f deg, CA50 %.1f "
      "deg" % (s["imep_net_bar"], s["pmax_main_bar"], s["pmax_main_deg"], s["ca50_deg"]))

# 3. The nominal load-acceptance transient with the calibrated model (idisim transient).
tr = idisim.transient(os.path.join(ROOT, "models/ricardo-e6/scenarios/nominal.json"),
                      out=os.path.join(OUT, "transient"), model=cal["calibrated_model"])
t = tr["summary"]
print("transient: droop %.2f %%, minimum %.1f rpm at cycle %d, final fuel %.2f mg" %
      (t["speed_droop_pct"], t["min_speed_rpm"], t["min_speed_cycle"], t["final_fuel_mg"]))

# 4. Plots, only where matplotlib is installed.
try:
    import matplotlib
    matplotlib.use("Agg")  # in a notebook, leave this line out to see the figure inline
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib not installed: no figure (the PNG plots of each run are in " + OUT + ")")
else:
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    tc = run["trace"]
    a.plot(tc["theta_deg"], tc["p_main_bar"], label="main chamber")
    a.plot(tc["theta_deg"], tc["p_pre_bar"], "--", label="prechamber")
    a.set(xlim=(-90, 120), xlabel="crank angle [deg]", ylabel="pressure [bar]")
    a.legend()
    cy = tr["cycles"]
    b.plot(cy["cycle"], cy["speed_rpm"], ".-")
    b.set(xlabel="cycle (0 = load change)", ylabel="speed [rpm]")
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "notebook.png"), dpi=80)
    print("figure: " + os.path.join(OUT, "notebook.png"))
