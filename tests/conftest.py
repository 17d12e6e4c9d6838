"""Shared fixtures. The suite runs in serial and as ``mpirun -n 2 python -m mpi4py -m pytest``."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from mpi4py import MPI

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def comm() -> MPI.Comm:
    return MPI.COMM_WORLD


@pytest.fixture
def shared_tmp(comm):
    """One temporary folder for all ranks (made on rank 0, its name broadcast)."""
    path = tempfile.mkdtemp(prefix="ancm-test-") if comm.rank == 0 else None
    path = Path(comm.bcast(path, root=0))
    yield path
    comm.Barrier()
    if comm.rank == 0:
        shutil.rmtree(path, ignore_errors=True)
