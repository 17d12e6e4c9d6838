"""A small synthetic study folder: run folders as ``ancm study`` writes them, made with h5py.

Three moduli x the four models, each run with ``spec.json``, ``summary.json``, ``history.h5``
(forces, the five probes), ``section.h5`` and, for SPH, ``droplet.h5``; plus one interrupted
run. The curves are smooth shapes scaled with 1 / E, not physics: the tests check the figures'
layout and the report, not the numbers.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np

__all__ = ["DROPLET", "MODULI_PA", "make_study"]

#: the paper's case 1 droplet
DROPLET = {"radius_m": 1.5e-3, "speed_m_s": 2.0, "density_kg_m3": 815.546}
#: the synthetic study's moduli [Pa]
MODULI_PA = (47_400.0, 12_000.0, 4_740.0)
_MODELS = ("sph", "ancm", "ancm-rw", "ancm-ga")
_RADII_M = (0.0, 0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3)
_DX_M = 6.25e-5


def _flat(model: str, E_Pa: float) -> dict:
    flat = {f"droplet.{k}": v for k, v in DROPLET.items()}
    flat |= {
        "substrate.youngs_modulus_Pa": E_Pa,
        "substrate.poisson_ratio": 0.3,
        "run.dt_s": None,
        "run.end_time_s": 3.0e-3,
        "run.output_times_s": [1.0e-3],
        "case.name": "case1",
    }
    if model == "sph":
        flat["sph.dx_m"] = _DX_M
    if model == "ancm-ga":
        flat |= {
            "geometry_aware.follower": True,
            "geometry_aware.momentum_bound": True,
            "geometry_aware.arrival": "wetted-mean",
        }
    return flat


def _history(model: str, E_Pa: float, n: int = 601) -> dict[str, np.ndarray]:
    k = _MODELS.index(model)
    t = np.linspace(0.0, 3.0e-3, n)
    f4 = 0.04 * np.sqrt(t / 3.0e-3) * (1.0 - 0.3 * t / 3.0e-3)
    shape = np.sin(np.pi * np.clip(t / 2.5e-3, 0.0, 1.0)) ** 2
    force = 0.03 * (1.0 + 0.05 * k) * shape
    rng = np.random.default_rng(k)
    uz = np.empty((n, len(_RADII_M)))
    for j, r in enumerate(_RADII_M):
        lift = -0.2 * np.exp(-(((t - 0.15e-3 * (1 + j)) / 0.05e-3) ** 2))
        uz[:, j] = (4.7 / E_Pa) * (1.0 + 0.1 * k) * (shape + lift) * math.exp(-r / 2e-3)
    noisy = model in ("sph", "ancm-rw")
    return {
        "time": t,
        "force/analytical": f4,
        "force/surface": force,
        "force/applied": force + (0.004 * rng.standard_normal(n) if noisy else 0.0),
        "probes/radius": np.asarray(_RADII_M),
        "probes/uz": uz,
    }


def _write_run(folder: Path, model: str, E_Pa: float, complete: bool = True) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    flat = _flat(model, E_Pa)
    h = _history(model, E_Pa)
    with h5py.File(folder / "history.h5", "w") as f:
        for name, data in h.items():
            f[name] = data
        if model == "sph":
            f["droplet/momentum_z"] = np.zeros_like(h["time"])
        for key, value in flat.items():
            f.attrs[key] = "" if value is None else value
        f.attrs["model"] = model
        f.attrs["time_origin_s"] = 1.5e-5 if model == "sph" else 0.0
    _write_section(folder / "section.h5", E_Pa)
    if model == "sph":
        with h5py.File(folder / "droplet.h5", "w") as f:
            g = f.create_group("0000")
            g.attrs["time_s"] = 1.0e-3 + 1.5e-5
            x = np.random.default_rng(0).uniform(-1.5e-3, 1.5e-3, (400, 3))
            x[:, 0] *= 0.02
            x[:, 2] = -np.abs(x[:, 2]) * 0.3
            g["x_m"] = x
    i = int(np.argmax(h["force/surface"]))
    summary = {
        "complete": complete,
        "status": "complete" if complete else "interrupted",
        "peak_force_N": float(h["force/surface"][i]),
        "peak_force_time_s": float(h["time"][i]),
        "peak_applied_force_N": float(h["force/applied"].max()),
        "impulse_applied_N_s": float(np.trapz(h["force/applied"], h["time"])),
        "wall_time_s": 12.0 * (1 + _MODELS.index(model)),
        "n_steps": 600,
        "sph_dx_m": _DX_M if model == "sph" else None,
    }
    (folder / "summary.json").write_text(json.dumps(summary))
    (folder / "spec.json").write_text(json.dumps({"model": model, "case": flat}))


def _write_section(path: Path, E_Pa: float) -> None:
    y = np.linspace(0.0, 4.0e-3, 9)
    z = np.linspace(0.0, 3.0e-3, 7)
    Y, Z = np.meshgrid(y, z)
    u = (4.7 / E_Pa) * 1e-1 * np.exp(-(Y**2 + Z**2) / 4e-6)
    with h5py.File(path, "w") as f:
        f["y_m"], f["z_m"] = y, z
        f["time_s"] = np.array([1.0e-3])
        f["u_y"] = np.zeros((1, *u.shape))
        f["u_z"] = u[None]
        f["von_mises"] = 1e3 * np.abs(u[None]) / u.max()


def make_study(out: Path, interrupted: bool = True) -> Path:
    """The synthetic study in ``out``: ``case1-E<E>-<model>`` folders, and (``interrupted``)
    an interrupted ANCM run at a fourth modulus."""
    for E in MODULI_PA:
        for model in _MODELS:
            _write_run(out / f"case1-E{E:g}-{model}", model, E)
    if interrupted:
        _write_run(out / "case1-E2000-ancm", "ancm", 2000.0, complete=False)
    return out
