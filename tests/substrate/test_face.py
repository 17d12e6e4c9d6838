"""The impact face's node maps (:class:`ImpactFace` gather/scatter: the SPH coupling's path from
the substrate's dofs to the face nodes and back) against the dof coordinates."""

from __future__ import annotations

import numpy as np
import pytest

from .test_solver import make_solver


def _linear_field(xyz: np.ndarray, scale: float) -> np.ndarray:
    """A different linear function of the coordinates per component, shape (n, 3)."""
    x, y, z = xyz.T
    return scale * np.stack([x + 2 * y, 3 * x - y + z, 5 * y - 2 * x], axis=1)


@pytest.mark.parametrize("quarter", [False, True])
def test_gather_reads_every_component_of_the_face_nodes(comm, quarter):
    # u and v set from the dof coordinates: gathering the face nodes' (u, v) is then their
    # closed form at those nodes' coordinates, exactly (a copy: rtol 0)
    solver = make_solver(comm, (4e-3, 4e-3, 1e-3), (500e-6, 500e-6), quarter)
    face = solver.face
    n_owned = solver.V.dofmap.index_map.size_local
    xyz = solver.V.tabulate_dof_coordinates()[:n_owned]
    u, v = _linear_field(xyz, 1e-3).ravel(), _linear_field(xyz, -2.0).ravel()
    out = np.full((face.owned_nodes.size, 6), np.nan)
    face.gather(u, v, out)
    nodes_xyz = xyz[face.owned_nodes]
    assert face.owned_nodes.size > 0 or comm.size > 1
    np.testing.assert_array_equal(face.owned_xy_m, nodes_xyz[:, :2])
    np.testing.assert_allclose(nodes_xyz[:, 2], 0.0, atol=1e-15)  # on z = 0 (measured 2e-20)
    np.testing.assert_array_equal(out[:, :3], _linear_field(nodes_xyz, 1e-3))
    np.testing.assert_array_equal(out[:, 3:], _linear_field(nodes_xyz, -2.0))


def test_scatter_writes_the_face_nodes_rows_and_keeps_the_rest(comm):
    solver = make_solver(comm, (4e-3, 4e-3, 1e-3), (500e-6, 500e-6))
    face = solver.face
    n_dofs = 3 * solver.V.dofmap.index_map.size_local
    rng = np.random.default_rng(comm.rank)
    rows = rng.normal(size=(face.owned_nodes.size, 3))
    out = np.full(n_dofs, 7.0)
    face.scatter(rows, out)
    expected = np.full((n_dofs // 3, 3), 7.0)
    expected[face.owned_nodes] = rows
    np.testing.assert_array_equal(out, expected.ravel())


@pytest.mark.parametrize("quarter", [False, True])
def test_the_face_nodes_and_their_z_mask_are_the_owned_nodes_on_z_0(comm, quarter):
    # the reference: the owned dof coordinates with z = 0 to round-off (the face's nodes are at
    # |z| < 1e-19 m, the next layer at 500e-6 m); the mask weighs the surface force's diagnostic
    solver = make_solver(comm, (4e-3, 4e-3, 1e-3), (500e-6, 500e-6), quarter)
    face = solver.face
    n_owned = solver.V.dofmap.index_map.size_local
    xyz = solver.V.tabulate_dof_coordinates()[:n_owned]
    on_face = np.flatnonzero(np.abs(xyz[:, 2]) < 1e-12)
    np.testing.assert_array_equal(np.sort(face.owned_nodes), on_face)
    np.testing.assert_array_equal(face.owned_dofs, 3 * face.owned_nodes[:, None] + np.arange(3))
    expected = np.zeros((n_owned, 3))
    expected[on_face, 2] = 1.0
    np.testing.assert_array_equal(face.z_dof_mask, expected.ravel())
