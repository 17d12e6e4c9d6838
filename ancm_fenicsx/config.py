"""Case files: TOML, SI units, validated with errors that name the file and the key.

A case file has the sections ``[case]``, ``[droplet]``, ``[substrate]``, ``[load]``, ``[run]``,
``[sph]`` (the SPH benchmark) and ``[geometry_aware]`` (the geometry-aware ANCM).
:data:`SCHEMA` lists every key with its type, default and meaning; ``README.md`` shows an
example. Values are validated before any MPI collective is reached, so every rank raises the
same :class:`CaseError` for a bad file.
"""

import copy
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "OPERATORS",
    "SCHEMA",
    "Case",
    "CaseError",
    "apply_overrides",
    "load_case",
    "parse_override",
    "validate_case",
]

_REQUIRED = object()

#: section -> key -> (type, default or _REQUIRED, description). ``float`` accepts integers.
SCHEMA: dict[str, dict[str, tuple[Any, Any, str]]] = {
    "case": {
        "name": (str, "case", "short name used in titles"),
        "description": (str, "", "free text"),
    },
    "droplet": {
        "radius_m": (float, _REQUIRED, "droplet radius R0 [m]"),
        "speed_m_s": (float, _REQUIRED, "impact speed U0 [m/s]"),
        "density_kg_m3": (float, _REQUIRED, "liquid density rho_l [kg/m^3]"),
        "kinematic_viscosity_m2_s": (float, _REQUIRED, "liquid kinematic viscosity [m^2/s]"),
        "impact_angle_deg": (float, 90.0, "impact angle from the vertical axis (90 = normal)"),
    },
    "substrate": {
        "youngs_modulus_Pa": (float, _REQUIRED, "Young's modulus E [Pa]"),
        "poisson_ratio": (float, _REQUIRED, "Poisson ratio nu, in (-1, 0.5)"),
        "density_kg_m3": (float, _REQUIRED, "solid density rho_s [kg/m^3]"),
        "length_m": (float, _REQUIRED, "substrate size along x [m]"),
        "width_m": (float, _REQUIRED, "substrate size along y [m]"),
        "height_m": (float, _REQUIRED, "substrate thickness along z [m]"),
        "h_top_m": (float, _REQUIRED, "element size at the impact face [m]"),
        "h_bottom_m": (float, _REQUIRED, "largest element height at the bottom [m]"),
        "boundary": (str, "absorbing", "sides and bottom: 'absorbing' or 'fixed'"),
        "boundary_bottom": (str, "", "override for the bottom: 'absorbing' or 'fixed'"),
        "grading_start_m": (float, math.inf, "in-plane grading beyond |x|, |y| > this [m]"),
        "grading_ratio": (float, 1.2, "growth of the in-plane element size per element"),
        "h_side_m": (float, 0.0, "largest graded in-plane element size [m] (0 = no cap)"),
    },
    "load": {
        "model": (str, "analytical", "'analytical' (eqs. 2-3) or 'table'"),
        # the paper (section 3.1): case 1's analytical force "vanishes at 1.39 ms";
        # 1.39 ms / (R0/U0 = 0.75 ms) = 1.8533 R0/U0, so the end scales with R0/U0
        "end_time_nondim": (
            float,
            1.39e-3 / 0.75e-3,
            "load end time in units of R0/U0 (inf for no end; default the paper's 1.39 ms "
            "in case 1)",
        ),
        "end_time_s": (float, math.nan, "load end time [s]; overrides end_time_nondim"),
        "table_path": (str, "", "CSV or HDF5 pressure table (model = 'table')"),
        "quadrature_degree": (int, 4, "face quadrature degree for the traction"),
    },
    "run": {
        "end_time_s": (float, _REQUIRED, "simulated time [s]"),
        # the paper's Fig. 5; those after [run] end_time_s are left out when defaulted
        "output_times_s": (
            list,
            [120e-6, 240e-6, 360e-6, 480e-6, 590e-6],
            "times of the ParaView field outputs [s] (default: the paper's Fig. 5 times)",
        ),
        "probe_radii_m": (list, [0.0, 0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3], "probe radii [m]"),
        "dt_s": (float, 0.0, "time step [s]; 0 = dt_safety x the stable step"),
        "dt_safety": (float, 0.9, "fraction of the stable step used when dt_s = 0"),
        "quarter": (bool, False, "quarter model on the symmetry planes x = 0, y = 0"),
        "progress_interval_s": (float, 10.0, "wall-clock seconds between progress lines"),
        "bulk_viscosity": (float, 0.0, "linear bulk-viscosity coefficient b1 (0 = none)"),
        "operator": (str, "structured", "K u by 'structured' element kernels or 'assembled'"),
    },
    "geometry_aware": {
        "follower": (bool, True, "pressure along the deformed face's normal, on its area"),
        "arrival": (str, "wetted-mean", "effective time from 'wetted-mean', 'local' or 'none'"),
        "momentum_bound": (bool, True, "end the load once its impulse reaches m U0"),
    },
    "sph": {
        "dx_m": (float, 0.0, "particle spacing [m]; 0 = R0/24"),
        "sound_speed_m_s": (float, 0.0, "numerical sound speed [m/s]; 0 = derived from U0"),
    },
}

_BOUNDARIES = ("absorbing", "fixed")
_LOAD_MODELS = ("analytical", "table")
_ARRIVALS = ("wetted-mean", "local", "none")
#: ``[run] operator`` values (see :mod:`ancm_fenicsx.operator`), the default first.
OPERATORS = ("structured", "assembled")


class CaseError(ValueError):
    """A case file is malformed or physically inadmissible."""


@dataclass
class Case:
    """A validated case: ``case.section[key]`` in SI units, plus where it came from."""

    source: str
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.sections[section]

    @property
    def droplet(self) -> dict[str, Any]:
        return self.sections["droplet"]

    @property
    def substrate(self) -> dict[str, Any]:
        return self.sections["substrate"]

    @property
    def load(self) -> dict[str, Any]:
        return self.sections["load"]

    @property
    def run(self) -> dict[str, Any]:
        return self.sections["run"]

    @property
    def sph(self) -> dict[str, Any]:
        return self.sections["sph"]

    def flat(self) -> dict[str, Any]:
        """All parameters as ``{"section.key": value}`` (for HDF5 attributes and JSON)."""
        return {f"{s}.{k}": v for s, keys in self.sections.items() for k, v in keys.items()}

    def copy(self) -> "Case":
        return Case(self.source, copy.deepcopy(self.sections))


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``SECTION.KEY=VALUE``; VALUE is read as TOML (a bare word becomes a string)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise CaseError(f"--set {text!r}: expected SECTION.KEY=VALUE")
    lhs, rhs = text.split("=", 1)
    section, key = lhs.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()
    return section, key, value


def apply_overrides(raw: dict[str, Any], overrides: list[str] | dict[str, Any]) -> dict[str, Any]:
    """Return a copy of raw TOML data with ``SECTION.KEY=VALUE`` overrides applied."""
    raw = copy.deepcopy(raw)
    items = (
        [parse_override(o) for o in overrides]
        if isinstance(overrides, list)
        else [(*k.split(".", 1), v) for k, v in overrides.items()]
    )
    for section, key, value in items:
        raw.setdefault(section, {})[key] = value
    return raw


def _check_type(where: str, value: Any, kind: Any) -> Any:
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CaseError(f"{where} = {value!r}: expected a number")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(f"{where} = {value!r}: expected an integer")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise CaseError(f"{where} = {value!r}: expected true or false")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise CaseError(f"{where} = {value!r}: expected a string")
        return value
    if kind is list:
        if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise CaseError(f"{where} = {value!r}: expected a list of numbers")
        return [float(v) for v in value]
    raise TypeError(kind)  # pragma: no cover


def validate_case(raw: dict[str, Any], source: str = "<case>") -> Case:
    """Check keys, types and physical admissibility; fill defaults. Raises :class:`CaseError`."""
    sections: dict[str, dict[str, Any]] = {}
    for section in raw:
        if section not in SCHEMA:
            raise CaseError(f"{source}: unknown section [{section}] (known: {', '.join(SCHEMA)})")
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        if not isinstance(given, dict):
            raise CaseError(f"{source}: [{section}] must be a table")
        for key in given:
            if key not in keys:
                raise CaseError(
                    f"{source}: unknown key [{section}] {key} (known: {', '.join(keys)})"
                )
        values = {}
        for key, (kind, default, _) in keys.items():
            where = f"{source}: [{section}] {key}"
            if key in given:
                values[key] = _check_type(where, given[key], kind)
            elif default is _REQUIRED:
                raise CaseError(f"{where} is missing")
            else:
                values[key] = copy.deepcopy(default)
        sections[section] = values
    run = sections["run"]
    if "output_times_s" not in raw.get("run", {}):  # the default times, within the run
        run["output_times_s"] = [t for t in run["output_times_s"] if t <= run["end_time_s"]]
    case = Case(source, sections)
    _check_physics(case)
    return case


def _check_physics(case: Case) -> None:
    src = case.source

    def fail(section: str, key: str, why: str) -> None:
        value = case[section][key]
        raise CaseError(f"{src}: [{section}] {key} = {value!r}: {why}")

    d, s, ld, r = case.droplet, case.substrate, case.load, case.run
    for key in ("radius_m", "speed_m_s", "density_kg_m3"):
        if not d[key] > 0:
            fail("droplet", key, "must be positive")
    if d["kinematic_viscosity_m2_s"] < 0:
        fail("droplet", "kinematic_viscosity_m2_s", "must not be negative")
    if d["impact_angle_deg"] != 90.0:
        fail(
            "droplet",
            "impact_angle_deg",
            "only normal impact (90) is supported by the solvers; eq. (1) for other angles "
            "is available as ancm_fenicsx.load.pressure_eq1",
        )
    if not s["youngs_modulus_Pa"] > 0:
        fail("substrate", "youngs_modulus_Pa", "must be positive")
    if not -1.0 < s["poisson_ratio"] < 0.5:
        fail(
            "substrate",
            "poisson_ratio",
            "must lie in (-1, 0.5); 0.5 (incompressible) has no finite P-wave speed for an "
            "explicit solver - use 0.499",
        )
    for key in ("density_kg_m3", "length_m", "width_m", "height_m", "h_top_m", "h_bottom_m"):
        if not s[key] > 0:
            fail("substrate", key, "must be positive")
    if not s["grading_start_m"] > 0:
        fail("substrate", "grading_start_m", "must be positive (inf for a uniform mesh)")
    if not 1.0 < s["grading_ratio"] <= 2.0:
        fail("substrate", "grading_ratio", "must lie in (1, 2]")
    if s["h_side_m"] != 0 and not s["h_side_m"] >= s["h_top_m"]:
        fail("substrate", "h_side_m", "must be 0 (no cap) or at least h_top_m")
    if s["boundary"] not in _BOUNDARIES:
        fail("substrate", "boundary", f"must be one of {_BOUNDARIES}")
    if s["boundary_bottom"] not in ("",) + _BOUNDARIES:
        fail("substrate", "boundary_bottom", f"must be empty or one of {_BOUNDARIES}")
    if 2.0 * d["radius_m"] >= min(s["length_m"], s["width_m"]):
        raise CaseError(
            f"{src}: [droplet] radius_m = {d['radius_m']!r}: the droplet (diameter "
            f"{2 * d['radius_m']:.4g} m) is not smaller than the substrate "
            f"({s['length_m']:.4g} m x {s['width_m']:.4g} m)"
        )
    for key in ("h_top_m", "h_bottom_m"):
        if s[key] > d["radius_m"] / 4.0:
            fail(
                "substrate",
                key,
                f"element size above R0/4 = {d['radius_m'] / 4:.4g} m cannot resolve the "
                "droplet's wetted area",
            )
        if s[key] > s["height_m"]:
            fail("substrate", key, "element size above the substrate height")
    if ld["model"] not in _LOAD_MODELS:
        fail("load", "model", f"must be one of {_LOAD_MODELS}")
    if ld["model"] == "table" and not ld["table_path"]:
        fail("load", "table_path", "is required when [load] model = 'table'")
    if not ld["end_time_nondim"] > 0:
        fail("load", "end_time_nondim", "must be positive (inf for no end)")
    if not math.isnan(ld["end_time_s"]) and not ld["end_time_s"] > 0:
        fail("load", "end_time_s", "must be positive")
    if ld["quadrature_degree"] < 1 or ld["quadrature_degree"] > 20:
        fail("load", "quadrature_degree", "must lie in [1, 20]")
    if not r["end_time_s"] > 0:
        fail("run", "end_time_s", "must be positive")
    if any(not 0 <= t <= r["end_time_s"] for t in r["output_times_s"]):
        fail("run", "output_times_s", "every output time must lie in [0, [run] end_time_s]")
    half = 0.5 * min(s["length_m"], s["width_m"])
    if any(not 0 <= x < half for x in r["probe_radii_m"]):
        fail("run", "probe_radii_m", f"every probe radius must lie in [0, {half:.4g}) m")
    if r["dt_s"] < 0:
        fail("run", "dt_s", "must be positive, or 0 for the automatic stable step")
    if not 0 < r["dt_safety"] <= 1:
        fail("run", "dt_safety", "must lie in (0, 1]")
    if not 0 <= r["bulk_viscosity"] < 1:
        fail("run", "bulk_viscosity", "must lie in [0, 1)")
    if not r["progress_interval_s"] > 0:
        fail("run", "progress_interval_s", "must be positive")
    if r["operator"] not in OPERATORS:
        fail("run", "operator", f"must be one of {OPERATORS}")
    if case["geometry_aware"]["arrival"] not in _ARRIVALS:
        fail("geometry_aware", "arrival", f"must be one of {_ARRIVALS}")
    if case.sph["dx_m"] < 0 or case.sph["sound_speed_m_s"] < 0:
        raise CaseError(f"{src}: [sph] dx_m and sound_speed_m_s must be positive (or 0 = auto)")


def load_case(path: str | Path, overrides: list[str] | dict[str, Any] | None = None) -> Case:
    """Read, override and validate a TOML case file."""
    path = Path(path)
    if not path.is_file():
        raise CaseError(f"{path}: case file not found")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{path}: not valid TOML: {err}") from None
    if overrides:
        raw = apply_overrides(raw, overrides)
    return validate_case(raw, str(path))
