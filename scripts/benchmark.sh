#!/usr/bin/env bash
# The benchmarks of docs/performance.md in one command: cycles per second of the cycle model
# (double and Jet), real-time factor of the nominal single- and four-cylinder transients, and the
# wall time of the E-6 calibration (one start, and 16 starts on two threads) and of the warm
# governor fit. Each timed run is repeated REPS times (default 3); the table gives the best and the worst (wall-clock time on a shared machine is
# noisy upwards only). Benchmarks, not tests: nothing here passes or fails on a time.
#
# With --against REV a reference build of git revision REV (a worktree and a Release build of the
# CLI under build-ref/REV, made once and reused) runs the same commands on its own checkout's
# files, interleaved with this build run by run, so both see the same machine; the table adds the
# ratio this/reference of each pair (a speed-up: > 1 is faster for every figure) with the median
# and the range over the pairs.
#
# Usage: scripts/benchmark.sh [OUT] [REPS] [--against REV]
#   OUT default results/benchmark in the repository (a relative OUT is taken from the current
#   directory). Writes OUT/benchmark.json and prints a Markdown table. Needs the built CLI
#   (scripts/setup.sh). About 75 s with REPS = 3, twice that with --against (plus the reference
#   build the first time, about 6 min on 2 cores).
set -euo pipefail
CALLER=$PWD  # relative paths given on the command line are taken from the caller's directory
from_caller() { case "$1" in /*) printf '%s' "$1" ;; *) printf '%s' "$CALLER/$1" ;; esac; }
cd "$(dirname "$0")/.."
ROOT=$PWD
BIN=${IDISIM_BIN:-build/src/idisim}
OUT=results/benchmark
REPS=3
AGAINST=
pos=0
while [ $# -gt 0 ]; do
  case "$1" in
    --against)
      [ $# -ge 2 ] || { echo "benchmark: --against needs a git revision" >&2; exit 2; }
      AGAINST=$2
      shift 2 ;;
    --against=*) AGAINST=${1#--against=}; shift ;;
    -*) echo "benchmark: unknown option $1 (usage: scripts/benchmark.sh [OUT] [REPS] [--against REV])" >&2; exit 2 ;;
    *)
      pos=$((pos + 1))
      case $pos in
        1) OUT=$(from_caller "$1") ;;
        2) REPS=$1 ;;
        *) echo "benchmark: too many arguments (usage: scripts/benchmark.sh [OUT] [REPS] [--against REV])" >&2; exit 2 ;;
      esac
      shift ;;
  esac
done
case "$REPS" in '' | *[!0-9]* | 0) echo "benchmark: REPS = $REPS: violated constraint integer >= 1" >&2; exit 2 ;; esac
if [ ! -x "$BIN" ]; then echo "benchmark: $BIN not found or not executable (run scripts/setup.sh)" >&2; exit 2; fi
REF_BIN=
REF_DIR=
if [ -n "$AGAINST" ]; then
  if ! REV=$(git rev-parse --verify --quiet "$AGAINST^{commit}"); then
    echo "benchmark: --against $AGAINST: not a git revision of this repository" >&2
    exit 2
  fi
  REF_DIR=$ROOT/build-ref/${REV:0:12}
  REF_BIN=$REF_DIR/build/src/idisim
  if [ ! -x "$REF_BIN" ]; then
    echo "benchmark: building the reference $AGAINST (${REV:0:12}) in $REF_DIR (once)" >&2
    rm -rf "$REF_DIR"
    mkdir -p "$ROOT/build-ref"
    git worktree prune
    git worktree add --detach --force "$REF_DIR" "$REV" >&2
    cmake -S "$REF_DIR" -B "$REF_DIR/build" -DCMAKE_BUILD_TYPE=Release -DIDISIM_BUILD_TESTS=OFF \
      -DIDISIM_BUILD_VALIDATION=OFF -DIDISIM_WITH_PYTHON=OFF >&2
    cmake --build "$REF_DIR/build" -j "$(nproc)" --target idisim >&2
  fi
fi
mkdir -p "$OUT"
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
python3 - "$BIN" "$OUT" "$REPS" "$ROOT" "$REF_BIN" "$REF_DIR" "$AGAINST" <<'PY'
import json, os, platform, shutil, statistics, subprocess, sys, tempfile, time
bin_, out, reps, root, ref_bin, ref_dir, against = sys.argv[1:8]
reps = int(reps)
scratch = tempfile.mkdtemp(prefix=".benchmark-", dir=out)  # ours alone; removed at the end
import atexit
atexit.register(shutil.rmtree, scratch, True)

# The builds: this one in this checkout; the reference in its own worktree (its own model files).
builds = [("this", bin_, root)] + ([("reference", ref_bin, ref_dir)] if ref_bin else [])

def run(build, args):
    _, b, cwd = build
    done = subprocess.run([b] + args, capture_output=True, text=True, cwd=cwd)
    if done.returncode != 0:
        sys.exit(f"benchmark: {build[0]} build: {' '.join(args)} failed (exit {done.returncode}): "
                 f"{done.stderr.strip()}")
    return done

def measure(build, item):
    """One measurement of `item` by `build`: the figure (higher is better for rates)."""
    kind, args, key = item["kind"], item["args"], item.get("key")
    run_dir = os.path.join(scratch, "run")
    shutil.rmtree(run_dir, ignore_errors=True)
    args = [run_dir if a == "DIR" else a for a in args]
    if kind == "stdout":
        return json.loads(run(build, args).stdout)[key]
    t0 = time.perf_counter()
    run(build, args)
    wall = time.perf_counter() - t0
    if kind == "summary":
        summary = json.load(open(os.path.join(run_dir, "summary.json")))
        # Timing fields sit under "timing" since issue 30; a reference build may predate that.
        v = summary["timing"][key] if key in summary.get("timing", {}) else summary[key]
    else:
        v = wall
    shutil.rmtree(run_dir, ignore_errors=True)
    return v

items = [
    {"label": "cycles per second, double, E-6 full load", "kind": "stdout", "key": "cycles_per_second_double",
     "args": ["bench", "models/ricardo-e6/engine.json", "--cycles", "1000"], "higher": True,
     "command": "idisim bench models/ricardo-e6/engine.json --cycles 1000"},
    {"label": "cycles per second, Jet<double, 8>", "kind": "stdout", "key": "cycles_per_second_jet8",
     "args": ["bench", "models/ricardo-e6/engine.json", "--cycles", "1000"], "higher": True,
     "command": "idisim bench models/ricardo-e6/engine.json --cycles 1000"},
    # The reference build runs its fixed grid (it may predate the key): the ratio is the speed-up
    # of the error-controlled steps over the reference's default.
    {"label": "cycles per second, double, E-6, error-controlled steps 1e-4", "kind": "stdout",
     "key": "cycles_per_second_double",
     "args": ["bench", "models/ricardo-e6/engine.json", "--cycles", "1000", "--set",
              "/numerics/step_tolerance=1e-4"],
     "reference_args": ["bench", "models/ricardo-e6/engine.json", "--cycles", "1000"], "higher": True,
     "command": "idisim bench models/ricardo-e6/engine.json --cycles 1000 --set /numerics/step_tolerance=1e-4"},
    {"label": "real-time factor, nominal transient, single cylinder", "kind": "summary", "key": "real_time_factor",
     "args": ["transient", "models/ricardo-e6/scenarios/nominal.json", "--no-plot", "--out", "DIR"], "higher": True,
     "command": "idisim transient models/ricardo-e6/scenarios/nominal.json --no-plot --out DIR"},
    {"label": "real-time factor, nominal transient, four cylinders", "kind": "summary", "key": "real_time_factor",
     "args": ["transient", "models/ricardo-e6-4cyl/scenarios/nominal.json", "--no-plot", "--out", "DIR"], "higher": True,
     "command": "idisim transient models/ricardo-e6-4cyl/scenarios/nominal.json --no-plot --out DIR"},
    {"label": "calibration wall time, E-6 (5 points), s", "kind": "wall",
     "args": ["calibrate", "calibration/ricardo-e6/steady.json", "--no-plot", "--out", "DIR"], "higher": False,
     "command": "idisim calibrate calibration/ricardo-e6/steady.json --no-plot --out DIR"},
    {"label": "calibration wall time, E-6, 16 starts, -j 2, s", "kind": "wall",
     "args": ["calibrate", "calibration/ricardo-e6/steady.json", "--starts", "16", "-j", "2", "--no-plot", "--out", "DIR"], "higher": False,
     "command": "idisim calibrate calibration/ricardo-e6/steady.json --starts 16 -j 2 --no-plot --out DIR"},
    {"label": "governor fit wall time, warm start, s", "kind": "wall",
     "args": ["fit-governor", "calibration/ricardo-e6/governor.json", "--starts", "1", "--out", "DIR"], "higher": False,
     "command": "idisim fit-governor calibration/ricardo-e6/governor.json --starts 1 --out DIR"},
]

rows = []
bench_cache = {}
for it in items:
    print(f"benchmark: {it['label']}, {reps} run(s) per build", file=sys.stderr)
    vals = {b[0]: [] for b in builds}
    for rep in range(reps):
        for b in builds:  # interleaved: this, reference, this, reference, ...
            if it["kind"] == "stdout":  # one bench run gives both cycle rates
                args = it.get("reference_args", it["args"]) if b[0] == "reference" else it["args"]
                k = (b[0], tuple(args), rep)
                if k not in bench_cache:
                    bench_cache[k] = json.loads(run(b, args).stdout)
                vals[b[0]].append(bench_cache[k][it["key"]])
            else:
                vals[b[0]].append(measure(b, it))
    best = max if it["higher"] else min
    worst = min if it["higher"] else max
    row = {"figure": it["label"], "best": best(vals["this"]), "worst": worst(vals["this"]),
           "note": "higher is better" if it["higher"] else "lower is better", "command": it["command"],
           "values": vals["this"]}
    if ref_bin and "reference_args" in it:
        row["reference_command"] = "idisim " + " ".join(it["reference_args"])
    if ref_bin:
        r = vals["reference"]
        # Speed-up of each interleaved pair: > 1 means this build is faster.
        ratios = [(a / b) if it["higher"] else (b / a) for a, b in zip(vals["this"], r)]
        row.update({"reference_best": best(r), "reference_worst": worst(r), "reference_values": r,
                    "speedup_median": statistics.median(ratios),
                    "speedup_min": min(ratios), "speedup_max": max(ratios)})
    rows.append(row)

doc = {"repetitions": reps, "machine": platform.platform(), "cpus": os.cpu_count(),
       "idisim_version": run(builds[0], ["--version"]).stdout.strip(), "figures": rows}
if ref_bin:
    doc["reference"] = {"revision": against, "worktree": ref_dir,
                        "idisim_version": run(builds[1], ["--version"]).stdout.strip(),
                        "note": "each build runs the commands on its own checkout's files, interleaved run by run; "
                                "speed-up = this/reference for rates, reference/this for wall times"}
tmp = os.path.join(out, "benchmark.json.tmp")
with open(tmp, "w") as f:
    json.dump(doc, f, indent=2)
    f.write("\n")
os.replace(tmp, os.path.join(out, "benchmark.json"))
if ref_bin:
    print(f"| figure | best of {reps} | worst of {reps} | reference {against}: best | speed-up, median (range) |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['figure']} | {r['best']:.4g} | {r['worst']:.4g} | {r['reference_best']:.4g} | "
              f"{r['speedup_median']:.3g} ({r['speedup_min']:.3g}–{r['speedup_max']:.3g}) |")
else:
    print(f"| figure | best of {reps} | worst of {reps} |")
    print("|---|---|---|")
    for r in rows:
        print(f"| {r['figure']} | {r['best']:.4g} | {r['worst']:.4g} |")
print(f"benchmark: wrote {os.path.join(out, 'benchmark.json')}", file=sys.stderr)
PY
