"""The package's figure style: the matplotlib backend, times in ms, colours."""

from __future__ import annotations

import numpy as np

from ancm_fenicsx.io.results import (
    time_since_contact_s,
)

__all__ = ["EXPERIMENT_PEAK_TIME_S", "pyplot", "time_ms"]


#: The experiment's peak-force time (paper Fig. 4 caption) [s].
EXPERIMENT_PEAK_TIME_S = 0.45e-3


_COLORS = ["#000000", "#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b"]


def pyplot():
    """matplotlib's pyplot on the Agg backend, in the package's style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 10, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def time_ms(h: dict) -> np.ndarray:
    """A history's times since first contact [ms]."""
    return time_since_contact_s(h) * 1e3
