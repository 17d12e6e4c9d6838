"""Mesh convergence of ANCM on the axisymmetric substrate, and its agreement with the 3D block.

    python benchmarks/axisymmetric_convergence.py --out results/axisymmetric \\
        [--h 250e-6 125e-6 62.5e-6 31.25e-6] [--cases case1 case5] \\
        [--three-d results/case1-ancm ...] [--figures docs/figures/axisymmetric]

Runs every case with ``ancm`` on the axisymmetric substrate at each face element size h
(``h_bottom_m = 1.6 h``, the paper's 200/125, capped at R0/4 = 375 um, the case check's
limit, so the 250 um grid's bottom is 375 um), with the automatic step (0.9 x the stable
limit), and reports for every run: each probe's largest depression and its time, the paper's
initial elevation at r = 1 mm and the centre oscillation (amplitude and period, below); for
the three finest grids the observed order, the Richardson-extrapolated value and the
fine-grid GCI (:mod:`ancm_fenicsx.study.convergence`). Finished runs in ``--out`` are reused.

The centre oscillation: u_z(r = 0) less its 0.3 ms moving average, over 0.6-1.2 ms (while the
load acts); amplitude = half its peak-to-peak, period = twice the mean spacing of its zero
crossings.

``--three-d DIR ...``: 3D runs of case 1 with ``ancm`` (e.g. ``tools/run-reference.sh``'s
``results/case1-ancm``), each compared with the axisymmetric run at its face element size: the
relative L2 difference to 3 ms of the probes at r = 0.5, 1.0, 1.5, 2.0 mm and of the surface
force, and both peaks.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ancm_fenicsx.io.results import load_history, moving_average  # noqa: E402
from ancm_fenicsx.study.convergence import convergence_table  # noqa: E402
from ancm_fenicsx.study.limit import initial_elevation, max_depression, probe_series  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PROBES_M = (0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3)
#: the window of the centre oscillation [s] and the moving average it is taken about [s]
WINDOW_S, AVERAGE_S = (0.6e-3, 1.2e-3), 0.3e-3


def run_case(name: str, h_m: float, out: Path, comm) -> Path:
    """The axisymmetric ``ancm`` run of cases/NAME.toml at face element size ``h_m``."""
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.runner import run

    folder = out / f"{name}-h{h_m * 1e6:g}um"
    summary = folder / "summary.json"
    done = comm.bcast(summary.exists() and json.loads(summary.read_text())["complete"], root=0)
    if not done:
        overrides = [
            'substrate.geometry="axisymmetric"',
            f"substrate.h_top_m={h_m!r}",
            f"substrate.h_bottom_m={min(1.6 * h_m, 375e-6)!r}",
            "run.dt_s=0",
            "run.output_times_s=[]",
        ]
        case = load_case(REPO / "cases" / f"{name}.toml", overrides)
        start = time.perf_counter()
        run(case, "ancm", folder, comm, verbose=False)
        if comm.rank == 0:
            print(f"  {folder.name}: {time.perf_counter() - start:.1f} s", flush=True)
    return folder


def centre_oscillation(t_s: np.ndarray, u_m: np.ndarray) -> tuple[float, float]:
    """(amplitude [m], period [s]) of u less its moving average in :data:`WINDOW_S`."""
    k = int(round(AVERAGE_S / (t_s[1] - t_s[0]))) | 1
    residual = u_m - np.convolve(u_m, np.ones(k) / k, mode="same")
    inside = (t_s > WINDOW_S[0]) & (t_s < WINDOW_S[1])
    r, t = residual[inside], t_s[inside]
    crossings = t[np.flatnonzero(np.diff(np.sign(r)) != 0)]
    period = 2.0 * float(np.mean(np.diff(crossings))) if crossings.size > 2 else float("nan")
    return 0.5 * float(np.ptp(r)), period


def metrics(folder: Path) -> dict[str, float]:
    """The convergence metrics of one run (SI units)."""
    history = load_history(folder)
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


def compare_3d(three_d: Path, axi: Path) -> dict[str, float]:
    """Relative L2 differences (on the 3D run's times, to its end) of the probes and the
    surface force, as recorded and as 0.1 ms moving averages (the package's one smoothing,
    which removes the grid's shear mode: its period is 0.09 ms at 125 um and shorter below)."""
    a, b = load_history(three_d), load_history(axi)
    t = a["time"]
    out = {}
    for name, (ya, yb) in {
        **{f"probe_{r * 1e3:g}mm": (probe_series(a, r), probe_series(b, r)) for r in PROBES_M},
        "probe_0mm": (probe_series(a, 0.0), probe_series(b, 0.0)),
        "surface_force": (a["force/surface"], b["force/surface"]),
    }.items():
        yb = np.interp(t, b["time"], yb)
        out[f"{name}_L2"] = _l2(ya, yb)
        out[f"{name}_L2_0p1ms_avg"] = _l2(moving_average(t, ya, 1e-4), moving_average(t, yb, 1e-4))
    fa, fb = a["force/surface"], np.interp(t, b["time"], b["force/surface"])
    out["peak_surface_force_3d_N"], out["peak_surface_force_axi_N"] = (
        float(fa.max()),
        float(fb.max()),
    )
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
    for row, (name, folders) in enumerate(runs.items()):
        for h_m, folder in sorted(folders.items(), reverse=True):
            hist = load_history(folder)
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
    for h, (_, axi, three_d) in comparisons.items():
        a, b = load_history(three_d), load_history(axi)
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
    runs = {name: {h: run_case(name, h, args.out, comm) for h in args.h} for name in args.cases}
    if comm.rank != 0:
        return 0
    results = {
        name: convergence_table(list(folders), [metrics(f) for f in folders.values()])
        for name, folders in runs.items()
    }
    comparisons = {}
    for three_d in args.three_d:
        h_3d = float(load_history(three_d)["attrs"]["substrate.h_top_m"])
        axi = run_case("case1", h_3d, args.out, MPI.COMM_SELF)
        comparisons[h_3d] = (compare_3d(three_d, axi), axi, three_d)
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
