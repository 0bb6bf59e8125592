"""Elastic continuum on scikit-fem: static, Newmark and central-difference solvers.

Public API
----------
ElasticMaterial(youngs_modulus, poisson_ratio, density)
ElasticBody(mesh, material, order=1, integrator="newmark", rayleigh=None)
box_mesh(lengths, divisions, element="hex"), load_mesh(path), check_mesh(mesh)
Surface (from ElasticBody.surface()) with nodal_forces(facets, points, forces)

``fem`` imports neither ``dem``, ``fluid`` nor ``coupling``.
"""

from .body import ElasticBody
from .errors import (
    DegenerateMeshError,
    DivergenceError,
    FemInputError,
    LinearSolverError,
    SingularStiffnessError,
    TimeStepError,
)
from .material import ElasticMaterial
from .mesh import box_mesh, check_mesh, load_mesh
from .surface import Surface

__all__ = [
    "DegenerateMeshError",
    "DivergenceError",
    "ElasticBody",
    "ElasticMaterial",
    "FemInputError",
    "LinearSolverError",
    "SingularStiffnessError",
    "Surface",
    "TimeStepError",
    "box_mesh",
    "check_mesh",
    "load_mesh",
]
