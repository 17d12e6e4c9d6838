"""The joint convergence's outputs: JSON, a markdown table and the figure (metric against dx).

The table is :func:`ancm_fenicsx.study.joint.joint_table`'s, one entry per
``"CASE:MODEL:METRIC"`` key; errors (``..._error``) are fractions, shown in per cent.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from ancm_fenicsx.study.front import rayleigh_speed_m_s
from ancm_fenicsx.study.joint import Level

__all__ = ["criterion_markdown", "figure", "markdown", "metric_label", "write_outputs"]

_LABELS = {
    "peak_force_N": "peak force (0.1 ms avg.) [N]",
    "peak_force_time_ms": "its time [ms]",
    "max_depression_r0.5mm_um": "largest depression r = 0.5 mm [um]",
    "max_depression_r1mm_um": "largest depression r = 1 mm [um]",
    "initial_elevation_r1mm_um": "initial elevation r = 1 mm [um]",
    "depression_onset_r1mm_ms": "depression onset r = 1 mm [ms]",
    "front_speed_to_r1mm_m_s": "onset speed r = 0.5-1 mm [m/s]",
    "front_speed_from_r1mm_m_s": "onset speed r = 1-1.5 mm [m/s]",
    "elevation_width_r1mm_us": "elevation FWHM r = 1 mm [us]",
    "averaged_initial_elevation_r1mm_um": "0.1 ms-avg. initial elevation r = 1 mm [um]",
    "elevation_at_0.1ms_r1mm_um": "elevation at 0.1 ms r = 1 mm [um]",
    "initial_elevation_r1mm_error": "error: initial elevation r = 1 mm",
    "max_depression_r0.5mm_error": "error: largest depression r = 0.5 mm",
    "max_depression_r1mm_error": "error: largest depression r = 1 mm",
    "peak_force_error": "error: peak force (0.1 ms avg.)",
    "l2_history_r1mm_error": "error: L2 of u_z(t), r = 1 mm",
    "l2_averaged_history_r1mm_error": "error: L2 of 0.1 ms-avg. u_z(t), r = 1 mm",
}


def metric_label(metric: str) -> str:
    """A metric's label with its unit (errors are fractions)."""
    return _LABELS.get(metric, metric)


def _fmt(metric: str, v: float) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v:+.1%}" if metric.endswith("_error") else f"{v:.4g}"


def markdown(table: Mapping[str, dict], levels: Sequence[Level]) -> str:
    """The table: per case, model and metric, the value per level (coarsest first), p,
    extrapolated, GCI, and the verdict of :func:`~ancm_fenicsx.study.joint.verdict`."""
    coarse_first = sorted(levels, key=lambda lv: lv.radii_per_dx)
    names = " | ".join(f"R0/{lv.radii_per_dx}, {lv.h_top_m * 1e6:g} um" for lv in coarse_first)
    head = f"| case | model | metric | {names} | p | extrapolated | GCI | verdict |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for key in sorted(table, key=_sort_key):
        case, model, metric = key.split(":")
        e = table[key]
        values = " | ".join(_fmt(metric, v) for v in e["values"][::-1])  # coarsest first
        estimate = e["verdict"].startswith("p = ")  # else p, f_ext, GCI are not meaningful
        order = f"{e['order']:.2f}" if estimate else "-"
        ext = _fmt(metric, e["extrapolated"]) if estimate else "-"
        gci_s = f"{e['gci_fine']:.1%}" if estimate else "-"
        lines.append(
            f"| {case} | {model.upper()} | {metric_label(metric)} | {values} | {order} | "
            f"{ext} | {gci_s} | {e['verdict']} |"
        )
    return "\n".join(lines) + "\n"


def _sort_key(key: str) -> tuple:
    case, model, metric = key.split(":")
    order = list(_LABELS)
    models = ("sph", "ancm-rw", "ancm")
    return (
        models.index(model) if model in models else 9,
        order.index(metric) if metric in order else 99,
        case,
    )


def _panel(ax, table: Mapping[str, dict], keys: Sequence[str], cases: list[str], radius_m):
    """One metric's curves: a colour per case, the model's line style, a star at dx = 0 where
    the verdict is an estimate; returns the legend's handles by label."""
    from ancm_fenicsx.plots.style import SEQUENCE_COLORS, model_style

    handles = {}
    for key in keys:
        case, model, metric = key.split(":")
        e = table[key]
        color = SEQUENCE_COLORS[cases.index(case) % len(SEQUENCE_COLORS)]
        scale = 100.0 if metric.endswith("_error") else 1.0
        x = [dx / radius_m for dx in e["dx_m"]]
        style = {"ls": model_style(model)["ls"]} if model != "sph" else {"ls": "-"}
        (line,) = ax.plot(
            x, [v * scale for v in e["values"]], marker="o", ms=3, color=color, **style
        )
        handles[f"{case}, {model.upper()}" if model != "sph" else case] = line
        if e["verdict"].startswith("p = "):
            ax.plot([0.0], [e["extrapolated"] * scale], "*", color=color, ms=7)
    ax.set_xlim(left=-0.002)
    return handles


def figure(
    table: Mapping[str, dict], path: str | Path, radius_m: float, errors: bool = False
) -> Path:
    """Each metric against dx / R0, one panel per metric: the coupled droplet's own metrics,
    or (``errors``) the ANCM variants' errors against it (line style per variant); one colour
    per case, a star at dx = 0 for each extrapolated value of a converging sequence."""
    from ancm_fenicsx.plots.style import figure_legend, label_axes, panels, save

    groups: dict[str, list[str]] = {}
    for key in sorted(table, key=_sort_key):
        case, model, metric = key.split(":")
        if (model != "sph") == errors:
            groups.setdefault(metric, []).append(key)
    cases = sorted({k.split(":")[0] for k in table})
    fig, axes = panels(max(len(groups), 1), 3, sharex=True, sharey=False, legend_rows=2)
    handles: dict = {}
    for ax, (metric, keys) in zip(axes, groups.items(), strict=False):  # 1 axes if none
        handles.update(_panel(ax, table, keys, cases, radius_m))
        unit = " [%]" if metric.endswith("_error") else ""
        ax.set_title(metric_label(metric).replace("error: ", "") + unit, fontsize=6.5)
    label_axes(axes, "dx / R0", "")
    figure_legend(fig, list(handles.values()), list(handles), ncol=min(len(handles), 6))
    return save(fig, path)


def _criterion_row(table: Mapping[str, dict], case: str, j: int, c_r: float, lv: Level, radius):
    """One level's cells of :func:`criterion_markdown` for ``case`` (j: its index, finest 0)."""

    def v(metric: str) -> float:
        e = table.get(f"{case}:sph:{metric}")
        return e["values"][j] if e else math.nan

    d_c_um = lv.dx_m(radius) / 2 * 1e6
    speed_in, speed_out = v("front_speed_to_r1mm_m_s"), v("front_speed_from_r1mm_m_s")
    elevation, width_us = v("initial_elevation_r1mm_um"), v("elevation_width_r1mm_us")
    cells = [
        f"R0/{lv.radii_per_dx}",
        f"{d_c_um:.2f}",
        f"{lv.h_top_m * 1e6:g}",
        f"{speed_in:.2f} ({speed_in / c_r:.2f})",
        f"{speed_out:.2f} ({speed_out / c_r:.2f})",
        f"{elevation:.2f}",
        f"{elevation / d_c_um:.2f}",
        f"{width_us:.1f}",
        f"{width_us * 1e-6 * speed_out / lv.h_top_m:.2f}",
        f"{v('averaged_initial_elevation_r1mm_um'):.2f}",
        f"{v('elevation_at_0.1ms_r1mm_um'):.2f}",
    ]
    return cells


def criterion_markdown(
    table: Mapping[str, dict],
    levels: Sequence[Level],
    radius_m: float,
    substrates: Mapping[str, tuple[float, float, float]],
) -> str:
    """The paper's criterion against what sets it, per case (``substrates[case] = (E [Pa], nu,
    rho_s [kg/m^3])``) and level: the contact distance d_c = dx/2, the face's element size,
    the depression onset's speed into and out of r = 1 mm (and over the Rayleigh speed c_R),
    the initial elevation at r = 1 mm (and over d_c), its width at half height in time and in
    face elements (width x outgoing speed / h_top), its 0.1 ms average, and at 0.1 ms."""
    head = (
        "| case (c_R) | dx | d_c [um] | h_top [um] | onset speed 0.5-1 mm [m/s] (/ c_R) | "
        "1-1.5 mm (/ c_R) | init. elev. [um] | / d_c | FWHM [us] | FWHM in elements | "
        "0.1 ms-avg. elev. [um] | elev. at 0.1 ms [um] |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    order = sorted(levels, key=lambda lv: -lv.radii_per_dx)  # the table's order, finest first
    for case, (E, nu, rho) in sorted(substrates.items()):
        c_r = rayleigh_speed_m_s(E, nu, rho)
        for j, lv in sorted(enumerate(order), key=lambda p: p[1].radii_per_dx):
            entry = table.get(f"{case}:sph:initial_elevation_r1mm_um")
            if entry is None or not math.isfinite(entry["values"][j]):
                continue  # the level's coupled run of this case is missing or incomplete
            cells = _criterion_row(table, case, j, c_r, lv, radius_m)
            lines.append(f"| {case} ({c_r:.2f} m/s) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def selection_markdown(
    table: Mapping[str, dict], levels: Sequence[Level], tol: float = 0.05
) -> str:
    """The level :func:`~ancm_fenicsx.study.joint.selected_level` picks, and per converging
    metric its distance from its reference value at each level and its coarsest level within
    ``tol``; the metrics left out (not converging) listed."""
    from ancm_fenicsx.study.joint import selected_level

    names = [lv.name for lv in sorted(levels, key=lambda lv: -lv.radii_per_dx)]
    choice = selected_level(table, names, tol)
    head = " | ".join(names[::-1])
    lines = [
        f"Selected: **{choice['level'] or 'none'}** (the coarsest level at which every "
        f"converging metric is within {tol:.0%} of its reference value, relative; errors "
        f"within {tol * 100:.0f} points)",
        "",
        f"| metric | {head} | unit | coarsest within |",
        "|---|" + "---|" * len(names) + "---|---|",
    ]
    for key in sorted(choice["per_metric"], key=_sort_key):
        v = choice["per_metric"][key]
        devs = v["deviations"][::-1]
        cells = " | ".join(f"{d * 100:.1f}" + ("" if v["unit"] == "points" else " %") for d in devs)
        lines.append(f"| {key} | {cells} | {v['unit']} | {v['coarsest'] or 'none'} |")
    lines += ["", "Not converging (left out): " + ", ".join(choice["not_converging"]), ""]
    return "\n".join(lines)


def write_outputs(
    table: Mapping[str, dict],
    levels: Sequence[Level],
    radius_m: float,
    folder: str | Path,
    substrates: Mapping[str, tuple[float, float, float]] | None = None,
) -> list[Path]:
    """``convergence.json``, ``convergence.md``, ``convergence.png`` (the coupled droplet's
    metrics), ``convergence-errors.png`` (the ANCM variants' errors) and, given the cases'
    ``substrates`` (E, nu, rho_s), ``criterion.md`` (:func:`criterion_markdown`) into
    ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    doc = {
        "levels": [
            {
                "name": lv.name,
                "dx_m": lv.dx_m(radius_m),
                "h_top_m": lv.h_top_m,
                "h_bottom_m": lv.h_bottom_m,
            }
            for lv in levels
        ],
        "metrics": table,
    }
    names = ("convergence.json", "convergence.md", "convergence.png", "convergence-errors.png")
    paths = [folder / name for name in names]
    paths[0].write_text(json.dumps(doc, indent=1, allow_nan=True) + "\n")
    paths[1].write_text(markdown(table, levels))
    if substrates:
        (folder / "criterion.md").write_text(
            criterion_markdown(table, levels, radius_m, substrates)
        )
        paths.append(folder / "criterion.md")
    if len(levels) >= 3:
        (folder / "selection.md").write_text(selection_markdown(table, levels))
        paths.append(folder / "selection.md")
    figure(table, paths[2], radius_m)
    if any(key.split(":")[1] != "sph" for key in table):
        figure(table, paths[3], radius_m, errors=True)
    else:
        paths.remove(paths[3])
    return paths
