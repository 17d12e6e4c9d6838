"""How many cores the droplet's compiled loops use.

numba sizes its thread pool when it is imported, from the process's affinity mask
(``NUMBA_NUM_THREADS``): under ``mpirun``, which binds every rank to one core, that is 1, and
the coupled droplet on rank 0 then ran on one thread while the other ranks waited. The
packages therefore size the pool from the machine (``NUMBA_NUM_THREADS = os.cpu_count()``,
set in ``sph/__init__.py`` and ``ancm_fenicsx/__init__.py`` if numba is not loaded yet and the
user did not set it) and each process uses as many threads as its affinity mask allows
(:func:`default_threads`). A process that owns the droplet while the others wait calls
:func:`use_all_cores`.

A parallel loop wakes the pool every call: with ``OMP_WAIT_POLICY=PASSIVE`` (set by importing
``sph``, :mod:`sph`) that costs 40-70 us on this machine's 2 cores, more than an element-wise
loop over a few ten thousand particles takes on one thread (``x += a v`` over 6,435 particles:
6.5 us on one thread, 45-77 us on two). :func:`sized_call` runs such a loop on one thread below
:data:`PARALLEL_MIN_ITEMS` items; an element-wise loop gives the same bits on any number of
threads.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numba

__all__ = ["PARALLEL_MIN_ITEMS", "default_threads", "sized_call", "use_all_cores"]

#: Fewest items for which :func:`sized_call` runs an element-wise loop on the pool: one and two
#: threads break even at 58k-120k particles for ``x += a v`` and at 30k-58k for the ring
#: smoothing lengths (a square root and a division each), fastest of 7 x 500 calls
#: (docs/performance.md, "Threads").
PARALLEL_MIN_ITEMS = 50_000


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


def sized_call(n_items: int, kernel: Callable[..., Any], *args: Any) -> Any:
    """``kernel(*args)`` on one thread if ``n_items < PARALLEL_MIN_ITEMS``, else on the pool.

    For element-wise compiled loops only (each item written from its own inputs), whose
    results do not depend on the number of threads.

    Args:
        n_items: The loop's length (particles).
        kernel: A compiled ``parallel=True`` function.
        *args: Its arguments.

    Returns:
        What ``kernel`` returns.
    """
    threads = numba.get_num_threads()
    if threads == 1 or n_items >= PARALLEL_MIN_ITEMS:
        return kernel(*args)
    numba.set_num_threads(1)
    try:
        return kernel(*args)
    finally:
        numba.set_num_threads(threads)


# every module with a parallel loop imports this one: the pool is sized once, before its first use
default_threads()
