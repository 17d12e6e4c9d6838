"""A study file (TOML): the cases, models and settings of a parametric study, as run specs."""

from __future__ import annotations

import dataclasses
import itertools
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ancm_fenicsx.config import Case, CaseError, load_case, parse_override
from ancm_fenicsx.models.registry import MODELS
from ancm_fenicsx.runner import model_for
from ancm_fenicsx.study.spec import ALIASES, RunSpec, expand_overrides, label_value

__all__ = ["Study"]


@dataclass(frozen=True)
class Study:
    """A sweep as data: case files, models, a Cartesian product of parameters, overrides.

    Attributes:
        cases: TOML case files (each a point of the sweep, labelled by its ``[case] name``).
        models: names of :data:`~ancm_fenicsx.models.registry.MODELS`.
        vary: ``{"section.key" or alias: values}``; the sweep is their Cartesian product.
            Aliases: ``E``, ``nu``, ``U0``, ``R0``.
        overrides: ``{"section.key": value}`` for every run.
        model_overrides: ``{model: {"section.key": value}}`` for that model's runs.
        case_overrides: ``{case name: {"section.key": value}}`` for that case's runs (a name
            no case has is an error).
        case_vary: ``{case name: {"section.key" or alias: values}}``: that case's own sweep
            axes, on top of (and replacing the same keys of) ``vary``, e.g. case 1 also at
            stiffer moduli.
        source: the study file (named in errors), or ``"<study>"``.
    """

    cases: tuple[str, ...]
    models: tuple[str, ...] = tuple(MODELS)
    vary: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    overrides: dict[str, Any] = field(default_factory=dict)
    model_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    case_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    case_vary: dict[str, dict[str, tuple[Any, ...]]] = field(default_factory=dict)
    source: str = field(default="<study>", compare=False)

    @classmethod
    def from_file(cls, path: str | Path) -> Study:
        """A study file: ``[study] cases, models``, ``[vary]``, ``[overrides]``,
        ``[model_overrides.MODEL]``, ``[case_overrides.NAME]``, ``[case_vary.NAME]``
        (``cases/study.toml``); case paths are relative to the study file.

        Raises:
            CaseError: the file is missing or not TOML, or a section or key is not of its
                type (the file and the key named); :meth:`plan` checks the rest.
        """
        path = Path(path)
        try:
            raw = tomllib.loads(path.read_text())
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
            raise CaseError(f"{path}: not a readable TOML study file: {err}") from None
        unknown = sorted(set(raw) - set(_SECTIONS))
        if unknown:
            raise CaseError(f"{path}: unknown section(s) {unknown} (known: {list(_SECTIONS)})")
        for name in _SECTIONS:
            if not isinstance(raw.get(name, {}), dict):
                raise CaseError(f"{path}: [{name}] must be a table")
        study = raw.get("study", {})
        cases = _strings(path, "[study] cases", study.get("cases"))
        models = _strings(path, "[study] models", study.get("models", list(MODELS)))
        extra = sorted(set(study) - {"cases", "models"})
        if extra:
            raise CaseError(f"{path}: unknown key(s) {extra} in [study] (known: cases, models)")
        return cls(
            cases=tuple(str(path.parent / c) for c in cases),
            models=tuple(models),
            vary=_axes_of(path, "[vary]", raw.get("vary", {})),
            overrides=dict(raw.get("overrides", {})),
            model_overrides=_tables(path, "model_overrides", raw),
            case_overrides=_tables(path, "case_overrides", raw),
            case_vary={
                name: _axes_of(path, f"[case_vary.{name}]", axes)
                for name, axes in _tables(path, "case_vary", raw).items()
            },
            source=str(path),
        )

    def with_command_line(
        self,
        overrides: Sequence[str] = (),
        t_end_s: float | None = None,
        max_steps: int | None = None,
    ) -> Study:
        """This study with ``[CASE:]SECTION.KEY=VALUE`` overrides, an end time and a step
        cap on top of its own overrides (``ancm study --set``, ``--t-end``, ``--max-steps``).

        Raises:
            CaseError: an override is malformed.
        """
        common = dict(self.overrides)
        per_case = {k: dict(v) for k, v in self.case_overrides.items()}
        for text in overrides:
            name, colon, rest = text.partition(":") if ":" in text.split("=")[0] else ("", "", text)
            section, key, value = parse_override(rest)
            (per_case.setdefault(name, {}) if colon else common)[f"{section}.{key}"] = value
        if t_end_s is not None:
            common["run.end_time_s"] = t_end_s
        if max_steps is not None:
            common["run.max_steps"] = max_steps
        return dataclasses.replace(self, overrides=common, case_overrides=per_case)

    def plan(self) -> list[RunSpec]:
        """The runs (validated: raises :class:`CaseError` before anything runs)."""
        bad = [m for m in (*self.models, *self.model_overrides) if m not in MODELS]
        if bad:
            raise CaseError(f"{self.source}: unknown model(s) {bad}: choose from {list(MODELS)}")
        if not self.cases:
            raise CaseError(f"{self.source}: [study] cases: no case files")
        axes = self._axes(self.vary)
        specs: list[RunSpec] = []
        names_seen = []
        for path in self.cases:
            base = load_case(path, expand_overrides(self.overrides))
            name = base.case.name
            names_seen.append(name)
            mine = {**axes, **self._axes(self.case_vary.get(name, {}))}
            for combo in itertools.product(*mine.values()) if mine else [()]:
                point = dict(zip(mine, combo, strict=True))
                specs += self._runs_of(base, point)
        unknown = sorted((set(self.case_overrides) | set(self.case_vary)) - set(names_seen))
        if unknown:
            raise CaseError(
                f"{self.source}: overrides for case(s) {unknown}, which the sweep does not have: "
                f"its cases are {names_seen}"
            )
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise CaseError(f"{self.source}: two runs of the sweep share a name: {sorted(names)}")
        return specs

    def _axes(self, vary: dict[str, Any]) -> dict[str, list[Any]]:
        """Sweep axes by ``section.key`` (aliases expanded), validated."""
        axes = {ALIASES.get(k, k): list(v) for k, v in vary.items()}
        for key, values in axes.items():
            if "." not in key:
                raise CaseError(
                    f"{self.source}: sweep parameter {key!r}: expected SECTION.KEY or "
                    f"{list(ALIASES)}"
                )
            if not values:
                raise CaseError(f"{self.source}: sweep parameter {key!r}: no values")
        return axes

    def _runs_of(self, base: Case, point: dict[str, Any]) -> list[RunSpec]:
        short = {v: k for k, v in ALIASES.items()}
        name = base.case.name
        parts = [f"{short.get(k, k.split('.')[1])}{label_value(v)}" for k, v in point.items()]
        label = "-".join([name, *parts])
        runs = []
        for model in self.models:
            overrides = {
                **expand_overrides(self.model_overrides.get(model, {})),
                **expand_overrides(self.case_overrides.get(name, {})),
                **point,
            }
            # refused now, not when the sweep reaches it (e.g. a full-model-only model on the
            # quarter); the spec holds the case as the model runs it
            _, case = model_for(model, base.with_overrides(overrides))
            runs.append(RunSpec(label, model, case))
        return runs


#: the sections of a study file
_SECTIONS = ("study", "vary", "overrides", "model_overrides", "case_overrides", "case_vary")


def _strings(path: Path, key: str, value: Any) -> list[str]:
    """``value`` as a list of strings (``key`` named if it is not one)."""
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise CaseError(f"{path}: {key} = {value!r}: expected a list of strings")
    return value


def _tables(path: Path, section: str, raw: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """``[section.NAME]`` tables (``{NAME: {key: value}}``), each checked to be a table."""
    tables = raw.get(section, {})
    for name, table in tables.items():
        if not isinstance(table, dict):
            raise CaseError(f"{path}: [{section}] {name} = {table!r}: expected a table")
    return {name: dict(table) for name, table in tables.items()}


def _axes_of(path: Path, where: str, table: dict[str, Any]) -> dict[str, tuple[Any, ...]]:
    """A table of sweep axes ``{key: [values]}`` (``where`` named if a value is no list)."""
    for key, values in table.items():
        if not isinstance(values, list):
            raise CaseError(f"{path}: {where} {key} = {values!r}: expected a list of values")
    return {key: tuple(values) for key, values in table.items()}
