"""Parametric sweeps: many runs of ANCM and the SPH benchmark, resumable, on sub-communicators.

    from ancm_fenicsx.sweep import sweep
    results = sweep("cases/case1.toml", E=[47400, 20000, 12000, 10000, 4740],
                    models=["ancm", "sph"], out="results/parametric")
    for r in results:
        print(r.name, r.youngs_modulus_Pa, r.summary["peak_surface_force_N"])

Every rank calls :func:`sweep`. Each run writes its usual folder (``history.h5``,
``summary.json``, ``fields.xdmf``, ``section.h5``) under ``out/<label>-<model>/`` plus
``spec.json``: the model, the run options and every case parameter. A run counts as finished
when its ``summary.json`` says complete, or that it stopped for a reason its inputs determine
(a NaN, a blow-up, an unstable coupling: a rerun would repeat it), and its ``spec.json`` equals
what the sweep would run now. Finished runs are not recomputed (unless ``recompute=True``);
anything else (absent, interrupted, or run with other parameters) is run again.

With ``ranks_per_run = k`` below the communicator's size ``n`` (``n % k == 0``), the ranks split
into ``n / k`` groups that run independent cases at once, each group its share of the runs in
turn (longest first). A run's result depends only on its own inputs, not on which group ran it
or on how many runs share the machine.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from mpi4py import MPI

from .config import Case, CaseError, load_case

__all__ = ["RunResult", "RunSpec", "SweepError", "plan", "run_spec", "sweep"]

#: Short names accepted as sweep keywords.
ALIASES = {
    "E": "substrate.youngs_modulus_Pa",
    "nu": "substrate.poisson_ratio",
    "U0": "droplet.speed_m_s",
    "R0": "droplet.radius_m",
}

MODELS = ("ancm", "sph", "ancm-ga")


class SweepError(RuntimeError):
    """A sweep could not be set up or some of its runs did not complete."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        label: the case's label in the sweep (``case1`` or ``case1-E20000``).
        model: ``"ancm"``, ``"sph"`` or ``"ancm-ga"`` (geometry-aware ANCM).
        case_path: the TOML case file.
        overrides: ``{"section.key": value}`` applied on top of the file.
        quarter: quarter model (ANCM models only; ``None`` = the case's setting).
        t_end_s: simulated time (``None`` = the case's).
        max_steps: step cap for short runs.
    """

    label: str
    model: str
    case_path: str
    overrides: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    quarter: bool | None = None
    t_end_s: float | None = None
    max_steps: int | None = None

    @property
    def name(self) -> str:
        return f"{self.label}-{self.model}"

    def case(self) -> Case:
        """The validated case (raises :class:`CaseError`)."""
        return load_case(self.case_path, dict(self.overrides))

    def fingerprint(self) -> dict[str, Any]:
        """What determines the run's result (written to ``spec.json``)."""
        case = self.case()
        quarter = case.run["quarter"] if self.quarter is None else self.quarter
        return {
            "model": self.model,
            "quarter": bool(quarter) if self.model != "sph" else False,
            "t_end_s": self.t_end_s,
            "max_steps": self.max_steps,
            "case": _relevant(self.model, case.flat()),
        }

    def cost(self) -> float:
        """A rough relative cost for scheduling (SPH runs are the long ones)."""
        return 10.0 if self.model == "sph" else (1.0 if self.quarter else 4.0)


# parameters that change what is printed, not what is computed
_NOT_PHYSICS = {"run.progress_interval_s", "case.description"}
# the sections only one model reads
_MODEL_SECTIONS = {"geometry_aware.": "ancm-ga", "sph.": "sph"}


def _relevant(model: str, flat: dict[str, Any]) -> dict[str, Any]:
    """The case parameters that can change a ``model`` run's result."""
    return {
        k: v
        for k, v in flat.items()
        if k not in _NOT_PHYSICS
        and all(model == m or not k.startswith(prefix) for prefix, m in _MODEL_SECTIONS.items())
    }


class RunResult:
    """A run's outputs, read lazily from its folder (on any rank)."""

    def __init__(self, spec: RunSpec, path: str | Path):
        self.spec = spec
        self.path = Path(path)
        self._summary: dict[str, Any] | None = None
        self._history: dict[str, Any] | None = None

    def __repr__(self) -> str:
        return f"RunResult({self.name!r}, complete={self.complete})"

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def model(self) -> str:
        return self.spec.model

    @property
    def summary(self) -> dict[str, Any]:
        """``summary.json`` (empty if the run never finished writing one)."""
        if self._summary is None:
            p = self.path / "summary.json"
            self._summary = json.loads(p.read_text()) if p.is_file() else {}
        return self._summary

    @property
    def history(self) -> dict[str, Any]:
        """``history.h5`` as arrays (see :func:`ancm_fenicsx.plots.load_history`)."""
        if self._history is None:
            from .plots import load_history

            self._history = load_history(self.path)
        return self._history

    @property
    def complete(self) -> bool:
        return bool(self.summary.get("complete"))

    @property
    def youngs_modulus_Pa(self) -> float:
        return float(self.history["attrs"]["substrate.youngs_modulus_Pa"])

    @property
    def time_origin_s(self) -> float:
        """Simulated time of first contact (0 for ANCM; SPH starts one dx above the face)."""
        return float(self.summary.get("time_origin_s") or 0.0)

    def case_output_times_s(self) -> list[float]:
        """The case's field output times [s] (since first contact)."""
        times = self.history["attrs"].get("run.output_times_s", [])
        return [float(t) for t in np.atleast_1d(times)]

    def section(self) -> dict[str, Any] | None:
        """``section.h5`` (the y-z plane fields at the output times), or None."""
        import h5py

        p = self.path / "section.h5"
        if not p.is_file():
            return None
        with h5py.File(p, "r") as f:
            return {k: f[k][()] for k in f}

    def droplet(self) -> list[dict[str, Any]]:
        """SPH particles at the output times (``droplet.h5``); empty for ANCM."""
        import h5py

        p = self.path / "droplet.h5"
        if not p.is_file():
            return []
        with h5py.File(p, "r") as f:
            return [
                {"time_s": float(f[g].attrs["time_s"]), **{k: f[g][k][()] for k in f[g]}}
                for g in sorted(f)
            ]


#: statuses of runs that ended early for a reason their inputs determine: rerunning them gives
#: the same failure, so they count as done (``recompute=True`` forces a rerun)
DETERMINISTIC_FAILURES = ("nan", "blow-up", "unstable")


def _finished_status(path: Path, fingerprint: dict[str, Any]) -> str | None:
    """The status of a finished run with this fingerprint, or None if it must be (re)run."""
    try:
        summary = json.loads((path / "summary.json").read_text())
        spec = json.loads((path / "spec.json").read_text())
    except (OSError, ValueError):
        return None
    if isinstance(spec.get("case"), dict):  # written before a section became model-only
        spec["case"] = _relevant(str(spec.get("model")), spec["case"])
    if spec != json.loads(json.dumps(fingerprint)):
        return None
    status = summary.get("status", "")
    if summary.get("complete") or status in DETERMINISTIC_FAILURES:
        return "complete" if summary.get("complete") else status
    return None


def _label_value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value).replace("/", "_").replace(" ", "_")


def _split_overrides(
    overrides: dict[str, Any],
) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """``{"section.key": v}`` for every run and ``{name: {"section.key": v}}`` per case."""
    base: dict[str, Any] = {}
    per_case: dict[str, dict[str, Any]] = {}
    for key, value in overrides.items():
        name, sep, rest = key.rpartition(":")
        if sep and not name:
            raise CaseError(f"override {key!r}: expected NAME:SECTION.KEY with a case name")
        target = per_case.setdefault(name, {}) if sep else base
        target[ALIASES.get(rest, rest)] = value
    return base, per_case


def plan(
    case: str | Path | Sequence[str | Path],
    *,
    E: Iterable[float] | None = None,
    vary: dict[str, Iterable[Any]] | None = None,
    overrides: dict[str, Any] | None = None,
    models: Sequence[str] = MODELS,
    quarter: bool | None = None,
    t_end_s: float | None = None,
    max_steps: int | None = None,
) -> list[RunSpec]:
    """The runs of a sweep (validated: raises :class:`CaseError` before anything runs).

    Args:
        case: one TOML case file, or several (each a point of the sweep, labelled by its
            ``[case] name``).
        E: Young's moduli [Pa] (shorthand for ``vary={"substrate.youngs_modulus_Pa": E}``).
        vary: ``{"section.key" or alias: values}``; the sweep is their Cartesian product.
            Aliases: ``E``, ``nu``, ``U0``, ``R0``.
        overrides: ``{"section.key": value}`` applied to every run, or
            ``{"name:section.key": value}`` applied only to the case whose ``[case] name`` is
            ``name`` (on top of the ones for every run). A name no case has is an error.
        models: any of ``"ancm"``, ``"sph"``, ``"ancm-ga"``.
        quarter: the ANCM models on the quarter model (SPH always runs the full model).
        t_end_s, max_steps: short runs.
    """
    bad = [m for m in models if m not in MODELS]
    if bad:
        raise CaseError(f"unknown model(s) {bad}: choose from {list(MODELS)}")
    axes = {ALIASES.get(k, k): list(v) for k, v in (vary or {}).items()}
    if E is not None:
        axes[ALIASES["E"]] = [float(e) for e in E]
    for key, values in axes.items():
        if "." not in key:
            raise CaseError(f"sweep parameter {key!r}: expected SECTION.KEY or {list(ALIASES)}")
        if not values:
            raise CaseError(f"sweep parameter {key!r}: no values")
    paths = [case] if isinstance(case, (str, Path)) else list(case)
    base, per_case = _split_overrides(overrides or {})
    specs: list[RunSpec] = []
    short = {v: k for k, v in ALIASES.items()}
    names_seen = []
    for path in paths:
        name = load_case(path, dict(base))["case"]["name"]
        names_seen.append(name)
        own = {**base, **per_case.get(name, {})}
        for combo in itertools.product(*axes.values()) if axes else [()]:
            point = dict(zip(axes, combo, strict=True))
            parts = [f"{short.get(k, k.split('.')[1])}{_label_value(v)}" for k, v in point.items()]
            label = "-".join([name, *parts])
            for model in models:
                spec = RunSpec(
                    label,
                    model,
                    str(path),
                    {**own, **point},
                    quarter if model != "sph" else None,
                    t_end_s,
                    max_steps,
                )
                spec.case()  # validates (a clear CaseError now, not mid-sweep)
                specs.append(spec)
    unknown = sorted(set(per_case) - set(names_seen))
    if unknown:
        raise CaseError(
            f"overrides for case(s) {unknown}, which the sweep does not have: "
            f"its cases are {names_seen}"
        )
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise CaseError(f"two runs of the sweep share a name: {sorted(names)}")
    return specs


def run_spec(spec: RunSpec, out_dir: str | Path, comm: MPI.Comm, verbose: bool = True) -> str:
    """Run one spec on ``comm`` (collective); returns its status (``complete``, ``nan``, ...)."""
    from .ancm import RunInterrupted, run_ancm
    from .geometry_aware import run_ancm_ga
    from .sph_coupled import run_sph

    out = Path(out_dir)
    case = spec.case()
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").unlink(missing_ok=True)
        (out / "spec.json").write_text(json.dumps(spec.fingerprint(), indent=2) + "\n")
    comm.Barrier()
    runner = {"ancm": run_ancm, "sph": run_sph, "ancm-ga": run_ancm_ga}[spec.model]
    kwargs: dict[str, Any] = dict(t_end_s=spec.t_end_s, max_steps=spec.max_steps, verbose=verbose)
    if spec.model != "sph":
        kwargs["quarter"] = spec.quarter
    try:
        return runner(case, out, comm, **kwargs)["status"]
    except RunInterrupted:  # partial outputs are written and marked incomplete
        status = None
        if comm.rank == 0:
            status = json.loads((out / "summary.json").read_text()).get("status", "incomplete")
        return comm.bcast(status, root=0)


def _schedule(specs: list[RunSpec], n_groups: int) -> list[list[int]]:
    """Longest-processing-time-first assignment of runs to groups (same on every rank)."""
    load = [0.0] * n_groups
    groups: list[list[int]] = [[] for _ in range(n_groups)]
    for i in sorted(range(len(specs)), key=lambda i: (-specs[i].cost(), i)):
        g = min(range(n_groups), key=lambda g: (load[g], g))
        groups[g].append(i)
        load[g] += specs[i].cost()
    return groups


def sweep(
    case: str | Path | Sequence[str | Path],
    *,
    out: str | Path,
    E: Iterable[float] | None = None,
    vary: dict[str, Iterable[Any]] | None = None,
    overrides: dict[str, Any] | None = None,
    models: Sequence[str] = MODELS,
    quarter: bool | None = None,
    t_end_s: float | None = None,
    max_steps: int | None = None,
    recompute: bool = False,
    ranks_per_run: int | None = None,
    comm: MPI.Comm = MPI.COMM_WORLD,
    verbose: bool = True,
    strict: bool = True,
) -> list[RunResult]:
    """Run a sweep (collective over ``comm``) and return its results in plan order.

    Args:
        case, E, vary, overrides, models, quarter, t_end_s, max_steps: see :func:`plan`.
        out: the sweep's folder; run ``<label>-<model>`` writes to ``out/<label>-<model>``.
        recompute: rerun finished runs too.
        ranks_per_run: ranks per run (default: all of ``comm``); fewer run cases at once.
        comm: the communicator every rank of the sweep belongs to.
        verbose: rank 0 of each run prints progress.
        strict: raise :class:`SweepError` if a run did not complete (after all have run).

    Returns:
        One :class:`RunResult` per planned run, on every rank.
    """
    specs = plan(
        case,
        E=E,
        vary=vary,
        overrides=overrides,
        models=models,
        quarter=quarter,
        t_end_s=t_end_s,
        max_steps=max_steps,
    )
    k = comm.size if ranks_per_run is None else int(ranks_per_run)
    if k < 1 or comm.size % k:
        raise SweepError(
            f"ranks_per_run = {k} must divide the number of ranks ({comm.size}) evenly"
        )
    out = Path(out)
    n_groups = comm.size // k
    color = comm.rank // k
    sub = comm.Split(color, comm.rank)
    say = print if comm.rank == 0 and verbose else (lambda *a, **kw: None)
    say(
        f"[sweep] {len(specs)} runs into {out}, {n_groups} at a time on {k} rank(s) each"
        if n_groups > 1
        else f"[sweep] {len(specs)} runs into {out} on {k} rank(s)"
    )
    statuses: dict[int, str] = {}
    try:
        for i in _schedule(specs, n_groups)[color]:
            spec = specs[i]
            path = out / spec.name
            done = _finished_status(path, spec.fingerprint()) if sub.rank == 0 else None
            done = sub.bcast(done, root=0)
            if done and not recompute:
                if sub.rank == 0 and verbose:
                    how = "" if done == "complete" else f" ({done}, which a rerun would repeat)"
                    print(f"[sweep] {spec.name}: finished earlier{how}, not recomputed", flush=True)
                statuses[i] = done
                continue
            if sub.rank == 0 and verbose:
                print(f"[sweep] {spec.name}: running", flush=True)
            statuses[i] = run_spec(spec, path, sub, verbose=verbose)
            if statuses[i] == "interrupted":
                break
    finally:
        sub.Free()
    gathered = comm.allgather(statuses if comm.rank % k == 0 else {})
    status = {i: s for part in gathered for i, s in part.items()}
    results = [RunResult(spec, out / spec.name) for spec in specs]
    if any(s == "interrupted" for s in status.values()):
        raise SweepError("the sweep was interrupted; run it again to resume")
    failed = [f"{specs[i].name} ({s})" for i, s in sorted(status.items()) if s != "complete"]
    if failed:
        say(f"[sweep] incomplete: {', '.join(failed)}")
        if strict:
            raise SweepError(f"runs did not complete: {', '.join(failed)}")
    return results
