#!/usr/bin/env bash
# ctest case of the MPI build (-DIDISIM_WITH_MPI=ON): `idisim study` under mpirun with two ranks
# gives the table bytes of one process, both ranks take runs (dynamic scheduling), and rank 0
# alone writes the table. Usage: mpi_study_test.sh IDISIM SOURCE_DIR MPIEXEC
set -euo pipefail
BIN=$1 SRC=$2 MPIEXEC=$3
DIR=$(mktemp -d /tmp/idisim_mpi_study.XXXXXX)
trap 'rm -rf "$DIR"' EXIT
cat > "$DIR/study.json" <<JSON
{"format_version": 1, "name": "mpi test",
 "base": {"scenario": "$SRC/models/ricardo-e6/scenarios/nominal.json"},
 "designs": [{"name": "load", "sweep": {"pointer": "/load/final_fraction",
              "range": {"from": 0.4, "to": 0.6, "count": 6}}}]}
JSON
MPI_ARGS=(-np 2)
[ "$(id -u)" -eq 0 ] && MPI_ARGS+=(--allow-run-as-root)
MPI_ARGS+=(--oversubscribe)
"$MPIEXEC" "${MPI_ARGS[@]}" "$BIN" study "$DIR/study.json" -j 1 --no-plot --out "$DIR/mpi"
"$BIN" study "$DIR/study.json" -j 2 --no-plot --quiet --out "$DIR/local"
cmp "$DIR/mpi/results.csv" "$DIR/local/results.csv"
cmp "$DIR/mpi/results.json" "$DIR/local/results.json"
grep -q '"mpi_ranks": 2' "$DIR/mpi/study.json" || { echo "study.json: mpi_ranks is not 2" >&2; exit 1; }
ranks=$(cat "$DIR"/mpi/runs/load/*/run.json | grep -o '"rank": [0-9]*' | sort -u | wc -l)
[ "$ranks" -eq 2 ] || { echo "runs were taken by $ranks rank(s), expected 2" >&2; exit 1; }
echo "mpi study: 6 runs on 2 ranks, table identical to one process" >&2
