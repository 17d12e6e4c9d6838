"""A fine modulus sweep on the axisymmetric substrate, through the sweep API, in minutes.

    mpirun -n 2 .venv/bin/python benchmarks/axisymmetric_sweep.py --out results/axi-sweep \\
        [--n 50] [--E-range 2e3 1e6] [--figure docs/figures/axisymmetric/sweep.png]

Case 1 (the paper's droplet, 3 ms) with ``ancm`` (eqs. 2-3) and ``ancm-rw`` (the rigid-wall
SPH droplet's table) at ``--n`` log-spaced Young's moduli, one run per rank at a time
(``ranks_per_run = 1``). Prints the sweep's wall time and, per model, each metric at the
paper's five moduli (interpolated in log E), and draws every metric against E and against the
impact number rho U0^2 / E (the droplet's dynamic pressure over the substrate's stiffness):
the paper's initial elevation at r = 1 mm, the largest depression at r = 0.5 and 1 mm and the
peak force (the surface force for ``ancm``, the 0.1 ms average of the applied force for
``ancm-rw``, as everywhere in the package). Finished runs in ``--out`` are not recomputed
(``--recompute`` reruns them, to time the sweep).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ancm_fenicsx.study.limit import probe_metric
from ancm_fenicsx.study.sweep import plan, sweep

REPO = Path(__file__).resolve().parents[1]
PAPER_E_PA = (47400.0, 20000.0, 12000.0, 10000.0, 4740.0)
MODELS = ("ancm", "ancm-rw")
METRICS = {
    "initial_elevation_1mm_m": ("initial_elevation", 1.0e-3),
    "max_depression_0p5mm_m": ("max_depression", 0.5e-3),
    "max_depression_1mm_m": ("max_depression", 1.0e-3),
}


def tabulate(results) -> dict[str, dict[str, list[float]]]:
    """Per model: the moduli and every metric, sorted by modulus."""
    table: dict[str, dict[str, list[float]]] = {m: {"E_Pa": []} for m in MODELS}
    for res in sorted(results, key=lambda r: r.youngs_modulus_Pa):
        row = table[res.model]
        row["E_Pa"].append(res.youngs_modulus_Pa)
        for key, (metric, radius) in METRICS.items():
            row.setdefault(key, []).append(probe_metric(res.history, metric, radius)[0])
        row.setdefault("peak_force_N", []).append(res.peak_force()[0])
    return table


def _figure(table, impact_scale_Pa: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in table[MODELS[0]] if k != "E_Pa"]
    fig, axes = plt.subplots(2, len(keys), figsize=(4.2 * len(keys), 7.0), squeeze=False)
    for col, key in enumerate(keys):
        scale, unit = (1e6, "um") if key.endswith("_m") else (1.0, "N")
        for model, style in zip(MODELS, ("--", "-."), strict=True):
            E = np.asarray(table[model]["E_Pa"])
            y = np.asarray(table[model][key]) * scale
            axes[0, col].semilogx(E, y, style, label=model)
            axes[1, col].semilogx(impact_scale_Pa / E, y, style, label=model)
        for E in PAPER_E_PA:
            axes[0, col].axvline(E, c="0.8", lw=0.7, zorder=0)
            axes[1, col].axvline(impact_scale_Pa / E, c="0.8", lw=0.7, zorder=0)
        axes[0, col].set_title(key.removesuffix("_m").removesuffix("_N"), fontsize=10)
        axes[0, col].set_xlabel("E [Pa] (grey: the paper's five moduli)")
        axes[1, col].set_xlabel("rho U0^2 / E")
        for ax in axes[:, col]:
            ax.set_ylabel(unit)
    axes[0, 0].legend()
    fig.suptitle("case 1 droplet on the axisymmetric substrate, 3 ms", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    from mpi4py import MPI

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/axisymmetric-sweep"))
    p.add_argument("--n", type=int, default=50)
    p.add_argument("--E-range", type=float, nargs=2, default=[2e3, 1e6], metavar=("LO", "HI"))
    p.add_argument("--figure", type=Path, default=None)
    p.add_argument("--recompute", action="store_true", help="rerun finished runs too (timing)")
    args = p.parse_args(argv)
    comm = MPI.COMM_WORLD
    moduli = np.geomspace(args.E_range[0], args.E_range[1], args.n)
    overrides = {
        "substrate.geometry": "axisymmetric",
        "run.output_times_s": [],
        "run.progress_interval_s": 1e9,
    }
    specs = plan(REPO / "cases/case1.toml", E=moduli, overrides=overrides, models=MODELS)
    start = time.perf_counter()
    results = sweep(
        specs, out=args.out, ranks_per_run=1, comm=comm, verbose=False, recompute=args.recompute
    )
    wall = time.perf_counter() - start
    if comm.rank != 0:
        return 0
    table = tabulate(results)
    droplet = specs[0].case.droplet
    impact_scale = droplet.density_kg_m3 * droplet.speed_m_s**2
    print(f"{len(specs)} runs in {wall:.1f} s on {comm.size} rank(s), one run per rank (runs")
    print("  finished earlier are not recomputed and take no time: --recompute times them all)")
    for model in MODELS:
        E = np.log(table[model]["E_Pa"])
        print(f"\n{model} at the paper's moduli (interpolated in log E):")
        for key in table[model]:
            if key != "E_Pa":
                values = np.interp(np.log(PAPER_E_PA), E, table[model][key])
                print(f"  {key:26s} " + "  ".join(f"{v:.4g}" for v in values))
    payload = {"wall_time_s": wall, "ranks": comm.size, "impact_scale_Pa": impact_scale}
    (args.out / "sweep.json").write_text(json.dumps({**payload, "table": table}, indent=2) + "\n")
    if args.figure is not None:
        _figure(table, impact_scale, args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
