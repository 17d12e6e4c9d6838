"""The package's figure style, in one place: every figure function of ``plots`` draws with it.

* sizes: :data:`PAGE_WIDTH_IN` (a figure spans a page), :data:`PANEL_HEIGHT_IN` per row of
  small multiples, :data:`DPI`; fonts: :data:`FONT_PT` (labels), :data:`SMALL_PT` (ticks,
  legends, panel titles);
* one colour per model (:data:`MODEL_COLORS`, the same in every figure), one line style per
  variant (:func:`model_style`: SPH solid, ANCM dashed, ANCM-RW dash-dotted, ANCM-GA dotted,
  from the registry), the references in black/grey (:data:`REFERENCE`);
* axis labels with their units (:data:`LABELS`);
* :func:`panels` (a grid of small multiples with shared axes and constrained layout),
  :func:`figure_legend` (one legend for the figure, outside the data), :func:`save`.

Times are since first contact (:func:`time_ms`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ancm_fenicsx.io.results import time_since_contact_s

__all__ = [
    "DPI",
    "EXPERIMENT_PEAK_TIME_S",
    "FONT_PT",
    "LABELS",
    "MODEL_COLORS",
    "PAGE_WIDTH_IN",
    "PANEL_HEIGHT_IN",
    "REFERENCE",
    "SEQUENCE_COLORS",
    "SMALL_PT",
    "figure_legend",
    "label_axes",
    "model_color",
    "model_style",
    "panels",
    "pyplot",
    "save",
    "time_ms",
    "unique_handles",
]


#: The experiment's peak-force time (paper Fig. 4 caption) [s].
EXPERIMENT_PEAK_TIME_S = 0.45e-3

#: a figure's width [in]: one page column of a report
PAGE_WIDTH_IN = 7.5
#: the height of one row of small multiples [in]
PANEL_HEIGHT_IN = 1.9
#: the resolution of every PNG
DPI = 150
#: axis labels and figure titles [pt]
FONT_PT = 9.0
#: tick labels, legends, panel titles [pt]
SMALL_PT = 7.5

#: one colour per model, the same in every figure (the Okabe-Ito palette: colour-blind safe)
MODEL_COLORS = {
    "sph": "#000000",
    "ancm": "#0072B2",
    "ancm-rw": "#D55E00",
    "ancm-ga": "#009E73",
}
_SPARE_COLORS = ("#CC79A7", "#E69F00", "#56B4E9", "#F0E442")

#: colours of a sequence that is not models (probe radii, moduli): ordered, distinct
SEQUENCE_COLORS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d")

#: the reference curves and lines: eq. (4), the empirical peak, the paper's values
REFERENCE = {
    "eq4": {"color": "#000000", "ls": ":", "lw": 1.3},
    "empirical": {"color": "0.45", "ls": "--", "lw": 0.9},
    "experiment": {"color": "0.45", "ls": "-.", "lw": 0.9},
    "paper": {"color": "0.35", "ls": ":", "lw": 1.1},
    "tolerance": {"color": "#CC0000", "ls": "-", "lw": 1.0},
    "zero": {"color": "0.6", "ls": "-", "lw": 0.6},
}

#: axis labels, each with its unit
LABELS = {
    "time": "time since impact T [ms]",
    "force": "contact force F [N]",
    "uz": "$u_z$ [µm] (+ = depression)",
    "E": "Young's modulus E [Pa]",
    "error": "|error| against SPH [%]",
    "r_nondim": "radius r / $R_0$ [-]",
    "t_nondim": "time t $U_0$ / $R_0$ [-]",
    "p_nondim": "pressure p / ($\\rho U_0^2$) [-]",
    "f_nondim": "force F / ($\\rho U_0^2 R_0^2$) [-]",
    "y": "y [mm]",
    "height": "height -z [mm]",
}


def model_color(model: str) -> str:
    """The model's colour in every figure (a registered model without one: a spare colour)."""
    if model in MODEL_COLORS:
        return MODEL_COLORS[model]
    from ancm_fenicsx.models.registry import MODELS

    names = [m for m in MODELS if m not in MODEL_COLORS]
    k = names.index(model) if model in names else len(names)
    return _SPARE_COLORS[k % len(_SPARE_COLORS)]


def model_style(model: str) -> dict[str, Any]:
    """``plot`` keywords of a model's curves: its colour and its variant's line style."""
    from ancm_fenicsx.models.registry import MODELS

    ls = MODELS[model].line_style if model in MODELS else "-"
    return {"color": model_color(model), "ls": ls, "lw": 1.3}


def pyplot():
    """matplotlib's pyplot on the Agg backend, in the package's style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "font.size": FONT_PT,
            "axes.titlesize": SMALL_PT + 0.5,
            "axes.labelsize": FONT_PT,
            "xtick.labelsize": SMALL_PT,
            "ytick.labelsize": SMALL_PT,
            "legend.fontsize": SMALL_PT,
            "figure.titlesize": FONT_PT + 1,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "figure.dpi": DPI,
            "savefig.dpi": DPI,
            "axes.formatter.use_mathtext": True,
        }
    )
    return plt


def panels(
    n: int,
    ncols: int,
    *,
    sharex: bool | str = True,
    sharey: bool | str = True,
    height_in: float = PANEL_HEIGHT_IN,
    width_in: float = PAGE_WIDTH_IN,
    legend_rows: int = 0,
):
    """A figure of ``n`` small multiples on ``ncols`` columns (constrained layout), the unused
    slots of the last row removed.

    Args:
        legend_rows: rows of a figure legend below the panels (the figure grows to hold them).

    Returns:
        ``(fig, axes)``: the figure and the ``n`` axes in reading order.
    """
    plt = pyplot()
    nrows = max(1, -(-n // ncols))
    height = nrows * height_in + 0.45 + 0.16 * legend_rows
    fig, grid = plt.subplots(
        nrows,
        ncols,
        figsize=(width_in, height),
        sharex=sharex,
        sharey=sharey,
        squeeze=False,
        layout="constrained",
    )
    flat = list(grid.ravel())
    for ax in flat[n:]:
        ax.remove()
    for ax in flat[:n]:  # a panel with no panel below it shows its time ticks
        if sharex is True and not _below(ax, flat[:n]):
            ax.tick_params(labelbottom=True)
    return fig, flat[:n]


def _below(ax, kept: list) -> bool:
    """Whether a kept panel lies below ``ax`` in its column."""
    spec = ax.get_subplotspec()
    return any(
        b.get_subplotspec().colspan.start == spec.colspan.start
        and b.get_subplotspec().rowspan.start > spec.rowspan.start
        for b in kept
    )


def label_axes(axes: Sequence, xlabel: str, ylabel: str) -> None:
    """The x label under the lowest panel of each column, the y label left of the first."""
    for ax in axes:
        spec = ax.get_subplotspec()
        if not _below(ax, list(axes)):
            ax.set_xlabel(xlabel)
        if spec.colspan.start == 0:
            ax.set_ylabel(ylabel)


def figure_legend(fig, handles: Sequence, labels: Sequence[str], ncol: int | None = None):
    """One legend for the figure, below the panels (outside every axes' data): the legend is
    measured and the constrained layout's rectangle raised above it."""
    ncol = ncol or min(len(labels), 4)
    legend = fig.legend(
        handles,
        labels,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=ncol,
        frameon=False,
        fontsize=SMALL_PT,
    )
    height_px = legend.get_window_extent(fig.canvas.get_renderer()).height
    frac = height_px / (fig.get_figheight() * fig.dpi) + 0.01
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.set(rect=(0.0, frac, 1.0, 1.0 - frac))
    return legend


def unique_handles(axes: Sequence) -> tuple[list, list[str]]:
    """The labelled artists of several axes, each label once, in drawing order."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    return handles, labels


def save(fig, path: str | Path) -> Path:
    """Write the figure as PNG at :data:`DPI` and close it."""
    plt = pyplot()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return Path(path)


def time_ms(h: dict) -> np.ndarray:
    """A history's times since first contact [ms]."""
    return time_since_contact_s(h) * 1e3
