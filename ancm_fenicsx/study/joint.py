"""Joint convergence of droplet and mesh on the axisymmetric pair: the runs and the table.

One :class:`Level` is one resolution of the pair: the ring droplet's spacing ``dx`` and the
face mesh (``h_top``, ``h_bottom``), refined together so the ratio dx / h_top is fixed and the
refinement ratio is 2 in both. :func:`plan_level` makes a level's runs (coupled ``sph``,
``ancm-rw`` with that level's rigid-wall table, ``ancm``) through the sweep API, so finished
runs of the same spec are reused; :func:`ensure_rigid_wall_table` makes the table once.
:func:`level_metrics` reads a level's runs into the metrics of the study (the package's own
:mod:`~ancm_fenicsx.study.comparison` and :mod:`~ancm_fenicsx.study.limit`), and
:func:`joint_table` gives each metric's observed order, extrapolated value and GCI
(:func:`~ancm_fenicsx.study.convergence.convergence_table`) or the reason it has none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ancm_fenicsx.io.results import RunResult
from ancm_fenicsx.study.comparison import error_values
from ancm_fenicsx.study.convergence import (
    coarsest_converged,
    convergence_table,
    reference_value,
)
from ancm_fenicsx.study.front import front_metrics
from ancm_fenicsx.study.limit import probe_metric

__all__ = [
    "ANCM_MODELS",
    "AXISYMMETRIC_OVERRIDES",
    "LEVELS",
    "R0_24_MAX_DT_S",
    "SPH_METRICS",
    "Level",
    "ensure_rigid_wall_table",
    "joint_table",
    "level_metrics",
    "level_overrides",
    "plan_level",
    "selected_level",
    "verdict",
]


#: the coupled droplet's FE step cap at R0/24 on the paper's mesh [s]
#: (cases/study-axisymmetric.toml)
R0_24_MAX_DT_S = 0.25e-6


@dataclass(frozen=True)
class Level:
    """One resolution of the pair.

    Attributes:
        radii_per_dx: R0 / dx of the ring droplet.
        h_top_m: the face's element size [m].
        h_bottom_m: the element size at the bottom [m] (1.6 h_top, the paper's 200 / 125).
    """

    radii_per_dx: int
    h_top_m: float
    h_bottom_m: float

    @property
    def name(self) -> str:
        return f"R0_{self.radii_per_dx}"

    @property
    def max_dt_s(self) -> float:
        """The level's FE step cap of the coupled droplet [s]: 0.25 us at R0/24, halved with dx.

        The cap is the coupling's bound, not the solid's: the penalty contact acts across
        d_c = dx / 2, so its time scale d_c / U0 halves with dx, and at a fixed cap the finer
        levels' contact is the less resolved. The R0/24 value is half the 3D study's 0.5 us (the
        droplet on 1 MPa at R0/24 gains energy at its 0.254 us stable step and completes at
        0.25 us); the ring droplet's late failures come and go with the step and no cap removes
        them (docs/convergence.md).
        The ANCM variants have no contact and step at 0.9 of their stable step
        (:func:`level_overrides`).
        """
        return R0_24_MAX_DT_S * 24 / self.radii_per_dx

    def dx_m(self, radius_m: float) -> float:
        """The droplet's particle spacing for a droplet of radius ``radius_m`` [m]."""
        return radius_m / self.radii_per_dx


#: the issue's three levels: (R0/24, 125 um), (R0/48, 62.5 um), (R0/96, 31.25 um); the whole
#: mesh is refined with the face (h_bottom = 1.6 h_top), so every element halves per level
LEVELS = tuple(Level(n, 125e-6 * 24 / n, 200e-6 * 24 / n) for n in (24, 48, 96))

#: the settings every run of the joint study shares (those of cases/study-axisymmetric.toml;
#: the step cap is the level's, :attr:`Level.max_dt_s`)
AXISYMMETRIC_OVERRIDES: dict[str, Any] = {
    "substrate.geometry": "axisymmetric",
    "run.dt_s": 0.0,
}

#: the ANCM variants compared with the coupled droplet
ANCM_MODELS = ("ancm-rw", "ancm")

#: the coupled droplet's own metrics: name -> (probe metric or "peak_force", radius [m])
SPH_METRICS: dict[str, tuple[str, float]] = {
    "peak_force_N": ("peak_force", 0.0),
    "peak_force_time_ms": ("peak_force_time", 0.0),
    "max_depression_r0.5mm_um": ("max_depression", 0.5e-3),
    "max_depression_r1mm_um": ("max_depression", 1.0e-3),
    "initial_elevation_r1mm_um": ("initial_elevation", 1.0e-3),
}


def level_overrides(level: Level, radius_m: float, table: str | Path | None) -> dict[str, Any]:
    """The case overrides of a level's runs (``table``: its rigid-wall table, for ancm-rw)."""
    out = dict(AXISYMMETRIC_OVERRIDES)
    out.update(
        {
            "sph.dx_m": level.dx_m(radius_m),
            "substrate.h_top_m": level.h_top_m,
            "substrate.h_bottom_m": level.h_bottom_m,
            "run.max_dt_s": level.max_dt_s,  # the coupled droplet's; no cap for ANCM
            **{f"{model}@run.max_dt_s": 0.0 for model in ANCM_MODELS},
        }
    )
    if table is not None:  # the finer droplets' lamellae pass the face's edge by 3 ms
        out["load.rigid_wall_table"] = str(Path(table).resolve())
        out["load.beyond_substrate"] = "drop"
    return out


def ensure_rigid_wall_table(
    case_path: str | Path,
    level: Level,
    path: str | Path,
    say: Callable[..., None] = print,
    droplet_settings: Mapping[str, Any] | None = None,
) -> Path:
    """The ring droplet's rigid-wall table of a level at ``path``, made if absent (serial).

    Written to a temporary name and renamed, so an interrupted run leaves no table behind.
    ``droplet_settings`` (``{"sph.KEY": value}``, e.g. its hoop term) are the droplet's, as
    the level's coupled runs get them (:func:`plan_level`).
    """
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.loads.rigid_wall import make_rigid_wall_table

    path = Path(path)
    if path.exists():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    probe = load_case(case_path)
    dx = level.dx_m(probe.droplet.radius_m)
    overrides = {"sph.geometry": "axisymmetric", "sph.dx_m": dx, **(droplet_settings or {})}
    case = load_case(case_path, overrides)
    tmp = path.with_name(path.name + ".part")
    make_rigid_wall_table(case, tmp, say=say)
    tmp.rename(path)
    return path


def plan_level(
    cases: Sequence[str | Path],
    level: Level,
    models: Sequence[str],
    table: str | Path | None,
    droplet_settings: Mapping[str, Any] | None = None,
) -> list:
    """The level's runs of ``cases`` with ``models`` (:func:`ancm_fenicsx.study.sweep.plan`).

    ``droplet_settings`` (``{"sph.KEY": value}``) apply to the coupled droplet's runs alone
    (``sph@sph.KEY``): the ANCM runs, which have no droplet, keep the specs of the level's
    default runs and are found finished in a folder that holds them.
    """
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.study.sweep import plan

    radius = load_case(cases[0]).droplet.radius_m
    overrides = level_overrides(level, radius, table)
    for key, value in (droplet_settings or {}).items():
        if not key.startswith("sph."):
            raise ValueError(f"droplet setting {key!r}: expected sph.KEY")
        overrides[f"sph@{key}"] = value
    return plan(list(cases), overrides=overrides, models=models)


def _sph_values(r: RunResult) -> dict[str, float]:
    """The coupled droplet's :data:`SPH_METRICS` (times since first contact, um, ms) and the
    criterion's quantities at r = 1 mm (:func:`~ancm_fenicsx.study.front.front_metrics`)."""
    peak, t_peak = r.peak_force()
    out = {"peak_force_N": peak, "peak_force_time_ms": t_peak * 1e3}
    for name, (metric, radius) in SPH_METRICS.items():
        if metric in ("initial_elevation", "max_depression"):
            out[name] = probe_metric(r.history, metric, radius)[0] * 1e6
    out.update(front_metrics(r.history))
    return out


def level_metrics(runs: Mapping[str, Mapping[str, RunResult]]) -> dict[str, float]:
    """Every metric of one level: ``{case: {model: run}}`` -> ``{"case1:sph:peak_force_N": ...}``.

    The coupled droplet's :data:`SPH_METRICS`, and the errors against it of each ANCM variant
    present (:func:`~ancm_fenicsx.study.comparison.error_values`: the relative errors of the
    initial elevation, the largest depressions and the peak force, and the relative L2 errors
    of the r = 1 mm history, raw and 0.1 ms-averaged). Runs that did not complete give nan.
    """
    out: dict[str, float] = {}
    for case, group in runs.items():
        sph = group["sph"]
        values = _sph_values(sph) if sph.complete else {}
        out.update({f"{case}:sph:{k}": v for k, v in values.items()})
        for model in ANCM_MODELS:
            if model not in group:
                continue
            ok = group[model].complete and sph.complete
            errors = error_values([(group[model], sph)])[1] if ok else None
            for metric in errors or ():
                out[f"{case}:{model}:{metric}_error"] = errors[metric][0]
    return out


def verdict(entry: Mapping[str, Any], tol: float = 0.05) -> str:
    """One line on a metric's convergence: the estimate, or why there is none.

    "two grids only: no order", "not converged: oscillatory (...)", "not converged:
    differences growing (...)" (|f3 - f2| < |f2 - f1|: the grids are not refining it), or the
    order, extrapolated value and GCI of a monotonic sequence.
    """
    values = [v for v in entry["values"] if math.isfinite(v)]
    if len(values) < 3:
        missing = len(entry["values"]) - len(values)
        why = f" ({missing} level(s) not run or not complete)" if missing else ""
        return f"{len(values)} grid{'s' if len(values) != 1 else ''} only: no order{why}"
    kind = entry["kind"]
    f1, f2, f3 = values[:3]
    if kind == "oscillatory":
        ref, basis = reference_value(dict(entry), tol)
        return f"not converged: {basis}" if ref is None else basis
    if kind == "monotonic" and abs(f2 - f1) >= abs(f3 - f2):
        return f"not converged: differences growing ({f3 - f2:+.3g}, then {f2 - f1:+.3g})"
    if kind == "exact":
        return "the two finest agree exactly"
    ref, basis = reference_value(dict(entry), tol)
    if ref is None:
        return f"not converged: {basis}"
    return f"p = {entry['order']:.2f}, extrapolated {ref:.4g}, GCI {entry['gci_fine']:.1%}"


def joint_table(
    levels: Sequence[Level], metrics: Sequence[Mapping[str, float]], radius_m: float
) -> dict[str, dict]:
    """Per metric: dx and h_top finest first, the values (nan where a level lacks the run),
    the three-grid estimate of the finite ones when there are three
    (:func:`~ancm_fenicsx.study.convergence.convergence_table`), and :func:`verdict`.

    ``metrics[i]`` is :func:`level_metrics` of ``levels[i]``.
    """
    order = sorted(range(len(levels)), key=lambda i: levels[i].radii_per_dx, reverse=True)
    dx = [levels[i].dx_m(radius_m) for i in order]
    table: dict[str, dict] = {}
    for key in sorted({k for m in metrics for k in m}):
        values = [float(metrics[i].get(key, math.nan)) for i in order]
        finite = [j for j, v in enumerate(values) if math.isfinite(v)]
        entry: dict[str, Any] = {}
        if len(finite) >= 3:
            sizes = [dx[j] for j in finite]
            entry = convergence_table(sizes, [{key: values[j]} for j in finite], "dx_m")[key]
        entry.update(dx_m=dx, h_top_m=[levels[i].h_top_m for i in order], values=values)
        entry["verdict"] = verdict(entry)
        table[key] = entry
    return table


def _has_reference(entry: Mapping[str, Any], tol: float) -> bool:
    """Three finite values whose differences do not grow and a reference value
    (:func:`~ancm_fenicsx.study.convergence.reference_value`): a metric that converges."""
    f = list(entry.get("values", ()))
    if len(f) < 3 or not all(map(math.isfinite, f)):
        return False
    if entry.get("kind") == "monotonic" and abs(f[0] - f[1]) >= abs(f[1] - f[2]):
        return False  # differences growing (finest first), as verdict says
    return reference_value(dict(entry), tol)[0] is not None


def selected_level(
    table: Mapping[str, Mapping[str, Any]], names: Sequence[str], tol: float = 0.05
) -> dict[str, Any]:
    """The coarsest level at which every converging metric of :func:`joint_table` is within
    ``tol`` of its reference value (extrapolated, or the finest of an oscillation within
    ``tol``), and at every finer level
    (:func:`~ancm_fenicsx.study.convergence.coarsest_converged`).

    The coupled droplet's metrics are judged relative to their reference; the ANCM variants'
    errors (keys ending ``_error``, fractions) by their distance in points, ``tol`` = 0.05
    being 5 points: the same 5 % on the two values an error compares. ``names``: the levels'
    names finest first (the order of the table's values). Returns ``{"level": name or None,
    "per_metric": {key: {"coarsest": name, "deviations": [...], "unit": ...}},
    "not_converging": [keys]}``.
    """
    converging = {k: e for k, e in table.items() if _has_reference(e, tol)}
    choice = coarsest_converged({"joint": converging}, tol, absolute=("_error",))
    per_metric: dict[str, dict[str, Any]] = {}
    for key, entry in converging.items():
        found = choice["per_metric"].get(f"joint:{key}")
        coarsest = None
        if found is not None:
            coarsest = names[list(entry["dx_m"]).index(found["dx_m"])]
        unit = "points" if key.endswith("_error") else "relative"
        devs = choice["deviations"][f"joint:{key}"]
        per_metric[key] = {"coarsest": coarsest, "deviations": devs, "unit": unit}
    level = None
    if per_metric and not choice["unconverged"]:
        level = names[list(next(iter(converging.values()))["dx_m"]).index(choice["dx_m"])]
    not_converging = sorted(set(table) - set(converging))
    return {"level": level, "per_metric": per_metric, "not_converging": not_converging}
