"""Sub-cycling the axisymmetric droplet against a moving line of segments in ``(r, z)``.

:class:`SegmentCoupling` is :class:`sph.coupling.FaceCoupling` (the sub-steps, their
``"aligned"`` and ``"straddling"`` rules, the trapezoidal impulses, the checkpoints) with the
ring / segment contact :func:`sph.axisymmetric.contact.compute_segment_contact`. The face is
given as the 3D coupling's node arrays, here ``(r, 0, z)`` (n_nodes, 3), with ``r``
increasing from the axis; its nodal impulses are ``(r, 0, z)`` components of whole rings, so
the impulse along ``z`` summed over the nodes is the full body's, equal and opposite to the
droplet's axial momentum change to round-off.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ..contact import ContactResult
from ..coupling import FaceCoupling
from ..parameters import ContactLaw
from .contact import compute_segment_contact
from .solver import AxisymmetricDropletSolver

__all__ = ["SegmentCoupling"]


class SegmentCoupling(FaceCoupling):
    """:class:`sph.coupling.FaceCoupling` of the axisymmetric droplet and a line of segments.

    Attributes:
        solver: The axisymmetric droplet.
        law: Contact law of the reference particle (default ``solver.contact_law``).
        substepping: ``"aligned"`` or ``"straddling"``.
    """

    solver: AxisymmetricDropletSolver

    def __init__(
        self,
        solver: AxisymmetricDropletSolver,
        law: ContactLaw | None = None,
        substepping: str = "aligned",
    ) -> None:
        """Create the coupling.

        Args:
            solver: The axisymmetric droplet (advanced in place).
            law: Contact law of a particle of ``solver.reference_mass_kg``; default
                ``solver.contact_law``.
            substepping: One of :data:`sph.coupling.SUBSTEPPING`.

        Raises:
            ValueError: For another ``substepping``.
        """
        super().__init__(solver, law, substepping)
        self._rz: npt.NDArray[np.float64] | None = None  # the face's (r, z) and (v_r, v_z)
        self._v_rz: npt.NDArray[np.float64] | None = None

    def _contact(
        self,
        X: npt.NDArray[np.float64],
        V: npt.NDArray[np.float64],
        prepared: Any,
        out: ContactResult,
    ) -> ContactResult:
        """Ring / segment contact with the nodes ``X = (r, 0, z)`` moving at ``V``, filled
        into ``out`` (the ``(r, z)`` columns copied into buffers of the face's size)."""
        s = self.solver
        if self._rz is None or self._rz.shape[0] != X.shape[0]:
            self._rz, self._v_rz = np.empty((X.shape[0], 2)), np.empty((X.shape[0], 2))
        for k, d in ((0, 0), (1, 2)):  # column by column: a strided copy needs no buffer
            self._rz[:, k] = X[:, d]
            self._v_rz[:, k] = V[:, d]
        return compute_segment_contact(
            s.x_m, s.v_m_s, s.mass_kg, self._rz, self._v_rz, self.law, s.reference_mass_kg, out
        )
