"""Tait equation of state (sph.eos)."""

import numpy as np
import pytest

from sph.eos import (
    tait_b,
    tait_density,
    tait_density_array,
    tait_pressure,
    tait_pressure_array,
)

# serial: no MPI in it; on 2 ranks every rank would run the same thing
pytestmark = pytest.mark.serial


@pytest.mark.parametrize("c0", [20.0, 40.0, 1480.0])
@pytest.mark.parametrize("p", [-2.0e4, 0.0, 1.0, 3.26e3, 6.5e4, 1.0e6])
def test_tait_round_trip(c0, p):
    rho0 = 815.546
    assert p > -tait_b(rho0, c0)  # every pressure parametrized is above the Tait cut-off -B
    rho = tait_density(p, rho0, c0)
    # p -> rho -> p: the relative error is a few ulps of B times the condition number
    # gamma (rho/rho0)^gamma / ((rho/rho0)^gamma - 1); absolute tolerance 1e-9 B.
    assert tait_pressure(rho, rho0, c0) == pytest.approx(p, abs=1e-9 * tait_b(rho0, c0))
    assert tait_density_array(np.array([p]), rho0, c0)[0] == pytest.approx(rho, rel=1e-14)
    assert tait_pressure_array(np.array([rho]), rho0, c0)[0] == tait_pressure(rho, rho0, c0)


def test_tait_reference_state_and_sound_speed():
    rho0 = 815.546
    c0 = 40.0
    assert tait_pressure(rho0, rho0, c0) == 0.0
    assert tait_b(rho0, c0) == pytest.approx(rho0 * c0**2 / 7.0)
    eps = 1e-6 * rho0
    dpdrho = (tait_pressure(rho0 + eps, rho0, c0) - tait_pressure(rho0 - eps, rho0, c0)) / (2 * eps)
    assert dpdrho == pytest.approx(c0**2, rel=1e-8)
