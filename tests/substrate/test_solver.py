"""The explicit solver against closed-form references and conservation laws."""

from __future__ import annotations

import math

import dolfinx.fem
import dolfinx.fem.petsc
import numpy as np
import pytest
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from ancm_fenicsx import compat
from ancm_fenicsx.loads.analytical import AnalyticalLoad, UniformDiskLoad
from ancm_fenicsx.loads.base import PressureLoad
from ancm_fenicsx.substrate.face import FaceQuadrature, NodalForce
from ancm_fenicsx.substrate.material import ElasticMaterial
from ancm_fenicsx.substrate.solver import ExplicitSolver, SolverOptions, TimeStepError, probe_rings
from meshes.substrate import build_substrate_mesh
from tests.helpers import assert_free_vibration_conserves_energy

CASE1_LOAD = AnalyticalLoad(1.5e-3, 2.0, 815.546, end_time_nondim=1.39e-3 * 2 / 1.5e-3)


def make_solver(comm, size_m, h_m, quarter=False, material=None, probe_points_m=None, **options):
    """A solver on a fresh block; ``options`` are :class:`SolverOptions` fields."""
    length, width, height = size_m
    h_top, h_bottom = h_m
    mesh, tags, _ = build_substrate_mesh(comm, length, width, height, h_top, h_bottom, quarter)
    material = material or ElasticMaterial(47400.0, 0.499, 1000.0)
    options = SolverOptions(quarter=quarter, **options)
    return ExplicitSolver(mesh, tags, material, options, probe_points_m)


def face_force(solver, load: PressureLoad | None, degree: int = 4):
    """``t_s -> `` the owned nodal force of ``load`` on the undeformed impact face at ``t_s``
    (``degree`` the face quadrature's), or a function giving None (no force) without a load:
    what the solver built with a load did inside its step."""
    if load is None:
        return lambda t_s: None
    quadrature, force = FaceQuadrature(solver.face, degree), NodalForce(solver.V)

    def at(t_s):
        force.zero()
        quadrature.add_forces(load, t_s, force.local)
        return force.assemble()

    return at


def run(solver, n_steps, dt=None, load=None, degree=4):
    """``n_steps`` steps under ``load`` (a :class:`PressureLoad` on the impact face, or None)
    from rest; one row of diagnostics and probe values per step."""
    solver.set_time_step(dt or solver.default_time_step(0.9))
    solver.set_initial_state()
    force = face_force(solver, load, degree)
    rows = []
    for _ in range(n_steps):
        d = solver.step(force(solver.t_s))
        rows.append(
            [
                d.time_s,
                d.force_applied_N,
                d.force_surface_N,
                d.kinetic_J,
                d.strain_J,
                d.external_work_J,
                d.absorbed_J,
                d.viscous_J,
                *solver.probe_uz,
            ]
        )
    return np.array(rows)


def ufl_eq2_pressure(mesh, load: AnalyticalLoad, t_s: float):
    """Eqs. (2)-(3) written in UFL, an independent spelling of the load for the comparison."""
    x = ufl.SpatialCoordinate(mesh)
    t = t_s / load.time_scale_s
    r2 = (x[0] ** 2 + x[1] ** 2) / load.radius_m**2
    s = ufl.max_value(3 * t - r2, 1e-12)
    p = -(2 / math.pi**2) * r2 / s + (3 / math.pi) / ufl.sqrt(s)
    return load.pressure_scale_Pa * ufl.conditional(
        ufl.le(r2, t * (3 - 16 / (3 * math.pi**2))), p, 0
    )


@pytest.mark.parametrize("quarter", [False, True])
@pytest.mark.parametrize("t_s", [0.05e-3, 0.4e-3, 1.2e-3])
def test_face_quadrature_equals_ufl_assembly(comm, quarter, t_s):
    solver = make_solver(comm, (8e-3, 8e-3, 1e-3), (250e-6, 250e-6), quarter)
    f = NodalForce(solver.V)
    f.zero()
    FaceQuadrature(solver.face, 4).add_forces(CASE1_LOAD, t_s, f.local)
    f_owned = f.assemble()
    w = ufl.TestFunction(solver.V)
    ds = ufl.Measure(
        "ds",
        domain=solver.mesh,
        subdomain_data=solver.facet_tags,
        metadata={"quadrature_degree": 4},
    )
    form = ufl_eq2_pressure(solver.mesh, CASE1_LOAD, t_s) * w[2] * ds(1)
    ref = dolfinx.fem.petsc.assemble_vector(dolfinx.fem.form(form))
    ref.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
    diff = comm.allreduce(float(np.abs(f_owned - ref.array).max()), MPI.MAX)
    scale = comm.allreduce(float(np.abs(ref.array).max()), MPI.MAX)
    assert scale > 0 and diff <= 1e-12 * scale
    # and the resultant is close to eq. (4) (quadrature of a load with a jump at r_max)
    total = comm.allreduce(float(ref.array.sum()), MPI.SUM) * (4 if quarter else 1)
    assert total == pytest.approx(float(CASE1_LOAD.force_N(t_s)), rel=0.03)


@pytest.mark.parametrize("nu", [0.3, 0.499])
def test_p_wave_speed(comm, nu):
    # step pressure on the whole face of a wide quarter block: on the axis the front is plane
    # (uniaxial strain) until the edge disturbance arrives, (sqrt(2^2 + d^2) - d)/c_p later
    mat = ElasticMaterial(1.0e5, nu, 1000.0)
    depths = (1.5e-3, 4.5e-3)
    probes = [[0.0, 0.0, d] for d in depths]
    solver = make_solver(
        comm,
        (8e-3, 8e-3, 8e-3),
        (200e-6, 200e-6),
        True,
        mat,
        boundary_sides="absorbing",
        boundary_bottom="absorbing",
        probe_points_m=probes,
    )
    cp = mat.p_wave_speed_m_s
    dt = solver.default_time_step(0.9)
    n = int(math.ceil((depths[1] + 1.5e-3) / cp / dt))
    rows = run(solver, n, dt, UniformDiskLoad(100.0))
    t, uz = rows[:, 0], rows[:, -2:]
    v0 = 100.0 / (mat.density_kg_m3 * cp)  # particle velocity behind a plane P front
    tau = 0.5e-3 / cp
    arrival = [np.interp(v0 * tau, uz[:, j], t) - tau for j in range(2)]
    c_measured = (depths[1] - depths[0]) / (arrival[1] - arrival[0])
    assert c_measured == pytest.approx(cp, rel=0.03)
    # the impedance: the slope behind the front is P / (rho c_p)
    later = (t > arrival[0] + 0.5e-3 / cp) & (t < arrival[0] + 2.0e-3 / cp)
    slope = np.polyfit(t[later], uz[later, 0], 1)[0]
    assert slope == pytest.approx(v0, rel=0.03)


BLOCK = dict(size=(16e-3, 16e-3, 20e-3), h=(1e-3 / 3, 2.5e-3))  # quarter: 8 a wide, 20 a deep


def disk_solver(comm, nu, integration="reduced", size=BLOCK["size"], h=BLOCK["h"]):
    """The solver of the disk-load problem and its load."""
    mat = ElasticMaterial(1.0e5, nu, 1000.0)
    load = UniformDiskLoad(10.0, radius_m=1e-3)
    solver = make_solver(
        comm,
        size,
        h,
        True,
        mat,
        boundary_sides="absorbing",
        boundary_bottom="fixed",
        volumetric_integration=integration,
        probe_points_m=[[0.0, 0.0, 0.0]],
    )
    return solver, load


def ramped_centre_displacement(solver, load, ramp_periods=2, depth=BLOCK["size"][2]):
    """Ramp the disk load over ``ramp_periods`` fundamental periods of the layer, hold for one,
    and return the centre displacement averaged over that last period (removes the ringing)."""
    period = 4 * depth / solver.material.s_wave_speed_m_s  # quarter-wave shear mode
    load.ramp_time_s = ramp_periods * period
    dt = solver.default_time_step(0.9)
    rows = run(solver, int((ramp_periods + 1) * period / dt), dt, load)
    t, w = rows[:, 0], rows[:, -1]
    return w[t > ramp_periods * period].mean()


@pytest.mark.parametrize("nu", [0.3, 0.499])
def test_slow_ramp_gives_half_space_displacement(comm, nu):
    w = ramped_centre_displacement(*disk_solver(comm, nu))
    reference = 2 * (1 - nu**2) * 10.0 * 1e-3 / 1.0e5  # Boussinesq: 2 (1 - nu^2) p a / E
    # Tolerance 6 % for the finite block (a = 1 mm, quarter model 8 a wide, 20 a deep, fixed
    # base, traction-free absorbing sides, h = a/3 at the face). The fixed base removes about
    # the half-space displacement at depth H, a (3 - 2 nu) / (4 (1 - nu) H) = -4.3 % (nu = 0.3)
    # to -5.0 % (nu = 0.499); the free sides at R = 8 a add at most the surface far field
    # a / (2 R) = +6 %; the mesh about 1 %. (This block's static FE solution is +2.2 % and
    # +4.5 % off Boussinesq; measured here: +2.2 % and +3.4 %.)
    assert w == pytest.approx(reference, rel=0.06)


def test_full_integration_locks_at_nu_0499(comm):
    # the same problem with 2 x 2 x 2 points on the volumetric term locks: far too stiff
    # (measured 0.66 of Boussinesq, against 1.03 with selective reduced integration)
    w_full = ramped_centre_displacement(*disk_solver(comm, 0.499, "full"), ramp_periods=1)
    reference = 2 * (1 - 0.499**2) * 10.0 * 1e-3 / 1.0e5
    assert w_full < 0.8 * reference


@pytest.mark.parametrize("bulk_viscosity", [0.0, 0.06])
def test_energy_conserved_without_load_or_dashpots(comm, bulk_viscosity):
    solver = make_solver(
        comm,
        (3e-3, 3e-3, 2e-3),
        (250e-6, 250e-6),
        False,
        boundary_sides="fixed",
        boundary_bottom="fixed",
        bulk_viscosity=bulk_viscosity,
    )
    dt = solver.default_time_step(0.9)
    solver.set_time_step(dt)
    xyz = solver.V.tabulate_dof_coordinates()[: solver.n_own // 3]
    u0 = np.zeros((xyz.shape[0], 3))
    u0[:, 2] = 1e-6 * np.cos(np.pi * xyz[:, 0] / 3e-3) * np.sin(np.pi * xyz[:, 2] / 2e-3)
    assert_free_vibration_conserves_energy(solver, u0, bulk_viscosity)


def test_energy_balance_under_load(comm):
    solver = make_solver(comm, (6e-3, 6e-3, 2e-3), (250e-6, 250e-6), True, bulk_viscosity=0.06)
    rows = run(solver, 400, load=CASE1_LOAD)
    ke, se, w, d, b = rows[:, 3], rows[:, 4], rows[:, 5], rows[:, 6], rows[:, 7]
    assert w.max() > 0 and d.max() > 0 and b.max() > 0
    assert np.abs(ke + se + d + b - w).max() <= 1e-10 * w.max()


def test_full_and_quarter_models_agree(comm):
    kw = dict(
        bulk_viscosity=0.06,
        probe_points_m=[[r, 0.0, 0.0] for r in (0.0, 0.5e-3, 1e-3)],
    )
    full = make_solver(comm, (6e-3, 6e-3, 2e-3), (250e-6, 250e-6), False, **kw)
    quarter = make_solver(comm, (6e-3, 6e-3, 2e-3), (250e-6, 250e-6), True, **kw)
    dt = min(full.default_time_step(), quarter.default_time_step())
    a, b = run(full, 300, dt, CASE1_LOAD), run(quarter, 300, dt, CASE1_LOAD)
    for col in range(1, a.shape[1]):
        scale = np.abs(a[:, col]).max()
        assert scale > 0
        np.testing.assert_allclose(b[:, col], a[:, col], rtol=0, atol=1e-9 * scale)


def test_one_and_two_ranks_agree(comm):
    if comm.size == 1:
        pytest.skip("compares COMM_SELF with COMM_WORLD: runs in the 2-rank session")
    kw = dict(bulk_viscosity=0.06, probe_points_m=[[0.0, 0, 0], [1e-3, 0, 0]])
    dt = 1.5e-6
    size, h = (6e-3, 6e-3, 2e-3), (250e-6, 250e-6)
    serial = run(make_solver(MPI.COMM_SELF, size, h, True, **kw), 300, dt, CASE1_LOAD)
    parallel = run(make_solver(comm, size, h, True, **kw), 300, dt, CASE1_LOAD)
    for col in range(1, serial.shape[1]):
        scale = np.abs(serial[:, col]).max()
        np.testing.assert_allclose(parallel[:, col], serial[:, col], rtol=0, atol=1e-10 * scale)


@pytest.mark.parametrize("quarter", [False, True])
@pytest.mark.parametrize("n_azimuths", [1, 8])
def test_a_ring_probe_is_the_mean_over_its_azimuths(comm, quarter, n_azimuths):
    # u_z = a + b x + c y is exact in Q1: the probe at radius r is the mean over its points,
    # a + b r <cos> + c r <sin>, which for the full ring of n >= 2 points is a
    from types import SimpleNamespace

    radii = [0.0, 0.5e-3, 1.0e-3, 1.7e-3]
    run = SimpleNamespace(probe_radii_m=radii, probe_azimuths=n_azimuths, quarter=quarter)
    points = probe_rings(SimpleNamespace(run=run))
    assert points.shape == (4, n_azimuths, 3) and np.all(points[:, 0, 1] == 0.0)
    solver = make_solver(comm, (6e-3, 6e-3, 2e-3), (250e-6, 400e-6), quarter, probe_points_m=points)
    a, b, c = 1e-6, 2e-3, -3e-3
    solver.u_fn.interpolate(lambda x: np.vstack([0 * x[0], 0 * x[0], a + b * x[0] + c * x[1]]))
    mine = np.zeros(len(radii))
    solver.probes.values(solver.u_fn.x.array, mine)
    got = comm.allreduce(mine, op=MPI.SUM)
    theta = (0.5 * np.pi if quarter else 2 * np.pi) * np.arange(n_azimuths) / n_azimuths
    want = a + np.asarray(radii) * (b * np.cos(theta).mean() + c * np.sin(theta).mean())
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    if n_azimuths > 1 and not quarter:
        np.testing.assert_allclose(got, a, rtol=0, atol=1e-15)


def test_time_step_above_limit_is_refused(comm):
    solver = make_solver(comm, (3e-3, 3e-3, 1e-3), (250e-6, 250e-6))
    with pytest.raises(TimeStepError, match="above the stable limit"):
        solver.set_time_step(1.01 * solver.stable.limit_s)
    solver.set_time_step(solver.stable.limit_s)  # at the limit it is accepted


def test_stable_limit_is_sharp(comm):
    # the power-iteration limit is real: 5 % above it the block diverges, just below it the
    # energy stays put; Gershgorin's bound is rigorous, hence never above it
    solver = make_solver(
        comm, (2e-3, 2e-3, 1e-3), (250e-6, 250e-6), boundary_sides="fixed", boundary_bottom="fixed"
    )
    st = solver.stable
    assert st.gershgorin_s <= st.power_s
    xyz = solver.V.tabulate_dof_coordinates()[: solver.n_own // 3]
    u0 = 1e-9 * np.sin(1e5 * xyz.sum(axis=1))[:, None] * np.ones(3)
    growth = {}
    for factor in (0.99, 1.05):
        solver.dt_s = factor * st.power_s  # bypasses the check on purpose
        half = 0.5 * solver.dt_s * solver.c
        solver._a_minus, solver._a_plus_inv = solver.m - half, solver.free / (solver.m + half)
        solver.set_initial_state(u0=u0.ravel())
        e0 = None
        for _ in range(2000):
            d = solver.step()
            e0 = e0 or d.strain_J
        growth[factor] = d.strain_J / e0
    assert not growth[1.05] <= 1e6  # grows without bound (or overflows to inf/nan)
    assert growth[0.99] < 10


@pytest.mark.parametrize("operator", ["structured", "assembled"])
def test_bulk_viscous_kernel_equals_ufl_form(comm, operator):
    solver = make_solver(
        comm, (2e-3, 2e-3, 1.5e-3), (250e-6, 400e-6), bulk_viscosity=0.06, operator=operator
    )
    mesh, mat = solver.mesh, solver.material
    # L_e = V / A_max per cell, from the geometry, as a DG0 coefficient
    V0 = compat.scalar_space(mesh, "DG", 0)
    le = dolfinx.fem.Function(V0)
    x = mesh.geometry.x[compat.cell_geometry_nodes(mesh)]
    span = np.sort(x.max(axis=1) - x.min(axis=1), axis=1)
    cells = np.arange(span.shape[0])
    dofs = np.array([V0.dofmap.cell_dofs(c)[0] for c in cells])
    le.x.array[dofs] = span[:, 0]  # box cells: V / A_max is the shortest side
    u, w = ufl.TrialFunction(solver.V), ufl.TestFunction(solver.V)
    c = 0.06 * mat.density_kg_m3 * mat.p_wave_speed_m_s * le
    B = dolfinx.fem.petsc.assemble_matrix(
        dolfinx.fem.form(c * ufl.div(u) * ufl.div(w) * ufl.dx(metadata={"quadrature_degree": 1}))
    )
    B.assemble()
    v = dolfinx.fem.Function(solver.V)
    xyz = solver.V.tabulate_dof_coordinates()
    v.x.array[:] = np.sin(3e3 * xyz @ np.array([1.0, 2.0, 3.0]))[:, None].repeat(3, 1).ravel()
    ref = B.createVecLeft()
    B.mult(compat.petsc_vector(v), ref)
    # v as the lagged velocity v_{n-1/2} (every dof is free here), then K u (u = 0 here) and
    # the bulk-viscous force of v, as the step computes them
    assert np.all(solver.free == 1.0)
    solver.set_initial_state(v0=v.x.array[: solver.n_own])
    solver._internal_forces()
    diff = comm.allreduce(float(np.abs(solver.f_bv - ref.array).max()), MPI.MAX)
    scale = comm.allreduce(float(np.abs(ref.array).max()), MPI.MAX)
    # round-off: each entry sums up to 8 cells x 24 terms that cancel to ~1e-3 of their size
    assert scale > 0 and diff <= 1e-10 * scale
