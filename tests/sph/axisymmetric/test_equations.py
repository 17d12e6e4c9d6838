"""Rates of the axisymmetric equations against fields with known derivatives."""

import numpy as np
import pytest

from sph import SPHParameters
from sph.axisymmetric import AxisymmetricDropletSolver
from sph.eos import tait_density_array

from .conftest import C0_M_S, R0_M, RHO_KG_M3

pytestmark = pytest.mark.serial  # the droplet is numba only: no MPI in it


def _droplet(n_radius):
    params = SPHParameters(dx_m=R0_M / n_radius, sound_speed_m_s=C0_M_S, delta=0.0)
    s = AxisymmetricDropletSolver.from_droplet(R0_M, 0.0, RHO_KG_M3, 0.0, params)
    r = s.x_m[:, 0]
    z = s.x_m[:, 2] - s.x_m[:, 2].mean()
    interior = np.hypot(r, z) < R0_M - 2.5 * s.h_m  # the full support inside the droplet
    return s, r, z, interior, interior & (r < 2.0 * s.h_m)


@pytest.mark.parametrize("n_radius", [12, 24])
def test_incompressible_linear_field_has_zero_continuity_rate(n_radius):
    # v_r = a r, v_z = -2 a z: div v = a - 2a + a (hoop) = 0. What is left is the zeroth-order
    # consistency error of the SPH gradient on disordered particles. Measured |drho/dt| /
    # (rho0 a), R0/24: interior RMS 2.6 %, largest 7.2 %, largest within 2h of the axis
    # 4.7 %; the 3D packed droplet, same field and spacing: RMS 1.3 %, largest 5.7 %.
    s, r, z, interior, near = _droplet(n_radius)
    a = 1000.0
    s.v_m_s[:, 0] = a * r
    s.v_m_s[:, 2] = -2.0 * a * z
    err = np.abs(s.density_rate_now()) / (RHO_KG_M3 * a)
    assert near.sum() >= 8
    assert np.sqrt(np.mean(err[interior] ** 2)) < 0.035
    assert err[interior].max() < 0.10
    assert err[near].max() < 0.09
    # the radial part alone: drho/dt = -rho0 (a + a) (2D divergence + hoop term)
    s.v_m_s[:, 2] = 0.0
    rate = s.density_rate_now() / (RHO_KG_M3 * a)
    assert np.abs(rate[near] + 2.0).max() < 0.07


@pytest.mark.parametrize("field", ["uniform", "axial", "radial"])
def test_pressure_gradient(field):
    # p = 2 kPa + G z or 2 kPa + G r^2 / R0 (G = 100 kPa/m): a = -grad p / rho. Measured
    # largest error over the interior, in units of G / rho0 (122 m/s^2), R0/24: 1.2 (r) and
    # 2.1 (z) for all three fields, i.e. from the 2 kPa level's kernel-sum noise (the same in
    # the uniform field); 0.11 (r) within 2h of the axis.
    s, r, z, interior, near = _droplet(24)
    g = 1e5
    p = {"uniform": 2e3 + 0.0 * r, "axial": 2e3 + g * z, "radial": 2e3 + g * r**2 / R0_M}[field]
    s.v_m_s[:] = 0.0
    s.rho_kg_m3[:] = tait_density_array(p, RHO_KG_M3, C0_M_S)
    s.compute_rates(None)
    ex_r = {"uniform": 0.0 * r, "axial": 0.0 * r, "radial": -2.0 * g * r / R0_M}[field]
    ex_z = {"uniform": 0.0 * r, "axial": -g + 0.0 * r, "radial": 0.0 * r}[field]
    scale = g / RHO_KG_M3
    err_r = np.abs(s.acc_m_s2[:, 0] - ex_r / s.rho_kg_m3) / scale
    err_z = np.abs(s.acc_m_s2[:, 2] - ex_z / s.rho_kg_m3) / scale
    assert err_r[interior].max() < 2.0
    assert err_z[interior].max() < 3.0
    assert err_r[near].max() < 0.3


def test_adaptive_smoothing_length_follows_the_ring_area():
    # h_i = min(eta sqrt(A_i), eta dx), A_i = m_i / (2 pi r_i rho_i): exact on the initial
    # droplet (every ring stands for the same dA, so h_i = eta sqrt(dA) to round-off) and
    # after moving the rings to 4 r_i at fixed mass (A_i / 4: h_i / 2); within eta dx always.
    s, r, z, interior, near = _droplet(24)
    eta = s.params.smoothing_ratio
    s.compute_rates(None)
    area = s.mass_kg / (2.0 * np.pi * r * s.rho_kg_m3)
    assert np.allclose(s.h_i_m, np.minimum(eta * np.sqrt(area), s.h_m), rtol=1e-14, atol=0)
    assert s.h_i_m.max() <= s.h_m
    h0 = s.by_id(s.h_i_m)
    s.x_m[:, 0] *= 4.0
    s.compute_rates(None)
    assert np.allclose(s.by_id(s.h_i_m), h0 / 2.0, rtol=1e-12, atol=0)
    limits = s.time_step_limits_s()
    assert limits["acoustic"] == pytest.approx(s.params.cfl * s.h_i_m.min() / (C0_M_S + 0.0))
