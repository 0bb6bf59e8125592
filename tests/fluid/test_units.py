import math

import pytest

from fluid.errors import AccuracyWarning, FluidInputError
from fluid.units import Units


def test_from_viscosity_gives_the_requested_tau():
    u = Units.from_viscosity(dx=1e-3, viscosity=1e-6, density=1000.0, tau=0.8)
    # dt = (tau - 1/2) c_s^2 dx^2 / nu (Krueger 2017, eq. 7.12)
    assert u.dt == pytest.approx(0.3 / 3 * 1e-6 / 1e-6)
    assert u.tau(1e-6) == pytest.approx(0.8, rel=1e-14)


def test_conversions_round_trip_and_scale():
    u = Units(dx=0.01, dt=0.002, density=998.0)
    assert u.velocity_to_si(u.velocity_to_lattice(1.7)) == pytest.approx(1.7)
    assert u.velocity_to_lattice(5.0) == pytest.approx(1.0)  # dx/dt = 5 m/s
    # pressure: c_s^2 (rho - 1) rho0 dx^2/dt^2
    assert u.pressure_to_si(1.003) == pytest.approx(0.003 / 3 * 998 * 25.0)
    assert u.pressure_to_lattice_density(u.pressure_to_si(0.97)) == pytest.approx(0.97)
    assert u.force_density_to_si(u.force_density_to_lattice(9.81 * 998)) == pytest.approx(
        9.81 * 998)
    assert u.force_scale(3) == pytest.approx(998 * 0.01**4 / 0.002**2)
    assert u.time_to_steps(1.0) == 500


@pytest.mark.parametrize("tau", [0.5, 0.3, -1.0, math.nan])
def test_tau_at_or_below_half_is_refused(tau):
    with pytest.raises(FluidInputError, match=r"tau=.*must be > 0.5"):
        Units.from_viscosity(1e-3, 1e-6, 1000.0, tau)


@pytest.mark.parametrize("kw,name", [({"viscosity": -1e-6}, "viscosity"),
                                     ({"density": -5.0}, "density"), ({"dx": 0.0}, "dx")])
def test_negative_inputs_are_refused(kw, name):
    args = {"dx": 1e-3, "viscosity": 1e-6, "density": 1000.0, "tau": 0.8} | kw
    with pytest.raises(FluidInputError, match=name):
        Units.from_viscosity(**args)


def test_mach_warning_above_0_1():
    with pytest.warns(AccuracyWarning, match="Mach"):
        Units.from_velocity(dx=0.01, velocity=1.0, density=1.0, lattice_velocity=0.2)
    u = Units.from_velocity(dx=0.01, velocity=1.0, density=1.0, lattice_velocity=0.05)
    assert u.mach(1.0) == pytest.approx(0.05 * math.sqrt(3))
    with pytest.raises(FluidInputError, match="limit"):
        u.check_mach(10.0, limit=0.3)


def test_tau_close_to_half_warns():
    with pytest.warns(AccuracyWarning, match="stability limit"):
        Units.from_viscosity(1e-3, 1e-6, 1000.0, 0.505)
