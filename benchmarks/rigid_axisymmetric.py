"""The ring droplet on the rigid wall: convergence in spacing, a sound-speed sweep, packings.

    python benchmarks/rigid_axisymmetric.py convergence --runs results/rigid-axi \\
        --out docs/figures/rigid-axisymmetric
    python benchmarks/rigid_axisymmetric.py sound-speed --runs results/rigid-axi \\
        --out docs/figures/rigid-axisymmetric
    python benchmarks/rigid_axisymmetric.py seeds --runs results/rigid-axi \\
        --out docs/figures/rigid-axisymmetric

Case 1's droplet (``cases/case1.toml``, its ``[sph]`` parameters) with
:func:`sph.axisymmetric.rigid.run_rigid_wall_axisymmetric`, wall nodes every ``dx``.
``convergence`` (``--hoop-term``: the ring droplet's, default case 1's) runs R0/24 and R0/48
to 3 ms, R0/96 and R0/128 to 0.8 ms
(``--spacings``, ``--end-times-s``: one end time per spacing, since the start) at the case's c0
(20 U0) and reports, per spacing, the 0.1 ms-averaged and raw peaks and their times (also in
``rho U0^2 D0^2`` and ``D0/U0``), the raw/averaged peak ratio, the impulse since contact at fixed
times, the early impulse over Wagner's at 25 and 75 us, the square-root fit of the rise
(coefficient and time shift), the ringing (:mod:`sph.axisymmetric.impact_analysis`), and for
the three finest spacings the observed order, Richardson value and GCI
(:mod:`ancm_fenicsx.study.convergence`), with the peaks against the published anchors.
``sound-speed`` runs R0/64 to 0.4 ms at c0 = 20, 40, 80 U0 and adds the contact line's Mach
number. ``seeds`` runs realisations of the initial packing (its jitter's seed; 12 at R0/24 at
c0 = 20 and 40 U0, 6 at R0/48, to 0.6 ms since contact) and compares each seed's averaged peak,
and the averaged peak of the seeds' mean force history, with the 3D R0/24 droplet's
(``cases/loads/rigid-wall-packed-R0_24.h5``). Each writes ``NAME.json``, ``NAME.md`` and
``NAME.png`` into ``--out``; every run's history is kept in ``--runs``
(``R0_<n>-c<c0>[-s<seed>][-<hoop term>].npz``) and reused when it reaches the end time
asked (``run`` makes one of them alone). Results and costs: docs/rigid_wall_convergence.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CASE = REPO / "cases" / "case1.toml"

#: the published anchors of the rigid-wall peak, F1 / (rho U0^2 D0^2) at t1 U0 / D0
#: (Sanjay et al., JFM 2025: DNS at Oh = 0.0025, the experiments' mean at Oh = 0.0026)
ANCHORS = {"DNS, Oh = 0.0025": (0.815, 0.167), "experiments, Oh = 0.0026": (0.833, 0.209)}
#: the half range of an oscillatory metric within which its finest value is its reference, and
#: the GCI above which a Richardson value is not used (the finest is)
TOLERANCE = 0.05
#: the early-rise check times [s since contact] and the fitting window of the rise [s]
WAGNER_TIMES_S = (25e-6, 75e-6)
FIT_WINDOW_S = (0.0, 75e-6)
#: successive windows [us since contact] of the fitted coefficient: how the rise bends
BEND_WINDOWS_US = ((0, 25), (25, 75), (75, 150))
#: the impulse's fixed times [s since contact] (those beyond a run's end are left out)
IMPULSE_TIMES_S = (0.1e-3, 0.25e-3, 0.35e-3, 0.75e-3, 2.95e-3)
#: the ringing's window [s since contact]: after the first rise, inside the shortest run
RINGING_WINDOW_S = (0.1e-3, 0.38e-3)
#: the 3D droplet's ringing is at 11 kHz = c0 / 3.6 mm at c0 = 40 m/s (docs/sph.md): the band's
#: centre of the acoustic ringing is c0 / ACOUSTIC_LENGTH_M
ACOUSTIC_LENGTH_M = 3.6e-3
#: spacings R0/n and end times [s] of ``convergence``; spacing and sound speeds of ``sound-speed``
SPACINGS = (24, 48, 96, 128)
END_TIMES_S = (3e-3, 3e-3, 0.8e-3, 0.8e-3)
SWEEP_SPACING = 64
SWEEP_C0_M_S = (40.0, 80.0, 160.0)
SWEEP_END_TIME_S = 0.4e-3
#: ``seeds``: (R0 / dx, c0 [m/s] or None for the case's, number of seeds) of each group, the
#: end time [s since the start], the window [s since contact] of the mean history's swing
SEED_GROUPS = ((24, None, 12), (24, 80.0, 12), (48, None, 6))
SEED_END_TIME_S = 0.65e-3
SWING_WINDOW_S = (0.15e-3, 0.45e-3)
#: the 3D packed droplet's R0/24 rigid-wall table, whose wall force ``seeds`` compares with
REFERENCE_3D = REPO / "cases" / "loads" / "rigid-wall-packed-R0_24.h5"

__all__ = [
    "ANCHORS",
    "analyse",
    "convergence",
    "load_or_run",
    "markdown_table",
    "run_one",
    "seeds",
    "sound_speed",
]


def run_one(
    n: int,
    c0_m_s: float | None,
    end_time_s: float,
    path: Path,
    seed: int | None = None,
    hoop_term: str | None = None,
) -> dict:
    """Run the ring droplet of case 1 at ``dx = R0/n`` and sound speed ``c0_m_s`` (the case's
    if None) to ``end_time_s`` (s since the start) against the rigid wall with nodes every
    ``dx``, its packing jittered with ``seed`` (None: the package's droplet), with the hoop
    term ``hoop_term`` (None: the case's); save the history to ``path`` (npz) and return its
    metadata."""
    from ancm_fenicsx.config import load_case
    from sph.axisymmetric.droplet import JITTER_SEED
    from sph.axisymmetric.rigid import run_rigid_wall_axisymmetric

    base = load_case(CASE).droplet
    overrides = {"sph.dx_m": base.radius_m / n, "sph.geometry": "axisymmetric"}
    if c0_m_s is not None:
        overrides["sph.sound_speed_m_s"] = c0_m_s
    if hoop_term is not None:
        overrides["sph.hoop_term"] = hoop_term
    case = load_case(CASE, overrides)
    d, p = case.droplet, case.sph_parameters
    start = time.perf_counter()
    r = run_rigid_wall_axisymmetric(
        d.radius_m, d.speed_m_s, d.density_kg_m3, d.kinematic_viscosity_m2_s,
        dx_m=p.dx_m, end_time_s=end_time_s, params=p, wall_spacing_m=p.dx_m,
        packing_seed=JITTER_SEED if seed is None else seed,
    )  # fmt: skip
    meta = {
        "n": n, "dx_m": r.dx_m, "c0_m_s": r.c0_m_s, "end_time_s": float(r.time_s[-1]),
        "impact_time_s": r.impact_time_s, "n_particles": r.n_particles, "n_steps": r.n_steps,
        "wall_time_s": time.perf_counter() - start, "mass_kg": r.total_mass_kg,
        "radius_m": d.radius_m, "speed_m_s": d.speed_m_s, "density_kg_m3": d.density_kg_m3,
        "kinematic_viscosity_m2_s": d.kinematic_viscosity_m2_s,
        "momentum_balance_error": r.momentum_balance_error,
        "packing_seed": JITTER_SEED if seed is None else seed,
        "hoop_term": p.hoop_term,
    }  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, time_s=r.time_s, force_N=r.force_N, meta=json.dumps(meta))
    return meta


def load_or_run(
    runs: Path,
    n: int,
    c0_m_s: float | None,
    end_time_s: float,
    seed: int | None = None,
    hoop_term: str | None = None,
) -> tuple[np.ndarray, np.ndarray, dict]:
    """The history ``(t_s, force_N, meta)`` of one run from ``runs``, run first if absent or
    shorter than ``end_time_s`` (``seed``, ``hoop_term``: as :func:`run_one`)."""
    tail = ("" if seed is None else f"-s{seed}") + ("" if hoop_term is None else f"-{hoop_term}")
    path = runs / f"R0_{n}-c{'case' if c0_m_s is None else f'{c0_m_s:g}'}{tail}.npz"
    if path.is_file():
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            if meta["end_time_s"] >= end_time_s * (1 - 1e-9):
                return z["time_s"], z["force_N"], meta
    print(f"running R0/{n}, c0 = {c0_m_s or 'case'} m/s, to {end_time_s * 1e3:g} ms", flush=True)
    meta = run_one(n, c0_m_s, end_time_s, path, seed, hoop_term)
    print(json.dumps(meta), flush=True)
    with np.load(path) as z:
        return z["time_s"], z["force_N"], meta


def analyse(t_s: np.ndarray, force_N: np.ndarray, meta: dict) -> dict[str, float]:
    """The metrics of one run (module docstring); times since contact, scaled by ``D0/U0``
    where so named, forces by ``rho U0^2 D0^2``."""
    from ancm_fenicsx.io.results import peak_force
    from sph.axisymmetric import impact_analysis as ia

    rho, u0, r0 = meta["density_kg_m3"], meta["speed_m_s"], meta["radius_m"]
    t = t_s - meta["impact_time_s"]
    scale_N, tau_s = rho * u0**2 * (2 * r0) ** 2, 2 * r0 / u0
    avg_N, avg_t = peak_force(t, force_N, smoothed=True)
    raw_N, raw_t = peak_force(t, force_N, smoothed=False)
    early = ia.impulse_at(t, force_N, WAGNER_TIMES_S)
    early /= ia.wagner_impulse_N_s(WAGNER_TIMES_S, rho, u0, r0)
    a_w = ia.wagner_coefficient(rho, u0, r0)
    fit = ia.fit_square_root_rise(t, force_N, *FIT_WINDOW_S)
    fit2 = ia.fit_square_root_rise(t, force_N, *FIT_WINDOW_S, method="force_squared")
    ring = ia.ringing(t, force_N, *RINGING_WINDOW_S)
    acoustic_Hz = meta["c0_m_s"] / ACOUSTIC_LENGTH_M
    ring_a = ia.ringing(t, force_N, *RINGING_WINDOW_S, center_Hz=acoustic_Hz)
    mach = ia.contact_line_mach(WAGNER_TIMES_S, r0, u0, meta["c0_m_s"])
    out = {
        "peak_force_avg_N": avg_N, "peak_force_avg_time_ms": 1e3 * avg_t,
        "F1_avg": avg_N / scale_N, "t1_avg": avg_t / tau_s,
        "peak_force_raw_N": raw_N, "peak_force_raw_time_ms": 1e3 * raw_t,
        "F1_raw": raw_N / scale_N, "t1_raw": raw_t / tau_s, "raw_over_avg_peak": raw_N / avg_N,
        "impulse_over_wagner_25us": early[0], "impulse_over_wagner_75us": early[1],
        "fit_coefficient_over_wagner": fit.coefficient / a_w,
        "fit_time_shift_us": 1e6 * fit.time_shift_s,
        "fit_F2_coefficient_over_wagner": fit2.coefficient / a_w,
        "fit_F2_time_shift_us": 1e6 * fit2.time_shift_s,
        "ringing_frequency_kHz": 1e-3 * ring.frequency_Hz,
        "ringing_amplitude_over_avg_peak": ring.amplitude_N / avg_N,
        "fast_rms_over_avg_peak": ring.rms_N / avg_N,
        "acoustic_band_centre_kHz": 1e-3 * acoustic_Hz,
        "acoustic_band_peak_kHz": 1e-3 * ring_a.frequency_Hz,
        "acoustic_band_amplitude_over_avg_peak": ring_a.amplitude_N / avg_N,
        "contact_line_mach_25us": float(mach[0]), "contact_line_mach_75us": float(mach[1]),
    }  # fmt: skip
    for lo, hi in BEND_WINDOWS_US:
        fit_w = ia.fit_square_root_rise(t, force_N, 1e-6 * lo, 1e-6 * hi)
        out[f"fit_coefficient_{lo}_{hi}us_over_wagner"] = fit_w.coefficient / a_w
    momentum = meta["mass_kg"] * u0
    for at in IMPULSE_TIMES_S:
        if at <= t[-1]:
            out[f"impulse_{1e3 * at:g}ms_over_mU0"] = (
                float(ia.impulse_at(t, force_N, at)[0]) / momentum
            )
    return out


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table of already formatted cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


def _fmt(v: object) -> str:
    """Four significant digits, "-" for a missing or non-finite value."""
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.4g}"


def _run_rows(runs: list[dict], label_key: str) -> str:
    """The per-run table: one column per run, one row per metric (and the run's cost)."""
    keys = list(dict.fromkeys(k for r in runs for k in r["metrics"]))
    header = ["metric"] + [r["label"] for r in runs]
    rows = [[k] + [_fmt(r["metrics"].get(k)) for r in runs] for k in keys]
    for k in ("n_particles", "n_steps", "wall_time_s", "end_time_s"):
        rows.append([k] + [_fmt(float(r["meta"][k])) for r in runs])
    return markdown_table(header, rows)


def _convergence_rows(table: dict[str, dict]) -> str:
    """Observed order, Richardson value and GCI of the three finest spacings, per metric."""
    header = ["metric", "R0/dx (finest first)", "values", "kind", "p", "Richardson", "GCI_fine"]
    rows = []
    for k, e in table.items():
        if "kind" not in e:
            continue
        n = ", ".join(f"{1.5e-3 / h:.0f}" for h in e["dx_m"][:3])
        vals = ", ".join(_fmt(v) for v in e["values"][:3])
        gci = f"{100 * e['gci_fine']:.2g} %" if np.isfinite(e["gci_fine"]) else "-"
        half = (max(e["values"][:3]) - min(e["values"][:3])) / 2 / abs(e["values"][0])
        kind = e["kind"] if e["kind"] != "oscillatory" else f"oscillatory (half range {half:.1%})"
        rows.append([k, n, vals, kind, _fmt(e["order"]), _fmt(e["extrapolated"]), gci])
    return markdown_table(header, rows)


def _runs(
    runs_dir: Path, plan: list[tuple[int, float | None, float]], hoop_term: str | None = None
) -> list[dict]:
    """Run (or reuse) and analyse every ``(n, c0, end)`` of ``plan``."""
    out = []
    for n, c0, end in plan:
        t, f, meta = load_or_run(runs_dir, n, c0, end, hoop_term=hoop_term)
        out.append({"t_s": t, "force_N": f, "meta": meta, "metrics": analyse(t, f, meta)})
    return out


def convergence(
    runs_dir: Path,
    out: Path,
    spacings=SPACINGS,
    end_times_s=END_TIMES_S,
    hoop_term: str | None = None,
) -> dict:
    """The convergence study: runs, tables, ``convergence.json``, ``convergence.md``, figure
    (``hoop_term``: the ring droplet's, None for the case's)."""
    plan = [(n, None, e) for n, e in zip(spacings, end_times_s, strict=True)]
    runs = _runs(runs_dir, plan, hoop_term)
    for r in runs:
        r["label"] = f"R0/{r['meta']['n']}"
    common = set.intersection(*(set(r["metrics"]) for r in runs))
    keys = [k for k in runs[0]["metrics"] if k in common and not k.startswith("contact_line")]
    sizes = [r["meta"]["dx_m"] for r in runs]
    table = {k: _estimate(sizes, [r["metrics"][k] for r in runs], k) for k in keys}
    text = "## Per spacing\n\n" + _run_rows(runs, "n") + "\n## Three finest spacings\n\n"
    text += _convergence_rows(table) + "\n## Anchors\n\n" + _anchor_rows(table)
    _write(out, "convergence", runs, {"convergence": table}, text)
    _figure(runs, out / "convergence.png", "rigid wall, case 1, c0 = 20 U0")
    return table


def _estimate(sizes: list[float], values: list[float], key: str) -> dict:
    """:func:`~ancm_fenicsx.study.convergence.convergence_table`'s entry of one metric (kind
    ``"no order"`` where Celik's fixed point for the order has no finite solution)."""
    from ancm_fenicsx.study.convergence import convergence_table

    return convergence_table(sizes, [{key: v} for v in values], size_key="dx_m")[key]


def _anchor_rows(table: dict[str, dict]) -> str:
    """The converged (or finest) raw and averaged peak against the published anchors."""
    from ancm_fenicsx.study.convergence import reference_value

    rows = []
    for which in ("raw", "avg"):
        (f1, bf), (t1, bt) = (_reference(table[f"{k}1_{which}"], reference_value) for k in "Ft")
        for name, (fa, ta) in ANCHORS.items():
            diff = [f"{100 * (f1 / fa - 1):+.1f} %", f"{100 * (t1 / ta - 1):+.1f} %"]
            rows.append([which, f"{f1:.4g} ({bf})", f"{t1:.4g} ({bt})", name, f"{fa}", f"{ta}",
                         *diff])  # fmt: skip
    header = ["peak", "F1 (SPH)", "t1 U0/D0 (SPH)", "anchor", "F1", "t1", "F1 diff", "t1 diff"]
    return markdown_table(header, rows)


def _reference(e: dict, reference_value) -> tuple[float, str]:
    """A metric's converged value and its basis, else the finest value and why."""
    if e.get("kind") == "no order":
        half = (max(e["values"][:3]) - min(e["values"][:3])) / 2.0 / abs(e["values"][0])
        return e["values"][0], f"finest; no order, the three finest within +-{half:.1%}"
    if e.get("kind") == "monotonic" and e["gci_fine"] > TOLERANCE:
        return e["values"][0], f"finest; Richardson's GCI {e['gci_fine']:.0%}"
    ref, basis = reference_value(e, TOLERANCE)
    return (ref, basis) if ref is not None else (e["values"][0], f"finest; {basis}")


def sound_speed(runs_dir: Path, out: Path, n: int = SWEEP_SPACING, c0s=SWEEP_C0_M_S) -> list:
    """The sound-speed sweep: runs, ``sound-speed.json``, ``sound-speed.md``, figure."""
    runs = _runs(runs_dir, [(n, c0, SWEEP_END_TIME_S) for c0 in c0s])
    for r in runs:
        r["label"] = f"c0 = {r['meta']['c0_m_s'] / r['meta']['speed_m_s']:g} U0"
    text = f"## R0/{n}, rigid wall\n\n" + _run_rows(runs, "c0")
    _write(out, "sound-speed", runs, {}, text)
    _figure(runs, out / "sound-speed.png", f"rigid wall, case 1, R0/{n}")
    return [r["metrics"] for r in runs]


def _reference_3d() -> tuple[np.ndarray, np.ndarray]:
    """The 3D packed droplet's R0/24 wall force (times since contact, N): its table's history."""
    import h5py

    with h5py.File(REFERENCE_3D) as h:
        return h["wall/time_s"][()], h["wall/force_N"][()]


def _seed_group(runs_dir: Path, n: int, c0: float | None, k: int, grid: np.ndarray) -> dict:
    """One group of :func:`seeds`: each seed's averaged peak and the seeds' mean history."""
    from sph.axisymmetric.droplet import JITTER_SEED
    from sph.impact import FORCE_WINDOW_S, moving_average

    seeds = [JITTER_SEED, *range(1, k)]
    rows, forces = [], []
    for seed in seeds:
        t, f, meta = load_or_run(runs_dir, n, c0, SEED_END_TIME_S, seed)
        since = t - meta["impact_time_s"]
        avg = moving_average(since, f, FORCE_WINDOW_S)
        i = int(np.argmax(avg))
        rows.append({"seed": seed, "peak_avg_N": float(avg[i]), "t_peak_s": float(since[i])})
        forces.append(np.interp(grid, since, f))
    mean = moving_average(grid, np.mean(forces, axis=0), FORCE_WINDOW_S)
    i = int(np.argmax(mean))
    c0_m_s = meta["c0_m_s"]
    return {"n": n, "c0_m_s": c0_m_s, "c0_U0": c0_m_s / meta["speed_m_s"], "seeds": rows,
            "mean_history_peak_avg_N": float(mean[i]), "mean_history_t_peak_s": float(grid[i]),
            "mean_history_avg_N": mean}  # fmt: skip


def seeds(runs_dir: Path, out: Path, groups=SEED_GROUPS) -> list[dict]:
    """Realisations of the packing (:data:`SEED_GROUPS`): each seed's 0.1 ms-averaged peak, the
    averaged peak of the seeds' mean force history, and that history's ratio to the 3D R0/24
    droplet's; ``seeds.json``, ``seeds.md``, ``seeds.png``."""
    from sph.impact import FORCE_WINDOW_S, moving_average

    t3, f3 = _reference_3d()
    grid = np.arange(0.0, SEED_END_TIME_S - 0.05e-3, 0.1e-6)
    ref = moving_average(grid, np.interp(grid, t3, f3), FORCE_WINDOW_S)
    ref_peak = float(ref.max())
    found = [_seed_group(runs_dir, n, c0, k, grid) for n, c0, k in groups]
    swing = (grid > SWING_WINDOW_S[0]) & (grid < SWING_WINDOW_S[1])
    rows = []
    for g in found:
        peaks = np.array([r["peak_avg_N"] for r in g["seeds"]]) / ref_peak - 1.0
        ratio = g["mean_history_avg_N"][swing] / ref[swing]
        g.update(mean_peak_rel=float(peaks.mean()), sd_peak_rel=float(peaks.std(ddof=1)),
                 swing=[float(ratio.min()), float(ratio.max())])  # fmt: skip
        mean_peak = g["mean_history_peak_avg_N"]
        rows.append([f"R0/{g['n']}", f"{g['c0_U0']:g} U0", str(len(peaks)),
                     f"{100 * peaks.min():+.1f} to {100 * peaks.max():+.1f} %",
                     f"{100 * g['mean_peak_rel']:+.1f} +- {100 * g['sd_peak_rel']:.1f} %",
                     f"{mean_peak:.5f} N ({100 * (mean_peak / ref_peak - 1):+.1f} %)",
                     f"{g['swing'][0]:.2f}-{g['swing'][1]:.2f}"])  # fmt: skip
    header = ["spacing", "c0", "seeds", "averaged peak, each seed", "mean +- sd",
              "averaged peak of the mean history", "mean history / 3D, 0.15-0.45 ms"]  # fmt: skip
    text = (f"## Packing realisations, rigid wall, against the 3D R0/24 droplet (c0 = 20 U0, "
            f"averaged peak {ref_peak:.5f} N)\n\n" + markdown_table(header, rows))  # fmt: skip
    _write_seeds(out, found, grid, ref, text)
    return found


def _write_seeds(
    out: Path, groups: list[dict], grid: np.ndarray, ref: np.ndarray, text: str
) -> None:
    """``seeds.json``, ``seeds.md`` and ``seeds.png`` (mean history over the 3D one)."""
    from ancm_fenicsx.plots.style import pyplot, save

    out.mkdir(parents=True, exist_ok=True)
    data = [{k: v for k, v in g.items() if k != "mean_history_avg_N"} for g in groups]
    (out / "seeds.json").write_text(json.dumps({"groups": data}, indent=2) + "\n")
    (out / "seeds.md").write_text(text)
    print(text)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for g in groups:
        ax.plot(1e3 * grid, g["mean_history_avg_N"] / ref, lw=1.3,
                label=f"R0/{g['n']}, c0 = {g['c0_U0']:g} U0, {len(g['seeds'])} seeds")  # fmt: skip
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set(xlabel="t since contact [ms]", ylabel="ring / 3D (0.1 ms-averaged)", ylim=(0.7, 1.3))
    ax.set_title("the seeds' mean force history over the 3D R0/24 droplet's")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(fig, out / "seeds.png")


def _write(out: Path, name: str, runs: list[dict], extra: dict, text: str) -> None:
    """``NAME.json`` (metrics and metadata per run, and ``extra``) and ``NAME.md``."""
    out.mkdir(parents=True, exist_ok=True)
    data = {"runs": [{"meta": r["meta"], "metrics": r["metrics"]} for r in runs], **extra}
    (out / f"{name}.json").write_text(json.dumps(data, indent=2, default=float) + "\n")
    (out / f"{name}.md").write_text(text)
    print(text)


def _figure(runs: list[dict], path: Path, title: str) -> None:
    """Force histories (raw, 0.1 ms-averaged, Wagner, anchors) and the early impulse's ratio to
    Wagner's, in units of ``rho U0^2 D0^2`` and ``D0/U0``."""
    from ancm_fenicsx.plots.style import pyplot, save
    from sph.axisymmetric import impact_analysis as ia
    from sph.impact import FORCE_WINDOW_S, moving_average, wagner_force_N

    plt = pyplot()
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    m = runs[0]["meta"]
    rho, u0, r0 = m["density_kg_m3"], m["speed_m_s"], m["radius_m"]
    scale, tau = rho * u0**2 * (2 * r0) ** 2, 2 * r0 / u0
    for r in runs:
        t = r["t_s"] - r["meta"]["impact_time_s"]
        (line,) = ax.plot(t / tau, moving_average(t, r["force_N"], FORCE_WINDOW_S) / scale,
                          lw=1.3, label=r["label"])  # fmt: skip
        ax.plot(t / tau, r["force_N"] / scale, lw=0.4, alpha=0.35, color=line.get_color())
        early = (t > 1e-6) & (t < 0.2e-3)
        ratio = ia.impulse_at(t, r["force_N"], t[early]) / ia.wagner_impulse_N_s(
            t[early], rho, u0, r0
        )
        ax2.plot(1e6 * t[early], ratio, color=line.get_color(), label=r["label"])
    tw = np.linspace(0, 0.12 * tau, 100)
    ax.plot(tw / tau, wagner_force_N(tw, rho, u0, r0) / scale, "k:", label="Wagner")
    for (name, (fa, ta)), mk in zip(ANCHORS.items(), "so", strict=True):
        ax.plot([ta], [fa], mk, color="k", mfc="none", label=name)
    t_end = max(r["t_s"][-1] - r["meta"]["impact_time_s"] for r in runs) / tau
    ax.set(
        xlim=(0, min(0.5, t_end)), ylim=(0, 1.3), xlabel="t U0 / D0", ylabel="F / (rho U0^2 D0^2)"
    )
    ax.set_title(f"{title}: raw (thin) and 0.1 ms-averaged")
    for at in WAGNER_TIMES_S:
        ax2.axvline(1e6 * at, color="0.5", lw=0.8, ls="--")
    ax2.axhline(1.0, color="k", lw=0.8, ls=":")
    ax2.set(xlabel="t since contact [us]", ylabel="impulse / Wagner's", ylim=(0.4, 1.3))
    ax2.set_title("early impulse against Wagner's (2/3) a_W t^(3/2)")
    ax.legend(fontsize=7)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    save(fig, path)


def main(argv: list[str] | None = None) -> int:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    one = sub.add_parser("run", help="one run into --runs")
    one.add_argument("--n", type=int, required=True, help="R0 / dx")
    one.add_argument("--c0", type=float, default=None, help="sound speed [m/s]")
    one.add_argument("--end-time-s", type=float, required=True)
    one.add_argument("--runs", type=Path, default=REPO / "results" / "rigid-axi")
    for name in ("convergence", "sound-speed", "seeds"):
        c = sub.add_parser(name, help=f"the {name} study")
        c.add_argument("--runs", type=Path, default=REPO / "results" / "rigid-axi")
        c.add_argument("--out", type=Path, default=REPO / "docs/figures/rigid-axisymmetric")
    c = sub.choices["convergence"]
    c.add_argument("--spacings", type=int, nargs="+", default=list(SPACINGS), help="R0 / dx")
    c.add_argument("--end-times-s", type=float, nargs="+", default=list(END_TIMES_S))
    for parser in (one, c):
        parser.add_argument("--hoop-term", default=None, help="the ring droplet's (case 1's)")
    args = p.parse_args(argv)
    if args.command == "run":
        load_or_run(args.runs, args.n, args.c0, args.end_time_s, hoop_term=args.hoop_term)
    elif args.command == "convergence":
        convergence(args.runs, args.out, args.spacings, args.end_times_s, args.hoop_term)
    elif args.command == "seeds":
        seeds(args.runs, args.out)
    else:
        sound_speed(args.runs, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
