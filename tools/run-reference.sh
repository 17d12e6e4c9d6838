#!/usr/bin/env bash
# The main job: installs what it needs, runs the paper's reference case (case 1, full model,
# 3 ms) with ANCM on 2 MPI ranks into results/case1-ancm/, then draws its figures.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpirun --allow-run-as-root -n 2 .venv/bin/python cases/run_case.py cases/case1.toml \
  --model ancm --out results/case1-ancm "$@"
.venv/bin/ancm plot results/case1-ancm
