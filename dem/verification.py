"""DEM verification cases against theory and published benchmarks.

Each entry of :data:`CASES` runs one case and returns a list of records
``{case, metric, value, reference, rel_error, tolerance, passed,
wall_time_s, params}``; ``rel_error`` is relative to ``|reference|``, or
absolute where the reference is zero (the metric name then ends in
``(abs)``). Used by the tests and by ``grainlab verify dem``.

Sources: Chung and Ooi, Granular Matter 13 (2011) 643 (tests 1-8, inputs and
analytic values in ``shared/reference/validation.md`` sec. 1); Hertz theory
(Johnson, Contact Mechanics, 1985, sec. 11.4); rigid-body oblique impact in
gross sliding (Maw, Barber and Fawcett, Wear 38 (1976) 101); linear
spring-dashpot restitution (Schwager and Poeschel, Granular Matter 10 (2008)
43); rolling resistance (Ai et al., Powder Technol. 206 (2011) 269).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ._impact import hertz_theory, impact
from .contact_models import HertzMindlin, LinearSpringDashpot
from .material import Material, mix
from .particles import Particles
from .restitution import contact_time_factor, damping_ratio
from .solver import DemSolver
from .walls import Domain, PlaneWall

RIGID = math.inf


def _record(case, metric, value, reference, tolerance, t0, scale=None, **params) -> dict:
    """A verification record; the error is relative to ``scale`` (default |reference|)."""
    value = float(value)
    reference = float(reference)
    if scale is not None:
        err = abs(value - reference) / abs(scale)
        metric = f"{metric} (rel. to {scale:g})"
    elif reference == 0.0:
        err = abs(value)
        metric = f"{metric} (abs)"
    else:
        err = abs(value - reference) / abs(reference)
    return {
        "case": case, "metric": metric, "value": value, "reference": reference,
        "rel_error": err, "tolerance": float(tolerance), "passed": bool(err <= tolerance),
        "wall_time_s": time.perf_counter() - t0, "params": params,
    }


def _wall(mat: Material) -> Material:
    """A rigid plane with the sphere's restitution and friction (so pair values are exact)."""
    return Material(mat.density, RIGID, 0.25, mat.restitution, mat.friction,
                    mat.rolling_friction, name="rigid wall")


def _mass(mat: Material, r: float) -> float:
    return 4.0 / 3.0 * math.pi * r**3 * mat.density


# --- Chung & Ooi tests 1-3: normal impacts -----------------------------------------------

def chung_ooi_1(steps_per_contact: int = 1000) -> list[dict]:
    """Test 1: elastic normal impact of two identical spheres (glass, limestone)."""
    out = []
    for name, e_mod, nu, rho, f_pub in (("glass", 4.8e10, 0.20, 2800.0, None),
                                         ("limestone", 2.0e10, 0.25, 2500.0, 7108.0)):
        t0 = time.perf_counter()
        mat = Material(rho, e_mod, nu, 1.0, 0.35, name=name)
        r = 0.010
        res = impact(HertzMindlin(), mat, r, (0, 0, 10.0), mat2=mat, r2=r, v2=(0, 0, -10.0),
                     steps_per_contact=steps_per_contact)
        e_star = mix(mat, mat).youngs_modulus
        th = hertz_theory(e_star, r / 2, _mass(mat, r) / 2, 20.0)
        case = f"chung_ooi_1_{name}"
        out += [
            _record(case, "contact_time_s", res.contact_time, th["t_c"], 0.01, t0),
            _record(case, "max_overlap_m", res.max_overlap, th["delta_max"], 0.01, t0),
            _record(case, "max_force_N", res.max_force, th["f_max"], 0.01, t0),
            _record(case, "rebound_speed_m_s", -res.v_out[0, 2], 10.0, 0.01, t0),
        ]
        if f_pub:
            out.append(_record(case, "max_force_vs_published_N", res.max_force, f_pub, 0.01, t0,
                               source="Kratos paper_data/benchmark1_graph1.dat"))
    return out


def chung_ooi_2(steps_per_contact: int = 1000) -> list[dict]:
    """Test 2: elastic normal impact of a sphere on a rigid plane (Al alloy, Mg alloy)."""
    out = []
    for name, e_mod, nu, rho, f_pub in (("al_alloy", 7.0e10, 0.30, 2699.0, None),
                                         ("mg_alloy", 4.0e10, 0.35, 1800.0, 7233.0)):
        t0 = time.perf_counter()
        mat = Material(rho, e_mod, nu, 1.0, 0.0, name=name)
        r = 0.10
        res = impact(HertzMindlin(), mat, r, (0, 0, -0.2), mat2=_wall(mat),
                     steps_per_contact=steps_per_contact)
        th = hertz_theory(e_mod / (1 - nu**2), r, _mass(mat, r), 0.2)
        case = f"chung_ooi_2_{name}"
        out += [
            _record(case, "contact_time_s", res.contact_time, th["t_c"], 0.01, t0),
            _record(case, "max_overlap_m", res.max_overlap, th["delta_max"], 0.01, t0),
            _record(case, "max_force_N", res.max_force, th["f_max"], 0.01, t0),
        ]
        if f_pub:
            out.append(_record(case, "max_force_vs_published_N", res.max_force, f_pub, 0.01, t0,
                               source="Kratos paper_data/benchmark2_graph1.dat"))
    return out


def chung_ooi_3(steps_per_contact: int = 1000) -> list[dict]:
    """Test 3: sphere on a plane at several restitutions; measured e equals the input."""
    out = []
    for name, e_mod, nu, rho in (("al_oxide", 3.8e11, 0.23, 4000.0),
                                 ("cast_iron", 1.0e11, 0.25, 7000.0)):
        for e in (0.2, 0.4, 0.6, 0.8, 1.0):
            t0 = time.perf_counter()
            mat = Material(rho, e_mod, nu, e, 0.0, name=name)
            res = impact(HertzMindlin(), mat, 2.5e-3, (0, 0, -3.9), mat2=_wall(mat),
                         steps_per_contact=steps_per_contact)
            out.append(_record(f"chung_ooi_3_{name}", f"restitution_e{e:g}",
                               res.v_out[0, 2] / 3.9, e, 0.005, t0, target=e))
    return out


# --- Chung & Ooi tests 4-8: oblique impacts, spin ----------------------------------------

def _oblique_wall(mat: Material, r: float, vn: float, vt: float, w0: float = 0.0,
                  steps_per_contact: int = 500):
    res = impact(HertzMindlin(), mat, r, (vt, 0.0, -vn), w1=(0.0, w0, 0.0), mat2=_wall(mat),
                 steps_per_contact=steps_per_contact)
    vt_out = res.v_out[0, 0]
    wy = res.w_out[0, 1]
    # contact-point velocity along x: v - R (w x z) -> v_x - R w_y
    vtc_out = vt_out - r * wy
    return res, vt_out, wy, vtc_out


def chung_ooi_4(angles=(40.0, 50.0, 60.0, 70.0, 80.0, 85.0),
                steps_per_contact: int = 500) -> list[dict]:
    """Test 4: oblique impacts at constant speed; gross-sliding branch against rigid-body theory.

    In the sign convention here (spin about +y, contact point velocity
    ``V_x - R w_y``) the paper's rebound spin is ``-w_y``. The branch holds
    from 32.5 deg for rigid bodies; angles from 40 deg stay clear of the
    compliant transition.
    """
    out = []
    mu, e, r, speed = 0.092, 0.98, 2.5e-3, 3.9
    for name, e_mod, nu, rho in (("al_oxide", 3.8e11, 0.23, 4000.0),
                                 ("al_alloy", 7.0e10, 0.33, 2700.0)):
        mat = Material(rho, e_mod, nu, e, mu, name=name)
        for theta in angles:
            t0 = time.perf_counter()
            th = math.radians(theta)
            vn, vt = speed * math.cos(th), speed * math.sin(th)
            res, vt_out, wy, vtc_out = _oblique_wall(mat, r, vn, vt,
                                                     steps_per_contact=steps_per_contact)
            e_t = 1.0 - mu * (1 + e) / math.tan(th)
            w_ref = -2.5 * mu * (1 + e) * vn / r
            angle_ref = math.degrees(math.atan((vt - 3.5 * mu * (1 + e) * vn) / (e * vn)))
            angle = math.degrees(math.atan(vtc_out / res.v_out[0, 2]))
            case = f"chung_ooi_4_{name}_{theta:g}deg"
            out += [
                _record(case, "tangential_restitution", vt_out / vt, e_t, 0.01, t0),
                _record(case, "rebound_spin_rad_s", -wy, w_ref, 0.01, t0),
                _record(case, "contact_point_rebound_angle_deg", angle, angle_ref, 0.02, t0),
                _record(case, "impulse_ratio_Jt_over_mu_Jn",
                        -res.tangential_impulse / res.normal_impulse, mu, 0.01, t0),
            ]
    return out


def chung_ooi_5(ratios=(8.0, 10.0, 14.0), steps_per_contact: int = 500) -> list[dict]:
    """Test 5: constant V_n, large V_t (sliding): V'_tc/(mu V_n) = x - 7, R w'/(mu V_n) = -5."""
    out = []
    mu, e, r, vn = 0.3, 1.0, 1.0e-5, 5.0
    for name, e_mod, nu, rho in (("steel", 2.08e11, 0.30, 7850.0),
                                 ("polyethylene", 1.0e9, 0.40, 1400.0)):
        mat = Material(rho, e_mod, nu, e, mu, name=name)
        for x in ratios:
            t0 = time.perf_counter()
            res, _, wy, vtc_out = _oblique_wall(mat, r, vn, x * mu * vn,
                                                steps_per_contact=steps_per_contact)
            case = f"chung_ooi_5_{name}_x{x:g}"
            # the torque acts at the contact point, R - delta from the centre, while the
            # rigid-body theory takes R: allow the relative overlap on top of 1%
            tol = 0.01 + res.max_overlap / r
            out += [
                _record(case, "Vtc_out_over_mu_Vn", vtc_out / (mu * vn), x - 3.5 * (1 + e), tol,
                        t0, scale=x, max_overlap_over_radius=res.max_overlap / r),
                _record(case, "R_w_out_over_mu_Vn", -r * wy / (mu * vn), -2.5 * (1 + e), tol, t0,
                        max_overlap_over_radius=res.max_overlap / r),
            ]
    return out


def chung_ooi_6(indices=(14, 15, 16, 17), steps_per_contact: int = 500) -> list[dict]:
    """Test 6: spin-only impact on a plane; sliding branch beta = x - 1."""
    out = []
    mu, e, r, vn = 0.4, 0.5, 0.10, 0.2
    for name, e_mod, nu, rho in (("al_alloy", 7.0e10, 0.33, 2700.0),
                                 ("nylon", 2.5e9, 0.40, 1000.0)):
        mat = Material(rho, e_mod, nu, e, mu, name=name)
        for i in indices:
            t0 = time.perf_counter()
            theta = math.radians(90.0 * i / 18)
            w0 = vn * math.tan(theta) / r
            res, _, wy, vtc_out = _oblique_wall(mat, r, vn, 0.0, w0=w0,
                                                steps_per_contact=steps_per_contact)
            vtc_in = -r * w0
            x = 3.5 * mu * (1 + e) * vn / abs(vtc_in)
            case = f"chung_ooi_6_{name}_{90 * i / 18:g}deg"
            out += [
                _record(case, "beta", -vtc_out / vtc_in, x - 1.0, 0.01, t0),
                _record(case, "tan_recoil", abs(vtc_out) / res.v_out[0, 2],
                        (math.tan(theta) - 3.5 * mu * (1 + e)) / e, 0.01, t0),
            ]
    return out


def _two_sphere_spin(mat1, r1, mat2, r2, w1, w2, vn=0.2, steps_per_contact=500):
    return impact(HertzMindlin(), mat1, r1, (0.0, 0.0, 0.5 * vn), w1=(0.0, w1, 0.0), mat2=mat2,
                  r2=r2, v2=(0.0, 0.0, -0.5 * vn), w2=(0.0, w2, 0.0),
                  steps_per_contact=steps_per_contact)


def chung_ooi_7(omegas=(5.0, 22.86), steps_per_contact: int = 500) -> list[dict]:
    """Test 7: identical spheres, opposite spins with surfaces moving together: nothing slips."""
    out = []
    mu, e, r = 0.4, 0.5, 0.10
    for name, e_mod, nu, rho in (("al_alloy", 7.0e10, 0.33, 2700.0),
                                 ("copper", 1.2e11, 0.35, 8900.0)):
        mat = Material(rho, e_mod, nu, e, mu, name=name)
        for w in omegas:
            t0 = time.perf_counter()
            # lower sphere spins +w, upper -w: contact-point velocities are equal
            res = _two_sphere_spin(mat, r, mat, r, w, -w, steps_per_contact=steps_per_contact)
            case = f"chung_ooi_7_{name}_w{w:g}"
            out += [
                _record(case, "tangential_velocity_m_s", res.v_out[0, 0], 0.0, 1e-9, t0),
                _record(case, "spin_rad_s", res.w_out[0, 1], w, 1e-9, t0),
                _record(case, "normal_rebound_m_s", res.v_out[1, 2] - res.v_out[0, 2], e * 0.2,
                        0.005, t0),
            ]
    return out


def chung_ooi_8(indices=(15, 16, 17), steps_per_contact: int = 500) -> list[dict]:
    """Test 8: spheres of different size (case A: R2 = 5 R1, rho2 = E2/E1 = 1000), sliding branch.

    For two spheres the contact-point velocity changes by
    ``J_t (1/m1 + 1/m2 + R1^2/I1 + R2^2/I2) = 3.5 mu (1 + e) V_n`` in gross
    sliding, as for a plane, so beta = x - 1 holds exactly.
    """
    out = []
    mu, e, r1, r2, vn = 0.4, 0.5, 0.10, 0.50, 0.2
    for name, e_mod, nu, rho in (("al_alloy", 7.0e10, 0.33, 2700.0),
                                 ("nylon", 2.5e9, 0.40, 1000.0)):
        mat1 = Material(rho, e_mod, nu, e, mu, name=name)
        mat2 = Material(1000 * rho, 1000 * e_mod, nu, e, mu, name=f"{name}_x1000")
        for i in indices:
            t0 = time.perf_counter()
            theta = math.radians(90.0 * i / 18)
            w0 = vn * math.tan(theta) / r1
            res = _two_sphere_spin(mat1, r1, mat2, r2, w0, 0.0, vn, steps_per_contact)
            # contact point of the lower sphere is at +R1 z: v + w x (R1 z) -> v_x + R1 w_y
            def vtc(v, w):
                return (v[0, 0] + r1 * w[0, 1]) - (v[1, 0] - r2 * w[1, 1])

            vtc_in = vtc(res.v_in, res.w_in)
            vtc_out = vtc(res.v_out, res.w_out)
            x = 3.5 * mu * (1 + e) * vn / abs(vtc_in)
            out.append(_record(f"chung_ooi_8_{name}_{90 * i / 18:g}deg", "beta",
                               -vtc_out / vtc_in, x - 1.0, 0.01, t0))
    return out


# --- linear spring-dashpot --------------------------------------------------------------

def lsd_restitution(restitutions=(0.1, 0.3, 0.5, 0.7, 0.9, 1.0),
                    steps_per_contact: int = 2000) -> list[dict]:
    """Linear spring-dashpot: measured e equals the target within 0.5%.

    For pairs of equal and unequal size and material, and particle-wall, with
    the clamp (force-zero convention) and without (classical convention).
    Also the contact duration against theory, and with the clamp the normal
    force never pulls.
    """
    out = []
    k = 1.0e5
    for clamp in (True, False):
        model = LinearSpringDashpot(normal_stiffness=k, clamp=clamp)
        for e in restitutions:
            if not clamp and e < 0.2:
                continue
            ma = Material(2500.0, 1e9, 0.3, e, 0.3, name="a")
            mb = Material(7800.0, 2e11, 0.3, e, 0.3, name="b")
            zeta = damping_ratio("linear", e, clamp)
            for setup in ("equal", "unequal", "wall"):
                t0 = time.perf_counter()
                ra = 1e-3
                if setup == "equal":
                    kw = {"mat2": ma, "r2": ra, "v2": (0, 0, -0.5)}
                    m_eff = _mass(ma, ra) / 2
                elif setup == "unequal":
                    kw = {"mat2": mb, "r2": 2.5e-3, "v2": (0, 0, -0.5)}
                    m1, m2 = _mass(ma, ra), _mass(mb, 2.5e-3)
                    m_eff = m1 * m2 / (m1 + m2)
                else:
                    kw = {"mat2": _wall(ma)}
                    m_eff = _mass(ma, ra)
                tc = contact_time_factor("linear", zeta, clamp) * math.sqrt(m_eff / k)
                v1 = (0, 0, -0.5) if setup == "wall" else (0, 0, 0.5)
                res = impact(model, ma, ra, v1, steps_per_contact=steps_per_contact,
                             contact_time_estimate=tc, **kw)
                if setup == "wall":
                    v_in, v_out = -res.v_in[0, 2], res.v_out[0, 2]
                else:
                    v_in = res.v_in[0, 2] - res.v_in[1, 2]
                    v_out = res.v_out[1, 2] - res.v_out[0, 2]
                case = f"lsd_{'clamp' if clamp else 'noclamp'}_{setup}_e{e:g}"
                out.append(_record(case, "restitution", v_out / v_in, e, 0.005, t0,
                                   zeta=zeta, convention="force-zero" if clamp else "classical"))
                measured_t = res.force_time if clamp else res.contact_time
                out.append(_record(case, "contact_time_s", measured_t, tc, 0.005, t0))
                if clamp:
                    out.append(_record(case, "most_attractive_force_N",
                                       min(res.min_normal_force, 0.0), 0.0, 1e-12, t0))
    return out


# --- Hertz convergence and integrator properties -----------------------------------------

def hertz_convergence(steps=(25, 50, 100, 200, 400)) -> list[dict]:
    """Order of convergence in dt of the Hertz impact: position error after rebound.

    An elastic sphere hits a rigid plane at 1 m/s; after the contact the
    sphere moves freely, so its exact position at a fixed time after impact is
    ``z = R + (t - t_start - t_c) v`` with the Hertz contact time t_c. The
    error of z at a fixed time is fitted as C dt^p; velocity Verlet should
    give p = 2.
    """
    t0 = time.perf_counter()
    mat = Material(2500.0, 1e8, 0.3, 1.0, 0.0, name="elastic")
    r = 5e-3
    v = 1.0
    th = hertz_theory(mat.youngs_modulus / (1 - mat.poisson_ratio**2), r, _mass(mat, r), v)
    t_c = th["t_c"]
    gap = 0.2 * r
    t_free = gap / v
    t_final = t_free + t_c + 0.5 * t_c
    z_exact = r + 0.5 * t_c * v
    errs = []
    dts = []
    for n in steps:
        dt = t_c / n
        m_steps = int(round(t_final / dt))
        dt = t_final / m_steps
        particles = Particles([[0.0, 0.0, r + gap]], r, mat, velocities=[[0, 0, -v]])
        solver = DemSolver(particles, HertzMindlin(), walls=[PlaneWall((0, 0, 0), (0, 0, 1),
                                                                       _wall(mat))],
                           skin=0.5 * r, allow_unstable=True)
        solver.advance(dt, m_steps)
        errs.append(abs(solver.arrays.x[0, 2] - z_exact))
        dts.append(dt)
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    return [_record("hertz_convergence", "order_in_dt", order, 2.0, 0.1, t0,
                    dts=dts, errors=errs)]


def _lattice(n_side, spacing, lo, jitter, seed):
    rng = np.random.default_rng(seed)
    g = np.arange(n_side[0]), np.arange(n_side[1]), np.arange(n_side[2])
    pts = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3) * spacing
    return pts + np.asarray(lo) + rng.uniform(-jitter, jitter, size=pts.shape)


def energy_conservation(n_steps: int = 100_000) -> list[dict]:
    """Undamped frictionless gas in a periodic box: energy drift stays bounded over 1e5 steps."""
    t0 = time.perf_counter()
    r = 0.5e-3
    mat = Material(2500.0, 1e7, 0.3, 1.0, 0.0, name="elastic")
    box = 12 * r * 5
    pos = _lattice((5, 5, 5), 12 * r, (6 * r,) * 3, 2 * r, 1)
    rng = np.random.default_rng(2)
    vel = rng.normal(0, 0.5, size=pos.shape)
    particles = Particles(pos, r, mat, velocities=vel)
    model = LinearSpringDashpot(normal_stiffness=200.0, clamp=False)
    solver = DemSolver(particles, model, domain=Domain((0, 0, 0), (box,) * 3, (True,) * 3))
    dt = 0.25 * solver.stable_dt()
    e0 = solver.diagnostics()["energy_balance"]
    samples = []
    chunk = n_steps // 20
    for _ in range(20):
        solver.advance(dt, chunk)
        d = solver.diagnostics()
        samples.append(d["energy_balance"])
    drift = max(abs(s - e0) for s in samples) / e0
    collisions = solver.lists.n_builds
    return [_record("energy_conservation", "max_relative_energy_drift", drift, 0.0, 2e-3, t0,
                    n_steps=n_steps, dt=dt, list_builds=collisions)]


def momentum_conservation(n_steps: int = 20_000) -> list[dict]:
    """Frictional, damped, rotating gas in a fully periodic box: momentum exact to round-off."""
    t0 = time.perf_counter()
    r = 0.5e-3
    mat = Material(2500.0, 1e7, 0.3, 0.5, 0.5, name="lossy")
    pos = _lattice((5, 5, 5), 3 * r, (1.5 * r,) * 3, 0.4 * r, 3)
    rng = np.random.default_rng(4)
    vel = rng.normal(0, 0.2, size=pos.shape)
    spin = rng.normal(0, 100.0, size=pos.shape)
    particles = Particles(pos, r, mat, velocities=vel, angular_velocities=spin)
    solver = DemSolver(particles, HertzMindlin(rolling="epsd"),
                       domain=Domain((0, 0, 0), (15 * r,) * 3, (True,) * 3))
    p0 = np.array([solver.diagnostics()[f"momentum_{a}"] for a in "xyz"])
    scale = float(np.sum(solver.particles.masses * np.linalg.norm(vel, axis=1)))
    solver.advance(solver.stable_dt(), n_steps)
    d = solver.diagnostics()
    p1 = np.array([d[f"momentum_{a}"] for a in "xyz"])
    # collisions did happen: energy was dissipated by damping and friction
    return [_record("momentum_conservation", "momentum_change_over_sum_m_v",
                    float(np.max(np.abs(p1 - p0))) / scale, 0.0, 1e-13, t0,
                    dissipated_J=d["dissipated"], n_steps=n_steps)]


# --- rolling resistance -------------------------------------------------------------------

def rolling_resistance(mu_r: float = 0.1) -> list[dict]:
    """A sphere rolling on a plane decelerates at a = -mu_r g / 1.4 (both models).

    Rolling without slip with the torque limit ``mu_r R m g`` gives
    ``a = -mu_r R^2 m g / (I + m R^2) = -(5/7) mu_r g`` (Ai et al. 2011).
    """
    out = []
    g = 9.81
    for model_name in ("constant", "epsd"):
        t0 = time.perf_counter()
        r = 5e-3
        mat = Material(2500.0, 1e8, 0.3, 0.5, 0.8, rolling_friction=mu_r, name="bead")
        model = HertzMindlin(rolling=model_name)
        wall = PlaneWall((0, 0, 0), (0, 0, 1), _wall(mat))
        # rest on the plane at the static overlap, rolling without slip at 0.5 m/s
        m = _mass(mat, r)
        e_star = mat.youngs_modulus / (1 - mat.poisson_ratio**2)
        d0 = (m * g / (4.0 / 3.0 * e_star * math.sqrt(r))) ** (2.0 / 3.0)
        v0 = 0.5
        particles = Particles([[0, 0, r - d0]], r, mat, velocities=[[v0, 0, 0]],
                              angular_velocities=[[0, v0 / (r - d0), 0]])
        solver = DemSolver(particles, model, walls=[wall], gravity=(0, 0, -g), skin=0.5 * r)
        dt = solver.stable_dt()
        # let the rolling spring mobilise, then measure the deceleration
        solver.advance(dt, int(0.01 / dt))
        t1, v1 = solver.time, solver.arrays.v[0, 0]
        solver.advance(dt, int(0.03 / dt))
        t2, v2 = solver.time, solver.arrays.v[0, 0]
        a = (v2 - v1) / (t2 - t1)
        out.append(_record(f"rolling_{model_name}", "deceleration_m_s2", a, -mu_r * g / 1.4,
                           0.02, t0, mu_r=mu_r))
    return out


# --- settling -----------------------------------------------------------------------------

def settle_packing(n_side: int = 6, layers: int = 4, t_end: float = 0.3, dt_factor: float = 0.1,
                   seed: int = 5) -> list[dict]:
    """A packing settles under gravity in a laterally periodic box on a floor.

    It comes to rest (kinetic energy below 1e-4 of the released potential
    energy), the floor carries the weight within 1%, and the energy budget
    closes: kinetic + elastic + gravitational + dissipated stays equal to its
    initial value within 1% of the potential energy released. The dissipation
    is booked with the half-step velocities that the damping force itself
    uses, so the budget closes to first order in dt (2.6% at 0.5 stable_dt,
    0.6% at 0.125): the case runs at ``dt_factor`` times ``stable_dt()``.
    """
    t0 = time.perf_counter()
    r = 1e-3
    mat = Material(2500.0, 1e7, 0.3, 0.3, 0.5, rolling_friction=0.05, name="glass")
    spacing = 2.2 * r
    pos = _lattice((n_side, n_side, layers), spacing, (spacing / 2, spacing / 2, 2 * r),
                   0.05 * r, seed)
    length = n_side * spacing
    particles = Particles(pos, r * np.random.default_rng(seed).uniform(0.9, 1.0, len(pos)), mat)
    g = 9.81
    solver = DemSolver(particles, HertzMindlin(rolling="epsd"),
                       walls=[PlaneWall((0, 0, 0), (0, 0, 1), _wall(mat))],
                       domain=Domain((0, 0, 0), (length, length, 1.0), (True, True, False)),
                       gravity=(0, 0, -g))
    dt = dt_factor * solver.stable_dt()
    d0 = solver.diagnostics()
    solver.advance(dt, int(t_end / dt))
    d = solver.diagnostics()
    weight = float(solver.particles.masses.sum()) * g
    released = d0["gravitational"] - d["gravitational"]
    kinetic = d["kinetic_translational"] + d["kinetic_rotational"]
    case = "settle_packing"
    return [
        _record(case, "floor_force_over_weight", d["wall0_force_z"] / -weight, 1.0, 0.01, t0,
                n_particles=len(pos)),
        _record(case, "kinetic_over_released", kinetic / released, 0.0, 1e-4, t0),
        _record(case, "energy_budget_error_over_released",
                (d["energy_balance"] - d0["energy_balance"]) / released, 0.0, 0.01, t0,
                dissipated=d["dissipated"], released=released),
    ]


CASES = {
    "chung_ooi_1": chung_ooi_1,
    "chung_ooi_2": chung_ooi_2,
    "chung_ooi_3": chung_ooi_3,
    "chung_ooi_4": chung_ooi_4,
    "chung_ooi_5": chung_ooi_5,
    "chung_ooi_6": chung_ooi_6,
    "chung_ooi_7": chung_ooi_7,
    "chung_ooi_8": chung_ooi_8,
    "lsd_restitution": lsd_restitution,
    "hertz_convergence": hertz_convergence,
    "energy_conservation": energy_conservation,
    "momentum_conservation": momentum_conservation,
    "rolling_resistance": rolling_resistance,
    "settle_packing": settle_packing,
}


def sweep(out_dir: Path) -> list[Path]:
    """Error against wall time over dt (Hertz impact), and the Chung-Ooi test 4-6 curves.

    Writes ``dem_dt_sweep.csv/.png`` and ``chung_ooi_curves.png``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in (25, 50, 100, 200, 400, 800):
        t0 = time.perf_counter()
        recs = chung_ooi_2(steps_per_contact=n)
        wall = time.perf_counter() - t0
        err = max(r["rel_error"] for r in recs)
        rows.append((n, err, wall))
    csv = out_dir / "dem_dt_sweep.csv"
    with csv.open("w") as fh:
        fh.write("steps_per_contact,max_rel_error,wall_time_s\n")
        for row in rows:
            fh.write(f"{row[0]},{row[1]:.6e},{row[2]:.4f}\n")
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog([r[2] for r in rows], [r[1] for r in rows], "o-")
    for n, err, wall in rows:
        ax.annotate(str(n), (wall, err))
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("max relative error (Chung-Ooi test 2)")
    ax.set_title("Hertz impact: error vs cost (labels: steps per contact)")
    png = out_dir / "dem_dt_sweep.png"
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)

    # Chung-Ooi test 4 full angle range against the sliding branch
    mu, e, r, speed = 0.092, 0.98, 2.5e-3, 3.9
    mat = Material(4000.0, 3.8e11, 0.23, e, mu, name="al_oxide")
    angles = np.arange(5.0, 86.0, 5.0)
    et, w = [], []
    for theta in angles:
        th = math.radians(theta)
        _, vt_out, wy, _ = _oblique_wall(mat, r, speed * math.cos(th), speed * math.sin(th))
        et.append(vt_out / (speed * math.sin(th)))
        w.append(-wy)
    tan = np.tan(np.radians(angles))
    slide = tan >= 3.5 * mu * (1 + e)
    fig, axs = plt.subplots(1, 2, figsize=(9, 4))
    axs[0].plot(angles, et, "o", label="grainlab")
    axs[0].plot(angles[slide], 1 - mu * (1 + e) / tan[slide], "-", label="gross sliding theory")
    axs[0].axhline(5 / 7, ls=":", c="gray", label="rigid stick 5/7")
    axs[0].set_xlabel("incident angle [deg]")
    axs[0].set_ylabel("tangential restitution")
    axs[0].legend()
    axs[1].plot(angles, w, "o", label="grainlab")
    vn = speed * np.cos(np.radians(angles))
    axs[1].plot(angles[slide], -2.5 * mu * (1 + e) * vn[slide] / r, "-", label="gross sliding")
    axs[1].set_xlabel("incident angle [deg]")
    axs[1].set_ylabel("rebound angular velocity [rad/s]")
    axs[1].legend()
    fig.suptitle("Chung & Ooi test 4 (Al oxide)")
    fig.tight_layout()
    png2 = out_dir / "chung_ooi_curves.png"
    fig.savefig(png2, dpi=120)
    plt.close(fig)
    return [csv, png, png2]


# --- triangle-mesh walls against the analytic plane ---------------------------------------

def _run_pair(build, n_chunks: int, chunk: int):
    """Run the same scene on a plane and on a mesh; return (samples plane, samples mesh).

    ``build(mesh: bool) -> DemSolver``; each sample is (position, velocity,
    total wall force on the particle, number of wall contacts) after a chunk.
    """
    out = []
    for mesh in (False, True):
        s = build(mesh)
        dt = 0.5 * s.stable_dt()
        xs, vs, fs, ns = [], [], [], []
        for _ in range(n_chunks):
            s.advance(dt, chunk)
            c = s.contacts()
            wall = c.j < 0
            xs.append(s.particles.positions[0])
            vs.append(s.particles.velocities[0])
            fs.append(c.force[wall].sum(axis=0))
            ns.append(int(wall.sum()))
        out.append((np.array(xs), np.array(vs), np.array(fs), np.array(ns)))
    return out


def mesh_wall_rolling(tilt_deg: float = 20.0, cell: float = 0.4e-3, t_end: float = 0.05,
                      offsets=(0.0, 0.37)) -> list[dict]:
    """A sphere rolls down a plane: analytic :class:`PlaneWall` vs a fine :class:`MeshWall`.

    The mesh is a grid of ``cell`` squares split along diagonals, in the plane;
    the path starts ``offset * cell`` from a grid line (0: the contact runs
    along edges and over vertices). The two trajectories agree to round-off
    and the contact force shows no jump where the sphere crosses edges
    (history moves with the contact). Reference: the plane run itself.
    """
    from .mesh_wall import MeshWall, rectangle_mesh

    th = math.radians(tilt_deg)
    n = np.array([math.sin(th), 0.0, math.cos(th)])
    t_dir = np.array([math.cos(th), 0.0, -math.sin(th)])
    mat = Material(2500.0, 5e7, 0.3, 0.5, 0.5, name="glass")
    r = 1e-3
    out = []
    for off in offsets:
        t0 = time.perf_counter()
        start = n * r * 0.999 + np.array([0.0, off * cell, 0.0])
        n_u = int(round(16e-3 / cell))
        n_v = int(round(6e-3 / cell))
        verts, tris = rectangle_mesh(-4e-3 * t_dir - 3e-3 * np.array([0, 1.0, 0]),
                                     n_u * cell * t_dir, (0, n_v * cell, 0), n_u, n_v)

        def build(mesh, start=start, verts=verts, tris=tris):
            wall = MeshWall(verts, tris, mat) if mesh else PlaneWall((0, 0, 0), n, mat)
            return DemSolver(Particles([start], r, mat), HertzMindlin(), [wall],
                             gravity=(0, 0, -9.81))

        s = build(True)
        chunk = max(1, int(t_end / (0.5 * s.stable_dt()) / 500))
        plane, mesh = _run_pair(build, 500, chunk)
        travel = float((plane[0][-1] - start) @ t_dir)
        dx = float(np.max(np.linalg.norm(mesh[0] - plane[0], axis=1)))
        f_scale = float(np.max(np.linalg.norm(plane[2], axis=1)))
        df = float(np.max(np.linalg.norm(mesh[2] - plane[2], axis=1)))
        case = f"mesh_wall_rolling_offset{off:g}"
        out += [
            _record(case, "position_difference_over_radius", dx / r, 0.0, 1e-9, t0,
                    travel_m=travel, triangles=len(tris), cell_m=cell),
            _record(case, "force_difference_over_max_force", df / f_scale, 0.0, 1e-6, t0),
            _record(case, "max_wall_contacts", float(mesh[3].max()), 1.0, 0.0, t0),
            _record(case, "rolled_distance_m", travel,
                    0.5 * 5.0 / 7.0 * 9.81 * math.sin(th) * (500 * chunk * 0.5
                                                          * s.stable_dt()) ** 2, 0.05, t0),
        ]
    return out


def mesh_wall_vertex_drop(n_fan: int = 8, offsets=((0.0, 0.0), (3e-10, 1e-10), (1e-4, 0.0)),
                          speed: float = 0.5) -> list[dict]:
    """A sphere dropped on the shared vertex of ``n_fan`` flat triangles rebounds as on a plane.

    Offsets [m] put the impact exactly on the vertex, within round-off of it,
    and on an edge. Measured: the restitution (rebound over impact speed)
    against the plane's, and the number of contacts (one).
    """
    from .mesh_wall import MeshWall

    mat = Material(2500.0, 5e7, 0.3, 0.5, 0.5, name="glass")
    r = 1e-3
    ang = 2.0 * math.pi * np.arange(n_fan) / n_fan
    verts = np.vstack([[0.0, 0.0, 0.0], np.stack([5e-3 * np.cos(ang), 5e-3 * np.sin(ang),
                                                  np.zeros(n_fan)], 1)])
    tris = np.array([[0, 1 + k, 1 + (k + 1) % n_fan] for k in range(n_fan)])
    out = []
    for ox, oy in offsets:
        t0 = time.perf_counter()

        def build(mesh, ox=ox, oy=oy):
            wall = MeshWall(verts, tris, mat) if mesh else PlaneWall((0, 0, 0), (0, 0, 1), mat)
            return DemSolver(Particles([[ox, oy, 1.02 * r]], r, mat,
                                       velocities=[[0, 0, -speed]]),
                             HertzMindlin(), [wall], expected_speed=speed)

        s = build(False)
        t_c = 4 * 0.02 * r / speed
        chunk = max(1, int(t_c / (0.5 * s.stable_dt()) / 400))
        plane, mesh = _run_pair(build, 400, chunk)
        e_plane = plane[1][-1, 2] / speed
        e_mesh = mesh[1][-1, 2] / speed
        case = f"mesh_wall_vertex_drop_{ox:g}_{oy:g}"
        out += [
            _record(case, "restitution", e_mesh, e_plane, 1e-9, t0, restitution_material=0.5,
                    triangles_at_vertex=n_fan),
            _record(case, "max_wall_contacts", float(mesh[3].max()), 1.0, 0.0, t0),
        ]
    return out


CASES["mesh_wall_rolling"] = mesh_wall_rolling
CASES["mesh_wall_vertex_drop"] = mesh_wall_vertex_drop
