r"""Sub-cycling the SPH droplet inside one step of a (slower) structural solver.

The FE substrate takes steps of ``Dt`` (e.g. 1 us) longer than the SPH step (~0.45 us).
:class:`FaceCoupling` advances the droplet over one ``Dt`` in SPH sub-steps against the
face moving linearly from ``X0`` to ``X1`` (node velocity ``(X1 - X0) / Dt`` unless given), and
returns the impulse the face received over ``[t0, t0 + Dt]``; the face's contact is its
subclass's: :class:`SurfaceCoupling` for a face of quads (the 3D substrate, the rigid wall),
:class:`sph.axisymmetric.coupling.SegmentCoupling` for a line of segments in ``(r, z)``.
Each sub-step ``k`` of length ``dt_k`` gives the face the trapezoidal impulse of the
kick-drift-kick integrator,

.. math:: \mathbf{J}_a^k = \tfrac{\Delta t_k}{2} (\mathbf{f}_a^{k-1} + \mathbf{f}_a^{k}),

where ``f^{k-1}`` of the first sub-step is the last force of the previous call. Two rules
(``substepping``) place the sub-steps:

* ``"aligned"``: the last sub-step of a call is shortened to end on ``t0 + Dt``. With the
  droplet's step just under half the FE step (case 1: 0.46 against 0.996 us) that is three
  sub-steps a call, the last a short one.
* ``"straddling"``: every sub-step has the droplet's own stable length (at most ``Dt``), so the
  last one of a call may end after ``t0 + Dt``; the face is extrapolated along its velocity
  over that part, and the sub-step's impulse is split at ``t0 + Dt`` by integrating the
  linear force history ``f(t)`` of the sub-step (the trapezoid's own interpolant) over each
  side: the part after ``t0 + Dt`` is delivered by the next call. About ``Dt / dt`` sub-steps
  a call instead of ``ceil(Dt / dt)``.

Either way the impulses handed to the FE side, plus the part of the last sub-step still to be
delivered (:attr:`CouplingStep.pending_impulse_N_s`), equal the droplet's momentum change
(plus gravity) to round-off, so handing ``J / Dt`` to the FE side as the nodal load
conserves momentum across the coupling.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from .contact import ContactResult, QuadBinner, QuadBins, compute_contact
from .diagnostics import column_sums
from .parameters import ContactLaw
from .solver import DropletSolver

__all__ = ["SUBSTEPPING", "CouplingStep", "FaceCoupling", "SurfaceCoupling"]

#: the sub-step rules of :class:`SurfaceCoupling` (module docstring)
SUBSTEPPING = ("aligned", "straddling")


@dataclass
class CouplingStep:
    """Result of :meth:`FaceCoupling.advance`. Its arrays are the coupling's buffers, filled
    in place by every call: read (or copy) them before the next one.

    Attributes:
        nodal_impulse_N_s: Impulse received by each face node over the call (N s),
            shape (n_nodes, 3).
        mean_nodal_force_N: ``nodal_impulse_N_s / Dt`` (N), the load to apply over the step.
        n_substeps: Number of SPH steps taken.
        max_penetration_m: Deepest penetration below the face seen during the call (m).
        pending_impulse_N_s: The total (over the nodes) impulse of the last sub-step after
            ``t0 + Dt``, which the next call delivers (N s), shape (3,); zero when aligned.
    """

    nodal_impulse_N_s: npt.NDArray[np.float64]
    mean_nodal_force_N: npt.NDArray[np.float64]
    n_substeps: int
    max_penetration_m: float
    pending_impulse_N_s: npt.NDArray[np.float64]


class FaceCoupling:
    """Advance a :class:`DropletSolver` against a moving face, step by step: the sub-cycling
    and its impulses (module docstring), for any face. A subclass gives the face's contact
    (:meth:`_contact`) and what it can prepare once per structural step (:meth:`_prepare_step`):
    :class:`SurfaceCoupling` for quads, :class:`sph.axisymmetric.coupling.SegmentCoupling` for
    a line of segments in ``(r, z)``.

    Attributes:
        solver: The droplet.
        law: Contact law (default ``solver.contact_law``).
        substepping: ``"aligned"`` or ``"straddling"`` (module docstring).
    """

    def __init__(
        self, solver: DropletSolver, law: ContactLaw | None = None, substepping: str = "aligned"
    ) -> None:
        """Create the coupling.

        Args:
            solver: The droplet solver (its state is advanced in place).
            law: Contact law; default ``solver.contact_law``.
            substepping: One of :data:`SUBSTEPPING`.

        Raises:
            ValueError: For another ``substepping``.
        """
        if substepping not in SUBSTEPPING:
            raise ValueError(f"substepping must be one of {SUBSTEPPING}, not {substepping!r}")
        self.solver = solver
        self.law = law if law is not None else solver.contact_law
        self.substepping = substepping
        self._last_nodal: npt.NDArray[np.float64] | None = None
        # straddling: the last sub-step's start (time, nodal force) and the structural clock
        self._start_nodal: npt.NDArray[np.float64] | None = None
        self._start_time_s = 0.0
        self._clock_s: float | None = None
        self._work: _Workspace | None = None

    def _contact(
        self,
        X: npt.NDArray[np.float64],
        V: npt.NDArray[np.float64],
        prepared: Any,
        out: ContactResult,
    ) -> ContactResult:
        """The contact of the droplet's current state with the face at ``X`` (n_nodes, 3)
        moving at ``V``, filled into ``out``; ``prepared`` is what :meth:`_prepare_step`
        returned."""
        raise NotImplementedError

    def _workspace(self, n_nodes: int) -> _Workspace:
        """The call's buffers for a face of ``n_nodes`` (made on the first call)."""
        if self._work is None or self._work.n_nodes != n_nodes:
            self._work = _Workspace(self.solver.n_particles, n_nodes)
        return self._work

    def _free_result(self) -> ContactResult:
        """The contact buffer whose nodal forces are not the last sub-step's (those, and in
        straddling the start forces, the sub-step about to be taken no longer needs)."""
        a, b = self._work.results
        return b if a.nodal_force_N is self._last_nodal else a

    def _prepare_step(
        self, X0: npt.NDArray[np.float64], X1: npt.NDArray[np.float64], reach: float = 1.0
    ) -> Any:
        """What the face's contact can reuse over one structural step from ``X0`` to ``X1``
        (``reach = 2``: the face extrapolated by up to one more step); None by default."""
        return None

    def checkpoint_state(self) -> dict[str, npt.NDArray[np.float64]]:
        """The droplet's state, the last sub-step's nodal contact force and, straddling, the
        last sub-step's start and the structural clock."""
        state = {f"droplet/{k}": v for k, v in self.solver.checkpoint_state().items()}
        if self._last_nodal is not None:
            state["last_nodal_force_N"] = self._last_nodal.copy()
        if self._start_nodal is not None and self._clock_s is not None:
            state["substep_start_force_N"] = self._start_nodal.copy()
            state["substep_start_time_s"] = np.array([self._start_time_s])
            state["clock_s"] = np.array([self._clock_s])
        return state

    def restore_state(self, saved: Mapping[str, npt.NDArray[Any]]) -> None:
        """Continue from a :meth:`checkpoint_state` of the same droplet and face."""
        mine = {k.removeprefix("droplet/"): v for k, v in saved.items() if k.startswith("droplet/")}
        self.solver.restore_state(mine)
        last = saved.get("last_nodal_force_N")
        self._last_nodal = None if last is None else np.array(last, dtype=np.float64)
        start = saved.get("substep_start_force_N")
        self._start_nodal = None if start is None else np.array(start, dtype=np.float64)
        if start is not None:
            self._start_time_s = float(saved["substep_start_time_s"][0])
            self._clock_s = float(saved["clock_s"][0])
        else:
            self._clock_s = None

    def _part_weights(self, a_s: float, b_s: float, end_s: float) -> tuple[float, float]:
        """The weights of the last sub-step's start and end forces (``_start_nodal`` at
        ``_start_time_s``, ``_last_nodal`` at ``end_s``) in the integral of its linear force
        over ``[a_s, b_s]``."""
        mid = 0.5 * (a_s + b_s - 2.0 * self._start_time_s) / (end_s - self._start_time_s)
        return (b_s - a_s) * (1.0 - mid), (b_s - a_s) * mid

    def _add_part(
        self, impulse: npt.NDArray[np.float64], a_s: float, b_s: float, end_s: float
    ) -> None:
        """Add the last sub-step's impulse over ``[a_s, b_s]`` (:meth:`_part_weights`)."""
        if b_s <= a_s:
            return
        w_start, w_end = self._part_weights(a_s, b_s, end_s)
        tmp = self._work.scratch
        impulse += np.multiply(w_start, self._start_nodal, out=tmp)
        impulse += np.multiply(w_end, self._last_nodal, out=tmp)

    def _pending(self, t1: float) -> npt.NDArray[np.float64]:
        """The node-summed impulse of the last sub-step after ``t1`` (straddling), in the
        workspace's 3-vector."""
        s, out = self.solver, self._work.pending
        out[:] = 0.0
        if self._start_nodal is None or s.time_s <= t1:
            return out
        w_start, w_end = self._part_weights(t1, s.time_s, s.time_s)
        sums = self._work.node_sums
        column_sums(self._start_nodal, sums[0])
        column_sums(self._last_nodal, sums[1])
        out += np.multiply(w_start, sums[0], out=sums[0])
        out += np.multiply(w_end, sums[1], out=sums[1])
        return out

    def advance(
        self,
        dt_s: float,
        surface_x0_m: npt.NDArray[np.float64],
        surface_x1_m: npt.NDArray[np.float64],
        surface_v_m_s: npt.NDArray[np.float64] | None = None,
    ) -> CouplingStep:
        """Advance the droplet over the structural step ``[t0, t0 + dt_s]`` while the face
        moves from ``X0`` to ``X1`` (``t0``: the end of the previous call, else the droplet's
        time).

        Args:
            dt_s: Structural step ``Dt`` (s).
            surface_x0_m: Face node positions at the start (m), shape (n_nodes, 3).
            surface_x1_m: Face node positions at the end (m), shape (n_nodes, 3).
            surface_v_m_s: Face node velocities (m/s); default ``(X1 - X0) / Dt``.

        Returns:
            The :class:`CouplingStep`.
        """
        s = self.solver
        straddle = self.substepping == "straddling"
        X0 = np.ascontiguousarray(surface_x0_m, dtype=np.float64)
        X1 = np.ascontiguousarray(surface_x1_m, dtype=np.float64)
        work = self._workspace(X0.shape[0])
        if surface_v_m_s is None:
            V = np.divide(np.subtract(X1, X0, out=work.velocity), dt_s, out=work.velocity)
        else:
            V = np.asarray(surface_v_m_s, float)
        t0 = s.time_s if self._clock_s is None else self._clock_s
        t1 = t0 + dt_s
        bins = self._prepare_step(X0, X1, 2.0 if straddle else 1.0)
        if self._last_nodal is None:
            res = self._contact(X0, V, bins, self._free_result())
            s.compute_rates(res.particle_force_N)
            self._last_nodal = res.nodal_force_N
        impulse, Xw, tmp = work.impulse, work.face, work.scratch
        impulse[:] = 0.0
        if straddle and self._start_nodal is not None:  # the last sub-step's part after t0
            self._add_part(impulse, t0, min(t1, s.time_s), s.time_s)
        n_sub = 0
        pen = 0.0
        while s.time_s < t1 - 1e-12 * dt_s:
            t_start = s.time_s
            dt = min(s.compute_dt(), dt_s if straddle else t1 - t_start)
            s.kick_drift(dt)
            w = max((s.time_s - t0) / dt_s, 0.0)
            w = w if straddle else min(w, 1.0)  # straddling: beyond 1 the face is extrapolated
            np.multiply(X0, 1.0 - w, out=Xw)
            Xw += np.multiply(w, X1, out=tmp)
            res = self._contact(Xw, V, bins, self._free_result())
            s.compute_rates(res.particle_force_N)
            s.kick(dt)
            if straddle:
                self._start_nodal, self._start_time_s = self._last_nodal, t_start
                self._last_nodal = res.nodal_force_N
                self._add_part(impulse, t_start, min(t1, s.time_s), s.time_s)
            else:
                np.add(self._last_nodal, res.nodal_force_N, out=tmp)
                impulse += np.multiply(0.5 * dt, tmp, out=tmp)
                self._last_nodal = res.nodal_force_N
            pen = max(pen, res.max_penetration_m)
            n_sub += 1
        if straddle:
            self._clock_s = t1
        mean = np.divide(impulse, dt_s, out=work.mean_force)
        return CouplingStep(impulse, mean, n_sub, pen, self._pending(t1))


@njit(cache=True)
def _largest_motion(X0, X1):
    """``max_a |X1_a - X0_a|`` (0 for no nodes), as numpy's ``sqrt(((X1 - X0)**2).sum(1)).max()``
    to the bit, without its temporaries."""
    best = 0.0
    for a in range(X0.shape[0]):
        dx = X1[a, 0] - X0[a, 0]
        dy = X1[a, 1] - X0[a, 1]
        dz = X1[a, 2] - X0[a, 2]
        best = max(best, math.sqrt(dx * dx + dy * dy + dz * dz))
    return best


class _Workspace:
    """The arrays one :meth:`FaceCoupling.advance` call fills, made once per face size: two
    contact results (the sub-step's and the one before it), the impulse and the mean force
    it returns, the interpolated face, the node velocities and a scratch array (n_nodes, 3),
    and the pending impulse's 3-vectors."""

    def __init__(self, n_particles: int, n_nodes: int) -> None:
        self.n_nodes = n_nodes
        self.results = (
            ContactResult.empty(n_particles, n_nodes),
            ContactResult.empty(n_particles, n_nodes),
        )
        self.impulse, self.mean_force, self.face, self.velocity, self.scratch = (
            np.empty((n_nodes, 3)) for _ in range(5)
        )
        self.pending = np.zeros(3)
        self.node_sums = np.empty((2, 3))


class SurfaceCoupling(FaceCoupling):
    """:class:`FaceCoupling` against a moving face of quads (:func:`sph.contact.compute_contact`).

    Attributes:
        quads: Face connectivity (n_quads, 4), counter-clockwise seen from the droplet.
    """

    def __init__(
        self,
        solver: DropletSolver,
        quads: npt.NDArray[np.int64],
        law: ContactLaw | None = None,
        substepping: str = "aligned",
    ) -> None:
        """Create the coupling.

        Args:
            solver: The droplet solver (its state is advanced in place).
            quads: Face connectivity (n_quads, 4).
            law: Contact law; default ``solver.contact_law``.
            substepping: One of :data:`SUBSTEPPING`.

        Raises:
            ValueError: For another ``substepping``.
        """
        super().__init__(solver, law, substepping)
        self.quads = np.ascontiguousarray(quads, dtype=np.int64)
        self._binner = QuadBinner(self.quads)  # the face's bins, refilled every step

    def _contact(
        self,
        X: npt.NDArray[np.float64],
        V: npt.NDArray[np.float64],
        prepared: Any,
        out: ContactResult,
    ) -> ContactResult:
        s = self.solver
        return compute_contact(s.x_m, s.v_m_s, X, V, self.quads, self.law, prepared, out)

    def _prepare_step(
        self, X0: npt.NDArray[np.float64], X1: npt.NDArray[np.float64], reach: float = 1.0
    ) -> QuadBins:
        """Quad bins valid for the whole step: the boxes at ``X0``, dilated by the contact
        margin plus ``reach`` times the largest nodal motion ``|X1 - X0|``, hold the boxes of
        every interpolated face (``reach = 2`` also those extrapolated by up to one more
        step), so the bins are built once per structural step, not per sub-step (the nearest
        quad of a particle is the same)."""
        motion = _largest_motion(X0, X1)
        margin = max(self.law.distance_m, self.law.search_depth_m)
        return self._binner.bins(X0, margin + reach * motion)
