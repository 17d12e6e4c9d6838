"""How many cores the droplet's compiled loops use.

numba sizes its thread pool when it is imported, from the process's affinity mask
(``NUMBA_NUM_THREADS``): under ``mpirun``, which binds every rank to one core, that is 1, and
the coupled droplet on rank 0 then ran on one thread while the other ranks waited. The
packages therefore size the pool from the machine (``NUMBA_NUM_THREADS = os.cpu_count()``,
set in ``sph/__init__.py`` and ``ancm_fenicsx/__init__.py`` if numba is not loaded yet and the
user did not set it) and each process uses as many threads as its affinity mask allows
(:func:`default_threads`). A process that owns the droplet while the others wait calls
:func:`use_all_cores`.
"""

from __future__ import annotations

import os

import numba

__all__ = ["default_threads", "use_all_cores"]


def _allowed_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - platform without affinity
        return os.cpu_count() or 1


def default_threads() -> int:
    """Use as many threads as the cores this process may run on; returns that number."""
    n = max(1, min(_allowed_cores(), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


def use_all_cores() -> int:
    """Allow this process on every core and use a thread on each (up to the pool size).

    Returns:
        The number of threads now used by the compiled loops.
    """
    try:
        os.sched_setaffinity(0, range(os.cpu_count() or 1))
    except (AttributeError, OSError):  # pragma: no cover - platform without affinity
        pass
    return default_threads()


# every module with a parallel loop imports this one: the pool is sized once, before its first use
default_threads()
