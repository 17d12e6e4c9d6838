"""The axisymmetric droplet solver: the 3D :class:`sph.DropletSolver` with ring particles.

:class:`AxisymmetricDropletSolver` inherits the 3D solver's state, kick-drift-kick stepping
(:mod:`sph.integrator`), time-step rule (:meth:`~sph.DropletSolver.compute_dt`), Verlet
lists (:class:`sph.nnps.VerletLists`, here on points ``(r, 0, z)``: one cell thick in ``y``),
checkpoints and diagnostics; it replaces the two rate passes by the axisymmetric ones
(:mod:`sph.axisymmetric.equations`) and reflects a particle that drifted across the axis.
Positions are ``(r, 0, z)``, velocities ``(v_r, 0, v_z)``, masses are ring masses, so
``momentum_kg_m_s()[2]`` and ``kinetic_energy_J()`` are the droplet's axial momentum and
kinetic energy (the first component of ``momentum_kg_m_s()`` is not a momentum).

The contact law (:attr:`contact_law`) is that of a 3D particle of mass ``rho0 dx^3``
(:attr:`reference_mass_kg`), weighted per ring by :mod:`sph.axisymmetric.contact`; its
stable step is the 3D one (the ring oscillators have the same frequency).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from ..droplet import ParticleSet
from ..equations import pressures_into
from ..parameters import HOOP_TERMS, TENSILE_CORRECTIONS
from ..solver import DropletSolver, SPHParameters
from ..threads import sized_call
from .droplet import JITTER_SEED, make_axisymmetric_droplet
from .equations import (
    AxisymmetricConstants,
    continuity_rates_into,
    momentum_rates_into,
    reflect_at_axis,
    smoothing_lengths_into,
)
from .support_lists import SUPPORT_SKIN_RATIO, SupportLists

__all__ = ["AxisymmetricDropletSolver", "SMOOTHING_OPTIONS"]

#: ``smoothing`` values: ``"adaptive"``, ``h_i = min(eta sqrt(A_i), eta dx)`` with the ring's
#: meridian area ``A_i`` (docs/sph_axisymmetric.md); ``"fixed"``, ``h = eta dx`` for all.
SMOOTHING_OPTIONS = ("adaptive", "fixed")


class AxisymmetricDropletSolver(DropletSolver):
    """Weakly-compressible SPH droplet in the meridian plane (rings of particles).

    Attributes (besides those of :class:`sph.DropletSolver`):
        reference_mass_kg: ``rho0 dx^3``, the 3D particle whose contact law the rings use.
        n_reflected: Particles reflected at the axis so far.
        smoothing: One of :data:`SMOOTHING_OPTIONS`.
        h_i_m: Each ring's smoothing length of the last rate pass (m), storage order.
    """

    #: a checkpoint also holds the rings' smoothing lengths: the time step after a restart
    #: reads the last rate pass's ``h_i`` (:meth:`_limiting_h_m`)
    _STATE_ARRAYS = (*DropletSolver._STATE_ARRAYS, "h_i_m")
    TENSILE_CORRECTIONS = TENSILE_CORRECTIONS
    HOOP_TERMS = HOOP_TERMS

    def __init__(
        self,
        particles: ParticleSet,
        density_kg_m3: float,
        kinematic_viscosity_m2_s: float,
        params: SPHParameters,
        smoothing: str = "adaptive",
    ) -> None:
        """Create the solver from an initial ring set (positions ``(r, 0, z)``, ``r > 0``).

        Args:
            particles: Initial state (copied).
            density_kg_m3: Reference density ``rho0`` (kg/m^3).
            kinematic_viscosity_m2_s: Kinematic viscosity (m^2/s).
            params: Resolved parameters (:meth:`sph.SPHParameters.resolve`).
            smoothing: One of :data:`SMOOTHING_OPTIONS`.
        """
        x = np.asarray(particles.x_m)
        if np.any(x[:, 0] <= 0.0) or np.any(x[:, 1] != 0.0):
            raise ValueError("axisymmetric particles need r > 0 and y = 0")
        if smoothing not in SMOOTHING_OPTIONS:
            raise ValueError(f"smoothing must be one of {SMOOTHING_OPTIONS}, not {smoothing!r}")
        self.smoothing = smoothing
        self.h_i_m = np.full(x.shape[0], params.smoothing_ratio * float(params.dx_m or 0.0))
        self._axi = AxisymmetricConstants(
            params.smoothing_ratio * float(params.dx_m or 0.0),
            float(params.sound_speed_m_s or 0.0),
            kinematic_viscosity_m2_s,
            params.delta,
            params.artificial_viscosity_alpha,
            params.hoop_term,
        )
        self._cut_tension = params.tensile_correction == "pressure-cutoff"
        self.n_reflected = 0
        super().__init__(particles, density_kg_m3, kinematic_viscosity_m2_s, params)
        self._support = SupportLists(self.n_particles, SUPPORT_SKIN_RATIO * self.h_m)
        self.reference_mass_kg = self.rho0_kg_m3 * self.dx_m**3
        self.contact_law = params.contact_law(self.reference_mass_kg)
        self._contact_dt_s = self.contact_law.stable_time_step_s(self.reference_mass_kg)

    @classmethod
    def from_droplet(
        cls,
        radius_m: float,
        speed_m_s: float,
        density_kg_m3: float,
        kinematic_viscosity_m2_s: float,
        params: SPHParameters | None = None,
        gap_m: float | None = None,
        smoothing: str = "adaptive",
        packing_seed: int = JITTER_SEED,
    ) -> AxisymmetricDropletSolver:
        """The droplet of :func:`sph.axisymmetric.droplet.make_axisymmetric_droplet`.

        ``params.distribution`` is not read: the axisymmetric droplet has one distribution.

        Args:
            radius_m: Droplet radius ``R0`` (m).
            speed_m_s: Impact speed ``U0`` (m/s), along ``+z``.
            density_kg_m3: Liquid density (kg/m^3).
            kinematic_viscosity_m2_s: Kinematic viscosity (m^2/s).
            params: Numerical parameters (defaults derived from ``R0`` and ``U0``).
            gap_m: Distance of the particle nearest the wall to ``z = 0`` (m), default ``dx``.
            smoothing: One of :data:`SMOOTHING_OPTIONS`.
            packing_seed: The initial droplet's jitter seed (``make_axisymmetric_droplet``).
        """
        p = params or SPHParameters()
        if not p.is_resolved:  # (a case's parameters come resolved: sph.parameters)
            p = p.resolve(radius_m, speed_m_s, density_kg_m3)
        assert p.dx_m is not None
        particles = make_axisymmetric_droplet(
            radius_m, p.dx_m, speed_m_s, density_kg_m3, gap_m, p.smoothing_ratio, packing_seed
        )
        return cls(particles, density_kg_m3, kinematic_viscosity_m2_s, p, smoothing)

    def _update_smoothing_lengths(self) -> None:
        """``h_i`` of the current state (after any list build: storage order)."""
        if self.smoothing == "fixed":
            self.h_i_m[:] = self.h_m
            return
        r = self.params.smoothing_ratio
        smoothing_lengths_into(self.x_m, self.rho_kg_m3, self.mass_kg, r, self.h_m, self.h_i_m)

    def _density_rate(self) -> None:
        """First pass at the drifted positions (reflecting any particle with ``r < 0``)."""
        self.n_reflected += reflect_at_axis(self.x_m, self.v_m_s)
        self._ensure_neighbours()
        self._update_smoothing_lengths()
        nbr, count = self._support.lists_for(self.x_m, self.h_i_m, self._lists)
        continuity_rates_into(
            self.x_m,
            self.v_m_s,
            self.rho_kg_m3,
            self.mass_kg,
            nbr,
            count,
            self.h_i_m,
            self._axi,
            self.drho_kg_m3_s,
        )
        self._pairs_fresh = True

    def compute_rates(self, external_force_N: npt.NDArray[np.float64] | None = None) -> None:
        """Acceleration at the current state: ``fluid + F_ext / m + g e_z``.

        Args:
            external_force_N: Force on each ring (N), shape (N, 3) as ``(F_r, 0, F_z)``, in
                the current storage order; ``None`` = zero.
        """
        self._set_external_force(external_force_N)
        if not self._pairs_fresh:
            self._ensure_neighbours()
        self._update_smoothing_lengths()  # (of the updated densities)
        sized_call(
            self._p.shape[0], pressures_into, self.rho_kg_m3, self.rho0_kg_m3, self.c0_m_s,
            self._p,
        )  # fmt: skip
        if self._cut_tension:  # (tensile_correction = "pressure-cutoff": the force of max(p, 0))
            np.maximum(self._p, 0.0, out=self._p)
        nbr, count = self._support.lists_for(self.x_m, self.h_i_m, self._lists)
        momentum_rates_into(
            self.x_m,
            self.v_m_s,
            self.rho_kg_m3,
            self._p,
            self.mass_kg,
            nbr,
            count,
            self.h_i_m,
            self._axi,
            self.acc_m_s2,
        )
        self._add_external_force(external_force_N is not None)

    def restore_state(self, saved: Mapping[str, npt.NDArray[Any]]) -> None:
        """:meth:`sph.DropletSolver.restore_state`; the support lists are filtered again."""
        super().restore_state(saved)
        self._support.invalidate()

    @property
    def n_support_filterings(self) -> int:
        """How often the rate passes' lists were filtered by ``h_ij``
        (:mod:`sph.axisymmetric.support_lists`)."""
        return self._support.n_filterings

    def _limiting_h_m(self) -> float:
        """The smallest ``h_i`` (m): the time-step limits are those of the finest ring."""
        return float(self.h_i_m.min())

    def density_rate_now(self) -> npt.NDArray[np.float64]:
        """``d rho / dt`` at the current state (kg/m^3/s), storage order (a copy; for checks)."""
        self._pairs_fresh = False
        self._density_rate()
        return self.drho_kg_m3_s.copy()
