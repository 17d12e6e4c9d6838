"""The field outputs against closed forms: the point locator, the section sampler, fields.xdmf.

A displacement linear in x (u = A x + b) is represented exactly by the trilinear elements, and
its von Mises stress is a constant in closed form, so every sampled or written value has an
exact reference that owes nothing to dolfinx's evaluation. Collective: every rank builds the
mesh and writes; rank 0 reads the files.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from ancm_fenicsx.config import load_case
from ancm_fenicsx.io.outputs import FieldOutputs
from ancm_fenicsx.runner import build_solver
from ancm_fenicsx.substrate.geometries import SOLVERS
from ancm_fenicsx.substrate.points import PointLocator
from tests.conftest import REPO, all_ranks_agree
from tests.helpers import QUARTER_BLOCK

A = np.array([[1e-3, 2e-4, -3e-4], [5e-4, -2e-3, 1e-4], [-1e-4, 3e-4, 4e-3]])
B = np.array([1e-6, -2e-6, 3e-6])
TIMES_S = (1e-5, 2e-5)


def _linear(x):
    return x @ A.T + B


def _von_mises_Pa(case) -> float:
    """sqrt(3/2 s:s), s = 2 mu dev(sym(A)): the closed form of a uniform strain."""
    s = case.substrate
    mu = s.youngs_modulus_Pa / (2.0 * (1.0 + s.poisson_ratio))
    eps = 0.5 * (A + A.T)
    dev = eps - np.trace(eps) / 3.0 * np.eye(3)
    return math.sqrt(1.5 * np.sum((2.0 * mu * dev) ** 2))


@pytest.fixture(scope="module")
def built():
    """The case and its solver, built by every rank together (module scope)."""
    case = load_case(REPO / "cases/case1.toml", QUARTER_BLOCK)
    solver, _ = build_solver(case, MPI.COMM_WORLD)
    return case, solver


def test_the_geometry_registry_names_the_solvers(built):
    case, solver = built
    assert set(SOLVERS) == {"3d", "axisymmetric"}
    assert type(solver) is SOLVERS[case.substrate.geometry] is SOLVERS["3d"]
    assert issubclass(SOLVERS["axisymmetric"], SOLVERS["3d"])


def test_every_point_is_owned_once_by_a_cell_that_holds_it(built, comm):
    _, solver = built
    mesh = solver.mesh
    rng = np.random.default_rng(5)  # the same points on every rank
    inside = rng.uniform([0, 0, 0], [4e-3, 4e-3, 2e-3], size=(400, 3))
    corners = np.array([[0, 0, 0], [4e-3, 4e-3, 2e-3], [0, 4e-3, 0], [375e-6, 375e-6, 375e-6]])
    points = np.vstack([inside, corners])  # and points on cell faces, edges and corners
    where = PointLocator(mesh, points)
    owned = np.zeros(points.shape[0], dtype=np.int64)
    owned[where.mine] = 1
    assert np.all(comm.allreduce(owned, op=MPI.SUM) == 1)  # each point by exactly one rank
    assert np.array_equal(where.owner[where.mine], np.full(where.mine.size, comm.rank))
    # the cell of each owned point holds it: every cell is an axis-aligned box of its nodes
    from ancm_fenicsx import compat

    nodes = mesh.geometry.x[compat.cell_geometry_nodes(mesh)[where.cells]]
    lo, hi = nodes.min(axis=1), nodes.max(axis=1)
    p = points[where.mine]
    assert np.all((lo - 1e-12 <= p) & (p <= hi + 1e-12))
    with pytest.raises(ValueError, match="outside the substrate"):  # on every rank
        PointLocator(mesh, np.array([[0.0, 0.0, -1e-4]]), "probe")


def test_the_outputs_of_a_linear_displacement_are_its_closed_form(built, comm, shared_tmp):
    case, solver = built
    xyz = solver.V.tabulate_dof_coordinates()  # owned and ghost dofs: no scatter needed
    u = solver.u_fn.x.array.reshape(-1, 3)
    u[:] = _linear(xyz)
    fields = FieldOutputs(solver, case, shared_tmp)
    for t in TIMES_S:
        fields.write(t)
    fields.close()
    n_cells = solver.mesh.topology.index_map(3).size_global
    vm = _von_mises_Pa(case)
    with all_ranks_agree(comm):
        if comm.rank == 0:
            _check_section(shared_tmp / "section.h5", vm)
            _check_xdmf(shared_tmp / "fields.xdmf", n_cells, vm)


def _check_section(path, vm):
    with h5py.File(path, "r") as f:
        y, z = f["y_m"][()], f["z_m"][()]
        np.testing.assert_array_equal(f["time_s"][()], TIMES_S)
        assert y[0] == 0.0 and y.min() >= 0.0  # the quarter model's half plane
        Y, Z = np.meshgrid(y, z)
        exact = _linear(np.column_stack([0.0 * Y.ravel(), Y.ravel(), Z.ravel()]))
        scale = np.abs(exact).max()
        for k in range(len(TIMES_S)):
            # trilinear interpolation of a linear field: exact to round-off (measured 5.6e-16
            # of the largest value; the von Mises stress 3.2e-15 relative)
            for name, c in (("u_y", 1), ("u_z", 2)):
                got = f[name][k].ravel()
                np.testing.assert_allclose(got, exact[:, c], rtol=0, atol=1e-13 * scale)
            np.testing.assert_allclose(f["von_mises"][k], vm, rtol=1e-12)


def _check_xdmf(path, n_cells, vm):
    root = ET.parse(path).getroot()
    mesh = root.find("./Domain/Grid[@Name='mesh']")
    topology = mesh.find("Topology")
    assert topology.get("TopologyType") == "Hexahedron"
    assert int(topology.get("NumberOfElements")) == n_cells

    def data(item):
        file_name, dataset = item.text.strip().split(":")
        with h5py.File(path.parent / file_name, "r") as f:
            return f[dataset][()]

    cells = data(topology.find("DataItem"))
    x = data(mesh.find("Geometry/DataItem"))
    assert cells.shape == (n_cells, 8) and x.shape[1] == 3
    assert np.unique(cells).size == x.shape[0]  # every node in some cell
    # each hexahedron spans a box of its 8 nodes; the boxes tile the 4 x 4 x 2 mm block
    corners = x[cells]
    volume = np.prod(corners.max(axis=1) - corners.min(axis=1), axis=1)
    assert volume.sum() == pytest.approx(4e-3 * 4e-3 * 2e-3, rel=1e-12)
    for name, center in (("displacement", "Node"), ("von_mises", "Cell")):
        series = root.findall(f"./Domain/Grid[@Name='{name}']/Grid")
        times = [float(g.find("Time").get("Value")) for g in series]
        assert times == list(TIMES_S), name
        for g in series:
            attribute = g.find("Attribute")
            assert attribute.get("Center") == center
            values = data(attribute.find("DataItem"))
            # measured: 9.7e-16 of the largest displacement, 4.7e-15 relative in von Mises
            if name == "displacement":  # at the nodes, exactly the linear field
                exact = _linear(x)
                np.testing.assert_allclose(values, exact, atol=1e-13 * np.abs(exact).max())
            else:
                assert values.shape == (n_cells, 1)
                np.testing.assert_allclose(values, vm, rtol=1e-12)
