#!/usr/bin/env bash
# Installs the Debian 12 packages idisim needs (python3-jsonschema: only for the schema tests),
# then configures and builds it (Release) in build/.
# Usage: scripts/setup.sh            (idempotent; re-running only rebuilds what changed)
# IDISIM_WITH_MPI=ON scripts/setup.sh also installs OpenMPI and builds idisim with MPI
# (-DIDISIM_WITH_MPI=ON: `idisim study` under mpirun/srun, docs/studies.md).
set -euo pipefail
cd "$(dirname "$0")/.."
# pybind11-dev python3-dev python3-numpy python3-pytest: the Python module and its tests
# (docs/python.md; python3-pandas: its optional to_dataframe); chromium: the headless-browser test of report.html (docs/testing.md).
PKGS=(build-essential cmake pkg-config git libceres-dev libeigen3-dev catch2 nlohmann-json3-dev
      libcli11-dev libssl-dev gnuplot-nox clang-format python3-jsonschema
      pybind11-dev python3-dev python3-numpy python3-pytest python3-pandas chromium)
MPI=${IDISIM_WITH_MPI:-}
if [ "$MPI" = ON ]; then PKGS+=(libopenmpi-dev openmpi-bin); fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "setup: installing ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release ${MPI:+-DIDISIM_WITH_MPI=$MPI} >/dev/null
cmake --build build -j"$(nproc)"
