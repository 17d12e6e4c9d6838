"""What every run writes to its output folder (SI units throughout).

* ``history.h5`` (h5py, rank 0): one row per time step.

  ======================== ============== ==================================================
  dataset                  units          meaning
  ======================== ============== ==================================================
  time                     s              t_n
  force/applied            N              resultant of the load applied on the impact face,
                                          along +z (the sum of the nodal load vector)
  force/surface            N              sum over the impact-face nodes of the z-component
                                          of the internal force K u_n: what a force sensor
                                          under the surface reads (applied force minus the
                                          inertia of the surface nodes)
  force/analytical         N              eq. (4) in closed form, zero after the load's end
  probes/radius            m              probe radii (points (r, 0, 0) on the face)
  probes/uz                m              u_z at the probes, shape (n_t, n_probes),
                                          positive = depression (the paper's sign)
  energy/kinetic           J              1/2 v_{n-1/2} . M v_{n+1/2}
  energy/strain            J              1/2 u_n . K u_n
  energy/external_work     J              work of the applied load
  energy/boundary_absorbed J              work done on the absorbing dashpots
  energy/viscous           J              work done on the bulk viscosity (0 if b1 = 0)
  ======================== ============== ==================================================

  Quarter-model runs report full-body forces and energies. Attributes: every case parameter
  (``section.key``), ``model``, ``ranks``, package and dolfinx versions, ``complete`` (false
  while running and after an interruption) and ``status``.
* ``summary.json``: peaks and their times, probe extremes, energy-balance error, sizes, timing.
* ``fields.xdmf`` (+ ``.h5``): displacement [m] and von Mises stress [Pa] at the output times.
* ``section.h5``: u_y, u_z [m] and von Mises [Pa] on the y-z symmetry plane at the output
  times, sampled on a regular grid (:mod:`ancm_fenicsx.substrate.section`) for the paper's
  Figs. 5/11.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from ancm_fenicsx.io.results import trapezoid

__all__ = ["FieldOutputs", "HistoryWriter", "summarize", "write_summary"]

_SERIES = (
    "force/applied",
    "force/surface",
    "force/analytical",
    "energy/kinetic",
    "energy/strain",
    "energy/external_work",
    "energy/boundary_absorbed",
    "energy/viscous",
)
_UNITS = {"time": "s", "force": "N", "energy": "J", "probes": "m"}


def _attr(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return np.asarray(value, dtype=float)
    if value is None:
        return "none"
    return value


class HistoryWriter:
    """Rank 0's in-memory time series, flushed to ``history.h5`` at intervals and at the end.

    Args:
        path: the HDF5 file.
        n_steps: number of rows to reserve (the run's step count + 1).
        probe_radius_m: probe radii.
        attrs: metadata written as file attributes.
        extra_series: further dataset names (``group/name``) with their units.
    """

    def __init__(
        self,
        path: Path,
        n_steps: int,
        probe_radius_m: np.ndarray,
        attrs: dict[str, Any],
        extra_series: dict[str, str] | None = None,
    ):
        self.path = Path(path)
        self.n = 0
        self.extra_units = dict(extra_series or {})
        names = ("time",) + _SERIES + tuple(self.extra_units)
        self.data = {name: np.zeros(n_steps) for name in names}
        self.data["probes/uz"] = np.zeros((n_steps, len(probe_radius_m)))
        self.probe_radius_m = np.asarray(probe_radius_m, dtype=float)
        self.attrs = {key: _attr(value) for key, value in attrs.items()}
        self.flush()

    def append(self, **values: float | np.ndarray) -> None:
        """Store one row (keys are dataset names with '/' replaced by '__')."""
        i = self.n
        for key, value in values.items():
            self.data[key.replace("__", "/")][i] = value
        self.n += 1

    def append_extra(self, values: dict[str, float]) -> None:
        """Store extra series of the row last appended (names as given to ``extra_series``)."""
        i = self.n - 1
        for name, value in values.items():
            self.data[name][i] = value

    def flush(self, status: str = "running", complete: bool = False) -> None:
        """Write the rows stored so far and the completion flag.

        The whole file is written anew under a temporary name and renamed over the old one,
        so ``history.h5`` is always a complete file, whatever stops the run (``kill -9``, a
        full disk: the previous flush's file stays).

        Raises:
            OSError: the file could not be written (the old one is kept).
        """
        import h5py

        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            with h5py.File(tmp, "w") as f:
                f.attrs.update(self.attrs)
                f.attrs["complete"] = complete
                f.attrs["status"] = status
                f["probes/radius"] = self.probe_radius_m
                f["probes/radius"].attrs["units"] = "m"
                for name, array in self.data.items():
                    f[name] = array[: self.n]
                    group = name.split("/")[0]
                    f[name].attrs["units"] = self.extra_units.get(name, _UNITS.get(group, ""))
            os.replace(tmp, self.path)
        except (OSError, RuntimeError) as err:  # h5py reports a failed write as either
            tmp.unlink(missing_ok=True)
            if isinstance(err, OSError) and err.filename:
                raise
            found = re.search(r"error message = '([^']*)'", str(err))
            why = found.group(1) if found else str(err).splitlines()[0][:200]
            raise OSError(errno.EIO, why, str(self.path)) from None

    def series(self, name: str) -> np.ndarray:
        """The stored rows of one dataset."""
        return self.data[name][: self.n]

    def rows(self) -> dict[str, np.ndarray]:
        """The rows stored so far of every dataset (views), for a checkpoint."""
        return {name: array[: self.n] for name, array in self.data.items()}

    def restore(self, rows: dict[str, np.ndarray]) -> None:
        """Continue from a checkpoint's :meth:`rows`; the next :meth:`flush` rewrites them all
        (the file holds this run's rows only up to its last flush before the stop).

        Raises:
            ValueError: the saved rows are not this history's datasets.
        """
        if set(rows) != set(self.data):
            raise ValueError("the checkpoint's history has other datasets than this run's")
        n = {array.shape[0] for array in rows.values()}
        if len(n) != 1 or n.pop() > next(iter(self.data.values())).shape[0]:
            raise ValueError("the checkpoint's history does not fit this run")
        for name, array in rows.items():
            self.data[name][: array.shape[0]] = array
            self.n = array.shape[0]


def summarize(history: HistoryWriter, extra: dict[str, Any]) -> dict[str, Any]:
    """Peaks, probe extremes and the energy balance of a run, as plain JSON types."""
    t = history.series("time")
    out: dict[str, Any] = {}

    def peak(name: str) -> tuple[float, float]:
        y = history.series(name)
        if y.size == 0:
            return math.nan, math.nan
        i = int(np.argmax(y))
        return float(y[i]), float(t[i])

    for key, name in (("applied", "force/applied"), ("surface", "force/surface")):
        value, when = peak(name)
        out[f"peak_{key}_force_N"], out[f"peak_{key}_force_time_s"] = value, when
        y = history.series(name)
        out[f"impulse_{key}_N_s"] = trapezoid(y, t)
    probes = []
    uz = history.series("probes/uz")
    for j, r in enumerate(history.probe_radius_m):
        col = uz[:, j] if uz.size else np.zeros(0)
        if col.size:
            i_dep, i_ele = int(np.argmax(col)), int(np.argmin(col))
            probes.append(
                {
                    "radius_m": float(r),
                    "max_depression_m": float(max(col[i_dep], 0.0)),
                    "max_depression_time_s": float(t[i_dep]),
                    "max_elevation_m": float(max(-col[i_ele], 0.0)),
                    "max_elevation_time_s": float(t[i_ele]),
                }
            )
    out["probes"] = probes
    ke, se = history.series("energy/kinetic"), history.series("energy/strain")
    w, d = history.series("energy/external_work"), history.series("energy/boundary_absorbed")
    b = history.series("energy/viscous")
    w_max = float(np.max(np.abs(w), initial=0.0))
    residual = float(np.max(np.abs(ke + se + d + b - w), initial=0.0))
    out["energy_balance_error"] = residual / w_max if w_max > 0 else residual
    out["energy_balance_definition"] = (
        "max|E_kin + E_strain + E_absorbed + E_viscous - W_ext| / max W_ext"
    )
    out.update(extra)
    return out


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write ``summary.json`` (rank 0)."""

    def clean(obj):
        if isinstance(obj, float) and not math.isfinite(obj):
            return None
        if isinstance(obj, dict):
            return {k: clean(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [clean(v) for v in obj]
        if isinstance(obj, np.generic):
            return clean(obj.item())
        return obj

    Path(path).write_text(json.dumps(clean(summary), indent=2) + "\n")


def _readable_h5(path: Path) -> bool:
    import h5py

    try:
        with h5py.File(path, "r"):
            return True
    except OSError:
        return False


def _xdmf_times(path: Path, comm) -> set[str]:
    """The times (as ``repr``) of every step stored in an XDMF file (rank 0 reads)."""
    times: set[str] = set()
    if comm.rank == 0 and path.exists() and _readable_h5(path.with_suffix(".h5")):
        import xml.etree.ElementTree as ET

        try:
            root = ET.parse(path).getroot()
        except ET.ParseError:
            root = None
        for node in root.iter("Time") if root is not None else ():
            try:
                times.add(repr(float(node.get("Value"))))
            except (TypeError, ValueError):
                continue
    return comm.bcast(times, root=0)


class FieldOutputs:
    """``fields.xdmf`` (displacement, von Mises) and ``section.h5`` at the output times.

    Collective: construct, :meth:`write` and :meth:`close` on every rank.

    Args:
        solver: the run's :class:`~ancm_fenicsx.substrate.solver.ExplicitSolver`.
        case: the resolved case (the section grid spans 3 R0 by 2 R0, at h_top / 2).
        out: the output folder.
    """

    def __init__(self, solver, case, out: Path, resume_count: int | None = None):
        import dolfinx.fem
        import dolfinx.io

        from ancm_fenicsx import compat
        from ancm_fenicsx.substrate.section import SectionSampler, default_section_grid

        self.u = solver.u_fn
        V0 = compat.scalar_space(solver.mesh, "DG", 0)
        self.vm = dolfinx.fem.Function(V0, name="von_mises")
        self.vm_expr = dolfinx.fem.Expression(
            solver.von_mises(self.u), compat.interpolation_points(V0)
        )
        # the file is open only while an output is written, so a run killed in between leaves
        # a valid fields.h5 behind (an HDF5 file left open is unreadable)
        self._path, self._comm = out / "fields.xdmf", solver.comm
        #: times already in fields.xdmf from before a restart (not written again)
        self._present = _xdmf_times(self._path, solver.comm) if resume_count is not None else set()
        if not self._present:
            with dolfinx.io.XDMFFile(solver.comm, str(self._path), "w") as xdmf:
                xdmf.write_mesh(solver.mesh)
        sub, r0 = case.substrate, case.droplet.radius_m
        grid = default_section_grid(
            min(3.0 * r0, 0.49 * sub.width_m),
            min(2.0 * r0, 0.99 * sub.height_m),
            0.5 * sub.h_top_m,
            solver.section_half,
        )
        self.section = SectionSampler(
            solver.mesh,
            solver.comm,
            *grid,
            out / "section.h5",
            resume_count=resume_count,
            to_mesh_points=solver.section_points_m,
            components=solver.section_components,
        )
        self.times_s: list[float] = []

    def write(self, t_s: float) -> None:
        """The fields at t_s [s]."""
        self.vm.interpolate(self.vm_expr)
        if repr(float(t_s)) not in self._present:  # after a restart: written before the stop
            import dolfinx.io

            with dolfinx.io.XDMFFile(self._comm, str(self._path), "a") as xdmf:
                xdmf.write_function(self.u, t_s)
                xdmf.write_function(self.vm, t_s)
        self.section.write(t_s, self.u, self.vm)
        self.times_s.append(t_s)

    def restore(self, times_s: np.ndarray) -> None:
        """The output times written before the checkpoint a run continues from."""
        self.times_s = [float(t) for t in times_s]

    def close(self) -> None:
        """Nothing stays open between outputs (kept for the run loop's call order)."""
