"""The SPH building blocks against independent references: the Tait equation of state in
closed form, the kick-drift-kick integrator's observed order on harmonic oscillators, the
neighbour search against ``scipy.spatial.cKDTree``, the diagnostics against numpy, the thread
pool against the process's affinity."""

from __future__ import annotations

import math
import os

import numba
import numpy as np
import pytest
from scipy.spatial import cKDTree

from sph import diagnostics, integrator, threads
from sph.eos import (
    TAIT_GAMMA,
    tait_b,
    tait_pressure,
    tait_pressure_array,
    tait_sound_speed,
)
from sph.kernel import wendland_c2, wendland_c2_array, wendland_c2_dwdr
from sph.nnps import VerletLists, cell_list_neighbours

pytestmark = pytest.mark.serial  # no MPI in it; on 2 ranks every rank would run the same

RHO0, U0 = 815.546, 2.0


# ------------------------------------------------------------------ the equation of state
@pytest.mark.parametrize("c0_m_s", [20 * U0, 55.0])  # the case files' 20 U0 and a faster one
def test_tait_is_its_closed_form_over_the_impacts_density_range(c0_m_s):
    # p = rho0 c0^2 / 7 ((rho / rho0)^7 - 1), c = c0 (rho / rho0)^3 (Monaghan 2005, eq. 4.5).
    # The impacts compress the droplet to at most the water-hammer pressure rho0 c0 U0
    # (65 kPa at c0 = 40 m/s: rho / rho0 = 1.038) and stretch it in the lamella: the range
    # 0.95-1.10 holds both with margin.
    assert TAIT_GAMMA == 7.0
    ratio = np.linspace(0.95, 1.10, 301)
    rho = RHO0 * ratio
    b = RHO0 * c0_m_s**2 / 7.0
    exact = [b * (math.pow(r, 7) - 1.0) for r in ratio.tolist()]
    hammer = RHO0 * c0_m_s * U0
    assert max(exact) > hammer and min(exact) < -0.3 * hammer  # the range covers the impact
    assert tait_b(RHO0, c0_m_s) == pytest.approx(b, rel=1e-15)
    # round-off of (rho/rho0)^7 - 1 relative to B: a few ulps (measured 8.9e-16 of B; the
    # sound speed 4.4e-16 relative)
    got = tait_pressure_array(rho, RHO0, c0_m_s)
    np.testing.assert_allclose(got, exact, rtol=0, atol=1e-14 * b)
    scalar = [tait_pressure(float(r), RHO0, c0_m_s) for r in rho]
    np.testing.assert_allclose(scalar, exact, rtol=0, atol=1e-14 * b)
    sound = [tait_sound_speed(float(r), RHO0, c0_m_s) for r in rho]
    np.testing.assert_allclose(sound, c0_m_s * ratio**3, rtol=1e-14)


# ------------------------------------------------------------------ the kernel
@pytest.mark.parametrize("h_m", [1.5e-3 / 24 * 1.3, 1e-4, 2.0])  # the study's h, and others
def test_the_wendland_kernel_is_its_closed_form_at_every_smoothing_length(h_m):
    # W = 21 / (16 pi h^3) (1 - q/2)^4 (2q + 1), dW/dr = -21 / (16 pi h^4) 5 q (1 - q/2)^3
    # (Wendland 1995; Dehnen & Aly 2012, table 1), zero for q >= 2
    q = np.linspace(0.0, 2.5, 126)
    norm = 21.0 / (16.0 * math.pi * h_m**3)
    w = norm * np.where(q < 2, (1 - q / 2) ** 4 * (2 * q + 1), 0.0)
    dw = -norm / h_m * np.where(q < 2, 5 * q * (1 - q / 2) ** 3, 0.0)
    r = q * h_m
    np.testing.assert_allclose([wendland_c2(float(x), h_m) for x in r], w, rtol=1e-13)
    np.testing.assert_allclose(wendland_c2_array(r, h_m), w, rtol=1e-13)
    got = [wendland_c2_dwdr(float(x), h_m) for x in r]
    np.testing.assert_allclose(got, dw, rtol=1e-12, atol=1e-14 * norm / h_m)


# ------------------------------------------------------------------ the integrator
def _kdk_oscillator(omega: float, dt_s: float, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """x'' = -omega^2 x for three particles (x0 = 1, 2, -1 along x, y, z; v0 = 0), the
    acceleration added as the external force F = -k x on a mass m (k / m = omega^2)."""
    x = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -1.0]])
    v = np.zeros_like(x)
    m = np.array([1.0, 2.0, 0.5])

    def acc(x):
        a = np.zeros_like(x)
        integrator.add_external_force(a, -(omega**2) * m[:, None] * x, m, True, 0.0)
        return a

    a = acc(x)
    for _ in range(n_steps):
        integrator.kick(v, a, 0.5 * dt_s)
        integrator.drift(x, v, dt_s)
        a = acc(x)
        integrator.kick(v, a, 0.5 * dt_s)
    return x, v


def _kdk_density(omega: float, dt_s: float, n_steps: int) -> np.ndarray:
    """The density as the position-like variable: rho' = -K v_x, v_x' = (omega^2 / K)(rho -
    rho0), i.e. rho - rho0 = d cos(omega t): updated in the drift with the half-step velocity."""
    K = 1e3
    rho = np.array([RHO0 * 1.01, RHO0 * 0.98])
    v = np.zeros((2, 3))

    def acc(rho):
        a = np.zeros((2, 3))
        a[:, 0] = omega**2 / K * (rho - RHO0)
        return a

    a = acc(rho)
    for _ in range(n_steps):
        integrator.kick(v, a, 0.5 * dt_s)
        integrator.update_density(rho, -K * v[:, 0], dt_s)
        a = acc(rho)
        integrator.kick(v, a, 0.5 * dt_s)
    return rho


@pytest.mark.parametrize("variable", ["position", "density"])
def test_kick_drift_kick_is_second_order(variable):
    # the droplet's 11 kHz ringing over 3.25 periods: ending on a zero crossing, the phase
    # error shows linearly (at a whole period it would enter squared, an observed order 4)
    omega, t_end = 2 * math.pi * 11e3, 3.25 / 11e3
    errors = []
    for n in (60, 120, 240, 480):
        dt = t_end / n
        if variable == "position":
            x, v = _kdk_oscillator(omega, dt, n)
            x0 = np.array([1.0, 2.0, -1.0])
            err = np.abs(np.diag(x) - x0 * math.cos(omega * t_end)).max()
        else:
            rho = _kdk_density(omega, dt, n)
            d0 = np.array([0.01, -0.02]) * RHO0
            err = np.abs(rho - RHO0 - d0 * math.cos(omega * t_end)).max() / RHO0
        errors.append(err)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # velocity Verlet: the phase error omega^3 dt^2 t / 24 (measured orders 2.012, 2.003,
    # 2.001 for both variables: the density update is the same leapfrog)
    np.testing.assert_allclose(orders, 2.0, atol=0.05)


def test_kick_drift_kick_is_exact_for_a_constant_acceleration():
    # a uniform body force: x = x0 + v0 t + g t^2 / 2 exactly, every step (to round-off)
    g, dt, n = 9.81, 1e-4, 200
    x = np.zeros((4, 3))
    v = np.tile([0.0, 1.0, -2.0], (4, 1))
    a = np.zeros_like(x)
    integrator.add_external_force(a, np.zeros_like(x), np.ones(4), False, g)
    for _ in range(n):
        integrator.kick(v, a, 0.5 * dt)
        integrator.drift(x, v, dt)
        integrator.kick(v, a, 0.5 * dt)
    t = n * dt
    np.testing.assert_allclose(x[:, 2], -2.0 * t + 0.5 * g * t * t, rtol=1e-12)
    np.testing.assert_allclose(x[:, 1], t, rtol=1e-12)
    np.testing.assert_allclose(v[:, 2], -2.0 + g * t, rtol=1e-12)


@pytest.mark.parametrize("gravity_m_s2", [0.0, 9.81])
def test_the_external_force_adds_f_over_m_per_component(gravity_m_s2):
    # a += F / m + g e_z with a different mass per particle and a different force per
    # component (the droplet's contact reaction): numpy's broadcast is the reference; the
    # same arithmetic in another order, so equal to round-off (measured: 0, rtol 1e-14)
    rng = np.random.default_rng(5)
    acc = rng.normal(size=(40, 3))
    force = rng.normal(scale=1e-3, size=(40, 3))
    mass = rng.uniform(1e-7, 5e-7, size=40)
    expected = acc + force / mass[:, None]
    expected[:, 2] += gravity_m_s2
    integrator.add_external_force(acc, force, mass, True, gravity_m_s2)
    np.testing.assert_allclose(acc, expected, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("shape", [(50,), (50, 3)])
def test_permute_is_fancy_indexing(shape):
    rng = np.random.default_rng(3)
    a = rng.random(shape)
    order = rng.permutation(50).astype(np.int64)
    expected = a[order].copy()
    integrator.permute(a, order, np.empty_like(a))
    np.testing.assert_array_equal(a, expected)


# ------------------------------------------------------------------ the neighbour search
def _clouds():
    rng = np.random.default_rng(11)
    uniform = rng.uniform(0.0, 8.0, size=(1200, 3))
    lattice = np.stack(np.meshgrid(*[np.arange(9.0)] * 3), -1).reshape(-1, 3)
    jittered = lattice + rng.uniform(-0.1, 0.1, lattice.shape)
    clustered = rng.normal(0.0, 1.0, size=(800, 3))  # dense centre, sparse edge
    return {"uniform": uniform, "jittered": jittered, "clustered": clustered}


def _kdtree(x, radius):
    """cKDTree's pairs within ``radius`` (it includes ties, which random points never have)."""
    tree = cKDTree(x)
    return [
        np.sort([j for j in row if j != i])
        for i, row in enumerate(tree.query_ball_point(x, radius))
    ]


@pytest.mark.parametrize("cloud", ["uniform", "jittered", "clustered"])
@pytest.mark.parametrize("radius", [1.3, 2.05])
def test_the_cell_list_finds_what_a_kd_tree_finds(cloud, radius):
    x = _clouds()[cloud]
    ours = cell_list_neighbours(x, radius)
    ref = _kdtree(x, radius)
    assert sum(r.size for r in ref) > 5 * x.shape[0]  # a real search, not empty lists
    for i in range(x.shape[0]):
        np.testing.assert_array_equal(ours[i], ref[i])


@pytest.mark.parametrize("cloud", ["uniform", "clustered"])
def test_the_verlet_lists_hold_every_kd_tree_pair(cloud):
    x = _clouds()[cloud]
    lists = VerletLists(x.shape[0], 1.3, 0.3, capacity=8)
    order = lists.rebuild(x)
    xs = x[order]
    ref = _kdtree(xs, 1.3)
    for k in range(xs.shape[0]):
        np.testing.assert_array_equal(np.sort(lists.nbr[k, : lists.count[k]]), ref[k])


# ------------------------------------------------------------------ diagnostics, threads
def test_the_diagnostics_are_numpys():
    rng = np.random.default_rng(4)
    m, v = rng.random(300), rng.normal(size=(300, 3))
    np.testing.assert_allclose(diagnostics.momentum(m, v), (m[:, None] * v).sum(0), rtol=1e-13)
    ke = 0.5 * np.sum(m * np.sum(v * v, axis=1))
    assert diagnostics.kinetic_energy(m, v) == pytest.approx(ke, rel=1e-13)
    assert diagnostics.largest_norm(v) == pytest.approx(np.linalg.norm(v, axis=1).max(), rel=1e-15)
    assert diagnostics.largest_norm(np.empty((0, 3))) == 0.0


def test_the_thread_pool_is_the_cores_this_process_may_use():
    before = numba.get_num_threads()
    try:
        n = threads.default_threads()
        assert n == min(len(os.sched_getaffinity(0)), numba.config.NUMBA_NUM_THREADS) >= 1
        assert numba.get_num_threads() == n
        assert n <= (os.cpu_count() or 1)  # never more threads than cores
    finally:
        numba.set_num_threads(before)


@numba.njit(parallel=True)
def _threads_seen(out):
    for i in numba.prange(out.shape[0]):
        out[i] = numba.get_num_threads()


@pytest.mark.parametrize("n", [1_000, threads.PARALLEL_MIN_ITEMS])
def test_sized_call_runs_small_loops_on_one_thread(n):
    # Below PARALLEL_MIN_ITEMS the loop sees one thread, at it the pool's; either way the
    # caller's thread count is restored, also when the kernel raises.
    before = numba.get_num_threads()
    out = np.zeros(n, dtype=np.int64)
    threads.sized_call(n, _threads_seen, out)
    assert set(out) == {1 if n < threads.PARALLEL_MIN_ITEMS else before}
    assert numba.get_num_threads() == before
    with pytest.raises(numba.core.errors.TypingError):
        threads.sized_call(n, _threads_seen, "not an array")
    assert numba.get_num_threads() == before


@pytest.mark.parametrize("n", [6_435, threads.PARALLEL_MIN_ITEMS])
def test_the_integrator_gives_the_same_bits_on_one_thread_and_on_the_pool(n):
    # The element-wise updates read and write item i only: one thread (sized_call below the
    # threshold) and the pool (numba.set_num_threads on the whole call) agree bit for bit.
    rng = np.random.default_rng(n)
    v0, a = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    rho0, drho = rng.random(n), rng.random(n)
    before = numba.get_num_threads()
    results = []
    for t in (1, before):
        numba.set_num_threads(t)
        try:
            v, x, rho = v0.copy(), v0.copy() * 2.0, rho0.copy()
            integrator.kick(v, a, 0.37e-6)
            integrator.drift(x, v, 0.74e-6)
            integrator.update_density(rho, drho, 0.74e-6)
            integrator.add_external_force(v, a, rho0 + 1.0, True, 9.81)
            results.append((v, x, rho))
        finally:
            numba.set_num_threads(before)
    for one, pool in zip(*results, strict=True):
        assert np.array_equal(one, pool)
