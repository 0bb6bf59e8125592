import numpy as np
import pytest

from fluid import (
    BoundaryConflictError,
    FluidInputError,
    FreeSlipWall,
    LBMSolver,
    MovingWall,
    NoSlipWall,
    PressureOutlet,
    Units,
    VelocityInlet,
)
from fluid.boundaries import resolve_faces

LAT = Units.from_dt(1.0, 1.0, 1.0)


def test_periodic_face_with_condition_is_a_conflict():
    with pytest.raises(BoundaryConflictError, match="x-.*periodic"):
        LBMSolver((8, 8), LAT, 0.1, periodic=(True, False),
                  boundaries={"x-": VelocityInlet((0.01, 0.0))})


def test_two_conditions_on_one_face_is_a_conflict():
    with pytest.raises(BoundaryConflictError, match="two conditions"):
        resolve_faces([("y+", NoSlipWall()), ("y+", MovingWall((0.01, 0)))], (True, False), 2)


def test_boundaries_without_periodic_for_other_axes_is_refused():
    """A forgotten wall must not silently become periodic."""
    with pytest.raises(FluidInputError, match="periodic"):
        LBMSolver((8, 8), LAT, 0.1, boundaries={"x-": VelocityInlet((0.01, 0.0))})


@pytest.mark.parametrize("bad", [{"w+": NoSlipWall()}, {"z-": NoSlipWall()}, {"x-": 3.0}])
def test_bad_face_or_condition(bad):
    with pytest.raises(FluidInputError):
        LBMSolver((8, 8), LAT, 0.1, periodic=(False, False), boundaries=bad)


def test_inlet_above_mach_limit_is_refused():
    with pytest.raises(FluidInputError, match="Mach"):
        LBMSolver((8, 8), LAT, 0.1, periodic=(False, False),
                  boundaries={"x-": VelocityInlet((0.3, 0.0)), "x+": PressureOutlet()})


def test_couette_moving_wall_is_exact():
    """Linear profile to round-off (validation.md 6.2): u = U y / H at y = j + 1/2."""
    h, uw, nu = 8, 0.01, 0.1
    s = LBMSolver((1, h), LAT, nu, collision="trt", periodic=(True, False),
                  boundaries={"y+": MovingWall((uw, 0.0))})
    s.advance(None, int(15 * h * h / nu))
    y = np.arange(h) + 0.5
    assert np.abs(s.velocity[0, :, 0] - uw * y / h).max() < 1e-12 * 1e2


def test_free_slip_wall_gives_half_a_channel():
    """Body-force flow with a free-slip top wall = lower half of a 2H channel (TRT exact)."""
    h, nu, g = 8, 0.1, 1e-6
    s = LBMSolver((2, h), LAT, nu, collision="trt", periodic=(True, False),
                  boundaries={"y+": FreeSlipWall()}, body_force=(g, 0.0))
    s.advance(None, int(30 * h * h / nu))
    y = np.arange(h) + 0.5
    exact = g / (2 * nu) * y * (2 * h - y)
    assert np.abs(s.velocity[0, :, 0] - exact).max() / exact.max() < 1e-10


def test_solid_mask_walls_equal_face_walls():
    """Bounce-back on a solid mask gives the same channel as bounce-back on the faces."""
    h, nu, g = 8, 0.1, 1e-6
    solid = np.zeros((3, h + 2), bool)
    solid[:, [0, -1]] = True
    a = LBMSolver((3, h + 2), LAT, nu, solid=solid, body_force=(g, 0.0))
    b = LBMSolver((3, h), LAT, nu, periodic=(True, False), body_force=(g, 0.0))
    a.advance(None, 500)
    b.advance(None, 500)
    assert np.abs(a.velocity[:, 1:-1] - b.velocity).max() < 1e-17
    # x: wall friction; y: the absolute pressure rho0 c_s^2 on each wall, cancelling
    faces = b.boundary_force("y-") + b.boundary_force("y+")
    assert b.boundary_force("y-")[1] == pytest.approx(-3 / 3, rel=1e-6)  # rho c_s^2 nx
    assert np.allclose(a.boundary_force("solid"), faces, rtol=1e-12, atol=1e-12)


def test_velocity_inlet_and_pressure_outlet_carry_the_flux():
    """Uniform inflow through a channel with slip walls: outflow flux matches the inflow."""
    u_in = 0.02
    s = LBMSolver((24, 6), LAT, 0.1, periodic=(False, False),
                  boundaries={"x-": VelocityInlet((u_in, 0.0)), "x+": PressureOutlet(0.0),
                              "y-": FreeSlipWall(), "y+": FreeSlipWall()},
                  velocity=(u_in, 0.0))
    s.advance(None, 3000)
    flux = (s.density * s.velocity[..., 0]).sum(axis=1)
    assert np.allclose(flux, u_in * 6, rtol=2e-3)
    assert abs(s.pressure[-1].mean()) < 1e-4 * u_in  # outlet held at p = 0


def test_inlet_ramp_is_smooth():
    bc = VelocityInlet((1.0, 0.0), ramp_time=2.0)
    assert bc.ramp(0.0) == 0.0
    assert bc.ramp(1.0) == pytest.approx(0.5)
    assert bc.ramp(5.0) == 1.0


@pytest.mark.parametrize("stencil", ["D3Q19"])
def test_3d_plane_poiseuille_trt_exact(stencil):
    """Plates at y = 0, H (periodic x, z): the TRT 3/16 profile is exact in 3D too, and the
    moving-wall Couette profile as well. (D3Q27 shares the generated code and is checked
    against the naive reference in test_collision; not repeated here to save compile time.)"""
    h, nu, g = 8, 0.1, 1e-6
    s = LBMSolver((1, h, 2), LAT, nu, stencil=stencil, periodic=(True, False, True),
                  body_force=(g, 0.0, 0.0))
    s.advance(None, int(4 * h * h / nu) + 100)
    y = np.arange(h) + 0.5
    exact = g / (2 * nu) * y * (h - y)
    assert np.abs(s.velocity[0, :, 0, 0] - exact).max() / exact.max() < 1e-10
    c = LBMSolver((1, h, 2), LAT, nu, stencil=stencil, periodic=(True, False, True),
                  boundaries={"y+": MovingWall((0.0, 0.0, 0.01))})
    c.advance(None, int(4 * h * h / nu) + 100)
    assert np.abs(c.velocity[0, :, 1, 2] - 0.01 * y / h).max() < 1e-12
