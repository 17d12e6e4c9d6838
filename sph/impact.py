r"""Closed-form anchors of a droplet impact on a rigid wall, and the one force-smoothing rule.

A droplet of radius ``R0`` (diameter ``D0 = 2 R0``), density ``rho`` and speed ``U0``
hitting a rigid flat wall; ``t`` is the time since first contact. These are the references
the SPH and ANCM force histories are compared with:

* :func:`wagner_force_N`: the early rise ``F = 6 sqrt(3) rho U0^(5/2) R0^(3/2) t^(1/2)``
  (Wagner-type theory of the self-similar impact, measured by Gordillo et al. 2018);
* :func:`empirical_peak_force_N`: the measured peak ``3.36 rho U0^2 R0^2`` (Zhang et al. 2017;
  the paper's ``F_emp,p``);
* :func:`dns_peak_force_N`, :func:`dns_peak_time_s`: the high-Reynolds-number peak
  ``0.81 rho U0^2 D0^2`` at ``t = D0 / (6 U0)`` (approximately);
* :func:`moving_average`: the centred moving average that every smoothed force history of the
  package uses (:meth:`sph.RigidWallResult.smoothed_force_N`).

No time origin is applied here: the caller passes ``t`` since first contact.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = [
    "FORCE_WINDOW_S",
    "EMPIRICAL_PEAK_COEFFICIENT",
    "DNS_PEAK_COEFFICIENT",
    "empirical_peak_force_N",
    "wagner_force_N",
    "dns_peak_force_N",
    "dns_peak_time_s",
    "moving_average",
]

#: ``F_max / (rho U0^2 R0^2)`` of the empirical peak (``0.84 rho U0^2 D0^2``).
EMPIRICAL_PEAK_COEFFICIENT: float = 3.36

#: ``F_max / (rho U0^2 D0^2)`` of the high-Reynolds-number peak (approximately).
DNS_PEAK_COEFFICIENT: float = 0.81


def empirical_peak_force_N(density_kg_m3: float, speed_m_s: float, radius_m: float) -> float:
    """Empirical peak impact force ``F = 3.36 rho U0^2 R0^2`` (N).

    Equivalently ``0.84 rho U0^2 D0^2``: the peak force measured for drops of low viscosity
    on a rigid surface by B. Zhang, J. Li, P. Guo and Q. Lv, "Experimental studies on the
    effect of Reynolds and Weber numbers on the impact forces of low-speed droplets colliding
    with a solid surface", Exp. Fluids 58 (2017) 125; the paper's ``F_emp,p`` (0.0247 N for
    its Table 1: ``rho = 815.546 kg/m^3``, ``U0 = 2 m/s``, ``R0 = 1.5 mm``).

    Args:
        density_kg_m3: Liquid density ``rho`` (kg/m^3).
        speed_m_s: Impact speed ``U0`` (m/s).
        radius_m: Droplet radius ``R0`` (m).

    Returns:
        The force (N).
    """
    return EMPIRICAL_PEAK_COEFFICIENT * density_kg_m3 * speed_m_s**2 * radius_m**2


def wagner_force_N(
    t_s: npt.ArrayLike, density_kg_m3: float, speed_m_s: float, radius_m: float
) -> npt.NDArray[np.float64] | float:
    r"""Early-time impact force ``F = 6 sqrt(3) rho U0^(5/2) R0^(3/2) t^(1/2)`` (N).

    Wagner's approximation for a sphere entering a liquid, applied to the liquid sphere
    meeting the wall: the wetted radius is ``a = sqrt(3 R0 U0 t)`` and the force is the rate
    of change of the momentum of the added mass ``(4/3) rho a^3`` of the wetted disc moving at
    ``U0``, ``F = 4 rho U0 a^2 da/dt``. Written with the diameter it is
    ``(3 sqrt(6) / 2) rho U0^(5/2) D0^(3/2) t^(1/2)``, the square-root rise of the
    self-similar impact theory of A. Philippi, P.-Y. Lagree and A. Antkowiak, J. Fluid Mech.
    795 (2016) 96-135, measured at high Reynolds number by L. Gordillo, T.-P. Sun and
    X. Cheng, "Dynamics of drop impact on solid surfaces: evolution of impact force and
    self-similar spreading", J. Fluid Mech. 840 (2018) 190-214. Valid for
    ``t << R0 / U0`` only (it has no maximum); zero for ``t <= 0``.

    Reference: H. Wagner, "Uber Stoss- und Gleitvorgange an der Oberflache von
    Flussigkeiten", Z. Angew. Math. Mech. 12 (1932) 193-215.

    Args:
        t_s: Time since first contact (s), scalar or array.
        density_kg_m3: Liquid density ``rho`` (kg/m^3).
        speed_m_s: Impact speed ``U0`` (m/s).
        radius_m: Droplet radius ``R0`` (m).

    Returns:
        The force (N): a float for a scalar ``t_s``, else an array of its shape.
    """
    t = np.maximum(np.asarray(t_s, dtype=np.float64), 0.0)
    f = 6.0 * math.sqrt(3.0) * density_kg_m3 * speed_m_s**2.5 * radius_m**1.5 * np.sqrt(t)
    return float(f) if f.ndim == 0 else f


def dns_peak_force_N(density_kg_m3: float, speed_m_s: float, radius_m: float) -> float:
    """High-Reynolds-number peak force ``F = 0.81 rho U0^2 D0^2 = 3.24 rho U0^2 R0^2`` (N).

    The approximate inertial-limit maximum of the impact force of a drop on a rigid wall
    (coefficient of about 0.8 in ``rho U0^2 D0^2``), from the simulations and measurements of
    L. Gordillo, T.-P. Sun and X. Cheng, J. Fluid Mech. 840 (2018) 190-214, and the
    measurements of B. R. Mitchell, J. C. Klewicki, Y. P. Korkolis and B. L. Kinsey, "The
    transient force profile of low-speed droplet impact: measurements and model", J. Fluid
    Mech. 867 (2019) 300-322. About 4 % below :func:`empirical_peak_force_N`, whose
    arguments (``rho``, ``U0``, ``R0`` in SI units) and return value (N) it shares.
    """
    diameter_m = 2.0 * radius_m
    return DNS_PEAK_COEFFICIENT * density_kg_m3 * speed_m_s**2 * diameter_m**2


def dns_peak_time_s(speed_m_s: float, radius_m: float) -> float:
    """Time of the high-Reynolds-number peak force, ``t = D0 / (6 U0)`` (s, approximately).

    Since first contact; the companion of :func:`dns_peak_force_N` (same references). For
    the paper's case (``R0 = 1.5 mm``, ``U0 = 2 m/s``) it is 0.25 ms.

    Args:
        speed_m_s: Impact speed ``U0`` (m/s).
        radius_m: Droplet radius ``R0`` (m).

    Returns:
        The time (s).
    """
    return 2.0 * radius_m / (6.0 * speed_m_s)


#: the averaging window of the package's smoothed forces and histories, "0.1 ms-averaged" [s]
FORCE_WINDOW_S = 1.0e-4


def moving_average(
    t_s: npt.ArrayLike, f: npt.ArrayLike, window_s: float
) -> npt.NDArray[np.float64]:
    r"""Centred moving average of a sampled history over a window ``window_s`` (trapezoidal).

    .. math:: \bar f(t_k) = \frac{1}{t_+ - t_-} \int_{t_-}^{t_+} f\,dt, \qquad
              t_\pm = \mathrm{clip}(t_k \pm w/2,\ t_0,\ t_{n-1}),

    with ``f`` linear between the samples (so the integral is the trapezoidal rule and the
    cumulative integral is interpolated linearly at ``t_-`` and ``t_+``); the window is
    truncated at the ends of the record. It needs no uniform sampling (SPH steps vary), is
    exact for a linear ``f`` and, for a window inside the record, integrates to the record's
    integral. The one smoothing rule of the package: every smoothed or "0.1 ms-averaged"
    force is this function.

    Args:
        t_s: Sample times (s), increasing, shape (n,), ``n >= 2``.
        f: Samples (any unit), shape (n,).
        window_s: Window length ``w`` (s).

    Returns:
        The averages at each ``t_s`` (unit of ``f``), shape (n,).
    """
    t = np.asarray(t_s, dtype=np.float64)
    f = np.asarray(f, dtype=np.float64)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
    lo = np.clip(t - window_s / 2, t[0], t[-1])
    hi = np.clip(t + window_s / 2, t[0], t[-1])
    width = np.maximum(hi - lo, 1e-300)
    return (np.interp(hi, t, cum) - np.interp(lo, t, cum)) / width
