"""The initial axisymmetric droplet and the free droplet: mass, rest state, free flight."""

import math

import numpy as np
import pytest

from sph import SPHParameters
from sph.axisymmetric import AxisymmetricDropletSolver, make_axisymmetric_droplet

from .conftest import C0_M_S, DROPLET_MASS_KG, NU_M2_S, R0_M, RHO_KG_M3, U0_M_S

pytestmark = pytest.mark.serial  # the droplet is numba only: no MPI in it


@pytest.mark.parametrize("n_radius", [12, 24, 48])
def test_droplet_mass_is_the_spheres_and_placement_as_in_3d(n_radius):
    dx = R0_M / n_radius
    p = make_axisymmetric_droplet(R0_M, dx, U0_M_S, RHO_KG_M3)
    assert abs(p.mass_kg.sum() / DROPLET_MASS_KG - 1.0) < 1e-14
    assert np.all(p.x_m[:, 0] > 0.0) and np.all(p.x_m[:, 1] == 0.0)
    assert p.x_m[:, 2].max() == pytest.approx(-dx, rel=1e-12)  # nearest particle one dx off
    assert np.all(p.v_m_s[:, 2] == U0_M_S) and np.all(p.v_m_s[:, 0] == 0.0)
    # each ring stands for about dx^2 of the meridian plane: dA = m / (2 pi r rho0)
    area = p.mass_kg / (2.0 * math.pi * p.x_m[:, 0] * RHO_KG_M3)
    assert np.ptp(area) / area.mean() < 1e-12
    assert abs(area[0] / dx**2 - 1.0) < 0.02  # measured 0.3 % (R0/12) to 0.1 % (R0/48)
    # the half-disc's area: sum dA = pi R0^2 / 2 within the arcs' rounding
    assert abs(area.sum() / (0.5 * math.pi * R0_M**2) - 1.0) < 0.02


@pytest.mark.parametrize("seed", [1, 7])
def test_another_packing_seed_is_another_realisation_of_the_same_droplet(seed):
    # the default seed is the package's droplet, bit for bit; another seed moves the rings (a
    # different jitter before the relaxation) and keeps what the construction fixes: the
    # sphere's mass to round-off, the ring count, the nearest ring one dx off the wall
    from sph.axisymmetric.droplet import JITTER_SEED

    dx = R0_M / 24
    base = make_axisymmetric_droplet(R0_M, dx, U0_M_S, RHO_KG_M3)
    same = make_axisymmetric_droplet(R0_M, dx, U0_M_S, RHO_KG_M3, packing_seed=JITTER_SEED)
    other = make_axisymmetric_droplet(R0_M, dx, U0_M_S, RHO_KG_M3, packing_seed=seed)
    assert np.array_equal(base.x_m, same.x_m) and np.array_equal(base.mass_kg, same.mass_kg)
    assert other.n_particles == base.n_particles
    assert np.abs(other.x_m - base.x_m).max() > 0.1 * dx
    assert abs(other.mass_kg.sum() / DROPLET_MASS_KG - 1.0) < 1e-14
    assert other.x_m[:, 2].max() == pytest.approx(-dx, rel=1e-12)


def _run(solver, end_time_s):
    solver.compute_rates(None)
    while solver.time_s < end_time_s:
        solver.step(solver.compute_dt())


def _noisy_droplet(speed_m_s, noise_m_s, seed=1):
    s = AxisymmetricDropletSolver.from_droplet(
        R0_M, speed_m_s, RHO_KG_M3, NU_M2_S, SPHParameters(dx_m=R0_M / 24, sound_speed_m_s=C0_M_S)
    )
    rng = np.random.default_rng(seed)
    s.v_m_s[:, 0] += noise_m_s * rng.standard_normal(s.n_particles)
    s.v_m_s[:, 2] += noise_m_s * rng.standard_normal(s.n_particles)
    return s


@pytest.mark.parametrize("noise", [0.0, 0.005])
def test_droplet_at_rest_stays_at_rest(noise):
    # noise = 0: the initial state (p = 0, v = 0) is an exact equilibrium of the discrete
    # equations, so this checks that no term (hoop, mirror, viscous) creates motion; noise =
    # 0.5 % of U0 of random velocities (per component) exercises every term, the axis
    # included. Measured after 0.3 ms with the noise: largest |rho/rho0 - 1| 2.9e-5 (the same
    # within 2h of the axis), RMS speed 0.42 % of U0 (0.71 % at the start), largest 1.3 %.
    s = _noisy_droplet(0.0, noise * U0_M_S)
    _run(s, 3e-4)
    err = np.abs(s.rho_kg_m3 / RHO_KG_M3 - 1.0)
    near_axis = s.x_m[:, 0] < 2.0 * s.h_m
    assert near_axis.sum() > 40
    assert err.max() < 5e-3
    assert err[near_axis].max() < 5e-3
    rms = np.sqrt(np.mean(np.sum(s.v_m_s**2, axis=1)))
    assert rms < 0.01 * U0_M_S
    assert s.n_reflected == 0


def test_free_flight_conserves_mass_and_axial_momentum():
    # Random velocities of 5 % of U0 on top of U0 make every pair term act; the axial pair
    # forces are antisymmetric (module sph.axisymmetric.equations), so P_z is conserved to
    # round-off (measured 2e-16 relative after 0.1 ms).
    s = _noisy_droplet(U0_M_S, 0.05 * U0_M_S)
    m0 = s.by_id(s.mass_kg)
    p0 = s.momentum_kg_m_s()[2]
    _run(s, 1e-4)
    assert np.array_equal(s.by_id(s.mass_kg), m0)  # every ring keeps its mass, bit for bit
    assert s.total_mass_kg() == pytest.approx(DROPLET_MASS_KG, rel=1e-14)  # (summation order)
    assert abs(s.momentum_kg_m_s()[2] / p0 - 1.0) < 1e-13
    assert np.abs(s.acc_m_s2[:, 2]).max() > 1.0  # the forces did act
