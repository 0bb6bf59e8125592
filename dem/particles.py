"""Sets of spherical particles: validated structure-of-arrays input to the solver."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import DemInputError
from .material import Material


def _vectors(name: str, value, n: int) -> np.ndarray:
    if value is None:
        return np.zeros((n, 3))
    arr = np.array(value, dtype=np.float64)
    if arr.shape != (n, 3):
        raise DemInputError(f"{name} has shape {arr.shape}; expected ({n}, 3)")
    if not np.all(np.isfinite(arr)):
        bad = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise DemInputError(f"{name}[{bad}] = {arr[bad].tolist()} is not finite")
    return arr


class Particles:
    """Spheres of one material (join several with :meth:`concatenate`).

    Parameters
    ----------
    positions : (n, 3) array_like [m]
        Centres.
    radii : (n,) array_like or float [m]
        Radii, > 0.
    material : Material or sequence of Material
        One material for all, or (after concatenate) the list indexed by
        ``material_index``.
    velocities, angular_velocities : (n, 3) array_like, optional [m/s], [rad/s]
        Initial values, default zero.
    fixed : (n,) array_like of bool, optional
        Frozen particles: never move and feel no force (a rough base).
    material_index : (n,) array_like of int, optional
        Material of each particle when ``material`` is a sequence.

    Attributes
    ----------
    masses : (n,) float64 [kg]
        ``4/3 pi r^3 rho``.
    inertia : (n,) float64 [kg m^2]
        Moment of inertia of a solid sphere, ``2/5 m r^2``.
    """

    def __init__(self, positions, radii, material, velocities=None, angular_velocities=None,
                 fixed=None, material_index=None):
        pos = np.array(positions, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise DemInputError(f"positions has shape {pos.shape}; expected (n, 3)")
        n = pos.shape[0]
        if n == 0:
            raise DemInputError("positions is empty: give at least one particle")
        if not np.all(np.isfinite(pos)):
            bad = int(np.argwhere(~np.isfinite(pos))[0, 0])
            raise DemInputError(f"positions[{bad}] = {pos[bad].tolist()} is not finite (NaN/inf)")
        rad = np.array(np.broadcast_to(np.asarray(radii, dtype=np.float64), (n,)))
        if rad.shape != (n,):
            raise DemInputError(f"radii has shape {rad.shape}; expected ({n},)")
        if not np.all(rad > 0) or not np.all(np.isfinite(rad)):
            bad = int(np.argwhere(~(rad > 0) | ~np.isfinite(rad))[0, 0])
            raise DemInputError(f"radii[{bad}] = {rad[bad]!r} must be positive and finite [m]")
        if isinstance(material, Material):
            materials = (material,)
            index = np.zeros(n, dtype=np.int64)
        else:
            materials = tuple(material)
            if not materials or not all(isinstance(m, Material) for m in materials):
                raise DemInputError("material must be a dem.Material or a sequence of them")
            if material_index is None:
                raise DemInputError("material_index is required when material is a sequence")
            index = np.array(material_index, dtype=np.int64)
            if index.shape != (n,) or index.min() < 0 or index.max() >= len(materials):
                raise DemInputError(
                    f"material_index must have shape ({n},) with values in [0, {len(materials)})"
                )
        self.positions = pos
        self.radii = rad
        self.materials = materials
        self.material_index = index
        self.velocities = _vectors("velocities", velocities, n)
        self.angular_velocities = _vectors("angular_velocities", angular_velocities, n)
        if fixed is None:
            self.fixed = np.zeros(n, dtype=bool)
        else:
            self.fixed = np.array(fixed, dtype=bool)
            if self.fixed.shape != (n,):
                raise DemInputError(f"fixed has shape {self.fixed.shape}; expected ({n},)")
        density = np.array([m.density for m in materials])[index]
        self.masses = 4.0 / 3.0 * np.pi * rad**3 * density
        self.inertia = 0.4 * self.masses * rad**2

    def __len__(self) -> int:
        return self.positions.shape[0]

    @property
    def material(self) -> Material:
        """The material, when there is only one."""
        if len(self.materials) != 1:
            raise DemInputError("this set has several materials: use .materials")
        return self.materials[0]

    @classmethod
    def concatenate(cls, sets: Sequence[Particles]) -> Particles:
        """Join particle sets (of any materials) into one, in the given order."""
        if not sets:
            raise DemInputError("concatenate needs at least one Particles set")
        materials: list[Material] = []
        index = []
        for s in sets:
            ids = []
            for m in s.materials:
                if m not in materials:
                    materials.append(m)
                ids.append(materials.index(m))
            index.append(np.array(ids, dtype=np.int64)[s.material_index])
        return cls(
            np.concatenate([s.positions for s in sets]),
            np.concatenate([s.radii for s in sets]),
            materials,
            velocities=np.concatenate([s.velocities for s in sets]),
            angular_velocities=np.concatenate([s.angular_velocities for s in sets]),
            fixed=np.concatenate([s.fixed for s in sets]),
            material_index=np.concatenate(index),
        )
