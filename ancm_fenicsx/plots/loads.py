"""The two loads side by side: the paper's Fig. 2 (p against r and t) and their force histories.

:func:`load_maps` samples any :class:`~ancm_fenicsx.loads.base.PressureLoad` (dimensionless,
on the droplet's scales) and integrates its force F(t) = 2 pi int p r dr by the trapezoidal rule
up to the load's support radius at each time (the pressure is finite there: eq. (3) cuts the
load inside the Wagner radius) and its impulse over m U0; :func:`fig_loads` draws the maps in one
colour scale with the forces and eq. (4) below; :func:`loads_figure` does both for a case's
droplet: eqs. (2)-(3) and its ``[load] rigid_wall_table``. This module imports no numba; the
loads it samples may.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ancm_fenicsx.io.results import trapezoid
from ancm_fenicsx.plots import style as S

__all__ = ["LoadMap", "fig_loads", "load_maps", "loads_figure"]


@dataclass(frozen=True)
class LoadMap:
    """A load sampled on the droplet's scales.

    Attributes:
        model: the model that applies it (its colour in the figures).
        title: what the load is.
        t_nondim: times t U0 / R0, shape (nt,).
        r_nondim: radii r / R0, shape (nr,).
        p_nondim: p / (rho U0^2), shape (nt, nr).
        force_nondim: F / (rho U0^2 R0^2) at ``t_nondim`` (quadrature of the pressure).
        impulse_per_mU0: int F dt / (m U0), m = rho (4/3) pi R0^3.
    """

    model: str
    title: str
    t_nondim: np.ndarray
    r_nondim: np.ndarray
    p_nondim: np.ndarray
    force_nondim: np.ndarray
    impulse_per_mU0: float


def _force_N(load, t_s: float, n_r: int) -> float:
    r_sup = float(load.support_radius_m(t_s))
    if r_sup <= 0.0:
        return 0.0
    r = np.linspace(0.0, r_sup, n_r)
    p = np.array(load.pressure_Pa(r, t_s), dtype=float)
    return 2.0 * math.pi * trapezoid(p * r, r)


def load_maps(
    loads: dict[str, tuple[str, object]],
    radius_m: float,
    speed_m_s: float,
    density_kg_m3: float,
    t_end_nondim: float,
    r_end_nondim: float = 1.5,
    n_t: int = 400,
    n_r: int = 200,
    n_quadrature: int = 2001,
) -> dict[str, LoadMap]:
    """Sample loads (``{model: (title, PressureLoad)}``) for :func:`fig_loads`.

    The force quadrature's error: 2001 nodes up to the support radius, the trapezoidal rule's
    O(h^2) on a pressure smooth inside it (eq. (2)'s integrand is finite at eq. (3)'s cut).
    """
    t = np.linspace(0.0, t_end_nondim, n_t)
    r = np.linspace(0.0, r_end_nondim, n_r)
    t0, p0, f0 = radius_m / speed_m_s, density_kg_m3 * speed_m_s**2, density_kg_m3 * speed_m_s**2
    f0 *= radius_m**2
    m_u0 = density_kg_m3 * 4.0 / 3.0 * math.pi * radius_m**3 * speed_m_s
    out = {}
    for model, (title, load) in loads.items():
        p = np.array([np.array(load.pressure_Pa(r * radius_m, tk * t0)) for tk in t]) / p0
        t_fine = np.linspace(0.0, t_end_nondim, 4 * n_t)
        f_fine = np.array([_force_N(load, tk * t0, n_quadrature) for tk in t_fine])
        impulse = trapezoid(f_fine, t_fine * t0) / m_u0
        force = np.interp(t, t_fine, f_fine) / f0
        out[model] = LoadMap(model, title, t, r, p, force, float(impulse))
    return out


def fig_loads(
    maps: dict[str, LoadMap],
    path: str | Path,
    eq4: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> Path:
    """The paper's Fig. 2 for each load side by side (one colour scale, radius across, time up),
    and below them their force histories with eq. (4).

    Args:
        maps: from :func:`load_maps`.
        eq4: ``(t_nondim, f_nondim, impulse_per_mU0)`` of eq. (4) in closed form, or None.
    """
    plt = S.pyplot()
    names = list(maps)
    mosaic = [names, ["force"] * len(names)]
    fig, axd = plt.subplot_mosaic(
        mosaic,
        figsize=(S.PAGE_WIDTH_IN, 6.4),
        layout="constrained",
        height_ratios=(1.5, 1.0),
    )
    values = np.concatenate([m.p_nondim.ravel() for m in maps.values()])
    lo, hi = float(np.percentile(values, 0.5)), float(np.percentile(values[values > 0], 99.5))
    mesh = None
    for k, name in enumerate(names):
        m, ax = maps[name], axd[name]
        ax.grid(False)
        mesh = ax.pcolormesh(
            m.r_nondim,
            m.t_nondim,
            m.p_nondim,
            shading="auto",
            cmap="viridis",
            vmin=min(lo, 0.0),
            vmax=hi,
            rasterized=True,
        )
        ax.set_title(m.title)
        ax.set_xlabel(S.LABELS["r_nondim"])
        if k == 0:
            ax.set_ylabel(S.LABELS["t_nondim"])
        else:
            ax.sharey(axd[names[0]])
            ax.tick_params(labelleft=False)
    cb = fig.colorbar(mesh, ax=[axd[n] for n in names], extend="max", shrink=0.9)
    cb.set_label(S.LABELS["p_nondim"])
    ax = axd["force"]
    for m in maps.values():
        ax.plot(
            m.t_nondim,
            m.force_nondim,
            color=S.model_color(m.model),
            lw=1.4,
            label=f"{m.title}: impulse {m.impulse_per_mU0:.2f} m $U_0$",
        )
    if eq4 is not None:  # on top: it lies on the analytical load's quadrature
        t4, f4, j4 = eq4
        label = f"eq. (4), no end time (impulse to the end time {j4:.2f} m $U_0$)"
        ax.plot(t4, f4, **S.REFERENCE["eq4"], label=label)
    ax.set_xlim(0.0, max(float(m.t_nondim[-1]) for m in maps.values()))
    ax.set_xlabel(S.LABELS["t_nondim"])
    ax.set_ylabel(S.LABELS["f_nondim"])
    ax.set_title("Force on the wall, 2$\\pi\\int p\\, r\\, dr$, and its impulse")
    S.figure_legend(fig, *ax.get_legend_handles_labels(), ncol=1)
    return S.save(fig, path)


def loads_figure(case, path: str | Path, n_t: int = 400) -> Path:
    """:func:`fig_loads` for a case's droplet: eqs. (2)-(3) ending at its ``[load]`` end time,
    and its ``[load] rigid_wall_table`` if it names one (imports the loads, hence numba)."""
    from ancm_fenicsx.loads.analytical import AnalyticalLoad, force_nondim
    from ancm_fenicsx.loads.table import rigid_wall_load

    d = case.droplet
    analytical = AnalyticalLoad.from_case(case)
    loads = {"ancm": ("eqs. (2)-(3)", analytical)}
    t_end = analytical.end_time_nondim
    if case.load.rigid_wall_table:
        table = rigid_wall_load(case.load.rigid_wall_table, d)
        loads["ancm-rw"] = ("rigid-wall SPH table", table)
        t_end = max(t_end, min(table.end_time_s / analytical.time_scale_s, 2.0 * t_end))
    t_end = min(t_end, case.run.end_time_s / analytical.time_scale_s)
    maps = load_maps(loads, d.radius_m, d.speed_m_s, d.density_kg_m3, t_end, n_t=n_t)
    t4 = np.linspace(0.0, t_end, 4 * n_t)
    f4 = force_nondim(t4)
    on = t4 <= analytical.end_time_nondim  # its impulse up to the load's end time
    j4 = trapezoid(f4[on], t4[on]) / (4.0 * math.pi / 3.0)  # int f dt / (m U0), these scales
    return fig_loads(maps, path, (t4, f4, float(j4)))
