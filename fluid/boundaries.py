"""Boundary conditions of :class:`fluid.LBMSolver` and the links that apply them.

All walls sit **halfway** between a fluid cell centre and the solid / outside
cell centre. They act through *links*: for every population ``i`` that a fluid
cell ``x`` would pull from a solid or outside cell, a ghost value is written
into that slot before the fused stream-collide kernel runs (see
:mod:`fluid._kernels`). No ghost layer is allocated.

Schemes (lattice units, ``ibar`` the direction opposite to ``i``):

- :class:`NoSlipWall` and the ``solid`` mask: halfway bounce-back
  ``f_i(x, t+1) = f*_ibar(x, t)`` (Ladd, J. Fluid Mech. 271 (1994) 285; Krueger
  et al. 2017, eq. 5.26). Second order; with TRT and ``Lambda = 3/16`` a
  lattice-aligned wall is exactly halfway (Ginzburg & Adler 1994).
- :class:`MovingWall`: ``f_i = f*_ibar + 6 w_i rho0 c_i.u_w`` (Ladd 1994; Krueger
  eq. 5.27) with ``rho0 = 1`` (the wall density is the reference density).
- :class:`VelocityInlet`: the same moving-wall rule with the prescribed velocity
  at the link's midpoint (velocity bounce-back; stable for any tau, imposes the
  velocity at the halfway face to second order).
- :class:`PressureOutlet`: anti-bounce-back (Krueger eq. 5.53, after Ginzburg et
  al. 2008) ``f_i = -f*_ibar + 2 w_i rho_w (1 + 9/2 (c_i.u_b)^2 - 3/2 u_b^2)`` with
  ``rho_w = 1 + p/(c_s^2 rho0 dx^2/dt^2)`` and ``u_b = u(x) + (u(x) - u(x - n))/2``.
  Usable on any face (as a pressure inlet too). Chosen over non-equilibrium
  extrapolation because it needs no ghost layer and stays stable in the
  Schaefer-Turek case on coarse grids.
- :class:`FreeSlipWall`: specular reflection ``f_i(x) = f*_m(x - c_i^t)`` with ``m``
  the mirror of ``i`` and ``c_i^t`` its tangential part (Succi 2001, ch. 6);
  falls back to bounce-back where the tangential neighbour is solid or outside.

A population that crosses two faces at once (corner links) is handled by the
face whose condition comes first in: no-slip, moving wall, velocity inlet,
pressure, free slip (a free-slip wall lets the inlet or outlet own the corner, so
the inlet flux is exact; a no-slip wall owns it, so the corner is at rest).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ._kernels import KIND_COPY, KIND_PRESSURE, KIND_VELOCITY
from .errors import BoundaryConflictError, FluidInputError
from .stencils import CS2, Stencil
from .units import Units

FACE_NAMES = ("x-", "x+", "y-", "y+", "z-", "z+")


@dataclass(frozen=True)
class NoSlipWall:
    """A resting wall: halfway bounce-back (the default on non-periodic faces)."""

    priority = 0


@dataclass(frozen=True)
class MovingWall:
    """A wall moving tangentially with ``velocity`` (d,) [m/s] (halfway, Ladd 1994)."""

    velocity: Sequence[float]
    priority = 1


@dataclass(frozen=True)
class FreeSlipWall:
    """A wall with zero tangential stress (specular reflection)."""

    priority = 4


@dataclass(frozen=True)
class VelocityInlet:
    """Prescribed velocity on a face.

    Parameters
    ----------
    velocity : (d,) [m/s] or callable
        A constant vector, or ``velocity(points) -> (n, d)`` evaluated at the link
        midpoints ``points`` (n, d) [m] on the face (e.g. a parabolic profile).
    ramp_time : float [s]
        The velocity is multiplied by ``sin^2(pi t / (2 ramp_time))`` for
        ``t < ramp_time``: a smooth start excites far weaker sound waves than an
        impulsive one (the velocity inlet and pressure outlet both reflect sound, and
        at tau near 0.5 sound decays slowly). 0 starts impulsively.
    """

    velocity: Sequence[float] | Callable[[np.ndarray], np.ndarray]
    ramp_time: float = 0.0
    priority = 2

    def ramp(self, t: float) -> float:
        """Ramp factor in [0, 1] at time ``t`` [s]."""
        if self.ramp_time <= 0.0 or t >= self.ramp_time:
            return 1.0
        return math.sin(0.5 * math.pi * max(t, 0.0) / self.ramp_time) ** 2


@dataclass(frozen=True)
class PressureOutlet:
    """Prescribed gauge pressure ``pressure`` [Pa] on a face (anti-bounce-back)."""

    pressure: float = 0.0
    priority = 3


BOUNDARY_TYPES = (NoSlipWall, MovingWall, FreeSlipWall, VelocityInlet, PressureOutlet)


def face_index(name: str, dim: int) -> int:
    """Index ``2 axis + (0 for '-', 1 for '+')`` of a face name such as ``"x-"``."""
    names = FACE_NAMES[: 2 * dim]
    if name not in names:
        raise FluidInputError(f"boundary face {name!r} is not one of {', '.join(names)}")
    return names.index(name)


def resolve_faces(boundaries, periodic, dim: int) -> tuple[tuple[bool, ...], dict[int, object]]:
    """Check and complete the boundary specification.

    Parameters
    ----------
    boundaries : mapping face -> condition, or sequence of (face, condition), or None
    periodic : sequence of d bool, or None
        None: fully periodic when no boundaries are given; with boundaries, every
        axis must then have face conditions (an error otherwise, so a forgotten
        wall is not silently periodic).

    Returns
    -------
    periodic : tuple of d bool
    faces : dict face index -> condition, for every non-periodic face (unset faces
        get :class:`NoSlipWall`).
    """
    items = []
    if boundaries is not None:
        items = list(boundaries.items()) if isinstance(boundaries, Mapping) else list(boundaries)
    faces: dict[int, object] = {}
    for entry in items:
        try:
            name, bc = entry
        except (TypeError, ValueError):
            raise FluidInputError(
                f"boundaries entry {entry!r} must be a (face, condition) pair") from None
        f = face_index(name, dim)
        if not isinstance(bc, BOUNDARY_TYPES):
            raise FluidInputError(
                f"boundary condition for face {name!r} is {bc!r}; use one of "
                + ", ".join(t.__name__ for t in BOUNDARY_TYPES))
        if f in faces:
            raise BoundaryConflictError(
                f"face {name!r} has two conditions ({faces[f]!r} and {bc!r}); give one")
        faces[f] = bc
    if periodic is None:
        periodic = tuple(not (2 * a in faces or 2 * a + 1 in faces) for a in range(dim))
        if faces and any(periodic):
            open_axes = [a for a in range(dim) if periodic[a]]
            raise FluidInputError(
                f"boundaries are given but axes {open_axes} have no face condition and "
                "periodic=None; say what they are: pass periodic=(...) explicitly (True for "
                "periodic, False for no-slip walls) or give conditions for their faces")
    else:
        periodic = tuple(bool(p) for p in periodic)
        if len(periodic) != dim:
            raise FluidInputError(f"periodic={periodic!r} must have {dim} entries, one per axis")
    for f, bc in faces.items():
        if periodic[f // 2]:
            raise BoundaryConflictError(
                f"face {FACE_NAMES[f]!r} is periodic (periodic[{f // 2}] is True) and also has "
                f"{type(bc).__name__}; set periodic[{f // 2}]=False or drop the condition")
    for a in range(dim):
        if not periodic[a]:
            for f in (2 * a, 2 * a + 1):
                faces.setdefault(f, NoSlipWall())
    return periodic, faces


def build_links(stencil: Stencil, shape: tuple[int, ...], solid: np.ndarray,
                periodic: tuple[bool, ...], faces: dict[int, object], units: Units,
                mach_limit: float):
    """Build the link arrays of :mod:`fluid._kernels` for a solid mask and face conditions.

    Parameters
    ----------
    stencil : Stencil
    shape : tuple of d int
    solid : bool array of ``shape``
    periodic : tuple of d bool
    faces : dict face index -> condition (from :func:`resolve_faces`)
    units : Units
    mach_limit : float
        Largest lattice Mach number allowed at a velocity inlet.

    Returns
    -------
    tuple of arrays ``(dirs, slots, src_dirs, src_cells, kinds, neighbours, groups, aux)``
    """
    d = stencil.d
    c = stencil.c
    shp = np.array(shape)
    fluid_flat = np.flatnonzero(~solid.reshape(-1))
    x = np.stack(np.unravel_index(fluid_flat, shape), axis=1)  # (nf, d)
    solid_flat = solid.reshape(-1)
    nonper = np.array([not p for p in periodic])
    parts = {k: [] for k in ("dirs", "slots", "sdirs", "scells", "kinds", "nbs", "groups",
                             "aux")}

    def add(sel, i, slots, sdir, scell, kind, nb, group, aux):
        n = int(np.count_nonzero(sel)) if sel.dtype == bool else len(sel)
        if n == 0:
            return
        parts["dirs"].append(np.full(n, i, np.int64))
        parts["slots"].append(slots.astype(np.int64))
        parts["sdirs"].append(np.broadcast_to(np.asarray(sdir, np.int64), (n,)).copy())
        parts["scells"].append(scell.astype(np.int64))
        parts["kinds"].append(np.full(n, kind, np.int64))
        parts["nbs"].append(nb.astype(np.int64))
        parts["groups"].append(np.broadcast_to(np.asarray(group, np.int64), (n,)).copy())
        parts["aux"].append(aux)

    def flat(p):
        return np.ravel_multi_index(tuple((p % shp).T), shape)

    def inside(p):
        ok = np.ones(len(p), bool)
        for a in range(d):
            if not periodic[a]:
                ok &= (p[:, a] >= 0) & (p[:, a] < shape[a])
        return ok

    here = fluid_flat
    inlet_speed: dict[int, float] = {}
    for i in range(1, stencil.q):
        ci = c[i]
        src = x - ci
        out_lo = (src < 0) & nonper
        out_hi = (src >= shp) & nonper
        crossed = out_lo | out_hi  # (nf, d)
        any_cross = crossed.any(axis=1)
        slots = flat(src)
        # solid-mask links (source inside the domain, solid)
        sel = ~any_cross & solid_flat[slots]
        if sel.any():
            add(sel, i, slots[sel], stencil.opposite[i], here[sel], KIND_COPY, here[sel], 0,
                np.zeros((int(sel.sum()), 3)))
        if not any_cross.any():
            continue
        # face links: pick the crossed face with the best priority
        best = np.full(len(x), -1)
        best_pri = np.full(len(x), 99)
        for f, bc in faces.items():
            a, side = divmod(f, 2)
            hit = out_hi[:, a] if side else out_lo[:, a]
            better = hit & (bc.priority < best_pri)
            best[better] = f
            best_pri[better] = bc.priority
        for f, bc in faces.items():
            sel = best == f
            if not sel.any():
                continue
            n = int(sel.sum())
            a, side = divmod(f, 2)
            cells = here[sel]
            xs = x[sel]
            group = 1 + f
            if isinstance(bc, NoSlipWall):
                add(sel, i, slots[sel], stencil.opposite[i], cells, KIND_COPY, cells, group,
                    np.zeros((n, 3)))
            elif isinstance(bc, MovingWall):
                uw = np.zeros((n, 3))
                uw[:, :d] = units.velocity_to_lattice(bc.velocity)
                add(sel, i, slots[sel], stencil.opposite[i], cells, KIND_VELOCITY, cells, group, uw)
            elif isinstance(bc, VelocityInlet):
                mid = (xs + 0.5 - 0.5 * ci) * units.dx
                if callable(bc.velocity):
                    u_si = np.asarray(bc.velocity(mid), dtype=np.float64).reshape(n, d)
                else:
                    u_si = np.broadcast_to(np.asarray(bc.velocity, np.float64), (n, d))
                speed = float(np.max(np.linalg.norm(u_si, axis=1)))
                if not math.isfinite(speed):
                    raise FluidInputError(
                        f"VelocityInlet on face {FACE_NAMES[f]!r} gives a non-finite velocity")
                inlet_speed[f] = max(inlet_speed.get(f, 0.0), speed)
                uw = np.zeros((n, 3))
                uw[:, :d] = units.velocity_to_lattice(u_si)
                add(sel, i, slots[sel], stencil.opposite[i], cells, KIND_VELOCITY, cells, group, uw)
            elif isinstance(bc, PressureOutlet):
                inward = np.zeros(d, np.int64)
                inward[a] = -1 if side else 1
                nbp = xs + inward
                ok = inside(nbp)
                nb = np.where(ok, flat(nbp), cells)
                nb = np.where(solid_flat[nb], cells, nb)
                aux = np.zeros((n, 3))
                aux[:, 0] = units.pressure_to_lattice_density(bc.pressure)
                add(sel, i, slots[sel], stencil.opposite[i], cells, KIND_PRESSURE, nb, group, aux)
            elif isinstance(bc, FreeSlipWall):
                mirror = stencil.mirror(a)[i]
                sp = xs - ci
                sp[:, a] = xs[:, a]
                ok = inside(sp)
                sflat = flat(sp)
                ok &= ~solid_flat[sflat]
                sdir = np.where(ok, mirror, stencil.opposite[i])
                scell = np.where(ok, sflat, cells)
                add(sel, i, slots[sel], sdir, scell, KIND_COPY, cells, group, np.zeros((n, 3)))
    for f, speed in inlet_speed.items():
        units.check_mach(speed, f"speed of the VelocityInlet on face {FACE_NAMES[f]!r}",
                         limit=mach_limit)
    if parts["dirs"]:
        out = [np.ascontiguousarray(np.concatenate(parts[k]))
               for k in ("dirs", "slots", "sdirs", "scells", "kinds", "nbs", "groups")]
        aux = np.ascontiguousarray(np.concatenate(parts["aux"]))
    else:
        out = [np.zeros(0, np.int64) for _ in range(7)]
        aux = np.zeros((0, 3))
    # every (direction, slot) pair must be written by one link only
    key = out[0] * solid.size + out[1]
    if np.unique(key).size != key.size:  # pragma: no cover - guarded by construction
        raise FluidInputError("internal error: two boundary links write the same slot")
    return (*out, aux)


def check_pressure(pressure: float, units: Units) -> None:
    """Refuse a gauge pressure whose lattice density ``1 + p/(c_s^2 ...)`` is not positive."""
    rho = units.pressure_to_lattice_density(pressure)
    if not rho > 0.0:
        raise FluidInputError(
            f"pressure={pressure!r} Pa gives lattice density {float(rho):.3g} <= 0; the gauge "
            f"pressure must be > {-CS2 * units.pressure_scale:.6g} Pa")
