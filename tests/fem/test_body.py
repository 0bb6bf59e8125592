"""ElasticBody: statics against closed forms, bad input, dynamics, restart and output."""

import math

import meshio
import numpy as np
import pytest
import scipy.linalg

from coupling.interface import Advancing, Solver, Writing
from fem import (
    DivergenceError,
    ElasticBody,
    ElasticMaterial,
    FemInputError,
    SingularStiffnessError,
    TimeStepError,
    box_mesh,
)

STEEL = ElasticMaterial(2e11, 0.3, 7800.0)


def bar(element="hex", order=1, integrator="static", divisions=(6, 2, 2), **kw):
    mesh = box_mesh((1.0, 0.2, 0.2), divisions, element)
    return ElasticBody(mesh, STEEL, order=order, integrator=integrator, **kw)


def test_protocols_of_the_scheduler():
    body = bar(integrator="newmark")
    assert isinstance(body, Solver) and isinstance(body, Advancing)
    assert isinstance(body, Writing)
    assert body.fixed_dt is None and body.time == 0.0
    assert body.stable_dt() == math.inf


@pytest.mark.parametrize(("element", "order"), [("hex", 1), ("tet", 1), ("tet", 2)])
def test_uniaxial_tension_matches_hooke(element, order):
    """Bar with symmetry supports under end traction: u_x(L) = sigma L / E exactly."""
    body = bar(element, order)
    for c in range(3):
        body.fix(lambda x, c=c: np.isclose(x[c], 0.0), components=c)
    sigma = 1e8
    body.apply_traction("right", (sigma, 0.0, 0.0))
    u = body.solve()
    right = np.isclose(body.nodes[0], 1.0)
    np.testing.assert_allclose(u[right, 0], sigma / STEEL.youngs_modulus, rtol=1e-12)
    # lateral contraction -nu sigma / E * y at y = 0.2
    top = np.isclose(body.nodes[1], 0.2)
    np.testing.assert_allclose(u[top, 1], -0.3 * sigma / 2e11 * 0.2, rtol=1e-11)
    # reaction forces balance the applied load: sum r = -sigma * A
    d = body.diagnostics()
    assert d["reaction_force_x_N"] == pytest.approx(-sigma * 0.04, rel=1e-12)
    # strain energy = external work = sigma^2 / (2E) V
    assert d["strain_energy_J"] == pytest.approx(sigma**2 / (2 * 2e11) * 0.04, rel=1e-11)
    assert d["external_work_J"] == pytest.approx(d["strain_energy_J"], rel=1e-11)


def test_p2_node_ordering_vertices_then_edge_midpoints():
    body = bar("tet", 2, divisions=(2, 1, 1))
    m = body.mesh
    np.testing.assert_array_equal(body.nodes[:, : body.n_vertices], m.p)
    np.testing.assert_allclose(body.nodes[:, body.n_vertices:], m.p[:, m.edges].mean(axis=1))
    assert body.displacement.shape == (body.n_vertices + m.edges.shape[1], 3)


def test_p2_2d_midnodes_on_facets():
    mesh = box_mesh((1.0, 1.0), (2, 2), "tri")
    body = ElasticBody(mesh, STEEL, order=2)
    np.testing.assert_allclose(body.nodes[:, body.n_vertices:],
                               mesh.p[:, mesh.facets].mean(axis=1))


def test_body_force_gravity_total_reaction():
    body = bar("tet", 2)
    body.fix("left")
    g = 9.81
    body.apply_body_force((0.0, 0.0, -STEEL.density * g))
    body.solve()
    weight = STEEL.density * 0.04 * g
    assert body.diagnostics()["reaction_force_z_N"] == pytest.approx(weight, rel=1e-10)
    assert body.total_mass == pytest.approx(STEEL.density * 0.04, rel=1e-12)


def test_unconstrained_static_solve_names_free_modes():
    body = bar()
    body.apply_traction("right", (1e6, 0.0, 0.0))
    with pytest.raises(SingularStiffnessError) as info:
        body.solve()
    msg = str(info.value)
    assert "6 rigid-body mode(s) free" in msg and "body.fix" in msg


def test_partly_constrained_static_solve_is_singular():
    body = bar()
    body.fix("left", components=0)  # y, z translations and rotation about x stay free
    with pytest.raises(SingularStiffnessError) as info:
        body.solve()
    assert "3 rigid-body mode(s) free" in str(info.value)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"order": 3}, "order=3 is not 1 or 2"),
    ({"order": 2}, "order=2 is not available on hex meshes"),
    ({"integrator": "euler"}, "integrator='euler' is not one of"),
    ({"rayleigh": (-1.0, 0.0)}, "must be finite and >= 0"),
])
def test_bad_constructor_arguments(kwargs, fragment):
    mesh = box_mesh((1.0, 1.0, 1.0), (1, 1, 1), "hex")
    with pytest.raises(FemInputError) as info:
        ElasticBody(mesh, STEEL, **kwargs)
    assert fragment in str(info.value)


def test_bad_loads_and_selections():
    body = bar(integrator="newmark")
    with pytest.raises(FemInputError, match=r"forces has shape \(3, 3\); expected"):
        body.apply_nodal_forces(np.zeros((3, 3)))
    f = np.zeros((body.n_nodes, 3))
    f[5, 1] = np.nan
    with pytest.raises(FemInputError, match="NaN or inf \\(first at node 5\\)"):
        body.apply_nodal_forces(f)
    with pytest.raises(FemInputError, match="selects no node"):
        body.fix(lambda x: x[0] > 10.0)
    with pytest.raises(FemInputError, match="is not a boundary tag"):
        body.fix("nowhere")
    with pytest.raises(FemInputError, match="components"):
        body.fix("left", components=3)
    with pytest.raises(FemInputError, match="traction has shape"):
        body.apply_traction("right", (1.0, 2.0))
    with pytest.raises(FemInputError, match="NaN or inf"):
        body.apply_traction("right", (np.nan, 0.0, 0.0))
    with pytest.raises(FemInputError, match="selects no boundary facet"):
        body.apply_traction(lambda x: x[0] > 5.0, (1.0, 0.0, 0.0))
    with pytest.raises(TimeStepError, match="dt=-1.0 must be positive"):
        body.step(-1.0)


def test_stable_dt_matches_dense_eigenvalue_and_is_enforced():
    body = bar("tet", 1, integrator="central", divisions=(3, 1, 1))
    body.fix("left")
    free = ~body._constrained
    m = body.lumped_mass[free]
    k = body.stiffness.toarray()[np.ix_(free, free)]
    lam = scipy.linalg.eigh(k, np.diag(m), eigvals_only=True)[-1]
    assert body.stable_dt() == pytest.approx(2.0 / math.sqrt(lam), rel=1e-9)
    assert body.stable_dt() <= 2.0 / math.sqrt(lam)
    with pytest.raises(TimeStepError, match="above the central-difference stability limit"):
        body.step(1.01 * body.stable_dt())


def test_large_mesh_stable_dt_uses_lanczos_and_is_safe():
    body = bar("hex", 1, integrator="central", divisions=(12, 3, 3))
    body.fix("left")
    free = ~body._constrained
    m = body.lumped_mass[free]
    k = body.stiffness.toarray()[np.ix_(free, free)]
    lam = scipy.linalg.eigh(k, np.diag(m), eigvals_only=True)[-1]
    ratio = body.stable_dt() / (2.0 / math.sqrt(lam))
    assert 1.0 - 1e-5 < ratio <= 1.0
    # reproducible bitwise in a fresh body (a restarted run must pick the same dt)
    again = bar("hex", 1, integrator="central", divisions=(12, 3, 3))
    again.fix("left")
    assert again.stable_dt() == body.stable_dt()


def test_rayleigh_damping_dissipates_energy_and_shrinks_stable_dt():
    undamped = bar("hex", 1, integrator="central")
    damped = bar("hex", 1, integrator="central", rayleigh=(10.0, 1e-7))
    for b in (undamped, damped):
        b.fix("left")
    assert damped.stable_dt() < undamped.stable_dt()
    omega = 2.0 / undamped.stable_dt()
    xi = 0.5 * (10.0 / omega + 1e-7 * omega)
    assert damped.stable_dt() == pytest.approx(
        undamped.stable_dt() * (math.sqrt(1 + xi * xi) - xi), rel=1e-12)
    for integ in ("newmark", "central"):
        b = bar("hex", 1, integrator=integ, rayleigh=(200.0, 0.0))
        b.fix("left")
        u0 = np.zeros((b.n_nodes, 3))
        u0[:, 0] = 1e-5 * b.nodes[0]
        b.displacement = u0
        e0 = b.diagnostics()["strain_energy_J"]
        dt = 0.9 * b.stable_dt() if integ == "central" else 1e-5
        b.advance(dt, 400)
        d = b.diagnostics()
        assert d["strain_energy_J"] + d["kinetic_energy_J"] < 0.8 * e0


@pytest.mark.parametrize("integrator", ["newmark", "central", "static"])
def test_restart_is_bitwise(integrator):
    def build():
        b = bar("tet", 2 if integrator == "newmark" else 1, integrator=integrator)
        b.fix("left")
        b.apply_traction("right", (0.0, 1e6, 0.0))
        return b

    rng = np.random.default_rng(3)
    forces = [rng.normal(size=(build().n_nodes, 3)) for _ in range(6)]
    ref = build()
    dt = 0.9 * ref.stable_dt() if integrator == "central" else 1e-5
    for k in range(6):
        ref.apply_nodal_forces(forces[k])
        ref.step(dt)
        if k == 2:
            saved = ref.state()
    other = build()
    other.load_state(saved)
    for k in range(3, 6):
        other.apply_nodal_forces(forces[k])
        other.step(dt)
    assert other.time == ref.time and other.n_steps == ref.n_steps == 6
    np.testing.assert_array_equal(other.displacement, ref.displacement)
    np.testing.assert_array_equal(other.velocity, ref.velocity)
    assert other.diagnostics() == ref.diagnostics()


def test_load_state_checks_constraints_and_shapes():
    a = bar(integrator="newmark")
    a.fix("left")
    b = bar(integrator="newmark")
    with pytest.raises(FemInputError, match="differs from this body's constraints"):
        b.load_state(a.state())
    c = bar(integrator="newmark", divisions=(3, 1, 1))
    with pytest.raises(FemInputError, match="load into a body built on the same mesh"):
        c.load_state(a.state())


def test_divergence_is_raised_not_nan_and_state_kept():
    body = bar("tet", 1, integrator="central", check_dt=False)
    body.fix("left")
    rng = np.random.default_rng(0)
    body.displacement = 1e-6 * rng.normal(size=body.displacement.shape)
    dt = 1.1 * body.stable_dt()
    with pytest.raises(DivergenceError) as info:
        body.advance(dt, 5000)
    assert "diverged" in str(info.value) and "stable limit" in str(info.value)
    assert np.all(np.isfinite(body.displacement))
    assert body.n_steps < 5000


def test_static_integrator_steps_follow_the_load():
    body = bar("hex", 1, integrator="static")
    body.fix("left")
    f = np.zeros((body.n_nodes, 3))
    tip = np.flatnonzero(np.isclose(body.nodes[0], 1.0))
    f[tip, 2] = 1e3 / tip.size
    body.apply_nodal_forces(f)
    body.step(0.1)
    u1 = body.displacement.copy()
    body.apply_nodal_forces(2 * f)
    body.step(0.1)
    np.testing.assert_allclose(body.displacement, 2 * u1, rtol=1e-10, atol=1e-20)
    np.testing.assert_allclose(body.velocity, u1 / 0.1, rtol=1e-10, atol=1e-20)
    assert body.time == pytest.approx(0.2)


def test_newmark_step_reuses_the_factorisation(monkeypatch):
    import scipy.sparse.linalg as spla

    body = bar("tet", 1, integrator="newmark")
    body.fix("left")
    calls = []
    real = spla.splu
    monkeypatch.setattr(spla, "splu", lambda *a, **k: calls.append(1) or real(*a, **k))
    body.advance(1e-5, 5)
    assert len(calls) == 1  # effective stiffness, once (the mass is solved by CG)
    body.advance(2e-5, 2)
    assert len(calls) == 2  # a new dt: one new factorisation


def test_write_output_vtu_fields(tmp_path):
    for element, order, cell in (("hex", 1, "hexahedron"), ("tet", 2, "tetra10")):
        body = bar(element, order)
        for c in range(3):
            body.fix(lambda x, c=c: np.isclose(x[c], 0.0), components=c)
        body.apply_traction("right", (1e8, 0.0, 0.0))
        body.solve()
        files = body.write_output(tmp_path / f"frame_{element}")
        assert files == [tmp_path / f"frame_{element}.vtu"]
        m = meshio.read(files[0])
        assert cell in m.cells_dict
        assert m.point_data["displacement"].shape == (body.n_nodes, 3)
        np.testing.assert_allclose(m.point_data["stress"][:, 0], 1e8, rtol=1e-10)
        np.testing.assert_allclose(m.point_data["von_mises"], 1e8, rtol=1e-10)
        x = m.points[m.cells_dict[cell]]
        if cell == "hexahedron":  # VTK order: edges 0-1, 0-3, 0-4 span the element
            vol = np.abs(np.linalg.det(np.stack([x[:, 1] - x[:, 0], x[:, 3] - x[:, 0],
                                                 x[:, 4] - x[:, 0]], axis=1)))
            np.testing.assert_allclose(vol, 0.04 / 24, rtol=1e-12)
        else:  # VTK tetra10: mid-edge nodes of (0,1), (1,2), (0,2), (0,3), (1,3), (2,3)
            for k, (i, j) in enumerate([(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]):
                np.testing.assert_allclose(x[:, 4 + k], 0.5 * (x[:, i] + x[:, j]), atol=1e-15)


def test_2d_plane_strain_stress_and_output(tmp_path):
    mesh = box_mesh((1.0, 0.5), (4, 2), "tri")
    body = ElasticBody(mesh, STEEL, order=2, integrator="static")
    body.fix(lambda x: np.isclose(x[0], 0.0), components=0)
    body.fix(lambda x: np.isclose(x[1], 0.0), components=1)
    body.apply_traction("right", (1e6, 0.0))
    body.solve()
    s = body.stress("nodes")
    np.testing.assert_allclose(s[:, 0, 0], 1e6, rtol=1e-10)
    np.testing.assert_allclose(s[:, 2, 2], 0.3e6, rtol=1e-10)  # plane strain sigma_zz = nu t
    m = meshio.read(body.write_output(tmp_path / "tri")[0])
    assert "triangle6" in m.cells_dict and m.points.shape == (body.n_nodes, 3)
    assert body.quadrature_points().shape[2] == 2


def test_stiffness_equals_skfem_linear_elasticity_model():
    import skfem
    from skfem.models.elasticity import linear_elasticity

    body = bar("tet", 2, divisions=(2, 1, 1))
    ref = skfem.asm(linear_elasticity(STEEL.lame_lambda, STEEL.shear_modulus), body.basis)
    assert abs(body.stiffness - ref).max() <= 1e-13 * abs(ref).max()


def test_node_selection_by_tag_mask_ids_includes_p2_midnodes():
    body = bar("tet", 2, divisions=(2, 2, 2))
    by_tag = body.fix("left")
    face = np.flatnonzero(np.isclose(body.nodes[0], 0.0))
    np.testing.assert_array_equal(by_tag, face)  # vertices and mid-edge nodes of the face
    assert by_tag.size == 25 and np.any(by_tag >= body.n_vertices)
    mask = np.zeros(body.n_nodes, dtype=bool)
    mask[face] = True
    np.testing.assert_array_equal(body.fix(mask), face)
    np.testing.assert_array_equal(body.fix(face[::-1].copy()), face)
    with pytest.raises(FemInputError, match="outside"):
        body.fix(np.array([body.n_nodes]))
    with pytest.raises(FemInputError, match=r"displacement\(x\) returned shape"):
        body.prescribe("left", lambda x: x[:2])
    with pytest.raises(FemInputError, match="NaN or inf"):
        body.prescribe("left", (np.nan, 0.0, 0.0))


def test_prescribed_displacement_static_and_dynamic():
    """Pulling one end by d with the other end on rollers: uniform strain d / L."""
    for integrator in ("static", "newmark"):
        body = bar("hex", 1, integrator=integrator)
        body.fix("left", components=0)
        body.fix(lambda x: np.isclose(x[1], 0.0), components=1)
        body.fix(lambda x: np.isclose(x[2], 0.0), components=2)
        body.prescribe("right", (1e-4, 0.0, 0.0), components=0)
        if integrator == "static":
            body.solve()
            np.testing.assert_allclose(body.displacement[:, 0], 1e-4 * body.nodes[0],
                                       atol=1e-18)
        else:
            body.advance(1e-5, 3)
            right = np.isclose(body.nodes[0], 1.0)
            np.testing.assert_array_equal(body.displacement[right, 0], 1e-4)
            np.testing.assert_array_equal(body.velocity[right, 0], 0.0)
