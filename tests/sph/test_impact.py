"""Closed-form rigid-wall anchors and the moving average (sph.impact)."""

import math

import numpy as np
import pytest

import sph
from sph.impact import (
    dns_peak_force_N,
    dns_peak_time_s,
    empirical_peak_force_N,
    moving_average,
    wagner_force_N,
)

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial

RHO = 815.546
U0 = 2.0
R0 = 1.5e-3


def _nonuniform_times(n=400, t_end=3e-3, seed=0):
    rng = np.random.default_rng(seed)
    dt = rng.uniform(0.5, 1.5, n - 1)
    return np.concatenate([[0.0], np.cumsum(dt)]) * (t_end / dt.sum())


def test_moving_average_of_a_constant_is_the_constant():
    t = _nonuniform_times()
    for w in (1e-5, 1e-4, 5e-3):  # inside the record, and wider than the whole record
        avg = moving_average(t, np.full(t.size, 0.0247), w)
        assert np.allclose(avg, 0.0247, rtol=1e-12, atol=0.0)


def test_moving_average_of_a_ramp_is_exact_away_from_the_ends():
    w = 1e-4
    slope = -300.0
    t = np.linspace(0.0, 3e-3, 701)  # uniform steps of 4.3 us: w is not a multiple of them
    f = 2.0 + slope * t
    avg = moving_average(t, f, w)
    inside = (t - w / 2 >= t[0]) & (t + w / 2 <= t[-1])
    assert inside.sum() > 0.9 * t.size
    # The cumulative integral of a ramp is quadratic and is interpolated linearly at both
    # ends of the window; on a uniform grid both ends sit at the same fraction of their
    # interval, so the two interpolation errors cancel: exact up to round-off (the cumulative
    # sum reaches ~5e-3 against window integrals of ~2e-4).
    assert np.abs(avg[inside] - f[inside]).max() <= 1e-10 * np.abs(f).max()
    # At the ends the window is truncated to [t0, t0 + w/2]: the average is f at its centre,
    # up to the interpolation error of the one end that is off the grid, at most
    # |slope| dt^2 / 8 over the width w/2.
    dt = t[1] - t[0]
    assert avg[0] == pytest.approx(2.0 + slope * 0.25 * w, abs=abs(slope) * dt**2 / (4.0 * w))
    # On a non-uniform grid each end is off by at most |slope| dt_max^2 / 8 of integral.
    t = _nonuniform_times()
    f = 2.0 + slope * t
    avg = moving_average(t, f, w)
    inside = (t - w / 2 >= t[0]) & (t + w / 2 <= t[-1])
    bound = abs(slope) * np.diff(t).max() ** 2 / (4.0 * w)
    assert np.abs(avg[inside] - f[inside]).max() <= bound


def test_moving_average_preserves_the_integral_for_a_window_inside_the_record():
    t = np.linspace(0.0, 3e-3, 3001)
    w = 1e-4
    # A force pulse that vanishes more than w/2 before the ends of the record.
    f = np.where((t > 0.5e-3) & (t < 2e-3), np.sin(np.pi * (t - 0.5e-3) / 1.5e-3) ** 2, 0.0)
    avg = moving_average(t, f, w)

    def trapezoid(y):
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))

    # Each average is the window integral / w; on this uniform grid (the window spans 100
    # intervals exactly) it is the trapezoidal integral of the samples inside the window.
    k = 1200
    window = slice(k - 50, k + 51)
    ref = float(np.sum(0.5 * (f[window][1:] + f[window][:-1]) * np.diff(t[window])))
    assert avg[k] * w == pytest.approx(ref, rel=1e-12)
    # Averaging moves no impulse across the ends: on this grid the average is a discrete
    # convolution with weights summing to one, so the integral is kept to round-off.
    assert trapezoid(avg) == pytest.approx(trapezoid(f), rel=1e-12)


def test_wagner_force_by_hand():
    # rho = 815.546 kg/m^3, U0 = 2 m/s, R0 = 1.5 mm, t = 0.1 ms:
    # 6 sqrt(3) = 10.3923, U0^2.5 = 5.65685, R0^1.5 = 5.80948e-5, sqrt(t) = 0.01, so
    # F = 10.3923 * 815.546 * 5.65685 * 5.80948e-5 * 0.01 = 0.0278530 N.
    assert wagner_force_N(1e-4, RHO, U0, R0) == pytest.approx(0.0278530, rel=2e-6)
    # It is d/dt of the added-mass momentum (4/3) rho a^3 U0 with a = sqrt(3 R0 U0 t).
    t, eps = 1e-4, 1e-9

    def momentum(s):
        return 4.0 / 3.0 * RHO * math.sqrt(3.0 * R0 * U0 * s) ** 3 * U0

    fd = (momentum(t + eps) - momentum(t - eps)) / (2.0 * eps)
    assert wagner_force_N(t, RHO, U0, R0) == pytest.approx(fd, rel=1e-6)
    out = wagner_force_N(np.array([-1e-4, 0.0, 4e-4]), RHO, U0, R0)
    assert out.shape == (3,)
    assert out[0] == 0.0 and out[1] == 0.0
    assert out[2] == pytest.approx(2.0 * 0.0278530, rel=2e-6)  # sqrt(4) times the above


def test_empirical_and_dns_peaks_of_the_paper_case():
    # The paper's figure caption: F_emp,p = 3.36 rho U0^2 R0^2 = 0.0247 N.
    f_emp = empirical_peak_force_N(RHO, U0, R0)
    assert round(f_emp, 4) == 0.0247
    assert f_emp == pytest.approx(0.0247, abs=5e-5)
    assert dns_peak_force_N(RHO, U0, R0) == pytest.approx(3.24 * RHO * U0**2 * R0**2, rel=1e-14)
    assert dns_peak_force_N(RHO, U0, R0) == pytest.approx(0.81 * RHO * U0**2 * (2 * R0) ** 2)
    assert dns_peak_time_s(U0, R0) == pytest.approx(0.25e-3, rel=1e-14)


def test_names_are_exported_once():
    from sph import rigid

    assert rigid.empirical_peak_force_N is empirical_peak_force_N
    assert sph.empirical_peak_force_N is empirical_peak_force_N
    for name in ("moving_average", "wagner_force_N", "dns_peak_force_N", "dns_peak_time_s"):
        assert name in sph.__all__
        assert getattr(sph, name) is getattr(sph.impact, name)
