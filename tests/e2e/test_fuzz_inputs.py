"""Every input the package reads, fuzzed (property-based, hypothesis): files and flags.

Four classes of input, each generated malformed in the ways its format allows:

* case files: for every key of ``SCHEMA`` a wrong type, NaN, +-inf, a negative, zero or huge
  number, the key missing, the key given twice;
* load tables, CSV and HDF5 (and the rigid-wall HDF5 table): missing columns or datasets,
  wrong shapes, non-monotonic or negative axes, non-finite values, non-numbers, too few
  samples, garbage bytes, an empty file;
* study files: unknown models and sections, missing cases, keys of the wrong type, bad
  overrides and sweep axes, overrides for a case the study does not have, broken TOML;
* flags: ``--set`` without ``=`` or with an unknown section or a value that does not parse,
  ``--t-end`` 0, NaN, negative or not a number, a negative ``--max-steps``, unknown flags and
  models, ``--sample-interval`` and ``--ranks-per-run`` out of range.

For each: the Python API (``load_case``, ``TabulatedLoad.from_file``, ``Study.from_file`` and
its ``plan``) raises a ``ValueError`` (``CaseError`` is one) naming the file or the key, never
``SystemExit`` nor another exception; ``ancm`` (``cli.main`` in this process) returns 2 with an
``error:`` line naming the file or the key, no traceback, and nothing written to the existing
output folder. A mutation that is valid (zero where zero is a sentinel, a key with a default
left out) is resolved instead. Nothing here may reach a mesh: building one fails the test.

Serial only (2 ranks would draw the same examples and run the same validation twice).
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import tomllib

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ancm_fenicsx import config
from ancm_fenicsx.cli import main as cli_main
from ancm_fenicsx.config import SCHEMA, CaseError, load_case
from ancm_fenicsx.loads.table import TabulatedLoad
from ancm_fenicsx.study.study_file import Study
from tests.conftest import REPO
from tests.e2e.test_bad_input import to_toml

pytestmark = pytest.mark.serial  # input fuzzing: the 2-rank session runs the MPI paths

CASE1 = REPO / "cases/case1.toml"
BASE = tomllib.loads(CASE1.read_text())
KEYS = [(section, key) for section, keys in SCHEMA.items() for key in keys]
#: examples drawn per class (the report's counts; together well under a minute)
EXAMPLES = {"case": 500, "table": 300, "study": 150, "flag": 200}
#: examples tried per class in this session (printed at the module's end)
TRIED: collections.Counter = collections.Counter()


def _settings(n: int):
    return settings(
        max_examples=n,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


class _ReachedTheMesh(AssertionError):
    pass


@pytest.fixture(autouse=True)
def no_mesh(monkeypatch):
    """Validation must refuse every input here before a mesh is built or a droplet run."""

    def refuse(*args, **kwargs):
        raise _ReachedTheMesh("an input passed validation and reached the mesh")

    monkeypatch.setattr("ancm_fenicsx.runner.build_solver", refuse)
    monkeypatch.setattr("ancm_fenicsx.loads.rigid_wall.make_rigid_wall_table", refuse)


@pytest.fixture(scope="module", autouse=True)
def report_counts():
    yield
    counts = ", ".join(f"{k}: {v}" for k, v in sorted(TRIED.items()))
    print(f"\n[fuzz] examples tried: {counts}")


def _listing(folder):
    return sorted((p.relative_to(folder), p.read_bytes()) for p in folder.rglob("*") if p.is_file())


def _output_folder(tmp_path):
    """An existing output folder holding one file: a refused input must leave it as it is."""
    out = tmp_path / "existing-out"
    out.mkdir(exist_ok=True)
    (out / "keep.txt").write_text("earlier results\n")
    return out


def assert_refused(capsys, argv, named, out):
    """``ancm ARGV`` exits 2, one ``error:`` line naming every string of ``named``, no
    traceback, ``out`` untouched."""
    before = _listing(out)
    capsys.readouterr()
    rc = cli_main(argv)
    err = capsys.readouterr().err
    assert rc == 2, (argv, err)
    assert "Traceback" not in err, err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for name in named:
        assert name in err, (name, err)
    assert _listing(out) == before


def assert_api_refuses(call, named):
    """``call()`` raises a ValueError naming every string of ``named`` (SystemExit and any
    other exception propagate and fail the test)."""
    with pytest.raises(ValueError) as info:
        call()
    for name in named:
        assert name in str(info.value), (name, str(info.value))
    return str(info.value)


# ---------------------------------------------------------------------------------------------
# case files


def _meta(section, key):
    return {f.name: f.metadata for f in dataclasses.fields(config._SECTIONS[section])}[key]


_WRONG_TYPE = {
    float: st.one_of(st.text(max_size=4), st.booleans(), st.just([1.0])),
    int: st.one_of(st.floats(0.1, 0.9), st.text(max_size=4), st.booleans()),
    bool: st.one_of(st.integers(-2, 2), st.text(max_size=4), st.just(0.0)),
    str: st.one_of(st.integers(-2, 2), st.floats(-1, 1), st.booleans()),
    list: st.one_of(st.text(max_size=4), st.floats(-1, 1), st.just(["a"]), st.just([True])),
}
_MUTATIONS = ["type", "nan", "inf", "-inf", "negative", "zero", "huge", "missing", "duplicate"]


@st.composite
def case_mutations(draw):
    """``(description, TOML text, must be refused, key)``."""
    section, key = draw(st.sampled_from(KEYS))
    how = draw(st.sampled_from(_MUTATIONS))
    data = json.loads(json.dumps(BASE))
    table = data.setdefault(section, {})
    meta = _meta(section, key)
    kind = meta["kind"]
    must = True
    numbers = {
        "nan": math.nan,
        "inf": math.inf,
        "-inf": -math.inf,
        "negative": -draw(st.floats(1e-9, 1e3)),
        "zero": 0.0,
        "huge": draw(st.floats(1e30, 1e308)),
    }
    if how == "missing":
        table.pop(key, None)
        must = meta["default"] is config.REQUIRED
        return f"[{section}] {key} missing", to_toml(data), must, key
    if how == "duplicate":
        text = to_toml(data).replace(f"[{section}]\n", f"[{section}]\n{key} = 1\n", 1)
        if key in table:
            return f"[{section}] {key} twice", text, True, key
        text = text.replace(f"[{section}]\n", f"[{section}]\n{key} = 2\n", 1)
        return f"[{section}] {key} twice", text, True, key
    if how == "type" or kind in (str, bool):
        value = draw(_WRONG_TYPE[kind])
    elif kind is list:
        value = [numbers[how]]
        must = not math.isfinite(value[0]) or how == "negative"
    else:
        value = numbers[how]
        if kind is int and math.isfinite(value):
            value = int(value) if how != "huge" else 10**300
            if how == "negative":
                value = min(value, -1)  # (a negative float above -1 truncates to the sentinel 0)
        if how == "nan":
            must = not meta["nan"]
        elif how == "inf":
            must = not meta["inf"]
        elif how in ("zero", "huge"):
            must = False  # (zero is a sentinel of some keys; a huge number may be valid)
        elif key in _OPEN_INTERVALS:  # a negative inside the key's interval is valid
            lo, hi = _OPEN_INTERVALS[key]
            must = not lo < value < hi
        else:
            must = how == "-inf" or key not in _NEGATIVE_OK
    table[key] = value
    return f"[{section}] {key} = {value!r}", to_toml(data), must, key


#: keys whose negative values are valid (none: the list documents that)
_NEGATIVE_OK: frozenset[str] = frozenset()
#: keys valid in an open interval that holds negatives: Poisson's ratio, in (-1, 0.5)
_OPEN_INTERVALS: dict[str, tuple[float, float]] = {"poisson_ratio": (-1.0, 0.5)}


@_settings(EXAMPLES["case"])
@given(case_mutations())
def test_malformed_case_files_are_refused_naming_the_key(tmp_path, capsys, mutation):
    TRIED["case file"] += 1
    what, text, must, key = mutation
    path = tmp_path / "case.toml"
    path.write_text(text)
    try:
        case = load_case(path)
    except CaseError as err:
        message = str(err)
    else:
        assert not must, f"accepted: {what}"
        assert isinstance(case, config.Case)
        return
    assert str(path) in message and key in message, (what, message)
    out = _output_folder(tmp_path)
    assert_refused(capsys, ["run", str(path), "--out", str(out), "--quiet"], [str(path)], out)


# ---------------------------------------------------------------------------------------------
# load tables


def _good_table():
    t = np.linspace(0.0, 2e-4, 5)
    r = np.linspace(0.0, 2e-3, 4)
    return t, r, np.outer(1.0 - t / 3e-4, 1.0 - r / 3e-3) * 1e4


def _write_h5(path, datasets):
    with h5py.File(path, "w") as f:
        for name, value in datasets.items():
            f[name] = value


def _write_csv(path, t, r, p, header="t_s,r_m,p_Pa", rows=None):
    if rows is None:
        rows = [f"{ti!r},{rj!r},{p[i, j]!r}" for i, ti in enumerate(t) for j, rj in enumerate(r)]
    path.write_text("\n".join([header, *rows]) + "\n")


_TABLE_DEFECTS = [
    "missing", "transposed", "flat", "one-time", "shuffled", "repeated", "negative-start",
    "nan", "inf", "strings", "garbage", "empty",
]  # fmt: skip


@st.composite
def bad_tables(draw):
    """``(format, defect, writer(path), names expected in the message)``."""
    fmt = draw(st.sampled_from(["csv", "h5", "rigid-wall"]))
    defect = draw(st.sampled_from(_TABLE_DEFECTS))
    t, r, p = _good_table()
    names = {"csv": ("t_s", "r_m", "p_Pa"), "h5": ("t_s", "r_m", "p_Pa")}
    names["rigid-wall"] = ("t_nondim", "r_nondim", "p_nondim")
    which = draw(st.integers(0, 2))
    name = names[fmt][which]
    arrays = dict(zip(names[fmt], (t, r, p), strict=True))
    expect = [name]
    if defect == "garbage":
        data = draw(st.binary(min_size=1, max_size=200))
        return fmt, defect, lambda path: path.write_bytes(data), []
    if defect == "empty":
        return fmt, defect, lambda path: path.write_bytes(b""), []
    if defect == "missing":
        arrays.pop(name)
    elif defect == "transposed":
        arrays[names[fmt][2]], expect = p.T, [names[fmt][2]]
    elif defect == "flat":
        arrays[name] = np.float64(1.0) if which < 2 else p.ravel()
    elif defect == "one-time":
        arrays[names[fmt][0]], arrays[names[fmt][2]] = t[:1], p[:1]
        expect = [names[fmt][0]]
    elif defect in ("shuffled", "repeated", "negative-start"):
        axis = names[fmt][which % 2]
        a = arrays[axis].copy()
        if defect == "shuffled":
            i = draw(st.integers(0, a.size - 2))
            a[i], a[i + 1] = a[i + 1], a[i]
        elif defect == "repeated":
            a[1] = a[0]
        else:
            a = a - draw(st.floats(1e-6, 1e-2))
        arrays[axis], expect = a, [axis]
    elif defect in ("nan", "inf"):
        a = np.array(arrays[name], dtype=float)
        a.flat[draw(st.integers(0, a.size - 1))] = math.nan if defect == "nan" else -math.inf
        arrays[name] = a
    elif defect == "strings":
        arrays[name] = np.array([b"a"] * np.size(arrays[name])).reshape(np.shape(arrays[name]))
    if fmt == "csv":
        return fmt, defect, _csv_writer(defect, which, t, r, p, arrays), []

    def write(path):
        datasets = dict(arrays)
        _write_h5(path, datasets)
        if fmt == "rigid-wall":
            with h5py.File(path, "a") as f:
                f.attrs["reynolds_number"] = 2 * 1.5e-3 * 2.0 / 1e-6

    return fmt, defect, write, expect


def _csv_writer(defect, which, t, r, p, arrays):
    """A CSV table with the defect (the CSV forms of the HDF5 defects: a column missing,
    rows of the wrong length, an incomplete or duplicated grid, non-numbers)."""
    header = "t_s,r_m,p_Pa"
    rows = [f"{ti!r},{rj!r},{p[i, j]!r}" for i, ti in enumerate(t) for j, rj in enumerate(r)]
    if defect == "missing":
        header = ",".join(c for k, c in enumerate(["t_s", "r_m", "p_Pa"]) if k != which)
    elif defect in ("transposed", "flat"):
        rows[which] += ",1.0"  # a row of the wrong length
    elif defect == "one-time":
        rows = rows[: r.size]
    elif defect == "shuffled":
        rows = rows[:-1]  # an incomplete grid
    elif defect == "repeated":
        rows[-1] = rows[0]  # a pair twice, another missing
    elif defect == "negative-start":
        rows = [f"{ti!r},{rj - 1e-3!r},{p[i, j]!r}" for i, ti in enumerate(t) for j, rj in
                enumerate(r)]  # fmt: skip
    elif defect in ("nan", "inf"):
        cells = rows[which].split(",")
        cells[which] = "nan" if defect == "nan" else "-inf"
        rows[which] = ",".join(cells)
    elif defect == "strings":
        rows[which] = "a,b,c"
    return lambda path: _write_csv(path, t, r, p, header, rows)


@_settings(EXAMPLES["table"])
@given(bad_tables())
def test_malformed_load_tables_are_refused_naming_the_file(tmp_path, capsys, table):
    fmt, defect, write, expect = table
    TRIED[f"load table ({fmt})"] += 1
    path = tmp_path / ("table.csv" if fmt == "csv" else "table.h5")
    path.unlink(missing_ok=True)
    write(path)
    key = "rigid_wall_table" if fmt == "rigid-wall" else "table_path"
    if fmt == "rigid-wall":
        from ancm_fenicsx.loads.table import rigid_wall_load

        droplet = load_case(CASE1).droplet
        assert_api_refuses(lambda: rigid_wall_load(path, droplet), [str(path), *expect])
        model = "rigid-wall-table"
    else:
        assert_api_refuses(lambda: TabulatedLoad.from_file(path), [str(path), *expect])
        model = "table"
    out = _output_folder(tmp_path)
    argv = ["run", str(CASE1), "--out", str(out), "--quiet", "--set", f"load.model={model!r}"]
    argv += ["--set", f"load.{key}={str(path)!r}"]
    assert_refused(capsys, argv, [str(CASE1), f"[load] {key}", str(path), *expect], out)


# ---------------------------------------------------------------------------------------------
# study files

_STUDY = {"study": {"cases": [str(CASE1)], "models": ["ancm"]}, "vary": {"E": [47400.0]}}


def _study_toml(data) -> str:
    """A study file (its sub-tables written as dotted section names)."""
    lines = [f"{k} = {json.dumps(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if not isinstance(table, dict):
            continue
        plain = {k: v for k, v in table.items() if not isinstance(v, dict)}
        lines.append(f"[{section}]")
        lines += [f"{json.dumps(k)} = {_value(v)}" for k, v in plain.items()]
        for name, sub in table.items():
            if isinstance(sub, dict):
                lines.append(f"[{section}.{json.dumps(name)}]")
                lines += [f"{json.dumps(k)} = {_value(v)}" for k, v in sub.items()]
    return "\n".join(lines) + "\n"


def _value(v) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return json.dumps(v)


_STUDY_DEFECTS = {
    # defect: (how the data changes, strings the message names besides the file)
    "unknown-model": (lambda d, w: d["study"].update(models=["ancm", w]), []),
    "missing-case": (lambda d, w: d["study"].update(cases=[f"{w}.toml"]), ["case file not found"]),
    "no-cases": (lambda d, w: d["study"].pop("cases"), ["[study] cases"]),
    "empty-cases": (lambda d, w: d["study"].update(cases=[]), ["[study] cases"]),
    "cases-not-list": (lambda d, w: d["study"].update(cases=str(CASE1)), ["[study] cases"]),
    "models-not-list": (lambda d, w: d["study"].update(models=3), ["[study] models"]),
    "unknown-section": (lambda d, w: d.update({w: {"a": 1}}), ["unknown section"]),
    "unknown-study-key": (lambda d, w: d["study"].update({w: 1}), ["[study]"]),
    "study-not-table": (lambda d, w: d.update(study=3), ["[study]"]),
    "override-unknown-key": (lambda d, w: d.update(overrides={f"run.{w}": 1.0}), []),
    "override-no-section": (lambda d, w: d.update(overrides={w: 1.0}), []),
    "override-bad-value": (lambda d, w: d.update(overrides={"run.end_time_s": w}), ["end_time"]),
    "override-nan": (lambda d, w: d.update(overrides={"droplet.speed_m_s": math.nan}), []),
    "overrides-not-table": (lambda d, w: d.update(overrides=[1]), ["[overrides]"]),
    "model-override-unknown": (lambda d, w: d.update(model_overrides={w: {"run.quarter": True}}),
                               ["unknown model"]),
    "model-override-not-table": (lambda d, w: d.update(model_overrides={"ancm": 3}),
                                 ["model_overrides"]),
    "case-override-unknown": (lambda d, w: d.update(case_overrides={w: {"run.quarter": True}}),
                              ["which the sweep does not have"]),
    "vary-not-list": (lambda d, w: d.update(vary={"E": 47400.0}), ["[vary] E"]),
    "vary-empty": (lambda d, w: d.update(vary={"E": []}), ["no values"]),
    "vary-bad-key": (lambda d, w: d.update(vary={w: [1.0]}), ["sweep parameter"]),
    "vary-bad-value": (lambda d, w: d.update(vary={"E": [-1.0]}), ["youngs_modulus_Pa"]),
    "case-vary-not-table": (lambda d, w: d.update(case_vary={"case1": [1]}), ["case_vary"]),
}  # fmt: skip


@st.composite
def bad_studies(draw):
    """``(defect, file bytes, strings the message names)``."""
    defect = draw(st.sampled_from([*_STUDY_DEFECTS, "broken-toml", "garbage", "empty"]))
    word = draw(st.from_regex(r"[a-z][a-z_]{0,7}", fullmatch=True))
    if word in ("case", "study", "ancm", "sph", "nan", "inf", "true", "false", "nu"):
        word = "zz" + word
    data = json.loads(json.dumps(_STUDY))
    if defect == "broken-toml":
        text = _study_toml(data)
        cut = draw(st.integers(1, len(text) - 2))
        return defect, (text[:cut] + "= [\n" + text[cut:]).encode(), ["TOML"]
    if defect == "garbage":
        return defect, b"\xff\xfe" + draw(st.binary(max_size=100)), []
    if defect == "empty":
        return defect, b"", ["[study] cases"]
    change, named = _STUDY_DEFECTS[defect]
    change(data, word)
    return defect, _study_toml(data).encode(), named


@_settings(EXAMPLES["study"])
@given(bad_studies())
def test_malformed_study_files_are_refused_naming_the_file(tmp_path, capsys, study):
    defect, data, named = study
    TRIED["study file"] += 1
    path = tmp_path / "study.toml"
    path.write_bytes(data)
    message = assert_api_refuses(lambda: Study.from_file(path).plan(), [])
    assert str(path) in message or str(CASE1) in message or "case file" in message, message
    for name in named:
        assert name in message, (defect, name, message)
    out = _output_folder(tmp_path)
    assert_refused(capsys, ["study", str(path), "--out", str(out), "--quiet"], named, out)


# ---------------------------------------------------------------------------------------------
# flags


_WORD = st.from_regex(r"[a-z][a-z]{0,6}", fullmatch=True)  # never a number in TOML


@st.composite
def bad_flags(draw):
    """``(command line after the command and its file, strings the message names)``."""
    word = draw(_WORD)
    key = draw(st.sampled_from([k for s, k in KEYS if _meta(s, k)["kind"] in (float, int)]))
    section = next(s for s, k in KEYS if k == key)
    cases = [
        ([f"--set={word}"], ["expected SECTION.KEY=VALUE"]),
        (["--set", f"{section}.{key}"], ["expected SECTION.KEY=VALUE"]),
        (["--set", f"zz{word}.{key}=1"], [f"zz{word}"]),
        (["--set", f"{section}.zz{word}=1"], [f"zz{word}"]),
        (["--set", f"{section}.{key}={word}"], [key]),
        (["--set", f"{section}.{key}=[1,"], [key]),
        # (a negative number is written --t-end=-1e-3: argparse reads -1e-3 as an option)
        ([f"--t-end={draw(st.sampled_from(['0', 'nan', '-1e-3', 'inf']))}"], ["end_time_s"]),
        (["--t-end", word], ["--t-end"]),
        (["--max-steps", str(-draw(st.integers(1, 10**6)))], ["max_steps"]),
        (["--max-steps", draw(st.sampled_from(["1.5", word]))], ["--max-steps"]),
        ([f"--zz{word}"], [f"--zz{word}"]),
    ]
    return draw(st.sampled_from(cases))


_COMMANDS = {
    "run": ["run", str(CASE1)],
    "study": ["study", str(REPO / "cases/study.toml")],
    "rigid-wall-table": ["rigid-wall-table", str(CASE1)],
}
_COMMAND_FLAGS = {
    "run": [(["--model", "zzmodel"], ["--model"]), (["--quarter", "--model", "sph"], ["sph"])],
    "study": [(["--ranks-per-run", "0"], ["--ranks-per-run"]), (["--refine", "-1"], ["--refine"])],
    "rigid-wall-table": [
        (["--sample-interval", v], ["--sample-interval"]) for v in ("0", "nan", "-1e-6", "inf")
    ],
}


@_settings(EXAMPLES["flag"])
@given(st.sampled_from(list(_COMMANDS)), bad_flags(), st.integers(0, 7))
def test_malformed_flags_exit_2_naming_the_flag_or_key(tmp_path, capsys, command, flag, pick):
    TRIED[f"flags ({command})"] += 1
    argv, named = flag
    if pick < len(_COMMAND_FLAGS[command]):  # the command's own flags, now and then
        argv, named = _COMMAND_FLAGS[command][pick]
    out = _output_folder(tmp_path)
    target = ["--out", str(out / "table.h5")] if command == "rigid-wall-table" else []
    target = target or ["--out", str(out)]
    assert_refused(capsys, [*_COMMANDS[command], *target, "--quiet", *argv], named, out)


def test_the_python_api_raises_value_errors_not_exits(tmp_path):
    # each entry point on one input of its own, as a library caller sees it
    assert_api_refuses(lambda: load_case(tmp_path / "nope.toml"), ["nope.toml"])
    assert_api_refuses(lambda: config.parse_override("run.end_time_s"), ["run.end_time_s"])
    assert_api_refuses(lambda: config.validate_case({"droplet": 3}), ["[droplet]"])
    (tmp_path / "t.csv").write_text("t_s,r_m\n0,0\n")
    assert_api_refuses(lambda: TabulatedLoad.from_file(tmp_path / "t.csv"), ["t.csv", "header"])
    (tmp_path / "s.toml").write_text('[study]\ncases = "case1.toml"\n')
    assert_api_refuses(lambda: Study.from_file(tmp_path / "s.toml"), ["[study] cases"])
