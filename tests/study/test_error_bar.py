"""The limit's error bars (ancm_fenicsx.study.error_bar) against closed forms: an error linear
in log E crosses tol + U and tol - U at moduli known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ancm_fenicsx.study.error_bar import (
    gci_range,
    level_uncertainty,
    limits_with_error_bars,
    nearest_case_uncertainty,
)
from ancm_fenicsx.study.limit import error_limit

# serial: no MPI in it (numbers only)
pytestmark = pytest.mark.serial

E = 1.0e6 * (4e-3) ** (np.arange(21) / 20)  # the fine sweep's moduli
SLOPE = 0.02  # error per unit of -ln E (|error| stays positive over the sweep)


def _errors(E_star: float) -> np.ndarray:
    """|error| = 0.10 + SLOPE ln(E_star / E): 10 % exactly at E_star, linear in log E."""
    return 0.10 + SLOPE * np.log(E_star / E)


@pytest.mark.parametrize("E_star", [12_345.0, 30_000.0, 100_000.0])
@pytest.mark.parametrize("u", [0.005, 0.02])
def test_gci_range_is_the_error_curve_read_at_tol_plus_and_minus_u(E_star, u):
    # |e| = tol +- u where ln(E_star / E) = +-u / SLOPE: E = E_star exp(-+u / SLOPE), exact for
    # a curve linear in log E (error_limit interpolates linearly in log E)
    soft, stiff = gci_range(E, _errors(E_star), u, 0.10)
    assert soft == pytest.approx(E_star * math.exp(-u / SLOPE), rel=1e-9)
    assert stiff == pytest.approx(E_star * math.exp(u / SLOPE), rel=1e-9)
    assert error_limit(E, _errors(E_star)).E_limit_Pa == pytest.approx(E_star, rel=1e-9)


def test_gci_range_has_no_stiff_side_when_u_exceeds_tol():
    # a bar as wide as the tolerance: the error may be zero, the limit has no stiff side
    soft, stiff = gci_range(E, _errors(700_000.0), 0.10, 0.10)
    assert stiff is None and soft == pytest.approx(700_000.0 * math.exp(-0.10 / SLOPE), rel=1e-9)


@pytest.mark.parametrize(("level", "expected"), [(0, 1.25 * 0.003), (1, 1.25 * 0.013)])
def test_level_uncertainty_is_fs_times_the_distance_to_the_extrapolated_value(level, expected):
    entry = {"values": [0.011, 0.021, 0.07], "extrapolated": 0.008}
    assert level_uncertainty(entry, level) == pytest.approx(expected, rel=1e-12)


def test_an_oscillatory_sequence_has_half_its_range_as_uncertainty():
    entry = {"values": [0.016, -0.003, 0.051], "kind": "oscillatory"}
    assert level_uncertainty(entry, 1) == pytest.approx(0.5 * (0.051 + 0.003), rel=1e-12)


@pytest.mark.parametrize(
    "entry",
    [
        {"values": [0.01, 0.02, 0.07], "kind": "monotonic"},  # no extrapolated value
        {"values": [0.01, 0.05, 0.07], "kind": "monotonic", "extrapolated": -0.1},  # growing
        {"values": [0.01, math.nan], "extrapolated": 0.0},
        {"values": [0.01, 0.02], "kind": "oscillatory"},
    ],
)
def test_level_uncertainty_is_none_without_an_estimate(entry):
    assert level_uncertainty(entry, 1) is None


def test_the_nearest_converged_case_in_log_e_gives_the_uncertainty():
    metrics = {
        "case1:ancm-rw:peak_force_error": {"values": [0.01, 0.02, 0.07], "extrapolated": 0.008},
        "case3:ancm-rw:peak_force_error": {"values": [0.1, 0.12], "verdict": "2 grids only"},
    }
    moduli = {"case1": 47400.0, "case3": 12000.0}
    near1 = nearest_case_uncertainty(metrics, "ancm-rw", "peak_force", moduli, 30_000.0, 1)
    assert near1["case"] == "case1" and near1["uncertainty"] == pytest.approx(1.25 * 0.012)
    # case 3 is nearer 11 kPa but has no estimate: case 1's is used, and said
    near3 = nearest_case_uncertainty(metrics, "ancm-rw", "peak_force", moduli, 11_000.0, 1)
    assert near3["case"] == "case1"
    none = nearest_case_uncertainty({}, "ancm-rw", "peak_force", moduli, 11_000.0, 1)
    assert none["uncertainty"] is None and "case1: no run" in none["reason"]


def test_limits_with_error_bars_assembles_both_bars_and_the_elastic_numbers():
    E_star, coarse_star, u = 20_000.0, 27_000.0, 0.01
    lim = error_limit(E, _errors(E_star), "peak_force")
    fine = {"ancm-rw": {"error_limits": {"peak_force": {**lim.__dict__, "bracket_Pa": None}}}}
    c_lim = error_limit(E, _errors(coarse_star), "peak_force")
    coarse = {"ancm-rw": {"error_limits": {"peak_force": c_lim.__dict__}}}
    metrics = {
        "case1:ancm-rw:peak_force_error": {"values": [0.0, u / 1.25, 5 * u], "extrapolated": 0.0}
    }
    droplet = {"density_kg_m3": 815.546, "speed_m_s": 2.0, "poisson_ratio": 0.499}
    ref = {"ancm-rw": {"error_limits": {"peak_force": {"status": "crossing", "E_limit_Pa": 1e4}}}}
    studies = {"R0_48": fine, "R0_24": coarse}  # the curve's own samples serve as the level's
    out = limits_with_error_bars(fine, studies, metrics, {"case1": 47400.0}, droplet, 1, ref)
    e = out["ancm-rw"]["peak_force"]
    assert e["E_limit_Pa"] == pytest.approx(E_star, rel=1e-9)
    assert e["studies"]["R0_24"]["E_limit_Pa"] == pytest.approx(coarse_star, rel=1e-9)
    assert e["resolution_bar_Pa"] == pytest.approx(coarse_star - E_star, rel=1e-9)
    assert e["gci"]["uncertainty"] == pytest.approx(u, rel=1e-12)
    soft, stiff = e["gci"]["E_range_Pa"]
    assert soft == pytest.approx(E_star * math.exp(-u / SLOPE), rel=1e-9)
    assert stiff == pytest.approx(E_star * math.exp(u / SLOPE), rel=1e-9)
    assert e["elastic_numbers"]["rho_U0^2/E"] == pytest.approx(815.546 * 4 / E_star, rel=1e-12)
    assert e["3d_R0_24"] == {"status": "crossing", "E_limit_Pa": 1e4}


def _critical(E_star: float) -> dict:
    """A study's critical.json with one ANCM-RW metric crossing 10 % at E_star."""
    lim = error_limit(E, _errors(E_star), "peak_force")
    entry = {k: v for k, v in lim.__dict__.items() if k not in ("metric", "tol")}
    return {"ancm-rw": {"error_limits": {"peak_force": {**entry, "tolerance": 0.1}}}}


def test_the_converged_limit_script_writes_critical_json_and_its_table(tmp_path, monkeypatch):
    import importlib.util
    import json
    import sys

    from tests.conftest import REPO

    folders = {}
    # the sweep and the study at one resolution share their runs' errors (one curve)
    for name, E_star in (("sweep", 20_000.0), ("study", 20_000.0), ("coarse", 27_000.0)):
        folders[name] = tmp_path / name
        folders[name].mkdir()
        (folders[name] / "critical.json").write_text(json.dumps(_critical(E_star)))
    ref = tmp_path / "ref"
    ref.mkdir()
    (ref / "critical.json").write_text(json.dumps(_critical(10_233.0)))
    # case 3 (12 kPa) is the converged case nearest 20 kPa in log E: U = 1.25 x 0.008
    conv = {
        "metrics": {
            "case3:ancm-rw:peak_force_error": {
                "values": [0.09, 0.098, 0.14],
                "extrapolated": 0.09,
                "kind": "monotonic",
            }
        }
    }
    (tmp_path / "conv.json").write_text(json.dumps(conv))
    spec = importlib.util.spec_from_file_location(
        "converged_limit", REPO / "benchmarks" / "converged_limit.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    argv = [
        "converged_limit.py",
        "--sweep",
        str(folders["sweep"]),
        "--study",
        str(folders["study"]),
        "--coarse",
        str(folders["coarse"]),
        "--convergence",
        str(tmp_path / "conv.json"),
        "--reference-3d",
        str(ref),
        "--out",
        str(tmp_path / "o"),
    ]
    monkeypatch.setattr(sys, "argv", argv)
    assert module.main() == 0
    doc = json.loads((tmp_path / "o" / "critical.json").read_text())
    e = doc["ancm-rw"]["peak_force"]
    assert e["E_limit_Pa"] == pytest.approx(20_000.0, rel=1e-9)
    assert e["resolution_bar_Pa"] == pytest.approx(7_000.0, rel=1e-9)
    assert e["gci"]["case"] == "case3" and e["gci"]["uncertainty"] == pytest.approx(0.01)
    assert e["gci"]["E_range_Pa"] == pytest.approx(
        [20_000.0 * math.exp(-0.01 / SLOPE), 20_000.0 * math.exp(0.01 / SLOPE)], rel=1e-9
    )
    assert e["3d_R0_24"]["E_limit_Pa"] == pytest.approx(10_233.0, rel=1e-9)
    table = (tmp_path / "o" / "limits.md").read_text()
    assert "| ANCM-RW | peak force (0.1 ms average) | **20,000 Pa** |" in table
    assert (tmp_path / "o" / "error_vs_E.png").stat().st_size > 0


def test_merged_curves_locate_the_limit_from_both_studies_samples():
    from ancm_fenicsx.study.error_bar import merge_error_curves

    e = _errors(11_000.0)
    # the sweep lost the samples next to the limit (runs that did not complete) ...
    gap = [i for i, x in enumerate(E) if not 8_000.0 < x < 16_000.0]
    sweep = {"E_Pa": [E[i] for i in gap], "errors": [e[i] for i in gap], "status": "crossing"}
    # ... the study has one there, and one shared with the sweep (the same run)
    E_study = [1.0e6, 12_000.0, 10_000.0]
    study = {"E_Pa": E_study, "errors": list(0.10 + SLOPE * np.log(11_000.0 / np.array(E_study)))}
    merged = merge_error_curves(
        {"ancm-rw": {"error_limits": {"peak_force": sweep}}},
        {"ancm-rw": {"error_limits": {"peak_force": study, "l2": "undefined at 4,000 Pa"}}},
    )["ancm-rw"]["error_limits"]
    lim = merged["peak_force"]
    assert len(lim["E_Pa"]) == len(gap) + 2 and lim["E_Pa"][0] == 1.0e6
    assert lim["bracket_Pa"] == (10_000.0, 12_000.0)
    assert lim["E_limit_Pa"] == pytest.approx(11_000.0, rel=1e-9)
    assert merged["l2"] == "undefined at 4,000 Pa"
    with pytest.raises(ValueError, match="differ at E = 1,000,000 Pa"):
        bad = {**study, "errors": [study["errors"][0] + 0.01, *study["errors"][1:]]}
        merge_error_curves(
            {"ancm-rw": {"error_limits": {"peak_force": sweep}}},
            {"ancm-rw": {"error_limits": {"peak_force": bad}}},
        )
