"""Case files: TOML, SI units, validated and resolved, with errors that name the file and the key.

A case file has the sections ``[case]``, ``[droplet]``, ``[substrate]``, ``[load]``, ``[run]``,
``[sph]`` (the SPH benchmark) and ``[geometry_aware]`` (the geometry-aware ANCM). Each section is
a frozen dataclass (:class:`CaseInfo`, :class:`Droplet`, :class:`Substrate`,
:class:`LoadOptions`, :class:`RunOptions`, :class:`SPHOptions`, :class:`GeometryAwareOptions`)
whose fields are the TOML keys; each field's metadata holds its TOML type, its default and its
meaning, and :data:`SCHEMA` is derived from them. ``cases/case1.toml`` is an example.

:func:`validate_case` checks the keys, the types and the physical ranges, then *resolves* every
sentinel of the file format into its meaning, so a :class:`Case` holds no sentinel:

* ``[load] end_time_s`` NaN -> ``end_time_nondim R0 / U0``; if it is given,
  ``end_time_nondim`` -> ``end_time_s U0 / R0`` (both may be inf: no end);
* ``[load] table_path`` ``""`` -> ``None``; a relative path -> an absolute one, against the
  case file's folder (the current directory for a case without a file);
* ``[substrate] boundary_bottom`` ``""`` -> ``boundary``; ``h_side_m`` 0 -> inf (no cap);
* ``[run] dt_s`` 0 -> ``None`` (the solver's ``dt_safety`` x the stable step, capped by
  ``max_dt_s``, whose 0 -> ``None``);
  ``max_steps`` 0 -> ``None`` (no cap); ``output_times_s`` sorted, the default list (the
  paper's Fig. 5 times) cut to ``[run] end_time_s``;
* ``[sph] dx_m`` 0 -> ``R0 / 24``; ``sound_speed_m_s`` 0 -> the SPH solver's default;
  ``geometry`` ``""`` -> ``[substrate] geometry``.

Values are validated before any MPI collective is reached, so every rank raises the same
:class:`CaseError` for a bad file. The rules that need more than the file are here too, applied
before the mesh is built: the SPH droplet's Mach number (:data:`MACH_LIMIT`, checked with the
file), its spacing against the face's elements (:func:`check_contact_resolution`, the ``sph``
model's check), a load table's arrays (:func:`check_load_table`) and its extent on the face
(:func:`check_load_extent`). An admissible case's warnings are in :attr:`Case.warnings`.
"""

import copy
import dataclasses
import functools
import math
import os
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, Literal, NoReturn, TypeVar, get_args

from sph.parameters import SPHParameters  # plain data: no numba

__all__ = [
    "INDENTATION_LIMIT",
    "MACH_DEFAULT",
    "MACH_LIMIT",
    "OPERATORS",
    "REQUIRED",
    "SCHEMA",
    "Case",
    "CaseError",
    "CaseInfo",
    "Droplet",
    "GeometryAwareOptions",
    "LoadOptions",
    "RunOptions",
    "SPHOptions",
    "Substrate",
    "apply_overrides",
    "check_contact_resolution",
    "check_coupled_droplet",
    "check_load_extent",
    "check_load_table",
    "indentation_number",
    "load_case",
    "mach_number",
    "parse_override",
    "validate_case",
]


class _Required:
    """The type of :data:`REQUIRED` (one instance, kept by copies)."""

    def __repr__(self) -> str:
        return "REQUIRED"

    def __copy__(self) -> "_Required":
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> "_Required":
        return self


#: The default of a key that every case file must give.
REQUIRED: Any = _Required()

_Boundary = Literal["absorbing", "fixed"]
_LoadModel = Literal["analytical", "table", "rigid-wall-table"]
_Arrival = Literal["wetted-mean", "local", "none"]
_Operator = Literal["structured", "assembled"]
_Distribution = Literal["packed", "lattice"]
_TensileCorrection = Literal["none", "pressure-cutoff"]  # sph.parameters.TENSILE_CORRECTIONS
_HoopTerm = Literal["analytic", "kernel"]  # sph.parameters.HOOP_TERMS
_Substepping = Literal["straddling", "aligned"]  # sph.coupling.SUBSTEPPING
_Geometry = Literal["3d", "axisymmetric"]
_SPHGeometry = Literal["", "3d", "axisymmetric"]
_AxisymmetricRadius = Literal["equal-area", "inscribed"]
_BeyondSubstrate = Literal["refuse", "drop"]
_BOUNDARIES: tuple[str, ...] = get_args(_Boundary)
_LOAD_MODELS: tuple[str, ...] = get_args(_LoadModel)
_BEYOND_SUBSTRATE: tuple[str, ...] = get_args(_BeyondSubstrate)
_ARRIVALS: tuple[str, ...] = get_args(_Arrival)
#: ``[run] operator`` values (see :mod:`ancm_fenicsx.substrate.operator`), the default first.
OPERATORS: tuple[str, ...] = get_args(_Operator)
_DISTRIBUTIONS: tuple[str, ...] = get_args(_Distribution)
_SUBSTEPPINGS: tuple[str, ...] = get_args(_Substepping)
_TENSILE_CORRECTIONS: tuple[str, ...] = get_args(_TensileCorrection)
_HOOP_TERMS: tuple[str, ...] = get_args(_HoopTerm)
#: ``[substrate] geometry`` values (:mod:`ancm_fenicsx.substrate.geometries`), the default first.
GEOMETRIES: tuple[str, ...] = get_args(_Geometry)
_AXI_RADII: tuple[str, ...] = get_args(_AxisymmetricRadius)

#: The paper's Fig. 5 times, ``[run] output_times_s`` when the file gives none.
_FIG5_TIMES_S = [120e-6, 240e-6, 360e-6, 480e-6, 590e-6]
#: The paper (section 3.1): case 1's analytical force "vanishes at 1.39 ms";
#: 1.39 ms / (R0/U0 = 0.75 ms) = 1.8533 R0/U0, so the end scales with R0/U0.
_PAPER_LOAD_END_NONDIM = 1.39e-3 / 0.75e-3


class CaseError(ValueError):
    """A case file is malformed or physically inadmissible."""


def _key(kind: type, default: Any, doc: str, *, inf: bool = False, nan: bool = False) -> Any:
    """A section field, described in its metadata.

    Args:
        kind: the type in the TOML file: ``float`` (integers accepted), ``int``, ``bool``,
            ``str`` or ``list`` (of numbers).
        default: the value when the file leaves the key out, or :data:`REQUIRED`.
        doc: the key's meaning, with its unit.
        inf: whether +-inf is accepted as input (it has a meaning for this key).
        nan: whether NaN is accepted as input (it has a meaning for this key).

    Returns:
        A :func:`dataclasses.field` without a default (sections are built fully resolved).
    """
    return field(metadata={"kind": kind, "default": default, "doc": doc, "inf": inf, "nan": nan})


_S = TypeVar("_S", bound=type)


def _section(name: str) -> Callable[[_S], _S]:
    """Make a frozen section dataclass for ``[name]``, its docstring listing the keys."""

    def wrap(cls: _S) -> _S:
        cls = dataclass(frozen=True)(cls)
        cls.section = name
        keys = "".join(f"        {f.name}: {f.metadata['doc']}\n" for f in fields(cls))
        cls.__doc__ = f"{(cls.__doc__ or '').rstrip()}\n\n    Attributes:\n{keys}"
        return cls

    return wrap


@functools.cache
def _field_names(cls: type) -> frozenset[str]:
    return frozenset(f.name for f in fields(cls))


class _Section:
    """What every section offers: ``section["key"]`` and :meth:`as_dict`."""

    #: the TOML section name
    section: ClassVar[str]

    def __getitem__(self, key: str) -> Any:
        """The value of ``key`` (as ``getattr``).

        Raises:
            KeyError: ``key`` is not a key of this section.
        """
        if key not in _field_names(type(self)):
            raise KeyError(f"[{self.section}] has no key {key!r}")
        return getattr(self, key)

    def as_dict(self) -> dict[str, Any]:
        """The resolved values as ``{key: value}`` (a deep copy)."""
        return dataclasses.asdict(self)


@_section("case")
class CaseInfo(_Section):
    """``[case]``: what the case is called."""

    name: str = _key(str, "case", "short name used in titles")
    description: str = _key(str, "", "free text")


@_section("droplet")
class Droplet(_Section):
    """``[droplet]``: the liquid droplet at impact."""

    radius_m: float = _key(float, REQUIRED, "droplet radius R0 [m]")
    speed_m_s: float = _key(float, REQUIRED, "impact speed U0 [m/s]")
    density_kg_m3: float = _key(float, REQUIRED, "liquid density rho_l [kg/m^3]")
    kinematic_viscosity_m2_s: float = _key(float, REQUIRED, "liquid kinematic viscosity [m^2/s]")
    impact_angle_deg: float = _key(float, 90.0, "impact angle from the vertical axis (90 = normal)")


@_section("substrate")
class Substrate(_Section):
    """``[substrate]``: the elastic block and its mesh."""

    youngs_modulus_Pa: float = _key(float, REQUIRED, "Young's modulus E [Pa]")
    poisson_ratio: float = _key(float, REQUIRED, "Poisson ratio nu, in (-1, 0.5)")
    density_kg_m3: float = _key(float, REQUIRED, "solid density rho_s [kg/m^3]")
    length_m: float = _key(float, REQUIRED, "substrate size along x [m]")
    width_m: float = _key(float, REQUIRED, "substrate size along y [m]")
    height_m: float = _key(float, REQUIRED, "substrate thickness along z [m]")
    h_top_m: float = _key(float, REQUIRED, "element size at the impact face [m]")
    h_bottom_m: float = _key(float, REQUIRED, "largest element height at the bottom [m]")
    boundary: _Boundary = _key(str, "absorbing", "sides and bottom: 'absorbing' or 'fixed'")
    boundary_bottom: _Boundary = _key(
        str, "", "override for the bottom: 'absorbing' or 'fixed' ('' = boundary)"
    )
    grading_start_m: float = _key(
        float, math.inf, "in-plane grading beyond |x|, |y| > this [m] (inf = uniform)", inf=True
    )
    grading_ratio: float = _key(float, 1.2, "growth of the in-plane element size per element")
    h_side_m: float = _key(
        float,
        0.0,
        "largest graded in-plane element size [m] (0 or inf = no cap; resolved to inf)",
        inf=True,
    )
    geometry: _Geometry = _key(
        str,
        "3d",
        "'3d' (the block, Q1 hexahedra) or 'axisymmetric' (a cylinder of the same height, "
        "Q1 quadrilaterals in (r, z))",
    )
    axisymmetric_radius: _AxisymmetricRadius = _key(
        str,
        "equal-area",
        "the axisymmetric cylinder's radius: 'equal-area' (sqrt(length_m width_m / pi), the "
        "block's mass and bottom area) or 'inscribed' (min(length_m, width_m) / 2)",
    )


@_section("load")
class LoadOptions(_Section):
    """``[load]``: the droplet's pressure on the impact face."""

    model: _LoadModel = _key(
        str,
        "analytical",
        "'analytical' (eqs. 2-3), 'table' (table_path, in SI units) or 'rigid-wall-table' "
        "(rigid_wall_table, dimensionless, scaled to the droplet)",
    )
    end_time_nondim: float = _key(
        float,
        _PAPER_LOAD_END_NONDIM,
        "load end time in units of R0/U0 (inf for no end; default the paper's 1.39 ms "
        "in case 1; resolved from end_time_s when that is given)",
        inf=True,
    )
    end_time_s: float = _key(
        float,
        math.nan,
        "load end time [s]; overrides end_time_nondim (NaN = end_time_nondim R0/U0, inf = no end)",
        inf=True,
        nan=True,
    )
    table_path: str | None = _key(
        str,
        "",
        "CSV or HDF5 pressure table (model = 'table'); relative to the case file's folder, "
        "resolved to an absolute path ('' -> None)",
    )
    rigid_wall_table: str | None = _key(
        str,
        "",
        "the SPH droplet's rigid-wall pressure table (HDF5, ancm_fenicsx.loads.rigid_wall) for "
        "model = 'rigid-wall-table' and the ancm-rw model; relative to the case file's folder "
        "('' -> None)",
    )
    quadrature_degree: int = _key(int, 4, "face quadrature degree for the traction")
    beyond_substrate: _BeyondSubstrate = _key(
        str,
        "refuse",
        "a load that reaches the substrate's half-width: 'refuse' (an input error) or 'drop' "
        "(its pressure beyond the face acts on nothing, as the coupled droplet's lamella that "
        "leaves the face; a warning gives the reach)",
    )


@_section("run")
class RunOptions(_Section):
    """``[run]``: the time stepping and the outputs."""

    end_time_s: float = _key(float, REQUIRED, "simulated time [s]")
    output_times_s: list[float] = _key(
        list,
        _FIG5_TIMES_S,
        "times of the ParaView field outputs [s], sorted (default: the paper's Fig. 5 times "
        "up to end_time_s)",
    )
    probe_radii_m: list[float] = _key(
        list, [0.0, 0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3], "probe radii [m]"
    )
    probe_azimuths: int = _key(
        int,
        1,
        "points per probe radius, evenly spaced in azimuth on the face (over the quarter on the "
        "quarter model) and averaged: the ring's mean u_z; 1 = the point (r, 0, 0)",
    )
    dt_s: float | None = _key(
        float, 0.0, "time step [s]; 0 (-> None) = dt_safety x the stable step"
    )
    dt_safety: float = _key(float, 0.9, "fraction of the stable step used when dt_s = 0")
    max_dt_s: float | None = _key(
        float,
        0.0,
        "largest automatic time step [s] (dt_s = 0: the step is min(max_dt_s, dt_safety x the "
        "stable step)); 0 (-> None) = no cap",
    )
    quarter: bool = _key(bool, False, "quarter model on the symmetry planes x = 0, y = 0")
    progress_interval_s: float = _key(float, 10.0, "wall-clock seconds between progress lines")
    bulk_viscosity: float = _key(float, 0.0, "linear bulk-viscosity coefficient b1 (0 = none)")
    operator: _Operator = _key(
        str,
        "structured",
        "K u of the 3D block by 'structured' element kernels or 'assembled' (the axisymmetric "
        "model always assembles its small matrix)",
    )
    max_steps: int | None = _key(int, 0, "largest number of time steps (0 -> None = no cap)")
    checkpoint_interval_s: float = _key(
        float,
        300.0,
        "wall-clock seconds between checkpoints, also written when a signal stops the run "
        "(0 = no checkpoints; inf = only when stopped)",
        inf=True,
    )
    checkpoint_keep: int = _key(int, 2, "how many of the newest checkpoints to keep (0 = all)")


@_section("sph")
class SPHOptions(_Section):
    """``[sph]``: the SPH benchmark droplet."""

    dx_m: float = _key(float, 0.0, "particle spacing [m]; 0 = R0/24; at most R0/4")
    sound_speed_m_s: float = _key(
        float, 0.0, "numerical sound speed [m/s]; 0 = the SPH solver's default from U0"
    )
    distribution: _Distribution = _key(
        str, "packed", "initial particles: 'packed' (relaxed shells) or 'lattice' (cut lattice)"
    )
    contact_damping_ratio: float = _key(
        float, 0.5, "damping ratio zeta of the particle-face penalty contact (0 = a pure spring)"
    )
    substepping: _Substepping = _key(
        str,
        "straddling",
        "the droplet's sub-steps in an FE step: 'straddling' (its own step, the last one split "
        "at the FE step's end) or 'aligned' (the last one shortened to end on it)",
    )
    geometry: _SPHGeometry = _key(
        str,
        "",
        "the droplet: '3d' (particles in space) or 'axisymmetric' (rings in (r, z)); '' = "
        "[substrate] geometry. The coupled run needs the substrate's; the rigid-wall table "
        "takes either",
    )
    tensile_correction: _TensileCorrection = _key(
        str,
        "none",
        "the ring droplet's remedy for rings under tension: 'none' (the Tait pressure) or "
        "'pressure-cutoff' (the pressure force of max(p, 0), no tension; docs/"
        "sph_axisymmetric.md); the 3D droplet takes 'none' only",
    )
    hoop_term: _HoopTerm = _key(
        str,
        "analytic",
        "the ring droplet's continuity hoop term rho v_r / r: 'analytic' (rho_i v_r,i / r_i) or "
        "'kernel' (v_r,i C_i, the kernel estimate of rho / r, the momentum equation's own away "
        "from the axis; docs/sph_axisymmetric.md); the 3D droplet takes 'analytic' only",
    )


@_section("geometry_aware")
class GeometryAwareOptions(_Section):
    """``[geometry_aware]``: the geometry-aware ANCM's options."""

    follower: bool = _key(bool, True, "pressure along the deformed face's normal, on its area")
    arrival: _Arrival = _key(
        str, "wetted-mean", "effective time from 'wetted-mean', 'local' or 'none'"
    )
    momentum_bound: bool = _key(bool, True, "end the load once its impulse reaches m U0")


#: section name -> its class, in the order of a case file
_SECTIONS: dict[str, type[_Section]] = {
    cls.section: cls
    for cls in (
        CaseInfo,
        Droplet,
        Substrate,
        LoadOptions,
        RunOptions,
        SPHOptions,
        GeometryAwareOptions,
    )
}

#: section -> key -> (TOML type, default or :data:`REQUIRED`, description), derived from the
#: section classes. ``float`` accepts integers; ``list`` is a list of numbers.
SCHEMA: dict[str, dict[str, tuple[Any, Any, str]]] = {
    name: {
        f.name: (f.metadata["kind"], f.metadata["default"], f.metadata["doc"]) for f in fields(cls)
    }
    for name, cls in _SECTIONS.items()
}


@dataclass(frozen=True)
class Case:
    """A validated case with every sentinel resolved, in SI units.

    Attributes:
        source: the case file's path, or ``"<case>"``.
        raw: the validated input (plain TOML types, as given, before defaults and resolution);
            :meth:`with_overrides` starts from it. Treat it as read-only. Equality of cases
            compares the source and the resolved sections, not ``raw`` (whose NaN sentinels
            never compare equal).
        case: ``[case]``.
        droplet: ``[droplet]``.
        substrate: ``[substrate]``.
        load: ``[load]``.
        run: ``[run]``.
        sph: ``[sph]``.
        geometry_aware: ``[geometry_aware]``.
        sph_parameters: the SPH droplet's parameters of ``[sph]`` and ``[droplet]``, every
            default resolved (``sph.SPHParameters``).
        warnings: what the case is warned about although admissible, each naming the file
            and the key (the runner prints them on rank 0).
    """

    source: str
    raw: dict[str, Any] = field(compare=False, repr=False)
    case: CaseInfo
    droplet: Droplet
    substrate: Substrate
    load: LoadOptions
    run: RunOptions
    sph: SPHOptions
    geometry_aware: GeometryAwareOptions
    sph_parameters: SPHParameters = field(compare=False, repr=False)
    warnings: tuple[str, ...] = field(default=(), compare=False, repr=False)

    def __getitem__(self, section: str) -> Any:
        """The section object of ``section`` (``case["droplet"]`` is ``case.droplet``).

        Raises:
            KeyError: ``section`` is not a section of a case file.
        """
        if section not in _SECTIONS:
            raise KeyError(f"no section [{section}] (known: {', '.join(_SECTIONS)})")
        return getattr(self, section)

    def flat(self) -> dict[str, Any]:
        """Every resolved parameter as ``{"section.key": value}`` (for HDF5 attributes, JSON)."""
        return {f"{s}.{k}": v for s in _SECTIONS for k, v in self[s].as_dict().items()}

    def with_overrides(self, overrides: Iterable[str] | Mapping[str, Any]) -> "Case":
        """A new validated case: ``overrides`` applied on :attr:`raw`, with the same source.

        Args:
            overrides: ``["section.key=VALUE", ...]`` (VALUE read as TOML) or
                ``{"section.key": value}``.

        Returns:
            The new case; this one is left untouched.

        Raises:
            CaseError: an override is malformed or makes the case invalid.
        """
        return validate_case(apply_overrides(self.raw, overrides), self.source)

    def copy(self) -> "Case":
        """A deep copy."""
        return copy.deepcopy(self)


# ---------------------------------------------------------------------------------------------
# overrides


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``SECTION.KEY=VALUE``.

    Args:
        text: the override; VALUE is read as TOML (a bare word becomes a string).

    Returns:
        ``(section, key, value)``.

    Raises:
        CaseError: ``text`` is not of the form ``SECTION.KEY=VALUE``.
    """
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise CaseError(f"--set {text!r}: expected SECTION.KEY=VALUE")
    lhs, rhs = text.split("=", 1)
    section, key = lhs.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()
    return section, key, value


def apply_overrides(
    raw: Mapping[str, Any], overrides: Iterable[str] | Mapping[str, Any]
) -> dict[str, Any]:
    """Return a copy of raw TOML data with overrides applied (``raw`` is left untouched).

    Args:
        raw: the TOML data, ``{section: {key: value}}``.
        overrides: ``["section.key=VALUE", ...]`` (see :func:`parse_override`) or
            ``{"section.key": value}``. Unknown sections and keys are left for
            :func:`validate_case` to refuse.

    Returns:
        The new data.

    Raises:
        CaseError: an override is malformed, or its section is not a table.
    """
    raw = copy.deepcopy(dict(raw))
    if isinstance(overrides, Mapping):
        items = []
        for name, value in overrides.items():
            if not isinstance(name, str) or "." not in name:
                raise CaseError(f"override {name!r}: expected 'section.key'")
            items.append((*name.split(".", 1), value))
    else:
        texts = [overrides] if isinstance(overrides, str) else overrides
        items = [parse_override(text) for text in texts]
    for section, key, value in items:
        table = raw.setdefault(section, {})
        if not isinstance(table, dict):
            raise CaseError(f"override {section}.{key}: [{section}] is not a table")
        table[key] = copy.deepcopy(value)
    return raw


# ---------------------------------------------------------------------------------------------
# keys and types


def _check_number(where: str, value: float, meta: Mapping[str, Any]) -> None:
    """Refuse inf and NaN unless the key gives them a meaning."""
    if math.isnan(value) and not meta["nan"]:
        allowed = " or inf" if meta["inf"] else ""
        raise CaseError(f"{where} = {value!r}: expected a number{allowed}, not NaN")
    if math.isinf(value) and not meta["inf"]:
        raise CaseError(f"{where} = {value!r}: must be finite")


def _check_type(where: str, value: Any, meta: Mapping[str, Any]) -> Any:
    """``value`` converted to the key's type (``float`` for integers given to a float key)."""
    kind = meta["kind"]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CaseError(f"{where} = {value!r}: expected a number")
        try:
            number = float(value)
        except OverflowError:  # an integer beyond the floats
            raise CaseError(f"{where} = {value!r}: must be finite") from None
        _check_number(where, number, meta)
        return number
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
        if not all(math.isfinite(v) for v in value):
            raise CaseError(f"{where} = {value!r}: every value must be finite")
        return [float(v) for v in value]
    raise TypeError(kind)  # pragma: no cover


def _read_sections(raw: Mapping[str, Any], source: str) -> dict[str, dict[str, Any]]:
    """Keys checked, values typed and defaults filled in: ``{section: {key: value}}``."""
    if not isinstance(raw, Mapping):
        raise CaseError(f"{source}: a case must be a table of sections")
    for section in raw:
        if section not in _SECTIONS:
            raise CaseError(
                f"{source}: unknown section [{section}] (known: {', '.join(_SECTIONS)})"
            )
    values: dict[str, dict[str, Any]] = {}
    for section, cls in _SECTIONS.items():
        given = raw.get(section, {})
        if not isinstance(given, Mapping):
            raise CaseError(f"{source}: [{section}] must be a table")
        names = _field_names(cls)
        for key in given:
            if key not in names:
                known = ", ".join(f.name for f in fields(cls))
                raise CaseError(f"{source}: unknown key [{section}] {key} (known: {known})")
        typed = {}
        for f in fields(cls):
            where = f"{source}: [{section}] {f.name}"
            if f.name in given:
                typed[f.name] = _check_type(where, given[f.name], f.metadata)
            elif f.metadata["default"] is REQUIRED:
                raise CaseError(f"{where} is missing")
            else:
                typed[f.name] = copy.deepcopy(f.metadata["default"])
        values[section] = typed
    return values


# ---------------------------------------------------------------------------------------------
# physical ranges (on the typed values, sentinels still in place)

_Values = dict[str, dict[str, Any]]
_Fail = Callable[[str, str, str], NoReturn]


#: impact speeds from here on are refused (the liquid's compressibility would govern the impact)
MAX_IMPACT_SPEED_M_S = 1000.0


def _check_droplet(v: _Values, fail: _Fail) -> None:
    d = v["droplet"]
    for key in ("radius_m", "speed_m_s", "density_kg_m3"):
        if not d[key] > 0:
            fail("droplet", key, "must be positive")
    if d["speed_m_s"] >= MAX_IMPACT_SPEED_M_S:
        fail(
            "droplet",
            "speed_m_s",
            f"must be below {MAX_IMPACT_SPEED_M_S:,.0f} m/s: the droplet models here are "
            "incompressible (eqs. 1-3) or weakly compressible (SPH, c0 = 20 U0); near a "
            "liquid's sound speed (1,000-1,500 m/s) its compressibility governs the impact",
        )
    if d["kinematic_viscosity_m2_s"] < 0:
        fail("droplet", "kinematic_viscosity_m2_s", "must not be negative")
    if d["impact_angle_deg"] != 90.0:
        fail(
            "droplet",
            "impact_angle_deg",
            "only normal impact (90) is supported by the solvers; eq. (1) for other angles "
            "is available as ancm_fenicsx.loads.analytical.pressure_eq1",
        )


def _check_substrate(v: _Values, fail: _Fail) -> None:
    s, r0 = v["substrate"], v["droplet"]["radius_m"]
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
        fail("substrate", "h_side_m", "must be 0 or inf (no cap) or at least h_top_m")
    if s["boundary"] not in _BOUNDARIES:
        fail("substrate", "boundary", f"must be one of {_BOUNDARIES}")
    if s["boundary_bottom"] not in ("",) + _BOUNDARIES:
        fail("substrate", "boundary_bottom", f"must be empty or one of {_BOUNDARIES}")
    if s["geometry"] not in GEOMETRIES:
        fail("substrate", "geometry", f"must be one of {GEOMETRIES}")
    if s["axisymmetric_radius"] not in _AXI_RADII:
        fail("substrate", "axisymmetric_radius", f"must be one of {_AXI_RADII}")
    if 2.0 * r0 >= min(s["length_m"], s["width_m"]):
        fail(
            "droplet",
            "radius_m",
            f"the droplet (diameter {2 * r0:.4g} m) is not smaller than the substrate "
            f"({s['length_m']:.4g} m x {s['width_m']:.4g} m)",
        )
    for key in ("h_top_m", "h_bottom_m"):
        if s[key] > r0 / 4.0:
            fail(
                "substrate",
                key,
                f"element size above R0/4 = {r0 / 4:.4g} m cannot resolve the droplet's "
                "wetted area",
            )
        if s[key] > s["height_m"]:
            fail("substrate", key, "element size above the substrate height")


def _check_load(v: _Values, fail: _Fail) -> None:
    ld = v["load"]
    if ld["model"] not in _LOAD_MODELS:
        fail("load", "model", f"must be one of {_LOAD_MODELS}")
    if ld["model"] == "table" and not ld["table_path"]:
        fail("load", "table_path", "is required when [load] model = 'table'")
    if ld["model"] == "rigid-wall-table" and not ld["rigid_wall_table"]:
        fail("load", "rigid_wall_table", "is required when [load] model = 'rigid-wall-table'")
    if not ld["end_time_nondim"] > 0:
        fail("load", "end_time_nondim", "must be positive (inf for no end)")
    if not math.isnan(ld["end_time_s"]) and not ld["end_time_s"] > 0:
        fail("load", "end_time_s", "must be positive (inf for no end, NaN for end_time_nondim)")
    if not 1 <= ld["quadrature_degree"] <= 20:
        fail("load", "quadrature_degree", "must lie in [1, 20]")
    if ld["beyond_substrate"] not in _BEYOND_SUBSTRATE:
        fail("load", "beyond_substrate", f"must be one of {_BEYOND_SUBSTRATE}")


def _check_run(v: _Values, fail: _Fail) -> None:
    r, s = v["run"], v["substrate"]
    if not r["end_time_s"] > 0:
        fail("run", "end_time_s", "must be positive")
    if any(t < 0 for t in r["output_times_s"]):
        fail("run", "output_times_s", "every output time must be >= 0")
    half = 0.5 * min(s["length_m"], s["width_m"])
    if any(not 0 <= x < half for x in r["probe_radii_m"]):
        fail("run", "probe_radii_m", f"every probe radius must lie in [0, {half:.4g}) m")
    if r["probe_azimuths"] < 1:
        fail("run", "probe_azimuths", "must be at least 1")
    if r["probe_azimuths"] > 1 and s.get("geometry") == "axisymmetric":
        fail("run", "probe_azimuths", "must be 1 on the axisymmetric substrate (no azimuth)")
    if r["dt_s"] < 0:
        fail("run", "dt_s", "must be positive, or 0 for the automatic stable step")
    if not 0 < r["dt_safety"] <= 1:
        fail("run", "dt_safety", "must lie in (0, 1]")
    if r["max_dt_s"] < 0:
        fail("run", "max_dt_s", "must be positive, or 0 for no cap on the automatic step")
    if r["dt_s"] and r["max_dt_s"] and r["dt_s"] > r["max_dt_s"]:
        fail("run", "dt_s", f"is above [run] max_dt_s = {r['max_dt_s']!r} s")
    if not 0 <= r["bulk_viscosity"] < 1:
        fail("run", "bulk_viscosity", "must lie in [0, 1)")
    if not r["progress_interval_s"] > 0:
        fail("run", "progress_interval_s", "must be positive")
    if r["operator"] not in OPERATORS:
        fail("run", "operator", f"must be one of {OPERATORS}")
    if r["quarter"] and s["geometry"] == "axisymmetric":
        fail("run", "quarter", "has no meaning for [substrate] geometry = 'axisymmetric'")
    if r["max_steps"] < 0:
        fail("run", "max_steps", "must be positive, or 0 for no cap")
    if not r["checkpoint_interval_s"] >= 0:
        fail("run", "checkpoint_interval_s", "must be >= 0 (0 = no checkpoints, inf = on stop)")
    if r["checkpoint_keep"] < 0:
        fail("run", "checkpoint_keep", "must be >= 0 (0 = keep all)")


def _check_sph(v: _Values, fail: _Fail) -> None:
    sph, r0 = v["sph"], v["droplet"]["radius_m"]
    if sph["dx_m"] < 0:
        fail("sph", "dx_m", "must be positive, or 0 for R0/24")
    if sph["dx_m"] > r0 / 4.0:
        fail(
            "sph",
            "dx_m",
            f"particle spacing above R0/4 = {r0 / 4:.4g} m: fewer than 4 particles per radius "
            "cannot represent the droplet",
        )
    dx = sph["dx_m"] or r0 / 24.0
    if dx > 0 and r0 / dx > _MAX_R0_OVER_DX:  # (compared as R0/dx: its cube may overflow)
        fail(
            "sph",
            "dx_m",
            f"R0 / dx = {r0 / dx:.3g}: more than {MAX_PARTICLES:.0e} particles "
            f"((4 pi / 3)(R0 / dx)^3), which would not fit in memory; use dx_m >= "
            f"{r0 / _MAX_R0_OVER_DX:.3g} m",
        )
    if sph["sound_speed_m_s"] < 0:
        fail("sph", "sound_speed_m_s", "must be positive, or 0 for the default from U0")
    if sph["sound_speed_m_s"] > MAX_SOUND_SPEED_M_S:
        fail(
            "sph",
            "sound_speed_m_s",
            f"above {MAX_SOUND_SPEED_M_S:g} m/s: the weakly-compressible droplet's numerical "
            "sound speed stands in for a real liquid's (about 1,000-1,500 m/s), never above it",
        )
    _check_mach_number(v, fail)
    if sph["distribution"] not in _DISTRIBUTIONS:
        fail("sph", "distribution", f"must be one of {_DISTRIBUTIONS}")
    if sph["substepping"] not in _SUBSTEPPINGS:
        fail("sph", "substepping", f"must be one of {_SUBSTEPPINGS}")
    if sph["geometry"] not in ("",) + GEOMETRIES:
        fail("sph", "geometry", f"must be empty or one of {GEOMETRIES}")
    rings = (sph["geometry"] or v["substrate"]["geometry"]) == "axisymmetric"
    for key, values in (("tensile_correction", _TENSILE_CORRECTIONS), ("hoop_term", _HOOP_TERMS)):
        if sph[key] not in values:
            fail("sph", key, f"must be one of {values}")
        elif sph[key] != values[0] and not rings:  # (the default first: the 3D droplet's)
            fail("sph", key, "is the ring droplet's: needs geometry 'axisymmetric'")
    if sph["contact_damping_ratio"] < 0.0:  # (NaN and inf: refused as floats already)
        fail("sph", "contact_damping_ratio", "must be >= 0 (0 = no dashpot)")


#: the most particles of a droplet (3D) a case may ask for: 8 arrays of (N, 3) doubles and
#: neighbour lists of ~60 entries make ~1 kB a particle, 1e9 particles 1 TB
MAX_PARTICLES = 1.0e9
_MAX_R0_OVER_DX = (3.0 * MAX_PARTICLES / (4.0 * math.pi)) ** (1.0 / 3.0)
#: the largest numerical sound speed accepted [m/s]: ten times a real liquid's (water 1,480 m/s)
MAX_SOUND_SPEED_M_S = 1.5e4

#: the largest Mach number of the droplet's flow accepted (refused above): the weakly-compressible
#: droplet's density varies by ~Ma^2, about 10 % here, where the liquid stops behaving as the
#: incompressible one the paper models
MACH_LIMIT = 0.3
#: the Mach number of the default sound speed (``c0 = 10 max_speed_factor U0``): density errors
#: ~1 %; a sound speed between the two is accepted with a warning
MACH_DEFAULT = 0.1


def mach_number(speed_m_s: float, sound_speed_m_s: float) -> float:
    """The droplet's Mach number ``max_speed_factor U0 / c0``: the spreading lamella moves
    faster than the droplet, at up to ``max_speed_factor`` (2, ``sph.SPHParameters``) x U0."""
    return SPHParameters.max_speed_factor * speed_m_s / sound_speed_m_s


def _check_mach_number(v: _Values, fail: _Fail) -> None:
    """Refuse a given ``[sph] sound_speed_m_s`` above :data:`MACH_LIMIT` (0: the default)."""
    c0, u0 = v["sph"]["sound_speed_m_s"], v["droplet"]["speed_m_s"]
    if c0 == 0:
        return
    ma, k = mach_number(u0, c0), SPHParameters.max_speed_factor
    if ma > MACH_LIMIT:
        fail(
            "sph",
            "sound_speed_m_s",
            f"the droplet's Mach number {k:g} U0 / c0 = {ma:.3g} (the spreading lamella reaches "
            f"{k:g} U0 = {k * u0:.4g} m/s) is above {MACH_LIMIT}: the weakly-compressible "
            f"droplet's density errors ~Ma^2 would exceed ~10 %; use sound_speed_m_s >= "
            f"{k * u0 / MACH_LIMIT:.4g} m/s, or 0 for the default {k * u0 / MACH_DEFAULT:.4g} m/s "
            f"(Ma = {MACH_DEFAULT})",
        )


def _warnings(v: _Values, source: str) -> tuple[str, ...]:
    """What an admissible case is warned about: a Mach number between
    :data:`MACH_DEFAULT` and :data:`MACH_LIMIT`."""
    c0, u0 = v["sph"]["sound_speed_m_s"], v["droplet"]["speed_m_s"]
    if c0 == 0 or not mach_number(u0, c0) > MACH_DEFAULT * (1 + 1e-9):
        return ()
    ma = mach_number(u0, c0)
    return (
        f"{source}: [sph] sound_speed_m_s = {c0!r}: the droplet's Mach number "
        f"{SPHParameters.max_speed_factor:g} U0 / c0 = {ma:.3g} is above the default's "
        f"{MACH_DEFAULT}: its density errors ~Ma^2 = {100 * ma**2:.2g} % (the default's 1 %)",
    )


def _check_geometry_aware(v: _Values, fail: _Fail) -> None:
    if v["geometry_aware"]["arrival"] not in _ARRIVALS:
        fail("geometry_aware", "arrival", f"must be one of {_ARRIVALS}")


def _check_physics(values: _Values, source: str) -> None:
    """Check the physical admissibility of every section (raises :class:`CaseError`)."""

    def fail(section: str, key: str, why: str) -> NoReturn:
        raise CaseError(f"{source}: [{section}] {key} = {values[section][key]!r}: {why}")

    for check in (
        _check_droplet,
        _check_substrate,
        _check_load,
        _check_run,
        _check_sph,
        _check_geometry_aware,
    ):
        check(values, fail)


# ---------------------------------------------------------------------------------------------
# rules on more than the file: a model's resolution, a load table's arrays and extent

#: the largest indentation number at which the penalty contact was found stable (below)
INDENTATION_LIMIT = 0.6


def indentation_number(case: "Case") -> float:
    """``(rho U0^2 / E) (dx / h_top)``: how deep one particle's share of the impact pressure
    indents one face element, against the particle spacing.

    A particle presses ``~ rho U0^2 dx^2`` on a face whose elements (size ``h_top``) deflect by
    ``~ F / (E h_top)`` under it: relative to ``dx`` that is this number. When it is of order
    one the face dimples under single particles and the node-to-segment penalty contact gains
    energy (docs/sph.md, "Contact on soft substrates").
    """
    d, s = case.droplet, case.substrate
    return d.density_kg_m3 * d.speed_m_s**2 / s.youngs_modulus_Pa * case.sph.dx_m / s.h_top_m


def check_contact_resolution(case: "Case") -> None:
    """Refuse a coupled run whose indentation number is above :data:`INDENTATION_LIMIT`.

    Measured on case 5 (E = 4740 Pa, rho U0^2 / E = 0.69) and softer variants, to 0.8 ms:
    energy gain at 0.69 (R0/12 on the 125 um face, lattice and packed droplets, and with an 8
    times heavier substrate: not an added-mass effect), 0.82 and 1.22 (E = 3000 and 2000 Pa at
    R0/16); stable at 0.52 (R0/16, to 3 ms), 0.46 and 0.34 (R0/12 on 187.5 and 250 um faces),
    0.34 (E = 9480 Pa at R0/12).

    Part of the ``sph`` model's check (:func:`check_coupled_droplet`): the other models have
    no particles.

    Raises:
        CaseError: with the number, the keys and what works.
    """
    n = indentation_number(case)
    if n > INDENTATION_LIMIT:
        s, dx = case.substrate, case.sph.dx_m
        dx_ok, h_ok = INDENTATION_LIMIT / n * dx, s.h_top_m * n / INDENTATION_LIMIT
        raise CaseError(
            f"{case.source}: [sph] dx_m = {dx:.4g} m on [substrate] h_top_m = {s.h_top_m:.4g} m "
            f"with youngs_modulus_Pa = {s.youngs_modulus_Pa:.4g}: the indentation number "
            f"(rho U0^2 / E)(dx / h_top) = {n:.2f} is above {INDENTATION_LIMIT}, where the "
            "penalty contact gains energy (one particle dimples one face element); use "
            f"[sph] dx_m <= {dx_ok:.4g} m or [substrate] h_top_m >= {h_ok:.4g} m"
        )


def check_coupled_droplet(case: "Case") -> None:
    """The ``sph`` model's check (``MODELS["sph"].check``): the droplet's geometry is the
    substrate's (a 3D droplet cannot load the (r, z) section, rings cannot load the block),
    and :func:`check_contact_resolution`.

    Raises:
        CaseError: naming both keys, or the indentation number's message.
    """
    if case.sph.geometry != case.substrate.geometry:
        raise CaseError(
            f"{case.source}: [sph] geometry = {case.sph.geometry!r} on [substrate] geometry = "
            f"{case.substrate.geometry!r}: the coupled droplet needs the substrate's geometry "
            "(leave [sph] geometry out, or '', to take it)"
        )
    check_contact_resolution(case)


def check_load_table(
    t_s: Any, r_m: Any, p_Pa: Any, names: tuple[str, str, str] = ("t_s", "r_m", "p_Pa")
) -> None:
    """Refuse a pressure table p(r, t) that is not one (the datasets or columns named).

    Times and radii: one-dimensional, at least 2 of each, finite, non-negative and strictly
    increasing (the table starts at the first contact and at the axis); pressures: of shape
    ``(times, radii)`` and finite.

    Args:
        t_s, r_m, p_Pa: the table's times, radii and pressures (any units: a dimensionless
            table is checked alike).
        names: their names in the file, for the messages.

    Raises:
        CaseError: naming the array and what is wrong.
    """
    import numpy as np

    axes = []
    for name, values, what in ((names[0], t_s, "times"), (names[1], r_m, "radii")):
        a = np.asarray(values)
        if a.ndim != 1 or a.size < 2 or a.dtype.kind not in "iuf":
            raise CaseError(f"{name}: expected at least 2 {what} in one dimension, got {_brief(a)}")
        a = a.astype(float)
        if not np.all(np.isfinite(a)):
            raise CaseError(f"{name} = {_brief(a)}: every value must be finite")
        if a[0] < 0:
            raise CaseError(f"{name} starts at {a[0]!r}: {what} must be >= 0")
        if np.any(np.diff(a) <= 0):
            i = int(np.argmax(np.diff(a) <= 0))
            raise CaseError(
                f"{name}: {what} must be strictly increasing ({a[i]!r} then {a[i + 1]!r})"
            )
        axes.append(a.size)
    p = np.asarray(p_Pa)
    if p.shape != tuple(axes) or p.dtype.kind not in "iuf":
        raise CaseError(
            f"{names[2]}: expected {tuple(axes)} numbers ({names[0]} x {names[1]}), got {_brief(p)}"
        )
    if not np.all(np.isfinite(p)):
        raise CaseError(f"{names[2]}: the pressure table holds non-finite values")


def _brief(a: Any) -> str:
    """An array in a message: its values if few, else its shape and type."""
    if a.size <= 4 and a.dtype.kind in "iuf":
        return repr(a.tolist())
    return f"an array of shape {a.shape} ({a.dtype})"


def check_load_extent(case: "Case", load: Any) -> str | None:
    """Refuse a pressure load (or a probe) that leaves the face's uniform region.

    The load's support radius up to ``[run] end_time_s`` must stay inside the impact face's
    half-width (unless ``[load] beyond_substrate = "drop"``: the pressure beyond it then acts on
    no element) and inside ``[substrate] grading_start_m``; so must the probes.

    Returns:
        With ``"drop"``, the warning that the load reaches beyond the half-width (``None`` if
        it does not).

    Raises:
        CaseError: naming the load's key and the substrate's.
    """
    s, t_end, what = case.substrate, case.run.end_time_s, _load_key(case)
    half = 0.5 * min(s.length_m, s.width_m)
    reach = load.max_support_radius_m(t_end)
    note = None
    if reach >= half:
        where = (
            f"{case.source}: {what}: the load reaches r = {reach:.4g} m by t = {t_end:.4g} s, "
            f"beyond the substrate's half-width {half:.4g} m ([substrate] length_m, width_m)"
        )
        if case.load.beyond_substrate != "drop":
            raise CaseError(
                f"{where}: enlarge the substrate, end the load, or let it fall off the face "
                "([load] beyond_substrate = 'drop')"
            )
        note = f"{where}: its pressure there acts on nothing ([load] beyond_substrate = 'drop')"
    start = s.grading_start_m
    if min(reach, half) > start:
        raise CaseError(
            f"{case.source}: [substrate] grading_start_m = {start!r}: {what} reaches "
            f"r = {min(reach, half):.4g} m by t = {t_end:.4g} s, where the in-plane elements "
            "would already be coarser than h_top_m: start the grading beyond the wetted radius"
        )
    probes = max(case.run.probe_radii_m, default=0.0)
    if probes > start:
        raise CaseError(
            f"{case.source}: [substrate] grading_start_m = {start!r}: a probe sits at "
            f"r = {probes:.4g} m, in the graded region ([run] probe_radii_m)"
        )
    return note


def _load_key(case: "Case") -> str:
    """The key that names a case's pressure load, with its value."""
    ld = case.load
    if ld.model == "table":
        return f"[load] table_path = {ld.table_path!r}"
    if ld.model == "rigid-wall-table":
        return f"[load] rigid_wall_table = {ld.rigid_wall_table!r}"
    return f"[load] model = {ld.model!r}"


# ---------------------------------------------------------------------------------------------
# resolution: sentinels -> meanings


def _case_folder(source: str) -> Path:
    """Where relative paths of the case point from: the file's folder, or the current one."""
    if source.startswith("<") and source.endswith(">"):
        return Path.cwd()
    return Path(source).parent


def _sph_parameters(v: _Values, source: str) -> SPHParameters:
    """The SPH droplet's parameters of the ``[sph]`` table, every default resolved: the one
    place they are resolved (the coupled droplet and the rigid-wall table take them as they
    are)."""
    d, sph = v["droplet"], v["sph"]
    given = {
        "dx_m": sph["dx_m"] or None,
        "sound_speed_m_s": sph["sound_speed_m_s"] or None,
        "distribution": sph["distribution"],
        "contact_damping_ratio": sph["contact_damping_ratio"],
        "tensile_correction": sph["tensile_correction"],
        "hoop_term": sph["hoop_term"],
    }
    try:
        return SPHParameters.from_mapping(given).resolve(
            d["radius_m"], d["speed_m_s"], d["density_kg_m3"]
        )
    except ValueError as err:  # pragma: no cover - the checks above exclude it
        raise CaseError(f"{source}: [sph]: {err}") from None


def _resolve(values: _Values, raw: Mapping[str, Any], source: str) -> tuple[_Values, SPHParameters]:
    """A copy of the typed values with every sentinel replaced by its meaning, and the SPH
    droplet's resolved parameters."""
    v = copy.deepcopy(values)
    d, s, ld, r, sph = v["droplet"], v["substrate"], v["load"], v["run"], v["sph"]
    r0, u0 = d["radius_m"], d["speed_m_s"]
    s["boundary_bottom"] = s["boundary_bottom"] or s["boundary"]
    sph["geometry"] = sph["geometry"] or s["geometry"]
    s["h_side_m"] = s["h_side_m"] or math.inf
    if math.isnan(ld["end_time_s"]):
        ld["end_time_s"] = ld["end_time_nondim"] * r0 / u0
    else:
        ld["end_time_nondim"] = ld["end_time_s"] * u0 / r0
    for key in ("table_path", "rigid_wall_table"):
        path = ld[key]
        ld[key] = os.path.abspath(_case_folder(source) / path) if path else None
    if "output_times_s" not in raw.get("run", {}):  # the default times, within the run
        r["output_times_s"] = [t for t in r["output_times_s"] if t <= r["end_time_s"]]
    r["output_times_s"] = sorted(r["output_times_s"])
    r["dt_s"] = r["dt_s"] or None
    r["max_dt_s"] = r["max_dt_s"] or None
    r["max_steps"] = r["max_steps"] or None
    params = _sph_parameters(v, source)
    sph["dx_m"], sph["sound_speed_m_s"] = params.dx_m, params.sound_speed_m_s
    return v, params


# ---------------------------------------------------------------------------------------------
# entry points


def validate_case(raw: Mapping[str, Any], source: str = "<case>") -> Case:
    """Check keys, types and physical admissibility, fill defaults and resolve sentinels.

    Args:
        raw: the TOML data, ``{section: {key: value}}``.
        source: the case file's path (named in errors, and the folder of a relative
            ``[load] table_path``), or ``"<case>"``.

    Returns:
        The resolved :class:`Case`; its :attr:`Case.raw` is a copy of ``raw``.

    Raises:
        CaseError: naming ``source`` and ``[section] key``.
    """
    source = str(source)
    values = _read_sections(raw, source)
    _check_physics(values, source)
    resolved, sph_parameters = _resolve(values, raw, source)
    sections = {name: cls(**resolved[name]) for name, cls in _SECTIONS.items()}
    return Case(
        source,
        copy.deepcopy(dict(raw)),
        **sections,
        sph_parameters=sph_parameters,
        warnings=_warnings(values, source),
    )


def _toml_line(text: str, err: tomllib.TOMLDecodeError) -> str:
    """The line a TOML error points at (e.g. a key given twice), as ``: 'line'``."""
    import re

    found = re.search(r"at line (\d+)", str(err))
    lines = text.splitlines()
    if found is None or not 1 <= int(found.group(1)) <= len(lines):
        return ""
    return f": {lines[int(found.group(1)) - 1].strip()[:80]!r}"


def load_case(path: str | Path, overrides: Iterable[str] | Mapping[str, Any] | None = None) -> Case:
    """Read, override and validate a TOML case file.

    Args:
        path: the case file.
        overrides: ``["section.key=VALUE", ...]`` or ``{"section.key": value}``, applied
            before validation.

    Returns:
        The resolved :class:`Case`, its source ``str(path)``.

    Raises:
        CaseError: the file is missing, not TOML, or invalid.
    """
    path = Path(path)
    if not path.is_file():
        raise CaseError(f"{path}: case file not found")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise CaseError(f"{path}: not a readable text file: {err}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{path}: not valid TOML: {err}{_toml_line(text, err)}") from None
    if overrides:
        try:
            raw = apply_overrides(raw, overrides)
        except CaseError as err:
            raise CaseError(f"{path}: {err}") from None
    return validate_case(raw, str(path))
