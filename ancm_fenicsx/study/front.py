"""What sets the paper's criterion, the initial elevation at r = 1 mm: the depression front.

The elevation at a probe is the surface lifted ahead of the loaded (wetted) region; it ends
when the load arrives and the probe starts to go down. Read from a run's probe histories
(u_z > 0 a depression; times since first contact):

* :func:`depression_onset_s`: when a probe starts to go down (u_z first above
  :data:`ONSET_FRACTION` of its largest depression), the arrival of the wetted edge;
* :func:`front_speed_m_s`: the onset's speed between two probes, against the substrate's
  :func:`rayleigh_speed_m_s` and Wagner's contact-line speed (:func:`wagner_speed_m_s`);
* :func:`elevation_width_s`: the elevation pulse's full width at half its height, the
  front's sharpness in time;
* :func:`averaged_initial_elevation`: the initial elevation of the 0.1 ms moving average of
  u_z (the package's :func:`~ancm_fenicsx.io.results.moving_average`), and
  :func:`elevation_at`: -u_z at a fixed time.
"""

from __future__ import annotations

import math

import numpy as np

from ancm_fenicsx.io.results import FORCE_WINDOW_S, moving_average, time_since_contact_s
from ancm_fenicsx.study.limit import initial_elevation, probe_series

__all__ = [
    "ONSET_FRACTION",
    "averaged_initial_elevation",
    "depression_onset_s",
    "elevation_at",
    "elevation_width_s",
    "front_metrics",
    "front_speed_m_s",
    "rayleigh_speed_m_s",
    "wagner_speed_m_s",
]

#: a probe's depression starts when u_z first exceeds this fraction of its largest depression
ONSET_FRACTION = 0.01


def rayleigh_speed_m_s(youngs_modulus_Pa: float, poisson_ratio: float, density: float) -> float:
    """c_R = c_s (0.862 + 1.14 nu) / (1 + nu) (Viktorov's fit of the Rayleigh equation's root,
    0.20, 0.08, 0.07 % under it at nu = 0.25, 0.4, 0.499), c_s = sqrt(mu / rho_s): 0.9545 c_s
    at nu = 0.499."""
    mu = youngs_modulus_Pa / (2.0 * (1.0 + poisson_ratio))
    c_s = math.sqrt(mu / density)
    return c_s * (0.862 + 1.14 * poisson_ratio) / (1.0 + poisson_ratio)


def wagner_speed_m_s(radius_m: float, speed_m_s: float, r_m: float) -> float:
    """Wagner's contact-line speed at radius r: a^2 = 3 R0 U0 t, so da/dt = 3 R0 U0 / (2 a)."""
    return 3.0 * radius_m * speed_m_s / (2.0 * r_m)


def depression_onset_s(t_s: np.ndarray, uz_m: np.ndarray) -> float:
    """The first time u_z exceeds :data:`ONSET_FRACTION` of its largest value (nan if never
    depressed)."""
    u = np.asarray(uz_m, float)
    top = float(u.max(initial=0.0))
    if top <= 0.0:
        return math.nan
    above = np.flatnonzero(u > ONSET_FRACTION * top)
    i = int(above[0])
    if i == 0:
        return float(t_s[0])
    frac = (ONSET_FRACTION * top - u[i - 1]) / (u[i] - u[i - 1])  # linear between samples
    return float(t_s[i - 1] + frac * (t_s[i] - t_s[i - 1]))


def elevation_width_s(t_s: np.ndarray, uz_m: np.ndarray) -> float:
    """Full width at half height of the initial elevation's pulse (nan if none)."""
    t, u = np.asarray(t_s, float), np.asarray(uz_m, float)
    height, t_peak = initial_elevation(t, u)
    if height <= 0.0:
        return math.nan
    i = int(np.searchsorted(t, t_peak))
    lifted = -u > 0.5 * height
    lo = i
    while lo > 0 and lifted[lo - 1]:
        lo -= 1
    hi = i
    while hi < u.size - 1 and lifted[hi + 1]:
        hi += 1
    return float(t[hi] - t[lo])


def averaged_initial_elevation(t_s: np.ndarray, uz_m: np.ndarray) -> tuple[float, float]:
    """The initial elevation [m] (and its time [s]) of the 0.1 ms moving average of u_z."""
    t = np.asarray(t_s, float)
    return initial_elevation(t, moving_average(t, np.asarray(uz_m, float), FORCE_WINDOW_S))


def elevation_at(t_s: np.ndarray, uz_m: np.ndarray, time_s: float) -> float:
    """-u_z [m] (an elevation is positive) at ``time_s``, linearly interpolated."""
    return -float(np.interp(time_s, np.asarray(t_s, float), np.asarray(uz_m, float)))


def front_speed_m_s(history: dict, r1_m: float, r2_m: float) -> float:
    """(r2 - r1) over the difference of the probes' :func:`depression_onset_s`."""
    t = time_since_contact_s(history)
    t1, t2 = (depression_onset_s(t, probe_series(history, r)) for r in (r1_m, r2_m))
    return (r2_m - r1_m) / (t2 - t1) if t2 > t1 else math.nan


def front_metrics(history: dict, radius_m: float = 1.0e-3, at_s: float = 0.1e-3) -> dict:
    """The criterion's quantities of one run at the probe ``radius_m`` (units in the names):
    the onset time, the front speed from r - 0.5 mm to r and from r to r + 0.5 mm, the
    elevation's height, width, its 0.1 ms-averaged height and the elevation at ``at_s``."""
    t = time_since_contact_s(history)
    u = probe_series(history, radius_m)
    tag = f"r{radius_m * 1e3:g}mm"
    avg, _ = averaged_initial_elevation(t, u)
    return {
        f"depression_onset_{tag}_ms": depression_onset_s(t, u) * 1e3,
        f"front_speed_to_{tag}_m_s": front_speed_m_s(history, radius_m - 0.5e-3, radius_m),
        f"front_speed_from_{tag}_m_s": front_speed_m_s(history, radius_m, radius_m + 0.5e-3),
        f"elevation_width_{tag}_us": elevation_width_s(t, u) * 1e6,
        f"averaged_initial_elevation_{tag}_um": avg * 1e6,
        f"elevation_at_{at_s * 1e3:g}ms_{tag}_um": elevation_at(t, u, at_s) * 1e6,
    }
