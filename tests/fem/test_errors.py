"""Exception hierarchy: input errors are ValueErrors, divergence is a RuntimeError."""

from fem import errors


def test_exception_hierarchy():
    for cls in (errors.DegenerateMeshError, errors.SingularStiffnessError,
                errors.TimeStepError):
        assert issubclass(cls, errors.FemInputError)
        assert issubclass(cls, ValueError)
    assert issubclass(errors.DivergenceError, RuntimeError)
    assert issubclass(errors.LinearSolverError, RuntimeError)
    assert not issubclass(errors.DivergenceError, ValueError)
