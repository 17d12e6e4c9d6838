r"""A packed spherical droplet: particles without lattice planes and with a smooth surface.

A sphere cut from a cubic lattice has flat bottom layers of particles that reach a wall one
at a time, and every early-time quantity of an impact inherits their spikes (docs/sph.md).
The packed droplet is built in two stages.

1. **Shells.** ``K = round(R0 / dx)`` concentric shells at radii ``r_k = (k - 1/2) dx``, each
   carrying as many points as its layer ``(k - 1) dx < r < k dx`` holds volumes ``dx^3``,
   ``n_k = round(4 pi (r_k^2 + dx^2/12) / dx^2)``, on a Fibonacci (golden-angle) spiral,
   each shell turned by its own rotation so that no radial lines of points form. The outer
   shell lies on ``R0 - dx/2``, the sphere's surface is smooth at the scale of ``dx``.
2. **Relaxation.** The shells meet badly (the spiral points of two shells do not nest), so
   the points are moved down the gradient of the kernel sum until the distribution is
   uniform at the kernel scale, with three frozen shells of ghost points outside ``R0``
   standing for the missing neighbours of the free surface (the boundary treatment of
   PySPH's packer). Each iteration is the particle-shifting step

   .. math:: \delta\mathbf{x}_i = -\beta h^2 \sum_j V \nabla_i W_{ij}, \qquad V = dx^3,

   which is the overdamped limit of Colagrossi et al.'s packing dynamics (particles pushed by
   a uniform background pressure, :math:`\mathbf{a}_i \propto -\sum_j V \nabla W_{ij}`), with
   each shift capped at ``0.05 dx``; it stops when the largest shift of an iteration falls
   below ``1e-4 dx`` or after ``max_iterations``.

Every particle then carries the mass ``rho0 (4/3) pi R0^3 / N``, so the droplet's mass is
exact, and the density ``rho0``. The relaxed offsets depend only on ``R0 / dx`` and ``h / dx``
and are cached (:func:`packed_offsets`), so a given resolution is packed once.

References: A. Colagrossi, B. Bouscasse, M. Antuono and S. Marrone, "Particle packing
algorithm for SPH schemes", Comput. Phys. Commun. 183 (2012) 1641-1653; P. Negi and
P. Ramachandran, "Algorithms for uniform particle initialization in domains with complex
boundaries", Comput. Phys. Commun. 265 (2021) 108008 (the packer of PySPH); S. J. Lind et al.,
J. Comput. Phys. 231 (2012) 1499-1523 (particle shifting); A. Gonzalez, "Measurement of
areas on a sphere using Fibonacci and latitude-longitude lattices", Math. Geosci. 42 (2010)
49-64.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import astuple, dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from . import (
    _cache,  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
    threads,  # noqa: F401  (sizes numba's thread pool before the first parallel loop)
)
from .kernel import KERNEL_SUPPORT_RADIUS, wendland_c2_gradient_constant
from .kernel import wendland_c2_gradient_factor_hoisted as _grad_factor
from .nnps import VerletLists

__all__ = ["PackingReport", "fibonacci_shells", "relax", "packed_offsets", "cache_dir"]

#: bump when the algorithm changes: it is part of the cache key
PACKING_VERSION = 2
GHOST_SHELLS = 3
MAX_SHIFT_DX = 0.05


@dataclass(frozen=True)
class PackingReport:
    """How a relaxation ended.

    Attributes:
        iterations: Iterations done.
        last_max_shift_dx: Largest shift of the last iteration, in units of ``dx``.
        initial_residual: RMS of ``h |sum_j V grad W_ij|`` over the particles before
            (dimensionless: lengths in ``dx``, ``V = 1``).
        final_residual: The same after.
    """

    iterations: int
    last_max_shift_dx: float
    initial_residual: float
    final_residual: float


def _rotation(k: int) -> npt.NDArray[np.float64]:
    """A fixed rotation per shell: angle ``k`` golden angles about an irrational axis."""
    golden = math.pi * (3.0 - math.sqrt(5.0))
    axis = np.array([1.0, math.sqrt(2.0), math.sqrt(3.0)])
    axis /= np.linalg.norm(axis)
    a = k * golden
    kx = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(a) * kx + (1.0 - math.cos(a)) * kx @ kx


def _spiral(n: int) -> npt.NDArray[np.float64]:
    """``n`` points of the Fibonacci spiral on the unit sphere, shape (n, 3)."""
    i = np.arange(n, dtype=np.float64) + 0.5
    z = 1.0 - 2.0 * i / n
    rho = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def fibonacci_shells(n_shells: int, first_shell: int = 1) -> npt.NDArray[np.float64]:
    """Points on concentric shells ``r_k = k - 1/2`` (in units of ``dx``), ``n_k`` each.

    ``n_k = round(4 pi (r_k^2 + 1/12))`` is the volume of the layer ``k - 1 < r < k``, so
    ``K`` shells hold the volume of the sphere of radius ``K`` to the rounding.

    Args:
        n_shells: Number of shells.
        first_shell: Index ``k`` of the first shell (shells ``first_shell .. first_shell +
            n_shells - 1``).

    Returns:
        Offsets from the centre in units of ``dx``, shape (sum n_k, 3).
    """
    parts = []
    for k in range(first_shell, first_shell + n_shells):
        r = k - 0.5
        n = max(1, int(round(4.0 * math.pi * (r * r + 1.0 / 12.0))))
        parts.append(r * _spiral(n) @ _rotation(k).T)
    return np.ascontiguousarray(np.concatenate(parts))


@njit(cache=True, parallel=True, error_model="numpy")
def _shift(x, movable, nbr, count, h, beta, max_shift, out):
    # out_i = -beta h^2 sum_j V grad_i W_ij (V = 1: lengths in units of dx), capped.
    n = x.shape[0]
    inv_h = 1.0 / h
    gconst = wendland_c2_gradient_constant(h)
    r2max = KERNEL_SUPPORT_RADIUS * KERNEL_SUPPORT_RADIUS * h * h
    for k in prange(n):
        gx = 0.0
        gy = 0.0
        gz = 0.0
        for t in range(count[k]):
            m = nbr[k, t]
            dx = x[k, 0] - x[m, 0]
            dy = x[k, 1] - x[m, 1]
            dz = x[k, 2] - x[m, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < r2max:
                f = _grad_factor(r2, inv_h, gconst)
                gx += f * dx
                gy += f * dy
                gz += f * dz
        if not movable[k]:
            out[k, 0] = 0.0
            out[k, 1] = 0.0
            out[k, 2] = 0.0
            continue
        sx = -beta * h * h * gx
        sy = -beta * h * h * gy
        sz = -beta * h * h * gz
        s = math.sqrt(sx * sx + sy * sy + sz * sz)
        scale = 1.0 if s <= max_shift else max_shift / s
        out[k, 0] = sx * scale
        out[k, 1] = sy * scale
        out[k, 2] = sz * scale


def _residual(
    shift: npt.NDArray[np.float64], movable: npt.NDArray[np.bool_], beta: float, h: float
) -> float:
    """RMS of ``h |sum_j V grad W_ij|`` over the movable points, from their (uncapped) shift."""
    s = np.sqrt((shift[movable] ** 2).sum(axis=1)) / (beta * h)
    return float(np.sqrt(np.mean(s * s)))


def relax(
    points_dx: npt.NDArray[np.float64],
    movable: npt.NDArray[np.bool_],
    smoothing_ratio: float,
    beta: float = 0.4,
    max_iterations: int = 400,
    tolerance_dx: float = 1e-4,
) -> tuple[npt.NDArray[np.float64], PackingReport]:
    """Move the movable points down the gradient of the kernel sum (lengths in ``dx``).

    Args:
        points_dx: Point positions in units of ``dx``, shape (N, 3).
        movable: Which points move (the others are frozen ghosts), shape (N,).
        smoothing_ratio: ``h / dx``.
        beta: Shift coefficient ``beta`` (stable below about 0.5 for Wendland C2 at
            ``h = 1.3 dx``).
        max_iterations: Upper bound on the iterations.
        tolerance_dx: Stop when the largest shift of an iteration is below this (in ``dx``).

    Returns:
        ``(points, report)``: the relaxed points in the input order, and how it ended.
    """
    x = np.ascontiguousarray(points_dx, dtype=np.float64).copy()
    mov = np.ascontiguousarray(movable, dtype=np.bool_).copy()
    ident = np.arange(x.shape[0])
    h = float(smoothing_ratio)
    skin = 0.3 * h
    lists = VerletLists(x.shape[0], KERNEL_SUPPORT_RADIUS * h + skin, skin)
    shift = np.zeros_like(x)

    def in_cell_order(x, mov, ident):
        if not lists.stale(x):
            return x, mov, ident
        order = lists.rebuild(x)  # the lists refer to the points in this order
        return x[order].copy(), mov[order].copy(), ident[order]

    def residual(x, mov):
        _shift(x, mov, lists.nbr, lists.count, h, beta, math.inf, shift)
        return _residual(shift, mov, beta, h)

    x, mov, ident = in_cell_order(x, mov, ident)
    first = residual(x, mov)
    last = math.nan
    iterations = 0
    while iterations < max_iterations and not last < tolerance_dx:
        x, mov, ident = in_cell_order(x, mov, ident)
        _shift(x, mov, lists.nbr, lists.count, h, beta, MAX_SHIFT_DX, shift)
        x += shift
        last = float(np.sqrt((shift * shift).sum(axis=1)).max())
        iterations += 1
    x, mov, ident = in_cell_order(x, mov, ident)
    final = residual(x, mov)
    out = np.empty_like(x)
    out[ident] = x
    return out, PackingReport(iterations, last, first, final)


def cache_dir() -> Path:
    """Where packed droplets are kept: ``$ANCM_CACHE_DIR/sph-packing`` or
    ``~/.cache/ancm-fenicsx/sph-packing``."""
    root = os.environ.get("ANCM_CACHE_DIR")
    base = Path(root) if root else Path.home() / ".cache" / "ancm-fenicsx"
    return base / "sph-packing"


def _key(n_radius: float, smoothing_ratio: float) -> str:
    text = f"v{PACKING_VERSION} R0/dx={n_radius:.12g} h/dx={smoothing_ratio:.12g}"
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def packed_offsets(
    radius_m: float, dx_m: float, smoothing_ratio: float = 1.3, use_cache: bool = True
) -> tuple[npt.NDArray[np.float64], PackingReport]:
    """Relaxed particle offsets from the droplet centre (m), made once per ``R0/dx, h/dx``.

    Args:
        radius_m: Droplet radius ``R0`` (m).
        dx_m: Particle spacing (m).
        smoothing_ratio: ``h / dx`` of the kernel the distribution is relaxed for.
        use_cache: Read and write the cache (:func:`cache_dir`).

    Returns:
        ``(offsets_m, report)``, offsets of shape (N, 3).
    """
    n_radius = radius_m / dx_m
    shells = int(round(n_radius))
    if shells < 2:
        raise ValueError(f"a packed droplet needs R0/dx >= 2 (got {n_radius:.3g})")
    path = cache_dir() / f"{_key(n_radius, smoothing_ratio)}.npz"
    if use_cache and path.exists():
        with np.load(path) as data:
            it, shift, first, final = (float(v) for v in data["report"])
            return data["offsets_dx"] * dx_m, PackingReport(int(it), shift, first, final)
    inner = fibonacci_shells(shells) * (n_radius / shells)
    ghosts = fibonacci_shells(GHOST_SHELLS, shells + 1) * (n_radius / shells)
    pts = np.concatenate([inner, ghosts])
    movable = np.zeros(pts.shape[0], dtype=bool)
    movable[: inner.shape[0]] = True
    relaxed, report = relax(pts, movable, smoothing_ratio)
    offsets = np.ascontiguousarray(relaxed[: inner.shape[0]])
    if use_cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, offsets_dx=offsets, report=np.array(astuple(report), dtype=np.float64))
        os.replace(tmp, path)
    return offsets * dx_m, report
