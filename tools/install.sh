#!/usr/bin/env bash
# Installs what the project needs, idempotently: Debian's FEniCSx stack and a venv at .venv/
# made from /usr/bin/python3 with --system-site-packages, the package installed editable.
set -euo pipefail
cd "$(dirname "$0")/.."
pkgs="python3-dolfinx-real python3-gmsh python3-numba python3-h5py python3-matplotlib python3-pytest python3-pytest-timeout python3-hypothesis python3-venv python3-pip openmpi-bin"
if ! /usr/bin/python3 -c "import dolfinx, gmsh, numba, h5py, matplotlib, pytest, pytest_timeout, hypothesis, mpi4py" >/dev/null 2>&1 \
   || ! command -v mpirun >/dev/null 2>&1; then
  echo "installing Debian packages: $pkgs"
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $pkgs >/dev/null
fi
if [ ! -x .venv/bin/python ]; then
  /usr/bin/python3 -m venv --system-site-packages .venv
fi
if ! .venv/bin/python -c "import ancm_fenicsx, sph, meshes" >/dev/null 2>&1 \
   || [ pyproject.toml -nt .venv/.ancm-installed ]; then
  .venv/bin/python -m pip install -q --no-deps --no-build-isolation -e . \
    || .venv/bin/python -m pip install -q --no-deps -e .
  touch .venv/.ancm-installed
fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
