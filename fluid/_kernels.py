"""Small Numba kernels of :mod:`fluid`: boundary links, status checks, forces.

The fused stream-collide kernels are generated into :mod:`fluid._stream_collide`.
Kernels never raise: they return status codes that :class:`fluid.LBMSolver`
turns into exceptions.

Link arrays (built by :mod:`fluid.boundaries`), a tuple
``(dirs, slots, src_dirs, src_cells, kinds, neighbours, groups, aux)``, one entry per
population that crosses a wall:

- ``dirs[l]`` : direction ``i`` of the population arriving at the fluid cell;
- ``slots[l]`` : flat cell index whose slot ``f[i, slot]`` the pull-stream reads
  for it (the wrapped upstream cell; it is solid or outside the domain, so its
  own value is never needed): the link writes its ghost value there;
- ``src_dirs[l]``, ``src_cells[l]`` : the post-collision population the ghost
  value is made of (``opposite(i)`` at the fluid cell for bounce-back);
- ``kinds[l]`` : ``KIND_COPY`` (bounce-back, free slip), ``KIND_VELOCITY`` (moving
  wall / velocity inlet, ``aux[l, :d]`` the lattice wall velocity),
  ``KIND_PRESSURE`` (anti-bounce-back, ``aux[l, 0]`` the lattice wall density);
- ``neighbours[l]`` : inward neighbour of the fluid cell, for the velocity
  extrapolation of ``KIND_PRESSURE``;
- ``groups[l]`` : 0 for the solid mask, ``1 + face`` for domain faces, used to
  sum forces per boundary.
"""

from __future__ import annotations

import numba
import numpy as np

from ._config import HOT, JIT

KIND_COPY = 0
KIND_VELOCITY = 1
KIND_PRESSURE = 2

STATUS_OK = 0
STATUS_NAN = 1
STATUS_MACH = 2


@numba.njit(**HOT)
def _cell_velocity(f, cell, c, out):  # pragma: no cover - compiled
    q, d = c.shape
    rho = 0.0
    for a in range(d):
        out[a] = 0.0
    for i in range(q):
        v = f[i, cell]
        rho += v
        for a in range(d):
            out[a] += c[i, a] * v
    for a in range(d):
        out[a] /= rho


@numba.njit(**HOT)
def link_values(f, links, buf, c, w):  # pragma: no cover - compiled
    """Ghost value of every link into ``buf`` (n_links,), from populations ``f`` (q, n_cells).

    - copy (halfway bounce-back, Ladd 1994; free slip, specular reflection):
      ``f_i = f*_j(y)``;
    - velocity (moving-wall bounce-back, Ladd 1994; Krueger et al. 2017, eq. 5.27):
      ``f_i = f*_ibar(x) + 6 w_i rho0 c_i.u_w`` with ``rho0 = 1``;
    - pressure (anti-bounce-back, Krueger et al. 2017, eq. 5.53):
      ``f_i = -f*_ibar(x) + 2 w_i rho_w (1 + 9/2 (c_i.u_b)^2 - 3/2 u_b^2)``,
      ``u_b = u(x) + (u(x) - u(x - n))/2`` extrapolated to the wall.
    """
    dirs, slots, src_dirs, src_cells, kinds, neighbours, groups, aux = links
    d = c.shape[1]
    ux = np.zeros(3)
    un = np.zeros(3)
    for m in range(dirs.size):
        i = dirs[m]
        v = f[src_dirs[m], src_cells[m]]
        k = kinds[m]
        if k == KIND_COPY:
            buf[m] = v
        elif k == KIND_VELOCITY:
            cu = 0.0
            for a in range(d):
                cu += c[i, a] * aux[m, a]
            buf[m] = v + 6.0 * w[i] * cu
        else:
            _cell_velocity(f, src_cells[m], c, ux)
            _cell_velocity(f, neighbours[m], c, un)
            cu = 0.0
            usq = 0.0
            for a in range(d):
                ub = 1.5 * ux[a] - 0.5 * un[a]
                cu += c[i, a] * ub
                usq += ub * ub
            buf[m] = -v + 2.0 * w[i] * aux[m, 0] * (1.0 + 4.5 * cu * cu - 1.5 * usq)


@numba.njit(**HOT)
def apply_links(f, links, buf, c, w):  # pragma: no cover - compiled
    """Compute all ghost values first, then write them (a ghost slot may also be read)."""
    link_values(f, links, buf, c, w)
    dirs = links[0]
    slots = links[1]
    for m in range(dirs.size):
        f[dirs[m], slots[m]] = buf[m]


@numba.njit(**HOT)
def reset_solid(f, solid_cells, w):  # pragma: no cover - compiled
    """Set the populations (q, n_cells) of the cells ``solid_cells`` to rest, ``f_i = w_i``."""
    q = f.shape[0]
    for m in range(solid_cells.size):
        n = solid_cells[m]
        for i in range(q):
            f[i, n] = w[i]


@numba.njit(**JIT)
def link_force(f, links, buf, c, w, group, out):  # pragma: no cover - compiled
    """Momentum-exchange force on the links of ``group`` into ``out`` (d,) [lattice units].

    Per link: ``c_j f*_j - c_i f_i`` (momentum carried into the wall minus momentum
    carried back; Ladd, J. Fluid Mech. 271 (1994) 285, eq. 3.9), summed in link
    order (deterministic).
    """
    link_values(f, links, buf, c, w)
    dirs, slots, src_dirs, src_cells, kinds, neighbours, groups, aux = links
    d = c.shape[1]
    for a in range(d):
        out[a] = 0.0
    for m in range(dirs.size):
        if groups[m] != group:
            continue
        i = dirs[m]
        j = src_dirs[m]
        v = f[j, src_cells[m]]
        for a in range(d):
            out[a] += c[j, a] * v - c[i, a] * buf[m]


@numba.njit(**HOT)
def check_fields(rho, u, solid, u2_limit):  # pragma: no cover - compiled
    """First fluid cell (flat index) with NaN/inf or ``|u|^2 > u2_limit``.

    Parameters: ``rho`` (n,), ``u`` (d, n), ``solid`` (n,) bool. Returns
    ``(status, cell, max_u2)``; status ``STATUS_OK``, ``STATUS_NAN`` or ``STATUS_MACH``.
    """
    d = u.shape[0]
    max_u2 = 0.0
    for n in range(rho.size):
        if solid[n]:
            continue
        u2 = 0.0
        for a in range(d):
            u2 += u[a, n] * u[a, n]
        if not (u2 <= u2_limit and rho[n] > 0.0 and rho[n] < np.inf):
            if u2 != u2 or rho[n] != rho[n] or not rho[n] > 0.0 or u2 == np.inf:
                return STATUS_NAN, n, u2
            return STATUS_MACH, n, u2
        if u2 > max_u2:
            max_u2 = u2
    return STATUS_OK, -1, max_u2
