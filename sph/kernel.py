r"""Wendland C2 smoothing kernel in three dimensions.

The kernel has compact support of radius ``2 h`` (``q = r / h`` in ``[0, 2]``):

.. math::

    W(r, h) = \frac{21}{16 \pi h^3} \left(1 - \frac{q}{2}\right)^4 (2 q + 1),

    \frac{\partial W}{\partial r} = -\frac{21}{16 \pi h^4} \, 5 q \left(1 - \frac{q}{2}\right)^3,

    \nabla_i W_{ij} = \frac{\partial W}{\partial r} \frac{\mathbf{x}_i - \mathbf{x}_j}{r}.

Reference: H. Wendland, "Piecewise polynomial, positive definite and compactly supported
radial functions of minimal degree", Adv. Comput. Math. 4 (1995) 389-396; the 3D SPH form
is that of W. Dehnen and H. Aly, MNRAS 425 (2012) 1068-1082, Table 1, written with their
support radius ``H = 2h``.

The gradient is defined once, by :func:`wendland_c2_gradient_factor_hoisted` (``F = dW/dr / r``
with the constants hoisted out of the pair loops); :func:`wendland_c2_gradient_factor`,
:func:`wendland_c2_dwdr`, :func:`wendland_c2_gradient` and the pair passes of
:mod:`sph.equations` all call it. The scalar functions are numba ``njit`` functions so that the
equation kernels can inline them; they also work on plain Python floats.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from . import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)

__all__ = [
    "KERNEL_SUPPORT_RADIUS",
    "wendland_c2_normalization",
    "wendland_c2",
    "wendland_c2_scaled",
    "wendland_c2_dwdr",
    "wendland_c2_gradient",
    "wendland_c2_gradient_factor",
    "wendland_c2_gradient_factor_hoisted",
    "wendland_c2_gradient_constant",
    "wendland_c2_array",
]

#: Kernel support radius in units of the smoothing length ``h``.
KERNEL_SUPPORT_RADIUS: float = 2.0


@njit(cache=True)
def wendland_c2_normalization(h_m: float) -> float:
    """Return the 3D normalisation constant ``21 / (16 pi h^3)``.

    Args:
        h_m: Smoothing length (m).

    Returns:
        The constant ``alpha_d`` in 1/m^3.
    """
    return 21.0 / (16.0 * math.pi * h_m * h_m * h_m)


@njit(cache=True)
def wendland_c2(r_m: float, h_m: float) -> float:
    """Evaluate ``W(r, h) = 21/(16 pi h^3) (1 - q/2)^4 (2q + 1)`` for ``q = r/h < 2``.

    Args:
        r_m: Distance between the two particles (m), ``r >= 0``.
        h_m: Smoothing length (m).

    Returns:
        Kernel value in 1/m^3 (zero for ``r >= 2h``).
    """
    return wendland_c2_scaled(r_m, h_m, wendland_c2_normalization(h_m))


@njit(cache=True)
def wendland_c2_scaled(r_m: float, h_m: float, normalization: float) -> float:
    """Evaluate ``normalization (1 - q/2)^4 (2q + 1)``, zero for ``q = r/h >= 2``: the
    polynomial of the 3D kernel and of the 2D one (:mod:`sph.axisymmetric.kernel`).

    Args:
        r_m: Distance between the two particles (m), ``r >= 0``.
        h_m: Smoothing length (m).
        normalization: The dimension's constant (:func:`wendland_c2_normalization`).

    Returns:
        Kernel value in the units of ``normalization``.
    """
    q = r_m / h_m
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    t2 = t * t
    return normalization * t2 * t2 * (2.0 * q + 1.0)


@njit(cache=True)
def wendland_c2_dwdr(r_m: float, h_m: float) -> float:
    """Evaluate the radial derivative ``dW/dr = -21/(16 pi h^4) 5 q (1 - q/2)^3``.

    The derivative is non-positive and vanishes at ``r = 0`` and ``r = 2h``.

    Args:
        r_m: Distance between the two particles (m), ``r >= 0``.
        h_m: Smoothing length (m).

    Returns:
        ``dW/dr`` in 1/m^4 (zero for ``r >= 2h``).
    """
    return r_m * wendland_c2_gradient_factor(r_m * r_m, h_m)


@njit(cache=True)
def wendland_c2_gradient_constant(h_m: float) -> float:
    """Return ``-5 * 21 / (16 pi h^5)``, so that ``F(r) = constant * (1 - q/2)^3``.

    Used by the pair loops to hoist the normalisation out of the loop.

    Args:
        h_m: Smoothing length (m).

    Returns:
        The constant in 1/m^5.
    """
    return -5.0 * wendland_c2_normalization(h_m) / (h_m * h_m)


@njit(cache=True, inline="always")
def wendland_c2_gradient_factor_hoisted(
    r2_m2: float, inv_h_per_m: float, gradient_constant_per_m5: float
) -> float:
    """Return ``F(r) = (dW/dr) / r = constant (1 - q/2)^3`` inside the support (``r < 2h``).

    The one definition of the kernel gradient: every pair pass and every other gradient
    function calls it. The caller checks the support (``r^2 < 4 h^2``) and passes the
    hoisted constants ``1/h`` and :func:`wendland_c2_gradient_constant`.

    Args:
        r2_m2: Squared distance ``|x_i - x_j|^2`` (m^2), below ``4 h^2``.
        inv_h_per_m: ``1 / h`` (1/m).
        gradient_constant_per_m5: ``-5 * 21 / (16 pi h^5)`` (1/m^5).

    Returns:
        ``F`` in 1/m^5, non-positive.
    """
    t = 1.0 - 0.5 * math.sqrt(r2_m2) * inv_h_per_m
    return gradient_constant_per_m5 * t * t * t


@njit(cache=True)
def wendland_c2_gradient_factor(r2_m2: float, h_m: float) -> float:
    """Return ``F(r) = (dW/dr) / r = -21/(16 pi h^5) 5 (1 - q/2)^3`` (finite at ``r = 0``).

    ``grad_i W_ij = F(r) (x_i - x_j)``; see :func:`wendland_c2_gradient_factor_hoisted`.

    Args:
        r2_m2: Squared distance ``|x_i - x_j|^2`` (m^2).
        h_m: Smoothing length (m).

    Returns:
        ``F`` in 1/m^5, non-positive (zero for ``r >= 2h``).
    """
    if r2_m2 >= 4.0 * h_m * h_m:
        return 0.0
    return wendland_c2_gradient_factor_hoisted(r2_m2, 1.0 / h_m, wendland_c2_gradient_constant(h_m))


@njit(cache=True)
def wendland_c2_gradient(
    dx_m: float, dy_m: float, dz_m: float, h_m: float
) -> tuple[float, float, float]:
    """Return ``grad_i W_ij = dW/dr (x_i - x_j) / r`` for ``(dx, dy, dz) = x_i - x_j``.

    Written as ``(x_i - x_j) * F(r)`` with ``F = dW/dr / r = -21/(16 pi h^5) 5 (1 - q/2)^3``
    (finite at ``r = 0``), so ``grad_i W_ij == -grad_j W_ji`` holds bitwise.

    Args:
        dx_m: x-component of ``x_i - x_j`` (m).
        dy_m: y-component of ``x_i - x_j`` (m).
        dz_m: z-component of ``x_i - x_j`` (m).
        h_m: Smoothing length (m).

    Returns:
        Tuple ``(gx, gy, gz)`` in 1/m^4.
    """
    f = wendland_c2_gradient_factor(dx_m * dx_m + dy_m * dy_m + dz_m * dz_m, h_m)
    return f * dx_m, f * dy_m, f * dz_m


def wendland_c2_array(r_m: npt.ArrayLike, h_m: float) -> npt.NDArray[np.float64]:
    """Vectorised ``W(r, h)`` for NumPy arrays (for tests and post-processing).

    Args:
        r_m: Distances (m), any shape.
        h_m: Smoothing length (m).

    Returns:
        Kernel values (1/m^3) with the shape of ``r_m``.
    """
    r = np.asarray(r_m, dtype=np.float64)
    q = r / h_m
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return 21.0 / (16.0 * np.pi * h_m**3) * t**4 * (2.0 * q + 1.0)
