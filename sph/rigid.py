"""Droplet impact on a rigid flat wall (the SPH reference for the rigid-surface assumption).

The wall is the plane ``z = 0`` meshed as a flat grid of quads covering
``|x|, |y| <= wall_half_width_m`` (default ``6 R0``) with zero node velocity, and the
contact is the same :func:`sph.contact.compute_contact` that the FE coupling uses. The wall
force is the total of the nodal contact forces (positive along ``+z``, into the wall).

Momentum balance: with the kick-drift-kick integrator the droplet momentum changes by
``dt/2 (F^n + F^{n+1})`` per step, so the trapezoidal impulse of the recorded wall force
(:attr:`RigidWallResult.impulse_N_s`) equals the momentum lost by the droplet (plus the
gravity impulse, zero by default) to round-off.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace
from typing import Any, Callable

import numpy as np
import numpy.typing as npt

from .contact import ContactResult, build_quad_bins, compute_contact, flat_quad_grid
from .impact import FORCE_WINDOW_S, empirical_peak_force_N, moving_average
from .parameters import ContactLaw, SPHParameters
from .solver import DropletSolver, ExternalForce

__all__ = ["RigidWallResult", "run_rigid_wall", "empirical_peak_force_N"]


@dataclass
class RigidWallResult:
    """Time histories of a rigid-wall impact (one entry per step, the first at ``t = 0``).

    Attributes:
        time_s: Times (s).
        force_N: Wall force along ``+z`` (N).
        force_vector_N: Wall force vector (N), shape (n, 3).
        momentum_z: Droplet momentum along ``z`` (kg m/s).
        kinetic_energy_J: Droplet kinetic energy (J).
        max_penetration_m: Deepest particle below the wall plane (m).
        max_overlap_m: Largest contact overlap ``d_c - g`` (m).
        max_pressure_Pa: Largest particle pressure (Pa).
        max_speed_m_s: Largest particle speed (m/s).
        min_density_kg_m3: Smallest particle density (kg/m^3).
        n_contacts: Number of particles in contact.
        dt_s: Step sizes (s), ``len(time_s) - 1`` entries.
        n_particles: Number of particles.
        n_steps: Number of steps.
        wall_time_s: Wall-clock time of the time loop (s), compilation included.
        n_neighbour_builds: Neighbour-list builds over the run.
        mean_list_length: Mean Verlet-list length at the end (neighbours within ``2h`` plus
            the skin).
        c0_m_s: Numerical sound speed (m/s).
        dx_m: Particle spacing (m).
        total_mass_kg: Droplet mass (kg).
        impact_time_s: Time at which the droplet's material surface (``dx/2`` below the
            lowest particles) would reach the wall in free flight: ``(gap - dx/2) / U0``.
        gravity_m_s2: Body acceleration along ``+z`` (m/s^2).
        params: The resolved parameters.
        contact_law: The contact law used.
    """

    time_s: npt.NDArray[np.float64]
    force_N: npt.NDArray[np.float64]
    force_vector_N: npt.NDArray[np.float64]
    momentum_z: npt.NDArray[np.float64]
    kinetic_energy_J: npt.NDArray[np.float64]
    max_penetration_m: npt.NDArray[np.float64]
    max_overlap_m: npt.NDArray[np.float64]
    max_pressure_Pa: npt.NDArray[np.float64]
    max_speed_m_s: npt.NDArray[np.float64]
    min_density_kg_m3: npt.NDArray[np.float64]
    n_contacts: npt.NDArray[np.int64]
    dt_s: npt.NDArray[np.float64]
    n_particles: int
    n_steps: int
    wall_time_s: float
    n_neighbour_builds: int
    mean_list_length: float
    c0_m_s: float
    dx_m: float
    total_mass_kg: float
    impact_time_s: float
    gravity_m_s2: float
    params: SPHParameters
    contact_law: ContactLaw

    @property
    def impulse_N_s(self) -> float:
        """Trapezoidal impulse of the wall force over the whole run (N s)."""
        return float(np.sum(0.5 * (self.force_N[1:] + self.force_N[:-1]) * self.dt_s))

    @property
    def momentum_lost_kg_m_s(self) -> float:
        """Momentum lost by the droplet plus the gravity impulse, ``P(0) - P(T) + M g T``."""
        return float(
            self.momentum_z[0]
            - self.momentum_z[-1]
            + self.total_mass_kg * self.gravity_m_s2 * self.time_s[-1]
        )

    @property
    def momentum_balance_error(self) -> float:
        """Relative error ``|impulse - momentum lost| / |momentum lost|``."""
        lost = self.momentum_lost_kg_m_s
        return abs(self.impulse_N_s - lost) / abs(lost) if lost != 0.0 else float("nan")

    @property
    def peak_force_N(self) -> float:
        """Largest wall force (N)."""
        return float(self.force_N.max())

    @property
    def peak_time_s(self) -> float:
        """Time of the largest wall force (s)."""
        return float(self.time_s[int(np.argmax(self.force_N))])

    def smoothed_force_N(self, window_s: float) -> npt.NDArray[np.float64]:
        """Wall force averaged over a centred time window (N), for noisy histories.

        Args:
            window_s: Window length (s).

        Returns:
            The time-averaged force at each ``time_s``: :func:`sph.impact.moving_average`
            (trapezoidal, window truncated at the ends).
        """
        return moving_average(self.time_s, self.force_N, window_s)

    def smoothed_peak(self, window_s: float = FORCE_WINDOW_S) -> tuple[float, float]:
        """Peak of :meth:`smoothed_force_N` and its time.

        The default window of 0.1 ms is short against the impact time ``R0/U0`` (0.75 ms for
        the paper's case) and long against the period ``dx/U0`` at which successive lattice
        layers of the droplet reach the wall (94 us at ``dx = R0/8``) and the droplet's
        acoustic period ``2 R0 / c0`` (75 us for ``c0 = 20 U0``), whose spikes dominate the
        raw force at affordable resolutions (docs/sph.md).

        Args:
            window_s: Averaging window (s).

        Returns:
            ``(force_N, time_s)``.
        """
        sm = self.smoothed_force_N(window_s)
        i = int(np.argmax(sm))
        return float(sm[i]), float(self.time_s[i])

    def as_dict(self) -> dict[str, Any]:
        """Scalars of the run as a plain dict (for reports)."""
        return {
            "n_particles": self.n_particles,
            "n_steps": self.n_steps,
            "wall_time_s": self.wall_time_s,
            "n_neighbour_builds": self.n_neighbour_builds,
            "mean_list_length": self.mean_list_length,
            "c0_m_s": self.c0_m_s,
            "dx_m": self.dx_m,
            "total_mass_kg": self.total_mass_kg,
            "peak_force_N": self.peak_force_N,
            "peak_time_s": self.peak_time_s,
            "peak_force_0p1ms_N": self.smoothed_peak()[0],
            "peak_time_0p1ms_s": self.smoothed_peak()[1],
            "impulse_N_s": self.impulse_N_s,
            "momentum_lost_kg_m_s": self.momentum_lost_kg_m_s,
            "momentum_balance_error": self.momentum_balance_error,
            "max_penetration_m": float(self.max_penetration_m.max()),
            "max_overlap_m": float(self.max_overlap_m.max()),
            "max_pressure_Pa": float(self.max_pressure_Pa.max()),
            "max_speed_m_s": float(self.max_speed_m_s.max()),
            "min_density_kg_m3": float(self.min_density_kg_m3.min()),
            "impact_time_s": self.impact_time_s,
        }


@dataclass
class _Histories:
    """The per-step records of :func:`run_rigid_wall` (one entry per recorded state)."""

    time_s: list[float] = field(default_factory=list)
    force_N: list[npt.NDArray[np.float64]] = field(default_factory=list)
    momentum_z: list[float] = field(default_factory=list)
    kinetic_energy_J: list[float] = field(default_factory=list)
    max_penetration_m: list[float] = field(default_factory=list)
    max_overlap_m: list[float] = field(default_factory=list)
    max_pressure_Pa: list[float] = field(default_factory=list)
    max_speed_m_s: list[float] = field(default_factory=list)
    min_density_kg_m3: list[float] = field(default_factory=list)
    n_contacts: list[int] = field(default_factory=list)
    dt_s: list[float] = field(default_factory=list)

    def record(self, solver: DropletSolver, res: ContactResult) -> None:
        """Append the state of ``solver`` and the contact ``res`` evaluated at it."""
        self.time_s.append(solver.time_s)
        self.force_N.append(res.total_force_N.copy())
        self.momentum_z.append(float(solver.momentum_kg_m_s()[2]))
        self.kinetic_energy_J.append(solver.kinetic_energy_J())
        self.max_penetration_m.append(res.max_penetration_m)
        self.max_overlap_m.append(res.max_overlap_m)
        self.max_pressure_Pa.append(solver.max_pressure_Pa())
        self.max_speed_m_s.append(solver.max_speed_m_s())
        self.min_density_kg_m3.append(float(solver.rho_kg_m3.min()))
        self.n_contacts.append(res.n_active)


def _rigid_wall_parameters(
    params: SPHParameters | None, dx_m: float | None, overrides: dict[str, Any]
) -> SPHParameters:
    """``params`` (default :class:`SPHParameters`) with ``dx_m`` and the field overrides."""
    names = {f.name for f in fields(SPHParameters)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise TypeError(f"unknown parameter(s): {', '.join(unknown)}")
    values = dict(overrides)
    if dx_m is not None:
        values["dx_m"] = dx_m
    base = params or SPHParameters()
    if values and base.is_resolved:  # the contact law follows the changed spacing and c0
        derived = {"contact_distance_m": None, "contact_stiffness_N_m": None}
        values = {**derived, **values}
    return replace(base, **values)


def run_rigid_wall(
    radius_m: float,
    speed_m_s: float,
    density_kg_m3: float,
    kinematic_viscosity_m2_s: float,
    dx_m: float | None = None,
    end_time_s: float = 3e-3,
    params: SPHParameters | None = None,
    wall_half_width_m: float | None = None,
    wall_spacing_m: float | None = None,
    max_steps: int | None = None,
    on_step: Callable[[float, npt.NDArray[np.float64], ContactResult], None] | None = None,
    **overrides: Any,
) -> RigidWallResult:
    """Run a droplet against the rigid wall ``z = 0`` and return the time histories.

    Args:
        radius_m: Droplet radius ``R0`` (m).
        speed_m_s: Impact speed ``U0`` (m/s).
        density_kg_m3: Liquid density (kg/m^3).
        kinematic_viscosity_m2_s: Kinematic viscosity (m^2/s).
        dx_m: Particle spacing (m); overrides ``params.dx_m`` (default ``R0/24``).
        end_time_s: Simulated time (s).
        params: Numerical parameters (:class:`SPHParameters`); fields may also be given
            as keyword ``overrides`` (e.g. ``sound_speed_m_s=40.0``).
        wall_half_width_m: Half side of the wall grid (m), default ``6 R0``.
        wall_spacing_m: Quad size of the wall grid (m), default ``2 dx``.
        max_steps: Optional cap on the number of steps.
        on_step: Called as ``on_step(time_s, wall_nodes_m, contact)`` at ``t = 0`` and after
            every step, with the wall's node positions (n_nodes, 3) and the step's
            :class:`~sph.contact.ContactResult` (its ``nodal_force_N``: the force on every
            wall node), e.g. to record the pressure the wall feels. The result is one buffer
            filled in place every step: copy what is kept beyond the call.
        **overrides: :class:`SPHParameters` fields.

    Returns:
        The :class:`RigidWallResult`.
    """
    p = _rigid_wall_parameters(params, dx_m, overrides)
    t_start = time.perf_counter()
    solver = DropletSolver.from_droplet(
        radius_m, speed_m_s, density_kg_m3, kinematic_viscosity_m2_s, p
    )
    law = solver.contact_law
    half = 6.0 * radius_m if wall_half_width_m is None else float(wall_half_width_m)
    spacing = 2.0 * solver.dx_m if wall_spacing_m is None else float(wall_spacing_m)
    X, quads = flat_quad_grid(half, spacing, 0.0)
    V = np.zeros_like(X)
    bins = build_quad_bins(X, quads, max(law.distance_m, law.search_depth_m))
    contact = ContactResult.empty(solver.n_particles, X.shape[0])  # filled in place every step

    def contact_force(
        x: npt.NDArray[np.float64], v: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        return compute_contact(x, v, X, V, quads, law, bins, out=contact).particle_force_N

    return _march_against_wall(
        solver, contact_force, contact, X, end_time_s, max_steps, on_step, speed_m_s, t_start
    )


def _march_against_wall(
    solver: DropletSolver,
    contact_force: ExternalForce,
    contact: ContactResult,
    wall_nodes_m: npt.NDArray[np.float64],
    end_time_s: float,
    max_steps: int | None,
    on_step: Callable[[float, npt.NDArray[np.float64], ContactResult], None] | None,
    speed_m_s: float,
    t_start: float,
) -> RigidWallResult:
    """The time loop of a rigid-wall run (3D or axisymmetric): rates and contact at ``t = 0``,
    then kick-drift-kick steps to ``end_time_s`` (or ``max_steps``), recording every state.

    Args:
        solver: The droplet, at ``t = 0``.
        contact_force: ``contact_force(x, v)``: the particle forces of the wall, which also
            fills ``contact`` in place.
        contact: The :class:`ContactResult` that ``contact_force`` fills.
        wall_nodes_m: The wall's nodes as 3-vectors (n, 3), what ``on_step`` receives.
        end_time_s: Simulated time (s).
        max_steps: Optional cap on the number of steps.
        on_step: Called as ``on_step(time_s, wall_nodes_m, contact)`` at ``t = 0`` and after
            every step.
        speed_m_s: Impact speed (m/s), for the result's impact time.
        t_start: ``time.perf_counter()`` at the start of the run.

    Returns:
        The :class:`RigidWallResult`.
    """
    hist = _Histories()
    # Rates (and contact) at t = 0.
    solver.compute_rates(contact_force(solver.x_m, solver.v_m_s))
    hist.record(solver, contact)
    if on_step is not None:
        on_step(solver.time_s, wall_nodes_m, contact)
    while solver.time_s < end_time_s * (1.0 - 1e-12):
        if max_steps is not None and solver.n_steps >= max_steps:
            break
        dt = min(solver.compute_dt(), end_time_s - solver.time_s)
        solver.step(dt, contact_force)
        hist.dt_s.append(dt)
        hist.record(solver, contact)
        if on_step is not None:
            on_step(solver.time_s, wall_nodes_m, contact)
    return _result(hist, solver, speed_m_s, time.perf_counter() - t_start)


def _result(
    hist: _Histories, solver: DropletSolver, speed_m_s: float, wall_time_s: float
) -> RigidWallResult:
    """The :class:`RigidWallResult` of the recorded histories."""
    fv = np.array(hist.force_N)
    dx = solver.dx_m
    return RigidWallResult(
        time_s=np.array(hist.time_s),
        force_N=fv[:, 2].copy(),
        force_vector_N=fv,
        momentum_z=np.array(hist.momentum_z),
        kinetic_energy_J=np.array(hist.kinetic_energy_J),
        max_penetration_m=np.array(hist.max_penetration_m),
        max_overlap_m=np.array(hist.max_overlap_m),
        max_pressure_Pa=np.array(hist.max_pressure_Pa),
        max_speed_m_s=np.array(hist.max_speed_m_s),
        min_density_kg_m3=np.array(hist.min_density_kg_m3),
        n_contacts=np.array(hist.n_contacts, dtype=np.int64),
        dt_s=np.array(hist.dt_s),
        n_particles=solver.n_particles,
        n_steps=solver.n_steps,
        wall_time_s=wall_time_s,
        n_neighbour_builds=solver.n_neighbour_builds,
        mean_list_length=solver.mean_list_length,
        c0_m_s=solver.c0_m_s,
        dx_m=dx,
        total_mass_kg=solver.total_mass_kg(),
        impact_time_s=solver.params.first_contact_time_s(speed_m_s),
        gravity_m_s2=solver.params.gravity_m_s2,
        params=solver.params,
        contact_law=solver.contact_law,
    )
