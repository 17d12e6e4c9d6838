r"""The initial axisymmetric droplet: the sphere's meridian half-disc as concentric arcs.

``K = round(R0 / dx)`` semicircular arcs of radii ``rho_k = (k - 1/2) dx`` (``k = 1 .. K``)
around the centre, in the half-plane ``r > 0``. Arc ``k`` carries
``n_k = round(pi rho_k / dx)`` points, as many as its half-annulus ``(k - 1) dx < rho < k dx``
(area ``pi rho_k dx``) holds areas ``dx^2``, at the polar angles
``theta_j = (j + 1/2) pi / n_k`` from the ``+z`` direction:

.. math:: r = \rho_k \sin\theta_j, \qquad z = z_c + \rho_k \cos\theta_j.

So there are no lattice lines (the arcs' point counts differ, and their angular phases with
them), the outer arc lies on ``R0 - dx/2`` (a surface smooth at the scale of ``dx``, as the
3D packed droplet's), and the end points of every arc sit about ``dx/2`` from the axis,
where their mirror images (:mod:`sph.axisymmetric.equations`) are ``dx`` away.

Concentric arcs are layers: near the droplet's bottom they lie parallel to the wall and reach
it one at a time, which made the wall force swing (docs/sph_axisymmetric.md). So every point
is first moved by a uniform jitter of up to ``JITTER_DX = 0.3 dx`` per coordinate (a fixed
seed: the droplet depends only on ``R0/dx`` and ``h/dx``); the ghost arcs are not. The arcs
of a polar grid also meet badly near the centre (arc 1 has 2 points, arc 2 has 5): there the
kernel sum ``sum_j A_j W_ij`` of the areas is not uniform and a uniform pressure pushes
the particles (the 3D shells have the same defect, :mod:`sph.packing`). The points are then
relaxed as the 3D packed droplet is, by the particle-shifting step

.. math:: \delta\mathbf{x}_i = -\beta h^2 \sum_j A \nabla_i W_{ij}, \qquad A = dx^2,

with the 2D kernel, over the neighbours, their mirror images across the axis (so that the
axis is not a free surface) and three frozen ghost arcs outside ``R0``, each shift capped at
``0.05 dx``, until the largest shift is below ``1e-4 dx`` or after 400 iterations
(:func:`relax_2d`).

Every point then stands for the area ``dx^2`` of the meridian plane: the ring masses are
``m_i = rho0 2 pi r_i dA`` with one common ``dA`` set so that the droplet's mass is
``rho0 (4/3) pi R0^3`` exactly (to round-off); ``dA / dx^2`` differs from one by the rounding
of the arcs' point counts and the relaxation's displacement of the centroid.

Placement as the 3D droplet (:mod:`sph.droplet`): the wall is ``z = 0`` (the solid at
``z > 0``), the droplet at ``z < 0`` on the axis moves along ``+z`` at ``U0``, and the
particle nearest the wall sits at ``z = -gap`` (default ``gap = dx``).

Positions and velocities are stored as 3-vectors ``(r, 0, z)`` and ``(v_r, 0, v_z)``, so the
3D droplet's integrator, neighbour lists and reductions apply unchanged.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from .. import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
from ..droplet import ParticleSet
from ..kernel import KERNEL_SUPPORT_RADIUS
from ..nnps import VerletLists
from .kernel import wendland_c2_2d_gradient_constant, wendland_c2_2d_gradient_factor

__all__ = ["semicircle_arcs", "relax_2d", "make_axisymmetric_droplet"]

GHOST_ARCS = 3
MAX_SHIFT_DX = 0.05
#: Half-width of the uniform jitter of the arcs' points before the relaxation (in ``dx``)
#: and the default seed of its generator: the relaxed droplet depends only on ``R0/dx``,
#: ``h/dx`` and the seed.
JITTER_DX = 0.3
JITTER_SEED = 28


def semicircle_arcs(n_arcs: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Points of the concentric semicircular arcs and their areas, in units of ``dx``.

    Args:
        n_arcs: Number of arcs ``K``.

    Returns:
        ``(points, areas)``: offsets ``(r, z)`` from the centre, shape (N, 2), and the area
        of each point's share of its half-annulus, shape (N,).
    """
    pts, areas = [], []
    for k in range(1, n_arcs + 1):
        rho = k - 0.5
        n = max(1, int(round(math.pi * rho)))
        theta = (np.arange(n) + 0.5) * math.pi / n
        pts.append(np.column_stack([rho * np.sin(theta), rho * np.cos(theta)]))
        areas.append(np.full(n, math.pi * rho / n))
    return np.concatenate(pts), np.concatenate(areas)


@njit(cache=True, parallel=True, error_model="numpy")
def _shift(x, movable, nbr, count, h, beta, max_shift, out):
    # out_k = -beta h^2 sum_j grad_k W_kj over the neighbours and the mirrors (A = 1: lengths
    # in dx), capped at max_shift; zero for the frozen ghosts.
    inv_h = 1.0 / h
    gc = wendland_c2_2d_gradient_constant(h)
    r2max = 4.0 * h * h
    for k in prange(x.shape[0]):
        gr = 0.0
        gz = 0.0
        for t in range(count[k] + 1):
            m = np.int64(nbr[k, t]) if t < count[k] else np.int64(k)
            dz = x[k, 2] - x[m, 2]
            for dr in (x[k, 0] - x[m, 0], x[k, 0] + x[m, 0]):
                r2 = dr * dr + dz * dz
                if r2 < r2max and (m != k or dr != 0.0):
                    f = wendland_c2_2d_gradient_factor(r2, inv_h, gc)
                    gr += f * dr
                    gz += f * dz
        sr = -beta * h * h * gr if movable[k] else 0.0
        sz = -beta * h * h * gz if movable[k] else 0.0
        s = math.sqrt(sr * sr + sz * sz)
        scale = 1.0 if s <= max_shift else max_shift / s
        out[k, 0] = sr * scale
        out[k, 1] = 0.0
        out[k, 2] = sz * scale


def relax_2d(
    points_dx: npt.NDArray[np.float64],
    movable: npt.NDArray[np.bool_],
    smoothing_ratio: float,
    beta: float = 0.4,
    max_iterations: int = 400,
    tolerance_dx: float = 1e-4,
) -> tuple[npt.NDArray[np.float64], int]:
    """Relax points ``(r, z)`` (in units of ``dx``) to a uniform 2D kernel sum with mirrors.

    The 2D form of :func:`sph.packing.relax` (module docstring); points stay at ``r > 0``.

    Args:
        points_dx: Points ``(r, z)`` in units of ``dx``, shape (N, 2), ``r > 0``.
        movable: Which points move (the others are frozen ghosts), shape (N,).
        smoothing_ratio: ``h / dx``.
        beta: Shift coefficient.
        max_iterations: Upper bound on the iterations.
        tolerance_dx: Stop when the largest shift is below this (in ``dx``).

    Returns:
        ``(points, iterations)``, the points in the input order.
    """
    n = points_dx.shape[0]
    x = np.zeros((n, 3))
    x[:, 0] = points_dx[:, 0]
    x[:, 2] = points_dx[:, 1]
    mov = np.ascontiguousarray(movable, dtype=np.bool_).copy()
    ident = np.arange(n)
    h = float(smoothing_ratio)
    lists = VerletLists(n, KERNEL_SUPPORT_RADIUS * h + 0.3 * h, 0.3 * h)
    shift = np.zeros_like(x)
    it = 0
    last = math.inf
    while it < max_iterations and not last < tolerance_dx:
        if lists.stale(x):
            order = lists.rebuild(x)
            x, mov, ident = x[order].copy(), mov[order].copy(), ident[order]
        _shift(x, mov, lists.nbr, lists.count, h, beta, MAX_SHIFT_DX, shift)
        x += shift
        np.abs(x[:, 0], out=x[:, 0])
        last = float(np.sqrt((shift * shift).sum(axis=1)).max())
        it += 1
    out = np.empty((n, 2))
    out[ident, 0] = x[:, 0]
    out[ident, 1] = x[:, 2]
    return out, it


def make_axisymmetric_droplet(
    radius_m: float,
    dx_m: float,
    speed_m_s: float,
    density_kg_m3: float,
    gap_m: float | None = None,
    smoothing_ratio: float = 1.3,
    packing_seed: int = JITTER_SEED,
) -> ParticleSet:
    """The axisymmetric droplet of radius ``R0`` (module docstring) above the wall ``z = 0``.

    Args:
        radius_m: Droplet radius ``R0`` (m).
        dx_m: Particle spacing (m), at most ``R0 / 2``.
        speed_m_s: Impact speed ``U0`` (m/s); velocity ``(0, 0, U0)``.
        density_kg_m3: Reference density ``rho0`` (kg/m^3).
        gap_m: Distance of the particle nearest the wall to ``z = 0`` (m), default ``dx``.
        smoothing_ratio: ``h / dx`` the points are relaxed for.
        packing_seed: Seed of the jitter before the relaxation; the default
            :data:`JITTER_SEED` is the package's droplet, another seed another realisation of
            the same packing (docs/sph_axisymmetric.md, "Rigid wall against the 3D droplet").

    Returns:
        The :class:`sph.droplet.ParticleSet` (positions ``(r, 0, z)``, ring masses).
    """
    if radius_m <= 0.0 or dx_m <= 0.0:
        raise ValueError("radius_m and dx_m must be positive")
    if dx_m > radius_m / 2.0:
        raise ValueError("an axisymmetric droplet needs dx_m <= radius_m / 2")
    gap = dx_m if gap_m is None else float(gap_m)
    n_arcs = int(round(radius_m / dx_m))
    scale = radius_m / (n_arcs * dx_m)  # (1 when R0/dx is an integer)
    inner, _ = semicircle_arcs(n_arcs)
    ghosts, _ = semicircle_arcs(n_arcs + GHOST_ARCS)
    ghosts = ghosts[inner.shape[0] :]
    inner = inner + np.random.default_rng(packing_seed).uniform(-JITTER_DX, JITTER_DX, inner.shape)
    inner[:, 0] = np.maximum(np.abs(inner[:, 0]), 0.05)  # (r > 0: the axis is a mirror)
    movable = np.zeros(inner.shape[0] + ghosts.shape[0], dtype=bool)
    movable[: inner.shape[0]] = True
    relaxed, _ = relax_2d(np.concatenate([inner, ghosts]) * scale, movable, smoothing_ratio)
    pts = relaxed[: inner.shape[0]] * dx_m
    z_c = -gap - float(pts[:, 1].max())
    n = pts.shape[0]
    x = np.zeros((n, 3))
    x[:, 0] = pts[:, 0]
    x[:, 2] = pts[:, 1] + z_c
    v = np.zeros((n, 3))
    v[:, 2] = speed_m_s
    volume = (4.0 / 3.0) * math.pi * radius_m**3
    mass = density_kg_m3 * volume * (x[:, 0] / x[:, 0].sum())  # m_i = rho0 2 pi r_i dA
    rho = np.full(n, float(density_kg_m3))
    return ParticleSet(np.ascontiguousarray(x), v, mass, rho, np.array([0.0, 0.0, z_c]))
