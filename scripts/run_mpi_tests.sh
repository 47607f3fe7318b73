#!/usr/bin/env bash
# The MPI variant of `idisim study` (docs/studies.md): installs OpenMPI, reconfigures build/ with
# -DIDISIM_WITH_MPI=ON (only the commands' library, the idisim executable and the Python module are
# rebuilt; without an MPI launcher it behaves
# as the ordinary build) and runs its ctest case under `mpirun -np 2`. CI runs it after
# scripts/run_tests.sh (about 4 min more on 2 shared cores, docs/testing.md).
set -euo pipefail
cd "$(dirname "$0")/.."
IDISIM_WITH_MPI=ON scripts/setup.sh
ctest --test-dir build -R "mpirun" --output-on-failure
