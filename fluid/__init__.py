"""grainlab fluid: a Numba lattice-Boltzmann solver in SI units.

Public names::

    Units, LBMSolver,
    NoSlipWall, MovingWall, FreeSlipWall, VelocityInlet, PressureOutlet,
    BGKCollision, TRTCollision, D2Q9, D3Q19, D3Q27,
    FluidInputError, BoundaryConflictError, DivergenceError, AccuracyWarning

See docs/fluid.md. This package never imports ``dem``, ``fem`` or ``coupling``.
"""

from .boundaries import FreeSlipWall, MovingWall, NoSlipWall, PressureOutlet, VelocityInlet
from .collision import BGKCollision, TRTCollision
from .errors import AccuracyWarning, BoundaryConflictError, DivergenceError, FluidInputError
from .solver import LBMSolver
from .stencils import D2Q9, D3Q19, D3Q27, Stencil
from .units import Units

__all__ = [
    "AccuracyWarning",
    "BGKCollision",
    "BoundaryConflictError",
    "D2Q9",
    "D3Q19",
    "D3Q27",
    "DivergenceError",
    "FluidInputError",
    "FreeSlipWall",
    "LBMSolver",
    "MovingWall",
    "NoSlipWall",
    "PressureOutlet",
    "Stencil",
    "TRTCollision",
    "Units",
    "VelocityInlet",
]
