"""Every figure of ``plots`` from a synthetic study: no two texts overlap, none leaves the
canvas, no legend lies on the data (:func:`~ancm_fenicsx.plots.layout.layout_problems`); the
checker itself fails the old single-axis Fig. 12 layout. Serial: the figures are rank 0's."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ancm_fenicsx.plots import loads as L
from ancm_fenicsx.plots import run as R
from ancm_fenicsx.plots import study as F
from ancm_fenicsx.plots import style as S
from ancm_fenicsx.plots.layout import layout_problems
from ancm_fenicsx.study import comparison as C
from ancm_fenicsx.study.limit import error_limits
from ancm_fenicsx.study.report import load_study
from tests.plots.synthetic import MODULI_PA, make_study

pytestmark = pytest.mark.serial  # figures are drawn on rank 0 alone


@pytest.fixture(scope="module")
def groups(tmp_path_factory):
    """The synthetic study's complete runs, ``[{model: RunResult}, ...]`` stiffest first."""
    out = make_study(tmp_path_factory.mktemp("study"), interrupted=False)
    return list(load_study(out).values())


@pytest.fixture
def checked(monkeypatch):
    """Every figure saved through :func:`style.save` is checked first; its problems kept."""
    found: dict[str, list[str]] = {}
    save = S.save

    def checking_save(fig, path):
        found[str(path)] = layout_problems(fig)
        return save(fig, path)

    monkeypatch.setattr(S, "save", checking_save)
    return found


class _Disk:
    """A uniform pressure p0 on r <= R0 for 0 <= t <= t1: force pi R0^2 p0, impulse x t1."""

    def __init__(self, radius_m: float, p0_Pa: float, t1_s: float):
        self.radius_m, self.p0_Pa, self.t1_s = radius_m, p0_Pa, t1_s

    def pressure_Pa(self, r_m, t_s, out=None):
        on = (np.asarray(r_m) <= self.radius_m) & (0.0 <= t_s <= self.t1_s)
        return np.where(on, self.p0_Pa, 0.0)

    def support_radius_m(self, t_s):
        return self.radius_m if 0.0 <= t_s <= self.t1_s else 0.0


def _error_limits(groups):
    out = {}
    for variant in ("ancm", "ancm-rw", "ancm-ga"):
        E, errors = C.error_values([(g[variant], g["sph"]) for g in groups])
        out[variant] = {
            m: el for m, el in error_limits(E, errors).items() if not isinstance(el, str)
        }
    return out


def _limit(groups, path):
    pairs = [(g["ancm"], g["sph"]) for g in groups]
    E, values = C.limit_values(pairs)
    return F.fig_limit(E, values, {m: "no crossing" for m in values}, path)


def _loads(groups, path):
    d = {"radius_m": 1.5e-3, "speed_m_s": 2.0, "density_kg_m3": 815.546}
    t1 = 1.0e-3
    loads = {
        "ancm": ("disk A", _Disk(d["radius_m"], 3000.0, t1)),
        "ancm-rw": ("disk B", _Disk(0.5 * d["radius_m"], 6000.0, 0.5 * t1)),
    }
    maps = L.load_maps(loads, *d.values(), t_end_nondim=2.0, n_t=60, n_r=40, n_quadrature=201)
    return L.fig_loads(maps, path)


#: name -> draws one figure of the synthetic study into ``path``
FIGURES = {
    "plot_forces": lambda g, p: R.plot_forces(
        {m.upper(): r.history for m, r in g[0].items()}, p, "all models"
    ),
    "plot_forces_one_run": lambda g, p: R.plot_forces({"ANCM": g[0]["ancm"].history}, p),
    "plot_displacements": lambda g, p: R.plot_displacements(
        {m.upper(): r.history for m, r in g[0].items()}, p
    ),
    "plot_displacements_one_run": lambda g, p: R.plot_displacements(
        {"SPH": g[0]["sph"].history}, p
    ),
    "fig_force_case1": lambda g, p: F.fig_force_case1(g[0]["ancm"], g[0]["sph"], p),
    "fig_displacement": lambda g, p: F.fig_displacement(g[0]["ancm"], g[0]["sph"], p),
    "fig_forces_by_case": lambda g, p: F.fig_forces_by_case(
        [x["sph"] for x in g], p, "SPH: contact force, all cases"
    ),
    "fig_r1_by_case": lambda g, p: F.fig_r1_by_case(g, p),
    "fig_sections": lambda g, p: F.fig_sections(
        [(f"{x['ancm'].spec.label}, 1000 µs", x["ancm"], x["sph"], 1.0e-3) for x in g], "u_z", p
    ),
    "fig_sections_von_mises": lambda g, p: F.fig_sections(
        [("1000 µs", g[0]["ancm"], g[0]["sph"], 1.0e-3)], "von_mises", p
    ),
    "fig_limit": _limit,
    "fig_error_limits": lambda g, p: F.fig_error_limits(_error_limits(g), p),
    "fig_loads": _loads,
}


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_each_figure_has_no_overlapping_text(name, groups, checked, tmp_path):
    path = FIGURES[name](groups, tmp_path / f"{name}.png")
    assert path.is_file() and path.stat().st_size > 10_000
    assert checked == {str(path): []}, checked


def _old_fig12(groups):
    """The old Fig. 12 layout, reduced: every case and model on one axis (colour = case, line
    style = model), an inset over the curves, the legend over the data, a long title."""
    plt = S.pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 4.4), dpi=150)
    inset = ax.inset_axes([0.58, 0.08, 0.38, 0.36])
    for k, g in enumerate(groups * 3):  # 9 "cases" x 4 models = 36 curves
        for model, r in g.items():
            t, u = S.time_ms(r.history), r.history["probes/uz"][:, 2] * 1e6
            ls = {"sph": "-", "ancm": "--", "ancm-rw": "-.", "ancm-ga": ":"}[model]
            label = f"{model.upper()}: case{k} (E = {r.youngs_modulus_Pa:,.0f} Pa)"
            ax.plot(t, u, ls, color=f"C{k}", label=label)
            inset.plot(t[t <= 0.4], u[t <= 0.4], ls, color=f"C{k}")
    inset.set_title("start of impact", fontsize=7)
    inset.tick_params(labelsize=6)
    ax.set_xlabel("time since impact T [ms]")
    ax.set_ylabel("$u_z$ at r = 1.0 mm [µm]  (positive = depression)")
    ax.set_title(
        "Vertical displacement at r = 1.0 mm: SPH solid, ANCM dashed, ANCM-RW dash-dotted, "
        "ANCM-GA dotted",
        fontsize=9,
    )
    ax.legend(fontsize=5, loc="upper left", ncol=2)
    fig.tight_layout()
    return fig


def test_the_checker_fails_the_old_fig12_layout(groups):
    """The negative case: the old layout's faults are each detected: the title runs off the
    canvas and the 36-entry legend lies on the data."""
    fig = _old_fig12(groups)
    problems = layout_problems(fig)
    S.pyplot().close(fig)
    assert any(p.startswith("outside the") and "title" in p for p in problems), problems
    assert any(p.startswith("legend over the data") for p in problems), problems


@pytest.mark.parametrize(
    "fault", ["two texts on each other", "a label off the canvas", "a legend on the data"]
)
def test_the_checker_reports_each_fault(fault):
    plt = S.pyplot()
    fig, ax = plt.subplots(figsize=(4, 3), layout="constrained")
    ax.plot([0, 1], [0, 1], label="a line")
    if fault == "two texts on each other":
        ax.text(0.5, 0.5, "first text")
        ax.text(0.5, 0.5, "second text")
        expected = "overlap:"
    elif fault == "a label off the canvas":
        fig.text(0.9, 0.5, "a figure text that runs far beyond the right edge")
        expected = "outside the"
    else:
        ax.legend(loc="center")
        expected = "legend over the data"
    problems = layout_problems(fig)
    plt.close(fig)
    assert [p.split(" ")[0] for p in problems] == [expected.split(" ")[0]], problems


def test_the_checker_passes_a_plain_figure():
    plt = S.pyplot()
    fig, ax = plt.subplots(figsize=(4, 3), layout="constrained")
    ax.plot([0, 1], [0, 1])
    ax.set(xlabel="x [m]", ylabel="y [m]", title="a line")
    assert layout_problems(fig) == []
    plt.close(fig)


def test_error_bars_are_drawn_where_given(groups, monkeypatch, tmp_path):
    """``error_bars`` of one variant and metric: that curve alone carries y error bars."""
    limits = _error_limits(groups)
    bars = {"ancm": {"peak_force": [0.01] * len(MODULI_PA)}}
    seen = {}
    monkeypatch.setattr(S, "save", lambda fig, path: seen.setdefault("fig", fig) and path)
    F.fig_error_limits(limits, tmp_path / "e.png", error_bars=bars)
    fig = seen["fig"]
    with_bars = [
        (ax.get_title().split("\n")[0], c.get_label())
        for ax in fig.axes
        for c in ax.containers
        if getattr(c, "has_yerr", False)
    ]
    assert with_bars == [(C.ERROR_METRICS["peak_force"], "ANCM")]
    S.pyplot().close(fig)


def test_load_maps_integrate_force_and_impulse():
    """A uniform disk p0 on R for 0 <= t <= t1: F = pi R^2 p0 and impulse F t1 / (m U0)
    exactly; the trapezoidal quadrature is exact for it but for the step at t1, which the
    time grid resolves to one interval (4 x 60 samples over 2 R0/U0: measured 0.21 %)."""
    d = (1.5e-3, 2.0, 815.546)
    radius, p0, t1 = 1.5e-3, 3000.0, 0.5e-3
    maps = L.load_maps({"ancm": ("disk", _Disk(radius, p0, t1))}, *d, t_end_nondim=2.0, n_t=60)
    m = maps["ancm"]
    f_scale = d[2] * d[1] ** 2 * d[0] ** 2
    on = m.t_nondim * d[0] / d[1] < t1 * 0.99
    np.testing.assert_allclose(m.force_nondim[on], math.pi * radius**2 * p0 / f_scale, rtol=1e-12)
    m_u0 = d[2] * 4.0 / 3.0 * math.pi * d[0] ** 3 * d[1]
    assert m.impulse_per_mU0 == pytest.approx(math.pi * radius**2 * p0 * t1 / m_u0, rel=0.01)


def test_the_analytical_load_carries_1_70_m_u0():
    """Eqs. (2)-(3) integrated over r and t by :func:`load_maps` against the closed-form
    impulse of eq. (4) up to the end time (``AnalyticalLoad.impulse_N_s``): the quadrature
    (2001 radii, 1600 times) agrees to 0.3 % (measured 0.028 %), and the value is 1.70."""
    from ancm_fenicsx.loads.analytical import AnalyticalLoad

    d = (1.5e-3, 2.0, 815.546)
    load = AnalyticalLoad(*d, end_time_nondim=1.8533333333333333)
    maps = L.load_maps({"ancm": ("eqs. (2)-(3)", load)}, *d, t_end_nondim=2.0)
    m_u0 = d[2] * 4.0 / 3.0 * math.pi * d[0] ** 3 * d[1]
    closed = load.impulse_N_s() / m_u0
    assert maps["ancm"].impulse_per_mU0 == pytest.approx(closed, rel=3e-3)
    assert round(closed, 2) == 1.70
