"""Surface: boundary topology, current coordinates and consistent nodal forces."""

import numpy as np
import pytest
import skfem

from fem import ElasticBody, ElasticMaterial, FemInputError, box_mesh
from fem.surface import shape_functions

MAT = ElasticMaterial(1e7, 0.3, 1000.0)


def make(element, order, divisions=2):
    dim = 3 if element in ("tet", "hex") else 2
    mesh = box_mesh((1.0,) * dim, (divisions,) * dim, element)
    return ElasticBody(mesh, MAT, order=order)


@pytest.mark.parametrize(("element", "order", "per_face"), [
    ("tet", 1, 1), ("tet", 2, 4), ("hex", 1, 2), ("tri", 1, 1), ("tri", 2, 2), ("quad", 1, 1),
])
def test_surface_closes_the_body_with_outward_normals(element, order, per_face):
    body = make(element, order)
    s = body.surface()
    n_bf = body.mesh.boundary_facets().size
    assert s.facets.shape == (per_face * n_bf, body.dim)
    np.testing.assert_array_equal(s.vertices, body.nodes.T[s.node_ids])
    x = s.vertices[s.facets]
    centre = x.mean(axis=1) - 0.5
    normals = s.normals()
    # unit box: outward means away from the centre
    assert np.all(np.einsum("ij,ij->i", normals, centre) > 0)
    # divergence theorem: sum of n dA over the closed surface is zero, int x . n dA = dim * V
    if body.dim == 3:
        area_n = 0.5 * np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    else:
        t = x[:, 1] - x[:, 0]
        area_n = np.stack([t[:, 1], -t[:, 0]], axis=1)
    np.testing.assert_allclose(area_n.sum(axis=0), 0.0, atol=1e-14)
    assert np.einsum("ij,ij->", x.mean(axis=1), area_n) == pytest.approx(body.dim, rel=1e-13)


def test_surface_follows_displacement_and_velocity_and_reuses_topology():
    body = make("tet", 2)
    rng = np.random.default_rng(0)
    u = 1e-3 * rng.normal(size=body.displacement.shape)
    v = rng.normal(size=body.velocity.shape)
    body.displacement = u
    body.velocity = v
    s1 = body.surface()
    np.testing.assert_array_equal(s1.vertices, body.nodes.T[s1.node_ids] + u[s1.node_ids])
    np.testing.assert_array_equal(s1.velocities, v[s1.node_ids])
    s2 = body.surface()
    assert s2.facets is s1.facets  # topology computed once


@pytest.mark.parametrize(("element", "order"), [("tet", 1), ("tet", 2), ("hex", 1),
                                                 ("tri", 2), ("quad", 1)])
def test_point_loads_at_quadrature_points_reproduce_consistent_traction(element, order):
    """Uniform traction sampled at exact quadrature points of every flat facet gives the
    same nodal loads as apply_traction (int N_i t dA): loads are consistent, not lumped
    (for P2 the corner nodes of a face get zero from a uniform traction on a flat face)."""
    body = make(element, order)
    dim = body.dim
    t = np.array([1.0, -2.0, 0.5][:dim]) * 1e3
    body.apply_traction("right", t)
    expected = body.external_force()
    s = body.surface()
    right = np.flatnonzero(np.all(np.isclose(s.vertices[s.facets][:, :, 0], 1.0), axis=1))
    x = s.vertices[s.facets[right]]
    if dim == 3:
        # degree-2-exact rule on triangles: edge midpoints, weights area/3
        bary = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]])
        area = 0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), axis=1)
        weights = np.repeat(area / 3.0, 3)
    else:
        g = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)
        bary = np.stack([1 - g, g], axis=1)
        weights = np.repeat(np.linalg.norm(x[:, 1] - x[:, 0], axis=1) / 2.0, 2)
    points = np.einsum("qk,fkd->fqd", bary, x).reshape(-1, dim)
    facets = np.repeat(right, bary.shape[0])
    forces = weights[:, None] * t[None, :]
    nodal = s.nodal_forces(facets, points, forces)
    np.testing.assert_allclose(nodal, expected, atol=1e-12 * np.abs(expected).max())
    if order == 2 and dim == 3:
        corner = np.isclose(body.nodes[0], 1.0)[: body.n_vertices]
        np.testing.assert_allclose(nodal[: body.n_vertices][corner], 0.0, atol=1e-9)


def test_p1_nodal_forces_are_barycentric_weights():
    body = make("tet", 1)
    s = body.surface()
    k = 5
    lam = np.array([0.2, 0.3, 0.5])
    point = lam @ s.vertices[s.facets[k]]
    f = np.array([[1.0, 2.0, 3.0]])
    nodal = s.nodal_forces(np.array([k]), point[None, :], f)
    for j, vertex in enumerate(s.facets[k]):
        np.testing.assert_allclose(nodal[s.node_ids[vertex]], lam[j] * f[0], rtol=1e-14)
    assert np.count_nonzero(np.abs(nodal).sum(axis=1)) == 3


def test_reference_coordinates_invert_curved_p2_faces():
    body = make("tet", 2)
    rng = np.random.default_rng(2)
    body.displacement = 5e-3 * rng.normal(size=body.displacement.shape)
    s = body.surface()
    topo = s._topo
    facets = rng.integers(0, len(s.facets), 100)
    lam = rng.dirichlet(np.ones(3), 100)
    xi = np.einsum("mk,mkp->mp", lam, topo.sub_ref[facets])
    n, _ = shape_functions("tri6", xi)
    points = np.einsum("mk,mkd->md", n, s.vertices[topo.parent_nodes[topo.sub_parent[facets]]])
    np.testing.assert_allclose(s.reference_coordinates(facets, points), xi, atol=1e-12)


def test_shape_function_derivatives_match_finite_differences():
    rng = np.random.default_rng(4)
    for kind, pdim in (("seg2", 1), ("seg3", 1), ("tri3", 2), ("tri6", 2), ("quad4", 2)):
        xi = rng.uniform(0.1, 0.4, (5, pdim))
        n, dn = shape_functions(kind, xi)
        np.testing.assert_allclose(n.sum(axis=1), 1.0, rtol=1e-14)
        h = 1e-6
        for a in range(pdim):
            e = np.zeros(pdim)
            e[a] = h
            fd = (shape_functions(kind, xi + e)[0] - shape_functions(kind, xi - e)[0]) / (2 * h)
            np.testing.assert_allclose(dn[:, :, a], fd, atol=1e-8)


def test_nodal_forces_bad_input():
    s = make("tet", 1).surface()
    with pytest.raises(FemInputError, match="must both have shape"):
        s.nodal_forces(np.array([0, 1]), np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(FemInputError, match="outside"):
        s.nodal_forces(np.array([10**6]), np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(FemInputError, match="NaN or inf"):
        s.nodal_forces(np.array([0]), np.zeros((1, 3)), np.full((1, 3), np.nan))
    assert not np.any(s.nodal_forces(np.zeros(0, dtype=int), np.zeros((0, 3)),
                                      np.zeros((0, 3))))


def test_surface_of_hand_built_hex_mesh():
    m = skfem.MeshHex1.init_tensor(np.linspace(0, 1, 3), np.linspace(0, 2, 2),
                                   np.linspace(0, 1, 2))
    s = ElasticBody(m, MAT).surface()
    assert s.triangles.shape == (2 * m.boundary_facets().size, 3)


@pytest.mark.parametrize(("element", "order"), [("tet", 2), ("hex", 1)])
def test_uniform_pressure_through_point_loads_gives_uniform_stress(element, order):
    """Point loads at quadrature points of the top face, through nodal_forces and
    apply_nodal_forces, give the exact uniform stress sigma_zz = -p (1e-10); lumping
    the same loads equally on the face nodes would not (checked for P2)."""
    body = make(element, order)
    for c in range(3):
        body.fix(lambda x, c=c: np.isclose(x[c], 0.0), components=c)
    p = 2e4
    s = body.surface()
    top = np.flatnonzero(np.all(np.isclose(s.vertices[s.facets][:, :, 2], 1.0), axis=1))
    x = s.vertices[s.facets[top]]
    bary = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]])
    area = 0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), axis=1)
    points = np.einsum("qk,fkd->fqd", bary, x).reshape(-1, 3)
    forces = np.zeros_like(points)
    forces[:, 2] = -p * np.repeat(area / 3.0, 3)
    body.apply_nodal_forces(s.nodal_forces(np.repeat(top, 3), points, forces))
    body.solve()
    sig = body.stress("quadrature")
    expected = np.zeros((3, 3))
    expected[2, 2] = -p
    assert np.abs(sig - expected).max() < 1e-10 * p
    if order == 2:
        lumped = np.zeros((body.n_nodes, 3))
        face = np.flatnonzero(np.isclose(body.nodes[2], 1.0))
        lumped[face, 2] = -p / face.size
        body.apply_nodal_forces(lumped)
        body.solve()
        assert np.abs(body.stress("quadrature") - expected).max() > 1e-2 * p
