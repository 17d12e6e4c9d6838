"""A failure on one rank before a collective fails the 2-rank session in seconds, not a hang.

Runs ``rank_failure_demo.py`` under its own ``mpirun -n 2`` (so from the serial session, like
test_faults.py). Measured on the shared 2-core machine: the guarded pair 1.4 s, the unguarded
pair 12 s (the 10 s timeout of the test left waiting, and the start-up); the bound of 90 s
leaves room for a loaded machine and is far below the suite's 300 s per-test timeout.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.serial

DEMO = "tests/e2e/rank_failure_demo.py"


def _session(*args):
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    env.update(OMPI_MCA_rmaps_base_oversubscribe="1", PYTHONPATH=str(REPO))
    argv = ["mpirun", "--allow-run-as-root", "-n", "2", sys.executable, "-m", "mpi4py"]
    argv += ["-m", "pytest", "-p", "no:cacheprovider", "-q", "--color=no", DEMO, *args]
    t0 = time.monotonic()
    done = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=180)
    return done, time.monotonic() - t0


def test_a_guarded_rank0_failure_fails_every_rank_and_the_session_goes_on():
    done, elapsed_s = _session("-k", "(guarded or in_step) and not unguarded")
    out = done.stdout + done.stderr
    assert done.returncode != 0 and elapsed_s < 90, (elapsed_s, out)
    assert "rank 0's deliberate failure" in out  # rank 0's own assertion
    assert "RankFailure: another rank failed" in out  # rank 1's verdict, gathered
    # the next test ran in step (each rank's summary; Open MPI 5 may forward one rank's only)
    assert "1 failed, 1 passed" in out, out


def test_an_unguarded_rank0_failure_is_stopped_by_the_timeout():
    done, elapsed_s = _session("-k", "unguarded or in_step")
    out = done.stdout + done.stderr
    assert done.returncode != 0 and elapsed_s < 90, (elapsed_s, out)
    # the rank-0 failure, then rank 0 waits in the next test for a rank 1 still in the Barrier:
    # the timeout stops the session and prints the stacks of the waiting ranks
    assert out.count("+ Timeout +") >= 2, out  # both ranks' stacks were dumped
    # rank 1's stack is in the Barrier; rank 0's waiting frame depends on the mpi4py version
    # (the next test's sendrecv with mpi4py 3, a frame inside mpi4py with mpi4py 4)
    assert "comm.Barrier()" in out, out
