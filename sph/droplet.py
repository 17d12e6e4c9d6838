"""Initial particle set of a spherical droplet (and of a cubic block, for tests).

Two distributions, by name (:data:`DISTRIBUTIONS`): ``"packed"`` (:func:`make_packed_droplet`,
concentric shells relaxed to a uniform kernel sum, :mod:`sph.packing`) and ``"lattice"``
(:func:`make_droplet`, described here).

The lattice droplet is the set of the points of the cubic lattice ``(i + 1/2, j + 1/2, k + 1/2) dx``
(relative to the droplet centre, integers ``i, j, k``) with ``|x - centre| < R0``: the set is
symmetric under the reflections ``x -> -x``, ``y -> -y``, ``z -> -z`` and the swaps of axes.
Each particle carries the mass ``rho0 dx^3`` and the density ``rho0``, so the initial
pressure is exactly zero; all particles move at ``U0`` along ``+z``.

Placement (project sign convention: the substrate face is the plane ``z = 0``, the solid is
at ``z > 0``, the droplet at ``z < 0`` moves in ``+z``): the lattice is translated along z so
that its lowest particles - the ones nearest the face, with the largest ``z`` - sit exactly at
``z = -gap`` (default ``gap = dx``), i.e. the centre
is at ``z_c = -(gap + k_max dx + dx/2)`` where ``(k_max + 1/2) dx`` is the largest z-offset
of the lattice points inside the sphere (``R0 - dx <= (k_max + 1/2) dx < R0``). Whenever
``R0/dx`` is an integer (e.g. ``dx = R0/24``) the lowest points are the four at
offsets ``(+-dx/2, +-dx/2, +(R0 - dx/2))`` from the centre, and the centre is exactly at
``z_c = -(R0 + dx/2)``. The centre is on the z-axis
(``x_c = y_c = 0``). A particle represents the cube of edge ``dx`` around it, so the
droplet's material surface is ``dx/2`` beyond the outermost particles: with ``gap = dx`` it
reaches the face after ``dx / (2 U0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = ["DISTRIBUTIONS", "ParticleSet", "make_droplet", "make_packed_droplet", "make_block"]

#: the initial particle distributions of a droplet, by name
DISTRIBUTIONS = ("packed", "lattice")


@dataclass
class ParticleSet:
    """Initial particle state.

    Attributes:
        x_m: Positions (m), shape (N, 3).
        v_m_s: Velocities (m/s), shape (N, 3).
        mass_kg: Masses (kg), shape (N,).
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        center_m: Geometric centre of the body (m), shape (3,).
    """

    x_m: npt.NDArray[np.float64]
    v_m_s: npt.NDArray[np.float64]
    mass_kg: npt.NDArray[np.float64]
    rho_kg_m3: npt.NDArray[np.float64]
    center_m: npt.NDArray[np.float64]

    @property
    def n_particles(self) -> int:
        """Number of particles."""
        return int(self.x_m.shape[0])


def make_droplet(
    radius_m: float,
    dx_m: float,
    speed_m_s: float,
    density_kg_m3: float,
    gap_m: float | None = None,
) -> ParticleSet:
    """Cut a sphere of radius ``R0`` from a cubic lattice, placed above the face ``z = 0``.

    Args:
        radius_m: Droplet radius ``R0`` (m).
        dx_m: Lattice spacing (m).
        speed_m_s: Impact speed ``U0`` (m/s); the velocity is ``(0, 0, +U0)``.
        density_kg_m3: Liquid reference density ``rho0`` (kg/m^3).
        gap_m: Distance from the lowest particles to the face ``z = 0`` (m), default ``dx``.

    Returns:
        The :class:`ParticleSet` (particles ordered by lattice index, z slowest).
    """
    if radius_m <= 0.0 or dx_m <= 0.0:
        raise ValueError("radius_m and dx_m must be positive")
    if dx_m > radius_m:
        raise ValueError("dx_m must not exceed radius_m")
    gap = dx_m if gap_m is None else float(gap_m)
    n = int(math.ceil(radius_m / dx_m)) + 1
    offs = (np.arange(-n, n, dtype=np.float64) + 0.5) * dx_m
    zz, yy, xx = np.meshgrid(offs, offs, offs, indexing="ij")
    pts = np.stack([xx.ravel(), yy.ravel(), zz.ravel()], axis=1)
    inside = (pts * pts).sum(axis=1) < radius_m * radius_m
    pts = pts[inside]
    # The particles nearest the face are those with the largest z-offset.
    z_front = pts[:, 2].max()
    center = np.array([0.0, 0.0, -gap - z_front])
    x = pts + center
    npart = x.shape[0]
    v = np.zeros((npart, 3))
    v[:, 2] = speed_m_s
    mass = np.full(npart, density_kg_m3 * dx_m**3)
    rho = np.full(npart, float(density_kg_m3))
    return ParticleSet(np.ascontiguousarray(x), v, mass, rho, center)


def make_packed_droplet(
    radius_m: float,
    dx_m: float,
    speed_m_s: float,
    density_kg_m3: float,
    gap_m: float | None = None,
    smoothing_ratio: float = 1.3,
) -> ParticleSet:
    """A packed sphere of radius ``R0`` (:func:`sph.packing.packed_offsets`) above ``z = 0``.

    Placed like :func:`make_droplet`: the lowest particle sits at ``z = -gap`` (default
    ``gap = dx``), the centre on the z-axis. Every particle carries the mass
    ``rho0 (4/3) pi R0^3 / N`` (the droplet's mass is exact) and the density ``rho0``; all move
    at ``U0`` along ``+z``.

    Args:
        radius_m: Droplet radius ``R0`` (m).
        dx_m: Particle spacing (m).
        speed_m_s: Impact speed ``U0`` (m/s).
        density_kg_m3: Liquid reference density ``rho0`` (kg/m^3).
        gap_m: Distance from the lowest particle to the face (m), default ``dx``.
        smoothing_ratio: ``h / dx`` the packing is relaxed for.

    Returns:
        The :class:`ParticleSet`.
    """
    from .packing import packed_offsets

    if radius_m <= 0.0 or dx_m <= 0.0:
        raise ValueError("radius_m and dx_m must be positive")
    if dx_m > radius_m / 2.0:
        raise ValueError("a packed droplet needs dx_m <= radius_m / 2")
    gap = dx_m if gap_m is None else float(gap_m)
    offsets, _ = packed_offsets(radius_m, dx_m, smoothing_ratio)
    center = np.array([0.0, 0.0, -gap - float(offsets[:, 2].max())])
    x = np.ascontiguousarray(offsets + center)
    npart = x.shape[0]
    v = np.zeros((npart, 3))
    v[:, 2] = speed_m_s
    mass = np.full(npart, density_kg_m3 * (4.0 / 3.0) * math.pi * radius_m**3 / npart)
    rho = np.full(npart, float(density_kg_m3))
    return ParticleSet(x, v, mass, rho, center)


def make_block(
    n_per_side: tuple[int, int, int],
    dx_m: float,
    density_kg_m3: float,
    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> ParticleSet:
    """A rectangular block of particles on a cubic lattice (uniform density).

    Args:
        n_per_side: Number of particles along x, y, z.
        dx_m: Lattice spacing (m).
        density_kg_m3: Density (kg/m^3); mass ``rho dx^3`` each.
        velocity_m_s: Uniform velocity (m/s).
        origin_m: Position of the first particle (m).

    Returns:
        The :class:`ParticleSet`.
    """
    pairs = zip(n_per_side, origin_m, strict=True)
    axes = [np.arange(n, dtype=np.float64) * dx_m + o for n, o in pairs]
    zz, yy, xx = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    x = np.ascontiguousarray(np.stack([xx.ravel(), yy.ravel(), zz.ravel()], axis=1))
    npart = x.shape[0]
    v = np.tile(np.asarray(velocity_m_s, dtype=np.float64), (npart, 1))
    mass = np.full(npart, density_kg_m3 * dx_m**3)
    rho = np.full(npart, float(density_kg_m3))
    return ParticleSet(x, v, mass, rho, x.mean(axis=0))
