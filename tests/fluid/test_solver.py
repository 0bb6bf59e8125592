import ast
import math
from pathlib import Path

import numba
import numpy as np
import pytest

from coupling.interface import Advancing, Solver, Writing
from fluid import DivergenceError, FluidInputError, LBMSolver, Units, VelocityInlet
from fluid.boundaries import PressureOutlet

LAT = Units.from_dt(1.0, 1.0, 1.0)
SI = Units.from_viscosity(dx=1e-3, viscosity=1e-6, density=1000.0, tau=0.8)


def _cylinder_solver(nx=40, ny=16):
    x, y = np.meshgrid(np.arange(nx) + 0.5, np.arange(ny) + 0.5, indexing="ij")
    solid = (x - 10) ** 2 + (y - ny / 2) ** 2 < 9
    prof = lambda p: np.stack([0.04 * 4 * p[:, 1] * (ny - p[:, 1]) / ny**2, 0 * p[:, 1]], 1)  # noqa: E731
    s = LBMSolver((nx, ny), LAT, 0.02, solid=solid, periodic=(False, False),
                  boundaries={"x-": VelocityInlet(prof), "x+": PressureOutlet()})
    s.force[..., 1] = 1e-6 * np.sin(x / 5.0)
    return s


def test_protocols():
    s = LBMSolver((4, 4), SI, 1e-6)
    assert isinstance(s, Solver) and isinstance(s, Advancing) and isinstance(s, Writing)
    assert s.fixed_dt == SI.dt and s.stable_dt() == SI.dt
    assert s.tau == pytest.approx(0.8)


def test_fluid_imports_no_other_physics():
    root = Path(__file__).resolve().parents[2] / "fluid"
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            for n in names:
                assert n.split(".")[0] not in {"dem", "fem", "coupling"}, (path, n)


def test_bad_inputs():
    with pytest.raises(FluidInputError, match="solid mask has shape"):
        LBMSolver((8, 8), LAT, 0.1, solid=np.zeros((8, 9), bool))
    with pytest.raises(FluidInputError, match="viscosity"):
        LBMSolver((8, 8), LAT, -0.1)
    with pytest.raises(FluidInputError, match="viscosity=0.0"):
        LBMSolver((8, 8), LAT, 0.0)
    with pytest.raises(FluidInputError, match="density"):
        LBMSolver((8, 8), LAT, 0.1, density=-1.0)
    with pytest.raises(FluidInputError, match="stencil"):
        LBMSolver((8, 8), LAT, 0.1, stencil="D3Q19")
    with pytest.raises(FluidInputError, match="dt="):
        LBMSolver((8, 8), SI, 1e-6).step(2 * SI.dt)
    with pytest.raises(FluidInputError, match="body_force"):
        LBMSolver((8, 8), LAT, 0.1, body_force=(1.0, 2.0, 3.0))


def test_uniform_force_accelerates_exactly():
    """Periodic box, uniform force: u(t) = F t / rho to round-off (half-force shift)."""
    f = np.array([2.0, -1.0])  # N/m^3
    s = LBMSolver((4, 3), SI, 1e-6, body_force=f)
    s.advance(SI.dt, 13)
    assert np.allclose(s.velocity, f * s.time / 1000.0, rtol=1e-12, atol=0)
    assert s.diagnostics()["momentum_x"] == pytest.approx(
        f[0] * s.time * 12 * SI.dx**2, rel=1e-12)


def test_state_round_trip_is_bitwise():
    s = _cylinder_solver()
    s.advance(None, 37)
    saved = s.state()
    s.advance(None, 41)
    ref = s.state()
    t = _cylinder_solver()
    t.load_state(saved)
    t.advance(None, 41)
    for k in ("f", "rho", "u"):
        assert np.array_equal(t.state()[k], ref[k]), k
    assert t.time == s.time and t.n_steps == s.n_steps


def test_one_and_two_threads_bitwise():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 Numba threads")
    out = []
    for n in (1, 2):
        numba.set_num_threads(n)
        s = _cylinder_solver(64, 520)  # above the serial threshold of the solver
        assert s._f[0].size > 2**18
        s.advance(None, 60)
        out.append((s.state()["f"], s.boundary_force("solid")))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert np.array_equal(out[0][0], out[1][0])
    assert np.array_equal(out[0][1], out[1][1])


def test_nan_stops_with_cell_and_time():
    s = LBMSolver((8, 8), LAT, 0.1, check_every=1)
    s.advance(None, 5)
    s.force[3, 5] = (np.nan, 0.0)
    with pytest.raises(DivergenceError, match=r"step 6, time 6 s: cell \(3, 5\).*NaN") as err:
        s.advance(None, 25)
    assert err.value.cell == (3, 5) and err.value.step == 6 and err.value.time == 6.0


def test_mach_limit_stops_the_run():
    s = LBMSolver((8, 8), LAT, 0.1, body_force=(1e-3, 0.0), check_every=20, mach_limit=0.1)
    with pytest.raises(DivergenceError, match="Mach"):
        s.advance(None, 400)  # u = 1e-3 t reaches Ma 0.1 (u = 0.058) near step 58
    assert s.n_steps == 60


def test_diagnostics_and_closed_box_mass():
    rng = np.random.default_rng(0)
    s = LBMSolver((10, 12), SI, 1e-6, periodic=(False, False),
                  velocity=rng.normal(0, 1e-5, (10, 12, 2)))
    d0 = s.diagnostics()
    assert {"mass", "momentum_x", "momentum_y", "kinetic_energy", "max_mach"} <= set(d0)
    assert d0["mass"] == pytest.approx(1000.0 * 120 * SI.dx**2, rel=1e-12)
    s.advance(None, 500)
    assert s.diagnostics()["mass"] == pytest.approx(d0["mass"], rel=1e-13)
    assert s.diagnostics()["kinetic_energy"] < d0["kinetic_energy"]


def test_fields_shapes_and_cell_centres():
    s = LBMSolver((3, 4, 5), SI, 1e-6, body_force=(0, 0, -9.81 * 1000))
    s.step()
    assert s.velocity.shape == (3, 4, 5, 3) and s.density.shape == (3, 4, 5)
    assert s.pressure.shape == (3, 4, 5) and s.force.shape == (3, 4, 5, 3)
    c = s.cell_centres()
    assert c[1, 2, 3] == pytest.approx(np.array([1.5, 2.5, 3.5]) * SI.dx)
    assert math.isclose(s.time, SI.dt)


def test_split_advance_is_bitwise_with_inlet_ramp():
    """advance(a) + advance(b) == advance(a + b), also while a velocity inlet ramps up
    (the scheduler's restart relies on it)."""
    from fluid.verification import schaefer_turek_solver

    one = schaefer_turek_solver(4, ramp_time=1.0)
    two = schaefer_turek_solver(4, ramp_time=1.0)
    one.advance(None, 57)
    two.advance(None, 23)
    two.step()
    two.advance(None, 33)
    assert np.array_equal(one.state()["f"], two.state()["f"])
