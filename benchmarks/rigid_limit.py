"""The rigid limit, a validation of the whole ANCM-rw chain: on stiff substrates, ANCM driven by
the rigid-wall SPH droplet's pressure table must reproduce the coupled SPH droplet.

    mpirun -n 2 .venv/bin/python benchmarks/rigid_limit.py --out results/rigid-limit
    mpirun -n 2 .venv/bin/python benchmarks/rigid_limit.py --dx 62.5e-6 --t-end 0.8e-3 \
        --set sph.contact_damping_ratio=0 --out results/rigid-limit-R0_24-undamped
    mpirun -n 2 .venv/bin/python benchmarks/rigid_limit.py --E 2e5 --dx 62.5e-6 \
        --table cases/loads/rigid-wall-packed-R0_24.h5 --t-end 1.5e-3 \
        --set substrate.h_top_m=62.5e-6 --set substrate.h_bottom_m=100e-6 --set run.dt_s=0 \
        --set run.max_dt_s=5e-7 --set run.probe_azimuths=64 --set run.output_times_s=[] \
        --set sph.substepping=aligned --out results/rigid-limit-h62.5um

For each modulus (default 1 MPa and 200 kPa) it runs the coupled SPH droplet and ANCM-rw (both
at the SPH spacing ``--dx``; the rigid-wall table is made for that spacing first, into the
output folder, unless ``--table`` names one) and prints, against the coupled run: the error of
the 0.1 ms-averaged peak force and the L2 errors of the r = 0.5 and 1.0 mm displacement
histories, raw and after both are averaged over 0.1 ms; and plots both runs' histories at
r = 0, 0.5 and 1 mm (``histories_E<E>.png``). The acceptance bounds (issue: "the
rigid limit") are 5 % and 10 %. The third command is the check on face elements of half the
paper's size (docs/rigid_wall.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mpi4py import MPI

from ancm_fenicsx.cli import quiet_compiler_logs
from ancm_fenicsx.config import load_case, parse_override
from ancm_fenicsx.io.results import peak_force
from ancm_fenicsx.loads.rigid_wall import make_rigid_wall_table
from ancm_fenicsx.plots.style import pyplot, time_ms
from ancm_fenicsx.study.comparison import errors_against
from ancm_fenicsx.study.limit import probe_series
from ancm_fenicsx.study.sweep import plan, sweep

REPO = Path(__file__).resolve().parents[1]


def _averaged_peak(result) -> float:
    """The 0.1 ms-averaged peak of the applied force [N] (both loads carry the lattice
    droplet's layer spikes)."""
    h = result.history
    return peak_force(h["time"], h["force/applied"], smoothed=True)[0]


def fig_histories(rw, sph, path: Path) -> None:
    """Both runs' u_z histories at r = 0, 0.5 and 1 mm against the time since contact."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for ax, radius in zip(axes, (0.0, 0.5e-3, 1.0e-3), strict=True):
        for r, label in ((sph, "coupled SPH"), (rw, "ANCM-RW")):
            ax.plot(time_ms(r.history), probe_series(r.history, radius) * 1e6, lw=0.9, label=label)
        ax.set_ylabel(f"$u_z$, r = {radius * 1e3:g} mm [um]")
    axes[0].set_title(f"E = {rw.youngs_modulus_Pa:,.0f} Pa (z into the substrate)")
    axes[0].legend()
    axes[-1].set_xlabel("time since first contact [ms]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/rigid-limit")
    parser.add_argument("--case", default=str(REPO / "cases/case1.toml"))
    parser.add_argument("--E", type=float, nargs="+", default=[1e6, 2e5], metavar="PA")
    parser.add_argument("--dx", type=float, default=125e-6, help="SPH spacing [m] (R0/12)")
    parser.add_argument("--t-end", type=float, default=3e-3, metavar="S")
    parser.add_argument(
        "--table", default=None, help="a rigid-wall table to use instead of making one [HDF5]"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a case parameter of the table and of every run (repeatable), e.g. "
        "--set sph.contact_damping_ratio=0 or --set sph.distribution=packed",
    )
    args = parser.parse_args(argv)
    quiet_compiler_logs()
    comm = MPI.COMM_WORLD
    out = Path(args.out).resolve()
    table = Path(args.table).resolve() if args.table else out / f"rigid-wall-dx{args.dx:g}.h5"
    base = {"sph.dx_m": args.dx, "run.end_time_s": args.t_end}
    for text in args.set:
        section, key, value = parse_override(text)
        base[f"{section}.{key}"] = value
    if comm.rank == 0 and not table.is_file() and not args.table:
        make_rigid_wall_table(load_case(args.case, base), table)
    comm.Barrier()
    overrides = {**base, "load.rigid_wall_table": str(table), "ancm-rw@run.quarter": True}
    specs = plan(args.case, E=args.E, models=["ancm-rw", "sph"], overrides=overrides)
    results = sweep(specs, out=out, comm=comm)
    rows = []
    if comm.rank == 0:
        by = {}
        for r in results:
            by.setdefault(r.youngs_modulus_Pa, {})[r.model] = r
        for E, pair in sorted(by.items(), reverse=True):
            rw, sph = pair["ancm-rw"], pair["sph"]
            e05, e10 = errors_against(rw, sph, 0.5e-3), errors_against(rw, sph, 1.0e-3)
            fig_histories(rw, sph, out / f"histories_E{E:g}.png")
            f_sph, f_rw = (_averaged_peak(r) for r in (sph, rw))
            rows.append(
                {
                    "E_Pa": E,
                    "peak_force_sph_N": f_sph,
                    "peak_force_ancm_rw_N": f_rw,
                    "peak_force_error": (f_rw - f_sph) / f_sph,
                    "l2_error_r0.5mm": e05["l2_error_r1"],
                    "l2_error_r1.0mm": e10["l2_error_r1"],
                    "l2_error_averaged_r0.5mm": e05["l2_error_r1_averaged"],
                    "l2_error_averaged_r1.0mm": e10["l2_error_r1_averaged"],
                }
            )
            print(
                f"E = {E:9,.0f} Pa: peak F SPH {rows[-1]['peak_force_sph_N']:.5f} N, ANCM-rw "
                f"{rows[-1]['peak_force_ancm_rw_N']:.5f} N ({rows[-1]['peak_force_error']:+.1%}); "
                f"L2 r = 0.5 mm {e05['l2_error_r1']:.1%}, r = 1.0 mm {e10['l2_error_r1']:.1%}; "
                f"0.1 ms-averaged {e05['l2_error_r1_averaged']:.1%}, "
                f"{e10['l2_error_r1_averaged']:.1%}"
            )
        (out / "rigid_limit.json").write_text(json.dumps(rows, indent=2) + "\n")
    comm.Barrier()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
