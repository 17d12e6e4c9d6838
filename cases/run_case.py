"""Run one case: ``mpirun -n 2 .venv/bin/python cases/run_case.py cases/case1.toml --model ancm``.

Exit codes: 0 complete, 2 bad input (case file, flags, time step), 3 interrupted or diverged
(partial outputs are kept and marked incomplete).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# ranks waiting in MPI yield the core (the SPH droplet's threads on rank 0 use it meanwhile)
os.environ.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")

from mpi4py import MPI  # noqa: E402

from ancm_fenicsx.ancm import RunInterrupted, run_ancm  # noqa: E402
from ancm_fenicsx.config import CaseError, load_case  # noqa: E402
from ancm_fenicsx.geometry_aware import run_ancm_ga  # noqa: E402
from ancm_fenicsx.solver import TimeStepError  # noqa: E402
from ancm_fenicsx.sph_coupled import run_sph  # noqa: E402

MODELS = {"ancm": run_ancm, "sph": run_sph, "ancm-ga": run_ancm_ga}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", help="TOML case file (cases/case1.toml ... case5.toml)")
    parser.add_argument("--model", default="ancm", choices=sorted(MODELS), help="which model")
    parser.add_argument(
        "--out", default=None, help="output folder (default results/<case>-<model>)"
    )
    parser.add_argument("--quarter", action="store_true", help="quarter model on symmetry planes")
    parser.add_argument("--t-end", type=float, default=None, metavar="SECONDS")
    parser.add_argument("--max-steps", type=int, default=None, metavar="N")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a case parameter (repeatable), e.g. --set substrate.youngs_modulus_Pa=2e4",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    args = parser.parse_args(argv)
    comm = MPI.COMM_WORLD
    try:
        case = load_case(args.case, args.set)
        out = args.out or f"results/{case['case']['name']}-{args.model}"
        MODELS[args.model](
            case,
            out,
            comm,
            quarter=True if args.quarter else None,
            t_end_s=args.t_end,
            max_steps=args.max_steps,
            verbose=not args.quiet,
        )
    except (CaseError, TimeStepError) as err:
        if comm.rank == 0:
            print(f"error: {err}", file=sys.stderr, flush=True)
        return 2
    except RunInterrupted:
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
