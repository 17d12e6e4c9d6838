"""The droplet's numerical parameters and its contact law: plain data, no compiled code.

:class:`SPHParameters` is the ``[sph]`` table of a case, :meth:`SPHParameters.resolve` fills
every derived default once (``dx = R0/24``, ``c0 = 10 max_speed_factor U0``, the contact law of
:meth:`ContactLaw.from_particles`), and everything downstream (the droplet solver, the rigid
wall, the coupling) takes the resolved parameters. This module imports no numba, so a case file
can be read and checked without compiling anything.

Default contact law (:meth:`ContactLaw.from_particles`; the derivation is in docs/sph.md):

* contact distance ``d_c = dx/2``: a particle stands half a lattice spacing off the wall, as
  the first fluid layer does next to a wall in SPH (its volume ``dx^3`` then fills the gap);
* stiffness ``k = kappa rho0 c0^2 dx = kappa m c0^2 / dx^2`` (``kappa = 1``), so the contact
  frequency ``sqrt(k/m) = c0/dx`` is that of the acoustic modes;
* damping ``c_n = 2 zeta sqrt(k m)`` with the damping ratio ``zeta``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from .droplet import DISTRIBUTIONS

__all__ = ["ContactLaw", "HOOP_TERMS", "SPHParameters", "TENSILE_CORRECTIONS"]

#: ``tensile_correction`` values, the default first: ``"none"`` (the Tait pressure, tension
#: included); ``"pressure-cutoff"``, the pressure force of ``max(p, 0)``: no tension (the ring
#: droplet only: docs/sph_axisymmetric.md, "Tensile correction").
TENSILE_CORRECTIONS = ("none", "pressure-cutoff")

#: ``hoop_term`` values, the default first: the continuity equation's hoop term ``rho v_r / r``
#: of the ring droplet, ``"analytic"`` (``rho_i v_r,i / r_i``) or ``"kernel"`` (``v_r,i C_i``,
#: ``C_i`` the kernel sum estimating ``rho / r`` over the ring's neighbours, the momentum
#: equation's own estimate away from the axis: the ring droplet only,
#: docs/sph_axisymmetric.md, "Hoop term").
HOOP_TERMS = ("analytic", "kernel")


@dataclass(frozen=True)
class ContactLaw:
    """Parameters of the penalty contact law.

    Attributes:
        distance_m: Contact distance ``d_c`` (m): the force starts when the normal gap drops
            below it.
        stiffness_N_m: Penalty stiffness ``k`` per particle (N/m).
        damping_N_s_m: Normal damping coefficient ``c_n`` (N s/m).
        depth_m: Deepest penetration below the surface that is still detected (m);
            default ``4 d_c``.
    """

    distance_m: float
    stiffness_N_m: float
    damping_N_s_m: float = 0.0
    depth_m: float | None = None

    @property
    def search_depth_m(self) -> float:
        """The penetration depth down to which particles are found (m)."""
        return 4.0 * self.distance_m if self.depth_m is None else float(self.depth_m)

    @classmethod
    def from_particles(
        cls,
        dx_m: float,
        particle_mass_kg: float,
        c0_m_s: float,
        stiffness_factor: float = 1.0,
        damping_ratio: float = 0.5,
        distance_m: float | None = None,
    ) -> ContactLaw:
        """Default law for particles of spacing ``dx``, mass ``m`` and sound speed ``c0``.

        ``d_c = dx/2``, ``k = kappa m c0^2 / dx^2``, ``c_n = 2 zeta sqrt(k m)``.

        Args:
            dx_m: Particle spacing (m).
            particle_mass_kg: Particle mass (kg).
            c0_m_s: Numerical sound speed (m/s).
            stiffness_factor: ``kappa`` (dimensionless).
            damping_ratio: ``zeta`` (dimensionless, 1 = critical for a lone particle).
            distance_m: Contact distance (m), default ``dx/2``.

        Returns:
            The :class:`ContactLaw`.
        """
        k = stiffness_factor * particle_mass_kg * c0_m_s**2 / dx_m**2
        c = 2.0 * damping_ratio * math.sqrt(k * particle_mass_kg)
        d = 0.5 * dx_m if distance_m is None else float(distance_m)
        return cls(distance_m=d, stiffness_N_m=k, damping_N_s_m=c)

    def stable_time_step_s(self, particle_mass_kg: float) -> float:
        """Largest step for which the contact oscillator is integrated comfortably.

        ``dt_c = 0.6 (sqrt(1 + zeta^2) - zeta) / omega`` with ``omega = sqrt(k/m)`` and
        ``zeta = c_n / (2 sqrt(k m))``: 30 % of the velocity-Verlet stability limit
        ``2 (sqrt(1 + zeta^2) - zeta) / omega`` of a damped oscillator (about 10 steps per
        contact period for ``zeta = 0``). With the default law (``k = m c0^2/dx^2``,
        ``zeta = 0.5``) this is ``0.37 dx / c0``, above the acoustic step
        ``0.25 * 1.3 dx / (c0 + max|v|) <= 0.325 dx / c0``, so the contact never limits.

        Args:
            particle_mass_kg: The (smallest) particle mass (kg).

        Returns:
            ``dt_c`` in s (``inf`` for a zero stiffness).
        """
        if self.stiffness_N_m <= 0.0:
            return math.inf
        omega = math.sqrt(self.stiffness_N_m / particle_mass_kg)
        zeta = self.damping_N_s_m / (2.0 * math.sqrt(self.stiffness_N_m * particle_mass_kg))
        return 0.6 * (math.sqrt(1.0 + zeta * zeta) - zeta) / omega


@dataclass(frozen=True)
class SPHParameters:
    """Numerical parameters of the SPH droplet (the ``[sph]`` section of a case file).

    ``None`` means "derive the default" in :meth:`resolve`.

    Attributes:
        dx_m: Particle spacing (m); default ``R0 / 24``.
        sound_speed_m_s: Numerical sound speed ``c0`` (m/s); default
            ``10 * max_speed_factor * U0``.
        max_speed_factor: Largest expected flow speed in units of ``U0`` (the spreading
            lamella is faster than the droplet); default 2, so ``c0 = 20 U0`` and density
            fluctuations ``~ (U_max / c0)^2 = 1 %``.
        smoothing_ratio: ``h / dx`` (Wendland C2 support ``2h``); default 1.3.
        delta: delta-SPH (Molteni & Colagrossi) coefficient; default 0.1.
        cfl: Acoustic Courant number; default 0.25.
        artificial_viscosity_alpha: Monaghan artificial viscosity ``alpha``; 0 = off.
        contact_distance_m: Contact distance ``d_c`` (m); default ``dx / 2``.
        contact_stiffness_N_m: Penalty stiffness ``k`` (N/m); default
            ``contact_stiffness_factor * m c0^2 / dx^2``.
        contact_stiffness_factor: ``kappa`` in the default stiffness; default 1.
        contact_damping_ratio: ``zeta``; damping ``c_n = 2 zeta sqrt(k m)``; default 0.5.
        gravity_m_s2: Body acceleration along ``+z`` (towards the substrate), default 0.
        neighbour_skin_ratio: Verlet-list skin in units of ``h`` (performance only: the
            lists are rebuilt when two particles together have moved by the skin);
            default 0.3.
        distribution: Initial particles of :meth:`DropletSolver.from_droplet`, one of
            :data:`sph.droplet.DISTRIBUTIONS`: ``"lattice"`` (a cubic lattice cut to the
            sphere) or ``"packed"`` (relaxed concentric shells, :mod:`sph.packing`).
        tensile_correction: One of :data:`TENSILE_CORRECTIONS`; default ``"none"``. Read by
            the ring droplet (:mod:`sph.axisymmetric`); the 3D droplet takes ``"none"`` only.
        hoop_term: One of :data:`HOOP_TERMS`; default ``"analytic"``. Read by the ring
            droplet; the 3D droplet (no hoop term) takes ``"analytic"`` only.
    """

    dx_m: float | None = None
    sound_speed_m_s: float | None = None
    max_speed_factor: float = 2.0
    smoothing_ratio: float = 1.3
    delta: float = 0.1
    cfl: float = 0.25
    artificial_viscosity_alpha: float = 0.0
    contact_distance_m: float | None = None
    contact_stiffness_N_m: float | None = None
    contact_stiffness_factor: float = 1.0
    contact_damping_ratio: float = 0.5
    gravity_m_s2: float = 0.0
    neighbour_skin_ratio: float = 0.3
    distribution: str = "lattice"
    tensile_correction: str = "none"
    hoop_term: str = "analytic"

    def __post_init__(self) -> None:
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(
                f"distribution must be one of {', '.join(DISTRIBUTIONS)} "
                f"(got {self.distribution!r})"
            )
        for name, values in (
            ("tensile_correction", TENSILE_CORRECTIONS),
            ("hoop_term", HOOP_TERMS),
        ):
            if getattr(self, name) not in values:
                raise ValueError(
                    f"{name} must be one of {', '.join(values)} (got {getattr(self, name)!r})"
                )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None) -> SPHParameters:
        """Build from a mapping (e.g. the parsed ``[sph]`` table); unknown keys are errors.

        Args:
            values: Mapping of field names to values (``None`` or empty = all defaults).

        Returns:
            The parameters.
        """
        values = dict(values or {})
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown:
            raise KeyError(f"unknown [sph] parameter(s): {', '.join(unknown)}")
        named = ("distribution", "tensile_correction", "hoop_term")  # (option values are strings)
        conv = {k: (v if k in named or v is None else float(v)) for k, v in values.items()}
        return cls(**conv)

    def resolve(self, radius_m: float, speed_m_s: float, density_kg_m3: float) -> SPHParameters:
        """Return a copy with every derived default filled in.

        Args:
            radius_m: Droplet radius ``R0`` (m).
            speed_m_s: Impact speed ``U0`` (m/s).
            density_kg_m3: Liquid density ``rho0`` (kg/m^3).

        Returns:
            Parameters with no ``None`` left.
        """
        dx = self.dx_m if self.dx_m is not None else radius_m / 24.0
        c0 = (
            self.sound_speed_m_s
            if self.sound_speed_m_s is not None
            else 10.0 * self.max_speed_factor * abs(speed_m_s)
        )
        if dx <= 0.0 or c0 <= 0.0:
            raise ValueError("dx_m and sound_speed_m_s must be positive")
        mass = density_kg_m3 * dx**3
        law = ContactLaw.from_particles(
            dx,
            mass,
            c0,
            self.contact_stiffness_factor,
            self.contact_damping_ratio,
            self.contact_distance_m,
        )
        k = (
            self.contact_stiffness_N_m
            if self.contact_stiffness_N_m is not None
            else (law.stiffness_N_m)
        )
        return replace(
            self,
            dx_m=float(dx),
            sound_speed_m_s=float(c0),
            contact_distance_m=float(law.distance_m),
            contact_stiffness_N_m=float(k),
        )

    @property
    def is_resolved(self) -> bool:
        """Every derived default is filled in (:meth:`resolve` would change nothing)."""
        derived = (self.dx_m, self.sound_speed_m_s, self.contact_distance_m)
        return all(v is not None for v in (*derived, self.contact_stiffness_N_m))

    def first_contact_time_s(self, speed_m_s: float) -> float:
        """When the droplet first touches the face [s]: its lowest particles start one ``dx``
        above it (:meth:`sph.solver.DropletSolver.from_droplet`) and touch at the contact
        distance, ``(dx - d_c) / U0``; the one time origin of the SPH runs (resolved
        parameters).
        """
        if not self.is_resolved:
            raise ValueError("resolve() the parameters first")
        return (self.dx_m - self.contact_distance_m) / abs(speed_m_s)

    def contact_law(self, particle_mass_kg: float) -> ContactLaw:
        """The :class:`ContactLaw` of resolved parameters for particles of the given mass.

        Args:
            particle_mass_kg: Particle mass (kg).

        Returns:
            The law (``c_n = 2 zeta sqrt(k m)``).
        """
        if self.contact_distance_m is None or self.contact_stiffness_N_m is None:
            raise ValueError("resolve() the parameters first")
        k = float(self.contact_stiffness_N_m)
        c = 2.0 * self.contact_damping_ratio * math.sqrt(k * particle_mass_kg)
        return ContactLaw(float(self.contact_distance_m), k, c)
