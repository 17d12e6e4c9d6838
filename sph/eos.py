r"""Tait equation of state for the weakly-compressible liquid.

.. math::

    p(\rho) = B \left[\left(\frac{\rho}{\rho_0}\right)^{\gamma} - 1\right],
    \qquad B = \frac{\rho_0 c_0^2}{\gamma}, \qquad \gamma = 7,

    \rho(p) = \rho_0 \left(1 + \frac{p}{B}\right)^{1/\gamma}.

The sound speed at the reference density is ``c0``; ``c(rho) = c0 (rho/rho0)^((gamma-1)/2)``.

References: R. H. Cole, *Underwater Explosions*, Princeton (1948) (Tait form);
J. J. Monaghan, "Simulating free surface flows with SPH", J. Comput. Phys. 110 (1994)
399-406 (its use in weakly-compressible SPH with ``c0 >= 10 U_max``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

from . import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)

__all__ = [
    "TAIT_GAMMA",
    "tait_b",
    "tait_pressure",
    "tait_density",
    "tait_pressure_array",
    "tait_density_array",
    "tait_sound_speed",
]

#: Polytropic exponent of the Tait equation for liquids.
TAIT_GAMMA: float = 7.0


@njit(cache=True)
def tait_b(rho0_kg_m3: float, c0_m_s: float) -> float:
    """Return the Tait stiffness ``B = rho0 c0^2 / gamma`` (Pa).

    Args:
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed at the reference density (m/s).

    Returns:
        ``B`` in Pa.
    """
    return rho0_kg_m3 * c0_m_s * c0_m_s / TAIT_GAMMA


@njit(cache=True)
def tait_pressure(rho_kg_m3: float, rho0_kg_m3: float, c0_m_s: float) -> float:
    """Return ``p = B ((rho/rho0)^7 - 1)`` (Pa).

    Args:
        rho_kg_m3: Density (kg/m^3).
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed (m/s).

    Returns:
        Pressure relative to the ambient pressure (Pa).
    """
    s = rho_kg_m3 / rho0_kg_m3
    s2 = s * s
    s7 = s2 * s2 * s2 * s
    return tait_b(rho0_kg_m3, c0_m_s) * (s7 - 1.0)


@njit(cache=True)
def tait_density(p_pa: float, rho0_kg_m3: float, c0_m_s: float) -> float:
    """Invert the Tait equation: ``rho = rho0 (1 + p/B)^(1/7)`` (kg/m^3).

    Args:
        p_pa: Pressure relative to ambient (Pa), ``p > -B``.
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed (m/s).

    Returns:
        Density (kg/m^3).
    """
    return rho0_kg_m3 * (1.0 + p_pa / tait_b(rho0_kg_m3, c0_m_s)) ** (1.0 / TAIT_GAMMA)


def tait_pressure_array(
    rho_kg_m3: npt.ArrayLike, rho0_kg_m3: float, c0_m_s: float
) -> npt.NDArray[np.float64]:
    """Vectorised :func:`tait_pressure`.

    Args:
        rho_kg_m3: Densities (kg/m^3), any shape.
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed (m/s).

    Returns:
        Pressures (Pa) with the shape of ``rho_kg_m3``.
    """
    s = np.asarray(rho_kg_m3, dtype=np.float64) / rho0_kg_m3
    s2 = s * s
    # Same operation order as the scalar kernel, so both give bitwise identical results.
    return (rho0_kg_m3 * c0_m_s * c0_m_s / TAIT_GAMMA) * (s2 * s2 * s2 * s - 1.0)


def tait_density_array(
    p_pa: npt.ArrayLike, rho0_kg_m3: float, c0_m_s: float
) -> npt.NDArray[np.float64]:
    """Vectorised :func:`tait_density`.

    Args:
        p_pa: Pressures (Pa), any shape, each ``> -B``.
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed (m/s).

    Returns:
        Densities (kg/m^3) with the shape of ``p_pa``.
    """
    b = rho0_kg_m3 * c0_m_s * c0_m_s / TAIT_GAMMA
    return rho0_kg_m3 * (1.0 + np.asarray(p_pa, dtype=np.float64) / b) ** (1.0 / TAIT_GAMMA)


@njit(cache=True)
def tait_sound_speed(rho_kg_m3: float, rho0_kg_m3: float, c0_m_s: float) -> float:
    """Return the local sound speed ``c = c0 (rho/rho0)^((gamma - 1)/2)`` (m/s).

    Args:
        rho_kg_m3: Density (kg/m^3).
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed at ``rho0`` (m/s).

    Returns:
        Sound speed (m/s).
    """
    return c0_m_s * (rho_kg_m3 / rho0_kg_m3) ** (0.5 * (TAIT_GAMMA - 1.0))
