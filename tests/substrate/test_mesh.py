"""The substrate mesh: the uniform block, its in-plane grading, and what the cases may ask of it."""

from __future__ import annotations

import math

import dolfinx.fem
import numpy as np
import pytest
import ufl
from mpi4py import MPI

from ancm_fenicsx import compat
from ancm_fenicsx.config import CaseError, load_case
from ancm_fenicsx.loads.case_load import case_pressure_load
from ancm_fenicsx.substrate.operator import make_operator
from meshes.substrate import build_substrate_mesh, graded_lines
from tests.conftest import REPO

from .test_operator import GEL, pseudo_random


def test_paper_mesh_sizes_layers_and_tags(comm):
    """The paper's block (section 2.2) as the quarter model: 15 x 15 x 4.5 mm, 125 um at the
    impact face graded to at most 200 um at the bottom; every boundary tagged once."""
    from meshes.substrate import FACET_TAGS, layer_heights

    L, W, H, h_top, h_bottom = 15e-3, 15e-3, 4.5e-3, 125e-6, 200e-6
    mesh, tags, info = build_substrate_mesh(comm, L, W, H, h_top, h_bottom, quarter=True)
    dz = np.asarray(info.layer_heights_m)
    assert dz[0] == pytest.approx(h_top, rel=1e-12) and dz.max() <= h_bottom
    assert np.all(np.diff(dz) > 0) and dz.sum() == pytest.approx(H, rel=1e-12)
    np.testing.assert_allclose(dz, layer_heights(H, h_top, h_bottom), rtol=1e-12)
    assert (info.nx, info.ny, info.nz) == (60, 60, 28)
    assert info.n_cells_global == 100_800  # the full model: 4 x = 403,200 hexahedra
    n_local = mesh.topology.index_map(3).size_local
    assert comm.allreduce(n_local, MPI.SUM) == info.n_cells_global
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags)
    one = dolfinx.fem.Constant(mesh, 1.0)
    expected = {
        "impact": L / 2 * W / 2,
        "bottom": L / 2 * W / 2,
        "side": (L / 2 + W / 2) * H,  # x = L/2 and y = W/2
        "symmetry_x": W / 2 * H,
        "symmetry_y": L / 2 * H,
    }
    total = dolfinx.fem.assemble_scalar(dolfinx.fem.form(one * ds))
    assert comm.allreduce(total, MPI.SUM) == pytest.approx(sum(expected.values()), rel=1e-12)
    for name, area in expected.items():
        got = dolfinx.fem.assemble_scalar(dolfinx.fem.form(one * ds(FACET_TAGS[name])))
        assert comm.allreduce(got, MPI.SUM) == pytest.approx(area, rel=1e-12), name


@pytest.mark.serial
@pytest.mark.parametrize("start_m", [3.5e-3, 5.0e-3, 6.9e-3])
@pytest.mark.parametrize("ratio, h_max_m", [(1.2, 0.0), (1.1, 0.0), (1.3, 0.5e-3)])
def test_graded_lines(start_m, ratio, h_max_m):
    h, half = 125e-6, 7.5e-3
    x = graded_lines(half, h, start_m, ratio, h_max_m)
    w = np.diff(x)
    n_core = math.ceil(start_m / h - 1e-9)
    assert x[0] == 0.0 and x[-1] == half
    np.testing.assert_allclose(x[: n_core + 1], h * np.arange(n_core + 1), rtol=0, atol=1e-18)
    graded = w[n_core:]
    # growth by at most `ratio` from the core's h on, and never coarser than the cap
    growth = np.concatenate([[graded[0] / h], graded[1:] / graded[:-1]])
    assert np.all(growth >= 1 - 1e-12) and np.all(growth <= ratio * (1 + 1e-12))
    if h_max_m:
        assert graded.max() <= h_max_m * (1 + 1e-12)
    assert w.size <= round(half / h)  # never finer than the uniform mesh


@pytest.mark.serial
def test_graded_lines_without_grading_are_uniform():
    x = graded_lines(7.5e-3, 125e-6)
    np.testing.assert_allclose(np.diff(x), 125e-6, rtol=1e-12)


@pytest.mark.parametrize("quarter", [False, True])
def test_graded_mesh_is_boxes_and_the_structured_operator_holds(comm, quarter):
    size, h = (6e-3, 5e-3, 1.0e-3), (125e-6, 250e-6)
    mesh, tags, info = build_substrate_mesh(
        comm, *size, *h, quarter, grading_start_m=1.0e-3, grading_ratio=1.25
    )
    x = np.asarray(info.x_lines_m)
    assert info.n_cells_global == (len(info.x_lines_m) - 1) * (len(info.y_lines_m) - 1) * info.nz
    assert x[0] == (0.0 if quarter else -3e-3) and x[-1] == 3e-3
    # the mesh nodes sit exactly on the lines, and the impact face has the block's area
    geo = mesh.geometry.x
    on_line = np.isin(geo[:, 0], x).all() and np.isin(geo[:, 1], info.y_lines_m).all()
    assert comm.allreduce(bool(on_line), MPI.LAND)
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags)
    one = dolfinx.fem.Constant(mesh, 1.0)
    area = comm.allreduce(dolfinx.fem.assemble_scalar(dolfinx.fem.form(one * ds(1))), MPI.SUM)
    assert area == pytest.approx((x[-1] - x[0]) * (info.y_lines_m[-1] - info.y_lines_m[0]))
    # several column widths: still boxes, still the assembled K u to round-off
    V = compat.vector_space(mesh, "Lagrange", 1)
    u = pseudo_random(V)
    a = make_operator("assembled", u, GEL.shear_modulus_Pa, GEL.bulk_modulus_Pa)
    s = make_operator("structured", u, GEL.shear_modulus_Pa, GEL.bulk_modulus_Pa)
    ka = a.apply().copy()
    diff = comm.allreduce(float(np.abs(s.apply() - ka).max(initial=0.0)), MPI.MAX)
    scale = comm.allreduce(float(np.abs(ka).max(initial=0.0)), MPI.MAX)
    assert scale > 0 and diff < 1e-12 * scale
    assert s.n_types > info.nz  # one matrix per (width, depth, height), not per layer


@pytest.mark.serial
@pytest.mark.parametrize(
    "setting, message",
    [
        (
            "substrate.grading_start_m=2.0e-3",
            r"grading_start_m = 0.002: \[load\] model = .analytical. reaches r = 0.0032",
        ),  # eq. (3) reaches 3.2 mm
        ("substrate.grading_start_m=0", "must be positive"),
        ("substrate.grading_ratio=1.0", "must lie in"),
    ],
)
def test_grading_inside_the_wetted_radius_is_refused(setting, message):
    with pytest.raises(CaseError, match=message):
        case = load_case(REPO / "cases/case1.toml", [setting])
        case_pressure_load(case)
