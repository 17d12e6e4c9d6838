"""Geometry-aware ANCM (--model ancm-ga): follower load, arrival time, momentum bound."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from ancm_fenicsx.config import load_case
from ancm_fenicsx.io.results import moving_average
from ancm_fenicsx.loads.case_load import case_pressure_load
from ancm_fenicsx.models.base import LoadingContext
from ancm_fenicsx.models.face_load import FaceLoad
from ancm_fenicsx.models.geometry_aware import GeometryAwareLoad, droplet_momentum_kg_m_s
from ancm_fenicsx.runner import build_solver, run
from tests.conftest import REPO
from tests.helpers import QUARTER_BLOCK


def _case(n: int = 1, extra=()):
    return load_case(REPO / f"cases/case{n}.toml", QUARTER_BLOCK + list(extra))


def _context(case, solver, comm):
    return LoadingContext(
        case, solver.face, comm, REPO, lambda *a, **k: None, case_pressure_load(case), 4.0
    )


def _loads(case, comm, t_s):
    """The substrate, plain ANCM's load, the geometry-aware load and the state at ``t_s``."""
    solver, _ = build_solver(case, comm)
    ctx = _context(case, solver, comm)
    solver.state.t_s, solver.state.dt_s = t_s, 1e-6
    return solver, FaceLoad(ctx), GeometryAwareLoad(ctx)


@pytest.mark.parametrize("arrival", ["none", "local", "wetted-mean"])
@pytest.mark.parametrize("t_s", [1e-4, 6e-4])
def test_follower_load_on_the_undeformed_face_is_the_plain_load(comm, arrival, t_s):
    case = _case(1, [f"geometry_aware.arrival={arrival!r}"])
    solver, plain_load, ga_load = _loads(case, comm, t_s)
    plain = plain_load.nodal_force(solver.state).copy()
    ga = ga_load.nodal_force(solver.state)
    scale = comm.allreduce(float(np.abs(plain).max(initial=0.0)), op=MPI.MAX)
    assert scale > 0
    np.testing.assert_allclose(ga, plain, rtol=0, atol=1e-13 * scale)


def test_a_rigid_vertical_shift_changes_nothing_a_dilation_keeps_the_resultant(comm):
    case = _case(1, ["geometry_aware.arrival='none'", "geometry_aware.momentum_bound=false"])
    solver, plain_load, ga = _loads(case, comm, 6e-4)
    plain = plain_load.nodal_force(solver.state).copy()
    scale = comm.allreduce(float(np.abs(plain).max(initial=0.0)), op=MPI.MAX)
    # u = (0, 0, c): neither the area vectors nor the radii change
    u = solver.u_fn.x.array
    u[2::3] = 50e-6
    np.testing.assert_allclose(ga.nodal_force(solver.state), plain, rtol=0, atol=1e-13 * scale)
    # u = eps (x, y, 0): the face is a scaled copy; the z-resultant is the integral of p over the
    # current face, i.e. unchanged up to the quadrature error of the discontinuous eq. (2)
    # (the plain load matches eq. (4) to 0.2 % rms at this resolution: the tolerance is 1 %)
    xyz = solver.V.tabulate_dof_coordinates()
    u[:] = 0.0
    eps = 0.05
    u[0::3], u[1::3] = eps * xyz[:, 0], eps * xyz[:, 1]
    f = ga.nodal_force(solver.state)
    fz = comm.allreduce(float(f[2::3].sum()), op=MPI.SUM)
    fz0 = comm.allreduce(float(plain[2::3].sum()), op=MPI.SUM)
    assert fz == pytest.approx(fz0, rel=1e-2)
    # and it really is evaluated on the moved face: the radial load pattern is stretched (on
    # some rank: a rank may own no loaded face)
    differs = not np.allclose(f, plain, rtol=1e-3, atol=0)
    assert comm.allreduce(differs, op=MPI.LOR)


def test_a_folded_face_is_reported_as_the_loadings_failure(comm):
    case = _case(5, ["geometry_aware.follower=true"])
    solver, _, ga = _loads(case, comm, 1e-4)
    ga.nodal_force(solver.state)
    assert ga.failure() is None  # the undeformed face
    # u_x = -2 x mirrors the face in x: every quadrature point's (x_,xi x x_,eta)_z flips sign
    xyz = solver.V.tabulate_dof_coordinates()
    solver.u_fn.x.array[0::3] = -2.0 * xyz[:, 0]
    ga.nodal_force(solver.state)
    message = ga.failure()
    assert message is not None and "folded over at" in message and "follower = false" in message


@pytest.mark.slow
@pytest.mark.parametrize("follower", [True, False])
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_impulse_never_exceeds_the_droplet_momentum(shared_tmp, comm, n, follower):
    case = _case(n, [f"geometry_aware.follower={str(follower).lower()}", "run.end_time_s=1.6e-3"])
    out = shared_tmp / f"ga{n}-{follower}"
    s = run(case, "ancm-ga", out, comm, verbose=False)
    # every run completes on this coarse mesh (measured; on the paper's mesh case 5 with the
    # follower folds at 0.15 ms, docs/geometry_aware.md): a fold is checked by
    # test_a_folded_face_is_reported_as_the_loadings_failure
    assert s["complete"] and s["status"] == "complete"
    bound = droplet_momentum_kg_m_s(case)
    if comm.rank == 0:
        with h5py.File(out / "history.h5", "r") as f:
            t, force = f["time"][()], f["force/applied"][()]
        dt = t[1] - t[0]
        # the central-difference update receives exactly sum_n F_n dt
        assert force.sum() * dt <= bound * (1.0 + 1e-12)
        assert force.sum() * dt == pytest.approx(s["load_impulse_N_s"], rel=1e-12)
    # eqs. (2)-(3) as written carry 1.70 m U0 by 1.39 ms: the bound must have acted
    assert s["load_impulse_N_s"] == pytest.approx(bound, rel=1e-12)
    assert 0.5e-3 < s["momentum_bound_reached_at_s"] < 1.39e-3


@pytest.mark.parametrize("E", [1e7, 1e8])
def test_on_a_stiff_substrate_it_matches_plain_ancm(shared_tmp, comm, E):
    # Until the momentum bound acts (~0.9 ms) the corrections scale with the deformation: the
    # arrival shift with w / (U0 t), about 0.4 % at 10 MPa and 0.1 ms (2 % at 1 MPa, which the
    # docs/results.md reports), the follower with the surface slopes. Compared over a 25 us moving
    # average: a ring of face quadrature points entering the load's support one step earlier
    # or later makes a one-step jump of several % in the raw force (the discontinuity at
    # r_max), and the centre probe's mesh oscillation (docs/results.md) amplifies such timing
    # shifts.
    case = _case(1, [f"substrate.youngs_modulus_Pa={E}", "run.end_time_s=6e-4"])
    run(case, "ancm", shared_tmp / "plain", comm, verbose=False)
    run(case, "ancm-ga", shared_tmp / "ga", comm, verbose=False)
    if comm.rank == 0:
        h = {}
        for name in ("plain", "ga"):
            with h5py.File(shared_tmp / name / "history.h5", "r") as f:
                h[name] = (f["time"][()], f["force/surface"][()], f["probes/uz"][()])
        (t, f0, u0), (_, f1, u1) = h["plain"], h["ga"]

        def avg(y):
            return moving_average(t, y, 25e-6)

        assert np.abs(avg(f1) - avg(f0)).max() <= 0.01 * np.abs(f0).max()
        for j in range(u0.shape[1]):
            assert np.abs(avg(u1[:, j]) - avg(u0[:, j])).max() <= 0.01 * np.abs(u0).max()
