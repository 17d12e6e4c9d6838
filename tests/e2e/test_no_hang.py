"""A failure on one rank before a collective fails the 2-rank session in seconds, not a hang.

Runs ``rank_failure_demo.py`` under its own ``mpirun -n 2`` (so from the serial session, like
test_faults.py). Measured on the shared 2-core machine: the guarded pair 1.4 s, the unguarded
pair 12 s (the 10 s timeout of the test left waiting, and the start-up); the bound of 90 s
leaves room for a loaded machine and is far below the suite's 300 s per-test timeout.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.serial

DEMO = "tests/e2e/rank_failure_demo.py"


def _session(*args, reports=None):
    """The demo under its own ``mpirun -n 2``; with ``reports`` (a folder) each rank writes its
    JUnit report there as ``rank-N.xml`` (what each rank's pytest saw, whichever rank's output
    the launcher forwards: Open MPI 5's prterun may cut one rank's off at the end)."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    env.update(OMPI_MCA_rmaps_base_oversubscribe="1", PYTHONPATH=str(REPO))
    pytest_argv = [sys.executable, "-m", "mpi4py", "-m", "pytest", "-p", "no:cacheprovider"]
    pytest_argv += ["-q", "--color=no", DEMO, *args]
    argv = ["mpirun", "--allow-run-as-root", "-n", "2"]
    if reports is None:
        argv += pytest_argv
    else:  # the rank is known inside the rank only: a shell expands it there
        junit = f"--junitxml={shlex.quote(str(reports))}/rank-${{OMPI_COMM_WORLD_RANK}}.xml"
        argv += ["sh", "-c", " ".join(map(shlex.quote, pytest_argv)) + " " + junit]
    t0 = time.monotonic()
    done = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, timeout=180)
    return done, time.monotonic() - t0


def _outcomes(report: Path) -> dict[str, tuple[str, str]]:
    """Per test of a JUnit report: ``("passed" | "failed", the failure's message and text)``."""
    out = {}
    for case in ElementTree.parse(report).getroot().iter("testcase"):
        failure = case.find("failure")
        if failure is None:
            out[case.get("name")] = ("passed", "")
        else:
            out[case.get("name")] = ("failed", f"{failure.get('message')}\n{failure.text}")
    return out


def test_a_guarded_rank0_failure_fails_every_rank_and_the_session_goes_on(tmp_path):
    done, elapsed_s = _session("-k", "(guarded or in_step) and not unguarded", reports=tmp_path)
    assert done.returncode != 0 and elapsed_s < 90, (elapsed_s, done.stdout + done.stderr)
    ranks = [_outcomes(tmp_path / f"rank-{rank}.xml") for rank in (0, 1)]
    guarded = [r["test_guarded_rank0_failure"] for r in ranks]
    assert guarded[0][0] == "failed" and "rank 0's deliberate failure" in guarded[0][1]
    assert guarded[1][0] == "failed" and "RankFailure" in guarded[1][1]  # rank 1's verdict
    assert "another rank failed" in guarded[1][1]
    # the next test ran in step on both ranks
    assert [r["test_the_next_collective_is_in_step"][0] for r in ranks] == ["passed", "passed"]


def test_an_unguarded_rank0_failure_is_stopped_by_the_timeout():
    done, elapsed_s = _session("-k", "unguarded or in_step")
    out = done.stdout + done.stderr
    assert done.returncode != 0 and elapsed_s < 90, (elapsed_s, out)
    # the rank-0 failure, then rank 0 waits in the next test for a rank 1 still in the Barrier:
    # the timeout stops the session and prints the waiting rank's stack (both ranks' where
    # the launcher forwards both outputs whole; Open MPI 5's prterun may cut one off)
    assert "+ Timeout +" in out, out
    assert "comm.Barrier()" in out or "comm.sendrecv(" in out, out  # a waiting frame
