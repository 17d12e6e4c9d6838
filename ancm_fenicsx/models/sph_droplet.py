"""The SPH benchmark: the droplet as SPH particles, coupled two-way to the FE substrate.

Where the state lives. The droplet is small (about 58,000 particles at R0/24) and its step is
numba-parallel, so its state lives on rank 0 only; every FE step rank 0 gathers the impact
face (displacement and velocity of its ~14,600 nodes, in a canonical grid order fixed at
set-up), advances the droplet over the FE step, and scatters the face's contact forces back to
the ranks that own the nodes. The SPH result therefore does not depend on the number of ranks;
the FE side differs between partitions only by round-off.

Coupling per FE step [t_n, t_n+1] (explicit, staggered):

1. the face is X0 = X_ref + u_n, moving at the FE velocity v_{n-1/2}; X1 = X0 + dt v_{n-1/2};
2. the droplet is sub-cycled over the step at its own stable step (SPH's acoustic step is
   about half the FE step in case 1) against the moving face (:class:`sph.coupling.
   SurfaceCoupling`): penalty contact along the face normal, the equal and opposite force on
   the face's nodes through the bilinear shape functions. ``[sph] substepping``: with
   ``"straddling"`` (default) the last sub-step may end after t_n+1 (the face extrapolated
   along v_{n-1/2}) and its impulse is split at t_n+1, with ``"aligned"`` it is shortened to
   end on t_n+1;
3. the nodal impulse over [t_n, t_n+1] divided by dt is the FE load of step n. The droplet's
   momentum change and the impulse given to the substrate (plus, straddling, the part of the
   last sub-step still to be delivered) are then equal and opposite every step, to round-off
   (reported as ``droplet/momentum_balance``).

One class per substrate geometry, sharing this exchange through :class:`DropletCoupler`:
:class:`SPHCoupler` (the 3D droplet on the block's face of quads) and
:class:`~ancm_fenicsx.models.sph_axisymmetric.AxisymmetricSPHCoupler` (the ring droplet on
the (r, z) section's line of segments). ``DropletCoupler(ctx)`` builds the one of the case's
``[substrate] geometry`` (:data:`COUPLERS`): the loading of ``MODELS["sph"]`` (full model
only).
"""

from __future__ import annotations

import importlib
import math
import time
from typing import Any

import numpy as np
from mpi4py import MPI

from ancm_fenicsx.io.results import FORCE_WINDOW_S, moving_average, trapezoid
from ancm_fenicsx.models.base import BaseLoading, LoadingContext
from ancm_fenicsx.substrate.solver import SubstrateState

__all__ = ["COUPLERS", "DropletCoupler", "SPHCoupler", "wait_for_root"]

#: ``[substrate] geometry`` -> the ``"module:class"`` of its coupled droplet
COUPLERS: dict[str, str] = {
    "3d": "ancm_fenicsx.models.sph_droplet:SPHCoupler",
    "axisymmetric": "ancm_fenicsx.models.sph_axisymmetric:AxisymmetricSPHCoupler",
}


class DropletCoupler(BaseLoading):
    """Face exchange, droplet sub-cycling and droplet outputs for one coupled run, for any
    face: a subclass builds the droplet and its coupling on the gathered face
    (:meth:`_droplet_on_face`) and says how its particles are written (:meth:`_written`).

    The face (``ctx.face``) gathers (u, v) of its owned nodes as (n, 6) rows and scatters
    (n, 3) nodal forces, in Cartesian components on the 3D block, cylindrical (r, theta, z)
    ones on the axisymmetric section; rank 0 holds the face in a canonical order (``ids``) as
    reference points ``X_ref`` (n, 3) in those components.

    ``DropletCoupler(ctx)`` itself builds the subclass of the case's ``[substrate]
    geometry`` (:data:`COUPLERS`), as ``pathlib.Path`` builds its platform's class.

    Args:
        ctx: the loading context; reads the case's ``[droplet]`` and ``[sph]`` sections. The
            case's pressure load is not applied: the droplet's particles load the face.
    """

    def __new__(cls, ctx: LoadingContext):
        if cls is DropletCoupler:
            module, _, name = COUPLERS[ctx.case.substrate.geometry].partition(":")
            cls = getattr(importlib.import_module(module), name)
        return super().__new__(cls)

    #: the ``[substrate] geometry`` the class couples to
    geometry = ""
    #: the columns of ``droplet.h5``'s ``x_m`` and ``v_m_s`` (an attribute of each output)
    components = "x y z"

    def __init__(self, ctx: LoadingContext):
        self.comm = comm = ctx.comm
        self.face = face = ctx.face
        self.counts = np.array(comm.allgather(face.owned_nodes.size), dtype=np.int64)
        self.displs = np.concatenate([[0], np.cumsum(self.counts)[:-1]])
        xy = comm.gather(face.owned_xy_m, root=0)
        self.rank0 = comm.rank == 0
        self._send = np.zeros((face.owned_nodes.size, 6))
        self._force_local = np.zeros((face.owned_nodes.size, 3))
        self.extra = np.zeros(face.n_owned_dofs)
        self._failure: str | None = None
        if self.rank0:
            self._set_up_droplet(ctx, np.concatenate(xy))
        #: simulated time of first contact [s]: field outputs are taken at t_out + this
        self.time_origin_s = ctx.case.sph_parameters.first_contact_time_s(
            ctx.case.droplet.speed_m_s
        )

    def _droplet_on_face(self, ctx: LoadingContext, xy: np.ndarray) -> str:
        """Rank 0: from the gathered face nodes' ``xy`` (n, 2), set ``ids``, ``X_ref``,
        ``droplet`` and ``coupling`` (a :class:`sph.coupling.FaceCoupling`); returns the
        face's description for the log ("12,345 face quads")."""
        raise NotImplementedError

    def _written(self, values: np.ndarray) -> np.ndarray:
        """A particle vector field (N, 3) as ``droplet.h5`` stores it (default: as it is)."""
        return values

    def _face_fold(self) -> str:
        """Rank 0: where the face at the start of the step (``X0``) has folded, for the energy
        check's message; "" if it has not."""
        raise NotImplementedError

    def _face_stretch(self) -> tuple[float, float]:
        """Rank 0: the face's smallest stretch at the start of the step (``X0``), the current
        over the reference spacing of neighbouring nodes along the face (1 at rest, at most 0
        on a fold), and the reference distance from the axis [m] where it is (a test every FE
        step, allocating nothing)."""
        raise NotImplementedError

    def _set_up_droplet(self, ctx: LoadingContext, xy: np.ndarray) -> None:
        """Rank 0: the face, the droplet and its contact, the exchange buffers."""
        from sph import use_all_cores

        threads = use_all_cores()  # the other ranks sleep while the droplet advances
        contact_on = self._droplet_on_face(ctx, xy)
        self._recv = np.zeros((xy.shape[0], 6))
        self.X0 = self.X_ref.copy()
        self.X1 = self.X_ref.copy()
        self.V = np.zeros_like(self.X_ref)
        self._force_rows = np.zeros((xy.shape[0], 3))
        self.p0 = float(self.droplet.momentum_kg_m_s()[2])
        self.ke0 = float(self.droplet.kinetic_energy_J())
        d = ctx.case.droplet
        ctx.say(
            f"  SPH droplet ({self.geometry}): {self.droplet.n_particles:,} particles, dx = "
            f"{self.droplet.dx_m * 1e6:.1f} um, c0 = {self.droplet.c0_m_s:.4g} m/s "
            f"({self.droplet.c0_m_s / d.speed_m_s:.0f} U0), contact on {contact_on}; SPH state "
            f"on rank 0, {threads} thread(s)"
        )
        self._row: dict[str, float] = {}
        # FE steps that began on a folded face, the first one's t; the smallest stretch, its t
        # and reference radius [s, m]
        self._folds = np.array([0.0, math.nan, math.inf, math.nan, math.nan])
        self._impulse_z = 0.0
        self._outputs: list[tuple[float, str]] = []
        self.out = ctx.out

    # -------------------------------------------------------------- hooks for the run loop
    def attributes(self) -> dict[str, Any]:
        info = {
            "coupling": "penalty contact, SPH sub-cycled in each FE step, state on rank 0",
            "sph.geometry": self.geometry,
        }
        if self.rank0:
            s = self.droplet.summary()
            info.update({f"sph.{k}": v for k, v in s.items() if isinstance(v, (int, float, str))})
        info["sph.first_contact_time_s"] = self.time_origin_s
        return info

    def series_units(self) -> dict[str, str]:
        return {
            "droplet/momentum_z": "kg m/s",
            "droplet/kinetic_energy": "J",
            "droplet/max_penetration": "m",
            "droplet/momentum_balance": "kg m/s",
            "droplet/substeps": "1",
        }

    def nodal_force(self, state: SubstrateState) -> np.ndarray:
        """Advance the droplet over the coming FE step; the face's nodal contact forces [N]."""
        self.face.gather(state.u_local, state.v_owned, self._send)
        recv = self._recv if self.rank0 else None
        self.comm.Gatherv(self._send, [recv, self.counts * 6, self.displs * 6, MPI.DOUBLE], 0)
        if self.rank0:
            self._advance_droplet(recv, state)
        wait_for_root(self.comm)
        rows = self._force_rows if self.rank0 else None
        self.comm.Scatterv([rows, self.counts * 3, self.displs * 3, MPI.DOUBLE], self._force_local)
        self.face.scatter(self._force_local, self.extra)
        return self.extra

    def _advance_droplet(self, recv: np.ndarray, state: SubstrateState) -> None:
        """Rank 0: the droplet over [t_n, t_n+1] against the moving face; the energy check."""
        ids, dt = self.ids, state.dt_s
        self.X0[ids] = self.X_ref[ids] + recv[:, :3]
        self.V[ids] = recv[:, 3:]
        np.multiply(self.V, dt, out=self.X1)
        self.X1 += self.X0
        self._record_stretch(state.t_s)
        step = self.coupling.advance(dt, self.X0, self.X1, self.V)
        np.take(step.mean_nodal_force_N, ids, axis=0, out=self._force_rows)
        p = float(self.droplet.momentum_kg_m_s()[2])
        self._impulse_z += float(step.nodal_impulse_N_s[:, 2].sum())
        pending_z = float(step.pending_impulse_N_s[2])  # delivered next step (straddling)
        ke = float(self.droplet.kinetic_energy_J())
        # energy cannot grow: droplet kinetic + substrate (last step) <= 1.25 x the impact's
        e_sub = state.energy_J
        if not (ke + e_sub <= 1.25 * self.ke0) and self._failure is None:
            gained = (
                f"the coupled system gained energy: droplet kinetic {ke:.3g} J + substrate "
                f"{e_sub:.3g} J > 1.25 x the impact's {self.ke0:.3g} J. "
            )
            fold = self._face_fold()
            self._failure = gained + (
                f"The impact face has folded ({fold}): a particle over the folded part is "
                "pushed into the solid; the small-strain face does not prevent it on a soft "
                "substrate at a fine face spacing (docs/sph_axisymmetric.md, hoop term)"
                if fold
                else f"The penalty contact is unstable at this FE step ({dt:.3g} s) and "
                f"particle spacing ({self.droplet.dx_m:.3g} m): set a smaller [run] dt_s or a "
                "finer [sph] dx_m (a smaller step alone only delays it on the softest "
                "substrate at R0/12)"
            )
        self._row = {
            "droplet/momentum_z": p,
            "droplet/kinetic_energy": ke,
            "droplet/max_penetration": float(step.max_penetration_m),
            "droplet/momentum_balance": (self.p0 - p) - (self._impulse_z + pending_z),
            "droplet/substeps": float(step.n_substeps),
        }

    def _record_stretch(self, t_s: float) -> None:
        """Count a step that begins on a folded face; keep the smallest stretch."""
        stretch, where_m = self._face_stretch()
        folds = self._folds
        if stretch <= 0.0:
            folds[0] += 1.0
            if folds[0] == 1.0:
                folds[1] = t_s
        if stretch < folds[2]:
            folds[2:] = stretch, t_s, where_m

    def record(self) -> dict[str, float]:
        return self._row

    def checkpoint_state(self) -> dict[str, np.ndarray]:
        """Rank 0: the droplet, the last contact force, the impulse so far, the outputs."""
        if not self.rank0:
            return {}
        state = self.coupling.checkpoint_state()
        state["coupler/impulse_z_N_s"] = np.array([self._impulse_z])
        state["coupler/face_folds"] = self._folds.copy()
        state["coupler/output_times_s"] = np.array([t for t, _ in self._outputs])
        return state

    def restore_state(self, saved: dict[str, np.ndarray]) -> None:
        """Rank 0: continue the droplet; ``droplet.h5`` keeps the outputs taken before the
        checkpoint (later ones are written again)."""
        if not self.rank0:
            return
        self.coupling.restore_state(saved)
        self._impulse_z = float(saved["coupler/impulse_z_N_s"][0])
        if "coupler/face_folds" in saved:  # (a checkpoint written before it was recorded: the
            self._folds[:] = saved["coupler/face_folds"]  # steps after the restart alone)
        times = [float(t) for t in saved["coupler/output_times_s"]]
        self._outputs = [(t, f"t{k:03d}") for k, t in enumerate(times)]
        path = self.out / "droplet.h5"
        if path.exists():
            import h5py

            with h5py.File(path, "a") as f:
                for name in [g for g in f if g not in {n for _, n in self._outputs}]:
                    del f[name]
        if self._outputs:
            self._write_xdmf()

    def failure(self) -> str | None:
        """Why the run must stop, known on rank 0 (the step's reduction stops every rank)."""
        return self._failure

    def write_output(self, t_s: float) -> None:
        """Particle positions, velocities and pressures at a field output time (rank 0)."""
        if not self.rank0:
            return
        import h5py

        name = f"t{len(self._outputs):03d}"
        mode = "a" if self._outputs else "w"
        d = self.droplet
        with h5py.File(self.out / "droplet.h5", mode) as f:
            g = f.create_group(name)
            # in the initial particles' order, so a particle keeps its index across outputs
            g["x_m"] = self._written(d.by_id(d.x_m))
            g["v_m_s"] = self._written(d.by_id(d.v_m_s))
            g["p_Pa"] = d.by_id(d.pressure_Pa())
            g.attrs["time_s"] = t_s
            g.attrs["components"] = self.components
        self._outputs.append((t_s, name))
        self._write_xdmf()

    def _write_xdmf(self) -> None:
        n = self.droplet.n_particles
        grids = []
        for t, name in self._outputs:
            grids.append(
                f"""      <Grid Name="droplet" GridType="Uniform">
        <Time Value="{t!r}"/>
        <Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>
        <Geometry GeometryType="XYZ">
          <DataItem Dimensions="{n} 3" Format="HDF">droplet.h5:/{name}/x_m</DataItem>
        </Geometry>
        <Attribute Name="velocity" AttributeType="Vector" Center="Node">
          <DataItem Dimensions="{n} 3" Format="HDF">droplet.h5:/{name}/v_m_s</DataItem>
        </Attribute>
        <Attribute Name="pressure" AttributeType="Scalar" Center="Node">
          <DataItem Dimensions="{n}" Format="HDF">droplet.h5:/{name}/p_Pa</DataItem>
        </Attribute>
      </Grid>"""
            )
        body = "\n".join(grids)
        (self.out / "droplet.xdmf").write_text(
            '<?xml version="1.0"?>\n<Xdmf Version="3.0">\n  <Domain>\n'
            '    <Grid Name="droplet" GridType="Collection" CollectionType="Temporal">\n'
            f"{body}\n    </Grid>\n  </Domain>\n</Xdmf>\n"
        )

    def summary(self, history) -> dict[str, Any]:
        """SPH-specific figures: raw and 0.1 ms-averaged peak, impulse balance, penetration."""
        t = history.series("time")
        f = history.series("force/applied")
        smooth = moving_average(t, f, FORCE_WINDOW_S) if t.size > 1 else np.zeros_like(f)
        i = int(np.argmax(smooth)) if smooth.size else 0
        p = history.series("droplet/momentum_z")
        d = self.droplet
        return {
            "time_origin_s": self.time_origin_s,
            "sph_geometry": self.geometry,
            "sph_particles": d.n_particles,
            "sph_dx_m": d.dx_m,
            "sph_sound_speed_m_s": d.c0_m_s,
            "sph_substeps": int(history.series("droplet/substeps").sum()),
            "peak_contact_force_0p1ms_avg_N": float(smooth[i]) if smooth.size else 0.0,
            "peak_contact_force_0p1ms_avg_time_s": float(t[i]) if t.size else 0.0,
            "impulse_contact_N_s": trapezoid(f, t),
            "droplet_momentum_lost_kg_m_s": float(self.p0 - p[-1]) if p.size else 0.0,
            "droplet_initial_momentum_kg_m_s": self.p0,
            "max_momentum_balance_error_kg_m_s": float(
                np.abs(history.series("droplet/momentum_balance")).max(initial=0.0)
            ),
            "max_penetration_m": float(history.series("droplet/max_penetration").max(initial=0)),
            **_face_keys(self._folds),
        }


class SPHCoupler(DropletCoupler):
    """The 3D droplet (:class:`sph.DropletSolver`) on the block's impact face, a tensor grid
    of quads (:class:`sph.coupling.SurfaceCoupling`); ``droplet.h5`` holds (x, y, z)."""

    geometry = "3d"

    def _droplet_on_face(self, ctx: LoadingContext, xy: np.ndarray) -> str:
        from sph import DropletSolver
        from sph.coupling import SurfaceCoupling

        self.ids, self.X_ref, quads = _face_grid(xy)
        self.droplet = _case_droplet(ctx, DropletSolver)
        self.coupling = SurfaceCoupling(self.droplet, quads, substepping=ctx.case.sph.substepping)
        nx = int(np.count_nonzero(self.X_ref[:, 1] == self.X_ref[0, 1]))  # (the first row's)
        self._grid_shape = (self.X_ref.shape[0] // nx, nx)
        ref = self.X_ref.reshape(*self._grid_shape, 3)
        self._inv_dx = 1.0 / (ref[:, 1:, 0] - ref[:, :-1, 0])
        self._inv_dy = 1.0 / (ref[1:, :, 1] - ref[:-1, :, 1])
        self._stretch_x, self._stretch_y = np.empty_like(self._inv_dx), np.empty_like(self._inv_dy)
        return f"{quads.shape[0]:,} face quads"

    def _least_stretched(self) -> tuple[float, int, int, int]:
        """The smallest stretch along the face grid's rows (axis 0, x) and columns (axis 1,
        y), its axis and the grid indices ``(j, i)`` of the pair's first node."""
        g = self.X0.reshape(*self._grid_shape, 3)
        np.subtract(g[:, 1:, 0], g[:, :-1, 0], out=self._stretch_x)
        np.subtract(g[1:, :, 1], g[:-1, :, 1], out=self._stretch_y)
        self._stretch_x *= self._inv_dx
        self._stretch_y *= self._inv_dy
        kx, ky = int(self._stretch_x.argmin()), int(self._stretch_y.argmin())
        sx, sy = float(self._stretch_x.flat[kx]), float(self._stretch_y.flat[ky])
        nx = self._grid_shape[1]
        if sx <= sy:
            return (sx, 0, *divmod(kx, nx - 1))
        return (sy, 1, *divmod(ky, nx))

    def _face_stretch(self) -> tuple[float, float]:
        """The smallest stretch along the face grid's rows and columns, and its distance from
        the axis."""
        stretch, _, j, i = self._least_stretched()
        ref = self.X_ref.reshape(*self._grid_shape, 3)[j, i]
        return stretch, float(math.hypot(ref[0], ref[1]))

    def _face_fold(self) -> str:
        """The most crossed pair of the face grid's nodes along a row or column, or ""."""
        stretch, axis, j, i = self._least_stretched()
        if stretch > 0.0:
            return ""
        g, ref = self.X0.reshape(*self._grid_shape, 3), self.X_ref.reshape(*self._grid_shape, 3)
        a, b = (j, i), ((j, i + 1) if axis == 0 else (j + 1, i))
        name = "xy"[axis]
        return (
            f"the nodes of {name} = {ref[a][axis] * 1e3:.4g} and {ref[b][axis] * 1e3:.4g} mm "
            f"now at {name} = {g[a][axis] * 1e3:.4g} and {g[b][axis] * 1e3:.4g} mm"
        )


def _face_keys(folds: np.ndarray) -> dict[str, Any]:
    """The summary's face keys of a coupler's ``_folds`` (folded steps, the first fold's time,
    the smallest stretch, its time and reference radius)."""
    n, first, stretch, t_s, where_m = folds
    known = math.isfinite(stretch)
    return {
        "face_folded_steps": int(n),
        "face_first_fold_time_s": float(first) if n else None,
        "face_min_stretch": float(stretch) if known else None,
        "face_min_stretch_time_s": float(t_s) if known else None,
        "face_min_stretch_radius_m": float(where_m) if known else None,
    }


def _case_droplet(ctx: LoadingContext, solver_class: type[Any]) -> Any:
    """Rank 0: the case's ``[droplet]`` as ``solver_class.from_droplet`` builds it, with the
    case's resolved SPH parameters (a :class:`sph.DropletSolver` or a subclass)."""
    d = ctx.case.droplet
    return solver_class.from_droplet(
        d.radius_m,
        d.speed_m_s,
        d.density_kg_m3,
        d.kinematic_viscosity_m2_s,
        ctx.case.sph_parameters,
    )


def _face_grid(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gathered face nodes as a tensor-product grid.

    Returns:
        The canonical id of each gathered row, the grid's reference points (n, 3) and its quads
        (counter-clockwise seen from the droplet, z < 0: normals towards -z).
    """
    from sph import quad_normals

    xs, ys = np.unique(np.round(xy[:, 0], 12)), np.unique(np.round(xy[:, 1], 12))
    i = np.searchsorted(xs, np.round(xy[:, 0], 12))
    j = np.searchsorted(ys, np.round(xy[:, 1], 12))
    nx, ny = xs.size, ys.size
    if nx * ny != xy.shape[0]:
        raise RuntimeError("the impact face is not a tensor-product grid")
    ids = (j * nx + i).astype(np.int64)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    X_ref = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(nx * ny)])
    a, b = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="xy")
    n00 = (b * nx + a).ravel()
    quads = np.column_stack([n00, n00 + nx, n00 + nx + 1, n00 + 1]).astype(np.int64)
    if not np.allclose(quad_normals(X_ref, quads)[:, 2], -1.0):
        raise RuntimeError("face quads are not oriented towards the droplet")
    return ids, X_ref, quads


def wait_for_root(comm: MPI.Comm, poll_s: float = 2e-4) -> None:
    """Wait until rank 0 has advanced the droplet, sleeping instead of spinning.

    A blocking collective makes the waiting ranks poll at full speed (Open MPI busy-waits,
    even with ``mpi_yield_when_idle``), so on a 2-core machine rank 1 took a core from the
    droplet's numba threads on rank 0 for the whole sub-cycle. The waiting ranks here test a
    non-blocking barrier and sleep ``poll_s`` in between; rank 0 enters it when it is done.

    Args:
        comm: The run's communicator.
        poll_s: Sleep between two tests on the waiting ranks (s); the SPH sub-cycle of one FE
            step takes 20-200 ms, so 0.2 ms of latency is negligible.
    """
    if comm.size == 1:
        return
    req = comm.Ibarrier()
    if comm.rank == 0:
        req.Wait()
        return
    while not req.Test():
        time.sleep(poll_s)
