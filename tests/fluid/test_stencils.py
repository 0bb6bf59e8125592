import numpy as np
import pytest

from fluid.errors import FluidInputError
from fluid.stencils import CS2, STENCILS, get_stencil


@pytest.mark.parametrize("name", list(STENCILS))
def test_lattice_moments_are_isotropic(name):
    """Weights reproduce the Maxwellian moments up to 4th order (Krueger 2017, eq. 3.60)."""
    st = STENCILS[name]
    c = st.c.astype(float)
    w = st.w
    d = st.d
    assert w.sum() == pytest.approx(1.0, abs=1e-15)
    assert np.allclose(w @ c, 0.0, atol=1e-15)
    assert np.allclose(np.einsum("i,ia,ib->ab", w, c, c), CS2 * np.eye(d), atol=1e-15)
    assert np.allclose(np.einsum("i,ia,ib,ic->abc", w, c, c, c), 0.0, atol=1e-15)
    m4 = np.einsum("i,ia,ib,ic,id->abcd", w, c, c, c, c)
    delta = np.eye(d)
    iso = CS2**2 * (np.einsum("ab,cd->abcd", delta, delta) + np.einsum("ac,bd->abcd", delta, delta)
                    + np.einsum("ad,bc->abcd", delta, delta))
    assert np.allclose(m4, iso, atol=1e-15)


@pytest.mark.parametrize("name", list(STENCILS))
def test_opposites_are_adjacent_pairs(name):
    st = STENCILS[name]
    assert (st.c[st.opposite] == -st.c).all()
    assert all(st.opposite[2 * k + 1] == 2 * k + 2 for k in range((st.q - 1) // 2))
    assert (st.c[0] == 0).all()


def test_mirror_flips_one_component():
    st = STENCILS["D3Q19"]
    m = st.mirror(1)
    flipped = st.c.copy()
    flipped[:, 1] *= -1
    assert (st.c[m] == flipped).all()


def test_unknown_stencil_is_refused():
    with pytest.raises(FluidInputError, match="D2Q7"):
        get_stencil("D2Q7")
