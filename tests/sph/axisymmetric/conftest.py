"""Shared settings of the axisymmetric droplet's tests: the paper's case 1 droplet."""

import math

import pytest

from sph import SPHParameters

R0_M = 1.5e-3
U0_M_S = 2.0
RHO_KG_M3 = 815.546
NU_M2_S = 1e-6
C0_M_S = 40.0  # 20 U0, the 3D droplet's default
DROPLET_MASS_KG = RHO_KG_M3 * (4.0 / 3.0) * math.pi * R0_M**3


@pytest.fixture
def params_24() -> SPHParameters:
    """The 3D droplet's parameters at R0/24 (c0 = 20 U0)."""
    return SPHParameters(dx_m=R0_M / 24, sound_speed_m_s=C0_M_S)
