"""The packed droplet (sph.packing): mass, shells, kernel-sum uniformity, rest state, cache."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sph import DropletSolver, SPHParameters
from sph.droplet import make_droplet, make_packed_droplet
from sph.kernel import wendland_c2_array
from sph.packing import fibonacci_shells, packed_offsets

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial

R0, U0, RHO, NU = 1.5e-3, 2.0, 815.546, 1e-6


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Each test packs into its own cache folder (nothing is read from or left in ~/.cache)."""
    monkeypatch.setenv("ANCM_CACHE_DIR", str(tmp_path / "cache"))


def _kernel_sum(x_m: np.ndarray, h_m: float) -> np.ndarray:
    """sum_j W(|x_i - x_j|, h) of every point (dense, for small sets)."""
    r = np.linalg.norm(x_m[:, None, :] - x_m[None, :, :], axis=2)
    return wendland_c2_array(r, h_m).sum(axis=1)


@pytest.mark.parametrize("n", [6, 8])
def test_shells_hold_the_sphere_volume(n):
    """Each shell holds its layer's volume, so K shells hold (4/3) pi K^3 volumes dx^3 to
    the rounding of the counts (at most 1/2 per shell: 0.06 % at K = 6)."""
    pts = fibonacci_shells(n)
    volume = 4.0 / 3.0 * math.pi * n**3
    assert abs(pts.shape[0] - volume) <= 0.5 * n
    r = np.linalg.norm(pts, axis=1)
    assert r.max() == pytest.approx(n - 0.5, abs=1e-12)  # the outer shell: R0 - dx/2


@pytest.mark.parametrize("n", [6, 8])
def test_packed_droplet_mass_and_placement(n):
    dx = R0 / n
    p = make_packed_droplet(R0, dx, U0, RHO)
    assert p.mass_kg.sum() == pytest.approx(RHO * 4.0 / 3.0 * math.pi * R0**3, rel=0.005)
    # particle volume m / rho0 within 0.5 % of dx^3 (the shells' counts, not the masses)
    assert p.mass_kg[0] / RHO == pytest.approx(dx**3, rel=0.005)
    assert p.x_m[:, 2].max() == pytest.approx(-dx, abs=1e-15)  # lowest particle one dx above
    assert np.all(np.linalg.norm(p.x_m - p.center_m, axis=1) < R0)
    assert np.all(p.v_m_s == np.array([0.0, 0.0, U0])) and np.all(p.rho_kg_m3 == RHO)


def test_relaxation_makes_the_interior_kernel_sum_uniform():
    """Where the kernel support is inside the droplet (r < R0 - 3 dx), the summation density
    sum_j m_j W_ij is what a packing makes uniform (Colagrossi et al.'s measure). Measured at
    R0/8: it spans 1.3 % of rho0 on the packed droplet against 14 % on the unrelaxed shells
    (and it is 1.0095 rho0 on the lattice, the sampling error of Wendland C2 at h = 1.3 dx),
    so 2 % and 5 times the packed spread separate a relaxed droplet from an unrelaxed one."""
    n = 8
    dx = R0 / n
    h = 1.3 * dx
    p = make_packed_droplet(R0, dx, 0.0, RHO)
    shells = fibonacci_shells(n) * dx
    deep = np.linalg.norm(p.x_m - p.center_m, axis=1) < R0 - 3 * dx
    packed = p.mass_kg[0] * _kernel_sum(p.x_m, h)[deep] / RHO
    deep_s = np.linalg.norm(shells, axis=1) < R0 - 3 * dx
    unrelaxed = p.mass_kg[0] * _kernel_sum(shells, h)[deep_s] / RHO
    assert packed.max() - packed.min() < 0.02
    assert np.abs(packed - 1.0).max() < 0.02
    assert unrelaxed.max() - unrelaxed.min() > 5.0 * (packed.max() - packed.min())


def test_packing_reduces_the_kernel_gradient_residual():
    _, report = packed_offsets(R0, R0 / 8, use_cache=False)
    assert report.final_residual < 0.2 * report.initial_residual


def test_packed_droplet_released_at_rest_stays_at_rest():
    """With rho = rho0 and v = 0 on every particle, continuity, delta-SPH, pressure and
    viscosity all vanish, so the droplet must stay exactly at rest for 0.1 ms: density within
    0.5 % of rho0 and speed below 1 % of U0. Fails if the packing hands over an inconsistent
    state (densities or masses not from rho0, overlapping particles pushed by the contact)."""
    # (c0 defaults to 20 U0, which is 0 at rest: give the case's value)
    params = SPHParameters(dx_m=R0 / 6, distribution="packed", sound_speed_m_s=20 * U0)
    s = DropletSolver.from_droplet(R0, 0.0, RHO, NU, params)
    while s.time_s < 1e-4:
        s.step(s.compute_dt())
    assert np.abs(s.rho_kg_m3 / RHO - 1.0).max() < 0.005
    assert s.max_speed_m_s() < 0.01 * U0


def test_the_cache_returns_the_same_droplet(tmp_path):
    a, ra = packed_offsets(R0, R0 / 6)
    b, rb = packed_offsets(R0, R0 / 6)  # from the cache
    assert np.array_equal(a, b) and ra == rb
    assert any((tmp_path / "cache" / "sph-packing").glob("*.npz"))


def test_lattice_and_packed_differ_only_in_the_positions():
    dx = R0 / 6
    lat, pk = make_droplet(R0, dx, U0, RHO), make_packed_droplet(R0, dx, U0, RHO)
    assert abs(pk.n_particles - lat.n_particles) < 0.03 * lat.n_particles
    assert pk.mass_kg.sum() == pytest.approx(RHO * 4 / 3 * math.pi * R0**3, rel=1e-12)
