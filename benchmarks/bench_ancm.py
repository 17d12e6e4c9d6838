"""ANCM explicit-step benchmark: assembled against structured operator, full and quarter model.

    mpirun -n 2 .venv/bin/python benchmarks/bench_ancm.py [--steps 100] [--case cases/case1.toml]

For each model (the paper's full mesh and the quarter model) one mesh is built (its gmsh time is
printed) and both internal-force operators run on it in the same process: the solver's set-up
time (forms, operator, stable step), seconds per step (the whole
step: load, K u, bulk viscosity, update, diagnostics, ghost exchange), their ratio, the
estimated wall time of the 3 ms run, and each one's memory traffic per step against a memory
bandwidth measured in the same run (a STREAM-like add on every rank at once): the step is
memory-bound for the assembled operator, so traffic / bandwidth is its floor.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from ancm_fenicsx.config import load_case
from ancm_fenicsx.loads.case_load import case_pressure_load
from ancm_fenicsx.models.base import LoadingContext
from ancm_fenicsx.models.face_load import FaceLoad
from ancm_fenicsx.runner import build_solver
from meshes.substrate import build_substrate_mesh

PAPER = "paper (ABAQUS/Explicit, 16 cores, AMD Threadripper PRO 5975WX): ANCM case 1, 12 min"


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
    """Estimated bytes one step moves, summed over ranks: the operator (with the bulk viscosity
    when it is on, see ``traffic_bytes``) and the one-pass update, which reads 10 and writes 2
    dof vectors of 8 B; the face load and the ghost exchanges are small beside them."""
    local = solver.op.traffic_bytes(solver.options.bulk_viscosity > 0) + 12 * 8.0 * solver.n_own
    return solver.comm.allreduce(local, MPI.SUM)


def bench(case, comm, quarter: bool, operator: str, steps: int, mesh_data, mesh_s: float) -> dict:
    case = case.with_overrides({"run.quarter": quarter, "run.operator": operator})
    comm.Barrier()
    t0 = time.perf_counter()
    load = case_pressure_load(case)
    solver, info = build_solver(case, comm, mesh_data=mesh_data)
    # plain ANCM's loading, as a run builds it (it writes nothing: no output folder is made)
    ctx = LoadingContext(
        case,
        solver.face,
        comm,
        Path(tempfile.gettempdir()),
        lambda *a, **k: None,
        load,
        solver.symmetry_factor,
    )
    loading = FaceLoad(ctx)
    dt = solver.default_time_step(case.run.dt_safety)
    solver.set_time_step(dt)
    solver.set_initial_state()
    comm.Barrier()
    setup = time.perf_counter() - t0

    def step():  # the whole step of a run: the face load at t_n, then the update
        solver.step(loading.nodal_force(solver.state))

    for _ in range(5):  # warm-up (numba compilation, first touches)
        step()
    comm.Barrier()
    t1 = time.perf_counter()
    for _ in range(steps):
        step()
    comm.Barrier()
    per_step = (time.perf_counter() - t1) / steps
    n_run = math.ceil(case.run.end_time_s / dt)
    return dict(
        model="quarter" if quarter else "full",
        operator=operator,
        cells=info.n_cells_global,
        dofs=solver.n_dofs_global,
        mesh_s=mesh_s,
        setup_s=setup,
        dt_s=dt,
        steps_3ms=n_run,
        per_step_s=per_step,
        run_s=mesh_s + setup + per_step * n_run,
        traffic_B=step_traffic_bytes(solver),
        stored_B=comm.allreduce(solver.op.stored_bytes(), MPI.SUM),
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default=str(Path(__file__).parents[1] / "cases/case1.toml"))
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--models", default="full,quarter")
    parser.add_argument("--operators", default="assembled,structured")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    case = load_case(args.case)
    bandwidth = measure_bandwidth(comm)
    rows = []
    s = case.substrate
    for model in args.models.split(","):
        comm.Barrier()
        t0 = time.perf_counter()
        mesh_data = build_substrate_mesh(
            comm, s.length_m, s.width_m, s.height_m, s.h_top_m, s.h_bottom_m, model == "quarter",
        )  # fmt: skip
        mesh_s = time.perf_counter() - t0
        for operator in args.operators.split(","):  # both operators on the same mesh
            rows.append(
                bench(case, comm, model == "quarter", operator, args.steps, mesh_data, mesh_s)
            )
    if comm.rank == 0:
        print(
            f"case {case.case.name}, {comm.size} rank(s), {args.steps} timed steps; "
            f"measured memory bandwidth {bandwidth / 1e9:.1f} GB/s (c = a + b, all ranks)"
        )
        head = (
            f"{'model':8s} {'operator':10s} {'cells':>9s} {'dofs':>10s} {'mesh s':>6s} "
            f"{'setup s':>7s} "
            f"{'dt us':>6s} {'steps':>6s} {'ms/step':>8s} {'speed-up':>8s} {'3 ms run':>9s} "
            f"{'op. MB':>7s} {'MB/step':>8s} {'floor ms':>8s} {'of floor':>8s}"
        )
        print(head)
        base = {}
        for r in rows:
            base.setdefault(r["model"], r["per_step_s"])
            floor = r["traffic_B"] / bandwidth
            print(
                f"{r['model']:8s} {r['operator']:10s} {r['cells']:9,d} {r['dofs']:10,d} "
                f"{r['mesh_s']:6.1f} {r['setup_s']:7.1f} {r['dt_s'] * 1e6:6.3f} "
                f"{r['steps_3ms']:6d} "
                f"{r['per_step_s'] * 1e3:8.2f} {base[r['model']] / r['per_step_s']:7.2f}x "
                f"{r['run_s']:8.0f}s {r['stored_B'] / 1e6:7.0f} {r['traffic_B'] / 1e6:8.0f} "
                f"{floor * 1e3:8.2f} {r['per_step_s'] / floor:7.2f}x"
            )
        print("speed-up: against the first operator listed for the same model, same run")
        print("3 ms run: mesh + set-up + steps x ms/step (the outputs' cost not included)")
        print(PAPER)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
