r"""Penalty contact between SPH particles and a (deformable) bilinear quad surface.

This single law is used for the rigid wall (:mod:`sph.rigid`) and for the coupling with the
finite-element substrate, whose deformed impact face is passed in at every coupling step.

Surface description
-------------------
Nodes ``X`` (n_nodes, 3), node velocities ``V`` (n_nodes, 3) and bilinear quads
``quads`` (n_quads, 4), numbered counter-clockwise **as seen from the droplet side**. With
the shape functions ``N_0 = (1-xi)(1-eta)/4``, ``N_1 = (1+xi)(1-eta)/4``,
``N_2 = (1+xi)(1+eta)/4``, ``N_3 = (1-xi)(1+eta)/4`` on ``[-1, 1]^2``, the unit normal
``n = x_xi x x_eta / |x_xi x x_eta|`` then points out of the solid, into the liquid (for the
project's face ``z = 0`` with the solid at ``z > 0``: ``n = (0, 0, -1)``). The shape
functions, the point ``x(xi, eta)``, the tangents ``x_xi``, ``x_eta`` and the unit normal are
written once, as small numba helpers (``bilinear_weights``, ``bilinear_point``,
``tangent_xi``, ``tangent_eta``, ``_unit_normal``) that the closest-point search, the contact
loop, the nodal scatter and :func:`quad_normals` share.

Law
---
For a particle at ``p`` with velocity ``v``, the closest point ``c = x(xi*, eta*)`` on the
surface is found (bin search over the quads, then a projected Gauss-Newton iteration on each
candidate quad; the candidate with the smallest ``|p - c|`` wins). With the signed normal gap
``g = (p - c) . n`` (negative = the particle is inside the solid), the overlap
``delta = d_c - g`` and the normal relative velocity ``v_n = (v - V(c)) . n``,
``V(c) = sum_a N_a V_a``, the contact is active if ``delta > 0`` (and ``g > -depth``, the
tangential offset ``|p - c - g n| <= d_c``) and the normal force magnitude is the linear
spring-dashpot (Cundall & Strack 1979) without tension,

.. math::

    F = \max\left(0,\; k\, \delta - c_n v_n\right),

applied as ``+F n`` on the particle and as ``-F N_a(xi*, eta*) n`` on the 4 nodes of the
quad, so that ``sum(nodal forces) = -sum(particle forces)`` to round-off (the ``N_a`` sum to
one). The contact is frictionless (free slip), matching the inviscid impact models.

Default parameters (:meth:`ContactLaw.from_particles`; the derivation is in docs/sph.md):

* contact distance ``d_c = dx/2``: a particle stands half a lattice spacing off the wall, as
  the first fluid layer does next to a wall in SPH (its volume ``dx^3`` then fills the gap);
* stiffness ``k = kappa rho0 c0^2 dx = kappa m c0^2 / dx^2`` (``kappa = 1``): the
  stiffness of one lattice cell of liquid (bulk modulus ``rho0 c0^2``, area ``dx^2``,
  length ``dx``), so the contact "frequency" ``sqrt(k/m) = c0/dx`` is that of the acoustic
  modes and the contact does not need a smaller step than the acoustic CFL step;
  the overlap under a pressure ``p`` is ``dx p / (kappa rho0 c0^2)`` (about ``dx/100`` at
  ``p = rho0 U0 c0`` with ``c0 = 20 U0``, less at the peak-force time);
* damping ``c_n = 2 zeta sqrt(k m)`` with the damping ratio ``zeta``.

References: P. A. Cundall and O. D. L. Strack, "A discrete numerical model for granular
assemblies", Geotechnique 29 (1979) 47-65 (spring-dashpot penalty); J. J. Monaghan,
"Simulating free surface flows with SPH", J. Comput. Phys. 110 (1994) 399-406 (repulsive
boundary forces for SPH); P. Wriggers, *Computational Contact Mechanics*, 2nd ed.,
Springer (2006), ch. 4 and 9 (closest-point projection on bilinear surfaces, node-to-segment
penalty contact and the consistent distribution with the shape functions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import numpy.typing as npt
from numba import njit, prange
from numba.experimental import structref

from . import (
    _cache,  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
    threads,  # noqa: F401  (sizes numba's thread pool before the first parallel loop)
)
from ._structs import StructType, define_struct
from .diagnostics import column_sums
from .parameters import ContactLaw

__all__ = [
    "ContactLaw",
    "ContactResult",
    "QuadBinner",
    "QuadBins",
    "bilinear_point",
    "bilinear_weights",
    "build_quad_bins",
    "compute_contact",
    "contact_buffer",
    "closest_point_on_quad",
    "finish_contact_result",
    "flat_quad_grid",
    "quad_normals",
    "tangent_eta",
    "tangent_xi",
]


@dataclass
class ContactResult:
    """Output of :func:`compute_contact`.

    Attributes:
        particle_force_N: Contact force on each particle (N), shape (N, 3).
        nodal_force_N: Contact force on each surface node (N), shape (n_nodes, 3).
        total_force_N: Total force on the surface, ``nodal_force_N.sum(axis=0)`` (N).
        max_penetration_m: Largest depth of a particle below the surface, ``max(0, -g)`` (m).
        max_overlap_m: Largest overlap ``d_c - g`` of an active contact (m), 0 if none.
        n_active: Number of particles in contact.
        quad_index: Quad in contact with each particle, -1 if none, shape (N,).
        xi_eta: Parametric coordinates of the contact point, shape (N, 2) (NaN if none).
        gap_m: Signed normal gap ``g`` of each contact (m), NaN if none, shape (N,).
    """

    particle_force_N: npt.NDArray[np.float64]
    nodal_force_N: npt.NDArray[np.float64]
    total_force_N: npt.NDArray[np.float64]
    max_penetration_m: float
    max_overlap_m: float
    n_active: int
    quad_index: npt.NDArray[np.int64]
    xi_eta: npt.NDArray[np.float64]
    gap_m: npt.NDArray[np.float64]

    @classmethod
    def empty(cls, n_particles: int, n_nodes: int) -> ContactResult:
        """A result to be filled in place (the ``out`` of :func:`compute_contact` and
        :func:`sph.axisymmetric.contact.compute_segment_contact`): arrays of the given sizes,
        their values unset."""
        return cls(
            np.empty((n_particles, 3)),
            np.empty((n_nodes, 3)),
            np.empty(3),
            0.0,
            0.0,
            0,
            np.empty(n_particles, dtype=np.int64),
            np.empty((n_particles, 2)),
            np.empty(n_particles),
        )

    def fits(self, n_particles: int, n_nodes: int) -> bool:
        """Whether this result's arrays have the sizes of ``n_particles`` and ``n_nodes``."""
        return self.gap_m.shape == (n_particles,) and self.nodal_force_N.shape == (n_nodes, 3)


@dataclass(frozen=True)
class QuadBins:
    """Uniform 3D bins over a quad surface (each quad listed in every bin its box touches).

    Attributes:
        origin_m: Lower corner of the binned box (m), shape (3,).
        cell_size_m: Bin edge (m).
        dims: Number of bins along x, y, z, shape (3,).
        bin_start: Start of each bin in ``bin_quads``, shape (n_bins + 1,).
        bin_quads: Quad indices, bin after bin.
        quad_lo_m: Lower corner of each quad's box dilated by the margin, shape (n_quads, 3).
        quad_hi_m: Upper corner of each quad's box dilated by the margin, shape (n_quads, 3).
        margin_m: Dilation of the quad boxes (m).
    """

    origin_m: npt.NDArray[np.float64]
    cell_size_m: float
    dims: npt.NDArray[np.int64]
    bin_start: npt.NDArray[np.int64]
    bin_quads: npt.NDArray[np.int64]
    quad_lo_m: npt.NDArray[np.float64]
    quad_hi_m: npt.NDArray[np.float64]
    margin_m: float

    @cached_property
    def _arrays(self) -> _BinArrays:
        """The struct the compiled contact loop reads (built once per :class:`QuadBins`)."""
        return _BinArrays(
            self.origin_m,
            float(self.cell_size_m),
            self.dims,
            self.bin_start,
            self.bin_quads,
            self.quad_lo_m,
            self.quad_hi_m,
        )


# The argument structs of the compiled contact loop (numba structrefs, see sph._structs).


class _PointsType(StructType):
    pass


class _Points(structref.StructRefProxy):
    """Particle positions ``x_m`` (m) and velocities ``v_m_s`` (m/s), (N, 3) each."""

    def __new__(cls, x_m: npt.NDArray[np.float64], v_m_s: npt.NDArray[np.float64]) -> _Points:
        return structref.StructRefProxy.__new__(cls, x_m, v_m_s)


define_struct(_Points, _PointsType, ("x_m", "v_m_s"))


class _SurfaceType(StructType):
    pass


class _Surface(structref.StructRefProxy):
    """Node positions ``x_m`` (m) and velocities ``v_m_s`` (m/s), (n_nodes, 3), ``quads``."""

    def __new__(
        cls,
        x_m: npt.NDArray[np.float64],
        v_m_s: npt.NDArray[np.float64],
        quads: npt.NDArray[np.int64],
    ) -> _Surface:
        return structref.StructRefProxy.__new__(cls, x_m, v_m_s, quads)


define_struct(_Surface, _SurfaceType, ("x_m", "v_m_s", "quads"))


class _BinArraysType(StructType):
    pass


class _BinArrays(structref.StructRefProxy):
    """The fields of :class:`QuadBins` the loop reads (same names, without the margin)."""

    def __new__(
        cls,
        origin_m: npt.NDArray[np.float64],
        cell_size_m: float,
        dims: npt.NDArray[np.int64],
        bin_start: npt.NDArray[np.int64],
        bin_quads: npt.NDArray[np.int64],
        quad_lo_m: npt.NDArray[np.float64],
        quad_hi_m: npt.NDArray[np.float64],
    ) -> _BinArrays:
        return structref.StructRefProxy.__new__(
            cls, origin_m, cell_size_m, dims, bin_start, bin_quads, quad_lo_m, quad_hi_m
        )


define_struct(
    _BinArrays,
    _BinArraysType,
    ("origin_m", "cell_size_m", "dims", "bin_start", "bin_quads", "quad_lo_m", "quad_hi_m"),
)


class _LawConstantsType(StructType):
    pass


class _LawConstants(structref.StructRefProxy):
    """:class:`ContactLaw` as floats (m, m, N/m, N s/m; ``depth_m`` is its search depth)."""

    def __new__(
        cls, distance_m: float, depth_m: float, stiffness_N_m: float, damping_N_s_m: float
    ) -> _LawConstants:
        return structref.StructRefProxy.__new__(
            cls, distance_m, depth_m, stiffness_N_m, damping_N_s_m
        )


define_struct(
    _LawConstants, _LawConstantsType, ("distance_m", "depth_m", "stiffness_N_m", "damping_N_s_m")
)


@lru_cache(maxsize=64)
def _law_constants(law: ContactLaw) -> _LawConstants:
    """The :class:`_LawConstants` of ``law`` (built once per law)."""
    return _LawConstants(
        float(law.distance_m),
        float(law.search_depth_m),
        float(law.stiffness_N_m),
        float(law.damping_N_s_m),
    )


class _ContactArraysType(StructType):
    pass


class _ContactArrays(structref.StructRefProxy):
    """Per-particle outputs: ``force_N`` (N, 3), ``quad_index``, ``xi_eta`` (N, 2), ``gap_m``."""

    def __new__(
        cls,
        force_N: npt.NDArray[np.float64],
        quad_index: npt.NDArray[np.int64],
        xi_eta: npt.NDArray[np.float64],
        gap_m: npt.NDArray[np.float64],
    ) -> _ContactArrays:
        return structref.StructRefProxy.__new__(cls, force_N, quad_index, xi_eta, gap_m)


define_struct(_ContactArrays, _ContactArraysType, ("force_N", "quad_index", "xi_eta", "gap_m"))


@njit(cache=True)
def _quad_boxes(X, quads, margin, lo, hi):
    # Each quad's node box dilated by the margin into lo, hi (nq, 3); returns the mean edge.
    nq = quads.shape[0]
    edge_sum = 0.0
    for q in range(nq):
        for d in range(3):
            a = X[quads[q, 0], d]
            b = a
            for c in range(1, 4):
                v = X[quads[q, c], d]
                if v < a:
                    a = v
                if v > b:
                    b = v
            lo[q, d] = a - margin
            hi[q, d] = b + margin
        e = 0.0
        for d in range(3):
            w = hi[q, d] - lo[q, d] - 2.0 * margin
            if w > e:
                e = w
        edge_sum += e
    return edge_sum / max(nq, 1)


@njit(cache=True)
def _binned_box(lo, hi, cs, max_bins, origin, top, dims):
    # origin = lo.min(axis=0), top = hi.max(axis=0), the bin counts per direction of edge cs,
    # cs grown by 1.1 until there are at most max_bins bins; returns cs.
    for d in range(3):
        origin[d] = lo[0, d]
        top[d] = hi[0, d]
    for q in range(1, lo.shape[0]):
        for d in range(3):
            origin[d] = min(origin[d], lo[q, d])
            top[d] = max(top[d], hi[q, d])
    while True:
        for d in range(3):
            dims[d] = np.int64(math.floor((top[d] - origin[d]) / cs)) + 1
        if float(dims[0]) * float(dims[1]) * float(dims[2]) <= max_bins:
            return cs
        cs *= 1.1


@njit(cache=True)
def _count_bins(lo, hi, origin, cs, dims, counts, rng):
    # rng (nq, 6): each quad's bin range; counts[: nb + 1]: bin starts; returns the entries.
    nq = lo.shape[0]
    nb = dims[0] * dims[1] * dims[2]
    counts[: nb + 1] = 0
    for q in range(nq):
        for d in range(3):
            a = np.int64(math.floor((lo[q, d] - origin[d]) / cs))
            b = np.int64(math.floor((hi[q, d] - origin[d]) / cs))
            rng[q, 2 * d] = min(max(a, 0), dims[d] - 1)
            rng[q, 2 * d + 1] = min(max(b, 0), dims[d] - 1)
        for i in range(rng[q, 0], rng[q, 1] + 1):
            for j in range(rng[q, 2], rng[q, 3] + 1):
                for k in range(rng[q, 4], rng[q, 5] + 1):
                    counts[(i * dims[1] + j) * dims[2] + k + 1] += 1
    for b in range(nb):
        counts[b + 1] += counts[b]
    return counts[nb]


@njit(cache=True)
def _place_bins(rng, dims, counts, fill, out):
    # Each quad into every bin of its range, bin after bin in quad order.
    nb = dims[0] * dims[1] * dims[2]
    fill[:nb] = counts[:nb]
    for q in range(rng.shape[0]):
        for i in range(rng[q, 0], rng[q, 1] + 1):
            for j in range(rng[q, 2], rng[q, 3] + 1):
                for k in range(rng[q, 4], rng[q, 5] + 1):
                    b = (i * dims[1] + j) * dims[2] + k
                    out[fill[b]] = q
                    fill[b] += 1


class QuadBinner:
    """Builds the :class:`QuadBins` of one face connectivity into buffers kept between calls,
    for a face that moves every step (the coupling bins it once per structural step): the
    quads' boxes, the bin counts and the bin lists are refilled in place, grown only when a
    call needs more bins or entries than any before. The arrays of the bins a call returns
    are these buffers: valid until the next call.

    Attributes:
        quads: Connectivity, shape (n_quads, 4).
    """

    def __init__(self, quads: npt.NDArray[np.int64]) -> None:
        """Create the binner and its buffers.

        Args:
            quads: Connectivity (n_quads, 4).

        Raises:
            ValueError: For another shape or no quads.
        """
        Q = np.ascontiguousarray(quads, dtype=np.int64)
        if Q.ndim != 2 or Q.shape[1] != 4 or Q.shape[0] == 0:
            raise ValueError("quads must have shape (n_quads, 4) with n_quads >= 1")
        self.quads = Q
        nq = Q.shape[0]
        self._lo, self._hi = np.empty((nq, 3)), np.empty((nq, 3))
        self._rng = np.empty((nq, 6), dtype=np.int64)
        self._origin, self._top = np.empty(3), np.empty(3)
        self._dims = np.empty(3, dtype=np.int64)
        self._counts = np.empty(0, dtype=np.int64)
        self._fill = np.empty(0, dtype=np.int64)
        self._entries = np.empty(0, dtype=np.int64)

    def bins(
        self,
        surface_x_m: npt.NDArray[np.float64],
        margin_m: float,
        cell_size_m: float | None = None,
    ) -> QuadBins:
        """The bins of the face at ``surface_x_m`` (:func:`build_quad_bins`)."""
        X = np.ascontiguousarray(surface_x_m, dtype=np.float64)
        mean_edge = _quad_boxes(X, self.quads, float(margin_m), self._lo, self._hi)
        cs = float(cell_size_m) if cell_size_m is not None else mean_edge + 2.0 * float(margin_m)
        max_bins = 4 * self.quads.shape[0] + 64
        cs = _binned_box(
            self._lo, self._hi, cs, float(max_bins), self._origin, self._top, self._dims
        )
        nb = int(self._dims[0] * self._dims[1] * self._dims[2])
        if self._counts.shape[0] < nb + 1:
            self._counts = np.empty(2 * (nb + 1), dtype=np.int64)
            self._fill = np.empty(2 * (nb + 1), dtype=np.int64)
        n_entries = int(_count_bins(self._lo, self._hi, self._origin, cs, self._dims,
                                    self._counts, self._rng))  # fmt: skip
        if self._entries.shape[0] < n_entries:
            self._entries = np.empty(2 * n_entries, dtype=np.int64)
        _place_bins(self._rng, self._dims, self._counts, self._fill, self._entries)
        return QuadBins(
            self._origin, cs, self._dims, self._counts[: nb + 1], self._entries[:n_entries],
            self._lo, self._hi, float(margin_m),
        )  # fmt: skip


def build_quad_bins(
    surface_x_m: npt.NDArray[np.float64],
    quads: npt.NDArray[np.int64],
    margin_m: float,
    cell_size_m: float | None = None,
) -> QuadBins:
    """Bin the quads of a surface for closest-point queries.

    Every quad's bounding box, dilated by ``margin_m``, is registered in all the bins it
    overlaps, so a query point within ``margin_m`` of a quad finds it in the point's own bin.
    Cost O(n_quads); rebuilt at every call of :func:`compute_contact` unless passed in (the
    rigid wall reuses it; a deforming surface must be re-binned, which :class:`QuadBinner`
    does into the same buffers every time).

    Args:
        surface_x_m: Node positions (m), shape (n_nodes, 3).
        quads: Connectivity, shape (n_quads, 4).
        margin_m: Dilation of the quad boxes (m), at least the largest query distance.
        cell_size_m: Bin edge (m), default the mean quad size plus ``2 margin_m`` (a quad of
            average size then falls in at most 2 bins per direction).

    Returns:
        The :class:`QuadBins` (its own arrays).
    """
    return QuadBinner(quads).bins(surface_x_m, margin_m, cell_size_m)


# The bilinear-quad helpers. Plain njit functions: LLVM inlines them into their callers (no call
# is left in closest_point_on_quad); numba's IR-level inline="always" gave the same speed but
# made closest_point_on_quad compile 6 times slower.


@njit(cache=True)
def bilinear_weights(xi: float, eta: float) -> tuple[float, float, float, float]:
    """Shape functions ``N_0..N_3`` of the bilinear quad at ``(xi, eta)`` in ``[-1, 1]^2``."""
    return (
        0.25 * (1.0 - xi) * (1.0 - eta),
        0.25 * (1.0 + xi) * (1.0 - eta),
        0.25 * (1.0 + xi) * (1.0 + eta),
        0.25 * (1.0 - xi) * (1.0 + eta),
    )


@njit(cache=True)
def bilinear_point(c0, c1, c2, c3, xi: float, eta: float) -> tuple[float, float, float]:
    """``sum_a N_a(xi, eta) c_a`` for the corner values ``c0..c3`` (arrays (3,)).

    The point of the quad for the node positions, the surface velocity for the node
    velocities.
    """
    n0, n1, n2, n3 = bilinear_weights(xi, eta)
    return (
        n0 * c0[0] + n1 * c1[0] + n2 * c2[0] + n3 * c3[0],
        n0 * c0[1] + n1 * c1[1] + n2 * c2[1] + n3 * c3[1],
        n0 * c0[2] + n1 * c1[2] + n2 * c2[2] + n3 * c3[2],
    )


@njit(cache=True)
def tangent_xi(x0, x1, x2, x3, eta: float) -> tuple[float, float, float]:
    """Tangent ``x_xi = d x / d xi`` of the quad ``x0..x3`` on the line ``eta`` (any ``xi``)."""
    return (
        0.25 * ((1.0 - eta) * (x1[0] - x0[0]) + (1.0 + eta) * (x2[0] - x3[0])),
        0.25 * ((1.0 - eta) * (x1[1] - x0[1]) + (1.0 + eta) * (x2[1] - x3[1])),
        0.25 * ((1.0 - eta) * (x1[2] - x0[2]) + (1.0 + eta) * (x2[2] - x3[2])),
    )


@njit(cache=True)
def tangent_eta(x0, x1, x2, x3, xi: float) -> tuple[float, float, float]:
    """Tangent ``x_eta = d x / d eta`` of the quad ``x0..x3`` on the line ``xi`` (any ``eta``)."""
    return (
        0.25 * ((1.0 - xi) * (x3[0] - x0[0]) + (1.0 + xi) * (x2[0] - x1[0])),
        0.25 * ((1.0 - xi) * (x3[1] - x0[1]) + (1.0 + xi) * (x2[1] - x1[1])),
        0.25 * ((1.0 - xi) * (x3[2] - x0[2]) + (1.0 + xi) * (x2[2] - x1[2])),
    )


@njit(cache=True)
def _unit_normal(a, b) -> tuple[float, float, float]:
    """``a x b / |a x b|`` for two 3-tuples (the zero vector if they are parallel)."""
    nx = a[1] * b[2] - a[2] * b[1]
    ny = a[2] * b[0] - a[0] * b[2]
    nz = a[0] * b[1] - a[1] * b[0]
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn > 0.0:
        nx /= nn
        ny /= nn
        nz /= nn
    return nx, ny, nz


@njit(cache=True)
def _line_parameter(rx: float, ry: float, rz: float, e) -> float:
    """``s`` minimising ``|r - s e|`` (``r`` from the line's origin, ``e`` a 3-tuple)."""
    return (rx * e[0] + ry * e[1] + rz * e[2]) / (e[0] * e[0] + e[1] * e[1] + e[2] * e[2])


@njit(cache=True)
def _edge_eta(px: float, py: float, pz: float, x0, x1, x2, x3, xi: float) -> float:
    """``eta`` of the point nearest ``p`` on the straight line ``x(xi, eta)`` (``xi`` fixed).

    The line is ``o + eta x_eta(xi)`` with ``o = x(xi, 0)`` (not clamped to the quad), ``o``
    evaluated as the mean of the two edges' points, ``(m0 (x0 + x3) + m1 (x1 + x2)) / 2``: the
    same value as ``bilinear_point(xi, 0)`` in exact arithmetic, kept in this form because a
    particle midway between two quads (a lattice droplet above a face of the same spacing)
    picks its quad by the last bit of this distance.
    """
    ox, oy, oz = _edge_origin(x0, x3, x1, x2, xi)
    return _line_parameter(px - ox, py - oy, pz - oz, tangent_eta(x0, x1, x2, x3, xi))


@njit(cache=True)
def _edge_xi(px: float, py: float, pz: float, x0, x1, x2, x3, eta: float) -> float:
    """``xi`` of the point nearest ``p`` on the straight line ``x(xi, eta)`` (``eta`` fixed)."""
    ox, oy, oz = _edge_origin(x0, x1, x3, x2, eta)  # see _edge_eta
    return _line_parameter(px - ox, py - oy, pz - oz, tangent_xi(x0, x1, x2, x3, eta))


@njit(cache=True)
def _edge_origin(a0, a1, b0, b1, s: float) -> tuple[float, float, float]:
    """``(m0 (a0 + a1) + m1 (b0 + b1)) / 2`` with ``m0, m1 = (1 -+ s) / 2``."""
    m0 = 0.5 * (1.0 - s)
    m1 = 0.5 * (1.0 + s)
    return (
        0.5 * (m0 * (a0[0] + a1[0]) + m1 * (b0[0] + b1[0])),
        0.5 * (m0 * (a0[1] + a1[1]) + m1 * (b0[1] + b1[1])),
        0.5 * (m0 * (a0[2] + a1[2]) + m1 * (b0[2] + b1[2])),
    )


@njit(cache=True)
def closest_point_on_quad(
    px: float,
    py: float,
    pz: float,
    x0: npt.NDArray[np.float64],
    x1: npt.NDArray[np.float64],
    x2: npt.NDArray[np.float64],
    x3: npt.NDArray[np.float64],
) -> tuple[float, float, float, float, float, float, float, float]:
    """Closest point of the bilinear quad ``(x0, x1, x2, x3)`` to ``p``.

    Projected Gauss-Newton iteration on ``min |x(xi, eta) - p|^2`` over ``[-1, 1]^2``,
    started at the centre; when a step leaves the square the coordinate is clamped and the
    other one is re-solved along that (straight) edge. Exact in one iteration for a
    parallelogram, a few iterations for a mildly warped quad.

    Args:
        px: x of the query point (m).
        py: y of the query point (m).
        pz: z of the query point (m).
        x0: Node 0 position, array (3,).
        x1: Node 1 position, array (3,).
        x2: Node 2 position, array (3,).
        x3: Node 3 position, array (3,).

    Returns:
        ``(xi, eta, cx, cy, cz, nx, ny, nz)``: parametric and physical coordinates of the
        closest point and the unit normal ``x_xi x x_eta / |.|`` there.
    """
    xi = 0.0
    eta = 0.0
    converged = False
    for iteration in range(31):
        # Point and tangents at (xi, eta); the pass after the last update only evaluates them.
        cx, cy, cz = bilinear_point(x0, x1, x2, x3, xi, eta)
        ax, ay, az = tangent_xi(x0, x1, x2, x3, eta)
        bx, by, bz = tangent_eta(x0, x1, x2, x3, xi)
        if converged or iteration == 30:
            break
        rx = px - cx
        ry = py - cy
        rz = pz - cz
        aa = ax * ax + ay * ay + az * az
        ab = ax * bx + ay * by + az * bz
        bb = bx * bx + by * by + bz * bz
        ra = rx * ax + ry * ay + rz * az
        rb = rx * bx + ry * by + rz * bz
        det = aa * bb - ab * ab
        if det <= 0.0:
            break
        xi_new = xi + (bb * ra - ab * rb) / det
        eta_new = eta + (aa * rb - ab * ra) / det
        if xi_new < -1.0 or xi_new > 1.0:
            xi_new = min(max(xi_new, -1.0), 1.0)
            eta_new = _edge_eta(px, py, pz, x0, x1, x2, x3, xi_new)
        if eta_new < -1.0 or eta_new > 1.0:
            eta_new = min(max(eta_new, -1.0), 1.0)
            xi_new = min(max(_edge_xi(px, py, pz, x0, x1, x2, x3, eta_new), -1.0), 1.0)
        converged = abs(xi_new - xi) + abs(eta_new - eta) < 1e-13
        xi = xi_new
        eta = eta_new
    nx, ny, nz = _unit_normal((ax, ay, az), (bx, by, bz))
    return xi, eta, cx, cy, cz, nx, ny, nz


@njit(cache=True)
def _bin_of(px: float, py: float, pz: float, origin, cs: float, dims) -> int:
    """Index of the bin (of :class:`QuadBins`) holding ``p``, -1 outside the binned box."""
    if px < origin[0] or py < origin[1] or pz < origin[2]:
        return -1
    if (
        px >= origin[0] + dims[0] * cs
        or py >= origin[1] + dims[1] * cs
        or pz >= origin[2] + dims[2] * cs
    ):
        return -1
    bi = min(np.int64(math.floor((px - origin[0]) / cs)), dims[0] - 1)
    bj = min(np.int64(math.floor((py - origin[1]) / cs)), dims[1] - 1)
    bk = min(np.int64(math.floor((pz - origin[2]) / cs)), dims[2] - 1)
    return (bi * dims[1] + bj) * dims[2] + bk


@njit(cache=True)
def _node_box_distance2(px: float, py: float, pz: float, x0, x1, x2, x3) -> float:
    """Squared distance from ``p`` to the axis-aligned box of the four nodes (0 inside)."""
    d2 = 0.0
    for d, v in enumerate((px, py, pz)):
        lo = min(min(x0[d], x1[d]), min(x2[d], x3[d]))
        hi = max(max(x0[d], x1[d]), max(x2[d], x3[d]))
        e = max(lo - v, 0.0, v - hi)
        d2 += e * e
    return d2


@njit(cache=True)
def _nodes(X, quads, q):
    """The four nodes of quad ``q`` as 3-tuples (values: unlike row views ``X[a]`` they cost no
    reference count, an atomic operation on ``X`` that the threads contend for)."""
    a, b, c, d = quads[q, 0], quads[q, 1], quads[q, 2], quads[q, 3]
    return (
        (X[a, 0], X[a, 1], X[a, 2]),
        (X[b, 0], X[b, 1], X[b, 2]),
        (X[c, 0], X[c, 1], X[c, 2]),
        (X[d, 0], X[d, 1], X[d, 2]),
    )


@njit(cache=True)
def _box_distance2(px: float, py: float, pz: float, X, quads, q, lo, hi) -> float:
    """Squared distance from ``p`` to quad ``q``'s node box, ``inf`` if ``p`` is outside the
    quad's dilated box (the quad is then no candidate)."""
    if px < lo[q, 0] or px > hi[q, 0] or py < lo[q, 1] or py > hi[q, 1]:
        return np.inf
    if pz < lo[q, 2] or pz > hi[q, 2]:
        return np.inf
    x0, x1, x2, x3 = _nodes(X, quads, q)
    return _node_box_distance2(px, py, pz, x0, x1, x2, x3)


@njit(cache=True)
def _closest_on(px: float, py: float, pz: float, X, quads, q):
    """``(q, d2, xi, eta, g, nx, ny, nz)`` of quad ``q`` (see :func:`_nearest_quad`)."""
    x0, x1, x2, x3 = _nodes(X, quads, q)
    xi, eta, cx, cy, cz, nx, ny, nz = closest_point_on_quad(px, py, pz, x0, x1, x2, x3)
    rx = px - cx
    ry = py - cy
    rz = pz - cz
    return (q, rx * rx + ry * ry + rz * rz, xi, eta, rx * nx + ry * ny + rz * nz, nx, ny, nz)


# A plain function called from the parallel loop: inlined into numba's parallel loop body
# (inline="always", as it was) LLVM optimised it worse, and the contact of a spread lamella
# (33,000 particles near the wall, R0/24 at 2 ms, in isolation) took 11.8 ms against 8.5 ms.
@njit(cache=True)
def _nearest_quad(px: float, py: float, pz: float, X, quads, candidates, lo, hi):
    """Nearest closest point to ``p`` over the ``candidates`` whose dilated box holds ``p``.

    Returns ``(q, d2, xi, eta, g, nx, ny, nz)``: the quad (-1 if none), the squared distance,
    the parametric coordinates, the signed normal gap ``(p - c) . n`` and the normal; of
    quads at the same distance, the one of lowest index (the first candidate: the candidates
    are in quad order).

    A bilinear quad lies in the box of its nodes, so a quad whose box is farther than the
    best distance so far cannot be nearer: the quad with the nearest box is solved first
    (on a face it is nearly always the nearest quad), and the others only if their box is
    within the best distance (the slack keeps round-off from ever dropping a quad that would
    win). Solving the candidates in their order instead, a particle of a spread lamella
    (R0/24 at 2 ms, within the search margin of a flat wall) solved 3.5 quads on average,
    against 1.0 this way; the result is the same quad either way.
    """
    first = -1
    first_d2 = np.inf
    for q in candidates:
        b2 = _box_distance2(px, py, pz, X, quads, q, lo, hi)
        if b2 < first_d2:
            first = q
            first_d2 = b2
    if first < 0:
        return (-1, np.inf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    best = _closest_on(px, py, pz, X, quads, first)
    for q in candidates:
        if q == first or _box_distance2(px, py, pz, X, quads, q, lo, hi) > best[1] * (1.0 + 1e-9):
            continue
        trial = _closest_on(px, py, pz, X, quads, q)
        if trial[1] < best[1] or (trial[1] == best[1] and q < best[0]):
            best = trial
    return best


@njit(cache=True, parallel=True)
def _contact_particles(particles, surface, bins, law, out):
    # One particle per iteration (each owns its outputs): bin, nearest quad, penalty force.
    # Every struct field is bound to a local before the prange loop (see sph._structs).
    x = particles.x_m
    v = particles.v_m_s
    X = surface.x_m
    V = surface.v_m_s
    quads = surface.quads
    origin = bins.origin_m
    cs = bins.cell_size_m
    dims = bins.dims
    bin_start = bins.bin_start
    bin_quads = bins.bin_quads
    qlo = bins.quad_lo_m
    qhi = bins.quad_hi_m
    d_c = law.distance_m
    depth = law.depth_m
    k = law.stiffness_N_m
    c_n = law.damping_N_s_m
    force = out.force_N
    qidx = out.quad_index
    xieta = out.xi_eta
    gap = out.gap_m
    for i in prange(x.shape[0]):
        force[i, 0] = 0.0
        force[i, 1] = 0.0
        force[i, 2] = 0.0
        qidx[i] = -1
        xieta[i, 0] = np.nan
        xieta[i, 1] = np.nan
        gap[i] = np.nan
        px = x[i, 0]
        py = x[i, 1]
        pz = x[i, 2]
        b = _bin_of(px, py, pz, origin, cs, dims)  # cheap rejection far from the surface
        if b < 0:
            continue
        candidates = bin_quads[bin_start[b] : bin_start[b + 1]]
        q, d2, xi, eta, g, nx, ny, nz = _nearest_quad(px, py, pz, X, quads, candidates, qlo, qhi)
        if q < 0 or g >= d_c or g <= -depth or d2 - g * g > d_c * d_c:
            continue
        vsx, vsy, vsz = bilinear_point(
            V[quads[q, 0]], V[quads[q, 1]], V[quads[q, 2]], V[quads[q, 3]], xi, eta
        )
        vn = (v[i, 0] - vsx) * nx + (v[i, 1] - vsy) * ny + (v[i, 2] - vsz) * nz
        f = k * (d_c - g) - c_n * vn
        if f < 0.0:
            f = 0.0
        force[i, 0] = f * nx
        force[i, 1] = f * ny
        force[i, 2] = f * nz
        qidx[i] = q
        xieta[i, 0] = xi
        xieta[i, 1] = eta
        gap[i] = g


@njit(cache=True)
def _scatter_to_nodes(out, quads, nodal):
    # -F N_a(xi, eta) on the quad's nodes; serial, in particle order: deterministic, race-free.
    force = out.force_N
    qidx = out.quad_index
    xieta = out.xi_eta
    nodal[:] = 0.0
    for i in range(force.shape[0]):
        q = qidx[i]
        if q < 0:
            continue
        sh = bilinear_weights(xieta[i, 0], xieta[i, 1])
        for d in range(3):
            f = force[i, d]
            nodal[quads[q, 0], d] -= sh[0] * f
            nodal[quads[q, 1], d] -= sh[1] * f
            nodal[quads[q, 2], d] -= sh[2] * f
            nodal[quads[q, 3], d] -= sh[3] * f


@njit(cache=True)
def _active_extremes(contact_index, gap_m, distance_m):
    """``(n_active, max_penetration_m, max_overlap_m)`` of the contacts whose index is >= 0:
    their number, ``max(0, -min g)`` and ``max(0, max(d_c - g))`` (0 if none), without a
    temporary array."""
    n_active = 0
    g_min = np.inf
    g_max_overlap = -np.inf
    for i in range(contact_index.shape[0]):
        if contact_index[i] < 0:
            continue
        n_active += 1
        g = gap_m[i]
        g_min = min(g_min, g)
        g_max_overlap = max(g_max_overlap, distance_m - g)
    if n_active == 0:
        return 0, 0.0, 0.0
    return n_active, max(0.0, -g_min), max(0.0, g_max_overlap)


def compute_contact(
    x_m: npt.NDArray[np.float64],
    v_m_s: npt.NDArray[np.float64],
    surface_x_m: npt.NDArray[np.float64],
    surface_v_m_s: npt.NDArray[np.float64] | None,
    quads: npt.NDArray[np.int64],
    law: ContactLaw,
    bins: QuadBins | None = None,
    out: ContactResult | None = None,
) -> ContactResult:
    """Penalty contact forces between particles and a bilinear quad surface.

    Args:
        x_m: Particle positions (m), shape (N, 3).
        v_m_s: Particle velocities (m/s), shape (N, 3).
        surface_x_m: Current (deformed) node positions (m), shape (n_nodes, 3).
        surface_v_m_s: Node velocities (m/s), shape (n_nodes, 3); ``None`` = at rest.
        quads: Connectivity (n_quads, 4), counter-clockwise seen from the droplet side.
        law: The :class:`ContactLaw`.
        bins: Prebuilt :class:`QuadBins` for exactly these node positions (for a static
            surface); built here if ``None``. Its margin must be at least
            ``max(law.distance_m, law.search_depth_m)``.
        out: A result of these sizes (:meth:`ContactResult.empty`) to fill in place and
            return, so that a time loop allocates no arrays; a new one if ``None``.

    Returns:
        The :class:`ContactResult` (``out`` if given).

    Raises:
        ValueError: For arrays of inconsistent shapes, bins of too small a margin or an
            ``out`` of other sizes.
    """
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    v = np.ascontiguousarray(v_m_s, dtype=np.float64)
    X = np.ascontiguousarray(surface_x_m, dtype=np.float64)
    V = np.zeros_like(X) if surface_v_m_s is None else surface_v_m_s
    V = np.ascontiguousarray(V, dtype=np.float64)
    Q = np.ascontiguousarray(quads, dtype=np.int64)
    if x.shape != v.shape or x.ndim != 2 or x.shape[1] != 3:
        raise ValueError("x_m and v_m_s must both have shape (N, 3)")
    if X.shape != V.shape or X.ndim != 2 or X.shape[1] != 3:
        raise ValueError("surface_x_m and surface_v_m_s must both have shape (n_nodes, 3)")
    margin = max(law.distance_m, law.search_depth_m)
    if bins is None:
        bins = build_quad_bins(X, Q, margin)
    elif bins.margin_m < margin:
        raise ValueError("bins were built with a margin smaller than the contact law needs")
    res = contact_buffer(out, x.shape[0], X.shape[0])
    arrays = _ContactArrays(res.particle_force_N, res.quad_index, res.xi_eta, res.gap_m)
    _contact_particles(_Points(x, v), _Surface(X, V, Q), bins._arrays, _law_constants(law), arrays)
    _scatter_to_nodes(arrays, Q, res.nodal_force_N)
    return finish_contact_result(res, law.distance_m)


def contact_buffer(out: ContactResult | None, n_particles: int, n_nodes: int) -> ContactResult:
    """``out`` checked against the sizes, or a new :meth:`ContactResult.empty`."""
    if out is None:
        return ContactResult.empty(n_particles, n_nodes)
    if not out.fits(n_particles, n_nodes):
        raise ValueError(
            f"out has the sizes of {out.gap_m.shape[0]} particles and "
            f"{out.nodal_force_N.shape[0]} nodes, not {n_particles} and {n_nodes}"
        )
    return out


def finish_contact_result(res: ContactResult, distance_m: float) -> ContactResult:
    """Set the resultant, the penetration and overlap maxima and the contact count of a
    result whose per-particle arrays and nodal forces are filled (in place; returns ``res``)."""
    column_sums(res.nodal_force_N, res.total_force_N)
    res.n_active, res.max_penetration_m, res.max_overlap_m = _active_extremes(
        res.quad_index, res.gap_m, float(distance_m)
    )
    return res


def flat_quad_grid(
    half_width_m: float, spacing_m: float, z_m: float = 0.0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """A flat square grid of quads in the plane ``z = z_m``, normals towards ``-z``.

    The grid covers ``|x|, |y| <= half_width_m`` with ``ceil(2 half_width / spacing)`` quads
    per side (the spacing is adjusted to fit). Quads are counter-clockwise seen from
    ``z < z_m`` (the droplet side), so :func:`quad_normals` gives ``(0, 0, -1)``.

    Args:
        half_width_m: Half the side of the square (m).
        spacing_m: Target quad size (m).
        z_m: Height of the plane (m).

    Returns:
        ``(X, quads)``: node positions (n_nodes, 3) and connectivity (n_quads, 4).
    """
    nq = max(1, int(math.ceil(2.0 * half_width_m / spacing_m - 1e-9)))
    s = np.linspace(-half_width_m, half_width_m, nq + 1)
    gx, gy = np.meshgrid(s, s, indexing="ij")
    X = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, float(z_m))], axis=1)
    i, j = np.meshgrid(np.arange(nq), np.arange(nq), indexing="ij")
    i = i.ravel()
    j = j.ravel()

    def nid(a: npt.NDArray[np.int64], b: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        return a * (nq + 1) + b

    # (i, j) -> (i, j+1) -> (i+1, j+1) -> (i+1, j): x_xi = +y, x_eta = +x, normal y x x = -z.
    quads = np.stack([nid(i, j), nid(i, j + 1), nid(i + 1, j + 1), nid(i + 1, j)], axis=1)
    return np.ascontiguousarray(X), np.ascontiguousarray(quads.astype(np.int64))


@njit(cache=True)
def _quad_normals(X, quads):
    out = np.empty((quads.shape[0], 3))
    for q in range(quads.shape[0]):
        x0 = X[quads[q, 0]]
        x1 = X[quads[q, 1]]
        x2 = X[quads[q, 2]]
        x3 = X[quads[q, 3]]
        n = _unit_normal(tangent_xi(x0, x1, x2, x3, 0.0), tangent_eta(x0, x1, x2, x3, 0.0))
        out[q, 0] = n[0]
        out[q, 1] = n[1]
        out[q, 2] = n[2]
    return out


def quad_normals(
    surface_x_m: npt.NDArray[np.float64], quads: npt.NDArray[np.int64]
) -> npt.NDArray[np.float64]:
    """Unit normal of each quad at its centre, ``x_xi x x_eta / |.|`` (for checks).

    Args:
        surface_x_m: Node positions (m), shape (n_nodes, 3).
        quads: Connectivity, shape (n_quads, 4).

    Returns:
        Normals, shape (n_quads, 3); they point into the liquid for a correct numbering
        (zero for a degenerate quad).
    """
    X = np.ascontiguousarray(surface_x_m, dtype=np.float64)
    Q = np.ascontiguousarray(quads, dtype=np.int64)
    return _quad_normals(X, Q.reshape(-1, 4))
