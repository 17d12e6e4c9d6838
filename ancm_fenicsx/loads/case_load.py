"""The pressure load a case asks for (``[load] model``), checked to stay on the face."""

from __future__ import annotations

from ancm_fenicsx.loads.analytical import AnalyticalLoad
from ancm_fenicsx.loads.base import PressureLoad
from ancm_fenicsx.loads.table import TabulatedLoad, rigid_wall_load

__all__ = ["case_pressure_load"]


def case_pressure_load(case) -> PressureLoad:
    """The pressure load of a resolved case's ``[load]``, checked to stay on the face.

    The load must stay inside the impact face's half-width and inside the uniform in-plane
    region of the mesh (``[substrate] grading_start_m``) up to ``[run] end_time_s``; so must
    the probes.

    Raises:
        CaseError: the table cannot be read, or the load or a probe leaves that region.
    """
    from ancm_fenicsx.config import CaseError

    model = case.load.model
    if model == "analytical":
        load: PressureLoad = AnalyticalLoad.from_case(case)
    else:
        key = "table_path" if model == "table" else "rigid_wall_table"
        try:
            if model == "table":
                load = TabulatedLoad.from_file(case.load.table_path)
            else:
                load = rigid_wall_load(case.load.rigid_wall_table, case.droplet)
        except (OSError, ValueError, KeyError) as err:
            raise CaseError(f"{case.source}: [load] {key}: {err}") from None
    s, t_end = case.substrate, case.run.end_time_s
    half = 0.5 * min(s.length_m, s.width_m)
    reach = load.max_support_radius_m(t_end)
    if reach >= half:
        raise CaseError(
            f"{case.source}: the load reaches r = {reach:.4g} m by t = {t_end:.4g} s, beyond "
            f"the substrate's half-width {half:.4g} m: enlarge the substrate or end the load"
        )
    start = s.grading_start_m
    if reach > start:
        raise CaseError(
            f"{case.source}: [substrate] grading_start_m = {start!r}: the load reaches "
            f"r = {reach:.4g} m by t = {t_end:.4g} s, where the in-plane elements would already "
            "be coarser than h_top_m: start the grading beyond the wetted radius"
        )
    probes = max(case.run.probe_radii_m, default=0.0)
    if probes > start:
        raise CaseError(
            f"{case.source}: [substrate] grading_start_m = {start!r}: a probe sits at "
            f"r = {probes:.4g} m, in the graded region"
        )
    return load
