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
project's face ``z = 0`` with the solid at ``z > 0``: ``n = (0, 0, -1)``).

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

import numpy as np
import numpy.typing as npt
from numba import njit, prange

__all__ = [
    "ContactLaw",
    "ContactResult",
    "QuadBins",
    "build_quad_bins",
    "compute_contact",
    "closest_point_on_quad",
    "flat_quad_grid",
    "quad_normals",
]


@dataclass(frozen=True)
class ContactLaw:
    """Parameters of the penalty contact law.

    Attributes:
        distance_m: Contact distance ``d_c`` (m): the force starts when the normal gap drops
            below it.
        stiffness_N_m: Penalty stiffness ``k`` per particle (N/m).
        damping_N_s_m: Normal damping coefficient ``c_n`` (N s/m).
        depth_m: Deepest penetration below the surface that is still detected (m);
            default ``4 d_c``.
    """

    distance_m: float
    stiffness_N_m: float
    damping_N_s_m: float = 0.0
    depth_m: float | None = None

    @property
    def search_depth_m(self) -> float:
        """The penetration depth down to which particles are found (m)."""
        return 4.0 * self.distance_m if self.depth_m is None else float(self.depth_m)

    @classmethod
    def from_particles(
        cls,
        dx_m: float,
        particle_mass_kg: float,
        c0_m_s: float,
        stiffness_factor: float = 1.0,
        damping_ratio: float = 0.5,
        distance_m: float | None = None,
    ) -> ContactLaw:
        """Default law for particles of spacing ``dx``, mass ``m`` and sound speed ``c0``.

        ``d_c = dx/2``, ``k = kappa m c0^2 / dx^2``, ``c_n = 2 zeta sqrt(k m)``.

        Args:
            dx_m: Particle spacing (m).
            particle_mass_kg: Particle mass (kg).
            c0_m_s: Numerical sound speed (m/s).
            stiffness_factor: ``kappa`` (dimensionless).
            damping_ratio: ``zeta`` (dimensionless, 1 = critical for a lone particle).
            distance_m: Contact distance (m), default ``dx/2``.

        Returns:
            The :class:`ContactLaw`.
        """
        k = stiffness_factor * particle_mass_kg * c0_m_s**2 / dx_m**2
        c = 2.0 * damping_ratio * math.sqrt(k * particle_mass_kg)
        d = 0.5 * dx_m if distance_m is None else float(distance_m)
        return cls(distance_m=d, stiffness_N_m=k, damping_N_s_m=c)

    def stable_time_step_s(self, particle_mass_kg: float) -> float:
        """Largest step for which the contact oscillator is integrated comfortably.

        ``dt_c = 0.6 (sqrt(1 + zeta^2) - zeta) / omega`` with ``omega = sqrt(k/m)`` and
        ``zeta = c_n / (2 sqrt(k m))``: 30 % of the velocity-Verlet stability limit
        ``2 (sqrt(1 + zeta^2) - zeta) / omega`` of a damped oscillator (about 10 steps per
        contact period for ``zeta = 0``). With the default law (``k = m c0^2/dx^2``,
        ``zeta = 0.5``) this is ``0.37 dx / c0``, above the acoustic step
        ``0.25 * 1.3 dx / (c0 + max|v|) <= 0.325 dx / c0``, so the contact never limits.

        Args:
            particle_mass_kg: The (smallest) particle mass (kg).

        Returns:
            ``dt_c`` in s (``inf`` for a zero stiffness).
        """
        if self.stiffness_N_m <= 0.0:
            return math.inf
        omega = math.sqrt(self.stiffness_N_m / particle_mass_kg)
        zeta = self.damping_N_s_m / (2.0 * math.sqrt(self.stiffness_N_m * particle_mass_kg))
        return 0.6 * (math.sqrt(1.0 + zeta * zeta) - zeta) / omega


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


@njit
def _quad_boxes(X, quads, margin):
    nq = quads.shape[0]
    lo = np.empty((nq, 3))
    hi = np.empty((nq, 3))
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
    return lo, hi, edge_sum / max(nq, 1)


@njit
def _fill_bins(lo, hi, origin, cs, dims):
    nq = lo.shape[0]
    nb = dims[0] * dims[1] * dims[2]
    counts = np.zeros(nb + 1, dtype=np.int64)
    rng = np.empty((nq, 6), dtype=np.int64)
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
    fill = counts[:nb].copy()
    out = np.empty(counts[nb], dtype=np.int64)
    for q in range(nq):
        for i in range(rng[q, 0], rng[q, 1] + 1):
            for j in range(rng[q, 2], rng[q, 3] + 1):
                for k in range(rng[q, 4], rng[q, 5] + 1):
                    b = (i * dims[1] + j) * dims[2] + k
                    out[fill[b]] = q
                    fill[b] += 1
    return counts, out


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
    rigid wall reuses it; a deforming surface must be re-binned).

    Args:
        surface_x_m: Node positions (m), shape (n_nodes, 3).
        quads: Connectivity, shape (n_quads, 4).
        margin_m: Dilation of the quad boxes (m), at least the largest query distance.
        cell_size_m: Bin edge (m), default the mean quad size plus ``2 margin_m`` (a quad of
            average size then falls in at most 2 bins per direction).

    Returns:
        The :class:`QuadBins`.
    """
    X = np.ascontiguousarray(surface_x_m, dtype=np.float64)
    Q = np.ascontiguousarray(quads, dtype=np.int64)
    if Q.ndim != 2 or Q.shape[1] != 4 or Q.shape[0] == 0:
        raise ValueError("quads must have shape (n_quads, 4) with n_quads >= 1")
    lo, hi, mean_edge = _quad_boxes(X, Q, float(margin_m))
    cs = float(cell_size_m) if cell_size_m is not None else mean_edge + 2.0 * float(margin_m)
    origin = lo.min(axis=0)
    top = hi.max(axis=0)
    max_bins = 4 * Q.shape[0] + 64
    while True:
        dims = (np.floor((top - origin) / cs).astype(np.int64) + 1).astype(np.int64)
        if float(np.prod(dims.astype(np.float64))) <= max_bins:
            break
        cs *= 1.1
    counts, out = _fill_bins(lo, hi, origin, cs, dims)
    return QuadBins(origin, cs, dims, counts, out, lo, hi, float(margin_m))


@njit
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
    cx = cy = cz = 0.0
    ax = ay = az = 0.0
    bx = by = bz = 0.0
    for _ in range(30):
        n0 = 0.25 * (1.0 - xi) * (1.0 - eta)
        n1 = 0.25 * (1.0 + xi) * (1.0 - eta)
        n2 = 0.25 * (1.0 + xi) * (1.0 + eta)
        n3 = 0.25 * (1.0 - xi) * (1.0 + eta)
        cx = n0 * x0[0] + n1 * x1[0] + n2 * x2[0] + n3 * x3[0]
        cy = n0 * x0[1] + n1 * x1[1] + n2 * x2[1] + n3 * x3[1]
        cz = n0 * x0[2] + n1 * x1[2] + n2 * x2[2] + n3 * x3[2]
        # Tangents x_xi (a) and x_eta (b).
        ax = 0.25 * ((1.0 - eta) * (x1[0] - x0[0]) + (1.0 + eta) * (x2[0] - x3[0]))
        ay = 0.25 * ((1.0 - eta) * (x1[1] - x0[1]) + (1.0 + eta) * (x2[1] - x3[1]))
        az = 0.25 * ((1.0 - eta) * (x1[2] - x0[2]) + (1.0 + eta) * (x2[2] - x3[2]))
        bx = 0.25 * ((1.0 - xi) * (x3[0] - x0[0]) + (1.0 + xi) * (x2[0] - x1[0]))
        by = 0.25 * ((1.0 - xi) * (x3[1] - x0[1]) + (1.0 + xi) * (x2[1] - x1[1]))
        bz = 0.25 * ((1.0 - xi) * (x3[2] - x0[2]) + (1.0 + xi) * (x2[2] - x1[2]))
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
        dxi = (bb * ra - ab * rb) / det
        deta = (aa * rb - ab * ra) / det
        xi_new = xi + dxi
        eta_new = eta + deta
        if xi_new < -1.0 or xi_new > 1.0:
            xi_new = min(max(xi_new, -1.0), 1.0)
            # Re-solve eta along the edge xi = xi_new (tangent b at that xi).
            ex = 0.25 * ((1.0 - xi_new) * (x3[0] - x0[0]) + (1.0 + xi_new) * (x2[0] - x1[0]))
            ey = 0.25 * ((1.0 - xi_new) * (x3[1] - x0[1]) + (1.0 + xi_new) * (x2[1] - x1[1]))
            ez = 0.25 * ((1.0 - xi_new) * (x3[2] - x0[2]) + (1.0 + xi_new) * (x2[2] - x1[2]))
            m0 = 0.5 * (1.0 - xi_new)
            m1 = 0.5 * (1.0 + xi_new)
            # Edge midpoint (eta = 0) on the line xi = xi_new.
            ox = 0.5 * (m0 * (x0[0] + x3[0]) + m1 * (x1[0] + x2[0]))
            oy = 0.5 * (m0 * (x0[1] + x3[1]) + m1 * (x1[1] + x2[1]))
            oz = 0.5 * (m0 * (x0[2] + x3[2]) + m1 * (x1[2] + x2[2]))
            ee = ex * ex + ey * ey + ez * ez
            eta_new = ((px - ox) * ex + (py - oy) * ey + (pz - oz) * ez) / ee
        if eta_new < -1.0 or eta_new > 1.0:
            eta_new = min(max(eta_new, -1.0), 1.0)
            ex = 0.25 * ((1.0 - eta_new) * (x1[0] - x0[0]) + (1.0 + eta_new) * (x2[0] - x3[0]))
            ey = 0.25 * ((1.0 - eta_new) * (x1[1] - x0[1]) + (1.0 + eta_new) * (x2[1] - x3[1]))
            ez = 0.25 * ((1.0 - eta_new) * (x1[2] - x0[2]) + (1.0 + eta_new) * (x2[2] - x3[2]))
            m0 = 0.5 * (1.0 - eta_new)
            m1 = 0.5 * (1.0 + eta_new)
            ox = 0.5 * (m0 * (x0[0] + x1[0]) + m1 * (x3[0] + x2[0]))
            oy = 0.5 * (m0 * (x0[1] + x1[1]) + m1 * (x3[1] + x2[1]))
            oz = 0.5 * (m0 * (x0[2] + x1[2]) + m1 * (x3[2] + x2[2]))
            ee = ex * ex + ey * ey + ez * ez
            xi_new = ((px - ox) * ex + (py - oy) * ey + (pz - oz) * ez) / ee
            xi_new = min(max(xi_new, -1.0), 1.0)
        step = abs(xi_new - xi) + abs(eta_new - eta)
        xi = xi_new
        eta = eta_new
        if step < 1e-13:
            break
    # Final point and normal at the converged (xi, eta).
    n0 = 0.25 * (1.0 - xi) * (1.0 - eta)
    n1 = 0.25 * (1.0 + xi) * (1.0 - eta)
    n2 = 0.25 * (1.0 + xi) * (1.0 + eta)
    n3 = 0.25 * (1.0 - xi) * (1.0 + eta)
    cx = n0 * x0[0] + n1 * x1[0] + n2 * x2[0] + n3 * x3[0]
    cy = n0 * x0[1] + n1 * x1[1] + n2 * x2[1] + n3 * x3[1]
    cz = n0 * x0[2] + n1 * x1[2] + n2 * x2[2] + n3 * x3[2]
    ax = 0.25 * ((1.0 - eta) * (x1[0] - x0[0]) + (1.0 + eta) * (x2[0] - x3[0]))
    ay = 0.25 * ((1.0 - eta) * (x1[1] - x0[1]) + (1.0 + eta) * (x2[1] - x3[1]))
    az = 0.25 * ((1.0 - eta) * (x1[2] - x0[2]) + (1.0 + eta) * (x2[2] - x3[2]))
    bx = 0.25 * ((1.0 - xi) * (x3[0] - x0[0]) + (1.0 + xi) * (x2[0] - x1[0]))
    by = 0.25 * ((1.0 - xi) * (x3[1] - x0[1]) + (1.0 + xi) * (x2[1] - x1[1]))
    bz = 0.25 * ((1.0 - xi) * (x3[2] - x0[2]) + (1.0 + xi) * (x2[2] - x1[2]))
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn > 0.0:
        nx /= nn
        ny /= nn
        nz /= nn
    return xi, eta, cx, cy, cz, nx, ny, nz


@njit(parallel=True)
def _contact_particles(
    x,
    v,
    X,
    V,
    quads,
    origin,
    cs,
    dims,
    bin_start,
    bin_quads,
    qlo,
    qhi,
    d_c,
    depth,
    k,
    c_n,
    force,
    qidx,
    xieta,
    gap,
):
    n = x.shape[0]
    glo0 = origin[0]
    glo1 = origin[1]
    glo2 = origin[2]
    ghi0 = origin[0] + dims[0] * cs
    ghi1 = origin[1] + dims[1] * cs
    ghi2 = origin[2] + dims[2] * cs
    for i in prange(n):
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
        # Cheap rejection of the particles far from the surface.
        if px < glo0 or py < glo1 or pz < glo2 or px >= ghi0 or py >= ghi1 or pz >= ghi2:
            continue
        bi = min(np.int64(math.floor((px - glo0) / cs)), dims[0] - 1)
        bj = min(np.int64(math.floor((py - glo1) / cs)), dims[1] - 1)
        bk = min(np.int64(math.floor((pz - glo2) / cs)), dims[2] - 1)
        b = (bi * dims[1] + bj) * dims[2] + bk
        best_d2 = np.inf
        best_q = -1
        bxi = 0.0
        beta = 0.0
        bg = 0.0
        bnx = 0.0
        bny = 0.0
        bnz = 0.0
        for s in range(bin_start[b], bin_start[b + 1]):
            q = bin_quads[s]
            if (
                px < qlo[q, 0]
                or px > qhi[q, 0]
                or py < qlo[q, 1]
                or py > qhi[q, 1]
                or pz < qlo[q, 2]
                or pz > qhi[q, 2]
            ):
                continue
            xi, eta, cx, cy, cz, nx, ny, nz = closest_point_on_quad(
                px, py, pz, X[quads[q, 0]], X[quads[q, 1]], X[quads[q, 2]], X[quads[q, 3]]
            )
            rx = px - cx
            ry = py - cy
            rz = pz - cz
            d2 = rx * rx + ry * ry + rz * rz
            if d2 < best_d2:
                best_d2 = d2
                best_q = q
                bxi = xi
                beta = eta
                bg = rx * nx + ry * ny + rz * nz
                bnx = nx
                bny = ny
                bnz = nz
        if best_q < 0:
            continue
        if bg >= d_c or bg <= -depth:
            continue
        lat2 = best_d2 - bg * bg
        if lat2 > d_c * d_c:
            continue
        n0 = 0.25 * (1.0 - bxi) * (1.0 - beta)
        n1 = 0.25 * (1.0 + bxi) * (1.0 - beta)
        n2 = 0.25 * (1.0 + bxi) * (1.0 + beta)
        n3 = 0.25 * (1.0 - bxi) * (1.0 + beta)
        q0 = quads[best_q, 0]
        q1 = quads[best_q, 1]
        q2 = quads[best_q, 2]
        q3 = quads[best_q, 3]
        vsx = n0 * V[q0, 0] + n1 * V[q1, 0] + n2 * V[q2, 0] + n3 * V[q3, 0]
        vsy = n0 * V[q0, 1] + n1 * V[q1, 1] + n2 * V[q2, 1] + n3 * V[q3, 1]
        vsz = n0 * V[q0, 2] + n1 * V[q1, 2] + n2 * V[q2, 2] + n3 * V[q3, 2]
        vn = (v[i, 0] - vsx) * bnx + (v[i, 1] - vsy) * bny + (v[i, 2] - vsz) * bnz
        f = k * (d_c - bg) - c_n * vn
        if f < 0.0:
            f = 0.0
        force[i, 0] = f * bnx
        force[i, 1] = f * bny
        force[i, 2] = f * bnz
        qidx[i] = best_q
        xieta[i, 0] = bxi
        xieta[i, 1] = beta
        gap[i] = bg


@njit
def _scatter_to_nodes(force, qidx, xieta, quads, n_nodes):
    # Serial, in particle order: deterministic and race-free.
    nodal = np.zeros((n_nodes, 3))
    for i in range(force.shape[0]):
        q = qidx[i]
        if q < 0:
            continue
        xi = xieta[i, 0]
        eta = xieta[i, 1]
        sh0 = 0.25 * (1.0 - xi) * (1.0 - eta)
        sh1 = 0.25 * (1.0 + xi) * (1.0 - eta)
        sh2 = 0.25 * (1.0 + xi) * (1.0 + eta)
        sh3 = 0.25 * (1.0 - xi) * (1.0 + eta)
        for d in range(3):
            f = force[i, d]
            nodal[quads[q, 0], d] -= sh0 * f
            nodal[quads[q, 1], d] -= sh1 * f
            nodal[quads[q, 2], d] -= sh2 * f
            nodal[quads[q, 3], d] -= sh3 * f
    return nodal


def compute_contact(
    x_m: npt.NDArray[np.float64],
    v_m_s: npt.NDArray[np.float64],
    surface_x_m: npt.NDArray[np.float64],
    surface_v_m_s: npt.NDArray[np.float64] | None,
    quads: npt.NDArray[np.int64],
    law: ContactLaw,
    bins: QuadBins | None = None,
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

    Returns:
        The :class:`ContactResult`.
    """
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    v = np.ascontiguousarray(v_m_s, dtype=np.float64)
    X = np.ascontiguousarray(surface_x_m, dtype=np.float64)
    Q = np.ascontiguousarray(quads, dtype=np.int64)
    if surface_v_m_s is None:
        V = np.zeros_like(X)
    else:
        V = np.ascontiguousarray(surface_v_m_s, dtype=np.float64)
    if x.shape != v.shape or x.ndim != 2 or x.shape[1] != 3:
        raise ValueError("x_m and v_m_s must both have shape (N, 3)")
    if X.shape != V.shape or X.ndim != 2 or X.shape[1] != 3:
        raise ValueError("surface_x_m and surface_v_m_s must both have shape (n_nodes, 3)")
    margin = max(law.distance_m, law.search_depth_m)
    if bins is None:
        bins = build_quad_bins(X, Q, margin)
    elif bins.margin_m < margin:
        raise ValueError("bins were built with a margin smaller than the contact law needs")
    n = x.shape[0]
    force = np.empty((n, 3))
    qidx = np.empty(n, dtype=np.int64)
    xieta = np.empty((n, 2))
    gap = np.empty(n)
    _contact_particles(
        x,
        v,
        X,
        V,
        Q,
        bins.origin_m,
        bins.cell_size_m,
        bins.dims,
        bins.bin_start,
        bins.bin_quads,
        bins.quad_lo_m,
        bins.quad_hi_m,
        float(law.distance_m),
        float(law.search_depth_m),
        float(law.stiffness_N_m),
        float(law.damping_N_s_m),
        force,
        qidx,
        xieta,
        gap,
    )
    nodal = _scatter_to_nodes(force, qidx, xieta, Q, X.shape[0])
    active = qidx >= 0
    n_active = int(np.count_nonzero(active))
    if n_active:
        g = gap[active]
        max_pen = float(max(0.0, -g.min()))
        max_ovl = float(max(0.0, (law.distance_m - g).max()))
    else:
        max_pen = 0.0
        max_ovl = 0.0
    return ContactResult(
        force, nodal, nodal.sum(axis=0), max_pen, max_ovl, n_active, qidx, xieta, gap
    )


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


def quad_normals(
    surface_x_m: npt.NDArray[np.float64], quads: npt.NDArray[np.int64]
) -> npt.NDArray[np.float64]:
    """Unit normal of each quad at its centre, ``x_xi x x_eta / |.|`` (for checks).

    Args:
        surface_x_m: Node positions (m), shape (n_nodes, 3).
        quads: Connectivity, shape (n_quads, 4).

    Returns:
        Normals, shape (n_quads, 3); they point into the liquid for a correct numbering.
    """
    X = np.asarray(surface_x_m, dtype=np.float64)
    q = np.asarray(quads)
    a = 0.5 * (X[q[:, 1]] + X[q[:, 2]] - X[q[:, 0]] - X[q[:, 3]])
    b = 0.5 * (X[q[:, 3]] + X[q[:, 2]] - X[q[:, 0]] - X[q[:, 1]])
    n = np.cross(a, b)
    return n / np.linalg.norm(n, axis=1)[:, None]
