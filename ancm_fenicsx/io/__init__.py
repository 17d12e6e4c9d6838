"""What a run writes and how it is read back.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``outputs``             ``history.h5``, ``summary.json``, ``fields.xdmf``
``checkpoint``          checkpoints, restarts and the lock on an output folder
``results``             reading runs back: histories, peaks, impulses, time origins
======================= ==================================================================
"""

from ancm_fenicsx.io import checkpoint, outputs, results
from ancm_fenicsx.io.checkpoint import *  # noqa: F403
from ancm_fenicsx.io.outputs import *  # noqa: F403
from ancm_fenicsx.io.results import *  # noqa: F403

__all__ = [*checkpoint.__all__, *outputs.__all__, *results.__all__]
