"""The three-grid estimate against Celik et al. (2008)'s worked example and exact sequences."""

from __future__ import annotations

import math

import pytest

from ancm_fenicsx.study.convergence import (
    SAFETY_FACTOR,
    coarsest_converged,
    convergence_table,
    grid_convergence,
    reference_value,
)

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial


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


# ------------------------------------------------------------------ choosing the resolution
DX = [1.5e-3 / 16, 1.5e-3 / 24, 1.5e-3 / 32]


def _table(**metrics):
    return convergence_table(DX, [{k: v[i] for k, v in metrics.items()} for i in range(3)], "dx_m")


@pytest.mark.parametrize("coarse_error, chosen", [(0.06, DX[1]), (0.04, DX[0])])
def test_the_coarsest_spacing_within_tolerance_of_the_richardson_value(coarse_error, chosen):
    # f = 1 + C dx^2 exactly: the extrapolation is 1 and the errors are C dx^2; with 6 % at
    # R0/16 the error at R0/24 is 6 % x (16/24)^2 = 2.7 %: R0/24 is the coarsest within 5 %
    C = coarse_error / DX[0] ** 2
    t = _table(f=[1.0 + C * dx**2 for dx in DX])
    choice = coarsest_converged({"run": t}, 0.05)
    assert choice["dx_m"] == pytest.approx(chosen) and choice["every_metric_converged"]
    assert choice["per_metric"]["run:f"]["errors"][-1] == pytest.approx(coarse_error, rel=1e-9)


def test_a_magnitude_extrapolated_below_zero_is_not_converged():
    # case 3's initial elevation at r = 1 mm (R0/16, 24, 32 in um): order 0.49, limit < 0
    t = _table(elevation=[48.0, 38.2, 30.4], peak=[0.02122, 0.02165, 0.02172])
    ref, why = reference_value(t["elevation"], 0.05)
    assert ref is None and "asymptotic" in why
    choice = coarsest_converged({"case3": t}, 0.05)
    assert set(choice["unconverged"]) == {"case3:elevation"}
    assert not choice["every_metric_converged"] and choice["dx_m"] == pytest.approx(DX[0])


@pytest.mark.parametrize("values, converged", [([1.02, 0.99, 1.0], True), ([1.2, 0.9, 1.0], False)])
def test_an_oscillating_metric_is_judged_by_its_half_range(values, converged):
    # coarsest first in `values`: half ranges 1.5 % and 15 % of the finest
    t = _table(f=values)
    ref, _ = reference_value(t["f"], 0.05)
    assert (ref == 1.0) if converged else (ref is None)
    choice = coarsest_converged({"run": t}, 0.05)
    assert choice["every_metric_converged"] is converged


def test_skipped_metrics_do_not_select():
    t = _table(f=[1.0 + 0.04 * (dx / DX[0]) ** 2 for dx in DX], time=[1.0, 0.5, 2.0])
    choice = coarsest_converged({"run": t}, 0.05, skip=("time",))
    assert choice["every_metric_converged"] and choice["dx_m"] == pytest.approx(DX[0])


# ------------------------------------------------------------------ cases the mutants showed
def test_an_exact_sequence_has_no_error_and_the_estimate_is_frozen():
    import dataclasses

    r = grid_convergence([1, 2, 4], [3.0, 3.0, 3.5])
    assert r.kind == "exact" and r.relative_error == (0.0, 0.0, 0.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.order = 2.0


@pytest.mark.parametrize("h, f", [((1, 2, 2), (1.0, 2.0, 3.0)), ((1, 2, 4), (1.0, 2.0))])
def test_equal_grids_and_missing_values_are_refused(h, f):
    with pytest.raises(ValueError):
        grid_convergence(h, f)


def test_two_coarse_grids_that_agree_are_not_a_monotonic_sequence():
    # e32 = 0 with e21 != 0: no order can be fitted
    r = grid_convergence([1, 2, 4], [1.0, 1.1, 1.1])
    assert r.kind == "oscillatory" and math.isnan(r.extrapolated)


def test_the_half_range_is_of_the_three_finest_over_the_finest():
    # finest first 2.0, 2.3, 1.8 (then a far coarser 0.5): half range (2.3 - 1.8) / 2 / 2.0
    sizes = [DX[2], DX[1], DX[0], 2 * DX[0]]
    t = convergence_table(sizes, [{"f": v} for v in (2.0, 2.3, 1.8, 0.5)], "dx_m")["f"]
    assert t["kind"] == "oscillatory"
    ref, why = reference_value(t, 0.2)
    assert ref == 2.0 and why == "finest (oscillatory, half range 12.5%)"
    ref, why = reference_value(t, 0.12)
    assert ref is None and why == "oscillatory, half range 12.5% of the finest"


def test_the_errors_are_relative_to_the_reference_and_stop_at_the_first_failure():
    # oscillatory, reference the finest 2.5 (half range 3.5 %): errors 0, 7 %, 3 % (finest
    # first): the middle spacing fails, so the coarsest does not count although within 5 %
    t = _table(f=[2.5 * 1.03, 2.5 * 1.07, 2.5])  # coarsest first
    choice = coarsest_converged({"run": t}, 0.05)
    errors = choice["per_metric"]["run:f"]["errors"]
    assert errors == pytest.approx([0.0, 0.07, 0.03], abs=1e-12)
    assert choice["dx_m"] == pytest.approx(DX[2])


def test_a_metric_off_at_the_finest_spacing_is_unconverged_with_its_error():
    # f = 2 (1 + C dx^2), 30 % off at R0/16: 7.5 % at R0/32, beyond 5 % everywhere
    C = 0.3 / DX[0] ** 2
    t = _table(f=[2.0 * (1.0 + C * dx**2) for dx in DX])
    choice = coarsest_converged({"run": t}, 0.05)
    assert choice["dx_m"] is None and not choice["every_metric_converged"]
    assert choice["unconverged"] == {"run:f": "Richardson (p = 2.00): the finest is 7.5% off"}


def test_a_skipped_metric_first_still_lets_the_others_select():
    t = _table(time=[1.0, 0.5, 2.0], f=[1.0 + 0.04 * (dx / DX[0]) ** 2 for dx in DX])
    choice = coarsest_converged({"run": t}, 0.05, skip=("time",))
    assert choice["dx_m"] == pytest.approx(DX[0]) and set(choice["per_metric"]) == {"run:f"}


def test_an_unconverged_metric_first_does_not_hide_the_others():
    t = _table(elevation=[48.0, 38.2, 30.4], peak=[0.02122, 0.02165, 0.02172])
    choice = coarsest_converged({"case3": t}, 0.05)
    assert "asymptotic" in choice["unconverged"]["case3:elevation"]
    assert set(choice["per_metric"]) == {"case3:peak"}


def test_a_metric_that_changes_sign_is_judged_by_the_finest_value():
    # finest first 0.1, -0.2, -0.5: monotonic, extrapolated of the finest's sign (positive):
    # a Richardson reference although the coarser solutions are negative
    t = convergence_table(DX, [{"f": v} for v in (-0.5, -0.2, 0.1)], "dx_m")["f"]
    assert t["kind"] == "monotonic" and t["extrapolated"] > 0
    ref, why = reference_value(t, 0.05)
    assert ref == t["extrapolated"] and why.startswith("Richardson")


@pytest.mark.parametrize(
    "values",
    [
        (0.023239, 0.023572, 0.023963),  # the ring droplet's averaged peak, R0/128, 96, 48
        (0.3001, 0.2998, 0.2994),  # its impulse to 0.35 ms / (m U0)
    ],
)
def test_no_finite_order_is_reported_not_raised(values):
    # Refinement ratios r21 = 4/3, r32 = 2: any order p > 0 needs e32/e21 >= ln 2 / ln(4/3)
    # = 2.41, and these have 1.17 and 1.33 (not in the asymptotic range), so Celik's eq. (3)
    # has no positive solution and its iteration runs away (r^p overflowed before MAX_ORDER).
    # The estimate says so instead of raising, and no extrapolated value is claimed.
    r0 = 1.5e-3
    g = grid_convergence([r0 / 128, r0 / 96, r0 / 48], values)
    assert g.kind == "no order"
    assert math.isnan(g.order) and math.isnan(g.extrapolated) and math.isnan(g.gci_fine)
