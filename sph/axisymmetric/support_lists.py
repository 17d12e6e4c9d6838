r"""The rings' neighbours within their own support: the Verlet lists filtered by ``h_ij``.

The ring droplet's Verlet lists (:class:`sph.nnps.VerletLists`) are built for the largest
smoothing length, ``2 eta dx`` plus a skin, while each pair interacts within ``2 h_ij``, ``h_ij =
(h_i + h_j) / 2`` of the rings' adaptive lengths (:mod:`sph.axisymmetric.equations`). As the
lamella spreads its rings' areas, and so their ``h_i``, shrink as ``r0 / r``, and the lists
fill with rings outside every support: at R0/64 on the rigid wall the lists hold 190,000
entries at the start and 430,000 at 2.5 ms, of which 120,000 and 115,000 lie within
``2 h_ij``. Both rate passes test every entry.

:class:`SupportLists` keeps, for every ring, the entries ``j`` of its Verlet list with

.. math::

    |\mathbf x_i - \mathbf x_j| < 2 h_{ij} + s

at the positions ``x^f`` and lengths ``h^f`` of its last filtering (``s`` the skin,
:data:`SUPPORT_SKIN_RATIO` of ``eta dx``), in the Verlet list's order. They hold every pair
within its support for as long as the two largest ``g_i = |x_i - x_i^f| + max(0, h_i - h_i^f)``
add up to less than ``s``: a pair within ``2 h_ij`` now was within ``2 h_ij + g_i + g_j`` of
each other at the filtering, and ``h_ij`` has grown by at most ``(g_i + g_j) / 2`` of that
(checked with a margin of 0.1 % of ``s`` for round-off). A mirror pair is farther apart than
its real pair, ``(r_i + r_j)^2 >= (r_i - r_j)^2``, so the real pair's test keeps both. The rate
passes read the filtered lists as they read the Verlet lists: the same pairs within ``2 h_ij``
in the same order, so the same sums to the bit; they are filtered again when the Verlet lists
are rebuilt, when their buffer grows, and when the growth check fails.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from .. import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
from ..nnps import VerletLists

__all__ = ["SUPPORT_SKIN_RATIO", "SupportLists"]

#: The filtered lists' skin ``s`` over the largest smoothing length ``eta dx``: of 0.025, 0.05,
#: 0.1, 0.25 and 0.5, 0.1 ran the R0/64 rigid wall to 2.5 ms fastest (250 s on one thread
#: against 269, 260, 293 and 336 s, and 446 s unfiltered; docs/performance.md).
SUPPORT_SKIN_RATIO = 0.1


@njit(cache=True, parallel=True, error_model="numpy")
def _filter(x, hs, nbr, count, skin, out_nbr, out_count):
    for i in prange(x.shape[0]):
        ri = x[i, 0]
        zi = x[i, 2]
        hi = hs[i]
        k = 0
        for t in range(count[i]):
            j = nbr[i, t]
            reach = hi + hs[j] + skin  # (2 h_ij + s)
            dr = ri - x[j, 0]
            dz = zi - x[j, 2]
            if dr * dr + dz * dz < reach * reach:
                out_nbr[i, k] = j
                k += 1
        out_count[i] = k


@njit(cache=True, error_model="numpy")
def _two_largest_growths(x, x_f, hs, h_f):
    first = 0.0
    second = 0.0
    for i in range(x.shape[0]):
        dr = x[i, 0] - x_f[i, 0]
        dz = x[i, 2] - x_f[i, 2]
        g = math.sqrt(dr * dr + dz * dz) + max(0.0, hs[i] - h_f[i])
        if g > first:
            second = first
            first = g
        elif g > second:
            second = g
    return first + second


class SupportLists:
    """The Verlet lists' entries within ``2 h_ij + s`` (module docstring).

    Attributes:
        skin_m: The skin ``s`` (m).
        nbr: Filtered lists, shape of the Verlet lists' buffer, int32.
        count: Their lengths, shape (N,), int64.
        n_filterings: Filterings so far.
    """

    def __init__(self, n_points: int, skin_m: float) -> None:
        """Empty lists for ``n_points`` rings.

        Args:
            n_points: Number of rings N.
            skin_m: The skin ``s`` (m), positive.
        """
        if not skin_m > 0.0:
            raise ValueError(f"the skin must be positive, not {skin_m!r}")
        self.skin_m = float(skin_m)
        self.nbr = np.empty((n_points, 1), dtype=np.int32)
        self.count = np.zeros(n_points, dtype=np.int64)
        self.n_filterings = 0
        self._x_f = np.empty((n_points, 3))
        self._h_f = np.empty(n_points)
        self._of_build = -1  # the Verlet lists' build they were filtered from (-1: none)

    def invalidate(self) -> None:
        """Filter again at the next :meth:`lists_for` (e.g. after a restored state)."""
        self._of_build = -1

    def lists_for(
        self, x_m: npt.NDArray[np.float64], h_m: npt.NDArray[np.float64], lists: VerletLists
    ) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int64]]:
        """``(nbr, count)`` holding every pair within ``2 h_ij`` at ``x_m`` and ``h_m``.

        Args:
            x_m: Positions ``(r, 0, z)`` (m), the Verlet lists' storage order, shape (N, 3).
            h_m: The rings' smoothing lengths (m), shape (N,).
            lists: The Verlet lists, valid at ``x_m``.

        Returns:
            The filtered lists and their lengths (this object's buffers).
        """
        if (
            self._of_build != lists.n_builds
            or self.nbr.shape != lists.nbr.shape
            or _two_largest_growths(x_m, self._x_f, h_m, self._h_f) >= 0.999 * self.skin_m
        ):
            if self.nbr.shape != lists.nbr.shape:
                self.nbr = np.empty_like(lists.nbr)
            _filter(x_m, h_m, lists.nbr, lists.count, self.skin_m, self.nbr, self.count)
            self._x_f[...] = x_m
            self._h_f[...] = h_m
            self._of_build = lists.n_builds
            self.n_filterings += 1
        return self.nbr, self.count
