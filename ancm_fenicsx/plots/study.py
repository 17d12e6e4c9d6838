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
=================== ===========================================================================

Times are since first contact: SPH runs start one dx above the face and are shifted by their
``time_origin_s``. u_z > 0 is a depression; the section plots draw height -z, the droplet above.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ancm_fenicsx.io.results import FORCE_WINDOW_S, RunResult, moving_average
from ancm_fenicsx.models.registry import MODELS
from ancm_fenicsx.plots.run import plot_displacements, plot_forces
from ancm_fenicsx.plots.style import EXPERIMENT_PEAK_TIME_S, pyplot, time_ms
from ancm_fenicsx.study.comparison import ERROR_METRICS, run_setting
from ancm_fenicsx.study.limit import (
    ERROR_TOLERANCE,
    CriticalModulus,
    ErrorLimit,
    probe_series,
)

__all__ = [
    "PAPER_CRITICAL_E_PA",
    "fig_displacement",
    "fig_error_limits",
    "fig_force_case1",
    "fig_forces_by_case",
    "fig_limit",
    "fig_r1_by_case",
    "fig_sections",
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


def fig_error_limits(
    limits: dict[str, dict[str, ErrorLimit]], path: str | Path, tol: float = ERROR_TOLERANCE
) -> Path:
    """``|error|`` against E (log axes) of every variant, one panel per metric, with the
    tolerance line and each variant's limit (:func:`~ancm_fenicsx.study.limit.error_limit`).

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
