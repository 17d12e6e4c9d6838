"""``ancm study`` end to end on a test-sized study (the axisymmetric pair, two moduli, 0.3 ms):
the runs, the paper's figures, the table, ``critical.json``, ``report.md`` and a
self-contained ``report.html``; then ``ancm report`` remakes them from the folder alone.
Every rank calls ``ancm study``, as under ``mpirun``; rank 0 alone ``ancm report``, a serial
command."""

from __future__ import annotations

import base64
import re

from ancm_fenicsx.cli import main
from tests.conftest import REPO, all_ranks_agree

STUDY = """
[study]
cases = ["{case}"]
models = ["ancm", "ancm-rw", "sph"]

[overrides]
"substrate.geometry" = "axisymmetric"
"load.rigid_wall_table" = "loads/rigid-wall-axisymmetric-R0_24.h5"
"sph.dx_m" = 1.25e-4
"run.end_time_s" = 3e-4
"run.output_times_s" = [1e-4, 2e-4]

[case_vary.case1]
E = [47400.0, 20000.0]
"""

#: the study's figures of a case-1-only study with the three models
FIGURES = (
    "fig02_loads.png",
    "fig04_force_case1.png",
    "fig06_displacement_case1.png",
    "fig09_force_sph.png",
    "fig10_force_ancm.png",
    "fig10rw_force_ancm-rw.png",
    "fig12_displacement_r1mm.png",
    "error_vs_E.png",
)


def _embedded_pngs(html: str) -> set[str]:
    """The names of the PNGs embedded in a report page (each a valid PNG)."""
    found = re.findall(r"<img alt='([^']+)' src='data:image/png;base64,([^']+)'", html)
    return {name for name, data in found if base64.b64decode(data).startswith(b"\x89PNG")}


def test_ancm_study_writes_its_report_and_ancm_report_remakes_it(shared_tmp, comm):
    study = shared_tmp / "study.toml"
    out = shared_tmp / "study"
    with all_ranks_agree(comm):
        if comm.rank == 0:
            study.write_text(STUDY.format(case=REPO / "cases" / "case1.toml"))
    assert main(["study", str(study), "--out", str(out), "--quiet"]) == 0
    with all_ranks_agree(comm):
        if comm.rank == 0:
            for name in (*FIGURES, "table.md", "critical.json", "report.md", "report.html"):
                assert (out / name).stat().st_size > 0, name
            html = (out / "report.html").read_text()
            assert "src='http" not in html and 'src="http' not in html  # self-contained
            shown = _embedded_pngs(html)
            assert set(FIGURES) <= shown, set(FIGURES) - shown
            report = (out / "report.md").read_text()
            assert report.index("## Answer") < report.index("## Critical moduli")
            assert "case1-E20000" in report and "complete" in report
            for name in ("report.html", "report.md", "fig12_displacement_r1mm.png"):
                (out / name).unlink()
    with all_ranks_agree(comm):  # ancm report is a serial command (no MPI): rank 0 runs it
        if comm.rank == 0:
            assert main(["report", str(out)]) == 0
            for name in ("report.html", "report.md", "fig12_displacement_r1mm.png"):
                assert (out / name).stat().st_size > 0, name
            assert _embedded_pngs((out / "report.html").read_text()) == shown
