r"""Weakly-compressible SPH equations (pair terms and the two fused particle loops).

Notation: particle ``i`` and its neighbour ``j``, ``x_ij = x_i - x_j``, ``v_ij = v_i - v_j``,
``r = |x_ij|``, ``grad_i W_ij`` the Wendland C2 gradient (:mod:`sph.kernel`), ``m`` mass,
``rho`` density, ``p`` the Tait pressure (:mod:`sph.eos`), ``V_j = m_j / rho_j``,
``h`` the smoothing length, ``c0`` the numerical sound speed and ``eta^2 = 0.01 h^2``.

Each pair term is its own ``njit`` function (PySPH-style "equations"); they are fused into two
loops over particles, :func:`continuity_pass` (density rate) and :func:`momentum_pass`
(acceleration), with the kernel gradient of
:func:`sph.kernel.wendland_c2_gradient_factor_hoisted`. There are two passes because the time
integrator (:mod:`sph.integrator`) updates the density with the new half-step velocity before
the pressure force is evaluated; both are at the same positions, so the first pass walks the
Verlet lists (:class:`sph.nnps.VerletLists`, radius ``2h`` plus a skin), keeps the pairs
within ``2h`` and their kernel factors (:class:`PairLists`), and the second pass reads those
instead of evaluating the kernel again. The compiled loops take their arguments grouped in
numba structs (:mod:`sph._structs`): :class:`ParticleArrays`, :class:`NeighbourLists`,
:class:`PairLists` and :class:`FluidConstants`; they allocate nothing. What a pass reads
of a neighbour is one 64-byte row of a per-particle record (position, velocity and the two
per-particle factors, ``rho`` and ``m / rho`` or ``p / rho^2`` and ``1 / rho``), filled
before the pass by :func:`continuity_records_into` and :func:`momentum_records_into`; with
equal masses the mass is a scalar, not a gather. The pair loops are gather-bound; the rows
do the same arithmetic in the same order (bitwise the same results) and made the whole R0/24
rigid-wall run 5 % faster (``docs/performance.md``). :func:`continuity_rates`,
:func:`momentum_rates` and :func:`fluid_rates` are allocating wrappers for tests and
tools. In each loop a particle's sums are accumulated by the thread that owns the particle,
in a fixed neighbour order (no atomics, no reductions), so results are bitwise independent
of the number of threads. No ``fastmath``.

Equations (summed over the neighbours ``j`` of ``i``):

* continuity with delta-SPH density diffusion (Molteni & Colagrossi 2009, *not* the
  Antuono et al. 2010 gradient-corrected variant; see :func:`continuity_pair` and
  :func:`delta_sph_pair`),
* momentum with the symmetric pressure gradient (Monaghan 1992, :func:`pressure_pair`),
* laminar viscosity of Morris, Fox & Zhu (1997) (:func:`morris_viscosity_pair`),
* optional Monaghan (1992) artificial viscosity (:func:`artificial_viscosity_pair`).

Body forces and external (contact) forces are added by :mod:`sph.solver`.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from numba import njit, prange
from numba.experimental import structref

from . import (
    _cache,  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
    threads,  # noqa: F401  (sizes numba's thread pool before the first parallel loop)
)
from ._structs import StructType, define_struct
from .eos import tait_pressure
from .kernel import (
    KERNEL_SUPPORT_RADIUS,
    wendland_c2_gradient_constant,
    wendland_c2_gradient_factor_hoisted,
)
from .nnps import build_cell_list, neighbour_lists

__all__ = [
    "ParticleArrays",
    "NeighbourLists",
    "PairLists",
    "FluidConstants",
    "pair_lists",
    "continuity_pair",
    "delta_sph_pair",
    "pressure_pair",
    "morris_viscosity_pair",
    "artificial_viscosity_pair",
    "RECORD_WIDTH",
    "continuity_records_into",
    "momentum_records_into",
    "continuity_pass",
    "momentum_pass",
    "momentum_pass_for",
    "fluid_constants",
    "continuity_rates",
    "momentum_rates",
    "fluid_rates",
    "pressures",
    "pressures_into",
]


class _ParticleArraysType(StructType):
    pass


class ParticleArrays(structref.StructRefProxy):
    """The particle arrays a pair pass reads, in the order the neighbour lists refer to.

    A numba struct (:mod:`sph._structs`), built positionally; its fields are read in compiled
    code.

    Args:
        x_m: Positions (m), shape (N, 3).
        v_m_s: Velocities (m/s), shape (N, 3).
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        mass_kg: Masses (kg), shape (N,); only permuted afterwards, never changed.

    The struct also holds ``uniform_mass_kg``: the common mass when every particle has the
    same (the droplets here), else NaN. The pair passes then use that number instead of
    gathering ``mass_kg[j]`` for every pair: the same value, one memory stream fewer.
    """

    def __new__(
        cls,
        x_m: npt.NDArray[np.float64],
        v_m_s: npt.NDArray[np.float64],
        rho_kg_m3: npt.NDArray[np.float64],
        mass_kg: npt.NDArray[np.float64],
    ) -> ParticleArrays:
        """Build the struct (the arguments are stored, not copied)."""
        m = np.asarray(mass_kg)
        uniform = float(m[0]) if m.size and np.all(m == m[0]) else math.nan
        return structref.StructRefProxy.__new__(cls, x_m, v_m_s, rho_kg_m3, mass_kg, uniform)


define_struct(
    ParticleArrays,
    _ParticleArraysType,
    ("x_m", "v_m_s", "rho_kg_m3", "mass_kg", "uniform_mass_kg"),
)

#: width of the per-particle records the pair passes read (one 64-byte row a particle)
RECORD_WIDTH = 8


class _NeighbourListsType(StructType):
    pass


class NeighbourLists(structref.StructRefProxy):
    """Verlet lists of :func:`sph.nnps.neighbour_lists` (a numba struct, built positionally).

    Args:
        nbr: Neighbours of sorted particle ``k`` are ``nbr[k, :count[k]]``, shape
            (N, capacity), int32.
        count: Number of entries of each list, shape (N,), int64.
    """

    def __new__(cls, nbr: npt.NDArray[np.int32], count: npt.NDArray[np.int64]) -> NeighbourLists:
        """Build the struct (the arrays are stored, not copied)."""
        return structref.StructRefProxy.__new__(cls, nbr, count)


define_struct(NeighbourLists, _NeighbourListsType, ("nbr", "count"))


class _PairListsType(StructType):
    pass


class PairLists(structref.StructRefProxy):
    """The neighbours within ``2h`` of each particle and their kernel-gradient factors.

    Written by :func:`continuity_pass` (the first pass of a step) and read by
    :func:`momentum_pass` (the second, at the same positions), so the second pass neither
    evaluates the kernel again nor visits the skin's pairs. A numba struct, built positionally.

    Args:
        j: Neighbour ``t`` of particle ``k`` is ``j[k, t]`` for ``t < count[k]``, shape
            (N, capacity), int32 (the Verlet lists' order).
        f: ``F_kj = (dW/dr) / r`` of that pair (1/m^5), shape (N, capacity).
        count: Number of pairs of each particle, shape (N,), int64 (may exceed the capacity:
            the pass then has to be redone with a larger one).
    """

    def __new__(
        cls, j: npt.NDArray[np.int32], f: npt.NDArray[np.float64], count: npt.NDArray[np.int64]
    ) -> PairLists:
        """Build the struct (the arrays are stored, not copied)."""
        return structref.StructRefProxy.__new__(cls, j, f, count)


define_struct(PairLists, _PairListsType, ("j", "f", "count"))


class _FluidConstantsType(StructType):
    pass


class FluidConstants(structref.StructRefProxy):
    """Scalar parameters of the pair passes (a numba struct, built positionally).

    Args:
        h_m: Smoothing length (m).
        c0_m_s: Numerical sound speed (m/s).
        nu_m2_s: Kinematic viscosity (m^2/s), 0 = inviscid.
        delta: delta-SPH coefficient, 0 = plain continuity.
        alpha: Monaghan artificial-viscosity coefficient, 0 = off.
    """

    def __new__(
        cls, h_m: float, c0_m_s: float, nu_m2_s: float, delta: float, alpha: float
    ) -> FluidConstants:
        """Build the struct."""
        return structref.StructRefProxy.__new__(cls, h_m, c0_m_s, nu_m2_s, delta, alpha)


define_struct(FluidConstants, _FluidConstantsType, ("h_m", "c0_m_s", "nu_m2_s", "delta", "alpha"))


@njit(cache=True, inline="always")
def continuity_pair(
    m_j: float, vxij: float, vyij: float, vzij: float, gx: float, gy: float, gz: float
) -> float:
    r"""Continuity equation pair term ``m_j v_ij . grad_i W_ij``.

    .. math:: \frac{d\rho_i}{dt} = \sum_j m_j \, \mathbf{v}_{ij} \cdot \nabla_i W_{ij}

    Reference: J. J. Monaghan, "Smoothed particle hydrodynamics", Annu. Rev. Astron.
    Astrophys. 30 (1992) 543-574, eq. (2.16).

    Args:
        m_j: Neighbour mass (kg).
        vxij: x-component of ``v_i - v_j`` (m/s).
        vyij: y-component of ``v_i - v_j`` (m/s).
        vzij: z-component of ``v_i - v_j`` (m/s).
        gx: x-component of ``grad_i W_ij`` (1/m^4).
        gy: y-component of ``grad_i W_ij`` (1/m^4).
        gz: z-component of ``grad_i W_ij`` (1/m^4).

    Returns:
        Contribution to ``d rho_i / dt`` (kg/m^3/s).
    """
    return m_j * (vxij * gx + vyij * gy + vzij * gz)


@njit(cache=True, inline="always")
def delta_sph_pair(coef: float, rho_i: float, rho_j: float, vol_j: float, f_ij: float) -> float:
    r"""Molteni & Colagrossi (2009) density-diffusion ("delta-SPH") pair term.

    .. math::

        D_i = \delta h c_0 \sum_j \psi_{ij} \cdot \nabla_i W_{ij} V_j, \qquad
        \psi_{ij} = 2 (\rho_j - \rho_i) \frac{\mathbf{x}_j - \mathbf{x}_i}{|\mathbf{x}_{ij}|^2}.

    With ``grad_i W_ij = F_ij x_ij`` (``F_ij = dW/dr / r <= 0``) the pair term is exactly
    ``2 delta h c0 (rho_j - rho_i) (-F_ij) V_j`` (the ``r^2`` cancels, no ``eta^2`` is
    needed). It is zero for a uniform density, so a free surface at rest with
    ``rho = rho0`` produces no spurious diffusion. Antuono et al.'s (2010) renormalised
    density-gradient correction is not used: there is no gravity (no hydrostatic density
    gradient) in the droplet problem, which is what that correction is for.

    Reference: D. Molteni and A. Colagrossi, "A simple procedure to improve the pressure
    evaluation in hydrodynamic context using the SPH", Comput. Phys. Commun. 180 (2009)
    861-872, eq. (9).

    Args:
        coef: ``2 delta h c0`` (m^2/s), ``delta`` dimensionless (0.1 is customary).
        rho_i: Density of ``i`` (kg/m^3).
        rho_j: Density of ``j`` (kg/m^3).
        vol_j: Volume ``V_j = m_j / rho_j`` of ``j`` (m^3).
        f_ij: ``dW/dr / r`` of the pair (1/m^5), non-positive.

    Returns:
        Contribution to ``d rho_i / dt`` (kg/m^3/s).
    """
    return coef * (rho_j - rho_i) * (-f_ij) * vol_j


@njit(cache=True, inline="always")
def pressure_pair(m_j: float, pr2_i: float, pr2_j: float) -> float:
    r"""Symmetric pressure-gradient factor ``-m_j (p_i/rho_i^2 + p_j/rho_j^2)``.

    .. math::

        \left(\frac{d\mathbf{v}_i}{dt}\right)_p = -\sum_j m_j
        \left(\frac{p_i}{\rho_i^2} + \frac{p_j}{\rho_j^2}\right) \nabla_i W_{ij}

    The returned scalar multiplies ``grad_i W_ij``; the pair force is antisymmetric, so the
    total momentum is conserved to round-off.

    Reference: J. J. Monaghan, Annu. Rev. Astron. Astrophys. 30 (1992) 543-574, eq. (3.3).

    Args:
        m_j: Neighbour mass (kg).
        pr2_i: ``p_i / rho_i^2`` of ``i`` (m^5/(kg s^2)).
        pr2_j: ``p_j / rho_j^2`` of ``j``.

    Returns:
        The scalar factor (m^5/s^2 per unit kernel gradient).
    """
    return -m_j * (pr2_i + pr2_j)


@njit(cache=True, inline="always")
def morris_viscosity_pair(
    m_j: float,
    nu_m2_s: float,
    inv_rho_i: float,
    inv_rho_j: float,
    f_ij: float,
    r2: float,
    eta2: float,
) -> float:
    r"""Morris, Fox & Zhu (1997) laminar viscosity factor (multiplies ``v_ij``).

    .. math::

        \left(\frac{d\mathbf{v}_i}{dt}\right)_\nu = \sum_j m_j
        \frac{(\mu_i + \mu_j)\, \mathbf{x}_{ij} \cdot \nabla_i W_{ij}}
        {\rho_i \rho_j (|\mathbf{x}_{ij}|^2 + \eta^2)} \mathbf{v}_{ij},
        \qquad \mu = \rho \nu, \quad \eta^2 = 0.01 h^2,

    evaluated as ``m_j nu (1/rho_i + 1/rho_j) F_ij r^2 / (r^2 + eta^2) v_ij``. With
    ``x_ij . grad_i W_ij = F_ij r^2 <= 0`` the term damps relative motion; it is
    antisymmetric in ``(i, j)`` (momentum-conserving).

    Reference: J. P. Morris, P. J. Fox and Y. Zhu, "Modeling low Reynolds number
    incompressible flows using SPH", J. Comput. Phys. 136 (1997) 214-226, eq. (8).

    Args:
        m_j: Neighbour mass (kg).
        nu_m2_s: Kinematic viscosity of the liquid (m^2/s).
        inv_rho_i: ``1 / rho_i`` (m^3/kg).
        inv_rho_j: ``1 / rho_j`` (m^3/kg).
        f_ij: ``dW/dr / r`` of the pair (1/m^5).
        r2: ``|x_ij|^2`` (m^2).
        eta2: Regularisation ``0.01 h^2`` (m^2).

    Returns:
        The scalar factor (1/s) multiplying ``v_ij``.
    """
    return m_j * nu_m2_s * (inv_rho_i + inv_rho_j) * f_ij * r2 / (r2 + eta2)


@njit(cache=True, inline="always")
def artificial_viscosity_pair(
    alpha: float,
    c0_m_s: float,
    h_m: float,
    m_j: float,
    rho_i: float,
    rho_j: float,
    vdotx: float,
    r2: float,
    eta2: float,
) -> float:
    r"""Monaghan (1992) artificial viscosity factor (multiplies ``grad_i W_ij``).

    .. math::

        \left(\frac{d\mathbf{v}_i}{dt}\right)_\Pi = -\sum_j m_j \Pi_{ij} \nabla_i W_{ij},
        \qquad \Pi_{ij} = \begin{cases}
        \dfrac{-\alpha c_0 \mu_{ij}}{\bar\rho_{ij}}, & \mathbf{v}_{ij}\cdot\mathbf{x}_{ij} < 0\\
        0 & \text{otherwise}\end{cases},
        \quad \mu_{ij} = \frac{h\, \mathbf{v}_{ij}\cdot\mathbf{x}_{ij}}{|\mathbf{x}_{ij}|^2
        + \eta^2}, \quad \bar\rho_{ij} = \frac{\rho_i + \rho_j}{2}

    (``beta = 0``; the mean sound speed is the constant ``c0``). Off by default
    (``alpha = 0``).

    Reference: J. J. Monaghan, Annu. Rev. Astron. Astrophys. 30 (1992) 543-574, eq. (4.1).

    Args:
        alpha: Dimensionless coefficient.
        c0_m_s: Numerical sound speed (m/s).
        h_m: Smoothing length (m).
        m_j: Neighbour mass (kg).
        rho_i: Density of ``i`` (kg/m^3).
        rho_j: Density of ``j`` (kg/m^3).
        vdotx: ``v_ij . x_ij`` (m^2/s).
        r2: ``|x_ij|^2`` (m^2).
        eta2: Regularisation ``0.01 h^2`` (m^2).

    Returns:
        The scalar factor multiplying ``grad_i W_ij``.
    """
    if vdotx >= 0.0:
        return 0.0
    mu = h_m * vdotx / (r2 + eta2)
    pi_ij = -alpha * c0_m_s * mu / (0.5 * (rho_i + rho_j))
    return -m_j * pi_ij


@njit(cache=True, parallel=True)
def pressures_into(
    rho_kg_m3: npt.NDArray[np.float64],
    rho0_kg_m3: float,
    c0_m_s: float,
    out: npt.NDArray[np.float64],
) -> None:
    """Tait pressure of every particle (Pa) into ``out``, see :func:`sph.eos.tait_pressure`.

    Args:
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed (m/s).
        out: Output (Pa), shape (N,).
    """
    for i in prange(rho_kg_m3.shape[0]):
        out[i] = tait_pressure(rho_kg_m3[i], rho0_kg_m3, c0_m_s)


def pressures(
    rho_kg_m3: npt.NDArray[np.float64], rho0_kg_m3: float, c0_m_s: float
) -> npt.NDArray[np.float64]:
    """Tait pressure of every particle (Pa), see :func:`sph.eos.tait_pressure`.

    Args:
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        rho0_kg_m3: Reference density (kg/m^3).
        c0_m_s: Numerical sound speed (m/s).

    Returns:
        Pressures (Pa), shape (N,).
    """
    rho = np.ascontiguousarray(rho_kg_m3, dtype=np.float64)
    out = np.empty(rho.shape[0])
    pressures_into(rho, float(rho0_kg_m3), float(c0_m_s), out)
    return out


# The per-particle factors of a pass are computed by their own function, not by a first prange
# loop inside the pass: numba's parfor fusion merged such a loop with the pair loop (their
# ranges are equal and it did not see that pair k reads the factor of neighbour m), so
# neighbours' factors were read before they were written.


@njit(cache=True, parallel=True)
def continuity_records_into(particles, rec):
    """``rec[k] = (x, y, z, v_x, v_y, v_z, rho, m / rho)`` of every particle.

    What the first pass reads of a neighbour, in one 64-byte row: one cache line a pair
    instead of one per array (the pass is bound by these gathers).

    Args:
        particles: :class:`ParticleArrays`.
        rec: Output, shape (N, :data:`RECORD_WIDTH`).
    """
    xs = particles.x_m
    vs = particles.v_m_s
    ms = particles.mass_kg
    rhos = particles.rho_kg_m3
    for k in prange(ms.shape[0]):
        rec[k, 0] = xs[k, 0]
        rec[k, 1] = xs[k, 1]
        rec[k, 2] = xs[k, 2]
        rec[k, 3] = vs[k, 0]
        rec[k, 4] = vs[k, 1]
        rec[k, 5] = vs[k, 2]
        rec[k, 6] = rhos[k]
        rec[k, 7] = ms[k] / rhos[k]


@njit(cache=True, parallel=True)
def momentum_records_into(particles, ps, rec):
    """``rec[k] = (x, y, z, v_x, v_y, v_z, p / rho^2, 1 / rho)`` of every particle.

    Args:
        particles: :class:`ParticleArrays`.
        ps: Pressures (Pa), shape (N,).
        rec: Output, shape (N, :data:`RECORD_WIDTH`).
    """
    xs = particles.x_m
    vs = particles.v_m_s
    rhos = particles.rho_kg_m3
    for k in prange(rhos.shape[0]):
        rec[k, 0] = xs[k, 0]
        rec[k, 1] = xs[k, 1]
        rec[k, 2] = xs[k, 2]
        rec[k, 3] = vs[k, 0]
        rec[k, 4] = vs[k, 1]
        rec[k, 5] = vs[k, 2]
        rec[k, 6] = ps[k] / (rhos[k] * rhos[k])
        rec[k, 7] = 1.0 / rhos[k]


# Each pass is a prange loop over particles that calls a compiled per-particle function (not
# inlined): LLVM optimises a plain function's neighbour loops (it vectorises the kernel factors'
# square roots, for one) but not the same loops inside numba's parallel loop body. The same
# arithmetic in the same order: bitwise the same results; the density pass in isolation (R0/24)
# took 13.3 ms against 18.5 ms with the body written in the prange loop (docs/performance.md).


@njit(cache=True, error_model="numpy")
def _continuity_row(k, nbr_k, n_k, rec, pj_k, pf_k, ms, m0, uniform, r2max, inv_h, gconst, coef):
    """``d rho_k/dt`` of particle ``k`` and its number of pairs within ``2h``.

    The list entries within ``2h`` go to ``pj_k``, their kernel factors to ``pf_k``.
    """
    xi = rec[k, 0]
    yi = rec[k, 1]
    zi = rec[k, 2]
    # Two loops, the same arithmetic in the same order: the first keeps the list entries within
    # 2h (their r^2 parked in pf_k) without a branch, the second sums over them. One loop with a
    # "continue" on r^2 took twice as long: the support test is a branch that fails at random
    # for a third of the entries, and the square roots wait on it.
    c = 0
    for t in range(n_k):
        m = nbr_k[t]
        dx = xi - rec[m, 0]
        dy = yi - rec[m, 1]
        dz = zi - rec[m, 2]
        r2 = dx * dx + dy * dy + dz * dz
        pj_k[c] = m  # (c <= t < capacity: the pair lists are as long as the Verlet lists)
        pf_k[c] = r2
        c += r2 < r2max
    # grad_i W_ij = F_ij x_ij with F_ij = (dW/dr) / r (a loop of its own: it vectorises).
    for t in range(c):
        pf_k[t] = wendland_c2_gradient_factor_hoisted(pf_k[t], inv_h, gconst)
    vxi = rec[k, 3]
    vyi = rec[k, 4]
    vzi = rec[k, 5]
    rho_i = rec[k, 6]
    s_rho = 0.0
    s_dif = 0.0
    for t in range(c):
        m = pj_k[t]
        f_ij = pf_k[t]
        s_rho += continuity_pair(
            m0 if uniform else ms[m],
            vxi - rec[m, 3],
            vyi - rec[m, 4],
            vzi - rec[m, 5],
            f_ij * (xi - rec[m, 0]),
            f_ij * (yi - rec[m, 1]),
            f_ij * (zi - rec[m, 2]),
        )
        s_dif += delta_sph_pair(coef, rho_i, rec[m, 6], rec[m, 7], f_ij)
    return s_rho + s_dif, c


@njit(cache=True, parallel=True, error_model="numpy")
def continuity_pass(particles, lists, constants, rec, drho, pairs):
    """Density rate of every particle into ``drho`` (kg/m^3/s), allocation-free.

    ``d rho_i/dt = sum_j continuity_pair + delta_sph_pair`` over the Verlet list of ``i``;
    the pairs within ``2h`` and their kernel factors go to ``pairs`` for the second pass.

    Args:
        particles: :class:`ParticleArrays` in the lists' order (masses read).
        lists: :class:`NeighbourLists`.
        constants: :class:`FluidConstants` (``h_m``, ``c0_m_s``, ``delta`` read).
        rec: the particles' records (:func:`continuity_records_into`), shape (N, 8).
        drho: Output, shape (N,).
        pairs: :class:`PairLists` at least as long as the Verlet lists, written.
    """
    pj = pairs.j
    pf = pairs.f
    pc = pairs.count
    ms = particles.mass_kg
    m0 = particles.uniform_mass_kg
    uniform = m0 == m0  # (not NaN)
    nbr = lists.nbr
    nbr_count = lists.count
    h_m = constants.h_m
    r2max = 4.0 * h_m * h_m
    inv_h = 1.0 / h_m
    gconst = wendland_c2_gradient_constant(h_m)
    coef = 2.0 * constants.delta * h_m * constants.c0_m_s
    for k in prange(rec.shape[0]):
        drho[k], pc[k] = _continuity_row(
            k, nbr[k], nbr_count[k], rec, pj[k], pf[k], ms, m0, uniform, r2max, inv_h, gconst, coef
        )


def _make_momentum_row(artificial_viscosity: bool, viscous: bool):
    # The momentum row with its two optional terms compiled in or out (numba freezes the
    # closure's booleans). At alpha = 0 (what every case runs), in isolation on a noisy
    # machine, the fastest of 21 calls: 15.3-22.1 ms against 16.8-26.0 ms with the branches.
    @njit(cache=True, error_model="numpy")
    def momentum_row(k, pj_k, pf_k, c, rec, rhos, ms, m0, uniform, constants, eta2, acc):
        # The acceleration of particle k from its c pairs (a function of its own: see the
        # comment above _continuity_row).
        h_m = constants.h_m
        c0_m_s = constants.c0_m_s
        nu_m2_s = constants.nu_m2_s
        alpha = constants.alpha
        xi = rec[k, 0]
        yi = rec[k, 1]
        zi = rec[k, 2]
        vxi = rec[k, 3]
        vyi = rec[k, 4]
        vzi = rec[k, 5]
        pr2_i = rec[k, 6]
        inv_rho_i = rec[k, 7]
        s_ax = 0.0
        s_ay = 0.0
        s_az = 0.0
        for t in range(c):
            m = pj_k[t]
            f_ij = pf_k[t]
            dx = xi - rec[m, 0]
            dy = yi - rec[m, 1]
            dz = zi - rec[m, 2]
            r2 = dx * dx + dy * dy + dz * dz
            m_j = m0 if uniform else ms[m]
            vx = vxi - rec[m, 3]
            vy = vyi - rec[m, 4]
            vz = vzi - rec[m, 5]
            fp = pressure_pair(m_j, pr2_i, rec[m, 6])
            if artificial_viscosity and alpha != 0.0:
                vdotx = vx * dx + vy * dy + vz * dz
                fp += artificial_viscosity_pair(
                    alpha, c0_m_s, h_m, m_j, rhos[k], rhos[m], vdotx, r2, eta2
                )
            fv = 0.0
            if viscous and nu_m2_s != 0.0:
                fv = morris_viscosity_pair(m_j, nu_m2_s, inv_rho_i, rec[m, 7], f_ij, r2, eta2)
            s_ax += f_ij * (fp * dx) + fv * vx
            s_ay += f_ij * (fp * dy) + fv * vy
            s_az += f_ij * (fp * dz) + fv * vz
        acc[k, 0] = s_ax
        acc[k, 1] = s_ay
        acc[k, 2] = s_az

    return momentum_row


# The four rows are module globals that the passes call by name, not closure cells: numba's disk
# cache keys a closure by the pickle of its cells, and a compiled function pickles with a
# per-process id, so a pass closing over its row would miss the cache in every new process.
_row_plain = _make_momentum_row(False, False)
_row_av = _make_momentum_row(True, False)
_row_visc = _make_momentum_row(False, True)
_row_all = _make_momentum_row(True, True)


def _make_momentum_pass(artificial_viscosity: bool, viscous: bool):
    # The pass of one row; the branch on the frozen booleans is resolved at compile time.
    @njit(cache=True, parallel=True, error_model="numpy")
    def momentum_pass(particles, pairs, constants, rec, acc):
        """Fluid acceleration of every particle into ``acc`` (m/s^2), allocation-free.

        ``dv_i/dt = sum_j (pressure_pair + artificial_viscosity_pair) grad_i W_ij +
        morris_viscosity_pair v_ij`` over the pairs of ``i`` within ``2h``, with the kernel
        factors the first pass stored at the same positions.

        Args:
            particles: :class:`ParticleArrays` in the lists' order (masses, and the densities
                for the artificial viscosity, read).
            pairs: :class:`PairLists` of :func:`continuity_pass` at these positions.
            constants: :class:`FluidConstants`.
            rec: the particles' records (:func:`momentum_records_into`), shape (N, 8).
            acc: Output, shape (N, 3).
        """
        rhos = particles.rho_kg_m3
        ms = particles.mass_kg
        m0 = particles.uniform_mass_kg
        uniform = m0 == m0  # (not NaN)
        pj = pairs.j
        pf = pairs.f
        pc = pairs.count
        eta2 = 0.01 * constants.h_m * constants.h_m
        for k in prange(rec.shape[0]):
            if artificial_viscosity and viscous:
                _row_all(k, pj[k], pf[k], pc[k], rec, rhos, ms, m0, uniform, constants, eta2, acc)
            elif artificial_viscosity:
                _row_av(k, pj[k], pf[k], pc[k], rec, rhos, ms, m0, uniform, constants, eta2, acc)
            elif viscous:
                _row_visc(k, pj[k], pf[k], pc[k], rec, rhos, ms, m0, uniform, constants, eta2, acc)
            else:
                _row_plain(k, pj[k], pf[k], pc[k], rec, rhos, ms, m0, uniform, constants, eta2, acc)

    return momentum_pass


_MOMENTUM_PASSES = {
    (av, visc): _make_momentum_pass(av, visc) for av in (False, True) for visc in (False, True)
}
#: The momentum pass with every term (each switched off at run time by a zero coefficient).
momentum_pass = _MOMENTUM_PASSES[(True, True)]


def momentum_pass_for(alpha: float, nu_m2_s: float):
    """:func:`momentum_pass` compiled without the terms whose coefficient is zero.

    The same arithmetic as :func:`momentum_pass` for these coefficients (bitwise), with no
    branch on them in the pair loop.

    Args:
        alpha: Artificial-viscosity coefficient (0 = off).
        nu_m2_s: Kinematic viscosity (m^2/s, 0 = inviscid).

    Returns:
        The compiled pass, called as :func:`momentum_pass`.
    """
    return _MOMENTUM_PASSES[(alpha != 0.0, nu_m2_s != 0.0)]


@lru_cache(maxsize=64)
def _cached_constants(
    h_m: float, c0_m_s: float, nu_m2_s: float, delta: float, alpha: float
) -> FluidConstants:
    return FluidConstants(h_m, c0_m_s, nu_m2_s, delta, alpha)


def pair_lists(nbr: npt.NDArray[np.int32]) -> PairLists:
    """Empty :class:`PairLists` as large as the Verlet lists ``nbr`` (so they cannot overflow).

    Args:
        nbr: Verlet lists, shape (N, capacity).

    Returns:
        The struct (uninitialised arrays).
    """
    n, cap = nbr.shape
    return PairLists(np.empty((n, cap), np.int32), np.empty((n, cap)), np.zeros(n, np.int64))


def fluid_constants(
    h_m: float, c0_m_s: float, nu_m2_s: float, delta: float, alpha: float
) -> FluidConstants:
    """:class:`FluidConstants` of these values (all as floats; built once per value set).

    Args:
        h_m: Smoothing length (m).
        c0_m_s: Numerical sound speed (m/s).
        nu_m2_s: Kinematic viscosity (m^2/s).
        delta: delta-SPH coefficient.
        alpha: Artificial-viscosity coefficient.

    Returns:
        The (cached) struct.
    """
    return _cached_constants(float(h_m), float(c0_m_s), float(nu_m2_s), float(delta), float(alpha))


def continuity_rates(
    xs_m: npt.NDArray[np.float64],
    vs_m_s: npt.NDArray[np.float64],
    rhos_kg_m3: npt.NDArray[np.float64],
    ms_kg: npt.NDArray[np.float64],
    nbr: npt.NDArray[np.int32],
    nbr_count: npt.NDArray[np.int64],
    h_m: float,
    c0_m_s: float,
    delta: float,
) -> npt.NDArray[np.float64]:
    """Density rate (continuity + delta-SPH) of every particle.

    The neighbour lists (:func:`sph.nnps.neighbour_lists`, radius ``>= 2h``) refer to
    positions in the arrays passed here; pairs farther than ``2h`` are skipped.

    Args:
        xs_m: Positions (m), shape (N, 3).
        vs_m_s: Velocities (m/s), shape (N, 3), same order.
        rhos_kg_m3: Densities (kg/m^3), shape (N,), same order.
        ms_kg: Masses (kg), shape (N,), same order.
        nbr: Neighbour lists, shape (N, capacity).
        nbr_count: Number of entries of each list, shape (N,).
        h_m: Smoothing length (m).
        c0_m_s: Numerical sound speed (m/s).
        delta: delta-SPH coefficient (0 = plain continuity).

    Returns:
        ``d rho / dt`` (kg/m^3/s), shape (N,).
    """
    drho = np.empty(xs_m.shape[0])
    particles = ParticleArrays(xs_m, vs_m_s, rhos_kg_m3, ms_kg)
    constants = fluid_constants(h_m, c0_m_s, 0.0, delta, 0.0)
    lists = NeighbourLists(nbr, nbr_count)
    rec = np.empty((drho.size, RECORD_WIDTH))
    continuity_records_into(particles, rec)
    continuity_pass(particles, lists, constants, rec, drho, pair_lists(nbr))
    return drho


def momentum_rates(
    xs_m: npt.NDArray[np.float64],
    vs_m_s: npt.NDArray[np.float64],
    rhos_kg_m3: npt.NDArray[np.float64],
    ps_pa: npt.NDArray[np.float64],
    ms_kg: npt.NDArray[np.float64],
    nbr: npt.NDArray[np.int32],
    nbr_count: npt.NDArray[np.int64],
    h_m: float,
    c0_m_s: float,
    nu_m2_s: float,
    alpha: float,
) -> npt.NDArray[np.float64]:
    """Fluid acceleration (pressure + Morris viscosity + optional AV) of every particle.

    Args:
        xs_m: Positions (m), shape (N, 3).
        vs_m_s: Velocities (m/s), shape (N, 3), same order.
        rhos_kg_m3: Densities (kg/m^3), shape (N,), same order.
        ps_pa: Pressures (Pa), shape (N,), same order.
        ms_kg: Masses (kg), shape (N,), same order.
        nbr: Neighbour lists, shape (N, capacity).
        nbr_count: Number of entries of each list, shape (N,).
        h_m: Smoothing length (m).
        c0_m_s: Numerical sound speed (m/s).
        nu_m2_s: Kinematic viscosity (m^2/s).
        alpha: Artificial-viscosity coefficient (0 = off).

    Returns:
        Accelerations (m/s^2), shape (N, 3).
    """
    n = xs_m.shape[0]
    acc = np.empty((n, 3))
    particles = ParticleArrays(xs_m, vs_m_s, rhos_kg_m3, ms_kg)
    constants = fluid_constants(h_m, c0_m_s, nu_m2_s, 0.0, alpha)
    pairs = pair_lists(nbr)  # the first pass finds the pairs and their kernel factors
    rec, drho = np.empty((n, RECORD_WIDTH)), np.empty(n)
    continuity_records_into(particles, rec)
    continuity_pass(particles, NeighbourLists(nbr, nbr_count), constants, rec, drho, pairs)
    momentum_records_into(particles, ps_pa, rec)
    momentum_pass_for(alpha, nu_m2_s)(particles, pairs, constants, rec, acc)
    return acc


def fluid_rates(
    x_m: npt.NDArray[np.float64],
    v_m_s: npt.NDArray[np.float64],
    rho_kg_m3: npt.NDArray[np.float64],
    mass_kg: npt.NDArray[np.float64],
    rho0_kg_m3: float,
    h_m: float,
    c0_m_s: float,
    nu_m2_s: float,
    delta: float,
    alpha: float,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Density rate and fluid acceleration at one state, in the caller's particle order.

    Builds the cell and neighbour lists itself (for tests and tools; the solver keeps and
    reuses its lists).

    Args:
        x_m: Positions (m), shape (N, 3).
        v_m_s: Velocities (m/s), shape (N, 3).
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        mass_kg: Masses (kg), shape (N,).
        rho0_kg_m3: Reference density of the Tait EOS (kg/m^3).
        h_m: Smoothing length (m).
        c0_m_s: Numerical sound speed (m/s).
        nu_m2_s: Kinematic viscosity (m^2/s).
        delta: delta-SPH coefficient.
        alpha: Artificial-viscosity coefficient (0 = off).

    Returns:
        ``(drho_dt, acc)`` with shapes (N,) and (N, 3).
    """
    x = np.ascontiguousarray(x_m, dtype=np.float64)
    cl = build_cell_list(x, KERNEL_SUPPORT_RADIUS * h_m)
    o = cl.order
    xs = x[o]
    vs = np.ascontiguousarray(np.asarray(v_m_s, dtype=np.float64)[o])
    rhos = np.ascontiguousarray(np.asarray(rho_kg_m3, dtype=np.float64)[o])
    ms = np.ascontiguousarray(np.asarray(mass_kg, dtype=np.float64)[o])
    nbr, cnt = neighbour_lists(xs, cl, KERNEL_SUPPORT_RADIUS * h_m)
    ps = pressures(rhos, rho0_kg_m3, c0_m_s)
    drho_s = continuity_rates(xs, vs, rhos, ms, nbr, cnt, h_m, c0_m_s, delta)
    acc_s = momentum_rates(xs, vs, rhos, ps, ms, nbr, cnt, h_m, c0_m_s, nu_m2_s, alpha)
    drho = np.empty_like(drho_s)
    acc = np.empty_like(acc_s)
    drho[o] = drho_s
    acc[o] = acc_s
    return drho, acc
