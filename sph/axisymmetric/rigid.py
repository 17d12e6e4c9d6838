"""The axisymmetric droplet on a rigid flat wall: :func:`run_rigid_wall_axisymmetric`.

The sibling of :func:`sph.run_rigid_wall`, with the same arguments and the same
:class:`sph.RigidWallResult`. The wall is the line ``z = 0`` from the axis to ``r =
wall_half_width_m`` (default ``6 R0``) with nodes every ``wall_spacing_m`` (default ``2 dx``),
at rest, and the contact is :func:`sph.axisymmetric.contact.compute_segment_contact`. The
wall force is the total of the nodal forces along ``+z`` (whole rings), so the trapezoidal
impulse balances the droplet's axial momentum to round-off, as in 3D.

``on_step(time_s, wall_nodes_m, contact)`` receives the wall nodes as 3-vectors ``(r, 0, 0)``
(n, 3) and the :class:`sph.contact.ContactResult` whose ``nodal_force_N[:, 2]`` are the
nodes' whole-ring forces: what :class:`ancm_fenicsx.loads.rigid_wall.RingProjection` reads
from the 3D wall (``hypot(x, y)`` of the nodes is their radius ``r``); as in 3D the result is
one buffer filled in place every step.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np
import numpy.typing as npt

from ..contact import ContactResult
from ..rigid import RigidWallResult, _march_against_wall, _rigid_wall_parameters
from ..solver import SPHParameters
from .contact import compute_segment_contact, flat_wall_line
from .droplet import JITTER_SEED
from .solver import AxisymmetricDropletSolver

__all__ = ["run_rigid_wall_axisymmetric"]


def run_rigid_wall_axisymmetric(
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
    smoothing: str = "adaptive",
    packing_seed: int = JITTER_SEED,
    **overrides: Any,
) -> RigidWallResult:
    """Run the axisymmetric droplet against the rigid wall ``z = 0`` (module docstring).

    Args:
        radius_m, speed_m_s, density_kg_m3, kinematic_viscosity_m2_s, dx_m, end_time_s,
            params, max_steps, overrides: As :func:`sph.run_rigid_wall`.
        wall_half_width_m: Radial extent of the wall line (m), default ``6 R0``.
        wall_spacing_m: Node spacing of the wall line (m), default ``2 dx``.
        on_step: Called as ``on_step(time_s, wall_nodes_m, contact)`` at ``t = 0`` and after
            every step (module docstring).
        smoothing: The rings' smoothing lengths, one of
            :data:`sph.axisymmetric.solver.SMOOTHING_OPTIONS`.
        packing_seed: The initial droplet's jitter seed (default the package's droplet,
            :func:`sph.axisymmetric.droplet.make_axisymmetric_droplet`).

    Returns:
        The :class:`sph.RigidWallResult` (``force_vector_N`` has zero ``x, y``: the
        resultant of ring loads is axial).
    """
    p = _rigid_wall_parameters(params, dx_m, overrides)
    t_start = time.perf_counter()
    solver = AxisymmetricDropletSolver.from_droplet(
        radius_m,
        speed_m_s,
        density_kg_m3,
        kinematic_viscosity_m2_s,
        p,
        smoothing=smoothing,
        packing_seed=packing_seed,
    )
    law, m_ref = solver.contact_law, solver.reference_mass_kg
    extent = 6.0 * radius_m if wall_half_width_m is None else float(wall_half_width_m)
    spacing = 2.0 * solver.dx_m if wall_spacing_m is None else float(wall_spacing_m)
    nodes = flat_wall_line(extent, spacing, 0.0)
    nodes3 = np.column_stack([nodes[:, 0], np.zeros(len(nodes)), nodes[:, 1]])
    contact = ContactResult.empty(solver.n_particles, nodes.shape[0])  # filled in place
    node_v = np.zeros_like(nodes)

    def contact_force(
        x: npt.NDArray[np.float64], v: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        res = compute_segment_contact(x, v, solver.mass_kg, nodes, node_v, law, m_ref, contact)
        return res.particle_force_N

    return _march_against_wall(
        solver, contact_force, contact, nodes3, end_time_s, max_steps, on_step, speed_m_s, t_start
    )
