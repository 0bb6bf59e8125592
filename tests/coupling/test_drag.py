"""Drag closures (coupling/drag.py): single-particle limits, the Gidaspow switch and
independent recomputations of Beetstra and Koch-Hill (validation sec. 5.5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coupling.drag import CLOSURES, ClosureError, get_closure

RHO, MU, D = 1000.0, 1e-3, 1e-3  # water, 1 mm sphere


def slip_for(re):
    """Interstitial slip [m/s] giving particle Reynolds number ``re`` at eps = 1."""
    return re * MU / (RHO * D)


def stokes_beta():
    return 3.0 * math.pi * MU * D


def schiller_naumann_ratio(re):
    return 1.0 + 0.15 * re**0.687


@pytest.mark.parametrize("name", list(CLOSURES))
def test_every_closure_is_stokes_at_low_re_and_eps_one(name):
    beta = CLOSURES[name](1.0, slip_for(1e-4), D, RHO, MU)
    # Di Felice uses Dallavalle's C_D = (0.63 + 4.8/sqrt(Re))^2 -> 23.04/Re: 0.96 of Stokes
    expected = 0.96 if name == "di_felice" else 1.0
    assert float(beta) / stokes_beta() == pytest.approx(expected, rel=3e-3)


@pytest.mark.parametrize("name", ["schiller_naumann", "wen_yu", "gidaspow"])
@pytest.mark.parametrize("re", [0.5, 10.0, 200.0])
def test_schiller_naumann_limit(name, re):
    beta = CLOSURES[name](1.0, slip_for(re), D, RHO, MU)
    assert float(beta) / stokes_beta() == pytest.approx(schiller_naumann_ratio(re), rel=1e-12)


def test_schiller_naumann_newton_regime():
    w = slip_for(2000.0)
    beta = CLOSURES["schiller_naumann"](1.0, w, D, RHO, MU)
    assert float(beta) == pytest.approx(0.125 * math.pi * 0.44 * RHO * D**2 * w, rel=1e-12)


def test_di_felice_single_particle_is_dallavalle():
    for re in (0.1, 10.0, 1000.0):
        w = slip_for(re)
        cd = (0.63 + 4.8 / math.sqrt(re)) ** 2
        beta = CLOSURES["di_felice"](1.0, w, D, RHO, MU)
        assert float(beta) == pytest.approx(0.125 * math.pi * cd * RHO * D**2 * w, rel=1e-12)


def test_di_felice_voidage_exponent():
    re_sup, eps = 10.0, 0.6
    w = re_sup / eps * MU / (RHO * D)
    chi = 3.7 - 0.65 * math.exp(-((1.5 - math.log10(re_sup)) ** 2) / 2)
    cd = (0.63 + 4.8 / math.sqrt(re_sup)) ** 2
    ref = 0.125 * cd * RHO * math.pi * D**2 * eps ** (2 - chi) * w
    assert float(CLOSURES["di_felice"](eps, w, D, RHO, MU)) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("re_i, jump", [(0.1, 1.13), (10.0, 1.04), (100.0, 1.62)])
def test_gidaspow_switch_is_discontinuous_as_stated(re_i, jump):
    w = slip_for(re_i)
    below = float(CLOSURES["gidaspow"](0.8 - 1e-12, w, D, RHO, MU))
    at = float(CLOSURES["gidaspow"](0.8, w, D, RHO, MU))
    assert at == pytest.approx(float(CLOSURES["wen_yu"](0.8, w, D, RHO, MU)), rel=1e-14)
    assert below / at == pytest.approx(jump, abs=0.006)


def test_gidaspow_dense_branch_is_ergun():
    eps, re_i = 0.45, 5.0
    w = slip_for(re_i)
    phi = 1 - eps
    beta_ergun = 150 * phi**2 * MU / (eps * D**2) + 1.75 * phi * RHO * w / D
    ref = beta_ergun * math.pi * D**3 / 6 / phi
    assert float(CLOSURES["gidaspow"](eps, w, D, RHO, MU)) == pytest.approx(ref, rel=1e-12)


def beetstra_ref(phi, re):
    """Beetstra et al. (2007) as written in validation sec. 5.5, F = F_d/(3 pi mu d U)."""
    eps = 1 - phi
    f0 = 10 * phi / eps**2 + eps**2 * (1 + 1.5 * math.sqrt(phi))
    f1 = (0.413 * re / (24 * eps**2) * (1 / eps + 3 * phi * eps + 8.4 * re**-0.343)
          / (1 + 10 ** (3 * phi) * re ** (-(1 + 4 * phi) / 2)))
    return f0 + f1


def koch_hill_ref(phi, re):
    """Koch-Hill as coded in CFDEMcoupling (validation sec. 5.5), F_d/(3 pi mu d U)."""
    eps = 1 - phi
    if phi < 0.4:
        f0 = ((1 + 3 * math.sqrt(phi / 2) + 135 / 64 * phi * math.log(phi) + 16.14 * phi)
              / (1 + 0.681 * phi - 8.48 * phi**2 + 8.16 * phi**3))
    else:
        f0 = 10 * phi / eps**3
    f3 = 0.0673 + 0.212 * phi + 0.0232 / eps**5
    return eps * (f0 + 0.5 * f3 * re)


@pytest.mark.parametrize("phi", [0.1, 0.3, 0.5, 0.64])
@pytest.mark.parametrize("re", [0.1, 10.0, 100.0])
def test_beetstra_and_koch_hill_recomputed(phi, re):
    eps = 1 - phi
    w = re / eps * MU / (RHO * D)  # superficial Re = rho d eps w / mu
    u_sup = eps * w
    stokes_sup = 3 * math.pi * MU * D * u_sup
    for name, ref in (("beetstra", beetstra_ref), ("koch_hill", koch_hill_ref)):
        force = float(CLOSURES[name](eps, w, D, RHO, MU)) * w
        assert force / stokes_sup == pytest.approx(ref(phi, re), rel=1e-12), name


def test_dense_low_re_simple_closures_underestimate():
    """validation sec. 5.5: at Re = 0.1 the Wen-Yu voidage function is 35-45% below the
    LB-derived closures at phi = 0.3-0.5."""
    for phi in (0.3, 0.5):
        eps = 1 - phi
        w = 0.1 / eps * MU / (RHO * D)
        wy = float(CLOSURES["wen_yu"](eps, w, D, RHO, MU))
        bt = float(CLOSURES["beetstra"](eps, w, D, RHO, MU))
        assert 0.5 < wy / bt < 0.7


def test_closures_vectorise_and_are_finite_at_zero_slip():
    eps = np.array([0.4, 0.7, 0.95, 1.0])
    for name, fn in CLOSURES.items():
        beta = fn(eps, np.zeros(4), D, RHO, MU)
        assert beta.shape == (4,) and np.all(np.isfinite(beta)) and np.all(beta > 0), name


def test_unknown_closure_lists_valid_names():
    with pytest.raises(ClosureError, match="di_felice.*koch_hill"):
        get_closure("ergun_typo")
    assert get_closure("stokes") is CLOSURES["stokes"]
