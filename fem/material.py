"""Linear isotropic elastic material."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import FemInputError


@dataclass(frozen=True)
class ElasticMaterial:
    """Linear isotropic elastic solid (small strain, Hooke's law).

    ``sigma = lambda tr(eps) I + 2 mu eps`` with the Lame parameters below.

    Parameters
    ----------
    youngs_modulus : float [Pa]
        Young's modulus E > 0.
    poisson_ratio : float [-]
        Poisson ratio nu in (-1, 0.5).
    density : float [kg/m^3]
        Mass density rho > 0.

    Raises
    ------
    FemInputError
        If a value is non-finite or outside its range.
    """

    youngs_modulus: float
    poisson_ratio: float
    density: float

    def __post_init__(self) -> None:
        for name in ("youngs_modulus", "poisson_ratio", "density"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError) as exc:
                raise FemInputError(f"{name}={value!r} is not a number") from exc
            if not math.isfinite(value):
                raise FemInputError(f"{name}={value} is not finite; give a finite value")
            object.__setattr__(self, name, value)
        if self.youngs_modulus <= 0.0:
            raise FemInputError(
                f"youngs_modulus={self.youngs_modulus} is not positive; give E > 0 in Pa"
            )
        if not -1.0 < self.poisson_ratio < 0.5:
            raise FemInputError(
                f"poisson_ratio={self.poisson_ratio} is outside (-1, 0.5); "
                "for nearly incompressible solids use e.g. 0.499 with order=2 elements"
            )
        if self.density <= 0.0:
            raise FemInputError(
                f"density={self.density} is not positive; give rho > 0 in kg/m^3"
            )

    @property
    def lame_lambda(self) -> float:
        """First Lame parameter ``E nu / ((1 + nu)(1 - 2 nu))`` [Pa]."""
        e, nu = self.youngs_modulus, self.poisson_ratio
        return e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))

    @property
    def shear_modulus(self) -> float:
        """Shear modulus (second Lame parameter) ``E / (2 (1 + nu))`` [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def bulk_modulus(self) -> float:
        """Bulk modulus ``E / (3 (1 - 2 nu))`` [Pa]."""
        return self.youngs_modulus / (3.0 * (1.0 - 2.0 * self.poisson_ratio))

    @property
    def p_wave_speed(self) -> float:
        """Dilatational wave speed ``sqrt((lambda + 2 mu) / rho)`` [m/s]."""
        return math.sqrt((self.lame_lambda + 2.0 * self.shear_modulus) / self.density)

    @property
    def bar_wave_speed(self) -> float:
        """Longitudinal bar wave speed ``sqrt(E / rho)`` [m/s]."""
        return math.sqrt(self.youngs_modulus / self.density)
