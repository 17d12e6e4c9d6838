"""The interface of every droplet-impact pressure load: p(r, t) on the impact face.

A pressure in Pa, positive pushing into the substrate (along +z, the paper's impact direction),
as a function of the radial distance r = sqrt(x^2 + y^2) from the impact axis and the time
since first contact.
"""

from __future__ import annotations

import abc
import math

import numpy as np

__all__ = ["PressureLoad"]


class PressureLoad(abc.ABC):
    """A pressure p(r, t) [Pa] on the impact face, positive into the substrate."""

    #: Time after which the load is identically zero [s] (``math.inf`` if never).
    end_time_s: float = math.inf

    @abc.abstractmethod
    def pressure_Pa(self, r_m: np.ndarray, t_s: float, out: np.ndarray | None = None) -> np.ndarray:
        """Pressure [Pa] at radial positions ``r_m`` [m] and time ``t_s`` [s]; writes ``out``."""

    @abc.abstractmethod
    def support_radius_m(self, t_s: float) -> float:
        """The radius [m] outside which the pressure is zero at time ``t_s``."""

    def max_support_radius_m(self, t_end_s: float) -> float:
        """Largest loaded radius [m] over [0, t_end_s] (used to check the face is wide enough)."""
        times = np.linspace(0.0, min(t_end_s, self.end_time_s), 201)
        return float(max(self.support_radius_m(float(t)) for t in times))
