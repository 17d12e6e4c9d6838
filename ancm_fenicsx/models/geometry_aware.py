"""Geometry-aware ANCM (``--model ancm-ga``): the analytical load on the *deformed* surface.

The paper's future work (its conclusion): the VDLOAD of plain ANCM pushes straight down at each
face point's undeformed radius whatever the crater looks like. Here, every step, the load is
evaluated on the current configuration x = X + u of the impact face (derivation, assumptions
and limits in ``docs/geometry_aware.md``):

1. **follower pressure** (``[geometry_aware] follower``): on the face's bilinear map x(xi, eta),
   the nodal force of the pressure is

       f_a = sum_q N_a(xi_q) p_q (x_,xi x x_,eta)_q w_q,

   the pressure acting along the current normal (into the substrate) on the current area, at
   the current radius r_q = sqrt(x_q^2 + y_q^2). For small strains this is t da = -P cof(F) N dA.
   On a flat undeformed face it is exactly the plain ANCM load;
2. **depth-aware arrival** (``arrival``): the pressure is taken at an effective penetration time
   tau = t - w / U0. With ``"wetted-mean"`` (the default) w is the load-weighted mean depression
   of the wetted face, w = sum_q p_q u_z,q A_q / sum_q p_q A_q (of the previous step): Wagner's
   wetted radius for a compliant wall, a^2 = 3 R0 (U0 t - w), so that the whole load is that of
   a droplet that has penetrated less and its force f(tau) < f(t). ``"local"`` takes w = u_z at
   each point (the pressure of eq. (2) grows as tau falls inside the wetted area, so this is a
   positive feedback: see ``docs/geometry_aware.md``); ``"none"`` keeps tau = t. tau = t where
   u = 0;
3. **momentum bound** (``momentum_bound``): the impulse the load delivers along z,
   I_n = sum_k F_k dt (exactly the momentum the central-difference update receives), may not
   exceed the droplet's momentum m U0; the step that would cross it is scaled to land on it and
   the load ends there.

A :class:`~ancm_fenicsx.models.base.Loading` (``MODELS["ancm-ga"]``): the same run and outputs as
ANCM, plus the series ``load/impulse`` and ``load/scale``.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from mpi4py import MPI

from ancm_fenicsx.config import CaseError
from ancm_fenicsx.loads.analytical import AnalyticalLoad
from ancm_fenicsx.models.base import BaseLoading, LoadingContext
from ancm_fenicsx.substrate.face import NodalForce, face_gauss_rule
from ancm_fenicsx.substrate.solver import SubstrateState

__all__ = ["GeometryAwareLoad", "droplet_momentum_kg_m_s"]


def droplet_momentum_kg_m_s(case) -> float:
    """m U0 = rho_l (4/3) pi R0^3 U0 [kg m/s] of a case's droplet."""
    d = case.droplet
    return d.density_kg_m3 * 4.0 / 3.0 * math.pi * d.radius_m**3 * d.speed_m_s


@numba.njit(cache=True)
def _face_points(u, nodes, X, shape, d_xi, d_eta, follower, r_out, w_out, area_out):
    # per face point: current radius, local depression u_z and the area vector (x_xi ^ x_eta);
    # returns the number of points where the face has folded over (area_z <= 0)
    nq = shape.shape[0]
    folded = 0
    for f in range(nodes.shape[0]):
        for q in range(nq):
            i = f * nq + q
            x0 = x1 = x2 = 0.0
            a0 = a1 = a2 = 0.0
            b0 = b1 = b2 = 0.0
            for a in range(4):
                n = nodes[f, a]
                px, py, pz = X[f, a, 0], X[f, a, 1], 0.0  # the reference face
                if follower:  # the current face
                    px += u[3 * n]
                    py += u[3 * n + 1]
                    pz = u[3 * n + 2]
                x0 += shape[q, a] * px
                x1 += shape[q, a] * py
                x2 += shape[q, a] * u[3 * n + 2]  # the depression, for the arrival time
                a0 += d_xi[q, a] * px
                a1 += d_xi[q, a] * py
                a2 += d_xi[q, a] * pz
                b0 += d_eta[q, a] * px
                b1 += d_eta[q, a] * py
                b2 += d_eta[q, a] * pz
            r_out[i] = math.sqrt(x0 * x0 + x1 * x1)
            w_out[i] = x2
            area_out[i, 0] = a1 * b2 - a2 * b1
            area_out[i, 1] = a2 * b0 - a0 * b2
            area_out[i, 2] = a0 * b1 - a1 * b0
            if area_out[i, 2] <= 0.0:
                folded += 1
    return folded


@numba.njit(cache=True)
def _scatter_follower(nodes, shape, wq, pressure, area, depression, out):
    # f_a += N_a p (x_xi ^ x_eta) w_q; returns the z-resultant added and its depression moment
    nq = shape.shape[0]
    fz = 0.0
    fw = 0.0
    for f in range(nodes.shape[0]):
        for q in range(nq):
            i = f * nq + q
            pw = pressure[i] * wq[q]
            for a in range(4):
                n = nodes[f, a]
                c = shape[q, a] * pw
                for k in range(3):
                    out[3 * n + k] += c * area[i, k]
            fz += pw * area[i, 2]
            fw += pw * area[i, 2] * depression[i]
    return fz, fw


class GeometryAwareLoad(BaseLoading):
    """Geometry-aware ANCM: the nodal forces of the load on the deformed face.

    Args:
        ctx: the loading context; reads the case's ``[geometry_aware]`` section and needs the
            analytical ``[load]`` (eqs. 2-3).
    """

    def __init__(self, ctx: LoadingContext):
        case = ctx.case
        if not isinstance(ctx.pressure, AnalyticalLoad):
            raise CaseError(f"{case.source}: ancm-ga needs [load] model = 'analytical'")
        opts = case.geometry_aware
        self.comm = ctx.comm
        self.load = ctx.pressure
        self.symmetry_factor = ctx.symmetry_factor
        self.follower = bool(opts.follower)
        self.arrival = opts.arrival
        self.bounded = bool(opts.momentum_bound)
        self.speed_m_s = case.droplet.speed_m_s
        self.bound_N_s = droplet_momentum_kg_m_s(case)
        self.mean_depression_m = 0.0  # of the previous step (wetted-mean arrival)
        shape, d_xi, d_eta, wq = face_gauss_rule(case.load.quadrature_degree)
        self.shape, self.d_xi, self.d_eta, self.wq = shape, d_xi, d_eta, wq
        self.nodes = ctx.face.quads
        self.X = np.ascontiguousarray(ctx.face.quad_xy_m)
        n_pts = self.nodes.shape[0] * wq.size
        self.r, self.w, self.tau = np.zeros(n_pts), np.zeros(n_pts), np.zeros(n_pts)
        self.area = np.zeros((n_pts, 3))
        self.pressure = np.zeros(n_pts)
        self.force = NodalForce(ctx.face.V)
        self._fz = np.zeros(3)
        self._fz_all = np.zeros(3)
        self._failure: str | None = None
        d, sub = case.droplet, case.substrate
        mu = sub.youngs_modulus_Pa / (2.0 * (1.0 + sub.poisson_ratio))
        self.pressure_ratio = d.density_kg_m3 * d.speed_m_s**2 / mu
        self.impulse_N_s = 0.0
        self.exhausted = False
        self.capped_at_s = math.nan
        self._row: dict[str, float] = {}
        ctx.say(
            f"  geometry-aware load: follower = {self.follower}, arrival = {self.arrival!r}, "
            f"momentum bound = {self.bounded} (m U0 = {self.bound_N_s:.4g} N s)"
        )

    def attributes(self) -> dict[str, Any]:
        return {
            "load_model": "geometry-aware ANCM (follower, depth-aware arrival, momentum bound)",
            "droplet_momentum_N_s": self.bound_N_s,
        }

    def series_units(self) -> dict[str, str]:
        return {"load/impulse": "N s", "load/scale": "1"}

    def nodal_force(self, state: SubstrateState) -> np.ndarray:
        """The nodal forces [N] of the load at t_n on the current face (owned dofs)."""
        self.force.zero()
        scale = 0.0
        if not self.exhausted:
            scale = self._add_load(state)
        self.force.assemble()
        self._row = {"load/impulse": self.impulse_N_s, "load/scale": scale}
        return self.force.owned

    def _arrival_times(self, t_s: float) -> None:
        tau = self.tau
        if self.arrival == "local":
            np.multiply(self.w, -1.0 / self.speed_m_s, out=tau)
            tau += t_s
        elif self.arrival == "wetted-mean":
            tau[:] = t_s - self.mean_depression_m / self.speed_m_s
        else:
            tau[:] = t_s

    def _add_load(self, state: SubstrateState) -> float:
        """The load at t_n into the force vector; returns the momentum bound's scale."""
        arr = self.force.local
        folded = _face_points(
            state.u_local, self.nodes, self.X, self.shape, self.d_xi, self.d_eta,
            self.follower, self.r, self.w, self.area,
        )  # fmt: skip
        self._arrival_times(state.t_s)
        self.load.pressure_pointwise_Pa(self.r, self.tau, self.pressure)
        sums = self._fz
        sums[0], sums[1] = _scatter_follower(
            self.nodes, self.shape, self.wq, self.pressure, self.area, self.w, arr
        )
        sums[2] = folded
        self.comm.Allreduce(sums, self._fz_all, op=MPI.SUM)  # the same on every rank
        if self._fz_all[2] > 0 and self._failure is None:
            self._failure = (
                f"the deformed impact face has folded over at {int(self._fz_all[2])} "
                "quadrature points: the follower load has driven the small-strain "
                "substrate unstable (the pressure is comparable to the shear modulus, "
                f"rho U0^2 / mu = {self.pressure_ratio:.2g}); try [geometry_aware] "
                "follower = false"
            )
        f_total = self._fz_all[0] * self.symmetry_factor
        if self._fz_all[0] > 0:
            self.mean_depression_m = self._fz_all[1] / self._fz_all[0]
        step_impulse = f_total * state.dt_s
        scale = 1.0
        if self.bounded and f_total > 0 and self.impulse_N_s + step_impulse >= self.bound_N_s:
            scale = (self.bound_N_s - self.impulse_N_s) / step_impulse
            arr *= scale
            step_impulse = self.bound_N_s - self.impulse_N_s
            self.exhausted = True
            self.capped_at_s = state.t_s
        self.impulse_N_s += step_impulse
        return scale

    def record(self) -> dict[str, float]:
        return self._row

    def checkpoint_state(self) -> dict[str, np.ndarray]:
        """The impulse so far, the arrival state and the momentum bound's."""
        state = [self.impulse_N_s, self.mean_depression_m, float(self.exhausted), self.capped_at_s]
        return {"scalars": np.array(state)}

    def restore_state(self, saved: dict[str, np.ndarray]) -> None:
        impulse, depression, exhausted, capped = (float(x) for x in saved["scalars"])
        self.impulse_N_s, self.mean_depression_m = impulse, depression
        self.exhausted, self.capped_at_s = bool(exhausted), capped

    def failure(self) -> str | None:
        """Why the run must stop (the same on every rank), or None."""
        return self._failure

    def summary(self, history) -> dict[str, Any]:
        return {
            "droplet_momentum_N_s": self.bound_N_s,
            "load_impulse_N_s": self.impulse_N_s,
            "momentum_bound_reached_at_s": self.capped_at_s,
            "momentum_bound_reached": bool(self.exhausted),
            "geometry_aware": {
                "follower": self.follower,
                "arrival": self.arrival,
                "momentum_bound": self.bounded,
            },
        }
