"""The whole study on the axisymmetric pair, timed: the selected resolution beside R0/24.

    mpirun --allow-run-as-root -n 2 .venv/bin/python benchmarks/bench_study.py \\
        [--studies R0_48-kernel R0_24-kernel R0_48 R0_24] [--out results/bench-study]

Runs each study file from scratch (``recompute``: every run of it, two at once on one rank
each, then its figures, table, report and ``critical.json``) and prints one row per study:
runs, coupled droplets, wall time on the ranks given, and the slowest run. ``R0_48-kernel`` is
``cases/study-axisymmetric-R0_48-kernel.toml``, the converged study (the resolution the joint
convergence selects, docs/convergence.md, with the kernel hoop term), ``R0_24-kernel`` its
twin on the paper's mesh; ``R0_48`` and ``R0_24`` are the same with the analytic hoop term
(``cases/study-axisymmetric-R0_48.toml``, ``cases/study-axisymmetric.toml``). Those asked for
are measured in the same call, one after the other (default: the two kernel studies). The 3D
study (``cases/study.toml``, 28 runs at R0/24) is not rerun: its 4.4 hours on the same 2 cores
are the figure recorded from its log (docs/performance.md), printed as such.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from mpi4py import MPI

REPO = Path(__file__).resolve().parents[1]
STUDIES = {
    "R0_48-kernel": REPO / "cases/study-axisymmetric-R0_48-kernel.toml",
    "R0_24-kernel": REPO / "cases/study-axisymmetric-kernel.toml",
    "R0_48": REPO / "cases/study-axisymmetric-R0_48.toml",
    "R0_24": REPO / "cases/study-axisymmetric.toml",
}
#: the 3D study's wall time on this machine's 2 cores, from its log (docs/performance.md)
STUDY_3D_RECORDED_S = 4.4 * 3600.0


def time_study(name: str, out: Path, comm: MPI.Comm) -> dict:
    """Run study ``name`` from scratch into ``out / name``; its row (on rank 0)."""
    from ancm_fenicsx.study.run import run_study

    comm.Barrier()
    start = time.perf_counter()
    code = run_study(
        STUDIES[name], out / name, comm, recompute=True, ranks_per_run=1, verbose=False
    )
    wall = time.perf_counter() - start
    row: dict = {"study": name, "wall_s": wall, "exit": code}
    if comm.rank == 0:
        runs = sorted((out / name).glob("*/summary.json"))
        walls = {p.parent.name: json.loads(p.read_text()).get("wall_time_s") for p in runs}
        walls = {k: v for k, v in walls.items() if v is not None}
        row.update(
            runs=len(walls),
            coupled=sum(k.endswith("-sph") for k in walls),
            slowest=max(walls.items(), key=lambda kv: kv[1]) if walls else ("-", 0.0),
        )
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--studies", nargs="+", choices=sorted(STUDIES), default=["R0_48-kernel", "R0_24-kernel"]
    )
    parser.add_argument("--out", type=Path, default=REPO / "results/bench-study")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    rows = [time_study(name, args.out, comm) for name in args.studies]
    if comm.rank == 0:
        print(f"\nthe study on {comm.size} rank(s), two runs at once, every run recomputed:")
        print("| study | runs | coupled | wall [s] | wall [min] | slowest run [s] | exit |")
        print("| --- | ---: | ---: | ---: | ---: | --- | ---: |")
        for r in rows:
            name, slow = r["slowest"]
            print(
                f"| {r['study']} | {r['runs']} | {r['coupled']} | {r['wall_s']:.0f} | "
                f"{r['wall_s'] / 60:.1f} | {name} {slow:.0f} | {r['exit']} |"
            )
        print(
            f"| 3D, R0/24 (recorded, not rerun) | 28 | 7 | {STUDY_3D_RECORDED_S:.0f} | "
            f"{STUDY_3D_RECORDED_S / 60:.0f} | - | - |"
        )
    return max(r["exit"] for r in rows)


if __name__ == "__main__":
    raise SystemExit(main())
