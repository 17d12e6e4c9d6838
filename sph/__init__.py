"""Weakly-compressible SPH droplet (numba) and the penalty contact used for FE coupling.

Modules (one responsibility each, PySPH-like layering):

* :mod:`sph.kernel` - Wendland C2 kernel and gradient (3D),
* :mod:`sph.eos` - Tait equation of state,
* :mod:`sph.nnps` - cell-linked-list neighbour search,
* :mod:`sph.equations` - continuity + delta-SPH, momentum, viscosity,
* :mod:`sph.integrator` - kick-drift-kick velocity Verlet,
* :mod:`sph.droplet` - initial particle sets,
* :mod:`sph.contact` - particle / bilinear quad-surface penalty contact,
* :mod:`sph.parameters` - :class:`SPHParameters` and :class:`ContactLaw` (no numba),
* :mod:`sph.solver` - :class:`DropletSolver`,
* :mod:`sph.rigid` - impact on a rigid flat wall,
* :mod:`sph.impact` - closed-form anchors of a rigid-wall impact and the one moving average,
* :mod:`sph.coupling` - sub-cycling the droplet within a structural step.

See docs/sph.md.

Importing the package sets ``OMP_WAIT_POLICY=PASSIVE`` unless it is already set: with
numba's OpenMP threading layer and GNU libgomp's default spin-then-sleep barrier, every
parallel loop costs several milliseconds as soon as another process competes for the cores
(e.g. two MPI ranks on a 2-core machine), which made a step 100x slower than its arithmetic.
It only takes effect if libgomp has not been loaded yet (numba loads it at the first parallel
call).

The pool of numba threads is sized from the machine, not from the affinity mask that mpirun
gives a rank (``NUMBA_NUM_THREADS``, unless set or numba is already imported), and each process
then uses the cores it may run on (:mod:`sph.threads`).
The names below load their module on first use (PEP 562): importing ``sph`` or
:mod:`sph.parameters` loads no numba.
"""

import importlib as _importlib
import os as _os
import sys as _sys

_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
if "numba" not in _sys.modules:  # numba re-reads it at every compilation: never change it later
    _os.environ.setdefault("NUMBA_NUM_THREADS", str(_os.cpu_count() or 1))

#: public name -> the module that defines it
_EXPORTS = {
    "ContactLaw": "parameters",
    "ContactResult": "contact",
    "QuadBins": "contact",
    "build_quad_bins": "contact",
    "compute_contact": "contact",
    "flat_quad_grid": "contact",
    "quad_normals": "contact",
    "CouplingStep": "coupling",
    "SurfaceCoupling": "coupling",
    "ParticleSet": "droplet",
    "make_block": "droplet",
    "make_droplet": "droplet",
    "FORCE_WINDOW_S": "impact",
    "dns_peak_force_N": "impact",
    "dns_peak_time_s": "impact",
    "empirical_peak_force_N": "impact",
    "moving_average": "impact",
    "wagner_force_N": "impact",
    "RigidWallResult": "rigid",
    "run_rigid_wall": "rigid",
    "DropletSolver": "solver",
    "ExternalForce": "solver",
    "SPHParameters": "parameters",
    "default_threads": "threads",
    "use_all_cores": "threads",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'sph' has no attribute {name!r}") from None
    return getattr(_importlib.import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return sorted(_EXPORTS)
