"""Built-in scenes, run small: the settle scene comes to rest on its floor."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from coupling.cli import main
from coupling.scenes import available_scenes, build_scene

GRAVITY = 9.81


def test_settle_is_listed_with_a_one_line_doc():
    scenes = available_scenes()
    assert "settle" in scenes
    assert scenes["settle"][1] and "\n" not in scenes["settle"][1]


@pytest.fixture(scope="module")
def settled(tmp_path_factory):
    out = tmp_path_factory.mktemp("settle")
    sim = build_scene("settle", n_particles=200, t_end=0.25)
    energy0 = sim.budget()
    # a quarter of the DEM's recommended step: its energy bookkeeping error per damped
    # impact is first order in dt (3.4% of the released energy at the full step, 0.8% here)
    result = sim.run(output=out, progress=False, dt=sim.solvers["dem"].stable_dt() / 4)
    return sim, result, out, energy0


def test_settled_bed_rests_on_the_floor_with_its_weight(settled):
    sim, result, out, energy0 = settled
    solver = sim.solvers["dem"]
    d = solver.diagnostics()
    weight = float(solver.particles.masses.sum()) * GRAVITY
    # the floor carries the weight: static equilibrium of the bed, within 1%
    assert -d["wall0_force_z"] == pytest.approx(weight, rel=0.01)
    # at rest: kinetic energy a tiny fraction of the potential energy released
    released = energy0["gravitational"] - d["gravitational"]
    assert released > 0
    kinetic = d["kinetic_translational"] + d["kinetic_rotational"]
    assert kinetic < 1e-5 * released
    # all beads above the floor, none through it, a bed of a few layers
    z = solver.particles.positions[:, 2]
    assert z.min() > 0.9e-3 and z.max() < 12e-3


def test_settle_energy_budget_closes(settled):
    sim, result, out, energy0 = settled
    budget = sim.budget()
    released = energy0["gravitational"] - budget["gravitational"]
    # released potential energy went into dissipation (and what little is left)
    drift = budget["energy_balance"] - energy0["energy_balance"]
    assert abs(drift) < 0.01 * released
    assert budget["dissipated"] == pytest.approx(released, rel=0.02)


def test_settle_writes_paraview_output_csv_and_energy_plot(settled):
    sim, result, out, _ = settled
    assert (out / "dem.pvd").is_file()
    frames = sorted((out / "dem").glob("dem_*.vtu"))
    assert len(frames) == result.frames >= 26  # t_end / 25 apart, the start and the end
    with open(out / "diagnostics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(frames)
    kinetic = np.array([float(r["dem_kinetic_translational"]) for r in rows])
    assert kinetic[0] == 0.0 and kinetic.max() > 1e3 * kinetic[-1]  # falls, then comes to rest
    png = out / "energies.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_grainlab_run_settle_command(tmp_path):
    code = main(["run", "settle", "--param", "n_particles=30", "--t-end", "0.004",
                 "--output", str(tmp_path), "--quiet"])
    assert code == 0
    assert (tmp_path / "dem.pvd").is_file() and (tmp_path / "energies.png").is_file()
