"""Parametric studies: sweeps of runs, study files, the applicability limit, convergence.

======================= ==================================================================
module                  responsibility
======================= ==================================================================
``spec``                :class:`RunSpec`, one run of a sweep, and its fingerprint
``sweep``               :func:`plan` and :func:`sweep`: resumable runs on sub-communicators
``study_file``          :class:`Study`, a study file (TOML) as run specs
``run``                 :func:`run_study`: a study"s runs, then its figures, table and limit
``comparison``          errors against SPH, the study table, the limit"s values
``limit``               the critical modulus and the error limits
``convergence``         observed order, Richardson extrapolation, GCI
======================= ==================================================================

Imported here: the names of ``convergence``, ``limit``, ``comparison``; the other modules
(``run``, ``spec``, ``study_file``, ``sweep``) load dolfinx and are imported by their path.
"""

from ancm_fenicsx.study.comparison import (
    ERROR_METRICS,
    MODEL_ORDER,
    agreement_limit,
    error_values,
    errors_against,
    limit_values,
    run_setting,
    table_rows,
    write_study_table,
)
from ancm_fenicsx.study.convergence import (
    SAFETY_FACTOR,
    GridConvergence,
    coarsest_converged,
    convergence_table,
    grid_convergence,
    reference_value,
)
from ancm_fenicsx.study.limit import (
    ERROR_TOLERANCE,
    METRICS,
    CriticalModulus,
    ErrorLimit,
    NoCrossingError,
    critical_modulus,
    elastic_numbers,
    error_at_elastic_number,
    error_limit,
    error_limits,
    initial_elevation,
    max_depression,
    modulus_at_elastic_number,
    probe_metric,
    probe_series,
)

__all__ = [
    "CriticalModulus",
    "ERROR_METRICS",
    "ERROR_TOLERANCE",
    "ErrorLimit",
    "GridConvergence",
    "METRICS",
    "MODEL_ORDER",
    "NoCrossingError",
    "SAFETY_FACTOR",
    "agreement_limit",
    "coarsest_converged",
    "convergence_table",
    "critical_modulus",
    "elastic_numbers",
    "error_at_elastic_number",
    "error_limit",
    "error_limits",
    "error_values",
    "errors_against",
    "grid_convergence",
    "initial_elevation",
    "limit_values",
    "max_depression",
    "modulus_at_elastic_number",
    "probe_metric",
    "probe_series",
    "reference_value",
    "run_setting",
    "table_rows",
    "write_study_table",
]
