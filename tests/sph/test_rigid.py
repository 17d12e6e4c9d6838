"""Case-1 droplet (paper Table 1) on the rigid wall (sph.rigid), at a coarse resolution."""

import os

import numba
import numpy as np
import pytest

from sph import empirical_peak_force_N, run_rigid_wall

R0 = 1.5e-3
U0 = 2.0
RHO = 815.546
NU = 1e-6


def _mpi_local_size() -> int:
    keys = ("OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS", "PMI_SIZE", "OMPI_COMM_WORLD_SIZE")
    for key in keys:
        if key in os.environ:
            return max(1, int(os.environ[key]))
    return 1


@pytest.fixture(scope="module")
def result():
    # Under `mpirun -n 2` every rank runs this test on its own: share the cores between the
    # ranks instead of oversubscribing them (results do not depend on the thread count).
    threads = numba.get_num_threads()
    numba.set_num_threads(max(1, numba.config.NUMBA_NUM_THREADS // _mpi_local_size()))
    try:
        # dx = R0/8 (2176 particles, ~2100 steps): the coarsest lattice that still has a
        # droplet-like spreading; about 30 s on 2 cores.
        return run_rigid_wall(
            radius_m=R0,
            speed_m_s=U0,
            density_kg_m3=RHO,
            kinematic_viscosity_m2_s=NU,
            dx_m=R0 / 8,
            end_time_s=3e-3,
        )
    finally:
        numba.set_num_threads(threads)


def test_impulse_balances_momentum(result):
    assert result.time_s[-1] == pytest.approx(3e-3, rel=1e-12)
    # The wall impulse must equal the momentum the droplet lost within 2 %. With the
    # kick-drift-kick integrator and the trapezoidal impulse over the same steps the balance
    # is exact up to round-off (measured 3e-14), so this also checks action = reaction.
    assert result.momentum_lost_kg_m_s > 0.9 * result.momentum_z[0]
    assert result.momentum_balance_error < 0.02
    assert result.impulse_N_s == pytest.approx(result.momentum_lost_kg_m_s, rel=0.02)


def test_peak_force_matches_empirical(result):
    f_emp = empirical_peak_force_N(RHO, U0, R0)
    assert f_emp == pytest.approx(0.0247, rel=2e-3)
    # The force averaged over 0.1 ms (short against R0/U0 = 0.75 ms, long against the
    # 94 us period at which the lattice layers of the droplet hit the wall at R0/8 and the
    # 75 us acoustic period 2 R0/c0) peaks within 20 % of 3.36 rho U0^2 R0^2 (measured
    # +13 % at R0/8, -5 % at R0/12, -2 % at R0/18). The raw force has short spikes of up to
    # 3.3 F_emp from those layer impacts (docs/sph.md); it is not what is compared here.
    peak, t_peak = result.smoothed_peak(1e-4)
    assert peak == pytest.approx(f_emp, rel=0.2)
    assert 0.1e-3 < t_peak < 0.8e-3


def test_contact_keeps_penetration_small(result):
    # Particles rest about dx/2 off the wall; nobody crosses the wall plane by more than a
    # few percent of dx (measured: none crosses it, largest overlap 0.04 dx).
    assert result.max_penetration_m.max() < 0.05 * result.dx_m
    assert result.max_overlap_m.max() < 0.25 * result.dx_m
    assert result.c0_m_s == pytest.approx(20.0 * U0)
    assert result.n_particles * result.dx_m**3 == pytest.approx(4.0 / 3.0 * np.pi * R0**3, rel=0.03)
    assert result.n_steps == result.time_s.size - 1
