#!/usr/bin/env bash
# The benchmarks of docs/performance.md in one command: cycles per second of the cycle model
# (double and Jet), real-time factor of the nominal single- and four-cylinder transients, and the
# wall time of the E-6 calibration and of the warm governor fit. Each timed run is repeated REPS
# times (default 3); the table gives the best and the worst (wall-clock time on a shared machine is
# noisy upwards only). Benchmarks, not tests: nothing here passes or fails on a time.
# Usage: scripts/benchmark.sh [OUT] [REPS]   (OUT default results/benchmark in the repository; a
# relative OUT is taken from the current directory). Writes OUT/benchmark.json and prints a Markdown table. Needs the built CLI
# (scripts/setup.sh). About 30 s with REPS = 3.
set -euo pipefail
CALLER=$PWD  # relative paths given on the command line are taken from the caller's directory
from_caller() { case "$1" in /*) printf '%s' "$1" ;; *) printf '%s' "$CALLER/$1" ;; esac; }
cd "$(dirname "$0")/.."
BIN=${IDISIM_BIN:-build/src/idisim}
OUT=results/benchmark
if [ -n "${1:-}" ]; then OUT=$(from_caller "$1"); fi
REPS=${2:-3}
case "$REPS" in '' | *[!0-9]* | 0) echo "benchmark: REPS = $REPS: violated constraint integer >= 1" >&2; exit 2 ;; esac
if [ ! -x "$BIN" ]; then echo "benchmark: $BIN not found or not executable (run scripts/setup.sh)" >&2; exit 2; fi
mkdir -p "$OUT"
python3 - "$BIN" "$OUT" "$REPS" <<'PY'
import json, os, platform, shutil, subprocess, sys, tempfile, time
bin_, out, reps = sys.argv[1], sys.argv[2], int(sys.argv[3])
scratch = tempfile.mkdtemp(prefix=".benchmark-", dir=out)  # ours alone; removed at the end
run_dir = os.path.join(scratch, "run")

def run(args):
    done = subprocess.run([bin_] + args, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"benchmark: {' '.join(args)} failed (exit {done.returncode}): {done.stderr.strip()}")
    return done

def timed(args, summary=None, key=None):
    """Best and worst over the repetitions: of `key` in `summary` if given, else of the wall time."""
    vals = []
    for _ in range(reps):
        shutil.rmtree(run_dir, ignore_errors=True)
        t0 = time.perf_counter()
        run(args)
        wall = time.perf_counter() - t0
        vals.append(json.load(open(os.path.join(run_dir, summary)))[key] if summary else wall)
    shutil.rmtree(run_dir, ignore_errors=True)
    return vals

import atexit
atexit.register(shutil.rmtree, scratch, True)

rows = []
print(f"benchmark: bench (cycle model), {reps} runs", file=sys.stderr)
b = [json.loads(run(["bench", "models/ricardo-e6/engine.json", "--cycles", "1000"]).stdout)
     for _ in range(reps)]
for key, label in [("cycles_per_second_double", "cycles per second, double, E-6 full load"),
                   ("cycles_per_second_jet8", "cycles per second, Jet<double, 8>")]:
    v = [x[key] for x in b]
    rows.append((label, max(v), min(v), "higher is better", "idisim bench models/ricardo-e6/engine.json --cycles 1000"))
for sc, label in [("models/ricardo-e6/scenarios/nominal.json", "real-time factor, nominal transient, single cylinder"),
                  ("models/ricardo-e6-4cyl/scenarios/nominal.json", "real-time factor, nominal transient, four cylinders")]:
    print(f"benchmark: {sc}, {reps} runs", file=sys.stderr)
    v = timed(["transient", sc, "--no-plot", "--out", run_dir], "summary.json", "real_time_factor")
    rows.append((label, max(v), min(v), "higher is better", f"idisim transient {sc} --no-plot --out DIR"))
print(f"benchmark: calibration, {reps} runs", file=sys.stderr)
v = timed(["calibrate", "calibration/ricardo-e6/steady.json", "--no-plot", "--out", run_dir])
rows.append(("calibration wall time, E-6 (5 points), s", min(v), max(v), "lower is better",
             "idisim calibrate calibration/ricardo-e6/steady.json --no-plot --out DIR"))
print(f"benchmark: governor fit (warm start: start 0 only), {reps} runs", file=sys.stderr)
v = timed(["fit-governor", "calibration/ricardo-e6/governor.json", "--starts", "1", "--out", run_dir])
rows.append(("governor fit wall time, warm start, s", min(v), max(v), "lower is better",
             "idisim fit-governor calibration/ricardo-e6/governor.json --starts 1 --out DIR"))

doc = {"repetitions": reps, "machine": platform.platform(), "cpus": os.cpu_count(),
       "idisim_version": run(["--version"]).stdout.strip(),
       "figures": [{"figure": r[0], "best": r[1], "worst": r[2], "note": r[3], "command": r[4]} for r in rows]}
tmp = os.path.join(out, "benchmark.json.tmp")
with open(tmp, "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
os.replace(tmp, os.path.join(out, "benchmark.json"))
print(f"| figure | best of {reps} | worst of {reps} |")
print("|---|---|---|")
for r in rows:
    print(f"| {r[0]} | {r[1]:.4g} | {r[2]:.4g} |")
print(f"benchmark: wrote {os.path.join(out, 'benchmark.json')}", file=sys.stderr)
PY
