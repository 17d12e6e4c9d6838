"""The graded substrate as an axisymmetric (r, z) section, built with gmsh on rank 0.

The block of :mod:`meshes.substrate` becomes a cylinder of radius ``radius_m`` (chosen by the
case: :func:`ancm_fenicsx.substrate.axisymmetric.cylinder_radius_m`) and the same height. The mesh
is the half-plane section 0 <= r <= radius_m, 0 <= z <= height_m (mesh coordinates x = r,
y = z; z points into the substrate, the impact face is z = 0), Q1 quadrilaterals on the same
lines as the 3D block's quarter model: ``graded_lines`` in r (uniform ``h_top_m`` up to
``grading_start_m``, then graded; without grading uniform, the last element taking the
remainder of the radius) and ``layer_heights`` in z (``h_top_m`` at the face growing
linearly to at most ``h_bottom_m``).

Facets are tagged with :data:`meshes.substrate.FACET_TAGS`: ``impact`` (z = 0), ``bottom``,
``side`` (r = radius_m) and ``axis`` (r = 0).
"""

from __future__ import annotations

import math

import numpy as np

from .substrate import FACET_TAGS, MeshInfo, _gmsh_takes_interruptible, graded_lines, layer_heights

__all__ = ["build_axisymmetric_mesh"]


def build_axisymmetric_mesh(
    comm,
    radius_m: float,
    height_m: float,
    h_top_m: float,
    h_bottom_m: float,
    grading_start_m: float = math.inf,
    grading_ratio: float = 1.2,
    h_side_m: float = math.inf,
):
    """Build the (r, z) section on rank 0 with gmsh and distribute it over ``comm``.

    Returns:
        ``(mesh, facet_tags, info)``: the dolfinx mesh (gdim 2), a facet MeshTags with
        :data:`~meshes.substrate.FACET_TAGS` and a :class:`~meshes.substrate.MeshInfo`
        (``geometry = "axisymmetric"``, ``nx`` radial columns, ``nz`` layers).
    """
    from dolfinx.io import gmshio

    r_lines = _radial_lines(radius_m, h_top_m, grading_start_m, grading_ratio, h_side_m)
    dz = layer_heights(height_m, h_top_m, h_bottom_m)
    z_lines = np.concatenate([[0.0], np.cumsum(dz)[:-1], [height_m]])
    n_r, n_z = len(r_lines) - 1, len(dz)
    if comm.rank == 0:
        _gmsh_rectangle(radius_m, height_m, n_r, n_z)
    import gmsh

    mesh, _, facet_tags = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=2)
    if comm.rank == 0:
        gmsh.finalize()
    x = mesh.geometry.x  # gmsh's uniform transfinite lines i -> the graded lines
    for axis, (extent, lines) in enumerate(((radius_m, r_lines), (height_m, z_lines))):
        index = np.rint(x[:, axis] / extent * (len(lines) - 1)).astype(int)
        x[:, axis] = lines[index]
    n_cells = mesh.topology.index_map(2).size_global
    if n_cells != n_r * n_z:
        raise RuntimeError(f"gmsh made {n_cells} cells, expected {n_r * n_z} quadrilaterals")
    info = MeshInfo(
        n_cells_global=n_cells,
        nx=n_r,
        ny=1,
        nz=n_z,
        hx_m=float(np.diff(r_lines).min()),
        hy_m=float(np.diff(r_lines).min()),
        layer_heights_m=tuple(float(h) for h in dz),
        quarter=False,
        x_range_m=(0.0, radius_m),
        y_range_m=(0.0, 0.0),
        height_m=height_m,
        x_lines_m=tuple(float(r) for r in r_lines),
        grading_start_m=float(grading_start_m),
        geometry="axisymmetric",
    )
    return mesh, facet_tags, info


def _radial_lines(radius_m, h_m, grading_start_m, grading_ratio, h_side_m) -> np.ndarray:
    """Node radii: ``graded_lines`` (a uniform core, graded outside); uniform (no grading) at
    exactly ``h_m`` with the remainder of ``radius_m`` added to the outermost element (so a
    cylinder whose radius is no multiple of h keeps h everywhere but at the absorbing side)."""
    if grading_start_m < radius_m - h_m:
        return graded_lines(radius_m, h_m, grading_start_m, grading_ratio, h_side_m)
    n = max(1, math.floor(radius_m / h_m + 1e-9))
    return np.concatenate([h_m * np.arange(n), [radius_m]])


def _gmsh_rectangle(radius_m: float, height_m: float, n_r: int, n_z: int) -> None:
    """Rank 0: the transfinite quadrilateral rectangle in gmsh, its edges tagged."""
    import gmsh

    gmsh.initialize(interruptible=False) if _gmsh_takes_interruptible() else gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("substrate-rz")
    geo = gmsh.model.geo
    corners = ((0.0, 0.0), (radius_m, 0.0), (radius_m, height_m), (0.0, height_m))
    p = [geo.addPoint(r, z, 0.0) for r, z in corners]
    lines = [geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
    face = geo.addPlaneSurface([geo.addCurveLoop(lines)])
    for i, line in enumerate(lines):
        geo.mesh.setTransfiniteCurve(line, (n_r if i % 2 == 0 else n_z) + 1)
    geo.mesh.setTransfiniteSurface(face)
    geo.mesh.setRecombine(2, face)
    geo.synchronize()
    gmsh.model.addPhysicalGroup(2, [face], 1)
    names = ("impact", "side", "bottom", "axis")  # the edges in the order they were made
    for line, name in zip(lines, names, strict=True):
        gmsh.model.addPhysicalGroup(1, [line], FACET_TAGS[name])
    gmsh.model.mesh.generate(2)
