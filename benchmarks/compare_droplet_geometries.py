"""The ring droplet on the axisymmetric pair against the 3D droplet on the block, coupled.

Runs the coupled SPH benchmark (``--model sph``) of cases 1, 3 and 5 twice, at the same SPH
spacing (``--dx-ratio``: dx = R0 / n, default R0/24) on the paper's 125 um face, with the
same step rule as the studies (``run.dt_s = 0``, ``run.max_dt_s = 0.5e-6``) and the default
(``straddling``) sub-steps: the 3D droplet on the 15 x 15 x 4.5 mm block (probes as the
ring's mean of 64 azimuths) and the ring droplet on the (r, z) section
(``substrate.geometry = "axisymmetric"``). Prints, per case, what
:func:`ancm_fenicsx.study.comparison.droplet_agreement` measures: the 0.1 ms-averaged peak
contact force and its time, the largest depressions at r = 0.5 and 1 mm, and the L2
differences of the r = 1 mm histories (raw and 0.1 ms-averaged), the 3D droplet the
reference; writes them to ``agreement.json`` and draws ``agreement.png`` (force and r = 1 mm
histories, one column per case) in ``--figures``.

    .venv/bin/python benchmarks/compare_droplet_geometries.py --out results/droplet-geometries \\
        --figures docs/figures/droplet-geometries --reference tests/data/coupled-3d-R0_24

``--set KEY=VALUE`` (repeatable) overrides the ring droplet's runs only, e.g. ``--set
sph.hoop_term=kernel`` (give those runs their own ``--out``; the 3D runs of another folder can
be linked in, their ``spec.json`` matches).

Finished runs are reused (their ``spec.json`` must match), so the command can be re-run. The
3D runs take about 16 min each on one core, the ring droplet's about 30 s. ``--reference DIR``
also writes each 3D run's trimmed history (time, contact force, the r = 0.5 and 1 mm probes:
``DIR/caseN/history.h5``), which ``tests/models/test_sph_axisymmetric_vs_3d.py`` compares the
ring droplet against.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import h5py
import numpy as np
from mpi4py import MPI

from ancm_fenicsx.config import load_case
from ancm_fenicsx.io.results import (
    FORCE_WINDOW_S,
    load_history,
    moving_average,
    peak_force,
    time_since_contact_s,
)
from ancm_fenicsx.plots.style import figure_legend, label_axes, panels, save, unique_handles
from ancm_fenicsx.study.comparison import droplet_agreement
from ancm_fenicsx.study.limit import max_depression, probe_series
from ancm_fenicsx.study.spec import RunSpec
from ancm_fenicsx.study.sweep import finished_status, run_one

REPO = Path(__file__).resolve().parents[1]

#: The step rule of the studies (cases/study*.toml) and the reference's probes
COMMON = {"run.dt_s": 0.0, "run.max_dt_s": 0.5e-6}
GEOMETRY_OVERRIDES = {
    "3d": {"run.probe_azimuths": 64},
    "axisymmetric": {"substrate.geometry": "axisymmetric"},
}
REFERENCE_RADII_M = (0.5e-3, 1.0e-3)


def spec_for(
    case_number: int, geometry: str, dx_ratio: int, ring_overrides: tuple[str, ...] = ()
) -> RunSpec:
    """The coupled run of case ``case_number`` with the droplet (and substrate) ``geometry``;
    ``ring_overrides`` (``"section.key=VALUE"``) apply to the ring droplet's run only."""
    path = REPO / "cases" / f"case{case_number}.toml"
    case = load_case(path)
    overrides = {**COMMON, **GEOMETRY_OVERRIDES[geometry]}
    dx_m = case.droplet.radius_m / dx_ratio
    if abs(dx_m - case.sph.dx_m) > 1e-12 * dx_m:  # the case's own spacing is not overridden
        overrides["sph.dx_m"] = dx_m
    given = [f"{k}={v!r}" for k, v in overrides.items()]
    if geometry == "axisymmetric":
        given += list(ring_overrides)
    return RunSpec(f"case{case_number}-{geometry}", "sph", load_case(path, given))


def ensure_run(spec: RunSpec, out: Path, comm: MPI.Comm) -> Path:
    """The run's folder, the run made first unless a finished one of the same spec is there."""
    path = out / spec.name
    if finished_status(path, spec.fingerprint()) is None:
        run_one(spec, path, comm)
    return path


def write_reference(history: dict, path: Path) -> None:
    """A trimmed history (time, contact force, the reference radii's probes, the attributes
    the comparison reads) as ``path/history.h5``, readable by ``load_history``."""
    path.mkdir(parents=True, exist_ok=True)
    radii = np.asarray(history["probes/radius"])
    cols = [int(np.argmin(np.abs(radii - r))) for r in REFERENCE_RADII_M]
    with h5py.File(path / "history.h5", "w") as f:
        opts = {"compression": "gzip", "shuffle": True}
        f.create_dataset("time", data=history["time"], **opts)
        f.create_dataset("force/applied", data=history["force/applied"], **opts)
        f.create_dataset("probes/radius", data=radii[cols])
        f.create_dataset("probes/uz", data=history["probes/uz"][:, cols], **opts)
        for key, value in history["attrs"].items():
            if key.startswith(("droplet.", "substrate.", "sph.", "run.", "time_origin")):
                f.attrs[key] = value
        f.attrs["made_by"] = "benchmarks/compare_droplet_geometries.py --reference"


def print_row(case_number: int, hist: dict[str, dict], agree: dict[str, float]) -> None:
    """One case's figures: each geometry's, then the ring droplet's errors."""
    for geometry, h in hist.items():
        f, t = peak_force(time_since_contact_s(h), h["force/applied"], smoothed=True)
        deps = [max_depression(h["time"], probe_series(h, r))[0] for r in REFERENCE_RADII_M]
        print(
            f"case{case_number} {geometry:<12} peak {f:.5f} N at {t * 1e3:.3f} ms, depression"
            f" r=0.5 mm {deps[0] * 1e6:.1f} um, r=1 mm {deps[1] * 1e6:.1f} um"
        )
    print("    ring vs 3D: " + ", ".join(f"{k} {v:+.4g}" for k, v in agree.items()))


def plot(histories: dict[int, dict[str, dict]], path: Path) -> None:
    """Averaged contact force (top) and r = 1 mm displacement (bottom), a column per case."""
    cases = sorted(histories)
    fig, axes = panels(2 * len(cases), len(cases), sharex=True, sharey="row", legend_rows=1)
    for k, n in enumerate(cases):
        for geometry, h in histories[n].items():
            t = time_since_contact_s(h)
            ls = "-" if geometry == "3d" else "--"
            label = {"3d": "3D droplet, block", "axisymmetric": "ring droplet, section"}[geometry]
            avg = moving_average(t, h["force/applied"], FORCE_WINDOW_S)
            axes[k].plot(t * 1e3, avg, ls=ls, color="k", lw=1.2, label=label)
            u = probe_series(h, 1.0e-3)
            axes[len(cases) + k].plot(t * 1e3, u * 1e6, ls=ls, color="k", lw=1.2)
        axes[k].set_title(f"case {n}")
    label_axes(axes[: len(cases)], "", "F (0.1 ms avg.) [N]")
    label_axes(axes[len(cases) :], "t since contact [ms]", "u_z(r = 1 mm) [um]")
    figure_legend(fig, *unique_handles(axes))
    save(fig, path)


def main() -> None:
    """Run or reuse the runs, print and write the comparison (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases", type=int, nargs="+", default=[1, 3, 5])
    ap.add_argument("--dx-ratio", type=int, default=24, help="dx = R0 / n")
    ap.add_argument("--out", type=Path, default=REPO / "results" / "droplet-geometries")
    ap.add_argument("--figures", type=Path, default=None, help="agreement.json/.png here")
    ap.add_argument("--reference", type=Path, default=None, help="write the 3D references")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="ring droplet only"
    )
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    histories: dict[int, dict[str, dict]] = {}
    table: dict[str, dict[str, float]] = {}
    for n in args.cases:
        paths = {g: ensure_run(spec_for(n, g, args.dx_ratio, tuple(args.set)), args.out, comm)
                 for g in GEOMETRY_OVERRIDES}  # fmt: skip
        if comm.rank:
            continue
        histories[n] = {g: load_history(p) for g, p in paths.items()}
        table[f"case{n}"] = droplet_agreement(histories[n]["axisymmetric"], histories[n]["3d"])
        print_row(n, histories[n], table[f"case{n}"])
        if args.reference is not None:
            write_reference(histories[n]["3d"], args.reference / f"case{n}")
    if comm.rank == 0 and args.figures is not None:
        args.figures.mkdir(parents=True, exist_ok=True)
        meta = {"dx_ratio": args.dx_ratio, "reference": "3d", "overrides": COMMON}
        if args.set:
            meta["ring_overrides"] = args.set
        (args.figures / "agreement.json").write_text(
            json.dumps({"settings": meta, "cases": table}, indent=2) + "\n"
        )
        plot(histories, args.figures / "agreement.png")


if __name__ == "__main__":
    main()
