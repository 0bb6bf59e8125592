"""ElasticMaterial: validation and derived moduli against closed forms."""

import math

import pytest

from fem import ElasticMaterial, FemInputError


def test_lame_parameters_match_closed_form():
    m = ElasticMaterial(youngs_modulus=1e6, poisson_ratio=0.25, density=1000.0)
    # lambda = E nu / ((1 + nu)(1 - 2 nu)) = 4e5, mu = E / (2 (1 + nu)) = 4e5 (MacNeal-Harder)
    assert m.lame_lambda == pytest.approx(4e5, rel=1e-15)
    assert m.shear_modulus == pytest.approx(4e5, rel=1e-15)
    assert m.bulk_modulus == pytest.approx(1e6 / 1.5, rel=1e-15)
    assert m.bar_wave_speed == pytest.approx(math.sqrt(1e3), rel=1e-15)
    assert m.p_wave_speed == pytest.approx(math.sqrt(12e5 / 1000.0), rel=1e-15)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"poisson_ratio": 0.62}, "poisson_ratio=0.62 is outside (-1, 0.5)"),
        ({"poisson_ratio": 0.5}, "poisson_ratio=0.5 is outside (-1, 0.5)"),
        ({"poisson_ratio": -1.0}, "poisson_ratio=-1.0 is outside (-1, 0.5)"),
        ({"youngs_modulus": 0.0}, "youngs_modulus=0.0 is not positive"),
        ({"youngs_modulus": -3.0}, "youngs_modulus=-3.0 is not positive"),
        ({"density": 0.0}, "density=0.0 is not positive"),
        ({"density": float("nan")}, "density=nan is not finite"),
        ({"youngs_modulus": "abc"}, "youngs_modulus='abc' is not a number"),
    ],
)
def test_bad_material_values_raise_with_parameter_and_range(kwargs, fragment):
    args = {"youngs_modulus": 1e6, "poisson_ratio": 0.3, "density": 1000.0, **kwargs}
    with pytest.raises(FemInputError) as info:
        ElasticMaterial(**args)
    assert fragment in str(info.value)
    assert isinstance(info.value, ValueError)
