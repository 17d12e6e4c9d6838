"""The pressure a rigid wall feels under the SPH droplet, as a load table for ANCM.

ANCM's hypothesis is "the pressure a rigid wall feels, applied to the soft substrate". This
module measures that pressure: the SPH droplet of a case hits the rigid wall
(:func:`sph.run_rigid_wall`, or :func:`sph.axisymmetric.run_rigid_wall_axisymmetric` for
``[sph] geometry = "axisymmetric"``), and every step the wall's nodal contact forces f_i (along
+z) at the radii r_i are projected onto radial hat functions phi_k of width dr centred at
r_k = k dr,

    P_k(t) = sum_i f_i(t) phi_k(r_i) / A_k,    A_k = int phi_k 2 pi r dr
           = 2 pi r_k dr (k > 0),  pi dr^2 / 3 (k = 0),

so that the piecewise-linear profile p(r) = sum_k P_k phi_k(r), which is what
:class:`~ancm_fenicsx.loads.table.TabulatedLoad` interpolates, carries exactly the wall force:
2 pi int p r dr = sum_i f_i. On the 3D wall f_i is the force on grid node i at (x_i, y_i),
r_i = hypot(x_i, y_i); on the axisymmetric wall (a line of nodes in r, nodes every dr from the
axis) f_i is the whole ring's force at r_i (its nodal force in the substrate's 2 pi r
weighting), and a ring of radius r_i is a set of point forces all at r_i: the same
projection, exact for the nodes on the hat functions' centres. The table's samples are
centred moving averages of P_k over a window equal to the sample interval (the impulse of
each ring is kept, the per-step lattice noise is not); time counts from first contact.

The file holds the table twice: in SI units (``t_s``, ``r_m``, ``p_Pa``, for ``[load] model =
"table"`` and this droplet) and dimensionless (``t_nondim`` = t U0/R0, ``r_nondim`` = r/R0,
``p_nondim`` = p / (rho U0^2)), which ``[load] model = "rigid-wall-table"`` scales to any
droplet of the same Reynolds number (the SPH droplet has no surface tension: We = inf).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ancm_fenicsx import __version__

__all__ = ["RingProjection", "make_rigid_wall_table", "write_rigid_wall_table"]


class RingProjection:
    """Nodal forces of a flat wall projected onto radial hat functions, accumulated in time.

    Args:
        wall_xy_m: (n, 2) the wall nodes' positions [m].
        ring_width_m: dr [m].
    """

    def __init__(self, wall_xy_m: np.ndarray, ring_width_m: float):
        r = np.hypot(wall_xy_m[:, 0], wall_xy_m[:, 1]) / ring_width_m
        self.n_rings = int(np.floor(r.max())) + 2
        self.k = np.floor(r).astype(np.int64)
        self.w = r - self.k
        self.dr_m = ring_width_m
        self.r_m = ring_width_m * np.arange(self.n_rings)
        self.area_m2 = 2.0 * math.pi * self.r_m * ring_width_m
        self.area_m2[0] = math.pi * ring_width_m**2 / 3.0
        self.times_s: list[float] = []
        self.impulse_N_s: list[np.ndarray] = []  # cumulative per ring (trapezoidal)
        self._last = np.zeros(self.n_rings)

    def ring_forces(self, force_z_N: np.ndarray) -> np.ndarray:
        """sum_i f_i phi_k(r_i) for every ring k [N]."""
        n = self.n_rings
        return np.bincount(self.k, force_z_N * (1.0 - self.w), minlength=n) + np.bincount(
            self.k + 1, force_z_N * self.w, minlength=n
        )

    def record(self, t_s: float, force_z_N: np.ndarray) -> None:
        """Add the wall's nodal forces along +z at time t_s [s] (times increasing)."""
        rings = self.ring_forces(force_z_N)
        if not self.times_s:
            total = np.zeros(self.n_rings)
        else:
            dt = t_s - self.times_s[-1]
            total = self.impulse_N_s[-1] + 0.5 * dt * (rings + self._last)
        self.times_s.append(float(t_s))
        self.impulse_N_s.append(total)
        self._last = rings

    def pressure_Pa(self, t_s: np.ndarray, window_s: float) -> np.ndarray:
        """(nt, n_rings) ring pressures [Pa], averaged over ``window_s`` centred on ``t_s``
        (zero outside the record)."""
        times = np.asarray(self.times_s)
        cum = np.asarray(self.impulse_N_s)  # (n_steps, n_rings)

        def at(edge: np.ndarray) -> np.ndarray:  # the cumulative impulses, linear in time
            edge = np.clip(edge, times[0], times[-1])
            i = np.clip(np.searchsorted(times, edge, side="right") - 1, 0, times.size - 2)
            w = ((edge - times[i]) / (times[i + 1] - times[i]))[:, None]
            return (1.0 - w) * cum[i] + w * cum[i + 1]

        t = np.asarray(t_s, dtype=float)
        impulse = at(t + 0.5 * window_s) - at(t - 0.5 * window_s)
        return impulse / window_s / self.area_m2[None, :]


def write_rigid_wall_table(
    path: str | Path,
    t_s: np.ndarray,
    r_m: np.ndarray,
    p_Pa: np.ndarray,
    droplet: Any,
    attrs: dict[str, Any],
) -> Path:
    """Write a rigid-wall table (both forms, see the module docstring) to an HDF5 file.

    Args:
        t_s, r_m, p_Pa: the table in SI units, times since first contact.
        droplet: the droplet's section (``radius_m``, ``speed_m_s``, ``density_kg_m3``,
            ``kinematic_viscosity_m2_s``).
        attrs: further attributes (dx, c0, window, ...).
    """
    import h5py

    R0, U0, rho = droplet.radius_m, droplet.speed_m_s, droplet.density_kg_m3
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        for name, data, unit in (
            ("t_s", t_s, "s"),
            ("r_m", r_m, "m"),
            ("p_Pa", p_Pa, "Pa"),
            ("t_nondim", t_s * U0 / R0, "t U0 / R0"),
            ("r_nondim", r_m / R0, "r / R0"),
            ("p_nondim", p_Pa / (rho * U0**2), "p / (rho U0^2)"),
        ):
            f.create_dataset(name, data=data, compression="gzip")
            f[name].attrs["units"] = unit
        f.attrs.update(
            {
                "kind": "rigid-wall pressure of the SPH droplet",
                "radius_m": R0,
                "speed_m_s": U0,
                "density_kg_m3": rho,
                "kinematic_viscosity_m2_s": droplet.kinematic_viscosity_m2_s,
                "reynolds_number": 2.0 * R0 * U0 / droplet.kinematic_viscosity_m2_s,
                "weber_number": "inf (no surface tension)",
                "time_origin": "first contact",
                "package_version": __version__,
                **attrs,
            }
        )
    return path


def _rigid_wall_runner(geometry: str):
    """The rigid-wall run of a droplet geometry (same arguments, same result)."""
    if geometry == "axisymmetric":
        from sph.axisymmetric import run_rigid_wall_axisymmetric

        return run_rigid_wall_axisymmetric
    import sph

    return sph.run_rigid_wall


def make_rigid_wall_table(
    case,
    path: str | Path,
    sample_interval_s: float = 2e-6,
    ring_width_m: float | None = None,
    say=print,
) -> Path:
    """Run a case's SPH droplet on the rigid wall and write its pressure table.

    The droplet is the case's ``[droplet]`` with its ``[sph]`` spacing, sound speed and
    geometry (``"3d"``: :func:`sph.run_rigid_wall`, ``"axisymmetric"``:
    :func:`sph.axisymmetric.run_rigid_wall_axisymmetric`); the run lasts ``[run] end_time_s``
    after first contact. The wall's node spacing and the ring width are dx (the particle
    spacing) unless ``ring_width_m`` is given.

    Args:
        case: a resolved case.
        path: the HDF5 file to write.
        sample_interval_s: the table's time step, also its averaging window [s].
        ring_width_m: dr [m] (default dx).
    """
    d, sph = case.droplet, case.sph
    run_rigid_wall = _rigid_wall_runner(sph.geometry)
    dr = sph.dx_m if ring_width_m is None else float(ring_width_m)
    rec: dict[str, Any] = {}

    def on_step(t_s, wall_nodes_m, contact) -> None:
        if "rings" not in rec:
            rec["rings"] = RingProjection(wall_nodes_m[:, :2], dr)
        rec["rings"].record(t_s, contact.nodal_force_N[:, 2])

    origin = case.sph_parameters.first_contact_time_s(d.speed_m_s)
    result = run_rigid_wall(
        d.radius_m,
        d.speed_m_s,
        d.density_kg_m3,
        d.kinematic_viscosity_m2_s,
        end_time_s=case.run.end_time_s + origin,
        params=case.sph_parameters,
        wall_spacing_m=dr,
        on_step=on_step,
    )
    rings: RingProjection = rec["rings"]
    t0 = result.impact_time_s
    t_table = np.arange(0.0, result.time_s[-1] - t0 + 1e-15, sample_interval_s)
    p = rings.pressure_Pa(t_table + t0, sample_interval_s)
    used = np.flatnonzero(np.any(p != 0.0, axis=0))
    n_r = min(p.shape[1], (used.max() + 2) if used.size else 2)
    say(
        f"  rigid wall: {result.n_particles:,} particles, {result.n_steps} steps in "
        f"{result.wall_time_s:.0f} s; table {t_table.size} x {n_r} (dt {sample_interval_s:g} s, "
        f"dr {dr:g} m)"
    )
    attrs = {
        "dx_m": result.dx_m,
        "sound_speed_m_s": result.c0_m_s,
        "n_particles": result.n_particles,
        "droplet_geometry": sph.geometry,
        "distribution": sph.distribution if sph.geometry == "3d" else "semicircle-arcs",
        **({"hoop_term": sph.hoop_term} if sph.geometry == "axisymmetric" else {}),
        "contact_damping_ratio": sph.contact_damping_ratio,
        "sample_interval_s": sample_interval_s,
        "window_s": sample_interval_s,
        "ring_width_m": dr,
        "wall_spacing_m": dr,
        "impact_time_s": t0,
        "wall_impulse_N_s": result.impulse_N_s,
        "droplet_momentum_N_s": result.total_mass_kg * d.speed_m_s,
        "case_file": str(case.source),
    }
    path = write_rigid_wall_table(path, t_table, rings.r_m[:n_r], p[:, :n_r], d, attrs)
    import h5py

    with h5py.File(path, "a") as f:  # the wall force itself, for checks of the table
        f["wall/time_s"] = result.time_s - t0
        f["wall/force_N"] = result.force_N
        f["wall/time_s"].attrs["units"] = "s since first contact"
        f["wall/force_N"].attrs["units"] = "N"
    return path
