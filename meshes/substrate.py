"""The graded hexahedral substrate block, built with gmsh on rank 0 and distributed by dolfinx.

Geometry (SI units, metres): the impact face is the plane z = 0 and the solid occupies
0 <= z <= height_m, so z points into the substrate (the paper's impact direction). The full
model covers |x| <= length_m / 2, |y| <= width_m / 2; the quarter model 0 <= x, 0 <= y with the
symmetry planes x = 0 and y = 0 tagged.

The in-plane element size is ``h_top_m`` (uniform in x and y). Vertically, layer heights grow
linearly from ``h_top_m`` at the impact face to at most ``h_bottom_m`` at the bottom: the number
of layers is n = ceil(2 H / (h_top + h_bottom)) and the bottom layer is 2 H / n - h_top, so the
face layer keeps exactly ``h_top_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FACET_TAGS", "MeshInfo", "build_substrate_mesh", "layer_heights"]

#: Facet tags of the substrate block.
FACET_TAGS: dict[str, int] = {"impact": 1, "bottom": 2, "side": 3, "symmetry_x": 4, "symmetry_y": 5}


@dataclass(frozen=True)
class MeshInfo:
    """What the mesh is, for logs and output metadata."""

    n_cells_global: int
    nx: int
    ny: int
    nz: int
    hx_m: float
    hy_m: float
    layer_heights_m: tuple[float, ...]
    quarter: bool
    x_range_m: tuple[float, float]
    y_range_m: tuple[float, float]
    height_m: float


def layer_heights(height_m: float, h_top_m: float, h_bottom_m: float) -> np.ndarray:
    """Heights of the element layers from the impact face (first) to the bottom (last) [m]."""
    n = max(1, math.ceil(2.0 * height_m / (h_top_m + h_bottom_m) - 1e-9))
    h_last = 2.0 * height_m / n - h_top_m
    if n == 1:
        return np.array([height_m])
    if h_last <= 0.0:  # a block thinner than the grading asks for: uniform layers
        n = max(1, math.ceil(height_m / h_top_m - 1e-9))
        return np.full(n, height_m / n)
    h = np.linspace(h_top_m, h_last, n)
    return h * (height_m / h.sum())  # removes round-off only


def build_substrate_mesh(
    comm,
    length_m: float,
    width_m: float,
    height_m: float,
    h_top_m: float,
    h_bottom_m: float,
    quarter: bool = False,
):
    """Build the block on rank 0 with gmsh and distribute it over ``comm``.

    Returns:
        ``(mesh, facet_tags, info)``: the dolfinx mesh, a facet MeshTags with :data:`FACET_TAGS`
        and a :class:`MeshInfo`.
    """
    import gmsh
    from dolfinx.io import gmshio

    x0, x1 = (0.0, length_m / 2) if quarter else (-length_m / 2, length_m / 2)
    y0, y1 = (0.0, width_m / 2) if quarter else (-width_m / 2, width_m / 2)
    nx = max(1, round((x1 - x0) / h_top_m))
    ny = max(1, round((y1 - y0) / h_top_m))
    dz = layer_heights(height_m, h_top_m, h_bottom_m)
    if comm.rank == 0:
        gmsh.initialize(interruptible=False) if _gmsh_takes_interruptible() else gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("substrate")
        geo = gmsh.model.geo
        p = [geo.addPoint(x, y, 0.0) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        lines = [geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
        loop = geo.addCurveLoop(lines)
        face = geo.addPlaneSurface([loop])
        for i, line in enumerate(lines):
            geo.mesh.setTransfiniteCurve(line, (nx if i % 2 == 0 else ny) + 1)
        geo.mesh.setTransfiniteSurface(face)
        geo.mesh.setRecombine(2, face)
        heights = list(np.cumsum(dz) / height_m)
        heights[-1] = 1.0
        geo.extrude([(2, face)], 0.0, 0.0, height_m, [1] * len(dz), heights, recombine=True)
        geo.synchronize()
        volumes = [tag for dim, tag in gmsh.model.getEntities(3)]
        gmsh.model.addPhysicalGroup(3, volumes, 1)
        groups: dict[int, list[int]] = {v: [] for v in FACET_TAGS.values()}
        tol = 1e-6 * max(length_m, width_m, height_m)
        for _, tag in gmsh.model.getEntities(2):
            bx0, by0, bz0, bx1, by1, bz1 = gmsh.model.getBoundingBox(2, tag)
            if abs(bz1 - 0.0) < tol and abs(bz0 - 0.0) < tol:
                groups[FACET_TAGS["impact"]].append(tag)
            elif abs(bz0 - height_m) < tol and abs(bz1 - height_m) < tol:
                groups[FACET_TAGS["bottom"]].append(tag)
            elif quarter and abs(bx0) < tol and abs(bx1) < tol:
                groups[FACET_TAGS["symmetry_x"]].append(tag)
            elif quarter and abs(by0) < tol and abs(by1) < tol:
                groups[FACET_TAGS["symmetry_y"]].append(tag)
            else:
                groups[FACET_TAGS["side"]].append(tag)
        for value, tags in groups.items():
            if tags:
                gmsh.model.addPhysicalGroup(2, tags, value)
        gmsh.model.mesh.generate(3)
    mesh, _, facet_tags = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=3)
    if comm.rank == 0:
        gmsh.finalize()
    # gmsh's transfinite interpolation leaves ~1e-13 relative noise on the node coordinates
    # (-2.5000000000005e-4 for -2.5e-4): snap every node to its grid line, so that all cells of a
    # layer are the same box (the structured operator relies on it) to the last bit
    geo = mesh.geometry.x
    for axis, lines in enumerate(
        (
            x0 + (x1 - x0) * np.arange(nx + 1) / nx,
            y0 + (y1 - y0) * np.arange(ny + 1) / ny,
            np.concatenate([[0.0], np.cumsum(dz)[:-1], [height_m]]),
        )
    ):
        nearest = np.abs(geo[:, axis, None] - lines[None, :]).argmin(axis=1)
        geo[:, axis] = lines[nearest]
    n_cells = mesh.topology.index_map(3).size_global
    info = MeshInfo(
        n_cells_global=n_cells,
        nx=nx,
        ny=ny,
        nz=len(dz),
        hx_m=(x1 - x0) / nx,
        hy_m=(y1 - y0) / ny,
        layer_heights_m=tuple(float(h) for h in dz),
        quarter=quarter,
        x_range_m=(x0, x1),
        y_range_m=(y0, y1),
        height_m=height_m,
    )
    if n_cells != nx * ny * len(dz):
        raise RuntimeError(f"gmsh made {n_cells} cells, expected {nx * ny * len(dz)} hexahedra")
    return mesh, facet_tags, info


def _gmsh_takes_interruptible() -> bool:
    import inspect

    import gmsh

    return "interruptible" in inspect.signature(gmsh.initialize).parameters
