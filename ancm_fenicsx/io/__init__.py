"""What a run writes and how it is read back.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``outputs``             ``history.h5``, ``summary.json``, ``fields.xdmf``
``checkpoint``          checkpoints, restarts and the lock on an output folder
``results``             reading runs back: histories, peaks, impulses, time origins
======================= ==================================================================
"""

from ancm_fenicsx.io.checkpoint import (
    SPEC_IGNORED_KEYS,
    CheckpointError,
    CheckpointStore,
    OutputWriteError,
    RunLock,
    RunLockError,
    Written,
    checkpoint_spec,
    has_checkpoint,
)
from ancm_fenicsx.io.outputs import FieldOutputs, HistoryWriter, summarize, write_summary
from ancm_fenicsx.io.results import (
    FORCE_WINDOW_S,
    RunResult,
    droplet_momentum_N_s,
    empirical_peak_force_N,
    load_history,
    moving_average,
    peak_force,
    time_since_contact_s,
    trapezoid,
)

__all__ = [
    "CheckpointError",
    "CheckpointStore",
    "FORCE_WINDOW_S",
    "FieldOutputs",
    "HistoryWriter",
    "OutputWriteError",
    "RunLock",
    "RunLockError",
    "RunResult",
    "SPEC_IGNORED_KEYS",
    "Written",
    "checkpoint_spec",
    "droplet_momentum_N_s",
    "empirical_peak_force_N",
    "has_checkpoint",
    "load_history",
    "moving_average",
    "peak_force",
    "summarize",
    "time_since_contact_s",
    "trapezoid",
    "write_summary",
]
