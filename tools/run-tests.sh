#!/usr/bin/env bash
# The test command: installs what it needs, then runs the suite in serial and on 2 MPI ranks.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
export PYTHONDONTWRITEBYTECODE=1
echo "== serial"
.venv/bin/python -m pytest -p no:cacheprovider -q "$@"
echo "== 2 MPI ranks"
mpirun --allow-run-as-root -n 2 .venv/bin/python -m mpi4py -m pytest -p no:cacheprovider -q "$@"
