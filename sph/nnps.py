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
radius ``2h + skin`` (Verlet lists): the solver reuses them until some particle has moved by
more than ``skin / 2`` since they were built, so no pair closer than ``2h`` is ever missed,
and the equation loops run over short lists instead of 27 cells. The lists are in a fixed
(traversal) order, which is what makes the pair sums independent of the number of threads.

Reference: R. W. Hockney and J. W. Eastwood, *Computer Simulation Using Particles*,
McGraw-Hill (1981), ch. 8 (linked cells); L. Verlet, Phys. Rev. 159 (1967) 98-103 (neighbour
lists with a skin); P. Ramachandran et al., "PySPH: a Python-based
framework for smoothed particle hydrodynamics", ACM TOMS 47 (2021) 34 (cell-based NNPS).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numba import njit, prange

__all__ = [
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


@njit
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


@njit(parallel=True)
def _fill_lists(xs, cell_start, cell_ijk, dims, radius_m, nbr, count):
    n = xs.shape[0]
    cap = nbr.shape[1]
    r2max = radius_m * radius_m
    for k in prange(n):
        cnt = 0
        ci = cell_ijk[k, 0]
        cj = cell_ijk[k, 1]
        ck = cell_ijk[k, 2]
        xk = xs[k, 0]
        yk = xs[k, 1]
        zk = xs[k, 2]
        for a in range(max(ci - 1, 0), min(ci + 2, dims[0])):
            for b in range(max(cj - 1, 0), min(cj + 2, dims[1])):
                for c in range(max(ck - 1, 0), min(ck + 2, dims[2])):
                    cid = (a * dims[1] + b) * dims[2] + c
                    for m in range(cell_start[cid], cell_start[cid + 1]):
                        if m == k:
                            continue
                        d0 = xk - xs[m, 0]
                        d1 = yk - xs[m, 1]
                        d2 = zk - xs[m, 2]
                        if d0 * d0 + d1 * d1 + d2 * d2 < r2max:
                            if cnt < cap:
                                nbr[k, cnt] = m
                            cnt += 1
        count[k] = cnt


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
        _fill_lists(
            xs_m,
            cell_list.cell_start,
            cell_list.cell_ijk,
            cell_list.dims,
            float(radius_m),
            nbr,
            count,
        )
        most = int(count.max()) if n else 0
        if most <= cap:
            return nbr, count
        cap = max(2 * cap, most)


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
