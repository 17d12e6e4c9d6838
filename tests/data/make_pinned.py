"""Writes the pinned histories of ``pinned_histories.h5``, which ``tests/e2e/test_pinned.py``
compares every later version of the code against.

Run from the repository's root, once in serial and once on 2 ranks (each run adds the groups
``LABEL/npN`` of the labels it is given, N ranks, and refuses to overwrite one)::

    PYTHONPATH=. .venv/bin/python tests/data/make_pinned.py \
        tests/data/pinned_histories.h5 sph-packed
    PYTHONPATH=. mpirun -n 2 .venv/bin/python tests/data/make_pinned.py \\
        tests/data/pinned_histories.h5 sph-packed

The groups ``ancm``, ``ancm-ga`` and ``sph`` (the lattice droplet with aligned sub-steps) were
recorded with the code of commit 64addc3, before the one-runner refactor; ``sph-packed`` (the
production droplet: packed, straddling sub-steps) with the code of the layout refactor
(700ae63). Each group's attributes say which code made it.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
from mpi4py import MPI

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

#: the FE block of the ANCM runs: a small block, a coarse face, 1e-4 s
_ANCM = [
    "substrate.length_m=6e-3",
    "substrate.width_m=6e-3",
    "substrate.height_m=1.5e-3",
    "substrate.h_top_m=375e-6",
    "substrate.h_bottom_m=375e-6",
    "run.output_times_s=[2e-5]",
    "run.end_time_s=1e-4",
]
#: the coupled droplet's block: R0/8, a 3 mm deep substrate, 2e-4 s (the first contact)
_SPH = [
    "sph.dx_m=1.875e-4",
    "substrate.length_m=8e-3",
    "substrate.width_m=8e-3",
    "substrate.height_m=3e-3",
    "substrate.h_top_m=250e-6",
    "substrate.h_bottom_m=300e-6",
    "run.output_times_s=[1e-4]",
    "run.end_time_s=2e-4",
]
#: label -> case-1 overrides of the pinned run
PINNED = {
    "ancm": _ANCM,
    "ancm-ga": _ANCM,
    # recorded with the lattice and the sub-steps ending on the FE step, the defaults of 64addc3
    "sph": [*_SPH[:1], "sph.distribution=lattice", "sph.substepping=aligned", *_SPH[1:]],
    # the production path: the packed droplet and straddling sub-steps (the case files' own)
    "sph-packed": [*_SPH[:1], "sph.distribution=packed", "sph.substepping=straddling", *_SPH[1:]],
}
#: label -> the model it runs
MODEL_OF = {"sph-packed": "sph"}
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
EXTRA = {
    "ancm": (),
    "ancm-ga": ("load/impulse",),
    "sph": ("droplet/momentum_z",),
    "sph-packed": ("droplet/momentum_z",),
}


def model_of(label: str) -> str:
    """The model a pinned label runs."""
    return MODEL_OF.get(label, label)


def _code() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(REPO), "describe", "--always", "--dirty"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(path: str, labels: list[str]) -> None:
    """Run each label's case on ``MPI.COMM_WORLD`` and add its ``LABEL/npN`` group to ``path``."""
    from ancm_fenicsx.config import load_case
    from ancm_fenicsx.runner import run

    comm = MPI.COMM_WORLD
    unknown = sorted(set(labels) - set(PINNED))
    if unknown:
        raise SystemExit(f"unknown labels {unknown}; known: {sorted(PINNED)}")
    tmp = Path(comm.bcast(tempfile.mkdtemp() if comm.rank == 0 else None, root=0))
    for label in labels:
        group = f"{label}/np{comm.size}"
        exists = None
        if comm.rank == 0 and Path(path).exists():
            with h5py.File(path, "r") as f:
                exists = group in f
        if comm.bcast(exists, root=0):
            raise SystemExit(f"{path} already holds {group}: delete it first to re-record it")
        case = load_case(REPO / "cases/case1.toml", PINNED[label])
        run(case, model_of(label), tmp / label, comm, verbose=False)
        if comm.rank == 0:
            with h5py.File(tmp / label / "history.h5", "r") as f, h5py.File(path, "a") as g:
                grp = g.require_group(group)
                for name in SERIES + EXTRA[label]:
                    grp[name] = f[name][()]
                grp.attrs["overrides"] = PINNED[label]
                grp.attrs["dolfinx_version"] = f.attrs["dolfinx_version"]
                grp.attrs["code"] = _code()
            print(f"wrote {group}")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2:])
