"""Points of the substrate and the rank that owns each: the probes and the section share it.

A point may lie in cells of several ranks (on a partition boundary). Each point is claimed by
the lowest rank that finds it in a cell it owns, decided once by an ``Allreduce(MIN)``, so a
value sampled there is computed by exactly one rank and can be summed over the ranks.
"""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from ancm_fenicsx import compat

__all__ = ["PointLocator"]


class PointLocator:
    """Owner rank and cell of every point (collective: construct on every rank of ``comm``).

    Args:
        mesh: the substrate mesh.
        points_m: (n, 3) points [m], the same on every rank (the third coordinate 0 on a 2D
            mesh).
        what: how the points are named in the error for points outside the mesh.

    Attributes:
        owner: (n,) the rank that evaluates each point.
        mine: indices of the points this rank owns.
        cells: (len(mine),) the local cell holding each of them.

    Raises:
        ValueError: (on every rank) if a point lies outside the mesh.
    """

    def __init__(self, mesh, points_m: np.ndarray, what: str = "points"):
        comm: MPI.Comm = mesh.comm
        self.points_m = np.asarray(points_m, dtype=float).reshape(-1, 3)
        n = self.points_m.shape[0]
        tdim = mesh.topology.dim
        n_owned_cells = mesh.topology.index_map(tdim).size_local
        tree = compat.bounding_box_tree(mesh, tdim, np.arange(n_owned_cells, dtype=np.int32))
        found = compat.colliding_cells(mesh, tree, self.points_m) if n else []
        if any(len(c) == 0 for c in found):
            found = self._boxes_holding(mesh, tree, found)
        claim = np.array([comm.rank if len(c) else comm.size for c in found], dtype=np.int64)
        self.owner = np.zeros(n, dtype=np.int64)
        comm.Allreduce(claim, self.owner, op=MPI.MIN)
        if n and np.any(self.owner == comm.size):
            bad = self.points_m[self.owner == comm.size][:3]
            raise ValueError(f"{what} outside the substrate, e.g. {bad.tolist()}")
        self.mine = np.flatnonzero(self.owner == comm.rank)
        self.cells = np.array([found[i][0] for i in self.mine], dtype=np.int32)

    def _boxes_holding(self, mesh, tree, found: list[np.ndarray]) -> list[np.ndarray]:
        """``found`` with each empty entry replaced by the cells whose node box holds the point.

        dolfinx's distance test (GJK) misses points inside cells of about 20 um and less
        (seen with dolfinx 0.5 on 15.6 um quadrilaterals: a point in the middle of a cell had
        its cell as the only box candidate and no colliding cell). Every substrate cell is an
        axis-aligned box, so the box of its nodes is the cell: the test is exact here.
        """
        boxes = compat.candidate_cells(tree, self.points_m)
        x = mesh.geometry.x
        nodes = compat.cell_geometry_nodes(mesh)
        out = []
        for point, cells, candidates in zip(self.points_m, found, boxes, strict=True):
            if len(cells) == 0 and len(candidates):
                xc = x[nodes[candidates]]
                tol = 1e-9 * (xc.max(axis=1) - xc.min(axis=1)).max()
                inside = np.all(
                    (xc.min(axis=1) - tol <= point) & (point <= xc.max(axis=1) + tol), 1
                )
                cells = candidates[inside]
            out.append(cells)
        return out
