"""Plain ANCM's loading: a pressure p(r, t) on the undeformed impact face (the paper's VDLOAD)."""

from __future__ import annotations

import numpy as np

from ancm_fenicsx.models.base import BaseLoading, LoadingContext
from ancm_fenicsx.substrate.face import FaceQuadrature, NodalForce
from ancm_fenicsx.substrate.solver import SubstrateState

__all__ = ["FaceLoad"]


class FaceLoad(BaseLoading):
    """Plain ANCM: a pressure p(r, t) on the undeformed impact face, pushing along +z.

    The paper's VDLOAD: each face point is loaded by the pressure at its reference radius
    r = sqrt(x^2 + y^2) whatever the surface's deformation, integrated with the case's
    ``[load] quadrature_degree`` (:class:`~ancm_fenicsx.substrate.face.FaceQuadrature`).

    Args:
        ctx: the loading context; the pressure applied is ``ctx.pressure``.
    """

    def __init__(self, ctx: LoadingContext):
        self.pressure = ctx.pressure
        self.quadrature = FaceQuadrature(ctx.face, ctx.case.load.quadrature_degree)
        self.force = NodalForce(ctx.face.V)

    def nodal_force(self, state: SubstrateState) -> np.ndarray:
        self.force.zero()
        self.quadrature.add_forces(self.pressure, state.t_s, self.force.local)
        return self.force.assemble()
