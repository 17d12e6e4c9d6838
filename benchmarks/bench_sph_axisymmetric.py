"""Cost of the axisymmetric SPH droplet on the rigid wall, beside the 3D droplet's.

Prints, per run, the particles, steps, wall time and the cost per particle-step in
core-microseconds (wall time x threads / (particles x steps)), cold (the first run in the
process: numba compilation and the droplet's relaxation included) and warm (the same run
again), for case 1 (R0 = 1.5 mm, U0 = 2 m/s) at R0/24 (and the ``--dx`` list); then a
short 3D packed-droplet rigid-wall run (``--steps-3d`` steps at R0/16) in the same process as
the same-run baseline of the 3D droplet's 1.4 core-us.

    PYTHONPATH=. python benchmarks/bench_sph_axisymmetric.py --dx 24 48 --t-end 1.8e-3
"""

from __future__ import annotations

import argparse
import time

import numba

R0, U0, RHO, NU, C0 = 1.5e-3, 2.0, 815.546, 1e-6, 40.0


def _row(name: str, n: int, steps: int, wall_s: float, threads: int) -> None:
    us = wall_s * threads / (n * steps) * 1e6
    print(f"{name:<34} {n:>8,} {steps:>7,} {wall_s:>9.2f} s {us:>8.2f} core-us")


def main() -> None:
    """Run the rows (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dx", type=int, nargs="+", default=[24], help="R0/dx of the rows")
    ap.add_argument("--t-end", type=float, default=1.8e-3, help="time after contact (s)")
    ap.add_argument("--steps-3d", type=int, default=200, help="steps of the 3D baseline")
    args = ap.parse_args()
    from sph import run_rigid_wall
    from sph.axisymmetric import run_rigid_wall_axisymmetric

    threads = numba.get_num_threads()
    print(f"numba threads: {threads}")
    print(f"{'run':<34} {'particles':>8} {'steps':>7} {'wall':>11} {'cost':>16}")
    for n in args.dx:
        dx = R0 / n
        for label in ("cold", "warm"):
            t = time.perf_counter()
            res = run_rigid_wall_axisymmetric(
                R0, U0, RHO, NU, dx_m=dx, end_time_s=args.t_end + 0.5 * dx / U0,
                wall_spacing_m=dx, sound_speed_m_s=C0,
            )  # fmt: skip
            wall = time.perf_counter() - t
            _row(f"axisymmetric R0/{n} {label}", res.n_particles, res.n_steps, wall, threads)
            if label == "warm":
                peak, _ = res.smoothed_peak(1e-4)
                imp = res.impulse_N_s / (res.total_mass_kg * U0)
                print(f"    0.1 ms-averaged peak {peak:.5f} N, impulse / (m U0) {imp:.4f}")
    dx = R0 / 16
    for label in ("cold", "warm"):
        t = time.perf_counter()
        res = run_rigid_wall(
            R0, U0, RHO, NU, dx_m=dx, end_time_s=3e-3, wall_spacing_m=dx, sound_speed_m_s=C0,
            distribution="packed", max_steps=args.steps_3d,
        )  # fmt: skip
        _row(f"3D packed R0/16 {label}", res.n_particles, res.n_steps, time.perf_counter() - t,
             threads)  # fmt: skip


if __name__ == "__main__":
    main()
