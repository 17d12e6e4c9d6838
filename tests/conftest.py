"""Shared fixtures. The suite runs in serial and as ``mpirun -n 2 python -m mpi4py -m pytest``.

Two rules keep the 2-rank session from hanging on a failure (a per-test timeout,
``[tool.pytest.ini_options] timeout``, turns any hang left into a failure with a traceback):

- a check that only some ranks make (``if comm.rank == 0: assert ...``) and that a collective
  follows goes in ``with all_ranks_agree(comm):``, so every rank leaves the block with the same
  verdict and none waits in the collective for a rank that has already failed;
- a fixture that runs something collective is computed by every rank and cached by its scope,
  never by which test happened to ask for it first.

Tests marked ``serial`` (no MPI in them, or a whole-machine resource such as threads) are
deselected when the session has more than one rank: every rank would run the same thing.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from mpi4py import MPI

__all__ = ["REPO", "RankFailure", "all_ranks_agree", "check_on_all_ranks", "describe_figure"]

REPO = Path(__file__).resolve().parents[1]


class RankFailure(AssertionError):
    """Raised on the ranks whose own checks passed when another rank's failed."""


def check_on_all_ranks(comm: MPI.Comm, ok: bool, message: str = "") -> None:
    """Fail on every rank if ``ok`` is false on any rank (a collective: every rank calls it).

    Args:
        comm: The communicator of the test.
        ok: This rank's verdict.
        message: What failed, reported with the ranks that failed.
    """
    verdicts = comm.allgather((bool(ok), message))
    failed = [r for r, (good, _) in enumerate(verdicts) if not good]
    if failed:
        texts = "; ".join(f"rank {r}: {verdicts[r][1]}" for r in failed)
        raise RankFailure(f"failed on rank(s) {failed}: {texts}")


@contextmanager
def all_ranks_agree(comm: MPI.Comm) -> Iterator[None]:
    """Run a block of checks (on any subset of ranks); every rank leaves with the same verdict.

    An exception in the block is caught, the verdicts are gathered (a collective: every rank
    must reach the end of the block, so the block must not itself hold a collective), and the
    exception is re-raised on the rank that raised it while the others raise ``RankFailure``.

    Args:
        comm: The communicator of the test.
    """
    error: BaseException | None = None
    try:
        yield
    except (Exception, pytest.fail.Exception) as exc:  # every failure is gathered, re-raised
        error = exc
    message = "" if error is None else f"{type(error).__name__}: {error}"
    verdicts = comm.allgather(message if error is not None else None)
    if error is not None:
        raise error
    failed = {r: m for r, m in enumerate(verdicts) if m is not None}
    if failed:
        raise RankFailure(f"another rank failed: {failed}")


def pytest_collection_modifyitems(config, items):
    """Deselect the ``serial`` tests in a session of more than one rank."""
    if MPI.COMM_WORLD.size == 1:
        return
    serial = [item for item in items if item.get_closest_marker("serial") is not None]
    if serial:
        config.hook.pytest_deselected(items=serial)
        items[:] = [item for item in items if item.get_closest_marker("serial") is None]


def describe_figure(fig) -> list[dict]:
    """What a matplotlib figure shows, per axes (insets after their parent): title, axis labels,
    the lines and their labels, the legend's entries, the meshes and images, each line's data
    by label; and with every axes the figure's suptitle and its figure legend's entries."""
    axes = []
    suptitle = fig._suptitle.get_text() if fig._suptitle is not None else ""
    figure_legend = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    for ax in [a for parent in fig.axes for a in (parent, *parent.child_axes)]:
        labels = [ln.get_label() for ln in ax.lines if not ln.get_label().startswith("_")]
        legend = ax.get_legend()
        axes.append(
            {
                "title": ax.get_title(),
                "xlabel": ax.get_xlabel(),
                "ylabel": ax.get_ylabel(),
                "n_lines": len(ax.lines),
                "labels": labels,
                "legend": [t.get_text() for t in legend.get_texts()] if legend else [],
                "n_meshes": len(ax.collections) + len(ax.images),
                "data": {ln.get_label(): (ln.get_xdata(), ln.get_ydata()) for ln in ax.lines},
                "suptitle": suptitle,
                "figure_legend": figure_legend,
            }
        )
    return axes


@pytest.fixture
def saved_figures(monkeypatch) -> dict[str, list[dict]]:
    """File name -> ``describe_figure`` of every figure saved during the test."""
    from matplotlib.figure import Figure

    seen: dict[str, list[dict]] = {}
    real = Figure.savefig

    def recording(self, fname, *args, **kwargs):
        seen[Path(fname).name] = describe_figure(self)
        return real(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", recording)
    return seen


@pytest.fixture
def comm() -> MPI.Comm:
    return MPI.COMM_WORLD


@pytest.fixture
def shared_tmp(comm):
    """One temporary folder for all ranks (made on rank 0, its name broadcast)."""
    path = tempfile.mkdtemp(prefix="ancm-test-") if comm.rank == 0 else None
    path = Path(comm.bcast(path, root=0))
    yield path
    comm.Barrier()
    if comm.rank == 0:
        shutil.rmtree(path, ignore_errors=True)
