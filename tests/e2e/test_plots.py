"""``ancm plot`` draws what a run computed: the figures of a short ANCM run, read back from
the matplotlib objects (titles, axis labels, curves and their data)."""

from __future__ import annotations

import numpy as np
import pytest

from ancm_fenicsx.cli import main as cli_main
from ancm_fenicsx.config import load_case
from ancm_fenicsx.io.results import empirical_peak_force_N, load_history
from ancm_fenicsx.plots.style import time_ms
from ancm_fenicsx.runner import run
from tests.conftest import REPO
from tests.e2e.test_run import COARSE

pytestmark = pytest.mark.serial  # rank 0 alone plots: nothing of it is parallel


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """Case 1 on the coarse quarter block to 0.5 ms (past the experiment's 0.45 ms peak)."""
    out = tmp_path_factory.mktemp("plot") / "case1-ancm"
    case = load_case(REPO / "cases/case1.toml", [*COARSE, "run.quarter=true"])
    from mpi4py import MPI

    run(case.with_overrides({"run.end_time_s": 5e-4}), "ancm", out, MPI.COMM_WORLD, verbose=False)
    return out


def test_the_force_figure_shows_the_runs_forces(short_run, saved_figures, capsys):
    assert cli_main(["plot", str(short_run), "--out", str(short_run / "figs")]) == 0
    assert "wrote" in capsys.readouterr().out
    assert (short_run / "figs/force.png").stat().st_size > 0
    (ax,) = saved_figures["force.png"]
    assert ax["xlabel"] == "time since impact T [ms]" and ax["ylabel"] == "contact force F [N]"
    assert ax["suptitle"].startswith("ANCM contact force (") and "E = 47,400 Pa" in ax["suptitle"]
    h = load_history(short_run)
    a = h["attrs"]
    f_emp = empirical_peak_force_N(
        a["droplet.density_kg_m3"], a["droplet.speed_m_s"], a["droplet.radius_m"]
    )
    empirical = "empirical peak 3.36 $\\rho U_0^2 R_0^2$"
    # one legend for the figure, outside the data, with every curve of the panel
    assert ax["legend"] == [] and ax["figure_legend"] == ax["labels"] == [
        "eq. (4), analytical",
        "ANCM: surface force",
        "ANCM: applied load",
        empirical,
        "experiment's peak, 0.45 ms",
    ]
    # the curves are the history's series against the time since impact, in ms
    for label, series in (
        ("ANCM: surface force", "force/surface"),
        ("ANCM: applied load", "force/applied"),
    ):
        x, y = ax["data"][label]
        np.testing.assert_array_equal(x, time_ms(h))
        np.testing.assert_array_equal(y, h[series])
    x, y = ax["data"]["eq. (4), analytical"]
    np.testing.assert_array_equal(y, h["force/analytical"])
    assert np.all(np.asarray(ax["data"][empirical][1]) == f_emp)  # a horizontal line


def test_the_displacement_figure_has_one_curve_per_probe(short_run, saved_figures):
    assert cli_main(["plot", str(short_run), "--out", str(short_run / "figs")]) == 0
    (ax,) = saved_figures["displacement.png"]
    assert ax["ylabel"] == "$u_z$ [µm] (+ = depression)" and ax["title"] == "ANCM"
    h = load_history(short_run)
    radii = h["probes/radius"]
    assert ax["figure_legend"] == ax["labels"] == [f"r = {r * 1e3:.1f} mm" for r in radii]
    for j, r in enumerate(radii):  # u_z in um at each probe radius
        _, y = ax["data"][f"r = {r * 1e3:.1f} mm"]
        np.testing.assert_allclose(y, h["probes/uz"][:, j] * 1e6, rtol=1e-15)
    # the centre is depressed by the impact (positive u_z, the sign convention)
    assert ax["data"]["r = 0.0 mm"][1].max() > 0
