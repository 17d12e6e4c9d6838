"""Figures, made after the runs from their outputs (rank 0; no dolfinx, no numba).

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``style``               the package's figure style (sizes, fonts, colours, labels, panels)
``layout``              the check that no two texts of a figure overlap or leave the canvas
``loads``               the paper's Fig. 2 for two loads side by side, and their forces
``run``                 the figures of one or more runs (``ancm plot``)
``study``               the paper's comparison figures of a study
======================= ==================================================================
"""

from ancm_fenicsx.plots import layout, loads, run, study, style
from ancm_fenicsx.plots.layout import *  # noqa: F403
from ancm_fenicsx.plots.loads import *  # noqa: F403
from ancm_fenicsx.plots.run import *  # noqa: F403
from ancm_fenicsx.plots.study import *  # noqa: F403
from ancm_fenicsx.plots.style import *  # noqa: F403

__all__ = [*layout.__all__, *loads.__all__, *run.__all__, *study.__all__, *style.__all__]
