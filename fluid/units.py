"""Conversion between SI and lattice units: the only converter in :mod:`fluid`.

Lattice units: cell size 1, time step 1, reference density 1. A physical
quantity ``q`` with dimensions ``kg^a m^b s^c`` converts as
``q_lattice = q / (rho0^a dx^b dt^c)`` with ``rho0`` the reference density.

Relations used (Krueger et al., *The Lattice Boltzmann Method*, 2017, ch. 7):

- kinematic viscosity ``nu_lat = nu dt / dx^2 = c_s^2 (tau - 1/2)`` (eq. 7.12),
- gauge pressure ``p = c_s^2 (rho_lat - 1) rho0 dx^2 / dt^2`` (eq. 7.15),
- lattice Mach number ``Ma = u_lat / c_s`` with ``c_s = 1/sqrt(3)``.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import AccuracyWarning, FluidInputError
from .stencils import CS2

_log = logging.getLogger(__name__)

#: lattice Mach number above which results are flagged as inaccurate (compressibility
#: error ~ Ma^2; validation.md section 6.5 keeps u_lat <~ 0.1)
MACH_WARN = 0.1


def _positive(name: str, value: float, fix: str) -> float:
    value = float(value)
    if not (value > 0.0 and math.isfinite(value)):
        raise FluidInputError(f"{name}={value!r} must be a finite number > 0; {fix}")
    return value


def tau_from_lattice_viscosity(nu_lat: float) -> float:
    """Relaxation time ``tau = nu_lat / c_s^2 + 1/2`` (Krueger et al. 2017, eq. 7.12)."""
    return nu_lat / CS2 + 0.5


def check_tau(tau: float) -> float:
    """Refuse ``tau <= 0.5`` (zero or negative viscosity); warn below 0.51."""
    tau = float(tau)
    if not (tau > 0.5 and math.isfinite(tau)):
        raise FluidInputError(
            f"tau={tau!r} must be > 0.5 (tau = 0.5 + 3 nu dt/dx^2 gives the viscosity); "
            "use a larger tau, a larger time step or a finer cell size")
    if tau < 0.51:
        warnings.warn(
            f"tau={tau:.6g} is within 0.01 of the stability limit 0.5; expect "
            "instability or large errors unless the flow is very slow (see docs/fluid.md)",
            AccuracyWarning, stacklevel=3)
    return tau


@dataclass(frozen=True)
class Units:
    """Scales between SI and lattice units.

    Parameters
    ----------
    dx : float [m]
        Cell size.
    dt : float [s]
        Lattice time step.
    density : float [kg/m^3]
        Reference density ``rho0`` (lattice density 1).

    Use the named constructors :meth:`from_viscosity`, :meth:`from_velocity`,
    :meth:`from_dt` rather than choosing ``dt`` by hand.
    """

    dx: float
    dt: float
    density: float

    def __post_init__(self):
        _positive("dx", self.dx, "give the cell size in metres")
        _positive("dt", self.dt, "give the lattice time step in seconds")
        _positive("density", self.density, "give the fluid density in kg/m^3")

    # ---- named constructors -------------------------------------------------------
    @classmethod
    def from_viscosity(cls, dx: float, viscosity: float, density: float, tau: float,
                       expected_velocity: float | None = None) -> Units:
        """Choose ``dt`` so that the given kinematic viscosity gives relaxation time ``tau``.

        ``dt = (tau - 1/2) c_s^2 dx^2 / nu`` (Krueger et al. 2017, eq. 7.12).

        Parameters
        ----------
        dx : float [m]
        viscosity : float [m^2/s]
            Kinematic viscosity ``nu`` (> 0).
        density : float [kg/m^3]
        tau : float [-]
            Relaxation time (BGK) or ``tau+`` (TRT); must be > 0.5.
        expected_velocity : float [m/s], optional
            Largest expected speed; warns (:class:`AccuracyWarning`) when its lattice
            Mach number exceeds 0.1.
        """
        dx = _positive("dx", dx, "give the cell size in metres")
        nu = _positive("viscosity", viscosity, "give the kinematic viscosity in m^2/s")
        _positive("density", density, "give the fluid density in kg/m^3")
        tau = check_tau(tau)
        dt = (tau - 0.5) * CS2 * dx * dx / nu
        units = cls(dx, dt, float(density))
        if expected_velocity is not None:
            units.check_mach(expected_velocity, "expected_velocity")
        return units

    @classmethod
    def from_velocity(cls, dx: float, velocity: float, density: float,
                      lattice_velocity: float = 0.05) -> Units:
        """Choose ``dt`` so that the SI ``velocity`` is ``lattice_velocity`` on the lattice.

        ``dt = lattice_velocity dx / velocity`` (acoustic scaling).

        Parameters
        ----------
        dx : float [m]
        velocity : float [m/s]
            Characteristic (largest) speed.
        density : float [kg/m^3]
        lattice_velocity : float [-]
            Target lattice speed; 0.05 keeps Ma ~ 0.09.
        """
        dx = _positive("dx", dx, "give the cell size in metres")
        u = _positive("velocity", velocity, "give the characteristic speed in m/s")
        lu = _positive("lattice_velocity", lattice_velocity, "use e.g. 0.05")
        units = cls(dx, lu * dx / u, float(density))
        units.check_mach(u, "velocity")
        return units

    @classmethod
    def from_dt(cls, dx: float, dt: float, density: float) -> Units:
        """Explicit cell size [m], time step [s] and reference density [kg/m^3]."""
        return cls(float(dx), float(dt), float(density))

    # ---- scalar scales ------------------------------------------------------------
    @property
    def velocity_scale(self) -> float:
        """``dx/dt`` [m/s]: SI velocity of one lattice unit."""
        return self.dx / self.dt

    @property
    def pressure_scale(self) -> float:
        """``rho0 dx^2/dt^2`` [Pa]."""
        return self.density * self.dx**2 / self.dt**2

    @property
    def force_density_scale(self) -> float:
        """``rho0 dx/dt^2`` [N/m^3]: SI force density of one lattice unit."""
        return self.density * self.dx / self.dt**2

    def force_scale(self, dim: int) -> float:
        """SI force of one lattice force unit: ``rho0 dx^(dim+1)/dt^2``.

        In 3D this is newtons; in 2D, newtons per metre of depth.
        """
        return self.density * self.dx ** (dim + 1) / self.dt**2

    def mass_scale(self, dim: int) -> float:
        """``rho0 dx^dim`` [kg] (3D) or [kg/m] (2D, per metre of depth)."""
        return self.density * self.dx**dim

    # ---- conversions --------------------------------------------------------------
    def viscosity_to_lattice(self, viscosity: float) -> float:
        """``nu dt/dx^2`` [-] from ``nu`` [m^2/s]."""
        return float(viscosity) * self.dt / self.dx**2

    def tau(self, viscosity: float) -> float:
        """Relaxation time for kinematic viscosity ``viscosity`` [m^2/s] (eq. 7.12)."""
        return tau_from_lattice_viscosity(self.viscosity_to_lattice(viscosity))

    def velocity_to_lattice(self, u):
        """``u dt/dx`` from SI velocity [m/s] (scalar or array)."""
        return np.asarray(u, dtype=np.float64) * (self.dt / self.dx)

    def velocity_to_si(self, u_lat):
        """SI velocity [m/s] from lattice velocity."""
        return np.asarray(u_lat, dtype=np.float64) * self.velocity_scale

    def pressure_to_si(self, rho_lat):
        """Gauge pressure [Pa] ``c_s^2 (rho_lat - 1) rho0 dx^2/dt^2`` from lattice density."""
        return (np.asarray(rho_lat, dtype=np.float64) - 1.0) * (CS2 * self.pressure_scale)

    def pressure_to_lattice_density(self, p):
        """Lattice density ``1 + p / (c_s^2 rho0 dx^2/dt^2)`` from gauge pressure [Pa]."""
        return 1.0 + np.asarray(p, dtype=np.float64) / (CS2 * self.pressure_scale)

    def density_to_lattice(self, rho):
        """``rho / rho0`` from density [kg/m^3]."""
        return np.asarray(rho, dtype=np.float64) / self.density

    def density_to_si(self, rho_lat):
        """Density [kg/m^3] from lattice density."""
        return np.asarray(rho_lat, dtype=np.float64) * self.density

    def force_density_to_lattice(self, f):
        """Lattice force density from SI force density [N/m^3]."""
        return np.asarray(f, dtype=np.float64) / self.force_density_scale

    def force_density_to_si(self, f_lat):
        """SI force density [N/m^3] from lattice force density."""
        return np.asarray(f_lat, dtype=np.float64) * self.force_density_scale

    def time_to_steps(self, t: float) -> int:
        """Number of whole lattice steps in time ``t`` [s] (rounded to nearest)."""
        return int(round(float(t) / self.dt))

    def mach(self, speed: float) -> float:
        """Lattice Mach number ``u dt/dx / c_s`` of an SI speed [m/s]."""
        return abs(float(speed)) * self.dt / self.dx / math.sqrt(CS2)

    def check_mach(self, speed: float, name: str = "velocity",
                   limit: float | None = None) -> float:
        """Warn when the lattice Mach number of ``speed`` [m/s] exceeds 0.1; raise above ``limit``.

        Returns the Mach number.
        """
        ma = self.mach(speed)
        if limit is not None and ma > limit:
            raise FluidInputError(
                f"{name}={float(speed):.6g} m/s has lattice Mach number {ma:.3g} above the "
                f"limit {limit:.3g}; reduce dt (e.g. Units.from_velocity) or the speed")
        if ma > MACH_WARN:
            warnings.warn(
                f"{name}={float(speed):.6g} m/s has lattice Mach number {ma:.3g} > "
                f"{MACH_WARN}; compressibility errors ~Ma^2 - reduce dt",
                AccuracyWarning, stacklevel=3)
        return ma
