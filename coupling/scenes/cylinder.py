"""Flow past a cylinder in a channel: the Schaefer & Turek (1996) 2D-1 benchmark (LBM only).

``grainlab run cylinder`` builds the channel of :func:`fluid.verification.schaefer_turek_solver`
(2.2 x 0.41 m, cylinder D = 0.1 m at (0.2, 0.2), Re = 20, D2Q9 TRT) and runs it
to a steady state. The output folder gets the VTK ImageData frames of the fluid
(density, pressure, velocity, solid mask) with a ParaView ``fluid.pvd`` series,
``diagnostics.csv`` and ``cylinder.json`` holding the drag and lift coefficients
against the reference values of John & Matthies (2001): c_D = 5.5795,
c_L = 0.010619.
"""

from __future__ import annotations

import json
from pathlib import Path

DOC = "channel flow past a cylinder, Schaefer-Turek 2D-1 at Re = 20 (LBM, D2Q9 TRT)"


def build(cells_per_diameter: int = 10, lattice_velocity: float = 0.05, collision: str = "trt",
          ramp_time: float = 6.0, t_end: float = 14.0, output_every: float | None = None):
    """Build the cylinder scene.

    Parameters
    ----------
    cells_per_diameter : int
        Resolution: cells across the cylinder diameter (41 across the channel at 10).
    lattice_velocity : float [-]
        Lattice speed of the peak inflow U_m = 0.3 m/s (sets dt; Mach = 1.73 x this).
    collision : {"trt", "bgk"}
    ramp_time : float [s]
        Smooth start of the inflow (fewer sound waves).
    t_end : float [s]
        Default end time of ``run``.
    output_every : float [s], optional
        Default frame interval; default ``t_end / 14``.

    Returns
    -------
    coupling.Simulation
        With ``run_defaults`` set, so ``sim.run(output="out")`` runs the scene.
    """
    from fluid.verification import schaefer_turek_solver

    from ..simulation import Simulation

    if not isinstance(cells_per_diameter, int) or cells_per_diameter < 4:
        raise ValueError(f"cells_per_diameter={cells_per_diameter!r} must be an int >= 4")
    solver = schaefer_turek_solver(cells_per_diameter, lattice_velocity, collision, ramp_time)
    every = t_end / 14 if output_every is None else output_every
    return Simulation(fluid=solver, run_defaults={"t_end": t_end, "output_every": every},
                      on_finish=write_coefficients)


def write_coefficients(sim, result) -> Path:
    """Write ``cylinder.json``: c_D, c_L and dp of the final state with their references."""
    from fluid.verification import CD_REF, CL_REF, DP_REF, cylinder_coefficients

    cd, cl, dp = cylinder_coefficients(sim.solvers["fluid"])
    path = Path(result.output) / "cylinder.json"
    path.write_text(json.dumps({
        "time_s": sim.solvers["fluid"].time, "c_D": cd, "c_L": cl, "dp_Pa": dp,
        "c_D_reference": CD_REF, "c_L_reference": CL_REF, "dp_reference_Pa": DP_REF,
        "reference": "John & Matthies, IJNMF 37 (2001) 885",
    }, indent=2) + "\n", encoding="ascii")
    return path
