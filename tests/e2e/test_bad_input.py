"""Bad input, systematically: every key of the schema mutated (property-based, hypothesis).

For every mutation of ``cases/case1.toml`` (a wrong type, NaN, inf, a negative, zero or huge
number, an empty string, an unknown key, a table replaced by a scalar, broken TOML):

* if the case loader refuses it, ``ancm run`` exits with 2, prints one ``error:`` line that
  names the file and the key (or the TOML error), no traceback, and writes nothing to the
  output folder;
* the mutations that can never be valid (a wrong type, NaN or inf where the key gives them no
  meaning, an unknown key, a broken table, broken TOML) are always refused;
* a mutation the loader accepts (e.g. zero where zero is a documented sentinel) is a case it
  resolves without any other exception.

The examples are derandomised, so every rank of a 2-rank session draws the same ones; nothing
here reaches a collective (the loader refuses before the mesh is built).
"""

from __future__ import annotations

import json
import math
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings  # python3-hypothesis (tools/install.sh)
from hypothesis import strategies as st

from ancm_fenicsx.cli import main as cli_main
from ancm_fenicsx.config import SCHEMA, CaseError, load_case
from tests.conftest import REPO

BASE = tomllib.loads((REPO / "cases/case1.toml").read_text())
KEYS = [(section, key) for section, keys in SCHEMA.items() for key in keys]


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(value)


def to_toml(data: dict) -> str:
    """A minimal TOML writer for a case (sections of scalars and lists; a scalar section
    written as a top-level key, which is how a broken table looks)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"\n[{section}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _wrong_types(kind):
    """Values of another TOML type than the key's."""
    return {
        float: ["abc", True, [1.0]],
        int: [1.5, "3", False],
        bool: [1, "yes", 0.0],
        str: [3, True, 1.5],
        list: ["0.1", 1.0, ["a"]],
    }[kind]


@st.composite
def mutations(draw):
    """``(description, TOML text, must_fail, key named in the error or None)``."""
    kind = draw(st.sampled_from(["value", "unknown-key", "broken-table", "broken-toml"]))
    data = json.loads(json.dumps(BASE))  # a deep copy of plain types
    if kind == "unknown-key":
        section = draw(st.sampled_from(list(SCHEMA)))
        data.setdefault(section, {})["no_such_key"] = 1.0
        return f"[{section}] no_such_key", to_toml(data), True, "no_such_key"
    if kind == "broken-table":
        section = draw(st.sampled_from(list(SCHEMA)))
        data[section] = 3.0
        return f"{section} = 3.0", to_toml(data), True, section
    if kind == "broken-toml":
        text = to_toml(data)
        cut = draw(st.integers(min_value=1, max_value=len(text) - 2))
        junk = draw(st.sampled_from(["= =", "[unclosed", '"open', "key = [1,"]))
        return "broken TOML", text[:cut] + junk + "\n" + text[cut:], True, None
    section, key = draw(st.sampled_from(KEYS))
    meta = {f.name: f.metadata for f in __import__("dataclasses").fields(_class(section))}[key]
    pick = draw(st.sampled_from(["type", "nan", "inf", "-inf", "neg", "zero", "huge", "empty"]))
    kind_of = meta["kind"]
    if pick == "type":
        value = draw(st.sampled_from(_wrong_types(kind_of)))
        must = True
    elif kind_of in (float, int) and pick in ("nan", "inf", "-inf"):
        value = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}[pick]
        must = not meta["nan"] if pick == "nan" else not meta["inf"]
    elif kind_of in (float, int) and pick in ("neg", "zero", "huge"):
        value = {"neg": -1, "zero": 0, "huge": 10**300}[pick]
        value = float(value) if kind_of is float else int(value)
        must = False
    elif kind_of is list:
        value = draw(st.sampled_from([[math.nan], [math.inf], [-1.0], [1e300]]))
        must = not math.isfinite(value[0])
    else:
        value, must = "", False
    data.setdefault(section, {})[key] = value
    return f"[{section}] {key} = {value!r}", to_toml(data), must, key


def _class(section):
    from ancm_fenicsx import config

    return config._SECTIONS[section]


@settings(
    max_examples=400,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(mutations())
def test_every_mutated_key_is_refused_cleanly_or_resolved(tmp_path, comm, capsys, mutation):
    what, text, must_fail, key = mutation
    folder = tmp_path / f"rank{comm.rank}"
    folder.mkdir(exist_ok=True)
    case_file = folder / "case.toml"
    case_file.write_text(text)
    try:
        load_case(case_file)
    except CaseError as err:
        message = str(err)
    else:
        assert not must_fail, f"accepted: {what}"
        return
    assert str(case_file) in message, what
    if key is not None:
        assert key in message, (what, message)
    out = folder / "out"
    capsys.readouterr()
    assert cli_main(["run", str(case_file), "--out", str(out), "--quiet"]) == 2, what
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert err.startswith("error: ") and str(case_file) in err, (what, err)
    assert "Traceback" not in err
    assert not out.exists(), what


@pytest.mark.parametrize(
    "override, named",
    [
        ("substrate.youngs_modulus_Pa=inf", "[substrate] youngs_modulus_Pa = inf: must be finite"),
        ("sph.dx_m=2e-3", "[sph] dx_m = 0.002: particle spacing above R0/4"),
    ],
)
def test_the_two_reported_crashes_exit_2_with_the_key_named(
    tmp_path, comm, capsys, override, named
):
    # the two inputs that once reached the form compiler / a bare ValueError
    out = tmp_path / f"out{comm.rank}"
    argv = ["run", str(REPO / "cases/case1.toml"), "--model", "sph", "--out", str(out)]
    assert cli_main([*argv, "--set", override, "--quiet"]) == 2
    err = capsys.readouterr().err
    if comm.rank == 0:
        assert named in err and "Traceback" not in err
    assert not out.exists()
