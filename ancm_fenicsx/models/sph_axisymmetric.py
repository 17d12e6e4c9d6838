"""The axisymmetric SPH droplet coupled two-way to the axisymmetric substrate.

``--model sph`` on ``[substrate] geometry = "axisymmetric"``: the droplet is rings of
particles in (r, z) (:class:`sph.axisymmetric.AxisymmetricDropletSolver`), the face is the
section's line of nodes z = 0 from the axis (:class:`~ancm_fenicsx.substrate.axisymmetric.
AxisymmetricFace`), the contact acts between rings and the face's linear segments
(:class:`sph.axisymmetric.coupling.SegmentCoupling`). The exchange, the sub-cycling rules,
the checkpoints, the histories, the outputs and the summary are the 3D droplet's
(:class:`~ancm_fenicsx.models.sph_droplet.DropletCoupler`).

Equal and opposite as full-body resultants. A ring i in contact feels F_i = w_i f(delta_i,
v_n,i), the 3D particle's contact law weighted by the ring's volume in 3D particles (docs/
sph_axisymmetric.md); the segment's two nodes receive -F_i (1 - s_i) and -F_i s_i: the
consistent nodal loads of a line load on the ring of radius r_i, the same whole-ring
(2 pi r) weighting as the face quadrature of a pressure on the section
(:meth:`~ancm_fenicsx.substrate.axisymmetric.AxisymmetricFace.quadrature_rule`), so a nodal
force on the section is the force on its whole ring and the substrate's ``force/applied`` is
the full body's resultant. The droplet's axial momentum change and the impulse given to the
face are then equal and opposite every FE step to round-off (``droplet/momentum_balance``).
"""

from __future__ import annotations

import numpy as np

from ancm_fenicsx.models.base import LoadingContext
from ancm_fenicsx.models.sph_droplet import DropletCoupler, _case_droplet

__all__ = ["AxisymmetricSPHCoupler", "face_fold"]


class AxisymmetricSPHCoupler(DropletCoupler):
    """The ring droplet on the (r, z) section's impact line (module docstring).

    ``droplet.h5`` stores positions and velocities as (r, z, 0) and (v_r, v_z, 0): the plane
    of the section's own outputs (``fields.xdmf``: mesh coordinates x = r, y = z), so that
    ParaView shows the droplet on the substrate's section.
    """

    geometry = "axisymmetric"
    components = "r z 0"

    def _droplet_on_face(self, ctx: LoadingContext, xy: np.ndarray) -> str:
        from sph.axisymmetric import AxisymmetricDropletSolver, SegmentCoupling

        self.ids, self.X_ref = _face_line(xy)
        self._inv_dr = 1.0 / np.diff(self.X_ref[:, 0])
        self._stretch = np.empty_like(self._inv_dr)
        self.droplet = _case_droplet(ctx, AxisymmetricDropletSolver)
        self.coupling = SegmentCoupling(self.droplet, substepping=ctx.case.sph.substepping)
        return f"{self.X_ref.shape[0] - 1:,} face segments"

    def _written(self, values: np.ndarray) -> np.ndarray:
        """(r, 0, z) rows as (r, z, 0)."""
        return np.ascontiguousarray(values[:, [0, 2, 1]])

    def _face_fold(self) -> str:
        """The first crossed pair of the face line's nodes (:func:`face_fold`), or ""."""
        return face_fold(self.X0[:, 0], self.X_ref[:, 0])

    def _face_stretch(self) -> tuple[float, float]:
        """The smallest radial stretch of the face line's segments, and its inner node's
        reference radius [m]."""
        np.subtract(self.X0[1:, 0], self.X0[:-1, 0], out=self._stretch)
        self._stretch *= self._inv_dr
        k = int(self._stretch.argmin())
        return float(self._stretch[k]), float(self.X_ref[k, 0])


def face_fold(r_m: np.ndarray, r_ref_m: np.ndarray) -> str:
    """Where the face line has folded most: its nodes, in the order of their reference radii
    ``r_ref_m``, at the current radii ``r_m`` (m); "" if every node is still beyond the last.

    Returns:
        The neighbours most crossed, e.g. "the nodes of r = 0.0625 and 0.125 mm
        now at r = 0.229 and 0.218 mm", or "".
    """
    gaps = np.diff(r_m)
    k = int(np.argmin(gaps)) if gaps.size else 0
    if gaps.size == 0 or gaps[k] > 0.0:
        return ""
    return (
        f"the nodes of r = {r_ref_m[k] * 1e3:.4g} and {r_ref_m[k + 1] * 1e3:.4g} mm now at "
        f"r = {r_m[k] * 1e3:.4g} and {r_m[k + 1] * 1e3:.4g} mm"
    )


def _face_line(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The gathered face nodes ``(r, 0)`` as a line from the axis.

    Returns:
        The canonical id of each gathered row (its rank in r) and the line's reference
        points (r, 0, 0) (n, 3), r increasing from 0.
    """
    r = xy[:, 0]
    order = np.argsort(r, kind="stable")
    ids = np.empty(r.size, dtype=np.int64)
    ids[order] = np.arange(r.size)
    r_sorted = r[order]
    if r.size < 2 or np.any(np.diff(r_sorted) <= 0.0) or r_sorted[0] > 1e-9 * r_sorted[-1]:
        raise RuntimeError("the impact face is not a line of distinct nodes from the axis")
    X_ref = np.column_stack([r_sorted, np.zeros(r.size), np.zeros(r.size)])
    return ids, X_ref
