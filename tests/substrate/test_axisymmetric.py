"""The axisymmetric substrate against closed-form references, conservation and the 3D block."""

from __future__ import annotations

import json
import math
import tomllib

import dolfinx.fem
import dolfinx.fem.petsc
import h5py
import numpy as np
import pytest
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from ancm_fenicsx.config import CaseError, load_case
from ancm_fenicsx.loads.analytical import UniformDiskLoad
from ancm_fenicsx.loads.base import PressureLoad
from ancm_fenicsx.runner import run as run_case
from ancm_fenicsx.substrate.axisymmetric import AxisymmetricSolver
from ancm_fenicsx.substrate.face import FaceQuadrature, NodalForce
from ancm_fenicsx.substrate.material import ElasticMaterial
from ancm_fenicsx.substrate.solver import SolverOptions
from meshes.axisymmetric import build_axisymmetric_mesh
from tests.conftest import REPO
from tests.e2e.test_run import COARSE
from tests.helpers import assert_free_vibration_conserves_energy
from tests.substrate.test_solver import (
    CASE1_LOAD,
    make_solver,
    ramped_centre_displacement,
    run,
    ufl_eq2_pressure,
)

AXI = 'substrate.geometry="axisymmetric"'


def make_axi(comm, radius_m, height_m, h_m, material=None, probes=None, grading=(), **options):
    """An axisymmetric solver on a fresh (r, z) section; ``grading`` = (start, ratio)."""
    kw = dict(zip(("grading_start_m", "grading_ratio"), grading, strict=False))
    mesh, tags, _ = build_axisymmetric_mesh(comm, radius_m, height_m, *h_m, **kw)
    material = material or ElasticMaterial(47400.0, 0.499, 1000.0)
    points = None if probes is None else np.asarray(probes, dtype=float)
    return AxisymmetricSolver(mesh, tags, material, SolverOptions(**options), points)


def total(comm, x) -> float:
    return comm.allreduce(float(np.sum(x)), MPI.SUM)


def test_lumped_mass_is_the_cylinder_mass(comm):
    solver = make_axi(comm, 3e-3, 2e-3, (125e-6, 200e-6), grading=(1e-3, 1.2))
    m = solver.m.reshape(-1, 2)
    for component in range(2):  # both components carry the whole body: rho pi R^2 H
        assert total(comm, m[:, component]) == pytest.approx(1000.0 * math.pi * 9e-6 * 2e-3, 1e-12)


@pytest.mark.parametrize("nu", [0.3, 0.499])
def test_uniform_stress_is_exact(comm, nu):
    # uniform pressure p on the whole face of a cylinder on a frictionless base (u_z = 0 at
    # z = H, u_r = 0 on the axis): uniaxial stress, u_z = p (H - z) / E, u_r = nu p r / E.
    # Linear fields: Q1 with the mean-dilatation volumetric part reproduces them to round-off
    E, H, R, p = 1.0e5, 3e-3, 2e-3, 10.0
    solver = make_axi(comm, R, H, (250e-6, 400e-6), ElasticMaterial(E, nu, 1000.0))
    x = solver.V.tabulate_dof_coordinates()[: solver.n_own // 2]
    fixed = np.zeros((x.shape[0], 2), dtype=bool)
    fixed[x[:, 0] < 1e-12, 0] = True
    fixed[np.abs(x[:, 1] - H) < 1e-12, 1] = True
    force = NodalForce(solver.V)
    force.zero()
    FaceQuadrature(solver.face, 4).add_forces(UniformDiskLoad(p), 0.0, force.local)
    K = solver.op.K.copy()
    start = K.getOwnershipRange()[0]
    rows = (start + np.flatnonzero(fixed.ravel())).astype(PETSc.IntType)
    rhs = K.createVecLeft()
    rhs.array[:] = force.assemble() * ~fixed.ravel()
    K.zeroRowsColumns(rows, diag=1.0)
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(K)
    ksp.setType("cg")
    ksp.getPC().setType("jacobi")
    ksp.setTolerances(rtol=1e-14, atol=0.0, max_it=20000)
    u = K.createVecRight()
    ksp.solve(rhs, u)
    U = u.array.reshape(-1, 2)
    err_z = comm.allreduce(float(np.abs(U[:, 1] - p * (H - x[:, 1]) / E).max()), MPI.MAX)
    err_r = comm.allreduce(float(np.abs(U[:, 0] - nu * p * x[:, 0] / E).max()), MPI.MAX)
    assert err_z <= 1e-9 * p * H / E and err_r <= 1e-9 * nu * p * R / E


def test_disk_load_resultant_and_ufl_assembly(comm):
    solver = make_axi(comm, 4e-3, 1e-3, (125e-6, 125e-6))
    quadrature, force = FaceQuadrature(solver.face, 4), NodalForce(solver.V)
    # a disk whose edge is a node line: the Gauss rule integrates 2 pi p r exactly
    force.zero()
    quadrature.add_forces(UniformDiskLoad(10.0, radius_m=1.5e-3), 0.0, force.local)
    assert total(comm, force.assemble()) == pytest.approx(10.0 * math.pi * 1.5e-3**2, rel=1e-12)
    # eqs. (2)-(3): the same vector as dolfinx assembles from 2 pi p(r) w_z r ds, and the
    # resultant close to eq. (4) once r_max spans many elements (the load jumps at r_max
    # inside an element: at 0.05 ms r_max = 0.61 mm spans 5 and the Gauss rule misses 8 %)
    w = ufl.TestFunction(solver.V)
    ds = ufl.Measure("ds", solver.mesh, subdomain_data=solver.facet_tags)
    ds4 = ds(1, metadata={"quadrature_degree": 4})
    r = ufl.SpatialCoordinate(solver.mesh)[0]
    for t_s in (0.05e-3, 0.4e-3, 1.2e-3):
        force.zero()
        quadrature.add_forces(CASE1_LOAD, t_s, force.local)
        mine = force.assemble()
        p = ufl_eq2_pressure(solver.mesh, CASE1_LOAD, t_s)  # reads x[1] = z = 0 on the face
        form = 2 * math.pi * p * w[1] * r * ds4
        ref = dolfinx.fem.petsc.assemble_vector(dolfinx.fem.form(form))
        ref.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        diff = comm.allreduce(float(np.abs(mine - ref.array).max()), MPI.MAX)
        scale = comm.allreduce(float(np.abs(ref.array).max()), MPI.MAX)
        assert scale > 0 and diff <= 1e-12 * scale
        if t_s > 0.1e-3:  # earlier the jump lies in one of a few segments (-8 % at 0.05 ms)
            assert total(comm, mine) == pytest.approx(float(CASE1_LOAD.force_N(t_s)), rel=0.03)


@pytest.mark.parametrize("nu", [0.3, 0.499])
def test_p_wave_speed_down_the_axis(comm, nu):
    # the 3D block's test (tests/test_solver.py) in (r, z): a step pressure on the whole face;
    # on the axis the front is plane until the edge disturbance arrives
    mat = ElasticMaterial(1.0e5, nu, 1000.0)
    depths = (1.5e-3, 4.5e-3)
    solver = make_axi(comm, 4e-3, 8e-3, (200e-6, 200e-6), mat, [[0.0, d, 0.0] for d in depths])
    cp = mat.p_wave_speed_m_s
    dt = solver.default_time_step(0.9)
    rows = run(solver, int(math.ceil((depths[1] + 1.5e-3) / cp / dt)), dt, UniformDiskLoad(100.0))
    t, uz = rows[:, 0], rows[:, -2:]
    v0 = 100.0 / (mat.density_kg_m3 * cp)  # particle velocity behind a plane P front
    tau = 0.5e-3 / cp
    arrival = [np.interp(v0 * tau, uz[:, j], t) - tau for j in range(2)]
    assert (depths[1] - depths[0]) / (arrival[1] - arrival[0]) == pytest.approx(cp, rel=0.03)
    later = (t > arrival[0] + 0.5e-3 / cp) & (t < arrival[0] + 2.0e-3 / cp)
    assert np.polyfit(t[later], uz[later, 0], 1)[0] == pytest.approx(v0, rel=0.03)


def rayleigh_speed_ratio(nu: float) -> float:
    """c_R / c_s: the root of (2 - x)^2 = 4 sqrt(1 - x k) sqrt(1 - x), x = (c/c_s)^2,
    k = (c_s/c_p)^2 (Rayleigh 1885), by bisection."""
    k = (1 - 2 * nu) / (2 * (1 - nu))

    def f(x):
        return (2 - x) ** 2 - 4 * math.sqrt(1 - x * k) * math.sqrt(1 - x)

    lo, hi = 0.5, 1.0 - 1e-12
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
    return math.sqrt(lo)


class _Pulse(PressureLoad):
    """p0 sin^2(pi t / T) on r <= a for t < T, zero after."""

    end_time_s = math.inf

    def __init__(self, p0_Pa, radius_m, duration_s):
        self.p0, self.a, self.T = p0_Pa, radius_m, duration_s

    def pressure_Pa(self, r_m, t_s, out=None):
        out = np.empty_like(r_m) if out is None else out
        amplitude = self.p0 * math.sin(math.pi * t_s / self.T) ** 2 if t_s < self.T else 0.0
        out[:] = np.where(r_m <= self.a, amplitude, 0.0)
        return out

    def support_radius_m(self, t_s):
        return self.a


def _peak_time(t, y) -> float:
    """The time of the largest value, refined by the parabola through its neighbours."""
    i = int(np.argmax(y))
    a, b, c = y[i - 1], y[i], y[i + 1]
    return float(t[i] + 0.5 * (t[1] - t[0]) * (a - c) / (a - 2 * b + c))


@pytest.mark.serial
def test_rayleigh_values():
    # the classical values (e.g. Achenbach, Wave propagation in elastic solids, Fig. 5.2)
    assert rayleigh_speed_ratio(0.25) == pytest.approx(0.9194, abs=1e-4)
    assert rayleigh_speed_ratio(0.5 - 1e-9) == pytest.approx(0.9553, abs=1e-4)


@pytest.mark.parametrize("nu", [0.3, 0.499])
def test_rayleigh_wave_speed_along_the_face(comm, nu):
    # a short pulse on a small disk: beyond a few wavelengths the face's largest depression
    # travels at c_R. 50 um elements, 0.6 mm / c_s pulse (12 elements a wavelength): Q1 with
    # a lumped mass is slow by about 1 % there (100 um gave -3 %), hence 2 %
    mat = ElasticMaterial(1.0e5, nu, 1000.0)
    cs = mat.s_wave_speed_m_s
    radii = np.arange(3e-3, 7.5e-3, 1e-3)
    solver = make_axi(comm, 10e-3, 6e-3, (50e-6, 200e-6), mat, [[r, 0, 0] for r in radii])
    duration = 0.6e-3 / cs
    c_r = rayleigh_speed_ratio(nu) * cs
    dt = solver.default_time_step(0.9)
    rows = run(
        solver, int((radii[-1] / c_r + 1.5 * duration) / dt), dt, _Pulse(100.0, 0.3e-3, duration)
    )
    t, uz = rows[:, 0], rows[:, -radii.size :]
    arrivals = [_peak_time(t, uz[:, j]) for j in range(radii.size)]
    speed = np.polyfit(arrivals, radii, 1)[0]
    assert speed == pytest.approx(c_r, rel=0.02)


@pytest.mark.parametrize("nu", [0.3, 0.499])
def test_slow_ramp_gives_the_boussinesq_displacement(comm, nu):
    # a = 1 mm disk on a cylinder 20 a wide and deep, fixed base, traction-free absorbing
    # side; h = a/6 at the face. Reference: Boussinesq's 2 (1 - nu^2) p a / E less the
    # half-space displacement at the base's depth H, which the fixed base removes (first
    # order in a/H: a (3 - 2 nu) / (4 (1 - nu) H) of it, 4.3 % and 5.0 %). Measured: 0.972 and
    # 0.963 of Boussinesq, +1.5 % and +1.4 % from the corrected reference (the free side's
    # far field adds a / (2 R) = 2.5 % at most); h = a/12 changes it by 0.2 %: 2 %
    a, H = 1e-3, 20e-3
    mat = ElasticMaterial(1.0e5, nu, 1000.0)
    solver = make_axi(
        comm,
        H,
        H,
        (a / 6, a),
        mat,
        [[0.0, 0.0, 0.0]],
        grading=(3 * a, 1.1),
        boundary_sides="absorbing",
        boundary_bottom="fixed",
    )
    w = ramped_centre_displacement(solver, UniformDiskLoad(10.0, radius_m=a), depth=H)
    boussinesq = 2 * (1 - nu**2) * 10.0 * a / 1.0e5
    base = a * (3 - 2 * nu) / (4 * (1 - nu) * H)
    assert w == pytest.approx(boussinesq * (1 - base), rel=0.02)


@pytest.mark.parametrize("bulk_viscosity", [0.0, 0.06])
def test_energy_conserved_without_load_or_dashpots(comm, bulk_viscosity):
    solver = make_axi(
        comm,
        3e-3,
        2e-3,
        (125e-6, 250e-6),
        boundary_sides="fixed",
        boundary_bottom="fixed",
        bulk_viscosity=bulk_viscosity,
    )
    solver.set_time_step(solver.default_time_step(0.9))
    x = solver.V.tabulate_dof_coordinates()[: solver.n_own // 2]
    u0 = np.zeros((x.shape[0], 2))
    u0[:, 1] = 1e-6 * np.cos(np.pi * x[:, 0] / 6e-3) * np.sin(np.pi * x[:, 1] / 2e-3)
    assert_free_vibration_conserves_energy(solver, u0, bulk_viscosity)


def test_energy_balance_under_load(comm):
    solver = make_axi(comm, 3e-3, 2e-3, (250e-6, 250e-6), bulk_viscosity=0.06)
    rows = run(solver, 400, load=CASE1_LOAD)
    ke, se, w, d, b = rows[:, 3], rows[:, 4], rows[:, 5], rows[:, 6], rows[:, 7]
    assert w.max() > 0 and d.max() > 0 and b.max() > 0
    assert np.abs(ke + se + d + b - w).max() <= 1e-10 * w.max()


def test_agrees_with_the_3d_block(comm):
    # case 1's load on a 6 x 6 x 2 mm block (quarter model) and on its inscribed cylinder,
    # both with 125 um at the face, to 0.3 ms: the P waves the square's corners reflect are
    # absorbed, the Rayleigh wave has not reached the side. Measured L2 differences of the
    # r = 0.5 and 1 mm probes: below 1 % (the two meshes differ in the r direction only by
    # the 3D grid's x-y lines; at r = 0 the hexahedra's axis node differs more)
    probes = [[r, 0.0, 0.0] for r in (0.5e-3, 1e-3)]
    kw = dict(bulk_viscosity=0.06)
    block = make_solver(
        comm, (6e-3, 6e-3, 2e-3), (125e-6, 200e-6), True, probe_points_m=probes, **kw
    )
    axi = make_axi(comm, 3e-3, 2e-3, (125e-6, 200e-6), probes=probes, **kw)
    dt = min(block.default_time_step(), axi.default_time_step())
    n = int(0.3e-3 / dt)
    a, b = run(block, n, dt, CASE1_LOAD), run(axi, n, dt, CASE1_LOAD)
    for col in (-2, -1):
        rel = np.linalg.norm(b[:, col] - a[:, col]) / np.linalg.norm(a[:, col])
        print(f"r = {probes[col][0]:.4g} m: axisymmetric vs 3D L2 difference {rel:.4f}")
        assert rel < 0.02


def test_one_and_two_ranks_agree(comm):
    if comm.size == 1:
        pytest.skip("compares COMM_SELF with COMM_WORLD: runs in the 2-rank session")
    kw = dict(bulk_viscosity=0.06, probes=[[0.0, 0, 0], [1e-3, 0, 0]])
    serial = run(
        make_axi(MPI.COMM_SELF, 3e-3, 2e-3, (250e-6, 250e-6), **kw), 300, 1.5e-6, CASE1_LOAD
    )
    parallel = run(make_axi(comm, 3e-3, 2e-3, (250e-6, 250e-6), **kw), 300, 1.5e-6, CASE1_LOAD)
    for col in range(1, serial.shape[1]):
        scale = np.abs(serial[:, col]).max()
        np.testing.assert_allclose(parallel[:, col], serial[:, col], rtol=0, atol=1e-10 * scale)


@pytest.mark.parametrize(
    "model, extra, message",
    [
        ("sph", ['sph.geometry="3d"'], "needs the substrate's geometry"),
        ("ancm-ga", [], "runs on '3d' only"),
        ("ancm", ["run.quarter=true"], "has no meaning"),
    ],
)
def test_what_the_axisymmetric_model_refuses(comm, shared_tmp, model, extra, message):
    with pytest.raises(CaseError, match=message):
        case = load_case(REPO / "cases/case1.toml", [*COARSE, AXI, *extra])
        run_case(case, model, shared_tmp / "refused", comm, verbose=False)


@pytest.mark.parametrize("model", ["ancm", "ancm-rw"])
def test_case_runs_axisymmetric(comm, shared_tmp, model):
    case = load_case(REPO / "cases/case1.toml", [*COARSE, AXI, "run.end_time_s=2e-4"])
    out = shared_tmp / model
    summary = run_case(case, model, out, comm, verbose=False)
    assert summary["complete"] and summary["energy_balance_error"] < 1e-10
    # the equal-area cylinder: R = 6 mm / sqrt(pi) = 3.385 mm, 9 columns of 375 um (the last
    # 385 um), 4 layers
    assert summary["n_dofs"] == 2 * (9 + 1) * (4 + 1)
    if comm.rank == 0:
        with h5py.File(out / "section.h5") as f:
            assert f["y_m"][0] == 0.0 and f["u_z"].shape[0] == 2  # the ray y >= 0
            assert np.abs(f["u_z"][()]).max() > 0
        with h5py.File(out / "history.h5") as f:
            assert f.attrs["substrate.geometry"] == "axisymmetric"
        assert json.loads((out / "summary.json").read_text())["complete"]
        assert (out / "fields.xdmf").read_text().count("<Time ") == 4


@pytest.mark.parametrize("choice", ["equal-area", "inscribed"])
def test_cylinder_radius(comm, choice):
    case = load_case(REPO / "cases/case1.toml", [AXI, f'substrate.axisymmetric_radius="{choice}"'])
    _, _, info = AxisymmetricSolver.build_mesh(case, comm)
    expected = 7.5e-3 if choice == "inscribed" else math.sqrt(15e-3 * 15e-3 / math.pi)
    assert info.x_range_m[1] == pytest.approx(expected, rel=1e-12)
    widths = np.diff(info.x_lines_m)
    # h everywhere but the outermost element, which takes the remainder (8.46 mm = 67 h + ...)
    np.testing.assert_allclose(widths[:-1], 125e-6, rtol=1e-9)
    assert 125e-6 - 1e-12 <= widths[-1] < 250e-6
    assert info.layer_heights_m[0] == pytest.approx(125e-6, rel=1e-12)


def test_case_script_and_sweep_run_axisymmetric(comm, shared_tmp):
    from ancm_fenicsx.cli import main as cli_main
    from ancm_fenicsx.study.sweep import plan, sweep

    argv = [str(REPO / "cases/case1.toml"), "--out", str(shared_tmp / "cli"), "--quiet"]
    argv += [
        "--t-end",
        "1e-4",
        *[f"--set={o}" for o in COARSE],
        "--set=substrate.geometry=axisymmetric",
    ]
    assert cli_main(["run", *argv]) == 0
    overrides = {k: tomllib.loads(f"v = {v}")["v"] for k, v in (o.split("=", 1) for o in COARSE)}
    overrides.update({"substrate.geometry": "axisymmetric", "run.end_time_s": 1e-4})
    specs = plan(REPO / "cases/case1.toml", E=[2e4, 1e5], overrides=overrides, models=["ancm"])
    results = sweep(specs, out=shared_tmp / "sweep", comm=comm, verbose=False)
    assert [r.complete for r in results] == [True, True]
    # the softer substrate is depressed more under the same load
    depression = [r.history["probes/uz"][:, 0].max() for r in results]
    assert depression[0] > 2 * depression[1]
