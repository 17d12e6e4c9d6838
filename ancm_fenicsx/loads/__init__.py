"""Droplet-impact pressure loads p(r, t): the paper's analytical one and load tables.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``base``                :class:`PressureLoad`, the interface every load implements
``analytical``          the paper's eqs. (1)-(4), and a uniform-disk test load
``table``               load tables: read, interpolated and written in one place
``rigid_wall``          the rigid-wall SPH droplet's pressure as a load table
``case_load``           the load a case asks for, checked to stay on the face
======================= ==================================================================
"""

from ancm_fenicsx.loads import analytical, base, case_load, rigid_wall, table
from ancm_fenicsx.loads.analytical import *  # noqa: F403
from ancm_fenicsx.loads.base import *  # noqa: F403
from ancm_fenicsx.loads.case_load import *  # noqa: F403
from ancm_fenicsx.loads.rigid_wall import *  # noqa: F403
from ancm_fenicsx.loads.table import *  # noqa: F403

__all__ = [
    *analytical.__all__,
    *base.__all__,
    *case_load.__all__,
    *rigid_wall.__all__,
    *table.__all__,
]
