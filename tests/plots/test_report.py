"""``ancm report`` on a synthetic study folder: the runs rebuilt from their folders, every
figure remade, ``report.md`` and a self-contained ``report.html`` listing each figure and table
it holds. Serial: the report is rank 0's."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import pytest

from ancm_fenicsx.study.report import load_study, run_status
from tests.conftest import REPO
from tests.plots.synthetic import MODULI_PA, make_study

pytestmark = pytest.mark.serial  # the report is written on rank 0 alone

#: what ``ancm report`` writes for a study of the four models at three moduli
EXPECTED = (
    "fig04_force_case1.png",
    "fig05_von_mises_case1.png",
    "fig06_displacement_case1.png",
    "fig09_force_sph.png",
    "fig10_force_ancm.png",
    "fig10rw_force_ancm-rw.png",
    "fig10ga_force_ancm-ga.png",
    "fig11_displacement_sections.png",
    "fig12_displacement_r1mm.png",
    "error_vs_E.png",
    "limit.png",
    "limit_ancm-rw.png",
    "limit_ancm-ga.png",
    "table.csv",
    "table.md",
    "critical.json",
    "report.md",
    "report.html",
)

_RUN = """
import sys
from ancm_fenicsx.cli import main
code = main(["report", sys.argv[1]])
heavy = [m for m in ("dolfinx", "numba") if m in sys.modules]
print("HEAVY", heavy)
sys.exit(code)
"""


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    """The synthetic study after ``ancm report`` (a subprocess: its imports are its own)."""
    out = make_study(tmp_path_factory.mktemp("study"))
    proc = subprocess.run(
        [sys.executable, "-c", _RUN, str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env={"PYTHONPATH": str(REPO), "MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"},
    )
    return out, proc


def test_ancm_report_writes_everything_without_dolfinx_or_numba(reported):
    out, proc = reported
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "HEAVY []" in proc.stdout, proc.stdout[-500:]
    missing = [name for name in EXPECTED if not (out / name).is_file()]
    assert missing == []


def test_the_html_holds_every_figure_and_table_it_lists(reported):
    out, _ = reported
    page = (out / "report.html").read_text()
    listed = re.findall(r"<li><a href='#([\w-]+)'>", page)
    figures = [i for i in listed if i.startswith("figure-")]
    tables = [i for i in listed if i.startswith("table-")]
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(figures) == len(pngs) == 13
    for ident in figures:
        m = re.search(
            rf"<figure id='{ident}'><img alt='([^']+)' src='data:image/png;base64,([^']+)'", page
        )
        assert m, ident
        assert base64.b64decode(m.group(2)) == (out / m.group(1)).read_bytes()
    assert {"table-critical", "table-errors", "table-runs", "table-settings"} <= set(tables)
    for ident in tables:
        m = re.search(rf"<table id='{ident}'><tr>(<th>.*?</th>)+</tr>(.*?)</table>", page)
        assert m and m.group(2).startswith("<tr><td>"), ident
    assert "src='http" not in page and "<link" not in page  # self-contained
    md = (out / "report.md").read_text()
    assert all(f"]({name})" in md for name in pngs)


def test_the_answer_comes_first_and_the_runs_have_their_status(reported):
    out, _ = reported
    page = (out / "report.html").read_text()
    order = [
        page.index(h)
        for h in (
            "<h2>Answer",
            "<h2>Critical",
            "<h2>Errors",
            "<h2>Figures",
            "<h2>Runs",
            "<h2>Settings",
        )
    ]
    assert order == sorted(order)
    critical = json.loads((out / "critical.json").read_text())
    assert set(critical) == {"ancm", "ancm-rw", "ancm-ga"}
    runs = re.search(r"<table id='table-runs'>(.*?)</table>", page).group(1)
    assert (
        "<td>case1-E2000-ancm</td><td>ANCM</td><td>2,000</td><td>interrupted</td><td>24</td>"
        in runs
    )
    assert runs.count("<td>complete</td>") == 4 * len(MODULI_PA)


def test_load_study_rebuilds_each_run_from_its_folder(tmp_path):
    groups = load_study(make_study(tmp_path))
    assert list(groups) == ["case1-E2000", "case1-E4740", "case1-E12000", "case1-E47400"]
    assert sorted(groups["case1-E4740"]) == ["ancm", "ancm-ga", "ancm-rw", "sph"]
    r = groups["case1-E4740"]["ancm-rw"]
    assert (r.name, r.spec.case.droplet.radius_m, r.youngs_modulus_Pa) == (
        "case1-E4740-ancm-rw",
        1.5e-3,
        4740.0,
    )
    assert run_status(groups["case1-E2000"]["ancm"]) == ("interrupted", 24.0)
    assert run_status(r)[0] == "complete"
