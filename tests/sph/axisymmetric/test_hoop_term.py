"""The ring droplet's continuity hoop term (``SPHParameters.hoop_term``)."""

import math

import numpy as np
import pytest

from sph import DropletSolver, SPHParameters
from sph.axisymmetric import AxisymmetricDropletSolver, run_rigid_wall_axisymmetric
from sph.droplet import ParticleSet
from sph.eos import tait_pressure

from .conftest import C0_M_S, R0_M, RHO_KG_M3, U0_M_S

pytestmark = pytest.mark.serial  # the droplet is numba only: no MPI in it

DX_M = R0_M / 24
HOOP_TERMS = ["analytic", "kernel"]


def _params(hoop_term: str, **kw) -> SPHParameters:
    p = SPHParameters(dx_m=DX_M, sound_speed_m_s=C0_M_S, hoop_term=hoop_term, **kw)
    return p.resolve(R0_M, U0_M_S, RHO_KG_M3)


@pytest.mark.parametrize("hoop_term", HOOP_TERMS)
def test_an_isolated_ring_flying_out(hoop_term):
    # One ring at r = 1 mm moving out at 2 m/s, nothing within its support (its own mirror
    # 2 mm away), nu = 0: a free liquid ring keeps its density (its section shrinks as 1/r).
    # "analytic": its 2D sum is zero and its hoop term is not, so drho/dt = -rho v_r / r
    # (-1.63e6 kg/m^3/s) and rho r stays constant, rho0 / 2 at r = 2 mm (closed form of
    # d ln(rho) / dt = -d ln(r) / dt; measured 1.3e-14; the tolerance leaves the integrator
    # room); "kernel": its
    # C_i is an empty sum, the density stays rho0 exactly.
    x = np.array([[1.0e-3, 0.0, 0.0]])
    v = np.array([[U0_M_S, 0.0, 0.0]])
    mass = RHO_KG_M3 * 2.0 * math.pi * x[:, 0] * DX_M**2
    parts = ParticleSet(x, v, mass, np.array([RHO_KG_M3]), x[0])
    s = AxisymmetricDropletSolver(parts, RHO_KG_M3, 0.0, _params(hoop_term))
    rate = s.density_rate_now()[0]
    expected = -RHO_KG_M3 * U0_M_S / 1.0e-3 if hoop_term == "analytic" else 0.0
    assert rate == pytest.approx(expected, rel=1e-12, abs=1e-6)
    dt = 1.0e-6
    while s.x_m[0, 0] < 2.0e-3 - 0.5 * dt * U0_M_S:
        s.step(dt)
    r = s.x_m[0, 0]
    assert r == pytest.approx(2.0e-3, abs=U0_M_S * dt)
    rho = s.rho_kg_m3[0]
    if hoop_term == "analytic":
        assert rho * r == pytest.approx(RHO_KG_M3 * 1.0e-3, rel=1e-9)
    else:
        assert rho == RHO_KG_M3


def _shifted_droplet(hoop_term: str, shift_m: float) -> AxisymmetricDropletSolver:
    """The R0/24 ring droplet moved out by ``shift_m`` (no ring within reach of the axis),
    densities 1 +- 1 %, random velocities of 1 m/s, no viscosity, no diffusion."""
    p = _params(hoop_term, delta=0.0)
    s = AxisymmetricDropletSolver.from_droplet(R0_M, 0.0, RHO_KG_M3, 0.0, p)
    s.x_m[:, 0] += shift_m
    rng = np.random.default_rng(7)
    s.rho_kg_m3[:] = RHO_KG_M3 * (1.0 + rng.uniform(-0.01, 0.01, s.n_particles))
    s.v_m_s[:, 0] = rng.normal(0.0, 1.0, s.n_particles)
    s.v_m_s[:, 2] = rng.normal(0.0, 1.0, s.n_particles)
    return s


@pytest.mark.parametrize("hoop_term", HOOP_TERMS)
def test_pressure_and_density_rates_exchange_energy(hoop_term):
    # The pressure's power on the rings, sum m_i v_i . a_i, and the rate of their internal
    # energy, sum m_i (p_i / rho_i^2) drho_i/dt, cancel when the continuity and momentum
    # equations are adjoint. The pair terms are (module docstring of sph.axisymmetric.
    # equations); the hoop terms are when both take the same estimate of rho / r: "kernel"
    # away from the axis (C_i = B_i, no mirror within reach). Measured on the droplet moved
    # out by 3 mm (rings at r = 3.03-4.5 mm): "kernel" |sum| / sum|terms| = 8e-18 (round-off),
    # "analytic" 3.5e-3 (the rings at the free surface, where B_i is short of rho_i / r_i
    # and the analytic hoop term is not).
    s = _shifted_droplet(hoop_term, 3.0e-3)
    assert s.x_m[:, 0].min() > 4.0 * s.h_m  # (no mirror within any support)
    drho = s.density_rate_now()
    s.compute_rates(None)
    p = np.array([tait_pressure(float(r), RHO_KG_M3, C0_M_S) for r in s.rho_kg_m3])
    internal = s.mass_kg * p / s.rho_kg_m3**2 * drho
    kinetic = s.mass_kg * np.einsum("ij,ij->i", s.v_m_s, s.acc_m_s2)
    ratio = abs(internal.sum() + kinetic.sum()) / (np.abs(internal).sum() + np.abs(kinetic).sum())
    if hoop_term == "kernel":
        assert ratio < 1e-12
    else:
        assert ratio > 1e-3


def test_the_lamella_tip_keeps_its_density_with_the_kernel_hoop_term():
    # The rigid wall at R0/24 to 3 ms: with "analytic" the rings that leave the lamella's tip
    # lose density as r0 / r (measured: the smallest 0.947 rho0 at 1 ms, 0.78 at 1.5 ms,
    # 0.22 at 3 ms); with "kernel" the smallest is 0.963 rho0 throughout (the weakly-
    # compressible droplet's density varies by (U / c0)^2, a few per cent with the lamella
    # at up to 4 U0). The bounds: 0.5 rho0 (a liquid ring at twice its volume) and 0.9 rho0.
    smallest = {}
    for hoop_term in HOOP_TERMS:
        res = run_rigid_wall_axisymmetric(
            R0_M, U0_M_S, RHO_KG_M3, 1e-6, DX_M, 3.0e-3, _params(hoop_term)
        )
        smallest[hoop_term] = res.min_density_kg_m3.min() / RHO_KG_M3
    assert smallest["analytic"] < 0.5
    assert smallest["kernel"] > 0.9


def test_the_default_is_analytic_and_the_rates_unchanged(params_24):
    # The default is the equation as it was: rates bit-identical to "analytic"'s; "kernel"
    # changes them (every ring moving radially).
    assert SPHParameters().hoop_term == "analytic"
    rates = {}
    for name, p in (("default", params_24), *((h, _params(h)) for h in HOOP_TERMS)):
        s = AxisymmetricDropletSolver.from_droplet(R0_M, U0_M_S, RHO_KG_M3, 1e-6, p)
        s.v_m_s[:, 0] = 0.1 * s.x_m[:, 0] / R0_M
        rates[name] = s.density_rate_now()
    assert np.array_equal(rates["default"], rates["analytic"])
    assert not np.array_equal(rates["kernel"], rates["analytic"])


def test_an_unknown_or_unsupported_hoop_term_is_refused():
    with pytest.raises(ValueError, match=r"hoop_term must be one of analytic, kernel"):
        SPHParameters(hoop_term="exact")
    p = SPHParameters.from_mapping({"dx_m": R0_M / 6, "hoop_term": "kernel"})
    with pytest.raises(ValueError, match=r"DropletSolver takes hoop_term in \('analytic',\)"):
        DropletSolver.from_droplet(R0_M, U0_M_S, RHO_KG_M3, 1e-6, p)
