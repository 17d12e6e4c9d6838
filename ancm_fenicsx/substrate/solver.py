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

from ancm_fenicsx import compat
from ancm_fenicsx.substrate.face import ImpactFace
from ancm_fenicsx.substrate.material import ElasticMaterial
from ancm_fenicsx.substrate.operator import OPERATORS, make_operator
from ancm_fenicsx.substrate.points import PointLocator
from meshes.substrate import FACET_TAGS, build_substrate_mesh

__all__ = [
    "ExplicitSolver",
    "ProbeSet",
    "SolverOptions",
    "StableStep",
    "StepDiagnostics",
    "SubstrateState",
    "TimeStepError",
    "probe_rings",
]


class TimeStepError(ValueError):
    """A time step above the stable limit was asked for."""


@dataclass(frozen=True)
class SolverOptions:
    """How the substrate is discretised and bounded (from a case's ``[substrate]``/``[run]``).

    Attributes:
        boundary_sides, boundary_bottom: ``"absorbing"`` (dashpots) or ``"fixed"`` (u = 0).
        quarter: the mesh is the quarter model (symmetry planes x = 0 and y = 0); forces and
            energies are then reported for the full body (x 4).
        volumetric_integration: ``"reduced"`` (selective reduced integration, default) or
            ``"full"`` (locks as nu -> 0.5; kept to demonstrate it).
        bulk_viscosity: linear bulk-viscosity coefficient b1 (0 = none; ABAQUS uses 0.06).
        operator: how K u is computed: ``"structured"`` (element by element with one matrix per
            distinct cell shape; needs parallelepiped cells) or ``"assembled"`` (a PETSc
            matrix); both give the same K u to round-off (:mod:`ancm_fenicsx.substrate.operator`).
    """

    boundary_sides: str = "absorbing"
    boundary_bottom: str = "absorbing"
    quarter: bool = False
    volumetric_integration: str = "reduced"
    bulk_viscosity: float = 0.0
    operator: str = "structured"

    def __post_init__(self):
        # the solver's own invariants, for direct use; a case's values are checked in config
        for name in ("boundary_sides", "boundary_bottom"):
            if getattr(self, name) not in ("absorbing", "fixed"):
                raise ValueError(
                    f"{name} must be 'absorbing' or 'fixed', got {getattr(self, name)!r}"
                )
        if self.operator not in OPERATORS:
            raise ValueError(f"operator must be one of {OPERATORS}, got {self.operator!r}")
        if self.volumetric_integration not in ("reduced", "full"):
            raise ValueError("volumetric_integration must be 'reduced' or 'full'")
        if not self.bulk_viscosity >= 0:
            raise ValueError(f"bulk_viscosity must be >= 0, got {self.bulk_viscosity}")

    @classmethod
    def from_case(cls, case) -> SolverOptions:
        """The options of a resolved case."""
        s, r = case.substrate, case.run
        return cls(
            boundary_sides=s.boundary,
            boundary_bottom=s.boundary_bottom,
            quarter=r.quarter,
            bulk_viscosity=r.bulk_viscosity,
            operator=r.operator,
        )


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
    checkpoint_requested: bool = False


@dataclass
class SubstrateState:
    """What a loading may read of the substrate before step n (updated in place every step).

    Attributes:
        t_s: t_n [s].
        dt_s: the time step [s].
        u_local: u_n on the owned and ghost dofs [m] (ghosts current).
        v_owned: v_{n-1/2} on the owned dofs [m/s].
        energy_J: kinetic + strain energy of the full body at t_{n-1} [J].
        symmetry_factor: 4 for the quarter model, else 1 (full-body resultants).
    """

    t_s: float
    dt_s: float
    u_local: np.ndarray
    v_owned: np.ndarray
    energy_J: float = 0.0
    symmetry_factor: float = 1.0


def _assemble_diagonal(form) -> np.ndarray:
    """The owned entries of an assembled (lumped, diagonal) vector form."""
    vec = dolfinx.fem.petsc.assemble_vector(dolfinx.fem.form(form))
    vec.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
    out = vec.array.copy()
    vec.destroy()
    return out


def lumped_mass(V, density_kg_m3: float) -> np.ndarray:
    """Row-sum lumped mass of the Q1 space (2 x 2 x 2 Gauss points) [kg], owned dofs."""
    w = ufl.TestFunction(V)
    ones = dolfinx.fem.Constant(V.mesh, PETSc.ScalarType((1.0, 1.0, 1.0)))
    return _assemble_diagonal(
        density_kg_m3 * ufl.inner(ones, w) * ufl.dx(metadata={"quadrature_degree": 2})
    )


def dashpot_diagonal(V, facet_tags, material: ElasticMaterial, tags: list[int]) -> np.ndarray:
    """Lumped Lysmer-Kuhlemeyer dashpots rho (c_p n_i^2 + c_s (1 - n_i^2)) on the facets
    ``tags`` [N s/m], owned dofs; zero without tags."""
    if not tags:
        return np.zeros(V.dofmap.index_map.size_local * 3)
    w = ufl.TestFunction(V)
    n = ufl.FacetNormal(V.mesh)
    rho, cp, cs = material.density_kg_m3, material.p_wave_speed_m_s, material.s_wave_speed_m_s
    diag = ufl.as_vector([rho * (cp * n[i] ** 2 + cs * (1 - n[i] ** 2)) for i in range(3)])
    ds = ufl.Measure("ds", domain=V.mesh, subdomain_data=facet_tags)
    return _assemble_diagonal(ufl.inner(diag, w) * ds(tuple(tags)))


def free_dofs(V, options: SolverOptions) -> np.ndarray:
    """1.0 on the owned dofs that move, 0.0 on the fixed faces and the symmetry planes (found
    by node coordinates)."""
    comm = V.mesh.comm
    coords = V.tabulate_dof_coordinates()[: V.dofmap.index_map.size_local]
    x, y, z = coords[:, 0], coords[:, 1], coords[:, 2]
    xmax = comm.allreduce(np.abs(x).max(initial=0.0), MPI.MAX)
    ymax = comm.allreduce(np.abs(y).max(initial=0.0), MPI.MAX)
    zmax = comm.allreduce(z.max(initial=0.0), MPI.MAX)
    tol = 1e-9 * max(xmax, ymax, zmax)
    fixed = np.zeros((coords.shape[0], 3), dtype=bool)
    if options.boundary_sides == "fixed":
        fixed[(np.abs(np.abs(x) - xmax) < tol) | (np.abs(np.abs(y) - ymax) < tol), :] = True
    if options.boundary_bottom == "fixed":
        fixed[np.abs(z - zmax) < tol, :] = True
    if options.quarter:
        fixed[np.abs(x) < tol, 0] = True
        fixed[np.abs(y) < tol, 1] = True
    return (~fixed).ravel().astype(float)


def smallest_edge_m(mesh) -> float:
    """The smallest cell extent along any coordinate axis over all ranks [m]."""
    n_cells = mesh.topology.index_map(mesh.topology.dim).size_local
    cells = compat.cell_geometry_nodes(mesh)[:n_cells]
    xc = mesh.geometry.x[cells][:, :, : mesh.geometry.dim]  # (n_cells, nodes, gdim)
    spans = xc.max(axis=1) - xc.min(axis=1)
    local = spans.min(initial=math.inf) if spans.size else math.inf
    return float(mesh.comm.allreduce(local, MPI.MIN))


def probe_rings(case) -> np.ndarray:
    """(n_radii, probe_azimuths, 3) face points of a case's probes [m]: at each ``[run]
    probe_radii_m`` the azimuths 2 pi k / n (the full model) or (pi / 2) k / n (the quarter,
    the quarter's share of 4 n evenly spaced points), k = 0 .. n - 1; n = 1 is (r, 0, 0)."""
    radii = np.asarray(case.run.probe_radii_m, dtype=float)
    n = case.run.probe_azimuths
    theta = (0.5 * np.pi if case.run.quarter else 2.0 * np.pi) * np.arange(n) / n
    pts = np.zeros((radii.size, n, 3))
    pts[:, :, 0] = radii[:, None] * np.cos(theta)[None, :]
    pts[:, :, 1] = radii[:, None] * np.sin(theta)[None, :]  # (theta = 0: exactly y = 0)
    return pts


class ProbeSet:
    """u_z (the last displacement component) at points of the substrate, evaluated by the rank
    that owns each point: the interpolation weights of the z-dofs of its cell, found once.

    A probe may be the mean over several points (e.g. a ring of azimuths at one radius): its
    weights are those of its points divided by their number, so the rank sums that give a
    point's value give the mean.

    Args:
        V: the displacement space (z is its last component: (x, y, z) or (r, z)).
        points_m: (n, 3) points, or (n, k, 3) for n probes each the mean over k points, in the
            mesh's coordinates (the third 0 for a 2D mesh) [m].
    """

    def __init__(self, V, points_m: np.ndarray | None):
        pts = np.zeros((0, 1, 3)) if points_m is None else np.asarray(points_m, float)
        pts = pts.reshape(-1, 1, 3) if pts.ndim < 3 else pts
        n, k = pts.shape[:2]
        self.points_m = pts[:, 0, :]  # each probe's first point: (r, 0, 0) for a ring
        where = PointLocator(V.mesh, pts.reshape(-1, 3), "probe points")
        bs, n_cell_nodes = V.dofmap.index_map_bs, V.dofmap.cell_dofs(0).size
        self.dofs = np.full((n, k * n_cell_nodes), -1, dtype=np.int64)
        self.weights = np.zeros((n, k * n_cell_nodes))
        scratch = dolfinx.fem.Function(V)
        for flat, cell in zip(where.mine, where.cells, strict=True):
            i, a = divmod(int(flat), k)
            point = pts[i, a : a + 1]
            for j, node in enumerate(V.dofmap.cell_dofs(cell)):
                scratch.x.array[:] = 0.0
                scratch.x.array[bs * node + bs - 1] = 1.0
                self.dofs[i, a * n_cell_nodes + j] = bs * node + bs - 1
                self.weights[i, a * n_cell_nodes + j] = scratch.eval(point, [cell])[bs - 1] / k

    def values(self, u_local: np.ndarray, out: np.ndarray) -> None:
        """This rank's share of u_z at the probes into ``out`` (sum over ranks = the values)."""
        _probe_values(u_local, self.dofs, self.weights, out)


def _row_keys(x: np.ndarray) -> np.ndarray:
    """Each row of coordinates [m], rounded to 1e-12 m, as one opaque key (sortable). The
    rounding removes the round-off of the cell map that ``tabulate_dof_coordinates`` pushes
    the nodes through, which depends on the cell, hence on the partition."""
    x = np.ascontiguousarray(np.round(x, 12), dtype=np.float64) + 0.0  # (-0.0 -> 0.0)
    return x.view(np.dtype((np.void, x.dtype.itemsize * x.shape[1]))).ravel()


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


class _StateCheckpoints:
    """Checkpoint and restore of an explicit solver's state (a part of
    :class:`ExplicitSolver`): u_n and v_{n-1/2} of this rank's owned nodes, matched by their
    coordinates on restore, the step index and the work integrals."""

    def checkpoint_state(self) -> dict[str, np.ndarray]:
        """What :meth:`restore_state` needs to continue from t_n: u_n and v_{n-1/2} of this
        rank's owned nodes with their coordinates, the step index, the work integrals and the
        last energy (the same on every rank)."""
        scalars = [self.step_index, self._w_ext_acc, self._w_abs_acc, self._w_bv_acc]
        n_nodes = self.n_own // self.bs
        return {
            "node_x_m": self._owned_node_x_m(),
            "u": self.u.reshape(n_nodes, self.bs).copy(),
            "v": self.v_old.reshape(n_nodes, self.bs).copy(),
            "scalars": np.array(scalars + [self.state.energy_J, self.dt_s]),
        }

    def _owned_node_x_m(self) -> np.ndarray:
        """The coordinates [m] of this rank's owned nodes (tabulated once, at the first call)."""
        if self._node_x is None:
            self._node_x = self.V.tabulate_dof_coordinates()[: self.n_own // self.bs].copy()
        return self._node_x

    def restore_state(self, saved: dict[str, np.ndarray]) -> None:
        """Continue from the :meth:`checkpoint_state` of the same mesh and time step
        (collective). The nodes are matched by their coordinates, so the restarted run may be
        partitioned differently (the parallel partitioner is not deterministic).

        Raises:
            ValueError: a node of this rank is not in the checkpoint, or another time step.
        """
        step, w_ext, w_abs, w_bv, energy, dt = (float(x) for x in saved["scalars"])
        x_all = np.concatenate(self.comm.allgather(saved["node_x_m"]))
        uv_all = np.concatenate(self.comm.allgather(np.hstack([saved["u"], saved["v"]])))
        if dt != self.dt_s:
            raise ValueError(f"the checkpoint's time step {dt!r} s is not this run's {self.dt_s!r}")
        rows = _matching_rows(x_all, self._owned_node_x_m(), self.n_dofs_global // self.bs)
        self.u[:] = uv_all[rows, : self.bs].ravel()
        self.v_old[:] = uv_all[rows, self.bs :].ravel()
        self.u_fn.x.scatter_forward()
        self.step_index = int(step)
        self.t_s = self.step_index * self.dt_s
        self._w_ext_acc, self._w_abs_acc, self._w_bv_acc = w_ext, w_abs, w_bv
        st = self.state
        st.t_s, st.v_owned, st.energy_J = self.t_s, self.v_old, energy


class ExplicitSolver(_StateCheckpoints):
    """Central-difference elastodynamics of the substrate under a nodal force.

    Collective: construct and call :meth:`step` on every rank of the mesh's communicator.

    Args:
        mesh, facet_tags: from :func:`meshes.substrate.build_substrate_mesh`.
        material: the solid.
        options: discretisation and boundaries (:class:`SolverOptions`).
        probe_points_m: (n, 3) points where u_z is recorded every step, or (n, k, 3): n
            probes each the mean over k points (:class:`ProbeSet`).

    Attributes:
        V: the Q1 displacement space; ``u_fn`` the displacement Function (ghosts current).
        face: the impact face (:class:`~ancm_fenicsx.substrate.face.ImpactFace`).
        state: what a loading may read before each step (:class:`SubstrateState`).
        stable: the stable-step estimate (:class:`StableStep`).
    """

    def __init__(
        self,
        mesh,
        facet_tags,
        material: ElasticMaterial,
        options: SolverOptions = SolverOptions(),
        probe_points_m: np.ndarray | None = None,
    ):
        self.mesh, self.comm, self.facet_tags = mesh, mesh.comm, facet_tags
        self.material, self.options = material, options
        self.quarter = options.quarter
        self.symmetry_factor = 4.0 if options.quarter else 1.0
        V = self.V = compat.vector_space(mesh, "Lagrange", 1)
        imap = V.dofmap.index_map
        self.bs = V.dofmap.index_map_bs  # displacement components per node
        self.n_own = imap.size_local * self.bs
        self.n_dofs_global = imap.size_global * self.bs
        self.n_cells_global = mesh.topology.index_map(mesh.topology.dim).size_global
        self.u_fn = dolfinx.fem.Function(V, name="displacement")
        self._discretise()
        self.h_min_m = smallest_edge_m(mesh)
        self.probes = ProbeSet(V, probe_points_m)
        self.probe_points_m = self.probes.points_m
        self._allocate()
        self.stable = self._stable_step()

    #: the ``[substrate] geometry`` this solver discretises
    geometry = "3d"
    #: a run's cost relative to this class's (for scheduling sweeps)
    relative_cost = 1.0

    def _discretise(self) -> None:
        """The operator K, the lumped mass, the dashpots, the free dofs and the impact face of
        the Q1 hexahedral block (a subclass discretises another geometry)."""
        V, mat, options = self.V, self.material, self.options
        self.op = make_operator(
            options.operator,
            self.u_fn,
            mat.shear_modulus_Pa,
            mat.bulk_modulus_Pa,
            options.volumetric_integration,
        )
        self.op.set_bulk_viscosity(self._bulk_viscosity_coefficient)
        self.m = lumped_mass(V, mat.density_kg_m3)
        absorbing = [FACET_TAGS["side"]] if options.boundary_sides == "absorbing" else []
        absorbing += [FACET_TAGS["bottom"]] if options.boundary_bottom == "absorbing" else []
        self.c = dashpot_diagonal(V, self.facet_tags, mat, absorbing)
        self.free = free_dofs(V, options)
        self.face = ImpactFace(V, self.facet_tags)

    @classmethod
    def from_case(cls, mesh, facet_tags, case) -> ExplicitSolver:
        """The solver of a resolved case: its material, options and probes: at each probe
        radius the mean of u_z over ``[run] probe_azimuths`` points evenly spaced on the face's
        circle of that radius (over the quarter on the quarter model), the first on y = 0."""
        s = case.substrate
        material = ElasticMaterial(s.youngs_modulus_Pa, s.poisson_ratio, s.density_kg_m3)
        return cls(mesh, facet_tags, material, SolverOptions.from_case(case), probe_rings(case))

    @staticmethod
    def build_mesh(case, comm):
        """``(mesh, facet_tags, info)`` of a case's block (:mod:`meshes.substrate`)."""
        s = case.substrate
        return build_substrate_mesh(
            comm,
            s.length_m,
            s.width_m,
            s.height_m,
            s.h_top_m,
            s.h_bottom_m,
            case.run.quarter,
            grading_start_m=s.grading_start_m,
            grading_ratio=s.grading_ratio,
            h_side_m=s.h_side_m,
        )

    # ------------------------------------------------------------------ field outputs
    #: the section of ``section.h5`` covers y >= 0 only
    @property
    def section_half(self) -> bool:
        return self.quarter

    @staticmethod
    def section_points_m(y_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
        """The mesh points (n, 3) of section points (y, z) on the plane x = 0."""
        return np.column_stack([np.zeros(y_m.size), y_m, z_m])

    #: the displacement components sampled as (u_y, u_z) on the section
    section_components = (1, 2)

    def von_mises(self, u):
        """sqrt(3/2 s : s) of the deviatoric stress s = 2 mu dev(eps(u)) (UFL)."""
        e = ufl.sym(ufl.grad(u))
        dev = e - ufl.tr(e) / 3.0 * ufl.Identity(3)
        s = 2.0 * self.material.shear_modulus_Pa * dev
        return ufl.sqrt(1.5 * ufl.inner(s, s))

    def _bulk_viscosity_coefficient(self, vol_m3, area_m2):
        """c_e = b1 rho c_p L_e V_e with L_e = V_e / A_max (see the module docstring)."""
        mat = self.material
        factor = self.options.bulk_viscosity * mat.density_kg_m3 * mat.p_wave_speed_m_s
        return factor * (vol_m3 / area_m2) * vol_m3

    def _allocate(self) -> None:
        """State and work arrays, allocated once."""
        V = self.V
        self.u = self.u_fn.x.array[: self.n_own]
        self.Ku = self.op.apply()  # the operator's output buffer, rewritten by every apply
        self.f_bv = self.op.fbv_fn.x.array[: self.n_own]
        # the two half-step velocities live in Functions (ghosts for the bulk viscosity) and
        # swap roles every step
        self._v_old_fn, self._v_new_fn = dolfinx.fem.Function(V), dolfinx.fem.Function(V)
        self.v_old = self._v_old_fn.x.array[: self.n_own]
        self.v_new = self._v_new_fn.x.array[: self.n_own]
        self._no_force = np.zeros(self.n_own)
        self.t_s = 0.0
        self.step_index = 0
        self.dt_s = math.nan
        self._w_ext_acc = self._w_abs_acc = self._w_bv_acc = 0.0
        n_probes = self.probes.points_m.shape[0]
        self._node_x: np.ndarray | None = None  # owned node coordinates, for checkpoints
        self._send = np.zeros(13 + n_probes)
        self._recv = np.zeros_like(self._send)
        self.probe_uz = np.zeros(n_probes)
        self.diag = StepDiagnostics()
        self.state = SubstrateState(
            0.0, math.nan, self.u_fn.x.array, self.v_old, 0.0, self.symmetry_factor
        )

    def _stable_step(self, max_iterations: int = 200, rtol: float = 1e-4) -> StableStep:
        """Largest eigenvalue of M^-1 K on the free dofs: power iteration and Gershgorin."""
        lam, iterations = _largest_eigenvalue(self, max_iterations, rtol)
        row_abs = self.op.row_abs_sum_bound()
        bound = self.comm.allreduce(
            float(np.max(row_abs / self.m * self.free, initial=0.0)), MPI.MAX
        )
        h = self.h_min_m
        return StableStep(
            h_min_m=h,
            courant_s=h / self.material.p_wave_speed_m_s,
            power_s=2.0 / math.sqrt(lam),
            gershgorin_s=2.0 / math.sqrt(bound),
            power_iterations=iterations,
            damping_ratio=self.options.bulk_viscosity,
        )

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
        self.dt_s = self.state.dt_s = dt_s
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
        st = self.state
        st.t_s, st.v_owned, st.energy_J = 0.0, self.v_old, 0.0

    def _internal_forces(self) -> None:
        """K u_n into ``self.Ku`` and the bulk-viscous force of v_{n-1/2} into ``self.f_bv``."""
        if self.options.bulk_viscosity > 0:
            self._v_old_fn.x.scatter_forward()
            self.op.apply_with_bulk_viscosity(self._v_old_fn.x.array)
        else:
            self.op.apply()

    def step(
        self, f_ext: np.ndarray | None = None, stop: bool = False, checkpoint: bool = False
    ) -> StepDiagnostics:
        """Advance from t_n to t_{n+1}; return the diagnostics at t_n (before the update).

        Args:
            f_ext: the external nodal force at t_n [N] on the owned dofs (None = no force).
            stop: this rank wants to stop (Ctrl-C, SIGTERM, a loading's failure); reduced over
                the ranks with the diagnostics so that every rank stops at the same step.
            checkpoint: this rank asks for a checkpoint after the step (rank 0's wall clock);
                reduced the same way (``diag.checkpoint_requested``).
        """
        dt = self.dt_s
        f = self._no_force if f_ext is None else f_ext
        self._internal_forces()
        # u_z at the probes at t_n, then one pass: the velocity and displacement updates and
        # the diagnostics at t_n (owned dofs), reduced over ranks in one collective below
        loc = self._send
        self.probes.values(self.u_fn.x.array, loc[13:])
        _leapfrog_update(
            f, self.Ku, self.f_bv, self._a_minus, self._a_plus_inv, self.m, self.c,
            self.face.z_dof_mask, dt, self.v_old, self.v_new, self.u, loc,
        )  # fmt: skip
        loc[9] = 1.0 if stop else 0.0
        loc[12] = 1.0 if checkpoint else 0.0
        self.comm.Allreduce(loc, self._recv, op=MPI.SUM)
        diag = self._diagnostics(self._recv, dt)
        # keep the displacement's ghosts current for the next K u, the probes and the output
        self.u_fn.x.scatter_forward()
        self.v_old, self.v_new = self.v_new, self.v_old
        self._v_old_fn, self._v_new_fn = self._v_new_fn, self._v_old_fn
        self.t_s = (self.step_index + 1) * dt
        self.step_index += 1
        st = self.state
        st.t_s, st.v_owned = self.t_s, self.v_old
        st.energy_J = float(diag.kinetic_J) + float(diag.strain_J)  # inf - inf: nan, no warning
        return diag

    def _diagnostics(self, g: np.ndarray, dt: float) -> StepDiagnostics:
        """The reduced sums of one step as full-body energies and forces (closing the work
        integrals with the half step up to t_n, see the module docstring)."""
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
        diag.checkpoint_requested = g[12] > 0
        g1, g2 = s * g[10], s * g[11]
        diag.viscous_J = self._w_bv_acc + 0.5 * dt * g1
        self._w_bv_acc += 0.5 * dt * (g1 + g2)
        self.probe_uz[:] = g[13:]
        return diag


def _largest_eigenvalue(solver: ExplicitSolver, max_iterations: int, rtol: float):
    """The largest eigenvalue of M^-1 K on the solver's free dofs by power iteration, and the
    iterations it took (collective). The start vector is a partition-independent
    pseudo-random function of the dof coordinates; the solver's (zero) displacement serves
    as scratch and is zero again on return."""
    comm = solver.comm
    xyz = solver.V.tabulate_dof_coordinates()[: solver.V.dofmap.index_map.size_local]
    scale = 1.0 / max(solver.h_min_m, 1e-300)
    seed = (xyz[:, :, None] * scale * np.array([12.9898, 78.233, 37.719])[:, None]).sum(1)
    seed = seed + np.arange(solver.bs)[None, :] * 4.1414
    x, u, Ku, m = solver.u_fn.x.array, solver.u, solver.Ku, solver.m
    x[: solver.n_own] = (np.sin(seed.ravel()) * 43758.5453) % 1.0 - 0.5
    x[: solver.n_own] *= solver.free
    lam, lam_old, iterations = 0.0, -1.0, 0
    while iterations < max_iterations:
        iterations += 1
        solver.u_fn.x.scatter_forward()
        solver.op.apply()
        num = comm.allreduce(float(u @ Ku), MPI.SUM)
        den = comm.allreduce(float(u @ (m * u)), MPI.SUM)
        lam = num / den
        np.divide(Ku, m, out=u)
        u *= solver.free
        norm = math.sqrt(comm.allreduce(float(u @ u), MPI.SUM))
        u /= norm
        if abs(lam - lam_old) < rtol * lam:
            break
        lam_old = lam
    x[:] = 0.0
    return lam, iterations


def _matching_rows(x_all: np.ndarray, mine: np.ndarray, n_nodes_global: int) -> np.ndarray:
    """The rows of a checkpoint's node coordinates ``x_all`` that are this rank's nodes
    ``mine``, matched by coordinates (ValueError if the checkpoint holds another mesh)."""
    key_all, key_mine = _row_keys(x_all), _row_keys(mine)
    order = np.argsort(key_all)
    pos = np.minimum(np.searchsorted(key_all[order], key_mine), key_all.size - 1)
    rows = order[pos]
    if key_all.size != n_nodes_global or np.any(key_all[rows] != key_mine):
        raise ValueError("the checkpoint holds another mesh")
    return rows
