"""The paper's parametric study from a study file: the runs, the figures, the table, the limit.

    mpirun -n 2 .venv/bin/ancm study cases/study.toml --out results/parametric

Runs the study's simulations (resumable: finished runs are kept), then writes under ``--out``:
``fig04_force_case1.png``, ``fig05_von_mises_case1.png``, ``fig06_displacement_case1.png``,
``fig09_force_sph.png``, ``fig10_force_ancm.png``, ``fig10ga_force_ancm-ga.png``,
``fig11_displacement_sections.png``, ``fig12_displacement_r1mm.png``, ``limit.png``,
``limit_ancm-ga.png``, ``error_vs_E.png``, ``table.md``, ``table.csv`` and ``critical.json``
(per ANCM variant: the crossings of the paper's criterion, and for every metric of
:data:`~ancm_fenicsx.study.comparison.ERROR_METRICS` the modulus below which its error
against SPH exceeds 10 %, with the elastic numbers rho U0^2 / E and rho U0^2 / mu there).
``--refine N`` adds up to N runs of the first case at the geometric mean of the two moduli
that bracket the initial-elevation crossing.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path

from mpi4py import MPI

from ancm_fenicsx.io.checkpoint import check_output_folder
from ancm_fenicsx.io.results import RunResult
from ancm_fenicsx.models.registry import MODELS
from ancm_fenicsx.plots import study as F
from ancm_fenicsx.study import comparison as C
from ancm_fenicsx.study.limit import (
    ErrorLimit,
    NoCrossingError,
    critical_modulus,
    elastic_numbers,
    error_limits,
)
from ancm_fenicsx.study.study_file import Study
from ancm_fenicsx.study.sweep import sweep

__all__ = ["make_figures", "run_study"]


#: file-name stem of each model's Figs. 9/10 (contact force of every case)
_FORCE_FIGURES = {"sph": "fig09", "ancm": "fig10", "ancm-rw": "fig10rw", "ancm-ga": "fig10ga"}


def make_figures(out: Path, groups: dict[str, dict[str, RunResult]], say) -> dict:
    """Every figure, the table and the critical moduli (rank 0)."""
    done = {k: {m: r for m, r in g.items() if r.complete} for k, g in groups.items()}
    labels = [k for k in groups if done[k]]
    if not labels:
        return {}
    cases = [done[k] for k in labels]
    written = _case1_figures(out, cases[0])
    for model in MODELS:
        runs = [g[model] for g in cases if model in g]
        if runs:
            path = out / f"{_FORCE_FIGURES.get(model, 'fig10' + model)}_force_{model}.png"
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


def run_study(
    path: str | Path,
    out: str | Path,
    comm: MPI.Comm = MPI.COMM_WORLD,
    *,
    overrides: Sequence[str] = (),
    t_end_s: float | None = None,
    max_steps: int | None = None,
    recompute: bool = False,
    ranks_per_run: int | None = None,
    refine: int = 0,
    verbose: bool = True,
) -> int:
    """``ancm study``: the study file's runs, then its figures on rank 0 (every rank calls it).

    Args:
        path: the study file (TOML).
        out: the study's folder.
        comm: the communicator the runs share.
        overrides: ``"[CASE:]SECTION.KEY=VALUE"`` on top of the study file's overrides (with
            ``CASE:``, in the case of that ``[case] name`` only).
        t_end_s: ``run.end_time_s`` of every run.
        max_steps: ``run.max_steps`` of every run.
        recompute: rerun finished runs too.
        ranks_per_run: the ranks of one run (independent runs at once on groups of them).
        refine: at most this many extra runs of the first case at the modulus of the
            initial-elevation crossing.
        verbose: rank 0 prints progress.

    Returns:
        The exit code: 0, or 3 if some run did not complete.
    """
    say = print if comm.rank == 0 else (lambda *a, **k: None)
    study = Study.from_file(path).with_command_line(overrides, t_end_s, max_steps)
    out = Path(out)
    check_output_folder(out)
    wall0 = time.perf_counter()
    kw = dict(
        out=out,
        recompute=recompute,
        ranks_per_run=ranks_per_run,
        comm=comm,
        verbose=verbose,
        strict=False,
    )
    results = sweep(study.plan(), **kw)
    for _ in range(refine):
        E_new = _refinement(results) if comm.rank == 0 else None
        E_new = comm.bcast(E_new, root=0)
        if E_new is None:
            break
        say(f"[study] refining: the first case at E = {E_new:,.0f} Pa")
        one = dataclasses.replace(study, cases=study.cases[:1], vary={"E": (E_new,)}, case_vary={})
        one = dataclasses.replace(one, case_overrides=_first_only(study, one))
        results += sweep(one.plan(), **kw)
    incomplete = [r.name for r in results if not r.complete]
    if comm.rank == 0:
        groups: dict[str, dict[str, RunResult]] = {}
        for r in results:
            groups.setdefault(r.spec.label, {})[r.model] = r
        say(f"[study] figures and table in {out}")
        make_figures(out, groups, say)
        say(f"[study] wall time {time.perf_counter() - wall0:.0f} s on {comm.size} rank(s)")
        if incomplete:
            say(f"[study] incomplete runs (left out of the figures): {', '.join(incomplete)}")
    comm.Barrier()
    return 3 if incomplete else 0


def _first_only(study: Study, one: Study) -> dict:
    """The per-case overrides of the first case only (the refinement runs that case)."""
    from ancm_fenicsx.config import load_case

    first = load_case(one.cases[0]).case.name
    return {k: v for k, v in study.case_overrides.items() if k == first}


def _refinement(results: list[RunResult]) -> float | None:
    """The geometric mean of the sampled moduli bracketing the initial-elevation crossing."""
    by: dict[float, dict[str, RunResult]] = {}
    for r in results:
        if r.complete:
            by.setdefault(r.youngs_modulus_Pa, {})[r.model] = r
    pairs = [(g["ancm"], g["sph"]) for _, g in sorted(by.items()) if {"ancm", "sph"} <= set(g)]
    if len(pairs) < 2:
        return None
    E, values = C.limit_values(pairs)
    v = values["initial_elevation"]
    try:
        c = critical_modulus(E, v["ancm"], v["sph"], "initial_elevation")
    except NoCrossingError as err:
        print(f"[study] no refinement: {err}")
        return None
    lo, hi = c.bracket_Pa
    if lo == hi:
        return None
    return float(math.sqrt(lo * hi))
