"""Neighbour search (sph.nnps) and the SPH rates (sph.equations) against brute force."""

import numpy as np
import pytest

from sph.equations import (
    RECORD_WIDTH,
    NeighbourLists,
    ParticleArrays,
    continuity_pass,
    continuity_records_into,
    fluid_constants,
    fluid_rates,
    momentum_pass,
    momentum_pass_for,
    momentum_records_into,
    pair_lists,
    pressures,
)
from sph.nnps import (
    brute_force_neighbours,
    build_cell_list,
    cell_list_neighbours,
    neighbour_lists,
)

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial


@pytest.mark.parametrize("seed", [0, 1])
def test_cell_list_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (400, 3)) * np.array([1.0, 0.5, 0.2])
    radius = 0.17
    got = cell_list_neighbours(x, radius)
    ref = brute_force_neighbours(x, radius)
    for a, b in zip(got, ref, strict=True):
        assert np.array_equal(a, b)


def test_cell_list_grows_cells_for_stray_points():
    # One point far away would need a huge grid: the cells are enlarged instead, and
    # neighbours are still all found.
    rng = np.random.default_rng(3)
    x = np.vstack([rng.uniform(0.0, 1.0, (200, 3)), [[1e3, 1e3, 1e3]]])
    cl = build_cell_list(x, 0.1)
    assert cl.cell_size_m > 0.1
    assert int(np.prod(cl.dims)) <= 8 * x.shape[0] + 1000
    for a, b in zip(cell_list_neighbours(x, 0.1), brute_force_neighbours(x, 0.1), strict=True):
        assert np.array_equal(a, b)


def _reference_rates(x, v, rho, m, rho0, h, c0, nu, delta, alpha):
    """Dense O(N^2) NumPy evaluation of the documented formulas."""
    p = pressures(rho, rho0, c0)
    xij = x[:, None, :] - x[None, :, :]
    r = np.linalg.norm(xij, axis=2)
    q = r / h
    t = np.clip(1 - q / 2, 0, None)
    f = -21.0 / (16 * np.pi * h**5) * 5 * t**3  # (dW/dr)/r
    np.fill_diagonal(f, 0.0)
    gw = f[..., None] * xij
    vij = v[:, None, :] - v[None, :, :]
    drho = (m[None, :] * (vij * gw).sum(2)).sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        psi = np.where(
            r[..., None] > 0,
            2 * (rho[None, :, None] - rho[:, None, None]) * (-xij) / r[..., None] ** 2,
            0.0,
        )
    drho += delta * h * c0 * ((psi * gw).sum(2) * (m / rho)[None, :]).sum(1)
    pr = p[:, None] / rho[:, None] ** 2 + p[None, :] / rho[None, :] ** 2
    acc = -(m[None, :, None] * pr[..., None] * gw).sum(1)
    mu = rho * nu
    eta2 = 0.01 * h * h
    visc = (
        (mu[:, None] + mu[None, :])
        / (rho[:, None] * rho[None, :])
        * (xij * gw).sum(2)
        / (r**2 + eta2)
    )
    acc += (m[None, :, None] * visc[..., None] * vij).sum(1)
    vdx = (vij * xij).sum(2)
    muij = h * vdx / (r**2 + eta2)
    pi = np.where(vdx < 0, -alpha * c0 * muij / (0.5 * (rho[:, None] + rho[None, :])), 0.0)
    acc += -(m[None, :, None] * pi[..., None] * gw).sum(1)
    return drho, acc


@pytest.mark.parametrize("masses", ["uniform", "varied"])  # the passes' two mass paths
@pytest.mark.parametrize(
    ("nu", "delta", "alpha"),
    [(0.0, 0.0, 0.0), (1e-3, 0.1, 0.0), (0.0, 0.1, 0.2), (1e-3, 0.1, 0.2)],
)
def test_rates_match_dense_reference(nu, delta, alpha, masses):
    rng = np.random.default_rng(0)
    dx = 1e-3
    h = 1.3 * dx
    c0 = 10.0
    rho0 = 1000.0
    g = np.arange(6) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = x + rng.normal(0.0, 0.1 * dx, x.shape)
    v = rng.normal(0.0, 0.1, x.shape)
    rho = rho0 * (1.0 + rng.normal(0.0, 0.01, x.shape[0]))
    m = np.full(x.shape[0], rho0 * dx**3)
    if masses == "varied":
        m *= 1.0 + rng.uniform(-0.2, 0.2, m.shape)
    drho, acc = fluid_rates(x, v, rho, m, rho0, h, c0, nu, delta, alpha)
    rdrho, racc = _reference_rates(x, v, rho, m, rho0, h, c0, nu, delta, alpha)
    # Same formulas, different summation order and algebraic arrangement: agreement to a
    # few ulps of the largest term (relative 1e-12 of the max).
    assert np.abs(drho - rdrho).max() <= 1e-12 * np.abs(rdrho).max()
    assert np.abs(acc - racc).max() <= 1e-12 * np.abs(racc).max()
    # Pairwise antisymmetric forces: total momentum rate is zero to round-off.
    assert np.abs((m[:, None] * acc).sum(0)).max() <= 1e-13 * np.abs(m[:, None] * acc).sum()


@pytest.mark.parametrize("alpha", [0.0, 0.2])
@pytest.mark.parametrize("nu", [0.0, 1e-3])
def test_the_specialised_momentum_pass_is_the_general_one(nu, alpha):
    """momentum_pass_for compiles the zero-coefficient terms out: the same accelerations, to
    the bit, as the pass that switches them off at run time."""
    rng = np.random.default_rng(3)
    dx, rho0, c0 = 1e-3, 1000.0, 10.0
    h = 1.3 * dx
    g = np.arange(6) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = x + rng.normal(0.0, 0.1 * dx, x.shape)
    x = np.ascontiguousarray(x[build_cell_list(x, 2.0 * h).order])
    n = x.shape[0]
    particles = ParticleArrays(
        x, rng.normal(0.0, 0.1, x.shape), rho0 * (1.0 + rng.normal(0.0, 0.01, n)), np.ones(n)
    )
    nbr, cnt = neighbour_lists(x, build_cell_list(x, 2.0 * h), 2.0 * h)
    pairs, rec, drho = pair_lists(nbr), np.empty((n, RECORD_WIDTH)), np.empty(n)
    continuity_records_into(particles, rec)
    continuity_pass(
        particles, NeighbourLists(nbr, cnt), fluid_constants(h, c0, 0, 0, 0), rec, drho, pairs
    )
    momentum_records_into(particles, pressures(rec[:, 6].copy(), rho0, c0), rec)
    constants = fluid_constants(h, c0, nu, 0.0, alpha)
    general, special = np.empty((n, 3)), np.empty((n, 3))
    momentum_pass(particles, pairs, constants, rec, general)
    momentum_pass_for(alpha, nu)(particles, pairs, constants, rec, special)
    assert np.abs(general).max() > 0.0
    assert np.array_equal(general, special)
