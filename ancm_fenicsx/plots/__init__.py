"""Figures, made after the runs from their outputs (rank 0; no dolfinx, no numba).

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``style``               the package"s figure style (sizes, fonts, colours, labels, panels)
``layout``              the check that no two texts of a figure overlap or leave the canvas
``loads``               the paper"s Fig. 2 for two loads side by side, and their forces
``run``                 the figures of one or more runs (``ancm plot``)
``study``               the paper"s comparison figures of a study
======================= ==================================================================
"""

from ancm_fenicsx.plots.layout import layout_problems
from ancm_fenicsx.plots.loads import fig_loads, load_maps
from ancm_fenicsx.plots.run import main, plot_displacements, plot_forces
from ancm_fenicsx.plots.study import (
    PAPER_CRITICAL_E_PA,
    fig_displacement,
    fig_error_limits,
    fig_force_case1,
    fig_forces_by_case,
    fig_limit,
    fig_r1_by_case,
    fig_sections,
)
from ancm_fenicsx.plots.style import EXPERIMENT_PEAK_TIME_S, pyplot, time_ms

__all__ = [
    "EXPERIMENT_PEAK_TIME_S",
    "PAPER_CRITICAL_E_PA",
    "fig_displacement",
    "fig_error_limits",
    "fig_force_case1",
    "fig_forces_by_case",
    "fig_limit",
    "fig_loads",
    "fig_loads",
    "fig_r1_by_case",
    "fig_sections",
    "layout_problems",
    "load_maps",
    "main",
    "plot_displacements",
    "plot_forces",
    "pyplot",
    "time_ms",
]
