"""ancm-fenicsx: droplet impact on elastic substrates - ANCM on FEniCSx and an SPH benchmark.

Sign convention (stated once, used everywhere): the z axis points into the substrate (the
paper's impact direction), the impact face is z = 0, and a positive vertical displacement u_z is
a depression of the surface. All quantities are in SI units.

    from ancm_fenicsx import load_case, run
    summary = run(load_case("cases/case1.toml"), "ancm", "results/case1-ancm")

The heavy modules (dolfinx) load on first use of :func:`run` or :data:`MODELS`.
"""

import os as _os
import sys as _sys

# numba would size its thread pool from mpirun's one-core binding; see sph.threads
if "numba" not in _sys.modules:  # numba re-reads it at every compilation: never change it later
    _os.environ.setdefault("NUMBA_NUM_THREADS", str(_os.cpu_count() or 1))

__version__ = "0.1.0"

__all__ = ["MODELS", "__version__", "load_case", "run"]


def __getattr__(name: str):
    if name == "run":
        from ancm_fenicsx.runner import run

        return run
    if name == "MODELS":
        from ancm_fenicsx.models.registry import MODELS

        return MODELS
    if name == "load_case":
        from ancm_fenicsx.config import load_case

        return load_case
    raise AttributeError(f"module 'ancm_fenicsx' has no attribute {name!r}")
