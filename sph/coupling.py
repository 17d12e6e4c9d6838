r"""Sub-cycling the SPH droplet inside one step of a (slower) structural solver.

The FE substrate takes steps of ``Dt`` (e.g. 10 us) much longer than the SPH step (~0.5 us).
:class:`SurfaceCoupling` advances the droplet over one ``Dt`` in SPH sub-steps against the
face moving linearly from ``X0`` to ``X1`` (node velocity ``(X1 - X0) / Dt`` unless given), and
returns the impulse the face received, with the same trapezoidal weights as the
kick-drift-kick integrator applies to the particles:

.. math:: \mathbf{J}_a = \sum_k \tfrac{\Delta t_k}{2}
          (\mathbf{f}_a^{k-1} + \mathbf{f}_a^{k}),

where ``f^{k-1}`` of the first sub-step is the last force of the previous call. The droplet's
momentum change over the call then equals ``-sum_a J_a`` (plus gravity) to round-off, so
handing ``J / Dt`` to the FE side as the nodal load conserves momentum across the coupling.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .contact import ContactLaw, ContactResult, QuadBins, build_quad_bins, compute_contact
from .solver import DropletSolver

__all__ = ["CouplingStep", "SurfaceCoupling"]


@dataclass
class CouplingStep:
    """Result of :meth:`SurfaceCoupling.advance`.

    Attributes:
        nodal_impulse_N_s: Impulse received by each face node over the call (N s),
            shape (n_nodes, 3).
        mean_nodal_force_N: ``nodal_impulse_N_s / Dt`` (N), the load to apply over the step.
        n_substeps: Number of SPH steps taken.
        max_penetration_m: Deepest penetration below the face seen during the call (m).
        last: The contact result at the end of the call.
    """

    nodal_impulse_N_s: npt.NDArray[np.float64]
    mean_nodal_force_N: npt.NDArray[np.float64]
    n_substeps: int
    max_penetration_m: float
    last: ContactResult


class SurfaceCoupling:
    """Advance a :class:`DropletSolver` against a moving quad face, step by step.

    Attributes:
        solver: The droplet.
        quads: Face connectivity (n_quads, 4), counter-clockwise seen from the droplet.
        law: Contact law (default ``solver.contact_law``).
    """

    def __init__(
        self,
        solver: DropletSolver,
        quads: npt.NDArray[np.int64],
        law: ContactLaw | None = None,
    ) -> None:
        """Create the coupling.

        Args:
            solver: The droplet solver (its state is advanced in place).
            quads: Face connectivity (n_quads, 4).
            law: Contact law; default ``solver.contact_law``.
        """
        self.solver = solver
        self.quads = np.ascontiguousarray(quads, dtype=np.int64)
        self.law = law if law is not None else solver.contact_law
        self._last_nodal: npt.NDArray[np.float64] | None = None

    def checkpoint_state(self) -> dict[str, npt.NDArray[np.float64]]:
        """The droplet's state and the last sub-step's nodal contact force."""
        state = {f"droplet/{k}": v for k, v in self.solver.checkpoint_state().items()}
        if self._last_nodal is not None:
            state["last_nodal_force_N"] = self._last_nodal.copy()
        return state

    def restore_state(self, saved: Mapping[str, npt.NDArray[Any]]) -> None:
        """Continue from a :meth:`checkpoint_state` of the same droplet and face."""
        mine = {k.removeprefix("droplet/"): v for k, v in saved.items() if k.startswith("droplet/")}
        self.solver.restore_state(mine)
        last = saved.get("last_nodal_force_N")
        self._last_nodal = None if last is None else np.array(last, dtype=np.float64)

    def _contact(
        self, X: npt.NDArray[np.float64], V: npt.NDArray[np.float64], bins: QuadBins | None = None
    ) -> ContactResult:
        s = self.solver
        return compute_contact(s.x_m, s.v_m_s, X, V, self.quads, self.law, bins)

    def _bins_for_step(self, X0: npt.NDArray[np.float64], X1: npt.NDArray[np.float64]) -> QuadBins:
        """Quad bins valid for the whole step: the boxes at ``X0``, dilated by the contact
        margin plus the largest nodal motion ``|X1 - X0|``, hold the boxes of every
        interpolated face, so the bins are built once per structural step, not per sub-step
        (the nearest quad of a particle is the same)."""
        d = X1 - X0
        motion = float(np.sqrt((d * d).sum(axis=1)).max()) if d.size else 0.0
        margin = max(self.law.distance_m, self.law.search_depth_m)
        return build_quad_bins(X0, self.quads, margin + motion)

    def advance(
        self,
        dt_s: float,
        surface_x0_m: npt.NDArray[np.float64],
        surface_x1_m: npt.NDArray[np.float64],
        surface_v_m_s: npt.NDArray[np.float64] | None = None,
    ) -> CouplingStep:
        """Advance the droplet by ``dt_s`` while the face moves from ``X0`` to ``X1``.

        Args:
            dt_s: Structural step ``Dt`` (s).
            surface_x0_m: Face node positions at the start (m), shape (n_nodes, 3).
            surface_x1_m: Face node positions at the end (m), shape (n_nodes, 3).
            surface_v_m_s: Face node velocities (m/s); default ``(X1 - X0) / Dt``.

        Returns:
            The :class:`CouplingStep`.
        """
        s = self.solver
        X0 = np.ascontiguousarray(surface_x0_m, dtype=np.float64)
        X1 = np.ascontiguousarray(surface_x1_m, dtype=np.float64)
        V = (X1 - X0) / dt_s if surface_v_m_s is None else np.asarray(surface_v_m_s, float)
        t0 = s.time_s
        t1 = t0 + dt_s
        bins = self._bins_for_step(X0, X1)
        if self._last_nodal is None:
            res = self._contact(X0, V, bins)
            s.compute_rates(res.particle_force_N)
            self._last_nodal = res.nodal_force_N
        impulse = np.zeros_like(X0)
        Xw = np.empty_like(X0)
        n_sub = 0
        pen = 0.0
        res = None
        while s.time_s < t1 - 1e-12 * dt_s:
            dt = min(s.compute_dt(), t1 - s.time_s)
            s.kick_drift(dt)
            w = min(max((s.time_s - t0) / dt_s, 0.0), 1.0)
            np.multiply(X0, 1.0 - w, out=Xw)
            Xw += w * X1
            res = self._contact(Xw, V, bins)
            s.compute_rates(res.particle_force_N)
            s.kick(dt)
            impulse += 0.5 * dt * (self._last_nodal + res.nodal_force_N)
            self._last_nodal = res.nodal_force_N
            pen = max(pen, res.max_penetration_m)
            n_sub += 1
        if res is None:
            res = self._contact(X1, V, bins)
        return CouplingStep(impulse, impulse / dt_s, n_sub, pen, res)
