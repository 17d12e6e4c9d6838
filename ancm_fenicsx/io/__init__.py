"""What a run writes and how it is read back.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``outputs``             ``history.h5``, ``summary.json``, ``fields.xdmf``
``checkpoint``          checkpoints, restarts and the lock on an output folder
``results``             reading runs back: histories, peaks, impulses, time origins
======================= ==================================================================

Imported here: the names of ``results`` (reading runs back needs neither MPI nor dolfinx:
``ancm plot`` and ``ancm report`` are serial commands); ``outputs`` and ``checkpoint``, the
run's collective writing side (MPI), are imported by their path.
"""

from ancm_fenicsx.io import results
from ancm_fenicsx.io.results import *  # noqa: F403

__all__ = [*results.__all__]
