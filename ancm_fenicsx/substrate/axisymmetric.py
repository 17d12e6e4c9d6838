"""The substrate as an axisymmetric solid: the same physics in (r, z), in seconds.

For a normal impact the load p(r, t) and the block's response are axisymmetric but for the
block's square outline. ``[substrate] geometry = "axisymmetric"`` replaces the block by a
cylinder of the same height and discretises the (r, z) section (:mod:`meshes.axisymmetric`)
with Q1 quadrilaterals on the 3D block's lines. The cylinder's radius
(``[substrate] axisymmetric_radius``, :func:`cylinder_radius_m`) is by default that of the
same cross-section area, sqrt(L W / pi) = 8.46 mm for the paper's 15 mm block: the same mass
and the same absorbing bottom area (its side is 11 % shorter than the square's perimeter,
2 sqrt(pi) L against 4 L). It matters for the slow part of the response:
case 1 at 125 um against the 3D block, the 0.1 ms-averaged probe histories at r = 0.5-2 mm
differ by 1.4-1.8 % (L2, 3 ms) with the equal-area cylinder and by 5.3-7.4 % with the
inscribed one (radius L / 2; the circumscribed one: 7.1-10.4 %), the difference nearly the
same at every radius: the block's overall settlement on its dashpots (docs/axisymmetric.md).

Weak form (torsionless axisymmetry, displacement (u_r, u_z)): with the 3 x 3 strain

    eps = [[du_r/dr, 0, g], [0, u_r / r, 0], [g, 0, du_z/dz]],   g = (du_r/dz + du_z/dr) / 2,
    div u = du_r/dr + u_r / r + du_z/dz,

the stiffness is the 3D block's selective reduced integration in these coordinates,

    a(u, w) = 2 pi int [2 mu dev(eps(u)) : dev(eps(w)) r]_(2 x 2 Gauss)
            + 2 pi int [kappa div u div w r]_(centre point)  dr dz,

the lumped mass the row sums of 2 pi int rho u . w r dr dz (2 x 2 Gauss), the dashpots the
Lysmer-Kuhlemeyer tractions on the side r = R and the bottom weighted by 2 pi r, the bulk
viscosity b1 rho c_p L_e 2 pi int [div v div w r]_(centre) with L_e the cell's shorter side
(the 3D block's V_e / A_max for a box) and the load 2 pi int p(r, t) w_z r dr on the face.
Every integral carries its 2 pi, so forces and energies are the full body's. On the axis
u_r = 0 (the only condition there; no quadrature point lies on it). The time loop, the stable
step, the energy balance and the checkpoints are
:class:`~ancm_fenicsx.substrate.solver.ExplicitSolver`'s.

The loads of t and r run on it (``ancm``, ``ancm-rw``), and the coupled axisymmetric SPH
droplet (``sph``, :class:`~ancm_fenicsx.models.sph_axisymmetric.AxisymmetricSPHCoupler`) through
the face's gather and scatter in cylindrical components; the geometry-aware load needs the
3D face.
"""

from __future__ import annotations

import math

import dolfinx.fem
import dolfinx.fem.petsc
import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from ancm_fenicsx import compat
from ancm_fenicsx.substrate.face import FaceNodes
from ancm_fenicsx.substrate.operator import AssembledOperator
from ancm_fenicsx.substrate.solver import ExplicitSolver, _assemble_diagonal
from meshes.axisymmetric import build_axisymmetric_mesh
from meshes.substrate import FACET_TAGS

__all__ = [
    "AxisymmetricFace",
    "AxisymmetricOperator",
    "AxisymmetricSolver",
    "axisymmetric_elasticity_form",
    "axisymmetric_strain",
    "cylinder_radius_m",
    "mean_dilatation",
]

TWO_PI = 2.0 * math.pi


def axisymmetric_strain(q, r):
    """The 3 x 3 small strain of an (r, z) displacement ``q`` at radius ``r`` (UFL), ordered
    (r, theta, z)."""
    g = ufl.grad(q)
    shear = 0.5 * (g[0, 1] + g[1, 0])
    return ufl.as_matrix([[g[0, 0], 0.0, shear], [0.0, q[0] / r, 0.0], [shear, 0.0, g[1, 1]]])


def _divergence(q, r):
    return q[0].dx(0) + q[0] / r + q[1].dx(1)


def axisymmetric_elasticity_form(V, mu: float, kappa: float, volumetric_integration: str):
    """The UFL part of a(u, w): the deviatoric energy with 2 x 2 Gauss points, plus the
    volumetric energy with 2 x 2 points for ``"full"`` (locks); for ``"reduced"`` the
    volumetric part is the mean-dilatation matrix of :class:`AxisymmetricOperator`."""
    u, w = ufl.TrialFunction(V), ufl.TestFunction(V)
    r = ufl.SpatialCoordinate(V.mesh)[0]
    dx2 = ufl.dx(metadata={"quadrature_degree": 2})
    eye = ufl.Identity(3)

    def dev(q):
        e = axisymmetric_strain(q, r)
        return e - ufl.tr(e) / 3.0 * eye

    a = 2.0 * mu * ufl.inner(dev(u), dev(w)) * r * dx2
    if volumetric_integration == "full":
        a += kappa * _divergence(u, r) * _divergence(w, r) * r * dx2
    return TWO_PI * a


def mean_dilatation(V):
    """The cells' r-weighted mean dilatation as matrices (collective).

    Returns:
        ``G`` (cells x dofs), G_eb = int_e div(N_b) r dr dz, so that theta_e = (G u)_e / m_e is
        cell e's mean of div u weighted by r, and ``m`` (owned cells), m_e = int_e r dr dz
        (its volume / 2 pi). Both with 2 x 2 Gauss points (exact for Q1 times r).
    """
    mesh = V.mesh
    Q = compat.scalar_space(mesh, "DG", 0)
    q, u = ufl.TestFunction(Q), ufl.TrialFunction(V)
    r = ufl.SpatialCoordinate(mesh)[0]
    dx2 = ufl.dx(metadata={"quadrature_degree": 2})
    G = dolfinx.fem.petsc.assemble_matrix(dolfinx.fem.form(_divergence(u, r) * q * r * dx2))
    G.assemble()
    m = dolfinx.fem.petsc.assemble_vector(dolfinx.fem.form(q * r * dx2))
    m.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
    return G, m


def _weighted_gram(G, m, weight: np.ndarray | None = None):
    """G^T diag(weight / m) G (weight 1 when None): a cell-local matrix on the dofs."""
    scale = G.createVecLeft()
    scale.array[:] = (1.0 if weight is None else weight) / m.array[: scale.array.size]
    DG = G.copy()
    DG.diagonalScale(L=scale)
    return G.transposeMatMult(DG)


class AxisymmetricOperator(AssembledOperator):
    """K of the module docstring as a PETSc matrix (a few thousand dofs at the paper's element
    size); the bulk viscosity as a second matrix B, f_bv = B v.

    The volumetric part of ``"reduced"`` is the mean-dilatation (B-bar) form
    2 pi kappa sum_e theta_e(u) theta_e(w) m_e, theta_e the r-weighted cell mean of div u
    (:func:`mean_dilatation`). On the 3D block's boxes that is the centre-point rule; in
    (r, z) the centre point would not be the mean (du_z/dz r is quadratic in r within a cell),
    and the uniform-stress patch test would fail by 4 % near the axis (measured).
    """

    name = "axisymmetric"
    elasticity_form = staticmethod(axisymmetric_elasticity_form)

    def __init__(self, u_fn, mu: float, kappa: float, volumetric_integration: str = "reduced"):
        super().__init__(u_fn, mu, kappa, volumetric_integration)
        self._G, self._m_cells = mean_dilatation(u_fn.function_space)
        if volumetric_integration == "reduced":
            structure = PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN
            self.K.axpy(TWO_PI * kappa, _weighted_gram(self._G, self._m_cells), structure)
        self.B = None

    def set_bulk_viscosity(self, factor_Pa_s: float) -> None:
        """B = 2 pi factor sum_e L_e theta_e(v) theta_e(w) m_e, ``factor = b1 rho c_p``
        [Pa s / m], L_e each cell's shorter side (the 3D block's V_e / A_max of a box). Without
        bulk viscosity (``factor = 0``) there is no B and :meth:`apply_with_bulk_viscosity` is
        not called."""
        self.B = None
        if factor_Pa_s == 0.0:
            return
        mesh = self.fbv_fn.function_space.mesh
        nodes = compat.cell_geometry_nodes(mesh)[: self._n_cells]
        x = mesh.geometry.x[nodes][:, :, :2]
        shorter_side = (x.max(axis=1) - x.min(axis=1)).min(axis=1)
        self.B = _weighted_gram(self._G, self._m_cells, TWO_PI * factor_Pa_s * shorter_side)
        self._v_in = self.B.createVecRight()
        self._v_in_array = self._v_in.array
        self._n_owned = self._v_in_array.size

    def apply_with_bulk_viscosity(self, v_local: np.ndarray) -> np.ndarray:
        self.apply()
        self._v_in_array[:] = v_local[: self._n_owned]
        self.B.mult(self._v_in, self._fbv_vec)
        return self._out

    def traffic_bytes(self, bulk_viscosity: bool = False) -> float:
        """CSR products (K, and B with the bulk viscosity): 12 B a non-zero, x and y once."""
        rows = self._out.size
        traffic = 12.0 * self.nonzeros() + 20.0 * rows
        if bulk_viscosity and self.B is not None:
            b_nz = float(self.B.getInfo(PETSc.Mat.InfoType.LOCAL)["nz_used"])
            traffic += 12.0 * b_nz + 28.0 * rows
        return traffic


class AxisymmetricFace(FaceNodes):
    """The impact face z = 0 of the (r, z) section as this rank sees it: what the loads of
    r and t read (:class:`~ancm_fenicsx.substrate.face.FaceQuadrature`, ``z_dof_mask``) and
    what a coupled droplet exchanges (:meth:`gather`, :meth:`scatter`: the interface of the 3D
    :class:`~ancm_fenicsx.substrate.face.ImpactFace`, in cylindrical components
    (r, theta, z) with theta's zero: the response is torsionless).

    Attributes:
        owned_nodes: the owned nodes on z = 0 (local indices), shape (n,).
        owned_xy_m: their (r, 0) [m], shape (n, 2) (the face's ray y = 0).
        owned_dofs: the (u_r, u_z) dofs of the owned face nodes, shape (n, 2).
        segments: the two nodes (local, incl. ghosts; increasing r) of every impact edge of a
            cell this rank owns, shape (n_seg, 2); ``segment_r_m`` their radii.
        z_dof_mask: 1.0 on the z-dofs of the owned face nodes, 0 elsewhere (owned dofs).
    """

    def __init__(self, V, facet_tags, tag: int = FACET_TAGS["impact"]):
        coords = self._set_owned_nodes(V)
        self.owned_xy_m = np.column_stack(
            [coords[self.owned_nodes, 0], np.zeros(self.owned_nodes.size)]
        )
        self.segments, self.segment_r_m = self._segments(coords, facet_tags, tag)

    def gather(self, u_owned: np.ndarray, v_owned: np.ndarray, out: np.ndarray) -> None:
        """(u, v) of the owned face nodes into ``out`` (n, 6) [m, m/s] as (r, theta, z)
        components (theta's zero): (u_r, 0, u_z, v_r, 0, v_z)."""
        out[:, 1] = out[:, 4] = 0.0
        for c, col in ((0, 0), (1, 2)):
            out[:, col] = u_owned[self.owned_dofs[:, c]]
            out[:, 3 + col] = v_owned[self.owned_dofs[:, c]]

    def scatter(self, rows_N: np.ndarray, out_owned: np.ndarray) -> None:
        """Whole-ring forces per owned face node (n, 3) [N] as (F_r, F_theta, F_z) into an
        owned-dof vector (F_theta, zero for a torsionless load, is not read; other entries
        kept)."""
        out_owned[self.owned_dofs[:, 0]] = rows_N[:, 0]
        out_owned[self.owned_dofs[:, 1]] = rows_N[:, 2]

    def _segments(self, coords, facet_tags, tag):
        nodes = [
            on_face[np.argsort(coords[on_face, 0])]
            for on_face in self._impact_facet_nodes(coords, facet_tags, tag)
        ]
        segments = np.asarray(nodes, dtype=np.int64).reshape(-1, 2)
        return segments, np.ascontiguousarray(coords[segments, 0]).reshape(-1, 2)

    def quadrature_rule(self, degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """n Gauss-Legendre points per impact edge (n = (degree + 2) // 2, as on the 3D face).

        Returns:
            The points' (r, 0) [m] (n_q, 2), the z-dofs of each point's edge (n_q, 2) and the
            weights N_a(xi_q) 2 pi r_q (r_1 - r_0) w_q [m^2] (n_q, 2).
        """
        xg, wg = np.polynomial.legendre.leggauss((degree + 2) // 2)
        xi, wq = 0.5 * (xg + 1.0), 0.5 * wg
        shape = np.column_stack([1.0 - xi, xi])  # (n, 2)
        r0, r1 = self.segment_r_m[:, :1], self.segment_r_m[:, 1:]
        rq = r0 + (r1 - r0) * xi[None, :]  # (n_seg, n)
        jw = TWO_PI * rq * (r1 - r0) * wq[None, :]
        weights = (shape[None, :, :] * jw[:, :, None]).reshape(-1, 2)
        dofs = np.repeat(2 * self.segments + 1, xi.size, axis=0)
        points = np.column_stack([rq.ravel(), np.zeros(rq.size)])
        return points, dofs, weights


def cylinder_radius_m(substrate) -> float:
    """The radius of a case's axisymmetric cylinder [m] (``[substrate] axisymmetric_radius``):
    ``"equal-area"`` sqrt(L W / pi), the block's cross-section (hence its mass and its bottom
    dashpot area), or ``"inscribed"`` min(L, W) / 2."""
    if substrate.axisymmetric_radius == "inscribed":
        return 0.5 * min(substrate.length_m, substrate.width_m)
    return math.sqrt(substrate.length_m * substrate.width_m / math.pi)


class AxisymmetricSolver(ExplicitSolver):
    """:class:`~ancm_fenicsx.substrate.solver.ExplicitSolver` on the (r, z) section (see the module
    docstring); constructed, stepped and checkpointed the same way."""

    geometry = "axisymmetric"
    relative_cost = 0.01  # case 1: 1.1 s against 105 s for the full block (2 ranks)
    section_components = (0, 1)  # (u_r, u_z) = (u_y, u_z) on the ray x = 0, y >= 0

    def _discretise(self) -> None:
        V, mat, options = self.V, self.material, self.options
        mu, kappa = mat.shear_modulus_Pa, mat.bulk_modulus_Pa
        self.op = AxisymmetricOperator(self.u_fn, mu, kappa, options.volumetric_integration)
        b1 = options.bulk_viscosity
        self.op.set_bulk_viscosity(b1 * mat.density_kg_m3 * mat.p_wave_speed_m_s)
        w = ufl.TestFunction(V)
        r = ufl.SpatialCoordinate(V.mesh)[0]
        ones = dolfinx.fem.Constant(V.mesh, PETSc.ScalarType((1.0, 1.0)))
        dx2 = ufl.dx(metadata={"quadrature_degree": 2})
        self.m = _assemble_diagonal(TWO_PI * mat.density_kg_m3 * ufl.inner(ones, w) * r * dx2)
        self.c = self._dashpots(w, r)
        self.free = self._free_dofs()
        self.face = AxisymmetricFace(V, self.facet_tags)

    def _dashpots(self, w, r) -> np.ndarray:
        """Lumped rho (c_p n_i^2 + c_s (1 - n_i^2)) 2 pi r on the absorbing side and bottom."""
        options, mat = self.options, self.material
        tags = [FACET_TAGS["side"]] if options.boundary_sides == "absorbing" else []
        tags += [FACET_TAGS["bottom"]] if options.boundary_bottom == "absorbing" else []
        if not tags:
            return np.zeros(self.n_own)
        n = ufl.FacetNormal(self.mesh)
        rho, cp, cs = mat.density_kg_m3, mat.p_wave_speed_m_s, mat.s_wave_speed_m_s
        diag = ufl.as_vector([rho * (cp * n[i] ** 2 + cs * (1 - n[i] ** 2)) for i in range(2)])
        ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.facet_tags)
        return _assemble_diagonal(TWO_PI * ufl.inner(diag, w) * r * ds(tuple(tags)))

    def _free_dofs(self) -> np.ndarray:
        """0.0 on u_r of the axis and on the fixed side or bottom, else 1.0 (owned dofs)."""
        coords = self.V.tabulate_dof_coordinates()[: self.n_own // 2]
        r, z = coords[:, 0], coords[:, 1]
        r_max = self.comm.allreduce(r.max(initial=0.0), MPI.MAX)
        z_max = self.comm.allreduce(z.max(initial=0.0), MPI.MAX)
        tol = 1e-9 * max(r_max, z_max)
        fixed = np.zeros((coords.shape[0], 2), dtype=bool)
        fixed[r < tol, 0] = True
        if self.options.boundary_sides == "fixed":
            fixed[np.abs(r - r_max) < tol, :] = True
        if self.options.boundary_bottom == "fixed":
            fixed[np.abs(z - z_max) < tol, :] = True
        return (~fixed).ravel().astype(float)

    @staticmethod
    def build_mesh(case, comm):
        """``(mesh, facet_tags, info)`` of the case's cylinder (:mod:`meshes.axisymmetric`)."""
        return build_axisymmetric_mesh(
            comm,
            cylinder_radius_m(case.substrate),
            case.substrate.height_m,
            case.substrate.h_top_m,
            case.substrate.h_bottom_m,
            grading_start_m=case.substrate.grading_start_m,
            grading_ratio=case.substrate.grading_ratio,
            h_side_m=case.substrate.h_side_m,
        )

    @property
    def section_half(self) -> bool:
        return True

    @staticmethod
    def section_points_m(y_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
        """Section points (y >= 0, z) of the plane x = 0 are the points (r = y, z)."""
        return np.column_stack([y_m, z_m, np.zeros(y_m.size)])

    def von_mises(self, u):
        """sqrt(3/2 s : s), s = 2 mu dev(eps(u)) with the axisymmetric strain (UFL)."""
        r = ufl.SpatialCoordinate(self.mesh)[0]
        e = axisymmetric_strain(u, r)
        s = 2.0 * self.material.shear_modulus_Pa * (e - ufl.tr(e) / 3.0 * ufl.Identity(3))
        return ufl.sqrt(1.5 * ufl.inner(s, s))
