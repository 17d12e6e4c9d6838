"""In-plane grading: how far out may the mesh coarsen before case 1's answer changes by 1 %?

    mpirun -n 2 .venv/bin/python benchmarks/grading_study.py [--starts 3.5e-3,4.5e-3,...]
        [--ratio 1.2] [--model quarter|full] [--out results/grading]

Runs case 1 (ANCM, 3 ms, the structured operator) on the paper's uniform mesh and on meshes
whose in-plane element size stays 125 um out to |x|, |y| = start and grows by ``--ratio`` per
element beyond it, all at the uniform mesh's automatic time step, through the sweep API
(finished runs are reused). It prints, per mesh: cells,
wall time, and against the uniform mesh the largest difference of each probe's u_z history and
of the surface-force history, relative to the uniform run's largest |u_z| at that probe and its
peak force. The verdict is the smallest start at which every difference is below 1 %.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from mpi4py import MPI

from ancm_fenicsx.study.sweep import plan, sweep

ROOT = Path(__file__).resolve().parents[1]


def differences(run, ref) -> tuple[np.ndarray, float]:
    """Largest |u_z - u_z,ref| per probe / max |u_z,ref|, and the same for the surface force.

    Both runs use the same time step (the uniform mesh's automatic one), so the histories are
    compared sample by sample and the difference is the grading's alone.
    """
    uz, uz_ref = run.history["probes/uz"], ref.history["probes/uz"]
    probe = np.abs(uz - uz_ref).max(axis=0) / np.abs(uz_ref).max(axis=0)
    f, f_ref = run.history["force/surface"], ref.history["force/surface"]
    return probe, float(np.abs(f - f_ref).max() / np.abs(f_ref).max())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default=str(ROOT / "cases/case1.toml"))
    parser.add_argument("--starts", default="3.5e-3,4.5e-3,5.5e-3,6.5e-3")
    parser.add_argument("--ratio", type=float, default=1.2)
    parser.add_argument("--model", choices=("quarter", "full"), default="quarter")
    parser.add_argument("--out", default=str(ROOT / "results/grading"))
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    starts = [float(s) for s in args.starts.split(",")]
    quarter = {"run.quarter": args.model == "quarter"}
    (ref,) = sweep(plan(args.case, models=["ancm"], overrides=quarter), out=args.out, comm=comm)
    dt = ref.summary["dt_s"]  # the uniform mesh's automatic step, for every mesh
    graded_runs = plan(
        args.case,
        models=["ancm"],
        vary={"substrate.grading_start_m": starts},
        overrides={**quarter, "substrate.grading_ratio": args.ratio, "run.dt_s": dt},
    )
    graded = sweep(graded_runs, out=args.out, comm=comm)
    if comm.rank != 0:
        return 0
    radii = ref.history["probes/radius"] * 1e3
    print(
        f"case 1, ANCM, {args.model} model, grading ratio {args.ratio}, {comm.size} rank(s); "
        "differences against the uniform mesh, relative to its largest |u_z| per probe and its "
        "peak surface force"
    )
    head = f"{'grading from':>12s} {'cells':>8s} {'dt us':>6s} {'wall s':>7s} " + " ".join(
        f"{f'u_z r={r:.1f}mm':>12s}" for r in radii
    )
    print(head + f" {'F_surface':>9s}")
    print(
        f"{'uniform':>12s} {ref.summary['n_cells']:8,d} {ref.summary['dt_s'] * 1e6:6.3f} "
        f"{ref.summary['wall_time_s']:7.1f} "
        + " ".join(f"{'-':>12s}" for _ in radii)
        + f" {'-':>9s}"
    )
    ok = []
    for start, run in zip(starts, graded, strict=True):
        probe, force = differences(run, ref)
        ok.append(bool(probe.max() < 0.01 and force < 0.01))
        print(
            f"{start * 1e3:9.1f} mm {run.summary['n_cells']:8,d} "
            f"{run.summary['dt_s'] * 1e6:6.3f} {run.summary['wall_time_s']:7.1f} "
            + " ".join(f"{100 * p:11.2f}%" for p in probe)
            + f" {100 * force:8.2f}%"
        )
    # the smallest start from which on every larger start stays within 1 %
    passing = [s for i, s in enumerate(starts) if all(ok[i:])]
    if passing:
        print(f"within 1 % at every probe and in force for a grading from {passing[0] * 1e3} mm on")
    else:
        print("no graded mesh tried stays within 1 %: start the grading further out")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
