"""The applicability limit with its error bars, from the converged study's folders.

    .venv/bin/python benchmarks/converged_limit.py [--hoop-term kernel|analytic] [--out DIR]

Reads, for the ring droplet's ``--hoop-term`` (``kernel``, the converged study's, or
``analytic``, the package's default droplet; the folders' names carry a ``-kernel`` for the
first):

* the fine modulus sweep at the selected resolution, R0/48 on the 62.5 um face
  (``ancm study cases/sweep-axisymmetric-R0_48-kernel.toml``)
  [results/sweep-axisymmetric-R0_48-kernel];
* the whole study at that resolution and one coarser (``cases/study-axisymmetric-R0_48-kernel
  .toml`` and ``cases/study-axisymmetric-kernel.toml``, R0/24 on the paper's 125 um face)
  [results/study-axisymmetric-R0_48-kernel, docs/figures/study-axisymmetric-kernel];
* the joint convergence's table (``benchmarks/joint_convergence.py --droplet-set
  sph.hoop_term=kernel``) [docs/figures/convergence-axisymmetric-kernel/convergence.json];
* the 3D R0/24 study's ``critical.json`` [docs/figures/parametric-packed].

Writes into ``--out`` [docs/figures/study-converged; ``-analytic`` appended for the analytic
droplet]: ``critical.json`` (per ANCM variant and metric: the 10 % limit on the curve of the
sweep's samples and the R0/48 study's together, rho U0^2 / E and rho U0^2 / mu there, the GCI
bar and the resolution bar of :mod:`ancm_fenicsx.study.error_bar`, the two whole studies'
limits and the 3D study's; under ``crossings``, the paper's criterion on the sweep),
``limits.md`` (the same as a table, printed too) and ``error_vs_E.png`` (the sweep's errors
against E, each with the uncertainty of the nearest converged case as its error bar).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ancm_fenicsx.config import load_case
from ancm_fenicsx.study.comparison import ERROR_METRICS
from ancm_fenicsx.study.error_bar import (
    limits_with_error_bars,
    merge_error_curves,
    nearest_case_uncertainty,
)
from ancm_fenicsx.study.figures import stored_limits

REPO = Path(__file__).resolve().parents[1]
#: the joint convergence's cases (benchmarks/joint_convergence.py) and the selected level
CASES = ("case1", "case3", "case5")
SELECTED_LEVEL_INDEX = 1  # the table's values are finest first: R0/96, R0/48, R0/24
#: ``--hoop-term``: the tail of its input folders' names and of its output folder's
HOOP_TERM_FOLDERS = {"kernel": ("-kernel", ""), "analytic": ("", "-analytic")}


def _read(path: Path) -> dict:
    if not path.is_file():
        sys.exit(f"converged_limit: {path} not found (run the command its --help names)")
    return json.loads(path.read_text())


def _pa(x: float | None) -> str:
    return "-" if x is None else f"{x:,.0f}"


def _row(variant: str, metric: str, e: dict) -> str:
    """One line of limits.md."""
    if e.get("E_limit_Pa") is None:
        lim = f"no crossing: {e.get('status', e.get('message'))}"
        pi = gci = ""
    else:
        lim = f"**{_pa(e['E_limit_Pa'])} Pa**"
        pi = f"{e['elastic_numbers']['rho_U0^2/E']:.3g} / {e['elastic_numbers']['rho_U0^2/mu']:.3g}"
        g = e["gci"]
        if g.get("uncertainty") is None:
            gci = f"none ({g.get('reason')})"
        else:
            soft, stiff = g["E_range_Pa"]
            gci = f"{_pa(soft)} - {_pa(stiff)} Pa (U = {g['uncertainty']:.1%}, {g['case']})"
    studies = " / ".join(_pa(s["E_limit_Pa"]) for s in e["studies"].values())
    bar = _pa(e.get("resolution_bar_Pa"))
    ref = _pa(e["3d_R0_24"]["E_limit_Pa"])
    name = ERROR_METRICS.get(metric, metric)
    return f"| {variant.upper()} | {name} | {lim} | {pi} | {gci} | {studies} | {bar} | {ref} |"


def _error_bars(curve: dict, conv: dict, moduli: dict) -> dict:
    """Per variant and metric, the uncertainty at each sweep modulus (nearest converged case;
    0 where none has an estimate)."""
    bars: dict[str, dict[str, list[float]]] = {}
    for variant, v in curve.items():
        for metric, lim in v.get("error_limits", {}).items():
            if not isinstance(lim, dict):
                continue
            us = []
            for E in lim["E_Pa"]:
                u = nearest_case_uncertainty(
                    conv, variant, metric, moduli, E, SELECTED_LEVEL_INDEX
                )["uncertainty"]
                us.append(0.0 if u is None else u)
            bars.setdefault(variant, {})[metric] = us
    return bars


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hoop-term", choices=HOOP_TERM_FOLDERS, default="kernel")
    for name in ("sweep", "study", "coarse", "convergence", "out"):
        p.add_argument(f"--{name}", type=Path, default=None, help="(default: --hoop-term's)")
    p.add_argument("--reference-3d", type=Path, default=REPO / "docs/figures/parametric-packed")
    args = p.parse_args()
    tail, out_tail = HOOP_TERM_FOLDERS[args.hoop_term]
    defaults = {
        "sweep": f"results/sweep-axisymmetric-R0_48{tail}",
        "study": f"results/study-axisymmetric-R0_48{tail}",
        "coarse": f"docs/figures/study-axisymmetric{tail}",
        "convergence": f"docs/figures/convergence-axisymmetric{tail}/convergence.json",
        "out": f"docs/figures/study-converged{out_tail}",
    }
    for name, path in defaults.items():
        if getattr(args, name) is None:
            setattr(args, name, REPO / path)
    sweep = _read(args.sweep / "critical.json")
    studies = {
        "R0_48": _read(args.study / "critical.json"),
        "R0_24": _read(args.coarse / "critical.json"),
    }
    # the curve: the sweep's samples with the whole study's at the same resolution (the same
    # configuration; a run missing from one, e.g. stopped on the energy check, may be in the other)
    curve = merge_error_curves(sweep, studies["R0_48"])
    conv = _read(args.convergence)["metrics"]
    ref = _read(args.reference_3d / "critical.json")
    cases = {c: load_case(REPO / "cases" / f"{c}.toml") for c in CASES}
    moduli = {c: k.substrate.youngs_modulus_Pa for c, k in cases.items()}
    k1 = cases["case1"]
    droplet = {
        "density_kg_m3": k1.droplet.density_kg_m3,
        "speed_m_s": k1.droplet.speed_m_s,
        "poisson_ratio": k1.substrate.poisson_ratio,
    }
    out = limits_with_error_bars(curve, studies, conv, moduli, droplet, SELECTED_LEVEL_INDEX, ref)
    args.out.mkdir(parents=True, exist_ok=True)
    # the paper's criterion on the same curve: where each variant's initial elevation (and
    # largest depression) at r = 1 mm meets SPH's (study.limit.critical_modulus), as the sweep
    crossings = {
        v: {k: c[k] for k in ("initial_elevation", "max_depression") if k in c}
        for v, c in sweep.items()
    }
    doc = {
        **out,
        "crossings": crossings,
        "resolution": "R0/48, 62.5 um face: the sweep's and the whole study's samples",
        "hoop_term": args.hoop_term,
    }
    (args.out / "critical.json").write_text(json.dumps(doc, indent=2) + "\n")
    head = (
        "| variant | metric | 10 % limit (R0/48 sweep) | rho U0^2/E / rho U0^2/mu | GCI bar |"
        " whole study R0/48 / R0/24 [Pa] | resolution bar [Pa] | 3D R0/24 [Pa] |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- |\n"
    )
    rows = [_row(v, m, e) for v, ms in out.items() for m, e in ms.items()]
    text = head + "\n".join(rows) + "\n"
    (args.out / "limits.md").write_text(text)
    print(text)
    from ancm_fenicsx.plots.study import fig_error_limits

    limits = {v: stored_limits(c) for v, c in curve.items()}
    fig = fig_error_limits(
        limits, args.out / "error_vs_E.png", error_bars=_error_bars(curve, conv, moduli)
    )
    print(f"wrote {args.out / 'critical.json'}, {args.out / 'limits.md'}, {fig}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
