"""Sweeps (resumable, on sub-communicators), the study's figures and the critical-E finder."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from ancm_fenicsx.cli import main as cli_main
from ancm_fenicsx.config import CaseError
from ancm_fenicsx.study.comparison import ERROR_METRICS
from ancm_fenicsx.study.limit import (
    NoCrossingError,
    critical_modulus,
    elastic_numbers,
    error_at_elastic_number,
    error_limit,
    error_limits,
    initial_elevation,
    max_depression,
    modulus_at_elastic_number,
)
from ancm_fenicsx.study.study_file import Study
from ancm_fenicsx.study.sweep import SweepError, finished_status, plan, sweep
from tests.conftest import REPO, all_ranks_agree

CASE1 = str(REPO / "cases/case1.toml")
TINY = {
    "substrate.length_m": 8e-3,
    "substrate.width_m": 8e-3,
    "substrate.height_m": 3e-3,
    "substrate.h_top_m": 250e-6,
    "substrate.h_bottom_m": 300e-6,
    "sph.dx_m": 1.875e-4,  # R0/8
    "run.output_times_s": [1e-4],
    "run.dt_s": 1.2e-6,  # fixed: the default step comes from a power iteration (rtol 1e-4)
}
FIGURES = [
    "fig04_force_case1.png",
    "fig05_von_mises_case1.png",
    "fig06_displacement_case1.png",
    "fig09_force_sph.png",
    "fig10_force_ancm.png",
    "fig10ga_force_ancm-ga.png",
    "fig11_displacement_sections.png",
    "fig12_displacement_r1mm.png",
    "limit.png",
    "limit_ancm-ga.png",
    "error_vs_E.png",
    "table.md",
    "table.csv",
    "critical.json",
]


# ------------------------------------------------------------------ the critical-E finder
@pytest.mark.serial
@pytest.mark.parametrize("E_crit", [6000.0, 10000.0, 31000.0])
@pytest.mark.parametrize("slope", [2e-6, -5e-6])
def test_critical_modulus_recovers_a_known_crossing(E_crit, slope):
    # d(E) linear in log E is interpolated exactly: the crossing is recovered to round-off
    E = np.array([47400.0, 20000.0, 12000.0, 10000.0, 4740.0])
    sph = 1e-5 + 0.0 * E
    ancm = sph + slope * np.log(E / E_crit)
    c = critical_modulus(E, ancm, sph)
    assert c.E_crit_Pa == pytest.approx(E_crit, rel=1e-12)
    lo, hi = c.bracket_Pa
    assert lo <= E_crit <= hi and len(c.crossings_Pa) == 1


@pytest.mark.serial
def test_critical_modulus_reports_every_crossing_and_takes_the_highest():
    E = [4740.0, 10000.0, 20000.0, 47400.0]
    c = critical_modulus(E, [1.0, -1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0])
    assert len(c.crossings_Pa) == 2 and c.crossings_Pa[0] > c.crossings_Pa[1]
    assert c.bracket_Pa == (10000.0, 20000.0)
    assert c.E_crit_Pa == pytest.approx(math.sqrt(10000.0 * 20000.0))  # midpoint in log E


@pytest.mark.serial
@pytest.mark.parametrize("offset", [1e-6, -1e-6])
def test_critical_modulus_refuses_inputs_without_a_crossing(offset):
    E = [47400.0, 20000.0, 4740.0]
    sph = [1e-5, 2e-5, 3e-5]
    with pytest.raises(NoCrossingError, match="no crossing"):
        critical_modulus(E, [s + offset for s in sph], sph)


@pytest.mark.serial
@pytest.mark.parametrize(
    "E, a, s",
    [([1e4], [1.0], [0.0]), ([1e4, 1e4], [1.0, -1.0], [0, 0]), ([1e4, 2e4], [math.nan, 1], [0, 0])],
)
def test_critical_modulus_rejects_bad_samples(E, a, s):
    with pytest.raises(ValueError):
        critical_modulus(E, a, s)


# ------------------------------------------------------------------ the 10 % error limit
@pytest.mark.serial
@pytest.mark.parametrize("E_lim", [5000.0, 11000.0, 30000.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_error_limit_recovers_a_known_modulus(E_lim, sign):
    # |error| linear in log E is interpolated exactly; the sign of the error does not matter
    E = np.array([1e6, 2e5, 47400.0, 20000.0, 12000.0, 10000.0, 4740.0])
    err = sign * (0.10 + 0.03 * np.log(E_lim / E))
    el = error_limit(E, err, "peak_force")
    assert el.status == "crossing" and el.E_limit_Pa == pytest.approx(E_lim, rel=1e-12)
    lo, hi = el.bracket_Pa
    assert lo < E_lim < hi and el.E_Pa[0] == 1e6 and el.errors[0] == pytest.approx(err[0])
    assert el.within_again_Pa == ()


@pytest.mark.serial
@pytest.mark.parametrize(
    "errors, status",
    [
        ([0.01, -0.05, 0.099], "within at every modulus"),
        ([0.2, 0.15, 0.11], "beyond at every modulus"),
    ],
)
def test_error_limit_says_when_there_is_no_crossing(errors, status):
    el = error_limit([1e6, 1e5, 1e4], errors, "l2")
    assert el.status == status and el.E_limit_Pa is None and "no crossing" in str(el)


@pytest.mark.serial
def test_an_error_beyond_only_at_the_stiff_end_is_not_called_beyond_everywhere():
    # an elevation of 0.7 um at 1 MPa, 21 % off there, within 10 % on the soft substrates
    el = error_limit([1e6, 2e5, 47400.0, 20000.0], [0.21, 0.22, 0.099, 0.004])
    assert el.status == "beyond at the stiffest modulus" and el.E_limit_Pa is None
    assert el.within_again_Pa == (47400.0, 20000.0)
    assert "within it at 47,400, 20,000 Pa" in str(el) and "every" not in str(el)


@pytest.mark.serial
def test_error_limit_is_the_first_exceedance_from_the_stiff_side():
    # beyond 10 % at 20 kPa, back within at 4,740 Pa: the limit is the first exceedance
    el = error_limit([4740.0, 20000.0, 47400.0], [0.05, 0.30, 0.02])
    assert el.bracket_Pa == (20000.0, 47400.0) and el.within_again_Pa == (4740.0,)
    assert "within again" in str(el)


@pytest.mark.serial
@pytest.mark.parametrize(
    "E, e, tol", [([1e4], [0.1], 0.1), ([1e4, 1e4], [0.0, 0.2], 0.1), ([1e4, 2e4], [0, 0], 0.0)]
)
def test_error_limit_rejects_bad_samples(E, e, tol):
    with pytest.raises(ValueError):
        error_limit(E, e, tol=tol)


@pytest.mark.serial
def test_an_undefined_error_is_said_and_the_other_metrics_still_get_their_limit():
    # a short run in which SPH shows no elevation at 200 kPa: (a - 0) / 0 is undefined there
    E = [2e5, 47400.0, 4740.0]
    found = error_limits(E, {"elevation": [math.nan, 0.5, 0.2], "peak": [0.01, 0.05, 0.3]})
    assert isinstance(found["elevation"], str) and "200,000" in found["elevation"]
    assert found["peak"].status == "crossing" and found["peak"].bracket_Pa == (4740.0, 47400.0)


@pytest.mark.serial
def test_elastic_numbers_of_case3():
    # rho U0^2 = 815.546 * 4 = 3262.184 Pa; E = 12,000 Pa, mu = E / (2 (1 + nu)) = 4002.67 Pa
    n = elastic_numbers(12000.0, 815.546, 2.0, 0.499)
    assert n["rho_U0^2/E"] == pytest.approx(3262.184 / 12000.0, rel=1e-12)
    assert n["rho_U0^2/mu"] == pytest.approx(3262.184 / (12000.0 / 2.998), rel=1e-12)


# ------------------------------------------------------------------ the transfer check
@pytest.mark.serial
def test_the_transfer_modulus_carries_the_elastic_number():
    # case 3's Pi = 3262.184 / 12000 on the U0 = 3 m/s droplet (rho U0^2 = 7339.914 Pa): the
    # modulus is 12,000 x (3/2)^2 = 27,000 Pa, and elastic_numbers gives Pi back
    pi = elastic_numbers(12000.0, 815.546, 2.0, 0.499)["rho_U0^2/E"]
    E = modulus_at_elastic_number(pi, 815.546, 3.0)
    assert E == pytest.approx(27000.0, rel=1e-12)
    assert elastic_numbers(E, 815.546, 3.0, 0.499)["rho_U0^2/E"] == pytest.approx(pi, rel=1e-12)
    with pytest.raises(ValueError):
        modulus_at_elastic_number(0.0, 815.546, 3.0)


@pytest.mark.serial
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_an_error_curve_is_read_at_another_elastic_number(sign):
    # |error| linear in log Pi is read exactly between samples, NaN outside them
    pi = 3262.184 / np.array([1e6, 2e5, 47400.0, 20000.0, 12000.0, 10000.0, 4740.0])
    err = sign * (0.10 + 0.03 * np.log(pi / 0.2))
    for x in (0.05, 0.2, 0.5):
        assert error_at_elastic_number(pi, err, x) == pytest.approx(0.10 + 0.03 * np.log(x / 0.2))
    assert math.isnan(error_at_elastic_number(pi, err, 1.0))  # softer than every sample
    assert math.isnan(error_at_elastic_number(pi, err, 1e-3))  # stiffer than every sample


@pytest.mark.serial
def test_the_transfer_moduli_come_from_the_stiffest_limit(tmp_path, capsys):
    # benchmarks/transfer_check.py moduli: the variant's limit is its stiffest metric limit
    import importlib.util

    spec = importlib.util.spec_from_file_location("tc", REPO / "benchmarks/transfer_check.py")
    tc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tc)
    q = 815.546 * 4.0

    def limit(E):
        return {"status": "crossing", "E_limit_Pa": E, "elastic_numbers": {"rho_U0^2/E": q / E}}

    limits = {
        "peak_force": limit(15000.0),
        "l2_history_r1mm": limit(30000.0),
        "max_depression_r1mm": {"status": "within at every modulus", "E_limit_Pa": None},
    }
    path = tmp_path / "critical.json"
    path.write_text(json.dumps({"ancm-rw": {"error_limits": limits}}))
    assert tc.main(["moduli", str(path)]) == 0  # (each rank its own file and output)
    # Pi = 3262.184 / 30000; the U0 = 3 m/s droplet: E = 30000 x 2.25 and half of it
    assert "E = [67500, 33750]" in capsys.readouterr().out
    assert tc.main(["moduli", str(path), "--metric", "peak_force"]) == 0  # its own limit
    assert "E = [33750, 16875]" in capsys.readouterr().out
    assert tc.main(["moduli", str(path), "--metric", "max_depression_r1mm"]) == 2  # no crossing
    limits.pop("peak_force"), limits.pop("l2_history_r1mm")
    path.write_text(json.dumps({"ancm-rw": {"error_limits": limits}}))
    assert tc.main(["moduli", str(path)]) == 2  # no metric crosses: nothing to transfer


@pytest.mark.serial
def test_refinement_bisects_the_elevation_crossing_in_log_e_whatever_the_other_models():
    from types import SimpleNamespace

    from ancm_fenicsx.study.run import _refinement

    t = np.linspace(0.0, 1e-3, 1001)

    def run(model, E, elevation):  # u = -elevation sin(pi t / 0.5 ms), then a depression
        u = np.where(t < 5e-4, -elevation * np.sin(np.pi * t / 5e-4), 1e-5)
        history = {"time": t, "probes/radius": np.array([1e-3]), "probes/uz": u[:, None]}
        return SimpleNamespace(model=model, youngs_modulus_Pa=E, complete=True, history=history)

    # ANCM above SPH at 20 kPa, below at 10 kPa: the crossing lies between, and ANCM-GA and
    # ANCM-RW runs of the same moduli do not hide the pairs
    results = [
        run(m, E, v)
        for E, vals in ((20000.0, (30e-6, 20e-6)), (10000.0, (20e-6, 30e-6)))
        for m, v in zip(("ancm", "sph"), vals, strict=True)
    ]
    results += [run("ancm-ga", 20000.0, 1e-6), run("ancm-rw", 10000.0, 1e-6)]
    assert _refinement(results) == pytest.approx(math.sqrt(20000.0 * 10000.0))


@pytest.mark.serial
@pytest.mark.parametrize("period_s", [5e-6, 10e-6])
def test_the_averaged_l2_error_keeps_the_slow_difference_and_drops_the_fast_one(period_s):
    # u_ref = B sin(pi t / T) over one slow hump; u adds a slow 5 % excess and a fast ripple of
    # 30 % of B: the raw L2 error sees both, the 0.1 ms-averaged one the 5 % alone (the average
    # of a ripple whose period divides the window is zero but at the record's ends)
    from types import SimpleNamespace

    from ancm_fenicsx.study.comparison import errors_against

    t = np.linspace(0.0, 2e-3, 20001)
    slow = 80e-6 * np.sin(np.pi * t / 2e-3)
    ripple = 0.3 * 80e-6 * np.sin(2 * np.pi * t / period_s)

    def run(u):
        h = {"time": t, "probes/radius": np.array([1e-3]), "probes/uz": u[:, None]}
        return SimpleNamespace(history=h, time_origin_s=0.0, peak_force=lambda: (1.0, 0.0))

    err = errors_against(run(1.05 * slow + ripple), run(slow))
    raw = np.linalg.norm(0.05 * slow + ripple) / np.linalg.norm(slow)
    assert err["l2_error_r1"] == pytest.approx(raw, rel=1e-9) and raw > 0.2
    assert err["l2_error_r1_averaged"] == pytest.approx(0.05, abs=0.003)


@pytest.mark.serial
def test_probe_metrics_of_a_closed_form_history():
    # u = -A sin(pi t / T1) for t < T1 (elevation), then +B sin(pi (t - T1) / T2) (depression)
    t = np.linspace(0.0, 3e-3, 30001)
    A, B, T1, T2 = 20e-6, 80e-6, 0.3e-3, 1.0e-3
    u = np.where(t < T1, -A * np.sin(np.pi * t / T1), B * np.sin(np.pi * (t - T1) / T2))
    u[t > T1 + T2] = -35e-6  # a later, larger elevation is not the initial one
    e, te = initial_elevation(t, u)
    assert e == pytest.approx(A, rel=1e-6) and te == pytest.approx(T1 / 2, abs=2e-7)
    d, td = max_depression(t, u)
    assert d == pytest.approx(B, rel=1e-6) and td == pytest.approx(T1 + T2 / 2, abs=2e-7)


@pytest.mark.serial
def test_the_initial_elevation_follows_an_early_depression_and_may_be_absent():
    # a depression first (u > 0), then the elevation (u < 0) of depth 7 um at t[4], then a
    # depression again: the initial elevation is the one after the first sign change to u < 0
    t = np.arange(10) * 1e-5
    u = np.array([0.0, 2e-6, 3e-6, -1e-6, -7e-6, -2e-6, 4e-6, -9e-6, 5e-6, 0.0])
    assert initial_elevation(t, u) == (7e-6, t[4])
    # one elevated sample; no elevation at all (0 at the first time)
    assert initial_elevation(t, np.where(np.arange(10) == 5, -3e-6, 1e-6)) == (3e-6, t[5])
    assert initial_elevation(t + 1e-6, np.abs(u)) == (0.0, 1e-6)
    assert max_depression(t, u) == (5e-6, t[8])
    assert max_depression(t, -np.abs(u) - 1e-9) == (0.0, t[0])  # never depressed


@pytest.mark.serial
def test_a_probe_metric_reads_the_probe_at_its_radius():
    from ancm_fenicsx.study.limit import probe_metric, probe_series

    t = np.linspace(0.0, 1e-3, 11)
    radii = np.array([0.0, 0.5e-3, 1.0e-3, 1.5e-3])
    uz = np.outer(np.sin(np.pi * t / 1e-3), [4e-6, 3e-6, -2e-6, 1e-6])
    h = {"time": t, "probes/radius": radii, "probes/uz": uz}
    np.testing.assert_array_equal(probe_series(h, 1.0e-3), uz[:, 2])
    assert probe_metric(h, "initial_elevation", 1.0e-3) == pytest.approx((2e-6, 5e-4))
    with pytest.raises(ValueError, match="no probe at r = 0.0012"):
        probe_series(h, 1.2e-3)


@pytest.mark.serial
def test_a_crossing_on_the_stiffest_sample_is_that_modulus():
    c = critical_modulus([1e4, 2e4, 4e4], [1.0, 2.0, 5.0], [0.0, 0.0, 5.0])
    assert c.E_crit_Pa == 4e4 and c.bracket_Pa == (4e4, 4e4) and c.crossings_Pa == (4e4,)
    # two crossings: both listed, the stiffer first
    c = critical_modulus([1e4, 2e4, 4e4], [1.0, -1.0, 1.0], [0.0, 0.0, 0.0])
    assert c.crossings_Pa == pytest.approx([math.sqrt(2e4 * 4e4), math.sqrt(1e4 * 2e4)])


@pytest.mark.serial
def test_an_error_of_exactly_the_tolerance_is_within_it():
    el = error_limit([4e4, 2e4, 1e4], [0.10, 0.05, 0.20], tol=0.10)
    assert el.status == "crossing" and el.bracket_Pa == (1e4, 2e4)
    el = error_limit([4e4, 2e4, 1e4], [0.20, 0.10, 0.30], tol=0.10)
    assert el.status == "beyond at the stiffest modulus" and el.within_again_Pa == (2e4,)
    el = error_limit([4e4, 2e4, 1e4], [0.05, 0.20, 0.10], tol=0.10)
    assert el.status == "crossing" and el.within_again_Pa == (1e4,)


@pytest.mark.serial
def test_an_error_curve_is_read_at_its_own_end_samples():
    pi, err = [0.1, 0.2, 0.4], [0.05, -0.08, 0.3]
    assert error_at_elastic_number(pi, err, 0.1) == pytest.approx(0.05)
    assert error_at_elastic_number(pi, err, 0.4) == pytest.approx(0.3)
    assert error_at_elastic_number([0.1, 0.2], [0.05, 0.1], 0.1) == pytest.approx(0.05)


# ------------------------------------------------------------------ planning
def test_plan_names_validates_and_refuses_bad_input():
    specs = plan(CASE1, E=[47400, 4740], models=["ancm", "sph"], overrides=TINY)
    assert [s.name for s in specs] == [
        "case1-E47400-ancm",
        "case1-E47400-sph",
        "case1-E4740-ancm",
        "case1-E4740-sph",
    ]
    assert specs[2].case.substrate["youngs_modulus_Pa"] == 4740.0
    with pytest.raises(CaseError, match="poisson_ratio"):
        plan(CASE1, vary={"nu": [0.3, 0.5]}, models=["ancm"])
    with pytest.raises(CaseError, match="unknown model"):
        plan(CASE1, E=[1e4], models=["cfd"])
    with pytest.raises(SweepError, match="divide"):
        sweep(
            plan(CASE1, E=[1e4], models=["ancm"]), out="unused", ranks_per_run=3, comm=MPI.COMM_SELF
        )
    with pytest.raises(CaseError, match="full substrate"):
        plan(CASE1, models=["sph"], overrides={"run.quarter": True})


@pytest.mark.serial
@pytest.mark.parametrize(
    "key, value, case1_dx, case5_dx",
    [
        ("case5:sph.dx_m", 9.375e-5, 6.25e-5, 9.375e-5),  # case 5 only
        ("case1:sph.dx_m", 1.25e-4, 1.25e-4, 6.25e-5),  # case 1 only
        ("sph.dx_m", 9.375e-5, 9.375e-5, 9.375e-5),  # every case (R0/12: case 5 is refused)
    ],
)
def test_plan_applies_per_case_overrides_to_that_case_only(key, value, case1_dx, case5_dx):
    cases = [CASE1, str(REPO / "cases/case5.toml")]
    specs = plan(cases, models=["sph", "ancm-ga"], overrides={key: value})
    dx = {s.label: s.case.sph["dx_m"] for s in specs}
    assert dx == {"case1": case1_dx, "case5": case5_dx}  # the case files hold R0/24 = 62.5 um
    # a per-case override on top of one for every run wins in its case only
    both = {"geometry_aware.follower": True, "case5:geometry_aware.follower": False}
    follower = {
        s.label: s.case["geometry_aware"]["follower"]
        for s in plan(cases, models=["ancm-ga"], overrides=both)
    }
    assert follower == {"case1": True, "case5": False}


@pytest.mark.serial
@pytest.mark.parametrize("key", ["case9:sph.dx_m", ":sph.dx_m"])
def test_plan_refuses_overrides_for_a_case_it_does_not_have(key):
    with pytest.raises(CaseError, match="case"):
        plan(CASE1, models=["sph"], overrides={key: 1e-4})


# ------------------------------------------------------------------ the study, end to end
@pytest.mark.serial
def test_the_paper_study_file_plans_its_twenty_eight_runs():
    # cases 1-5 and case 1's droplet on two stiff substrates (1 MPa, 200 kPa), four models each
    specs = Study.from_file(REPO / "cases/study.toml").plan()
    assert len(specs) == 28
    by = {s.name: s.case for s in specs}
    assert sorted({c.substrate.youngs_modulus_Pa for c in by.values()}) == [
        4740.0, 10000.0, 12000.0, 20000.0, 47400.0, 2.0e5, 1.0e6,
    ]  # fmt: skip
    for name in ("case1-E1e+06", "case1-E47400", "case3", "case5"):  # one droplet, one step rule
        sph = by[f"{name}-sph"]
        assert sph.sph.dx_m == 62.5e-6 and sph.sph.distribution == "packed"
        assert sph.run.dt_s is None and sph.run.max_dt_s == 0.5e-6
        assert sph.run.probe_azimuths == 64
    assert by["case1-E47400-ancm"].run.quarter and by["case1-E47400-ancm-ga"].run.quarter
    assert by["case3-ancm-rw"].run.quarter and by["case3-ancm-rw"].load.model == "rigid-wall-table"
    assert not by["case1-E47400-sph"].run.quarter
    assert not by["case5-ancm-ga"].geometry_aware.follower
    assert by["case4-ancm-ga"].geometry_aware.follower


@pytest.mark.serial
def test_the_transfer_study_runs_the_second_droplet_at_one_elastic_number_and_twice_it():
    # ANCM-RW and SPH on the U0 = 3 m/s droplet with the study's step rule and probes; the two
    # moduli at rho U0^2 / E = 0.3188 (the study's peak-force limit) and 2 x 0.3188
    specs = Study.from_file(REPO / "cases/transfer.toml").plan()
    assert sorted(s.model for s in specs) == ["ancm-rw", "ancm-rw", "sph", "sph"]
    pis = set()
    for s in specs:
        c = s.case
        assert c.droplet.speed_m_s == 3.0 and c.run.max_dt_s == 0.5e-6 and c.run.dt_s is None
        assert c.run.probe_azimuths == 64 and c.run.quarter == (s.model == "ancm-rw")
        pis.add(elastic_numbers(c.substrate.youngs_modulus_Pa, 815.546, 3.0, 0.499)["rho_U0^2/E"])
    lo, hi = sorted(pis)
    assert lo == pytest.approx(0.3188, rel=1e-4) and hi == pytest.approx(2 * lo, rel=1e-5)


@pytest.mark.serial
@pytest.mark.parametrize(
    "name",
    [
        "study-axisymmetric",
        "study-axisymmetric-R0_48",
        "sweep-axisymmetric-R0_48",
        "transfer-axisymmetric-R0_48",
    ],
)
def test_a_kernel_study_file_is_its_twin_but_for_the_droplet(name):
    # The -kernel files run the converged study with [sph] hoop_term = "kernel": the coupled
    # droplet differs from its twin's in that key alone, ANCM-RW in its table alone (the kernel
    # droplet's, made as the twin's), and ANCM, which has no droplet, not at all (a folder
    # holding the twin's ANCM runs finds them finished).
    twin = {s.name: s.fingerprint() for s in Study.from_file(REPO / f"cases/{name}.toml").plan()}
    kernel = Study.from_file(REPO / f"cases/{name}-kernel.toml").plan()
    assert sorted(s.name for s in kernel) == sorted(twin)
    expected = {"ancm": set(), "ancm-rw": {"load.rigid_wall_table"}, "sph": {"sph.hoop_term"}}
    for s in kernel:
        mine, theirs = s.fingerprint(), twin[s.name]
        differ = {k for k in mine["case"] if mine["case"][k] != theirs["case"][k]}
        assert differ == expected[s.model], s.name
        assert {k: v for k, v in mine.items() if k != "case"} == {
            k: v for k, v in theirs.items() if k != "case"
        }
        if s.model == "sph":
            assert s.case.sph_parameters.hoop_term == "kernel"
        if s.model == "ancm-rw":
            table = Path(mine["case"]["load.rigid_wall_table"])
            assert table.name == Path(theirs["case"]["load.rigid_wall_table"]).stem + "-kernel.h5"


@pytest.mark.serial
def test_a_case_of_its_own_axes_and_an_unknown_one():
    c5 = str(REPO / "cases/case5.toml")
    study = Study(cases=(CASE1, c5), models=("ancm",), vary={"nu": (0.45, 0.49)})
    one = dataclasses.replace(study, case_vary={"case1": {"E": (1e6, 2e5)}})
    names = sorted(s.name for s in one.plan())
    assert len(names) == 2 * 2 + 2  # case 1: E x nu; case 5: nu only
    assert "case1-nu0.45-E1e+06-ancm" in names and "case5-nu0.49-ancm" in names
    bad = dataclasses.replace(study, case_vary={"case9": {"E": (1e6,)}})
    with pytest.raises(CaseError, match="case9"):
        bad.plan()


def _study(out, *extra):
    study = out.parent / f"{out.name}.toml"
    with all_ranks_agree(MPI.COMM_WORLD):
        if MPI.COMM_WORLD.rank == 0:
            lines = ["[study]", f"cases = [{CASE1!r}, {str(REPO / 'cases/case5.toml')!r}]"]
            lines += ['models = ["ancm", "ancm-ga", "sph"]', "[overrides]"]
            lines += [f'"{k}" = {json.dumps(v)}' for k, v in TINY.items()]
            for model in ("ancm", "ancm-ga"):
                lines += [f"[model_overrides.{model}]", '"run.quarter" = true']
            study.write_text("\n".join(lines) + "\n")
    argv = ["study", str(study), "--out", str(out), "--t-end", "2e-4", "--quiet"]
    return cli_main(argv + list(extra))


def _mark(comm, run_dir, status):
    """Make a finished run look as if it had ended with ``status`` (rank 0 writes)."""
    comm.Barrier()
    with all_ranks_agree(comm):
        if comm.rank == 0:
            p = run_dir / "summary.json"
            s = json.loads(p.read_text())
            s.update(complete=False, status=status)
            p.write_text(json.dumps(s))


@pytest.fixture
def runs_started(monkeypatch, comm):
    """A run counter: ``runs_started()`` (collective) gives the names of the runs the sweep
    started since the last call, from every rank's sub-communicator."""
    import ancm_fenicsx.study.sweep as sweep_module

    started: list[str] = []
    real = sweep_module.run

    def counting(case, model, out, sub, *args, **kwargs):
        if sub.rank == 0:
            started.append(Path(out).name)
        return real(case, model, out, sub, *args, **kwargs)

    monkeypatch.setattr(sweep_module, "run", counting)

    def names() -> list[str]:
        gathered = sorted(n for part in comm.allgather(list(started)) for n in part)
        started.clear()
        return gathered

    return names


RUN_NAMES = sorted(f"case{n}-{m}" for n in (1, 5) for m in ("ancm", "ancm-ga", "sph"))
#: per figure: its title (a part), the panels' count and the first panel's y label (small
#: multiples: one panel per case, or per model for Fig. 4)
FIGURE_CONTENT = {
    "fig04_force_case1.png": ("Contact force, case1", 2, "contact force F [N]"),
    "fig09_force_sph.png": ("SPH: contact force", 2, "contact force F [N]"),
    "fig10_force_ancm.png": ("ANCM: contact force", 2, "contact force F [N]"),
    "fig10ga_force_ancm-ga.png": ("ANCM-GA: contact force", 2, "contact force F [N]"),
    "fig12_displacement_r1mm.png": ("at r = 1.0 mm", 4, "$u_z$ [µm]"),
}


def _check_figures(saved):
    for name in FIGURES:
        if name.endswith(".png"):
            assert name in saved, name  # every figure was drawn and saved
    for name, (title, n_panels, ylabel) in FIGURE_CONTENT.items():
        axes = saved[name]
        assert title in axes[0]["suptitle"] and len(axes) == n_panels, (name, axes[0])
        assert axes[0]["ylabel"] == ylabel and axes[-1]["xlabel"] == "time since impact T [ms]"
        assert all(ax["legend"] == [] for ax in axes), name  # one legend, the figure's
    # the force figures of one model: a panel per case, the stiffer first, eq. (4) in each
    ancm = saved["fig10_force_ancm.png"]
    assert "E = 47,400 Pa" in ancm[0]["title"] and "E = 4,740 Pa" in ancm[1]["title"]
    assert ancm[0]["figure_legend"][0] == "eq. (4)" and all("eq. (4)" in a["labels"] for a in ancm)
    # Fig. 4: the two models' forces side by side, with eq. (4)
    assert {"eq. (4), analytical", "ANCM: surface force", "SPH: contact, 0.1 ms average"} <= set(
        saved["fig04_force_case1.png"][0]["figure_legend"]
    )
    # Fig. 12: a row per case, the whole history and the start of the impact beside it, every
    # model's curve in each (ANCM, ANCM-GA, SPH)
    fig12 = saved["fig12_displacement_r1mm.png"]
    assert [ax["title"] for ax in fig12[1::2]] == ["first 0.4 ms", ""]
    assert all(ax["n_lines"] >= 3 for ax in fig12)
    models = {label.split(" (")[0] for label in fig12[0]["figure_legend"]}
    assert models == {"ANCM", "ANCM-GA", "SPH"}
    # the limit figures and the error figure: one axes per metric at least, curves drawn
    for name in ("limit.png", "limit_ancm-ga.png", "error_vs_E.png"):
        assert saved[name] and all(ax["n_lines"] > 0 for ax in saved[name]), (name, saved[name])


@pytest.mark.slow
def test_study_writes_every_figure_resumes_and_redoes_incomplete_runs(
    shared_tmp, comm, runs_started, saved_figures
):
    out = shared_tmp / "study"
    assert _study(out) == 0
    assert runs_started() == RUN_NAMES
    for name in FIGURES:
        assert (out / name).is_file(), name
    with all_ranks_agree(comm):
        if comm.rank == 0:  # rank 0 draws the figures
            _check_figures(saved_figures)
    table = (out / "table.md").read_text()
    for label in ("case1", "case5"):
        for model in ("ANCM", "SPH", "ANCM-GA"):
            assert f"| {label} |" in table and f"| {model} |" in table
    crit = json.loads((out / "critical.json").read_text())
    assert set(crit) == {"ancm", "ancm-ga"}
    assert {"initial_elevation", "max_depression"} <= set(crit["ancm"])
    # the 10 % limit of every metric, its errors those of the table's rows
    limits = crit["ancm"]["error_limits"]
    assert set(limits) == set(ERROR_METRICS)
    for el in limits.values():
        statuses = ("crossing", "within at every modulus", "beyond at every modulus")
        statuses += ("beyond at the stiffest modulus", "undefined")
        assert el["status"] in statuses
        assert (el["E_limit_Pa"] is None) == (el.get("elastic_numbers") is None)
    rows = list(csv.DictReader((out / "table.csv").open()))
    by_E = {float(r["E_Pa"]): r for r in rows if r["model"] == "ANCM"}
    for E, e in zip(limits["peak_force"]["E_Pa"], limits["peak_force"]["errors"], strict=True):
        assert e == pytest.approx(float(by_E[E]["peak_force_error_vs_sph"]), rel=1e-9)

    # a second call computes nothing
    comm.Barrier()
    assert _study(out) == 0
    assert runs_started() == []

    # a run left incomplete (what an interruption writes) is redone, and only that one
    _mark(comm, out / "case5-sph", "interrupted")
    assert _study(out) == 0
    assert runs_started() == ["case5-sph"]
    assert json.loads((out / "case5-sph" / "summary.json").read_text())["complete"]

    # a run that diverged would diverge again: it counts as done, and the study says so
    _mark(comm, out / "case1-ancm-ga", "unstable")
    assert _study(out) == 3  # some run did not complete
    assert runs_started() == []


@pytest.mark.parametrize(
    "key, value, recomputed",
    [
        ("substrate.poisson_ratio", 0.45, True),
        ("sph.dx_m", 1.25e-4, False),  # only the SPH model reads [sph]
        ("geometry_aware.follower", False, False),  # only ANCM-GA reads [geometry_aware]
    ],
)
def test_changed_parameters_are_recomputed(shared_tmp, comm, runs_started, key, value, recomputed):
    out = shared_tmp / f"changed-{key}"
    base = {**TINY, "run.quarter": True, "run.max_steps": 5}
    kw = dict(out=out, verbose=False, comm=comm)
    (r,) = sweep(plan(CASE1, E=[2e4], models=["ancm"], overrides=base), **kw)
    assert runs_started() == [r.name]
    (r,) = sweep(plan(CASE1, E=[2e4], models=["ancm"], overrides={**base, key: value}), **kw)
    assert runs_started() == ([r.name] if recomputed else [])
    if recomputed:
        assert r.history["attrs"][key] == value


@pytest.mark.serial
@pytest.mark.parametrize(
    "model, reads, ignores",
    [("ancm", (), ("sph", "geometry_aware")), ("sph", ("sph",), ("geometry_aware",))],
)
def test_a_fingerprint_holds_what_its_model_reads(tmp_path, model, reads, ignores):
    (spec,) = plan(CASE1, models=[model], overrides=TINY)
    sections = {k.split(".")[0] for k in spec.fingerprint()["case"]}
    assert set(reads) <= sections and not set(ignores) & sections
    assert "run.progress_interval_s" not in spec.fingerprint()["case"]
    (tmp_path / "spec.json").write_text(json.dumps(spec.fingerprint()))
    (tmp_path / "summary.json").write_text(json.dumps({"complete": True, "status": "complete"}))
    assert finished_status(tmp_path, spec.fingerprint()) == "complete"
    (other,) = plan(CASE1, models=[model], overrides={**TINY, "substrate.poisson_ratio": 0.45})
    assert finished_status(tmp_path, other.fingerprint()) is None  # a parameter it reads


@pytest.mark.serial
@pytest.mark.parametrize(
    "key, later, reused",
    [
        ("sph.tensile_correction", "none", True),  # a key added since, at its default
        ("sph.tensile_correction", "pressure-cutoff", False),  # ... not at its default
        ("sph.distribution", "packed", False),  # a key the run had: never filled in
    ],
)
def test_a_run_made_before_a_key_existed_is_reused_at_its_default(tmp_path, key, later, reused):
    # A spec.json written before `key` was in the schema (the key left out of it) matches a
    # fingerprint that has the key at its default: the default reproduces the earlier code.
    ring = {"substrate.geometry": "axisymmetric"}  # (the cutoff is the ring droplet's)
    (spec,) = plan(CASE1, models=["sph"], overrides={**TINY, **ring, key: later})
    stored = spec.fingerprint()
    if key == "sph.tensile_correction":
        del stored["case"][key]
    else:
        stored["case"][key] = "lattice"
    (tmp_path / "spec.json").write_text(json.dumps(stored))
    (tmp_path / "summary.json").write_text(json.dumps({"complete": True, "status": "complete"}))
    assert (finished_status(tmp_path, spec.fingerprint()) == "complete") is reused


def test_runs_on_sub_communicators_equal_runs_one_by_one(shared_tmp, comm):
    if comm.size < 2:
        pytest.skip("needs two ranks to split: runs in the 2-rank session")
    overrides = {**TINY, "run.quarter": True, "run.end_time_s": 1e-4}
    specs = plan(CASE1, E=[47400, 4740], models=["ancm"], overrides=overrides)
    together = sweep(specs, out=shared_tmp / "together", ranks_per_run=1, verbose=False)
    in_turn = sweep(specs, out=shared_tmp / "in-turn", verbose=False)
    for a, b in zip(together, in_turn, strict=True):
        assert a.history["attrs"]["ranks"] == 1 and b.history["attrs"]["ranks"] == comm.size
        for name in ("force/surface", "probes/uz", "energy/strain"):
            x, y = a.history[name], b.history[name]
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-10 * np.abs(y).max())


def test_an_interrupted_run_continues_from_its_checkpoint(shared_tmp, comm, monkeypatch):
    from ancm_fenicsx.substrate import solver as solver_module

    base = {**TINY, "run.quarter": True, "run.max_steps": 60, "run.checkpoint_interval_s": math.inf}
    specs = plan(CASE1, E=[2e4], models=["ancm"], overrides=base)
    kw = dict(verbose=False, comm=comm)
    (ref,) = sweep(specs, out=shared_tmp / "ref", **kw)
    original = solver_module.ExplicitSolver.step

    def stopped(self, f_ext=None, stop=False, checkpoint=False):  # SIGTERM during step 25
        return original(self, f_ext, stop or self.step_index == 25, checkpoint)

    with monkeypatch.context() as m:
        m.setattr(solver_module.ExplicitSolver, "step", stopped)
        with pytest.raises(SweepError, match="interrupted"):
            sweep(specs, out=shared_tmp / "cut", **kw)
    (r,) = sweep(specs, out=shared_tmp / "cut", **kw)
    assert r.summary["complete"] and r.summary["restarted_at_step"] == 26
    for key in ("force/surface", "probes/uz"):
        np.testing.assert_allclose(
            r.history[key], ref.history[key], rtol=0, atol=1e-12 * np.abs(ref.history[key]).max()
        )
