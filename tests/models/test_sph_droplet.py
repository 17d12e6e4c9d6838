"""The SPH droplet coupled two-way to the FE substrate (--model sph)."""

from __future__ import annotations

import math

import h5py
import numba
import numpy as np
import pytest
from mpi4py import MPI

from ancm_fenicsx.config import load_case
from ancm_fenicsx.runner import RunInterrupted, run
from sph import run_rigid_wall
from tests.conftest import REPO

R0, U0, RHO, NU = 1.5e-3, 2.0, 815.546, 1e-6
COARSE = [
    "sph.dx_m=1.875e-4",  # R0/8
    "substrate.length_m=8e-3",
    "substrate.width_m=8e-3",
    "substrate.height_m=3e-3",
    "substrate.h_top_m=250e-6",
    "substrate.h_bottom_m=300e-6",
    "run.output_times_s=[1e-4, 2e-4]",
]


def smoothed(t, f, window=1e-4, grid=None):
    """Force averaged over a sliding window, sampled on ``grid``."""
    grid = np.linspace(window, t[-1] - window / 2, 200) if grid is None else grid
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
    lo, hi = grid - window / 2, grid + window / 2
    return grid, (np.interp(hi, t, cum) - np.interp(lo, t, cum)) / window


def run_sph(case, out, comm, t_end_s, verbose=False):
    """The coupled SPH model run to ``t_end_s``."""
    return run(case.with_overrides({"run.end_time_s": t_end_s}), "sph", out, comm, verbose=verbose)


def history(path):
    with h5py.File(path / "history.h5", "r") as f:
        return {
            k: f[k][()]
            for k in (
                "time",
                "force/applied",
                "force/surface",
                "probes/uz",
                "droplet/momentum_z",
                "droplet/momentum_balance",
            )
        }


def test_coupled_run_writes_outputs_and_balances_momentum(shared_tmp, comm):
    out = shared_tmp / "sph"
    summary = run_sph(
        load_case(REPO / "cases/case1.toml", COARSE), out, comm, t_end_s=3e-4, verbose=False
    )
    h = history(out)
    p0 = h["droplet/momentum_z"][0]
    # action = reaction every step: the droplet's momentum loss equals the impulse on the face
    assert np.abs(h["droplet/momentum_balance"]).max() <= 1e-12 * p0
    assert summary["droplet_momentum_lost_kg_m_s"] > 0.1 * p0  # it really hit the face
    assert h["force/applied"].max() > 0 and h["probes/uz"][-1, 0] > 0  # pushes down
    assert summary["max_penetration_m"] < 0.05 * 1.875e-4
    assert summary["sph_sound_speed_m_s"] == pytest.approx(40.0)
    assert (out / "droplet.xdmf").exists()
    if comm.rank == 0:
        with h5py.File(out / "droplet.h5", "r") as f:
            assert sorted(f) == ["t000", "t001"]
            assert f["t000/x_m"].shape == (summary["sph_particles"], 3)


def test_stiff_substrate_approaches_rigid_wall(shared_tmp, comm):
    # E = 50 MPa deflects ~1000 x less than case 1: the coupled contact force must follow the
    # rigid-wall one with the same droplet and contact law (nu = 0.3 keeps c_p and so the FE
    # step moderate; the wall stiffness is what matters)
    t_end = 6e-4
    case = load_case(
        REPO / "cases/case1.toml",
        COARSE + ["substrate.youngs_modulus_Pa=5e7", "substrate.poisson_ratio=0.3"],
    )
    out = shared_tmp / "stiff"
    summary = run_sph(case, out, comm, t_end_s=t_end, verbose=False)
    h = history(out)
    threads = numba.get_num_threads()
    numba.set_num_threads(1 if comm.size > 1 else threads)
    try:
        rigid = run_rigid_wall(R0, U0, RHO, NU, end_time_s=t_end, params=case.sph_parameters)
    finally:
        numba.set_num_threads(threads)
    grid, fc = smoothed(h["time"], h["force/applied"])
    _, fr = smoothed(rigid.time_s, rigid.force_N, grid=grid)
    # 0.1 ms averages (the raw force carries the particles' impacts, docs/sph.md)
    assert np.abs(fc - fr).max() <= 0.05 * fr.max()
    assert summary["impulse_contact_N_s"] == pytest.approx(rigid.impulse_N_s, rel=0.02)


def test_one_and_two_ranks_agree(shared_tmp, comm):
    if comm.size == 1:
        pytest.skip("compares COMM_SELF with COMM_WORLD: runs in the 2-rank session")
    case = load_case(REPO / "cases/case1.toml", COARSE)
    run_sph(case, shared_tmp / "world", comm, t_end_s=2e-4, verbose=False)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        run_sph(case, shared_tmp / f"self{comm.rank}", MPI.COMM_SELF, t_end_s=2e-4, verbose=False)
    finally:
        numba.set_num_threads(threads)
    comm.Barrier()
    a, b = history(shared_tmp / "world"), history(shared_tmp / f"self{comm.rank}")
    for key in ("force/applied", "force/surface", "probes/uz", "droplet/momentum_z"):
        scale = np.abs(a[key]).max()
        assert scale > 0
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-9 * scale)


def test_energy_gain_stops_every_rank_with_the_reason(shared_tmp, comm, monkeypatch):
    # an unstable contact shows as energy the coupled system cannot have: the droplet's kinetic
    # energy is made to jump after 0.1 ms; rank 0 sees it, every rank stops at the same step
    import json

    from sph.solver import DropletSolver

    real = DropletSolver.kinetic_energy_J

    def fake(self):
        return real(self) * (3.0 if self.time_s > 1e-4 else 1.0)

    monkeypatch.setattr(DropletSolver, "kinetic_energy_J", fake)
    out = shared_tmp / "unstable"
    case = load_case(REPO / "cases/case1.toml", COARSE)
    with pytest.raises(RunInterrupted):
        run_sph(case, out, comm, t_end_s=3e-4, verbose=False)
    if comm.rank == 0:
        s = json.loads((out / "summary.json").read_text())
        assert s["status"] == "unstable" and "gained energy" in s["message"]
        assert 0.9e-4 < s["end_time_s"] < 1.3e-4  # the step whose droplet passed 0.1 ms
        with h5py.File(out / "history.h5", "r") as f:
            assert not f.attrs["complete"] and f.attrs["status"] == "unstable"


@pytest.mark.parametrize(
    "case, dx_m, refused",
    [
        ("case5", 1.25e-4, True),  # (815.546 * 4 / 4740) * 1 = 0.688: gained energy at 0.47 ms
        ("case5", 9.375e-5, False),  # 0.516: ran stable to 3 ms
        ("case4", 1.25e-4, False),  # 0.326
    ],
)
def test_a_contact_that_dimples_the_face_is_refused_up_front(case, dx_m, refused, capsys, comm):
    from ancm_fenicsx.cli import main as cli_main
    from ancm_fenicsx.config import indentation_number
    from ancm_fenicsx.runner import model_for

    c = load_case(REPO / f"cases/{case}.toml", [f"sph.dx_m={dx_m}"])
    s = c.substrate
    expected = RHO * U0**2 / s.youngs_modulus_Pa * dx_m / s.h_top_m  # by hand
    assert indentation_number(c) == pytest.approx(expected, rel=1e-12)
    if not refused:
        assert model_for("sph", c)[0].name == "sph"
        return
    argv = ["run", str(REPO / f"cases/{case}.toml"), "--model", "sph", "--quiet"]
    argv += ["--set", f"sph.dx_m={dx_m}", "--out", "/nonexistent/never-written"]
    assert cli_main(argv) == 2
    if comm.rank == 0:
        err = capsys.readouterr().err
        assert "indentation number" in err and "0.69" in err and "dx_m <= " in err


@pytest.mark.parametrize(
    "move, expected",
    [
        (None, ""),
        (("x", 1, 2, 0.30), "the nodes of x = 0.125 and 0.25 mm now at x = 0.3 and 0.25 mm"),
        (("y", 2, 1, 0.26), "the nodes of y = 0.125 and 0.25 mm now at y = 0.26 and 0.25 mm"),
    ],
    ids=["reference", "row", "column"],
)
def test_the_3d_face_grid_fold_names_the_crossed_nodes(move, expected):
    # the 3D coupler's fold test on a 4 x 4 face grid (spacing 125 um): a node moved past its
    # neighbour along a row (x) or a column (y) is a fold, named by its reference coordinates
    from ancm_fenicsx.models.sph_droplet import SPHCoupler

    c = SPHCoupler.__new__(SPHCoupler, None)
    xs = np.arange(4) * 0.125e-3
    gx, gy = np.meshgrid(xs, xs, indexing="xy")
    c.X_ref = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(16)])
    c._grid_shape = (4, 4)
    c._inv_dx, c._inv_dy = np.full((4, 3), 1 / 0.125e-3), np.full((3, 4), 1 / 0.125e-3)
    c._stretch_x, c._stretch_y = np.empty((4, 3)), np.empty((3, 4))
    c.X0 = c.X_ref.copy()
    stretch, where_m = 1.0, 0.0
    if move is not None:
        axis, i, j, value_mm = move
        c.X0[j * 4 + i, "xy".index(axis)] = value_mm * 1e-3
        stretch = (0.25 - value_mm) / 0.125  # (the moved node against the next one)
        where_m = math.hypot(0.125e-3 * i, 0.125e-3 * j)
    got, at = c._face_stretch()
    assert got == pytest.approx(stretch, rel=1e-12) and at == pytest.approx(where_m, abs=1e-15)
    assert c._face_fold().startswith(expected) and (c._face_fold() == "") == (move is None)
