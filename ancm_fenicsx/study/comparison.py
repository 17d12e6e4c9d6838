"""A study's comparison of models: errors against SPH, the table, the limit's values.

Times are since first contact: SPH runs start one dx above the face and are shifted by their
``time_origin_s``. u_z > 0 is a depression.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ancm_fenicsx.io.results import (
    FORCE_WINDOW_S,
    RunResult,
    droplet_momentum_N_s,
    moving_average,
    peak_force,
    time_since_contact_s,
)
from ancm_fenicsx.models.registry import MODELS
from ancm_fenicsx.study.limit import (
    initial_elevation,
    max_depression,
    probe_metric,
    probe_series,
)

__all__ = [
    "ERROR_METRICS",
    "MODEL_ORDER",
    "agreement_limit",
    "droplet_agreement",
    "error_values",
    "errors_against",
    "limit_values",
    "run_setting",
    "table_cells",
    "table_rows",
    "write_study_table",
]


def _rel_l2(a: np.ndarray, b: np.ndarray) -> float:
    """||a - b|| / ||b|| (nan if b is zero)."""
    norm = float(np.sqrt(np.sum(b**2)))
    return float(np.sqrt(np.sum((a - b) ** 2))) / norm if norm else float("nan")


def _l2_errors(
    t_run: np.ndarray, u_run: np.ndarray, t_ref: np.ndarray, u_ref: np.ndarray
) -> dict[str, float]:
    """Relative L2 errors of a probe history against a reference history (times since
    contact), on the reference's times that the run covers: raw (``l2_error_r1``) and after
    both are averaged over 0.1 ms (``l2_error_r1_averaged``: the part of the difference slower
    than the particle scale)."""
    keep = (t_ref >= 0.0) & (t_ref <= t_run[-1])
    u = np.interp(t_ref[keep], t_run, u_run)
    t_kept, u_kept = t_ref[keep], u_ref[keep]
    u_avg, u_ref_avg = (moving_average(t_kept, x, FORCE_WINDOW_S) for x in (u, u_kept))
    return {"l2_error_r1": _rel_l2(u, u_kept), "l2_error_r1_averaged": _rel_l2(u_avg, u_ref_avg)}


def errors_against(r: RunResult, ref: RunResult, radius_m: float = 1.0e-3) -> dict[str, float]:
    """Relative peak-force error of run ``r`` against the reference run (SPH) and the relative
    L2 errors of its ``radius_m`` displacement history, raw (``l2_error_r1``) and after both
    histories are averaged over 0.1 ms (``l2_error_r1_averaged``: the part of the difference
    slower than the particle scale), on the reference's times since contact."""
    f, _ = r.peak_force()
    f_ref, _ = ref.peak_force()
    h, g = r.history, ref.history
    l2 = _l2_errors(
        h["time"] - r.time_origin_s,
        probe_series(h, radius_m),
        g["time"] - ref.time_origin_s,
        probe_series(g, radius_m),
    )
    return {"peak_force_error": (f - f_ref) / f_ref if f_ref else float("nan"), **l2}


def _largest_depression(history: dict, radius_m: float, window_s: float) -> float:
    """The largest depression [m] at ``radius_m`` of the history, or of its ``window_s``
    moving average (0: the history itself)."""
    t, u = history["time"], probe_series(history, radius_m)
    return max_depression(t, moving_average(t, u, window_s) if window_s else u)[0]


def droplet_agreement(
    history: dict, reference: dict, radii_m: Sequence[float] = (0.5e-3, 1.0e-3)
) -> dict[str, float]:
    """How a coupled droplet run agrees with a reference coupled run of the same case (the
    ring droplet on the axisymmetric pair against the 3D droplet on the block).

    Returns the relative errors of the 0.1 ms-averaged peak of the contact force
    (``force/applied``; ``peak_force_error``, and the shift of its time ``peak_time_shift_s``),
    of the largest depression at each of ``radii_m`` (``depression_error_r<mm>mm``, e.g.
    ``depression_error_r0.5mm``) and of the largest of its 0.1 ms moving average (the same
    with ``_averaged``: the response slower than the particle scale and the face grid's shear
    mode, docs/axisymmetric.md), and the relative L2 errors of the r = 1 mm history, raw and
    0.1 ms-averaged, as :func:`errors_against`. Times are since
    first contact; the arguments are :func:`~ancm_fenicsx.io.results.load_history`
    dictionaries (a reference may hold only ``time``, ``force/applied``, ``probes/*`` and the
    time origin).
    """
    out: dict[str, float] = {}
    peaks = [
        peak_force(time_since_contact_s(h), h["force/applied"], smoothed=True)
        for h in (history, reference)
    ]
    out["peak_force_error"] = (peaks[0][0] - peaks[1][0]) / peaks[1][0]
    out["peak_time_shift_s"] = peaks[0][1] - peaks[1][1]
    for radius in radii_m:
        for suffix, window in (("", 0.0), ("_averaged", FORCE_WINDOW_S)):
            dep, dep_ref = (_largest_depression(h, radius, window) for h in (history, reference))
            out[f"depression_error_r{radius * 1e3:g}mm{suffix}"] = (dep - dep_ref) / dep_ref
    series = [(time_since_contact_s(h), probe_series(h, 1.0e-3)) for h in (history, reference)]
    out.update(_l2_errors(*series[0], *series[1]))
    return out


def table_rows(
    groups: Sequence[dict[str, RunResult]], radius_m: float = 1.0e-3
) -> list[dict[str, Any]]:
    """Per case and model: the peak force and its time (SPH: 0.1 ms average, and raw), the
    impulse (and over m U0), the largest depression / initial and largest elevation at
    ``radius_m``, and for the ANCM models the errors against SPH (:func:`errors_against`).
    Times are since first contact."""
    rows = []
    for group in groups:
        sph = group.get("sph")
        for model in sorted(group, key=lambda m: MODEL_ORDER.index(m)):
            r = group[model]
            s, h, t0 = r.summary, r.history, r.time_origin_s
            t, u = h["time"], probe_series(h, radius_m)
            dep, t_dep = max_depression(t, u)
            ele0, t_ele0 = initial_elevation(t, u)
            i_ele = int(np.argmin(u))
            peak, t_peak = r.peak_force()
            impulse = s["impulse_applied_N_s"]
            err = errors_against(r, sph, radius_m) if (sph is not None and r is not sph) else {}
            rows.append(
                {
                    "case": r.spec.label,
                    "E_Pa": r.youngs_modulus_Pa,
                    "model": r.model.upper(),
                    "setting": run_setting(r),
                    "peak_force_N": peak,
                    "peak_force_time_ms": t_peak * 1e3,
                    "peak_force_raw_N": s["peak_applied_force_N"],
                    "impulse_N_s": impulse,
                    "impulse_per_mU0": impulse / droplet_momentum_N_s(h["attrs"]),
                    "max_depression_um": dep * 1e6,
                    "max_depression_time_ms": (t_dep - t0) * 1e3,
                    "initial_elevation_um": ele0 * 1e6,
                    "initial_elevation_time_ms": (t_ele0 - t0) * 1e3,
                    "max_elevation_um": max(-float(u[i_ele]), 0.0) * 1e6,
                    "max_elevation_time_ms": (float(t[i_ele]) - t0) * 1e3,
                    "peak_force_error_vs_sph": err.get("peak_force_error", float("nan")),
                    "l2_error_r1_vs_sph": err.get("l2_error_r1", float("nan")),
                    "complete": r.complete,
                }
            )
    return rows


def run_setting(result: RunResult, time_step: bool = True) -> str:
    """What distinguishes a run of the table beyond its case: the FE step (if ``time_step``),
    the SPH spacing in droplet radii, and the geometry-aware parts switched off."""
    case = result.spec.case
    dt = case.run.dt_s
    parts = [f"dt {dt * 1e6:g} us" if dt is not None else "dt auto"] if time_step else []
    if "sph" in MODELS[result.model].sections:
        parts.append(f"dx R0/{case.droplet.radius_m / case.sph.dx_m:.3g}")
    if "geometry_aware" in MODELS[result.model].sections:
        ga = case.geometry_aware
        parts += [f"{k.replace('_', ' ')} off" for k in ("follower", "momentum_bound") if not ga[k]]
        if ga.arrival != "wetted-mean":
            parts.append(f"arrival {ga.arrival}")
    return ", ".join(parts)


def agreement_limit(rows: list[dict[str, Any]], model: str, tol: float = 0.10) -> float | None:
    """The lowest sampled E [Pa] down to which ``model`` stays within ``tol`` of SPH in both
    the peak force and the r = 1.0 mm L2 error (every stiffer case too), or None."""
    mine = sorted(
        (r for r in rows if r["model"] == model.upper() and np.isfinite(r["l2_error_r1_vs_sph"])),
        key=lambda r: -r["E_Pa"],
    )
    limit = None
    for r in mine:
        if abs(r["peak_force_error_vs_sph"]) <= tol and r["l2_error_r1_vs_sph"] <= tol:
            limit = r["E_Pa"]
        else:
            break
    return limit


_HEAD = {
    "case": ("case", "{}"),
    "E_Pa": ("E [Pa]", "{:,.0f}"),
    "model": ("model", "{}"),
    "setting": ("setting", "{}"),
    "peak_force_N": ("peak F [N]", "{:.4f}"),
    "peak_force_time_ms": ("at [ms]", "{:.3f}"),
    "peak_force_raw_N": ("raw peak [N]", "{:.4f}"),
    "impulse_N_s": ("impulse [N s]", "{:.3e}"),
    "impulse_per_mU0": ("/ m U0", "{:.3f}"),
    "max_depression_um": ("max depr. r=1 [µm]", "{:.1f}"),
    "max_depression_time_ms": ("at [ms]", "{:.3f}"),
    "initial_elevation_um": ("init. elev. r=1 [µm]", "{:.1f}"),
    "initial_elevation_time_ms": ("at [ms]", "{:.3f}"),
    "max_elevation_um": ("max elev. r=1 [µm]", "{:.1f}"),
    "max_elevation_time_ms": ("at [ms]", "{:.3f}"),
    "peak_force_error_vs_sph": ("peak F err. vs SPH", "{:+.1%}"),
    "l2_error_r1_vs_sph": ("L2 err. r=1 vs SPH", "{:.1%}"),
    "complete": ("complete", "{}"),
}


def table_cells(rows: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """The study table's header and rounded cells (``table.md``'s, the report's)."""

    def cell(value: Any, fmt: str) -> str:
        if isinstance(value, float) and not np.isfinite(value):
            return "-"
        try:
            return fmt.format(value)
        except (ValueError, TypeError):  # a value read back from CSV as text
            return str(value)

    header = [h for h, _ in _HEAD.values()]
    return header, [[cell(row.get(k, ""), fmt) for k, (_, fmt) in _HEAD.items()] for row in rows]


def write_study_table(rows: list[dict[str, Any]], out_dir: str | Path) -> tuple[Path, Path]:
    """``table.csv`` (full precision) and ``table.md`` (rounded) in ``out_dir``."""
    out = Path(out_dir)
    csv_path, md_path = out / "table.csv", out / "table.md"
    with csv_path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(_HEAD))
        w.writeheader()
        w.writerows(rows)
    header, cells = table_cells(rows)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in cells]
    note = (
        "\nPeak force: ANCM and ANCM-GA surface force; ANCM-RW applied (table) force and SPH "
        "contact force averaged over 0.1 ms (raw peak beside it). Times since first contact. "
        "r = 1.0 mm probe: u_z > 0 is a depression; the "
        "initial elevation is the largest elevation before the first depression. Errors vs SPH: "
        "(F_peak - F_peak,SPH) / F_peak,SPH and ||u - u_SPH||_2 / ||u_SPH||_2 of the r = 1.0 mm "
        "history since contact. Setting: the FE step, the SPH particle spacing and the "
        "geometry-aware parts switched off.\n"
    )
    md_path.write_text("\n".join(lines) + "\n" + note)
    return csv_path, md_path


def limit_values(
    pairs: Sequence[tuple[RunResult, RunResult]], radius_m: float = 1.0e-3
) -> tuple[list[float], dict[str, dict[str, list[float]]]]:
    """Moduli and both metrics of each (ANCM, SPH) pair, for :func:`critical_modulus`."""
    E = [a.youngs_modulus_Pa for a, _ in pairs]
    values: dict[str, dict[str, list[float]]] = {}
    for metric in ("initial_elevation", "max_depression"):
        values[metric] = {
            "ancm": [probe_metric(a.history, metric, radius_m)[0] for a, _ in pairs],
            "sph": [probe_metric(s.history, metric, radius_m)[0] for _, s in pairs],
        }
    return E, values


#: the limit's metrics (issue "the applicability limit"): name -> label
ERROR_METRICS = {
    "initial_elevation_r1mm": "initial elevation, r = 1.0 mm",
    "max_depression_r0.5mm": "largest depression, r = 0.5 mm",
    "max_depression_r1mm": "largest depression, r = 1.0 mm",
    "peak_force": "peak force (0.1 ms average)",
    "l2_history_r1mm": "L2 of the u_z(t) history, r = 1.0 mm",
    # (not one of the metrics: the part of the L2 difference slower than 0.1 ms)
    "l2_averaged_history_r1mm": "L2 of the 0.1 ms-averaged history, r = 1.0 mm",
}


def error_values(pairs: Sequence[tuple[RunResult, RunResult]]) -> tuple[list[float], dict]:
    """Moduli and the relative error against SPH of every :data:`ERROR_METRICS` metric, for
    each (ANCM variant, SPH) pair: ``(E_Pa, {metric: [error, ...]})``; the L2 error is the
    relative L2 norm of the difference (:func:`errors_against`), the others ``(a - s) / s``."""

    def rel(a: float, s: float) -> float:
        return (a - s) / s if s else float("nan")

    E = [a.youngs_modulus_Pa for a, _ in pairs]
    out: dict[str, list[float]] = {m: [] for m in ERROR_METRICS}
    for a, s in pairs:
        err = errors_against(a, s, 1.0e-3)
        for metric, radius in (
            ("initial_elevation_r1mm", 1.0e-3),
            ("max_depression_r0.5mm", 0.5e-3),
            ("max_depression_r1mm", 1.0e-3),
        ):
            kind = metric.rsplit("_r", 1)[0]
            va, vs = (probe_metric(r.history, kind, radius)[0] for r in (a, s))
            out[metric].append(rel(va, vs))
        out["peak_force"].append(err["peak_force_error"])
        out["l2_history_r1mm"].append(err["l2_error_r1"])
        out["l2_averaged_history_r1mm"].append(err["l2_error_r1_averaged"])
    return E, out


#: the models in the order the tables and legends list them
MODEL_ORDER = tuple(MODELS)
