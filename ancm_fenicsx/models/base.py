"""What a model adds to the substrate: the :class:`Loading` interface and its base class.

A model is the substrate (:class:`~ancm_fenicsx.substrate.solver.ExplicitSolver`, the same for every
model) plus a loading: the object that, before every step, turns the substrate's state into
the nodal force of that step, and that owns everything else the model adds to a run: its stop
condition, its history series, its outputs and its summary entries. The run loop
(:func:`ancm_fenicsx.runner.run`) calls, on every rank:

==================== ======================================================================
call                 when
==================== ======================================================================
``attributes()``     once, before the loop: extra ``history.h5`` attributes
``series_units()``   once: extra history series ``{"group/name": "unit"}``
``nodal_force(st)``  every step, before it: the force [N] on the owned dofs at t_n
``record()``         every step, after it (rank 0's values are stored): the extra series
``failure()``        every step, before it: a reason to stop, or None (may be known to one
                     rank only: the step's reduction stops every rank, that rank reports)
``write_output(t)``  at each field output time
``summary(history)`` once, after the loop, on rank 0: extra ``summary.json`` entries
``close()``          once, after the loop
``checkpoint_state`` at a checkpoint: this rank's state as ``{name: array}`` (what the
                     loading carries from step to step; none for a load of t alone)
``restore_state(s)`` once, before the loop of a restarted run: continue from that state
==================== ======================================================================

and reads ``time_origin_s``, the simulated time of first contact (field outputs are taken
at the case's output times after it). :class:`BaseLoading` gives every call a neutral default,
so a new model writes only what it adds; ``docs/models.md`` shows a uniform-disk load in ten
lines. Register it in :data:`ancm_fenicsx.models.registry.MODELS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np
from mpi4py import MPI

from ancm_fenicsx.loads.base import PressureLoad
from ancm_fenicsx.substrate.face import ImpactFace
from ancm_fenicsx.substrate.solver import SubstrateState

__all__ = ["BaseLoading", "Loading", "LoadingContext"]


@dataclass(frozen=True)
class LoadingContext:
    """What a loading is built from.

    Attributes:
        case: the resolved case.
        face: the substrate's impact face.
        comm: the run's communicator.
        out: the run's output folder (exists on every rank).
        say: rank 0's print (a no-op elsewhere and in quiet runs).
        pressure: the case's ``[load]`` pressure (eqs. 2-3 or a table), checked to stay on the
            face until the run's end; a loading may ignore it (the SPH droplet does).
        symmetry_factor: 4 for the quarter model, else 1.
    """

    case: Any
    face: ImpactFace
    comm: MPI.Comm
    out: Path
    say: Callable[..., None]
    pressure: PressureLoad
    symmetry_factor: float = 1.0


@runtime_checkable
class Loading(Protocol):
    """The interface of a model's loading (see the module docstring for the call order)."""

    time_origin_s: float

    def attributes(self) -> dict[str, Any]: ...

    def series_units(self) -> dict[str, str]: ...

    def nodal_force(self, state: SubstrateState) -> np.ndarray: ...

    def record(self) -> dict[str, float]: ...

    def failure(self) -> str | None: ...

    def write_output(self, t_s: float) -> None: ...

    def summary(self, history) -> dict[str, Any]: ...

    def close(self) -> None: ...

    def checkpoint_state(self) -> dict[str, np.ndarray]: ...

    def restore_state(self, saved: dict[str, np.ndarray]) -> None: ...


class BaseLoading:
    """Neutral defaults of every :class:`Loading` call but :meth:`nodal_force`."""

    time_origin_s: float = 0.0

    def attributes(self) -> dict[str, Any]:
        return {}

    def series_units(self) -> dict[str, str]:
        return {}

    def nodal_force(self, state: SubstrateState) -> np.ndarray:
        raise NotImplementedError

    def record(self) -> dict[str, float]:
        return {}

    def failure(self) -> str | None:
        return None

    def write_output(self, t_s: float) -> None:
        pass

    def summary(self, history) -> dict[str, Any]:
        return {}

    def close(self) -> None:
        pass

    def checkpoint_state(self) -> dict[str, np.ndarray]:
        return {}

    def restore_state(self, saved: dict[str, np.ndarray]) -> None:
        pass
