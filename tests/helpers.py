"""Helpers that several test modules share (the fixtures are in ``tests/conftest.py``)."""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from ancm_fenicsx.substrate import solver as solver_module

__all__ = ["QUARTER_BLOCK", "assert_free_vibration_conserves_energy", "stop_on_rank0_during"]

#: a quarter block of 4 x 4 x 2 mm, 375 um elements: 726 hexahedra, 1008 nodes
QUARTER_BLOCK = [
    "substrate.length_m=8e-3",
    "substrate.width_m=8e-3",
    "substrate.height_m=2e-3",
    "substrate.h_top_m=375e-6",
    "substrate.h_bottom_m=375e-6",
    "run.quarter=true",
]


def stop_on_rank0_during(monkeypatch, comm: MPI.Comm, step: int) -> None:
    """Rank 0 alone 'receives SIGTERM' during FE step ``step`` (the other ranks learn it from
    the run's own agreement on stopping, as with a real signal)."""
    original = solver_module.ExplicitSolver.step

    def stopped(self, f_ext=None, stop=False, checkpoint=False):
        stop = stop or (self.step_index == step and comm.rank == 0)
        return original(self, f_ext, stop, checkpoint)

    monkeypatch.setattr(solver_module.ExplicitSolver, "step", stopped)


def assert_free_vibration_conserves_energy(
    solver, u0: np.ndarray, bulk_viscosity: float, n_steps: int = 1000
) -> None:
    """Start ``solver`` (no load, no dashpots) from the displacement ``u0`` at rest and check
    that kinetic + strain + dissipated energy stays at its initial value to 1e-6 relative over
    ``n_steps`` steps (central differences conserve a shadow energy: the oscillation is
    O(dt^2)), and that a bulk viscosity does dissipate."""
    solver.set_initial_state(u0=u0.ravel())
    energy = []
    for _ in range(n_steps):
        d = solver.step()
        energy.append(d.kinetic_J + d.strain_J + d.viscous_J)
    energy = np.array(energy)
    assert energy[0] > 0
    assert np.abs(energy - energy[0]).max() <= 1e-6 * energy[0]
    if bulk_viscosity:
        assert d.viscous_J > 0  # the bulk viscosity dissipates, and the balance accounts for it
