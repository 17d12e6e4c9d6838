"""Checkpoints and restarts: a stopped run continues as if it had never stopped.

The reference of every check is the same run without a stop: a restart must give its
histories to 1e-12 relative for ANCM and ANCM-GA (the FE update is deterministic for a given
partition, so the restart is exact up to round-off) and 1e-10 for the coupled SPH droplet
(the issue's tolerance; the droplet is restored bit for bit, lists included).
"""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest

from ancm_fenicsx.cli import main as cli_main
from ancm_fenicsx.config import load_case
from ancm_fenicsx.io.checkpoint import CheckpointError, RunLock
from ancm_fenicsx.runner import RunInterrupted, run
from tests.conftest import REPO, all_ranks_agree
from tests.e2e.test_run import COARSE as FE_COARSE
from tests.helpers import stop_on_rank0_during
from tests.models.test_sph_droplet import COARSE as SPH_BASE

# the coarse blocks of the run and coupled-SPH tests, with a field output later in the run
COARSE = [*FE_COARSE, "run.output_times_s=[2e-5, 6e-5, 1.5e-4]"]
SPH_COARSE = [*SPH_BASE, "run.output_times_s=[5e-5, 1e-4]"]
# model -> (case overrides, end time [s], step to stop after, relative tolerance)
RUNS = {
    "ancm": (COARSE, 2e-4, 37, 1e-12),  # 37: between the 2nd and 3rd field output
    "ancm-ga": (COARSE, 1.2e-3, 150, 1e-12),  # before the momentum bound acts (~0.9 ms)
    "sph": (SPH_COARSE, 1.5e-4, 61, 1e-10),  # 61: inside the droplet's first contact
    # the axisymmetric substrate, stopped between the 2nd and 3rd field output
    "ancm-axisymmetric": ([*COARSE, 'substrate.geometry="axisymmetric"'], 2e-4, 37, 1e-12),
}
#: run labels that are not model names
_MODEL_OF = {"ancm-axisymmetric": "ancm"}


def _model(label: str) -> str:
    return _MODEL_OF.get(label, label)


def _case(model: str, extra=()):
    overrides, t_end, _, _ = RUNS[model]
    return load_case(REPO / "cases/case1.toml", [*overrides, f"run.end_time_s={t_end}", *extra])


def _history(path):
    with h5py.File(path / "history.h5", "r") as f:
        out = {k: f[k][()] for k in _datasets(f)}
        out["attrs"] = dict(f.attrs)
    return out


def _datasets(f):
    names = []
    f.visititems(lambda name, obj: names.append(name) if isinstance(obj, h5py.Dataset) else None)
    return names


# series that are round-off residuals, compared on the scale of what they balance
_SCALE_OF = {"droplet/momentum_balance": "droplet/momentum_z"}


def _assert_same_history(a, b, rtol):
    assert a.keys() == b.keys()
    for key in a:
        if key == "attrs":
            continue
        assert a[key].shape == b[key].shape, key
        scale = np.abs(a[_SCALE_OF.get(key, key)]).max()
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=rtol * scale, err_msg=key)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Each model's uninterrupted run, computed once per model by every rank together (every
    rank calls ``reference(model)``, whatever it then checks) and cached for the module."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    root = tmp_path_factory.mktemp("reference") if comm.rank == 0 else None
    root = comm.bcast(root, root=0)
    done = {}

    def get(model):
        if model not in done:
            out = root / model
            case = _case(model, ["run.checkpoint_interval_s=0"])
            run(case, _model(model), out, comm, verbose=False)
            done[model] = out
        return done[model]

    yield get
    comm.Barrier()
    if comm.rank == 0:
        shutil.rmtree(root, ignore_errors=True)


def _interrupted(model, out, comm, monkeypatch, extra=()):
    """The run stopped by a signal after ``RUNS[model][2]`` steps (checkpoint on the stop)."""
    with monkeypatch.context() as m:
        stop_on_rank0_during(m, comm, RUNS[model][2])
        case = _case(model, ["run.checkpoint_interval_s=inf", *extra])
        with pytest.raises(RunInterrupted, match="continue with --restart"):
            run(case, _model(model), out, comm, verbose=False)
    return RUNS[model][2] + 1  # the checkpoint is after the step that saw the signal


@pytest.mark.parametrize("model", list(RUNS))
def test_restart_equals_uninterrupted(shared_tmp, comm, monkeypatch, reference, model):
    out = shared_tmp / model
    n_done = _interrupted(model, out, comm, monkeypatch)
    with all_ranks_agree(comm):  # before the collective run below
        if comm.rank == 0:
            partial = _history(out)
            assert partial["attrs"]["status"] == "interrupted"
            assert partial["time"].size == n_done
    s = run(_case(model), _model(model), out, comm, verbose=False, restart=True)
    assert s["complete"] and s["restarted_at_step"] == n_done
    # the continued run's time per step is of the steps it ran; its wall time adds the first's
    assert s["steps_this_process"] == s["n_steps"] + 1 - n_done
    per_step = s["loop_wall_time_this_process_s"] / s["steps_this_process"]
    assert s["seconds_per_step"] == pytest.approx(per_step, rel=1e-12)
    assert s["wall_time_s"] > s["wall_time_this_process_s"] > 0
    ref = reference(model)
    if comm.rank == 0:
        a, b = _history(ref), _history(out)
        _assert_same_history(a, b, RUNS[model][3])
        with h5py.File(ref / "section.h5") as fa, h5py.File(out / "section.h5") as fb:
            np.testing.assert_array_equal(fb["time_s"][()], fa["time_s"][()])
            scale = np.abs(fa["u_z"][()]).max()
            np.testing.assert_allclose(fb["u_z"][()], fa["u_z"][()], atol=RUNS[model][3] * scale)
        times = json.loads((ref / "summary.json").read_text())["field_output_times_s"]
        assert s["field_output_times_s"] == times and len(times) >= 2
        assert (out / "fields.xdmf").read_text().count("<Time ") == 2 * len(times)


def test_a_checkpoint_of_another_run_is_refused(shared_tmp, comm, monkeypatch):
    out = shared_tmp / "other"
    _interrupted("ancm", out, comm, monkeypatch)
    case = _case("ancm", ["substrate.youngs_modulus_Pa=2e4"])
    with pytest.raises(CheckpointError, match=r"substrate.youngs_modulus_Pa: 47400.0 -> 20000.0"):
        run(case, "ancm", out, comm, verbose=False, restart=True)
    with pytest.raises(CheckpointError, match="model: 'ancm' -> 'ancm-ga'"):
        run(_case("ancm"), "ancm-ga", out, comm, verbose=False, restart=True)
    comm.Barrier()
    with all_ranks_agree(comm):
        if comm.rank == 0:  # a manifest written by a run on another number of ranks
            manifest = next((out / "checkpoints").glob("*.json"))
            data = json.loads(manifest.read_text())
            data["spec"]["ranks"] += 1
            manifest.write_text(json.dumps(data))
    with pytest.raises(CheckpointError, match=f"ranks: {comm.size + 1} -> {comm.size}"):
        run(_case("ancm"), "ancm", out, comm, verbose=False, restart=True)


def test_restart_without_a_checkpoint_exits_2(shared_tmp, comm, capsys):
    argv = ["run", str(REPO / "cases/case1.toml"), "--restart", "--quiet"]
    argv += ["--out", str(shared_tmp / "none"), "--t-end", "1e-4"]
    for item in COARSE:
        argv += ["--set", item]
    assert cli_main(argv) == 2
    if comm.rank == 0:
        assert "no usable checkpoint to restart from" in capsys.readouterr().err


@pytest.mark.parametrize("damage", ["truncated", "corrupted", "manifest"])
def test_a_damaged_checkpoint_is_refused_and_the_previous_one_used(
    shared_tmp, comm, monkeypatch, reference, damage
):
    out = shared_tmp / damage
    # a checkpoint after every step, all kept: the newest is the one the stop wrote
    extra = ["run.checkpoint_interval_s=1e-9", "run.checkpoint_keep=0"]
    n_done = _interrupted("ancm", out, comm, monkeypatch, extra)
    comm.Barrier()
    with all_ranks_agree(comm):
        if comm.rank == 0:
            newest = out / "checkpoints" / f"step-{n_done:09d}.rank{comm.size - 1:04d}.npz"
            data = newest.read_bytes()
            if damage == "truncated":
                newest.write_bytes(data[: len(data) // 2])
            elif damage == "corrupted":
                newest.write_bytes(data[:100] + bytes([data[100] ^ 0xFF]) + data[101:])
            else:
                newest.with_name(f"step-{n_done:09d}.json").write_text('{"step": ')
    s = run(_case("ancm"), "ancm", out, comm, verbose=False, restart=True)
    assert s["restarted_at_step"] == n_done - 1  # the one before the damaged one
    ref = reference("ancm")  # collective: every rank, before the rank-0 check
    if comm.rank == 0:
        _assert_same_history(_history(ref), _history(out), 1e-12)


def test_a_second_run_on_the_same_folder_is_refused(shared_tmp, comm, capsys):
    out = shared_tmp / "busy"
    if comm.rank == 0:
        out.mkdir()
    comm.Barrier()
    lock = RunLock(out, comm)  # as a first run holds it for its length
    try:
        argv = ["run", str(REPO / "cases/case1.toml"), "--quiet", "--out", str(out)]
        argv += ["--t-end", "1e-4", *[a for item in COARSE for a in ("--set", item)]]
        assert cli_main(argv) == 2
        if comm.rank == 0:
            assert "another run" in capsys.readouterr().err
        assert not (out / "history.h5").exists()
    finally:
        lock.release()
