"""Lattice velocity sets as data: velocities ``c``, weights ``w``, ``opposite``.

Directions are ordered rest first, then opposite pairs next to each other
(``opposite[2k+1] = 2k+2``), which the generated kernels rely on.

Weights: Qian, d'Humieres & Lallemand, Europhys. Lett. 17 (1992) 479; see also
Krueger et al., *The Lattice Boltzmann Method* (2017), Table 3.3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: lattice speed of sound squared, c_s^2 = 1/3 (Krueger et al. 2017, eq. 3.60)
CS2 = 1.0 / 3.0


@dataclass(frozen=True)
class Stencil:
    """A DdQq velocity set.

    Attributes
    ----------
    name : str
        ``"D2Q9"``, ``"D3Q19"`` or ``"D3Q27"``.
    c : (q, d) int64
        Lattice velocities [lattice units].
    w : (q,) float64
        Weights, summing to 1.
    opposite : (q,) int64
        ``c[opposite[i]] == -c[i]``.
    """

    name: str
    c: np.ndarray
    w: np.ndarray
    opposite: np.ndarray

    @property
    def d(self) -> int:
        """Number of space dimensions."""
        return self.c.shape[1]

    @property
    def q(self) -> int:
        """Number of discrete velocities."""
        return self.c.shape[0]

    def mirror(self, axis: int) -> np.ndarray:
        """Index map of the reflection ``c[:, axis] -> -c[:, axis]`` (specular wall), (q,) int64."""
        flipped = self.c.copy()
        flipped[:, axis] *= -1
        return np.array([_find(self.c, v) for v in flipped], dtype=np.int64)


def _find(c: np.ndarray, v: np.ndarray) -> int:
    return int(np.flatnonzero((c == v).all(axis=1))[0])


def _make(name: str, groups: list[tuple[list[tuple[int, ...]], float]]) -> Stencil:
    vel: list[tuple[int, ...]] = []
    wts: list[float] = []
    for vectors, weight in groups:
        for v in vectors:
            if tuple(-x for x in v) in vel or v in vel:
                continue
            vel.append(v)
            wts.append(weight)
            if any(v):
                vel.append(tuple(-x for x in v))
                wts.append(weight)
    c = np.array(vel, dtype=np.int64)
    w = np.array(wts, dtype=np.float64)
    opposite = np.array([_find(c, -v) for v in c], dtype=np.int64)
    return Stencil(name, c, w, opposite)


def _vectors(d: int, n_nonzero: int) -> list[tuple[int, ...]]:
    import itertools

    out = []
    for v in itertools.product((1, 0, -1), repeat=d):
        if sum(x != 0 for x in v) == n_nonzero:
            out.append(v)
    return out


D2Q9 = _make("D2Q9", [([(0, 0)], 4 / 9), (_vectors(2, 1), 1 / 9), (_vectors(2, 2), 1 / 36)])
D3Q19 = _make("D3Q19", [([(0, 0, 0)], 1 / 3), (_vectors(3, 1), 1 / 18), (_vectors(3, 2), 1 / 36)])
D3Q27 = _make(
    "D3Q27",
    [([(0, 0, 0)], 8 / 27), (_vectors(3, 1), 2 / 27), (_vectors(3, 2), 1 / 54),
     (_vectors(3, 3), 1 / 216)],
)

STENCILS: dict[str, Stencil] = {s.name: s for s in (D2Q9, D3Q19, D3Q27)}


def get_stencil(name: str) -> Stencil:
    """Look up a stencil by name (``"D2Q9"``, ``"D3Q19"``, ``"D3Q27"``)."""
    from .errors import FluidInputError

    key = str(name).upper()
    if key not in STENCILS:
        raise FluidInputError(
            f"stencil={name!r} is not known; choose one of {', '.join(STENCILS)}")
    return STENCILS[key]
