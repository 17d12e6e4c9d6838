"""Joint convergence of the droplet and the mesh on the axisymmetric pair: runs, table, figure.

    python benchmarks/joint_convergence.py [--out results/convergence-axisymmetric] \\
        [--figures docs/figures/convergence-axisymmetric] [--levels 24 48 96] \\
        [--cases case1 case3 case5] [--models sph ancm ancm-rw] [--analyse-only] \\
        [--droplet-set sph.KEY=VALUE ...]

Runs cases 1, 3 and 5 on the axisymmetric substrate (``substrate.geometry = "axisymmetric"``,
the ring droplet) at (dx, h_top, h_bottom) = (R0/24, 125, 200 um), (R0/48, 62.5, 100 um) and
(R0/96, 31.25, 50 um) (:data:`ancm_fenicsx.study.joint.LEVELS`: the whole mesh is refined with
the face, so the refinement ratio is 2 in dx and in every element), with ``run.dt_s = 0`` and the
coupled droplet's step capped at the level's ``max_dt_s`` (0.25, 0.125, 0.0625 us; the ANCM
variants uncapped), as ``cases/study-axisymmetric.toml``: the coupled droplet (``sph``),
``ancm`` and ``ancm-rw`` (its table from the same ring droplet and spacing, made once per level
into ``OUT/tables/``). Runs go through the sweep API: a finished run folder of the same spec is
reused, so the command can be re-run after an interruption or to add a level. The coupled
runs of every level go first, then ``ancm``, then the tables and ``ancm-rw``.

Then, for every metric (:mod:`ancm_fenicsx.study.joint`): the values per level, the observed
order, the Richardson-extrapolated value and the GCI of the three levels, or "not converged"
with the reason, into ``FIGURES/convergence.json``, ``FIGURES/convergence.md`` and
``FIGURES/convergence.png`` (each metric against dx, with its extrapolated value). The analysis
reads every level and every case (cases 1, 3, 5 and those of ``--cases``) whose runs exist, so
a call that adds one case's level keeps the others in the tables, and a partial set is
reported as such ("2 grids only").

``--droplet-set sph.KEY=VALUE`` changes the ring droplet, in the coupled runs and in the tables
alike (e.g. ``sph.hoop_term=kernel``, with its own ``--out`` and ``--figures``); the ``ancm``
runs keep their specs, so a folder holding the default runs' ``ancm`` folders reuses them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from ancm_fenicsx.io.results import RunResult
from ancm_fenicsx.study.joint import (
    LEVELS,
    Level,
    ensure_rigid_wall_table,
    joint_table,
    level_metrics,
    plan_level,
)
from ancm_fenicsx.study.joint_report import write_outputs

REPO = Path(__file__).resolve().parents[1]

CASES = ("case1", "case3", "case5")
MODELS = ("sph", "ancm", "ancm-rw")


def _paths(args: argparse.Namespace) -> list[Path]:
    return [REPO / "cases" / f"{c}.toml" for c in args.cases]


def _table_path(out: Path, level: Level) -> Path:
    return out / "tables" / f"rigid-wall-axisymmetric-{level.name}.h5"


def run_levels(args: argparse.Namespace, levels: list[Level]) -> None:
    """The runs, coupled droplet first (the costly ones), then ancm, then ancm-rw."""
    from ancm_fenicsx.study.sweep import sweep

    out = Path(args.out)
    for model in [m for m in MODELS if m in args.models]:
        for level in levels:
            table = None
            if model == "ancm-rw":
                table = ensure_rigid_wall_table(
                    _paths(args)[0],
                    level,
                    _table_path(out, level),
                    droplet_settings=args.droplet_set,
                )
            start = time.perf_counter()
            specs = plan_level(_paths(args), level, [model], table, args.droplet_set)
            sweep(specs, out=out / level.name, strict=False)
            print(f"[joint] {level.name} {model}: {time.perf_counter() - start:.0f} s", flush=True)


def read_levels(out: Path, levels: list[Level], cases) -> tuple[list[Level], list[dict]]:
    """The levels whose coupled runs exist, and each one's :func:`level_metrics`."""
    found, metrics = [], []
    for level in levels:
        folder = out / level.name
        runs: dict[str, dict[str, RunResult]] = {}
        for case in cases:
            group = {
                m: RunResult(None, folder / f"{case}-{m}")
                for m in MODELS
                if (folder / f"{case}-{m}" / "summary.json").exists()
            }
            if "sph" in group:
                runs[case] = group
        if runs:
            found.append(level)
            metrics.append(level_metrics(runs))
    return found, metrics


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=str(REPO / "results" / "convergence-axisymmetric"))
    p.add_argument("--figures", default=str(REPO / "docs" / "figures" / "convergence-axisymmetric"))
    p.add_argument("--levels", type=int, nargs="+", default=[lv.radii_per_dx for lv in LEVELS])
    p.add_argument("--cases", nargs="+", default=list(CASES))
    p.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    p.add_argument("--analyse-only", action="store_true", help="read the runs, run nothing")
    p.add_argument(
        "--droplet-set",
        nargs="+",
        default=[],
        metavar="sph.KEY=VALUE",
        help="a setting of the ring droplet, for the coupled runs and the tables",
    )
    args = p.parse_args(argv)
    args.droplet_set = _droplet_settings(args.droplet_set)
    levels = [lv for lv in LEVELS if lv.radii_per_dx in args.levels]
    if not args.analyse_only:
        run_levels(args, levels)
    cases = list(dict.fromkeys([*CASES, *args.cases]))  # (every case run so far, not just these)
    found, metrics = read_levels(Path(args.out), list(LEVELS), cases)
    if not found:
        print("[joint] no coupled runs to analyse", flush=True)
        return 1
    radius = _radius(Path(args.out), found[0], cases)
    table = joint_table(found, metrics, radius)
    substrates = _substrates(Path(args.out), found, cases)
    for path in write_outputs(table, found, radius, Path(args.figures), substrates):
        print(f"[joint] wrote {path}", flush=True)
    return 0


def _droplet_settings(texts: list[str]) -> dict[str, object]:
    """``{"sph.KEY": value}`` of ``--droplet-set`` (values read as ``--set`` reads them)."""
    from ancm_fenicsx.config import parse_override

    out = {}
    for text in texts:
        section, key, value = parse_override(text)
        if section != "sph":
            sys.exit(f"joint_convergence: --droplet-set {text!r}: expected sph.KEY=VALUE")
        out[f"sph.{key}"] = value
    return out


def _radius(out: Path, level: Level, cases) -> float:
    """The droplet radius of the runs (from a run's spec.json)."""
    for case in cases:
        spec = out / level.name / f"{case}-sph" / "spec.json"
        if spec.exists():
            return float(json.loads(spec.read_text())["case"]["droplet.radius_m"])
    return math.nan


def _substrates(out: Path, levels: list[Level], cases) -> dict[str, tuple[float, float, float]]:
    """Each case's (E [Pa], nu, rho_s [kg/m^3]), from a coupled run's spec.json."""
    found = {}
    for case in cases:
        for level in levels:
            spec = out / level.name / f"{case}-sph" / "spec.json"
            if spec.exists():
                c = json.loads(spec.read_text())["case"]
                keys = ("youngs_modulus_Pa", "poisson_ratio", "density_kg_m3")
                found[case] = tuple(float(c[f"substrate.{k}"]) for k in keys)
                break
    return found


if __name__ == "__main__":
    sys.exit(main())
