"""Figures, made after the runs from their outputs (rank 0; no dolfinx, no numba).

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``style``               the package's figure style
``run``                 the figures of one or more runs (``ancm plot``)
``study``               the paper's comparison figures of a study
======================= ==================================================================
"""

from ancm_fenicsx.plots import run, study, style
from ancm_fenicsx.plots.run import *  # noqa: F403
from ancm_fenicsx.plots.study import *  # noqa: F403
from ancm_fenicsx.plots.style import *  # noqa: F403

__all__ = [*run.__all__, *study.__all__, *style.__all__]
