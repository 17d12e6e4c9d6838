"""The paper's figures and table from sweep results (rank 0, after the runs).

=================== ===========================================================================
function            figure
=================== ===========================================================================
fig_force_case1     Fig. 4: case 1 contact force, ANCM surface force, SPH force, eq. (4), the
                    empirical peak and the experiment's peak time
fig_displacement    Fig. 6: case 1 u_z at the five probe radii, SPH solid, ANCM dashed
fig_forces_by_case  Figs. 9 (SPH) and 10 (ANCM): contact force of every case with eq. (4)
fig_r1_by_case      Fig. 12: u_z at r = 1.0 mm of every case, both models, early-time inset
fig_sections        Figs. 5 and 11: von Mises or u_z on the y-z symmetry plane, SPH left,
                    ANCM right, same colour limits per row, the SPH droplet drawn over both
fig_limit           the applicability-limit metrics against E for both models, with the crossing
fig_error_limits    every ANCM variant's error against SPH against E, per metric, the 10 % line
write_table         per case and model: peak force and time, impulse, r = 1.0 mm extremes
=================== ===========================================================================

Times are since first contact: SPH runs start one dx above the face and are shifted by their
``time_origin_s``. u_z > 0 is a depression; the section plots draw height -z, the droplet above.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .limit import (
    ERROR_TOLERANCE,
    CriticalModulus,
    ErrorLimit,
    initial_elevation,
    max_depression,
    probe_metric,
    probe_series,
)
from .models import MODELS
from .plots import EXPERIMENT_PEAK_TIME_S, plot_displacements, plot_forces, pyplot, time_ms
from .results import FORCE_WINDOW_S, RunResult, droplet_momentum_N_s, moving_average

__all__ = [
    "ERROR_METRICS",
    "error_values",
    "fig_displacement",
    "fig_error_limits",
    "fig_force_case1",
    "fig_forces_by_case",
    "fig_limit",
    "fig_r1_by_case",
    "fig_sections",
    "agreement_limit",
    "droplet_momentum_N_s",
    "errors_against",
    "limit_values",
    "run_setting",
    "table_rows",
    "write_table",
]

_CASE_COLORS = ["#000000", "#1f77b4", "#2ca02c", "#ff7f0e", "#d62728", "#9467bd", "#8c564b"]
#: the paper's critical modulus (section 3.2.3) [Pa]
PAPER_CRITICAL_E_PA = 10_000.0


def _label(r: RunResult) -> str:
    extra = run_setting(r, time_step=False)  # the SPH spacing, geometry-aware parts off
    return f"{r.spec.label} (E = {r.youngs_modulus_Pa:,.0f} Pa)" + (f", {extra}" if extra else "")


def fig_force_case1(ancm: RunResult, sph: RunResult | None, path: str | Path) -> Path:
    """Fig. 4: the reference case's contact force, both models."""
    runs = {"ANCM": ancm.history}
    if sph is not None:
        runs["SPH"] = sph.history
    return plot_forces(runs, path, f"Contact force, {_label(ancm)}")


def fig_displacement(ancm: RunResult, sph: RunResult | None, path: str | Path) -> Path:
    """Fig. 6: u_z at the probe radii, SPH solid and ANCM dashed."""
    runs = {"SPH": sph.history} if sph is not None else {}
    runs["ANCM"] = ancm.history
    return plot_displacements(runs, path, f"Surface displacement, {_label(ancm)}")


def fig_forces_by_case(results: Sequence[RunResult], path: str | Path, title: str) -> Path:
    """Figs. 9/10: contact force of several cases of one model, with eq. (4)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    first = results[0].history
    ax.plot(first["time"] * 1e3, first["force/analytical"], "k:", lw=1.6, label="eq. (4)")
    for k, r in enumerate(sorted(results, key=lambda r: -r.youngs_modulus_Pa)):
        h, col = r.history, _CASE_COLORS[k % len(_CASE_COLORS)]
        t = time_ms(h)
        if MODELS[r.model].smoothed_force:
            ax.plot(t, h["force/applied"], color=col, lw=0.4, alpha=0.25)
            f = moving_average(h["time"], h["force/applied"], FORCE_WINDOW_S)
            ax.plot(t, f, color=col, lw=1.5, label=f"{_label(r)}, 0.1 ms avg")
        else:
            ax.plot(t, h["force/surface"], color=col, lw=1.5, label=_label(r))
    ax.axvline(EXPERIMENT_PEAK_TIME_S * 1e3, color="0.5", lw=0.8, ls="-.")
    ax.set_xlabel("time since impact T [ms]")
    ax.set_ylabel("contact force F [N]")
    ax.set_xlim(0, first["time"][-1] * 1e3)
    ax.set_title(title)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


def _probe(h: dict, radius_m: float) -> np.ndarray:
    return probe_series(h, radius_m)


#: the models in the order the tables and legends list them
MODEL_ORDER = tuple(MODELS)


def fig_r1_by_case(
    groups: Sequence[dict[str, RunResult]],
    path: str | Path,
    radius_m: float = 1.0e-3,
    inset_ms: float = 0.4,
) -> Path:
    """Fig. 12: u_z at ``radius_m`` for every case (one colour each) and model (SPH solid,
    ANCM dashed, geometry-aware ANCM dotted), with an inset of the start of the impact."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 4.4))
    inset = ax.inset_axes([0.58, 0.08, 0.38, 0.36])
    for k, group in enumerate(groups):
        col = _CASE_COLORS[k % len(_CASE_COLORS)]
        for model, r in group.items():
            h = r.history
            t, u = time_ms(h), _probe(h, radius_m) * 1e6
            ls = MODELS[model].line_style if model in MODELS else "-."
            ax.plot(t, u, ls, color=col, lw=1.3, label=f"{model.upper()}: {_label(r)}")
            m = t <= inset_ms
            inset.plot(t[m], u[m], ls, color=col, lw=1.0)
    for a in (ax, inset):
        a.axhline(0.0, color="0.5", lw=0.6)
    inset.set_xlim(0, inset_ms)
    inset.set_title("start of impact", fontsize=7)
    inset.tick_params(labelsize=6)
    ax.set_xlabel("time since impact T [ms]")
    ax.set_ylabel(f"$u_z$ at r = {radius_m * 1e3:.1f} mm [µm]  (positive = depression)")
    ax.set_title(
        f"Vertical displacement at r = {radius_m * 1e3:.1f} mm: SPH solid, ANCM dashed, "
        "ANCM-RW dash-dotted, ANCM-GA dotted",
        fontsize=9,
    )
    ax.legend(fontsize=5, loc="upper left", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


def _full_plane(sec: dict[str, Any], i: int) -> tuple[np.ndarray, ...]:
    """(y, z, u_y, u_z, von Mises) at output i, mirrored to y < 0 for a quarter model."""
    y, z = sec["y_m"], sec["z_m"]
    uy, uz, vm = sec["u_y"][i], sec["u_z"][i], sec["von_mises"][i]
    if y[0] >= 0.0:  # quarter model: u_y is odd in y, u_z and von Mises are even
        y = np.concatenate([-y[:0:-1], y])
        uy = np.concatenate([-uy[:, :0:-1], uy], axis=1)
        uz = np.concatenate([uz[:, :0:-1], uz], axis=1)
        vm = np.concatenate([vm[:, :0:-1], vm], axis=1)
    return y, z, uy, uz, vm


def _nearest(times: np.ndarray, t: float) -> int:
    return int(np.argmin(np.abs(np.asarray(times) - t)))


def fig_sections(
    rows: Sequence[tuple[str, RunResult | None, RunResult | None, float]],
    quantity: str,
    path: str | Path,
) -> Path:
    """Figs. 5/11: one row per (title, ANCM, SPH, time since contact [s]).

    ``quantity`` is ``"von_mises"`` (Pa) or ``"u_z"`` (m). Panels show the deformed y-z plane
    (displacements to scale); SPH left, ANCM right, the same colour limits in a row, and the
    SPH particles of a slab |x| <= 0.75 dx drawn over both.
    """
    if quantity not in ("von_mises", "u_z"):
        raise ValueError("quantity is 'von_mises' or 'u_z'")
    plt = pyplot()
    n = len(rows)
    fig, axes = plt.subplots(n, 2, figsize=(8.0, 2.3 * n + 0.4), squeeze=False)
    scale, unit = (1e-3, "kPa") if quantity == "von_mises" else (1e6, "µm")
    for row, (title, ancm, sph, t_s) in enumerate(rows):
        panels = []
        for col, r in enumerate((sph, ancm)):
            ax = axes[row, col]
            ax.set_aspect("equal")
            sec = r.section() if r is not None else None
            if sec is None or sec["time_s"].size == 0:
                ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
                panels.append(None)
                continue
            i = _nearest(sec["time_s"] - r.time_origin_s, t_s)
            y, z, uy, uz, vm = _full_plane(sec, i)
            Y, Z = np.meshgrid(y, z)
            field = (vm if quantity == "von_mises" else uz) * scale
            panels.append((ax, (Y + uy) * 1e3, -(Z + uz) * 1e3, field))
        values = [p[3] for p in panels if p is not None]
        if not values:
            continue
        lo = min(float(v.min()) for v in values) if quantity == "u_z" else 0.0
        hi = max(float(v.max()) for v in values)
        if quantity == "u_z":
            lim = max(abs(lo), abs(hi), 1e-12)
            lo, hi, cmap = -lim, lim, "RdBu_r"
        else:
            cmap = "jet"
        drops = sph.droplet() if sph is not None else []
        top = 0.3
        if drops:
            d = drops[_nearest([g["time_s"] - sph.time_origin_s for g in drops], t_s)]
            dx = float(sph.summary.get("sph_dx_m") or 0.0) or 1e-4
            m = np.abs(d["x_m"][:, 0]) <= 0.75 * dx  # a slab 1.5 dx thick about x = 0
            y_p, h_p = d["x_m"][m, 1] * 1e3, -d["x_m"][m, 2] * 1e3
            top = max(top, float(h_p.max()) + 0.1)
            for p in panels:
                if p is not None:
                    p[0].scatter(y_p, h_p, s=1.5, c="#3a7bd5", lw=0)
        mesh = None
        for col, p in enumerate(panels):
            if p is None:
                continue
            ax, X, H, F = p
            ax.grid(False)
            mesh = ax.pcolormesh(X, H, F, shading="gouraud", cmap=cmap, vmin=lo, vmax=hi)
            ax.set_xlim(X.min(), X.max())
            ax.set_ylim(H.min(), top)
            ax.set_title(f"{('SPH', 'ANCM')[col]}: {title}", fontsize=8)
            ax.tick_params(labelsize=7)
        if mesh is not None:
            name = "von Mises" if quantity == "von_mises" else "$u_z$ (+ = depression)"
            cb = fig.colorbar(mesh, ax=list(axes[row]), shrink=0.85, pad=0.02)
            cb.set_label(f"{name} [{unit}]", fontsize=7)
            cb.ax.tick_params(labelsize=6)
    for ax in axes[-1]:
        ax.set_xlabel("y [mm]", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel("height -z [mm]", fontsize=8)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def errors_against(r: RunResult, ref: RunResult, radius_m: float = 1.0e-3) -> dict[str, float]:
    """Relative peak-force error and relative L2 error of the ``radius_m`` displacement history
    of run ``r`` against the reference run (SPH), on the reference's times since contact; and
    the same L2 error of the two histories after both are averaged over 0.1 ms
    (``l2_error_r1_averaged``: the part of the difference slower than the particle scale)."""
    f, _ = r.peak_force()
    f_ref, _ = ref.peak_force()
    h, g = r.history, ref.history
    t_ref = g["time"] - ref.time_origin_s
    keep = (t_ref >= 0.0) & (t_ref <= h["time"][-1] - r.time_origin_s)
    u_ref = _probe(g, radius_m)[keep]
    u = np.interp(t_ref[keep], h["time"] - r.time_origin_s, _probe(h, radius_m))
    t_kept = t_ref[keep]
    u_avg, u_ref_avg = (moving_average(t_kept, x, FORCE_WINDOW_S) for x in (u, u_ref))

    def rel_l2(a: np.ndarray, b: np.ndarray) -> float:
        norm = float(np.sqrt(np.sum(b**2)))
        return float(np.sqrt(np.sum((a - b) ** 2))) / norm if norm else float("nan")

    return {
        "peak_force_error": (f - f_ref) / f_ref if f_ref else float("nan"),
        "l2_error_r1": rel_l2(u, u_ref),
        "l2_error_r1_averaged": rel_l2(u_avg, u_ref_avg),
    }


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
            t, u = h["time"], _probe(h, radius_m)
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


def write_table(rows: list[dict[str, Any]], out_dir: str | Path) -> tuple[Path, Path]:
    """``table.csv`` (full precision) and ``table.md`` (rounded) in ``out_dir``."""
    out = Path(out_dir)
    csv_path, md_path = out / "table.csv", out / "table.md"
    with csv_path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(_HEAD))
        w.writeheader()
        w.writerows(rows)
    lines = [
        "| " + " | ".join(h for h, _ in _HEAD.values()) + " |",
        "|" + "|".join("---" for _ in _HEAD) + "|",
    ]
    for row in rows:
        cells = [
            "-" if isinstance(row[k], float) and not np.isfinite(row[k]) else fmt.format(row[k])
            for k, (_, fmt) in _HEAD.items()
        ]
        lines.append("| " + " | ".join(cells) + " |")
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


def fig_limit(
    E_Pa: Sequence[float],
    values: dict[str, dict[str, Sequence[float]]],
    critical: dict[str, CriticalModulus | str],
    path: str | Path,
    variant: str = "ancm",
) -> Path:
    """Each limit metric against E for both models, with the crossing (or why there is none).

    Args:
        E_Pa: the moduli.
        values: ``{metric: {"ancm": [...], "sph": [...]}}`` in metres.
        critical: ``{metric: CriticalModulus or the no-crossing message}``.
    """
    plt = pyplot()
    metrics = list(values)
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.0 * len(metrics), 3.8), squeeze=False)
    order = np.argsort(E_Pa)
    E = np.asarray(E_Pa, float)[order]
    for ax, metric in zip(axes[0], metrics, strict=True):
        for model, style in (("sph", "o-"), ("ancm", "s--")):
            v = np.asarray(values[metric][model], float)[order] * 1e6
            ax.plot(E, v, style, label=(variant if model == "ancm" else model).upper())
        ax.set_xscale("log")
        ax.axvline(PAPER_CRITICAL_E_PA, color="0.5", ls=":", label="paper: 10,000 Pa")
        c = critical[metric]
        if isinstance(c, CriticalModulus):
            lab = f"crossing {c.E_crit_Pa:,.0f} Pa"
            ax.axvline(c.E_crit_Pa, color="#d62728", lw=1.2, label=lab)
        else:
            ax.text(0.03, 0.95, "no crossing", transform=ax.transAxes, va="top", fontsize=8)
        ax.set_xlabel("Young's modulus E [Pa]")
        ax.set_ylabel(f"{metric.replace('_', ' ')} at r = 1.0 mm [µm]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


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


def fig_error_limits(
    limits: dict[str, dict[str, ErrorLimit]], path: str | Path, tol: float = ERROR_TOLERANCE
) -> Path:
    """``|error|`` against E (log axes) of every variant, one panel per metric, with the
    tolerance line and each variant's limit (:func:`~ancm_fenicsx.limit.error_limit`).

    Args:
        limits: ``{variant: {metric: ErrorLimit}}``.
    """
    plt = pyplot()
    metrics = [m for m in ERROR_METRICS if any(m in v for v in limits.values())]
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.6 * len(metrics), 3.6), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        for k, (variant, found) in enumerate(limits.items()):
            el = found.get(metric)
            if el is None:
                continue
            color = _CASE_COLORS[(k + 1) % len(_CASE_COLORS)]
            ax.plot(el.E_Pa, np.abs(el.errors) * 100, "o-", color=color, label=variant.upper())
            if el.E_limit_Pa is not None:
                ax.axvline(el.E_limit_Pa, color=color, lw=0.8, ls="--")
        ax.axhline(tol * 100, color="#d62728", lw=1.0, label=f"{tol:.0%}")
        ax.axvline(PAPER_CRITICAL_E_PA, color="0.5", ls=":", label="paper: 10,000 Pa")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Young's modulus E [Pa]")
        ax.set_ylabel("|error| against SPH [%]")
        ax.set_title(ERROR_METRICS[metric], fontsize=8)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)
