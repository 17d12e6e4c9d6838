"""The impact face z = 0 of the substrate: its nodes, quadrilaterals and nodal force vectors.

One object, :class:`ImpactFace`, is what every loading sees of the substrate: the face nodes
this rank owns (with their reference coordinates), the impact-face quadrilaterals of the cells
this rank owns (their nodes counter-clockwise seen from +z), how to gather the displacement and
velocity of the owned face nodes, and :class:`NodalForce`, a ghosted force vector whose ghost
contributions are summed into their owners. :class:`FaceQuadrature` turns a pressure p(r, t)
at Gauss points of those quadrilaterals into nodal forces, as dolfinx would assemble
``p e_z . w ds``.
"""

from __future__ import annotations

from collections.abc import Iterator

import dolfinx.fem
import numba
import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from ancm_fenicsx import compat
from ancm_fenicsx.loads.base import PressureLoad
from meshes.substrate import FACET_TAGS

__all__ = [
    "FaceNodes",
    "FaceQuadrature",
    "ImpactFace",
    "NodalForce",
    "face_gauss_rule",
    "owned_face_nodes",
]


def face_gauss_rule(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """n x n Gauss-Legendre points on the unit square, n = (degree + 2) // 2 (basix's rule).

    Returns:
        The bilinear shape functions (n_q, 4), their xi- and eta-derivatives (n_q, 4) at the
        points (nodes counter-clockwise from (0, 0)), and the weights (n_q,).
    """
    xg, wg = np.polynomial.legendre.leggauss((degree + 2) // 2)
    xg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    xi, eta = np.meshgrid(xg, xg, indexing="ij")
    xi, eta = xi.ravel(), eta.ravel()
    wq = np.outer(wg, wg).ravel()
    shape = np.stack([(1 - xi) * (1 - eta), xi * (1 - eta), xi * eta, (1 - xi) * eta], axis=1)
    d_xi = np.stack([-(1 - eta), (1 - eta), eta, -eta], axis=1)
    d_eta = np.stack([-(1 - xi), -xi, xi, (1 - xi)], axis=1)
    return shape, d_xi, d_eta, wq


class NodalForce:
    """A nodal force vector on the substrate's displacement space, with ghosts.

    Fill :attr:`local` (owned and ghost entries, e.g. face contributions of owned cells),
    then :meth:`assemble` adds the ghost entries into their owners; :attr:`owned` is the
    result on the owned dofs [N].
    """

    def __init__(self, V):
        self._fn = dolfinx.fem.Function(V)
        self._vec = compat.petsc_vector(self._fn)
        self.local = self._fn.x.array
        self.owned = self.local[: V.dofmap.index_map.size_local * V.dofmap.index_map_bs]

    def zero(self) -> None:
        self.local[:] = 0.0

    def assemble(self) -> np.ndarray:
        """Sum the ghost entries into their owners; return :attr:`owned`."""
        self._vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        return self.owned


def owned_face_nodes(V, z_axis: int) -> tuple[np.ndarray, float, np.ndarray]:
    """The dof coordinates of ``V`` (owned and ghost nodes), the tolerance [m] of "on the
    face" and this rank's owned nodes on the impact face (coordinate ``z_axis`` = 0)."""
    coords = V.tabulate_dof_coordinates()
    owned = coords[: V.dofmap.index_map.size_local]
    extent = V.mesh.comm.allreduce(float(np.abs(owned).max(initial=0.0)), MPI.MAX)
    z_tol_m = 1e-9 * extent
    nodes = np.flatnonzero(np.abs(owned[:, z_axis]) < z_tol_m).astype(np.int64)
    return coords, z_tol_m, nodes


class FaceNodes:
    """The owned nodes of the impact face z = 0 and their dofs: the part the 3D block's face
    (:class:`ImpactFace`) and the axisymmetric section's
    (:class:`~ancm_fenicsx.substrate.axisymmetric.AxisymmetricFace`) share. The mesh's
    dimension d (3 or 2) is the number of displacement components; z is the last.

    Attributes:
        V, comm: the displacement space and its communicator.
        n_owned_dofs: the number of owned dofs.
        z_tol_m: the tolerance [m] of "on the face".
        owned_nodes: the owned nodes on z = 0 (local node indices), shape (n,).
        owned_dofs: their dofs, shape (n, d).
        z_dof_mask: 1.0 on the z-dofs of the owned face nodes, 0 elsewhere (owned dofs).
    """

    def _set_owned_nodes(self, V) -> np.ndarray:
        """Set the attributes above; returns the dof coordinates (owned and ghost nodes)."""
        d = V.mesh.topology.dim
        self.V = V
        self.comm: MPI.Comm = V.mesh.comm
        imap = V.dofmap.index_map
        self.n_owned_dofs = imap.size_local * d
        coords, self.z_tol_m, self.owned_nodes = owned_face_nodes(V, d - 1)
        self.owned_dofs = (d * self.owned_nodes[:, None] + np.arange(d)[None, :]).astype(np.int64)
        mask = np.zeros((imap.size_local, d))
        mask[self.owned_nodes, d - 1] = 1.0
        self.z_dof_mask = mask.ravel()
        return coords

    def _impact_facet_nodes(self, coords, facet_tags, tag) -> Iterator[np.ndarray]:
        """The nodes on z = 0 (2 of an edge, 4 of a face; in the cell's order) of every
        impact facet of a cell this rank owns."""
        mesh = self.V.mesh
        tdim = mesh.topology.dim
        mesh.topology.create_connectivity(tdim - 1, tdim)
        f2c = mesh.topology.connectivity(tdim - 1, tdim)
        n_owned_cells = mesh.topology.index_map(tdim).size_local
        n_nodes, kind = (2, "edge") if tdim == 2 else (4, "facet")
        for facet in facet_tags.indices[facet_tags.values == tag]:
            cell = f2c.links(facet)[0]
            if cell >= n_owned_cells:
                continue
            cell_nodes = self.V.dofmap.cell_dofs(cell)
            on_face = cell_nodes[np.abs(coords[cell_nodes, tdim - 1]) < self.z_tol_m]
            if on_face.size != n_nodes:
                raise RuntimeError(f"an impact {kind} does not have {n_nodes} nodes on z = 0")
            yield on_face


class ImpactFace(FaceNodes):
    """The impact face z = 0 as this rank sees it.

    Attributes:
        owned_nodes: the owned nodes on z = 0 (local node indices), shape (n,).
        owned_xy_m: their (x, y) [m], shape (n, 2).
        quads: the four nodes (local indices incl. ghosts, counter-clockwise seen from +z)
            of every impact facet of a cell this rank owns, shape (n_quads, 4).
        quad_xy_m: those nodes' (x, y) [m], shape (n_quads, 4, 2).
        z_dof_mask: 1.0 on the z-dofs of the owned face nodes, 0 elsewhere (owned dofs).
    """

    def __init__(self, V, facet_tags, tag: int = FACET_TAGS["impact"]):
        coords = self._set_owned_nodes(V)
        self.owned_xy_m = np.ascontiguousarray(coords[self.owned_nodes, :2])
        self.quads, self.quad_xy_m = self._quads(coords, facet_tags, tag)

    def _quads(self, coords, facet_tags, tag):
        nodes, xys = [], []
        for on_face in self._impact_facet_nodes(coords, facet_tags, tag):
            xy = coords[on_face, :2]
            centre = xy.mean(axis=0)
            order = np.argsort(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
            nodes.append(on_face[order])
            xys.append(xy[order])
        if not nodes:
            return np.zeros((0, 4), dtype=np.int64), np.zeros((0, 4, 2))
        return np.asarray(nodes, dtype=np.int64), np.ascontiguousarray(xys, dtype=float)

    def quadrature_rule(self, degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gauss points on this rank's impact quadrilaterals (see :class:`FaceQuadrature`).

        Returns:
            The points' (x, y) [m] (n_q, 2), the z-dofs of each point's quadrilateral
            (n_q, 4) and the weights N_a(xi_q) |J_q| w_q [m^2] (n_q, 4).
        """
        shape, d_xi, d_eta, wq = face_gauss_rule(degree)
        points, dofs, weights = [], [], []
        for on_face, xy in zip(self.quads, self.quad_xy_m, strict=True):
            jx, jy = d_xi @ xy, d_eta @ xy
            det = np.abs(jx[:, 0] * jy[:, 1] - jx[:, 1] * jy[:, 0])
            points.append(shape @ xy)
            dofs.append(np.repeat(on_face[None, :] * 3 + 2, len(wq), axis=0))
            weights.append(shape * (det * wq)[:, None])
        if not points:
            return np.zeros((0, 2)), np.zeros((0, 4), dtype=np.int64), np.zeros((0, 4))
        return np.concatenate(points), np.concatenate(dofs), np.concatenate(weights)

    def gather(self, u_owned: np.ndarray, v_owned: np.ndarray, out: np.ndarray) -> None:
        """(u, v) of the owned face nodes into ``out`` (n, 6) [m, m/s]."""
        for c in range(3):
            out[:, c] = u_owned[self.owned_dofs[:, c]]
            out[:, 3 + c] = v_owned[self.owned_dofs[:, c]]

    def scatter(self, rows_N: np.ndarray, out_owned: np.ndarray) -> None:
        """Forces per owned face node (n, 3) [N] into an owned-dof vector (other entries kept)."""
        for c in range(3):
            out_owned[self.owned_dofs[:, c]] = rows_N[:, c]


class FaceQuadrature:
    """Gauss points on the impact face and the operator that turns pressures there into forces.

    The face gives the rule (``face.quadrature_rule(degree)``). On the 3D block's face
    (:class:`ImpactFace`): for every impact-face quadrilateral of a cell owned by this rank,
    ``n x n`` Gauss-Legendre points (n = (degree + 2) // 2, the rule basix uses for that
    degree) mapped by the face's bilinear map; the nodal force of a pressure p_q at the points
    is f_a = sum_q N_a(xi_q) |J_q| w_q p_q on the z-dofs of the face's four nodes: the same
    vector dolfinx assembles from ``p e_z . w ds`` at that quadrature degree (a test checks
    this). The axisymmetric face integrates over its segments with the weight 2 pi r
    (:class:`~ancm_fenicsx.substrate.axisymmetric.AxisymmetricFace`).
    """

    def __init__(self, face, degree: int):
        points, dofs, weights = face.quadrature_rule(degree)
        self.points_xy = np.ascontiguousarray(points, dtype=float)
        self.dofs = np.ascontiguousarray(dofs, dtype=np.int64)
        self.weights = np.ascontiguousarray(weights, dtype=float)
        self.radius_m = np.ascontiguousarray(np.hypot(self.points_xy[:, 0], self.points_xy[:, 1]))
        self.pressure = np.zeros(self.radius_m.size)

    def add_forces(self, load: PressureLoad, t_s: float, out: np.ndarray) -> None:
        """Add the nodal forces of ``load`` at ``t_s`` to ``out`` (local array incl. ghosts)."""
        load.pressure_Pa(self.radius_m, t_s, out=self.pressure)
        _scatter_face(self.dofs, self.weights, self.pressure, out)


@numba.njit(cache=True)
def _scatter_face(dofs, weights, pressure, out):  # pragma: no cover - numba
    for q in range(dofs.shape[0]):
        p = pressure[q]
        for a in range(dofs.shape[1]):
            out[dofs[q, a]] += weights[q, a] * p
