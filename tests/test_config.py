"""Case files: the paper's tables, overrides, resolution, and clear errors for bad input."""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from ancm_fenicsx.config import (
    OPERATORS,
    REQUIRED,
    SCHEMA,
    Case,
    CaseError,
    CaseInfo,
    Droplet,
    GeometryAwareOptions,
    LoadOptions,
    RunOptions,
    SPHOptions,
    Substrate,
    apply_overrides,
    load_case,
    parse_override,
    validate_case,
)
from meshes.substrate import graded_lines
from tests.conftest import REPO

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial

PAPER_E = {1: 47400.0, 2: 20000.0, 3: 12000.0, 4: 10000.0, 5: 4740.0}
CASE1 = REPO / "cases" / "case1.toml"
R0, U0, RHO = 1.5e-3, 2.0, 815.546
CLASSES = {
    "case": CaseInfo,
    "droplet": Droplet,
    "substrate": Substrate,
    "load": LoadOptions,
    "run": RunOptions,
    "sph": SPHOptions,
    "geometry_aware": GeometryAwareOptions,
}


@pytest.fixture(scope="module")
def case1() -> Case:
    return load_case(CASE1)


@pytest.mark.parametrize("i", sorted(PAPER_E))
def test_case_files_hold_the_papers_tables(i):
    case = load_case(REPO / "cases" / f"case{i}.toml")
    assert case.substrate["youngs_modulus_Pa"] == PAPER_E[i]  # Table 2
    assert case.substrate["poisson_ratio"] == 0.499  # Table 1
    assert case.substrate["density_kg_m3"] == 1000.0
    assert case.droplet["radius_m"] == R0 and case.droplet["speed_m_s"] == U0
    assert case.droplet["density_kg_m3"] == RHO
    dims = (case.substrate[k] for k in ("length_m", "width_m", "height_m"))
    assert tuple(dims) == (15e-3, 15e-3, 4.5e-3)
    # the load end time is the paper's 1.39 ms for the Table 1 droplet
    end_s = case.load["end_time_nondim"] * R0 / U0
    assert end_s == pytest.approx(1.39e-3, rel=1e-12)
    assert case.load.end_time_s == pytest.approx(1.39e-3, rel=1e-12)


@pytest.mark.parametrize("path", sorted((REPO / "cases").glob("case*.toml")), ids=lambda p: p.name)
def test_every_case_file_loads(path):
    case = load_case(path)
    assert case.source == str(path)
    for name, cls in CLASSES.items():
        assert isinstance(case[name], cls) and case[name] is getattr(case, name)
        assert cls.section == name


def test_override_parsing():
    assert parse_override("substrate.youngs_modulus_Pa=2e4") == (
        "substrate",
        "youngs_modulus_Pa",
        2e4,
    )
    assert parse_override("substrate.boundary=fixed") == ("substrate", "boundary", "fixed")
    assert parse_override("run.probe_radii_m=[0, 1e-3]") == ("run", "probe_radii_m", [0, 1e-3])
    assert math.isnan(parse_override("load.end_time_s=nan")[2])
    case = load_case(CASE1, ["substrate.youngs_modulus_Pa=12000"])
    assert case.substrate["youngs_modulus_Pa"] == 12000.0
    assert load_case(CASE1, {"substrate.youngs_modulus_Pa": 12000}) == case
    with pytest.raises(CaseError, match="SECTION.KEY=VALUE"):
        parse_override("novalue")


def test_apply_overrides_copies_and_refuses_malformed_keys():
    raw = {"substrate": {"youngs_modulus_Pa": 1.0}, "run": {"probe_radii_m": [0.0]}}
    new = apply_overrides(raw, ["substrate.youngs_modulus_Pa=2.0", "load.model=table"])
    assert new == {
        "substrate": {"youngs_modulus_Pa": 2.0},
        "run": {"probe_radii_m": [0.0]},
        "load": {"model": "table"},
    }
    assert raw == {"substrate": {"youngs_modulus_Pa": 1.0}, "run": {"probe_radii_m": [0.0]}}
    assert new["run"]["probe_radii_m"] is not raw["run"]["probe_radii_m"]
    with pytest.raises(CaseError, match="expected 'section.key'"):
        apply_overrides(raw, {"youngs_modulus_Pa": 2.0})


BAD = [
    ("substrate.poisson_ratio=0.5", r"\[substrate\] poisson_ratio = 0.5: must lie in \(-1, 0.5\)"),
    ("substrate.poisson_ratio=0.7", r"poisson_ratio = 0.7"),
    ("substrate.poisson_ratio=-1.0", r"poisson_ratio = -1.0: must lie in \(-1, 0.5\)"),
    ("substrate.youngs_modulus_Pa=-5.0", r"youngs_modulus_Pa = -5.0: must be positive"),
    ("substrate.youngs_modulus_Pa=[1, 2]", r"youngs_modulus_Pa = \[1, 2\]: expected a number"),
    ("substrate.youngs_modulus_Pa=true", r"youngs_modulus_Pa = True: expected a number"),
    ("substrate.youngs_modulus_Pa=inf", r"youngs_modulus_Pa = inf: must be finite"),
    ("substrate.youngs_modulus_Pa=nan", r"youngs_modulus_Pa = nan: expected a number, not NaN"),
    ("substrate.boundary=3", r"boundary = 3: expected a string"),
    ("run.probe_radii_m=0.5", r"probe_radii_m = 0.5: expected a list of numbers"),
    ("run.probe_radii_m=[0, true]", r"probe_radii_m = \[0, True\]: expected a list of numbers"),
    ("run.end_time_s=-1", r"\[run\] end_time_s = -1.0: must be positive"),
    ("substrate.youngs_modulus_Pa=0", r"youngs_modulus_Pa = 0.0: must be positive"),
    ("substrate.youngs_modulus_Pa='soft'", r"youngs_modulus_Pa = 'soft': expected a number"),
    ("substrate.colour=1", r"unknown key \[substrate\] colour"),
    ("droplet.radius_m=8e-3", r"\[droplet\] radius_m = 0.008: the droplet .* is not smaller"),
    ("substrate.h_top_m=500e-6", r"h_top_m = 0.0005: element size above R0/4"),
    ("substrate.h_bottom_m=500e-6", r"h_bottom_m = 0.0005: element size above R0/4"),
    ("substrate.h_side_m=100e-6", r"h_side_m = 0.0001: must be 0 or inf \(no cap\)"),
    ("substrate.h_side_m=-1.0", r"h_side_m = -1.0: must be 0 or inf \(no cap\)"),
    ("substrate.boundary=open", r"boundary = 'open': must be one of"),
    ("substrate.boundary_bottom=open", r"boundary_bottom = 'open': must be empty or one of"),
    ("substrate.grading_start_m=0", r"grading_start_m = 0.0: must be positive"),
    ("substrate.grading_ratio=2.5", r"grading_ratio = 2.5: must lie in \(1, 2\]"),
    ("run.probe_radii_m=[0, 9e-3]", r"probe_radii_m .* must lie in"),
    ("run.output_times_s=[1e-4, -1e-4]", r"output_times_s .* every output time must be >= 0"),
    ("run.output_times_s=[1e-4, inf]", r"output_times_s .* every value must be finite"),
    ("run.dt_s=-1e-6", r"\[run\] dt_s = -1e-06: must be positive, or 0"),
    ("run.dt_safety=1.5", r"dt_safety = 1.5: must lie in \(0, 1\]"),
    ("run.max_dt_s=-1e-6", r"\[run\] max_dt_s = -1e-06: must be positive, or 0 for no cap"),
    ("run.probe_azimuths=0", r"\[run\] probe_azimuths = 0: must be at least 1"),
    ("run.bulk_viscosity=1", r"bulk_viscosity = 1.0: must lie in \[0, 1\)"),
    ("run.progress_interval_s=0", r"progress_interval_s = 0.0: must be positive"),
    ("run.operator=fast", r"\[run\] operator = 'fast': must be one of"),
    ("run.max_steps=-1", r"\[run\] max_steps = -1: must be positive, or 0 for no cap"),
    ("run.max_steps=2.0", r"\[run\] max_steps = 2.0: expected an integer"),
    ("run.quarter=1", r"\[run\] quarter = 1: expected true or false"),
    ("load.model=cfd", r"\[load\] model = 'cfd'"),
    ("load.model=table", r"table_path .* is required"),
    ("load.quadrature_degree=4.5", r"quadrature_degree = 4.5: expected an integer"),
    ("load.quadrature_degree=true", r"quadrature_degree = True: expected an integer"),
    ("load.quadrature_degree=0", r"quadrature_degree = 0: must lie in \[1, 20\]"),
    ("load.end_time_nondim=0", r"end_time_nondim = 0.0: must be positive \(inf for no end\)"),
    ("load.end_time_s=-1e-3", r"\[load\] end_time_s = -0.001: must be positive"),
    ("droplet.speed_m_s=1e300", r"\[droplet\] speed_m_s = 1e\+300: must be below 1,000 m/s"),
    ("sph.dx_m=-1e-5", r"\[sph\] dx_m = -1e-05: must be positive, or 0 for R0/24"),
    ("sph.dx_m=1.5e-3", r"\[sph\] dx_m = 0.0015: particle spacing above R0/4"),
    ("sph.dx_m=1e-300", r"\[sph\] dx_m = 1e-300: R0 / dx = 1.5e\+297: more than 1e\+09 particles"),
    ("sph.sound_speed_m_s=1e300", r"\[sph\] sound_speed_m_s = 1e\+300: above 15000 m/s"),
    ("sph.sound_speed_m_s=-1", r"\[sph\] sound_speed_m_s = -1.0: must be positive, or 0"),
    ("sph.contact_damping_ratio=-0.1", r"contact_damping_ratio = -0.1: must be >= 0"),
    ("sph.contact_damping_ratio=inf", r"contact_damping_ratio = inf: must be finite"),
    ("sph.substepping=adaptive", r"\[sph\] substepping = 'adaptive': must be one of"),
    ("sph.tensile_correction=clip", r"\[sph\] tensile_correction = 'clip': must be one of"),
    (
        "sph.tensile_correction=pressure-cutoff",
        r"tensile_correction = 'pressure-cutoff': is the ring",
    ),
    ("sph.hoop_term=exact", r"\[sph\] hoop_term = 'exact': must be one of"),
    ("sph.hoop_term=kernel", r"hoop_term = 'kernel': is the ring"),
    ("geometry_aware.arrival=early", r"\[geometry_aware\] arrival = 'early': must be one of"),
    ("geometry_aware.follower=1", r"\[geometry_aware\] follower = 1: expected true or false"),
    ("droplet.impact_angle_deg=45", r"only normal impact"),
    ("extra.key=1", r"unknown section \[extra\]"),
]


@pytest.mark.parametrize("override, message", BAD)
def test_bad_input_names_file_and_key(override, message):
    with pytest.raises(CaseError, match=message) as err:
        load_case(CASE1, [override])
    assert "case1.toml" in str(err.value)


@pytest.mark.parametrize(
    "key, default, other",
    [("tensile_correction", "none", "pressure-cutoff"), ("hoop_term", "analytic", "kernel")],
)
def test_the_ring_droplets_options_reach_its_parameters(key, default, other):
    # the default by default (every existing number unchanged); on the section, or for the
    # ring droplet's table from a 3D case, the named value is resolved into SPHParameters
    assert getattr(load_case(CASE1).sph_parameters, key) == default
    on = [f"sph.{key}={other}"]
    for geometry in (["substrate.geometry=axisymmetric"], ["sph.geometry=axisymmetric"]):
        case = load_case(CASE1, [*geometry, *on])
        assert getattr(case.sph_parameters, key) == other


def test_ring_probes_are_refused_on_the_axisymmetric_substrate():
    axi = ["substrate.geometry=axisymmetric", "run.probe_azimuths=8"]
    with pytest.raises(CaseError, match=r"probe_azimuths = 8: must be 1 on the axisymmetric"):
        load_case(CASE1, axi)
    assert load_case(CASE1, ["run.probe_azimuths=8"]).run.probe_azimuths == 8


def test_a_fixed_step_above_the_cap_is_refused():
    with pytest.raises(CaseError, match=r"\[run\] dt_s = 2e-06: is above \[run\] max_dt_s = 1e-06"):
        load_case(CASE1, ["run.dt_s=2e-6", "run.max_dt_s=1e-6"])
    assert load_case(CASE1, ["run.dt_s=1e-6", "run.max_dt_s=1e-6"]).run.dt_s == 1e-6


def test_missing_key(tmp_path):
    text = CASE1.read_text().replace("speed_m_s = 2.0", "")
    path = tmp_path / "broken.toml"
    path.write_text(text)
    with pytest.raises(CaseError, match=r"broken.toml: \[droplet\] speed_m_s is missing"):
        load_case(path)


def test_missing_section(tmp_path):
    text = CASE1.read_text()
    start, end = text.index("[droplet]"), text.index("[substrate]")
    path = tmp_path / "nodroplet.toml"
    path.write_text(text[:start] + text[end:])
    with pytest.raises(CaseError, match=r"nodroplet.toml: \[droplet\] radius_m is missing"):
        load_case(path)


def test_missing_or_malformed_file(tmp_path):
    with pytest.raises(CaseError, match="case file not found"):
        load_case(tmp_path / "none.toml")
    path = tmp_path / "bad.toml"
    path.write_text("[droplet\n")
    with pytest.raises(CaseError, match=r"bad.toml: not valid TOML"):
        load_case(path)
    with pytest.raises(CaseError, match=r"<case>: \[droplet\] must be a table"):
        validate_case({"droplet": 1.0})


def test_defaults_fill_in(case1):
    assert math.isnan(case1.raw["load"]["end_time_s"])  # the file's sentinel, kept in raw
    assert case1.load["end_time_s"] == pytest.approx(1.39e-3, rel=1e-12)  # resolved
    assert case1.run["quarter"] is False
    assert case1.run.max_steps is None and "max_steps" not in case1.raw["run"]
    assert case1.geometry_aware.follower is True and case1.geometry_aware.arrival == "wetted-mean"
    assert case1.substrate.grading_start_m == math.inf


@pytest.mark.parametrize(
    "end_time_s, expected_us", [(3.0e-3, [120, 240, 360, 480, 590]), (3.0e-4, [120, 240])]
)
def test_defaults_are_the_papers_load_end_and_field_times(tmp_path, end_time_s, expected_us):
    lines = CASE1.read_text().splitlines()
    drop = ("end_time_nondim", "output_times_s")
    path = tmp_path / "defaults.toml"
    path.write_text("\n".join(ln for ln in lines if not ln.startswith(drop)) + "\n")
    case = load_case(path, [f"run.end_time_s={end_time_s}"])
    # section 3.1: the analytical force of case 1 vanishes at 1.39 ms, with R0/U0 = 0.75 ms
    assert case.load["end_time_nondim"] * R0 / U0 == pytest.approx(1.39e-3, rel=1e-12)
    # Fig. 5's times, those within the run
    assert case.run["output_times_s"] == pytest.approx([t * 1e-6 for t in expected_us])
    # a case's own defaults follow a later override of the run's end
    longer = case.with_overrides({"run.end_time_s": 3.0e-3})
    assert len(longer.run.output_times_s) == 5


# (overrides, "section.key", resolved value)
SENTINELS = [
    ({"load.end_time_s": math.nan}, "load.end_time_s", 1.8533333333333333 * R0 / U0),
    ({"load.end_time_s": 1e-3}, "load.end_time_nondim", 1e-3 * U0 / R0),
    ({"load.end_time_s": 1e-3}, "load.end_time_s", 1e-3),
    ({"load.end_time_nondim": 1.0}, "load.end_time_s", R0 / U0),
    ({"load.end_time_nondim": math.inf}, "load.end_time_s", math.inf),
    ({"load.end_time_s": math.inf}, "load.end_time_nondim", math.inf),
    ({"load.table_path": ""}, "load.table_path", None),
    ({"load.table_path": "/abs/p.csv"}, "load.table_path", "/abs/p.csv"),
    ({"load.table_path": "data/p.h5"}, "load.table_path", str(REPO / "cases/data/p.h5")),
    ({"load.table_path": "../p.csv"}, "load.table_path", str(REPO / "p.csv")),
    ({"substrate.boundary_bottom": ""}, "substrate.boundary_bottom", "absorbing"),
    (
        {"substrate.boundary": "fixed", "substrate.boundary_bottom": ""},
        "substrate.boundary_bottom",
        "fixed",
    ),
    (
        {"substrate.boundary": "fixed", "substrate.boundary_bottom": "absorbing"},
        "substrate.boundary_bottom",
        "absorbing",
    ),
    ({"substrate.h_side_m": 0.0}, "substrate.h_side_m", math.inf),
    ({"substrate.h_side_m": math.inf}, "substrate.h_side_m", math.inf),
    ({"substrate.h_side_m": 1e-3}, "substrate.h_side_m", 1e-3),
    ({"run.dt_s": 0.0}, "run.dt_s", None),
    ({"run.dt_s": 1e-6}, "run.dt_s", 1e-6),
    ({"run.max_dt_s": 0.0}, "run.max_dt_s", None),
    ({"run.max_dt_s": 5e-7}, "run.max_dt_s", 5e-7),
    ({}, "run.max_steps", None),
    ({"run.max_steps": 0}, "run.max_steps", None),
    ({"run.max_steps": 7}, "run.max_steps", 7),
    ({"sph.dx_m": 0.0}, "sph.dx_m", R0 / 24),
    ({"sph.dx_m": 1e-4}, "sph.dx_m", 1e-4),
    ({"sph.sound_speed_m_s": 0.0}, "sph.sound_speed_m_s", 20.0 * U0),
    ({"sph.sound_speed_m_s": 55.0}, "sph.sound_speed_m_s", 55.0),
    ({"run.output_times_s": [3e-4, 1e-4, 2e-4]}, "run.output_times_s", [1e-4, 2e-4, 3e-4]),
    ({"run.output_times_s": []}, "run.output_times_s", []),
    # times after the end are kept (the runner writes those within the run)
    ({"run.output_times_s": [5e-3, 1e-4]}, "run.output_times_s", [1e-4, 5e-3]),
]


@pytest.mark.parametrize("overrides, key, expected", SENTINELS)
def test_sentinels_resolve_to_their_meaning(case1, overrides, key, expected):
    case = case1.with_overrides(overrides)
    value = case.flat()[key]
    section, name = key.split(".")
    assert case[section][name] == value
    if expected is None or isinstance(expected, str):
        assert value == expected
    else:
        assert value == pytest.approx(expected, rel=1e-12)
        assert type(value) is type(expected)


def test_relative_table_path_without_a_file_is_against_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    raw = apply_overrides(load_case(CASE1).raw, {"load.table_path": "p.csv"})
    case = validate_case(raw)
    assert case.source == "<case>"
    assert case.load.table_path == os.path.join(str(tmp_path), "p.csv")


def test_the_derived_sound_speed_is_the_sph_solvers(case1):
    from sph.parameters import SPHParameters

    for dx in (0.0, 1e-4):
        case = case1.with_overrides({"sph.dx_m": dx, "sph.sound_speed_m_s": 0.0})
        default = SPHParameters(dx_m=case.sph.dx_m, sound_speed_m_s=None).resolve(R0, U0, RHO)
        assert case.sph.sound_speed_m_s == default.sound_speed_m_s


def test_the_default_contact_damping_is_the_sph_solvers(case1):
    from sph.parameters import SPHParameters

    assert case1.sph.contact_damping_ratio == SPHParameters().contact_damping_ratio == 0.5


def test_the_substepping_rules_are_the_couplings(case1):
    from ancm_fenicsx.config import _SUBSTEPPINGS
    from sph.coupling import SUBSTEPPING

    assert set(_SUBSTEPPINGS) == set(SUBSTEPPING)
    assert case1.sph.substepping == "straddling"


@pytest.mark.parametrize(
    "key, values", [("tensile_correction", "TENSILE_CORRECTIONS"), ("hoop_term", "HOOP_TERMS")]
)
def test_the_ring_droplets_option_values_are_the_droplets(case1, key, values):
    # the case file's values are the ring droplet's, default first (the same spelling in both)
    import ancm_fenicsx.config as config
    import sph.parameters

    droplets = getattr(sph.parameters, values)
    assert getattr(config, f"_{values}") == droplets
    assert getattr(case1.sph, key) == droplets[0] == getattr(sph.parameters.SPHParameters(), key)


@pytest.mark.parametrize(
    "dx_m, ok", [(R0 / 24, True), (R0 / 4, True), (1.01 * R0 / 4, False), (2 * R0, False)]
)
def test_sph_spacing_above_a_quarter_radius_is_refused(case1, dx_m, ok):
    if ok:
        assert case1.with_overrides({"sph.dx_m": dx_m}).sph.dx_m == dx_m
    else:
        with pytest.raises(CaseError, match=r"case1.toml: \[sph\] dx_m = .*above R0/4"):
            case1.with_overrides({"sph.dx_m": dx_m})


FLOAT_KEYS = [f"{s}.{k}" for s, keys in SCHEMA.items() for k, v in keys.items() if v[0] is float]
#: the non-finite inputs with a meaning, and what each resolves to ("section.key": value)
NONFINITE_OK = {
    ("substrate.grading_start_m", "inf"): {"substrate.grading_start_m": math.inf},
    ("substrate.h_side_m", "inf"): {"substrate.h_side_m": math.inf},
    ("load.end_time_nondim", "inf"): {"load.end_time_s": math.inf},
    ("load.end_time_s", "inf"): {"load.end_time_nondim": math.inf},
    ("load.end_time_s", "nan"): {"load.end_time_s": 1.8533333333333333 * R0 / U0},
    ("run.checkpoint_interval_s", "inf"): {"run.checkpoint_interval_s": math.inf},
}


@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
@pytest.mark.parametrize("key", FLOAT_KEYS)
def test_non_finite_numbers_are_refused_unless_they_have_a_meaning(case1, key, value):
    if (key, value) in NONFINITE_OK:
        flat = case1.with_overrides([f"{key}={value}"]).flat()
        for k, expected in NONFINITE_OK[key, value].items():
            assert flat[k] == pytest.approx(expected, rel=1e-12)
        return
    section, name = key.split(".")
    with pytest.raises(CaseError, match=rf"case1.toml: \[{section}\] {name} = ") as err:
        case1.with_overrides([f"{key}={value}"])
    assert value.lstrip("-") in str(err.value)


@pytest.mark.parametrize("key", ["run.output_times_s", "run.probe_radii_m"])
@pytest.mark.parametrize("value", ["inf", "nan"])
def test_non_finite_list_entries_are_refused(case1, key, value):
    section, name = key.split(".")
    with pytest.raises(CaseError, match=rf"\[{section}\] {name} = .*must be finite"):
        case1.with_overrides([f"{key}=[0.0, {value}]"])


def test_with_overrides_revalidates_and_leaves_the_original_untouched(case1):
    before_raw, before = dict(case1.raw), case1.flat()
    case = case1.with_overrides(["substrate.youngs_modulus_Pa=4740", "run.dt_s=1e-6"])
    assert case.source == case1.source
    assert case.substrate.youngs_modulus_Pa == 4740.0 and case.run.dt_s == 1e-6
    assert case.raw["substrate"]["youngs_modulus_Pa"] == 4740
    assert case1.substrate.youngs_modulus_Pa == 47400.0 and case1.run.dt_s is None
    assert case1.raw == before_raw and case1.flat() == before
    again = case.with_overrides({"run.dt_s": 0.0})  # overrides accumulate on raw
    assert again.substrate.youngs_modulus_Pa == 4740.0 and again.run.dt_s is None
    with pytest.raises(CaseError, match=r"case1.toml: \[substrate\] poisson_ratio = 0.5"):
        case1.with_overrides(["substrate.poisson_ratio=0.5"])
    with pytest.raises(CaseError, match=r"unknown key \[run\] steps"):
        case1.with_overrides({"run.steps": 3})
    with pytest.raises(CaseError, match="SECTION.KEY=VALUE"):
        case1.with_overrides(["run"])
    assert case1.flat() == before


#: the case-file schema written out by hand (section -> key -> (type, default)): what a case
#: file may hold and what it gets when it leaves a key out; a change here is a change of the
#: case-file format and must be made on purpose, in both places
INF, NAN = math.inf, math.nan
DOCUMENTED_SCHEMA = {
    "case": {"name": (str, "case"), "description": (str, "")},
    "droplet": {
        "radius_m": (float, REQUIRED),
        "speed_m_s": (float, REQUIRED),
        "density_kg_m3": (float, REQUIRED),
        "kinematic_viscosity_m2_s": (float, REQUIRED),
        "impact_angle_deg": (float, 90.0),
    },
    "substrate": {
        "youngs_modulus_Pa": (float, REQUIRED),
        "poisson_ratio": (float, REQUIRED),
        "density_kg_m3": (float, REQUIRED),
        "length_m": (float, REQUIRED),
        "width_m": (float, REQUIRED),
        "height_m": (float, REQUIRED),
        "h_top_m": (float, REQUIRED),
        "h_bottom_m": (float, REQUIRED),
        "boundary": (str, "absorbing"),
        "boundary_bottom": (str, ""),  # "": as boundary
        "grading_start_m": (float, INF),
        "grading_ratio": (float, 1.2),
        "h_side_m": (float, 0.0),  # 0: no cap
        "geometry": (str, "3d"),
        "axisymmetric_radius": (str, "equal-area"),
    },
    "load": {
        "model": (str, "analytical"),
        "end_time_nondim": (float, 1.39e-3 * 2.0 / 1.5e-3),  # the paper's 1.39 ms, in R0/U0
        "end_time_s": (float, NAN),  # nan: from end_time_nondim
        "table_path": (str, ""),
        "rigid_wall_table": (str, ""),
        "quadrature_degree": (int, 4),
        "beyond_substrate": (str, "refuse"),
    },
    "run": {
        "end_time_s": (float, REQUIRED),
        "output_times_s": (list, [120e-6, 240e-6, 360e-6, 480e-6, 590e-6]),  # Fig. 5
        "probe_radii_m": (list, [0.0, 0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3]),  # Fig. 6
        "probe_azimuths": (int, 1),
        "dt_s": (float, 0.0),  # 0: automatic
        "dt_safety": (float, 0.9),
        "max_dt_s": (float, 0.0),
        "quarter": (bool, False),
        "progress_interval_s": (float, 10.0),
        "bulk_viscosity": (float, 0.0),
        "operator": (str, "structured"),
        "max_steps": (int, 0),
        "checkpoint_interval_s": (float, 300.0),
        "checkpoint_keep": (int, 2),
    },
    "sph": {
        "dx_m": (float, 0.0),  # 0: R0/24
        "sound_speed_m_s": (float, 0.0),  # 0: 20 U0
        "distribution": (str, "packed"),
        "contact_damping_ratio": (float, 0.5),
        "substepping": (str, "straddling"),
        "geometry": (str, ""),  # "": the substrate's
        "tensile_correction": (str, "none"),
        "hoop_term": (str, "analytic"),
    },
    "geometry_aware": {
        "follower": (bool, True),
        "arrival": (str, "wetted-mean"),
        "momentum_bound": (bool, True),
    },
}


def _same_default(got, expected) -> bool:
    if got is REQUIRED or expected is REQUIRED:
        return got is expected
    if isinstance(expected, float) and math.isnan(expected):
        return isinstance(got, float) and math.isnan(got)
    if isinstance(expected, float | list):
        return type(got) is type(expected) and got == pytest.approx(expected, rel=1e-15)
    return type(got) is type(expected) and got == expected


def test_the_schema_is_the_documented_one():
    assert list(SCHEMA) == list(DOCUMENTED_SCHEMA)
    for section, keys in DOCUMENTED_SCHEMA.items():
        assert list(SCHEMA[section]) == list(keys), section
        for key, (kind, default) in keys.items():
            got_kind, got_default, doc = SCHEMA[section][key]
            assert got_kind is kind, f"{section}.{key}"
            assert _same_default(got_default, default), (f"{section}.{key}", got_default)
            assert doc.strip(), f"{section}.{key} has no description"


def test_flat_holds_every_schema_key_resolved(case1):
    flat = case1.flat()
    assert list(flat) == [f"{s}.{k}" for s, keys in DOCUMENTED_SCHEMA.items() for k in keys]
    assert flat["substrate.boundary_bottom"] == "absorbing"
    assert flat["load.table_path"] is None and flat["run.dt_s"] is None
    assert flat["sph.sound_speed_m_s"] == 40.0 and flat["substrate.h_side_m"] == math.inf
    assert not any(isinstance(v, float) and math.isnan(v) for v in flat.values())
    flat["run.output_times_s"].append(1.0)  # a copy
    assert len(case1.run.output_times_s) == 5


def test_sections_are_typed_frozen_and_indexable(case1):
    for name, cls in CLASSES.items():
        section = case1[name]
        assert set(SCHEMA[name]) == {f.name for f in dataclasses.fields(cls)}
        assert list(section.as_dict()) == list(SCHEMA[name])
        for key in SCHEMA[name]:
            assert section[key] == getattr(section, key)
        with pytest.raises(KeyError):
            section["colour"]
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(section, next(iter(SCHEMA[name])), None)
        for f in dataclasses.fields(cls):
            assert f.type is not None and f.metadata["doc"] in (cls.__doc__ or "")
            kind, default = DOCUMENTED_SCHEMA[name][f.name]
            assert f.metadata["kind"] is kind and _same_default(f.metadata["default"], default)
    with pytest.raises(KeyError):
        case1["colour"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        case1.source = "elsewhere"
    assert OPERATORS == ("structured", "assembled")


def test_copy_is_deep(case1):
    twin = case1.copy()
    assert twin == case1 and twin is not case1
    twin.run.output_times_s.append(1.0)
    twin.raw["run"]["end_time_s"] = 1.0
    assert len(case1.run.output_times_s) == 5 and case1.raw["run"]["end_time_s"] == 3e-3


@pytest.mark.parametrize("start_m", [3.5e-3, 5.0e-3, 6.9e-3, math.inf])
@pytest.mark.parametrize("ratio", [1.1, 1.2, 1.3])
def test_no_side_cap_is_the_same_mesh_for_0_and_inf(case1, start_m, ratio):
    h, half = 125e-6, 7.5e-3
    capped_never = graded_lines(half, h, start_m, ratio, 0.0)
    np.testing.assert_array_equal(graded_lines(half, h, start_m, ratio, math.inf), capped_never)
    np.testing.assert_array_equal(graded_lines(half, h, start_m, ratio), capped_never)
    resolved = case1.with_overrides({"substrate.h_side_m": 0.0}).substrate.h_side_m
    np.testing.assert_array_equal(graded_lines(half, h, start_m, ratio, resolved), capped_never)
