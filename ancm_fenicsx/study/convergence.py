"""Grid convergence as the field reports it: observed order, Richardson extrapolation, GCI.

Three solutions ``f1`` (finest), ``f2``, ``f3`` (coarsest) on grids of representative sizes
``h1 < h2 < h3`` (the SPH spacing dx, the FE element size h), refined by any ratios
``r21 = h2 / h1``, ``r32 = h3 / h2``. The procedure of Celik et al., "Procedure for estimation
and reporting of uncertainty due to discretization in CFD applications", J. Fluids Eng. 130
(2008) 078001, after Roache, J. Fluids Eng. 116 (1994) 405:

    e21 = f2 - f1,  e32 = f3 - f2,  s = sign(e32 / e21),
    p = |ln|e32 / e21| + q(p)| / ln r21,  q(p) = ln((r21^p - s) / (r32^p - s))  (fixed point),
    f_ext = (r21^p f1 - f2) / (r21^p - 1),
    GCI_fine = Fs |e21 / f1| / (r21^p - 1),  Fs = 1.25 (three grids).

``s < 0`` is oscillatory convergence: the order and the extrapolation are then not meaningful
and are reported as such (:attr:`GridConvergence.kind`).

Choosing a resolution (:func:`coarsest_converged`): each metric is judged against its
:func:`reference_value` (the extrapolated value, or the finest solution of an oscillatory
sequence), and a metric with no meaningful reference is reported as not converged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "SAFETY_FACTOR",
    "GridConvergence",
    "coarsest_converged",
    "convergence_table",
    "grid_convergence",
    "reference_value",
]

#: Roache's factor of safety for a three-grid study
SAFETY_FACTOR = 1.25


@dataclass(frozen=True)
class GridConvergence:
    """A three-grid estimate.

    Attributes:
        kind: ``"monotonic"``, ``"oscillatory"`` (the differences change sign), ``"exact"``
            (the two finest agree to the last digit) or ``"no order"`` (monotonic, but Celik's
            equation for the order has no positive solution: with unequal ratios ``r21 < r32``
            the coarse difference must be at least ``ln r32 / ln r21`` times the fine one
            for any p > 0, and a smaller ratio means the grids are not in the asymptotic
            range).
        order: the observed order p (nan unless monotonic).
        extrapolated: the Richardson-extrapolated value (nan unless monotonic).
        gci_fine: the fine-grid convergence index, a fraction of |f1| (nan unless monotonic).
        relative_error: each grid's |f - f_ext| / |f_ext|, finest first (nan unless monotonic).
    """

    kind: str
    order: float
    extrapolated: float
    gci_fine: float
    relative_error: tuple[float, float, float]


#: An order above this is no order: r^p overflows, or the fixed point runs away
MAX_ORDER = 100.0


def _order(r21: float, r32: float, e21: float, e32: float, s: float) -> float:
    """The observed order by fixed-point iteration of Celik et al.'s eq. (3); nan where the
    iteration runs past :data:`MAX_ORDER` (the equation has no positive solution)."""
    ratio = math.log(abs(e32 / e21))
    p = abs(ratio) / math.log(r21)  # the equal-ratio value as the start
    for _ in range(500):
        if not p <= MAX_ORDER:
            return math.nan
        q = math.log((r21**p - s) / (r32**p - s))
        p_new = abs(ratio + q) / math.log(r21)
        if abs(p_new - p) <= 1e-14 * max(1.0, p):
            return p_new if p_new <= MAX_ORDER else math.nan
        p = p_new
    return p if p <= MAX_ORDER else math.nan


def grid_convergence(h: Sequence[float], f: Sequence[float]) -> GridConvergence:
    """Observed order, Richardson extrapolation and GCI of three solutions.

    Args:
        h: the grid sizes, finest first (any unit; only their ratios enter).
        f: the solutions on those grids.

    Raises:
        ValueError: not three grids, or the grids not strictly refined.
    """
    if len(h) != 3 or len(f) != 3:
        raise ValueError("three grids and three values are needed")
    h1, h2, h3 = (float(x) for x in h)
    f1, f2, f3 = (float(x) for x in f)
    if not 0 < h1 < h2 < h3:
        raise ValueError(f"the grid sizes must grow strictly from the finest: {h}")
    nan3 = (math.nan, math.nan, math.nan)
    e21, e32 = f2 - f1, f3 - f2
    if e21 == 0.0:
        return GridConvergence("exact", math.nan, f1, 0.0, (0.0, 0.0, 0.0))
    s = math.copysign(1.0, e32 / e21) if e32 != 0.0 else 1.0
    if s < 0 or e32 == 0.0:
        return GridConvergence("oscillatory", math.nan, math.nan, math.nan, nan3)
    r21, r32 = h2 / h1, h3 / h2
    p = _order(r21, r32, e21, e32, s)
    if math.isnan(p):
        return GridConvergence("no order", math.nan, math.nan, math.nan, nan3)
    f_ext = (r21**p * f1 - f2) / (r21**p - 1.0)
    gci = SAFETY_FACTOR * abs(e21 / f1) / (r21**p - 1.0)
    err = tuple(abs(x - f_ext) / abs(f_ext) for x in (f1, f2, f3))
    return GridConvergence("monotonic", p, f_ext, gci, err)  # type: ignore[arg-type]


def convergence_table(
    sizes: Sequence[float], rows: Sequence[dict[str, float]], size_key: str = "h_m"
) -> dict[str, dict]:
    """Per metric of ``rows`` (one dict of metrics per grid, in the order of ``sizes``): the
    sizes and values finest first and, with three grids or more, the estimate of the three
    finest (``kind``, ``order``, ``extrapolated``, ``gci_fine``, ``error_vs_extrapolated``)."""
    order = sorted(range(len(sizes)), key=lambda i: sizes[i])
    h = [float(sizes[i]) for i in order]
    table: dict[str, dict] = {}
    for key in rows[0]:
        f = [float(rows[i][key]) for i in order]
        entry: dict = {size_key: h, "values": f}
        if len(h) >= 3:
            g = grid_convergence(h[:3], f[:3])
            entry.update(
                kind=g.kind,
                order=g.order,
                extrapolated=g.extrapolated,
                gci_fine=g.gci_fine,
                error_vs_extrapolated=list(g.relative_error),
            )
        table[key] = entry
    return table


def reference_value(e: dict, tol: float) -> tuple[float | None, str]:
    """The value a metric's spacings are judged against, and on what basis.

    Monotonic: the Richardson-extrapolated value, unless it has the opposite sign of the
    solutions (a magnitude extrapolated below zero: the grids are not in the asymptotic range).
    Oscillatory: the finest solution, if the three finest lie within +-``tol`` of it in half
    range (Celik et al. 2008: the oscillation's half range as the uncertainty). ``(None,
    reason)`` when there is no reference.
    """
    kind, f = e.get("kind"), e["values"]
    if kind == "exact":
        return f[0], "the two finest agree exactly"
    if kind == "monotonic":
        if e["extrapolated"] * f[0] <= 0.0:
            return None, (
                f"monotonic, p = {e['order']:.2f}, extrapolated {e['extrapolated']:.3g} of the "
                "opposite sign: not in the asymptotic range"
            )
        return e["extrapolated"], f"Richardson (p = {e['order']:.2f})"
    if kind == "oscillatory":
        half = (max(f[:3]) - min(f[:3])) / 2.0 / abs(f[0])
        if half > tol:
            return None, f"oscillatory, half range {half:.1%} of the finest"
        return f[0], f"finest (oscillatory, half range {half:.1%})"
    return None, "fewer than three spacings"


def coarsest_converged(
    results: dict[str, dict[str, dict]],
    tol: float,
    skip: tuple[str, ...] = (),
    size_key: str = "dx_m",
    absolute: tuple[str, ...] = (),
) -> dict:
    """The coarsest spacing converged to ``tol`` for every metric that converges.

    Per metric (of ``results = {name: convergence_table(..., size_key=size_key)}``, metrics
    whose name ends with one of ``skip`` left out): the coarsest spacing that, with every finer one,
    lies within ``tol`` of the metric's :func:`reference_value`, relative to it, or for a metric
    whose name ends with one of ``absolute`` (a fraction already, e.g. an error) by the
    difference itself. The selected spacing is the
    finest of those; the metrics with none are listed with the reason (not converged at the
    finest spacing run), and ``every_metric_converged`` says whether there are any;
    ``deviations`` holds every metric's distances from its reference (finest first) whenever it
    has a reference, converged or not.
    """
    per_metric, unconverged, deviations = {}, {}, {}
    for name, metrics in results.items():
        for metric, e in metrics.items():
            if skip and metric.endswith(skip):
                continue
            ref, basis = reference_value(e, tol)
            key = f"{name}:{metric}"
            if ref is None:
                unconverged[key] = basis
                continue
            scale = 1.0 if absolute and metric.endswith(absolute) else abs(ref)
            errors = [abs(v - ref) / scale for v in e["values"]]
            deviations[key] = errors
            ok = None
            for dx, err in zip(e[size_key], errors, strict=True):  # finest first
                if err >= tol:
                    break
                ok = dx
            if ok is None:
                unconverged[key] = f"{basis}: the finest is {errors[0]:.1%} off"
            else:
                per_metric[key] = {size_key: ok, "basis": basis, "errors": errors}
    return {
        size_key: min(v[size_key] for v in per_metric.values()) if per_metric else None,
        "every_metric_converged": not unconverged,
        "per_metric": per_metric,
        "unconverged": unconverged,
        "deviations": deviations,
    }
