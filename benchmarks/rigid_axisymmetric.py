"""The ring droplet on the rigid wall: convergence in spacing and a sound-speed sweep.

    python benchmarks/rigid_axisymmetric.py convergence --runs results/rigid-axi \\
        --out docs/figures/rigid-axisymmetric
    python benchmarks/rigid_axisymmetric.py sound-speed --runs results/rigid-axi \\
        --out docs/figures/rigid-axisymmetric

Case 1's droplet (``cases/case1.toml``, its ``[sph]`` parameters) with
:func:`sph.axisymmetric.rigid.run_rigid_wall_axisymmetric`, wall nodes every ``dx``.
``convergence`` runs R0/24, 48, 96, 128 (``--spacings``, ``--end-times-s``: one end time per
spacing) at the case's c0 and reports, per spacing, the 0.1 ms-averaged peak and its time, the
raw/averaged peak ratio, the impulse since contact at fixed times, the early impulse over
Wagner's at 25 and 75 us, the F^2-against-t fit (:mod:`sph.axisymmetric.impact_analysis`), and
for the three finest spacings the observed order, Richardson value and GCI
(:mod:`ancm_fenicsx.study.convergence`), beside the published anchors. ``sound-speed`` runs one
spacing (R0/64) at c0 = 20, 40, 80 U0 and adds the ringing amplitude and the contact line's
Mach number. Each writes ``NAME.json``, ``NAME.md`` and figures into ``--out``; every run's
history is kept in ``--runs`` (``R0_<n>-c<c0>.npz``) and reused when it reaches the end time
asked (``run`` makes one of them alone).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CASE = REPO / "cases" / "case1.toml"

__all__ = ["load_or_run", "run_one"]


def run_one(n: int, c0_m_s: float | None, end_time_s: float, path: Path) -> dict:
    """Run the ring droplet of case 1 at ``dx = R0/n`` and sound speed ``c0_m_s`` (the case's
    if None) to ``end_time_s`` (s since the start) against the rigid wall with nodes every
    ``dx``; save the history to ``path`` (npz) and return its metadata."""
    from ancm_fenicsx.config import load_case
    from sph.axisymmetric.rigid import run_rigid_wall_axisymmetric

    base = load_case(CASE).droplet
    overrides = {"sph.dx_m": base.radius_m / n}
    if c0_m_s is not None:
        overrides["sph.sound_speed_m_s"] = c0_m_s
    case = load_case(CASE, overrides)
    d, p = case.droplet, case.sph_parameters
    start = time.perf_counter()
    r = run_rigid_wall_axisymmetric(
        d.radius_m, d.speed_m_s, d.density_kg_m3, d.kinematic_viscosity_m2_s,
        dx_m=p.dx_m, end_time_s=end_time_s, params=p, wall_spacing_m=p.dx_m,
    )  # fmt: skip
    meta = {
        "n": n, "dx_m": r.dx_m, "c0_m_s": r.c0_m_s, "end_time_s": float(r.time_s[-1]),
        "impact_time_s": r.impact_time_s, "n_particles": r.n_particles, "n_steps": r.n_steps,
        "wall_time_s": time.perf_counter() - start, "mass_kg": r.total_mass_kg,
        "radius_m": d.radius_m, "speed_m_s": d.speed_m_s, "density_kg_m3": d.density_kg_m3,
        "kinematic_viscosity_m2_s": d.kinematic_viscosity_m2_s,
        "momentum_balance_error": r.momentum_balance_error,
    }  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, time_s=r.time_s, force_N=r.force_N, meta=json.dumps(meta))
    return meta


def load_or_run(
    runs: Path, n: int, c0_m_s: float | None, end_time_s: float
) -> tuple[np.ndarray, np.ndarray, dict]:
    """The history ``(t_s, force_N, meta)`` of one run from ``runs``, run first if absent or
    shorter than ``end_time_s``."""
    path = runs / f"R0_{n}-c{'case' if c0_m_s is None else f'{c0_m_s:g}'}.npz"
    if path.is_file():
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            if meta["end_time_s"] >= end_time_s * (1 - 1e-9):
                return z["time_s"], z["force_N"], meta
    print(f"running R0/{n}, c0 = {c0_m_s or 'case'} m/s, to {end_time_s * 1e3:g} ms", flush=True)
    meta = run_one(n, c0_m_s, end_time_s, path)
    print(json.dumps(meta), flush=True)
    with np.load(path) as z:
        return z["time_s"], z["force_N"], meta


def main(argv: list[str] | None = None) -> int:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    one = sub.add_parser("run", help="one run into --runs")
    one.add_argument("--n", type=int, required=True, help="R0 / dx")
    one.add_argument("--c0", type=float, default=None, help="sound speed [m/s]")
    one.add_argument("--end-time-s", type=float, required=True)
    one.add_argument("--runs", type=Path, default=REPO / "results" / "rigid-axi")
    args = p.parse_args(argv)
    if args.command == "run":
        load_or_run(args.runs, args.n, args.c0, args.end_time_s)
    return 0


if __name__ == "__main__":
    sys.exit(main())
