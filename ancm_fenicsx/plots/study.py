"""The paper's figures and table from sweep results (rank 0, after the runs).

=================== ===========================================================================
function            figure
=================== ===========================================================================
fig_force_case1     Fig. 4: case 1 contact force, ANCM surface force, SPH force, eq. (4), the
                    empirical peak and the experiment's peak time
fig_displacement    Fig. 6: case 1 u_z at the five probe radii, SPH solid, ANCM dashed
fig_forces_by_case  Figs. 9 (SPH) and 10 (ANCM): contact force of one model, a panel per case,
                    with eq. (4)
fig_r1_by_case      Fig. 12: u_z at r = 1.0 mm, a row per case (every model in it), the whole
                    history left and its first 0.4 ms right
fig_sections        Figs. 5 and 11: von Mises or u_z on the y-z symmetry plane, SPH left,
                    ANCM right, same colour limits per row, the SPH droplet drawn over both
fig_limit           the applicability-limit metrics against E for both models, with the crossing
fig_error_limits    every ANCM variant's error against SPH against E, a panel per metric, the
                    10 % line, the paper's 10,000 Pa, each variant's crossing of 10 %
=================== ===========================================================================

Every figure is drawn in :mod:`ancm_fenicsx.plots.style` (a colour per model, a line style per
variant, units in every axis label, one legend below the panels). Times are since first
contact: SPH runs start one dx above the face and are shifted by their
``time_origin_s``. u_z > 0 is a depression; the section plots draw height -z, the droplet above.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ancm_fenicsx.io.results import FORCE_WINDOW_S, RunResult, moving_average
from ancm_fenicsx.models.registry import MODELS
from ancm_fenicsx.plots import style as S
from ancm_fenicsx.plots.run import plot_displacements, plot_forces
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


def _case_title(r: RunResult) -> str:
    return f"E = {r.youngs_modulus_Pa:,.0f} Pa ({r.spec.label})"


def _force_curves(ax, r: RunResult) -> None:
    """A run's force: the 0.1 ms average over the raw force (SPH, ANCM-RW), else the surface
    force; in the model's colour and line style."""
    h, style, name = r.history, S.model_style(r.model), r.model.upper()
    t = S.time_ms(h)
    if MODELS[r.model].smoothed_force:
        ax.plot(
            t, h["force/applied"], color=style["color"], lw=0.4, alpha=0.3, label=f"{name}: raw"
        )
        f = moving_average(h["time"], h["force/applied"], FORCE_WINDOW_S)
        ax.plot(t, f, **style, label=f"{name}: 0.1 ms average")
    else:
        ax.plot(t, h["force/surface"], **style, label=f"{name}: surface force")


def fig_forces_by_case(results: Sequence[RunResult], path: str | Path, title: str) -> Path:
    """Figs. 9/10: one model's contact force, one panel per case (stiffest first, shared axes),
    with eq. (4) and the experiment's peak time in each."""
    runs = sorted(results, key=lambda r: -r.youngs_modulus_Pa)
    fig, axes = S.panels(len(runs), min(len(runs), 3), legend_rows=1)
    for ax, r in zip(axes, runs, strict=True):
        h = r.history
        ax.plot(h["time"] * 1e3, h["force/analytical"], **S.REFERENCE["eq4"], label="eq. (4)")
        _force_curves(ax, r)
        ax.axvline(
            S.EXPERIMENT_PEAK_TIME_S * 1e3,
            **S.REFERENCE["experiment"],
            label="experiment's peak, 0.45 ms",
        )
        ax.set_title(_case_title(r))
    axes[0].set_xlim(0, max(float(r.history["time"][-1]) for r in runs) * 1e3)
    S.label_axes(axes, S.LABELS["time"], S.LABELS["force"])
    setting = run_setting(runs[0], time_step=False)
    fig.suptitle(title + (f" ({setting})" if setting else ""))
    S.figure_legend(fig, *S.unique_handles(axes))
    return S.save(fig, path)


def _probe(h: dict, radius_m: float) -> np.ndarray:
    return probe_series(h, radius_m)


def _models_in(groups: Sequence[dict[str, RunResult]]) -> list[str]:
    present = {m for g in groups for m in g}
    return [m for m in MODELS if m in present] + sorted(present - set(MODELS))


def fig_r1_by_case(
    groups: Sequence[dict[str, RunResult]],
    path: str | Path,
    radius_m: float = 1.0e-3,
    early_ms: float = 0.4,
) -> Path:
    """Fig. 12: u_z at ``radius_m``, one row per case (stiffest first): left the whole history
    of every model (the row's own u_z scale), right its first ``early_ms`` (one u_z scale for
    the column); models in their colours and line styles, one legend below."""
    rows = sorted(groups, key=lambda g: -next(iter(g.values())).youngs_modulus_Pa)
    plt = S.pyplot()
    fig, grid = plt.subplots(
        len(rows),
        2,
        figsize=(S.PAGE_WIDTH_IN, 1.45 * len(rows) + 0.9),
        squeeze=False,
        sharex="col",
        layout="constrained",
        gridspec_kw={"width_ratios": (2.2, 1.0)},
    )
    for ax in grid[1:, 1]:
        ax.sharey(grid[0, 1])
    models = _models_in(rows)
    for (full, early), group in zip(grid, rows, strict=True):
        for model in models:
            if model not in group:
                continue
            r = group[model]
            t, u = S.time_ms(r.history), _probe(r.history, radius_m) * 1e6
            setting = run_setting(r, time_step=False)
            label = model.upper() + (f" ({setting})" if setting else "")
            full.plot(t, u, **S.model_style(model), label=label)
            m = t <= early_ms
            early.plot(t[m], u[m], **S.model_style(model))
        for ax in (full, early):
            ax.axhline(0.0, **S.REFERENCE["zero"])
        full.set_title(_case_title(next(iter(group.values()))), loc="left")
        full.set_ylabel("$u_z$ [µm]")
        early.set_xlim(0, early_ms)
    for ax in grid[:-1].ravel():
        ax.tick_params(labelbottom=False)
    grid[0, 1].set_title(f"first {early_ms:g} ms")
    grid[-1, 0].set_xlabel(S.LABELS["time"])
    grid[-1, 1].set_xlabel(S.LABELS["time"])
    fig.suptitle(f"Vertical displacement $u_z$ at r = {radius_m * 1e3:.1f} mm (+ = depression)")
    S.figure_legend(fig, *S.unique_handles(grid[:, 0]), ncol=2)
    return S.save(fig, path)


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
    plt = S.pyplot()
    n = len(rows)
    fig, axes = plt.subplots(
        n, 2, figsize=(S.PAGE_WIDTH_IN, 2.1 * n + 0.3), squeeze=False, layout="constrained"
    )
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
            ax.set_title(f"{('SPH', 'ANCM')[col]}: {title}")
        if mesh is not None:
            name = "von Mises" if quantity == "von_mises" else "$u_z$ (+ = depression)"
            cb = fig.colorbar(mesh, ax=list(axes[row]), shrink=0.85, pad=0.02)
            cb.set_label(f"{name} [{unit}]")
    for ax in axes[-1]:
        ax.set_xlabel(S.LABELS["y"])
    for ax in axes[:, 0]:
        ax.set_ylabel(S.LABELS["height"])
    return S.save(fig, path)


def fig_limit(
    E_Pa: Sequence[float],
    values: dict[str, dict[str, Sequence[float]]],
    critical: dict[str, CriticalModulus | str],
    path: str | Path,
    variant: str = "ancm",
) -> Path:
    """Each limit metric against E for SPH and one ANCM variant (a panel per metric), with the
    crossing (or why there is none) and the paper's 10,000 Pa.

    Args:
        E_Pa: the moduli.
        values: ``{metric: {"ancm": [...], "sph": [...]}}`` in metres.
        critical: ``{metric: CriticalModulus or the no-crossing message}``.
        variant: the ANCM variant whose values ``values[metric]["ancm"]`` are.
    """
    metrics = list(values)
    fig, axes = S.panels(len(metrics), len(metrics), sharey=False, height_in=2.6, legend_rows=1)
    order = np.argsort(E_Pa)
    E = np.asarray(E_Pa, float)[order]
    for ax, metric in zip(axes, metrics, strict=True):
        for key, model, marker in (("sph", "sph", "o"), ("ancm", variant, "s")):
            v = np.asarray(values[metric][key], float)[order] * 1e6
            ax.plot(E, v, marker=marker, ms=4, **S.model_style(model), label=model.upper())
        ax.set_xscale("log")
        ax.axvline(PAPER_CRITICAL_E_PA, **S.REFERENCE["paper"], label="paper: E = 10,000 Pa")
        c = critical[metric]
        if isinstance(c, CriticalModulus):
            ax.axvline(
                c.E_crit_Pa,
                color=S.model_color(variant),
                lw=1.0,
                ls="--",
                label="crossing of the two models",
            )
            ax.set_title(f"{metric.replace('_', ' ')}: crossing at {c.E_crit_Pa:,.0f} Pa")
        else:
            ax.set_title(f"{metric.replace('_', ' ')}: no crossing")
        ax.set_ylabel(f"{metric.replace('_', ' ')}, r = 1.0 mm [µm]")
        ax.set_xlabel(S.LABELS["E"])
    fig.suptitle(f"The paper's criterion: {variant.upper()} against SPH")
    S.figure_legend(fig, *S.unique_handles(axes))
    return S.save(fig, path)


_SHORT_STATUS = {
    "within at every modulus": "within 10 % at every E",
    "beyond at every modulus": "beyond 10 % at every E",
}


def _limit_title(metric: str, found: dict[str, ErrorLimit]) -> str:
    crossing = [f"{v.upper()} {el.E_limit_Pa:,.0f} Pa" for v, el in found.items() if el.E_limit_Pa]
    second = "10 % at " + ", ".join(crossing) if crossing else "no variant crosses 10 %"
    return f"{ERROR_METRICS.get(metric, metric)}\n{second}"


def _percent_log_axis(ax) -> None:
    """A log y axis in %, ticks at 1, 2, 5 x 10^k written as plain numbers."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def fig_error_limits(
    limits: dict[str, dict[str, ErrorLimit]],
    path: str | Path,
    tol: float = ERROR_TOLERANCE,
    error_bars: dict[str, dict[str, Sequence[float]]] | None = None,
) -> Path:
    """``|error|`` against E (log axes) of every ANCM variant against SPH: one panel per
    metric (shared axes), the ``tol`` line, the paper's 10,000 Pa, and each variant's critical
    modulus (where its error passes ``tol``: a dashed line and a diamond on the tolerance line,
    its value in the panel's title).

    Args:
        limits: ``{variant: {metric: ErrorLimit}}``.
        tol: the tolerance (a fraction).
        error_bars: ``{variant: {metric: [u, ...]}}``, the uncertainty of each error (a
            fraction, one per modulus of the ErrorLimit), drawn as error bars where given.
    """
    metrics = [m for m in ERROR_METRICS if any(m in v for v in limits.values())]
    metrics += sorted({m for v in limits.values() for m in v} - set(metrics))
    fig, axes = S.panels(len(metrics), 2, height_in=2.0, legend_rows=2)
    bars = error_bars or {}
    lowest = np.inf
    for ax, metric in zip(axes, metrics, strict=True):
        found = {v: f[metric] for v, f in limits.items() if metric in f}
        for variant, el in found.items():
            style = S.model_style(variant)
            err = np.abs(np.asarray(el.errors, float)) * 100
            err = np.where(err > 0, err, np.nan)  # (log axis)
            yerr = bars.get(variant, {}).get(metric)
            if yerr is not None:  # a log axis: the lower bar stops short of zero
                up = np.asarray(yerr, float) * 100
                yerr = np.vstack([np.minimum(up, 0.999 * np.nan_to_num(err)), up])
            lowest = min(lowest, np.nanmin(err, initial=np.inf))
            ax.errorbar(
                el.E_Pa,
                err,
                yerr=yerr,
                marker="o",
                ms=3.5,
                capsize=2,
                **style,
                label=variant.upper(),
            )
            if el.E_limit_Pa is not None:
                ax.axvline(el.E_limit_Pa, color=style["color"], lw=0.9, ls="--")
                ax.plot(
                    [el.E_limit_Pa],
                    [tol * 100],
                    "D",
                    color=style["color"],
                    ms=5,
                )
        ax.axhline(tol * 100, **S.REFERENCE["tolerance"], label=f"tolerance {tol:.0%}")
        ax.axvline(PAPER_CRITICAL_E_PA, **S.REFERENCE["paper"], label="paper: E = 10,000 Pa")
        ax.set_xscale("log")
        _percent_log_axis(ax)
        ax.set_title(_limit_title(metric, found))
    if np.isfinite(lowest):  # shared y: every sample in view, not only the bars' ends
        axes[0].set_ylim(bottom=0.5 * lowest)
    S.label_axes(axes, S.LABELS["E"], S.LABELS["error"])
    fig.suptitle("Error of each ANCM variant against SPH, per metric")
    handles, labels = S.unique_handles(axes)
    if any(el.E_limit_Pa is not None for f in limits.values() for el in f.values()):
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color="0.3", ls="--", lw=0.9, marker="D", ms=5))
        labels.append("a variant's critical modulus (its colour)")
    S.figure_legend(fig, handles, labels, ncol=3)
    return S.save(fig, path)
