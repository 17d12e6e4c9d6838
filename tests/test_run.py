"""End to end: the case script writes the documented outputs; bad input and interruptions."""

from __future__ import annotations

import json
import math
import signal

import h5py
import numpy as np
import pytest

from ancm_fenicsx import solver as solver_module
from ancm_fenicsx.ancm import RunInterrupted, _StopFlag, run_ancm
from ancm_fenicsx.config import load_case
from cases.run_case import main as run_case_main
from tests.conftest import REPO

COARSE = [
    "substrate.length_m=6e-3",
    "substrate.width_m=6e-3",
    "substrate.height_m=1.5e-3",
    "substrate.h_top_m=375e-6",
    "substrate.h_bottom_m=375e-6",
    "run.output_times_s=[2e-5, 6e-5]",
    "run.progress_interval_s=0.01",
]

DATASETS = {
    "time": "s",
    "force/applied": "N",
    "force/surface": "N",
    "force/analytical": "N",
    "probes/radius": "m",
    "probes/uz": "m",
    "energy/kinetic": "J",
    "energy/strain": "J",
    "energy/external_work": "J",
    "energy/boundary_absorbed": "J",
    "energy/viscous": "J",
}


@pytest.mark.parametrize("quarter", [False, True])
def test_case1_writes_all_outputs(shared_tmp, quarter):
    out = shared_tmp / ("quarter" if quarter else "full")
    argv = [str(REPO / "cases/case1.toml"), "--out", str(out), "--t-end", "1e-4"]
    argv += ["--quarter"] if quarter else []
    for item in COARSE:
        argv += ["--set", item]
    assert run_case_main(argv) == 0
    with h5py.File(out / "history.h5", "r") as f:
        for name, unit in DATASETS.items():
            assert name in f and f[name].attrs["units"] == unit
        n = f["time"].shape[0]
        assert n > 10 and f["probes/uz"].shape == (n, 5)
        assert f.attrs["complete"] and f.attrs["status"] == "complete"
        assert f.attrs["substrate.youngs_modulus_Pa"] == 47400.0
        assert f.attrs["model"] == "ancm" and f.attrs["quarter"] == quarter
        for key in ("ranks", "package_version", "dolfinx_version", "dt_s"):
            assert key in f.attrs
        t, fa, fan = f["time"][()], f["force/applied"][()], f["force/analytical"][()]
        uz0 = f["probes/uz"][:, 0]
    assert t[-1] >= 1e-4 - 1e-12
    assert uz0[-1] > 0  # the centre is depressed: positive = depression
    # the applied resultant follows eq. (4) (coarse face: 3 x 3 points on 375 um quads)
    assert fa[-1] == pytest.approx(fan[-1], rel=0.1)
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "peak_applied_force_N",
        "peak_surface_force_N",
        "peak_surface_force_time_s",
        "energy_balance_error",
        "n_cells",
        "n_dofs",
        "n_steps",
        "dt_s",
        "wall_time_s",
        "ranks",
    ):
        assert key in summary
    assert len(summary["probes"]) == 5 and summary["energy_balance_error"] < 1e-10
    xdmf = (out / "fields.xdmf").read_text()
    assert "displacement" in xdmf and "von_mises" in xdmf and (out / "fields.h5").exists()
    assert len(summary["field_output_times_s"]) == 2


def test_bad_case_file_exits_with_its_error(shared_tmp, capsys, comm):
    argv = [
        str(REPO / "cases/case1.toml"),
        "--out",
        str(shared_tmp / "bad"),
        "--set",
        "substrate.poisson_ratio=0.5",
    ]
    assert run_case_main(argv) == 2
    if comm.rank == 0:
        assert "poisson_ratio = 0.5" in capsys.readouterr().err


def test_time_step_above_limit_exits_with_its_error(shared_tmp, capsys, comm):
    argv = [
        str(REPO / "cases/case1.toml"),
        "--out",
        str(shared_tmp / "dt"),
        "--t-end",
        "1e-4",
        "--set",
        "run.dt_s=1e-4",
    ]
    for item in COARSE:
        argv += ["--set", item]
    assert run_case_main(argv) == 2
    if comm.rank == 0:
        assert "above the stable limit" in capsys.readouterr().err


def test_stop_flag_catches_sigterm():
    with _StopFlag() as flag:
        signal.raise_signal(signal.SIGTERM)
        assert flag.raised and flag.signal_name == "SIGTERM"


def coarse_case():
    return load_case(REPO / "cases/case1.toml", COARSE)


def test_interrupted_run_is_marked_incomplete(shared_tmp, monkeypatch, comm):
    original = solver_module.ExplicitSolver.step

    def step(self, extra_force=None, stop=False):
        # rank 0 alone "receives the signal" at step 20: the flag must stop every rank
        return original(self, extra_force, stop or (self.step_index == 20 and comm.rank == 0))

    monkeypatch.setattr(solver_module.ExplicitSolver, "step", step)
    out = shared_tmp / "interrupted"
    with pytest.raises(RunInterrupted, match="stopped by a signal at step 20"):
        run_ancm(coarse_case(), out, comm, t_end_s=1e-4, verbose=False)
    with h5py.File(out / "history.h5", "r") as f:
        assert not f.attrs["complete"] and f.attrs["status"] == "interrupted"
        assert f["time"].shape[0] == 21
    assert json.loads((out / "summary.json").read_text())["complete"] is False


def test_nan_stops_the_run_naming_the_step(shared_tmp, monkeypatch, comm):
    from ancm_fenicsx.load import AnalyticalLoad

    original = AnalyticalLoad.pressure_Pa

    def poisoned(self, r_m, t_s, out=None):
        out = original(self, r_m, t_s, out)
        if t_s > 5e-5:
            out[:] = math.nan
        return out

    monkeypatch.setattr(AnalyticalLoad, "pressure_Pa", poisoned)
    out = shared_tmp / "nan"
    with pytest.raises(RunInterrupted, match=r"non-finite energy at step \d+"):
        run_ancm(coarse_case(), out, comm, t_end_s=1e-4, verbose=False)
    with h5py.File(out / "history.h5", "r") as f:
        assert f.attrs["status"] == "nan" and not f.attrs["complete"]
        assert np.all(np.isfinite(f["force/analytical"][()]))
