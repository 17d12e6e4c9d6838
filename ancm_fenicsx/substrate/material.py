"""The substrate's material: isotropic linear elasticity and its wave speeds (SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ElasticMaterial"]


@dataclass(frozen=True)
class ElasticMaterial:
    """Isotropic linear-elastic solid.

    Args:
        youngs_modulus_Pa: E > 0.
        poisson_ratio: nu in (-1, 0.5); 0.499 is fine (the solver does not lock).
        density_kg_m3: rho_s > 0.
    """

    youngs_modulus_Pa: float
    poisson_ratio: float
    density_kg_m3: float

    def __post_init__(self) -> None:
        if not self.youngs_modulus_Pa > 0:
            raise ValueError(f"Young's modulus must be positive, got {self.youngs_modulus_Pa}")
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(
                f"Poisson ratio must lie in (-1, 0.5), got {self.poisson_ratio}: at 0.5 the "
                "P-wave speed is infinite and no explicit time step is stable"
            )
        if not self.density_kg_m3 > 0:
            raise ValueError(f"density must be positive, got {self.density_kg_m3}")

    @property
    def shear_modulus_Pa(self) -> float:
        """mu = E / (2 (1 + nu))."""
        return self.youngs_modulus_Pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def lame_lambda_Pa(self) -> float:
        """lambda = E nu / ((1 + nu) (1 - 2 nu))."""
        nu = self.poisson_ratio
        return self.youngs_modulus_Pa * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def bulk_modulus_Pa(self) -> float:
        """kappa = lambda + 2 mu / 3."""
        return self.lame_lambda_Pa + 2.0 * self.shear_modulus_Pa / 3.0

    @property
    def p_wave_speed_m_s(self) -> float:
        """c_p = sqrt((lambda + 2 mu) / rho)."""
        return math.sqrt((self.lame_lambda_Pa + 2 * self.shear_modulus_Pa) / self.density_kg_m3)

    @property
    def s_wave_speed_m_s(self) -> float:
        """c_s = sqrt(mu / rho)."""
        return math.sqrt(self.shear_modulus_Pa / self.density_kg_m3)
