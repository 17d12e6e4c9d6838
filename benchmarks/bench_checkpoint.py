"""What a checkpoint costs on the paper's mesh: its size and the time to write it, beside the
time of one step measured in the same run.

    mpirun --allow-run-as-root -n 2 .venv/bin/python benchmarks/bench_checkpoint.py \\
        [cases/case1.toml] [--steps 40] [--model ancm]

Runs the case (full model, no field outputs) for ``--steps`` steps with a checkpoint after
every step (``[run] checkpoint_interval_s`` = 1e-9 s), then prints the checkpoint's size over
all ranks, the mean time to write one (every rank's file, fsync, manifest) and the mean time
of a step without the checkpoints (the loop time less the checkpoints').
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile

from mpi4py import MPI

from ancm_fenicsx.cli import quiet_compiler_logs
from ancm_fenicsx.config import load_case
from ancm_fenicsx.runner import run


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("case", nargs="?", default="cases/case1.toml")
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--model", default="ancm")
    args = p.parse_args(argv)
    quiet_compiler_logs()
    comm = MPI.COMM_WORLD
    overrides = [
        f"run.max_steps={args.steps}",
        "run.output_times_s=[]",
        "run.checkpoint_interval_s=1e-9",
        "run.checkpoint_keep=1",
    ]
    case = load_case(args.case, overrides)
    out = comm.bcast(tempfile.mkdtemp(prefix="bench-ckpt-") if comm.rank == 0 else None)
    try:
        s = run(case, args.model, out, comm, verbose=False)
    finally:
        comm.Barrier()
        if comm.rank == 0:
            shutil.rmtree(out, ignore_errors=True)
    if comm.rank == 0:
        n, seconds = s["checkpoints_written"], s["checkpoint_seconds"]
        step = (s["loop_wall_time_s"] - seconds) / max(s["n_steps"] + 1, 1)
        print(
            f"{case.case.name} {args.model}: {s['n_dofs']:,} dofs on {comm.size} rank(s); "
            f"checkpoint {s['checkpoint_bytes'] / 1e6:.1f} MB, {seconds / n * 1e3:.1f} ms each "
            f"(mean of {n}); step {step * 1e3:.1f} ms without them"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
