"""The structured internal-force operator against the assembled dolfinx one and closed forms."""

from __future__ import annotations

import dolfinx.fem
import numpy as np
import pytest
from mpi4py import MPI

from ancm_fenicsx import compat
from ancm_fenicsx.config import load_case
from ancm_fenicsx.loads.case_load import case_pressure_load
from ancm_fenicsx.runner import build_solver
from ancm_fenicsx.substrate.material import ElasticMaterial
from ancm_fenicsx.substrate.operator import hexahedron_stiffness, make_operator
from meshes.substrate import build_substrate_mesh
from tests.conftest import REPO

from .test_solver import CASE1_LOAD, make_solver, run

GEL = ElasticMaterial(47400.0, 0.499, 1000.0)  # case 1: kappa / mu = 500


def pseudo_random(V) -> dolfinx.fem.Function:
    """A field that is rough (all of K is exercised) and a function of position only, so that
    it is the same field however the mesh is partitioned."""
    u = dolfinx.fem.Function(V)
    freq = np.array([12.9898, 78.233, 37.719])[:, None] * 1e4
    u.interpolate(lambda x: (np.sin(freq * x + np.arange(3)[:, None]) * 43758.5453) % 1.0 - 0.5)
    u.x.scatter_forward()
    return u


@pytest.mark.parametrize("volumetric", ["reduced", "full"])
@pytest.mark.parametrize("quarter", [False, True])
def test_structured_equals_assembled(comm, quarter, volumetric):
    # graded in z (4 layer heights): the operator holds one element matrix per layer
    mesh, _, info = build_substrate_mesh(comm, 3e-3, 2e-3, 1.5e-3, 250e-6, 500e-6, quarter)
    assert len(set(info.layer_heights_m)) > 2
    V = compat.vector_space(mesh, "Lagrange", 1)
    u = pseudo_random(V)
    mu, kappa = GEL.shear_modulus_Pa, GEL.bulk_modulus_Pa
    assembled = make_operator("assembled", u, mu, kappa, volumetric)
    structured = make_operator("structured", u, mu, kappa, volumetric)
    assert 1 <= structured.n_types <= len(set(info.layer_heights_m))  # one matrix per layer
    ka = assembled.apply().copy()
    ks = structured.apply()
    # the round-off floor of a sum is eps x the sum of |terms|; with a rough u of unit size that
    # is eps x max|K u| up to the number of terms (81 per row): 1e-12 leaves a factor 50 over it
    diff = comm.allreduce(float(np.abs(ks - ka).max(initial=0.0)), MPI.MAX)
    scale = comm.allreduce(float(np.abs(ka).max(initial=0.0)), MPI.MAX)
    assert scale > 0 and diff < 1e-12 * scale
    # the element-wise Gershgorin bound is an upper bound of the assembled row sums
    bound_s, bound_a = structured.row_abs_sum_bound(), assembled.row_abs_sum_bound()
    ok = bool(np.all(bound_s >= bound_a * (1.0 - 1e-12)))
    assert comm.allreduce(ok, MPI.LAND)


@pytest.mark.serial
@pytest.mark.parametrize("volumetric", ["reduced", "full"])
def test_element_matrix_energy_of_a_uniform_strain(volumetric):
    # for u = G x (G constant), both Gauss rules are exact: u^T K_e u = V (2 mu |dev eps|^2 +
    # kappa tr(eps)^2); and the 6 rigid-body modes carry no force
    h = np.array([125e-6, 125e-6, 160e-6])
    ke = hexahedron_stiffness(np.diag(h), GEL.shear_modulus_Pa, GEL.bulk_modulus_Pa, volumetric)
    k = np.arange(8)
    x = np.stack([k & 1, (k >> 1) & 1, (k >> 2) & 1], axis=1) * h
    rng = np.random.default_rng(7)
    for _ in range(5):
        grad = rng.normal(size=(3, 3))
        eps = 0.5 * (grad + grad.T)
        dev = eps - np.trace(eps) / 3 * np.eye(3)
        ue = (x @ grad.T).ravel()
        energy = h.prod() * (
            2 * GEL.shear_modulus_Pa * np.sum(dev * dev) + GEL.bulk_modulus_Pa * np.trace(eps) ** 2
        )
        assert ue @ ke @ ue == pytest.approx(energy, rel=1e-12)
    for spin in (np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0]]), np.eye(3)[[1, 2, 0]] - np.eye(3)):
        rigid = [np.tile(e, 8) for e in np.eye(3)]
        rigid.append((x @ (spin - spin.T).T).ravel())
        for r in rigid:
            assert np.abs(ke @ r).max() < 1e-12 * np.abs(ke).max() * np.abs(r).max()
    assert np.allclose(ke, ke.T, rtol=0, atol=1e-14 * np.abs(ke).max())


def test_structured_refuses_a_distorted_mesh(comm):
    mesh, _, _ = build_substrate_mesh(comm, 2e-3, 2e-3, 1e-3, 250e-6, 250e-6)
    geo = mesh.geometry.x
    inner = (np.abs(geo[:, 0]) < 0.5e-3) & (np.abs(geo[:, 1]) < 0.5e-3) & (geo[:, 2] > 0.1e-3)
    geo[inner, 0] += 30e-6 * np.sin(1e4 * geo[inner, 2])  # no longer parallelepipeds
    V = compat.vector_space(mesh, "Lagrange", 1)
    u = dolfinx.fem.Function(V)
    with pytest.raises(ValueError, match="parallelepiped"):
        make_operator("structured", u, 1.0, 1.0)


@pytest.mark.parametrize(
    "boundary, quarter, bulk_viscosity",
    [("absorbing", False, 0.06), ("fixed", False, 0.0), ("absorbing", True, 0.06)],
)
def test_histories_agree_between_operators(comm, boundary, quarter, bulk_viscosity):
    kw = dict(
        quarter=quarter,
        boundary_sides=boundary,
        boundary_bottom=boundary,
        bulk_viscosity=bulk_viscosity,
        probe_points_m=[[0.0, 0, 0], [0.5e-3, 0, 0], [1e-3, 0, 0]],
    )
    size, h = (6e-3, 6e-3, 2e-3), (250e-6, 400e-6)
    a = make_solver(comm, size, h, operator="assembled", **kw)
    s = make_solver(comm, size, h, operator="structured", **kw)
    assert s.stable.power_s == pytest.approx(a.stable.power_s, rel=1e-9)
    dt = a.default_time_step()
    ha, hs = run(a, 200, dt, CASE1_LOAD), run(s, 200, dt, CASE1_LOAD)
    absent = {6} if boundary == "fixed" else set()  # no dashpots: nothing absorbed
    absent |= {7} if bulk_viscosity == 0 else set()  # no bulk-viscous work
    for col in range(1, ha.shape[1]):
        scale = np.abs(ha[:, col]).max()
        if col in absent:
            assert scale == 0 and np.all(hs[:, col] == 0)
            continue
        assert scale > 0
        np.testing.assert_allclose(hs[:, col], ha[:, col], rtol=0, atol=1e-10 * scale)


@pytest.mark.slow
def test_case1_histories_agree_between_operators(comm):
    # the paper's mesh (quarter model, 100,800 hexahedra), the case file's settings, 200 steps
    case = load_case(REPO / "cases/case1.toml", {"run.quarter": True})
    load = case_pressure_load(case)
    histories = {}
    for name in ("assembled", "structured"):
        solver, _ = build_solver(case.with_overrides({"run.operator": name}), comm)
        histories[name] = run(solver, 200, 0.5e-6, load, case.load.quadrature_degree)
    a, s = histories["assembled"], histories["structured"]
    for col in range(1, a.shape[1]):
        scale = np.abs(a[:, col]).max()
        assert scale > 0
        np.testing.assert_allclose(s[:, col], a[:, col], rtol=0, atol=1e-10 * scale)
