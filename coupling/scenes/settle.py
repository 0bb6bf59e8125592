"""Glass beads dropped onto a floor in a laterally periodic box, settling under gravity.

``grainlab run settle`` builds ``n_particles`` spheres on a jittered lattice
(:func:`dem.packing.lattice_with_jitter`) a little above a plane floor, in a
box periodic in x and y, and lets them fall and settle (Hertz-Mindlin with
friction, restitution 0.5). The output folder gets the VTU frames with a
ParaView ``dem.pvd`` series, ``diagnostics.csv`` and ``energies.png``.

The beads have the density and Poisson ratio of glass but a Young's modulus
reduced from 63 GPa to 5 MPa (the default ``youngs_modulus``), as is common
for quasi-static DEM: the step grows with E^(-2/5) (Hertz contact time) and
the settled packing hardly changes -- overlaps under the bed's weight stay
below 1% of the radius (about 10% in the first impacts).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

DOC = "a few thousand glass beads dropped into a laterally periodic box, settling (DEM)"

GRAVITY = 9.81  # [m/s^2]


def build(n_particles: int = 3000, radius: float = 1e-3, youngs_modulus: float = 5e6,
          restitution: float = 0.5, friction: float = 0.5, drop_height: float | None = None,
          t_end: float = 0.2, output_every: float | None = None, seed: int = 0,
          plot: bool = True):
    """Build the settling scene.

    Parameters
    ----------
    n_particles : int
        Number of beads.
    radius : float [m]
        Bead radius.
    youngs_modulus : float [Pa]
        Young's modulus of the beads and the floor (see the module docstring).
    restitution, friction : float [-]
        Normal restitution coefficient and Coulomb friction of every contact.
    drop_height : float [m], optional
        Gap between the floor and the lowest bead at the start; default 2 radii.
    t_end : float [s]
        Default end time of ``run``.
    output_every : float [s], optional
        Default frame interval; default ``t_end / 25``.
    seed : int
        Seed of the lattice jitter.
    plot : bool
        Write ``energies.png`` (matplotlib) at the end of a run with output.

    Returns
    -------
    coupling.Simulation
        With ``run_defaults`` set, so ``sim.run(output="out")`` runs the scene.
    """
    import dem
    from dem.packing import lattice_with_jitter

    from ..simulation import Simulation

    if not isinstance(n_particles, int) or n_particles < 1:
        raise ValueError(f"n_particles={n_particles!r} must be a positive integer")
    jitter = 0.1
    spacing = 2.0 * radius * (1.0 + jitter)
    per_side = max(4, math.ceil(1.2 * n_particles ** (1.0 / 3.0)))
    width = per_side * spacing
    layers = math.ceil(n_particles / per_side**2)
    gap = 2.0 * radius if drop_height is None else float(drop_height)
    # the lattice box: every bead's bottom is above z = gap; the margins keep the site
    # counts safe from round-off (and the lateral clearance is one spacing across x, y)
    lo = (0.0, 0.0, gap)
    hi = (width * (1.0 + 1e-9), width * (1.0 + 1e-9), gap + (layers + 0.5) * spacing)
    positions = lattice_with_jitter(lo, hi, radius, n=n_particles, jitter=jitter, seed=seed)
    glass = dem.Material(density=2500.0, youngs_modulus=youngs_modulus, poisson_ratio=0.25,
                         restitution=restitution, friction=friction, name="glass (soft)")
    particles = dem.Particles(positions, np.full(n_particles, radius), glass)
    floor = dem.PlaneWall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), glass)
    domain = dem.Domain((0.0, 0.0, 0.0), (width, width, hi[2]), periodic=(True, True, False))
    fall = float(hi[2])  # the top bead falls at most this far
    solver = dem.DemSolver(particles, dem.HertzMindlin(), walls=[floor], domain=domain,
                           gravity=(0.0, 0.0, -GRAVITY),
                           expected_speed=math.sqrt(2.0 * GRAVITY * fall))
    every = t_end / 25 if output_every is None else output_every
    return Simulation(dem=solver, run_defaults={"t_end": t_end, "output_every": every},
                      on_finish=plot_energies if plot else None)


def plot_energies(sim, result) -> Path:
    """Plot the DEM energies of ``diagnostics.csv`` against time as ``energies.png``.

    Parameters
    ----------
    sim : coupling.Simulation
    result : coupling.RunResult
        Its ``output`` folder holds the CSV and receives the PNG.

    Returns
    -------
    Path
        The PNG.
    """
    from matplotlib.figure import Figure

    out = Path(result.output)
    with open(out / "diagnostics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    t = col["time"]
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.add_subplot()
    grav = col["dem_gravitational"]
    series = [
        ("gravitational (above final)", grav - grav[-1]),
        ("kinetic translational", col["dem_kinetic_translational"]),
        ("kinetic rotational", col["dem_kinetic_rotational"]),
        ("elastic", col["dem_elastic"]),
        ("dissipated", col["dem_dissipated"]),
        ("balance drift", col["dem_energy_balance"] - col["dem_energy_balance"][0]),
    ]
    for label, y in series:
        ax.plot(t, y, label=label, marker=".")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("energy [J]")
    ax.set_title(f"settle: {sim.solvers['dem'].n_particles} beads")
    ax.legend()
    ax.grid(alpha=0.3)
    path = out / "energies.png"
    fig.savefig(path, dpi=110)
    return path
