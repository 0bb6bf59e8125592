"""Meshes: box_mesh, load_mesh and the degenerate-element check."""

import meshio
import numpy as np
import pytest
import skfem

from fem import DegenerateMeshError, FemInputError, box_mesh, check_mesh, load_mesh
from fem.mesh import pair_ids


@pytest.mark.parametrize(("element", "cls", "n_vertices"), [
    ("hex", skfem.MeshHex1, 4 * 3 * 2), ("tet", skfem.MeshTet1, 4 * 3 * 2),
])
def test_box_mesh_3d(element, cls, n_vertices):
    m = box_mesh((3.0, 2.0, 1.0), (3, 2, 1), element, origin=(1.0, 0.0, -1.0))
    assert type(m) is cls
    assert m.p.shape == (3, n_vertices)
    np.testing.assert_allclose(m.p.min(axis=1), [1.0, 0.0, -1.0])
    np.testing.assert_allclose(m.p.max(axis=1), [4.0, 2.0, 0.0])
    assert set(m.boundaries) == {"left", "right", "bottom", "top", "front", "back"}
    left = m.facets[:, m.boundaries["left"]]
    np.testing.assert_allclose(m.p[0, left], 1.0)


def test_box_mesh_2d_tags_and_shape():
    m = box_mesh((2.0, 1.0), (4, 2), "quad")
    assert type(m) is skfem.MeshQuad1 and m.t.shape == (4, 8)
    assert set(m.boundaries) == {"left", "right", "bottom", "top"}


@pytest.mark.parametrize(("args", "fragment"), [
    (((1.0, 1.0, 1.0), (2, 2), "hex"), "divisions=[2, 2] must have 3 entries"),
    (((1.0, -1.0), (2, 2), "quad"), "must be finite and positive"),
    (((1.0, 1.0), (2, 0), "quad"), "must be integers >= 1"),
    (((1.0, 1.0), (2, 2), "tet"), "element='tet' is not one of ('quad', 'tri')"),
    (((1.0,), (2,), "quad"), "must have 2 or 3 entries"),
])
def test_box_mesh_bad_input(args, fragment):
    with pytest.raises(FemInputError) as info:
        box_mesh(*args)
    assert fragment in str(info.value)


def test_mixed_orientation_tets_are_accepted():
    m = box_mesh((1.0, 1.0, 1.0), (2, 2, 2), "tet")
    det = m._mapping().detDF(np.zeros((3, 1)))[:, 0]
    assert np.any(det > 0) and np.any(det < 0)  # init_tensor mixes orientations
    check_mesh(m)


def test_zero_volume_tet_is_rejected():
    m = box_mesh((1.0, 1.0, 1.0), (1, 1, 1), "tet")
    p = m.p.copy()
    t = m.t.copy()
    # make element 0 flat: move its 4th vertex into the plane of the other three
    a, b, c, d = t[:, 0]
    p = np.hstack([p, (p[:, a] + p[:, b] + p[:, c])[:, None] / 3.0])
    t[3, 0] = p.shape[1] - 1
    with pytest.raises(DegenerateMeshError) as info:
        check_mesh(skfem.MeshTet1(p, t))
    assert "element 0" in str(info.value)


def test_tangled_hex_is_rejected():
    m = box_mesh((1.0, 1.0, 1.0), (1, 1, 1), "hex")
    p = m.p.copy()
    corner = int(np.argmin(np.linalg.norm(p - 1.0, axis=0)))
    p[:, corner] = [-0.8, -0.8, -0.8]  # pull (1,1,1) through the element
    with pytest.raises(DegenerateMeshError):
        check_mesh(skfem.MeshHex1(p, m.t))


def test_load_mesh_round_trip(tmp_path):
    m = box_mesh((1.0, 2.0, 1.0), (2, 2, 1), "tet")
    path = tmp_path / "box.vtu"
    meshio.Mesh(m.p.T, [("tetra", m.t.T)]).write(path)
    loaded = load_mesh(path)
    assert type(loaded) is skfem.MeshTet1
    np.testing.assert_array_equal(loaded.t, m.t)
    np.testing.assert_allclose(loaded.p, m.p)


def test_load_mesh_rejects_flat_element(tmp_path):
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    path = tmp_path / "flat.vtu"
    meshio.Mesh(p, [("tetra", np.array([[0, 1, 2, 3]]))]).write(path)
    with pytest.raises(DegenerateMeshError):
        load_mesh(path)


def test_load_mesh_missing_file(tmp_path):
    with pytest.raises(FemInputError, match="is not a file"):
        load_mesh(tmp_path / "nope.msh")


def test_pair_ids_finds_edges_in_any_order():
    m = box_mesh((1.0, 1.0, 1.0), (1, 1, 1), "tet")
    ids = np.array([3, 0, 5])
    pairs = m.edges[::-1, ids]
    np.testing.assert_array_equal(pair_ids(m.edges, pairs), ids)


def test_load_mesh_2d_with_planar_3d_points(tmp_path):
    m = box_mesh((1.0, 1.0), (2, 2), "tri")
    p3 = np.hstack([m.p.T, np.zeros((m.p.shape[1], 1))])
    path = tmp_path / "tri.vtu"
    meshio.Mesh(p3, [("triangle", m.t.T)]).write(path)
    loaded = load_mesh(path)
    assert type(loaded) is skfem.MeshTri1 and loaded.dim() == 2
