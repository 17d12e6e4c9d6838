"""Parametric studies: sweeps of runs, study files, the applicability limit, convergence.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``spec``                :class:`RunSpec`, one run of a sweep, and its fingerprint
``sweep``               :func:`plan` and :func:`sweep`: resumable runs on sub-communicators
``study_file``          :class:`Study`, a study file (TOML) as run specs
``run``                 :func:`run_study`: a study's runs, then its figures, table and limit
``comparison``          errors against SPH, the study table, the limit's values
``figures``             a study's figures from its runs (or from ``critical.json``)
``report``              ``report.md`` and a self-contained ``report.html`` of a study
``limit``               the critical modulus and the error limits
``convergence``         observed order, Richardson extrapolation, GCI
``joint``               the joint convergence of droplet and mesh on the axisymmetric pair
``joint_report``        its JSON, markdown table and figure
``front``               the depression front at a probe: what sets the initial elevation
``error_bar``           the 10 % limit with its resolution and GCI bars
======================= ==================================================================

Imported here: the names of ``convergence``, ``limit``, ``comparison``; the other modules
(``run``, ``spec``, ``study_file``, ``sweep``) load dolfinx and are imported by their path, as
are ``joint``, ``joint_report``, ``front`` and ``error_bar``.
"""

from ancm_fenicsx.study import comparison, convergence, limit
from ancm_fenicsx.study.comparison import *  # noqa: F403
from ancm_fenicsx.study.convergence import *  # noqa: F403
from ancm_fenicsx.study.limit import *  # noqa: F403

__all__ = [*comparison.__all__, *convergence.__all__, *limit.__all__]
