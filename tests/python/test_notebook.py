"""The worked example docs/examples/notebook.py runs as a user would run it (docs/python.md):
calibrate, simulate the calibrated model, the transient with it, and the figure when matplotlib
is installed."""
import json
import os
import subprocess
import sys

import idisim

ROOT = os.environ.get("IDISIM_SOURCE_DIR", os.getcwd())


def test_notebook_example(tmp_path):
    out = tmp_path / "nb"
    # The module this test imported, for the example's own process (which runs elsewhere).
    path = os.pathsep.join([os.path.dirname(os.path.abspath(idisim.__file__))] +
                           [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
    env = dict(os.environ, IDISIM_NOTEBOOK_OUT=str(out), IDISIM_ROOT=ROOT, PYTHONPATH=path)
    r = subprocess.run([sys.executable, os.path.join(ROOT, "docs/examples/notebook.py")],
                       capture_output=True, text=True, env=env, cwd=str(tmp_path), timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "calibrated model at 1500 rpm, 30 mg: IMEP" in r.stdout
    assert "transient: droop" in r.stdout
    for f in ["calibration/calibrated.json", "calibration/report.html", "simulate/summary.json",
              "simulate/report.html", "transient/cycles.csv", "transient/report.html"]:
        assert (out / f).is_file(), f
    # The transient ran with the calibrated model.
    with open(out / "transient" / "summary.json") as f:
        prov = json.load(f)["provenance"]
    assert prov["model_file"] == str(out / "calibration" / "calibrated.json")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "matplotlib not installed" in r.stdout
    else:
        assert (out / "notebook.png").is_file()
