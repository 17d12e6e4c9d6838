"""Two checkouts' SPH droplets on the rigid wall, stepped in turn in one process.

    .venv/bin/python benchmarks/bench_sph_ab.py --baseline-tree PATH [--dx 24]
        [--t-end 1e-3] [--distribution lattice|packed] [--case cases/case1.toml]

The droplet of this checkout's ``sph`` and the one of another checkout (``PATH/sph``, loaded as
the package ``sph_baseline``; e.g. ``git worktree add /tmp/before <commit>``) run the same
rigid-wall impact of the case's droplet, one step of one and then one step of the other, so
every step of both is timed in the same machine state. On a virtual machine whose speed drifts
by tens of percent within minutes (docs/performance.md), runs one after the other compare machine
states as much as code; this compares code. Prints, for every 0.25 ms of simulated time, the
milliseconds a step of each and their ratio, then the totals in core-microseconds per particle
per step (wall time x cores / (particles x steps), the first 5 steps of each left out as
numba's compilation) and the largest difference of the two wall-force histories relative to
their peak (0 when the change keeps the arithmetic).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np

import sph
from ancm_fenicsx.config import load_case

WARM_UP_STEPS = 5
SEGMENT_S = 0.25e-3


def load_baseline(tree: str) -> ModuleType:
    """The ``sph`` package of another checkout, imported as ``sph_baseline``."""
    root = Path(tree).resolve() / "sph"
    spec = importlib.util.spec_from_file_location(
        "sph_baseline", root / "__init__.py", submodule_search_locations=[str(root)]
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["sph_baseline"] = module
    spec.loader.exec_module(module)
    return module


class RigidWallRun:
    """One package's droplet above the flat rigid wall of ``run_rigid_wall`` (6 R0, 2 dx).

    ``run_rigid_wall`` runs a droplet to its end; stepping two in turn needs its set-up apart,
    so this repeats it from the parts every checkout's ``sph`` has had (``DropletSolver``,
    ``flat_quad_grid``, ``build_quad_bins``, ``compute_contact``): a helper added to this
    tree's ``sph`` would be missing from the baseline's.
    """

    def __init__(self, pkg: ModuleType, droplet: dict, dx_m: float, distribution: str):
        r0 = droplet["radius_m"]
        params = pkg.SPHParameters(dx_m=dx_m, distribution=distribution)
        self.solver = pkg.solver.DropletSolver.from_droplet(
            r0,
            droplet["speed_m_s"],
            droplet["density_kg_m3"],
            droplet["kinematic_viscosity_m2_s"],
            params,
        )
        law = self.solver.contact_law
        c = pkg.contact
        x, quads = c.flat_quad_grid(6.0 * r0, 2.0 * self.solver.dx_m, 0.0)
        v = np.zeros_like(x)
        bins = c.build_quad_bins(x, quads, max(law.distance_m, law.search_depth_m))
        self.force_N: list[float] = []

        def contact(xp: np.ndarray, vp: np.ndarray) -> np.ndarray:
            res = c.compute_contact(xp, vp, x, v, quads, law, bins)
            self.force_N.append(float(res.total_force_N[2]))
            return res.particle_force_N

        self._contact = contact
        self.solver.compute_rates(contact(self.solver.x_m, self.solver.v_m_s))
        self.wall_s = 0.0

    def step(self, t_end_s: float, timed: bool) -> float:
        """One step (its wall time added to :attr:`wall_s` if ``timed``); returns it (s)."""
        t0 = time.perf_counter()
        s = self.solver
        s.step(min(s.compute_dt(), t_end_s - s.time_s), self._contact)
        wall = time.perf_counter() - t0
        self.wall_s += wall if timed else 0.0
        return wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-tree", required=True)
    parser.add_argument("--case", default=str(Path(__file__).parents[1] / "cases/case1.toml"))
    parser.add_argument("--dx", type=int, default=24, help="n in dx = R0/n")
    parser.add_argument("--t-end", type=float, default=1e-3)
    parser.add_argument("--distribution", default="lattice", choices=("lattice", "packed"))
    args = parser.parse_args()
    droplet = load_case(args.case).droplet
    dx_m = droplet["radius_m"] / args.dx
    cores = sph.use_all_cores()
    runs = {
        "baseline": RigidWallRun(
            load_baseline(args.baseline_tree), droplet, dx_m, args.distribution
        ),
        "this tree": RigidWallRun(sph, droplet, dx_m, args.distribution),
    }
    print(f"case {args.case}, dx = R0/{args.dx}, {args.distribution} droplet, {cores} threads")
    segment = {k: 0.0 for k in runs}
    n_seg, n_steps, mark = 0, 0, SEGMENT_S
    lead = runs["this tree"].solver
    while lead.time_s < args.t_end * (1.0 - 1e-12):
        timed = n_steps >= WARM_UP_STEPS
        for name, r in runs.items():
            wall = r.step(args.t_end, timed)
            segment[name] += wall if timed else 0.0
        n_steps += 1
        n_seg += timed
        if lead.time_s >= mark * (1.0 - 1e-12) and n_seg:
            a, b = (segment[k] / n_seg * 1e3 for k in runs)
            print(
                f"to {mark * 1e3:5.2f} ms: baseline {a:6.2f} ms/step, this tree {b:6.2f}, "
                f"ratio {b / a:.3f}",
                flush=True,
            )
            segment, n_seg, mark = {k: 0.0 for k in runs}, 0, mark + SEGMENT_S
    particles, timed_steps = lead.n_particles, n_steps - WARM_UP_STEPS
    for name, r in runs.items():
        cost = r.wall_s * cores / (particles * timed_steps) * 1e6
        print(f"{name:10s}: {r.wall_s:7.1f} s, {cost:.2f} core-us per particle-step")
    base, new = (np.array(r.force_N) for r in runs.values())
    ratio = runs["this tree"].wall_s / runs["baseline"].wall_s
    print(f"{particles:,d} particles, {n_steps} steps; this tree / baseline = {ratio:.3f}")
    if base.shape == new.shape:
        diff = np.abs(new - base).max() / np.abs(base).max()
        print(f"wall force: largest difference {diff:.1e} of the peak")
    else:
        print(f"wall force: different step counts ({base.size} and {new.size} evaluations)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
