"""Case 1 with ANCM, 3 ms: the axisymmetric substrate on one core beside the 3D block.

    .venv/bin/python benchmarks/bench_axisymmetric.py [--ranks-3d 2] [--skip-3d]

Both runs are whole ``ancm run`` calls at the paper's mesh size (125 um at the face), timed
from the case file to the written summary (mesh, forms, stable step, the 3 ms loop, outputs):
the axisymmetric one in this process on one core, then the 3D block under
``mpirun -n RANKS`` (its wall time includes MPI's start-up), one after the other, so that
neither shares the machine with the other. Prints one row each: cells, dofs, steps, set-up +
loop wall time, loop time per step, peak surface force and its time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASE = REPO / "cases/case1.toml"


def axisymmetric_run(out: Path) -> tuple[float, dict]:
    """(wall [s] from the case file to the summary, summary) of the axisymmetric run."""
    from mpi4py import MPI

    start = time.perf_counter()
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.runner import run

    case = load_case(CASE, ['substrate.geometry="axisymmetric"'])
    summary = run(case, "ancm", out, MPI.COMM_SELF, verbose=False)
    return time.perf_counter() - start, summary


def block_run(out: Path, ranks: int) -> tuple[float, dict]:
    """(wall [s] of ``mpirun -n RANKS ancm run``, summary) of the 3D block."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    cmd = ["mpirun", "-n", str(ranks), sys.executable, "-m", "ancm_fenicsx.cli", "run"]
    cmd += [str(CASE), "--model", "ancm", "--out", str(out), "--quiet"]
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=REPO)
    return time.perf_counter() - start, json.loads((out / "summary.json").read_text())


def row(name: str, ranks: int, wall: float, s: dict) -> str:
    return (
        f"| {name} | {ranks} | {s['n_cells']:,} | {s['n_dofs']:,} | {s['n_steps']:,} | "
        f"{wall:.1f} | {s['loop_wall_time_s']:.1f} | {s['seconds_per_step'] * 1e3:.3f} | "
        f"{s['peak_surface_force_N']:.4f} N at {s['peak_surface_force_time_s'] * 1e3:.3f} ms |"
    )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranks-3d", type=int, default=2)
    p.add_argument("--skip-3d", action="store_true", help="the axisymmetric row only")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-axi-") as tmp:
        rows = [row("axisymmetric", 1, *axisymmetric_run(Path(tmp) / "axi"))]
        if not args.skip_3d:
            rows.append(row("3D block", args.ranks_3d, *block_run(Path(tmp) / "3d", args.ranks_3d)))
    head = "| substrate | ranks | cells | dofs | steps | wall incl. set-up [s] | loop [s] |"
    print(head + " ms/step | peak surface force |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
