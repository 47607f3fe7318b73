#!/usr/bin/env bash
# Derives the E-6 combustion defaults: fits calibration/ricardo-e6/published.json (a steady-state
# target fit to published figures, docs/calibration.md) and writes the fitted model over
# models/ricardo-e6/engine.json, with the fit recorded in its provenance. Deterministic: a re-run
# reproduces the file. Needs the built CLI (scripts/setup.sh). About a minute.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${IDISIM_BIN:-build/src/idisim}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
"$BIN" fit-targets calibration/ricardo-e6/published.json --out "$TMP/fit"
cp "$TMP/fit/engine.json" models/ricardo-e6/engine.json
echo "derive_e6_defaults: wrote models/ricardo-e6/engine.json (report: rerun with --out to keep target_fit.json)" >&2
