"""ANCM explicit-step benchmark: case 1 on the paper's full mesh and on the quarter model.

    mpirun -n 2 .venv/bin/python benchmarks/bench_ancm.py [--steps 100] [--case cases/case1.toml]

Prints, per model: cells, dofs, set-up time, seconds per step, the estimated wall time of the
3 ms run, and the estimated memory traffic per step against a memory bandwidth measured in the
same run (a STREAM-like add on every rank at once): the step is memory-bound, so
traffic / bandwidth is its floor.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

from ancm_fenicsx.ancm import build_load, build_solver  # noqa: E402
from ancm_fenicsx.config import load_case  # noqa: E402


def measure_bandwidth(comm, n: int = 40_000_000, repeats: int = 5) -> float:
    """Aggregate bandwidth [B/s] of c = a + b on every rank at once (24 B per element)."""
    a, b, c = np.ones(n), np.ones(n), np.empty(n)
    best = math.inf
    for _ in range(repeats):
        comm.Barrier()
        t0 = time.perf_counter()
        np.add(a, b, out=c)
        comm.Barrier()
        best = min(best, time.perf_counter() - t0)
    return comm.size * 24.0 * n / best


def step_traffic_bytes(solver) -> float:
    """Estimated bytes moved per step, summed over ranks.

    CSR matvec: 8 B value + 4 B column index per non-zero, 4 B row pointer per row, the input
    vector once and the output once; ~16 passes of 8 B over the dof vectors for the update and
    the diagnostics; the bulk-viscosity kernel reads 8 dof indices, 24 gradients and a
    coefficient per cell and gathers/scatters the velocity and force.
    """
    nnz = solver.K.getInfo(PETSc.Mat.InfoType.LOCAL)["nz_used"]
    rows = solver.n_own
    local = 12.0 * nnz + 4.0 * rows + 16.0 * rows + 16 * 8.0 * rows
    if solver.bulk_viscosity > 0:
        local += solver._cell_dofs.shape[0] * (8 * 8 + 24 * 8 + 8 + 2 * 24 * 8)
    return solver.comm.allreduce(local, MPI.SUM)


def bench(case, comm, quarter: bool, steps: int) -> dict:
    t0 = time.perf_counter()
    load = build_load(case)
    solver, info = build_solver(case, comm, quarter, load)
    dt = solver.default_time_step(case.run["dt_safety"])
    solver.set_time_step(dt)
    solver.set_initial_state()
    setup = time.perf_counter() - t0
    for _ in range(5):  # warm-up (numba compilation, first touches)
        solver.step()
    comm.Barrier()
    t1 = time.perf_counter()
    for _ in range(steps):
        solver.step()
    comm.Barrier()
    per_step = (time.perf_counter() - t1) / steps
    n_run = math.ceil(case.run["end_time_s"] / dt)
    nnz = comm.allreduce(solver.K.getInfo(PETSc.Mat.InfoType.LOCAL)["nz_used"], MPI.SUM)
    return dict(
        model="quarter" if quarter else "full",
        cells=info.n_cells_global,
        dofs=solver.n_dofs_global,
        nnz=nnz,
        setup_s=setup,
        dt_s=dt,
        steps_3ms=n_run,
        per_step_s=per_step,
        run_s=per_step * n_run + setup,
        traffic_B=step_traffic_bytes(solver),
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default=str(Path(__file__).parents[1] / "cases/case1.toml"))
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--models", default="full,quarter")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    case = load_case(args.case)
    bandwidth = measure_bandwidth(comm)
    rows = [bench(case, comm, m == "quarter", args.steps) for m in args.models.split(",")]
    if comm.rank == 0:
        print(
            f"case {case['case']['name']}, {comm.size} rank(s), {args.steps} timed steps; "
            f"measured memory bandwidth {bandwidth / 1e9:.1f} GB/s (c = a + b, all ranks)"
        )
        head = (
            f"{'model':8s} {'cells':>9s} {'dofs':>10s} {'nnz':>11s} {'setup s':>8s} "
            f"{'dt us':>6s} {'steps':>6s} {'ms/step':>8s} {'3 ms run':>9s} "
            f"{'MB/step':>8s} {'floor ms':>8s} {'of floor':>8s}"
        )
        print(head)
        for r in rows:
            floor = r["traffic_B"] / bandwidth
            print(
                f"{r['model']:8s} {r['cells']:9,d} {r['dofs']:10,d} {r['nnz']:11,.0f} "
                f"{r['setup_s']:8.1f} {r['dt_s'] * 1e6:6.3f} {r['steps_3ms']:6d} "
                f"{r['per_step_s'] * 1e3:8.2f} {r['run_s']:8.0f}s {r['traffic_B'] / 1e6:8.0f} "
                f"{floor * 1e3:8.2f} {r['per_step_s'] / floor:7.2f}x"
            )
        print("paper (ABAQUS/Explicit, 16 cores, AMD Threadripper PRO 5975WX): ANCM 12 min")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
