"""Whole-droplet reductions (momentum, kinetic energy, largest norms, column sums), compiled
and serial.

Each reduction is one serial pass over the particles in storage order: no temporaries (the
NumPy spellings ``(m[:, None] * v).sum(axis=0)`` allocate an (N, 3) array per call, and the
rigid-wall run records four of them every step), and the same summation order whatever the
number of threads, so a history does not depend on it.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit

from . import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)

__all__ = ["column_sums", "largest_norm", "momentum", "kinetic_energy"]


@njit(cache=True)
def column_sums(a, out):
    """``out[:] = a.sum(axis=0)`` of an (n >= 1, k) array, without numpy's reduction buffer:
    the rows added in order from the first, numpy's order over the outer axis (so its bits).
    Callable from Python and from compiled code."""
    for d in range(a.shape[1]):
        out[d] = a[0, d]
    for i in range(1, a.shape[0]):
        for d in range(a.shape[1]):
            out[d] += a[i, d]


@njit(cache=True)
def _largest_norm(a):
    best = 0.0
    for i in range(a.shape[0]):
        s = a[i, 0] * a[i, 0] + a[i, 1] * a[i, 1] + a[i, 2] * a[i, 2]
        if s > best:
            best = s
    return math.sqrt(best)


@njit(cache=True)
def _momentum(m, v, out):
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    for i in range(m.shape[0]):
        out[0] += m[i] * v[i, 0]
        out[1] += m[i] * v[i, 1]
        out[2] += m[i] * v[i, 2]


@njit(cache=True)
def _kinetic_energy(m, v):
    e = 0.0
    for i in range(m.shape[0]):
        e += m[i] * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2])
    return 0.5 * e


def largest_norm(a: npt.NDArray[np.float64]) -> float:
    """``max_i |a_i|`` of an (N, 3) array (0 for N = 0).

    Args:
        a: Vectors, shape (N, 3), e.g. velocities (m/s) or accelerations (m/s^2).

    Returns:
        The largest Euclidean norm, in the unit of ``a``.
    """
    return float(_largest_norm(a))


def momentum(mass_kg: npt.NDArray[np.float64], v_m_s: npt.NDArray[np.float64]) -> np.ndarray:
    """Total linear momentum ``sum_i m_i v_i`` (kg m/s), shape (3,).

    Args:
        mass_kg: Masses (kg), shape (N,).
        v_m_s: Velocities (m/s), shape (N, 3).

    Returns:
        The momentum vector.
    """
    out = np.empty(3)
    _momentum(mass_kg, v_m_s, out)
    return out


def kinetic_energy(mass_kg: npt.NDArray[np.float64], v_m_s: npt.NDArray[np.float64]) -> float:
    """Total kinetic energy ``sum_i m_i |v_i|^2 / 2`` (J).

    Args:
        mass_kg: Masses (kg), shape (N,).
        v_m_s: Velocities (m/s), shape (N, 3).

    Returns:
        The energy.
    """
    return float(_kinetic_energy(mass_kg, v_m_s))
