"""pytest of the Python module idisim (docs/python.md; registered in ctest, docs/testing.md).

ctest runs it from the repository root with PYTHONPATH naming the built module and IDISIM_BINARY
the built command line (for the comparisons with the CLI).
"""
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import idisim

ROOT = os.environ.get("IDISIM_SOURCE_DIR", os.getcwd())
BINARY = os.environ.get("IDISIM_BINARY", idisim.executable())
E6 = os.path.join(ROOT, "models/ricardo-e6/engine.json")
NOMINAL = os.path.join(ROOT, "models/ricardo-e6/scenarios/nominal.json")
LOAD100 = os.path.join(ROOT, "measurements/ricardo-e6/load100.set.json")
TIMING = {"timing"}


def cli(*args):
    return subprocess.run([BINARY] + [str(a) for a in args], capture_output=True, text=True)


def without_timing(d):
    return {k: v for k, v in d.items() if k not in TIMING}


def test_module_identity():
    assert idisim.__version__
    assert idisim.git_revision
    assert issubclass(idisim.ConfigError, idisim.Error)
    assert issubclass(idisim.DataError, idisim.Error)
    assert issubclass(idisim.Error, Exception)
    assert os.access(idisim.executable(), os.X_OK)


def test_load_model_applies_overrides_as_the_cli_set():
    m = idisim.load_model(E6, {"/geometry/compression_ratio": 18.5,
                               "/combustion/prechamber/K1": 0.02})
    assert m.name
    assert m.has_prechamber
    assert m.overrides == ["/geometry/compression_ratio=18.5", "/combustion/prechamber/K1=0.02"]
    d = m.to_dict()
    assert d["geometry"]["compression_ratio"] == 18.5
    assert d["combustion"]["prechamber"]["K1"] == 0.02
    # A str value is passed as typed after '=' on the command line.
    assert idisim.load_model(E6, {"/geometry/compression_ratio": "19"}).to_dict()[
        "geometry"]["compression_ratio"] == 19


@pytest.mark.parametrize("ptr,value", [("/geometry/compression_ratio", -3),
                                       ("/geometry/compresion_ratio", 18),
                                       ("/geometry/compression_ratio", "true")])
def test_bad_override_raises_the_cli_message(tmp_path, ptr, value):
    with pytest.raises(idisim.ConfigError) as e:
        idisim.load_model(E6, {ptr: value})
    msg = str(e.value)
    assert ptr in msg and ("violated constraint" in msg or "no such key" in msg.lower()
                           or "expects a number" in msg)
    r = cli("simulate", E6, "--set", "%s=%s" % (ptr, json.dumps(value) if not isinstance(
        value, str) else value), "--out", tmp_path / "cli")
    assert r.returncode == 2
    assert "idisim: error: " + msg in r.stderr
    # The same error from simulate, and nothing written.
    with pytest.raises(idisim.Error) as e2:
        idisim.simulate(E6, tmp_path / "py", overrides={ptr: value})
    assert str(e2.value) == msg
    assert not (tmp_path / "py").exists()


def test_override_keys_must_be_pointers():
    with pytest.raises(TypeError):
        idisim.load_model(E6, {1: 2})


def test_missing_file_is_an_error(tmp_path):
    with pytest.raises(idisim.Error) as e:
        idisim.simulate(tmp_path / "nope.json", tmp_path / "out")
    assert "nope.json" in str(e.value)


def test_simulate_returns_what_the_cli_writes(tmp_path):
    m = idisim.load_model(E6, {"/combustion/prechamber/K1": 0.02})
    r = idisim.simulate(m, tmp_path / "py", speed_rpm=1500, fuel_mg=20)
    assert r["exit_code"] == 0
    s = r["summary"]
    assert s["status"] == "converged" and s["speed_rpm"] == 1500 and s["fuel_mg"] == 20
    with open(tmp_path / "py" / "summary.json") as f:
        assert without_timing(json.load(f)) == without_timing(s)
    t = r["trace"]
    assert isinstance(t["theta_deg"], np.ndarray) and t["theta_deg"].dtype == np.float64
    assert len(t["theta_deg"]) == len(t["p_main_bar"]) > 100
    assert np.all(np.diff(t["theta_deg"]) > 0)
    assert abs(t["p_main_bar"].max() - s["pmax_main_bar"]) < 0.02 * s["pmax_main_bar"]
    csv = np.genfromtxt(tmp_path / "py" / "trace.csv", delimiter=",", names=True)
    assert np.allclose(csv["p_main_bar"], t["p_main_bar"], rtol=1e-8)
    assert os.path.isfile(r["report_html"])
    # The command line with the same inputs writes the same trace and summary.
    c = cli("simulate", E6, "--set", "/combustion/prechamber/K1=0.02", "--speed-rpm", 1500,
            "--fuel-mg", 20, "--out", tmp_path / "cli")
    assert c.returncode == 0, c.stderr
    assert (tmp_path / "cli" / "trace.csv").read_bytes() == (tmp_path / "py" / "trace.csv").read_bytes()
    with open(tmp_path / "cli" / "summary.json") as f:
        assert without_timing(json.load(f)) == without_timing(s)


def test_a_later_intake_closing_traps_less_charge(tmp_path):
    # The effective valve-timing offset (issue 24) through Python's overrides, as the CLI's --set.
    trapped = []
    for offset in (0.0, 8.0):
        r = idisim.simulate(E6, tmp_path / f"o{offset}", speed_rpm=1500, fuel_mg=20,
                            overrides={"/valves/intake/timing_offset_deg": offset})
        assert r["exit_code"] == 0
        trapped.append(r["summary"]["trapped_mass_mg"])
    assert trapped[1] < trapped[0]
    with pytest.raises(idisim.ConfigError, match="/valves/intake/timing_offset_deg"):
        idisim.load_model(E6, {"/valves/intake/timing_offset_deg": 45})


def test_runs_in_memory_without_an_output_directory():
    # out=None: the results come back, no directory is left behind (a private one is removed).
    import glob
    import tempfile
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "idisim-py-*")))
    r = idisim.simulate(E6, speed_rpm=1500, fuel_mg=20, quiet=True)
    assert r["exit_code"] == 0 and r["out"] is None and r["report_html"] is None
    assert r["summary"]["status"] == "converged" and len(r["trace"]["theta_deg"]) > 100
    a = idisim.analyze(LOAD100, E6, quiet=True)
    assert a["exit_code"] == 0 and a["summary"]["points"][0]["mean_cycle"]["imep_net_bar"] > 1
    # A calibration and a study in memory too: the calibrated model comes back as a dict.
    c = idisim.calibrate(os.path.join(ROOT, "calibration/ricardo-e6/steady.json"),
                         overrides={"/solver/max_iterations": 3}, allow_failed=True, quiet=True)
    assert c["out"] is None and c["calibrated_model"] is None
    assert c["calibrated"]["geometry"]["bore_mm"] > 0
    assert c["report"]["operating_points"]
    s = idisim.study(os.path.join(ROOT, "models/ricardo-e6/studies/publication.json"), jobs=2,
                     max_runs=100)
    assert s["out"] is None and s["exit_code"] in (0, 3)
    assert len(s["results"]["run"]) == s["study"]["runs"]
    assert set(glob.glob(os.path.join(tempfile.gettempdir(), "idisim-py-*"))) == before


def test_quiet_silences_stderr(tmp_path):
    code = ("import idisim, sys\n"
            "idisim.simulate(sys.argv[1], speed_rpm=1500, fuel_mg=20, quiet=sys.argv[2] == '1')\n")
    for quiet, expect_output in (("1", False), ("0", True)):
        p = subprocess.run([sys.executable, "-c", code, E6, quiet], capture_output=True, text=True,
                           timeout=60)
        assert p.returncode == 0, p.stderr
        assert bool(p.stderr.strip()) == expect_output, p.stderr


def test_simulate_flag_and_set_of_the_same_value_are_refused(tmp_path):
    with pytest.raises(idisim.ConfigError, match="both set /operating_point/fuel_mg"):
        idisim.simulate(E6, tmp_path / "o", fuel_mg=10, overrides={"/operating_point/fuel_mg": 12})


def test_the_gil_is_released_during_a_run(tmp_path):
    ticks = 0
    done = threading.Event()
    span = []

    def run():
        try:
            t0 = time.perf_counter()
            idisim.transient(NOMINAL, tmp_path / "gil", plot=False)
            span.append(time.perf_counter() - t0)
        finally:
            done.set()

    th = threading.Thread(target=run)
    th.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.005)
    th.join()
    # The main thread ticked all along the run (with the GIL held it would tick once or twice).
    assert span and ticks > max(5, 0.25 * span[0] / 0.005), (ticks, span)


def test_two_threads_in_a_fresh_process_do_not_deadlock(tmp_path):
    # numpy's C API is initialised at import: two threads whose first calls convert results to
    # arrays at the same time used to deadlock (issue 30 item 5, 5 of 5 tries).
    code = ("import idisim, sys, threading\n"
            "res = []\n"
            "def run(k):\n"
            "    r = idisim.simulate(sys.argv[1], sys.argv[2] + '/t' + str(k), plot=False)\n"
            "    res.append((r['exit_code'], len(r['trace']['theta_deg'])))\n"
            "ts = [threading.Thread(target=run, args=(k,)) for k in range(2)]\n"
            "[t.start() for t in ts]\n"
            "[t.join() for t in ts]\n"
            "import json; print(json.dumps(sorted(res)))\n")
    for attempt in range(3):
        p = subprocess.run([sys.executable, "-c", code, E6, str(tmp_path / str(attempt))],
                           capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr
        codes = json.loads(p.stdout.strip())
        assert [c for c, _ in codes] == [0, 0] and all(n > 100 for _, n in codes)


def test_ctrl_c_still_works_after_a_run(tmp_path):
    # A run's output stage catches SIGINT to remove itself; afterwards Python's handler is back.
    code = ("import idisim, os, signal, sys\n"
            "idisim.simulate(sys.argv[1], sys.argv[2], plot=False)\n"
            "try:\n"
            "    os.kill(os.getpid(), signal.SIGINT)\n"
            "    import time; time.sleep(1)\n"
            "    print('no KeyboardInterrupt')\n"
            "except KeyboardInterrupt:\n"
            "    print('KeyboardInterrupt')\n")
    r = subprocess.run([sys.executable, "-c", code, E6, str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "KeyboardInterrupt"


def test_transient_returns_the_cycle_table(tmp_path):
    r = idisim.transient(NOMINAL, tmp_path / "tr", plot=False,
                         overrides={"/max_time_s": 1.0})
    assert r["exit_code"] == 0
    s = r["summary"]
    c = r["cycles"]
    assert len(c["cycle"]) >= s["cycles"] > 5  # the settle cycles come first
    assert np.all(np.diff(c["cycle"]) == 1)
    assert c["speed_rpm"].min() == pytest.approx(s["min_speed_rpm"], rel=1e-6)
    assert r["per_degree"] is None
    assert os.path.isfile(tmp_path / "tr" / "report.html")
    assert not os.path.exists(tmp_path / "tr" / "transient.png")


def test_transient_bad_scenario_value_names_the_pointer(tmp_path):
    with pytest.raises(idisim.ConfigError) as e:
        idisim.transient(NOMINAL, tmp_path / "tr", overrides={"/inertia_kg_m2": -1})
    assert "/inertia_kg_m2" in str(e.value) and "nominal.json" in str(e.value)
    assert not (tmp_path / "tr").exists()


def test_load_measurements():
    s = idisim.load_measurements(LOAD100)
    assert s["points"]
    p = s["points"][0]
    assert p["speed_rpm"] == pytest.approx(1500)
    assert len(p["theta_deg"]) == len(p["p_main_bar"]) > 100
    assert p["p_main_bar"].max() > 20
    assert all(os.path.isfile(f) for f in p["source_files"])


def test_load_measurements_bad_override():
    with pytest.raises(idisim.Error) as e:
        idisim.load_measurements(LOAD100, {"/no_such_key": 1})
    assert "/no_such_key" in str(e.value)


def test_validate_predicts_with_the_session_tdc_of_the_calibration(tmp_path):
    cal = idisim.calibrate(os.path.join(ROOT, "calibration/ricardo-e6/steady.json"),
                           out=tmp_path / "cal", plot=False)
    assert cal["exit_code"] == 0
    v = idisim.validate(cal["calibrated_model"], os.path.join(ROOT, "measurements/ricardo-e6/set.json"),
                        tmp_path / "val", plot=False)
    assert v["exit_code"] == 0
    assert not (tmp_path / "val" / "calibrated.json").exists()
    src = {n["nuisance"]: n["source"] for n in v["validation"]["nuisances"]}
    assert src["tdc_offset_deg"] == "calibration (this session)"
    assert len(v["validation"]["operating_points"]) == 5
    # Every point as run (the calibrated file as simulate runs it), fitted ones named so, and the
    # same figures from calibrate and validate.
    cal_pts = {p["name"]: p for p in cal["report"]["operating_points"]}
    for p in v["validation"]["operating_points"]:
        assert p["role"] == "fitted"
        assert p["rms_bar"] == pytest.approx(cal_pts[p["name"]]["as_run"]["rms_bar"], rel=1e-6)
        # The traces' 1.5 % cycle-to-cycle scatter of the combustion rise (up to 48 bar at full
        # load) is what the mean-value model cannot follow.
        assert p["rms_bar"] < 0.15
        # Energy closure as run (issue 24 item 7): the synthetic traces' own fuel, so about 1;
        # none for the motored point.
        assert (p["release_ratio"] is None) == (p["name"] == "motored")
        if p["name"] == "motored":
            continue
        assert p["release_ratio"] == pytest.approx(1.0, abs=0.03)
        assert 0.9 < p["energy_closure"] <= p["release_ratio"]
    assert cal["report"]["as_run_summary"]["fitted"]["points"] == 5
    with pytest.raises(idisim.ConfigError, match="--free peg: not a nuisance"):
        idisim.validate(cal["calibrated_model"], os.path.join(ROOT, "measurements/ricardo-e6/set.json"),
                        tmp_path / "val2", free=["peg"])


def test_analyze(tmp_path):
    r = idisim.analyze(LOAD100, E6, tmp_path / "an", plot=False)
    assert r["exit_code"] == 0
    pts = r["summary"]["points"]
    assert pts and pts[0]["mean_cycle"]["imep_net_bar"] > 1
    with pytest.raises(idisim.ConfigError, match="compression-window-deg"):
        idisim.analyze(LOAD100, E6, tmp_path / "an2", compression_window_deg=[10, -10])
    with pytest.raises(idisim.ConfigError, match="expansion_window_deg: two angles"):
        idisim.analyze(LOAD100, E6, tmp_path / "an3", expansion_window_deg=[1, 2, 3])


def test_study_runs_the_binary_and_returns_the_table(tmp_path):
    study = {"format_version": 1, "name": "py", "base": {"model": E6, "speed_rpm": 1500},
             "designs": [{"name": "fuel", "sweep": {"pointer": "/operating_point/fuel_mg",
                                                    "values": [10, 25]}}]}
    path = tmp_path / "study.json"
    path.write_text(json.dumps(study))
    r = idisim.study(path, tmp_path / "out", jobs=2, plot=False)
    assert r["exit_code"] == 0
    res = r["results"]
    assert res["run"] == ["10", "25"]
    assert isinstance(res["imep_net_bar"], np.ndarray)
    assert res["imep_net_bar"][1] > res["imep_net_bar"][0]
    assert r["study"]["runs"] == 2
    with open(tmp_path / "out" / "runs" / "fuel" / "25" / "run.json") as f:
        assert json.load(f)["exit_code"] == 0
    with pytest.raises(idisim.ConfigError, match="max-runs|--yes|runs"):
        idisim.study(path, tmp_path / "out2", max_runs=1)
    # The CLI's option checks: -j 0 is refused, as in `idisim study -j 0`.
    with pytest.raises(idisim.ConfigError, match="jobs = 0: violated constraint 1 <= jobs"):
        idisim.study(path, tmp_path / "out3", jobs=0)
    assert not (tmp_path / "out3").exists()


def test_bad_trace_raises_data_error_with_file_and_line(tmp_path):
    with open(LOAD100) as f:
        s = json.load(f)
    src = os.path.join(os.path.dirname(LOAD100), s["points"][0]["file"])
    with open(src) as f:
        head = [next(f) for _ in range(3)]
    (tmp_path / "bad.csv").write_text("".join(head) + "-358.0,abc,0.6\n")
    s["points"][0]["file"] = "bad.csv"
    (tmp_path / "set.json").write_text(json.dumps(s))
    with pytest.raises(idisim.DataError) as e:
        idisim.load_measurements(tmp_path / "set.json")
    msg = str(e.value)
    assert "bad.csv:4" in msg and "not a number" in msg
    r = cli("analyze", tmp_path / "set.json", "--model", E6, "--out", tmp_path / "cli")
    assert r.returncode == 2 and "idisim: error: " + msg in r.stderr
    with pytest.raises(idisim.DataError):
        idisim.analyze(tmp_path / "set.json", E6, tmp_path / "py")
    assert not (tmp_path / "py").exists()


def test_schema_and_keys_are_the_cli_tables():
    s = idisim.schema("scenario")
    assert s["$schema"].startswith("https://json-schema.org/draft/2020-12")
    assert s["properties"]["stop"]["properties"]["converged_cycles"]["default"] == 3
    rows = idisim.keys("scenario")
    by_key = {r["key"]: r for r in rows}
    assert by_key["/speed_rpm"]["range"] == "100 … 10000"
    assert by_key["/speed_rpm"]["default"] == "required"
    assert by_key["/stop/stall_speed_rpm"]["default"] == "300"
    out = subprocess.run([idisim.executable(), "schema", "scenario", "--keys"], check=True,
                         capture_output=True, text=True).stdout
    assert len(rows) == len(out.splitlines()) - 2
    with pytest.raises(idisim.ConfigError, match="the key table is generated for the kinds"):
        idisim.keys("model")
    with pytest.raises(idisim.ConfigError, match="unknown schema kind"):
        idisim.schema("modle")


def test_fuzzed_arguments_give_a_result_or_an_idisim_error():
    # tests/python/fuzz_module.py in a child interpreter (a crash ends the child, not the test):
    # 300 seeded calls with odd paths, overrides and options; anything but a result,
    # idisim.Error or TypeError (argument conversion) is a finding.
    script = os.path.join(ROOT, "tests/python/fuzz_module.py")
    done = subprocess.run([sys.executable, script, "--seed", "11", "--calls", "300"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode in (0, 1), f"the interpreter died: {done.returncode}\n{done.stderr}"
    out = json.loads(done.stdout)
    assert out["findings"] == []
    counts = out["outcomes"]
    assert sum(counts.values()) == 300
    assert counts["result"] > 30 and counts["idisim.Error"] > 30


def test_analyze_returns_per_sample_arrays_of_each_point():
    r = idisim.analyze(LOAD100, E6, quiet=True)
    pts = r["points"]
    assert list(pts) == [p["name"] for p in r["summary"]["points"]]
    tr = pts["load100"]["trace"]
    assert tr["theta_deg"].shape == tr["p_main_bar"].shape
    assert tr["theta_deg"].size == r["summary"]["points"][0]["samples_per_cycle"]
    # The arrays are the CSV's columns: the peak is the summary's.
    assert np.nanmax(tr["p_main_bar"]) == pytest.approx(
        r["summary"]["points"][0]["mean_cycle"]["pmax_bar"], rel=1e-6)
    cyc = pts["load100"]["cycles"]
    assert cyc["cycle"].size == r["summary"]["points"][0]["cycles"]


def test_init_and_synthesize_bindings_write_what_the_command_line_writes(tmp_path):
    args = dict(template="di", bore_mm=108, stroke_mm=130, con_rod_mm=216,
                compression_ratio=17.0, speed_rpm=1500, p_intake_bar=1.8, T_intake_K=320,
                p_exhaust_bar=1.9)
    r = idisim.init(tmp_path / "py", quiet=True, **args)
    assert r["exit_code"] == 0
    done = cli("init", "--template", "di", "--bore-mm", 108, "--stroke-mm", 130, "--con-rod-mm",
               216, "--compression-ratio", 17.0, "--speed-rpm", 1500, "--p-intake-bar", 1.8,
               "--T-intake-K", 320, "--p-exhaust-bar", 1.9, "--out", tmp_path / "cli")
    assert done.returncode == 0, done.stderr
    for f in ("engine.json", "measurements/set.json", "measurements/example.csv",
              "calibration.json", "README.md"):
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    assert r["model_document"]["boundary"]["p_intake_bar"] == 1.8
    with pytest.raises(idisim.ConfigError, match="template"):
        idisim.init(tmp_path / "bad", quiet=True, **dict(args, template="si"))
    s = idisim.synthesize(r["model"], tmp_path / "t.csv", speed_rpm=1500, fuel_mg=40,
                          cycles=2, noise_bar=0.02, seed=4, quiet=True)
    assert s["set_file"] == str(tmp_path / "t.set.json")
    assert s["set"]["points"][0]["file"] == "t.csv"
    done = cli("synthesize", r["model"], "--speed-rpm", 1500, "--fuel-mg", 40, "--cycles", 2,
               "--noise-bar", 0.02, "--seed", 4, "--out", tmp_path / "u.csv")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "t.csv").read_bytes() == (tmp_path / "u.csv").read_bytes()
    with pytest.raises(idisim.ConfigError, match="--cycles"):
        idisim.synthesize(r["model"], tmp_path / "v.csv", speed_rpm=1500, fuel_mg=40, cycles=0,
                          quiet=True)
    assert not (tmp_path / "v.csv").exists()


def test_to_dataframe_of_a_trace_and_of_records():
    pd = pytest.importorskip("pandas")
    r = idisim.simulate(E6, quiet=True)
    df = idisim.to_dataframe(r["trace"])
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == list(r["trace"])
    assert len(df) == r["trace"]["theta_deg"].size
    assert df["p_main_bar"].max() == pytest.approx(r["summary"]["pmax_main_bar"], rel=1e-3)
    assert len(idisim.to_dataframe([{"a": 1}, {"a": 2}])) == 2
    with pytest.raises(TypeError, match="to_dataframe"):
        idisim.to_dataframe(3)


def test_diagnose_finds_the_faulty_cylinder_in_memory(tmp_path):
    model = os.path.join(ROOT, "models", "ricardo-e6-4cyl", "engine.json")
    s = idisim.synthesize_speed(model, tmp_path / "signal.csv", inertia_kg_m2=0.8,
                                speed_rpm=1500, fuel_mg=25.4, speed_noise_pct=0.05, seed=2,
                                overrides=["/cylinders/2/static_injection_deg_btdc=10"])
    assert s["exit_code"] == 0
    assert s["truth"]["teeth"] == 60
    r = idisim.diagnose(model, s["signal_file"], inertia_kg_m2=0.8, fuel_mg=24)
    assert r["exit_code"] == 0 and r["out"] is None
    d = r["diagnosis"]
    assert d["faulty_cylinder"] == 3
    assert abs(d["cylinders"][2]["timing_offset_deg"] - 28) < 2
    assert isinstance(r["speed"]["measured_rpm"], np.ndarray)
    assert len(r["torque"]["torque_cyl3_Nm"]) == len(r["torque"]["angle_deg"])
    with pytest.raises(idisim.ConfigError, match="inertia_kg_m2"):
        idisim.diagnose(model, s["signal_file"], inertia_kg_m2=-1)


def test_transient_returns_its_speed_signal_in_memory():
    scen = os.path.join(ROOT, "models", "ricardo-e6-4cyl", "scenarios", "healthy_80_linear.json")
    r = idisim.transient(scen, speed_signal="60-2", speed_signal_cycles=1, per_degree=True,
                         quiet=True)
    assert r["exit_code"] == 0 and r["out"] is None
    sig = r["speed_signal"]
    assert len(sig["tooth_angle_deg"]) == 2 * 58 + 1
    assert sig["tooth_angle_deg"][0] == 0 and sig["tooth_angle_deg"][-1] == 720
    assert np.all(np.diff(sig["time_s"]) > 0)
    assert r["summary"]["speed_signal"]["cycles"] == 1
    assert "p_cyl4_bar" in r["per_degree"]
    assert idisim.transient(scen, quiet=True)["speed_signal"] is None
    with pytest.raises(idisim.ConfigError, match="speed-signal"):
        idisim.transient(scen, speed_signal="6-2", quiet=True)
