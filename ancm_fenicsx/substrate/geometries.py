"""The substrate geometries a case can ask for (``[substrate] geometry``), one solver class each.

A solver class offers ``build_mesh(case, comm) -> (mesh, facet_tags, info)`` and
``from_case(mesh, facet_tags, case)``; :func:`ancm_fenicsx.runner.build_solver` reads this
registry, so a new geometry is one class and one entry here (and its name in
:data:`ancm_fenicsx.config.GEOMETRIES`).
"""

from __future__ import annotations

from ancm_fenicsx.config import GEOMETRIES
from ancm_fenicsx.substrate.axisymmetric import AxisymmetricSolver
from ancm_fenicsx.substrate.solver import ExplicitSolver

__all__ = ["SOLVERS"]

#: ``[substrate] geometry`` -> its solver class
SOLVERS: dict[str, type[ExplicitSolver]] = {
    "3d": ExplicitSolver,
    "axisymmetric": AxisymmetricSolver,
}

assert tuple(SOLVERS) == GEOMETRIES, "config.GEOMETRIES and SOLVERS name the same geometries"
