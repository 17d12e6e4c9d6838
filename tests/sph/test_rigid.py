"""Case-1 droplet (paper Table 1) on the rigid wall (sph.rigid), at a coarse resolution."""

import numpy as np
import pytest

from sph import empirical_peak_force_N, run_rigid_wall

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial

R0 = 1.5e-3
U0 = 2.0
RHO = 815.546
NU = 1e-6


@pytest.fixture(scope="module")
def result():
    # dx = R0/8 (2176 particles, ~2100 steps): the coarsest lattice that still has a
    # droplet-like spreading; about 30 s on 2 cores (47 s on one loaded core). Serial: the
    # machine's numba threads (results do not depend on the thread count, test_solver.py).
    return run_rigid_wall(
        radius_m=R0,
        speed_m_s=U0,
        density_kg_m3=RHO,
        kinematic_viscosity_m2_s=NU,
        dx_m=R0 / 8,
        end_time_s=3e-3,
    )


def test_impulse_balances_momentum(result):
    assert result.time_s[-1] == pytest.approx(3e-3, rel=1e-12)
    # With the kick-drift-kick integrator and the trapezoidal impulse over the same steps the
    # wall impulse equals the droplet's momentum loss up to round-off (action = reaction):
    # measured 3.3e-14 relative over the 2100 steps; 1e-12 leaves 30x for another compiler.
    assert result.momentum_lost_kg_m_s > 0.9 * result.momentum_z[0]  # measured 1.056 p0
    assert result.momentum_balance_error < 1e-12
    assert result.impulse_N_s == pytest.approx(result.momentum_lost_kg_m_s, rel=1e-12)


def test_peak_force_matches_empirical(result):
    f_emp = empirical_peak_force_N(RHO, U0, R0)
    assert f_emp == pytest.approx(0.0247, rel=2e-3)
    # The force averaged over 0.1 ms (short against R0/U0 = 0.75 ms, long against the
    # 94 us period at which the lattice layers of the droplet hit the wall at R0/8 and the
    # 75 us acoustic period 2 R0/c0; the raw force has spikes of up to 3.3 F_emp from those
    # layer impacts, docs/sph.md). At R0/8 its peak is the empirical 3.36 rho U0^2 R0^2 plus
    # the spacing's error, measured +12.7 % at 0.334 ms (the study's packed R0/24 droplet:
    # -5.0 %, test_the_study_droplets_peak_is_the_empirical_one). The run is deterministic
    # (thread count and compiler move the last bits, which a 0.1 ms average does not see), so
    # the value is asserted to 1 % of F_emp and the time to 10 us (7 steps).
    peak, t_peak = result.smoothed_peak(1e-4)
    assert peak / f_emp == pytest.approx(1.127, abs=0.01)
    assert t_peak == pytest.approx(0.334e-3, abs=1e-5)


@pytest.mark.parametrize(
    "table, measured, t_peak_s",
    [
        # the packed droplets of the study (R0/24) and of its convergence check (R0/16)
        ("rigid-wall-packed-R0_24.h5", 0.9505, 0.329e-3),
        ("rigid-wall-packed-R0_16.h5", 0.9952, 0.283e-3),
    ],
)
def test_the_study_droplets_peak_is_the_empirical_one(table, measured, t_peak_s):
    # The shipped rigid-wall records of the production droplet (packed, the study's spacing):
    # the 0.1 ms-averaged peak within 6 % of 3.36 rho U0^2 R0^2 (measured -5.0 % at R0/24,
    # -0.5 % at R0/16), and pinned to their measured values to 1 % of F_emp and 10 us.
    import h5py

    from ancm_fenicsx.io.results import moving_average
    from tests.conftest import REPO

    with h5py.File(REPO / "cases/loads" / table, "r") as f:
        tw, fw = f["wall/time_s"][()], f["wall/force_N"][()]
        assert f.attrs["distribution"] == "packed"
    avg = moving_average(tw, fw, 1e-4)
    f_emp = empirical_peak_force_N(RHO, U0, R0)
    assert abs(avg.max() / f_emp - 1.0) < 0.06
    assert avg.max() / f_emp == pytest.approx(measured, abs=0.01)
    assert tw[np.argmax(avg)] == pytest.approx(t_peak_s, abs=1e-5)


def test_contact_keeps_penetration_small(result):
    # Particles rest about dx/2 off the wall; nobody crosses the wall plane by more than a
    # few percent of dx (measured: none crosses it, largest overlap 0.04 dx).
    assert result.max_penetration_m.max() < 0.05 * result.dx_m
    assert result.max_overlap_m.max() < 0.25 * result.dx_m
    assert result.c0_m_s == pytest.approx(20.0 * U0)
    assert result.n_particles * result.dx_m**3 == pytest.approx(4.0 / 3.0 * np.pi * R0**3, rel=0.03)
    assert result.n_steps == result.time_s.size - 1
