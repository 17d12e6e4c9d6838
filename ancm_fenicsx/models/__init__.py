"""The models: what each adds to the substrate (a loading), in one registry.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``base``                the :class:`Loading` protocol, :class:`BaseLoading`, the context
``registry``            :data:`MODELS`: name -> :class:`Model` (loaded on first use)
``face_load``           ``ancm`` and ``ancm-rw``: a pressure on the undeformed face
``geometry_aware``      ``ancm-ga``: the analytical load on the deformed face
``sph_droplet``         ``sph``: the SPH droplet coupled two-way to the substrate (3D)
``sph_axisymmetric``    ``sph`` on the axisymmetric substrate: the ring droplet
======================= ==================================================================

Imported here: the names of ``registry``; the other modules (``base``, ``face_load``,
``geometry_aware``, ``sph_droplet``, ``sph_axisymmetric``) load dolfinx and are imported by
their path.
"""

from ancm_fenicsx.models import registry
from ancm_fenicsx.models.registry import *  # noqa: F403

__all__ = [*registry.__all__]
