"""A study's figures, table, critical moduli and report from its runs (rank 0; no dolfinx).

:func:`make_figures` is what ``ancm study`` writes after its runs and ``ancm report`` remakes
from a study's folder: the paper's figures in its order (Fig. 2 of the two loads when a case is
given, Figs. 4, 5, 6, 9, 10, 11, 12), the limit figures, ``error_vs_E.png``, ``table.md``,
``table.csv`` and ``critical.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

from ancm_fenicsx.io.results import RunResult
from ancm_fenicsx.models.registry import MODELS
from ancm_fenicsx.plots import study as F
from ancm_fenicsx.study import comparison as C
from ancm_fenicsx.study.limit import (
    CriticalModulus,
    ErrorLimit,
    NoCrossingError,
    critical_modulus,
    elastic_numbers,
    error_limits,
)

__all__ = ["FORCE_FIGURES", "figures_from_critical", "make_figures", "stored_limits"]


#: file-name stem of each model's Figs. 9/10 (contact force of every case)
FORCE_FIGURES = {"sph": "fig09", "ancm": "fig10", "ancm-rw": "fig10rw", "ancm-ga": "fig10ga"}


def make_figures(out: Path, groups: dict[str, dict[str, RunResult]], say, case=None) -> dict:
    """Every figure, the table and the critical moduli (rank 0) of the complete runs.

    Args:
        out: the study's folder.
        groups: ``{label: {model: RunResult}}``.
        say: prints progress.
        case: a resolved :class:`~ancm_fenicsx.config.Case` whose droplet and rigid-wall table
            Fig. 2 draws (it imports the loads, hence numba), or None for no Fig. 2.

    Returns:
        What ``critical.json`` holds.
    """
    written = [] if case is None else _loads_figure(out, case, say)
    done = {k: {m: r for m, r in g.items() if r.complete} for k, g in groups.items()}
    labels = [k for k in groups if done[k]]
    if not labels:
        return {}
    cases = [done[k] for k in labels]
    written += _case1_figures(out, cases[0])
    for model in MODELS:
        runs = [g[model] for g in cases if model in g]
        if runs:
            path = out / f"{FORCE_FIGURES.get(model, 'fig10' + model)}_force_{model}.png"
            title = f"{model.upper()}: contact force, all cases"
            written.append(F.fig_forces_by_case(runs, path, title))
    written.append(F.fig_r1_by_case(cases, out / "fig12_displacement_r1mm.png"))
    rows = []
    for k, g in zip(labels, cases, strict=True):
        a, s = g.get("ancm"), g.get("sph")
        times = (a or s or next(iter(g.values()))).case_output_times_s()
        if times and (a or s):
            rows.append((f"{k}, {times[-1] * 1e6:.0f} µs", a, s, times[-1]))
    if rows:
        written.append(F.fig_sections(rows, "u_z", out / "fig11_displacement_sections.png"))
    table = C.table_rows(cases)
    written += list(C.write_study_table(table, out))
    critical: dict = {}
    by_variant: dict[str, dict[str, ErrorLimit]] = {}
    for variant in (m for m in MODELS if m != "sph"):
        both = [(g[variant], g["sph"]) for g in cases if variant in g and "sph" in g]
        if len(both) >= 2:
            critical[variant], path = _limit(out, variant, both, table, say)
            written.append(path)
            critical[variant]["error_limits"], by_variant[variant] = _error_limits(both, say)
    if by_variant:
        written.append(F.fig_error_limits(by_variant, out / "error_vs_E.png"))
    if not critical:
        say("  the limit needs an ANCM model and SPH at two moduli or more: not computed")
    (out / "critical.json").write_text(json.dumps(critical, indent=2) + "\n")
    for p in written:
        say(f"  wrote {p}")
    return critical


def _loads_figure(out: Path, case, say) -> list[Path]:
    """Fig. 2 of the case's two loads (none if its rigid-wall table cannot be read)."""
    from ancm_fenicsx.plots.loads import loads_figure

    try:
        return [loads_figure(case, out / "fig02_loads.png")]
    except (FileNotFoundError, ValueError) as err:
        say(f"  Fig. 2 of the loads not drawn: {err}")
        return []


def _case1_figures(out: Path, first: dict[str, RunResult]) -> list[Path]:
    """Figs. 4, 5 and 6 of the first case (ANCM with SPH where there is one)."""
    a1, s1 = first.get("ancm"), first.get("sph")
    if a1 is None:
        return []
    written = [
        F.fig_force_case1(a1, s1, out / "fig04_force_case1.png"),
        F.fig_displacement(a1, s1, out / "fig06_displacement_case1.png"),
    ]
    rows = [(f"{t * 1e6:.0f} µs", a1, s1, t) for t in a1.case_output_times_s()]
    if rows:
        written.append(F.fig_sections(rows, "von_mises", out / "fig05_von_mises_case1.png"))
    return written


def _limit(out: Path, variant: str, both, table, say) -> tuple[dict, Path]:
    """One ANCM variant against SPH: the crossings of each metric, the modulus down to which it
    stays within 10 %, and its limit figure."""
    E, values = C.limit_values(both)
    found, result = {}, {}
    for metric, v in values.items():
        try:
            found[metric] = critical_modulus(E, v["ancm"], v["sph"], metric)
            say(f"  {variant.upper()}: {found[metric]}")
            result[metric] = {
                "E_crit_Pa": found[metric].E_crit_Pa,
                "bracket_Pa": found[metric].bracket_Pa,
                "crossings_Pa": found[metric].crossings_Pa,
            }
        except NoCrossingError as err:
            found[metric] = str(err)
            say(f"  {variant.upper()}, {metric}: {err}")
            result[metric] = {"E_crit_Pa": None, "message": str(err)}
        result[metric].update(E_Pa=E, model_m=v["ancm"], sph_m=v["sph"])
    limit = C.agreement_limit(table, variant)
    result["within_10_percent_of_sph_down_to_E_Pa"] = limit
    say(
        f"  {variant.upper()} stays within 10 % of SPH (peak force and r = 1 mm L2) "
        + (f"down to E = {limit:,.0f} Pa" if limit else "at no modulus sampled")
    )
    suffix = "" if variant == "ancm" else f"_{variant}"
    path = F.fig_limit(E, values, found, out / f"limit{suffix}.png", variant)
    return result, path


def _error_limits(both, say) -> tuple[dict, dict[str, ErrorLimit]]:
    """Every :data:`~ancm_fenicsx.study.comparison.ERROR_METRICS` metric's 10 % limit for one
    variant, as JSON (with the elastic numbers at the limit) and as :class:`ErrorLimit` objects."""
    a0 = both[0][0].spec.case
    key = (a0.droplet.density_kg_m3, a0.droplet.speed_m_s, a0.substrate.poisson_ratio)
    for a, _ in both:
        c = a.spec.case
        if (c.droplet.density_kg_m3, c.droplet.speed_m_s, c.substrate.poisson_ratio) != key:
            say("  error limits need one droplet and one Poisson ratio across the moduli: skipped")
            return {"message": "the runs differ in droplet or Poisson ratio"}, {}
    E, errors = C.error_values(both)
    found = error_limits(E, errors)
    result: dict = {}
    for metric, el in found.items():
        say(f"  {both[0][0].model.upper()}: {el}")
        if isinstance(el, str):
            result[metric] = {"status": "undefined", "message": el, "E_limit_Pa": None}
            continue
        result[metric] = {
            "status": el.status,
            "E_limit_Pa": el.E_limit_Pa,
            "bracket_Pa": el.bracket_Pa,
            "elastic_numbers": elastic_numbers(el.E_limit_Pa, *key) if el.E_limit_Pa else None,
            "within_again_Pa": el.within_again_Pa,
            "tolerance": el.tol,
            "E_Pa": el.E_Pa,
            "errors": el.errors,
        }
    return result, {m: el for m, el in found.items() if isinstance(el, ErrorLimit)}


def stored_limits(variant_json: dict) -> dict[str, ErrorLimit]:
    """``critical.json``'s error limits of one variant back into :class:`ErrorLimit` objects."""
    out = {}
    for metric, v in variant_json.get("error_limits", {}).items():
        if not isinstance(v, dict) or "errors" not in v:
            continue
        bracket = v.get("bracket_Pa")
        out[metric] = ErrorLimit(
            metric,
            v["tolerance"],
            v["status"],
            v["E_limit_Pa"],
            tuple(bracket) if bracket else None,
            tuple(v["E_Pa"]),
            tuple(v["errors"]),
            tuple(v.get("within_again_Pa", ())),
        )
    return out


def figures_from_critical(out: Path, say=print) -> list[Path]:
    """The figures ``critical.json`` alone holds the numbers of (a study folder without its
    runs): ``error_vs_E.png`` and each variant's ``limit*.png``."""
    critical = json.loads((Path(out) / "critical.json").read_text())
    written, by_variant = [], {}
    for variant, c in critical.items():
        by_variant[variant] = stored_limits(c)
        values, found = {}, {}
        for metric in ("initial_elevation", "max_depression"):
            m = c.get(metric)
            if not m or "E_Pa" not in m:
                continue
            values[metric] = {"ancm": m["model_m"], "sph": m["sph_m"]}
            if m.get("E_crit_Pa") is not None:
                order = sorted(range(len(m["E_Pa"])), key=lambda i: m["E_Pa"][i])
                found[metric] = CriticalModulus(
                    metric,
                    m["E_crit_Pa"],
                    tuple(m["crossings_Pa"]),
                    tuple(m["bracket_Pa"]),
                    *(tuple(m[k][i] for i in order) for k in ("E_Pa", "model_m", "sph_m")),
                )
            else:
                found[metric] = m.get("message", "no crossing")
        if values:
            E = c[next(iter(values))]["E_Pa"]
            suffix = "" if variant == "ancm" else f"_{variant}"
            written.append(F.fig_limit(E, values, found, out / f"limit{suffix}.png", variant))
    if any(by_variant.values()):
        written.append(F.fig_error_limits(by_variant, out / "error_vs_E.png"))
    for p in written:
        say(f"  wrote {p}")
    return written
