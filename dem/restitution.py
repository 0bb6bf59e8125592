"""Exact maps between the coefficient of restitution and the normal damping ratio.

Both contact laws damp the normal force with a dashpot ``c = 2 zeta sqrt(m* k)``,
``k`` the normal stiffness (linear law) or the tangent stiffness
``k(delta) = 2 E* sqrt(R* delta)`` (Hertz law, the Tsuji et al. 1992 form,
damping force proportional to delta^(1/4)). In both cases the restitution of a
head-on impact depends on ``zeta`` alone, not on the impact speed, and follows
from the dimensionless equation of the overlap x (time in units of the
contact oscillation, x'(0) = 1)::

    linear:  x'' = -x - 2 zeta x'
    Hertz:   x'' = -x^(3/2) - 2 zeta sqrt(3/2) x^(1/4) x'

The restitution is what a user measures (DESIGN.md): separation over approach
speed when the bodies separate geometrically. Without the clamp the contact
force may pull at the end and the bodies separate when x returns to 0. With
the clamp (no attractive force) the force vanishes first, the bodies then move
apart freely, so e is the speed at the instant the force reaches zero -- the
"force-zero" convention of Schwager and Poeschel, Granular Matter 10 (2008) 43,
which differs from the classical formula by 0.5% already at zeta = 0.05.

For the linear law without clamp the classical closed form is used,
e = exp(-pi zeta / sqrt(1 - zeta^2)); every other case is integrated
numerically (DOP853, rtol 1e-11) and inverted by Brent's method, once per
distinct value (cached).

Note: the often used Hertz formula beta = ln(e)/sqrt(ln(e)^2 + pi^2) with
F_d = 2 sqrt(5/6) beta sqrt(m* k(delta)) v_n (Tsuji, EDEM, LIGGGHTS) was
derived from the linear oscillator and does not give the requested e for the
Hertz law; :func:`hertz_textbook_restitution` reports what it really gives.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .errors import DemInputError

_SQRT15 = math.sqrt(1.5)


def _rhs(law: str, zeta: float):
    if law == "linear":

        def f(_t, y):
            return (y[1], -y[0] - 2.0 * zeta * y[1])

        return f

    def g(_t, y):
        x = max(y[0], 0.0)
        return (y[1], -(x**1.5) - 2.0 * zeta * _SQRT15 * x**0.25 * y[1])

    return g


def _force(law: str, zeta: float, x: float, v: float) -> float:
    x = max(x, 0.0)
    if law == "linear":
        return x + 2.0 * zeta * v
    return x**1.5 + 2.0 * zeta * _SQRT15 * x**0.25 * v


@lru_cache(maxsize=512)
def restitution_of(law: str, zeta: float, clamp: bool) -> float:
    """Restitution delivered by damping ratio ``zeta`` (see module docstring).

    Parameters
    ----------
    law : {"linear", "hertz"}
    zeta : float [-]
        Damping ratio, >= 0.
    clamp : bool
        True if the attractive part of the damping force is clamped to zero.

    Returns
    -------
    float [-]
        The coefficient of restitution in [0, 1].
    """
    if zeta <= 0.0:
        return 1.0
    if law == "linear" and not clamp:
        if zeta >= 1.0:
            return 0.0
        return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))

    def overlap_zero(_t, y):
        return y[0]

    overlap_zero.terminal = True
    overlap_zero.direction = -1

    def force_zero(_t, y):
        return _force(law, zeta, y[0], y[1])

    force_zero.terminal = True
    force_zero.direction = -1

    from scipy.integrate import solve_ivp  # imported here: it costs 0.4 s at start-up

    events = [overlap_zero, force_zero] if clamp else [overlap_zero]
    sol = solve_ivp(
        _rhs(law, zeta), (0.0, 200.0), (0.0, 1.0), method="DOP853",
        rtol=1e-11, atol=1e-13, events=events,
    )
    hits = [ev for ev in sol.y_events if len(ev)]
    if not hits:
        return 0.0  # overdamped: the bodies come to rest in contact
    t_first = min(float(t[0]) for t in sol.t_events if len(t))
    for t, y in zip(sol.t_events, sol.y_events, strict=True):
        if len(t) and float(t[0]) == t_first:
            return float(max(-y[0][1], 0.0))
    return 0.0  # pragma: no cover


@lru_cache(maxsize=512)
def damping_ratio(law: str, restitution: float, clamp: bool) -> float:
    """Damping ratio zeta that delivers ``restitution`` exactly.

    Parameters
    ----------
    law : {"linear", "hertz"}
    restitution : float [-]
        Target restitution in (0, 1].
    clamp : bool
        Whether the attractive damping force is clamped (see module docstring).

    Returns
    -------
    float [-]
        zeta >= 0 with ``restitution_of(law, zeta, clamp) == restitution`` to 1e-10.
    """
    if law not in ("linear", "hertz"):
        raise DemInputError(f"law={law!r} must be 'linear' or 'hertz'")
    e = float(restitution)
    if not 0.0 < e <= 1.0:
        raise DemInputError(f"restitution={e!r} is outside (0, 1]")
    if e == 1.0:
        return 0.0
    if law == "linear" and not clamp:
        ln_e = math.log(e)
        return -ln_e / math.sqrt(math.pi**2 + ln_e**2)
    from scipy.optimize import brentq

    hi = 0.5
    while restitution_of(law, hi, clamp) > e:
        hi *= 2.0
        if hi > 1e3:
            raise DemInputError(
                f"restitution={e!r} cannot be reached by the {law} law with clamp={clamp}"
            )
    return brentq(lambda z: restitution_of(law, z, clamp) - e, 0.0, hi, xtol=1e-13, rtol=1e-13)


def contact_time_factor(law: str, zeta: float, clamp: bool) -> float:
    """Dimensionless contact duration (in the units of the module docstring).

    Multiply by ``sqrt(m*/k)`` (linear) or by ``delta0 / v`` with
    ``delta0 = (m* v^2 / K)^(2/5)``, ``K = 4/3 E* sqrt(R*)`` (Hertz).
    """

    def overlap_zero(_t, y):
        return y[0]

    overlap_zero.terminal = True
    overlap_zero.direction = -1

    def force_zero(_t, y):
        return _force(law, zeta, y[0], y[1])

    force_zero.terminal = True
    force_zero.direction = -1
    from scipy.integrate import solve_ivp

    sol = solve_ivp(
        _rhs(law, zeta), (0.0, 200.0), (0.0, 1.0), method="DOP853",
        rtol=1e-11, atol=1e-13, events=[overlap_zero, force_zero] if clamp else [overlap_zero],
    )
    times = [float(t[0]) for t in sol.t_events if len(t)]
    return min(times) if times else math.inf


def hertz_textbook_restitution(restitution: float, clamp: bool = True) -> float:
    """Restitution really given by the linear-oscillator formula applied to Hertz.

    The formula ``beta = ln e / sqrt(ln^2 e + pi^2)``,
    ``F_d = -2 sqrt(5/6) beta sqrt(m* k(delta)) v_n`` corresponds to
    ``zeta = -sqrt(5/6) beta`` in this module's convention.
    """
    ln_e = math.log(restitution)
    beta = ln_e / math.sqrt(ln_e**2 + math.pi**2)
    return restitution_of("hertz", -math.sqrt(5.0 / 6.0) * beta, clamp)


def restitution_table(law: str, clamp: bool, n: int = 9) -> np.ndarray:
    """Rows ``(e, zeta)`` for ``n`` restitutions in (0, 1], for documentation."""
    es = np.linspace(0.1, 1.0, n)
    return np.array([(e, damping_ratio(law, float(e), clamp)) for e in es])
