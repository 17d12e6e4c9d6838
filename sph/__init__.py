"""Weakly-compressible SPH droplet (numba) and the penalty contact used for FE coupling.

Modules (one responsibility each, PySPH-like layering):

* :mod:`sph.kernel` - Wendland C2 kernel and gradient (3D),
* :mod:`sph.eos` - Tait equation of state,
* :mod:`sph.nnps` - cell-linked-list neighbour search,
* :mod:`sph.equations` - continuity + delta-SPH, momentum, viscosity,
* :mod:`sph.integrator` - kick-drift-kick velocity Verlet,
* :mod:`sph.droplet` - initial particle sets,
* :mod:`sph.contact` - particle / bilinear quad-surface penalty contact,
* :mod:`sph.solver` - :class:`DropletSolver` and :class:`SPHParameters`,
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
"""

import os as _os
import sys as _sys

_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
if "numba" not in _sys.modules:  # numba re-reads it at every compilation: never change it later
    _os.environ.setdefault("NUMBA_NUM_THREADS", str(_os.cpu_count() or 1))

from .contact import (
    ContactLaw,
    ContactResult,
    QuadBins,
    build_quad_bins,
    compute_contact,
    flat_quad_grid,
    quad_normals,
)
from .coupling import CouplingStep, SurfaceCoupling
from .droplet import ParticleSet, make_block, make_droplet
from .impact import (
    dns_peak_force_N,
    dns_peak_time_s,
    empirical_peak_force_N,
    moving_average,
    wagner_force_N,
)
from .rigid import RigidWallResult, run_rigid_wall
from .solver import DropletSolver, ExternalForce, SPHParameters
from .threads import default_threads, use_all_cores

default_threads()

__all__ = [
    "ContactLaw",
    "ContactResult",
    "QuadBins",
    "build_quad_bins",
    "compute_contact",
    "flat_quad_grid",
    "quad_normals",
    "CouplingStep",
    "SurfaceCoupling",
    "ParticleSet",
    "make_block",
    "make_droplet",
    "dns_peak_force_N",
    "dns_peak_time_s",
    "empirical_peak_force_N",
    "moving_average",
    "wagner_force_N",
    "RigidWallResult",
    "run_rigid_wall",
    "DropletSolver",
    "ExternalForce",
    "SPHParameters",
    "default_threads",
    "use_all_cores",
]
