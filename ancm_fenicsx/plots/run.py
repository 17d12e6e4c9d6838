"""Figures in the style of the paper, made after a run from its ``history.h5`` (rank 0 only).

``ancm plot results/case1-ancm [results/case1-sph ...] [--out DIR]`` writes ``force.png`` (the
paper's Fig. 4: one panel per run, its applied and surface (or averaged contact) force with
eq. (4), the empirical peak and the experiment's peak time) and ``displacement.png`` (Fig. 6:
u_z at the probe radii, positive = depression; several runs: one panel per radius).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ancm_fenicsx.io.results import (
    FORCE_WINDOW_S,
    empirical_peak_force_N,
    load_history,
    moving_average,
)
from ancm_fenicsx.plots import style as S

__all__ = ["main", "plot_displacements", "plot_forces"]


def _model(h: dict) -> str:
    return str(h["attrs"].get("model", "ancm"))


def _force_panel(ax, label: str, h: dict) -> None:
    """One run's contact force with eq. (4), the empirical peak and the experiment's time."""
    ref = S.REFERENCE
    t = S.time_ms(h)
    ax.plot(h["time"] * 1e3, h["force/analytical"], **ref["eq4"], label="eq. (4), analytical")
    style = S.model_style(_model(h))
    name = _model(h).upper()
    if "droplet/momentum_z" in h:  # SPH: the raw force carries lattice-layer spikes
        f = h["force/applied"]
        ax.plot(t, f, color=style["color"], lw=0.5, alpha=0.3, label=f"{name}: contact (raw)")
        f_avg = moving_average(h["time"], f, FORCE_WINDOW_S)
        ax.plot(t, f_avg, **style, label=f"{name}: contact, 0.1 ms average")
    else:
        ax.plot(t, h["force/surface"], **style, label=f"{name}: surface force")
        ax.plot(
            t,
            h["force/applied"],
            color=style["color"],
            lw=0.7,
            alpha=0.45,
            label=f"{name}: applied load",
        )
    a = h["attrs"]
    f_emp = empirical_peak_force_N(
        a["droplet.density_kg_m3"], a["droplet.speed_m_s"], a["droplet.radius_m"]
    )
    ax.axhline(f_emp, **ref["empirical"], label="empirical peak 3.36 $\\rho U_0^2 R_0^2$")
    if S.EXPERIMENT_PEAK_TIME_S < h["time"][-1]:
        ax.axvline(
            S.EXPERIMENT_PEAK_TIME_S * 1e3, **ref["experiment"], label="experiment's peak, 0.45 ms"
        )
    ax.set_title(label)


def plot_forces(runs: dict[str, dict], path: str | Path, title: str = "") -> Path:
    """Contact force against time (paper Fig. 4): one panel per run (label -> history),
    shared axes, eq. (4) in each, one legend below."""
    n = len(runs)
    fig, axes = S.panels(n, min(n, 2), height_in=2.6, legend_rows=2)
    for ax, (label, h) in zip(axes, runs.items(), strict=True):
        _force_panel(ax, label, h)
    last = max(float(h["time"][-1]) for h in runs.values()) * 1e3
    axes[0].set_xlim(0, last)
    S.label_axes(axes, S.LABELS["time"], S.LABELS["force"])
    fig.suptitle(title or "Contact force on the impact face")
    S.figure_legend(fig, *S.unique_handles(axes))
    return S.save(fig, path)


def plot_displacements(runs: dict[str, dict], path: str | Path, title: str = "") -> Path:
    """u_z at the probe radii against time (paper Fig. 6). One run: one panel, a colour per
    radius; several: one panel per probe radius, the models in their colours and line styles."""
    first = next(iter(runs.values()))
    radii = [float(r) for r in first["probes/radius"]]
    if len(runs) == 1:
        fig, axes = S.panels(1, 1, height_in=2.8, legend_rows=2)
        for j, r in enumerate(radii):
            color = S.SEQUENCE_COLORS[j % len(S.SEQUENCE_COLORS)]
            u = first["probes/uz"][:, j] * 1e6
            axes[0].plot(S.time_ms(first), u, color=color, lw=1.3, label=f"r = {r * 1e3:.1f} mm")
        axes[0].set_title(next(iter(runs)))
    else:
        fig, axes = S.panels(len(radii), min(len(radii), 3), legend_rows=1)
        for ax, r in zip(axes, radii, strict=True):
            for label, h in runs.items():
                j = int(np.argmin(np.abs(np.asarray(h["probes/radius"]) - r)))
                u = h["probes/uz"][:, j] * 1e6
                ax.plot(S.time_ms(h), u, **S.model_style(_model(h)), label=label)
            ax.set_title(f"r = {r * 1e3:.1f} mm")
    for ax in axes:
        ax.axhline(0.0, **S.REFERENCE["zero"])
    S.label_axes(axes, S.LABELS["time"], S.LABELS["uz"])
    fig.suptitle(title or "Surface displacement at the probe radii")
    S.figure_legend(fig, *S.unique_handles(axes), ncol=5)
    return S.save(fig, path)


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
