"""The rigid-wall force measures of :mod:`sph.axisymmetric.impact_analysis` on synthetic
histories whose answers are known in closed form (numpy only, well under a second)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sph.axisymmetric.impact_analysis import (
    FIT_METHODS,
    contact_line_mach,
    fit_square_root_rise,
    impulse_at,
    ringing,
    wagner_coefficient,
    wagner_impulse_N_s,
)

RHO, U0, R0 = 815.546, 2.0, 1.5e-3


def _steps(t_end_s: float, dt_s: float, seed: int = 0) -> np.ndarray:
    """Sample times from -5 us with steps varying by +-30 % about ``dt_s`` (as SPH steps do)."""
    rng = np.random.default_rng(seed)
    dt = dt_s * (1.0 + 0.3 * rng.uniform(-1.0, 1.0, int(1.5 * (t_end_s + 5e-6) / dt_s)))
    t = -5e-6 + np.concatenate([[0.0], np.cumsum(dt)])
    return t[t <= t_end_s]


@pytest.mark.parametrize("method", FIT_METHODS)
@pytest.mark.parametrize("shift_s", [-3e-6, 0.0, 4e-6])
@pytest.mark.parametrize("fraction", [0.75, 1.0])
def test_fit_recovers_coefficient_and_shift(method: str, shift_s: float, fraction: float):
    """F = a sqrt(t - t_s) on 0.12 us steps: a to 0.1 %, t_s to 0.05 us (measured: 1.8e-5 and
    0.0013 us for the impulse, whose trapezoid misses the square root's start; exact for F^2)."""
    a = fraction * wagner_coefficient(RHO, U0, R0)
    t = _steps(100e-6, 0.12e-6)
    f = a * np.sqrt(np.maximum(t - shift_s, 0.0))
    fit = fit_square_root_rise(t, f, 8e-6, 75e-6, method=method)
    assert fit.coefficient == pytest.approx(a, rel=1e-3)
    assert fit.time_shift_s == pytest.approx(shift_s, abs=5e-8)
    assert fit.r_squared > 0.9999


def test_impulse_fit_ignores_fast_noise_that_biases_force_squared():
    """A 200 kHz sine of 30 % of Wagner's force at 25 us on the rise: the impulse fit keeps a to
    1 % and t_s to 1 us, small against the 25 us of the first check time (measured -0.43 %,
    -0.32 us: the sine's impulse at the window's ends); the F^2 line is lifted by the sine's
    variance, t_s -= var / a^2 = 1.1 us (measured -1.65 us): the bias the impulse form avoids."""
    a = 0.8 * wagner_coefficient(RHO, U0, R0)
    t = _steps(100e-6, 0.12e-6, seed=1)
    noise = 0.3 * a * math.sqrt(25e-6) * np.sin(2 * np.pi * 2e5 * t)
    f = a * np.sqrt(np.maximum(t, 0.0)) + noise
    fit = fit_square_root_rise(t, f, 8e-6, 75e-6)
    assert fit.coefficient == pytest.approx(a, rel=1e-2)
    assert abs(fit.time_shift_s) < 1e-6
    assert fit_square_root_rise(t, f, 8e-6, 75e-6, "force_squared").time_shift_s < -1e-6


def test_fit_refuses_bad_input():
    t = np.linspace(0.0, 1e-4, 50)
    with pytest.raises(ValueError, match="method"):
        fit_square_root_rise(t, np.sqrt(t), 0.0, 1e-4, method="cubic")
    with pytest.raises(ValueError, match="three are needed"):
        fit_square_root_rise(t, np.sqrt(t), 2e-4, 3e-4)
    with pytest.raises(ValueError, match="no square-root rise"):
        fit_square_root_rise(t, 1.0 - t * 1e3, 1e-5, 1e-4, "force_squared")


def test_impulse_against_closed_form():
    """int_0^t a sqrt(t') dt' = (2/3) a t^(3/2) from samples starting before contact: to 3e-4
    relative at 25 and 75 us on 0.12 us steps (measured 8.5e-5, 1.6e-5; the trapezoid at the
    square root's start); nan beyond the record; Wagner's own impulse by definition."""
    a = wagner_coefficient(RHO, U0, R0)
    assert a == pytest.approx(6 * math.sqrt(3) * RHO * U0**2.5 * R0**1.5, rel=1e-14)
    t = _steps(100e-6, 0.12e-6, seed=2)
    f = a * np.sqrt(np.maximum(t, 0.0))
    got = impulse_at(t, f, [25e-6, 75e-6, 1.0])
    want = wagner_impulse_N_s([25e-6, 75e-6], RHO, U0, R0)
    np.testing.assert_allclose(got[:2], want, rtol=3e-4)
    assert np.isnan(got[2])


@pytest.mark.parametrize("frequency_Hz", [11e3, 16e3, 22e3, 30e3])
@pytest.mark.parametrize("phase", [0.3, 1.2])
def test_ringing_recovers_a_sine(frequency_Hz: float, phase: float):
    """A slow half-sine of 0.024 N over 1.5 ms plus a sine of 0.002 N, in the benchmark's window
    0.1-0.38 ms (3.1 periods or more): the spectral peak within one frequency bin (1/0.28 ms =
    3.6 kHz) and the amplitude to 6 % (measured: 0.7 % to 4.1 % low, the energy a window of a
    non-integer number of periods leaks out of the band, and the cubic's share of the sine)."""
    t = _steps(0.6e-3, 0.12e-6, seed=3)
    slow = 0.024 * np.sin(np.pi * np.clip(t, 0, None) / 1.5e-3)
    f = slow + 2e-3 * np.sin(2 * np.pi * frequency_Hz * t + phase)
    r = ringing(t, f, 0.1e-3, 0.38e-3)
    assert abs(r.frequency_Hz - frequency_Hz) <= 1 / 0.28e-3
    assert r.amplitude_N == pytest.approx(2e-3, rel=0.06)
    assert r.rms_N == pytest.approx(2e-3 / math.sqrt(2), rel=0.06)
    centred = ringing(t, f, 0.1e-3, 0.38e-3, center_Hz=1.2 * frequency_Hz)
    assert centred.frequency_Hz == r.frequency_Hz
    assert centred.amplitude_N == pytest.approx(2e-3, rel=0.06)


def test_contact_line_mach_is_the_wetted_radius_speed():
    """(da/dt) / c0 of a = sqrt(3 R0 U0 t) against a central difference (to 1e-6)."""
    t, h, c0 = 25e-6, 1e-10, 40.0
    a = np.sqrt(3 * R0 * U0 * np.array([t - h, t + h]))
    want = (a[1] - a[0]) / (2 * h) / c0
    assert contact_line_mach(t, R0, U0, c0)[0] == pytest.approx(want, rel=1e-6)
