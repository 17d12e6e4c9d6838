"""Two rigid-wall force histories on one figure, with their difference.

    .venv/bin/python benchmarks/compare_force.py BEFORE.h5 AFTER.h5 --out figure.png

The files are those ``bench_sph.py --out`` writes (``time_s``, ``force_N``). Prints the step
counts, the largest difference of the step times and the largest force difference relative to
the peak force.
"""

from __future__ import annotations

import argparse

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_force(path: str) -> tuple[np.ndarray, np.ndarray]:
    """``(time_s, force_N)`` of a file ``bench_sph.py --out`` wrote."""
    with h5py.File(path, "r") as f:
        return f["time_s"][()], f["force_N"][()]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--labels", default="before,after")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    labels = args.labels.split(",")
    (ta, fa), (tb, fb) = read_force(args.before), read_force(args.after)
    n = min(fa.size, fb.size)
    dt = np.abs(ta[:n] - tb[:n]).max()
    diff = np.abs(fa[:n] - fb[:n]) / np.abs(fa).max()
    print(
        f"steps: {ta.size - 1} and {tb.size - 1}; largest time difference {dt:.3g} s; "
        f"max |F_after - F_before| / max F = {diff.max():.3g}"
    )
    fig, (ax, bx) = plt.subplots(2, 1, sharex=True, figsize=(6.5, 5.0), height_ratios=(2, 1))
    ax.plot(ta * 1e3, fa, lw=1.6, label=labels[0])
    ax.plot(tb * 1e3, fb, "--", lw=1.0, label=labels[1])
    ax.set_ylabel("wall force (N)")
    ax.legend()
    bx.semilogy(ta[:n] * 1e3, np.maximum(diff, 1e-18), lw=0.8)
    bx.set_ylabel("|difference| / peak")
    bx.set_xlabel("t (ms)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=150)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
