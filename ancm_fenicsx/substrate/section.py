"""Fields on the y-z symmetry plane (x = 0), sampled from the distributed FE solution.

The paper's Figs. 5 and 11 show von Mises stress and vertical displacement "with a view cut at
the y-z plane of symmetry". At each field output time every rank evaluates the displacement and
the von Mises stress at the grid points it owns
(:class:`~ancm_fenicsx.substrate.points.PointLocator`); one ``Reduce(SUM)`` brings the section
to rank 0, which appends it to ``section.h5``:

=============== ================ =============================================================
dataset         units            meaning
=============== ================ =============================================================
y_m             m                grid abscissae on the plane x = 0 (y >= 0 in a quarter model)
z_m             m                grid depths, z >= 0 into the substrate
time_s          s                the field output times
u_y, u_z        m                displacement components, shape (n_t, n_z, n_y); u_z > 0 is a
                                 depression
von_mises       Pa               von Mises stress (of the deviatoric stress; DG0, per cell)
=============== ================ =============================================================

This happens a handful of times per run, outside the step loop's hot path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mpi4py import MPI

from ancm_fenicsx.substrate.points import PointLocator

__all__ = ["SectionSampler", "default_section_grid"]


def default_section_grid(
    half_width_m: float, depth_m: float, spacing_m: float, quarter: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Regular (y, z) grid on the plane x = 0.

    Args:
        half_width_m: the grid spans |y| <= half_width_m (0 <= y in a quarter model).
        depth_m: and 0 <= z <= depth_m.
        spacing_m: target point spacing.
        quarter: only y >= 0.
    """
    ny = max(2, int(round(half_width_m / spacing_m)) + 1)
    nz = max(2, int(round(depth_m / spacing_m)) + 1)
    y = np.linspace(0.0, half_width_m, ny)
    if not quarter:
        y = np.concatenate([-y[:0:-1], y])
    return y, np.linspace(0.0, depth_m, nz)


class SectionSampler:
    """Samples u and von Mises on a (y, z) grid at x = 0 and writes ``section.h5`` (rank 0).

    Collective: construct and call :meth:`write` on every rank of ``comm``.

    Args:
        mesh: the substrate mesh (z into the substrate, impact face z = 0).
        comm: the run's communicator.
        y_m: grid abscissae [m].
        z_m: grid depths [m].
        path: the HDF5 file rank 0 writes.
        to_mesh_points: maps the grid's (y, z) arrays to the mesh points (n, 3) ((0, y, z)
            when None; (y, z, 0) in the (r, z) plane of an axisymmetric model).
        components: the displacement components sampled as (u_y, u_z).
    """

    def __init__(
        self,
        mesh,
        comm: MPI.Comm,
        y_m: np.ndarray,
        z_m: np.ndarray,
        path: Path,
        resume_count: int | None = None,
        to_mesh_points=None,
        components: tuple[int, int] = (1, 2),
    ):
        self.comm = comm
        self.y_m = np.asarray(y_m, dtype=float)
        self.z_m = np.asarray(z_m, dtype=float)
        self.components = components
        Y, Z = np.meshgrid(self.y_m, self.z_m)  # (n_z, n_y)
        if to_mesh_points is None:
            points = np.column_stack([np.zeros(Y.size), Y.ravel(), Z.ravel()])
        else:
            points = to_mesh_points(Y.ravel(), Z.ravel())
        where = PointLocator(mesh, points, "section points")
        self._index = where.mine
        self._points = points[where.mine]
        self._cells = where.cells
        self._local = np.zeros((3, points.shape[0]))
        self._global = np.zeros_like(self._local) if comm.rank == 0 else None
        self.path = Path(path)
        self.n_written = 0 if resume_count is None else resume_count
        if comm.rank == 0 and resume_count is not None and self.path.exists():
            self._resume(resume_count)
        elif comm.rank == 0:
            import h5py

            with h5py.File(self.path, "w") as f:
                f.attrs["plane"] = "x = 0 (the y-z plane of symmetry)"
                f.attrs["sign_convention"] = "z points into the substrate; u_z > 0 is a depression"
                for name, data in (("y_m", self.y_m), ("z_m", self.z_m)):
                    f[name] = data
                    f[name].attrs["units"] = "m"
                f.create_dataset("time_s", (0,), maxshape=(None,), dtype="f8")
                f["time_s"].attrs["units"] = "s"
                shape = (0, self.z_m.size, self.y_m.size)
                for name, unit in (("u_y", "m"), ("u_z", "m"), ("von_mises", "Pa")):
                    f.create_dataset(name, shape, maxshape=(None,) + shape[1:], dtype="f8")
                    f[name].attrs["units"] = unit

    def _resume(self, count: int) -> None:
        """Rank 0, after a restart: keep the first ``count`` sections (those written before
        the checkpoint); the run writes the later ones again."""
        import h5py

        with h5py.File(self.path, "a") as f:
            for name in ("time_s", "u_y", "u_z", "von_mises"):
                f[name].resize(min(count, f[name].shape[0]), axis=0)
        self.n_written = count

    def write(self, t_s: float, u, von_mises) -> None:
        """Sample the displacement Function ``u`` and the DG0 ``von_mises`` and append them."""
        self._local[:] = 0.0
        if self._index.size:
            uv = u.eval(self._points, self._cells).reshape(self._index.size, -1)
            vm = von_mises.eval(self._points, self._cells).reshape(self._index.size)
            self._local[0, self._index] = uv[:, self.components[0]]
            self._local[1, self._index] = uv[:, self.components[1]]
            self._local[2, self._index] = vm
        self.comm.Reduce(self._local, self._global, op=MPI.SUM, root=0)
        if self.comm.rank == 0:
            import h5py

            shape = (self.z_m.size, self.y_m.size)
            with h5py.File(self.path, "a") as f:
                i = self.n_written
                f["time_s"].resize(i + 1, axis=0)
                f["time_s"][i] = t_s
                for k, name in enumerate(("u_y", "u_z", "von_mises")):
                    f[name].resize(i + 1, axis=0)
                    f[name][i] = self._global[k].reshape(shape)
        self.n_written += 1
