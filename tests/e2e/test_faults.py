"""Faults from outside: signals to mpirun, kill -9 of a rank, a full disk.

Each test launches its own ``ancm run`` (under ``mpirun -n 2`` where it says so) and checks
what the shell sees, what the output folder holds, and that ``--restart`` then ends with the
histories of the uninterrupted run (1e-12 relative: the same ranks, the same partitioner; the
nodes are matched by coordinates, so a different partition is round-off only). They run in
the serial session: an ``mpirun`` cannot be started from inside an MPI job.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.serial  # launches its own mpirun: runs in the serial session

ANCM = str(Path(sys.executable).with_name("ancm"))
CASE = [
    "substrate.length_m=8e-3",
    "substrate.width_m=8e-3",
    "substrate.height_m=1.5e-3",
    "substrate.h_top_m=375e-6",
    "substrate.h_bottom_m=375e-6",
    "run.output_times_s=[]",
    "run.end_time_s=3e-3",  # about 1,050 steps
]
#: what the shell sees when mpirun forwards SIGTERM or SIGINT to the ranks (Open MPI 4.1 and
#: 5.0 alike), although every rank ends with 3 after writing its checkpoint
MPIRUN_SIGNALLED_RC = 1


def _command(out, ranks, *extra):
    argv = [ANCM, "run", str(REPO / "cases/case1.toml"), "--out", str(out), "--quiet"]
    for item in CASE + list(extra):
        argv += ["--set", item]
    if ranks > 1:
        argv = ["mpirun", "--allow-run-as-root", "-n", str(ranks), *argv]
    return argv


def _env():
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    env["OMPI_MCA_rmaps_base_oversubscribe"] = "1"
    return env


def _run(out, ranks, *extra, **kw):
    return subprocess.run(
        _command(out, ranks, *extra), env=_env(), capture_output=True, text=True, **kw
    )


def _wait_for_checkpoint(proc, out, step, timeout_s=120.0):
    """Wait until a checkpoint after ``step`` steps or more exists."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        names = [p.name for p in (out / "checkpoints").glob("step-*.json")]
        if any(int(n[5:14]) >= step for n in names):
            return
        if proc.poll() is not None:
            pytest.fail(f"the run ended before its checkpoint {step}: {proc.communicate()}")
        time.sleep(0.02)
    pytest.fail("no checkpoint appeared")


def _series(out):
    with h5py.File(out / "history.h5", "r") as f:
        return {k: f[k][()] for k in ("time", "force/surface", "probes/uz", "energy/strain")}


def _assert_same(a, b):
    for key in a:
        assert a[key].shape == b[key].shape, key
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-12 * np.abs(a[key]).max())


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run, serial and on 2 ranks."""
    root = tmp_path_factory.mktemp("faults")
    for ranks in (1, 2):
        r = _run(root / f"ref{ranks}", ranks, "run.checkpoint_interval_s=0")
        assert r.returncode == 0, r.stderr
    yield lambda ranks: _series(root / f"ref{ranks}")
    shutil.rmtree(root, ignore_errors=True)


@pytest.mark.parametrize(
    "ranks, sig, rc",
    [(1, signal.SIGTERM, 3), (1, signal.SIGINT, 3), (2, signal.SIGTERM, MPIRUN_SIGNALLED_RC),
     (2, signal.SIGINT, MPIRUN_SIGNALLED_RC)],
)  # fmt: skip
def test_a_signal_stops_with_a_checkpoint_and_the_restart_ends_the_run(
    tmp_path, reference, ranks, sig, rc
):
    out = tmp_path / "run"
    every_step = ["run.checkpoint_interval_s=1e-9"]
    proc = subprocess.Popen(
        _command(out, ranks, *every_step), env=_env(), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _wait_for_checkpoint(proc, out, 50)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == rc, err
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and "continue with --restart" in summary["message"]
    stopped_at = summary["n_steps"] + 1
    r = subprocess.run(
        _command(out, ranks, "run.checkpoint_interval_s=0") + ["--restart"],
        env=_env(), capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    done = json.loads((out / "summary.json").read_text())
    assert done["complete"] and done["restarted_at_step"] == stopped_at
    _assert_same(reference(ranks), _series(out))


def test_kill_9_of_one_rank_aborts_and_the_restart_goes_on(tmp_path, reference):
    out = tmp_path / "killed"
    cmd = _command(out, 2, "run.checkpoint_interval_s=1e-9")
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _wait_for_checkpoint(proc, out, 120)
    children = subprocess.run(
        ["pgrep", "-P", str(proc.pid)], capture_output=True, text=True
    ).stdout.split()
    assert len(children) == 2, children
    os.kill(int(children[-1]), signal.SIGKILL)
    proc.communicate(timeout=120)
    assert proc.returncode != 0  # mpirun aborts the job
    manifests = sorted((out / "checkpoints").glob("step-*.json"))
    newest = int(manifests[-1].name[5:14])
    with h5py.File(out / "history.h5", "r") as f:  # it opens, with every flushed step
        assert f.attrs["status"] == "running"
        assert f["time"].shape[0] >= newest  # flushed at every checkpoint
    r = subprocess.run(
        _command(out, 2, "run.checkpoint_interval_s=0") + ["--restart"],
        env=_env(), capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["restarted_at_step"] >= newest - 1
    _assert_same(reference(2), _series(out))


#: ``ancm`` with a file-size limit set after MPI's start-up (whose shared-memory files the
#: limit would break): every output file of the run is capped, as on a nearly full disk
_LIMITED = (
    "import sys, resource; from mpi4py import MPI; n = int(sys.argv.pop(1)); "
    "resource.setrlimit(resource.RLIMIT_FSIZE, (n, n)); "
    "from ancm_fenicsx.cli import main; sys.exit(main(sys.argv[1:]))"
)


def test_a_full_disk_is_a_clear_error_and_the_last_checkpoint_survives(tmp_path, reference):
    # the checkpoints grow with the history they hold: a file-size limit between the first
    # and the last one's size makes a checkpoint fail part-way, as a full disk would
    probe = tmp_path / "probe"
    r = _run(probe, 1, "run.checkpoint_interval_s=1e-9", "run.end_time_s=3e-4")
    assert r.returncode == 0, r.stderr
    first = (probe / "checkpoints").glob("*.rank0000.npz")
    size = max(p.stat().st_size for p in first)
    out = tmp_path / "full"
    limit = size + 4000  # about 30 more history rows than the probe's last checkpoint
    cmd = [sys.executable, "-c", _LIMITED, str(limit)]
    cmd += _command(out, 1, "run.checkpoint_interval_s=1e-9")[1:]
    r = subprocess.run(cmd, env=_env(), capture_output=True, text=True)
    assert r.returncode == 4, r.stderr
    assert "Traceback" not in r.stderr
    assert "File too large" in r.stderr
    assert not list((out / "checkpoints").glob("*.tmp"))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "write-error"
    r = subprocess.run(
        _command(out, 1, "run.checkpoint_interval_s=0") + ["--restart"],
        env=_env(), capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["restarted_at_step"] > 10
    _assert_same(reference(1), _series(out))
