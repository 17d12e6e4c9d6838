"""DropletSolver (sph.solver): rest state, free flight, energy, determinism, parameters."""

import numba
import numpy as np
import pytest

from sph import DropletSolver, SPHParameters, make_block, make_droplet

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial

RHO = 815.546
R0 = 1.5e-3
U0 = 2.0
NU = 1e-6


def _tait_internal_energy(solver):
    """sum_i m_i e(rho_i) with de = p / rho^2 drho and e(rho0) = 0 (J)."""
    b = solver.rho0_kg_m3 * solver.c0_m_s**2 / 7.0
    r0 = solver.rho0_kg_m3
    rho = solver.rho_kg_m3
    e = b * (rho**6 / (6.0 * r0**7) + 1.0 / rho) - b * (1.0 / (6.0 * r0) + 1.0 / r0)
    return float((solver.mass_kg * e).sum())


def test_parameters_defaults_and_mapping():
    p = SPHParameters().resolve(R0, U0, RHO)
    assert p.dx_m == pytest.approx(R0 / 24)
    assert p.sound_speed_m_s == pytest.approx(20.0 * U0)  # 10 x (2 U0)
    assert p.contact_distance_m == pytest.approx(0.5 * p.dx_m)
    mass = RHO * p.dx_m**3
    assert p.contact_stiffness_N_m == pytest.approx(mass * p.sound_speed_m_s**2 / p.dx_m**2)
    q = SPHParameters.from_mapping({"dx_m": 1e-4, "sound_speed_m_s": 50, "delta": 0.05})
    assert (q.dx_m, q.sound_speed_m_s, q.delta) == (1e-4, 50.0, 0.05)
    with pytest.raises(KeyError):
        SPHParameters.from_mapping({"dx": 1e-4})


def test_droplet_geometry():
    dx = R0 / 8
    d = make_droplet(R0, dx, U0, RHO)
    # Nearest particles exactly one dx from the face z = 0, centre at -(R0 + dx/2).
    assert d.x_m[:, 2].max() == pytest.approx(-dx, abs=1e-15)
    assert d.center_m[2] == pytest.approx(-(R0 + 0.5 * dx), abs=1e-15)
    assert np.all(np.linalg.norm(d.x_m - d.center_m, axis=1) < R0)
    # Lattice volume within 3 % of the sphere at R0/8 (surface-cell error ~ 3 dx / R0 / 8).
    assert d.n_particles * dx**3 == pytest.approx(4.0 / 3.0 * np.pi * R0**3, rel=0.03)
    assert np.all(d.v_m_s == np.array([0.0, 0.0, U0]))
    assert np.all(d.mass_kg == RHO * dx**3)


def test_block_at_rest_stays_at_rest():
    dx = 1e-4
    block = make_block((8, 7, 6), dx, RHO)
    params = SPHParameters(dx_m=dx, sound_speed_m_s=40.0).resolve(R0, U0, RHO)
    s = DropletSolver(block, RHO, NU, params)
    x0 = s.x_m.copy()
    for _ in range(20):
        s.step(s.compute_dt())
    # rho = rho0 everywhere gives p = 0 exactly and v_ij = 0 gives zero rates: exact rest,
    # free surface included.
    assert np.array_equal(s.x_m, x0)
    assert not np.any(s.v_m_s)
    assert np.all(s.rho_kg_m3 == RHO)
    assert s.max_pressure_Pa() == 0.0


def test_free_flight_keeps_momentum_and_shape():
    dx = R0 / 6
    s = DropletSolver.from_droplet(R0, U0, RHO, NU, SPHParameters(dx_m=dx))
    x0 = s.by_id(s.x_m)
    p0 = s.momentum_kg_m_s()
    for _ in range(50):
        s.step(s.compute_dt())
    # Uniform velocity: all pair terms vanish, so momentum is conserved exactly and the
    # droplet translates rigidly; the only error is the round-off of x += dt v (1e-15 m).
    # The lists were rebuilt on the way (every particle moved by more than the skin), so the
    # particles were re-stored in cell order: by_id keeps each particle's identity.
    assert s.n_neighbour_builds > 1
    assert np.array_equal(s.momentum_kg_m_s(), p0)
    disp = s.by_id(s.x_m) - x0
    assert np.abs(disp - np.array([0.0, 0.0, U0 * s.time_s])).max() < 1e-14
    assert s.kinetic_energy_J() == pytest.approx(0.5 * s.total_mass_kg() * U0**2, rel=1e-14)


def test_integrator_conserves_energy_in_a_collision():
    # Two droplets colliding head-on (a free-slip mirror plane, no contact law involved),
    # inviscid and without delta-SPH diffusion: KE + Tait internal energy must stay constant.
    # The staggered density update keeps the drift at 0.7 % over 0.3 ms at R0/6 (about
    # 4 acoustic periods; tolerance 2 %); updating rho in the kicks together with v instead
    # made it grow by more than 100 % within 0.2 ms.
    dx = R0 / 6
    a = make_droplet(R0, dx, U0, RHO, gap_m=0.5 * dx)
    b = make_droplet(R0, dx, U0, RHO, gap_m=0.5 * dx)
    b.x_m[:, 2] *= -1.0
    b.v_m_s[:, 2] *= -1.0
    a.x_m = np.vstack([a.x_m, b.x_m])
    a.v_m_s = np.vstack([a.v_m_s, b.v_m_s])
    a.mass_kg = np.concatenate([a.mass_kg, b.mass_kg])
    a.rho_kg_m3 = np.concatenate([a.rho_kg_m3, b.rho_kg_m3])
    params = SPHParameters(dx_m=dx, delta=0.0).resolve(R0, U0, RHO)
    s = DropletSolver(a, RHO, 0.0, params)
    e0 = s.kinetic_energy_J()
    ie_max = 0.0
    while s.time_s < 3e-4:
        s.step(s.compute_dt())
        ie_max = max(ie_max, _tait_internal_energy(s))
    e = s.kinetic_energy_J() + _tait_internal_energy(s)
    assert ie_max > 0.01 * e0  # the collision really compresses the liquid
    assert e == pytest.approx(e0, rel=0.02)
    assert np.abs(s.momentum_kg_m_s()).max() < 1e-15 * s.total_mass_kg() * U0 * 1e3


def _short_impact(threads):
    from sph import build_quad_bins, compute_contact, flat_quad_grid

    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        s = DropletSolver.from_droplet(R0, U0, RHO, NU, SPHParameters(dx_m=R0 / 6))
        X, q = flat_quad_grid(3 * R0, 2 * s.dx_m)
        law = s.contact_law
        bins = build_quad_bins(X, q, max(law.distance_m, law.search_depth_m))
        for _ in range(120):
            s.step(
                s.compute_dt(),
                lambda x, v: compute_contact(x, v, X, None, q, law, bins).particle_force_N,
            )
        return s.x_m.copy(), s.v_m_s.copy(), s.rho_kg_m3.copy()
    finally:
        numba.set_num_threads(before)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_results_do_not_depend_on_thread_count():
    one = _short_impact(1)
    two = _short_impact(2)
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a, b)


def test_time_step_limits():
    s = DropletSolver.from_droplet(R0, U0, RHO, NU, SPHParameters(dx_m=R0 / 6))
    lim = s.time_step_limits_s()
    # The default contact law must not need a smaller step than the acoustic CFL.
    assert lim["contact"] > lim["acoustic"]
    assert s.compute_dt() == pytest.approx(0.25 * s.h_m / (s.c0_m_s + U0))
    summary = s.summary()
    assert summary["c0_m_s"] == pytest.approx(40.0)
