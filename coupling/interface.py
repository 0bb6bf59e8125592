"""Protocols that every solver and coupler implements, so the scheduler can drive them.

A solver owns its state and advances it; a coupler exchanges data between
solvers at synchronisation points. Neither knows the scheduler. New physics
plugs in by implementing these protocols; nothing here imports a solver.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Solver(Protocol):
    """A time-stepping solver.

    Attributes
    ----------
    time : float [s]
        Simulated time reached so far.
    fixed_dt : float or None [s]
        The step the solver must take (a lattice-Boltzmann step), or None.
    """

    time: float
    fixed_dt: float | None

    def stable_dt(self) -> float:
        """Largest stable step [s]; ``math.inf`` when unconditionally stable."""

    def step(self, dt: float) -> None:
        """Advance by one step of ``dt`` [s]."""

    def state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue the run bitwise (arrays and scalars)."""

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a dict returned by :meth:`state`."""

    def diagnostics(self) -> dict[str, float]:
        """Scalar diagnostics (energies [J], momenta [kg m/s], counts)."""


@runtime_checkable
class Advancing(Protocol):
    """Optional: a solver that can take many steps in one compiled call."""

    def advance(self, dt: float, n_steps: int) -> None:
        """Take ``n_steps`` steps of ``dt`` [s]."""


@runtime_checkable
class Writing(Protocol):
    """Optional: a solver that writes ParaView-readable output for one frame."""

    def write_output(self, path_stem: Path) -> list[Path]:
        """Write the current frame to files starting with ``path_stem``; return them."""


@runtime_checkable
class Coupler(Protocol):
    """Exchanges data between solvers at a synchronisation point.

    Attributes
    ----------
    reads, writes : tuple of str
        Names of the solvers ("dem", "fem", "fluid") whose state the coupler
        reads and writes; the scheduler uses them to order the exchanges.
    """

    reads: tuple[str, ...]
    writes: tuple[str, ...]

    def exchange(self, dt: float) -> None:
        """Exchange data for a macro step of length ``dt`` [s]."""
