"""Exceptions raised by the :mod:`fem` package.

Every message names the parameter, the value it had, what is allowed and how
to fix it, e.g. ``"poisson_ratio=0.62 is outside (-1, 0.5)"``.
"""

from __future__ import annotations


class FemInputError(ValueError):
    """Invalid input: a parameter value, an array shape, a NaN load, a bad mesh."""


class DegenerateMeshError(FemInputError):
    """The mesh has elements of (near) zero volume or inverted hexahedra/quadrilaterals."""


class SingularStiffnessError(FemInputError):
    """A static solve was asked of a body whose constraints leave a rigid-body mode free."""


class TimeStepError(FemInputError):
    """An explicit step was asked with ``dt`` above the stability limit."""


class DivergenceError(RuntimeError):
    """A time integration blew up (energy growth beyond the work put in, or NaN)."""


class LinearSolverError(RuntimeError):
    """An iterative solve (CG on a mass matrix) did not converge."""
