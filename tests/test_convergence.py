"""The three-grid estimate against Celik et al. (2008)'s worked example and exact sequences."""

from __future__ import annotations

import math

import pytest

from ancm_fenicsx.convergence import SAFETY_FACTOR, convergence_table, grid_convergence


def test_celik_et_al_2008_table_1_is_reproduced():
    # J. Fluids Eng. 130 (2008) 078001, Table 1, phi = reattachment length: N = 18000, 8000,
    # 4500 cells of a 2D grid (h ~ N^-1/2, r21 = 1.5, r32 = 1.333); published to their digits:
    # p = 1.53, phi_ext = 6.1685, e_ext^21 = 1.7 %, GCI_fine^21 = 2.2 %
    h = [(1 / n) ** 0.5 for n in (18000, 8000, 4500)]
    r = grid_convergence(h, [6.063, 5.972, 5.863])
    assert r.kind == "monotonic"
    assert r.order == pytest.approx(1.53, abs=0.005)
    assert r.extrapolated == pytest.approx(6.1685, abs=5e-5)
    assert r.relative_error[0] == pytest.approx(0.017, abs=5e-4)
    assert r.gci_fine == pytest.approx(0.022, abs=5e-4)


@pytest.mark.parametrize("p", [1.0, 2.0, 3.5])
@pytest.mark.parametrize("h", [(1.0, 2.0, 4.0), (1 / 32, 1 / 24, 1 / 16)])
def test_an_exact_power_law_gives_its_order_and_limit(p, h):
    f0, c = 0.0235, -0.7  # f = f0 + c h^p exactly
    r = grid_convergence(h, [f0 + c * x**p for x in h])
    assert r.order == pytest.approx(p, rel=1e-9)
    assert r.extrapolated == pytest.approx(f0, rel=1e-9)
    # with exact data the GCI is the safety factor times the fine grid's true error
    f1 = f0 + c * h[0] ** p
    assert r.gci_fine == pytest.approx(SAFETY_FACTOR * abs(f1 - f0) / abs(f1), rel=1e-8)


def test_oscillatory_and_exact_sequences_are_labelled_not_extrapolated():
    r = grid_convergence([1, 2, 4], [1.0, 1.1, 0.95])
    assert r.kind == "oscillatory" and math.isnan(r.order) and math.isnan(r.extrapolated)
    r = grid_convergence([1, 2, 4], [1.0, 1.0, 1.2])
    assert r.kind == "exact" and r.extrapolated == 1.0 and r.gci_fine == 0.0


@pytest.mark.parametrize("h", [(2, 1, 4), (1, 1, 2), (0, 1, 2), (1, 2)])
def test_grids_must_be_three_and_refined(h):
    with pytest.raises(ValueError):
        grid_convergence(h, [1.0, 2.0, 3.0][: len(h)])


def test_convergence_table_of_a_second_order_series():
    # f = 1 + h^2 on four grids given coarsest first: sorted finest first, p = 2, f_ext = 1
    h = [0.8, 0.4, 0.2, 0.1]
    table = convergence_table(h, [{"f": 1 + x * x, "g": 2.0} for x in h], size_key="dx_m")
    f = table["f"]
    assert f["dx_m"] == [0.1, 0.2, 0.4, 0.8] and f["values"][0] == 1.01
    assert f["kind"] == "monotonic"
    assert f["order"] == pytest.approx(2.0, rel=1e-9)
    assert f["extrapolated"] == pytest.approx(1.0, rel=1e-12)
    assert table["g"]["kind"] == "exact"
