"""Explicit (central-difference) small-strain linear elastodynamics on the substrate.

Semi-discrete equations, Q1 hexahedra, lumped mass M, dashpot diagonal C, stiffness K:

    M a + C v + K u = f(t).

Stiffness. Selective reduced integration (Hughes 1980): the deviatoric energy
2 mu dev(eps(u)) : dev(eps(w)) is integrated with 2 x 2 x 2 Gauss points, the volumetric energy
kappa div(u) div(w) with the single centre point. The volumetric constraint then acts once per
element instead of eight times, which removes volumetric locking as nu -> 0.5 (it is the B-bar
method for trilinear hexahedra); the fully integrated deviatoric part leaves no hourglass modes.

Mass. Row-sum lumping of the consistent mass (exact for Q1: every row sum is positive).

Absorbing boundaries. Lysmer-Kuhlemeyer dashpots, t = -rho (c_p (v.n) n + c_s (v - (v.n) n)),
standing in for the paper's infinite elements; on the axis-aligned faces of the block their
row-sum lumped matrix is diagonal.

Bulk viscosity (optional, ``bulk_viscosity = b1 > 0``). The linear bulk viscosity of explicit
codes (von Neumann & Richtmyer; ABAQUS/Explicit's default b1 = 0.06, the solver the paper used):
a pressure p_bv = b1 rho c_p L_e div(v) per element, L_e = V_e / (largest face area), integrated
at the element centre. It damps the highest (dilatational) element modes - the ringing that the
moving edge of the pressure excites at the top of the spectrum - and leaves the physical
frequencies (a damping ratio of b1 omega / omega_max) practically untouched. It is applied
element by element with the lagged velocity v_{n-1/2}; the stable step becomes
(2 / omega_max) (sqrt(1 + xi^2) - xi) with xi = b1 (ABAQUS Theory Manual, "stability limit").

Time stepping. Leapfrog with the dashpots taken implicitly (the lumped diagonal makes it free):

    (M + dt/2 C) v_{n+1/2} = (M - dt/2 C) v_{n-1/2} + dt (f_n - K u_n - B v_{n-1/2}),
    u_{n+1} = u_n + dt v_{n+1/2}.

The damping term is unconditionally stable this way, so the stable step is that of the
undamped system, dt <= 2 / omega_max with omega_max^2 the largest eigenvalue of M^-1 K,
estimated by power iteration and bounded above by Gershgorin's theorem.

Energies. With E_kin,n = 1/2 v_{n-1/2} . M v_{n+1/2} (time-centred), E_strain,n = 1/2 u_n . K u_n,
the external work W_n = sum_k f_k . (u_{k+1} - u_{k-1}) / 2 and the dashpot work
D_n = sum_k dt v_k . C v_k (v_k the mean of the two half-step velocities) and the bulk-viscous
work B_n = sum_k dt v_k . B v_{k-1/2}, each closed with the half step up to t_n, the scheme
satisfies E_kin + E_strain + D + B = W exactly (to round-off), so the
energy balance error the package reports measures implementation and round-off errors only.

Sign convention: z points into the substrate; the load pushes along +z; a positive u_z is a
depression.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import dolfinx.fem
import dolfinx.fem.petsc
import numba
import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from . import compat
from .load import PressureLoad
from .operator import OPERATORS, centre_gradients, make_operator
from .substrate import ElasticMaterial

__all__ = [
    "ExplicitSolver",
    "FaceQuadrature",
    "StableStep",
    "StepDiagnostics",
    "TimeStepError",
    "face_gauss_rule",
    "impact_faces",
]

#: Facet tags (see ``meshes.substrate.FACET_TAGS``).
IMPACT, BOTTOM, SIDE, SYM_X, SYM_Y = 1, 2, 3, 4, 5


class TimeStepError(ValueError):
    """A time step above the stable limit was asked for."""


@dataclass(frozen=True)
class StableStep:
    """The stable time step and how it was found [s]."""

    h_min_m: float
    courant_s: float  # h_min / c_p
    power_s: float  # 2 / omega_max, omega_max from power iteration (converges from below)
    gershgorin_s: float  # 2 / omega_bound, omega_bound from Gershgorin (a rigorous lower step)
    power_iterations: int
    damping_ratio: float = 0.0  # xi of the highest mode from the bulk viscosity

    @property
    def limit_s(self) -> float:
        """The step the solver accepts at most: 0.98 (2/omega_max) (sqrt(1 + xi^2) - xi)."""
        xi = self.damping_ratio
        return 0.98 * self.power_s * (math.sqrt(1.0 + xi * xi) - xi)


@dataclass
class StepDiagnostics:
    """Global (all ranks, full body for the quarter model) quantities at t_n."""

    time_s: float = 0.0
    kinetic_J: float = 0.0
    strain_J: float = 0.0
    external_work_J: float = 0.0
    absorbed_J: float = 0.0
    viscous_J: float = 0.0
    force_applied_N: float = 0.0
    force_surface_N: float = 0.0
    stop_requested: bool = False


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


def impact_faces(V, facet_tags, tag: int = IMPACT) -> tuple[np.ndarray, np.ndarray]:
    """The impact-face quadrilaterals of the cells this rank owns.

    Returns:
        Their four nodes (local dof-block indices, counter-clockwise seen from +z), shape
        (n_faces, 4), and the nodes' (x, y) [m], shape (n_faces, 4, 2).
    """
    mesh = V.mesh
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    f2c = mesh.topology.connectivity(tdim - 1, tdim)
    n_owned_cells = mesh.topology.index_map(tdim).size_local
    coords = V.tabulate_dof_coordinates()
    facets = facet_tags.indices[facet_tags.values == tag]
    z_tol = 1e-12 + 1e-9 * float(np.abs(coords[:, 2]).max(initial=0.0))
    nodes, xys = [], []
    for facet in facets:
        cell = f2c.links(facet)[0]
        if cell >= n_owned_cells:
            continue
        cell_nodes = V.dofmap.cell_dofs(cell)
        on_face = cell_nodes[np.abs(coords[cell_nodes, 2]) < z_tol]
        if on_face.size != 4:
            raise RuntimeError("an impact facet does not have 4 nodes on z = 0")
        xy = coords[on_face, :2]
        centre = xy.mean(axis=0)
        order = np.argsort(np.arctan2(xy[:, 1] - centre[1], xy[:, 0] - centre[0]))
        nodes.append(on_face[order])
        xys.append(xy[order])
    if not nodes:
        return np.zeros((0, 4), dtype=np.int64), np.zeros((0, 4, 2))
    return np.asarray(nodes, dtype=np.int64), np.asarray(xys, dtype=float)


class FaceQuadrature:
    """Gauss points on the impact face and the operator that turns pressures there into forces.

    For every impact-face quadrilateral of a cell owned by this rank, ``n x n`` Gauss-Legendre
    points (n = (degree + 2) // 2, the rule basix uses for that degree) are mapped by the face's
    bilinear map. The nodal force of a pressure p_q at the points is
    f_a = sum_q N_a(xi_q) |J_q| w_q p_q on the z-dofs of the face's four nodes: the same vector
    dolfinx assembles from ``p e_z . w ds`` at that quadrature degree (a test checks this).
    """

    def __init__(self, V, facet_tags, degree: int, tag: int = IMPACT):
        shape, d_xi, d_eta, wq = face_gauss_rule(degree)
        faces, face_xy = impact_faces(V, facet_tags, tag)
        points, dofs, weights = [], [], []
        for on_face, xy in zip(faces, face_xy, strict=True):
            x = shape @ xy
            jx, jy = d_xi @ xy, d_eta @ xy
            det = np.abs(jx[:, 0] * jy[:, 1] - jx[:, 1] * jy[:, 0])
            points.append(x)
            dofs.append(np.repeat(on_face[None, :] * 3 + 2, len(wq), axis=0))
            weights.append(shape * (det * wq)[:, None])
        if points:
            self.points_xy = np.ascontiguousarray(np.concatenate(points))
            self.dofs = np.ascontiguousarray(np.concatenate(dofs), dtype=np.int64)
            self.weights = np.ascontiguousarray(np.concatenate(weights))
        else:
            self.points_xy = np.zeros((0, 2))
            self.dofs = np.zeros((0, 4), dtype=np.int64)
            self.weights = np.zeros((0, 4))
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
        for a in range(4):
            out[dofs[q, a]] += weights[q, a] * p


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
def _leapfrog_update(
    f, ku, fbv, a_minus, a_plus_inv, m, c, top_z, dt, v_old, v_new, u, loc
):  # pragma: no cover - numba
    """One pass over the owned dofs: v_{n+1/2}, u_{n+1} and the sums the diagnostics need.

    v_new = (a_minus v_old + dt (f - K u - f_bv)) a_plus_inv, then u += dt v_new; loc[0:12]
    receives 1/2 v_old.M v_new, 1/2 u.K u (u before the update), f.v_old, f.v_new,
    v_old.C v_old, v_old.C v_new, v_new.C v_new, the impact-direction sums of f and K u on the
    face, a slot left for the stop flag, f_bv.v_old and f_bv.v_new.
    """
    s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = s10 = s11 = 0.0
    for i in range(f.size):
        vo = v_old[i]
        vn = (a_minus[i] * vo + dt * ((f[i] - ku[i]) - fbv[i])) * a_plus_inv[i]
        v_new[i] = vn
        s0 += m[i] * vo * vn
        s1 += u[i] * ku[i]
        s2 += f[i] * vo
        s3 += f[i] * vn
        cvo = c[i] * vo
        s4 += cvo * vo
        s5 += cvo * vn
        s6 += c[i] * vn * vn
        s7 += f[i] * top_z[i]
        s8 += ku[i] * top_z[i]
        s10 += fbv[i] * vo
        s11 += fbv[i] * vn
        u[i] += dt * vn
    loc[0], loc[1], loc[2], loc[3] = 0.5 * s0, 0.5 * s1, s2, s3
    loc[4], loc[5], loc[6], loc[7], loc[8] = s4, s5, s6, s7, s8
    loc[10], loc[11] = s10, s11


@numba.njit(cache=True)
def _probe_values(u, dofs, weights, out):  # pragma: no cover - numba
    for i in range(dofs.shape[0]):
        s = 0.0
        for j in range(dofs.shape[1]):
            if dofs[i, j] >= 0:
                s += weights[i, j] * u[dofs[i, j]]
        out[i] = s


class ExplicitSolver:
    """Central-difference elastodynamics of the substrate under a pressure load.

    Args:
        mesh, facet_tags: from :func:`meshes.substrate.build_substrate_mesh`.
        material: the solid.
        load: the impact pressure (any :class:`~ancm_fenicsx.load.PressureLoad`), or None.
        boundary_sides, boundary_bottom: ``"absorbing"`` (dashpots) or ``"fixed"`` (u = 0).
        quarter: the mesh is the quarter model (symmetry planes x = 0 and y = 0); forces and
            energies are then reported for the full body (x 4).
        volumetric_integration: ``"reduced"`` (selective reduced integration, default) or
            ``"full"`` (locks as nu -> 0.5; kept to demonstrate it).
        load_quadrature_degree: quadrature degree of the face traction.
        probe_points_m: (n, 3) points where u_z is recorded every step.
        bulk_viscosity: linear bulk-viscosity coefficient b1 (0 = none; ABAQUS uses 0.06).
        operator: how K u is computed: ``"structured"`` (element by element with one matrix per
            distinct cell shape; needs parallelepiped cells) or ``"assembled"`` (a PETSc
            matrix); both give the same K u to round-off (:mod:`ancm_fenicsx.operator`).
    """

    def __init__(
        self,
        mesh,
        facet_tags,
        material: ElasticMaterial,
        load: PressureLoad | None = None,
        *,
        boundary_sides: str = "absorbing",
        boundary_bottom: str = "absorbing",
        quarter: bool = False,
        volumetric_integration: str = "reduced",
        load_quadrature_degree: int = 4,
        probe_points_m: np.ndarray | None = None,
        bulk_viscosity: float = 0.0,
        operator: str = "structured",
    ):
        if operator not in OPERATORS:
            raise ValueError(f"operator must be one of {OPERATORS}, got {operator!r}")
        for name, value in (
            ("boundary_sides", boundary_sides),
            ("boundary_bottom", boundary_bottom),
        ):
            if value not in ("absorbing", "fixed"):
                raise ValueError(f"{name} must be 'absorbing' or 'fixed', got {value!r}")
        if volumetric_integration not in ("reduced", "full"):
            raise ValueError("volumetric_integration must be 'reduced' or 'full'")
        self.mesh, self.comm, self.facet_tags = mesh, mesh.comm, facet_tags
        self.material, self.load = material, load
        self.quarter = quarter
        self.symmetry_factor = 4.0 if quarter else 1.0
        V = self.V = compat.vector_space(mesh, "Lagrange", 1)
        imap = V.dofmap.index_map
        self.n_own = imap.size_local * 3
        self.n_dofs_global = imap.size_global * 3
        self.n_cells_global = mesh.topology.index_map(3).size_global
        mat = material
        mu, kappa, rho = mat.shear_modulus_Pa, mat.bulk_modulus_Pa, mat.density_kg_m3

        # ---- stiffness (selective reduced integration; assembled or structured, see
        # ancm_fenicsx.operator), lumped mass, dashpots
        w = ufl.TestFunction(V)
        dx_full = ufl.dx(metadata={"quadrature_degree": 2})
        self.u_fn = dolfinx.fem.Function(V, name="displacement")
        self.op = make_operator(operator, self.u_fn, mu, kappa, volumetric_integration)
        ones = dolfinx.fem.Constant(mesh, PETSc.ScalarType((1.0, 1.0, 1.0)))
        self.m = self._assemble_diag(rho * ufl.inner(ones, w) * dx_full)
        absorbing = [SIDE] if boundary_sides == "absorbing" else []
        absorbing += [BOTTOM] if boundary_bottom == "absorbing" else []
        if absorbing:
            n = ufl.FacetNormal(mesh)
            cp, cs = mat.p_wave_speed_m_s, mat.s_wave_speed_m_s
            diag = ufl.as_vector([rho * (cp * n[i] ** 2 + cs * (1 - n[i] ** 2)) for i in range(3)])
            ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags)
            self.c = self._assemble_diag(ufl.inner(diag, w) * ds(tuple(absorbing)))
        else:
            self.c = np.zeros(self.n_own)

        # ---- constrained dofs (fixed faces, symmetry planes), by node coordinates
        coords = V.tabulate_dof_coordinates()[: imap.size_local]
        x, y, z = coords[:, 0], coords[:, 1], coords[:, 2]
        xmax = self.comm.allreduce(np.abs(x).max(initial=0.0), MPI.MAX)
        ymax = self.comm.allreduce(np.abs(y).max(initial=0.0), MPI.MAX)
        zmax = self.comm.allreduce(z.max(initial=0.0), MPI.MAX)
        tol = 1e-9 * max(xmax, ymax, zmax)
        fixed = np.zeros((imap.size_local, 3), dtype=bool)
        if boundary_sides == "fixed":
            side = (np.abs(np.abs(x) - xmax) < tol) | (np.abs(np.abs(y) - ymax) < tol)
            fixed[side, :] = True
        if boundary_bottom == "fixed":
            fixed[np.abs(z - zmax) < tol, :] = True
        if quarter:
            fixed[np.abs(x) < tol, 0] = True
            fixed[np.abs(y) < tol, 1] = True
        self.free = (~fixed).ravel().astype(float)
        top = np.zeros((imap.size_local, 3))
        top[np.abs(z) < tol, 2] = 1.0
        self.top_z = top.ravel()
        self.h_min_m = self._smallest_edge(coords)

        # ---- linear bulk viscosity, element by element on the owned cells: fused into the
        # structured operator's pass over the cells, or a kernel of its own beside the assembled K
        if bulk_viscosity < 0:
            raise ValueError(f"bulk_viscosity must be >= 0, got {bulk_viscosity}")
        self.bulk_viscosity = float(bulk_viscosity)
        bv_factor = self.bulk_viscosity * rho * mat.p_wave_speed_m_s

        def bv_coefficient(vol, area):  # c_e = b1 rho c_p L_e V_e, L_e = V_e / A_max
            return bv_factor * (vol / area) * vol

        if self.op.name == "structured":
            self.op.set_bulk_viscosity(bv_coefficient)
            self.fbv_fn = self.op.fbv_fn  # the operator writes the force here
        else:
            n_cells = mesh.topology.index_map(3).size_local
            dofmap = V.dofmap
            self._cell_dofs = np.array(
                [dofmap.cell_dofs(c) for c in range(n_cells)], dtype=np.int64
            ).reshape(n_cells, 8)
            grad, vol, area = centre_gradients(V.tabulate_dof_coordinates()[self._cell_dofs])
            self._bv_grad = np.ascontiguousarray(grad)
            self._bv_coeff = bv_coefficient(vol, area)
            self.fbv_fn = dolfinx.fem.Function(V)
        self.fbv_vec = compat.petsc_vector(self.fbv_fn)
        self.f_bv = self.fbv_fn.x.array[: self.n_own]

        # ---- load on the impact face's quadrature points
        self.face = FaceQuadrature(V, facet_tags, load_quadrature_degree)
        self.f_fn = dolfinx.fem.Function(V)
        self.f_vec = compat.petsc_vector(self.f_fn)
        self.f_ext = self.f_fn.x.array[: self.n_own]

        # ---- state and work arrays (allocated once)
        self.u = self.u_fn.x.array[: self.n_own]
        self.Ku = self.op.apply()  # the operator's output buffer, rewritten by every apply
        # the two half-step velocities live in Functions (ghosts for the bulk viscosity) and
        # swap roles every step
        self._v_old_fn, self._v_new_fn = dolfinx.fem.Function(V), dolfinx.fem.Function(V)
        self.v_old = self._v_old_fn.x.array[: self.n_own]
        self.v_new = self._v_new_fn.x.array[: self.n_own]
        self.t_s = 0.0
        self.step_index = 0
        self.dt_s = math.nan
        self._w_ext_acc = 0.0
        self._w_abs_acc = 0.0
        self._w_bv_acc = 0.0

        # ---- probes (u_z at points), evaluated by the rank that owns each point
        pts = np.zeros((0, 3)) if probe_points_m is None else np.asarray(probe_points_m, float)
        self.probe_points_m = pts.reshape(-1, 3)
        self._setup_probes()
        self._send = np.zeros(12 + self.probe_points_m.shape[0])
        self._recv = np.zeros_like(self._send)
        self.probe_uz = np.zeros(self.probe_points_m.shape[0])
        self.diag = StepDiagnostics()
        self.stable = self._stable_step()

    # ------------------------------------------------------------------ set-up helpers
    def _assemble_diag(self, form) -> np.ndarray:
        vec = dolfinx.fem.petsc.assemble_vector(dolfinx.fem.form(form))
        vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        out = vec.array.copy()
        vec.destroy()
        return out

    def _smallest_edge(self, coords) -> float:
        geo = self.mesh.geometry.x
        cells = compat.cell_geometry_nodes(self.mesh)[: self.mesh.topology.index_map(3).size_local]
        xc = geo[cells]  # (n_cells, 8, 3)
        spans = xc.max(axis=1) - xc.min(axis=1)
        local = spans.min(initial=math.inf) if spans.size else math.inf
        return float(self.comm.allreduce(local, MPI.MIN))

    def _stable_step(self, max_iterations: int = 200, rtol: float = 1e-4) -> StableStep:
        """Largest eigenvalue of M^-1 K on the free dofs: power iteration and Gershgorin."""
        comm = self.comm
        imap = self.V.dofmap.index_map
        xyz = self.V.tabulate_dof_coordinates()[: imap.size_local]
        # a partition-independent pseudo-random start vector, a function of the coordinates
        scale = 1.0 / max(self.h_min_m, 1e-300)
        seed = (xyz[:, :, None] * scale * np.array([12.9898, 78.233, 37.719])[:, None]).sum(1)
        seed = seed + np.arange(3)[None, :] * 4.1414
        x = self.u_fn.x.array  # use the (zero) displacement as scratch, restored below
        x[: self.n_own] = (np.sin(seed.ravel()) * 43758.5453) % 1.0 - 0.5
        x[: self.n_own] *= self.free
        lam, lam_old, iterations = 0.0, -1.0, 0
        while iterations < max_iterations:
            iterations += 1
            self.u_fn.x.scatter_forward()
            self.op.apply()
            num = comm.allreduce(float(self.u @ self.Ku), MPI.SUM)
            den = comm.allreduce(float(self.u @ (self.m * self.u)), MPI.SUM)
            lam = num / den
            np.divide(self.Ku, self.m, out=self.u)
            self.u *= self.free
            norm = math.sqrt(comm.allreduce(float(self.u @ self.u), MPI.SUM))
            self.u /= norm
            if abs(lam - lam_old) < rtol * lam:
                break
            lam_old = lam
        x[:] = 0.0
        row_abs = self.op.row_abs_sum_bound()
        bound = comm.allreduce(float(np.max(row_abs / self.m * self.free, initial=0.0)), MPI.MAX)
        h = self.h_min_m
        return StableStep(
            h_min_m=h,
            courant_s=h / self.material.p_wave_speed_m_s,
            power_s=2.0 / math.sqrt(lam),
            gershgorin_s=2.0 / math.sqrt(bound),
            power_iterations=iterations,
            damping_ratio=self.bulk_viscosity,
        )

    def _setup_probes(self) -> None:
        comm, mesh, V = self.comm, self.mesh, self.V
        pts = self.probe_points_m
        n = pts.shape[0]
        n_owned_cells = mesh.topology.index_map(3).size_local
        tree = compat.bounding_box_tree(mesh, 3, np.arange(n_owned_cells, dtype=np.int32))
        found = compat.colliding_cells(mesh, tree, pts) if n else []
        claim = np.array([comm.rank if len(c) else comm.size for c in found], dtype=np.int64)
        owner = np.zeros(n, dtype=np.int64)
        comm.Allreduce(claim, owner, op=MPI.MIN)
        if n and np.any(owner == comm.size):
            bad = pts[owner == comm.size]
            raise ValueError(f"probe points outside the substrate: {bad.tolist()}")
        self.probe_dofs = np.full((n, 8), -1, dtype=np.int64)
        self.probe_weights = np.zeros((n, 8))
        scratch = dolfinx.fem.Function(V)
        for i in range(n):
            if owner[i] != comm.rank:
                continue
            cell = found[i][0]
            nodes = V.dofmap.cell_dofs(cell)
            for j, node in enumerate(nodes):
                scratch.x.array[:] = 0.0
                scratch.x.array[3 * node + 2] = 1.0
                self.probe_dofs[i, j] = 3 * node + 2
                self.probe_weights[i, j] = scratch.eval(pts[i : i + 1], [cell])[2]

    # ------------------------------------------------------------------ time stepping
    def check_time_step(self, dt_s: float) -> None:
        """Refuse a time step above the stable limit (raises :class:`TimeStepError`)."""
        limit = self.stable.limit_s
        if not dt_s > 0:
            raise TimeStepError(f"time step must be positive, got {dt_s!r} s")
        if dt_s > limit:
            raise TimeStepError(
                f"time step {dt_s:.4g} s is above the stable limit {limit:.4g} s "
                f"(2/omega_max = {self.stable.power_s:.4g} s with a 2 % margin; h_min/c_p = "
                f"{self.stable.courant_s:.4g} s for h_min = {self.h_min_m:.4g} m, "
                f"c_p = {self.material.p_wave_speed_m_s:.4g} m/s)"
            )

    def default_time_step(self, safety: float = 0.9) -> float:
        """``safety`` x the stable limit, rounded down to 3 significant digits [s]."""
        dt = safety * self.stable.limit_s
        exponent = math.floor(math.log10(dt)) - 2
        return math.floor(dt / 10.0**exponent) * 10.0**exponent

    def set_time_step(self, dt_s: float) -> None:
        """Fix the time step (checked against the stable limit) and its update coefficients."""
        self.check_time_step(dt_s)
        self.dt_s = dt_s
        half = 0.5 * dt_s * self.c
        self._a_minus = self.m - half
        self._a_plus_inv = self.free / (self.m + half)

    def set_initial_state(self, u0: np.ndarray | None = None, v0: np.ndarray | None = None):
        """Initial displacement and velocity on the owned dofs (default zero)."""
        self.u[:] = 0.0 if u0 is None else u0 * self.free
        self.v_old[:] = 0.0 if v0 is None else v0 * self.free
        self.u_fn.x.scatter_forward()
        self.t_s, self.step_index = 0.0, 0
        self._w_ext_acc = self._w_abs_acc = self._w_bv_acc = 0.0

    def _internal_forces(self, v_fn) -> None:
        """K u_n into ``self.Ku`` and, if ``v_fn`` is given, its bulk-viscous force into
        ``self.f_bv`` (owned entries complete on return)."""
        if v_fn is None:
            self.op.apply()
            return
        v_fn.x.scatter_forward()
        if self.op.name == "structured":
            self.op.apply_with_bulk_viscosity(v_fn.x.array)
            return
        self.op.apply()
        self.fbv_fn.x.array[:] = 0.0
        _bulk_viscous_force(
            v_fn.x.array, self._cell_dofs, self._bv_grad, self._bv_coeff, self.fbv_fn.x.array
        )
        self.fbv_vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)

    def step(self, extra_force: np.ndarray | None = None, stop: bool = False) -> StepDiagnostics:
        """Advance from t_n to t_{n+1}; return the diagnostics at t_n (before the update).

        Args:
            extra_force: nodal forces [N] on the owned dofs added to the load (e.g. contact).
            stop: this rank wants to stop (Ctrl-C, SIGTERM); reduced over ranks with the
                diagnostics so that every rank stops at the same step.
        """
        dt = self.dt_s
        # external force at t_n: face quadrature of the load, ghost contributions to owners
        f_all = self.f_fn.x.array
        f_all[:] = 0.0
        if self.load is not None:
            self.face.add_forces(self.load, self.t_s, f_all)
        self.f_vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        f = self.f_ext
        if extra_force is not None:
            f += extra_force
        # internal force and bulk-viscous force (lagged velocity v_{n-1/2})
        self._internal_forces(self._v_old_fn if self.bulk_viscosity > 0 else None)
        # u_z at the probes at t_n, then one pass: the velocity and displacement updates and
        # the diagnostics at t_n (owned dofs), reduced over ranks in one collective below
        loc = self._send
        _probe_values(self.u_fn.x.array, self.probe_dofs, self.probe_weights, loc[12:])
        _leapfrog_update(
            f, self.Ku, self.f_bv, self._a_minus, self._a_plus_inv, self.m, self.c, self.top_z,
            dt, self.v_old, self.v_new, self.u, loc,
        )  # fmt: skip
        loc[9] = 1.0 if stop else 0.0
        g = self._recv
        self.comm.Allreduce(loc, g, op=MPI.SUM)
        s = self.symmetry_factor
        diag = self.diag
        diag.time_s = self.t_s
        diag.kinetic_J, diag.strain_J = s * g[0], s * g[1]
        fa, fb, c1, c2, c3 = s * g[2], s * g[3], s * g[4], s * g[5], s * g[6]
        diag.external_work_J = self._w_ext_acc + 0.5 * dt * fa
        diag.absorbed_J = self._w_abs_acc + 0.25 * dt * (c1 + c2)
        self._w_ext_acc += 0.5 * dt * (fa + fb)
        self._w_abs_acc += 0.25 * dt * (c1 + 2.0 * c2 + c3)
        diag.force_applied_N = s * g[7]
        diag.force_surface_N = s * g[8]
        diag.stop_requested = g[9] > 0
        g1, g2 = s * g[10], s * g[11]
        diag.viscous_J = self._w_bv_acc + 0.5 * dt * g1
        self._w_bv_acc += 0.5 * dt * (g1 + g2)
        self.probe_uz[:] = g[12:]
        # keep the displacement's ghosts current for the next K u, the probes and the output
        self.u_fn.x.scatter_forward()
        self.v_old, self.v_new = self.v_new, self.v_old
        self._v_old_fn, self._v_new_fn = self._v_new_fn, self._v_old_fn
        self.t_s = (self.step_index + 1) * dt
        self.step_index += 1
        return diag
