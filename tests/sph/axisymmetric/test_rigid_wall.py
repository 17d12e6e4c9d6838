"""Ring / segment contact and the axisymmetric droplet on the rigid wall."""

import h5py
import numpy as np
import pytest

from sph import ContactLaw
from sph.axisymmetric import compute_segment_contact, run_rigid_wall_axisymmetric
from sph.impact import FORCE_WINDOW_S, moving_average
from tests.conftest import REPO

from .conftest import C0_M_S, DROPLET_MASS_KG, NU_M2_S, R0_M, RHO_KG_M3, U0_M_S

pytestmark = pytest.mark.serial  # the droplet is numba only: no MPI in it


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nodal_forces_balance_ring_forces(seed):
    # A wavy face and random rings within the contact layer: the nodal forces sum to minus
    # the ring forces (both components) to round-off (measured 1e-16 relative).
    rng = np.random.default_rng(seed)
    r = np.linspace(0.0, 2e-3, 41)
    nodes = np.column_stack([r, 2e-5 * np.sin(r / 2e-4)])
    node_v = 0.1 * rng.standard_normal(nodes.shape)
    n = 300
    x = np.zeros((n, 3))
    x[:, 0] = rng.uniform(1e-6, 2e-3, n)
    x[:, 2] = np.interp(x[:, 0], r, nodes[:, 1]) - rng.uniform(-2e-5, 4e-5, n)
    v = 0.5 * rng.standard_normal((n, 3))
    v[:, 1] = 0.0
    mass = rng.uniform(0.5, 50.0, n) * 1e-10
    law = ContactLaw(distance_m=3e-5, stiffness_N_m=50.0, damping_N_s_m=1e-4)
    res = compute_segment_contact(x, v, mass, nodes, node_v, law, 1e-10)
    assert res.n_active > 50
    total = res.particle_force_N.sum(axis=0)
    scale = np.abs(res.particle_force_N).sum()
    assert np.abs(res.nodal_force_N.sum(axis=0) + total).max() < 1e-14 * scale
    # the ring weighting: a ring twice as heavy feels twice the force
    res2 = compute_segment_contact(x, v, 2.0 * mass, nodes, node_v, law, 1e-10)
    assert np.allclose(res2.particle_force_N, 2.0 * res.particle_force_N, rtol=1e-14, atol=0)


def _3d_impulse_at(time_s):
    # The 3D packed droplet's impulse / (m U0) up to time_s after first contact (its table).
    with h5py.File(REPO / "cases" / "loads" / "rigid-wall-packed-R0_24.h5", "r") as f:
        t, force = f["wall/time_s"][:], f["wall/force_N"][:]
    impulse = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(t))])
    return float(np.interp(time_s, t, impulse)) / (DROPLET_MASS_KG * U0_M_S)


def test_rigid_wall_to_3_ms_and_impulse_against_the_3d_droplet():
    # Case 1 at R0/24 to 3 ms after first contact with the adaptive smoothing lengths (the
    # fixed h = 1.3 dx let the lamella tip's density collapse at 1.94 ms, dt -> 4e-21 s).
    # Measured: smallest step 1.0e-7 s (the last, truncated one aside), impulse 1.0011 m U0 at 3 ms
    # (3D: 1.0074, -0.63 %) and 0.9523 at 1.8 ms (3D: 0.9562, -0.39 %), momentum balance
    # 2e-16. The impulse criterion is 1 % of m U0. The averaged peak (0.02601 N,
    # +11 % against the 3D droplet's 0.02344 N) misses its 3 % (docs/sph_axisymmetric.md).
    dx = R0_M / 24
    res = run_rigid_wall_axisymmetric(
        R0_M, U0_M_S, RHO_KG_M3, NU_M2_S, dx_m=dx, end_time_s=3e-3 + 0.5 * dx / U0_M_S,
        wall_spacing_m=dx, sound_speed_m_s=C0_M_S,
    )  # fmt: skip
    assert res.time_s[-1] == pytest.approx(3e-3 + 0.5 * dx / U0_M_S, rel=1e-12)
    assert res.dt_s[:-1].min() > 5e-8
    assert res.total_mass_kg == pytest.approx(DROPLET_MASS_KG, rel=1e-14)
    assert res.momentum_balance_error < 1e-12
    assert res.max_penetration_m.max() == 0.0
    m_u0 = res.total_mass_kg * U0_M_S
    assert abs(res.impulse_N_s / m_u0 - _3d_impulse_at(3e-3)) < 0.01
    t, f = res.time_s, res.force_N
    impulse = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * res.dt_s)])
    at_1_8 = np.interp(1.8e-3 + 0.5 * dx / U0_M_S, t, impulse)  # (t of the table: after contact)
    assert abs(at_1_8 / m_u0 - _3d_impulse_at(1.8e-3)) < 0.01


def _3d_averaged_peak_N():
    # The 3D packed droplet's 0.1 ms-averaged peak at R0/24 (its table): 0.02344 N, within
    # 0.7 % of its R0/16-24-32 Richardson value 0.02328 N (docs/sph.md).
    with h5py.File(REPO / "cases" / "loads" / "rigid-wall-packed-R0_24.h5", "r") as f:
        t, force = f["wall/time_s"][:], f["wall/force_N"][:]
    return float(moving_average(t, force, FORCE_WINDOW_S).max())


def test_averaged_peak_converges_to_the_3d_droplets():
    # The ring droplet's 0.1 ms-averaged peak is +11 % above the 3D droplet's at R0/24 and
    # +2.2 % at R0/48 (measured: 0.02601 and 0.02396 N against 0.02344 N; R0/96 0.02357 and
    # R0/128 0.02324 N, -0.2 % from the 3D droplet's Richardson value 0.02328 N,
    # docs/rigid_wall_convergence.md): the ring droplet needs twice the 3D droplet's spacing
    # for the 3 % of the 3D comparison. Both
    # runs to 0.55 ms after contact (the peak is at 0.28-0.30 ms). Asserted: within 3 % at
    # R0/48, and the error at least halved from R0/24 to R0/48 (it falls by 5).
    reference = _3d_averaged_peak_N()
    errors = {}
    for n in (24, 48):
        dx = R0_M / n
        res = run_rigid_wall_axisymmetric(
            R0_M, U0_M_S, RHO_KG_M3, NU_M2_S, dx_m=dx, end_time_s=0.55e-3 + 0.5 * dx / U0_M_S,
            wall_spacing_m=dx, sound_speed_m_s=C0_M_S,
        )  # fmt: skip
        peak, _ = res.smoothed_peak(FORCE_WINDOW_S)
        errors[n] = peak / reference - 1.0
    assert abs(errors[48]) < 0.03
    assert abs(errors[48]) < 0.5 * abs(errors[24])
