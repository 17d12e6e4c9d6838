r"""Wendland C2 smoothing kernel in two dimensions (the meridian plane ``(r, z)``).

Support radius ``2 h`` (``q = |x_ij| / h`` in ``[0, 2]``), the same polynomial as the 3D
kernel of :mod:`sph.kernel` with the 2D normalisation:

.. math::

    W(r, h) = \frac{7}{4 \pi h^2} \left(1 - \frac{q}{2}\right)^4 (2 q + 1), \qquad
    F(r) = \frac{1}{r}\frac{\partial W}{\partial r} = -\frac{35}{4 \pi h^4}
    \left(1 - \frac{q}{2}\right)^3, \qquad \nabla_i W_{ij} = F(r)\, \mathbf{x}_{ij}.

Reference: H. Wendland, Adv. Comput. Math. 4 (1995) 389-396; W. Dehnen and H. Aly, MNRAS
425 (2012) 1068-1082, Table 1 (2D normalisation ``7 / (4 pi H^2)`` with ``H = 2h``:
``7 / (pi H^2) = 7 / (4 pi h^2)``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from .. import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
from ..kernel import wendland_c2_scaled

__all__ = [
    "wendland_c2_2d_normalization",
    "wendland_c2_2d",
    "wendland_c2_2d_gradient_constant",
    "wendland_c2_2d_gradient_factor",
    "wendland_c2_2d_array",
]


@njit(cache=True)
def wendland_c2_2d_normalization(h_m: float) -> float:
    """Return the 2D normalisation ``7 / (4 pi h^2)`` (1/m^2).

    Args:
        h_m: Smoothing length (m).
    """
    return 7.0 / (4.0 * math.pi * h_m * h_m)


@njit(cache=True)
def wendland_c2_2d(r_m: float, h_m: float) -> float:
    """Evaluate ``W = 7/(4 pi h^2) (1 - q/2)^4 (2q + 1)`` (1/m^2), zero for ``r >= 2h``.

    Args:
        r_m: Distance (m).
        h_m: Smoothing length (m).
    """
    return wendland_c2_scaled(r_m, h_m, wendland_c2_2d_normalization(h_m))


@njit(cache=True)
def wendland_c2_2d_gradient_constant(h_m: float) -> float:
    """Return ``-5 * 7 / (4 pi h^4)``, so that ``F = constant (1 - q/2)^3`` (1/m^4).

    Args:
        h_m: Smoothing length (m).
    """
    return -5.0 * wendland_c2_2d_normalization(h_m) / (h_m * h_m)


@njit(cache=True, inline="always")
def wendland_c2_2d_gradient_factor(r2_m2: float, inv_h_per_m: float, constant: float) -> float:
    """Return ``F = (dW/dr) / r`` inside the support (the caller checks ``r^2 < 4 h^2``).

    Args:
        r2_m2: Squared distance (m^2).
        inv_h_per_m: ``1 / h`` (1/m).
        constant: :func:`wendland_c2_2d_gradient_constant` (1/m^4).

    Returns:
        ``F`` in 1/m^4, non-positive.
    """
    t = 1.0 - 0.5 * math.sqrt(r2_m2) * inv_h_per_m
    return constant * t * t * t


def wendland_c2_2d_array(r_m: npt.ArrayLike, h_m: float) -> npt.NDArray[np.float64]:
    """Vectorised 2D ``W(r, h)`` (1/m^2), for tests and post-processing.

    Args:
        r_m: Distances (m), any shape.
        h_m: Smoothing length (m).
    """
    q = np.asarray(r_m, dtype=np.float64) / h_m
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return 7.0 / (4.0 * np.pi * h_m**2) * t**4 * (2.0 * q + 1.0)
