"""Reading runs back: one place for what the table, the figures and the summaries compute.

* :func:`load_history` reads ``history.h5`` into arrays and its attributes;
* :func:`time_since_contact_s`: SPH runs start one dx above the face, so their times are
  shifted by the run's ``time_origin_s`` (0 for the ANCM models);
* :func:`moving_average` is the one smoothed force of the package (the SPH contact force of a
  cut-lattice droplet carries a spike per lattice layer; its 0.1 ms average is what the paper's
  figures compare), :func:`peak_force` the peak every table and figure quotes;
* :func:`droplet_momentum_N_s` is m U0 of a run's droplet;
* :class:`RunResult` is a run's folder, read lazily.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from sph.impact import FORCE_WINDOW_S, empirical_peak_force_N, moving_average

__all__ = [
    "DETERMINISTIC_FAILURES",
    "FORCE_WINDOW_S",
    "RunResult",
    "droplet_momentum_N_s",
    "empirical_peak_force_N",
    "load_history",
    "moving_average",
    "peak_force",
    "time_since_contact_s",
    "trapezoid",
]


#: statuses of runs that ended early for a reason their inputs determine: rerunning them gives
#: the same failure, so a sweep counts them as done (``recompute=True`` forces a rerun)
DETERMINISTIC_FAILURES = ("nan", "blow-up", "unstable")


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal time integral of a sampled series."""
    if y.size < 2:
        return 0.0
    return float(0.5 * np.sum((y[1:] + y[:-1]) * np.diff(t)))


def peak_force(t_s: np.ndarray, f_N: np.ndarray, smoothed: bool) -> tuple[float, float]:
    """The peak of a force history and its time [N, s]: of its :data:`FORCE_WINDOW_S` moving
    average if ``smoothed`` (the SPH contact force), else of the force itself."""
    if f_N.size == 0:
        return float("nan"), float("nan")
    y = moving_average(t_s, f_N, FORCE_WINDOW_S) if (smoothed and t_s.size > 1) else f_N
    i = int(np.argmax(y))
    return float(y[i]), float(t_s[i])


def load_history(run_dir: str | Path) -> dict:
    """Read a run's ``history.h5`` into plain arrays (by dataset path) and ``"attrs"``."""
    import h5py

    data: dict[str, Any] = {}
    with h5py.File(Path(run_dir) / "history.h5", "r") as f:
        f.visititems(
            lambda name, item: (
                data.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None
            )
        )
        data["attrs"] = {
            k: (v.item() if hasattr(v, "item") and np.ndim(v) == 0 else v)
            for k, v in f.attrs.items()
        }
    return data


def time_origin_s(history: dict) -> float:
    """The simulated time of first contact of a run [s] (0 for ANCM models)."""
    a = history["attrs"]
    shift = a.get("time_origin_s", a.get("sph.first_contact_time_s"))
    if shift is None and "sph.contact_distance_m" in a:  # runs written before either
        shift = (a["sph.dx_m"] - a["sph.contact_distance_m"]) / a["droplet.speed_m_s"]
    return float(shift or 0.0)


def time_since_contact_s(history: dict) -> np.ndarray:
    """The history's times since first contact [s]."""
    return history["time"] - time_origin_s(history)


def droplet_momentum_N_s(attrs: dict) -> float:
    """m U0 = rho_l (4/3) pi R0^3 U0 of a run's droplet [N s], from its attributes."""
    mass = attrs["droplet.density_kg_m3"] * 4.0 / 3.0 * np.pi * attrs["droplet.radius_m"] ** 3
    return float(mass * attrs["droplet.speed_m_s"])


class RunResult:
    """A run's outputs, read lazily from its folder (on any rank).

    Args:
        spec: what was run (a :class:`~ancm_fenicsx.study.spec.RunSpec`: ``name``, ``label``,
            ``model``, ``case``).
        path: the run's folder.
    """

    def __init__(self, spec, path: str | Path):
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
        """``history.h5`` as arrays (:func:`load_history`)."""
        if self._history is None:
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
        return time_origin_s(self.history)

    def peak_force(self) -> tuple[float, float]:
        """The run's peak force [N] and its time since contact [s] (``summary.json``)."""
        s = self.summary
        return s["peak_force_N"], s["peak_force_time_s"] - self.time_origin_s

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
