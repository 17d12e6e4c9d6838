"""Every dolfinx call whose spelling differs between dolfinx 0.5 (Debian 12) and 0.9 (Debian 13).

Nothing else in the package may branch on the dolfinx version: new differences go here.
"""

from __future__ import annotations

import dolfinx
import dolfinx.fem
import dolfinx.geometry
import numpy as np

__all__ = [
    "DOLFINX_VERSION",
    "bounding_box_tree",
    "candidate_cells",
    "cell_geometry_nodes",
    "colliding_cells",
    "interpolation_points",
    "petsc_vector",
    "scalar_space",
    "vector_space",
]

DOLFINX_VERSION: tuple[int, int] = tuple(int(p) for p in dolfinx.__version__.split(".")[:2])
_NEW = DOLFINX_VERSION >= (0, 8)


def vector_space(mesh, family: str, degree: int):
    """A vector-valued (gdim components) Lagrange-type function space."""
    if _NEW:
        return dolfinx.fem.functionspace(mesh, (family, degree, (mesh.geometry.dim,)))
    return dolfinx.fem.VectorFunctionSpace(mesh, (family, degree))


def scalar_space(mesh, family: str, degree: int):
    """A scalar function space."""
    if _NEW:
        return dolfinx.fem.functionspace(mesh, (family, degree))
    return dolfinx.fem.FunctionSpace(mesh, (family, degree))


def petsc_vector(function):
    """The PETSc vector (ghosted, sharing memory with ``function.x.array``) of a Function."""
    if _NEW:
        return function.x.petsc_vec
    return function.vector


def interpolation_points(space) -> np.ndarray:
    """Reference interpolation points of a space's element."""
    points = space.element.interpolation_points
    return points() if callable(points) else points


def cell_geometry_nodes(mesh) -> np.ndarray:
    """The geometry dofmap as a 2D array (cells x nodes per cell)."""
    dofmap = mesh.geometry.dofmap
    if isinstance(dofmap, np.ndarray):
        return dofmap
    return dofmap.array.reshape(-1, len(dofmap.links(0)))


def bounding_box_tree(mesh, dim: int, entities: np.ndarray):
    """A bounding-box tree over the given local entities."""
    if _NEW:
        return dolfinx.geometry.bb_tree(mesh, dim, entities)
    return dolfinx.geometry.BoundingBoxTree(mesh, dim, entities)


def _candidates(tree, points: np.ndarray):
    if _NEW:
        return dolfinx.geometry.compute_collisions_points(tree, points)
    return dolfinx.geometry.compute_collisions(tree, points)


def candidate_cells(tree, points: np.ndarray) -> list[np.ndarray]:
    """For each point (n, 3), the local cells (from ``tree``) whose bounding box holds it."""
    candidates = _candidates(tree, points)
    return [candidates.links(i) for i in range(points.shape[0])]


def colliding_cells(mesh, tree, points: np.ndarray) -> list[np.ndarray]:
    """For each point (n, 3), the local cells (from ``tree``) that contain it."""
    cells = dolfinx.geometry.compute_colliding_cells(mesh, _candidates(tree, points), points)
    return [cells.links(i) for i in range(points.shape[0])]
