"""End to end: the case script writes the documented outputs; bad input and interruptions."""

from __future__ import annotations

import json
import math
import re
import signal

import h5py
import numpy as np
import pytest

from ancm_fenicsx.cli import main as cli_main
from ancm_fenicsx.config import load_case
from ancm_fenicsx.runner import RunInterrupted, StopFlag, run
from ancm_fenicsx.substrate import solver as solver_module
from tests.conftest import REPO, all_ranks_agree


def run_case_main(argv):
    """``cases/run_case.py ARGV``, i.e. ``ancm run ARGV``."""
    return cli_main(["run", *argv])


def run_ancm(case, out, comm, t_end_s, quarter=False, verbose=False):
    overrides = {"run.end_time_s": t_end_s, "run.quarter": quarter}
    return run(case.with_overrides(overrides), "ancm", out, comm, verbose=verbose)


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
def test_case1_writes_all_outputs(shared_tmp, quarter, capsys, comm):
    out = shared_tmp / ("quarter" if quarter else "full")
    argv = [str(REPO / "cases/case1.toml"), "--out", str(out), "--t-end", "1e-4"]
    argv += ["--quarter"] if quarter else []
    for item in COARSE:
        argv += ["--set", item]
    assert run_case_main(argv) == 0
    printed = capsys.readouterr().out
    if comm.rank == 0:  # counts, then progress lines: step, simulated time, wall time, ETA
        assert "hexahedra" in printed and "dofs on" in printed
        assert re.search(r"step +\d+/\d+ +t = +[\d.]+ ms +wall +[\d.]+ s +ETA +[\d.]+ s", printed)
    else:
        assert printed == ""  # rank 0 alone prints
    case = load_case(REPO / "cases/case1.toml", COARSE + ["run.end_time_s=1e-4"])
    case = case.with_overrides({"run.quarter": quarter})
    with h5py.File(out / "history.h5", "r") as f:
        for name, unit in DATASETS.items():
            assert name in f and f[name].attrs["units"] == unit
        n = f["time"].shape[0]
        assert n > 10 and f["probes/uz"].shape == (n, 5)
        assert f.attrs["complete"] and f.attrs["status"] == "complete"
        for key, value in case.flat().items():  # every case parameter
            stored = f.attrs[key]
            if value is None:  # an automatic choice (the time step, no step cap)
                assert stored == "none"
            elif isinstance(value, list):
                np.testing.assert_array_equal(stored, value)
            else:
                assert stored == value, key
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
    for key in ("peak_applied_force_time_s", "peak_surface_force_time_s"):
        assert 0 < summary[key] <= t[-1]
    for probe, radius in zip(summary["probes"], case.run["probe_radii_m"], strict=True):
        assert probe["radius_m"] == radius
        for key in ("max_depression", "max_elevation"):
            assert probe[f"{key}_m"] >= 0 and 0 <= probe[f"{key}_time_s"] <= t[-1]
    assert summary["probes"][0]["max_depression_m"] == pytest.approx(uz0.max(), rel=1e-12)
    xdmf = (out / "fields.xdmf").read_text()
    assert "displacement" in xdmf and "von_mises" in xdmf and (out / "fields.h5").exists()
    assert len(summary["field_output_times_s"]) == 2


@pytest.mark.parametrize("model", ["ancm", "ancm-ga"])
def test_max_steps_and_model_options(shared_tmp, model):
    out = shared_tmp / f"steps-{model}"
    argv = [str(REPO / "cases/case1.toml"), "--model", model, "--out", str(out)]
    argv += ["--quarter", "--t-end", "1e-4", "--max-steps", "7", "--quiet"]
    for item in COARSE:
        argv += ["--set", item]
    assert run_case_main(argv) == 0
    with h5py.File(out / "history.h5", "r") as f:
        assert f.attrs["model"] == model
        assert f["time"].shape[0] == 8  # t = 0 and 7 steps
    assert json.loads((out / "summary.json").read_text())["n_steps"] == 7


@pytest.mark.parametrize("fraction", [0.5, 2.0])
def test_max_dt_caps_the_automatic_step(shared_tmp, fraction):
    # the automatic step is min(max_dt_s, dt_safety x stable): a cap below it is the step, one
    # above it leaves the automatic step alone
    out = shared_tmp / f"auto-{fraction}"
    argv = [str(REPO / "cases/case1.toml"), "--quarter", "--t-end", "1e-4", "--max-steps", "3"]
    argv += ["--quiet"]
    argv += sum((["--set", item] for item in COARSE), [])
    assert run_case_main([*argv, "--out", str(out / "auto")]) == 0
    auto = json.loads((out / "auto/summary.json").read_text())
    cap = fraction * auto["dt_s"]
    assert auto["dt_s"] <= 0.9 * auto["stable_step_s"]  # the automatic step, uncapped
    assert run_case_main([*argv, "--out", str(out / "cap"), "--set", f"run.max_dt_s={cap!r}"]) == 0
    capped = json.loads((out / "cap/summary.json").read_text())
    assert capped["dt_s"] == (cap if fraction < 1 else auto["dt_s"])


@pytest.mark.parametrize("suffix", [".csv", ".h5"])
def test_tabulated_load_runs_like_the_analytical_one(shared_tmp, comm, suffix):
    """A case with ``[load] model = "table"`` fed eq. (2)'s own table, a path relative to the
    case file, gives the analytical run's forces and displacements."""
    from ancm_fenicsx.loads.case_load import case_pressure_load
    from ancm_fenicsx.loads.table import write_load_table

    dt, t_end = 1.0e-6, 1.0e-4
    base = [*COARSE, f"run.dt_s={dt!r}", f"run.end_time_s={t_end!r}"]
    analytical = load_case(REPO / "cases/case1.toml", base)
    case_path = shared_tmp / f"table{suffix[1:]}.toml"
    with all_ranks_agree(comm):
        if comm.rank == 0:  # the case file and its table side by side
            case_path.write_text((REPO / "cases/case1.toml").read_text())
            # time nodes at the step times (exact in t); dr = 5 um in r
            t_nodes = np.arange(0.0, t_end + 3 * dt, dt)
            write_load_table(
                case_pressure_load(analytical),
                t_nodes,
                np.linspace(0, 3e-3, 601),
                shared_tmp / f"p{suffix}",
            )
    tabulated = load_case(case_path, [*base, "load.model=table", f"load.table_path=p{suffix}"])
    runs = {}
    for name, case in (("analytical", analytical), ("table", tabulated)):
        out = shared_tmp / f"{name}{suffix}"
        run_ancm(case, out, comm, quarter=True, t_end_s=t_end, verbose=False)
        with h5py.File(out / "history.h5", "r") as f:
            runs[name] = {k: f[k][()] for k in ("time", "force/applied", "probes/uz")}
    a, b = runs["analytical"], runs["table"]
    np.testing.assert_array_equal(a["time"], b["time"])
    # Eq. (2) jumps (integrably singular) at the front r_max. Away from it the two loads agree
    # to the r-interpolation error; a quadrature point within one 5 um cell of the front gets
    # the table's linear ramp instead, and on this coarse face (375 um quads) one point carries
    # 10-35 % of the force on the step the front crosses it. So most steps agree closely
    # (measured: 85 % within 1e-3 F_max), and the impulse and the displacements, which
    # integrate those spikes, agree to 0.06 % and 0.5-2.5 % (the centre, the shallowest
    # history early on, is the worst).
    fa, fb = a["force/applied"], b["force/applied"]
    assert np.mean(np.abs(fb - fa) <= 1e-3 * np.abs(fa).max()) > 0.8
    assert np.sum(fb) * dt == pytest.approx(np.sum(fa) * dt, rel=1e-2)
    uz_a, uz_b = a["probes/uz"], b["probes/uz"]
    np.testing.assert_array_less(np.abs(uz_b - uz_a).max(0), 0.05 * np.abs(uz_a).max(0))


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


@pytest.mark.serial
def test_stop_flag_catches_sigterm():
    with StopFlag() as flag:
        signal.raise_signal(signal.SIGTERM)
        assert flag.raised and flag.signal_name == "SIGTERM"


def coarse_case():
    return load_case(REPO / "cases/case1.toml", COARSE)


def test_interrupted_run_is_marked_incomplete(shared_tmp, monkeypatch, comm):
    original = solver_module.ExplicitSolver.step

    def step(self, f_ext=None, stop=False, checkpoint=False):
        # rank 0 alone "receives the signal" at step 20: the flag must stop every rank
        stop = stop or (self.step_index == 20 and comm.rank == 0)
        return original(self, f_ext, stop, checkpoint)

    monkeypatch.setattr(solver_module.ExplicitSolver, "step", step)
    out = shared_tmp / "interrupted"
    with pytest.raises(RunInterrupted, match="stopped by a signal at step 20"):
        run_ancm(coarse_case(), out, comm, t_end_s=1e-4, verbose=False)
    with h5py.File(out / "history.h5", "r") as f:
        assert not f.attrs["complete"] and f.attrs["status"] == "interrupted"
        assert f["time"].shape[0] == 21
    assert json.loads((out / "summary.json").read_text())["complete"] is False


def test_energy_blow_up_stops_the_run_naming_the_step(shared_tmp, monkeypatch, comm):
    # a step 1.3 x above the stable limit, let through: the highest mode grows ~4.5x per step
    monkeypatch.setattr(solver_module.ExplicitSolver, "check_time_step", lambda self, dt: None)
    case = load_case(REPO / "cases/case1.toml", COARSE)
    from ancm_fenicsx.runner import build_solver

    solver, _ = build_solver(case, comm)
    dt = 1.3 * solver.stable.limit_s
    out = shared_tmp / "blow-up"
    overridden = load_case(REPO / "cases/case1.toml", [*COARSE, f"run.dt_s={dt!r}"])
    # measured: the energy guard fires at step 18, before the displacement guard would
    with pytest.raises(RunInterrupted, match=r"energy blow-up at step \d+ .*unstable time step"):
        run_ancm(overridden, out, comm, t_end_s=1e-4, verbose=False)
    with h5py.File(out / "history.h5", "r") as f:
        assert f.attrs["status"] == "blow-up" and not f.attrs["complete"]
        assert np.all(np.isfinite(f["energy/strain"][()]))  # stopped before any overflow


def test_nan_stops_the_run_naming_the_step(shared_tmp, monkeypatch, comm):
    from ancm_fenicsx.loads.analytical import AnalyticalLoad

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


def test_compiler_info_lines_are_silenced_and_warnings_kept():
    import logging

    from ancm_fenicsx.cli import quiet_compiler_logs

    quiet_compiler_logs()
    handlers = logging.getLogger().handlers
    assert handlers  # ffcx's basicConfig: the handler the compiler's gcc lines went to
    for level, shown in ((logging.INFO, False), (logging.WARNING, True), (logging.ERROR, True)):
        record = logging.LogRecord("root", level, __file__, 1, "gcc ...", None, None)
        assert all(bool(h.filter(record)) == shown for h in handlers)


@pytest.mark.parametrize(
    "argv, key, value",
    [
        (["--quarter"], "run.quarter", True),
        (["--t-end", "5e-5"], "run.end_time_s", 5e-5),
        (["--max-steps", "3"], "run.max_steps", 3),
    ],
)
def test_shorthands_are_the_case_keys_they_stand_for(shared_tmp, argv, key, value):
    out = shared_tmp / key
    args = [str(REPO / "cases/case1.toml"), "--out", str(out), "--quiet", "--t-end", "1e-4"]
    for item in COARSE:
        args += ["--set", item]
    assert run_case_main(args + argv) == 0
    with h5py.File(out / "history.h5", "r") as f:
        assert f.attrs[key] == value


def test_a_run_too_long_to_hold_is_refused_before_it_starts(shared_tmp, capsys, comm):
    # 1000 s at the coarse mesh's ~2.9 us step: 3.5e8 steps, whose history (in memory) would
    # not fit; refused with the key named, nothing written
    out = shared_tmp / "long"
    argv = [str(REPO / "cases/case1.toml"), "--out", str(out), "--quarter", "--t-end", "1e3"]
    argv += [a for item in [*COARSE, "load.end_time_s=2e-4"] for a in ("--set", item)]
    assert run_case_main(argv) == 2
    if comm.rank == 0:
        err = capsys.readouterr().err
        assert "[run] end_time_s = 1000.0" in err and "more than 1e+08" in err
    assert not out.exists()
