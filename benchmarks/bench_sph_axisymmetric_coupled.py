"""Cost of the coupled axisymmetric SPH droplet (``--model sph`` on the axisymmetric substrate).

Runs case 1 (``cases/case1.toml``: the paper's 125 um face, R0/24 unless ``--set``) with
``[substrate] geometry = "axisymmetric"`` to ``--t-end``, twice in one process: cold (the
first run: numba's compilation of the droplet's kernels, which are not cached on disk, the
droplet's relaxation, the FE forms from dolfinx's disk cache) and warm (the same run again).
Prints per run the wall time of the run and of its loop, the droplet's share (the SPH
sub-cycles, timed around each FE step's exchange on rank 0), the SPH steps, and the
droplet's cost per particle-step in core-microseconds (droplet time x threads / (particles x
SPH steps)); then the summary's figures of the warm run.

    PYTHONPATH=. NUMBA_NUM_THREADS=1 python benchmarks/bench_sph_axisymmetric_coupled.py \\
        --t-end 1.5e-3
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numba
from mpi4py import MPI

from ancm_fenicsx.config import load_case
from ancm_fenicsx.models.sph_droplet import DropletCoupler
from ancm_fenicsx.runner import run

REPO = Path(__file__).resolve().parents[1]


def _timed_droplet(clock: list[float]) -> None:
    """Accumulate the droplet's sub-cycling time (rank 0) into ``clock[0]``."""
    original = DropletCoupler._advance_droplet

    def advance(self, recv, state):
        t = time.perf_counter()
        original(self, recv, state)
        clock[0] += time.perf_counter() - t

    DropletCoupler._advance_droplet = advance


def main() -> None:
    """Run the rows (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", default=str(REPO / "cases/case1.toml"))
    ap.add_argument("--t-end", type=float, default=1.5e-3, help="[run] end_time_s (s)")
    ap.add_argument("--set", nargs="*", default=[], help="further case overrides")
    args = ap.parse_args()
    overrides = ['substrate.geometry="axisymmetric"', f"run.end_time_s={args.t_end}"]
    overrides += ["run.output_times_s=[]", *args.set]
    case = load_case(args.case, overrides)
    clock = [0.0]
    _timed_droplet(clock)
    threads = numba.get_num_threads()
    comm = MPI.COMM_WORLD
    print(f"numba threads: {threads}, ranks: {comm.size}")
    head = f"{'run':<6} {'wall':>8} {'loop':>8} {'droplet':>8} {'FE steps':>8} {'SPH steps':>9}"
    print(f"{head} {'particles':>9} {'core-us':>8}")
    for label in ("cold", "warm"):
        clock[0] = 0.0
        with tempfile.TemporaryDirectory() as out:
            t = time.perf_counter()
            s = run(case, "sph", out, comm, verbose=False)
            wall = time.perf_counter() - t
        n, steps = s["sph_particles"], s["sph_substeps"]
        us = clock[0] * threads / (n * steps) * 1e6
        print(
            f"{label:<6} {wall:>7.1f}s {s['loop_wall_time_s']:>7.1f}s {clock[0]:>7.1f}s "
            f"{s['n_steps']:>8,} {steps:>9,} {n:>9,} {us:>8.2f}"
        )
    p0 = s["droplet_initial_momentum_kg_m_s"]
    print(
        f"warm run: status {s['status']}, 0.1 ms-averaged peak "
        f"{s['peak_contact_force_0p1ms_avg_N']:.5f} N at "
        f"{s['peak_contact_force_0p1ms_avg_time_s'] * 1e3:.3f} ms, impulse / (m U0) "
        f"{s['impulse_contact_N_s'] / p0:.4f}, momentum balance "
        f"{s['max_momentum_balance_error_kg_m_s'] / p0:.1e} m U0, energy balance "
        f"{s['energy_balance_error']:.1e}"
    )


if __name__ == "__main__":
    main()
