"""A seeded fuzzer of the Python module's arguments (docs/testing.md, "Fuzz harness").

Call i of seed S picks one of the module's functions and fills its arguments with values drawn
from a generator seeded with (S, i) alone: the shipped files and their mutants' neighbours
(missing, empty, a directory, the wrong kind of file), overrides dicts with real and made-up
pointers and odd values (NaN, inf, 2**70, -0.0, strings, lists, None, nested dicts), odd numbers
for the keyword options and odd types (bytes, objects, tuples). Every call runs in memory (no
out=), quietly. The acceptable outcomes: a result, idisim.Error (bad input, with its message), or
TypeError from the argument conversion; anything else (RuntimeError is an internal error) or a
crash of the interpreter is a finding.

    python3 tests/python/fuzz_module.py --seed 3 --calls 2000     # prints one JSON line
    python3 tests/python/fuzz_module.py --seed 3 --only 57        # call 57 again, with its traceback

Exit 0 without findings, 1 with.
"""
import argparse
import json
import math
import os
import random
import sys
import traceback

import idisim

ROOT = os.environ.get("IDISIM_SOURCE_DIR", os.getcwd())
FILES = {
    "model": ["models/ricardo-e6/engine.json", "models/di-example/engine.json",
              "models/tue-1d90/engine.json"],
    "scenario": ["models/ricardo-e6/scenarios/nominal.json"],
    "set": ["measurements/ricardo-e6/load100.set.json", "measurements/ricardo-e6/motored.set.json"],
    "other": ["README.md", "models", "no/such/file.json", "", "models/ricardo-e6-4cyl/engine.json",
              "calibration/ricardo-e6/steady.json", "measurements/ricardo-e6/load100.csv"],
}
POINTERS = ["/operating_point/fuel_mg", "/operating_point/speed_rpm", "/combustion/main/K1",
            "/heat_transfer/main/a", "/boundary/p_intake_bar", "/injection/shape_n",
            "/valves/intake/timing_offset_deg", "/geometry/bore_mm", "/description", "/name",
            "/numerics/max_cycles", "/no/such/key", "", "/", "~1", "/operating_point",
            "/load/final_fraction", "/governor/servo_B", "/points/0/processing/tdc_offset_deg"]
KINDS = ["model", "multi-model", "measurement-set", "recipe", "scenario", "study",
         "targets-recipe", "", "nope", "MODEL"]


def odd_number(rng):
    return rng.choice([0, -1, 1, 2, 1e-300, -0.0, 1e308, 2**70, -2**63, math.nan, math.inf,
                       -math.inf, 0.5, 30, 1500, 1e6, 3.7, -45.0, True])


def odd_value(rng, depth=0):
    kind = rng.randrange(8 if depth < 2 else 6)
    if kind in (0, 1):
        return odd_number(rng)
    if kind == 2:
        return rng.choice(["", "x", "20", "nan", "1e999", "\u00e9\u20ac", "a" * 1000, "\x00",
                           "/operating_point/fuel_mg=1"])
    if kind == 3:
        return rng.choice([None, True, False])
    if kind == 4:
        return rng.choice([b"bytes", object(), (1, 2), {1, 2}])
    if kind == 5:
        return rng.uniform(-100, 100)
    if kind == 6:
        return [odd_value(rng, depth + 1) for _ in range(rng.randrange(3))]
    return {rng.choice(POINTERS): odd_value(rng, depth + 1) for _ in range(rng.randrange(3))}


def path(rng, kind):
    if rng.random() < 0.85:
        return os.path.join(ROOT, rng.choice(FILES[kind]))
    if rng.random() < 0.8:
        return os.path.join(ROOT, rng.choice(FILES["other"]))
    return odd_value(rng)


def overrides(rng):
    r = rng.random()
    if r < 0.2:
        return None
    if r < 0.9:
        return {rng.choice(POINTERS): (odd_value(rng) if rng.random() < 0.7 else
                                       rng.uniform(0.5, 2) * 20)
                for _ in range(1 + rng.randrange(3))}
    return odd_value(rng)


def maybe(rng, make, p=0.6):
    return make() if rng.random() < p else odd_value(rng)


def call(rng):
    """One call: (name, thunk)."""
    fn = rng.choice(["load_model", "simulate", "simulate", "transient", "analyze", "schema",
                     "keys", "load_measurements"])
    if fn == "load_model":
        return fn, lambda: idisim.load_model(path(rng, "model"), overrides(rng))
    if fn == "simulate":
        kw = {"quiet": True, "plot": False, "overrides": overrides(rng)}
        if rng.random() < 0.5:
            kw["fuel_mg"] = maybe(rng, lambda: rng.uniform(0, 60))
        if rng.random() < 0.5:
            kw["speed_rpm"] = maybe(rng, lambda: rng.uniform(200, 4000))
        return fn, lambda: idisim.simulate(path(rng, "model"), **kw)
    if fn == "transient":
        # Short: the scenario's stop at 30 ms unless the draw overrides it with an odd value.
        ov = {"/max_time_s": 0.03, "/settle/thermo_cycles_max": 3}
        extra = overrides(rng)
        if isinstance(extra, dict):
            ov.update(extra)
        return fn, lambda: idisim.transient(path(rng, "scenario"), overrides=ov, plot=False,
                                            quiet=True)
    if fn == "analyze":
        kw = {"quiet": True, "plot": False}
        if rng.random() < 0.4:
            kw["t_ivc_k"] = maybe(rng, lambda: rng.uniform(250, 400))
        if rng.random() < 0.3:
            kw["wall_heat"] = maybe(rng, lambda: rng.choice(["woschni", "hohenberg", "none", "x"]))
        if rng.random() < 0.3:
            kw["compression_window_deg"] = maybe(rng, lambda: [rng.uniform(-150, -20),
                                                               rng.uniform(-60, 0)])
        return fn, lambda: idisim.analyze(path(rng, "set"), path(rng, "model"), **kw)
    if fn == "schema":
        return fn, lambda: idisim.schema(maybe(rng, lambda: rng.choice(KINDS), 0.8))
    if fn == "keys":
        return fn, lambda: idisim.keys(maybe(rng, lambda: rng.choice(KINDS), 0.8))
    return fn, lambda: idisim.load_measurements(path(rng, "set"), overrides(rng))


def run(seed, calls, only=None):
    counts = {"result": 0, "idisim.Error": 0, "TypeError": 0}
    by_function = {}
    findings = []
    for i in range(calls) if only is None else [only]:
        rng = random.Random(f"{seed}:{i}")
        name, thunk = call(rng)
        outcome = "result"
        try:
            thunk()
        except idisim.Error:
            outcome = "idisim.Error"
        except TypeError:
            outcome = "TypeError"
        except Exception as e:  # an internal error or an unexpected type: a finding
            findings.append({"call": i, "function": name, "type": type(e).__name__,
                             "message": str(e)[:300]})
            if only is not None:
                traceback.print_exc()
            outcome = "finding"
        if outcome in counts:
            counts[outcome] += 1
        by_function.setdefault(name, {}).setdefault(outcome, 0)
        by_function[name][outcome] += 1
    return {"seed": seed, "calls": calls if only is None else 1, "outcomes": counts,
            "by_function": by_function, "findings": findings}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--calls", type=int, default=200)
    ap.add_argument("--only", type=int)
    a = ap.parse_args()
    out = run(a.seed, a.calls, a.only)
    print(json.dumps(out))
    return 1 if out["findings"] else 0


if __name__ == "__main__":
    sys.exit(main())
