"""The paper's parametric study from a study file: the runs, the figures, the table, the limit.

    mpirun -n 2 .venv/bin/ancm study cases/study.toml --out results/parametric

Runs the study's simulations (resumable: finished runs are kept), then writes under ``--out``:
``fig04_force_case1.png``, ``fig05_von_mises_case1.png``, ``fig06_displacement_case1.png``,
``fig09_force_sph.png``, ``fig10_force_ancm.png``, ``fig10ga_force_ancm-ga.png``,
``fig11_displacement_sections.png``, ``fig12_displacement_r1mm.png``, ``limit.png``,
``limit_ancm-ga.png``, ``error_vs_E.png``, ``fig02_loads.png``, ``table.md``, ``table.csv``,
``critical.json``, ``study.json`` (the settings) and the report (``report.md``, ``report.html``:
:mod:`ancm_fenicsx.study.report`)
(per ANCM variant: the crossings of the paper's criterion, and for every metric of
:data:`~ancm_fenicsx.study.comparison.ERROR_METRICS` the modulus below which its error
against SPH exceeds 10 %, with the elastic numbers rho U0^2 / E and rho U0^2 / mu there).
``--refine N`` adds up to N runs of the first case at the geometric mean of the two moduli
that bracket the initial-elevation crossing.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from pathlib import Path

from mpi4py import MPI

from ancm_fenicsx.io.checkpoint import check_output_folder
from ancm_fenicsx.io.results import RunResult
from ancm_fenicsx.study import comparison as C
from ancm_fenicsx.study.figures import make_figures
from ancm_fenicsx.study.limit import NoCrossingError, critical_modulus
from ancm_fenicsx.study.report import write_report, write_settings
from ancm_fenicsx.study.study_file import Study
from ancm_fenicsx.study.sweep import sweep

__all__ = ["make_figures", "run_study"]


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
    results += _refined(study, results, refine, comm, say, kw)
    incomplete = [r.name for r in results if not r.complete]
    if comm.rank == 0:
        groups: dict[str, dict[str, RunResult]] = {}
        for r in results:
            groups.setdefault(r.spec.label, {})[r.model] = r
        say(f"[study] figures, table and report in {out}")
        make_figures(out, groups, say, case=results[0].spec.case if results else None)
        wall_s = time.perf_counter() - wall0
        settings = {
            "study_file": str(path),
            "overrides": list(overrides),
            "end_time_s": t_end_s,
            "max_steps": max_steps,
            "ranks": comm.size,
            "ranks_per_run": ranks_per_run,
            "refine": refine,
            "wall_time_s": round(wall_s, 1),
            "labels": list(groups),
        }
        write_settings(out, settings)
        for p in write_report(out, groups):
            say(f"  wrote {p}")
        say(f"[study] wall time {wall_s:.0f} s on {comm.size} rank(s)")
        if incomplete:
            say(f"[study] incomplete runs (left out of the figures): {', '.join(incomplete)}")
    comm.Barrier()
    return 3 if incomplete else 0


def _refined(study: Study, results: list[RunResult], refine: int, comm, say, kw) -> list:
    """Up to ``refine`` runs of the first case, each at the geometric mean of the two sampled
    moduli that bracket the initial-elevation crossing (collective)."""
    more: list[RunResult] = []
    for _ in range(refine):
        E_new = _refinement(results + more) if comm.rank == 0 else None
        E_new = comm.bcast(E_new, root=0)
        if E_new is None:
            break
        say(f"[study] refining: the first case at E = {E_new:,.0f} Pa")
        one = dataclasses.replace(study, cases=study.cases[:1], vary={"E": (E_new,)}, case_vary={})
        one = dataclasses.replace(one, case_overrides=_first_only(study, one))
        more += sweep(one.plan(), **kw)
    return more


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
