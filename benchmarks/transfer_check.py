"""The transfer check of the applicability limit: does it hold in elastic-number form?

The study (``cases/study.toml``) measures, for each ANCM variant and metric, the modulus below
which the variant's error against the coupled SPH droplet exceeds 10 %, and states it as the
elastic number ``Pi = rho U0^2 / E`` (``critical.json``). Another droplet of the same liquid
(``cases/transfer-U3.toml``: U0 = 3 m/s instead of 2) at the same ``Pi`` should then have the
same error, if ``Pi`` is the number that carries the limit. Three steps:

    .venv/bin/python benchmarks/transfer_check.py moduli results/parametric-packed/critical.json
    mpirun -n 2 .venv/bin/ancm study cases/transfer.toml --out results/transfer
    .venv/bin/python benchmarks/transfer_check.py compare --out docs/figures/transfer

``moduli`` prints the variant's limit (the stiffest of its metrics' limits: where the first
metric leaves 10 %; ``--metric NAME`` for one metric's own) and the transfer droplet's moduli
at that ``Pi`` and at ``2 Pi``, for the study file ``cases/transfer.toml``. ``compare`` reads
both studies' finished runs and prints, per metric, the transfer droplet's error beside the
study's error read at the same ``Pi`` (linear in log Pi between the study's samples), writes
them to ``transfer.json`` and plots ``|error|`` against ``Pi`` (``error_vs_Pi.png``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ancm_fenicsx.config import load_case
from ancm_fenicsx.io.results import RunResult
from ancm_fenicsx.plots.style import pyplot
from ancm_fenicsx.study.comparison import ERROR_METRICS, error_values
from ancm_fenicsx.study.limit import (
    ERROR_TOLERANCE,
    elastic_numbers,
    error_at_elastic_number,
    modulus_at_elastic_number,
)
from ancm_fenicsx.study.study_file import Study
from ancm_fenicsx.study.sweep import finished_status

REPO = Path(__file__).resolve().parents[1]
_PI = "rho_U0^2/E"


def binding_limit(error_limits: dict) -> tuple[str, float] | None:
    """The metric whose 10 % limit is the stiffest, and that limit's ``rho U0^2 / E``; None if
    no metric crosses."""
    crossing = [(m, v) for m, v in error_limits.items() if v.get("status") == "crossing"]
    if not crossing:
        return None
    metric, v = max(crossing, key=lambda mv: mv[1]["E_limit_Pa"])
    return metric, v["elastic_numbers"][_PI]


def moduli(args: argparse.Namespace) -> int:
    """Print the variant's limit and the transfer droplet's moduli at Pi and 2 Pi."""
    critical = json.loads(Path(args.critical).read_text())
    limits = critical.get(args.variant, {}).get("error_limits", {})
    if not limits or "message" in limits:
        print(f"{args.critical}: no error limits of {args.variant}", file=sys.stderr)
        return 2
    for metric, v in limits.items():
        pi = (v.get("elastic_numbers") or {}).get(_PI)
        where = f"E = {v['E_limit_Pa']:,.0f} Pa, Pi = {pi:.4g}" if pi else v["status"]
        print(f"  {args.variant}, {metric}: {where}")
    if args.metric:  # one metric's own limit instead of the stiffest
        v = limits.get(args.metric, {})
        found = (args.metric, v["elastic_numbers"][_PI]) if v.get("status") == "crossing" else None
    else:
        found = binding_limit(limits)
    if found is None:
        what = args.metric or "no metric"
        print(f"{args.variant}: {what} crosses 10 %: nothing to transfer", file=sys.stderr)
        return 2
    metric, pi = found
    d = load_case(args.case).droplet
    E = [modulus_at_elastic_number(k * pi, d.density_kg_m3, d.speed_m_s) for k in (1, 2)]
    q = d.density_kg_m3 * d.speed_m_s**2
    print(f"{args.variant}'s limit: {metric}, Pi = rho U0^2 / E = {pi:.4g}")
    print(f"{args.case}: rho U0^2 = {q:,.0f} Pa; E at Pi and 2 Pi: {E[0]:,.0f} and {E[1]:,.0f} Pa")
    print(f"E = [{E[0]:.6g}, {E[1]:.6g}]")
    return 0


def _pairs(study_file: str | Path, out: str | Path, variant: str):
    """The study's finished (variant, SPH) run pairs, stiffest first: the runs the sweep would
    reuse (complete, with the spec the study file makes now)."""
    groups: dict[str, dict[str, RunResult]] = {}
    for spec in Study.from_file(Path(study_file)).plan():
        path = Path(out) / spec.name
        if finished_status(path, spec.fingerprint()) == "complete":
            groups.setdefault(spec.label, {})[spec.model] = RunResult(spec, path)
    pairs = [(g[variant], g["sph"]) for g in groups.values() if {variant, "sph"} <= set(g)]
    return sorted(pairs, key=lambda p: -p[0].youngs_modulus_Pa)


def _curve(study_file, out, variant) -> tuple[list[float], dict[str, list[float]]]:
    pairs = _pairs(study_file, out, variant)
    if not pairs:
        raise SystemExit(f"{out}: no finished {variant} and SPH pair of {study_file}")
    E, errors = error_values(pairs)
    d, nu = pairs[0][0].spec.case.droplet, pairs[0][0].spec.case.substrate.poisson_ratio
    pis = [elastic_numbers(e, d.density_kg_m3, d.speed_m_s, nu)[_PI] for e in E]
    return pis, errors


def compare(args: argparse.Namespace) -> int:
    """Both studies' errors at the transfer droplet's elastic numbers; JSON and figure."""
    pi_s, err_s = _curve(args.study, args.study_out, args.variant)
    pi_t, err_t = _curve(args.transfer, args.transfer_out, args.variant)
    rows = []
    for metric in ERROR_METRICS:
        for pi, e in zip(pi_t, err_t[metric], strict=True):
            base = error_at_elastic_number(pi_s, err_s[metric], pi)
            rows.append({"metric": metric, "Pi": pi, "transfer": abs(e), "study": base})
            print(
                f"  {metric:24s} Pi = {pi:8.4g}  transfer {abs(e):7.1%}  study "
                + ("(outside its samples)" if math.isnan(base) else f"{base:7.1%}")
            )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    payload = {"variant": args.variant, "study": {"Pi": pi_s, "errors": err_s}, "rows": rows}
    payload["transfer"] = {"Pi": pi_t, "errors": err_t}
    (out / "transfer.json").write_text(json.dumps(payload, indent=2) + "\n")
    _figure(pi_s, err_s, pi_t, err_t, args.variant, out / "error_vs_Pi.png")
    print(f"wrote {out / 'transfer.json'} and {out / 'error_vs_Pi.png'}")
    return 0


def _figure(pi_s, err_s, pi_t, err_t, variant: str, path: Path) -> None:
    plt = pyplot()
    metrics = list(ERROR_METRICS)
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.4 * len(metrics), 3.4), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        order = sorted(range(len(pi_s)), key=lambda i: pi_s[i])
        ax.plot([pi_s[i] for i in order], [abs(err_s[metric][i]) for i in order], "o-", c="k")
        ax.plot(pi_t, [abs(e) for e in err_t[metric]], "*", c="#d62728", ms=11)
        ax.axhline(ERROR_TOLERANCE, c="0.5", ls="--", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(ERROR_METRICS[metric], fontsize=9)
        ax.set_xlabel(r"$\rho U_0^2 / E$")
    axes[0][0].set_ylabel(f"|error| of {variant.upper()} against SPH")
    axes[0][0].legend([f"study, U0 = 2 m/s ({len(pi_s)} runs)", "transfer (U0 = 3 m/s)", "10 %"],
                      fontsize=8)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    m = sub.add_parser("moduli", help="the transfer droplet's moduli from critical.json")
    m.add_argument("critical", help="the study's critical.json")
    m.add_argument("--case", default=str(REPO / "cases/transfer-U3.toml"))
    m.add_argument("--variant", default="ancm-rw")
    m.add_argument("--metric", help="this metric's limit (default: the stiffest metric limit)")
    c = sub.add_parser("compare", help="the transfer droplet's errors against the study's")
    c.add_argument("--study", default=str(REPO / "cases/study.toml"))
    c.add_argument("--study-out", default="results/parametric-packed")
    c.add_argument("--transfer", default=str(REPO / "cases/transfer.toml"))
    c.add_argument("--transfer-out", default="results/transfer")
    c.add_argument("--variant", default="ancm-rw")
    c.add_argument("--out", default="results/transfer")
    args = p.parse_args(argv)
    return moduli(args) if args.command == "moduli" else compare(args)


if __name__ == "__main__":
    sys.exit(main())
