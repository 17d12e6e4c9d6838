"""Mesh convergence of ANCM on the axisymmetric substrate, and its agreement with the 3D block.

    python benchmarks/axisymmetric_convergence.py --out results/axisymmetric \\
        [--h 250e-6 125e-6 62.5e-6 31.25e-6] [--cases case1 case5] \\
        [--three-d results/case1-ancm ...] [--figures docs/figures/axisymmetric]

Runs every case with ``ancm`` on the axisymmetric substrate at each face element size h
(``h_bottom_m = 1.6 h``, the paper's 200/125, capped at R0/4 = 375 um, the case check's
limit, so the 250 um grid's bottom is 375 um), with the automatic step (0.9 x the stable
limit), through the sweep API (``plan`` + ``sweep``: finished runs of the same spec in
``--out`` are reused), and reports for every run: its wall time, each probe's largest depression
and its time, the paper's initial elevation at r = 1 mm and the centre oscillation (amplitude
and period, below); for the three finest grids the observed order, the Richardson-extrapolated
value and the fine-grid GCI (:mod:`ancm_fenicsx.study.convergence`).

The centre oscillation: u_z(r = 0) less its 0.3 ms moving average (the package's
:func:`~ancm_fenicsx.io.results.moving_average`), over 0.6-1.2 ms (while the load acts);
amplitude = half its peak-to-peak, period = twice the mean spacing of its zero crossings.

``--three-d DIR ...``: 3D runs of case 1 with ``ancm`` (e.g. ``tools/run-reference.sh``'s
``results/case1-ancm``), each compared with the axisymmetric run at its face element size: the
relative L2 difference to 3 ms of the probes at r = 0.5, 1.0, 1.5, 2.0 mm and of the surface
force, and both peaks.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ancm_fenicsx.io.results import (
    FORCE_WINDOW_S,
    RunResult,
    load_history,
    moving_average,
    peak_force,
)
from ancm_fenicsx.study.convergence import convergence_table
from ancm_fenicsx.study.limit import initial_elevation, max_depression, probe_series

if TYPE_CHECKING:  # the sweep's modules load dolfinx: imported where a run is planned
    from ancm_fenicsx.study.spec import RunSpec

REPO = Path(__file__).resolve().parents[1]
PROBES_M = (0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3)
#: the window of the centre oscillation [s] and the moving average it is taken about [s]
WINDOW_S, AVERAGE_S = (0.6e-3, 1.2e-3), 0.3e-3


def plan_case(name: str, h_m: float) -> list[RunSpec]:
    """The axisymmetric ``ancm`` run of cases/NAME.toml at face element size ``h_m``."""
    from ancm_fenicsx.study.sweep import plan

    overrides = {
        "substrate.geometry": "axisymmetric",
        "substrate.h_bottom_m": min(1.6 * h_m, 375e-6),
        "run.dt_s": 0,
        "run.output_times_s": [],
    }
    return plan(
        REPO / "cases" / f"{name}.toml",
        vary={"substrate.h_top_m": [h_m]},
        overrides=overrides,
        models=["ancm"],
    )


def run_cases(
    names: list[str], sizes_m: list[float], out: Path, comm
) -> dict[str, dict[float, RunResult]]:
    """Every case at every size (one sweep, collective over ``comm``): ``{name: {h: result}}``."""
    from ancm_fenicsx.study.sweep import sweep

    keys = [(name, h) for name in names for h in sizes_m]
    specs = [spec for name, h in keys for spec in plan_case(name, h)]
    results = sweep(specs, out=out, comm=comm, verbose=False)
    runs: dict[str, dict[float, RunResult]] = {name: {} for name in names}
    for (name, h), r in zip(keys, results, strict=True):
        runs[name][h] = r
        if comm.rank == 0:
            print(f"  {r.name}: {r.summary['wall_time_s']:.1f} s", flush=True)
    return runs


def centre_oscillation(t_s: np.ndarray, u_m: np.ndarray) -> tuple[float, float]:
    """(amplitude [m], period [s]) of u less its moving average in :data:`WINDOW_S`."""
    residual = u_m - moving_average(t_s, u_m, AVERAGE_S)
    inside = (t_s > WINDOW_S[0]) & (t_s < WINDOW_S[1])
    r, t = residual[inside], t_s[inside]
    crossings = t[np.flatnonzero(np.diff(np.sign(r)) != 0)]
    period = 2.0 * float(np.mean(np.diff(crossings))) if crossings.size > 2 else float("nan")
    return 0.5 * float(np.ptp(r)), period


def metrics(history: dict) -> dict[str, float]:
    """The convergence metrics of one run's history (SI units)."""
    t = history["time"]
    out: dict[str, float] = {}
    for r in PROBES_M:
        value, when = max_depression(t, probe_series(history, r))
        out[f"max_depression_{r * 1e3:g}mm_m"] = value
        out[f"max_depression_{r * 1e3:g}mm_time_s"] = when
    value, when = initial_elevation(t, probe_series(history, 1.0e-3))
    out["initial_elevation_1mm_m"], out["initial_elevation_1mm_time_s"] = value, when
    amp, period = centre_oscillation(t, probe_series(history, 0.0))
    out["centre_oscillation_amplitude_m"], out["centre_oscillation_period_s"] = amp, period
    return out


def _l2(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(b - a) / np.linalg.norm(a))


def compare_3d(a: dict, b: dict) -> dict[str, float]:
    """Relative L2 differences (on the 3D run's times, to its end) of the probes and the
    surface force of the 3D history ``a`` and the axisymmetric ``b``, as recorded and as
    0.1 ms moving averages (the package's one smoothing, which removes the grid's shear mode:
    its period is 0.09 ms at 125 um and shorter below)."""
    t = a["time"]
    out = {}
    for name, (ya, yb) in {
        **{f"probe_{r * 1e3:g}mm": (probe_series(a, r), probe_series(b, r)) for r in PROBES_M},
        "probe_0mm": (probe_series(a, 0.0), probe_series(b, 0.0)),
        "surface_force": (a["force/surface"], b["force/surface"]),
    }.items():
        yb = np.interp(t, b["time"], yb)
        out[f"{name}_L2"] = _l2(ya, yb)
        ya_avg, yb_avg = (moving_average(t, y, FORCE_WINDOW_S) for y in (ya, yb))
        out[f"{name}_L2_0p1ms_avg"] = _l2(ya_avg, yb_avg)
    fa, fb = a["force/surface"], np.interp(t, b["time"], b["force/surface"])
    out["peak_surface_force_3d_N"] = peak_force(t, fa, smoothed=False)[0]
    out["peak_surface_force_axi_N"] = peak_force(t, fb, smoothed=False)[0]
    out["mean_surface_force_difference"] = float(np.mean(fb - fa) / np.mean(fa))
    return out


def _figures(results: dict, runs: dict, comparisons: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.0))
    styles = dict(zip(results, ("o-", "s--", "^:"), strict=False))
    for name, res in results.items():
        for r in PROBES_M:
            e = res[f"max_depression_{r * 1e3:g}mm_m"]
            h, f = np.array(e["h_m"]) * 1e6, np.array(e["values"])
            axes[0].semilogx(h, f / f[0], styles[name], label=f"{name}, r = {r * 1e3:g} mm")
        e = res["initial_elevation_1mm_m"]
        h, f = np.array(e["h_m"]) * 1e6, np.array(e["values"])
        axes[1].semilogx(h, f / f[0], styles[name], label=name)
        for ax, key, scale in (
            (axes[2], "centre_oscillation_amplitude_m", 1e6),
            (axes[3], "centre_oscillation_period_s", 1e6),
        ):
            e = res[key]
            ax.loglog(
                np.array(e["h_m"]) * 1e6, np.array(e["values"]) * scale, styles[name], label=name
            )
    h = np.array(next(iter(results.values()))["centre_oscillation_period_s"]["h_m"]) * 1e6
    axes[3].loglog(h, 0.743 * h, "k", lw=0.6, label="0.743 us per um of h")
    titles = (
        "largest depression / finest grid's",
        "initial elevation at r = 1 mm / finest grid's",
        "centre oscillation: amplitude [um]",
        "centre oscillation: period [us]",
    )
    for ax, title in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("h at the face [um]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "mesh-convergence.png", dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(len(runs), 2, figsize=(12, 3.6 * len(runs)), squeeze=False)
    for row, (name, by_h) in enumerate(runs.items()):
        for h_m, result in sorted(by_h.items(), reverse=True):
            hist = result.history
            for col, r in enumerate((0.0, 1.0e-3)):
                ax = axes[row, col]
                ax.plot(
                    hist["time"] * 1e3,
                    probe_series(hist, r) * 1e6,
                    lw=0.8,
                    label=f"{h_m * 1e6:g} um",
                )
                ax.set_title(f"{name}, u_z at r = {r * 1e3:g} mm (axisymmetric)")
                ax.set_xlabel("t [ms]")
                ax.set_ylabel("u_z [um] (> 0: depression)")
        axes[row, 0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "probe-histories.png", dpi=110)
    plt.close(fig)
    for h, (_, b, a) in comparisons.items():
        fig, axes = plt.subplots(1, 2, figsize=(13, 4.2))
        for r in (0.0,) + PROBES_M:
            ua = probe_series(a, r) * 1e6
            line = axes[0].plot(a["time"] * 1e3, ua, lw=0.9, label=f"r = {r * 1e3:g} mm")[0]
            ub = probe_series(b, r) * 1e6
            axes[0].plot(b["time"] * 1e3, ub, "--", lw=0.9, c=line.get_color())
        axes[0].set_title(f"case 1, ANCM, h = {h * 1e6:g} um: 3D (solid), axisymmetric (dashed)")
        axes[0].set_xlabel("t [ms]")
        axes[0].set_ylabel("u_z [um] (> 0: depression)")
        axes[0].legend(fontsize=7)
        axes[1].plot(a["time"] * 1e3, a["force/surface"], label="3D")
        axes[1].plot(b["time"] * 1e3, b["force/surface"], "--", label="axisymmetric")
        axes[1].set_title("surface force [N]")
        axes[1].set_xlabel("t [ms]")
        axes[1].legend()
        fig.tight_layout()
        fig.savefig(out / f"axisymmetric-vs-3d-h{h * 1e6:g}um.png", dpi=110)
        plt.close(fig)


def _print(results: dict, comparisons: dict) -> None:
    for name, res in results.items():
        print(f"\n{name}")
        for key, e in res.items():
            scale = 1e6
            line = f"  {key:36s} " + "  ".join(f"{v * scale:9.3f}" for v in e["values"])
            if e.get("kind") == "monotonic":
                line += (
                    f"   p = {e['order']:.2f}, f_ext = {e['extrapolated'] * scale:.3f}, "
                    f"GCI = {100 * e['gci_fine']:.2g} %"
                )
            elif "kind" in e:
                line += f"   {e['kind']}"
            print(line)
    for h, (values, _, _) in comparisons.items():
        print(f"\naxisymmetric vs 3D (case 1, h = {h * 1e6:g} um in both):")
        for key, value in values.items():
            print(f"  {key:32s} {value:.5g}")


def main(argv=None) -> int:
    from mpi4py import MPI

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/axisymmetric"))
    p.add_argument("--h", type=float, nargs="+", default=[250e-6, 125e-6, 62.5e-6, 31.25e-6])
    p.add_argument("--cases", nargs="+", default=["case1", "case5"])
    p.add_argument("--three-d", type=Path, nargs="*", default=[], help="3D case-1 ancm runs")
    p.add_argument("--figures", type=Path, default=None)
    args = p.parse_args(argv)
    comm = MPI.COMM_WORLD
    runs = run_cases(args.cases, args.h, args.out, comm)
    if comm.rank != 0:
        return 0
    results = {
        name: convergence_table(list(by_h), [metrics(r.history) for r in by_h.values()])
        for name, by_h in runs.items()
    }
    comparisons = {}
    for three_d in args.three_d:
        a = load_history(three_d)
        h_3d = float(a["attrs"]["substrate.h_top_m"])
        b = run_cases(["case1"], [h_3d], args.out, MPI.COMM_SELF)["case1"][h_3d].history
        comparisons[h_3d] = (compare_3d(a, b), b, a)
    _print(results, comparisons)
    payload = {
        "mesh_convergence": results,
        "vs_3d": {f"{h * 1e6:g}um": c[0] for h, c in comparisons.items()},
    }
    (args.out / "convergence.json").write_text(json.dumps(payload, indent=2) + "\n")
    if args.figures is not None:
        _figures(results, runs, comparisons, args.figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
