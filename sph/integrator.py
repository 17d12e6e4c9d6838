r"""Kick-drift-kick (velocity Verlet) time integration with a staggered density update.

The density is a "position-like" variable (``d rho/dt`` is linear in the velocity, like
``dx/dt``), so it is advanced in the drift with the half-step velocity. One step of size
``dt`` from ``(x^n, rho^n, v^n)`` with the acceleration ``a^n``:

.. math::

    \mathbf{v}^{n+1/2} &= \mathbf{v}^n + \tfrac{\Delta t}{2} \mathbf{a}^n
    && \text{(kick)}\\
    \mathbf{x}^{n+1} &= \mathbf{x}^n + \Delta t\, \mathbf{v}^{n+1/2}
    && \text{(drift)}\\
    \rho^{n+1} &= \rho^n + \Delta t\, \dot\rho(\mathbf{x}^{n+1}, \mathbf{v}^{n+1/2}, \rho^n)
    && \text{(density, first pass)}\\
    \mathbf{a}^{n+1} &= \mathbf{a}(\mathbf{x}^{n+1}, \rho^{n+1}, \mathbf{v}^{n+1/2})
    + \mathbf{F}_\mathrm{ext}^{n+1}/m && \text{(second pass)}\\
    \mathbf{v}^{n+1} &= \mathbf{v}^{n+1/2} + \tfrac{\Delta t}{2} \mathbf{a}^{n+1}
    && \text{(kick)}

For the linearised (acoustic) system this is the staggered leapfrog: ``rho`` is updated
with the *new* velocity and ``v`` with the *new* density, stable up to ``omega dt < 2``.
Updating ``rho`` in the kicks together with ``v`` instead (both with the old values) is a
forward-Euler coupling of the acoustic modes whose energy grows every step; it made a
droplet collision blow up at ``cfl = 0.25`` and is why there are two passes. Viscous terms
and the contact damping use the half-step velocity. The momentum changes by
``dt/2 (F^n + F^{n+1})`` per step, so the trapezoidal impulse of the external forces over the
same steps balances the momentum exactly (to round-off).

References: L. Verlet, Phys. Rev. 159 (1967) 98-103; J. J. Monaghan, "Smoothed particle
hydrodynamics", Rep. Prog. Phys. 68 (2005) 1703-1759, section 9 (symplectic integration with
the density treated like the positions); P. Ramachandran et al., ACM TOMS 47 (2021) 34 (PySPH
integrator steps).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from . import (
    _cache,  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
)
from .threads import sized_call  # (also sizes numba's pool before the first parallel loop)

__all__ = ["kick", "drift", "update_density", "add_external_force", "permute"]


@njit(cache=True, parallel=True)
def _axpy3(y, a, x):
    n = y.shape[0]
    for i in prange(n):
        y[i, 0] += a * x[i, 0]
        y[i, 1] += a * x[i, 1]
        y[i, 2] += a * x[i, 2]


@njit(cache=True, parallel=True)
def _axpy1(y, a, x):
    n = y.shape[0]
    for i in prange(n):
        y[i] += a * x[i]


def kick(
    v_m_s: npt.NDArray[np.float64], acc_m_s2: npt.NDArray[np.float64], half_dt_s: float
) -> None:
    """Half kick in place: ``v += dt/2 a``.

    Args:
        v_m_s: Velocities (m/s), shape (N, 3), updated in place.
        acc_m_s2: Accelerations (m/s^2), shape (N, 3).
        half_dt_s: Half the time step (s).
    """
    sized_call(v_m_s.shape[0], _axpy3, v_m_s, float(half_dt_s), acc_m_s2)


def drift(x_m: npt.NDArray[np.float64], v_m_s: npt.NDArray[np.float64], dt_s: float) -> None:
    """Drift in place: ``x += dt v``.

    Args:
        x_m: Positions (m), shape (N, 3), updated in place.
        v_m_s: Half-step velocities (m/s), shape (N, 3).
        dt_s: Time step (s).
    """
    sized_call(x_m.shape[0], _axpy3, x_m, float(dt_s), v_m_s)


def update_density(
    rho_kg_m3: npt.NDArray[np.float64], drho_kg_m3_s: npt.NDArray[np.float64], dt_s: float
) -> None:
    """Density update in place: ``rho += dt drho/dt``.

    Args:
        rho_kg_m3: Densities (kg/m^3), shape (N,), updated in place.
        drho_kg_m3_s: Density rates (kg/m^3/s) at the drifted state, shape (N,).
        dt_s: Time step (s).
    """
    sized_call(rho_kg_m3.shape[0], _axpy1, rho_kg_m3, float(dt_s), drho_kg_m3_s)


@njit(cache=True, parallel=True)
def _add_external(acc, f, m, with_force, g):
    n = acc.shape[0]
    for i in prange(n):
        if with_force:
            acc[i, 0] += f[i, 0] / m[i]
            acc[i, 1] += f[i, 1] / m[i]
            acc[i, 2] += f[i, 2] / m[i]
        acc[i, 2] += g


def add_external_force(
    acc_m_s2: npt.NDArray[np.float64],
    force_N: npt.NDArray[np.float64],
    mass_kg: npt.NDArray[np.float64],
    with_force: bool,
    gravity_m_s2: float,
) -> None:
    """Add the external force and the body acceleration in place: ``a += F / m + g e_z``.

    Args:
        acc_m_s2: Accelerations (m/s^2), shape (N, 3), updated in place.
        force_N: External forces (N), shape (N, 3) (read only if ``with_force``).
        mass_kg: Masses (kg), shape (N,).
        with_force: Whether to add ``F / m``.
        gravity_m_s2: Body acceleration along ``+z`` (m/s^2); ``0.0`` adds nothing.
    """
    sized_call(
        acc_m_s2.shape[0], _add_external, acc_m_s2, force_N, mass_kg, bool(with_force),
        float(gravity_m_s2),
    )  # fmt: skip


@njit(cache=True)
def _permute1(a, order, scratch):
    for k in range(order.shape[0]):
        scratch[k] = a[order[k]]
    for k in range(order.shape[0]):
        a[k] = scratch[k]


@njit(cache=True)
def _permute2(a, order, scratch):
    for k in range(order.shape[0]):
        for d in range(a.shape[1]):
            scratch[k, d] = a[order[k], d]
    for k in range(order.shape[0]):
        for d in range(a.shape[1]):
            a[k, d] = scratch[k, d]


def permute(a: npt.NDArray[Any], order: npt.NDArray[np.int64], scratch: npt.NDArray[Any]) -> None:
    """Reorder a per-particle array in place: ``a[:] = a[order]`` (no allocation).

    Args:
        a: Array of shape (N,) or (N, 3).
        order: Permutation of ``range(N)``.
        scratch: Work array of ``a``'s shape and a compatible dtype.
    """
    if a.ndim == 1:
        _permute1(a, order, scratch)
    else:
        _permute2(a, order, scratch)
