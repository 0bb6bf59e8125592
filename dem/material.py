"""Materials of particles and walls, and the mixing rules that give pair properties.

A :class:`Material` describes one substance; the interaction of two
materials is a :class:`PairProperties`, computed by :func:`mix` (and
overridable per pair in the contact model). Effective quantities follow
Hertz theory (Johnson, *Contact Mechanics*, 1985, eqs. 4.22-4.23)::

    1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2
    1/G* = (2 - nu1)/G1 + (2 - nu2)/G2,   G = E / (2 (1 + nu))
    1/R* = 1/R1 + 1/R2,   m* = m1 m2 / (m1 + m2)

Friction, rolling friction and restitution of a pair are arithmetic means of
the two materials unless overridden; a rigid wall is a material with a very
large Young's modulus (or ``math.inf``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import DemInputError


def _check_positive(name: str, value: float, allow_inf: bool = False) -> None:
    if not (isinstance(value, int | float)) or math.isnan(value) or value <= 0:
        raise DemInputError(f"{name}={value!r} must be a positive number")
    if math.isinf(value) and not allow_inf:
        raise DemInputError(f"{name}={value!r} must be finite")


@dataclass(frozen=True)
class Material:
    """A particle or wall material (all SI).

    Parameters
    ----------
    density : float [kg/m^3]
        Mass density, > 0.
    youngs_modulus : float [Pa]
        Young's modulus E, > 0 (``math.inf`` for a rigid wall).
    poisson_ratio : float [-]
        Poisson's ratio, in (-1, 0.5).
    restitution : float [-]
        Normal coefficient of restitution in (0, 1]: the ratio of separation to
        approach speed of a head-on impact, measured when the bodies separate.
    friction : float [-]
        Coulomb sliding friction coefficient mu >= 0.
    rolling_friction : float [-]
        Dimensionless rolling resistance coefficient mu_r >= 0 (torque limit
        mu_r R* |F_n|); used only by models with rolling resistance.
    name : str, optional
        A label for messages and output.
    """

    density: float
    youngs_modulus: float
    poisson_ratio: float
    restitution: float
    friction: float
    rolling_friction: float = 0.0
    name: str | None = None

    def __post_init__(self):
        _check_positive("density", self.density)
        _check_positive("youngs_modulus", self.youngs_modulus, allow_inf=True)
        nu = self.poisson_ratio
        if not (isinstance(nu, int | float)) or not (-1.0 < nu < 0.5):
            raise DemInputError(f"poisson_ratio={nu!r} is outside (-1, 0.5)")
        e = self.restitution
        if not (isinstance(e, int | float)) or not (0.0 < e <= 1.0):
            raise DemInputError(f"restitution={e!r} is outside (0, 1]")
        for key in ("friction", "rolling_friction"):
            val = getattr(self, key)
            if not (isinstance(val, int | float)) or math.isnan(val) or val < 0:
                raise DemInputError(f"{key}={val!r} must be >= 0")

    @property
    def shear_modulus(self) -> float:
        """Shear modulus G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class PairProperties:
    """Properties of the contact between two materials.

    Attributes
    ----------
    youngs_modulus : float [Pa]
        Effective modulus E*.
    shear_modulus : float [Pa]
        Effective shear modulus G*.
    restitution, friction, rolling_friction : float [-]
        Pair values.
    """

    youngs_modulus: float
    shear_modulus: float
    restitution: float
    friction: float
    rolling_friction: float


def _harmonic(a: float, b: float) -> float:
    return 1.0 / (a + b) if a + b > 0.0 else math.inf


def mix(a: Material, b: Material) -> PairProperties:
    """Pair properties of materials ``a`` and ``b`` by the Hertz mixing rules.

    Parameters
    ----------
    a, b : Material

    Returns
    -------
    PairProperties
        E* and G* from the compliance sums (module docstring); friction,
        rolling friction and restitution as arithmetic means.
    """
    ca = (1.0 - a.poisson_ratio**2) / a.youngs_modulus
    cb = (1.0 - b.poisson_ratio**2) / b.youngs_modulus
    ga = (2.0 - a.poisson_ratio) / a.shear_modulus
    gb = (2.0 - b.poisson_ratio) / b.shear_modulus
    return PairProperties(
        youngs_modulus=_harmonic(ca, cb),
        shear_modulus=_harmonic(ga, gb),
        restitution=0.5 * (a.restitution + b.restitution),
        friction=0.5 * (a.friction + b.friction),
        rolling_friction=0.5 * (a.rolling_friction + b.rolling_friction),
    )
