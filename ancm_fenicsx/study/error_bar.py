"""The applicability limit with its error bar: the 10 % limits of a study at the selected
resolution, beside the same limits one resolution coarser and with the metric's numerical
uncertainty carried onto the modulus.

Two bars, each stated on its own (neither is a confidence interval):

* the **resolution bar**: the limit at the selected resolution against the limit the same study
  gives one level coarser (``|E_fine - E_coarse|``, the two finest resolutions run as a whole
  study);
* the **GCI bar**: the metric's numerical uncertainty ``U`` at the selected level, from the
  joint convergence of the case nearest the limit (:func:`level_uncertainty`: ``F_s |f_level -
  f_extrapolated|``, F_s = 1.25 for three grids, Roache 1998; half the range of an oscillatory
  sequence), carried onto E through the error
  curve: the true error is ``|error| +- U``, so the limit lies between the moduli where the
  sampled ``|error|`` reaches ``tol + U`` and ``tol - U`` (:func:`gci_range`).

:func:`limits_with_error_bars` assembles them, per ANCM variant and metric (the limit located on
a fine modulus sweep's curve), with the elastic numbers and the 3D R0/24 study's limit beside
them, into the ``critical.json`` of the converged answer (``benchmarks/converged_limit.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ancm_fenicsx.study.limit import ERROR_TOLERANCE, elastic_numbers, error_limit

__all__ = [
    "SAFETY_FACTOR_3_GRIDS",
    "gci_range",
    "level_uncertainty",
    "limits_with_error_bars",
    "merge_error_curves",
    "nearest_case_uncertainty",
]

#: Roache's factor of safety for a three-grid study with an observed order
SAFETY_FACTOR_3_GRIDS = 1.25


def level_uncertainty(entry: Mapping[str, Any], level_index: int) -> float | None:
    """The absolute numerical uncertainty of a metric's value at one level of a
    joint-convergence entry (``values`` finest first).

    ``F_s |f_level - f_ext|`` for a sequence with an extrapolated value; for an oscillatory
    three-grid sequence half its range, ``(max - min) / 2`` (Stern, Wilson, Coleman & Paterson,
    J. Fluids Eng. 2001); None otherwise (fewer than three grids, or differences not shrinking:
    :func:`~ancm_fenicsx.study.joint.verdict`'s "not converged").
    """
    values = list(entry.get("values", ()))
    if level_index >= len(values) or not math.isfinite(values[level_index]):
        return None
    ext = entry.get("extrapolated")
    shrinking = len(values) >= 3 and abs(values[0] - values[1]) < abs(values[1] - values[2])
    if ext is not None and math.isfinite(ext) and shrinking:
        return SAFETY_FACTOR_3_GRIDS * abs(values[level_index] - ext)
    if entry.get("kind") == "oscillatory" and len(values) >= 3 and all(map(math.isfinite, values)):
        return 0.5 * (max(values) - min(values))
    return None


def nearest_case_uncertainty(
    metrics: Mapping[str, Mapping[str, Any]],
    variant: str,
    metric: str,
    case_moduli_Pa: Mapping[str, float],
    E_Pa: float,
    level_index: int,
) -> dict[str, Any]:
    """The uncertainty of ``variant``'s error in ``metric`` at the level, from the converged case
    whose modulus is nearest ``E_Pa`` in log E; or the reason there is none.

    ``metrics``: the joint convergence's entries, keyed ``"case:variant:metric_error"``.
    """
    found: list[tuple[float, str, float]] = []
    missing: list[str] = []
    for case, E_case in case_moduli_Pa.items():
        entry = metrics.get(f"{case}:{variant}:{metric}_error")
        u = None if entry is None else level_uncertainty(entry, level_index)
        if u is None:
            why = "no run" if entry is None else entry.get("verdict", "no estimate")
            missing.append(f"{case}: {why}")
        else:
            found.append((abs(math.log(E_case / E_Pa)), case, u))
    if not found:
        return {"uncertainty": None, "reason": "; ".join(missing)}
    _, case, u = min(found)
    return {"uncertainty": u, "case": case, "E_case_Pa": case_moduli_Pa[case]}


def gci_range(
    E_Pa: Sequence[float], errors: Sequence[float], uncertainty: float, tol: float
) -> tuple[float | None, float | None]:
    """The moduli (soft, stiff) between which the limit lies when each error is known to
    ``+- uncertainty``: where the sampled ``|error|`` first exceeds ``tol + U`` and ``tol - U``
    (:func:`~ancm_fenicsx.study.limit.error_limit`); None on a side with no crossing."""
    soft = error_limit(E_Pa, errors, tol=tol + uncertainty)
    stiff = error_limit(E_Pa, errors, tol=tol - uncertainty) if uncertainty < tol else None
    return tuple(  # type: ignore[return-value]
        lim.E_limit_Pa if lim is not None and lim.status == "crossing" else None
        for lim in (soft, stiff)
    )


def merge_error_curves(
    *criticals: Mapping[str, Any], rel_tol: float = 1e-9, tol: float = ERROR_TOLERANCE
) -> dict[str, dict[str, Any]]:
    """One error curve per ANCM variant and metric from the samples of several studies'
    ``critical.json`` (runs of one configuration: the fine sweep and the whole study at the
    same resolution), and its 10 % limit (:func:`~ancm_fenicsx.study.limit.error_limit`).

    A modulus sampled by two studies must carry the same error (the same run, made twice);
    a metric undefined in one study (a message instead of samples) stays undefined.

    Raises:
        ValueError: if two studies disagree at a shared modulus by more than ``rel_tol``.
    """
    out: dict[str, dict[str, Any]] = {}
    for variant in dict.fromkeys(v for c in criticals for v in c):
        merged: dict[str, Any] = {}
        for critical in criticals:
            for metric, lim in critical.get(variant, {}).get("error_limits", {}).items():
                if isinstance(merged.get(metric), str):
                    continue  # undefined in an earlier study: stays so
                if not isinstance(lim, Mapping):
                    merged[metric] = lim
                    continue
                samples = merged.setdefault(metric, {})
                for E, e in zip(lim["E_Pa"], lim["errors"], strict=True):
                    if E in samples and not math.isclose(samples[E], e, rel_tol=rel_tol):
                        raise ValueError(
                            f"{variant} {metric}: the studies differ at E = {E:,.0f} Pa "
                            f"({samples[E]:.6g} and {e:.6g})"
                        )
                    samples[E] = e
        out[variant] = {"error_limits": {}}
        for metric, samples in merged.items():
            if not isinstance(samples, Mapping):
                out[variant]["error_limits"][metric] = samples
                continue
            lim = error_limit(list(samples), list(samples.values()), metric, tol)
            entry = {k: v for k, v in lim.__dict__.items() if k not in ("metric", "tol")}
            out[variant]["error_limits"][metric] = {**entry, "tolerance": tol}
    return out


def _limit_of(critical: Mapping[str, Any] | None, variant: str, metric: str) -> dict[str, Any]:
    """A study's 10 % limit of ``variant`` in ``metric``: status and modulus (None if none)."""
    lim = (critical or {}).get(variant, {}).get("error_limits", {}).get(metric)
    if not isinstance(lim, Mapping):
        return {"status": "not run" if lim is None else "undefined", "E_limit_Pa": None}
    return {"status": lim.get("status"), "E_limit_Pa": lim.get("E_limit_Pa")}


def _one(
    lim: Mapping[str, Any] | str,
    unc: Mapping[str, Any],
    droplet: Mapping[str, float],
    tol: float,
) -> dict[str, Any]:
    """One variant's one metric on the curve: the limit, its GCI bar and its elastic numbers."""
    if isinstance(lim, str):
        return {"status": "undefined", "message": lim}
    E = lim.get("E_limit_Pa")
    out: dict[str, Any] = {
        "status": lim["status"],
        "E_limit_Pa": E,
        "bracket_Pa": lim.get("bracket_Pa"),
    }
    if E is not None:
        out["elastic_numbers"] = elastic_numbers(E, **droplet)
    out["gci"] = dict(unc)
    u = unc.get("uncertainty")
    if E is not None and u is not None:
        soft, stiff = gci_range(lim["E_Pa"], lim["errors"], u, tol)
        out["gci"]["E_range_Pa"] = [soft, stiff]
    return out


def limits_with_error_bars(
    curve: Mapping[str, Any],
    studies: Mapping[str, Mapping[str, Any]],
    convergence_metrics: Mapping[str, Mapping[str, Any]],
    case_moduli_Pa: Mapping[str, float],
    droplet: Mapping[str, float],
    level_index: int,
    reference_3d: Mapping[str, Any] | None = None,
    tol: float = ERROR_TOLERANCE,
) -> dict[str, dict[str, Any]]:
    """Per ANCM variant and metric of ``curve`` (the ``critical.json`` of the fine modulus sweep
    at the selected resolution): its 10 % limit located on the curve, the GCI bar
    (:func:`nearest_case_uncertainty` at ``level_index``, :func:`gci_range`) and the elastic
    numbers (``droplet``: ``density_kg_m3``, ``speed_m_s``, ``poisson_ratio``); the limit of each
    of ``studies`` (``{level name: critical.json}``, the whole study at the selected level and
    one coarser, finest first) and the resolution bar between the first two; and the limit of
    ``reference_3d`` (the 3D R0/24 study's ``critical.json``) beside them.
    """
    names = list(studies)
    out: dict[str, dict[str, Any]] = {}
    for variant, v in curve.items():
        out[variant] = {}
        for metric, lim in v.get("error_limits", {}).items():
            E = lim.get("E_limit_Pa") if isinstance(lim, Mapping) else None
            unc = (
                nearest_case_uncertainty(
                    convergence_metrics, variant, metric, case_moduli_Pa, E, level_index
                )
                if E is not None
                else {"uncertainty": None, "reason": "no crossing"}
            )
            entry = _one(lim, unc, droplet, tol)
            entry["studies"] = {n: _limit_of(studies[n], variant, metric) for n in names}
            pair = [entry["studies"][n]["E_limit_Pa"] for n in names[:2]]
            if len(pair) == 2 and None not in pair:
                entry["resolution_bar_Pa"] = abs(pair[0] - pair[1])
            entry["3d_R0_24"] = _limit_of(reference_3d, variant, metric)
            out[variant][metric] = entry
    return out
