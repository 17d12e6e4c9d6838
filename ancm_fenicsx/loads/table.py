"""Pressure load tables p(r, t): read, interpolated and written in one place.

:class:`TabulatedLoad` interpolates a CSV or HDF5 table (layout in its docstring);
:func:`rigid_wall_load` reads a dimensionless rigid-wall table
(:mod:`ancm_fenicsx.loads.rigid_wall`) and scales it to a droplet; :func:`write_load_table`
tabulates any load;
:func:`write_rigid_wall_table` writes the rigid-wall droplet's table with its metadata.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numba
import numpy as np

from ancm_fenicsx.config import check_load_table
from ancm_fenicsx.loads.base import PressureLoad

__all__ = ["TabulatedLoad", "rigid_wall_load", "write_load_table"]


class TabulatedLoad(PressureLoad):
    """A pressure p(r, t) tabulated on a grid, interpolated bilinearly in r and t.

    Outside the table the pressure is zero: for r beyond the last radius and for t outside
    [t_first, t_last]. Files (SI units):

    * CSV: a header line ``t_s,r_m,p_Pa`` and one row per grid point, every (t, r) pair present;
    * HDF5: datasets ``t_s`` (nt,), ``r_m`` (nr,) and ``p_Pa`` (nt, nr).

    Args:
        t_s: increasing sample times [s], shape (nt,), from t >= 0.
        r_m: increasing sample radii [m], shape (nr,), from r >= 0 (0: the axis).
        p_Pa: pressures [Pa], shape (nt, nr).

    Raises:
        ValueError: the arrays are not such a table (:func:`ancm_fenicsx.config.
            check_load_table`, naming the array).
    """

    def __init__(self, t_s: np.ndarray, r_m: np.ndarray, p_Pa: np.ndarray):
        check_load_table(t_s, r_m, p_Pa)  # (ValueError: CaseError is one)
        self.t_s = np.ascontiguousarray(t_s, dtype=float)
        self.r_m = np.ascontiguousarray(r_m, dtype=float)
        self.p_Pa = np.ascontiguousarray(p_Pa, dtype=float)
        nr = self.r_m.size
        self.end_time_s = float(self.t_s[-1])
        self._row = np.zeros(nr)
        self._row2 = np.zeros(nr)
        # per time row, the radius beyond which the interpolated pressure is zero: the node
        # after the last non-zero sample (0 for an all-zero row)
        nonzero = self.p_Pa != 0.0
        last = np.where(nonzero.any(axis=1), nr - 1 - np.argmax(nonzero[:, ::-1], axis=1), -1)
        self._row_support_m = np.where(last < 0, 0.0, self.r_m[np.minimum(last + 1, nr - 1)])

    @classmethod
    def from_file(cls, path: str | Path) -> TabulatedLoad:
        """Read a CSV or HDF5 table (see the class docstring for the layout).

        Raises:
            FileNotFoundError: no such file.
            ValueError: the file is not such a table, naming the file and the dataset, the
                column or the line.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"pressure table {path} does not exist")
        hdf5 = path.suffix.lower() in (".h5", ".hdf5")
        try:
            return cls(*(_read_hdf5(path) if hdf5 else _read_csv(path)))
        except ValueError as err:
            raise ValueError(f"{path}: {err}") from None

    def _bracket(self, t_s: float) -> tuple[int, float]:
        """The time row k with t_k <= t_s <= t_{k+1}, and the weight of row k + 1."""
        k = min(int(np.searchsorted(self.t_s, t_s, side="right")) - 1, self.t_s.size - 2)
        return k, (t_s - self.t_s[k]) / (self.t_s[k + 1] - self.t_s[k])

    def pressure_Pa(self, r_m, t_s, out=None):
        r_m = np.ascontiguousarray(r_m, dtype=float).ravel()
        if out is None:
            out = np.empty_like(r_m)
        if t_s < self.t_s[0] or t_s > self.t_s[-1]:
            out[:] = 0.0
            return out
        k, w = self._bracket(t_s)
        row = self._row
        np.multiply(self.p_Pa[k], 1.0 - w, out=row)
        np.multiply(self.p_Pa[k + 1], w, out=self._row2)
        row += self._row2
        _interp_or_zero(r_m, self.r_m, row, out)
        return out

    def support_radius_m(self, t_s):
        if t_s < self.t_s[0] or t_s > self.t_s[-1]:
            return 0.0
        k, w = self._bracket(t_s)
        rows = self._row_support_m[k : k + 2][[w < 1.0, w > 0.0]]
        return float(rows.max())

    def max_support_radius_m(self, t_end_s: float) -> float:
        # every row that can weigh on [t_first, t_end_s]: those up to t_end_s and the next one
        n = int(np.searchsorted(self.t_s, t_end_s, side="right")) + 1
        return float(self._row_support_m[: min(n, self.t_s.size)].max(initial=0.0))


_COLUMNS = ("t_s", "r_m", "p_Pa")


def _read_hdf5(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The datasets ``t_s``, ``r_m``, ``p_Pa`` of an HDF5 file (ValueError naming what is
    missing)."""
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise ValueError(f"not an HDF5 file ({err})") from None
    with f:
        missing = [k for k in _COLUMNS if not isinstance(f.get(k), h5py.Dataset)]
        if missing:
            raise ValueError(f"no dataset {', '.join(missing)} (expected t_s, r_m and p_Pa)")
        return tuple(np.asarray(f[k][()]) for k in _COLUMNS)


def _read_csv(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid of a CSV table ``t_s,r_m,p_Pa`` (ValueError naming the line or column)."""
    try:
        lines = list(csv.reader(io.StringIO(path.read_text())))
    except (UnicodeDecodeError, csv.Error) as err:
        raise ValueError(f"not a CSV text file ({err})") from None
    if not lines:
        raise ValueError("empty file: expected the header 't_s,r_m,p_Pa' and one row a sample")
    header = [h.strip() for h in lines[0]]
    if header != list(_COLUMNS):
        raise ValueError(f"header must be 't_s,r_m,p_Pa', found {header}")
    values = []
    for n, row in enumerate(lines[1:], start=2):
        if not row:
            continue
        try:
            t, r, p = (float(v) for v in row)
        except ValueError:
            raise ValueError(f"line {n}: expected 3 numbers t_s, r_m, p_Pa, got {row}") from None
        values.append((t, r, p))
    rows = np.array(values, dtype=float).reshape(-1, 3)
    finite = np.isfinite(rows)
    if not finite.all():
        column = _COLUMNS[int(np.argmin(finite.all(axis=0)))]
        line = int(np.argmin(finite.all(axis=1))) + 2
        raise ValueError(f"{column}: a non-finite value (line {line}); every value must be finite")
    t, r = np.unique(rows[:, 0]), np.unique(rows[:, 1])
    pairs = np.unique(rows[:, :2], axis=0).shape[0]
    if not rows.shape[0] == pairs == t.size * r.size:
        raise ValueError(
            f"the (t_s, r_m) samples do not form a full grid: {rows.shape[0]} rows, {pairs} "
            f"distinct pairs, {t.size} times x {r.size} radii"
        )
    order = np.lexsort((rows[:, 1], rows[:, 0]))
    return t, r, rows[order, 2].reshape(t.size, r.size)


@numba.njit(cache=True)
def _interp_or_zero(x, xp, fp, out):  # pragma: no cover - numba
    n = xp.shape[0]
    for i in range(x.shape[0]):
        xi = x[i]
        if xi < xp[0] or xi > xp[n - 1]:
            out[i] = 0.0
            continue
        lo, hi = 0, n - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if xp[mid] <= xi:
                lo = mid
            else:
                hi = mid
        w = (xi - xp[lo]) / (xp[hi] - xp[lo])
        out[i] = (1.0 - w) * fp[lo] + w * fp[hi]


def rigid_wall_load(path: str | Path, droplet, reynolds_rtol: float = 0.01) -> TabulatedLoad:
    """A dimensionless rigid-wall pressure table (:mod:`ancm_fenicsx.loads.rigid_wall`) scaled to a
    droplet: t = t* R0/U0, r = r* R0, p = p* rho U0^2.

    Args:
        path: the table's HDF5 file.
        droplet: the droplet's section (radius, speed, density, kinematic viscosity).
        reynolds_rtol: how far the droplet's Reynolds number 2 R0 U0 / nu may lie from the
            table's (the table's physics is that of its Re; the SPH droplet has no surface
            tension, so the Weber number does not enter).

    Raises:
        FileNotFoundError, ValueError: no such file, not a rigid-wall table, another Re.
    """
    import h5py

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"rigid-wall table {path} does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise ValueError(f"{path} is not an HDF5 file ({err})") from None
    with f:
        names = ("t_nondim", "r_nondim", "p_nondim")
        missing = [k for k in names if not isinstance(f.get(k), h5py.Dataset)]
        if missing or "reynolds_number" not in f.attrs:
            raise ValueError(
                f"{path} is not a rigid-wall table (no {', '.join(missing or ['reynolds_number'])})"
            )
        t, r, p = (np.asarray(f[k][()]) for k in names)
        re_table = float(f.attrs["reynolds_number"])
    try:
        check_load_table(t, r, p, names)  # (the dimensionless arrays, as the file names them)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    R0, U0, rho = droplet.radius_m, droplet.speed_m_s, droplet.density_kg_m3
    re = 2.0 * R0 * U0 / droplet.kinematic_viscosity_m2_s
    if not abs(re / re_table - 1.0) <= reynolds_rtol:
        raise ValueError(
            f"{path} was made for Re = {re_table:.4g}, the droplet has Re = {re:.4g}: make a "
            "table for this droplet (ancm rigid-wall-table CASE)"
        )
    return TabulatedLoad(t * (R0 / U0), r * R0, p * (rho * U0**2))


def write_load_table(
    load: PressureLoad, t_s: np.ndarray, r_m: np.ndarray, path: str | Path
) -> Path:
    """Tabulate ``load`` on the grid (t_s x r_m) into a CSV or HDF5 file (see TabulatedLoad)."""
    path = Path(path)
    p = np.array([load.pressure_Pa(r_m, float(t)) for t in t_s])
    if path.suffix.lower() in (".h5", ".hdf5"):
        import h5py

        with h5py.File(path, "w") as f:
            f["t_s"], f["r_m"], f["p_Pa"] = t_s, r_m, p
            f["t_s"].attrs["units"], f["r_m"].attrs["units"], f["p_Pa"].attrs["units"] = (
                "s",
                "m",
                "Pa",
            )
        return path
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["t_s", "r_m", "p_Pa"])
        for i, t in enumerate(t_s):
            for j, r in enumerate(r_m):
                writer.writerow([repr(float(t)), repr(float(r)), repr(float(p[i, j]))])
    return path
