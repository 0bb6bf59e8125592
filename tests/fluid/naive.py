"""Slow, obvious reference implementations for the fluid kernel tests (numpy only)."""

from __future__ import annotations

import numpy as np


def equilibrium(st, rho, u):
    """f_i^eq = w_i rho (1 + 3 c.u + 4.5 (c.u)^2 - 1.5 u.u); u of shape (d, *shape)."""
    usq = (u**2).sum(axis=0)
    out = []
    for i in range(st.q):
        cu = np.tensordot(st.c[i].astype(float), u, axes=1)
        out.append(st.w[i] * rho * (1 + 3 * cu + 4.5 * cu**2 - 1.5 * usq))
    return np.array(out)


def step_periodic(st, f, omega_p, omega_m, force):
    """One pull-stream + TRT + Guo step on a periodic grid, written from the equations.

    f : (q, *shape) post-collision populations; force : (d, *shape) lattice force density.
    Returns (new post-collision populations, rho, u).
    """
    d = st.d
    pre = np.array([np.roll(f[i], shift=tuple(st.c[i]), axis=tuple(range(d)))
                    for i in range(st.q)])
    rho = pre.sum(axis=0)
    j = np.tensordot(st.c.T.astype(float), pre, axes=1)
    u = (j + 0.5 * force) / rho
    feq = equilibrium(st, rho, u)
    uF = (u * force).sum(axis=0)
    src = []
    for i in range(st.q):
        cu = np.tensordot(st.c[i].astype(float), u, axes=1)
        cF = np.tensordot(st.c[i].astype(float), force, axes=1)
        src.append(st.w[i] * (3 * (cF - uF) + 9 * cu * cF))
    src = np.array(src)
    opp = st.opposite
    fp, fm = 0.5 * (pre + pre[opp]), 0.5 * (pre - pre[opp])
    ep, em = 0.5 * (feq + feq[opp]), 0.5 * (feq - feq[opp])
    sp, sm = 0.5 * (src + src[opp]), 0.5 * (src - src[opp])
    post = (pre - omega_p * (fp - ep) - omega_m * (fm - em)
            + (1 - omega_p / 2) * sp + (1 - omega_m / 2) * sm)
    return post, rho, u
