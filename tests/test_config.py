"""Case files: the paper's tables, overrides, and clear errors for bad input."""

from __future__ import annotations

import math

import pytest

from ancm_fenicsx.config import CaseError, load_case, parse_override
from tests.conftest import REPO

PAPER_E = {1: 47400.0, 2: 20000.0, 3: 12000.0, 4: 10000.0, 5: 4740.0}


@pytest.mark.parametrize("i", sorted(PAPER_E))
def test_case_files_hold_the_papers_tables(i):
    case = load_case(REPO / "cases" / f"case{i}.toml")
    assert case.substrate["youngs_modulus_Pa"] == PAPER_E[i]  # Table 2
    assert case.substrate["poisson_ratio"] == 0.499  # Table 1
    assert case.substrate["density_kg_m3"] == 1000.0
    assert case.droplet["radius_m"] == 1.5e-3 and case.droplet["speed_m_s"] == 2.0
    assert case.droplet["density_kg_m3"] == 815.546
    dims = (case.substrate[k] for k in ("length_m", "width_m", "height_m"))
    assert tuple(dims) == (15e-3, 15e-3, 4.5e-3)
    # the load end time is the paper's 1.39 ms for the Table 1 droplet
    end_s = case.load["end_time_nondim"] * 1.5e-3 / 2.0
    assert end_s == pytest.approx(1.39e-3, rel=1e-12)


def test_override_parsing():
    assert parse_override("substrate.youngs_modulus_Pa=2e4") == (
        "substrate",
        "youngs_modulus_Pa",
        2e4,
    )
    assert parse_override("substrate.boundary=fixed") == ("substrate", "boundary", "fixed")
    assert parse_override("run.probe_radii_m=[0, 1e-3]") == ("run", "probe_radii_m", [0, 1e-3])
    case = load_case(REPO / "cases/case1.toml", ["substrate.youngs_modulus_Pa=12000"])
    assert case.substrate["youngs_modulus_Pa"] == 12000.0
    with pytest.raises(CaseError, match="SECTION.KEY=VALUE"):
        parse_override("novalue")


BAD = [
    ("substrate.poisson_ratio=0.5", r"\[substrate\] poisson_ratio = 0.5: must lie in \(-1, 0.5\)"),
    ("substrate.poisson_ratio=0.7", r"poisson_ratio = 0.7"),
    ("substrate.poisson_ratio=-1.0", r"poisson_ratio = -1.0: must lie in \(-1, 0.5\)"),
    ("substrate.youngs_modulus_Pa=-5.0", r"youngs_modulus_Pa = -5.0: must be positive"),
    ("substrate.youngs_modulus_Pa=[1, 2]", r"youngs_modulus_Pa = \[1, 2\]: expected a number"),
    ("substrate.boundary=3", r"boundary = 3: expected a string"),
    ("run.probe_radii_m=0.5", r"probe_radii_m = 0.5: expected a list of numbers"),
    ("run.end_time_s=-1", r"\[run\] end_time_s = -1.0: must be positive"),
    ("substrate.youngs_modulus_Pa=0", r"youngs_modulus_Pa = 0.0: must be positive"),
    ("substrate.youngs_modulus_Pa='soft'", r"youngs_modulus_Pa = 'soft': expected a number"),
    ("substrate.colour=1", r"unknown key \[substrate\] colour"),
    ("droplet.radius_m=8e-3", r"droplet .* is not smaller than the substrate"),
    ("substrate.h_top_m=500e-6", r"h_top_m = 0.0005: element size above R0/4"),
    ("substrate.h_bottom_m=500e-6", r"h_bottom_m = 0.0005: element size above R0/4"),
    ("substrate.boundary=open", r"boundary = 'open': must be one of"),
    ("run.probe_radii_m=[0, 9e-3]", r"probe_radii_m .* must lie in"),
    ("load.model=cfd", r"\[load\] model = 'cfd'"),
    ("load.model=table", r"table_path .* is required"),
    ("droplet.impact_angle_deg=45", r"only normal impact"),
    ("extra.key=1", r"unknown section \[extra\]"),
]


@pytest.mark.parametrize("override, message", BAD)
def test_bad_input_names_file_and_key(override, message):
    with pytest.raises(CaseError, match=message) as err:
        load_case(REPO / "cases/case1.toml", [override])
    assert "case1.toml" in str(err.value)


def test_missing_key(tmp_path):
    text = (REPO / "cases/case1.toml").read_text().replace("speed_m_s = 2.0", "")
    path = tmp_path / "broken.toml"
    path.write_text(text)
    with pytest.raises(CaseError, match=r"broken.toml: \[droplet\] speed_m_s is missing"):
        load_case(path)


def test_missing_section(tmp_path):
    text = (REPO / "cases/case1.toml").read_text()
    start, end = text.index("[droplet]"), text.index("[substrate]")
    path = tmp_path / "nodroplet.toml"
    path.write_text(text[:start] + text[end:])
    with pytest.raises(CaseError, match=r"nodroplet.toml: \[droplet\] radius_m is missing"):
        load_case(path)


def test_defaults_fill_in(tmp_path):
    case = load_case(REPO / "cases/case1.toml")
    assert math.isnan(case.load["end_time_s"])
    assert case.run["quarter"] is False


@pytest.mark.parametrize(
    "end_time_s, expected_us", [(3.0e-3, [120, 240, 360, 480, 590]), (3.0e-4, [120, 240])]
)
def test_defaults_are_the_papers_load_end_and_field_times(tmp_path, end_time_s, expected_us):
    lines = (REPO / "cases/case1.toml").read_text().splitlines()
    drop = ("end_time_nondim", "output_times_s")
    path = tmp_path / "defaults.toml"
    path.write_text("\n".join(ln for ln in lines if not ln.startswith(drop)) + "\n")
    case = load_case(path, [f"run.end_time_s={end_time_s}"])
    # section 3.1: the analytical force of case 1 vanishes at 1.39 ms, with R0/U0 = 0.75 ms
    assert case.load["end_time_nondim"] * 1.5e-3 / 2.0 == pytest.approx(1.39e-3, rel=1e-12)
    # Fig. 5's times, those within the run
    assert case.run["output_times_s"] == pytest.approx([t * 1e-6 for t in expected_us])
