"""Exceptions and warnings of :mod:`fluid`.

Messages name the parameter, its value, the allowed range and the fix.
"""

from __future__ import annotations


class FluidInputError(ValueError):
    """Invalid input at construction (bad tau, viscosity, shape, boundary set-up)."""


class BoundaryConflictError(FluidInputError):
    """Two boundary conditions claim the same face (e.g. periodic and an inlet)."""


class DivergenceError(RuntimeError):
    """A run produced NaN or exceeded the Mach limit; names the cell and time.

    Attributes
    ----------
    cell : tuple of int
        Index of the first offending cell (lowest flat index).
    time : float [s]
        Simulated time at which the check failed.
    step : int
        Step count at which the check failed.
    """

    def __init__(self, message: str, cell: tuple[int, ...], time: float, step: int):
        super().__init__(message)
        self.cell = cell
        self.time = time
        self.step = step


class AccuracyWarning(UserWarning):
    """Legal but inaccurate input (lattice Mach number above 0.1, tau close to 0.5)."""
