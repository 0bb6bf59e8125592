"""dem.io: LAMMPS data and dump files in, meshio-readable particle files out."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

import dem
from dem.errors import DemInputError
from dem.io import read_lammps_data, read_lammps_dump, write_particles

# ids deliberately out of order; columns: id type diameter density x y z ix iy iz
ATOMS = [
    (3, 1, 1.0, 2.0, 0.5, 0.5, 0.5, 0, 0, 0),
    (1, 2, 1.5, 2.5, 3.0, 1.0, 2.0, 1, -1, 0),
    (2, 1, 0.8, 1.0, 1.5, 2.5, 3.5, -2, 0, 3),
]
VELOCITIES = [  # id vx vy vz wx wy wz, in yet another order
    (2, 0.1, 0.2, 0.3, 1.0, 2.0, 3.0),
    (3, -1.0, 0.0, 0.5, 0.0, 0.0, -4.0),
    (1, 7.0, 8.0, 9.0, 0.5, 0.25, 0.125),
]


def _write_data(path, with_velocities=True, with_images=True):
    lines = ["LAMMPS data file written by test_io", "", f"{len(ATOMS)} atoms", "2 atom types",
             "", "0.0 4.0 xlo xhi", "-1.0 3.0 ylo yhi", "0.0 5.0 zlo zhi", "",
             "Atoms # sphere", ""]
    for row in ATOMS:
        cols = row if with_images else row[:7]
        lines.append(" ".join(str(c) for c in cols))
    if with_velocities:
        lines += ["", "Velocities", ""]
        lines += [" ".join(str(c) for c in row) for row in VELOCITIES]
    path.write_text("\n".join(lines) + "\n")
    return path


def _expected(col):
    rows = sorted(ATOMS)
    return np.array([r[col] for r in rows])


def test_read_data_sorts_ids_and_reads_every_column(tmp_path):
    d = read_lammps_data(_write_data(tmp_path / "data.test"))
    np.testing.assert_array_equal(d.ids, [1, 2, 3])
    np.testing.assert_array_equal(d.types, _expected(1))
    np.testing.assert_array_equal(d.diameters, _expected(2))
    np.testing.assert_array_equal(d.densities, _expected(3))
    pos = np.column_stack([_expected(c) for c in (4, 5, 6)])
    np.testing.assert_array_equal(d.positions, pos)
    img = np.column_stack([_expected(c) for c in (7, 8, 9)])
    np.testing.assert_array_equal(d.images, img)
    assert d.images.dtype == np.int64 and d.ids.dtype == np.int64
    vel = {r[0]: r[1:] for r in VELOCITIES}
    np.testing.assert_array_equal(d.velocities, [vel[i][:3] for i in (1, 2, 3)])
    np.testing.assert_array_equal(d.angular_velocities, [vel[i][3:] for i in (1, 2, 3)])
    np.testing.assert_array_equal(d.box_lo, [0.0, -1.0, 0.0])
    np.testing.assert_array_equal(d.box_hi, [4.0, 3.0, 5.0])


def test_read_data_without_velocities_or_images(tmp_path):
    d = read_lammps_data(_write_data(tmp_path / "data.test", False, False))
    np.testing.assert_array_equal(d.ids, [1, 2, 3])
    np.testing.assert_array_equal(d.velocities, np.zeros((3, 3)))
    np.testing.assert_array_equal(d.angular_velocities, np.zeros((3, 3)))
    np.testing.assert_array_equal(d.images, np.zeros((3, 3), dtype=np.int64))
    np.testing.assert_array_equal(d.positions[:, 0], _expected(4))


def test_read_data_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_lammps_data(tmp_path / "missing.data")
    path = _write_data(tmp_path / "data.test", with_velocities=False)
    text = path.read_text().replace("3 atoms", "4 atoms")
    (tmp_path / "short.data").write_text(text)
    with pytest.raises(DemInputError, match="header says 4"):
        read_lammps_data(tmp_path / "short.data")
    (tmp_path / "noatoms.data").write_text("title\n\n3 atoms\n")
    with pytest.raises(DemInputError, match="no Atoms section"):
        read_lammps_data(tmp_path / "noatoms.data")


def test_read_dump_frames_sorted_by_id(tmp_path):
    frames = []
    for step, order in ((0, (2, 1, 3)), (100, (3, 2, 1))):
        lines = ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", "3",
                 "ITEM: BOX BOUNDS pp pp fs", "0 4", "-1 3", "0 5",
                 "ITEM: ATOMS id type x y z vx"]
        for i in order:
            lines.append(f"{i} 1 {i + 0.5 * step} {2 * i} {3 * i} {-i}")
        frames.append("\n".join(lines))
    path = tmp_path / "dump.test"
    path.write_text("\n".join(frames) + "\n")
    out = read_lammps_dump(path)
    assert [f["timestep"] for f in out] == [0, 100]
    for f, step in zip(out, (0, 100), strict=True):
        np.testing.assert_array_equal(f["id"], [1, 2, 3])
        np.testing.assert_array_equal(f["x"], [1 + 0.5 * step, 2 + 0.5 * step, 3 + 0.5 * step])
        np.testing.assert_array_equal(f["z"], [3, 6, 9])
        np.testing.assert_array_equal(f["vx"], [-1, -2, -3])


def test_write_particles_is_readable_by_meshio(tmp_path):
    mat = dem.Material(2500.0, 1e7, 0.3, 0.8, 0.4)
    pos = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.4, 0.1]])
    radii = np.array([0.1, 0.12, 0.08])
    vel = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 2.0]])
    omega = np.array([[0.0, 0.0, 3.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    fixed = np.array([False, True, False])
    parts = dem.Particles(pos, radii, mat, velocities=vel, angular_velocities=omega,
                          fixed=fixed)
    solver = dem.DemSolver(parts, dem.HertzMindlin(), gravity=(0.0, 0.0, -9.81))
    path = write_particles(tmp_path / "frame.vtu", solver)
    mesh = meshio.read(path)
    np.testing.assert_allclose(mesh.points, pos)
    pd = mesh.point_data
    for key in ("radius", "velocity", "angular_velocity", "force", "torque", "id", "fixed"):
        assert key in pd, key
    np.testing.assert_allclose(pd["radius"], radii)
    np.testing.assert_allclose(pd["velocity"], vel)
    np.testing.assert_allclose(pd["angular_velocity"], omega)
    np.testing.assert_array_equal(pd["id"], [0, 1, 2])
    np.testing.assert_array_equal(pd["fixed"], fixed.astype(int))
    # free, separated particles feel only gravity; the frozen one feels nothing
    m = 4.0 / 3.0 * np.pi * radii**3 * 2500.0
    expected = np.zeros((3, 3))
    expected[~fixed, 2] = -9.81 * m[~fixed]
    np.testing.assert_allclose(pd["force"], expected, rtol=1e-12)


def test_header_count_too_large_with_velocities(tmp_path):
    from dem.errors import DemInputError
    from dem.io import read_lammps_data

    text = ("LAMMPS data\n\n3 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n"
            "Atoms\n\n1 1 1.0 1.0 0.1 0.1 0.1\n2 1 1.0 1.0 0.5 0.5 0.5\n\n"
            "Velocities\n\n1 0 0 0 0 0 0\n2 0 0 0 0 0 0\n")
    path = tmp_path / "short.data"
    path.write_text(text)
    with pytest.raises(DemInputError, match="Atoms has 2 rows; header says 3"):
        read_lammps_data(path)
