"""The axisymmetric SPH droplet: rings of particles in the meridian plane ``(r, z)``.

A second droplet geometry beside the 3D one, for normal impacts. The same Tait EOS,
delta-SPH, viscosity, kick-drift-kick integrator, time-step rule and
:class:`sph.SPHParameters` as the 3D droplet; the hoop terms of the continuity and momentum
equations, mirror particles across the axis and a 2D Wendland C2 kernel. Modules:

* :mod:`sph.axisymmetric.kernel` - the 2D Wendland C2 kernel,
* :mod:`sph.axisymmetric.equations` - continuity, momentum and viscosity with the hoop
  terms and the mirror particles,
* :mod:`sph.axisymmetric.droplet` - the initial droplet (concentric semicircular arcs),
* :mod:`sph.axisymmetric.solver` - :class:`AxisymmetricDropletSolver`,
* :mod:`sph.axisymmetric.support_lists` - the Verlet lists' entries within each pair's
  support, the lists the rate passes read,
* :mod:`sph.axisymmetric.contact` - ring / segment penalty contact,
* :mod:`sph.axisymmetric.rigid` - :func:`run_rigid_wall_axisymmetric`,
* :mod:`sph.axisymmetric.coupling` - :class:`SegmentCoupling`, the sub-cycling against a
  moving line of segments (the coupled model's face),
* :mod:`sph.axisymmetric.impact_analysis` - the rigid-wall force's early rise against Wagner's
  law, its ringing and the contact line's Mach number (numpy only; imported by its path).

See docs/sph_axisymmetric.md.
"""

from .contact import compute_segment_contact, flat_wall_line
from .coupling import SegmentCoupling
from .droplet import make_axisymmetric_droplet, semicircle_arcs
from .rigid import run_rigid_wall_axisymmetric
from .solver import AxisymmetricDropletSolver

__all__ = [
    "AxisymmetricDropletSolver",
    "SegmentCoupling",
    "compute_segment_contact",
    "flat_wall_line",
    "make_axisymmetric_droplet",
    "semicircle_arcs",
    "run_rigid_wall_axisymmetric",
]
