"""The internal-force operator u -> K u of the explicit step, assembled or structured.

Two implementations of one interface (:class:`StiffnessOperator`), chosen per run by
``[run] operator``:

``"assembled"``
    The reference path: dolfinx assembles K as a PETSc AIJ matrix from the UFL form and every
    step is a CSR matrix-vector product. On the paper's full mesh (1.27 M dofs) K holds
    1.0e8 non-zeros, and one product reads about 1.2 GB (8 B value + 4 B column index each).

``"structured"``
    Element by element, with one element matrix per *distinct* cell shape. The substrate is a
    tensor-product grid of parallelepipeds (uniform in x and y, graded in z, optionally graded
    in x and y), so the trilinear map of every cell is affine, its element matrix depends only on
    its Jacobian, and there are only as many distinct matrices as distinct (h_x, h_y, h_z)
    triples: one per z-layer on the paper's mesh. A step then reads the displacement, the
    cells' 8 node indices and a 4-byte shape index per cell, and adds 24 entries per
    cell into the force; the 24 x 24 matrices (4.6 kB each) stay in cache. See
    ``docs/operator.md`` for the design and its memory traffic.

Both give the same K u to round-off (the element matrices integrate the same form with the same
Gauss rules as the UFL form does; a test checks max |K_s u - K_a u| / max |K_a u| < 1e-12 on
1 and 2 ranks, full and quarter). Boundary conditions do not enter K in either path: the
constrained dofs are masked in the velocity update, and the dashpots are a separate diagonal.
"""

from __future__ import annotations

import dolfinx.fem
import dolfinx.fem.petsc
import numba
import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from ancm_fenicsx import compat
from ancm_fenicsx.config import OPERATORS

__all__ = [
    "OPERATORS",
    "AssembledOperator",
    "StiffnessOperator",
    "StructuredOperator",
    "centre_gradients",
    "hexahedron_stiffness",
    "make_operator",
]


class StiffnessOperator:
    """u -> K u for the selective-reduced-integration elasticity form on Q1 hexahedra.

    Attributes:
        name: ``"assembled"`` or ``"structured"``.
    """

    name: str
    #: the bulk-viscous force of :meth:`apply_with_bulk_viscosity` (zero until it is called)
    fbv_fn: dolfinx.fem.Function

    def _init_bulk_viscosity(self, V) -> None:
        self.fbv_fn = dolfinx.fem.Function(V)
        self._fbv_vec = compat.petsc_vector(self.fbv_fn)

    def set_bulk_viscosity(self, coeff_m3_s) -> None:
        """Set the bulk-viscous force of :meth:`apply_with_bulk_viscosity`.

        The force is f_e = c_e (b_e . v_e) b_e per cell, with b_e the divergence row at the
        cell centre (the linear bulk viscosity of explicit codes: see
        :mod:`ancm_fenicsx.substrate.solver`).

        Args:
            coeff_m3_s: a function of per-cell (or per-shape) arrays (volume [m^3], largest
                face area [m^2]) giving the factor c_e.
        """
        raise NotImplementedError

    def apply_with_bulk_viscosity(self, v_local: np.ndarray) -> np.ndarray:
        """K u as :meth:`apply`, and the bulk-viscous force of the velocity ``v_local`` (owned
        and ghost entries current) into :attr:`fbv_fn` (owned entries complete)."""
        raise NotImplementedError

    def apply(self) -> np.ndarray:
        """K u for the bound displacement Function u (its ghosts current); the owned part [N].

        The returned array is the operator's own buffer, overwritten by the next call.
        """
        raise NotImplementedError

    def row_abs_sum_bound(self) -> np.ndarray:
        """An upper bound of sum_j |K_ij| for every owned row i (for Gershgorin's theorem)."""
        raise NotImplementedError

    def traffic_bytes(self, bulk_viscosity: bool = False) -> float:
        """Estimated bytes one application moves on this rank (memory-bound model), with the
        bulk-viscous force of the same step if ``bulk_viscosity``."""
        raise NotImplementedError

    def stored_bytes(self) -> float:
        """Bytes this rank keeps for the operator."""
        raise NotImplementedError


def _elasticity_form(V, mu: float, kappa: float, volumetric_integration: str):
    u, w = ufl.TrialFunction(V), ufl.TestFunction(V)
    dx_full = ufl.dx(metadata={"quadrature_degree": 2})
    dx_vol = ufl.dx(metadata={"quadrature_degree": 1 if volumetric_integration == "reduced" else 2})

    def dev_eps(q):
        e = ufl.sym(ufl.grad(q))
        return e - ufl.tr(e) / 3.0 * ufl.Identity(3)

    a = 2.0 * mu * ufl.inner(dev_eps(u), dev_eps(w)) * dx_full
    return a + kappa * ufl.div(u) * ufl.div(w) * dx_vol


class AssembledOperator(StiffnessOperator):
    """K as a dolfinx-assembled PETSc matrix; :meth:`apply` is ``K.mult``."""

    name = "assembled"
    #: the UFL bilinear form of K: ``(V, mu, kappa, volumetric_integration) -> form``
    elasticity_form = staticmethod(_elasticity_form)

    def __init__(self, u_fn, mu: float, kappa: float, volumetric_integration: str = "reduced"):
        V = u_fn.function_space
        self.u_vec = compat.petsc_vector(u_fn)
        self.K = dolfinx.fem.petsc.assemble_matrix(
            dolfinx.fem.form(self.elasticity_form(V, mu, kappa, volumetric_integration))
        )
        self.K.assemble()
        self.out_vec = self.K.createVecLeft()
        self._out = self.out_vec.array
        self._n_cells = n_cells = V.mesh.topology.index_map(V.mesh.topology.dim).size_local
        self._cell_dofs = np.array(
            [V.dofmap.cell_dofs(c) for c in range(n_cells)], dtype=np.int64
        ).reshape(n_cells, -1)
        self._init_bulk_viscosity(V)

    def set_bulk_viscosity(self, coeff_m3_s) -> None:
        x = self.fbv_fn.function_space.tabulate_dof_coordinates()[self._cell_dofs]
        grad, vol, area = centre_gradients(x)
        self._bv_grad = np.ascontiguousarray(grad)
        self._bv_coeff = coeff_m3_s(vol, area)

    def apply(self) -> np.ndarray:
        self.K.mult(self.u_vec, self.out_vec)
        return self._out

    def apply_with_bulk_viscosity(self, v_local: np.ndarray) -> np.ndarray:
        self.apply()
        fbv = self.fbv_fn.x.array
        fbv[:] = 0.0
        _bulk_viscous_force(v_local, self._cell_dofs, self._bv_grad, self._bv_coeff, fbv)
        self._fbv_vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        return self._out

    def row_abs_sum_bound(self) -> np.ndarray:
        ai, _, av = self.K.getValuesCSR()
        return np.add.reduceat(np.abs(av), ai[:-1]) if av.size else np.zeros(0)

    def nonzeros(self) -> float:
        return float(self.K.getInfo(PETSc.Mat.InfoType.LOCAL)["nz_used"])

    def traffic_bytes(self, bulk_viscosity: bool = False) -> float:
        """CSR: 8 B value + 4 B column index per non-zero, a 4 B row pointer, x and y once.
        The separate bulk-viscosity kernel reads per cell 8 x 8 B node indices, 24 x 8 B
        gradients and a coefficient, and gathers v and scatters its force (v read, f_bv zeroed,
        read and written, once per dof)."""
        rows = self._out.size
        traffic = 12.0 * self.nonzeros() + 4.0 * rows + 16.0 * rows
        if bulk_viscosity:
            traffic += self._n_cells * (64.0 + 192.0 + 8.0) + 4 * 8.0 * rows
        return traffic

    def stored_bytes(self) -> float:
        return 12.0 * self.nonzeros() + 4.0 * self._out.size


#: Reference positions of the 8 vertices of a hexahedron in the dolfinx/basix order.
_VERTICES = np.array([[k & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], dtype=float)


def _corners(jac: np.ndarray) -> np.ndarray:
    """Vertex offsets J xi_k (n, 8, 3) of parallelepipeds with Jacobians ``jac`` (n, 3, 3)."""
    return np.einsum("eij,kj->eki", jac, _VERTICES)


def _gauss_01(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def hexahedron_stiffness(
    jacobian: np.ndarray, mu: float, kappa: float, volumetric_integration: str = "reduced"
) -> np.ndarray:
    """The 24 x 24 element matrix of a parallelepiped with constant Jacobian ``jacobian``.

    The form is that of :class:`AssembledOperator`: 2 mu dev(eps(u)) : dev(eps(w)) with
    2 x 2 x 2 Gauss points plus kappa div(u) div(w) with the centre point (``"reduced"``) or
    2 x 2 x 2 points (``"full"``). With g_k the physical gradient of the trilinear shape
    function of vertex k and A = (k, c), B = (l, d) local dofs (index 3 k + c),

        K_dev[A, B] = 2 mu (1/2 (delta_cd g_k . g_l + g_kd g_lc) - g_kc g_ld / 3),
        K_vol[A, B] = kappa g_kc g_ld,

    summed over the points with weight w_q |det J|. Vertex k sits at the reference position
    (k & 1, (k >> 1) & 1, (k >> 2) & 1), the dolfinx/basix order.

    Args:
        jacobian: dx_i / dxi_j of the map from [0, 1]^3 (3 x 3) [m].
    """
    ref = _VERTICES
    inv = np.linalg.inv(jacobian)
    det = abs(float(np.linalg.det(jacobian)))
    eye = np.eye(3)

    def contributions(n_points: int):
        xg, wg = _gauss_01(n_points)
        for a in range(n_points):
            for b in range(n_points):
                for c in range(n_points):
                    xi = np.array([xg[a], xg[b], xg[c]])
                    factors = ref * xi + (1.0 - ref) * (1.0 - xi)  # (8, 3)
                    d_ref = np.empty((8, 3))
                    for j in range(3):
                        others = np.prod(np.delete(factors, j, axis=1), axis=1)
                        d_ref[:, j] = (2.0 * ref[:, j] - 1.0) * others
                    yield d_ref @ inv, wg[a] * wg[b] * wg[c] * det

    ke = np.zeros((8, 3, 8, 3))
    for g, weight in contributions(2):
        gg = g @ g.T  # g_k . g_l
        dev = 0.5 * (np.einsum("kl,cd->kcld", gg, eye) + np.einsum("kd,lc->kcld", g, g))
        dev -= np.einsum("kc,ld->kcld", g, g) / 3.0
        ke += 2.0 * mu * weight * dev
    for g, weight in contributions(1 if volumetric_integration == "reduced" else 2):
        ke += kappa * weight * np.einsum("kc,ld->kcld", g, g)
    return ke.reshape(24, 24)


def centre_gradients(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shape-function gradients at the centre of trilinear hexahedra, volumes, face areas.

    Args:
        x: node coordinates (n_cells, 8, 3) in the dolfinx/basix vertex order, vertex k at
            reference position (k & 1, (k >> 1) & 1, (k >> 2) & 1).
    """
    dN = (2.0 * _VERTICES - 1.0) / 4.0  # d N_k / d xi at the centre of [0, 1]^3 is (+-1/4, ...)
    jac = np.einsum("eki,kj->eij", x, dN)  # dx_i / dxi_j
    inv = np.linalg.inv(jac)
    grad = np.einsum("kj,eji->eki", dN, inv)
    vol = np.abs(np.linalg.det(jac))  # exact for parallelepipeds, centre rule otherwise
    areas = np.stack(
        [
            np.linalg.norm(np.cross(jac[:, :, a], jac[:, :, b]), axis=1)
            for a, b in ((0, 1), (1, 2), (0, 2))
        ],
        axis=1,
    )
    return grad, vol, areas.max(axis=1)


class StructuredOperator(StiffnessOperator):
    """K u element by element, with one 24 x 24 matrix per distinct cell Jacobian.

    Every rank applies the element matrices of the cells it owns to the local (owned + ghost)
    displacement and sends the ghost rows' sums to their owners (one reverse scatter), as
    assembly does; the owned rows are then those of the assembled K u.

    Raises:
        ValueError: a cell is not a parallelepiped (its trilinear map is not affine), so its
            element matrix is not constant; use ``operator = "assembled"``.
    """

    name = "structured"

    def __init__(self, u_fn, mu: float, kappa: float, volumetric_integration: str = "reduced"):
        V = u_fn.function_space
        self.u_local = u_fn.x.array
        mesh = V.mesh
        comm = mesh.comm
        n_cells = mesh.topology.index_map(3).size_local
        dofmap = V.dofmap
        cell_nodes = np.array([dofmap.cell_dofs(c) for c in range(n_cells)], dtype=np.int64)
        cell_nodes = cell_nodes.reshape(n_cells, 8)
        x = V.tabulate_dof_coordinates()[cell_nodes]  # (n_cells, 8, 3)
        jac = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 4] - x[:, 0]], axis=2)
        size = comm.allreduce(float(np.abs(jac).max(initial=0.0)), MPI.MAX)
        off = np.abs(x[:, :1, :] + _corners(jac) - x).max(axis=(1, 2), initial=0.0)
        bad = comm.allreduce(int(np.count_nonzero(off > 1e-9 * size)), MPI.SUM)
        if bad:
            raise ValueError(
                "operator = 'structured' needs a mesh of parallelepiped cells (an affine trilinear "
                f"map); {bad} cells are not: use operator = 'assembled'"
            )
        # distinct Jacobians, identified to 1e-10 of the largest cell edge
        keys = np.round(jac.reshape(n_cells, 9) / (1e-10 * size)).astype(np.int64)
        if n_cells:
            unique, first, types = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        else:
            unique, first, types = np.zeros((0, 9)), np.zeros(0, int), np.zeros(0, int)
        self.n_types = len(unique)
        self.jacobians_m = jac[first].reshape(-1, 3, 3)
        self.kmat = np.ascontiguousarray(
            np.array(
                [hexahedron_stiffness(jac[i], mu, kappa, volumetric_integration) for i in first]
            ).reshape(-1, 24, 24)
        )
        # the cells are visited in dolfinx's order (a graph reordering of the cells, so that
        # neighbours share cache lines); visiting them layer by layer measured 0-15 % slower
        self.types = np.ascontiguousarray(np.asarray(types).ravel(), dtype=np.int32)
        self.dofs3 = np.ascontiguousarray(3 * cell_nodes, dtype=np.int32)
        self.out_fn = dolfinx.fem.Function(V)
        self.out_vec = compat.petsc_vector(self.out_fn)
        self._n_own = dofmap.index_map.size_local * 3
        self._out = self.out_fn.x.array[: self._n_own]
        self._scratch = np.zeros(48)
        self.bv_grad = np.zeros((self.n_types, 24))
        self.bv_coeff = np.zeros(self.n_types)
        self._none = np.zeros(0)
        self._init_bulk_viscosity(V)

    def set_bulk_viscosity(self, coeff_m3_s) -> None:
        # one divergence row and one coefficient per cell shape, fused into the K u pass
        grad, vol, area = centre_gradients(_corners(self.jacobians_m))
        self.bv_grad = np.ascontiguousarray(grad.reshape(self.n_types, 24))
        self.bv_coeff = np.ascontiguousarray(coeff_m3_s(vol, area), dtype=float)

    def apply(self) -> np.ndarray:
        out = self.out_fn.x.array
        out[:] = 0.0
        none = self._none  # an empty velocity: no bulk-viscous term
        _element_forces(
            self.u_local, none, self.dofs3, self.types, self.kmat, self.bv_grad, self.bv_coeff,
            self._scratch, out, none,
        )  # fmt: skip
        self.out_vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        return self._out

    def apply_with_bulk_viscosity(self, v_local: np.ndarray) -> np.ndarray:
        # K u and the bulk-viscous force in the same pass over the cells
        out, fbv = self.out_fn.x.array, self.fbv_fn.x.array
        out[:] = 0.0
        fbv[:] = 0.0
        _element_forces(
            self.u_local, v_local, self.dofs3, self.types, self.kmat, self.bv_grad,
            self.bv_coeff, self._scratch, out, fbv,
        )  # fmt: skip
        self.out_vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        self._fbv_vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        return self._out

    def row_abs_sum_bound(self) -> np.ndarray:
        """sum_e sum_j |K^e_ij| >= sum_j |K_ij| (the triangle inequality over the elements)."""
        out = self.out_fn.x.array
        out[:] = 0.0
        _element_abs_rowsum(self.dofs3, self.types, np.abs(self.kmat), out)
        self.out_vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        return self._out.copy()

    def traffic_bytes(self, bulk_viscosity: bool = False) -> float:
        """Per cell 8 x 4 B node indices and a 4 B shape index; the 24 gathers of u and the 24
        updates of K u hit the cache except the first touch of each dof (u read, K u zeroed,
        read and written); the element matrices once. With the bulk viscosity, in the same
        pass: v read, f_bv zeroed, read and written, once per dof."""
        n_local = self.out_fn.x.array.size
        traffic = 36.0 * self.types.size + 4 * 8.0 * n_local + self.kmat.nbytes
        return traffic + (4 * 8.0 * n_local if bulk_viscosity else 0.0)

    def stored_bytes(self) -> float:
        return 36.0 * self.types.size + 8.0 * 24 * 24 * self.n_types


@numba.njit(cache=True, fastmath={"contract"})
def _element_forces(
    u, v, dofs3, types, kmat, bv_grad, bv_coeff, scratch, out, fbv
):  # pragma: no cover - numba
    """out += sum_e A_e^T K_t A_e u, t = types[e]; and, if ``v`` is not empty,
    fbv += sum_e c_t (b_t . A_e v) A_e^T b_t (the bulk-viscous force).

    Per cell: gather 24 displacements, 24 column updates f += K[:, j] u_j (K symmetric: row j
    of the stored matrix is column j) into 24 scalar accumulators that stay in registers,
    store them to 24 consecutive scratch entries (which lets LLVM's SLP vectoriser pack the
    accumulators in SIMD registers), scatter. No sum is reordered; ``contract`` only fuses
    a * b + c into one rounding. Written out because numba has no register arrays: it is about
    2.5 times faster than the same loop into a scratch array (docs/operator.md).
    """
    ue = scratch[:24]
    fe = scratch[24:]
    with_bv = v.size > 0
    for e in range(dofs3.shape[0]):
        t = types[e]
        for a in range(8):
            b = dofs3[e, a]
            ue[3 * a], ue[3 * a + 1], ue[3 * a + 2] = u[b], u[b + 1], u[b + 2]
        f0 = f1 = f2 = f3 = f4 = f5 = f6 = f7 = 0.0
        f8 = f9 = f10 = f11 = f12 = f13 = f14 = f15 = 0.0
        f16 = f17 = f18 = f19 = f20 = f21 = f22 = f23 = 0.0
        for j in range(24):
            uj = ue[j]
            k = kmat[t, j]
            f0 += k[0] * uj
            f1 += k[1] * uj
            f2 += k[2] * uj
            f3 += k[3] * uj
            f4 += k[4] * uj
            f5 += k[5] * uj
            f6 += k[6] * uj
            f7 += k[7] * uj
            f8 += k[8] * uj
            f9 += k[9] * uj
            f10 += k[10] * uj
            f11 += k[11] * uj
            f12 += k[12] * uj
            f13 += k[13] * uj
            f14 += k[14] * uj
            f15 += k[15] * uj
            f16 += k[16] * uj
            f17 += k[17] * uj
            f18 += k[18] * uj
            f19 += k[19] * uj
            f20 += k[20] * uj
            f21 += k[21] * uj
            f22 += k[22] * uj
            f23 += k[23] * uj
        fe[0], fe[1], fe[2] = f0, f1, f2
        fe[3], fe[4], fe[5] = f3, f4, f5
        fe[6], fe[7], fe[8] = f6, f7, f8
        fe[9], fe[10], fe[11] = f9, f10, f11
        fe[12], fe[13], fe[14] = f12, f13, f14
        fe[15], fe[16], fe[17] = f15, f16, f17
        fe[18], fe[19], fe[20] = f18, f19, f20
        fe[21], fe[22], fe[23] = f21, f22, f23
        for a in range(8):
            b = dofs3[e, a]
            out[b] += fe[3 * a]
            out[b + 1] += fe[3 * a + 1]
            out[b + 2] += fe[3 * a + 2]
        if with_bv:
            g = bv_grad[t]
            dx = dy = dz = 0.0  # three partial sums: three short dependency chains
            for a in range(8):
                b = dofs3[e, a]
                dx += g[3 * a] * v[b]
                dy += g[3 * a + 1] * v[b + 1]
                dz += g[3 * a + 2] * v[b + 2]
            div = bv_coeff[t] * ((dx + dy) + dz)
            for a in range(8):
                b = dofs3[e, a]
                fbv[b] += div * g[3 * a]
                fbv[b + 1] += div * g[3 * a + 1]
                fbv[b + 2] += div * g[3 * a + 2]


@numba.njit(cache=True)
def _bulk_viscous_force(v, cell_dofs, grad, coeff, out):  # pragma: no cover - numba
    """out += sum_e coeff_e (b_e . v_e) b_e, b_e the divergence row at the element centre."""
    for e in range(cell_dofs.shape[0]):
        div = 0.0
        for a in range(8):
            node = cell_dofs[e, a]
            for i in range(3):
                div += grad[e, a, i] * v[3 * node + i]
        div *= coeff[e]
        for a in range(8):
            node = cell_dofs[e, a]
            for i in range(3):
                out[3 * node + i] += div * grad[e, a, i]


@numba.njit(cache=True)
def _element_abs_rowsum(dofs3, types, kabs, out):  # pragma: no cover - numba
    for e in range(dofs3.shape[0]):
        t = types[e]
        for a in range(8):
            b = dofs3[e, a]
            for c in range(3):
                s = 0.0
                for j in range(24):
                    s += kabs[t, 3 * a + c, j]
                out[b + c] += s


def make_operator(
    name: str, u_fn, mu: float, kappa: float, volumetric_integration: str = "reduced"
) -> StiffnessOperator:
    """The operator called ``name`` (one of :data:`OPERATORS`), bound to displacement ``u_fn``."""
    if name == "assembled":
        return AssembledOperator(u_fn, mu, kappa, volumetric_integration)
    if name == "structured":
        return StructuredOperator(u_fn, mu, kappa, volumetric_integration)
    raise ValueError(f"operator must be one of {', '.join(map(repr, OPERATORS))}, got {name!r}")
