r"""Measures of a rigid-wall force history: early rise against Wagner's law, ringing, Mach.

``t`` is the time since first contact throughout (the caller subtracts
:attr:`sph.RigidWallResult.impact_time_s`); the force is sampled at the SPH steps (not
uniformly).

* :func:`impulse_at` and :func:`wagner_impulse_N_s`: the impulse ``int_0^t F dt`` of the history
  and of Wagner's ``F_W = a_W t^(1/2)`` (:func:`sph.impact.wagner_force_N`), ``(2/3) a_W t^(3/2)``;
* :func:`fit_square_root_rise`: ``F = a (t - t_s)^(1/2)`` fitted to the early force as a
  straight line (``F^2`` or the impulse to the power 2/3 against ``t``), so the coefficient
  ``a`` and the time shift ``t_s`` of a square-root rise that starts late (or early) are
  separated;
* :func:`ringing`: the fast part of the force over a window, ``F`` less its least-squares
  cubic there: its spectral peak ``f_p`` and the amplitude of the sine of equal energy in the
  band ``[f_p / 2, 2 f_p]`` around that peak;
* :func:`contact_line_mach`: the speed of Wagner's wetted radius ``a = sqrt(3 R0 U0 t)``,
  ``da/dt = sqrt(3 R0 U0 / t) / 2``, over the sound speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..impact import wagner_force_N

__all__ = [
    "RINGING_BAND_FACTOR",
    "FIT_METHODS",
    "Ringing",
    "SquareRootFit",
    "contact_line_mach",
    "fit_square_root_rise",
    "impulse_at",
    "ringing",
    "wagner_coefficient",
    "wagner_impulse_N_s",
]

#: the ringing band is ``[f_p / RINGING_BAND_FACTOR, f_p * RINGING_BAND_FACTOR]``
RINGING_BAND_FACTOR: float = 2.0


def impulse_at(
    t_s: npt.ArrayLike, force_N: npt.ArrayLike, times_s: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """The impulse ``int_0^t F dt`` (N s) at ``times_s`` (trapezoidal, ``F`` linear between
    samples, ``F = 0`` before the first sample if it is after ``t = 0``); nan beyond the record.

    Args:
        t_s: Sample times since contact (s), increasing.
        force_N: The force at those times (N).
        times_s: Where the impulse is wanted (s since contact).
    """
    t = np.asarray(t_s, dtype=np.float64)
    f = np.asarray(force_N, dtype=np.float64)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
    at = np.atleast_1d(np.asarray(times_s, dtype=np.float64))
    i0 = int(np.searchsorted(t, 0.0))  # the impulse before t = 0 is not counted
    cum0 = np.interp(0.0, t, cum) if i0 > 0 else 0.0
    out = np.interp(at, t, cum) - cum0
    out[at > t[-1]] = np.nan
    return out


def wagner_coefficient(density_kg_m3: float, speed_m_s: float, radius_m: float) -> float:
    """``a_W = 6 sqrt(3) rho U0^(5/2) R0^(3/2)`` (N s^-1/2): Wagner's ``F = a_W t^(1/2)``."""
    return float(wagner_force_N(1.0, density_kg_m3, speed_m_s, radius_m))


def wagner_impulse_N_s(
    t_s: npt.ArrayLike, density_kg_m3: float, speed_m_s: float, radius_m: float
) -> npt.NDArray[np.float64]:
    """Wagner's impulse ``(2/3) a_W t^(3/2)`` (N s) since contact at ``t_s``."""
    t = np.maximum(np.atleast_1d(np.asarray(t_s, dtype=np.float64)), 0.0)
    return (2.0 / 3.0) * wagner_coefficient(density_kg_m3, speed_m_s, radius_m) * t**1.5


@dataclass(frozen=True)
class SquareRootFit:
    """``F = a (t - t_s)^(1/2)`` fitted as ``F^2 = a^2 (t - t_s)``.

    Attributes:
        coefficient: ``a`` (N s^-1/2).
        time_shift_s: ``t_s`` (s): the rise starts ``t_s`` after the assumed contact.
        r_squared: The coefficient of determination of the straight line in ``F^2``.
    """

    coefficient: float
    time_shift_s: float
    r_squared: float


#: the fits of :func:`fit_square_root_rise`
FIT_METHODS: tuple[str, ...] = ("impulse", "force_squared")


def _weighted_line(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Slope, intercept and R^2 of the least-squares line through ``(x, y)``, each sample
    weighted by its share of the ``x`` range (SPH steps are not uniform)."""
    w = np.gradient(x)
    xm, ym = np.average(x, weights=w), np.average(y, weights=w)
    slope = float(np.sum(w * (x - xm) * (y - ym)) / np.sum(w * (x - xm) ** 2))
    intercept = float(ym - slope * xm)
    residual = np.sum(w * (y - intercept - slope * x) ** 2)
    return slope, intercept, float(1.0 - residual / np.sum(w * (y - ym) ** 2))


def fit_square_root_rise(
    t_s: npt.ArrayLike,
    force_N: npt.ArrayLike,
    t_min_s: float,
    t_max_s: float,
    method: str = "impulse",
) -> SquareRootFit:
    """Fit ``F = a (t - t_s)^(1/2)`` to the samples with ``t_min_s <= t <= t_max_s``.

    ``"force_squared"``: the straight line ``F^2 = a^2 (t - t_s)``. ``"impulse"`` (default):
    the same law integrated from the record's start (before contact the wall force is zero),
    ``I = (2/3) a (t - t_s)^(3/2)``, as the straight
    line ``I^(2/3) = (2a/3)^(2/3) (t - t_s)``. Both are exact for the law; on a raw SPH force
    the first is biased, ``<F^2> = <F>^2 + var F``, so fast noise of constant variance lifts
    the line and moves ``t_s`` early, while the impulse integrates the noise away.

    Args:
        t_s: Times since contact (s), increasing, from before the rise starts.
        force_N: The raw force (N) (averaging would bend the square root).
        t_min_s, t_max_s: The fitting window (s since contact), ``t_min_s >= 0``.
        method: One of :data:`FIT_METHODS`.

    Raises:
        ValueError: an unknown method, fewer than three samples in the window, or a slope
            that is not positive.
    """
    if method not in FIT_METHODS:
        raise ValueError(f"method {method!r}: one of {FIT_METHODS}")
    t = np.asarray(t_s, dtype=np.float64)
    f = np.asarray(force_N, dtype=np.float64)
    sel = (t >= t_min_s) & (t <= t_max_s)
    if sel.sum() < 3:
        raise ValueError(f"{sel.sum()} samples in [{t_min_s}, {t_max_s}] s: three are needed")
    if method == "force_squared":
        y = f[sel] ** 2
    else:
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
        y = np.maximum(cum[sel], 0.0) ** (2.0 / 3.0)
    slope, intercept, r2 = _weighted_line(t[sel], y)
    if not slope > 0.0:
        raise ValueError(f"the slope of the fitted line is {slope:.3g}: no square-root rise")
    a = math.sqrt(slope) if method == "force_squared" else 1.5 * slope**1.5
    return SquareRootFit(a, -intercept / slope, r2)


@dataclass(frozen=True)
class Ringing:
    """The fast part of a force history (:func:`ringing`).

    Attributes:
        frequency_Hz: The spectral peak ``f_p`` of the detrended force in the window.
        amplitude_N: ``sqrt(2)`` times the RMS of the detrended force band-passed to
            ``[f_p / 2, 2 f_p]``: the amplitude of the sine of the same energy.
        rms_N: RMS of the detrended force (every frequency) in the window.
    """

    frequency_Hz: float
    amplitude_N: float
    rms_N: float


def ringing(
    t_s: npt.ArrayLike,
    force_N: npt.ArrayLike,
    t_min_s: float,
    t_max_s: float,
    min_frequency_Hz: float = 4.0e3,
    trend_degree: int = 3,
    center_Hz: float | None = None,
) -> Ringing:
    """The ringing of a force history over ``[t_min_s, t_max_s]`` (module docstring).

    The force is resampled uniformly in the window (as many samples as it has there), less its
    least-squares polynomial of ``trend_degree`` (the slow impact force; a moving average
    would also pass part of the ringing: the 0.1 ms average keeps ``sinc(pi f w)`` of a
    sine, -9 to +23 % of it between 8 and 22 kHz); its spectrum is searched for the peak
    above ``min_frequency_Hz`` and band-passed around it (module docstring).

    Args:
        t_s: Sample times (s), increasing.
        force_N: The force (N).
        t_min_s, t_max_s: The analysis window (s), inside the record.
        min_frequency_Hz: The lowest frequency searched for the peak (Hz).
        trend_degree: Degree of the polynomial removed as the slow force.
        center_Hz: The band's centre if given (a frequency expected from the physics, e.g.
            the droplet's acoustic one); ``frequency_Hz`` is then the spectral peak in the
            band.

    Raises:
        ValueError: fewer than 16 samples in the window.
    """
    t = np.asarray(t_s, dtype=np.float64)
    f = np.asarray(force_N, dtype=np.float64)
    n = int(((t >= t_min_s) & (t <= t_max_s)).sum())
    if n < 16:
        raise ValueError(f"{n} samples in the window: too few for a spectrum")
    tu = np.linspace(t_min_s, t_max_s, n)
    y = np.interp(tu, t, f)
    x = (tu - tu.mean()) / (t_max_s - t_min_s)
    y = y - np.polyval(np.polyfit(x, y, trend_degree), x)
    spec = np.fft.rfft(y)
    freq = np.fft.rfftfreq(n, tu[1] - tu[0])
    if center_Hz is None:
        search = freq >= min_frequency_Hz
        fp = float(freq[search][np.argmax(np.abs(spec[search]))])
    else:
        fp = float(center_Hz)
    band = (freq >= fp / RINGING_BAND_FACTOR) & (freq <= fp * RINGING_BAND_FACTOR)
    if center_Hz is not None:
        fp = float(freq[band][np.argmax(np.abs(spec[band]))])
    y_band = np.fft.irfft(np.where(band, spec, 0.0), n)
    amplitude = math.sqrt(2.0) * float(np.sqrt(np.mean(y_band**2)))
    return Ringing(fp, amplitude, float(np.sqrt(np.mean(y**2))))


def contact_line_mach(
    t_s: npt.ArrayLike, radius_m: float, speed_m_s: float, sound_speed_m_s: float
) -> npt.NDArray[np.float64]:
    """``(da/dt) / c0`` of Wagner's wetted radius ``a = sqrt(3 R0 U0 t)`` at ``t_s > 0`` (s)."""
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    return 0.5 * np.sqrt(3.0 * radius_m * speed_m_s / t) / sound_speed_m_s
