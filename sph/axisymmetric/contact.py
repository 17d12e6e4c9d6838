r"""Penalty contact between particle rings and a surface line of segments in ``(r, z)``.

The 2D-segment form of :mod:`sph.contact`. The surface (a rigid wall or, in the coupled
model, the axisymmetric substrate's impact face) is a line of nodes ``(r_a, z_a)``, sorted by
``r`` (``r_0 = 0`` on the axis), with linear segments between consecutive nodes. For a
particle at ``p = (r, z)`` the closest point ``c = (1 - s) X_a + s X_b`` on the segments is
found (the segment under ``r`` by bisection of the node radii, and its two neighbours); with
the unit normal ``n = (t_z, -t_r)`` of the segment's tangent ``t = X_b - X_a`` (out of the
solid, into the liquid: ``(0, -1)`` for the flat face with the solid at ``z > 0``), the gap
``g = (p - c) . n``, the overlap ``delta = d_c - g`` and ``v_n = (v - V(c)) . n``, the ring
feels

.. math::

    F_i = w_i \max(0,\; k\,\delta - c_n v_n), \qquad w_i = \frac{m_i}{m_\mathrm{ref}},

along ``+n``, where ``(d_c, k, c_n)`` is the 3D droplet's :class:`sph.contact.ContactLaw` of a
particle of mass ``m_ref = rho0 dx^3`` (``k = kappa m_ref c0^2 / dx^2``, ``c_n = 2 zeta
sqrt(k m_ref)``, ``d_c = dx/2``). The ring weighting ``w_i = 2 pi r_i dA_i / dx^3`` is the ring's
volume in 3D particles: each ring is a contact oscillator of the same frequency ``c0/dx`` and
damping ratio as a 3D particle, and presses on the wall with the same pressure per unit
overlap (its wall area is ``2 pi r_i`` times its radial extent). Active if ``delta > 0``,
``g > -depth`` and the particle is over the surface (tangential offset ``<= d_c``).

The nodes receive ``-F_i (1 - s) n`` and ``-F_i s n``: full-ring nodal forces (N), whose sum
is minus the sum of the ring forces to round-off (the axial resultants are equal and
opposite; a ring's radial resultant is zero, so the radial components are the nodal loads of
the axisymmetric face, not a net force). Frictionless, as the 3D contact.

References: P. A. Cundall and O. D. L. Strack, Geotechnique 29 (1979) 47-65; P. Wriggers,
*Computational Contact Mechanics*, 2nd ed., Springer (2006), ch. 4 (node-to-segment contact
in 2D, linear distribution to the segment's nodes).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from .. import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
from ..contact import ContactLaw, ContactResult, contact_buffer, finish_contact_result

__all__ = ["flat_wall_line", "compute_segment_contact"]


def flat_wall_line(extent_m: float, spacing_m: float, z_m: float = 0.0) -> npt.NDArray[np.float64]:
    """Nodes of a flat wall line ``z = z_m`` from the axis to ``r = extent`` (m), (n, 2).

    Args:
        extent_m: Largest radius (m).
        spacing_m: Target node spacing (m), adjusted to fit.
        z_m: Height of the wall (m).
    """
    ns = max(1, int(math.ceil(extent_m / spacing_m - 1e-9)))
    r = np.linspace(0.0, extent_m, ns + 1)
    return np.ascontiguousarray(np.column_stack([r, np.full(r.size, float(z_m))]))


@njit(cache=True, inline="always")
def _closest_on_segment(pr, pz, X, a):
    # (s, squared distance) of the closest point on segment a (nodes a, a + 1).
    tr = X[a + 1, 0] - X[a, 0]
    tz = X[a + 1, 1] - X[a, 1]
    ll = tr * tr + tz * tz
    s = ((pr - X[a, 0]) * tr + (pz - X[a, 1]) * tz) / ll if ll > 0.0 else 0.0
    s = min(max(s, 0.0), 1.0)
    cr = X[a, 0] + s * tr
    cz = X[a, 1] + s * tz
    return s, (pr - cr) * (pr - cr) + (pz - cz) * (pz - cz)


@njit(cache=True, error_model="numpy")
def _contact_one(pr, pz, vr, vz, X, V, w, d_c, depth, k, c_n):
    # Force magnitude, segment, s and gap of one ring (segment -1 = no contact).
    ns = X.shape[0] - 1
    a0 = np.searchsorted(X[:, 0], pr) - 1
    best, best_s, best_d2 = -1, 0.0, math.inf
    for a in range(max(a0 - 1, 0), min(a0 + 2, ns)):
        s, d2 = _closest_on_segment(pr, pz, X, a)
        if d2 < best_d2:
            best, best_s, best_d2 = a, s, d2
    if best < 0:
        return 0.0, -1, math.nan, math.nan, 0.0, 0.0
    a, s = best, best_s
    tr = X[a + 1, 0] - X[a, 0]
    tz = X[a + 1, 1] - X[a, 1]
    ll = math.sqrt(tr * tr + tz * tz)
    nr = tz / ll
    nz = -tr / ll
    cr = X[a, 0] + s * tr
    cz = X[a, 1] + s * tz
    g = (pr - cr) * nr + (pz - cz) * nz
    off_r = pr - cr - g * nr
    off_z = pz - cz - g * nz
    if d_c - g <= 0.0 or g <= -depth or off_r * off_r + off_z * off_z > d_c * d_c:
        return 0.0, -1, math.nan, math.nan, nr, nz
    vn = (vr - (1.0 - s) * V[a, 0] - s * V[a + 1, 0]) * nr
    vn += (vz - (1.0 - s) * V[a, 1] - s * V[a + 1, 1]) * nz
    return w * max(0.0, k * (d_c - g) - c_n * vn), a, s, g, nr, nz


@njit(cache=True, parallel=True, error_model="numpy")
def _contact_rings(x, v, mass, m_ref, X, V, d_c, depth, k, c_n, force, seg, s_out, gap):
    # s_out (N, 2): the segment's s, then NaN (the xi_eta of a ContactResult)
    for i in prange(x.shape[0]):
        f, a, s, g, nr, nz = _contact_one(
            x[i, 0], x[i, 2], v[i, 0], v[i, 2], X, V, mass[i] / m_ref, d_c, depth, k, c_n
        )
        force[i, 0] = f * nr
        force[i, 1] = 0.0
        force[i, 2] = f * nz
        seg[i] = a
        s_out[i, 0] = s
        s_out[i, 1] = math.nan
        gap[i] = g


@njit(cache=True)
def _scatter(force, seg, s_out, nodal):
    # Serial, in particle order: deterministic nodal forces.
    nodal[:] = 0.0
    for i in range(force.shape[0]):
        a = seg[i]
        if a < 0:
            continue
        s = s_out[i, 0]
        for d in (0, 2):
            nodal[a, d] -= (1.0 - s) * force[i, d]
            nodal[a + 1, d] -= s * force[i, d]


def compute_segment_contact(
    x_m: npt.NDArray[np.float64],
    v_m_s: npt.NDArray[np.float64],
    mass_kg: npt.NDArray[np.float64],
    nodes_rz_m: npt.NDArray[np.float64],
    node_v_rz_m_s: npt.NDArray[np.float64] | None,
    law: ContactLaw,
    reference_mass_kg: float,
    out: ContactResult | None = None,
) -> ContactResult:
    """Ring / segment penalty contact (module docstring).

    Args:
        x_m: Particle positions ``(r, 0, z)`` (m), shape (N, 3).
        v_m_s: Particle velocities ``(v_r, 0, v_z)`` (m/s), shape (N, 3).
        mass_kg: Ring masses (kg), shape (N,).
        nodes_rz_m: Surface nodes ``(r, z)`` (m), shape (n, 2), ``r`` increasing.
        node_v_rz_m_s: Node velocities (m/s), shape (n, 2); ``None`` = at rest.
        law: The contact law of a particle of mass ``reference_mass_kg``.
        reference_mass_kg: ``m_ref`` of the ring weighting (``rho0 dx^3``).
        out: A result of these sizes (:meth:`sph.contact.ContactResult.empty`) to fill in
            place and return, so that a time loop allocates no arrays; a new one if ``None``.

    Returns:
        :class:`sph.contact.ContactResult` (``out`` if given): ``particle_force_N`` (N, 3) and
        ``nodal_force_N`` (n, 3) as ``(r, 0, z)`` components of whole rings, ``quad_index``
        the segment of each contact (-1 if none), ``xi_eta[:, 0]`` its ``s`` (``xi_eta[:, 1]``
        NaN), ``gap_m``.

    Raises:
        ValueError: For nodes of another shape or an ``out`` of other sizes.
    """
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    v = np.ascontiguousarray(v_m_s, dtype=np.float64)
    X = np.ascontiguousarray(nodes_rz_m, dtype=np.float64)
    V = np.zeros_like(X) if node_v_rz_m_s is None else node_v_rz_m_s
    V = np.ascontiguousarray(V, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != 2 or X.shape[0] < 2 or V.shape != X.shape:
        raise ValueError("nodes_rz_m and node_v_rz_m_s must have shape (n >= 2, 2)")
    res = contact_buffer(out, x.shape[0], X.shape[0])
    _contact_rings(
        x, v, np.ascontiguousarray(mass_kg, dtype=np.float64), float(reference_mass_kg), X, V,
        float(law.distance_m), float(law.search_depth_m), float(law.stiffness_N_m),
        float(law.damping_N_s_m), res.particle_force_N, res.quad_index, res.xi_eta, res.gap_m,
    )  # fmt: skip
    _scatter(res.particle_force_N, res.quad_index, res.xi_eta, res.nodal_force_N)
    return finish_contact_result(res, law.distance_m)
