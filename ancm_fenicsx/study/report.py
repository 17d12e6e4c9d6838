"""A study on one page: ``report.md`` and a self-contained ``report.html`` (figures embedded).

The report gives the answer first (the critical moduli of ``critical.json``), then the
critical-modulus table, the error table (``table.csv``), the figures in the paper's order
(:data:`FIGURES`, those present in the folder), the runs' status with their wall times
(``summary.json``) and the settings the study ran with (the runs' ``spec.json``: the keys
common to every run, then those that vary). ``report.html`` opens in a browser without a
server: its figures are base64 PNGs.

``ancm report RESULTS_DIR`` (:func:`main`) rebuilds the runs of an existing study folder
(:func:`load_study`: each run's ``spec.json`` holds its model and case parameters), remakes the
figures (:func:`~ancm_fenicsx.study.figures.make_figures`, without Fig. 2, whose loads import
numba: a ``fig02_loads.png`` there is kept) and writes the report; a folder without its runs
(only ``table.csv`` and ``critical.json``) gets the figures ``critical.json`` holds the
numbers of (:func:`~ancm_fenicsx.study.figures.figures_from_critical`). No dolfinx, no numba.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ancm_fenicsx.io.results import DETERMINISTIC_FAILURES, RunResult

__all__ = [
    "FIGURES",
    "StoredCase",
    "StoredSpec",
    "load_study",
    "main",
    "read_table_csv",
    "report_blocks",
    "run_status",
    "write_report",
    "write_settings",
]


#: the report's figures in the paper's order: (file-name pattern, caption)
FIGURES = (
    ("fig02_loads.png", "Fig. 2: the two loads p(r, t) in one colour scale, and their forces"),
    ("fig04_force_case1.png", "Fig. 4: contact force of the first case, each model a panel"),
    ("fig05_von_mises_case1.png", "Fig. 5: von Mises stress on the y-z plane, first case"),
    ("fig06_displacement_case1.png", "Fig. 6: u_z at the probe radii, first case"),
    ("fig09_force_sph.png", "Fig. 9: SPH contact force, a panel per case"),
    ("fig10_force_ancm.png", "Fig. 10: ANCM surface force, a panel per case"),
    ("fig10*_force_*.png", "Fig. 10 for another ANCM variant"),
    ("fig11_displacement_sections.png", "Fig. 11: u_z on the y-z plane at the last output"),
    ("fig12_displacement_r1mm.png", "Fig. 12: u_z at r = 1.0 mm, a row per case"),
    ("error_vs_E.png", "Error against SPH per metric, with the 10 % line and critical moduli"),
    ("limit.png", "The paper's criterion, ANCM against SPH"),
    ("limit_*.png", "The paper's criterion for another ANCM variant"),
)


class _Section(dict):
    """One case section of a stored run, read as attributes or items."""

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None


class StoredCase:
    """A run's case parameters as ``spec.json`` stored them (``{"section.key": value}``),
    read as ``case.droplet.radius_m``: what the figures and tables read of a case."""

    def __init__(self, flat: dict[str, Any]):
        self._flat = dict(flat)
        self._sections: dict[str, _Section] = {}
        for key, value in flat.items():
            section, _, name = key.partition(".")
            self._sections.setdefault(section, _Section())[name] = value

    def __getattr__(self, section: str) -> _Section:
        if section.startswith("_"):
            raise AttributeError(section)
        return self._sections.get(section, _Section())

    def __getitem__(self, section: str) -> _Section:
        return getattr(self, section)

    def flat(self) -> dict[str, Any]:
        return dict(self._flat)


@dataclass(frozen=True)
class StoredSpec:
    """A finished run's :class:`~ancm_fenicsx.study.spec.RunSpec`, rebuilt from its folder."""

    label: str
    model: str
    case: StoredCase

    @property
    def name(self) -> str:
        return f"{self.label}-{self.model}"


def _natural(text: str) -> list:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", text)]


def load_study(results_dir: str | Path) -> dict[str, dict[str, RunResult]]:
    """The runs of a study folder, ``{label: {model: RunResult}}``: every sub-folder with a
    ``spec.json`` (its model and case) and a ``history.h5``; labels in the study's order
    (``study.json``'s ``labels``; others after them in natural order)."""
    groups: dict[str, dict[str, RunResult]] = {}
    settings = Path(results_dir) / "study.json"
    order = json.loads(settings.read_text()).get("labels", []) if settings.is_file() else []
    for spec_path in sorted(Path(results_dir).glob("*/spec.json"), key=lambda p: _natural(str(p))):
        folder = spec_path.parent
        if not (folder / "history.h5").is_file():
            continue
        spec = json.loads(spec_path.read_text())
        model = spec["model"]
        label = folder.name.removesuffix(f"-{model}")
        stored = StoredSpec(label, model, StoredCase(spec.get("case", {})))
        groups.setdefault(label, {})[model] = RunResult(stored, folder)
    rank = {label: k for k, label in enumerate(order)}
    keys = sorted(groups, key=lambda k: (rank.get(k, len(rank)), _natural(k)))
    return {k: groups[k] for k in keys}


def run_status(r: RunResult) -> tuple[str, float | None]:
    """``("complete" | "interrupted" | "failed: <status>", wall time [s] or None)``."""
    s = r.summary
    wall = s.get("wall_time_s")
    if s.get("complete"):
        return "complete", wall
    status = s.get("status", "")
    if status in DETERMINISTIC_FAILURES or status == "write-error":
        return f"failed: {status}", wall
    plain = status in ("", "interrupted", "incomplete")
    return "interrupted" + ("" if plain else f": {status}"), wall


# ---------------------------------------------------------------------------------------------
# the report as blocks: ("h", level, text), ("p", text), ("table", id, header, rows),
# ("figure", id, path, caption)


def read_table_csv(path: str | Path) -> list[dict[str, Any]]:
    """``table.csv`` back into :func:`~ancm_fenicsx.study.comparison.table_rows` rows."""

    def value(text: str) -> Any:
        if text in ("True", "False"):
            return text == "True"
        try:
            return float(text)
        except ValueError:
            return text

    with Path(path).open(newline="") as f:
        return [{k: value(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _pa(x: float | None) -> str:
    return "-" if x is None else f"{x:,.0f} Pa"


def _answer(critical: dict) -> list:
    """The answer: per variant, where each error passes 10 % and the paper's crossing."""
    if not critical:
        return [("p", "No critical modulus: the study has no ANCM variant and SPH at two moduli.")]
    from ancm_fenicsx.study.comparison import ERROR_METRICS

    items = []
    for variant, c in critical.items():
        limits = c.get("error_limits", {})
        passed = [
            f"{ERROR_METRICS.get(m, m)}: {_pa(v['E_limit_Pa'])}"
            for m, v in limits.items()
            if isinstance(v, dict) and v.get("E_limit_Pa")
        ]
        crossing = c.get("initial_elevation", {}).get("E_crit_Pa")
        down_to = c.get("within_10_percent_of_sph_down_to_E_Pa")
        text = (
            f"**{variant.upper()}**: its error against SPH crosses 10 % at "
            + ("; ".join(passed) if passed else "no sampled bracket of any metric")
            + ". The paper's criterion (initial elevation at r = 1.0 mm) crosses SPH "
            + (f"at {_pa(crossing)}" if crossing else "nowhere in the sampled range")
            + ". Within 10 % of SPH in peak force and r = 1.0 mm L2 "
            + (f"down to {_pa(down_to)}." if down_to else "at no sampled modulus.")
        )
        items.append(("p", text))
    items.append(("p", "The paper's critical modulus: 10,000 Pa (section 3.2.3)."))
    return items


def _critical_table(critical: dict) -> tuple:
    header = ["variant", "metric", "status", "critical E", "bracket", "rho U0^2 / E"]
    rows = []
    for variant, c in critical.items():
        for metric, v in c.get("error_limits", {}).items():
            if not isinstance(v, dict):
                continue
            br = v.get("bracket_Pa")
            en = (v.get("elastic_numbers") or {}).get("rho_U0^2/E")
            rows.append(
                [
                    variant.upper(),
                    metric,
                    v.get("status", ""),
                    _pa(v.get("E_limit_Pa")),
                    f"{br[0]:,.0f} - {br[1]:,.0f} Pa" if br else "-",
                    f"{en:.3f}" if en else "-",
                ]
            )
    return ("table", "table-critical", header, rows)


def _runs_table(groups: dict[str, dict[str, RunResult]]) -> tuple:
    header = ["run", "model", "E [Pa]", "status", "wall time [s]", "steps"]
    rows = []
    for g in groups.values():
        for r in g.values():
            status, wall = run_status(r)
            e = getattr(r.spec.case.substrate, "youngs_modulus_Pa", None)
            rows.append(
                [
                    r.name,
                    r.model.upper(),
                    f"{e:,.0f}" if e is not None else "-",
                    status,
                    f"{wall:.0f}" if wall is not None else "-",
                    str(r.summary.get("n_steps", "-")),
                ]
            )
    return ("table", "table-runs", header, rows)


def _settings_tables(groups: dict[str, dict[str, RunResult]], settings: dict | None) -> list:
    out: list = []
    if settings:
        out.append(
            (
                "table",
                "table-study",
                ["study setting", "value"],
                [[k, json.dumps(v)] for k, v in settings.items()],
            )
        )
    runs = [r for g in groups.values() for r in g.values()]
    if not runs:
        return out
    flats = {r.name: r.spec.case.flat() for r in runs}
    keys = sorted({k for f in flats.values() for k in f})
    common, varying = [], []
    for k in keys:
        values = {json.dumps(f.get(k)) for f in flats.values()}
        (common if len(values) == 1 else varying).append(k)
    first = next(iter(flats.values()))
    out.append(
        (
            "table",
            "table-settings",
            ["case parameter", "value (every run)"],
            [[k, json.dumps(first.get(k))] for k in common],
        )
    )
    if varying:
        out.append(
            (
                "table",
                "table-varying",
                ["run", *varying],
                [[n, *(json.dumps(f.get(k)) for k in varying)] for n, f in flats.items()],
            )
        )
    return out


def _figure_paths(out: Path) -> list[tuple[Path, str]]:
    seen, found = set(), []
    for pattern, caption in FIGURES:
        for p in sorted(out.glob(pattern)):
            if p.name not in seen:
                seen.add(p.name)
                found.append((p, caption))
    return found


def report_blocks(
    out: Path,
    groups: dict[str, dict[str, RunResult]],
    critical: dict,
    table: Sequence[dict[str, Any]],
    settings: dict | None = None,
) -> list:
    """The report's content, in order, as blocks both renderers read."""
    from ancm_fenicsx.study.comparison import table_cells

    blocks: list = [("h", 1, f"Study report: {out.resolve().name}"), ("h", 2, "Answer")]
    blocks += _answer(critical)
    blocks += [("h", 2, "Critical moduli"), _critical_table(critical)]
    header, cells = table_cells(list(table))
    blocks += [("h", 2, "Errors against SPH"), ("table", "table-errors", header, cells)]
    blocks.append(("h", 2, "Figures"))
    for k, (path, caption) in enumerate(_figure_paths(out)):
        blocks.append(("figure", f"figure-{k + 1}", path, f"{caption} ({path.name})"))
    blocks.append(("h", 2, "Runs"))
    blocks.append(_runs_table(groups) if groups else ("p", "No run folders in this folder."))
    blocks += [("h", 2, "Settings"), *_settings_tables(groups, settings)]
    return blocks


def _md(blocks: list, out: Path) -> str:
    lines = []
    for b in blocks:
        if b[0] == "h":
            lines += ["#" * b[1] + " " + b[2], ""]
        elif b[0] == "p":
            lines += [b[1], ""]
        elif b[0] == "table":
            _, _, header, rows = b
            lines.append("| " + " | ".join(header) + " |")
            lines.append("|" + "|".join("---" for _ in header) + "|")
            lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
            lines.append("")
        else:
            _, _, path, caption = b
            lines += [f"![{caption}]({path.relative_to(out).as_posix()})", "", f"*{caption}*", ""]
    return "\n".join(lines)


_CSS = (
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse;font-size:12px;margin:0.5em 0 1.5em}"
    "td,th{border:1px solid #bbb;padding:2px 6px;text-align:left}th{background:#eee}"
    "figure{margin:1em 0}img{max-width:100%}figcaption{font-size:13px;color:#444}"
)


def _inline(text: str) -> str:
    return re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", html.escape(text))


def _html(blocks: list) -> str:
    listed = [b for b in blocks if b[0] in ("table", "figure")]
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><style>{_CSS}</style>"]
    parts.append(f"<title>{html.escape(blocks[0][2])}</title></head><body>")
    contents = "".join(f"<li><a href='#{b[1]}'>{b[1]}</a></li>" for b in listed)
    for b in blocks:
        if b[0] == "h":
            parts.append(f"<h{b[1]}>{html.escape(b[2])}</h{b[1]}>")
            if b[1] == 1:
                parts.append(f"<nav><ul id='contents'>{contents}</ul></nav>")
        elif b[0] == "p":
            parts.append(f"<p>{_inline(b[1])}</p>")
        elif b[0] == "table":
            _, ident, header, rows = b
            head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
            body = "".join(
                "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
                for row in rows
            )
            parts.append(f"<table id='{ident}'><tr>{head}</tr>{body}</table>")
        else:
            _, ident, path, caption = b
            data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
            parts.append(
                f"<figure id='{ident}'><img alt='{html.escape(path.name)}' "
                f"src='data:image/png;base64,{data}'><figcaption>{html.escape(caption)}"
                "</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(
    out: str | Path,
    groups: dict[str, dict[str, RunResult]],
    table: Sequence[dict[str, Any]] | None = None,
    settings: dict | None = None,
) -> tuple[Path, Path]:
    """``report.md`` and ``report.html`` in the study's folder (``critical.json``, the table
    (default: ``table.csv``), ``study.json`` (default ``settings``) and the figures read from
    it)."""
    out = Path(out)
    crit_path, settings_path = out / "critical.json", out / "study.json"
    critical = json.loads(crit_path.read_text()) if crit_path.is_file() else {}
    if table is None:
        table = read_table_csv(out / "table.csv") if (out / "table.csv").is_file() else []
    if settings is None and settings_path.is_file():
        settings = json.loads(settings_path.read_text())
    blocks = report_blocks(out, groups, critical, table, settings)
    md, page = out / "report.md", out / "report.html"
    md.write_text(_md(blocks, out) + "\n")
    page.write_text(_html(blocks) + "\n")
    return md, page


def write_settings(out: str | Path, settings: dict[str, Any]) -> Path:
    """``study.json``: what the study was run with (the study file, the command line)."""
    path = Path(out) / "study.json"
    path.write_text(json.dumps(settings, indent=2, default=str) + "\n")
    return path


def main(results_dir: str | Path, say=print) -> int:
    """``ancm report RESULTS_DIR``: the figures, table, critical moduli and report again from
    a study's folder (exit 2 if it holds no run and no table)."""
    from ancm_fenicsx.study.figures import figures_from_critical, make_figures

    out = Path(results_dir)
    groups = load_study(out)
    if not groups and not (out / "table.csv").is_file():
        print(f"error: {out} holds no run folder (spec.json, history.h5) and no table.csv")
        return 2
    table = None
    if groups:
        say(f"[report] {sum(len(g) for g in groups.values())} runs in {out}")
        make_figures(out, groups, say)
        table = read_table_csv(out / "table.csv")
    elif (out / "critical.json").is_file():  # the runs are gone: what critical.json holds
        say(f"[report] no runs in {out}: the figures of critical.json only")
        figures_from_critical(out, say)
    md, page = write_report(out, groups, table)
    say(f"  wrote {md}\n  wrote {page}")
    return 0
