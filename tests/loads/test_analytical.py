"""The analytical load against its own equations, quadrature and the paper's numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from ancm_fenicsx.io.results import trapezoid
from ancm_fenicsx.loads.analytical import (
    FORCE_COEFF_A,
    FORCE_COEFF_B,
    AnalyticalLoad,
    UniformDiskLoad,
    force_nondim,
    pressure_eq1,
    pressure_eq2,
    pressure_nondim,
    r_max_nondim,
)
from ancm_fenicsx.loads.table import TabulatedLoad, write_load_table
from sph.impact import empirical_peak_force_N

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial

TABLE1 = dict(radius_m=1.5e-3, speed_m_s=2.0, density_kg_m3=815.546)
END_NONDIM = 1.39e-3 * 2.0 / 1.5e-3  # the paper's 1.39 ms in units of R0/U0


@pytest.mark.parametrize("t", [1e-4, 0.05, 0.3, 1.0, 3.0])
def test_eq2_is_eq1_at_normal_impact(t):
    r = np.linspace(0.0, 0.999 * math.sqrt(3 * t), 101)
    np.testing.assert_allclose(pressure_eq2(r, t), pressure_eq1(r, t, math.pi / 2), rtol=1e-12)


@pytest.mark.parametrize("t", [1e-3, 0.1, 0.5, 1.0, END_NONDIM, 3.0, 10.0])
def test_closed_form_force_matches_quadrature(t):
    # integrand bounded on [0, r_max]: adaptive quadrature reaches ~1e-14 here
    rm = float(r_max_nondim(t))
    val, err = quad(lambda r: pressure_eq2(r, t) * r, 0.0, rm, epsabs=0, epsrel=1e-13, limit=200)
    assert err < 1e-12 * abs(val)
    assert force_nondim(t) == pytest.approx(2 * math.pi * val, rel=1e-8)


def test_closed_form_peak_and_zero():
    # f = B sqrt(t) - A t peaks at (B/2A)^2 and vanishes at (B/A)^2: the discrepancy with the
    # paper's 0.5 ms peak; 2.30 ms and 9.20 ms for Table 1 (R0/U0 = 0.75 ms)
    t_peak = (FORCE_COEFF_B / (2 * FORCE_COEFF_A)) ** 2
    assert t_peak * 0.75 == pytest.approx(2.300, abs=1e-3)
    assert (FORCE_COEFF_B / FORCE_COEFF_A) ** 2 * 0.75 == pytest.approx(9.2005, abs=1e-3)
    ts = np.linspace(0, 12, 120001)
    assert ts[np.argmax(force_nondim(ts))] == pytest.approx(t_peak, abs=1e-4)


def test_empirical_peak_of_table1():
    # the paper's Fig. 4 caption: F_emp = 0.0247 N (three digits)
    assert empirical_peak_force_N(815.546, 2.0, 1.5e-3) == pytest.approx(0.0247, abs=5e-5)


def test_si_conversion_of_force_and_pressure():
    load = AnalyticalLoad(**TABLE1, end_time_nondim=END_NONDIM)
    scale = 815.546 * 4.0 * (1.5e-3) ** 2
    assert load.force_scale_N == pytest.approx(scale, rel=1e-15)
    assert load.force_N(0.45e-3) == pytest.approx(force_nondim(0.6) * scale, rel=1e-14)
    r = np.array([0.0, 0.3e-3])
    expect = pressure_nondim(r / 1.5e-3, 0.6) * 815.546 * 4.0
    np.testing.assert_allclose(load.pressure_Pa(r, 0.45e-3), expect, rtol=1e-14)
    assert load.end_time_s == pytest.approx(1.39e-3, rel=1e-12)
    assert load.force_N(1.4e-3) == 0.0 and np.all(load.pressure_Pa(r, 1.4e-3) == 0.0)


def test_r_max_inside_wetted_radius():
    t = np.logspace(-8, 3, 2000)
    assert np.all(r_max_nondim(t) < np.sqrt(3 * t))
    # outside r_max the pressure is zero, inside it is finite and positive near the axis
    p = pressure_nondim(np.array([0.0, 1.001 * float(r_max_nondim(0.2))]), 0.2)
    assert p[0] > 0 and p[1] == 0.0


def test_impulse_closed_form():
    load = AnalyticalLoad(**TABLE1, end_time_nondim=END_NONDIM)
    t = np.linspace(0.0, 1.39e-3, 200001)
    f = load.force_N(t)
    numeric = float(0.5 * np.sum((f[1:] + f[:-1]) * np.diff(t)))
    assert load.impulse_N_s() == pytest.approx(numeric, rel=1e-6)  # trapezoid error ~ (dt)^1.5


@pytest.mark.parametrize("suffix", [".csv", ".h5"])
def test_table_reproduces_analytical(tmp_path, suffix):
    load = AnalyticalLoad(**TABLE1, end_time_nondim=END_NONDIM)
    t_s = np.linspace(0.0, 1.39e-3, 140)
    r_m = np.linspace(0.0, 4e-3, 801)
    table = TabulatedLoad.from_file(write_load_table(load, t_s, r_m, tmp_path / f"p{suffix}"))
    # at the table's own nodes the interpolation is exact
    for t in t_s[[1, 40, 139]]:
        np.testing.assert_allclose(table.pressure_Pa(r_m, t), load.pressure_Pa(r_m, t), rtol=1e-15)
    # between nodes the face force agrees within the interpolation error (dr = R0/300: the
    # jump at r_max is smeared over one cell, ~ 2 dr / r_max < 3 % at t = 0.4 ms)
    r = np.linspace(0.0, 4e-3, 40001)
    for t in (0.40e-3, 0.83e-3, 1.21e-3):
        f_tab = trapezoid(2 * np.pi * r * table.pressure_Pa(r, t), r)
        assert f_tab == pytest.approx(float(load.force_N(t)), rel=0.03)
    assert table.pressure_Pa(r_m, 2e-3).max() == 0.0


def test_table_support_follows_its_non_zero_samples():
    load = AnalyticalLoad(**TABLE1, end_time_nondim=END_NONDIM)
    t_s = np.linspace(0.0, 1.6e-3, 161)  # past the end: zero rows
    r_m = np.linspace(0.0, 4e-3, 801)
    dr = r_m[1]
    p = np.array([load.pressure_Pa(r_m, float(t)) for t in t_s])
    table = TabulatedLoad(t_s, r_m, p)
    for t in (0.2e-3, 0.6e-3, 1.2e-3):  # at the nodes: r_max rounded up to the next node + 1
        k = int(np.argmin(np.abs(t_s - t)))
        exact = load.support_radius_m(float(t_s[k]))
        assert exact <= table.support_radius_m(float(t_s[k])) <= exact + 2 * dr
    # beyond the support the interpolated pressure is zero, between nodes too
    t = 0.655e-3
    beyond = r_m[r_m > table.support_radius_m(t)]
    assert beyond.size and not table.pressure_Pa(beyond, t).any()
    assert table.support_radius_m(-1e-6) == table.support_radius_m(2e-3) == 0.0
    assert table.max_support_radius_m(1.6e-3) == pytest.approx(
        load.max_support_radius_m(1.6e-3), abs=2 * dr
    )


def test_table_rejects_bad_files(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,radius,p\n0,0,1\n")
    with pytest.raises(ValueError, match="header"):
        TabulatedLoad.from_file(bad)
    with pytest.raises(FileNotFoundError):
        TabulatedLoad.from_file(tmp_path / "missing.csv")


def test_uniform_disk_ramp():
    load = UniformDiskLoad(100.0, radius_m=1e-3, ramp_time_s=1e-3)
    r = np.array([0.0, 0.999e-3, 1.001e-3])
    np.testing.assert_allclose(load.pressure_Pa(r, 0.5e-3), [50.0, 50.0, 0.0])
    np.testing.assert_allclose(load.pressure_Pa(r, 2e-3), [100.0, 100.0, 0.0])


# ------------------------------------------------------------------ cases the mutants showed
# a droplet whose scales are all different from 1 and whose U0^2 differs from 2 U0
R0_M, U0_M_S, RHO_KG_M3 = 1.5e-3, 3.0, 815.546
_C = 3.0 - 16.0 / (3.0 * math.pi**2)  # eq. (3): r_max^2 = c t


def _eq2_by_hand(r, t):
    """Eqs. (2)-(3), dimensionless, written out: zero outside 0 < t and r^2 <= c t."""
    if t <= 0.0 or r * r > _C * t:
        return 0.0
    s = 3.0 * t - r * r
    return -(2.0 / math.pi**2) * r * r / s + (3.0 / math.pi) / math.sqrt(s)


def test_the_pointwise_pressure_is_eq2_in_si_units_with_its_end_time():
    load = AnalyticalLoad(R0_M, U0_M_S, RHO_KG_M3, end_time_nondim=1.8533)
    T, P = R0_M / U0_M_S, RHO_KG_M3 * U0_M_S**2
    assert load.time_scale_s == T and load.pressure_scale_Pa == pytest.approx(P, rel=1e-15)
    rng = np.random.default_rng(8)
    t = np.concatenate([rng.uniform(-0.2, 2.2, 400), [0.0, 0.3, 0.9, 1.5]])
    r = np.concatenate([rng.uniform(0.0, 2.5, 400), [0.0, 0.0, 0.5, 2.0]])
    on = [_eq2_by_hand(ri, ti) if ti <= 1.8533 else 0.0 for ri, ti in zip(r, t, strict=True)]
    expected = P * np.array(on)
    assert sum(e != 0 for e in expected) > 100 and sum(e == 0 for e in expected) > 100
    out = np.empty_like(r)
    load.pressure_pointwise_Pa(r * R0_M, t * T, out)  # scratch copies, scaled in place
    np.testing.assert_allclose(out, expected, rtol=1e-12)


def test_the_pressure_at_one_time_is_eq2_in_si_units():
    load = AnalyticalLoad(R0_M, U0_M_S, RHO_KG_M3)  # no end time: eqs. (2)-(3) for ever
    assert load.end_time_nondim == math.inf
    r = np.linspace(0.0, 2.5, 101)
    for t in (0.05, 0.7, 1.3, 5.0):
        expected = [RHO_KG_M3 * U0_M_S**2 * _eq2_by_hand(x, t) for x in r]
        got = load.pressure_Pa(r * R0_M, t * R0_M / U0_M_S)
        np.testing.assert_allclose(got, expected, rtol=1e-12)
        assert load.support_radius_m(t * R0_M / U0_M_S) == pytest.approx(
            math.sqrt(_C * t) * R0_M, rel=1e-14
        )


def test_the_support_ends_with_the_load():
    load = AnalyticalLoad(R0_M, U0_M_S, RHO_KG_M3, end_time_nondim=1.8533)
    T = R0_M / U0_M_S
    assert load.support_radius_m(1.8 * T) == pytest.approx(math.sqrt(_C * 1.8) * R0_M)
    assert load.support_radius_m(1.9 * T) == 0.0 and load.support_radius_m(-T) == 0.0
    np.testing.assert_array_equal(load.pressure_Pa([0.0, 1e-4], 1.9 * T), [0.0, 0.0])


def test_the_impulse_is_the_integral_of_the_force():
    load = AnalyticalLoad(R0_M, U0_M_S, RHO_KG_M3, end_time_nondim=1.8533)
    T = R0_M / U0_M_S
    for t_s in (-1e-4, 0.3 * T, 0.9 * T, 1.5 * T, 4.0 * T):
        t_end = min(max(t_s, 0.0), 1.8533 * T)
        f = lambda t: float(load.force_N(t))  # noqa: E731
        by_quad = quad(f, 0.0, t_end, epsabs=0, epsrel=1e-12, limit=200)[0] if t_end else 0
        assert load.impulse_N_s(t_s) == pytest.approx(by_quad, rel=1e-9, abs=1e-18)


@pytest.mark.parametrize("theta_deg", [60.0, 80.0])
def test_eq1_at_an_oblique_angle_is_its_formula(theta_deg):
    # eq. (1) written out: -(2/pi^2)(cos th - r sin th / sqrt(a^2 - r^2))^2
    #                      + (2/pi) a a' sin th / sqrt(a^2 - r^2), a = sqrt(3t), a' = 3/(2a)
    th, t = math.radians(theta_deg), 0.4
    a, da = math.sqrt(3 * t), 1.5 / math.sqrt(3 * t)
    r = np.linspace(0.0, 0.95 * a, 40)
    root = np.sqrt(a * a - r * r)
    expected = -(2 / math.pi**2) * (math.cos(th) - r * math.sin(th) / root) ** 2
    expected += (2 / math.pi) * a * da * math.sin(th) / root
    np.testing.assert_allclose(pressure_eq1(r, t, th), expected, rtol=1e-13)


def test_the_uniform_disk_ramps_as_half_a_cosine():
    p0, ramp = 250.0, 4e-5
    load = UniformDiskLoad(p0, radius_m=1e-3, ramp_time_s=ramp)
    for t, amp in ((-1e-6, 0.0), (ramp / 4, p0 * (1 - math.sqrt(0.5)) / 2), (ramp / 2, p0 / 2)):
        assert load.amplitude_Pa(t) == pytest.approx(amp, rel=1e-14, abs=1e-12)
    assert load.amplitude_Pa(2 * ramp) == p0
    np.testing.assert_array_equal(load.pressure_Pa([0.0, 1e-3, 2e-3], ramp), [p0, p0, 0.0])
    step = UniformDiskLoad(p0)  # the defaults: a step over the whole face
    assert step.amplitude_Pa(1e-9) == p0 and step.support_radius_m(0.0) == math.inf
    np.testing.assert_array_equal(step.pressure_Pa([0.0, 1.0], 1e-9), [p0, p0])


def test_the_load_of_a_case_is_its_droplet_and_end_time():
    from ancm_fenicsx.config import load_case
    from tests.conftest import REPO

    case = load_case(REPO / "cases/case1.toml")
    load = AnalyticalLoad.from_case(case)
    d = case.droplet
    assert (load.radius_m, load.speed_m_s, load.density_kg_m3) == (
        d.radius_m, d.speed_m_s, d.density_kg_m3,
    )  # fmt: skip
    assert load.end_time_nondim == case.load.end_time_nondim
