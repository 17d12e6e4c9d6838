"""Cost of the coupled axisymmetric SPH droplet, beside the 3D coupled droplet in the same run.

Every row is a fresh process (``python`` of this script with ``--child``) with one numba
thread (``NUMBA_NUM_THREADS=1``) and one MPI rank, numba's disk cache in a temporary
``NUMBA_CACHE_DIR`` that starts empty:

* ``R0/24 cold``: coupled case 1 (``cases/case1.toml --model sph``) on the axisymmetric
  substrate, the paper's 125 um face, the R0/24 ring droplet, to ``--t-end`` (the case's
  3 ms), with the empty cache: every kernel is compiled and written to the cache;
* ``R0/24 warm``: the same in the next process, which loads every kernel from the cache;
* ``R0/64 warm``: the same at R0/64 on the 31.25 um face (``sph.dx_m = 2.34375e-5``,
  ``substrate.h_top_m = 3.125e-5``), the cache warm, once per ``--threads`` count (default 1;
  the droplet's passes are numba ``prange`` loops, the FE substrate one rank); with
  ``--baseline-tree PATH`` the same rows of another checkout's packages follow (their own
  cache, filled first), the baseline measured in the same run;
* ``3D cold`` and ``3D warm``: the 3D coupled droplet (R0/24 packed droplet on the 3D
  substrate, the case as it is) over the window ``--t-end-3d`` (0.3 ms), cold then warm,
  for its cost per particle-step measured in the same run.

Prints per row the process's wall and CPU time (interpreter, imports, mesh and set-up
included), the run's wall and CPU time and its loop's wall time, the droplet's share (its
sub-cycles, timed around each FE step's exchange: wall and CPU), the FE and SPH steps, the
particles, the droplet's cost per particle-step in core-microseconds (droplet time x threads /
(particles x SPH steps), from its wall and from its CPU time: on a machine shared with other
jobs the CPU time is the cost, the wall time includes the waits for a core), and the compiled
functions loaded from the cache and compiled in the process (numba's dispatcher statistics of
the ``sph`` kernels). The FE forms come from dolfinx's own disk cache in every row.

    PYTHONPATH=. nice -n 5 python benchmarks/bench_sph_axisymmetric_coupled.py
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
#: the R0/64 ring droplet on the 31.25 um face
FINE = ["sph.dx_m=2.34375e-5", "substrate.h_top_m=3.125e-5"]
AXISYMMETRIC = ['substrate.geometry="axisymmetric"']


def _kernel_stats() -> tuple[int, int]:
    """(cache hits, compilations) of every compiled ``sph`` function in this process."""
    from numba.core.registry import CPUDispatcher

    hits = misses = 0
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher) and (obj.py_func.__module__ or "").startswith("sph"):
            stats = obj.stats
            hits += sum(stats.cache_hits.values())
            misses += sum(stats.cache_misses.values())
    return hits, misses


def _child(case_path: str, overrides: list[str]) -> None:
    """Run one row in this process; print its figures as one JSON line."""
    import numba
    from mpi4py import MPI

    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.models.sph_droplet import DropletCoupler
    from ancm_fenicsx.runner import run

    clock = [0.0, 0.0]  # the droplet's wall and CPU time
    timeline: list[tuple[float, float]] = []  # per FE step: SPH steps, the droplet's CPU time
    original = DropletCoupler._advance_droplet

    def advance(self, recv, state):
        t, c = time.perf_counter(), time.process_time()
        original(self, recv, state)
        clock[0] += time.perf_counter() - t
        clock[1] += time.process_time() - c
        timeline.append((self._row["droplet/substeps"], time.process_time() - c))

    DropletCoupler._advance_droplet = advance
    case = load_case(case_path, ["run.output_times_s=[]", *overrides])
    with tempfile.TemporaryDirectory() as out:
        t, c = time.perf_counter(), time.process_time()
        s = run(case, "sph", out, MPI.COMM_WORLD, verbose=False)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
    hits, misses = _kernel_stats()
    p0 = s["droplet_initial_momentum_kg_m_s"]
    row = {
        "threads": numba.get_num_threads(),
        "run_s": wall,
        "run_cpu_s": cpu,
        "loop_s": s["loop_wall_time_s"],
        "droplet_s": clock[0],
        "droplet_cpu_s": clock[1],
        "fe_steps": s["n_steps"],
        "sph_steps": s["sph_substeps"],
        "particles": s["sph_particles"],
        "status": s["status"],
        "peak_N": s["peak_contact_force_0p1ms_avg_N"],
        "peak_time_s": s["peak_contact_force_0p1ms_avg_time_s"],
        "impulse_mU0": s["impulse_contact_N_s"] / p0,
        "cache_hits": hits,
        "compiled": misses,
        # SPH steps and the droplet's CPU time in each sixth of the run (the FE step is fixed)
        "sixths": [np.sum(part, axis=0).tolist() for part in np.array_split(timeline, 6)],
    }
    print("RESULT " + json.dumps(row), flush=True)


def _row(
    label: str,
    args: argparse.Namespace,
    overrides: list[str],
    cache_dir: str,
    threads: int = 1,
    tree: Path = REPO,
) -> dict:
    """Run one row in a fresh process with ``threads`` numba threads and the packages of the
    checkout ``tree``; returns its figures with the process's wall time."""
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), NUMBA_CACHE_DIR=cache_dir)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(tree), env.get("PYTHONPATH")]))
    cmd = [sys.executable, __file__, "--child", "--case", args.case, "--set", *overrides]
    t, before = time.perf_counter(), _children_cpu_s()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    process_s, process_cpu_s = time.perf_counter() - t, _children_cpu_s() - before
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("RESULT ")]
    if done.returncode != 0 or not lines:
        sys.exit(f"{label}: the run failed\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}")
    row = json.loads(lines[-1][len("RESULT ") :])
    row.update(label=label, process_s=process_s, process_cpu_s=process_cpu_s)
    _print(row)
    return row


def _r64_rows(name: str, args: argparse.Namespace, axi: list[str], cache: str, tree: Path):
    """The R0/64 rows of checkout ``tree``, one per ``--threads`` count."""
    return [
        _row(name + (f", {n} threads" if n > 1 else ""), args, [*axi, *FINE], cache, n, tree)
        for n in args.threads
    ]


def _children_cpu_s() -> float:
    """CPU time (user + system) of this process's finished children (s)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _print(r: dict) -> None:
    n = r["particles"] * r["sph_steps"]
    us = r["droplet_s"] * r["threads"] / n * 1e6
    us_cpu = r["droplet_cpu_s"] / n * 1e6
    print(
        f"{r['label']:<24} {r['process_s']:>6.1f} {r['process_cpu_s']:>6.1f} {r['run_s']:>6.1f} "
        f"{r['run_cpu_s']:>6.1f} {r['loop_s']:>6.1f} {r['droplet_s']:>6.1f} "
        f"{r['droplet_cpu_s']:>6.1f} {r['fe_steps']:>7,} {r['sph_steps']:>7,} "
        f"{r['particles']:>7,} {us:>6.2f} {us_cpu:>6.2f} {r['cache_hits']:>4} {r['compiled']:>4}",
        flush=True,
    )
    steps = ", ".join(f"{n:,.0f}" for n, _ in r["sixths"])
    cpu = ", ".join(f"{c:.1f}" for _, c in r["sixths"])
    print(f"    per sixth of the run: SPH steps {steps}; droplet CPU s {cpu}", flush=True)


def main() -> None:
    """Run the rows (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", default=str(REPO / "cases/case1.toml"))
    ap.add_argument("--t-end", type=float, default=3e-3, help="axisymmetric rows' end (s)")
    ap.add_argument("--t-end-3d", type=float, default=3e-4, help="3D rows' window (s)")
    ap.add_argument("--rows", nargs="+", default=["r24", "r64", "3d"], choices=["r24", "r64", "3d"])
    ap.add_argument("--set", nargs="*", default=[], help="case overrides (with --child)")
    ap.add_argument(
        "--threads", type=int, nargs="+", default=[1], help="numba threads of the R0/64 rows"
    )
    ap.add_argument(
        "--baseline-tree", type=Path, default=None,
        help="another checkout of the package: its R0/64 rows too, after this one's",
    )  # fmt: skip
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args.case, args.set)
        return
    axi = [*AXISYMMETRIC, f"run.end_time_s={args.t_end}"]
    print("one MPI rank, each row a fresh process; one numba thread unless the row says")
    print("times in s: wall and CPU of the process, of the run, wall of the loop, wall and CPU of")
    print("the droplet; core-us per particle-step from the droplet's wall and CPU time")
    head = f"{'row':<24} {'proc':>6} {'cpu':>6} {'run':>6} {'cpu':>6} {'loop':>6} {'drop':>6}"
    head += f" {'cpu':>6} {'FE st.':>7} {'SPH st.':>7} {'N':>7} {'us':>6} {'us cpu':>6}"
    print(f"{head} {'hits':>4} {'comp':>4}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        if "r24" in args.rows:
            rows.append(_row("axisymmetric R0/24 cold", args, axi, cache))
            rows.append(_row("axisymmetric R0/24 warm", args, axi, cache))
        if "3d" in args.rows:
            window = [f"run.end_time_s={args.t_end_3d}"]
            rows.append(_row("3D R0/24 window cold", args, window, cache))
            rows.append(_row("3D R0/24 window warm", args, window, cache))
        if "r64" in args.rows:
            if "r24" not in args.rows:  # fill the cache first: the R0/64 rows are warm
                fill = [*AXISYMMETRIC, "run.end_time_s=1e-4"]
                _row("(cache fill: R0/24, 0.1 ms)", args, fill, cache)
            rows += _r64_rows("axisymmetric R0/64 warm", args, axi, cache, REPO)
            if args.baseline_tree is not None:
                base = Path(cache) / "baseline"
                fill = [*AXISYMMETRIC, "run.end_time_s=1e-4"]
                _row("(baseline cache fill)", args, fill, str(base), 1, args.baseline_tree)
                rows += _r64_rows("baseline R0/64 warm", args, axi, str(base), args.baseline_tree)
    for r in rows:
        print(
            f"{r['label']}: status {r['status']}, 0.1 ms-averaged peak {r['peak_N']:.5f} N at "
            f"{r['peak_time_s'] * 1e3:.3f} ms, impulse / (m U0) {r['impulse_mU0']:.4f}"
        )


if __name__ == "__main__":
    main()
