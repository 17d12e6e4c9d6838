"""Writes ``pinned_histories.h5``: short runs of every model, recorded with the code of commit
64addc3 (before the one-runner refactor), which ``tests/test_pinned.py`` compares every later
version against. Kept to document how the file was made; run it only with that commit's code:

    git worktree add /tmp/before 64addc3
    PYTHONPATH=/tmp/before .venv/bin/python tests/data/make_pinned.py OUT.h5          # serial
    PYTHONPATH=/tmp/before mpirun -n 2 .venv/bin/python tests/data/make_pinned.py OUT.h5

Each run writes the group ``MODEL/npN`` (N ranks) of OUT.h5 with its history series.
"""

import sys
import tempfile
from pathlib import Path

import h5py
from mpi4py import MPI

from ancm_fenicsx.config import load_case

REPO = Path(__file__).resolve().parents[2]
# the runs of tests/test_pinned.py: a small block, a coarse face, 1e-4 s (ANCM) or 2e-4 s (SPH)
PINNED = {
    "ancm": [
        "substrate.length_m=6e-3",
        "substrate.width_m=6e-3",
        "substrate.height_m=1.5e-3",
        "substrate.h_top_m=375e-6",
        "substrate.h_bottom_m=375e-6",
        "run.output_times_s=[2e-5]",
        "run.end_time_s=1e-4",
    ],
    "sph": [
        "sph.dx_m=1.875e-4",
        "sph.distribution=lattice",  # recorded with the lattice, the default of its day
        "sph.substepping=aligned",  # and with the sub-steps ending on the FE step, as then
        "substrate.length_m=8e-3",
        "substrate.width_m=8e-3",
        "substrate.height_m=3e-3",
        "substrate.h_top_m=250e-6",
        "substrate.h_bottom_m=300e-6",
        "run.output_times_s=[1e-4]",
        "run.end_time_s=2e-4",
    ],
}
PINNED["ancm-ga"] = PINNED["ancm"]
SERIES = (
    "time",
    "force/applied",
    "force/surface",
    "probes/uz",
    "energy/kinetic",
    "energy/strain",
    "energy/external_work",
    "energy/boundary_absorbed",
    "energy/viscous",
)
EXTRA = {"ancm": (), "ancm-ga": ("load/impulse",), "sph": ("droplet/momentum_z",)}


def main(path: str) -> None:
    from ancm_fenicsx.ancm import run_ancm

    from ancm_fenicsx.models.geometry_aware import run_ancm_ga
    from ancm_fenicsx.models.sph_droplet import run_sph

    comm = MPI.COMM_WORLD
    runners = {"ancm": run_ancm, "ancm-ga": run_ancm_ga, "sph": run_sph}
    tmp = Path(comm.bcast(tempfile.mkdtemp() if comm.rank == 0 else None, root=0))
    for model, overrides in PINNED.items():
        case = load_case(REPO / "cases/case1.toml", overrides)
        runners[model](case, tmp / model, comm, verbose=False)
        if comm.rank == 0:
            with h5py.File(tmp / model / "history.h5", "r") as f, h5py.File(path, "a") as g:
                grp = g.require_group(f"{model}/np{comm.size}")
                for name in SERIES + EXTRA[model]:
                    grp[name] = f[name][()]
                grp.attrs["overrides"] = overrides
                grp.attrs["dolfinx_version"] = f.attrs["dolfinx_version"]
                grp.attrs["code"] = "64addc3 (before the one-runner refactor)"


if __name__ == "__main__":
    main(sys.argv[1])
