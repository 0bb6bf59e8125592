import numpy as np
import pytest

from fluid import LBMSolver, Units
from fluid.collision import GENERATED_PATH, BGKCollision, TRTCollision, generate_source
from fluid.errors import FluidInputError
from fluid.stencils import STENCILS

from .naive import step_periodic

LAT = Units.from_dt(1.0, 1.0, 1.0)


def test_generated_kernels_match_the_generator():
    """The committed fluid/_stream_collide.py is what `python -m fluid.collision` writes."""
    assert GENERATED_PATH.read_text(encoding="ascii") == generate_source()


def test_relaxation_rates():
    assert BGKCollision(0.8).omegas() == (1 / 0.8, 1 / 0.8)
    wp, wm = TRTCollision(0.8, 3 / 16).omegas()
    assert (1 / wp - 0.5) * (1 / wm - 0.5) == pytest.approx(3 / 16, rel=1e-14)
    with pytest.raises(FluidInputError, match="magic"):
        TRTCollision(0.8, 0.0).omegas()


@pytest.mark.parametrize("name,shape,collision", [("D2Q9", (6, 5), "trt"),
                                                  ("D2Q9", (7, 4), "bgk"),
                                                  ("D3Q19", (4, 5, 3), "trt"),
                                                  ("D3Q27", (3, 4, 5), "trt")])
def test_fused_kernel_matches_naive_reference(name, shape, collision):
    """Three steps of the fused kernel with body force and per-cell force field agree with
    a numpy stream (np.roll) + TRT/BGK + Guo implementation to round-off."""
    st = STENCILS[name]
    d = st.d
    rng = np.random.default_rng(3)
    u0 = rng.normal(0, 0.02, (*shape, d))
    rho0 = 1 + rng.normal(0, 0.01, shape)
    g = rng.normal(0, 1e-4, d)
    field = rng.normal(0, 1e-4, (*shape, d))
    s = LBMSolver(shape, LAT, 0.1, stencil=name, collision=collision, body_force=g)
    s.force[...] = field
    s.initialise(density=rho0, velocity=u0)
    f = s.state()["f"]
    force = np.moveaxis(field, -1, 0) + g.reshape((d,) + (1,) * d)
    for _ in range(3):
        f, rho, u = step_periodic(st, f, s._omega_p, s._omega_m, force)
        s.step()
    assert np.allclose(s.state()["f"], f, rtol=0, atol=1e-15)
    assert np.allclose(s.density, rho, rtol=0, atol=1e-14)
    assert np.allclose(s.velocity, np.moveaxis(u, 0, -1), rtol=0, atol=1e-15)
