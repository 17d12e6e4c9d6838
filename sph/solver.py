"""Weakly-compressible SPH solver for one droplet: state, parameters, time step, diagnostics.

Typical use (the FE coupling does the same with its own surface)::

    from sph import DropletSolver, SPHParameters, ContactLaw, compute_contact

    params = SPHParameters(dx_m=1.5e-3 / 24)
    solver = DropletSolver.from_droplet(radius_m=1.5e-3, speed_m_s=2.0,
                                        density_kg_m3=815.546,
                                        kinematic_viscosity_m2_s=1e-6, params=params)
    while solver.time_s < 3e-3:
        dt = solver.compute_dt()
        solver.kick_drift(dt)                     # v^{n+1/2}, x^{n+1}, rho^{n+1}
        res = compute_contact(solver.x_m, solver.v_m_s, X, V, quads, solver.contact_law)
        solver.compute_rates(res.particle_force_N)  # rates at t^{n+1} with the contact force
        solver.kick(dt)                           # v^{n+1}
        # res.nodal_force_N is the load on the surface nodes at t^{n+1}

or, equivalently, ``solver.step(dt, external_force=lambda x, v: ...)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict
from typing import Any

import numpy as np
import numpy.typing as npt

from .diagnostics import kinetic_energy, largest_norm, momentum
from .droplet import ParticleSet, make_droplet, make_packed_droplet
from .eos import tait_pressure
from .equations import (
    RECORD_WIDTH,
    NeighbourLists,
    ParticleArrays,
    continuity_pass,
    continuity_records_into,
    fluid_constants,
    momentum_pass_for,
    momentum_records_into,
    pair_lists,
    pressures,
    pressures_into,
)
from .integrator import add_external_force, drift, kick, permute, update_density
from .kernel import KERNEL_SUPPORT_RADIUS
from .nnps import VerletLists
from .parameters import SPHParameters
from .threads import sized_call

__all__ = ["SPHParameters", "DropletSolver", "ExternalForce"]

#: Callable giving the external force (N) on every particle, shape (N, 3), from the particle
#: positions (m) and velocities (m/s) at which the rates are evaluated.
ExternalForce = Callable[
    [npt.NDArray[np.float64], npt.NDArray[np.float64]], npt.NDArray[np.float64]
]


class _DropletDiagnostics:
    """Sizes and whole-droplet diagnostics of a :class:`DropletSolver` (a part of it)."""

    @property
    def n_particles(self) -> int:
        """Number of particles."""
        return int(self.x_m.shape[0])

    @property
    def dx_m(self) -> float:
        """Particle spacing (m)."""
        assert self.params.dx_m is not None
        return float(self.params.dx_m)

    @property
    def h_m(self) -> float:
        """Smoothing length ``h = smoothing_ratio * dx`` (m)."""
        return self.params.smoothing_ratio * self.dx_m

    @property
    def c0_m_s(self) -> float:
        """Numerical sound speed ``c0`` (m/s)."""
        assert self.params.sound_speed_m_s is not None
        return float(self.params.sound_speed_m_s)

    @property
    def n_neighbour_builds(self) -> int:
        """Number of neighbour-list builds so far (one at construction)."""
        return self._lists.n_builds

    @property
    def mean_list_length(self) -> float:
        """Mean length of the Verlet lists (neighbours within ``2h`` plus the skin)."""
        return float(self._lists.count.mean())

    def pressure_Pa(self) -> npt.NDArray[np.float64]:
        """Tait pressure of every particle (Pa), shape (N,)."""
        return pressures(self.rho_kg_m3, self.rho0_kg_m3, self.c0_m_s)

    def momentum_kg_m_s(self) -> npt.NDArray[np.float64]:
        """Total linear momentum ``sum m v`` (kg m/s), shape (3,)."""
        return momentum(self.mass_kg, self.v_m_s)

    def kinetic_energy_J(self) -> float:
        """Total kinetic energy ``sum m |v|^2 / 2`` (J)."""
        return kinetic_energy(self.mass_kg, self.v_m_s)

    def max_pressure_Pa(self) -> float:
        """Largest particle pressure (Pa): the Tait pressure of the largest density."""
        return float(tait_pressure(float(self.rho_kg_m3.max()), self.rho0_kg_m3, self.c0_m_s))

    def max_speed_m_s(self) -> float:
        """Largest particle speed (m/s)."""
        return largest_norm(self.v_m_s)

    def total_mass_kg(self) -> float:
        """Total mass (kg)."""
        return float(self.mass_kg.sum())

    def summary(self) -> dict[str, Any]:
        """Parameters and derived quantities as a plain dict (for logs and reports)."""
        law = self.contact_law
        return {
            "n_particles": self.n_particles,
            "total_mass_kg": self.total_mass_kg(),
            "h_m": self.h_m,
            "c0_m_s": self.c0_m_s,
            "contact_distance_m": law.distance_m,
            "contact_stiffness_N_m": law.stiffness_N_m,
            "contact_damping_N_s_m": law.damping_N_s_m,
            "time_step_limits_s": self.time_step_limits_s(),
            "max_speed_m_s": self.max_speed_m_s(),
            "mach": self.max_speed_m_s() / self.c0_m_s,
            "params": asdict(self.params),
        }


class _DropletCheckpoints:
    """Checkpoint and restore of a :class:`DropletSolver`'s state (a part of it): the
    particle arrays in their storage order, the clock and the Verlet lists' build."""

    _STATE_ARRAYS = (
        "x_m",
        "v_m_s",
        "rho_kg_m3",
        "mass_kg",
        "acc_m_s2",
        "drho_kg_m3_s",
        "external_force_N",
        "particle_id",
    )

    def checkpoint_state(self) -> dict[str, npt.NDArray[Any]]:
        """Everything the next step reads: the particle arrays in their storage order, the
        clock and the Verlet lists' build (:meth:`restore_state` continues bit for bit)."""
        state = {name: getattr(self, name).copy() for name in self._STATE_ARRAYS}
        state["clock"] = np.array([self.time_s, self.n_steps, float(self._have_rates)])
        state.update({f"lists/{k}": v for k, v in self._lists.checkpoint_state().items()})
        return state

    def restore_state(self, saved: Mapping[str, npt.NDArray[Any]]) -> None:
        """Continue from a :meth:`checkpoint_state` of a droplet with the same particles.

        Raises:
            ValueError: the saved droplet has another number of particles.
        """
        if saved["x_m"].shape != self.x_m.shape:
            raise ValueError(
                f"the checkpoint's droplet has {saved['x_m'].shape[0]} particles, this one "
                f"{self.n_particles}"
            )
        for name in self._STATE_ARRAYS:
            getattr(self, name)[...] = saved[name]
        t, n, have = (float(v) for v in saved["clock"])
        self.time_s, self.n_steps, self._have_rates = t, int(n), bool(have)
        self._lists.restore_state(
            {k.removeprefix("lists/"): v for k, v in saved.items() if k.startswith("lists/")}
        )
        self._pairs_fresh = False  # the next drift moves the particles anyway
        self._sync_list_views()


def _check_parameters(solver: type, params: SPHParameters) -> None:
    """Refuse unresolved parameters, or a ``tensile_correction`` or ``hoop_term`` the droplet
    class does not implement."""
    if params.dx_m is None or params.sound_speed_m_s is None:
        raise ValueError("params must be resolved (dx_m and sound_speed_m_s set)")
    if params.contact_distance_m is None or params.contact_stiffness_N_m is None:
        raise ValueError("params must be resolved (contact fields set)")
    for name, allowed in (
        ("tensile_correction", solver.TENSILE_CORRECTIONS),
        ("hoop_term", solver.HOOP_TERMS),
    ):
        value = getattr(params, name)
        if value not in allowed:
            raise ValueError(f"{solver.__name__} takes {name} in {allowed}, not {value!r}")


class DropletSolver(_DropletDiagnostics, _DropletCheckpoints):
    """Weakly-compressible SPH state and time stepping for a liquid body.

    Storage order. The per-particle arrays are stored in the cell order of the last
    neighbour-list build (:class:`sph.nnps.VerletLists`) and are permuted in place at every
    build, so the pair loops read them without gathers. ``particle_id[k]`` is the index, in
    the initial particle set, of the particle stored at ``k``; :meth:`by_id` puts an array
    back in that order. An external force passed to :meth:`compute_rates` is in the storage
    order of the call.

    Attributes:
        x_m: Positions (m), shape (N, 3) (updated in place by the integrator).
        v_m_s: Velocities (m/s), shape (N, 3); between :meth:`kick_drift` and :meth:`kick`
            these are the half-step velocities.
        rho_kg_m3: Densities (kg/m^3), shape (N,).
        mass_kg: Masses (kg), shape (N,).
        acc_m_s2: Accelerations of the last :meth:`compute_rates` (m/s^2), shape (N, 3).
        drho_kg_m3_s: Density rates of the last density update, shape (N,).
        external_force_N: External force used in the last :meth:`compute_rates` (N).
        particle_id: Initial index of each stored particle, shape (N,), int64.
        time_s: Current time (s).
        n_steps: Number of completed steps.
        params: The resolved :class:`SPHParameters`.
        contact_law: The :class:`ContactLaw` derived from the parameters.
        rho0_kg_m3: Reference density (kg/m^3).
        nu_m2_s: Kinematic viscosity (m^2/s).
    """

    #: the ``tensile_correction`` and ``hoop_term`` values this droplet implements (the ring
    #: droplet's: :data:`sph.parameters.TENSILE_CORRECTIONS`, :data:`~sph.parameters.HOOP_TERMS`)
    TENSILE_CORRECTIONS: tuple[str, ...] = ("none",)
    HOOP_TERMS: tuple[str, ...] = ("analytic",)  # (no hoop term in 3D)

    def __init__(
        self,
        particles: ParticleSet,
        density_kg_m3: float,
        kinematic_viscosity_m2_s: float,
        params: SPHParameters,
    ) -> None:
        """Create the solver from an initial particle set.

        Args:
            particles: Initial state (copied).
            density_kg_m3: Reference density ``rho0`` of the Tait EOS (kg/m^3).
            kinematic_viscosity_m2_s: Kinematic viscosity ``nu`` (m^2/s).
            params: Resolved parameters (``dx_m``, ``sound_speed_m_s``, contact fields set;
                see :meth:`SPHParameters.resolve`).
        """
        _check_parameters(type(self), params)
        self.params = params
        self.rho0_kg_m3 = float(density_kg_m3)
        self.nu_m2_s = float(kinematic_viscosity_m2_s)
        self.x_m = np.ascontiguousarray(particles.x_m, dtype=np.float64).copy()
        self.v_m_s = np.ascontiguousarray(particles.v_m_s, dtype=np.float64).copy()
        self.rho_kg_m3 = np.ascontiguousarray(particles.rho_kg_m3, dtype=np.float64).copy()
        self.mass_kg = np.ascontiguousarray(particles.mass_kg, dtype=np.float64).copy()
        n = self.x_m.shape[0]
        self.acc_m_s2 = np.zeros((n, 3))
        self.drho_kg_m3_s = np.zeros(n)
        self.external_force_N = np.zeros((n, 3))
        self.particle_id = np.arange(n, dtype=np.int64)
        self.time_s = 0.0
        self.n_steps = 0
        self._have_rates = False
        self.contact_law = params.contact_law(float(self.mass_kg.min()))
        self._contact_dt_s = self.contact_law.stable_time_step_s(float(self.mass_kg.min()))
        skin = params.neighbour_skin_ratio * self.h_m
        self._lists = VerletLists(n, KERNEL_SUPPORT_RADIUS * self.h_m + skin, skin)
        self._p = np.empty(n)  # pressures of the last compute_rates
        self._scratch = (np.empty(n), np.empty(n), np.empty((n, 3)), np.empty(n, np.int64))
        self._records = np.empty((n, RECORD_WIDTH))  # what the pair passes read, row by row
        self._particles = ParticleArrays(self.x_m, self.v_m_s, self.rho_kg_m3, self.mass_kg)
        self._nl = NeighbourLists(self._lists.nbr, self._lists.count)
        self._pairs = pair_lists(self._lists.nbr)
        self._nl_nbr = self._lists.nbr
        self._pairs_fresh = False  # pairs (within 2h) of the current positions stored?
        h, c0 = self.h_m, self.c0_m_s
        self._continuity_constants = fluid_constants(h, c0, 0.0, params.delta, 0.0)
        self._momentum_constants = fluid_constants(
            h, c0, self.nu_m2_s, 0.0, params.artificial_viscosity_alpha
        )
        self._momentum_pass = momentum_pass_for(params.artificial_viscosity_alpha, self.nu_m2_s)
        self._ensure_neighbours()  # from here on the arrays are in cell order

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_droplet(
        cls,
        radius_m: float,
        speed_m_s: float,
        density_kg_m3: float,
        kinematic_viscosity_m2_s: float,
        params: SPHParameters | None = None,
        gap_m: float | None = None,
    ) -> DropletSolver:
        """A spherical droplet above the face ``z = 0`` moving at ``U0`` along ``+z``.

        ``params.distribution`` picks the particles: :func:`sph.droplet.make_droplet` (the
        lattice; its docstring gives the placement, lowest particles at ``z = -gap``, default
        ``gap = dx``) or :func:`sph.droplet.make_packed_droplet` (placed the same way).

        Args:
            radius_m: Droplet radius ``R0`` (m).
            speed_m_s: Impact speed ``U0`` (m/s).
            density_kg_m3: Liquid density (kg/m^3).
            kinematic_viscosity_m2_s: Kinematic viscosity (m^2/s).
            params: Numerical parameters (defaults derived from ``R0`` and ``U0``).
            gap_m: Initial distance of the lowest particles to the face (m).

        Returns:
            The solver.
        """
        p = params or SPHParameters()
        if not p.is_resolved:  # (a case's parameters come resolved: sph.parameters)
            p = p.resolve(radius_m, speed_m_s, density_kg_m3)
        assert p.dx_m is not None
        if p.distribution == "packed":
            particles = make_packed_droplet(
                radius_m, p.dx_m, speed_m_s, density_kg_m3, gap_m, p.smoothing_ratio
            )
        else:
            particles = make_droplet(radius_m, p.dx_m, speed_m_s, density_kg_m3, gap_m)
        return cls(particles, density_kg_m3, kinematic_viscosity_m2_s, p)

    def by_id(self, values: npt.NDArray[Any]) -> npt.NDArray[Any]:
        """A per-particle array in the order of the initial particle set (a copy).

        Args:
            values: Array in storage order, first dimension N (e.g. :attr:`x_m`).

        Returns:
            ``out[particle_id[k]] = values[k]``.
        """
        out = np.empty_like(values)
        out[self.particle_id] = values
        return out

    def _sync_list_views(self) -> None:
        """After a build: new list views and pair buffers if the list buffer grew."""
        lists = self._lists
        if self._nl_nbr is not lists.nbr:
            self._nl = NeighbourLists(lists.nbr, lists.count)
            self._pairs = pair_lists(lists.nbr)
            self._nl_nbr = lists.nbr

    # ------------------------------------------------------------------ rates
    def _ensure_neighbours(self) -> None:
        """(Re)build the Verlet lists if they are stale, and store the arrays in cell order."""
        lists = self._lists
        if not lists.stale(self.x_m):
            return
        order = lists.rebuild(self.x_m)
        self._pairs_fresh = False
        s1, _, s3, si = self._scratch
        for a in (self.x_m, self.v_m_s, self.acc_m_s2, self.external_force_N):
            permute(a, order, s3)
        for b in (self.rho_kg_m3, self.mass_kg, self.drho_kg_m3_s):
            permute(b, order, s1)
        permute(self.particle_id, order, si)
        self._sync_list_views()

    def _density_rate(self) -> None:
        """First pass: ``d rho/dt`` at the current positions and velocities."""
        self._ensure_neighbours()
        c = self._continuity_constants
        continuity_records_into(self._particles, self._records)
        continuity_pass(self._particles, self._nl, c, self._records, self.drho_kg_m3_s, self._pairs)
        self._pairs_fresh = True

    def _set_external_force(self, external_force_N: npt.NDArray[np.float64] | None) -> None:
        """Store the force of a :meth:`compute_rates` call (``None`` = zero), checked."""
        if external_force_N is None:
            self.external_force_N[:] = 0.0
        else:
            f = np.asarray(external_force_N, dtype=np.float64)
            if f.shape != self.x_m.shape:
                raise ValueError("external_force_N must have shape (N, 3)")
            self.external_force_N[:] = f

    def _add_external_force(self, given: bool) -> None:
        """End of :meth:`compute_rates`: ``+ F_ext / m`` (if ``given``) ``+ g e_z``."""
        add_external_force(
            self.acc_m_s2, self.external_force_N, self.mass_kg, given, self.params.gravity_m_s2
        )
        self._have_rates = True

    def compute_rates(self, external_force_N: npt.NDArray[np.float64] | None = None) -> None:
        """Evaluate the acceleration at the current state (second pass).

        ``dv/dt = fluid(x, rho, v) + F_ext / m + g e_z``.

        Args:
            external_force_N: External (contact) force on each particle (N), shape (N, 3),
                in the current storage order; ``None`` = zero.
        """
        self._set_external_force(external_force_N)
        if not self._pairs_fresh:  # (else the first pass checked the lists at these positions)
            self._ensure_neighbours()  # (a build permutes the external force with the rest)
        s2, rec = self._scratch[1], self._records
        if not self._pairs_fresh:  # e.g. the first call: the first pass has not run here yet
            c = self._continuity_constants
            continuity_records_into(self._particles, rec)
            continuity_pass(self._particles, self._nl, c, rec, s2, self._pairs)
            self._pairs_fresh = True
        sized_call(
            self._p.shape[0], pressures_into, self.rho_kg_m3, self.rho0_kg_m3, self.c0_m_s,
            self._p,
        )  # fmt: skip
        momentum_records_into(self._particles, self._p, rec)
        self._momentum_pass(
            self._particles, self._pairs, self._momentum_constants, rec, self.acc_m_s2
        )
        self._add_external_force(external_force_N is not None)

    # ------------------------------------------------------------------ stepping
    def kick_drift(self, dt_s: float) -> None:
        """First part of a step: ``v += dt/2 a``, ``x += dt v``, ``rho += dt drho(x, v)``.

        The density rate is evaluated at the drifted positions with the half-step velocity
        (first pass, see :mod:`sph.integrator`). Advances :attr:`time_s` by ``dt``. Must be
        followed by :meth:`compute_rates` (with the external force at the new positions) and
        :meth:`kick`.

        Args:
            dt_s: Time step (s).
        """
        if not self._have_rates:
            self.compute_rates(None)
        kick(self.v_m_s, self.acc_m_s2, 0.5 * dt_s)
        drift(self.x_m, self.v_m_s, dt_s)
        self._pairs_fresh = False
        self._density_rate()
        update_density(self.rho_kg_m3, self.drho_kg_m3_s, dt_s)
        self.time_s += dt_s

    def kick(self, dt_s: float) -> None:
        """Second half of a step: ``v += dt/2 a`` with the new acceleration.

        Args:
            dt_s: The same time step as in :meth:`kick_drift` (s).
        """
        kick(self.v_m_s, self.acc_m_s2, 0.5 * dt_s)
        self.n_steps += 1

    def step(self, dt_s: float, external_force: ExternalForce | None = None) -> None:
        """One kick-drift-kick step, with an optional external force callback.

        The callback is called once, as ``external_force(x_m, v_m_s)`` at the new positions
        and half-step velocities, and must return the force on every particle (N, 3). If the
        rates have never been evaluated, they are first evaluated at the current state (the
        callback is then called there too).

        Args:
            dt_s: Time step (s).
            external_force: The callback, or ``None`` for no external force.
        """
        if not self._have_rates:
            f0 = None if external_force is None else external_force(self.x_m, self.v_m_s)
            self.compute_rates(f0)
        self.kick_drift(dt_s)
        f = None if external_force is None else external_force(self.x_m, self.v_m_s)
        self.compute_rates(f)
        self.kick(dt_s)

    def compute_dt(self) -> float:
        """Stable time step: the minimum of the acoustic, viscous, force and contact limits.

        * acoustic CFL: ``cfl h / (c0 + max|v|)`` (Monaghan 1992),
        * viscous: ``0.125 h^2 / nu`` (Morris et al. 1997),
        * force: ``0.25 sqrt(h / max|a|)`` (Monaghan 1992) with the last accelerations,
        * contact: :meth:`ContactLaw.stable_time_step_s` (a quarter of the Verlet limit of
          the penalty oscillator; not limiting with the default ``kappa = 1``).

        Returns:
            The time step (s).
        """
        return float(min(self.time_step_limits_s().values()))

    def time_step_limits_s(self) -> dict[str, float]:
        """The individual time-step limits of :meth:`compute_dt` (s), by name."""
        if not self._have_rates:
            self.compute_rates(None)
        h = self._limiting_h_m()
        vmax = self.max_speed_m_s()
        amax = largest_norm(self.acc_m_s2)
        limits = {
            "acoustic": self.params.cfl * h / (self.c0_m_s + vmax),
            "viscous": 0.125 * h * h / self.nu_m2_s if self.nu_m2_s > 0.0 else math.inf,
            "force": 0.25 * math.sqrt(h / amax) if amax > 0.0 else math.inf,
            "contact": self._contact_dt_s,
        }
        return limits

    def _limiting_h_m(self) -> float:
        """The smoothing length of the acoustic, viscous and force limits (m): ``h``."""
        return self.h_m
