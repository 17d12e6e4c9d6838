"""Wendland C2 kernel (sph.kernel)."""

import math

import numpy as np
import pytest

from sph.kernel import (
    wendland_c2,
    wendland_c2_array,
    wendland_c2_dwdr,
    wendland_c2_gradient,
    wendland_c2_gradient_constant,
    wendland_c2_gradient_factor,
    wendland_c2_gradient_factor_hoisted,
)

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial


@pytest.mark.parametrize("h", [1.0, 1.3e-4])
def test_kernel_radial_integral_is_one(h):
    # Gauss-Legendre on [0, 2h] integrates the degree-7 polynomial 4 pi r^2 W exactly, so the
    # only error is round-off (tolerance 1e-12).
    r, w = np.polynomial.legendre.leggauss(16)
    r = h * (r + 1.0)
    integral = h * np.sum(w * 4.0 * np.pi * r**2 * wendland_c2_array(r, h))
    assert integral == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(("h_over_dx", "tol"), [(3.0, 1e-3), (4.0, 1e-3), (1.3, 1.5e-2)])
@pytest.mark.parametrize("offset", [0.0, 0.37])
def test_kernel_lattice_sum_is_one(h_over_dx, tol, offset):
    # Sum_j W(x - x_j) dx^3 over a cubic lattice, at a lattice point and off it. On a fine
    # lattice (h >= 3 dx) the quadrature error is < 6e-5, well inside the required 1e-3. At
    # the working ratio h = 1.3 dx the particle sum itself is 1.0095 on a lattice point (a
    # known SPH discretisation error, kept here as a regression bound of 1.5e-2).
    dx = 1.0
    h = h_over_dx * dx
    n = int(math.ceil(2.0 * h / dx)) + 1
    g = np.arange(-n, n + 1) * dx
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    r = np.sqrt((X - offset * dx) ** 2 + (Y - 0.5 * offset * dx) ** 2 + Z**2)
    assert np.sum(wendland_c2_array(r, h)) * dx**3 == pytest.approx(1.0, abs=tol)


def test_kernel_support_and_values():
    h = 2.0
    assert wendland_c2(0.0, h) == pytest.approx(21.0 / (16.0 * np.pi * h**3))
    assert wendland_c2(2.0 * h, h) == 0.0
    assert wendland_c2(2.5 * h, h) == 0.0
    assert wendland_c2_dwdr(0.0, h) == 0.0
    assert wendland_c2_dwdr(2.0 * h, h) == 0.0


@pytest.mark.parametrize("q", [0.1, 0.5, 1.0, 1.7, 1.99])
def test_kernel_derivative_matches_finite_difference(q):
    h = 1.0
    eps = 1e-6
    fd = (wendland_c2(q * h + eps, h) - wendland_c2(q * h - eps, h)) / (2 * eps)
    # Central difference error O(eps^2 W''') ~ 1e-12; relative tolerance 1e-7.
    assert wendland_c2_dwdr(q * h, h) == pytest.approx(fd, rel=1e-7)
    assert wendland_c2_dwdr(q * h, h) < 0.0
    assert wendland_c2_gradient_factor((q * h) ** 2, h) == pytest.approx(
        wendland_c2_dwdr(q * h, h) / (q * h), rel=1e-12
    )


@pytest.mark.parametrize("h", [1.0, 1.3e-4])
def test_gradient_factor_is_the_one_closed_form(h):
    # F = (dW/dr)/r = -21/(16 pi h^5) 5 (1 - q/2)^3 inside the support, 0 outside; the pair
    # passes call the hoisted form, which the public one wraps (bitwise the same value).
    q = np.array([0.0, 0.3, 1.0, 1.7, 1.99])
    ref = -21.0 / (16.0 * np.pi * h**5) * 5.0 * (1.0 - q / 2) ** 3
    got = np.array([wendland_c2_gradient_factor((s * h) ** 2, h) for s in q])
    # Round-off only: (1 - q/2) loses log10(1/0.005) digits at q = 1.99 (relative 1e-13).
    assert np.allclose(got, ref, rtol=1e-12, atol=0.0)
    hoisted = [
        wendland_c2_gradient_factor_hoisted((s * h) ** 2, 1.0 / h, wendland_c2_gradient_constant(h))
        for s in q
    ]
    assert np.array_equal(got, hoisted)
    assert wendland_c2_gradient_factor((2.0 * h) ** 2, h) == 0.0
    assert wendland_c2_gradient_factor((2.5 * h) ** 2, h) == 0.0


def test_kernel_gradient_is_odd_and_points_towards_the_neighbour():
    rng = np.random.default_rng(1)
    h = 1.0
    for _ in range(20):
        d = rng.uniform(-1.2, 1.2, 3)
        g = np.array(wendland_c2_gradient(d[0], d[1], d[2], h))
        gm = np.array(wendland_c2_gradient(-d[0], -d[1], -d[2], h))
        # Odd bitwise: grad_i W_ij == -grad_j W_ji (momentum conservation relies on it).
        assert np.array_equal(g, -gm)
        if np.linalg.norm(d) < 2 * h:
            # d = x_i - x_j: W decreases with distance, so grad_i W points from i to j.
            assert np.dot(g, d) < 0.0
            assert np.linalg.norm(np.cross(g, d)) <= 1e-12 * np.linalg.norm(g) * np.linalg.norm(d)


def test_kernel_gradient_first_moment_on_lattice():
    # sum_j V_j (x_j - x_i) (x) grad_i W_ij = I on a full lattice (linear consistency). The
    # lattice quadrature error is 6e-4 for h = 2 dx (tolerance 2e-3); 2.1e-2 at h = 1.3 dx.
    dx = 1.0
    h = 2.0
    g = np.arange(-5, 6) * dx
    X = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    X = X[np.linalg.norm(X, axis=1) > 0]
    grads = np.array([wendland_c2_gradient(-x[0], -x[1], -x[2], h) for x in X])
    m = (X[:, :, None] * grads[:, None, :]).sum(axis=0) * dx**3
    assert np.allclose(m, np.eye(3), atol=2e-3)
    assert np.allclose(grads.sum(axis=0), 0.0, atol=1e-14)
