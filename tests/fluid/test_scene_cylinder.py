"""The built-in ``grainlab run cylinder`` scene (coupling/scenes/cylinder.py)."""

import json

from coupling.scenes import available_scenes, build_scene
from fluid.output import read_vti


def test_cylinder_scene_writes_paraview_frames(tmp_path):
    assert "cylinder" in available_scenes()
    sim = build_scene("cylinder", cells_per_diameter=5, t_end=0.5)
    sim.run(output=tmp_path, output_every=0.25, progress=False)
    frames = sorted((tmp_path / "fluid").glob("*.vti"))
    assert len(frames) == 3 and (tmp_path / "fluid.pvd").exists()
    data = read_vti(frames[-1])
    assert data["velocity"].shape == (110 * 20, 3) and data["solid"].sum() > 0
    coeff = json.loads((tmp_path / "cylinder.json").read_text())
    assert coeff["time_s"] > 0.49 and coeff["c_D"] > 0  # flow pushes the cylinder downstream
