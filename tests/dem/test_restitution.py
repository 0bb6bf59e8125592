"""Restitution <-> damping ratio maps against closed forms and validation.md sec. 3.1."""

import math

import pytest

from dem.errors import DemInputError
from dem.restitution import (
    contact_time_factor,
    damping_ratio,
    hertz_textbook_restitution,
    restitution_of,
)


@pytest.mark.parametrize("zeta, e_classic, e_force_zero, tc_classic, tc_force_zero", [
    (0.05, 0.85447, 0.85876, 3.1455, 3.0454),
    (0.20, 0.52662, 0.57174, 3.2064, 2.7954),
    (0.50, 0.16303, 0.29844, 3.6276, 2.4184),
    (0.70, 0.04599, 0.21028, 4.3991, 2.2276),
])
def test_linear_table(zeta, e_classic, e_force_zero, tc_classic, tc_force_zero):
    # values of shared/reference/validation.md, 5 digits
    assert restitution_of("linear", zeta, False) == pytest.approx(e_classic, abs=1e-5)
    assert restitution_of("linear", zeta, True) == pytest.approx(e_force_zero, abs=1e-5)
    assert contact_time_factor("linear", zeta, False) == pytest.approx(tc_classic, abs=1e-4)
    assert contact_time_factor("linear", zeta, True) == pytest.approx(tc_force_zero, abs=1e-4)


@pytest.mark.parametrize("law", ["linear", "hertz"])
@pytest.mark.parametrize("clamp", [True, False])
@pytest.mark.parametrize("e", [0.15, 0.5, 0.95])
def test_round_trip(law, clamp, e):
    z = damping_ratio(law, e, clamp)
    assert restitution_of(law, z, clamp) == pytest.approx(e, abs=1e-9)


def test_classical_closed_form_matches_ode():
    z = 0.3
    ode = restitution_of.__wrapped__("hertz", 0.0, False)  # elastic
    assert ode == pytest.approx(1.0, abs=1e-9)
    assert restitution_of("linear", z, False) == pytest.approx(
        math.exp(-math.pi * z / math.sqrt(1 - z * z)))


def test_hertz_contact_time_factor():
    # elastic Hertz: t_c = 2.9433 delta_max / v, delta_max = (5/4)^(2/5) delta0
    assert contact_time_factor("hertz", 0.0, False) == pytest.approx(2.94328 * 1.25**0.4,
                                                                    rel=1e-5)


def test_textbook_formula_misses_target():
    # the linear-oscillator beta formula applied to Hertz does not deliver e
    assert abs(hertz_textbook_restitution(0.5) - 0.5) > 0.02


def test_bad_restitution():
    with pytest.raises(DemInputError, match="restitution"):
        damping_ratio("linear", 1.2, True)
    with pytest.raises(DemInputError, match="law"):
        damping_ratio("hooke", 0.5, True)
