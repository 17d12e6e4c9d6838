"""Droplet-impact pressure loads p(r, t): the paper"s analytical one and load tables.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``base``                :class:`PressureLoad`, the interface every load implements
``analytical``          the paper"s eqs. (1)-(4), and a uniform-disk test load
``table``               load tables: read, interpolated and written in one place
``rigid_wall``          the rigid-wall SPH droplet"s pressure as a load table
``case_load``           the load a case asks for, checked to stay on the face
======================= ==================================================================
"""

from ancm_fenicsx.loads.analytical import (
    FORCE_COEFF_A,
    FORCE_COEFF_B,
    AnalyticalLoad,
    UniformDiskLoad,
    force_nondim,
    pressure_eq1,
    pressure_eq2,
    pressure_nondim,
    r_max_nondim,
)
from ancm_fenicsx.loads.base import PressureLoad
from ancm_fenicsx.loads.case_load import case_pressure_load
from ancm_fenicsx.loads.rigid_wall import (
    RingProjection,
    make_rigid_wall_table,
    write_rigid_wall_table,
)
from ancm_fenicsx.loads.table import TabulatedLoad, rigid_wall_load, write_load_table

__all__ = [
    "AnalyticalLoad",
    "FORCE_COEFF_A",
    "FORCE_COEFF_B",
    "PressureLoad",
    "RingProjection",
    "TabulatedLoad",
    "UniformDiskLoad",
    "case_pressure_load",
    "force_nondim",
    "make_rigid_wall_table",
    "pressure_eq1",
    "pressure_eq2",
    "pressure_nondim",
    "r_max_nondim",
    "rigid_wall_load",
    "write_load_table",
    "write_rigid_wall_table",
]
