"""The applicability limit of ANCM: the modulus where its surface response meets the SPH one.

The paper (section 3.2.3) compares the vertical displacement at r = 1.0 mm (2/3 R0) of the two
models over five stiffnesses and takes as the limit the stiffness where "the initial surface
elevation obtained by ANCM protrudes almost the same amount as the results from SPH" (E about
10,000 Pa). Computed here: the difference d(E) = m_ANCM(E) - m_SPH(E) of a metric m, taken as
piecewise linear in log E, and its zero crossing(s).

Metrics of one probe history u_z(t) (positive = depression):

* ``initial_elevation``: the largest elevation max(-u_z) before the surface first goes into
  depression, i.e. over t <= t*, where t* is the first time after the elevation began at which
  u_z > 0 (the whole record if it never does);
* ``max_depression``: max(u_z) over the record.

The issue's form of the limit (:func:`error_limit`): going from the stiffest modulus sampled to
the softest, the modulus below which an ANCM variant's relative error against SPH in a metric
first exceeds a tolerance (10 %), also as the elastic numbers rho U0^2 / E and rho U0^2 / mu
(:func:`elastic_numbers`), which carry it to another droplet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

__all__ = [
    "ERROR_TOLERANCE",
    "METRICS",
    "CriticalModulus",
    "ErrorLimit",
    "NoCrossingError",
    "critical_modulus",
    "elastic_numbers",
    "error_at_elastic_number",
    "error_limit",
    "error_limits",
    "initial_elevation",
    "max_depression",
    "modulus_at_elastic_number",
    "probe_metric",
    "probe_series",
]


class NoCrossingError(ValueError):
    """The two models' metrics do not cross over the moduli given."""


def initial_elevation(t_s: np.ndarray, uz_m: np.ndarray) -> tuple[float, float]:
    """Largest elevation before the first depression: (value [m] >= 0, time [s])."""
    t, u = np.asarray(t_s, float), np.asarray(uz_m, float)
    below = np.flatnonzero(u < 0.0)
    if below.size == 0:
        return 0.0, float(t[0]) if t.size else math.nan
    start = below[0]
    after = np.flatnonzero(u[start:] > 0.0)
    stop = start + after[0] if after.size else u.size
    i = start + int(np.argmin(u[start:stop]))
    return float(-u[i]), float(t[i])


def max_depression(t_s: np.ndarray, uz_m: np.ndarray) -> tuple[float, float]:
    """Largest depression over the record: (value [m] >= 0, time [s])."""
    t, u = np.asarray(t_s, float), np.asarray(uz_m, float)
    i = int(np.argmax(u))
    return float(max(u[i], 0.0)), float(t[i])


METRICS = {"initial_elevation": initial_elevation, "max_depression": max_depression}


def probe_series(history: dict, radius_m: float) -> np.ndarray:
    """u_z(t) [m] of the probe at ``radius_m`` in a run's history (ValueError if none is)."""
    radii = np.asarray(history["probes/radius"])
    j = int(np.argmin(np.abs(radii - radius_m)))
    if abs(radii[j] - radius_m) > 1e-9:
        raise ValueError(f"no probe at r = {radius_m} m (probes: {radii.tolist()})")
    return history["probes/uz"][:, j]


def probe_metric(history: dict, metric: str, radius_m: float = 1.0e-3) -> tuple[float, float]:
    """A metric (:data:`METRICS`) of the probe at ``radius_m`` of a run's history."""
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}: choose from {sorted(METRICS)}")
    return METRICS[metric](history["time"], probe_series(history, radius_m))


@dataclass(frozen=True)
class CriticalModulus:
    """Where ANCM's metric crosses the SPH one.

    Attributes:
        metric: the metric's name.
        E_crit_Pa: the crossing at the highest modulus (the conservative limit).
        crossings_Pa: every crossing, high to low.
        bracket_Pa: the two sampled moduli around ``E_crit_Pa`` (low, high).
        E_Pa, ancm, sph: the samples, sorted by modulus.
    """

    metric: str
    E_crit_Pa: float
    crossings_Pa: tuple[float, ...]
    bracket_Pa: tuple[float, float]
    E_Pa: tuple[float, ...]
    ancm: tuple[float, ...]
    sph: tuple[float, ...]

    def __str__(self) -> str:
        lo, hi = self.bracket_Pa
        more = (
            f" (other crossings: {', '.join(f'{e:,.0f}' for e in self.crossings_Pa[1:])} Pa)"
            if len(self.crossings_Pa) > 1
            else ""
        )
        return (
            f"critical E from {self.metric}: {self.E_crit_Pa:,.0f} Pa, between the samples "
            f"{lo:,.0f} and {hi:,.0f} Pa{more}"
        )


def critical_modulus(
    E_Pa: Sequence[float] | Iterable[float],
    ancm: Sequence[float] | Iterable[float],
    sph: Sequence[float] | Iterable[float],
    metric: str = "initial_elevation",
) -> CriticalModulus:
    """Zero crossing(s) of ancm - sph, linear in log E between samples.

    Args:
        E_Pa: the moduli sampled (any order, distinct, positive).
        ancm, sph: the metric of each model at those moduli.
        metric: the metric's name (for messages).

    Raises:
        NoCrossingError: if the difference keeps one sign over the samples.
        ValueError: for fewer than two samples, repeated or non-positive moduli, or NaNs.
    """
    E = np.asarray(list(E_Pa), float)
    a, s = np.asarray(list(ancm), float), np.asarray(list(sph), float)
    if not (E.size == a.size == s.size) or E.size < 2:
        raise ValueError("need the same number (>= 2) of moduli, ANCM values and SPH values")
    if np.any(E <= 0) or np.unique(E).size != E.size:
        raise ValueError(f"moduli must be positive and distinct, got {E.tolist()}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(s))):
        raise ValueError("metric values must be finite")
    order = np.argsort(E)
    E, a, s = E[order], a[order], s[order]
    x, d = np.log(E), a - s
    crossings: list[tuple[float, tuple[float, float]]] = []
    for i in range(E.size - 1):
        if d[i] == 0.0:
            crossings.append((float(E[i]), (float(E[i]), float(E[i]))))
        elif d[i] * d[i + 1] < 0.0:
            xc = x[i] + (x[i + 1] - x[i]) * d[i] / (d[i] - d[i + 1])
            crossings.append((float(math.exp(xc)), (float(E[i]), float(E[i + 1]))))
    if d[-1] == 0.0:
        crossings.append((float(E[-1]), (float(E[-1]), float(E[-1]))))
    if not crossings:
        sign = "above" if d[0] > 0 else "below"
        raise NoCrossingError(
            f"no crossing of {metric}: ANCM stays {sign} SPH at every modulus sampled "
            f"({E[0]:,.0f} to {E[-1]:,.0f} Pa; ANCM - SPH from {d.min():.3g} to {d.max():.3g}). "
            "The limit, if any, lies outside this range: extend the sweep."
        )
    crossings.sort(key=lambda c: -c[0])
    return CriticalModulus(
        metric=metric,
        E_crit_Pa=crossings[0][0],
        crossings_Pa=tuple(c[0] for c in crossings),
        bracket_Pa=crossings[0][1],
        E_Pa=tuple(E.tolist()),
        ancm=tuple(a.tolist()),
        sph=tuple(s.tolist()),
    )


#: the relative error against SPH beyond which an ANCM variant counts as off (the issue's 10 %)
ERROR_TOLERANCE = 0.10


def elastic_numbers(
    E_Pa: float, density_kg_m3: float, speed_m_s: float, poisson_ratio: float
) -> dict[str, float]:
    """The droplet's dynamic pressure over the substrate's moduli.

    ``rho U0^2 / E`` and ``rho U0^2 / mu`` with the shear modulus ``mu = E / (2 (1 + nu))``
    (rho the liquid's density, U0 the impact speed): the ratio of the impact pressure scale to
    the substrate's stiffness, small on a rigid wall.
    """
    q = density_kg_m3 * speed_m_s**2
    return {"rho_U0^2/E": q / E_Pa, "rho_U0^2/mu": q * 2.0 * (1.0 + poisson_ratio) / E_Pa}


@dataclass(frozen=True)
class ErrorLimit:
    """Where an ANCM variant's error against SPH first exceeds a tolerance, going softer.

    Attributes:
        metric: the metric's name.
        tol: the tolerance on the relative error (0.10 = 10 %).
        status: ``"crossing"`` (within ``tol`` at the stiffest modulus, beyond it at a softer
            one), ``"within at every modulus"``, ``"beyond at every modulus"`` or ``"beyond
            at the stiffest modulus"`` (no limit from the stiff side, but within ``tol`` at
            the softer samples of ``within_again_Pa``: a metric that vanishes in the rigid
            limit, whose relative error is large there).
        E_limit_Pa: for a crossing, the modulus where ``|error|``, linear in log E between the
            last sample within ``tol`` and the first beyond it, equals ``tol``; else None.
        bracket_Pa: those two samples (low, high), or None.
        E_Pa, errors: the samples (signed errors), stiffest first.
        within_again_Pa: samples softer than the limit (or, for ``"beyond at the stiffest
            modulus"``, than the stiffest sample) where the error is within ``tol`` (a
            non-monotonic error; the limit is still the first exceedance).
    """

    metric: str
    tol: float
    status: str
    E_limit_Pa: float | None
    bracket_Pa: tuple[float, float] | None
    E_Pa: tuple[float, ...]
    errors: tuple[float, ...]
    within_again_Pa: tuple[float, ...] = ()

    def __str__(self) -> str:
        lo, hi = self.E_Pa[-1], self.E_Pa[0]
        if self.status == "crossing":
            a, b = self.bracket_Pa
            return (
                f"{self.metric}: error beyond {self.tol:.0%} below E = {self.E_limit_Pa:,.0f} Pa "
                f"(between the samples {a:,.0f} and {b:,.0f} Pa)"
                + (
                    f"; within again at {', '.join(f'{v:,.0f}' for v in self.within_again_Pa)} Pa"
                    if self.within_again_Pa
                    else ""
                )
            )
        if self.status == "beyond at the stiffest modulus":
            within = ", ".join(f"{v:,.0f}" for v in self.within_again_Pa)
            return (
                f"{self.metric}: no limit, error beyond {self.tol:.0%} at the stiffest modulus "
                f"sampled ({hi:,.0f} Pa) but within it at {within} Pa"
            )
        return f"{self.metric}: no crossing, {self.status} sampled ({lo:,.0f} to {hi:,.0f} Pa)"


def error_limit(
    E_Pa: Sequence[float], errors: Sequence[float], metric: str = "", tol: float = ERROR_TOLERANCE
) -> ErrorLimit:
    """The modulus below which ``|errors|`` first exceeds ``tol``, from the stiffest sample.

    Args:
        E_Pa: the moduli sampled (any order, distinct, positive).
        errors: the relative error of the ANCM variant against SPH at each modulus.
        metric: the metric's name (for messages).
        tol: the tolerance (> 0).

    Raises:
        ValueError: for fewer than two samples, repeated or non-positive moduli, NaNs or a
            tolerance that is not positive.
    """
    E, signed = np.asarray(list(E_Pa), float), np.asarray(list(errors), float)
    e = np.abs(signed)
    if E.size != e.size or E.size < 2:
        raise ValueError("need the same number (>= 2) of moduli and errors")
    if np.any(E <= 0) or np.unique(E).size != E.size or not np.all(np.isfinite(e)):
        raise ValueError(f"moduli must be positive and distinct and errors finite: {E.tolist()}")
    if not tol > 0:
        raise ValueError(f"tolerance must be positive, got {tol}")
    order = np.argsort(-E)
    E, e = E[order], e[order]
    samples = dict(
        metric=metric, tol=tol, E_Pa=tuple(E.tolist()), errors=tuple(signed[order].tolist())
    )
    beyond = np.flatnonzero(e > tol)
    if beyond.size == 0:
        return ErrorLimit(
            status="within at every modulus", E_limit_Pa=None, bracket_Pa=None, **samples
        )
    if beyond.size == E.size:
        return ErrorLimit(
            status="beyond at every modulus", E_limit_Pa=None, bracket_Pa=None, **samples
        )
    if beyond[0] == 0:
        return ErrorLimit(
            status="beyond at the stiffest modulus",
            E_limit_Pa=None,
            bracket_Pa=None,
            within_again_Pa=tuple(float(v) for v in E[e <= tol]),
            **samples,
        )
    i = int(beyond[0])
    x0, x1 = math.log(E[i - 1]), math.log(E[i])
    x = x0 + (x1 - x0) * (tol - e[i - 1]) / (e[i] - e[i - 1])
    return ErrorLimit(
        status="crossing",
        E_limit_Pa=float(math.exp(x)),
        bracket_Pa=(float(E[i]), float(E[i - 1])),
        within_again_Pa=tuple(float(v) for v in E[i:][e[i:] <= tol]),
        **samples,
    )


def error_limits(
    E_Pa: Sequence[float], errors: dict[str, Sequence[float]], tol: float = ERROR_TOLERANCE
) -> dict[str, ErrorLimit | str]:
    """:func:`error_limit` of every metric, or for a metric whose relative error is undefined
    at some modulus (the SPH value is zero there, e.g. no elevation at all) the message saying
    where, instead of a limit."""
    out: dict[str, ErrorLimit | str] = {}
    for metric, v in errors.items():
        undefined = [float(e) for e, x in zip(E_Pa, v, strict=True) if not math.isfinite(x)]
        if undefined:
            where = ", ".join(f"{e:,.0f}" for e in undefined)
            out[metric] = f"{metric}: no relative error at E = {where} Pa (the SPH value is zero)"
        else:
            out[metric] = error_limit(E_Pa, v, metric, tol)
    return out


def modulus_at_elastic_number(
    elastic_number: float, density_kg_m3: float, speed_m_s: float
) -> float:
    """The modulus ``E = rho U0^2 / Pi`` [Pa] at which a droplet has the elastic number ``Pi``.

    The inverse of :func:`elastic_numbers`' ``rho_U0^2/E``: how a limit measured on one droplet
    is carried to another (same Poisson ratio, so ``rho U0^2 / mu`` carries with it).

    Raises:
        ValueError: for an elastic number, density or speed that is not positive.
    """
    if not (elastic_number > 0 and density_kg_m3 > 0 and speed_m_s > 0):
        raise ValueError(
            f"need positive elastic number, density and speed: {elastic_number}, "
            f"{density_kg_m3}, {speed_m_s}"
        )
    return density_kg_m3 * speed_m_s**2 / elastic_number


def error_at_elastic_number(
    elastic_numbers_sampled: Sequence[float], errors: Sequence[float], elastic_number: float
) -> float:
    """A sampled error curve read at another elastic number: ``|error|``, linear in
    ``log Pi`` between the two samples that bracket ``elastic_number`` (as :func:`error_limit`
    interpolates), NaN outside the samples (no extrapolation).

    Args:
        elastic_numbers_sampled: the samples' ``rho U0^2 / E`` (any order, positive, distinct).
        errors: the signed relative errors at them.
        elastic_number: where to read the curve.
    """
    x = np.log(np.asarray(list(elastic_numbers_sampled), float))
    e = np.abs(np.asarray(list(errors), float))
    if x.size != e.size or x.size < 2 or np.unique(x).size != x.size:
        raise ValueError("need the same number (>= 2) of distinct elastic numbers and errors")
    order = np.argsort(x)
    x, e = x[order], e[order]
    xi = math.log(elastic_number)
    if not x[0] <= xi <= x[-1]:
        return math.nan
    return float(np.interp(xi, x, e))
