"""Verification cases of :mod:`fluid` against theory and published values.

``CASES`` maps a name to a callable taking only defaulted keyword parameters and
returning a list of records ``{case, metric, value, reference, rel_error,
tolerance, passed, wall_time_s, params}`` with ``passed = rel_error <= tolerance``.
Where the reference is zero, ``rel_error`` is the absolute error and the metric
says so. ``grainlab verify fluid`` runs them; :func:`sweep` writes error against
wall time over resolution.

Sources: validation.md section 6 (Poiseuille/TRT exactness, Couette,
Taylor-Green, Schaefer-Turek 2D-1, stability near tau = 1/2).
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from pathlib import Path

import numpy as np

from .boundaries import MovingWall, PressureOutlet, VelocityInlet
from .errors import AccuracyWarning, DivergenceError
from .solver import LBMSolver
from .units import Units

_log = logging.getLogger(__name__)

LATTICE = Units.from_dt(1.0, 1.0, 1.0)  # lattice units as SI (dx = dt = rho0 = 1)


def _record(case, metric, value, reference, tolerance, wall, params, absolute=False):
    value = float(value)
    reference = float(reference)
    if absolute or reference == 0.0:
        err = abs(value - reference)
        if "abs" not in metric:
            metric = metric + " (abs. error)"
    else:
        err = abs(value - reference) / abs(reference)
    if not math.isfinite(err):
        err = math.inf
    return {"case": case, "metric": metric, "value": value, "reference": reference,
            "rel_error": err, "tolerance": float(tolerance), "passed": bool(err <= tolerance),
            "wall_time_s": float(wall), "params": params}


# ---------------------------------------------------------------------------------------
# Poiseuille and Couette (validation.md 6.1, 6.2)
# ---------------------------------------------------------------------------------------
def poiseuille_profile(tau: float, collision: str, magic: float = 3 / 16, height: int = 10,
                       force: float = 1e-6, n_steps: int | None = None):
    """Body-force Poiseuille flow between halfway bounce-back walls (lattice units).

    Returns ``(u_num, u_exact, nu)`` with ``u_exact = F/(2 nu) y (H - y)`` at
    ``y = j + 1/2`` (validation.md eq. in 6.1).
    """
    nu = (tau - 0.5) / 3.0
    s = LBMSolver((1, height), LATTICE, nu, collision=collision, magic=magic,
                  periodic=(True, False), body_force=(force, 0.0), check_every=5000)
    if n_steps is None:
        n_steps = int(4 * height**2 / nu) + 100  # slowest mode ~ exp(-pi^2 nu t/H^2)
    s.advance(None, n_steps)
    y = np.arange(height) + 0.5
    return s.velocity[0, :, 0], force / (2 * nu) * y * (height - y), nu


TAU_BGK_EXACT = 0.5 + math.sqrt(3) / 4  # Lambda = 3/16 for BGK


def case_poiseuille(taus_trt=(0.6, 0.8, 1.5), taus_bgk=(0.8, 1.5, TAU_BGK_EXACT),
                    height: int = 10) -> list[dict]:
    """Poiseuille with halfway bounce-back: TRT (Lambda = 3/16) exact to round-off for any
    tau; BGK slip offset ``(16 Lambda - 3)/12`` with ``Lambda = (tau - 1/2)^2``."""
    out = []
    for tau in taus_trt:
        t0 = time.perf_counter()
        u, ue, nu = poiseuille_profile(tau, "trt", height=height)
        err = np.abs(u - ue).max() / ue.max()
        out.append(_record("poiseuille_trt", f"max |u-u_exact|/u_max, TRT 3/16, tau={tau:.4g}",
                           err, 0.0, 1e-9, time.perf_counter() - t0,
                           {"tau": tau, "magic": 3 / 16, "H": height}))
    for tau in taus_bgk:
        t0 = time.perf_counter()
        u, ue, nu = poiseuille_profile(tau, "bgk", height=height)
        force = 1e-6
        offset = float(np.mean(u - ue)) / (force / (2 * nu))
        lam = (tau - 0.5) ** 2
        ref = (16 * lam - 3) / 12
        out.append(_record("poiseuille_bgk", f"slip offset/(F/2nu), BGK tau={tau:.4g}", offset,
                           ref, 1e-6, time.perf_counter() - t0,
                           {"tau": tau, "Lambda": lam, "H": height}, absolute=abs(ref) < 1e-12))
    return out


def case_poiseuille_pressure(tau: float = 0.8, height: int = 10, length: int = 40,
                             drho: float = 2e-3) -> list[dict]:
    """Pressure-driven channel: anti-bounce-back pressure faces at x- and x+.

    Two records: (1) the mid-length profile against ``G/(2 mu) y (H - y)`` with the
    pressure gradient ``G`` measured in the interior (tolerance 0.3 %: the
    compressibility error of the weakly compressible scheme, ~ drho); (2) the
    interior gradient against the imposed ``c_s^2 drho / L`` (tolerance 5 % at L = 40
    cells: the anti-bounce-back pressure sits about a quarter cell inside each
    face, measured, an error ~ 1/L).
    """
    t0 = time.perf_counter()
    nu = (tau - 0.5) / 3
    p_in = drho / 3.0
    s = LBMSolver((length, height), LATTICE, nu, collision="trt",
                  boundaries={"x-": PressureOutlet(p_in), "x+": PressureOutlet(0.0)},
                  periodic=(False, False), check_every=2000)
    s.advance(None, int(6 * height**2 / nu))
    wall = time.perf_counter() - t0
    p = s.pressure.mean(axis=1)
    i1, i2 = length // 4, 3 * length // 4
    grad = (p[i1] - p[i2]) / (i2 - i1)
    u_c = s.velocity[length // 2, :, 0]
    y = np.arange(height) + 0.5
    ue = grad / (2 * nu) * y * (height - y)  # mean density ~1: mu = nu
    err = np.abs(u_c - ue).max() / ue.max()
    prm = {"tau": tau, "H": height, "L": length, "drho": drho}
    return [
        _record("poiseuille_pressure", "max |u-u_exact|/u_max, measured gradient (abs)", err,
                0.0, 3e-3, wall, prm),
        _record("poiseuille_pressure", "interior pressure gradient / imposed", grad,
                p_in / length, 0.05, 0.0, prm),
    ]


def case_couette(taus=(0.6, 0.8, 1.5), height: int = 10, wall_speed: float = 0.01) -> list[dict]:
    """Couette flow, top wall moving (moving-wall bounce-back): linear profile, exact."""
    out = []
    for coll in ("bgk", "trt"):
        for tau in taus:
            t0 = time.perf_counter()
            nu = (tau - 0.5) / 3
            s = LBMSolver((1, height), LATTICE, nu, collision=coll, periodic=(True, False),
                          boundaries={"y+": MovingWall((wall_speed, 0.0))}, check_every=5000)
            s.advance(None, int(4 * height**2 / nu) + 100)
            y = np.arange(height) + 0.5
            err = np.abs(s.velocity[0, :, 0] - wall_speed * y / height).max() / wall_speed
            out.append(_record("couette", f"max |u-u_exact|/u_wall, {coll.upper()} tau={tau}",
                               err, 0.0, 1e-9, time.perf_counter() - t0,
                               {"tau": tau, "collision": coll, "H": height}))
    return out


def case_momentum_balance(tau: float = 0.8, height: int = 10, force: float = 1e-6) -> list[dict]:
    """Steady channel: wall friction (momentum exchange on both walls) equals the body
    force times the fluid volume."""
    t0 = time.perf_counter()
    nu = (tau - 0.5) / 3
    nx = 4
    s = LBMSolver((nx, height), LATTICE, nu, collision="trt", periodic=(True, False),
                  body_force=(force, 0.0), check_every=5000)
    s.advance(None, int(4 * height**2 / nu) + 100)
    wall = s.boundary_force("y-")[0] + s.boundary_force("y+")[0]
    return [_record("momentum_balance", "wall friction / (body force x volume)", wall,
                    force * nx * height, 1e-9, time.perf_counter() - t0,
                    {"tau": tau, "H": height})]


def case_mass_conservation(n: int = 24, n_steps: int = 2000) -> list[dict]:
    """Mass stays constant to round-off in a closed box (walls) and a periodic box
    with a random initial velocity (|u| ~ 0.02) and a per-cell force field."""
    out = []
    rng = np.random.default_rng(1)
    for label, periodic in (("closed", (False, False)), ("periodic", (True, True))):
        t0 = time.perf_counter()
        u0 = rng.normal(0.0, 0.01, (n, n, 2))
        s = LBMSolver((n, n), LATTICE, 0.05, collision="trt", periodic=periodic, velocity=u0)
        s.force[...] = rng.normal(0.0, 1e-6, (n, n, 2))
        m0 = s.diagnostics()["mass"]
        s.advance(None, n_steps)
        drift = abs(s.diagnostics()["mass"] / m0 - 1.0)
        out.append(_record("mass_conservation", f"|M/M0 - 1| after {n_steps} steps, {label} box",
                           drift, 0.0, 1e-12, time.perf_counter() - t0,
                           {"n": n, "periodic": periodic}))
    return out


# ---------------------------------------------------------------------------------------
# Taylor-Green (validation.md 6.3)
# ---------------------------------------------------------------------------------------
def taylor_green_2d(n: int, tau: float = 0.8, u0: float = 0.01, collision: str = "bgk",
                    magic: float = 3 / 16, energy_ratio: float = math.exp(-2.0),
                    check: bool = True):
    """Run the 2D Taylor-Green vortex; return the effective viscosity from the decay.

    ``u = -U cos kx sin ky e^{-2 nu k^2 t}``, ``v = U sin kx cos ky e^{-2 nu k^2 t}``,
    ``p = -(rho U^2/4)(cos 2kx + cos 2ky)``; kinetic energy ``~ exp(-4 nu k^2 t)``
    (Taylor & Green 1937). Density initialised from ``p`` (validation.md 6.3).
    ``nu_eff = ln(E0/E)/(4 k^2 t)`` with ``E0`` the analytic initial energy.

    Returns ``(nu_eff, nu, n_steps)``; raises :class:`DivergenceError` if unstable.
    """
    nu = (tau - 0.5) / 3
    k = 2 * math.pi / n
    x = np.arange(n) + 0.5
    X, Y = np.meshgrid(x, x, indexing="ij")
    u = np.stack([-u0 * np.cos(k * X) * np.sin(k * Y), u0 * np.sin(k * X) * np.cos(k * Y)], -1)
    p = -(u0**2 / 4) * (np.cos(2 * k * X) + np.cos(2 * k * Y))
    s = LBMSolver((n, n), LATTICE, nu, collision=collision, magic=magic, velocity=u,
                  density=1.0 + 3.0 * p, check_every=100 if check else 10**9)
    n_steps = max(1, int(round(-math.log(energy_ratio) / (4 * nu * k * k))))
    e0 = 0.5 * float((u**2).sum())
    s.advance(None, n_steps)
    e = 0.5 * float((s.velocity**2).sum())
    s.check()
    return math.log(e0 / e) / (4 * k * k * n_steps), nu, n_steps


def taylor_green_3d(n: int, tau: float = 0.8, u0: float = 0.01, stencil: str = "D3Q19",
                    energy_ratio: float = math.exp(-1.0)):
    """3D Taylor-Green vortex, ``u = U sin kx cos ky cos kz``, ``v = -U cos kx sin ky cos kz``,
    ``w = 0``; in the viscous limit the energy decays as ``exp(-6 nu k^2 t)``
    (validation.md 6.3). Pressure initialised as
    ``p = (rho U^2/16)(cos 2kx + cos 2ky)(cos 2kz + 2)`` (Brachet et al. 1983).
    Returns ``(nu_eff, nu, n_steps)``."""
    nu = (tau - 0.5) / 3
    k = 2 * math.pi / n
    x = np.arange(n) + 0.5
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    u = np.stack([u0 * np.sin(k * X) * np.cos(k * Y) * np.cos(k * Z),
                  -u0 * np.cos(k * X) * np.sin(k * Y) * np.cos(k * Z), 0 * X], -1)
    p = (u0**2 / 16) * (np.cos(2 * k * X) + np.cos(2 * k * Y)) * (np.cos(2 * k * Z) + 2)
    s = LBMSolver((n, n, n), LATTICE, nu, stencil=stencil, collision="trt", velocity=u,
                  density=1.0 + 3.0 * p)
    n_steps = max(1, int(round(-math.log(energy_ratio) / (6 * nu * k * k))))
    e0 = 0.5 * float((u**2).sum())
    s.advance(None, n_steps)
    e = 0.5 * float((s.velocity**2).sum())
    return math.log(e0 / e) / (6 * k * k * n_steps), nu, n_steps


def _order(ns, errs) -> float:
    return float(-np.polyfit(np.log(ns), np.log(errs), 1)[0])


def case_taylor_green(ns=(16, 32, 64), tau: float = 0.8, ns_3d=(16, 32)) -> list[dict]:
    """Taylor-Green decay rate (BGK D2Q9, tau = 0.8, U = 0.01 as validation.md 6.3) and
    the fitted order of the viscosity error; 3D (D3Q19, TRT) likewise."""
    out = []
    # per-resolution tolerances: validation.md's errors 2.2 %, 0.53 %, 0.13 % with 30 % margin
    tol = {16: 0.03, 32: 0.007, 64: 0.0018}
    errs = []
    for n in ns:
        t0 = time.perf_counter()
        nu_eff, nu, steps = taylor_green_2d(n, tau)
        errs.append(abs(nu_eff - nu) / nu)
        out.append(_record("taylor_green_2d", f"effective viscosity, N={n}", nu_eff, nu,
                           tol.get(n, 0.03 * (16 / n) ** 2), time.perf_counter() - t0,
                           {"N": n, "tau": tau, "steps": steps}))
    if len(ns) >= 2:
        out.append(_record("taylor_green_2d", "order of the viscosity error (fit)",
                           _order(ns, errs), 2.0, 0.1, 0.0, {"N": list(ns), "errors": errs}))
    errs3 = []
    for n in ns_3d:
        t0 = time.perf_counter()
        nu_eff, nu, steps = taylor_green_3d(n, tau)
        errs3.append(abs(nu_eff - nu) / nu)
        out.append(_record("taylor_green_3d", f"effective viscosity, D3Q19 TRT, N={n}", nu_eff,
                           nu, 0.06 * (16 / n) ** 2, time.perf_counter() - t0,
                           {"N": n, "tau": tau, "steps": steps}))
    if len(ns_3d) >= 2:
        out.append(_record("taylor_green_3d", "order of the viscosity error (fit)",
                           _order(ns_3d, errs3), 2.0, 0.15, 0.0,
                           {"N": list(ns_3d), "errors": errs3}))
    return out


# ---------------------------------------------------------------------------------------
# Schaefer-Turek 2D-1 (validation.md 6.4)
# ---------------------------------------------------------------------------------------
#: John & Matthies (2001) high-precision values (validation.md 6.4)
CD_REF = 5.57953523384
CL_REF = 0.010618948146
DP_REF = 0.11752016697


def schaefer_turek_solver(cells_per_diameter: int = 10, lattice_velocity: float = 0.05,
                          collision: str = "trt", ramp_time: float = 6.0) -> LBMSolver:
    """The Schaefer & Turek (1996) 2D-1 channel as an :class:`LBMSolver` (SI units).

    Channel 2.2 x 0.41 m, cylinder D = 0.1 m at (0.2, 0.2) (a staircase of solid
    cells whose centres lie inside it), nu = 1e-3 m^2/s, rho = 1 kg/m^3, parabolic
    inflow ``4 U_m y (H - y)/H^2`` with U_m = 0.3 m/s (Re = Ubar D/nu = 20), no-slip
    walls, pressure outlet p = 0. ``dx = D / cells_per_diameter``; ``dt`` puts U_m at
    ``lattice_velocity``. The inflow ramps up over ``ramp_time`` [s].
    """
    H, L, D, nu, um = 0.41, 2.2, 0.1, 1e-3, 0.3
    dx = D / cells_per_diameter
    nx, ny = int(round(L / dx)), int(round(H / dx))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        units = Units.from_velocity(dx, um, 1.0, lattice_velocity=lattice_velocity)
    c = (np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dx
    X, Y = np.meshgrid(*c, indexing="ij")
    solid = (X - 0.2) ** 2 + (Y - 0.2) ** 2 < (D / 2) ** 2

    def profile(points):
        y = points[:, 1]
        return np.stack([4 * um * y * (H - y) / H**2, 0 * y], axis=1)

    return LBMSolver((nx, ny), units, nu, collision=collision, solid=solid,
                     periodic=(False, False),
                     boundaries={"x-": VelocityInlet(profile, ramp_time=ramp_time),
                                 "x+": PressureOutlet(0.0)})


def acoustic_period(solver: LBMSolver, length: float = 2.2, speed: float = 0.2) -> float:
    """Period [s] of the fundamental standing sound wave between a velocity inlet and a
    pressure outlet ``length`` apart in a flow of mean ``speed``:
    ``2 (L/(c+U) + L/(c-U))`` with the lattice sound speed ``c = dx/(dt sqrt 3)``."""
    cs = solver.units.velocity_scale / math.sqrt(3)
    return 2 * (length / (cs + speed) + length / (cs - speed))


def cylinder_coefficients(solver: LBMSolver, n_avg: int = 1) -> tuple[float, float, float]:
    """``(c_D, c_L, dp)`` of the 2D-1 cylinder: ``c = 2F/(rho Ubar^2 D)`` with the
    momentum-exchange force (mean over ``n_avg`` further steps, which it takes),
    ``dp = p(0.15, 0.2) - p(0.25, 0.2)`` [Pa] from the fluid cells nearest the
    cylinder's front and back on the row through its centre."""
    D, ubar = 0.1, 0.2
    force = np.zeros(2)
    for k in range(n_avg):
        if k:
            solver.step()
        force += solver.boundary_force("solid")
    force /= n_avg
    scale = 2.0 / (ubar**2 * D)
    dx = solver.units.dx
    p = solver.pressure
    j = int(round(0.2 / dx - 0.5))
    fluid_i = np.flatnonzero(~solver.solid[:, j])
    front = fluid_i[fluid_i < int(0.2 / dx)].max()
    back = fluid_i[fluid_i > int(0.2 / dx)].min()
    return float(force[0] * scale), float(force[1] * scale), float(p[front, j] - p[back, j])


def schaefer_turek(cells_per_diameter: int = 10, lattice_velocity: float = 0.05,
                   collision: str = "trt", ramp_time: float = 6.0, t_end: float = 14.0):
    """Run 2D-1 to ``t_end`` [s] and return ``(c_D, c_L, dp, solver)``.

    The inflow ramps up over ``ramp_time`` (velocity inlet and pressure outlet reflect
    sound, and sound is damped only by the physical viscosity); the coefficients are
    averaged over the last period of the channel's fundamental acoustic mode
    (:func:`acoustic_period`), so that a remaining standing wave cancels.
    """
    s = schaefer_turek_solver(cells_per_diameter, lattice_velocity, collision, ramp_time)
    n_avg = int(round(acoustic_period(s) / s.units.dt))
    s.advance(None, max(0, s.units.time_to_steps(t_end) - n_avg + 1))
    cd, cl, dp = cylinder_coefficients(s, n_avg)
    return cd, cl, dp, s


def case_cylinder(resolutions=(10, 20), lattice_velocity: float = 0.05) -> list[dict]:
    """Schaefer-Turek 2D-1 drag and lift against John & Matthies (2001).

    Tolerances: 3 % on c_D and 40 % on c_L at 10 cells per diameter with halfway
    bounce-back on a staircase cylinder (measured; c_L is a small difference of large
    numbers); tighter as resolution grows (c_D 2 % at 20 cells).
    """
    out = []
    for n in resolutions:
        t0 = time.perf_counter()
        cd, cl, dp, _ = schaefer_turek(n, lattice_velocity)
        wall = time.perf_counter() - t0
        prm = {"cells_per_diameter": n, "lattice_velocity": lattice_velocity}
        out.append(_record("cylinder_2d1", f"drag coefficient c_D, D={n} cells", cd, CD_REF,
                           0.03 if n < 20 else 0.02, wall, prm))
        out.append(_record("cylinder_2d1", f"lift coefficient c_L, D={n} cells", cl, CL_REF,
                           0.4 if n < 20 else 0.3, 0.0, prm))
        out.append(_record("cylinder_2d1", f"pressure drop dp [Pa], D={n} cells", dp, DP_REF,
                           0.15 if n < 20 else 0.08, 0.0, prm))
    return out


# ---------------------------------------------------------------------------------------
# hard cases near tau = 1/2 (validation.md 6.5)
# ---------------------------------------------------------------------------------------
def shear_wave(n: int, tau: float, collision: str, magic: float, mach: float = 0.1,
               n_steps: int = 4000):
    """Decaying shear wave ``u_x = A sin(k y')`` carried by a uniform flow of lattice Mach
    number ``mach`` along the diagonal (an exact solution: Galilean shift of
    ``A sin(ky) e^{-nu k^2 t}``). Returns ``nu_eff`` from the amplitude decay."""
    nu = (tau - 0.5) / 3
    k = 2 * math.pi / n
    x = np.arange(n) + 0.5
    X, Y = np.meshgrid(x, x, indexing="ij")
    u_b = mach / math.sqrt(3) / math.sqrt(2)
    amp = 0.1 * u_b
    u = np.stack([u_b + amp * np.sin(k * (Y - X)) / math.sqrt(2),
                  u_b + amp * np.sin(k * (Y - X)) / math.sqrt(2)], -1)
    s = LBMSolver((n, n), LATTICE, nu, collision=collision, magic=magic, velocity=u,
                  check_every=200)
    s.advance(None, n_steps)
    v = s.velocity - u_b
    a = math.sqrt(2.0 * float((v**2).sum()) / v[..., 0].size)  # <|du|^2> = A^2/2
    kk = k * math.sqrt(2)  # wave vector (-k, k)
    return math.log(amp / a) / (kk * kk * n_steps), nu


HARD_TAUS = (0.5005, 0.501, 0.502, 0.505, 0.51, 0.52)
HARD_COLLISIONS = (("bgk", 0.0), ("trt", 1 / 4), ("trt", 3 / 16), ("trt", 1 / 12))


def case_near_half(taus=HARD_TAUS, collisions=HARD_COLLISIONS, n: int = 32,
                   n_steps: int = 3000) -> list[dict]:
    """Stability and accuracy close to tau = 1/2 at lattice Mach 0.1.

    Two flows: the 2D Taylor-Green vortex with U at Mach 0.1, and a diagonal shear
    wave on a Mach-0.1 background flow. For each (collision, tau): if the run stays
    stable, the record compares the effective viscosity with nu (tolerance 10 %:
    "accurate"); if it diverges, the record checks that the divergence was *detected*
    (a :class:`DivergenceError` naming cell and time, abs. error 0) and reports the
    step in ``params``. ``params["stable"]`` gives the outcome; this is a measured
    report, not an assumed property.
    """
    out = []
    u_tg = 0.1 / math.sqrt(3)
    for coll, magic in collisions:
        label = "BGK" if coll == "bgk" else f"TRT L={magic:.4g}"
        for tau in taus:
            for flow in ("taylor_green", "shear_wave"):
                t0 = time.perf_counter()
                prm = {"flow": flow, "collision": coll, "magic": magic, "tau": tau, "N": n,
                       "mach": 0.1, "steps": n_steps}
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", AccuracyWarning)
                    try:
                        if flow == "taylor_green":
                            nu = (tau - 0.5) / 3
                            k = 2 * math.pi / n
                            ratio = math.exp(-4 * nu * k * k * n_steps)
                            nu_eff, nu, _ = taylor_green_2d(n, tau, u_tg, coll,
                                                            magic or 3 / 16, ratio)
                        else:
                            nu_eff, nu = shear_wave(n, tau, coll, magic or 3 / 16,
                                                    n_steps=n_steps)
                    except DivergenceError as exc:
                        prm.update(stable=False, diverged_at_step=exc.step, cell=exc.cell)
                        out.append(_record("near_half", f"{flow} {label} tau={tau}: divergence "
                                           "detected (abs)", 0.0, 0.0, 0.0,
                                           time.perf_counter() - t0, prm))
                        continue
                prm.update(stable=True)
                out.append(_record("near_half", f"{flow} {label} tau={tau}: nu_eff", nu_eff, nu,
                                   0.1, time.perf_counter() - t0, prm))
    return out


CASES = {
    "poiseuille": case_poiseuille,
    "poiseuille_pressure": case_poiseuille_pressure,
    "couette": case_couette,
    "momentum_balance": case_momentum_balance,
    "mass_conservation": case_mass_conservation,
    "taylor_green": case_taylor_green,
    "cylinder": case_cylinder,
}

# Measured reports rather than pass/fail checks: printed by
# ``grainlab verify fluid --reports``, never counted in the exit status.
REPORTS = {
    "near_half": case_near_half,
}


def sweep(out_dir: Path, ns=(8, 16, 32, 64, 128), cylinder=(5, 10, 20)) -> list[Path]:
    """Error against wall time over resolution (Taylor-Green 2D viscosity error; cylinder
    c_D error), written as CSV and PNG into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    taylor_green_2d(8)  # compile / load the kernels before timing
    for n in ns:
        t0 = time.perf_counter()
        nu_eff, nu, _ = taylor_green_2d(n)
        rows.append(("taylor_green_2d", n, abs(nu_eff - nu) / nu, time.perf_counter() - t0))
    for n in cylinder:
        t0 = time.perf_counter()
        cd, _, _, _ = schaefer_turek(n)
        rows.append(("cylinder_cd", n, abs(cd - CD_REF) / CD_REF, time.perf_counter() - t0))
    csv = out_dir / "fluid_sweep.csv"
    with open(csv, "w", encoding="ascii") as fh:
        fh.write("case,resolution,rel_error,wall_time_s\n")
        for r in rows:
            fh.write(f"{r[0]},{r[1]},{r[2]:.6e},{r[3]:.4f}\n")
    fig, ax = plt.subplots(figsize=(5, 4))
    for case in ("taylor_green_2d", "cylinder_cd"):
        sel = [r for r in rows if r[0] == case]
        ax.loglog([r[3] for r in sel], [r[2] for r in sel], "o-", label=case)
        for r in sel:
            ax.annotate(str(r[1]), (r[3], r[2]), fontsize=7)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("relative error")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    png = out_dir / "fluid_sweep.png"
    fig.savefig(png, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return [csv, png]
