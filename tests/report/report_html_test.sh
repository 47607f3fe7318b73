#!/usr/bin/env bash
# report.html of every command in headless Chromium (docs/testing.md, "report.html"): simulate,
# transient, calibrate, validate, analyze and study each write one, which check_reports.py loads (no
# console error, every image with a natural size) and screenshots into SHOTS; with --no-plot the
# report has no image and says so. Exit 77 (skipped) without Chromium.
# Usage: report_html_test.sh IDISIM_BINARY SOURCE_DIR PYTHON SHOTS
set -euo pipefail
bin=$1 src=$2 py=$3 shots=$4
chromium=${IDISIM_CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$chromium" ]; then
  echo "report_html_test: $chromium not found (apt-get install --no-install-recommends chromium;" \
    "scripts/setup.sh installs it); skipped" >&2
  exit 77
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/idisim_reports.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cd "$src"
run() { "$@" 2>>"$tmp/log" || { cat "$tmp/log" >&2; echo "report_html_test: failed: $*" >&2; exit 1; }; }
e6=models/ricardo-e6/engine.json
run "$bin" simulate "$e6" --out "$tmp/simulate"
run "$bin" simulate "$e6" --no-plot --out "$tmp/simulate_no_plot"
run "$bin" transient models/ricardo-e6/scenarios/nominal.json --set /max_time_s=1 --out "$tmp/transient"
# Three iterations may leave a gate failed: --allow-failed writes the model that validate reads.
run "$bin" calibrate calibration/ricardo-e6/steady.json --set /solver/max_iterations=3 --allow-failed \
  --out "$tmp/calibrate"
run "$bin" validate "$tmp/calibrate/calibrated.json" measurements/ricardo-e6/set.json --out "$tmp/validate"
run "$bin" analyze measurements/ricardo-e6/set.json --model "$e6" --out "$tmp/analyze"
run "$bin" analyze measurements/ricardo-e6/load100.set.json --model "$e6" --no-plot --out "$tmp/analyze_no_plot"
cat >"$tmp/study.json" <<JSON
{"format_version": 1, "name": "report <check> & \"quotes\"",
 "base": {"model": "$src/$e6", "speed_rpm": 1500},
 "designs": [{"name": "fuel", "sweep": {"pointer": "/operating_point/fuel_mg", "values": [10, 25]}}]}
JSON
run "$bin" study "$tmp/study.json" -j 2 --quiet --out "$tmp/study"
for d in simulate_no_plot analyze_no_plot; do
  grep -q "no plots: the run was made with --no-plot" "$tmp/$d/report.html" ||
    { echo "report_html_test: $d/report.html does not say --no-plot" >&2; exit 1; }
done
# The study name is text: escaped, not markup.
grep -q "report &lt;check&gt; &amp; &quot;quotes&quot;" "$tmp/study/report.html" ||
  { echo "report_html_test: the study name is not escaped" >&2; exit 1; }
"$py" tests/report/check_reports.py --chromium "$chromium" --shots "$shots" \
  "$tmp/simulate/report.html:2" "$tmp/simulate_no_plot/report.html:0" \
  "$tmp/transient/report.html:1" "$tmp/calibrate/report.html:+" "$tmp/validate/report.html:+" \
  "$tmp/analyze/report.html:+" "$tmp/analyze_no_plot/report.html:0" "$tmp/study/report.html:+"
