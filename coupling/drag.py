"""Drag closures for unresolved DEM-fluid coupling: the drag coefficient of each particle.

Every closure is a plain function ``beta_p = closure(eps, slip, d, rho_f, mu)``
of arrays (broadcast together) returning the per-particle drag coefficient
``beta_p`` [kg/s], so that the drag force on a particle is

    F_d = beta_p (u_f - v_p)

with ``u_f`` the *interstitial* fluid velocity at the particle and ``v_p`` the
particle velocity. Notation (as in the reference notes, validation sec. 5.5):

- ``eps`` porosity (fluid volume fraction), ``phi = 1 - eps`` solid fraction;
- ``slip`` = w = |u_f - v_p| the interstitial slip speed [m/s];
  U = eps w the superficial slip speed;
- ``d`` particle diameter [m], ``rho_f`` fluid density [kg/m^3], ``mu``
  dynamic viscosity [Pa s]; V_p = pi d^3 / 6.

``F_d`` is the drag *without* the mean pressure-gradient ("buoyancy of the
mean flow") part: the coupler adds ``-V_p grad p`` separately. In a fixed bed
this split gives the total fluid-particle force ``F_d / eps`` and the Ergun
pressure drop ``n F_d / eps`` (n particles per volume) for the Ergun-based
closures.

Each closure reduces to a single-particle law as eps -> 1 (tested):
Stokes; Schiller-Naumann for Wen-Yu and Gidaspow; Dallavalle's C_D for Di
Felice (0.96 of Stokes as Re -> 0); Stokes at low Re for Beetstra and
Koch-Hill (their finite-Re single-particle terms are fits to dense-bed data
and differ from Schiller-Naumann by up to about 15% at Re = 10-100).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = [
    "CLOSURES",
    "ClosureError",
    "beetstra",
    "di_felice",
    "get_closure",
    "gidaspow",
    "koch_hill",
    "schiller_naumann",
    "stokes",
    "wen_yu",
]


class ClosureError(ValueError):
    """A drag closure name or argument is not valid."""


def _args(eps, slip, d, rho_f, mu):
    eps = np.asarray(eps, dtype=np.float64)
    slip = np.abs(np.asarray(slip, dtype=np.float64))
    d = np.asarray(d, dtype=np.float64)
    return eps, slip, d, float(rho_f), float(mu)


def _cd_w_schiller_naumann(re, w, mu, rho_f, d):
    """``C_D w`` for Schiller-Naumann, finite at w = 0.

    C_D = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, 0.44 above (Schiller and
    Naumann 1933, Z. Ver. Dtsch. Ing. 77:318), with Re = rho_f d w / mu.
    """
    low = 24.0 * mu / (rho_f * d) * (1.0 + 0.15 * re**0.687)
    return np.where(re < 1000.0, low, 0.44 * w)


def stokes(eps, slip, d, rho_f, mu):
    """Stokes drag on an isolated sphere: ``beta_p = 3 pi mu d`` [kg/s].

    Stokes (1851), Trans. Camb. Phil. Soc. 9:8. Holds for Re_p = rho_f d w/mu
    below about 0.1 (at Re = 0.1 it is 3% below Schiller-Naumann).
    No porosity dependence (``eps`` is ignored); ``slip`` is interstitial.

    Parameters
    ----------
    eps : array_like [-]
    slip : array_like [m/s]
    d : array_like [m]
    rho_f : float [kg/m^3]
    mu : float [Pa s]

    Returns
    -------
    beta_p : ndarray [kg/s]
    """
    eps, slip, d, rho_f, mu = _args(eps, slip, d, rho_f, mu)
    return np.broadcast_to(3.0 * math.pi * mu * d, np.broadcast_shapes(
        eps.shape, slip.shape, d.shape)).copy()


def schiller_naumann(eps, slip, d, rho_f, mu):
    """Schiller-Naumann drag on an isolated sphere (no porosity dependence).

    ``F = (1/8) C_D rho_f pi d^2 w (u_f - v_p)`` with
    ``C_D = 24/Re (1 + 0.15 Re^0.687)`` (Re < 1000), 0.44 above, Re = rho_f d w/mu
    on the interstitial slip w (Schiller and Naumann 1933, Z. Ver. Dtsch. Ing.
    77:318; validation sec. 5.1). ``eps`` is ignored. Parameters and return as
    :func:`stokes`.
    """
    eps, slip, d, rho_f, mu = _args(eps, slip, d, rho_f, mu)
    re = rho_f * d * slip / mu
    beta = 0.125 * math.pi * rho_f * d**2 * _cd_w_schiller_naumann(re, slip, mu, rho_f, d)
    return np.broadcast_to(beta, np.broadcast_shapes(eps.shape, beta.shape)).copy()


def di_felice(eps, slip, d, rho_f, mu):
    """Di Felice (1994) drag with its voidage function ``eps^-chi``.

    Di Felice, Int. J. Multiphase Flow 20 (1994) 153, as coded in CFDEMcoupling
    ``DiFeliceDrag.C`` (validation sec. 5.5):

        Re_p = eps rho_f d w / mu            (superficial slip U = eps w)
        C_D  = (0.63 + 4.8 / sqrt(Re_p))^2   (Dallavalle 1948)
        chi  = 3.7 - 0.65 exp(-(1.5 - log10 Re_p)^2 / 2)
        F    = (1/8) C_D rho_f pi d^2 eps^(2 - chi) w (u_f - v_p)

    At eps = 1 this is Dallavalle's single-sphere law, 0.96 of Stokes as
    Re -> 0 (23.04/24). Fitted for dilute to moderately dense suspensions
    (eps >~ 0.4), Re_p from 1e-2 to 1e4; underestimates dense-bed drag at low Re
    (validation sec. 5.5). Parameters and return as :func:`stokes`.
    """
    eps, slip, d, rho_f, mu = _args(eps, slip, d, rho_f, mu)
    re = eps * rho_f * d * slip / mu
    # C_D w = (0.63 sqrt(w) + 4.8 sqrt(w / Re_p))^2, finite at w = 0
    cd_w = (0.63 * np.sqrt(slip) + 4.8 * np.sqrt(mu / (eps * rho_f * d))) ** 2
    with np.errstate(divide="ignore"):
        log_re = np.log10(np.maximum(re, 1e-300))
    chi = 3.7 - 0.65 * np.exp(-0.5 * (1.5 - log_re) ** 2)
    return 0.125 * math.pi * rho_f * d**2 * cd_w * eps ** (2.0 - chi)


def wen_yu(eps, slip, d, rho_f, mu):
    """Wen and Yu (1966) drag: Schiller-Naumann on the superficial Re times ``eps^-2.65``.

    Wen and Yu, Chem. Eng. Prog. Symp. Ser. 62 (1966) 100, in the form of
    Gidaspow (1994), *Multiphase Flow and Fluidization*, as coded in
    validation sec. 5.5:

        beta = (3/4) C_D eps phi rho_f w / d eps^-2.65,
        C_D = 24/(eps Re_i) (1 + 0.15 (eps Re_i)^0.687) (eps Re_i < 1000, else 0.44),
        Re_i = rho_f d w / mu,  beta_p = beta V_p / phi.

    At eps = 1 this is Schiller-Naumann. Meant for dilute flow (eps >= 0.8);
    the voidage function underestimates dense-bed drag at low Re.
    Parameters and return as :func:`stokes`.
    """
    eps, slip, d, rho_f, mu = _args(eps, slip, d, rho_f, mu)
    re_s = eps * rho_f * d * slip / mu
    # beta V_p/phi = (pi/8) C_D eps rho_f d^2 w eps^-2.65 ; C_D eps w finite at w = 0
    cd_eps_w = np.where(re_s < 1000.0,
                        24.0 * mu / (rho_f * d) * (1.0 + 0.15 * re_s**0.687),
                        0.44 * eps * slip)
    return 0.125 * math.pi * rho_f * d**2 * cd_eps_w * eps**-2.65


def _ergun(eps, slip, d, rho_f, mu):
    """Ergun (1952) branch of Gidaspow: ``beta = 150 phi^2 mu/(eps d^2) + 1.75 phi rho_f w/d``.

    Ergun, Chem. Eng. Prog. 48 (1952) 89, as coded in validation sec. 5.5;
    ``beta_p = beta V_p / phi``.
    """
    phi = 1.0 - eps
    vp = math.pi * d**3 / 6.0
    return (150.0 * phi * mu / (eps * d**2) + 1.75 * rho_f * slip / d) * vp


def gidaspow(eps, slip, d, rho_f, mu):
    """Gidaspow (1994): Ergun below eps = 0.8, Wen-Yu from eps = 0.8 on.

    Gidaspow, *Multiphase Flow and Fluidization*, Academic Press 1994
    (validation sec. 5.5). The switch is discontinuous: at eps = 0.8 the Ergun
    branch exceeds Wen-Yu by x1.13 (Re_i = 0.1), x1.04 (10), x1.62 (100) --
    a known source of spurious behaviour. Re_i and w interstitial; the Ergun
    pressure drop uses the superficial U = eps w. At eps = 1: Schiller-Naumann.
    Parameters and return as :func:`stokes`.
    """
    eps, slip, d, rho_f, mu = _args(eps, slip, d, rho_f, mu)
    dense = _ergun(eps, slip, d, rho_f, mu)
    dilute = wen_yu(eps, slip, d, rho_f, mu)
    return np.where(eps < 0.8, dense, dilute)


def beetstra(eps, slip, d, rho_f, mu):
    """Beetstra, van der Hoef and Kuipers (2007) lattice-Boltzmann closure.

    AIChE J. 53 (2007) 489, as coded in OpenFOAM ``dragModels::Beetstra``
    (validation sec. 5.5), with Re = rho_f d U/mu on the superficial slip
    U = eps w:

        F0 = 10 phi/eps^2 + eps^2 (1 + 1.5 sqrt(phi))
        F1 = 0.413 Re / (24 eps^2) (1/eps + 3 phi eps + 8.4 Re^-0.343)
             / (1 + 10^(3 phi) Re^(-(1 + 4 phi)/2))
        F_d = 3 pi mu d U (F0 + F1),   beta_p = 3 pi mu d eps (F0 + F1)

    Fitted to LB simulations for 0.1 <= phi <= 0.6 and Re up to 1000. At
    eps = 1 it is Stokes at low Re (F1 -> 0) and 6-15% below Schiller-Naumann
    at Re = 10-100. Parameters and return as :func:`stokes`.
    """
    eps, slip, d, rho_f, mu = _args(eps, slip, d, rho_f, mu)
    phi = 1.0 - eps
    re = eps * rho_f * d * slip / mu
    f0 = 10.0 * phi / eps**2 + eps**2 * (1.0 + 1.5 * np.sqrt(phi))
    # F1 with numerator and denominator multiplied by Re^a, a = (1 + 4 phi)/2: finite at Re = 0
    a = 0.5 * (1.0 + 4.0 * phi)
    num = (1.0 / eps + 3.0 * phi * eps) * re ** (1.0 + a) + 8.4 * re ** (0.657 + a)
    f1 = 0.413 / (24.0 * eps**2) * num / (re**a + 10.0 ** (3.0 * phi))
    return 3.0 * math.pi * mu * d * eps * (f0 + f1)


def koch_hill(eps, slip, d, rho_f, mu):
    """Koch and Hill (2001) closure from the LB simulations of Hill, Koch and Ladd.

    Hill, Koch and Ladd, J. Fluid Mech. 448 (2001) 213 and 243; as coded in
    CFDEMcoupling ``KochHillDrag.C`` (validation sec. 5.5), Re = rho_f d U/mu
    diameter-based on the superficial slip U = eps w (hence the 0.5):

        phi < 0.4:  F0 = (1 + 3 sqrt(phi/2) + (135/64) phi ln phi + 16.14 phi)
                         / (1 + 0.681 phi - 8.48 phi^2 + 8.16 phi^3)
        phi >= 0.4: F0 = 10 phi / eps^3
        F3 = 0.0673 + 0.212 phi + 0.0232 / eps^5
        F  = eps (F0 + 0.5 F3 Re),  beta_p = 3 pi mu d eps F  (= V_p 18 mu eps F / d^2)

    Meant for Re up to about 40 (moderate Re fits of Hill et al.). At eps = 1:
    Stokes at low Re, 1 + 0.045 Re above. Parameters and return as :func:`stokes`.
    """
    eps, slip, d, rho_f, mu = _args(eps, slip, d, rho_f, mu)
    phi = 1.0 - eps
    re = eps * rho_f * d * slip / mu
    with np.errstate(divide="ignore", invalid="ignore"):
        phi_ln_phi = np.where(phi > 0.0, phi * np.log(np.where(phi > 0.0, phi, 1.0)), 0.0)
    f0_dilute = ((1.0 + 3.0 * np.sqrt(0.5 * phi) + 135.0 / 64.0 * phi_ln_phi + 16.14 * phi)
                 / (1.0 + 0.681 * phi - 8.48 * phi**2 + 8.16 * phi**3))
    f0 = np.where(phi < 0.4, f0_dilute, 10.0 * phi / eps**3)
    f3 = 0.0673 + 0.212 * phi + 0.0232 / eps**5
    f = eps * (f0 + 0.5 * f3 * re)
    return 3.0 * math.pi * mu * d * eps * f


Closure = Callable[..., np.ndarray]

CLOSURES: dict[str, Closure] = {
    "stokes": stokes,
    "schiller_naumann": schiller_naumann,
    "di_felice": di_felice,
    "wen_yu": wen_yu,
    "gidaspow": gidaspow,
    "beetstra": beetstra,
    "koch_hill": koch_hill,
}
"""Closure name -> function ``(eps, slip, d, rho_f, mu) -> beta_p [kg/s]``."""


def get_closure(closure: str | Closure) -> Closure:
    """The closure function for a name in :data:`CLOSURES` (or a callable, returned as is).

    Raises
    ------
    ClosureError
        An unknown name; the message lists the valid ones.
    """
    if callable(closure):
        return closure
    try:
        return CLOSURES[closure]
    except (KeyError, TypeError):
        raise ClosureError(
            f"closure={closure!r} is not a drag closure; choose one of "
            f"{', '.join(CLOSURES)} or pass a function (eps, slip, d, rho_f, mu) -> beta_p"
        ) from None
