"""The paper's parametric study: cases 1-5 with ANCM, geometry-aware ANCM and the SPH benchmark,
figures, table and the applicability limit.

    mpirun -n 2 .venv/bin/python cases/parametric_study.py --out results/parametric

Runs the 15 simulations (resumable: finished runs are kept), then writes under ``--out``:
``fig04_force_case1.png``, ``fig05_von_mises_case1.png``, ``fig06_displacement_case1.png``,
``fig09_force_sph.png``, ``fig10_force_ancm.png``, ``fig10ga_force_ancm-ga.png``,
``fig11_displacement_sections.png``, ``fig12_displacement_r1mm.png``, ``limit.png``,
``limit_ancm-ga.png``, ``table.md``, ``table.csv`` and ``critical.json``.
``--set case5:sph.dx_m=62.5e-6`` overrides a parameter in the case named ``case5`` only.
``--refine N`` adds up to N runs of case 1 at the geometric mean of the two moduli that bracket
the initial-elevation crossing.

Exit codes: 0 done, 2 bad input, 3 some run did not complete (the rest is still written).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")

from mpi4py import MPI  # noqa: E402

from ancm_fenicsx.config import CaseError, load_case, parse_override  # noqa: E402
from ancm_fenicsx.limit import NoCrossingError, critical_modulus  # noqa: E402
from ancm_fenicsx.solver import TimeStepError  # noqa: E402
from ancm_fenicsx.sweep import RunResult, SweepError, sweep  # noqa: E402

CASES = [str(ROOT / f"cases/case{i}.toml") for i in range(1, 6)]


def make_figures(out: Path, groups: dict[str, dict[str, RunResult]], say) -> dict:
    """Every figure, the table and the critical modulus (rank 0)."""
    from ancm_fenicsx import figures as F

    done = {k: {m: r for m, r in g.items() if r.complete} for k, g in groups.items()}
    labels = [k for k in groups if done[k]]
    if not labels:
        return {}
    cases = [done[k] for k in labels]
    first = cases[0]
    a1, s1 = first.get("ancm"), first.get("sph")
    written = []
    if a1 is not None:
        written.append(F.fig_force_case1(a1, s1, out / "fig04_force_case1.png"))
        written.append(F.fig_displacement(a1, s1, out / "fig06_displacement_case1.png"))
        rows = [(f"{t * 1e6:.0f} µs", a1, s1, t) for t in a1.case_output_times_s()]
        if rows:
            written.append(F.fig_sections(rows, "von_mises", out / "fig05_von_mises_case1.png"))
    for model, fig in (("sph", "fig09"), ("ancm", "fig10"), ("ancm-ga", "fig10ga")):
        runs = [g[model] for g in cases if model in g]
        if runs:
            path = out / f"{fig}_force_{model}.png"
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
    table = F.table_rows(cases)
    written += list(F.write_table(table, out))
    critical: dict = {}
    for variant in ("ancm", "ancm-ga"):
        both = [(g[variant], g["sph"]) for g in cases if variant in g and "sph" in g]
        if len(both) < 2:
            continue
        E, values = F.limit_values(both)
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
        limit = F.agreement_limit(table, variant)
        result["within_10_percent_of_sph_down_to_E_Pa"] = limit
        say(
            f"  {variant.upper()} stays within 10 % of SPH (peak force and r = 1 mm L2) "
            + (f"down to E = {limit:,.0f} Pa" if limit else "at no modulus sampled")
        )
        suffix = "" if variant == "ancm" else "_ancm-ga"
        written.append(F.fig_limit(E, values, found, out / f"limit{suffix}.png", variant))
        critical[variant] = result
    if not critical:
        say("  the limit needs an ANCM model and SPH at two moduli or more: not computed")
    (out / "critical.json").write_text(json.dumps(critical, indent=2) + "\n")
    for p in written:
        say(f"  wrote {p}")
    return critical


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/parametric", help="the study's folder")
    parser.add_argument("--cases", nargs="+", default=CASES, help="case files (default 1-5)")
    parser.add_argument(
        "--models", default="ancm,sph,ancm-ga", help="comma-separated: ancm, sph, ancm-ga"
    )
    parser.add_argument(
        "--ancm-model",
        default="quarter",
        choices=("quarter", "full"),
        help="the ANCM models on the quarter model (symmetric, 4x cheaper; default) or full",
    )
    parser.add_argument("--ranks-per-run", type=int, default=None, metavar="N")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="[CASE:]SECTION.KEY=VALUE",
        help="override a case parameter, in every case or (with CASE:) in the case so named",
    )
    parser.add_argument("--t-end", type=float, default=None, metavar="SECONDS")
    parser.add_argument("--max-steps", type=int, default=None, metavar="N")
    parser.add_argument("--recompute", action="store_true", help="rerun finished runs too")
    parser.add_argument("--refine", type=int, default=0, metavar="N", help="extra moduli")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    comm = MPI.COMM_WORLD
    say = print if comm.rank == 0 else (lambda *a, **k: None)
    out = Path(args.out)
    wall0 = time.perf_counter()
    kwargs = dict(
        out=out,
        models=[m.strip() for m in args.models.split(",") if m.strip()],
        quarter=args.ancm_model == "quarter",
        t_end_s=args.t_end,
        max_steps=args.max_steps,
        recompute=args.recompute,
        ranks_per_run=args.ranks_per_run,
        comm=comm,
        verbose=not args.quiet,
        strict=False,
    )
    try:
        overrides = {f"{s}.{k}": v for s, k, v in map(parse_override, args.set)}
        results = sweep(args.cases, overrides=overrides, **kwargs)
        for _ in range(args.refine):
            E_new = None
            if comm.rank == 0:
                E_new = _refinement(results)
            E_new = comm.bcast(E_new, root=0)
            if E_new is None:
                break
            say(f"[study] refining: case 1 at E = {E_new:,.0f} Pa")
            first = load_case(args.cases[0])["case"]["name"]
            own = {k: v for k, v in overrides.items() if k.rpartition(":")[0] in ("", first)}
            results += sweep(args.cases[0], E=[E_new], overrides=own, **kwargs)
    except (CaseError, TimeStepError, SweepError, ValueError) as err:
        say(f"error: {err}", file=sys.stderr)
        return 2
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


def _refinement(results: list[RunResult]) -> float | None:
    """The geometric mean of the sampled moduli bracketing the initial-elevation crossing."""
    from ancm_fenicsx.figures import limit_values

    by: dict[float, dict[str, RunResult]] = {}
    for r in results:
        if r.complete:
            by.setdefault(r.youngs_modulus_Pa, {})[r.model] = r
    pairs = [(g["ancm"], g["sph"]) for _, g in sorted(by.items()) if len(g) == 2]
    if len(pairs) < 2:
        return None
    E, values = limit_values(pairs)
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


if __name__ == "__main__":
    sys.exit(main())
