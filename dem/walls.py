"""Boundaries: infinite plane walls and the periodic or open simulation domain."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import DemInputError
from .material import Material


def _vec3(name: str, value) -> np.ndarray:
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise DemInputError(f"{name}={value!r} must be 3 finite numbers")
    return arr


class PlaneWall:
    """An infinite plane; particles live on the side the normal points to.

    Parameters
    ----------
    point : (3,) array_like [m]
        A point of the plane (moves with ``velocity``).
    normal : (3,) array_like
        Normal towards the particles (normalised here).
    material : Material
        Wall material (``youngs_modulus=math.inf`` for a rigid wall).
    velocity : (3,) array_like [m/s]
        Prescribed translation velocity, default at rest.
    """

    def __init__(self, point, normal, material: Material, velocity=(0.0, 0.0, 0.0)):
        self.point = _vec3("point", point)
        nrm = _vec3("normal", normal)
        length = float(np.linalg.norm(nrm))
        if length == 0.0:
            raise DemInputError("normal=(0, 0, 0) has no direction")
        self.normal = nrm / length
        if not isinstance(material, Material):
            raise DemInputError(f"material={material!r} must be a dem.Material")
        self.material = material
        self.velocity = _vec3("velocity", velocity)

    def __repr__(self) -> str:
        return f"PlaneWall(point={self.point.tolist()}, normal={self.normal.tolist()})"


@dataclass(frozen=True)
class Domain:
    """The simulation box.

    Parameters
    ----------
    lo, hi : (3,) array_like [m]
        Box corners. On periodic axes they define the period; on open axes
        they are only a hint (the search grid follows the particles).
    periodic : tuple of 3 bool
        Periodic axes.
    """

    lo: tuple = (0.0, 0.0, 0.0)
    hi: tuple = (1.0, 1.0, 1.0)
    periodic: tuple = field(default=(False, False, False))

    def __post_init__(self):
        lo = _vec3("lo", self.lo)
        hi = _vec3("hi", self.hi)
        if len(self.periodic) != 3:
            raise DemInputError(f"periodic={self.periodic!r} must have 3 entries")
        for a in range(3):
            if self.periodic[a] and not hi[a] > lo[a]:
                raise DemInputError(
                    f"periodic axis {a}: hi={hi[a]} must exceed lo={lo[a]}"
                )
        object.__setattr__(self, "lo", tuple(lo))
        object.__setattr__(self, "hi", tuple(hi))
        object.__setattr__(self, "periodic", tuple(bool(p) for p in self.periodic))

    @property
    def lengths(self) -> np.ndarray:
        """Box edge lengths [m]."""
        return np.array(self.hi) - np.array(self.lo)
