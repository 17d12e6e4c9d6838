"""The SPH yardstick's convergence in particle spacing: table, JSON and figure.

Reads three resolutions of the rigid-wall droplet (tables of ``ancm rigid-wall-table``) and of
coupled runs (folders of ``ancm run --model sph``), and reports for every metric the value at
each spacing, the observed order, the Richardson-extrapolated value and the fine-grid GCI
(:mod:`ancm_fenicsx.study.convergence`), and each spacing's error against the extrapolated value:

    python benchmarks/sph_convergence.py \\
        --rigid rw-R0_16.h5 rw-R0_24.h5 rw-R0_32.h5 \\
        --coupled case3 c3-R0_16 c3-R0_24 c3-R0_32 --coupled case5 c5-R0_16 c5-R0_24 c5-R0_32 \\
        --out docs/figures/sph-convergence

Metrics: the 0.1 ms-averaged peak contact force and its time (since first contact); coupled
runs also the paper's initial elevation at r = 1 mm and the largest depression at r = 0.5 and
1 mm. A run that did not complete is listed and left out of the estimate.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ancm_fenicsx.io.results import load_history, peak_force, trapezoid
from ancm_fenicsx.study.convergence import coarsest_converged, convergence_table
from ancm_fenicsx.study.limit import probe_metric

#: the error against a metric's reference below which a spacing counts as converged (issue)
TOLERANCE = 0.05


#: not selection metrics: a check of the droplet's initial distribution, a conservation check,
#: and the time of a maximum that is flat to 1 % over about 0.1 ms (its time is ill-posed)
NOT_SELECTING = ("raw_over_avg_peak", "impulse_over_mU0", "peak_force_avg_time_s")


def rigid_metrics(path: Path) -> tuple[float, dict[str, float]]:
    """The spacing [m] and metrics of one rigid-wall table file."""
    import h5py

    with h5py.File(path, "r") as f:
        t, force = f["wall/time_s"][()], f["wall/force_N"][()]
        dx, momentum = float(f.attrs["dx_m"]), float(f.attrs["droplet_momentum_N_s"])
    avg_N, avg_time_s = peak_force(t, force, smoothed=True)
    return dx, {
        "peak_force_avg_N": avg_N,
        "peak_force_avg_time_s": avg_time_s,
        "raw_over_avg_peak": peak_force(t, force, smoothed=False)[0] / avg_N,
        "impulse_over_mU0": trapezoid(force, t) / momentum,
    }


def coupled_metrics(run_dir: Path) -> tuple[float, dict[str, float]] | None:
    """The spacing [m] and metrics of one coupled run, or None if it did not complete."""
    summary = json.loads((run_dir / "summary.json").read_text())
    if not summary.get("complete"):
        return None
    history = load_history(run_dir)
    t0 = summary["time_origin_s"]
    values = {
        "peak_force_avg_N": summary["peak_contact_force_0p1ms_avg_N"],
        "peak_force_avg_time_s": summary["peak_contact_force_0p1ms_avg_time_s"] - t0,
        "initial_elevation_1mm_m": probe_metric(history, "initial_elevation", 1.0e-3)[0],
        "max_depression_0p5mm_m": probe_metric(history, "max_depression", 0.5e-3)[0],
        "max_depression_1mm_m": probe_metric(history, "max_depression", 1.0e-3)[0],
    }
    return float(summary["sph_dx_m"]), values


def estimate(rows: list[tuple[float, dict[str, float]]]) -> dict[str, dict]:
    """Per metric: the values by spacing and the three-grid estimate of the finest three."""
    return convergence_table([r[0] for r in rows], [r[1] for r in rows], size_key="dx_m")


def _print(name: str, metrics: dict[str, dict]) -> None:
    print(f"\n{name}")
    for metric, e in metrics.items():
        vals = "  ".join(f"{v:.5g}" for v in e["values"])
        line = f"  {metric:26s} {vals}"
        if "kind" in e:
            line += f"   {e['kind']}: p = {e['order']:.3g}, f_ext = {e['extrapolated']:.5g}, "
            line += f"GCI = {100 * e['gci_fine']:.2g} %"
        print(line)


def _figure(results: dict[str, dict[str, dict]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [(n, m) for n, ms in results.items() for m in ms if m != "raw_over_avg_peak"]
    cols = 3
    rows = (len(names) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, (name, metric) in zip(axes.ravel(), names, strict=False):
        e = results[name][metric]
        r0_over_dx = [1.5e-3 / dx for dx in e["dx_m"]]
        ax.plot(r0_over_dx, e["values"], "o-", label="SPH")
        if e.get("kind") == "monotonic":
            ax.axhline(e["extrapolated"], ls="--", c="k", lw=0.8, label="Richardson")
        ax.set_title(f"{name}: {metric}", fontsize=8)
        ax.set_xlabel("R0 / dx")
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(names) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "sph-convergence.png", dpi=130)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rigid", nargs="*", default=[], help="rigid-wall table files")
    p.add_argument(
        "--coupled", nargs="+", action="append", default=[], metavar="NAME DIR",
        help="a name and its coupled run folders",
    )  # fmt: skip
    p.add_argument("--out", default=None, help="folder for convergence.json and the figure")
    args = p.parse_args(argv)
    results: dict[str, dict[str, dict]] = {}
    if args.rigid:
        results["rigid wall"] = estimate([rigid_metrics(Path(f)) for f in args.rigid])
    for name, *dirs in args.coupled:
        rows = []
        for d in dirs:
            m = coupled_metrics(Path(d))
            if m is None:
                print(f"{d}: incomplete, left out")
            else:
                rows.append(m)
        if rows:
            results[name] = estimate(rows)
    for name, metrics in results.items():
        _print(name, metrics)
    choice = coarsest_converged(results, TOLERANCE, skip=NOT_SELECTING)
    print(f"\nper metric, the coarsest spacing within {TOLERANCE:.0%} of its reference:")
    for key, v in choice["per_metric"].items():
        errs = ", ".join(f"{x:.1%}" for x in v["errors"])
        print(f"  {key:36s} R0/{1.5e-3 / v['dx_m']:.3g}  ({v['basis']}; errors {errs})")
    for key, why in choice["unconverged"].items():
        print(f"  {key:36s} none: {why}")
    dx = choice["dx_m"]
    print(
        "the study's spacing: "
        + (f"R0/{1.5e-3 / dx:.3g} = {dx:.4g} m" if dx else "none")
        + ("" if choice["every_metric_converged"] else " (for the converged metrics only)")
    )
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"results": results, "selection": choice}, indent=2, default=str)
        (out / "convergence.json").write_text(text + "\n")
        _figure(results, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
