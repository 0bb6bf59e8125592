"""Exceptions of the DEM package."""

from __future__ import annotations


class DemInputError(ValueError):
    """Invalid input: the message names the parameter, its value and what is allowed."""


class TimeStepError(DemInputError):
    """A time step above the stable limit, asked for without ``allow_unstable=True``."""


class SimulationDiverged(RuntimeError):
    """The run became unphysical (NaN, or overlap beyond the allowed fraction).

    Attributes
    ----------
    step : int
        Step count at which the problem was found.
    time : float [s]
        Simulated time at that step.
    particle : int
        Index (in the user's original order) of the offending particle.
    """

    def __init__(self, message: str, step: int, time: float, particle: int):
        super().__init__(message)
        self.step = step
        self.time = time
        self.particle = particle
