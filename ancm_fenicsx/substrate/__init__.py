"""The substrate: its mesh geometries, the explicit elastodynamics solver and what it is made of.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``material``            isotropic linear elasticity and its wave speeds
``solver``              the 3D block: central-difference elastodynamics, lumped mass, dashpots
``axisymmetric``        the same physics in (r, z) on the cylinder of the block's section
``geometries``          ``[substrate] geometry`` -> its solver class (:data:`SOLVERS`)
``operator``            the internal-force operator u -> K u, assembled or structured
``face``                the impact face z = 0: its nodes, quadrilaterals and nodal forces
``points``              which rank owns a point (probes, the section)
``section``             fields on the y-z symmetry plane
======================= ==================================================================
"""

from ancm_fenicsx.substrate import (
    axisymmetric,
    face,
    geometries,
    material,
    operator,
    points,
    section,
    solver,
)
from ancm_fenicsx.substrate.axisymmetric import *  # noqa: F403
from ancm_fenicsx.substrate.face import *  # noqa: F403
from ancm_fenicsx.substrate.geometries import *  # noqa: F403
from ancm_fenicsx.substrate.material import *  # noqa: F403
from ancm_fenicsx.substrate.operator import *  # noqa: F403
from ancm_fenicsx.substrate.points import *  # noqa: F403
from ancm_fenicsx.substrate.section import *  # noqa: F403
from ancm_fenicsx.substrate.solver import *  # noqa: F403

__all__ = [
    *axisymmetric.__all__,
    *face.__all__,
    *geometries.__all__,
    *material.__all__,
    *operator.__all__,
    *points.__all__,
    *section.__all__,
    *solver.__all__,
]
