"""The command line: ``ancm run``, ``study``, ``report``, ``rigid-wall-table`` and ``plot``.

    mpirun -n 2 .venv/bin/ancm run cases/case1.toml --model ancm --out results/case1-ancm
    mpirun -n 2 .venv/bin/ancm study cases/study.toml --out results/parametric
    .venv/bin/ancm rigid-wall-table cases/case1.toml --out cases/loads/rigid-wall-packed-R0_24.h5
    .venv/bin/ancm plot results/case1-ancm [results/case1-sph ...]
    .venv/bin/ancm report results/parametric

``cases/run_case.py`` is ``ancm run`` as a script; ``ancm run ... --restart`` continues a
stopped run from its newest checkpoint. Exit codes: 0 complete, 2 bad input (case or study
file, flags, time step, a checkpoint of another run, an output folder another run is writing
to), 3 interrupted or diverged (partial outputs are kept and marked incomplete; a study: some
run did not complete, the rest is still written), 4 an output or checkpoint could not be
written (the disk is full; the earlier checkpoints are kept).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
from functools import partial
from pathlib import Path

__all__ = ["UsageError", "main", "quiet_compiler_logs"]


class UsageError(ValueError):
    """A command line that does not parse (the parser's message, with the command named)."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are raised (exit 2 through :func:`main`), not exits:
    ``main([...])`` returns its exit code to a caller in the same process."""

    def error(self, message: str):
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def _positive(name: str, value: float) -> None:
    """Refuse a numeric flag that is NaN, infinite, zero or negative."""
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"{name} {value!r}: must be a finite positive number")


class _DropInfo(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING


def quiet_compiler_logs() -> None:
    """Silence the INFO lines of the form compiler's C build (setuptools logs every gcc call
    on the root logger at INFO when a form is compiled the first time); warnings stay."""
    import ffcx  # noqa: F401  (configures the root logger's handler)

    for handler in logging.getLogger().handlers:
        if not any(isinstance(f, _DropInfo) for f in handler.filters):
            handler.addFilter(_DropInfo())


def _shorthands(args: argparse.Namespace) -> list[str]:
    """``--quarter``, ``--t-end`` and ``--max-steps`` as the case overrides they stand for."""
    extra = ["run.quarter=true"] if getattr(args, "quarter", False) else []
    if getattr(args, "t_end", None) is not None:
        extra.append(f"run.end_time_s={args.t_end!r}")
    if getattr(args, "max_steps", None) is not None:
        extra.append(f"run.max_steps={args.max_steps}")
    return list(args.set) + extra


def _add_case_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quarter", action="store_true", help="= --set run.quarter=true")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="= run.end_time_s")
    p.add_argument("--max-steps", type=int, default=None, metavar="N", help="= run.max_steps")
    _add_set(p, "SECTION.KEY=VALUE", "e.g. --set substrate.youngs_modulus_Pa=2e4")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def _add_set(p: argparse.ArgumentParser, metavar: str, example: str) -> None:
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar=metavar,
        help=f"override a case parameter (repeatable), {example}",
    )


def _parser() -> argparse.ArgumentParser:
    from ancm_fenicsx.models.registry import MODELS

    parser = _Parser(prog="ancm", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run one case with one model")
    p.add_argument("case", help="TOML case file (cases/case1.toml ... case5.toml)")
    p.add_argument("--model", default="ancm", choices=list(MODELS), help="which model")
    p.add_argument("--out", default=None, help="output folder (default results/<case>-<model>)")
    p.add_argument(
        "--restart", action="store_true", help="continue from the newest checkpoint in --out"
    )
    _add_case_options(p)
    p = sub.add_parser("study", help="a study file's runs, the paper's figures, table, limit")
    p.add_argument("study", help="TOML study file (cases/study.toml)")
    p.add_argument("--out", default="results/parametric", help="the study's folder")
    p.add_argument("--ranks-per-run", type=int, default=None, metavar="N")
    p.add_argument("--recompute", action="store_true", help="rerun finished runs too")
    p.add_argument("--refine", type=int, default=0, metavar="N", help="extra moduli, case 1")
    p.add_argument("--t-end", type=float, default=None, metavar="S", help="= run.end_time_s")
    p.add_argument("--max-steps", type=int, default=None, metavar="N", help="= run.max_steps")
    _add_set(p, "[CASE:]SECTION.KEY=VALUE", "in every run or (CASE:) in the case so named")
    p.add_argument("--quiet", action="store_true")
    p = sub.add_parser("report", help="a study folder's figures, table and report, remade")
    p.add_argument("results_dir", help="the study's folder (ancm study --out)")
    p = sub.add_parser("rigid-wall-table", help="the SPH droplet's rigid-wall pressure table")
    p.add_argument("case", help="TOML case file: its droplet, [sph] dx and [run] end time")
    p.add_argument("--out", required=True, help="the HDF5 table to write")
    p.add_argument("--sample-interval", type=float, default=2e-6, metavar="S", help="[s]")
    _add_case_options(p)
    p = sub.add_parser("plot", help="figures of one or more runs of the same case")
    p.add_argument("run_dirs", nargs="+")
    p.add_argument("--out", default=None, help="folder for the PNGs (default: the first run)")
    return parser


def _run(args: argparse.Namespace, comm) -> int:
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.runner import run

    case = load_case(args.case, _shorthands(args))
    out = args.out or f"results/{case.case.name}-{args.model}"
    run(case, args.model, out, comm, verbose=not args.quiet, restart=args.restart)
    return 0


def _rigid_wall_table(args: argparse.Namespace, comm) -> int:
    from ancm_fenicsx.config import CaseError, load_case
    from ancm_fenicsx.io.checkpoint import check_output_folder
    from ancm_fenicsx.loads.rigid_wall import make_rigid_wall_table
    from ancm_fenicsx.models.sph_droplet import wait_for_root
    from ancm_fenicsx.runner import warn

    case = load_case(args.case, _shorthands(args))
    if os.path.isdir(args.out):
        raise CaseError(f"--out {args.out}: a folder; expected the HDF5 file to write")
    check_output_folder(Path(args.out).parent)
    for line in case.warnings:
        warn(line, comm)
    if comm.rank == 0:  # one droplet, on numba threads over every core; the others sleep
        from sph import use_all_cores

        use_all_cores()
        say = (lambda *a, **k: None) if args.quiet else partial(print, flush=True)  # (logs)
        path = make_rigid_wall_table(case, args.out, args.sample_interval, say=say)
        say(f"wrote {path}")
    wait_for_root(comm)
    return 0


def _check_flags(args: argparse.Namespace) -> None:
    """The flags that are not case keys, refused before anything is read (``--t-end`` and
    ``--max-steps`` are case keys: the case's checks refuse them, naming the key)."""
    if getattr(args, "sample_interval", None) is not None:
        _positive("--sample-interval", args.sample_interval)
    if getattr(args, "ranks_per_run", None) is not None and args.ranks_per_run < 1:
        raise UsageError(f"--ranks-per-run {args.ranks_per_run}: must be at least 1")
    if getattr(args, "refine", 0) < 0:
        raise UsageError(f"--refine {args.refine}: must be >= 0")


def main(argv: list[str] | None = None) -> int:
    """The ``ancm`` console script (every rank under mpirun): its exit code (0 complete, 2 bad
    input, 3 interrupted, 4 an output could not be written)."""
    # ranks waiting in MPI yield the core (the SPH droplet's threads on rank 0 use it meanwhile)
    os.environ.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")
    try:
        args = _parser().parse_args(argv)
        _check_flags(args)
    except UsageError as err:
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank == 0:
            print(f"error: {err}", file=sys.stderr, flush=True)
        return 2
    if args.command == "plot":
        from ancm_fenicsx.plots.run import main as plot_main

        return plot_main([*args.run_dirs, *(["--out", args.out] if args.out else [])])
    if args.command == "report":  # (no dolfinx, no numba, no MPI)
        from ancm_fenicsx.study.report import main as report_main

        return report_main(args.results_dir)
    from mpi4py import MPI

    from ancm_fenicsx.config import CaseError
    from ancm_fenicsx.io.checkpoint import (
        CheckpointError,
        OutputFolderError,
        OutputWriteError,
        RunLockError,
    )
    from ancm_fenicsx.runner import RunInterrupted
    from ancm_fenicsx.study.sweep import SweepError
    from ancm_fenicsx.substrate.solver import TimeStepError

    quiet_compiler_logs()
    comm = MPI.COMM_WORLD
    try:
        if args.command == "study":
            from ancm_fenicsx.study.run import run_study

            return run_study(
                args.study,
                args.out,
                comm,
                overrides=args.set,
                t_end_s=args.t_end,
                max_steps=args.max_steps,
                recompute=args.recompute,
                ranks_per_run=args.ranks_per_run,
                refine=args.refine,
                verbose=not args.quiet,
            )
        if args.command == "rigid-wall-table":
            return _rigid_wall_table(args, comm)
        return _run(args, comm)
    except (
        CaseError,
        TimeStepError,
        SweepError,
        CheckpointError,
        RunLockError,
        OutputFolderError,
    ) as err:
        if comm.rank == 0:
            print(f"error: {err}", file=sys.stderr, flush=True)
        return 2
    except RunInterrupted:
        return 3
    except OutputWriteError as err:
        if comm.rank == 0:
            print(f"error: {err.strerror}", file=sys.stderr, flush=True)
        return 4


if __name__ == "__main__":
    sys.exit(main())
