"""The substrate: its mesh geometries, the explicit elastodynamics solver and what it is made of.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``material``            isotropic linear elasticity and its wave speeds
``solver``              the 3D block: central-difference elastodynamics, lumped mass, dashpots
``axisymmetric``        the same physics in (r, z) on the cylinder of the block"s section
``geometries``          ``[substrate] geometry`` -> its solver class (:data:`SOLVERS`)
``operator``            the internal-force operator u -> K u, assembled or structured
``face``                the impact face z = 0: its nodes, quadrilaterals and nodal forces
``points``              which rank owns a point (probes, the section)
``section``             fields on the y-z symmetry plane
======================= ==================================================================
"""

from ancm_fenicsx.substrate.axisymmetric import (
    AxisymmetricFace,
    AxisymmetricOperator,
    AxisymmetricSolver,
    axisymmetric_elasticity_form,
    axisymmetric_strain,
    cylinder_radius_m,
    mean_dilatation,
)
from ancm_fenicsx.substrate.face import (
    FaceQuadrature,
    ImpactFace,
    NodalForce,
    face_gauss_rule,
    owned_face_nodes,
)
from ancm_fenicsx.substrate.geometries import SOLVERS
from ancm_fenicsx.substrate.material import ElasticMaterial
from ancm_fenicsx.substrate.operator import (
    OPERATORS,
    AssembledOperator,
    StiffnessOperator,
    StructuredOperator,
    centre_gradients,
    hexahedron_stiffness,
    make_operator,
)
from ancm_fenicsx.substrate.points import PointLocator
from ancm_fenicsx.substrate.section import SectionSampler, default_section_grid
from ancm_fenicsx.substrate.solver import (
    ExplicitSolver,
    ProbeSet,
    SolverOptions,
    StableStep,
    StepDiagnostics,
    SubstrateState,
    TimeStepError,
    probe_rings,
)

__all__ = [
    "AssembledOperator",
    "AxisymmetricFace",
    "AxisymmetricOperator",
    "AxisymmetricSolver",
    "ElasticMaterial",
    "ExplicitSolver",
    "FaceQuadrature",
    "ImpactFace",
    "NodalForce",
    "OPERATORS",
    "PointLocator",
    "ProbeSet",
    "SOLVERS",
    "SectionSampler",
    "SolverOptions",
    "StableStep",
    "StepDiagnostics",
    "StiffnessOperator",
    "StructuredOperator",
    "SubstrateState",
    "TimeStepError",
    "axisymmetric_elasticity_form",
    "axisymmetric_strain",
    "centre_gradients",
    "cylinder_radius_m",
    "default_section_grid",
    "face_gauss_rule",
    "hexahedron_stiffness",
    "make_operator",
    "mean_dilatation",
    "owned_face_nodes",
    "probe_rings",
]
