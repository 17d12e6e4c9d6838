"""Tests that fail on rank 0 before a collective, on purpose (not collected by the suite: the
file name does not match ``test_*.py``). ``tests/e2e/test_no_hang.py`` runs them as

    mpirun -n 2 python -m mpi4py -m pytest tests/e2e/rank_failure_demo.py

and checks that the session fails in seconds: with ``all_ranks_agree`` every rank fails the
test and the next collective test still runs in step; without it, the rank left waiting in the
collective is stopped by the per-test timeout.
"""

from __future__ import annotations

import pytest

from tests.conftest import all_ranks_agree

pytestmark = pytest.mark.timeout(10)  # a deadlock here fails in 10 s, not the suite's 300


def test_guarded_rank0_failure(comm):
    with all_ranks_agree(comm):
        if comm.rank == 0:
            assert 1 + 1 == 3, "rank 0's deliberate failure"
    comm.Barrier()  # never reached: every rank has failed above


def test_unguarded_rank0_failure(comm):
    if comm.rank == 0:
        assert 1 + 1 == 3, "rank 0's deliberate failure"
    comm.Barrier()  # rank 1 waits here for a rank 0 that has left the test


def test_the_next_collective_is_in_step(comm):
    # a ring exchange: rank 0 waits for rank 1's message, which a rank 1 still in the
    # previous test's Barrier never sends
    got = comm.sendrecv(
        comm.rank, dest=(comm.rank + 1) % comm.size, source=(comm.rank - 1) % comm.size
    )
    assert got == (comm.rank - 1) % comm.size
