"""MeshWall: closest point vs brute force, contact selection, plane equivalence, motion, restart."""

import math

import meshio
import numpy as np
import pytest

from dem import (
    DemInputError,
    DemSolver,
    Domain,
    LinearSpringDashpot,
    Material,
    MeshWall,
    Particles,
    PlaneWall,
    verification,
)
from dem import _kernels_mesh as KM
from dem.mesh_wall import box_faces, rectangle_mesh

GLASS = Material(2500.0, 5e7, 0.3, 0.5, 0.5, name="glass")
R = 1e-3
LSD = LinearSpringDashpot(normal_stiffness=1e4)


def test_closest_point_vs_dense_sampling():
    rng = np.random.default_rng(3)
    m = 400
    s, t = np.meshgrid(np.linspace(0, 1, m), np.linspace(0, 1, m), indexing="ij")
    keep = (s + t <= 1.0).ravel()
    s, t = s.ravel()[keep], t.ravel()[keep]
    for _ in range(6):
        vert = rng.normal(size=(3, 3))
        tri = np.array([[0, 1, 2]])
        samples = vert[0] + s[:, None] * (vert[1] - vert[0]) + t[:, None] * (vert[2] - vert[0])
        pts = rng.normal(size=(40, 3)) * 1.5
        out = np.zeros((len(pts), 7))
        KM.closest_points(pts, vert, tri, 0, out)
        spacing = max(np.linalg.norm(vert[1] - vert[0]), np.linalg.norm(vert[2] - vert[0]),
                      np.linalg.norm(vert[2] - vert[1])) / (m - 1)
        for k, p in enumerate(pts):
            brute = np.min(np.linalg.norm(samples - p, axis=1))
            exact = np.linalg.norm(out[k, :3] - p)
            assert exact <= brute + 1e-12  # the kernel finds the true minimum
            assert brute - exact <= spacing  # and the sampled one is within a grid step
            bary = out[k, 3:6]
            assert np.all(bary >= -1e-12) and abs(bary.sum() - 1.0) < 1e-12
            np.testing.assert_allclose(bary @ vert, out[k, :3], atol=1e-12)
            # the region names the feature the point lies on
            region = int(out[k, 6])
            zero = np.isclose(bary, 0.0, atol=1e-12)
            expected_zeros = {0: 0, 1: 1, 2: 1, 3: 1, 4: 2, 5: 2, 6: 2}[region]
            assert zero.sum() == expected_zeros


@pytest.mark.parametrize("case", ["mesh_wall_rolling", "mesh_wall_vertex_drop"])
def test_verification_case(case):
    records = verification.CASES[case]()
    failed = [r for r in records if not r["passed"]]
    assert not failed, failed


def _box_solver(mesh: bool, n_side=2, seed=2, x=None):
    lo, hi = np.zeros(3), np.array([6e-3, 6e-3, 9e-3])
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    radii = R * rng.uniform(0.9, 1.0, len(g))
    if x is None:
        x = 1.5e-3 + g * 2.3e-3 + rng.uniform(-1e-4, 1e-4, g.shape)
    mat = Material(2500.0, 5e7, 0.3, 0.2, 0.5, name="glass")
    if mesh:
        walls = [MeshWall(v, t, mat) for v, t in box_faces(lo, hi, n=2)]
    else:
        walls = [PlaneWall(lo, (1, 0, 0), mat), PlaneWall(hi, (-1, 0, 0), mat),
                 PlaneWall(lo, (0, 1, 0), mat), PlaneWall(hi, (0, -1, 0), mat),
                 PlaneWall(lo, (0, 0, 1), mat), PlaneWall(hi, (0, 0, -1), mat)]
    return DemSolver(Particles(x, radii, mat), LSD, walls, gravity=(0.5, 0.3, -9.81))


def test_box_of_triangles_matches_box_of_planes():
    # settle in the plane box, then restart both boxes from that packing at rest:
    # a whole settling run is chaotic (round-off differences grow exponentially)
    settle = _box_solver(False)
    dt = settle.stable_dt()
    settle.advance(dt, 120000)
    assert settle.diagnostics()["kinetic_translational"] < 1e-20
    x0 = settle.particles.positions
    out = []
    for mesh in (False, True):
        s = _box_solver(mesh, x=x0)
        s.advance(dt, 20000)
        d = s.diagnostics()
        out.append((s.particles.positions, d["wall_contacts"],
                    np.array([[d[f"wall{k}_force_{a}"] for a in "xyz"] for k in range(6)])))
    (x_p, n_p, f_p), (x_m, n_m, f_m) = out
    weight = np.abs(f_p).max()
    assert n_m == n_p > 4
    assert np.count_nonzero(np.abs(f_p[:4]).max(axis=1) > 1e-3 * weight) >= 2  # side walls load
    np.testing.assert_allclose(f_m, f_p, rtol=0, atol=1e-6 * weight)
    np.testing.assert_allclose(x_m, x_p, rtol=0, atol=1e-9 * R)


def _l_corner():
    """Floor z = 0 (x > 0) and wall x = 0 (z > 0), sharing the edge along y."""
    v = np.array([[0, -5e-3, 0], [0, 5e-3, 0], [5e-3, -5e-3, 0], [5e-3, 5e-3, 0],
                  [0, -5e-3, 5e-3], [0, 5e-3, 5e-3]], dtype=float)
    t = np.array([[0, 2, 3], [0, 3, 1], [0, 1, 5], [0, 5, 4]])
    return v, t


def test_concave_corner_gives_two_contacts():
    v, t = _l_corner()
    x = [[0.99 * R, 0.3e-3, 0.98 * R]]
    c_mesh = DemSolver(Particles(x, R, GLASS), LSD, [MeshWall(v, t, GLASS)]).contacts()
    c_plane = DemSolver(Particles(x, R, GLASS), LSD,
                        [PlaneWall((0, 0, 0), (0, 0, 1), GLASS),
                         PlaneWall((0, 0, 0), (1, 0, 0), GLASS)]).contacts()
    assert len(c_mesh) == 2
    order = np.argsort(c_mesh.normal[:, 0])  # floor first, as the planes
    np.testing.assert_allclose(c_mesh.normal[order], c_plane.normal, atol=1e-14)
    np.testing.assert_allclose(c_mesh.force[order], c_plane.force, rtol=0, atol=1e-12 * 0.2)
    assert set(c_mesh.triangle.tolist()) <= {0, 1, 2, 3}
    assert np.all(c_plane.triangle == -1)


def test_convex_edge_gives_one_contact():
    v, t = _l_corner()
    # the same surface seen from outside: the sphere sits over the ridge y-axis edge
    x = [[-0.5 * R, 0.0, -0.5 * R]]
    c = DemSolver(Particles(x, R, GLASS), LSD, [MeshWall(v, t, GLASS)]).contacts()
    assert len(c) == 1
    np.testing.assert_allclose(c.normal[0], [-math.sqrt(0.5), 0, -math.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(c.overlap[0], R - math.sqrt(0.5) * R, rtol=1e-12)


def _piston(kind: str):
    u = 0.2
    if kind == "plane":
        wall = PlaneWall((0, 0, 0), (1, 0, 0), GLASS, velocity=(u, 0, 0))
    else:
        v, t = rectangle_mesh((0, -4e-3, -4e-3), (0, 8e-3, 0), (0, 0, 8e-3), 3, 3)
        wall = MeshWall(v, t, GLASS, velocity=(u, 0, 0))
    s = DemSolver(Particles([[1.5 * R, 0, 0]], R, GLASS), LSD, [wall])
    s.advance(0.5 * s.stable_dt(), 20000)
    return s, wall


def test_moving_piston_pushes_as_a_moving_plane():
    sp, _ = _piston("plane")
    sm, wall = _piston("mesh")
    vp = sp.particles.velocities[0]
    vm = sm.particles.velocities[0]
    assert vp[0] > 0.2  # the sphere was hit and leaves faster than the piston
    np.testing.assert_allclose(vm, vp, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sm.particles.positions, sp.particles.positions, atol=1e-15)
    # the mesh moved with the prescribed velocity
    np.testing.assert_allclose(wall.vertices[:, 0], sm.time * 0.2, rtol=1e-12)
    np.testing.assert_allclose(wall.vertex_velocities, [[0.2, 0, 0]] * wall.n_vertices)
    dp, dm = sp.diagnostics(), sm.diagnostics()
    assert dm["work_walls"] == pytest.approx(dp["work_walls"], rel=1e-9)
    assert dm["energy_balance"] == pytest.approx(dp["energy_balance"], rel=1e-9)


def test_rotating_mesh_is_rigid_and_drags_a_sphere():
    v, t = rectangle_mesh((-5e-3, -5e-3, 0), (10e-3, 0, 0), (0, 10e-3, 0), 4, 4)
    omega = 2.0
    wall = MeshWall(v, t, GLASS, angular_velocity=(0, 0, omega), centre=(0, 0, 0))
    s = DemSolver(Particles([[2e-3, 0, 0.999 * R]], R, GLASS), LSD, [wall],
                  gravity=(0, 0, -9.81))
    dt = 0.5 * s.stable_dt()
    s.advance(dt, 20000)
    ang = omega * s.time
    rot = np.array([[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0],
                    [0, 0, 1]])
    np.testing.assert_allclose(wall.vertices, v @ rot.T, atol=1e-15)
    # friction at the contact drags the sphere along the wall velocity w x r (+y here);
    # once it rolls without slip, a solid sphere on a belt moves at 2/7 of the belt speed
    vel = s.particles.velocities[0]
    assert vel[1] == pytest.approx(2.0 / 7.0 * omega * 2e-3, rel=0.05)
    assert abs(vel[0]) < 0.2 * vel[1]


def test_driven_vertices_enter_the_contact():
    v, t = rectangle_mesh((-5e-3, -5e-3, 0), (10e-3, 0, 0), (0, 10e-3, 0), 2, 2)
    wall = MeshWall(v, t, GLASS)
    s = DemSolver(Particles([[0, 0, 0.999 * R]], R, GLASS), LSD, [wall],
                  gravity=(0, 0, -9.81))
    belt = np.tile([0.05, 0.0, 0.0], (len(v), 1))
    wall.set_motion(vertices=v, vertex_velocities=belt)
    dt = 0.5 * s.stable_dt()
    for _ in range(40):  # the coupler pattern: reset the surface every chunk
        s.advance(dt, 200)
        wall.set_motion(vertices=v, vertex_velocities=belt)
    # dragged by the belt until it rolls without slip: 2/7 of the belt speed
    assert s.particles.velocities[0, 0] == pytest.approx(2.0 / 7.0 * 0.05, rel=1e-3)
    np.testing.assert_allclose(wall.vertices, v)


def test_bitwise_restart_with_mesh_walls():
    def build():
        s = _box_solver(True)
        piston = MeshWall(*rectangle_mesh((0, 0, 11e-3), (8e-3, 0, 0), (0, 8e-3, 0), 2, 2),
                          GLASS, velocity=(0, 0, -0.05))
        return DemSolver(Particles(s.particles.positions, s.particles.radii, GLASS), LSD,
                         [*s.walls, piston], gravity=(0, 0, -9.81))
    a = build()
    dt = 0.5 * a.stable_dt()
    a.advance(dt, 3000)
    st = a.state()
    a.advance(dt, 3000)
    b = build()
    b.load_state(st)
    b.advance(dt, 3000)
    assert a.lists.n_builds > 2
    for k in ("positions", "velocities", "angular_velocities", "forces"):
        np.testing.assert_array_equal(getattr(a.particles, k), getattr(b.particles, k))
    np.testing.assert_array_equal(a.meshes.arrays.vert, b.meshes.arrays.vert)
    assert a.diagnostics() == b.diagnostics()


def test_contacts_and_diagnostics_name_walls_in_user_order(tmp_path):
    v, t = rectangle_mesh((-5e-3, -5e-3, 0), (10e-3, 0, 0), (0, 10e-3, 0), 2, 2)
    walls = [MeshWall(v, t, GLASS), PlaneWall((3e-3, 0, 0), (-1, 0, 0), GLASS)]
    s = DemSolver(Particles([[2.01e-3, 0.4e-3, 0.99 * R], [-2e-3, 0, 0.99 * R]], R, GLASS),
                  LSD, walls)
    c = s.contacts()
    assert sorted(c.j.tolist()) == [-2, -1, -1]
    mesh_rows = c.j == -1
    assert np.all(c.triangle[mesh_rows] >= 0) and np.all(c.triangle[~mesh_rows] == -1)
    assert np.all(c.point[mesh_rows, 2] == 0.0)
    d = s.diagnostics()
    fz = c.force[mesh_rows, 2].sum()
    assert d["wall0_force_z"] == pytest.approx(-fz, rel=1e-12)
    assert d["wall1_force_x"] == pytest.approx(-c.force[c.j == -2, 0].sum(), rel=1e-12)
    assert d["wall_contacts"] == 3
    paths = s.write_output(tmp_path / "frame")
    assert [p.name for p in paths] == ["frame.vtu", "frame_wall0.vtu"]
    m = meshio.read(paths[1])
    assert m.cells_dict["triangle"].shape == (8, 3)


def test_from_file_round_trip(tmp_path):
    v, t = rectangle_mesh((0, 0, 0), (1e-2, 0, 0), (0, 1e-2, 0), 2, 3)
    path = tmp_path / "plate.stl"
    meshio.Mesh(v, [("triangle", t)]).write(path)
    wall = MeshWall.from_file(path, GLASS)
    assert wall.n_triangles == len(t)
    lines = tmp_path / "lines.vtu"
    meshio.Mesh(v, [("line", np.array([[0, 1]]))]).write(lines)
    with pytest.raises(DemInputError, match="no triangle cells"):
        MeshWall.from_file(lines, GLASS)


def test_bad_input():
    v, t = rectangle_mesh((0, 0, 0), (1e-2, 0, 0), (0, 1e-2, 0), 1, 1)
    with pytest.raises(DemInputError, match=r"triangle 1 = \[0, 3, 9\] has a vertex index"):
        MeshWall(v, [[0, 1, 2], [0, 3, 9]], GLASS)
    with pytest.raises(DemInputError, match="triangle 1 .* repeats a vertex"):
        MeshWall(v, [[0, 1, 2], [0, 3, 3]], GLASS)
    collinear = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0.0]])
    with pytest.raises(DemInputError, match="triangle 0 .* degenerate"):
        MeshWall(collinear, [[0, 1, 2], [0, 1, 3]], GLASS)
    bad = v.copy()
    bad[2, 1] = np.nan
    with pytest.raises(DemInputError, match=r"vertices\[2\]"):
        MeshWall(bad, t, GLASS)
    with pytest.raises(DemInputError, match="material"):
        MeshWall(v, t, "glass")
    with pytest.raises(DemInputError, match="periodic"):
        DemSolver(Particles([[5e-3, 5e-3, 2e-3]], R, GLASS), LSD, [MeshWall(v, t, GLASS)],
                  domain=Domain((0, 0, 0), (0.1, 0.1, 0.1), (True, False, False)))
    moving = MeshWall(v, t, GLASS, velocity=(0, 0, 1))
    with pytest.raises(DemInputError, match="set_motion"):
        moving.set_motion(vertices=v)
    with pytest.raises(DemInputError, match="4 vertices"):
        MeshWall(v, t, GLASS).set_motion(vertex_velocities=np.zeros((3, 3)))


def test_candidate_list_matches_brute_force():
    # a bumpy surface of 3200 triangles and particles scattered above and below it
    v, t = rectangle_mesh((-0.02, -0.02, 0), (0.04, 0, 0), (0, 0.04, 0), 40, 40)
    v[:, 2] = 1e-3 * np.sin(300 * v[:, 0]) * np.cos(200 * v[:, 1])
    rng = np.random.default_rng(5)
    x = np.stack([rng.uniform(-0.025, 0.025, 300), rng.uniform(-0.025, 0.025, 300),
                  rng.uniform(-4e-3, 4e-3, 300)], 1)
    keep = [0]
    for k in range(1, len(x)):
        if np.min(np.linalg.norm(x[keep] - x[k], axis=1)) > 2.1 * R:
            keep.append(k)
    x = x[keep]
    out = np.zeros((len(x), 7))
    dist = np.empty((len(x), len(t)))
    for q in range(len(t)):
        KM.closest_points(x, v, t, q, out)
        dist[:, q] = np.linalg.norm(out[:, :3] - x, axis=1)
    s = DemSolver(Particles(x, R, GLASS), LSD, [MeshWall(v, t, GLASS)], max_initial_overlap=1.0,
                  max_overlap=1.0, reorder_every=0)
    ml = s.meshes.list
    for i in range(len(x)):
        got = ml.cols[ml.start[i]:ml.start[i + 1]]
        want = np.flatnonzero(dist[i] < R + s.skin)
        np.testing.assert_array_equal(got, want)
    assert 0 < ml.start[-1] < 0.05 * len(x) * len(t)


def test_bitwise_identical_for_one_and_two_threads_with_rolling_history(monkeypatch):
    import numba

    import dem
    from dem import HertzMindlin

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 Numba threads")
    monkeypatch.setattr(dem.solver, "PARALLEL_MIN_PARTICLES", 0)
    mat = Material(2500.0, 5e7, 0.3, 0.3, 0.5, rolling_friction=0.05, name="glass")
    box = _box_solver(True)
    drum = MeshWall(*rectangle_mesh((0, 0, 8e-3), (6e-3, 0, 0), (0, 6e-3, 0), 3, 3), mat,
                    angular_velocity=(0, 0, 3.0), velocity=(0, 0, -0.02))
    out = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        s = DemSolver(Particles(box.particles.positions, box.particles.radii, mat),
                      HertzMindlin(rolling="epsd"), [*box.walls, drum], gravity=(0, 0, -9.81),
                      reorder_every=2)
        s.advance(0.5 * s.stable_dt(), 6000)
        out.append((s.particles.positions, s.particles.angular_velocities,
                    s.meshes.list.roll.copy(), s.diagnostics()))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert np.any(out[0][2] != 0.0)  # the rolling history of mesh contacts is in use
    for a, b in zip(out[0][:3], out[1][:3], strict=True):
        np.testing.assert_array_equal(a, b)
    assert out[0][3] == out[1][3]
