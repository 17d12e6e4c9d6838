"""SPH convergence table: case 1 on the rigid wall and coupled to the substrate.

    mpirun -n 2 .venv/bin/python benchmarks/bench_sph.py [--dx 12,18,24] [--t-end 3e-3]
        [--models rigid,coupled] [--coupled-mesh paper|coarse] [--distribution lattice|packed]
        [--baseline-tree PATH] [--substepping straddling,aligned] [--out DIR]

For each resolution dx = R0/n it prints, as soon as it is measured, particles, SPH steps, wall
time, the cost in core-microseconds per particle per SPH step (wall time x cores / (particles x
steps); for the coupled run this includes the FE substrate), the mean Verlet-list length and
the number of list builds, the raw peak contact force and its time, the 0.1 ms-averaged peak
and its time (times since first contact), and the impulse against the momentum the droplet
lost. The rigid wall runs on rank 0 (numba threads over every core); the coupled case runs the
full model of the paper's mesh (``paper``) or a 8 x 8 x 3 mm block with 250 um elements
(``coarse``), once per ``--substepping`` rule (``[sph] substepping``), so the two rules are
timed in the same run. ``--baseline-tree`` runs the rigid-wall rows a second time, in the same
run, with the package of another checkout (e.g. ``git worktree add /tmp/before <commit>``), one
process after the other, so a speed-up is measured against its baseline on the same machine
state.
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

os.environ.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")

from mpi4py import MPI  # noqa: E402

from ancm_fenicsx.config import load_case  # noqa: E402
from ancm_fenicsx.runner import run  # noqa: E402
from sph.impact import FORCE_WINDOW_S, empirical_peak_force_N  # noqa: E402

COARSE = [
    "substrate.length_m=8e-3",
    "substrate.width_m=8e-3",
    "substrate.height_m=3e-3",
    "substrate.h_top_m=250e-6",
    "substrate.h_bottom_m=300e-6",
]


def rigid(case, n: int, t_end: float, distribution: str) -> dict:
    from sph import run_rigid_wall, use_all_cores

    d = case.droplet
    threads = use_all_cores()
    t0 = time.perf_counter()
    r = run_rigid_wall(
        d["radius_m"],
        d["speed_m_s"],
        d["density_kg_m3"],
        d["kinematic_viscosity_m2_s"],
        dx_m=d["radius_m"] / n,
        end_time_s=t_end,
        distribution=distribution,
    )
    wall = time.perf_counter() - t0
    peak_avg, t_avg = r.smoothed_peak(FORCE_WINDOW_S)
    return dict(
        history=(r.time_s.tolist(), r.force_N.tolist()),
        origin=r.impact_time_s,
        model=f"rigid {distribution}",
        n=n,
        particles=r.n_particles,
        steps=r.n_steps,
        wall_s=wall,
        cores=threads,
        lists=r.mean_list_length,
        builds=r.n_neighbour_builds,
        peak_N=r.peak_force_N,
        peak_t=r.peak_time_s,
        avg_N=peak_avg,
        avg_t=t_avg,
        impulse=r.impulse_N_s,
        lost=r.momentum_lost_kg_m_s,
    )


def rigid_baseline(tree: str, case_path: str, n: int, t_end: float) -> dict:
    """The rigid-wall row of another checkout's package (lattice droplet), in a subprocess.

    The code run there uses only what every checkout's ``sph`` has had (``run_rigid_wall`` and
    the result's ``smoothed_peak(window_s)``), this tree's window passed in as a number."""
    code = (
        "import json, os, time, sys\n"
        "os.sched_setaffinity(0, range(os.cpu_count() or 1))  # before numba sizes its pool\n"
        "from ancm_fenicsx.config import load_case\n"
        "from sph import run_rigid_wall\n"
        f"case = load_case({case_path!r}); d = case.droplet; n = {n}\n"
        "t0 = time.perf_counter()\n"
        "r = run_rigid_wall(d['radius_m'], d['speed_m_s'], d['density_kg_m3'],\n"
        f"    d['kinematic_viscosity_m2_s'], dx_m=d['radius_m'] / n, end_time_s={t_end!r})\n"
        "wall = time.perf_counter() - t0\n"
        f"a, ta = r.smoothed_peak({FORCE_WINDOW_S!r})\n"
        "print(json.dumps(dict(history=(r.time_s.tolist(), r.force_N.tolist()),\n"
        "    origin=r.impact_time_s,\n"
        "    model='rigid (baseline)', n=n, particles=r.n_particles, steps=r.n_steps,\n"
        "    wall_s=wall, cores=len(os.sched_getaffinity(0)), lists=float('nan'), builds=-1,\n"
        "    peak_N=r.peak_force_N, peak_t=r.peak_time_s, avg_N=a, avg_t=ta,\n"
        "    impulse=r.impulse_N_s, lost=r.momentum_lost_kg_m_s)))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()))
    for key in [k for k in env if k.startswith(("OMPI_", "PMIX_"))]:
        env.pop(key)  # a plain process, not a rank of this job
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def coupled(
    case_path, n: int, t_end: float, mesh: str, distribution: str, rule: str, out_dir, comm
) -> dict:
    overrides = [f"sph.distribution='{distribution}'", f"sph.substepping='{rule}'"]
    overrides += COARSE if mesh == "coarse" else []
    case = load_case(case_path, overrides + ["run.output_times_s=[]", f"run.end_time_s={t_end!r}"])
    case = case.with_overrides({"sph.dx_m": case.droplet.radius_m / n})
    if out_dir:  # kept, so that the rules' histories can be compared
        out = str(Path(out_dir) / f"coupled-{distribution}-{rule}-R0_{n}")
    else:
        out = tempfile.mkdtemp(prefix="bench-sph-") if comm.rank == 0 else None
        out = comm.bcast(out, root=0)
    t0 = time.perf_counter()
    s = run(case, "sph", out, comm, verbose=False)
    wall = time.perf_counter() - t0
    return dict(
        origin=s["time_origin_s"],
        model=f"coupled {distribution} {rule} ({mesh})",
        n=n,
        particles=s["sph_particles"],
        steps=s["sph_substeps"],
        wall_s=wall,
        cores=comm.size,
        lists=float("nan"),
        builds=-1,
        peak_N=s["peak_applied_force_N"],
        peak_t=s["peak_applied_force_time_s"],
        avg_N=s["peak_force_N"],
        avg_t=s["peak_force_time_s"],
        impulse=s["impulse_contact_N_s"],
        lost=s["droplet_momentum_lost_kg_m_s"],
    )


def save_history(folder: Path, row: dict) -> None:
    """The rigid-wall force history of one row, as HDF5 (``time_s``, ``force_N``)."""
    import h5py

    folder.mkdir(parents=True, exist_ok=True)
    name = f"{row['model'].replace(' ', '-').strip('()')}-R0_{row['n']}.h5"
    t, f = row["history"]
    with h5py.File(folder / name.replace("(", "").replace(")", ""), "w") as h:
        h["time_s"], h["force_N"] = t, f
        h["time_s"].attrs["units"] = "s"
        h["force_N"].attrs["units"] = "N"
        h.attrs.update({k: v for k, v in row.items() if isinstance(v, (int, float, str))})


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default=str(Path(__file__).parents[1] / "cases/case1.toml"))
    parser.add_argument("--dx", default="12,18,24", help="resolutions n in dx = R0/n")
    parser.add_argument("--t-end", type=float, default=3e-3)
    parser.add_argument("--models", default="rigid,coupled")
    parser.add_argument("--coupled-mesh", default="paper", choices=("paper", "coarse"))
    parser.add_argument("--distribution", default="lattice", choices=("lattice", "packed"))
    parser.add_argument("--baseline-tree", default=None, help="checkout to time rigid rows with")
    parser.add_argument(
        "--substepping",
        default="straddling",
        help="the coupled rows' [sph] substepping rules, e.g. straddling,aligned (one row each)",
    )
    parser.add_argument(
        "--out", default=None, help="folder for the rigid rows' force histories and coupled runs"
    )
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    case = load_case(args.case)
    d = case.droplet
    f_emp = empirical_peak_force_N(d["density_kg_m3"], d["speed_m_s"], d["radius_m"])
    say = print if comm.rank == 0 else (lambda *a, **k: None)
    say(
        f"case 1, to t = {args.t_end * 1e3:.2f} ms, {comm.size} rank(s); empirical peak "
        f"3.36 rho U0^2 R0^2 = {f_emp:.4f} N"
    )
    say(
        f"{'model':34s} {'dx':>6s} {'particles':>9s} {'steps':>6s} {'wall s':>7s} "
        f"{'core-us/p-step':>14s} {'list':>5s} {'builds':>6s} "
        f"{'raw peak N':>10s} {'at ms':>6s} {'0.1ms-avg N':>11s} {'at ms':>6s} "
        f"{'impulse/lost':>12s}",
        flush=True,
    )

    def show(r: dict) -> None:  # each row as soon as it is measured
        if args.out and comm.rank == 0 and "history" in r:
            save_history(Path(args.out), r)
        cost = r["wall_s"] * r["cores"] / (r["particles"] * r["steps"]) * 1e6
        say(
            f"{r['model']:34s} R0/{r['n']:<3d} {r['particles']:9,d} {r['steps']:6d} "
            f"{r['wall_s']:7.0f} {cost:14.2f} {r['lists']:5.1f} {r['builds']:6d} "
            f"{r['peak_N']:10.4f} {(r['peak_t'] - r['origin']) * 1e3:6.3f} "
            f"{r['avg_N']:11.4f} {(r['avg_t'] - r['origin']) * 1e3:6.3f} "
            f"{r['impulse'] / r['lost']:12.4f}",
            flush=True,
        )

    for n in (int(v) for v in args.dx.split(",")):
        if "rigid" in args.models:
            if args.baseline_tree:
                base = None
                if comm.rank == 0:
                    base = rigid_baseline(args.baseline_tree, args.case, n, args.t_end)
                show(comm.bcast(base, root=0))
            row = rigid(case, n, args.t_end, args.distribution) if comm.rank == 0 else None
            show(comm.bcast(row, root=0))
        for rule in args.substepping.split(",") if "coupled" in args.models else ():
            show(
                coupled(
                    args.case,
                    n,
                    args.t_end,
                    args.coupled_mesh,
                    args.distribution,
                    rule,
                    args.out,
                    comm,
                )
            )
    if comm.rank == 0:
        print("paper (ABAQUS SPH, 16 cores): 1,540 min for the coupled case 1")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
