"""The paper's analytical droplet-impact pressure, eqs. (1)-(4), and a uniform-disk test load.

The analytical model is eqs. (1)-(4) of Hao et al. (the paper in ``shared/reference``), taken
exactly as written. Lower-case symbols are dimensionless with respect to the droplet radius R0,
the impact speed U0 and the liquid density rho_l:

    P = rho_l U0^2 p,    T = t R0 / U0,    R = r R0,    F = rho_l U0^2 R0^2 f.

Eq. (2), normal impact with the Wagner wetted radius a(t) = sqrt(3 t):

    p(r, t) = -(2/pi^2) r^2 / (3t - r^2) + (3/pi) / sqrt(3t - r^2)   for r <= r_max(t), else 0,

eq. (3):  r_max(t) = sqrt(3t - 16 t / (3 pi^2)),

and eq. (4), the total force f(t) = 2 pi int_0^r_max p r dr, which with s = 3t - r^2 integrates to
the closed form (derived in ``docs/load.md``)

    f(t) = B sqrt(t) - A t,
    A = (2/pi) (3 ln(9 pi^2 / 16) - 3 + 16 / (3 pi^2)),   B = 6 (sqrt(3) - 4 / (sqrt(3) pi)).

Taken as written, f(t) rises until t = (B / 2A)^2 = 3.067 (2.30 ms for the paper's case 1) and
vanishes only at t = (B / A)^2 = 12.27: the paper's peak near 0.5 ms and its statement that the
force "vanishes at 1.39 ms" are not reproduced by eqs. (2)-(3). The load therefore carries an
explicit end time (the paper's 1.39 ms, stored dimensionless) after which it is zero. See
``docs/load.md`` for the numbers.

Every load implements :class:`~ancm_fenicsx.loads.base.PressureLoad`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ancm_fenicsx.loads.base import PressureLoad

__all__ = [
    "AnalyticalLoad",
    "FORCE_COEFF_A",
    "FORCE_COEFF_B",
    "UniformDiskLoad",
    "force_nondim",
    "pressure_eq1",
    "pressure_eq2",
    "pressure_nondim",
    "r_max_nondim",
]


#: Coefficient A of the closed-form eq. (4) force f(t) = B sqrt(t) - A t.
FORCE_COEFF_A: float = (2.0 / math.pi) * (
    3.0 * math.log(9.0 * math.pi**2 / 16.0) - 3.0 + 16.0 / (3.0 * math.pi**2)
)


#: Coefficient B of the closed-form eq. (4) force f(t) = B sqrt(t) - A t.
FORCE_COEFF_B: float = 6.0 * (math.sqrt(3.0) - 4.0 / (math.sqrt(3.0) * math.pi))


def pressure_eq1(r, t, theta_rad: float, a=None, da_dt=None):
    """Eq. (1): impact pressure at impact angle ``theta_rad`` (pi/2 = normal), inside r < a(t).

    p = -(2/pi^2) (cos(theta) - r sin(theta) / sqrt(a^2 - r^2))^2
        + (2/pi) a a' sin(theta) / sqrt(a^2 - r^2)

    Args:
        r: dimensionless radius (array-like), must satisfy r < a.
        t: dimensionless time > 0.
        theta_rad: impact angle measured from the vertical axis, as in the paper.
        a: wetted radius; default the Wagner law sqrt(3 t).
        da_dt: its time derivative; default d sqrt(3t)/dt = 3 / (2 sqrt(3 t)).

    Returns:
        Dimensionless pressure, without the r_max cut-off (the paper gives eq. (3) for normal
        impact only).
    """
    r = np.asarray(r, dtype=float)
    if a is None:
        a = math.sqrt(3.0 * t)
    if da_dt is None:
        da_dt = 1.5 / math.sqrt(3.0 * t)
    root = np.sqrt(a * a - r * r)
    first = np.cos(theta_rad) - r / root * np.sin(theta_rad)
    return -(2.0 / math.pi**2) * first**2 + (2.0 / math.pi) * a * da_dt * np.sin(theta_rad) / root


def pressure_eq2(r, t):
    """Eq. (2) without its cut-off: -(2/pi^2) r^2/(3t - r^2) + (3/pi)/sqrt(3t - r^2), r^2 < 3t."""
    r = np.asarray(r, dtype=float)
    s = 3.0 * t - r * r
    return -(2.0 / math.pi**2) * r * r / s + (3.0 / math.pi) / np.sqrt(s)


def r_max_nondim(t):
    """Eq. (3): r_max(t) = sqrt(3t - 16t / (3 pi^2)), the load's outer edge (dimensionless)."""
    t = np.asarray(t, dtype=float)
    return np.sqrt(np.maximum(t, 0.0) * (3.0 - 16.0 / (3.0 * math.pi**2)))


@numba.njit(cache=True)
def _eq2_cut(r, t, out):  # pragma: no cover - numba
    if t <= 0.0:
        for i in range(r.shape[0]):
            out[i] = 0.0
        return
    rmax2 = t * (3.0 - 16.0 / (3.0 * math.pi**2))
    for i in range(r.shape[0]):
        r2 = r[i] * r[i]
        if r2 <= rmax2:
            s = 3.0 * t - r2
            out[i] = -(2.0 / math.pi**2) * r2 / s + (3.0 / math.pi) / math.sqrt(s)
        else:
            out[i] = 0.0


@numba.njit(cache=True)
def _eq2_cut_pointwise(r, t, t_end, out):  # pragma: no cover - numba
    c = 3.0 - 16.0 / (3.0 * math.pi**2)
    for i in range(r.shape[0]):
        ti = t[i]
        r2 = r[i] * r[i]
        if ti <= 0.0 or ti > t_end or r2 > ti * c:
            out[i] = 0.0
        else:
            s = 3.0 * ti - r2
            out[i] = -(2.0 / math.pi**2) * r2 / s + (3.0 / math.pi) / math.sqrt(s)


def pressure_nondim(r, t: float, out: np.ndarray | None = None) -> np.ndarray:
    """Eq. (2) with the eq. (3) cut-off: zero for r > r_max(t) and for t <= 0."""
    r = np.ascontiguousarray(r, dtype=float).ravel()
    if out is None:
        out = np.empty_like(r)
    _eq2_cut(r, float(t), out)
    return out


def force_nondim(t):
    """Eq. (4) in closed form: f(t) = B sqrt(t) - A t for t > 0, 0 for t <= 0 (no end time)."""
    t = np.asarray(t, dtype=float)
    tp = np.maximum(t, 0.0)
    return FORCE_COEFF_B * np.sqrt(tp) - FORCE_COEFF_A * tp


@dataclass
class AnalyticalLoad(PressureLoad):
    """The paper's eqs. (2)-(3) in SI units, switched off after ``end_time_s``.

    Args:
        radius_m: droplet radius R0 [m].
        speed_m_s: impact speed U0 [m/s].
        density_kg_m3: liquid density rho_l [kg/m^3].
        end_time_nondim: the load's end time in units of R0/U0 (the paper: 1.39 ms for case 1,
            i.e. 1.8533); ``math.inf`` keeps eqs. (2)-(3) on for ever.
    """

    radius_m: float
    speed_m_s: float
    density_kg_m3: float
    end_time_nondim: float = math.inf

    @property
    def time_scale_s(self) -> float:
        """R0 / U0 [s]."""
        return self.radius_m / self.speed_m_s

    @property
    def pressure_scale_Pa(self) -> float:
        """rho_l U0^2 [Pa]."""
        return self.density_kg_m3 * self.speed_m_s**2

    @property
    def force_scale_N(self) -> float:
        """rho_l U0^2 R0^2 [N]."""
        return self.pressure_scale_Pa * self.radius_m**2

    @property
    def end_time_s(self) -> float:  # type: ignore[override]
        return self.end_time_nondim * self.time_scale_s

    def pressure_Pa(self, r_m, t_s, out=None):
        r_m = np.ascontiguousarray(r_m, dtype=float).ravel()
        if out is None:
            out = np.empty_like(r_m)
        t = t_s / self.time_scale_s
        if t > self.end_time_nondim:
            out[:] = 0.0
            return out
        # the radius is scaled in place in ``out`` to avoid a temporary
        np.multiply(r_m, 1.0 / self.radius_m, out=out)
        _eq2_cut(out, t, out)
        out *= self.pressure_scale_Pa
        return out

    def pressure_pointwise_Pa(self, r_m: np.ndarray, t_s: np.ndarray, out: np.ndarray) -> None:
        """Pressure [Pa] at points with their own times: p(r_i, t_i), the end time included.

        ``r_m`` and ``t_s`` are scaled in place (they are scratch arrays of the caller).
        """
        r_m *= 1.0 / self.radius_m
        t_s *= 1.0 / self.time_scale_s
        _eq2_cut_pointwise(r_m, t_s, self.end_time_nondim, out)
        out *= self.pressure_scale_Pa

    def support_radius_m(self, t_s):
        t = t_s / self.time_scale_s
        if t <= 0.0 or t > self.end_time_nondim:
            return 0.0
        return float(r_max_nondim(t)) * self.radius_m

    @classmethod
    def from_case(cls, case) -> AnalyticalLoad:
        """Eqs. (2)-(3) for a resolved case's droplet, ending at its ``[load]`` end time."""
        d = case.droplet
        return cls(d.radius_m, d.speed_m_s, d.density_kg_m3, case.load.end_time_nondim)

    def force_N(self, t_s):
        """Eq. (4) [N] in closed form, zero after the end time."""
        t = np.asarray(t_s, dtype=float) / self.time_scale_s
        f = force_nondim(t) * self.force_scale_N
        return np.where(t > self.end_time_nondim, 0.0, f)

    def impulse_N_s(self, t_s: float = math.inf) -> float:
        """Time integral of eq. (4) up to ``t_s`` (and the end time) [N s], in closed form."""
        t = min(t_s / self.time_scale_s, self.end_time_nondim)
        t = max(t, 0.0)
        f_int = (2.0 / 3.0) * FORCE_COEFF_B * t**1.5 - 0.5 * FORCE_COEFF_A * t**2
        return f_int * self.force_scale_N * self.time_scale_s


@dataclass
class UniformDiskLoad(PressureLoad):
    """A uniform pressure on the disk r <= radius_m, smoothly ramped, for verification.

    p(t) = pressure_Pa * (1 - cos(pi t / ramp_time_s)) / 2 for t < ramp_time_s, then pressure_Pa.
    ``ramp_time_s = 0`` gives a step. ``radius_m = inf`` loads the whole face.
    """

    pressure_Pa_: float
    radius_m: float = math.inf
    ramp_time_s: float = 0.0

    def amplitude_Pa(self, t_s: float) -> float:
        if t_s < 0.0:
            return 0.0
        if t_s >= self.ramp_time_s:
            return self.pressure_Pa_
        return self.pressure_Pa_ * 0.5 * (1.0 - math.cos(math.pi * t_s / self.ramp_time_s))

    def pressure_Pa(self, r_m, t_s, out=None):
        r_m = np.ascontiguousarray(r_m, dtype=float).ravel()
        if out is None:
            out = np.empty_like(r_m)
        amp = self.amplitude_Pa(t_s)
        np.less_equal(r_m, self.radius_m, out=out)
        out *= amp
        return out

    def support_radius_m(self, t_s):
        return self.radius_m
