"""Cell-linked-list nearest-neighbour particle search (NNPS).

The particles' bounding box is divided into cubic cells of edge ``cell_size >= 2h`` (the
kernel support), so all neighbours of a particle lie in its own cell or in the 26 cells
around it. The list is a counting sort of the particles by cell index (stable: within a cell
particles keep their index order), stored as

* ``order[k]``: the index of the particle in sorted position ``k``,
* ``cell_start[c] : cell_start[c + 1]``: the sorted positions of the particles in cell ``c``,
* ``cell_ijk[k]``: the integer cell coordinates of sorted particle ``k``.

The sort is serial (it is O(N) and cheap compared to the pair loops) and deterministic.
From the cell list, :func:`neighbour_lists` stores every particle's neighbours within a
radius ``2h + skin`` (Verlet lists), and the equation loops run over short lists instead of
27 cells. The lists are in a fixed (traversal) order, which is what makes the pair sums
independent of the number of threads.

:class:`VerletLists` is what the solver keeps between steps. It reuses the lists until two
particles together have moved by more than the skin since the build (the sum of the two
largest displacements: a pair that was farther apart than ``2h + skin`` cannot have come
closer than ``2h`` before that, so no pair is ever missed). At each build it hands back the
cell order of the particles, and the solver stores its arrays in that order until the next
build: the pair loops then read neighbours that are close in memory as well as in space, and
nothing is gathered or scattered per step. Its cells are a third of the list radius, searched
three cells each way: the candidates examined per particle are ``(7/3)^3 = 12.7`` list-radius
cubes instead of ``3^3 = 27``.

Reference: R. W. Hockney and J. W. Eastwood, *Computer Simulation Using Particles*,
McGraw-Hill (1981), ch. 8 (linked cells); L. Verlet, Phys. Rev. 159 (1967) 98-103 (neighbour
lists with a skin); P. Ramachandran et al., "PySPH: a Python-based
framework for smoothed particle hydrodynamics", ACM TOMS 47 (2021) 34 (cell-based NNPS).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from . import (
    _cache,  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
    threads,  # noqa: F401  (sizes numba's thread pool before the first parallel loop)
)

__all__ = [
    "VerletLists",
    "CellList",
    "build_cell_list",
    "neighbour_lists",
    "brute_force_neighbours",
    "cell_list_neighbours",
]


@dataclass(frozen=True)
class CellList:
    """A cell-linked list over a set of points.

    Attributes:
        origin_m: Lower corner of the cell grid (m), shape (3,).
        cell_size_m: Edge of the cubic cells (m), at least the requested size.
        dims: Number of cells along x, y, z, shape (3,), int64.
        order: Particle index of each sorted position, shape (N,), int64.
        cell_start: Start of each cell in the sorted order, shape (n_cells + 1,), int64.
        cell_ijk: Cell coordinates of each sorted particle, shape (N, 3), int64.
    """

    origin_m: npt.NDArray[np.float64]
    cell_size_m: float
    dims: npt.NDArray[np.int64]
    order: npt.NDArray[np.int64]
    cell_start: npt.NDArray[np.int64]
    cell_ijk: npt.NDArray[np.int64]


@njit(cache=True)
def _build(x_m, cell_size_m, max_cells):
    n = x_m.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = x_m[0, d]
        hi[d] = x_m[0, d]
    for i in range(1, n):
        for d in range(3):
            v = x_m[i, d]
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v
    cs = cell_size_m
    dims = np.empty(3, dtype=np.int64)
    while True:
        total = 1.0
        for d in range(3):
            dims[d] = np.int64(math.floor((hi[d] - lo[d]) / cs)) + 1
            total *= dims[d]
        if total <= max_cells:
            break
        # Too many (mostly empty) cells, e.g. a few stray particles far away: grow the cells.
        # Larger cells still contain all neighbours, the search only gets slower.
        cs *= 1.05 * (total / max_cells) ** (1.0 / 3.0)
    n_cells = dims[0] * dims[1] * dims[2]
    cell_ijk_p = np.empty((n, 3), dtype=np.int64)
    cell_of = np.empty(n, dtype=np.int64)
    counts = np.zeros(n_cells + 1, dtype=np.int64)
    for i in range(n):
        for d in range(3):
            c = np.int64(math.floor((x_m[i, d] - lo[d]) / cs))
            if c < 0:
                c = 0
            if c >= dims[d]:
                c = dims[d] - 1
            cell_ijk_p[i, d] = c
        cid = (cell_ijk_p[i, 0] * dims[1] + cell_ijk_p[i, 1]) * dims[2] + cell_ijk_p[i, 2]
        cell_of[i] = cid
        counts[cid + 1] += 1
    for c in range(n_cells):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    fill = counts[:n_cells].copy()
    order = np.empty(n, dtype=np.int64)
    cell_ijk = np.empty((n, 3), dtype=np.int64)
    for i in range(n):
        k = fill[cell_of[i]]
        fill[cell_of[i]] += 1
        order[k] = i
        for d in range(3):
            cell_ijk[k, d] = cell_ijk_p[i, d]
    return lo, cs, dims, order, cell_start, cell_ijk


def build_cell_list(
    x_m: npt.NDArray[np.float64], cell_size_m: float, max_cells: int | None = None
) -> CellList:
    """Sort points into a cell-linked list with cells of edge at least ``cell_size_m``.

    Args:
        x_m: Point positions (m), shape (N, 3), N >= 1.
        cell_size_m: Requested cell edge (m); use the kernel support radius ``2h``.
        max_cells: Upper bound on the number of cells of the grid (default ``8 N + 1000``);
            if the bounding box would need more, the cells are enlarged.

    Returns:
        The :class:`CellList`.
    """
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] == 0:
        raise ValueError("x_m must have shape (N, 3) with N >= 1")
    if max_cells is None:
        max_cells = 8 * x.shape[0] + 1000
    lo, cs, dims, order, cell_start, cell_ijk = _build(x, float(cell_size_m), float(max_cells))
    return CellList(lo, float(cs), dims, order, cell_start, cell_ijk)


def neighbour_lists(
    xs_m: npt.NDArray[np.float64], cell_list: CellList, radius_m: float, capacity: int = 128
) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int64]]:
    """Verlet neighbour lists of cell-sorted points (sorted positions, self excluded).

    Args:
        xs_m: Positions in the cell list's sorted order (m), shape (N, 3).
        cell_list: The :class:`CellList` of these points, with cells ``>= radius_m``.
        radius_m: List radius (m), e.g. ``2h + skin``.
        capacity: Initial number of slots per point; doubled until every list fits.

    Returns:
        ``(nbr, count)``: neighbours of sorted point ``k`` are ``nbr[k, :count[k]]``
        (sorted positions, in cell-traversal order).
    """
    if cell_list.cell_size_m < radius_m * (1.0 - 1e-12):
        raise ValueError("cells must be at least as large as the list radius")
    n = xs_m.shape[0]
    cap = max(int(capacity), 1)
    while True:
        nbr = np.empty((n, cap), dtype=np.int32)
        count = np.empty(n, dtype=np.int64)
        _fill_columns(
            xs_m,
            cell_list.cell_start,
            cell_list.cell_ijk,
            cell_list.dims,
            1,
            float(radius_m),
            nbr,
            count,
        )
        most = int(count.max()) if n else 0
        if most < cap:  # (one slot spare: _fill_columns parks rejected candidates there)
            return nbr, count
        cap = max(2 * cap, most + 1)


def cell_list_neighbours(
    x_m: npt.NDArray[np.float64], radius_m: float
) -> list[npt.NDArray[np.int64]]:
    """Neighbours of every point within ``radius_m`` using the cell list (for tests).

    Args:
        x_m: Point positions (m), shape (N, 3).
        radius_m: Search radius (m).

    Returns:
        For each point (original index), the sorted array of its neighbours' indices
        (the point itself excluded).
    """
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    cl = build_cell_list(x, radius_m)
    nbr, count = neighbour_lists(x[cl.order], cl, radius_m)
    result: list[npt.NDArray[np.int64]] = [np.empty(0, dtype=np.int64)] * x.shape[0]
    for k in range(x.shape[0]):
        result[int(cl.order[k])] = np.sort(cl.order[nbr[k, : count[k]]])
    return result


def brute_force_neighbours(
    x_m: npt.NDArray[np.float64], radius_m: float
) -> list[npt.NDArray[np.int64]]:
    """All-pairs reference neighbour search (O(N^2), for tests only).

    Args:
        x_m: Point positions (m), shape (N, 3).
        radius_m: Search radius (m).

    Returns:
        For each point, the sorted array of the indices of the other points closer than
        ``radius_m``.
    """
    x = np.asarray(x_m, dtype=np.float64)
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(axis=2)
    np.fill_diagonal(d2, np.inf)
    return [np.flatnonzero(row < radius_m * radius_m) for row in d2]


@njit(cache=True, error_model="numpy")
def _fill_list(k, xs, cell_start, cell_ijk, dims, reach, r2max, nbr_k):
    # The list of point k into nbr_k; returns its length (see _fill_columns).
    last = nbr_k.shape[0] - 1
    cnt = 0
    ci = cell_ijk[k, 0]
    cj = cell_ijk[k, 1]
    ck = cell_ijk[k, 2]
    xk = xs[k, 0]
    yk = xs[k, 1]
    zk = xs[k, 2]
    c_lo = max(ck - reach, 0)
    c_hi = min(ck + reach, dims[2] - 1)
    for a in range(max(ci - reach, 0), min(ci + reach + 1, dims[0])):
        for b in range(max(cj - reach, 0), min(cj + reach + 1, dims[1])):
            base = (a * dims[1] + b) * dims[2]
            for m in range(cell_start[base + c_lo], cell_start[base + c_hi + 1]):
                d0 = xk - xs[m, 0]
                d1 = yk - xs[m, 1]
                d2 = zk - xs[m, 2]
                nbr_k[min(cnt, last)] = m
                cnt += (d0 * d0 + d1 * d1 + d2 * d2 < r2max) & (m != k)
    return cnt


@njit(cache=True, parallel=True, error_model="numpy")
def _fill_columns(xs, cell_start, cell_ijk, dims, reach, radius_m, nbr, count):
    # The cells of one (a, b) column are consecutive in the sorted order (z is the fastest
    # cell index), so each column's 2 reach + 1 cells are one contiguous range. (Trimming each
    # column to the z-range within the radius visits 40 % fewer candidates but was measured
    # 50 % slower: the per-column arithmetic costs more than the distance checks it saves.)
    # The candidate is written whether it is in range or not and kept by counting it (no
    # branch: the test fails at random for most candidates, and the branch's mispredictions
    # made the build 1.7 times slower). So the slot after a list's last entry is scratch: a
    # list fits only if count < capacity, and past the capacity the last slot is overwritten;
    # the caller sees count >= capacity and builds again with longer lists. A point's list is
    # a function of its own (as the pair passes' bodies, sph.equations: LLVM optimises it
    # there, not in the parallel loop's body).
    r2max = radius_m * radius_m
    for k in prange(xs.shape[0]):
        count[k] = _fill_list(k, xs, cell_start, cell_ijk, dims, reach, r2max, nbr[k])


@njit(cache=True)
def _displacements(x_m, x_build_m, out):
    # |x - x_build| of every point, and the sum of the two largest (serial).
    first = 0.0
    second = 0.0
    for i in range(x_m.shape[0]):
        d0 = x_m[i, 0] - x_build_m[i, 0]
        d1 = x_m[i, 1] - x_build_m[i, 1]
        d2 = x_m[i, 2] - x_build_m[i, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        out[i] = d
        if d > second:
            if d > first:
                second = first
                first = d
            else:
                second = d
    return first + second


@njit(cache=True)
def _count_within(x_m, i, r2, start, stop, order, is_fast, fast):
    # Points order[start:stop] (order = None: start..stop) other than i, fast or slow as
    # ``fast`` says, closer than r.
    n = 0
    for t in range(start, stop):
        j = t if order is None else order[t]
        if j == i or is_fast[j] != fast:
            continue
        d0 = x_m[i, 0] - x_m[j, 0]
        d1 = x_m[i, 1] - x_m[j, 1]
        d2 = x_m[i, 2] - x_m[j, 2]
        if d0 * d0 + d1 * d1 + d2 * d2 < r2:
            n += 1
    return n


@njit(cache=True)
def _count_in_cells(x_m, i, r2, grid, reach, order, is_fast, fast):
    # Points within r of x_i among the cells of ``grid`` within ``reach`` of x_i's cell.
    origin, cs, dims, cell_start = grid
    c0 = np.int64(math.floor((x_m[i, 0] - origin[0]) / cs))
    c1 = np.int64(math.floor((x_m[i, 1] - origin[1]) / cs))
    c2 = np.int64(math.floor((x_m[i, 2] - origin[2]) / cs))
    lo = max(c2 - reach, 0)
    hi = min(c2 + reach, dims[2] - 1)
    n = 0
    if hi < lo:
        return 0
    for a in range(max(c0 - reach, 0), min(c0 + reach + 1, dims[0])):
        for b in range(max(c1 - reach, 0), min(c1 + reach + 1, dims[1])):
            base = (a * dims[1] + b) * dims[2]
            n += _count_within(
                x_m, i, r2, cell_start[base + lo], cell_start[base + hi + 1], order, is_fast, fast
            )
    return n


@njit(cache=True, parallel=True)
def _fast_lists_complete(x_m, fast, is_fast, nbr, count, grid, reach, fast_grid, r_int):
    # For every fast point i: the points now within r_int of it, counted through the cells
    # (slow points by the build's cells: they are within r_int + skin/2 of x_i at their build
    # positions; fast points by a cell list of the fast points now), against its list's
    # entries now within r_int. The list's are a subset of the true set, so equal counts
    # mean none is missing; lists are symmetric, so the slow partners are complete too.
    r2 = r_int * r_int
    fast_order = fast_grid[4]
    fast_cells = (fast_grid[0], fast_grid[1], fast_grid[2], fast_grid[3])
    ok = np.ones(fast.shape[0], dtype=np.bool_)
    for t in prange(fast.shape[0]):
        i = fast[t]
        n_true = _count_in_cells(x_m, i, r2, grid, reach, None, is_fast, False)
        n_true += _count_in_cells(x_m, i, r2, fast_cells, 1, fast_order, is_fast, True)
        n_list = 0
        for u in range(count[i]):
            j = nbr[i, u]
            d0 = x_m[i, 0] - x_m[j, 0]
            d1 = x_m[i, 1] - x_m[j, 1]
            d2 = x_m[i, 2] - x_m[j, 2]
            if d0 * d0 + d1 * d1 + d2 * d2 < r2:
                n_list += 1
        ok[t] = n_true == n_list
    return ok.all()


@njit(cache=True)
def _gather_rows(x_m, order, out):
    for k in range(order.shape[0]):
        i = order[k]
        for d in range(x_m.shape[1]):
            out[k, d] = x_m[i, d]


class VerletLists:
    """Verlet neighbour lists of a moving point set, kept between steps.

    The lists refer to *sorted positions*: :meth:`rebuild` returns the cell order in which the
    caller must store its point arrays from then on (``x_sorted = x[order]``), and
    ``nbr[k, :count[k]]`` are the neighbours of stored point ``k``.

    Attributes:
        radius_m: List radius ``2h + skin`` (m).
        skin_m: Skin (m).
        nbr: Neighbour lists, shape (N, capacity), int32 (a reused buffer: grows, never
            shrinks).
        count: Number of entries of each list, shape (N,), int64.
        n_builds: Number of builds so far.
    """

    #: cells per list radius (the search reaches this many cells each way)
    CELLS_PER_RADIUS = 3
    #: above this fraction of fast points, :meth:`stale` rebuilds rather than checks them
    MAX_FAST_FRACTION = 0.1

    def __init__(self, n_points: int, radius_m: float, skin_m: float, capacity: int = 128):
        """Allocate the lists (nothing is built until :meth:`rebuild`).

        Args:
            n_points: Number of points N.
            radius_m: List radius (m), the interaction radius plus the skin.
            skin_m: Skin (m), at least 0.
            capacity: Initial number of slots per point (doubled until every list fits).
        """
        if not radius_m > 0.0 or not skin_m >= 0.0 or skin_m >= radius_m:
            raise ValueError("need radius_m > skin_m >= 0")
        self.radius_m = float(radius_m)
        self.skin_m = float(skin_m)
        self.nbr = np.empty((n_points, max(int(capacity), 1)), dtype=np.int32)
        self.count = np.zeros(n_points, dtype=np.int64)
        self.n_builds = 0
        self._x_build = np.empty((n_points, 3))
        self._disp = np.empty(n_points)
        self._is_fast = np.zeros(n_points, dtype=np.bool_)
        self._grid: tuple = ()
        self._built = False

    def stale(self, x_m: npt.NDArray[np.float64]) -> bool:
        """Whether the lists may miss a pair closer than ``radius - skin`` at ``x_m``.

        Exact, in two stages. If the two largest displacements since the build add up to
        less than the skin, no pair can have crossed it. Otherwise the few "fast" points
        that moved by half the skin or more (a lamella tip, a drop of spray; at most
        :attr:`MAX_FAST_FRACTION` of the points) have their current neighbours within
        ``radius - skin`` looked up and checked against their lists; pairs of two slow
        points cannot have crossed the skin. So a few fast points do not force a rebuild
        of everybody's lists.

        Args:
            x_m: Current positions in the stored (sorted) order (m), shape (N, 3).

        Returns:
            True if never built or if some pair may be missing.
        """
        if not self._built:
            return True
        if _displacements(x_m, self._x_build, self._disp) < self.skin_m:
            return False
        fast = np.flatnonzero(self._disp >= 0.5 * self.skin_m)
        if fast.size > self.MAX_FAST_FRACTION * x_m.shape[0]:
            return True
        r_int = self.radius_m - self.skin_m
        reach = int(math.ceil((r_int + 0.5 * self.skin_m) / self._grid[1]))
        is_fast = self._is_fast  # all False between calls
        is_fast[fast] = True
        fl = build_cell_list(x_m[fast], r_int)
        fast_grid = (fl.origin_m, fl.cell_size_m, fl.dims, fl.cell_start, fast[fl.order])
        complete = _fast_lists_complete(
            x_m, fast, is_fast, self.nbr, self.count, self._grid, reach, fast_grid, r_int
        )
        is_fast[fast] = False
        return not complete

    def checkpoint_state(self) -> dict[str, npt.NDArray[Any]]:
        """The positions of the last build and the build count: enough to rebuild the same
        lists in the same order (:meth:`restore_state`)."""
        built = np.array([self._built, self.n_builds], dtype=np.int64)
        return {"x_build_m": self._x_build.copy(), "built": built}

    def restore_state(self, saved: Mapping[str, npt.NDArray[Any]]) -> None:
        """Rebuild the lists of a :meth:`checkpoint_state` (the points are stored in the order
        of that build, so the rebuild keeps their order).

        Raises:
            ValueError: the saved positions are not in the cell order of a build.
        """
        built, n_builds = (int(v) for v in saved["built"])
        if built:
            order = self.rebuild(np.array(saved["x_build_m"], dtype=np.float64))
            if not np.array_equal(order, np.arange(order.size)):
                raise ValueError("the saved Verlet-list positions are not in cell order")
        self._built, self.n_builds = bool(built), n_builds

    def rebuild(self, x_m: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
        """Sort the points into cells and build the lists of the sorted points.

        Args:
            x_m: Current positions in the stored order (m), shape (N, 3).

        Returns:
            ``order``: the stored points in their new order are ``x_m[order]`` (stable
            within a cell); the lists refer to that order.
        """
        cl = build_cell_list(x_m, self.radius_m / self.CELLS_PER_RADIUS)
        reach = int(math.ceil(self.radius_m / cl.cell_size_m * (1.0 - 1e-12)))
        _gather_rows(x_m, cl.order, self._x_build)
        while True:
            _fill_columns(
                self._x_build,
                cl.cell_start,
                cl.cell_ijk,
                cl.dims,
                reach,
                self.radius_m,
                self.nbr,
                self.count,
            )
            most = int(self.count.max()) if self.count.size else 0
            if most < self.nbr.shape[1]:  # (one slot spare, see _fill_columns)
                break
            cap = max(2 * self.nbr.shape[1], most + 1)
            self.nbr = np.empty((self.nbr.shape[0], cap), np.int32)
        self._grid = (cl.origin_m, cl.cell_size_m, cl.dims, cl.cell_start)
        self._built = True
        self.n_builds += 1
        return cl.order
