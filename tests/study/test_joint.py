"""The joint convergence's table (benchmarks/joint_convergence.py) on synthetic runs, and the
criterion's front measures on synthetic probe histories with known answers."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from ancm_fenicsx.study.front import (
    averaged_initial_elevation,
    depression_onset_s,
    elevation_width_s,
    front_speed_m_s,
    rayleigh_speed_m_s,
)
from ancm_fenicsx.study.joint import LEVELS, joint_table, verdict
from tests.conftest import REPO

# serial: no MPI in it (files and numbers only)
pytestmark = pytest.mark.serial

R0, U0, E = 1.5e-3, 2.0, 47400.0
RADII = np.array([0.0, 0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3])
SPEED = 4.0  # the synthetic depression front [m/s]


def _uz(t: np.ndarray, r: float, width_s: float, depth_m: float) -> np.ndarray:
    """A Gaussian elevation of height 20 um and s.d. ``width_s`` centred 3 sd before the
    front's arrival r / SPEED, then a depression growing linearly at depth_m per ms."""
    arrival = r / SPEED
    lift = -20e-6 * np.exp(-0.5 * ((t - arrival + 3 * width_s) / width_s) ** 2) * (r > 0)
    return np.where(t < arrival, lift, depth_m * (t - arrival) / 1e-3)


def _write_run(folder, model: str, dx_R0: float, origin_s: float) -> None:
    """A run folder that RunResult reads: history.h5 (probes, time) and summary.json; its
    peak force 0.024 + 0.5 (dx/R0)^2 N (sph) or 5 % above that (the ANCM models)."""
    folder.mkdir(parents=True)
    t = np.arange(0.0, 1.0e-3, 0.5e-6)
    width = 10e-6 * (1.0 + 24 * dx_R0) if model == "sph" else 10e-6
    uz = np.column_stack([_uz(t - origin_s, r, width, 100e-6) for r in RADII])
    with h5py.File(folder / "history.h5", "w") as f:
        f["time"], f["probes/radius"], f["probes/uz"] = t, RADII, uz
        f.attrs["substrate.youngs_modulus_Pa"] = E
        f.attrs["time_origin_s"] = origin_s
    peak = (0.024 + 0.5 * dx_R0**2) * (1.0 if model == "sph" else 1.05)
    summary = {"complete": True, "peak_force_N": peak, "peak_force_time_s": origin_s + 0.4e-3}
    (folder / "summary.json").write_text(json.dumps(summary))
    case = {
        "droplet.radius_m": R0,
        "substrate.youngs_modulus_Pa": E,
        "substrate.poisson_ratio": 0.499,
        "substrate.density_kg_m3": 1000.0,
    }
    (folder / "spec.json").write_text(json.dumps({"case": case}))


def _write_levels(out, case, n_levels):
    """Synthetic runs of the three models of ``case`` at the coarsest ``n_levels`` levels."""
    for level in LEVELS[:n_levels]:
        for model in ("sph", "ancm", "ancm-rw"):
            dx_R0 = 1.0 / level.radii_per_dx
            _write_run(out / level.name / f"{case}-{model}", model, dx_R0, R0 * dx_R0)


def _script():
    spec = importlib.util.spec_from_file_location(
        "joint_convergence", REPO / "benchmarks" / "joint_convergence.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("n_levels", [2, 3])
def test_the_script_tables_synthetic_runs(tmp_path, n_levels):
    out, figures = tmp_path / "runs", tmp_path / "figures"
    _write_levels(out, "case1", n_levels)
    argv = ["--analyse-only", "--out", str(out), "--figures", str(figures), "--cases", "case1"]
    assert _script().main(argv) == 0
    doc = json.loads((figures / "convergence.json").read_text())
    md = (figures / "convergence.md").read_text()
    assert (figures / "convergence.png").stat().st_size > 10_000
    assert [lv["name"] for lv in doc["levels"]] == [lv.name for lv in LEVELS[:n_levels]]
    peak = doc["metrics"]["case1:sph:peak_force_N"]
    assert peak["dx_m"][0] == pytest.approx(R0 / LEVELS[n_levels - 1].radii_per_dx)
    # the ANCM models' peak error is 5 % by construction on every grid (the L2 errors and the
    # elevation errors are nonzero too: the SPH elevation is wider)
    err = doc["metrics"]["case1:ancm-rw:peak_force_error"]["values"]
    assert err == pytest.approx([0.05] * n_levels, rel=1e-12)
    # the markdown's columns run coarsest first, as its header: 0.024 + 0.5 / n^2 at R0/n
    cells = [f"{0.024 + 0.5 / lv.radii_per_dx**2:.4g}" for lv in LEVELS[:n_levels]]
    assert f"| peak force (0.1 ms avg.) [N] | {' | '.join(cells)} |" in md
    # the criterion's table: a row per level, c_R of the Rayleigh equation's root (3.796 m/s
    # for E = 47.4 kPa, nu = 0.499, 1000 kg/m^3) and d_c = dx / 2
    rows = (figures / "criterion.md").read_text().splitlines()[2:]
    c_r = _rayleigh_ratio(0.499) * math.sqrt(E / (2 * 1.499) / 1000.0)
    assert len(rows) == n_levels and all(r.startswith(f"| case1 ({c_r:.2f} m/s) |") for r in rows)
    assert "| R0/24 | 31.25 | 125 |" in rows[0]
    if n_levels == 2:
        assert peak["verdict"] == "2 grids only: no order"
        assert "| 2 grids only: no order |" in md
        return
    # the exact law 0.024 + 0.5 (dx/R0)^2: order 2 and the limit 0.024, to round-off
    assert peak["order"] == pytest.approx(2.0, rel=1e-9)
    assert peak["extrapolated"] == pytest.approx(0.024, rel=1e-9)
    assert peak["verdict"].startswith("p = 2.00, extrapolated 0.024,")
    # the SPH elevation's width 10 us (1 + 24 dx/R0): FWHM = 2 sqrt(2 ln 2) sd, order 1,
    # sampled every 0.5 us (the width is read to a sample on each side: 1 us)
    width = doc["metrics"]["case1:sph:elevation_width_r1mm_us"]
    sd = [10.0 * (1 + 24 / lv.radii_per_dx) for lv in (LEVELS[2], LEVELS[1], LEVELS[0])]
    assert width["values"] == pytest.approx(
        [2 * math.sqrt(2 * math.log(2)) * s for s in sd], abs=1.0
    )
    assert "| 0.1 ms-avg. initial elevation r = 1 mm [um] |" in md


def test_the_script_tables_every_case_run_not_only_those_named(tmp_path):
    # runs of case 1 (three levels) and case 5 (two): a call naming case 5 alone tables both
    out, figures = tmp_path / "runs", tmp_path / "figures"
    _write_levels(out, "case1", 3)
    _write_levels(out, "case5", 2)
    argv = ["--analyse-only", "--out", str(out), "--figures", str(figures), "--cases", "case5"]
    assert _script().main(argv) == 0
    metrics = json.loads((figures / "convergence.json").read_text())["metrics"]
    assert metrics["case1:sph:peak_force_N"]["verdict"].startswith("p = 2.00")
    assert metrics["case5:sph:peak_force_N"]["verdict"].startswith("2 grids only: no order")


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ([1.0, 1.1, 0.95], "not converged: oscillatory, half range 7.5% of the finest"),
        ([1.0, 1.02, 0.99], "finest (oscillatory, half range 1.5%)"),
        ([1.0, 0.9, 0.85], "not converged: differences growing (-0.05, then -0.1)"),
        ([1.0, 1.0, 1.2], "the two finest agree exactly"),
        ([1.0, math.nan, 1.2], "2 grids only: no order (1 level(s) not run or not complete)"),
    ],
)
def test_verdicts_say_why_there_is_no_estimate(values, expected):
    table = joint_table(LEVELS[::-1], [{"m": v} for v in values], R0)  # given finest first
    assert table["m"]["values"] == pytest.approx(values, nan_ok=True)
    assert verdict(table["m"]) == table["m"]["verdict"] == expected


def _rayleigh_ratio(nu: float) -> float:
    """The root x = c_R / c_s of the Rayleigh equation (2 - x^2)^2 = 4 sqrt(1 - x^2)
    sqrt(1 - k x^2), k = (c_s/c_p)^2 = (1 - 2 nu) / (2 (1 - nu)), by bisection."""
    k = (1 - 2 * nu) / (2 * (1 - nu))

    def g(x: float) -> float:
        return (2 - x * x) ** 2 - 4 * math.sqrt(1 - x * x) * math.sqrt(1 - k * x * x)

    lo, hi = 0.5, 0.999999
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(lo) * g(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("nu", [0.25, 0.4, 0.499])
def test_rayleigh_speed_matches_the_rayleigh_equation(nu):
    c_s = math.sqrt(E / (2 * (1 + nu)) / 1000.0)
    # Viktorov's fit is within 0.5 % of the root (measured: 0.20 % at nu = 0.25, 0.07 % at 0.499)
    assert rayleigh_speed_m_s(E, nu, 1000.0) == pytest.approx(_rayleigh_ratio(nu) * c_s, rel=5e-3)


def test_front_measures_of_a_synthetic_front():
    t = np.arange(0.0, 1.0e-3, 0.25e-6)
    uz = np.column_stack([_uz(t, r, 10e-6, 100e-6) for r in RADII])
    history = {"time": t, "probes/radius": RADII, "probes/uz": uz, "attrs": {"time_origin_s": 0}}
    # onset: the linear depression reaches 1 % of its largest (at the record's end) 7.5 us
    # after the arrival r / SPEED
    late = 0.01 * (t[-1] - 1e-3 / SPEED)
    assert depression_onset_s(t, uz[:, 2]) == pytest.approx(1e-3 / SPEED + late, rel=1e-9)
    # each probe's lag is 1 % of the time left after its arrival, so the onsets of probes
    # dr apart are 0.99 dr / SPEED apart
    assert front_speed_m_s(history, 0.5e-3, 1.0e-3) == pytest.approx(SPEED / 0.99, rel=1e-9)
    fwhm = 2 * math.sqrt(2 * math.log(2)) * 10e-6
    assert elevation_width_s(t, uz[:, 2]) == pytest.approx(fwhm, abs=0.5e-6)  # +-1 sample
    # the 0.1 ms average of a 20 um Gaussian of sd 10 us: its area 20 um x 10 us sqrt(2 pi)
    # over 0.1 ms = 5.0 um, less the depression that enters the window after the arrival
    avg, _ = averaged_initial_elevation(t, uz[:, 2])
    assert 0.0 < avg < 20e-6 * 10e-6 * math.sqrt(2 * math.pi) / 0.1e-3


@pytest.mark.parametrize(
    ("study_file", "level"),
    [
        ("study-axisymmetric.toml", 0),
        ("study-axisymmetric-R0_48.toml", 1),
        ("study-axisymmetric-kernel.toml", 0),
        ("study-axisymmetric-R0_48-kernel.toml", 1),
    ],
)
def test_the_axisymmetric_study_files_are_the_joint_levels(study_file, level):
    # the study at a resolution is that level of the joint convergence: same spacing, mesh and
    # step cap (the cap halving with dx), so its numbers carry the level's convergence verdicts
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.study.joint import level_overrides
    from ancm_fenicsx.study.study_file import Study

    study = Study.from_file(REPO / "cases" / study_file)
    lv = LEVELS[level]
    case = load_case(
        REPO / "cases/case1.toml",
        [f"{k}={v!r}" for k, v in study.overrides.items() if k != "load.rigid_wall_table"],
    )
    expected = level_overrides(lv, case.droplet.radius_m, None)
    assert case.sph.dx_m == pytest.approx(expected["sph.dx_m"], rel=1e-12)
    assert case.substrate.h_top_m == pytest.approx(lv.h_top_m, rel=1e-12)
    assert case.substrate.h_bottom_m == pytest.approx(lv.h_bottom_m, rel=1e-12)
    assert case.run.max_dt_s == pytest.approx(lv.max_dt_s, rel=1e-12)
    assert lv.max_dt_s == pytest.approx(0.25e-6 * 24 / lv.radii_per_dx, rel=1e-12)
    assert case.substrate.geometry == "axisymmetric" and case.run.dt_s in (None, 0.0)
    # the ANCM variants (no contact) step at 0.9 of their stable step in both
    for model in ("ancm", "ancm-rw"):
        own = dict(study.model_overrides[model])
        own.pop("load.rigid_wall_table", None)  # (the kernel files' ancm-rw: the kernel table)
        assert own == {"run.max_dt_s": 0.0}
        assert expected[f"{model}@run.max_dt_s"] == 0.0


def test_droplet_settings_reach_the_coupled_runs_alone():
    # joint_convergence.py --droplet-set: the coupled droplet's spec takes the setting, the ANCM
    # runs' specs stay those of the default level (so the default runs are reused)
    from ancm_fenicsx.study.joint import plan_level

    cases = [REPO / "cases/case1.toml"]
    lv = LEVELS[0]
    plain = {s.model: s.fingerprint() for s in plan_level(cases, lv, ["sph", "ancm"], None)}
    kernel = plan_level(cases, lv, ["sph", "ancm"], None, {"sph.hoop_term": "kernel"})
    for s in kernel:
        differ = {k for k, v in s.fingerprint()["case"].items() if plain[s.model]["case"][k] != v}
        assert differ == ({"sph.hoop_term"} if s.model == "sph" else set())
        assert s.case.sph_parameters.hoop_term == ("kernel" if s.model == "sph" else "analytic")
    with pytest.raises(ValueError, match="sph.KEY"):
        plan_level(cases, lv, ["sph"], None, {"run.dt_s": 1e-7})


def _table(series: dict[str, list[float]]) -> dict:
    """joint_table of metrics given coarsest first (R0/24, R0/48, R0/96)."""
    per_level = [{k: v[i] for k, v in series.items()} for i in range(3)]
    return joint_table(LEVELS, per_level, R0)


def test_selected_level_is_the_finest_of_each_metrics_coarsest_within_tol():
    from ancm_fenicsx.study.joint import selected_level

    table = _table(
        {
            # 1 + 0.16 (dx / dx_24)^2: 16, 4, 1 % from the extrapolated 1.0 -> R0_48
            "case1:sph:a": [1.16, 1.04, 1.01],
            # an error 0.01 + 0.04 (dx / dx_24)^2: 4, 1, 0.25 points -> R0_24
            "case1:ancm-rw:peak_force_error": [0.05, 0.02, 0.0125],
            # oscillating by 20 %: not converging, left out of the rule
            "case1:sph:b": [1.0, 1.2, 1.0],
        }
    )
    names = [lv.name for lv in LEVELS[::-1]]  # finest first
    choice = selected_level(table, names)
    assert choice["level"] == "R0_48"
    assert choice["per_metric"]["case1:sph:a"]["coarsest"] == "R0_48"
    assert choice["per_metric"]["case1:sph:a"]["deviations"] == pytest.approx(
        [0.01, 0.04, 0.16], abs=1e-9
    )
    pf = choice["per_metric"]["case1:ancm-rw:peak_force_error"]
    assert pf["coarsest"] == "R0_24" and pf["unit"] == "points"
    assert pf["deviations"] == pytest.approx([0.0025, 0.01, 0.04], abs=1e-9)
    assert choice["not_converging"] == ["case1:sph:b"]


def test_no_level_is_selected_when_a_converging_metric_is_off_at_the_finest():
    from ancm_fenicsx.study.joint import selected_level

    # 1 + 0.8 (dx / dx_24): p = 1, extrapolated 1.0, the finest still 20 % off
    table = _table({"case1:sph:a": [1.8, 1.4, 1.2], "case1:sph:c": [1.16, 1.04, 1.01]})
    choice = selected_level(table, [lv.name for lv in LEVELS[::-1]])
    assert choice["level"] is None and choice["per_metric"]["case1:sph:a"]["coarsest"] is None


def test_selection_markdown_states_the_level_and_each_metrics_distance():
    from ancm_fenicsx.study.joint_report import selection_markdown

    table = _table({"case1:sph:a": [1.16, 1.04, 1.01], "case1:sph:b": [1.0, 1.2, 1.0]})
    text = selection_markdown(table, LEVELS)
    assert text.startswith("Selected: **R0_48**")
    assert "| case1:sph:a | 16.0 % | 4.0 % | 1.0 % | relative | R0_48 |" in text
    assert "Not converging (left out): case1:sph:b" in text


def test_a_levels_table_is_made_of_the_droplet_the_settings_name(tmp_path, monkeypatch):
    # ensure_rigid_wall_table hands the table maker case 1's ring droplet at the level's
    # spacing with the droplet settings of --droplet-set (the maker itself is tested in
    # tests/loads/test_rigid_wall.py); an existing table is not made again
    from ancm_fenicsx.loads import rigid_wall
    from ancm_fenicsx.study.joint import ensure_rigid_wall_table

    made = []

    def fake(case, path, say=print):
        made.append(case)
        Path(path).write_text("table")

    monkeypatch.setattr(rigid_wall, "make_rigid_wall_table", fake)
    lv, out = LEVELS[1], tmp_path / "t.h5"
    settings = {"sph.hoop_term": "kernel"}
    assert ensure_rigid_wall_table(REPO / "cases/case1.toml", lv, out, droplet_settings=settings)
    ensure_rigid_wall_table(REPO / "cases/case1.toml", lv, out, droplet_settings=settings)
    (case,) = made
    assert out.read_text() == "table" and not out.with_name("t.h5.part").exists()
    assert case.sph.geometry == "axisymmetric" and case.sph_parameters.hoop_term == "kernel"
    assert case.sph.dx_m == pytest.approx(case.droplet.radius_m / 48, rel=1e-12)
