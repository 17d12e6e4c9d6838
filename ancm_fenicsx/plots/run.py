"""Figures in the style of the paper, made after a run from its ``history.h5`` (rank 0 only).

``ancm plot results/case1-ancm [--out DIR]`` writes ``force.png`` (the
paper's Fig. 4: applied, surface and analytical force, the empirical peak and the experiment's
peak time) and ``displacement.png`` (Fig. 6: u_z at the probe radii, positive = depression).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ancm_fenicsx.io.results import (
    FORCE_WINDOW_S,
    empirical_peak_force_N,
    load_history,
    moving_average,
)
from ancm_fenicsx.plots.style import _COLORS, EXPERIMENT_PEAK_TIME_S, pyplot, time_ms

__all__ = ["main", "plot_displacements", "plot_forces"]


def plot_forces(runs: dict[str, dict], path: str | Path, title: str = "") -> Path:
    """Contact force against time (paper Fig. 4) for one or more runs (label -> history)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    first = next(iter(runs.values()))
    t_ms = first["time"] * 1e3
    ax.plot(t_ms, first["force/analytical"], "k:", lw=1.5, label="analytical, eq. (4)")
    styles = iter([("-", "#d62728"), ("--", "#1f77b4"), ("-.", "#2ca02c"), ("-", "#9467bd")])
    for label, h in runs.items():
        ls, col = next(styles)
        t = time_ms(h)
        if "droplet/momentum_z" in h:  # SPH: the raw force carries lattice-layer spikes
            f = h["force/applied"]
            ax.plot(t, f, "-", color=col, lw=0.5, alpha=0.35, label=f"{label}: contact (raw)")
            ax.plot(
                t,
                moving_average(h["time"], f, FORCE_WINDOW_S),
                ls,
                color=col,
                lw=1.8,
                label=f"{label}: contact, 0.1 ms average",
            )
            continue
        ax.plot(t, h["force/surface"], ls, color=col, lw=1.6, label=f"{label}: surface force")
        ax.plot(
            t, h["force/applied"], ls, color=col, lw=0.8, alpha=0.5, label=f"{label}: applied load"
        )
    a = first["attrs"]
    f_emp = empirical_peak_force_N(
        a["droplet.density_kg_m3"], a["droplet.speed_m_s"], a["droplet.radius_m"]
    )
    ax.axhline(
        f_emp,
        color="0.4",
        lw=1.0,
        ls="--",
        label=f"empirical peak 3.36 $\\rho U_0^2 R_0^2$ = {f_emp:.4f} N",
    )
    if EXPERIMENT_PEAK_TIME_S * 1e3 < t_ms[-1]:
        ax.axvline(
            EXPERIMENT_PEAK_TIME_S * 1e3,
            color="0.4",
            lw=1.0,
            ls="-.",
            label="experiment's peak time, 0.45 ms",
        )
    ax.set_xlabel("time since impact T [ms]")
    ax.set_ylabel("contact force F [N]")
    ax.set_xlim(0, t_ms[-1])
    ax.set_title(title or "Contact force on the impact face")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


def plot_displacements(runs: dict[str, dict], path: str | Path, title: str = "") -> Path:
    """u_z at the probe radii against time (paper Fig. 6); one line style per run."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    styles = iter(["-", "--", "-.", ":"])
    for label, h in runs.items():
        ls = next(styles)
        radii = h["probes/radius"]
        for j, r in enumerate(radii):
            ax.plot(
                time_ms(h),
                h["probes/uz"][:, j] * 1e6,
                ls,
                color=_COLORS[j % 6],
                lw=1.4,
                label=f"{label}: r = {r * 1e3:.1f} mm",
            )
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("time since impact T [ms]")
    ax.set_ylabel("vertical displacement $u_z$ [µm]  (positive = depression)")
    ax.set_title(title or "Surface displacement at the probe radii")
    ax.legend(fontsize=7, ncol=2 if len(runs) > 1 else 1, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return Path(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="figures of one or more runs (same case)")
    parser.add_argument("run_dirs", nargs="+")
    parser.add_argument("--out", default=None, help="folder for the PNGs (default: first run)")
    args = parser.parse_args(argv)
    runs = {}
    for run_dir in args.run_dirs:
        h = load_history(run_dir)
        runs[str(h["attrs"].get("model", "ancm")).upper()] = h
    first = next(iter(runs.values()))
    out = Path(args.out or args.run_dirs[0])
    out.mkdir(parents=True, exist_ok=True)
    models = " vs ".join(runs)
    name = first["attrs"].get("case.name", "")
    e = first["attrs"].get("substrate.youngs_modulus_Pa", float("nan"))
    sub = f"{name}, E = {e:,.0f} Pa"
    for p in (
        plot_forces(runs, out / "force.png", f"{models} contact force ({sub})"),
        plot_displacements(runs, out / "displacement.png", f"{models} displacement ({sub})"),
    ):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
