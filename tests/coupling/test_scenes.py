"""Built-in scenes, run small: the settle scene comes to rest on its floor."""

from __future__ import annotations

import csv
from pathlib import Path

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


def _readme_snippet() -> str:
    text = (Path(__file__).resolve().parents[2] / "docs" / "coupling.md").read_text()
    section = text.split("## README snippet", 1)[1]
    return section.split("```python", 1)[1].split("```", 1)[0]


def test_readme_snippet_runs_and_settles(tmp_path, monkeypatch):
    code = _readme_snippet()
    assert 10 <= len(code.strip().splitlines()) <= 20
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "docs/coupling.md", "exec"), namespace)
    solver = namespace["solver"]
    weight = float(solver.particles.masses.sum()) * GRAVITY
    assert -solver.diagnostics()["wall0_force_z"] == pytest.approx(weight, rel=0.02)
    assert (tmp_path / "settle_out" / "dem.pvd").is_file()
    assert len(list((tmp_path / "settle_out").glob("checkpoint_*.npz"))) == 2  # t = 0.1, 0.2


INTERRUPTING_SCENE = """
import numpy as np
from coupling import Simulation


class Interrupting:
    \"\"\"A protocol solver whose fourth step is interrupted (Ctrl-C arriving mid-step).\"\"\"

    time, fixed_dt = 0.0, None

    def __init__(self):
        self.n = 0

    def stable_dt(self):
        return 0.1

    def step(self, dt):
        if self.n == 3:
            raise KeyboardInterrupt
        self.n += 1
        self.time += dt

    def state(self):
        return {"n": np.array(self.n), "time": np.array(self.time)}

    def load_state(self, st):
        self.n, self.time = int(st["n"]), float(st["time"])

    def diagnostics(self):
        return {"n": float(self.n)}


def build(**params):
    return Simulation(dem=Interrupting(), run_defaults={"t_end": 1.0, "output_every": 0.2})
"""


def test_grainlab_run_returns_130_after_checkpoint_on_ctrl_c(tmp_path):
    scene = tmp_path / "scene.py"
    scene.write_text(INTERRUPTING_SCENE)
    code = main(["run", str(scene), "--output", str(tmp_path / "out"), "--quiet"])
    assert code == 130
    ckpt = np.load(tmp_path / "out" / "checkpoint_000000002.npz")  # the last frame
    assert int(ckpt["dem/n"]) == 2 and int(ckpt["scheduler/step"]) == 2
