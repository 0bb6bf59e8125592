import numpy as np

from fluid import LBMSolver, Units
from fluid.output import read_pvd, read_vti

SI = Units.from_viscosity(dx=1e-3, viscosity=1e-6, density=1000.0, tau=0.8)


def test_vti_series_round_trip(tmp_path):
    solid = np.zeros((5, 4), bool)
    solid[2, 1] = True
    s = LBMSolver((5, 4), SI, 1e-6, solid=solid, body_force=(3.0, 0.0))
    files = s.write_output(tmp_path / "fluid_0000", series=True)
    s.advance(None, 3)
    files += s.write_output(tmp_path / "fluid_0001", series=True)
    assert s.write_output(tmp_path / "single") == [tmp_path / "single.vti"]
    assert (tmp_path / "fluid.pvd").exists() and files[0].suffix == ".vti"
    assert read_pvd(tmp_path / "fluid.pvd") == [(0.0, "fluid_0000.vti"),
                                                 (s.time, "fluid_0001.vti")]
    data = read_vti(tmp_path / "fluid_0001.vti")
    # VTK order is x fastest: flat index = i + nx * j
    vel = s.velocity
    assert np.array_equal(data["velocity"][:, :2], vel.transpose(1, 0, 2).reshape(-1, 2))
    assert np.array_equal(data["density"], s.density.T.reshape(-1))
    assert data["solid"][2 + 5 * 1] == 1 and data["solid"].sum() == 1
    text = (tmp_path / "fluid_0001.vti").read_text()
    assert 'WholeExtent="0 5 0 4 0 1"' in text and f'Spacing="{SI.dx!r}' in text
