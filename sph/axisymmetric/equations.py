r"""Axisymmetric weakly-compressible SPH equations in the meridian plane ``(r, z)``.

Each particle ``i`` at ``(r_i, z_i)``, ``r_i > 0``, is a ring of mass ``m_i`` (constant) and
density ``rho_i``. Its *areal mass* is ``mu_i = m_i / (2 pi r_i) = rho_i dA_i`` and its area
``A_i = mu_i / rho_i``; ``P = p / rho^2``,
``grad_i W_ij = F_ij x_ij`` with the 2D Wendland C2 kernel (:mod:`sph.axisymmetric.kernel`).
The sums run over the real neighbours ``j`` *and* their mirror images ``j'`` across the axis,
at ``(-r_j, z_j)`` with ``v_r`` reflected, the same ring (the axis treatment, below).

**Continuity** (Omang, Borve & Trulsen 2006, eq. 12; Huang et al. 2022): the 3D divergence is
the 2D one plus the hoop term,

.. math::

    \frac{d\rho_i}{dt} = \sum_j \mu_j\, \mathbf{v}_{ij}\cdot\nabla_i W_{ij}
    - \rho_i \frac{v_{r,i}}{r_i} + D_i, \qquad
    D_i = \delta h c_0 \Big[ 2 \sum_j (\rho_j - \rho_i)(-F_{ij}) A_j
    + \frac{1}{r_i} \sum_j A_j (\rho_j - \rho_i) F_{ij} r_{ij} \Big],

the first sum the 3D droplet's ``sum_j m_j v_ij . grad W`` with the areal masses, ``D_i`` the
Molteni & Colagrossi (2009) diffusion of :func:`sph.equations.delta_sph_pair` plus its hoop
part, so that ``D`` approximates ``delta h c0`` times the 3D Laplacian of ``rho`` as in 3D.

**Hoop term** (``hoop_term``): ``"analytic"`` (the default) takes ``rho_i v_r,i / r_i`` as
written above; ``"kernel"`` takes ``v_r,i C_i`` with the kernel estimate of ``rho / r``

.. math::

    C_i = \frac{1}{r_i} \sum_j \mu_j (\tilde r_j - r_i)\, F_{ij}\, r_{ij},

``tilde r_j`` the neighbour's signed radius (``-r_j`` for a mirror, so that the mirrors complete
the support of the linear function ``r`` across the axis). In the interior ``C_i = rho_i / r_i``
to the kernel's order; where the support is short of neighbours (the free surface, a ring
that left the lamella) ``C_i`` is short as the 2D sum is, and an isolated ring keeps its
density (with ``"analytic"`` its 2D sum is zero and its hoop term is not: ``rho r`` stays
constant as it flies out, and its Tait pressure falls to the floor ``-B``). Away from the axis
(no mirror within reach) ``C_i`` is the momentum equation's ``B_i`` below, so the two hoop
terms exchange energy exactly, as the pair terms do.

**Momentum** (pressure): the form that is the negative adjoint of this continuity equation in
the rings' energy ``sum_i m_i (v_i^2 / 2 + u(rho_i))``, ``du/drho = p / rho^2``, so that the
pressure forces and the density rate exchange energy exactly (as the 3D droplet's symmetric
pair does with its continuity equation):

.. math::

    \dot{\mathbf v}_i = -\sum_j \mu_j \Big(P_i + \frac{r_j}{r_i} P_j\Big) \nabla_i W_{ij}
    + P_i B_i\, \mathbf e_r, \qquad
    B_i = \frac{1}{r_i} \sum_j \mu_j (r_j - r_i)\, F_{ij}\, r_{ij} \approx \frac{\rho_i}{r_i}.

``m_i`` times the pair term is ``m_i mu_j P_i + m_j mu_i P_j``, symmetric in ``(i, j)``: the
axial pair forces are antisymmetric and the z momentum is conserved to round-off. The pair
sum approximates ``grad p / rho + p / (rho r) e_r`` (the ``r_j / r_i`` weight brings in the
gradient of ``r``), and the hoop term cancels the second part. With the analytic hoop term
``p_i / (rho_i r_i)`` (``B_i = rho_i / r_i``) this is the areal-mass form of the Lagrangian
equations of Garcia-Senz, Relano, Cabezon & Bravo (MNRAS 392, 2009, eqs. 19-21), the exact
adjoint of the continuity equation; but within ``2h`` of the axis the mirrors' weights
``|r_j| / r_i`` sample ``|r|``, whose kink leaves a radial residual ``(1 - g) p / (rho r)``
(``g < 1`` the smoothed slope of ``|r|``): 4.4e4 m/s^2 at 2 kPa on the rings nearest the axis
at R0/24 (the axis problem those authors correct with their kernel correction). ``B_i``, the
SPH estimate of ``rho / r`` from the same weights, cancels it for a uniform ``P`` exactly
(residual 13 m/s^2 there; in the interior ``B_i = rho_i / r_i`` to the kernel's order, so the
pair stays the adjoint of the continuity equation to that order). The radial term leaves the
z momentum alone. The pairing matters: the same continuity with the plain 2D pressure term
``-sum_j mu_j (P_i + P_j) grad W`` (accurate, but not its adjoint) let the rings near the
axis under the impact lose density from 0.2 ms on and the run blew up at 0.3 ms (R0/24).

**Viscosity**: Morris, Fox & Zhu (1997) in the conservative form of Cleary & Monaghan (1999)
for the 3D Laplacian of an axisymmetric field, ``(1/r) div_2(r grad_2 v) - (v_r / r^2) e_r``:

.. math::

    \dot{\mathbf v}_i \mathrel{+}= \nu \sum_j \mu_j \Big(\frac{1}{\rho_i} + \frac{1}{\rho_j}\Big)
    \frac{r_i + r_j}{2 r_i} \frac{F_{ij} |\mathbf x_{ij}|^2}{|\mathbf x_{ij}|^2 + \eta^2}
    \mathbf v_{ij} - \nu \frac{v_{r,i}}{r_i^2} \mathbf e_r,

(``r_j`` the ring's radius, also for a mirror); ``m_i`` times the pair factor is symmetric, so
the axial viscous force conserves the z momentum. Optional Monaghan (1992) artificial viscosity
with the symmetric coefficient ``m_j Pi_ij / (pi (r_i + r_j))``.

**Smoothing length** (Garcia-Senz et al. 2009, section 2; Omang et al. 2006): each ring
carries ``h_i = min(eta sqrt(A_i), eta dx)`` (``eta = h/dx`` of the 3D droplet, ``A_i`` of its
current density, :func:`smoothing_lengths_into`), and every pair uses the kernel of ``h_ij =
(h_i + h_j) / 2``, so the pair terms stay symmetric (z momentum to round-off). A ring moving
out keeps its mass, so its area shrinks as ``r0 / r``; with a fixed ``h`` the spreading
lamella's kernel supports empty, the 2D convergence sum no longer balances the hoop term
``rho v_r / r`` and the tip's density collapsed. The bound ``eta dx`` keeps the Verlet lists
(built for ``2 eta dx``) valid. No grad-h terms: the density is evolved, not summed.

**Axis.** Mirror particles (Omang et al. 2006, section 3.2; Huang et al. 2022): a mirror of
``j`` is within ``2h`` of ``i`` only if ``j`` itself is (``r_i + r_j >= |r_i - r_j|``), so the
mirrors come from the same Verlet lists, plus each particle's own mirror at ``2 r_i``; no ghost
arrays are kept. Particles stay at ``r >= 0`` (a particle that drifts across the axis is
reflected, :func:`reflect_at_axis`).

References: S. Omang, S. Borve and J. Trulsen, J. Comput. Phys. 213 (2006) 391-412;
D. Garcia-Senz, A. Relano, R. M. Cabezon and E. Bravo, MNRAS 392 (2009) 346-360;
P. W. Cleary and J. J. Monaghan, J. Comput. Phys. 148 (1999) 227-264; J. P. Morris,
P. J. Fox and Y. Zhu, J. Comput. Phys. 136 (1997) 214-226; D. Molteni and A. Colagrossi,
Comput. Phys. Commun. 180 (2009) 861-872; Z. Huang et al., "An axisymmetric SPH model for
water entry", Ocean Eng. (2022); J. J. Monaghan, Annu. Rev. Astron. Astrophys. 30 (1992)
543-574.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import njit, prange

from .. import _cache  # noqa: F401  (the package-wide stamp of the disk cache, before any @njit)
from ..parameters import HOOP_TERMS
from ..threads import sized_call
from .kernel import wendland_c2_2d_gradient_constant, wendland_c2_2d_gradient_factor

__all__ = [
    "AxisymmetricConstants",
    "continuity_rates_into",
    "momentum_rates_into",
    "reflect_at_axis",
    "smoothing_lengths_into",
]

TWO_PI = 2.0 * math.pi


class AxisymmetricConstants:
    """Scalars of the axisymmetric passes, as a tuple of floats for the compiled loops.

    Args:
        h_m: Smoothing length (m).
        c0_m_s: Numerical sound speed (m/s).
        nu_m2_s: Kinematic viscosity (m^2/s).
        delta: delta-SPH coefficient.
        alpha: Monaghan artificial-viscosity coefficient (0 = off).
        hoop_term: The continuity equation's hoop term, one of
            :data:`sph.parameters.HOOP_TERMS` (module docstring, hoop term).

    Raises:
        ValueError: For another ``hoop_term``.
    """

    def __init__(
        self,
        h_m: float,
        c0_m_s: float,
        nu_m2_s: float,
        delta: float,
        alpha: float,
        hoop_term: str = "analytic",
    ):
        if hoop_term not in HOOP_TERMS:
            raise ValueError(f"hoop_term must be one of {HOOP_TERMS}, not {hoop_term!r}")
        self.h_m = float(h_m)
        self.c0_m_s = float(c0_m_s)
        self.nu_m2_s = float(nu_m2_s)
        self.delta = float(delta)
        self.alpha = float(alpha)
        self.hoop_term = hoop_term
        #: the compiled pass's flag: the hoop term ``v_r,i C_i`` (else ``rho_i v_r,i / r_i``)
        self.kernel_hoop = hoop_term == "kernel"

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        """``(h, c0, nu, delta, alpha)``."""
        return (self.h_m, self.c0_m_s, self.nu_m2_s, self.delta, self.alpha)


@njit(cache=True, inline="always")
def _list_entry(t, nbr_i, n_i, i, hi, hs):
    # Entry t of i's list (t == n_i: i itself, for its own mirror), the pair's h_ij =
    # (h_i + h_j) / 2 and (2 h_ij)^2.
    j = np.int64(nbr_i[t]) if t < n_i else np.int64(i)  # (prange's i is unsigned)
    h = 0.5 * (hi + hs[j])
    return j, h, 4.0 * h * h


@njit(cache=True, inline="always")
def _pair_offsets(mirror, ri, zi, vri, vzi, x, v, j):
    # (dr, dz, dv_r, dv_z, |x_ij|^2) of the real pair i-j (mirror == 0) or of the pair i-j'
    # with the mirror j' at (-r_j, z_j), velocity (-v_rj, v_zj).
    dz = zi - x[j, 2]
    dvz = vzi - v[j, 2]
    if mirror == 0:
        dr = ri - x[j, 0]
        dvr = vri - v[j, 0]
    else:
        dr = ri + x[j, 0]
        dvr = vri + v[j, 0]
    return dr, dz, dvr, dvz, dr * dr + dz * dz


@njit(cache=True, error_model="numpy")
def _continuity_row(i, nbr_i, n_i, x, v, rho, m, hs, c0, delta, kernel_hoop):
    # d rho_i / dt over the list of i and its own mirror (t == n_i): real pair, then mirror;
    # each pair with the kernel of h_ij = (h_i + h_j) / 2. kernel_hoop: the hoop term
    # v_r,i C_i (r_i C_i summed in s_hoop, the mirror's radius signed) instead of
    # rho_i v_r,i / r_i.
    ri = x[i, 0]
    zi = x[i, 2]
    vri = v[i, 0]
    vzi = v[i, 2]
    rhoi = rho[i]
    hi = hs[i]
    s_rho = 0.0
    s_dif = 0.0
    s_grad = 0.0
    s_hoop = 0.0
    for t in range(n_i + 1):
        j, h, r2max = _list_entry(t, nbr_i, n_i, i, hi, hs)
        rj = x[j, 0]
        mu_j = m[j] / (TWO_PI * rj)
        a_j = mu_j / rho[j]
        drho = rho[j] - rhoi
        for mirror in range(2):
            if mirror == 0 and j == i:
                continue  # (t == n_i: i's own mirror only)
            dr, dz, dvr, dvz, r2 = _pair_offsets(mirror, ri, zi, vri, vzi, x, v, j)
            if r2 < r2max:
                f = wendland_c2_2d_gradient_factor(r2, 1.0 / h, wendland_c2_2d_gradient_constant(h))
                s_rho += mu_j * (dvr * f * dr + dvz * f * dz)
                s_dif += h * drho * (-f) * a_j
                s_grad += h * a_j * drho * f * dr
                if kernel_hoop:
                    s_hoop += mu_j * ((rj if mirror == 0 else -rj) - ri) * f * dr
    coef = delta * c0
    hoop = vri * s_hoop / ri if kernel_hoop else rhoi * vri / ri
    return s_rho - hoop + coef * (2.0 * s_dif + s_grad / ri)


@njit(cache=True, parallel=True, error_model="numpy")
def _continuity_pass(x, v, rho, m, nbr, count, hs, c0, delta, kernel_hoop, drho):
    for i in prange(x.shape[0]):
        drho[i] = _continuity_row(i, nbr[i], count[i], x, v, rho, m, hs, c0, delta, kernel_hoop)


@njit(cache=True, parallel=True, error_model="numpy")
def _smoothing_lengths(x, rho, m, ratio, h_max, out):
    for i in prange(x.shape[0]):
        area = m[i] / (TWO_PI * x[i, 0] * rho[i])
        out[i] = min(ratio * math.sqrt(area), h_max)


def smoothing_lengths_into(
    x_m: npt.NDArray[np.float64],
    rho_kg_m3: npt.NDArray[np.float64],
    mass_kg: npt.NDArray[np.float64],
    smoothing_ratio: float,
    h_max_m: float,
    out: npt.NDArray[np.float64],
) -> None:
    """Each ring's smoothing length ``h_i = min(eta sqrt(A_i), h_max)`` (m) into ``out``.

    ``A_i = m_i / (2 pi r_i rho_i)`` is the ring's area in the meridian plane and ``eta`` the
    3D droplet's ``h / dx`` (module docstring, smoothing length).

    Args:
        x_m: Positions ``(r, 0, z)`` (m), shape (N, 3), ``r > 0``.
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        mass_kg: Ring masses (kg), shape (N,).
        smoothing_ratio: ``eta = h / dx``.
        h_max_m: Upper bound (m): ``eta dx``, what the Verlet lists are built for.
        out: Output (m), shape (N,).
    """
    sized_call(
        x_m.shape[0], _smoothing_lengths, x_m, rho_kg_m3, mass_kg, float(smoothing_ratio),
        float(h_max_m), out,
    )  # fmt: skip


def continuity_rates_into(
    x_m: npt.NDArray[np.float64],
    v_m_s: npt.NDArray[np.float64],
    rho_kg_m3: npt.NDArray[np.float64],
    mass_kg: npt.NDArray[np.float64],
    nbr: npt.NDArray[np.int32],
    count: npt.NDArray[np.int64],
    h_m: npt.NDArray[np.float64],
    constants: AxisymmetricConstants,
    out: npt.NDArray[np.float64],
) -> None:
    """Density rate of every particle (module docstring, continuity) into ``out`` (kg/m^3/s).

    Args:
        x_m: Positions ``(r, 0, z)`` (m), shape (N, 3), ``r > 0``.
        v_m_s: Velocities ``(v_r, 0, v_z)`` (m/s), shape (N, 3).
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        mass_kg: Ring masses (kg), shape (N,).
        nbr: Verlet lists (self excluded, radius at least ``2h``), shape (N, capacity).
        count: List lengths, shape (N,).
        h_m: Smoothing lengths (m), shape (N,) (:func:`smoothing_lengths_into`).
        constants: :class:`AxisymmetricConstants` (``c0``, ``delta``, ``kernel_hoop`` read).
        out: Output, shape (N,).
    """
    c = constants
    _continuity_pass(
        x_m, v_m_s, rho_kg_m3, mass_kg, nbr, count, h_m, c.c0_m_s, c.delta, c.kernel_hoop, out
    )


@njit(cache=True, inline="always")
def _pair_acceleration(mu_j, pr_i, wpr_j, visc, av, f, dr, dz, dvr, dvz):
    # (a_r, a_z) of one real or mirror pair: pressure (wpr_j = (r_j / r_i) P_j), viscosity
    # (visc multiplies v_ij), artificial viscosity (av multiplies grad W: -m_j Pi_ij /
    # (pi (r_i + r_j)), positive on approach).
    fp = -mu_j * (pr_i + wpr_j) + av
    fv = visc * f
    return fp * f * dr + fv * dvr, fp * f * dz + fv * dvz


@njit(cache=True, error_model="numpy")
def _momentum_row(i, nbr_i, n_i, x, v, rho, p, m, hs, c0, nu, alpha):
    # The acceleration of particle i over its list and its own mirror (t == n_i). One
    # function for the real and the mirror pair of each entry: the two differ only in the
    # radial offset and the radial relative velocity. Kernel of h_ij = (h_i + h_j) / 2.
    ri = x[i, 0]
    zi = x[i, 2]
    vri = v[i, 0]
    vzi = v[i, 2]
    rhoi = rho[i]
    hi = hs[i]
    pr_i = p[i] / (rhoi * rhoi)
    s_ar = 0.0
    s_az = 0.0
    s_hoop = 0.0
    for t in range(n_i + 1):
        j, h, r2max = _list_entry(t, nbr_i, n_i, i, hi, hs)
        eta2 = 0.01 * h * h
        rj = x[j, 0]
        m_j = m[j]
        mu_j = m_j / (TWO_PI * rj)
        rhoj = rho[j]
        pr_j = p[j] / (rhoj * rhoj)
        wpr_j = (rj / ri) * pr_j
        kv = nu * mu_j * (1.0 / rhoi + 1.0 / rhoj) * (ri + rj) / (2.0 * ri)
        kav = alpha * c0 * h * m_j / (math.pi * (ri + rj) * 0.5 * (rhoi + rhoj))
        for mirror in range(2):
            if mirror == 0 and j == i:
                continue  # (t == n_i: i's own mirror only)
            dr, dz, dvr, dvz, r2 = _pair_offsets(mirror, ri, zi, vri, vzi, x, v, j)
            if r2 >= r2max:
                continue
            f = wendland_c2_2d_gradient_factor(r2, 1.0 / h, wendland_c2_2d_gradient_constant(h))
            vdotx = dvr * dr + dvz * dz
            av = 0.0
            if alpha != 0.0 and vdotx < 0.0:
                av = kav * vdotx / (r2 + eta2)  # (Pi_ij > 0 on approach: av < 0, av F > 0)
            visc = kv * r2 / (r2 + eta2)
            ar, az = _pair_acceleration(mu_j, pr_i, wpr_j, visc, av, f, dr, dz, dvr, dvz)
            s_ar += ar
            s_hoop += mu_j * (rj - ri) * f * dr  # (r_i B_i: the discrete hoop term)
            s_az += az
    return s_ar + pr_i * s_hoop / ri - nu * vri / (ri * ri), s_az


@njit(cache=True, parallel=True, error_model="numpy")
def _momentum_pass(x, v, rho, p, m, nbr, count, hs, c0, nu, alpha, acc):
    for i in prange(x.shape[0]):
        ar, az = _momentum_row(i, nbr[i], count[i], x, v, rho, p, m, hs, c0, nu, alpha)
        acc[i, 0] = ar
        acc[i, 1] = 0.0
        acc[i, 2] = az


def momentum_rates_into(
    x_m: npt.NDArray[np.float64],
    v_m_s: npt.NDArray[np.float64],
    rho_kg_m3: npt.NDArray[np.float64],
    p_pa: npt.NDArray[np.float64],
    mass_kg: npt.NDArray[np.float64],
    nbr: npt.NDArray[np.int32],
    count: npt.NDArray[np.int64],
    h_m: npt.NDArray[np.float64],
    constants: AxisymmetricConstants,
    out: npt.NDArray[np.float64],
) -> None:
    """Fluid acceleration of every particle (module docstring, momentum) into ``out``.

    Args:
        x_m: Positions ``(r, 0, z)`` (m), shape (N, 3), ``r > 0``.
        v_m_s: Velocities ``(v_r, 0, v_z)`` (m/s), shape (N, 3).
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        p_pa: Tait pressures (Pa), shape (N,).
        mass_kg: Ring masses (kg), shape (N,).
        nbr: Verlet lists, shape (N, capacity).
        count: List lengths, shape (N,).
        h_m: Smoothing lengths (m), shape (N,) (:func:`smoothing_lengths_into`).
        constants: :class:`AxisymmetricConstants` (``c0``, ``nu``, ``alpha`` read).
        out: Output ``(a_r, 0, a_z)`` (m/s^2), shape (N, 3).
    """
    c = constants
    _momentum_pass(
        x_m, v_m_s, rho_kg_m3, p_pa, mass_kg, nbr, count, h_m, c.c0_m_s, c.nu_m2_s,
        c.alpha, out,
    )  # fmt: skip


@njit(cache=True)
def _reflect(x, v):
    n = 0
    for i in range(x.shape[0]):
        if x[i, 0] < 0.0:
            x[i, 0] = -x[i, 0]
            v[i, 0] = -v[i, 0]
            n += 1
    return n


def reflect_at_axis(x_m: npt.NDArray[np.float64], v_m_s: npt.NDArray[np.float64]) -> int:
    """Reflect the particles that drifted to ``r < 0`` (``r -> -r``, ``v_r -> -v_r``).

    Args:
        x_m: Positions (m), shape (N, 3), updated in place.
        v_m_s: Velocities (m/s), shape (N, 3), updated in place.

    Returns:
        The number of particles reflected.
    """
    return int(_reflect(x_m, v_m_s))
