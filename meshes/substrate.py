"""The graded hexahedral substrate block, built with gmsh on rank 0 and distributed by dolfinx.

Geometry (SI units, metres): the impact face is the plane z = 0 and the solid occupies
0 <= z <= height_m, so z points into the substrate (the paper's impact direction). The full
model covers |x| <= length_m / 2, |y| <= width_m / 2; the quarter model 0 <= x, 0 <= y with the
symmetry planes x = 0 and y = 0 tagged.

The in-plane element size is ``h_top_m``, uniform in x and y by default. With in-plane grading
(``grading_start_m`` finite) it stays ``h_top_m`` for |x|, |y| <= grading_start_m (rounded up to
whole elements) and grows geometrically outside, by at most ``grading_ratio`` per element (the
ratio is lowered so that the last element ends on the side), up to ``h_side_m`` (inf or 0: no
cap). The cells stay boxes, so the structured operator applies.

Vertically, layer heights grow linearly from ``h_top_m`` at the impact face to at most
``h_bottom_m`` at the bottom: the number of layers is n = ceil(2 H / (h_top + h_bottom)) and the
bottom layer is 2 H / n - h_top, so the face layer keeps exactly ``h_top_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["FACET_TAGS", "MeshInfo", "build_substrate_mesh", "graded_lines", "layer_heights"]

#: Facet tags of the substrate block (``axis``: r = 0 of the axisymmetric model).
FACET_TAGS: dict[str, int] = {
    "impact": 1,
    "bottom": 2,
    "side": 3,
    "symmetry_x": 4,
    "symmetry_y": 5,
    "axis": 6,
}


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
    x_lines_m: tuple[float, ...] = ()
    y_lines_m: tuple[float, ...] = ()
    grading_start_m: float = math.inf
    #: ``"3d"`` (hexahedra, nx x ny x nz) or ``"axisymmetric"`` (quadrilaterals in (r, z),
    #: nx radial columns x nz layers, ny = 1)
    geometry: str = "3d"

    def describe(self) -> str:
        """One line for the run's log, e.g. ``full model, 403,200 hexahedra (120 x 120 x 28)``."""
        if self.geometry == "axisymmetric":
            return (
                f"axisymmetric model, {self.n_cells_global:,} quadrilaterals ({self.nx} x "
                f"{self.nz} in r, z)"
            )
        return (
            f"{'quarter' if self.quarter else 'full'} model, {self.n_cells_global:,} hexahedra "
            f"({self.nx} x {self.ny} x {self.nz})"
        )


def graded_lines(
    half_m: float,
    h_m: float,
    start_m: float = math.inf,
    ratio: float = 1.2,
    h_max_m: float = math.inf,
) -> np.ndarray:
    """Node positions on [0, half_m]: spacing h_m up to start_m, then growing by ``ratio``.

    Args:
        half_m: the half-width (the symmetry plane is at 0) [m].
        h_m: the spacing of the uniform core [m].
        start_m: where the grading starts [m]; inf (or >= half_m) gives a uniform spacing.
        ratio: the largest growth of the spacing from one element to the next (> 1); the
            fewest elements that reach the side at this ratio are kept, at the ratio that makes
            them end exactly on it.
        h_max_m: the largest spacing [m]; inf (or 0) = no cap.

    Returns:
        Increasing positions from 0 to half_m, the core's exactly k h_m.
    """
    n_uniform = max(1, round(half_m / h_m))
    if not start_m < half_m - h_m:
        return half_m * np.arange(n_uniform + 1) / n_uniform
    if not ratio > 1.0:
        raise ValueError(f"grading ratio must be > 1, got {ratio}")
    n_core = math.ceil(start_m / h_m - 1e-9)
    core = h_m * np.arange(n_core + 1)
    rest = half_m - core[-1]

    def widths(r: float, n: int) -> np.ndarray:
        w = h_m * r ** np.arange(1, n + 1)
        return np.minimum(w, h_max_m) if 0 < h_max_m < math.inf else w

    n = 1
    while widths(ratio, n).sum() < rest:
        n += 1
    if widths(1.0, n).sum() > rest:  # a band of a few elements: split it evenly
        w = np.full(n, rest / n)
    else:  # the growth ratio in [1, ratio] with which n elements end on the side
        lo, hi = 1.0, ratio
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if widths(mid, n).sum() < rest else (lo, mid)
        w = widths(hi, n)
    return np.concatenate([core, core[-1] + np.cumsum(w)[:-1], [half_m]])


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
    grading_start_m: float = math.inf,
    grading_ratio: float = 1.2,
    h_side_m: float = math.inf,
):
    """Build the block on rank 0 with gmsh and distribute it over ``comm``.

    ``grading_start_m``, ``grading_ratio`` and ``h_side_m`` grade the in-plane element size
    outside a uniform core (see :func:`graded_lines`); the default keeps it uniform.
    ``h_side_m`` inf (or 0) leaves the graded size uncapped.

    Returns:
        ``(mesh, facet_tags, info)``: the dolfinx mesh, a facet MeshTags with :data:`FACET_TAGS`
        and a :class:`MeshInfo`.
    """
    from dolfinx.io import gmshio

    x0, x1 = (0.0, length_m / 2) if quarter else (-length_m / 2, length_m / 2)
    y0, y1 = (0.0, width_m / 2) if quarter else (-width_m / 2, width_m / 2)
    x_lines, y_lines = (
        _plane_lines(half, h_top_m, quarter, grading_start_m, grading_ratio, h_side_m)
        for half in (length_m / 2, width_m / 2)
    )
    nx, ny = len(x_lines) - 1, len(y_lines) - 1
    dz = layer_heights(height_m, h_top_m, h_bottom_m)
    if comm.rank == 0:
        _gmsh_block(
            (x0, x1, y0, y1, height_m), nx, ny, dz, quarter, max(length_m, width_m, height_m)
        )
    import gmsh

    mesh, _, facet_tags = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=3)
    if comm.rank == 0:
        gmsh.finalize()
    z_lines = np.concatenate([[0.0], np.cumsum(dz)[:-1], [height_m]])
    _snap_to_lines(
        mesh.geometry.x, ((x0, x1, x_lines), (y0, y1, y_lines), (0.0, height_m, z_lines))
    )
    n_cells = mesh.topology.index_map(3).size_global
    info = MeshInfo(
        n_cells_global=n_cells,
        nx=nx,
        ny=ny,
        nz=len(dz),
        hx_m=float(np.diff(x_lines).min()),
        hy_m=float(np.diff(y_lines).min()),
        layer_heights_m=tuple(float(h) for h in dz),
        quarter=quarter,
        x_range_m=(x0, x1),
        y_range_m=(y0, y1),
        height_m=height_m,
        x_lines_m=tuple(float(x) for x in x_lines),
        y_lines_m=tuple(float(y) for y in y_lines),
        grading_start_m=float(grading_start_m),
    )
    if n_cells != nx * ny * len(dz):
        raise RuntimeError(f"gmsh made {n_cells} cells, expected {nx * ny * len(dz)} hexahedra")
    return mesh, facet_tags, info


def _plane_lines(half, h_top_m, quarter, grading_start_m, grading_ratio, h_side_m) -> np.ndarray:
    """The grid lines along x or y: uniform (an odd count across the full width is kept), or
    graded outside the core (:func:`graded_lines`), mirrored for the full model."""
    if math.isinf(grading_start_m):
        lo = 0.0 if quarter else -half
        n = max(1, round((half - lo) / h_top_m))
        return lo + (half - lo) * np.arange(n + 1) / n
    pos = graded_lines(half, h_top_m, grading_start_m, grading_ratio, h_side_m)
    return pos if quarter else np.concatenate([-pos[:0:-1], pos])


def _gmsh_block(box, nx: int, ny: int, dz: np.ndarray, quarter: bool, size_m: float) -> None:
    """Rank 0: the transfinite hexahedral block in gmsh, with the facet groups tagged."""
    import gmsh

    x0, x1, y0, y1, height_m = box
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
    tol = 1e-6 * size_m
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


def _snap_to_lines(geo: np.ndarray, axes) -> None:
    """gmsh's transfinite interpolation leaves ~1e-13 relative noise on the node coordinates
    (-2.5000000000005e-4 for -2.5e-4): move every node to its grid line (gmsh's uniform line
    i -> lines[i], which also applies the in-plane grading), so that all cells of a layer and
    column are the same box (the structured operator relies on it) to the last bit."""
    for axis, (lo, hi, target) in enumerate(axes):
        if axis < 2:
            index = np.rint((geo[:, axis] - lo) / (hi - lo) * (len(target) - 1)).astype(int)
        else:  # gmsh placed the layers at the graded heights already
            index = np.abs(geo[:, axis, None] - target[None, :]).argmin(axis=1)
        geo[:, axis] = target[index]


def _gmsh_takes_interruptible() -> bool:
    import inspect

    import gmsh

    return "interruptible" in inspect.signature(gmsh.initialize).parameters
