"""Single-impact experiments used by the verification suite.

One or two spheres, the normal along z, tangential motion along x, spins
about y. The sphere (or lower sphere) is placed so that it touches after a
few steps; the run stops after geometric separation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import beta

from .material import Material
from .particles import Particles
from .solver import DemSolver
from .walls import PlaneWall


@dataclass
class ImpactResult:
    """Measured quantities of one impact.

    contact_time : float [s]
        Geometric contact duration (overlap > 0), zero crossings interpolated.
    force_time : float [s]
        Duration of a non-zero normal force (steps with force, times dt).
    max_overlap, max_force : float [m], [N]
        Peaks of the overlap and of the normal force.
    min_normal_force : float [N]
        Most attractive normal force seen (negative means pulling).
    v_in, v_out : (2, 3) float64 [m/s]
        Velocities of the bodies before and after (row 1 zero for a wall).
    w_in, w_out : (2, 3) float64 [rad/s]
    normal_impulse, tangential_impulse : float [N s]
        On body 0, along +z and +x.
    dt : float [s]
    """

    contact_time: float
    force_time: float
    max_overlap: float
    max_force: float
    min_normal_force: float
    v_in: np.ndarray
    v_out: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    normal_impulse: float
    tangential_impulse: float
    dt: float
    radii: tuple
    masses: tuple


def impact(model, mat1: Material, r1: float, v1, w1=(0.0, 0.0, 0.0), mat2: Material | None = None,
           r2: float | None = None, v2=(0.0, 0.0, 0.0), w2=(0.0, 0.0, 0.0),
           steps_per_contact: int = 1000, contact_time_estimate: float | None = None,
           max_steps: int = 200000) -> ImpactResult:
    """Run one impact: sphere on a rigid plane (``r2`` None) or two spheres.

    Parameters
    ----------
    model : contact law
    mat1, r1, v1, w1 : body 0 material, radius [m], velocity [m/s], spin [rad/s]
    mat2 : Material
        Plane material (wall case) or sphere 1 material.
    r2, v2, w2 : sphere 1 radius, velocity and spin (two-sphere case)
    steps_per_contact : int
        dt = contact_time_estimate / steps_per_contact.
    contact_time_estimate : float [s]
        Expected duration; default from the Hertz formula (LIGGGHTS' 2.87
        prefactor) at the normal approach speed.
    """
    v1 = np.asarray(v1, float)
    v2 = np.asarray(v2, float)
    wall = r2 is None
    mat2 = mat2 or mat1
    vn = (v1[2] - v2[2]) if not wall else -v1[2]
    if vn <= 0:
        raise ValueError("bodies must approach: the normal approach speed is not positive")
    if contact_time_estimate is None:
        m1 = 4.0 / 3.0 * math.pi * r1**3 * mat1.density
        if wall:
            m_eff, r_eff = m1, r1
            e_star = 1.0 / ((1 - mat1.poisson_ratio**2) / mat1.youngs_modulus
                            + (1 - mat2.poisson_ratio**2) / mat2.youngs_modulus)
        else:
            m2 = 4.0 / 3.0 * math.pi * r2**3 * mat2.density
            m_eff, r_eff = m1 * m2 / (m1 + m2), r1 * r2 / (r1 + r2)
            e_star = 1.0 / ((1 - mat1.poisson_ratio**2) / mat1.youngs_modulus
                            + (1 - mat2.poisson_ratio**2) / mat2.youngs_modulus)
        contact_time_estimate = 2.87 * (m_eff**2 / (r_eff * e_star**2 * vn)) ** 0.2
    dt = contact_time_estimate / steps_per_contact
    gap = 3.0 * vn * dt
    if wall:
        particles = Particles([[0.0, 0.0, r1 + gap]], r1, mat1, velocities=[v1],
                              angular_velocities=[w1])
        walls = [PlaneWall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), mat2)]
    else:
        pa = Particles([[0.0, 0.0, 0.0]], r1, mat1, velocities=[v1], angular_velocities=[w1])
        pb = Particles([[0.0, 0.0, r1 + r2 + gap]], r2, mat2, velocities=[v2],
                       angular_velocities=[w2])
        particles = Particles.concatenate([pa, pb])
        walls = []
    solver = DemSolver(particles, model, walls=walls, skin=0.5 * min(r1, r2 or r1),
                       allow_unstable=True)
    p = solver.arrays
    v_in = np.zeros((2, 3))
    w_in = np.zeros((2, 3))
    n_b = 1 if wall else 2
    v_in[:n_b] = p.v
    w_in[:n_b] = p.w

    def overlap() -> float:
        if wall:
            return r1 - p.x[0, 2]
        return r1 + r2 - float(np.linalg.norm(p.x[1] - p.x[0]))

    def normal_force() -> float:
        if wall:
            return float(p.f[0, 2])
        d = p.x[0] - p.x[1]
        return float(p.f[0] @ d / np.linalg.norm(d))

    prev = overlap()
    t_start = t_end = None
    max_ov = 0.0
    max_f = 0.0
    min_f = 0.0
    force_steps = 0
    j_n = 0.0
    j_t = 0.0
    touched = False
    for _ in range(max_steps):
        f_before = p.f[0].copy()
        solver.step(dt)
        # impulse of this step by the trapezoidal rule of velocity Verlet
        j_n += 0.5 * dt * (f_before[2] + p.f[0, 2])
        j_t += 0.5 * dt * (f_before[0] + p.f[0, 0])
        ov = overlap()
        fn = normal_force()
        if ov > 0 and prev <= 0 and t_start is None:
            t_start = solver.time - dt * ov / (ov - prev)
            touched = True
        if touched:
            max_ov = max(max_ov, ov)
            max_f = max(max_f, fn)
            min_f = min(min_f, fn)
            if fn != 0.0:
                force_steps += 1
        if touched and ov <= 0 < prev:
            t_end = solver.time - dt * ov / (ov - prev)
            break
        prev = ov
    if t_end is None:
        raise RuntimeError(f"impact did not end within {max_steps} steps (dt={dt:g} s)")
    v_out = np.zeros((2, 3))
    w_out = np.zeros((2, 3))
    v_out[:n_b] = p.v
    w_out[:n_b] = p.w
    return ImpactResult(
        contact_time=t_end - t_start, force_time=force_steps * dt, max_overlap=max_ov,
        max_force=max_f, min_normal_force=min_f, v_in=v_in, v_out=v_out, w_in=w_in,
        w_out=w_out, normal_impulse=j_n, tangential_impulse=j_t, dt=dt,
        radii=(r1, r2), masses=tuple(float(m) for m in p.mass),
    )


def hertz_theory(e_star: float, r_eff: float, m_eff: float, v: float) -> dict[str, float]:
    """Hertz elastic impact (Johnson 1985 sec. 11.4; validation.md sec. 1.1).

    Returns delta_max [m], f_max [N], t_c [s] for approach speed ``v`` [m/s].
    """
    d_max = (15.0 * m_eff * v * v / (16.0 * e_star * math.sqrt(r_eff))) ** 0.4
    f_max = 4.0 / 3.0 * e_star * math.sqrt(r_eff) * d_max**1.5
    # t_c = 2 int_0^dmax d(delta) / sqrt(v^2 (1 - (delta/dmax)^2.5)) = 0.8 B(0.4, 0.5) dmax / v
    return {"delta_max": d_max, "f_max": f_max, "t_c": 0.8 * beta(0.4, 0.5) * d_max / v}
