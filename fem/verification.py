"""Verification cases of the FEM package against theory (``grainlab verify fem``).

Each entry of :data:`CASES` takes only defaulted keyword parameters and returns
a list of records ``{case, metric, value, reference, rel_error, tolerance,
passed, wall_time_s, params}`` with ``passed = rel_error <= tolerance``. Where
the reference is zero, ``rel_error`` is the absolute error of a normalised
quantity and the metric says so.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from pathlib import Path

import meshio
import numpy as np
import skfem
import skfem.io.meshio

from .body import ElasticBody
from .errors import DivergenceError
from .material import ElasticMaterial
from .mesh import box_mesh, check_mesh
from .surface import shape_functions


def _plain(value):
    """Convert NumPy scalars and arrays inside params to plain Python (JSON-ready)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _record(case: str, metric: str, value: float, reference: float, tolerance: float,
            wall_time_s: float, params: dict, rel_error: float | None = None) -> dict:
    if rel_error is None:
        rel_error = abs(value - reference) / abs(reference) if reference else abs(value)
    return {"case": case, "metric": metric, "value": float(value),
            "reference": float(reference), "rel_error": float(rel_error),
            "tolerance": float(tolerance), "passed": bool(rel_error <= tolerance),
            "wall_time_s": float(wall_time_s), "params": _plain(params)}


# ---------------------------------------------------------------------- meshes
def macneal_harder_hex() -> skfem.MeshHex1:
    """The 3D MacNeal-Harder patch: unit cube of seven distorted hexahedra.

    MacNeal & Harder, Finite Elements in Analysis and Design 1 (1985) 3-20;
    node coordinates and connectivity as in the XC and Kratos patch tests.
    """
    inner = [(0.249, 0.342, 0.192), (0.826, 0.288, 0.288), (0.850, 0.649, 0.263),
             (0.273, 0.750, 0.230), (0.320, 0.186, 0.643), (0.677, 0.305, 0.683),
             (0.788, 0.693, 0.644), (0.165, 0.745, 0.702)]
    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
               (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    points = np.array(inner + corners, dtype=float)
    cells = np.array([(1, 2, 3, 4, 5, 6, 7, 8), (4, 3, 11, 12, 8, 7, 15, 16),
                      (9, 10, 2, 1, 13, 14, 6, 5), (2, 10, 11, 3, 6, 14, 15, 7),
                      (9, 1, 4, 12, 13, 5, 8, 16), (9, 10, 11, 12, 1, 2, 3, 4),
                      (5, 6, 7, 8, 13, 14, 15, 16)]) - 1
    mesh = skfem.io.meshio.from_meshio(meshio.Mesh(points, [("hexahedron", cells)]))
    check_mesh(mesh)
    return mesh


def macneal_harder_quad(triangles: bool = False) -> skfem.Mesh:
    """The 2D MacNeal-Harder membrane patch: 0.24 x 0.12 m, five quadrilaterals.

    With ``triangles=True`` each quadrilateral is split into two triangles.
    """
    p = np.array([(0.0, 0.0), (0.24, 0.0), (0.24, 0.12), (0.0, 0.12),
                  (0.04, 0.02), (0.18, 0.03), (0.16, 0.08), (0.08, 0.08)]).T
    quads = np.array([(4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]).T
    if triangles:
        tris = np.hstack([quads[[0, 1, 2]], quads[[0, 2, 3]]])
        return skfem.MeshTri1(p, tris)
    return skfem.MeshQuad1(p, quads)


def distorted_box(element: str, divisions: int, amplitude: float = 0.25, seed: int = 1,
                  lengths=None) -> skfem.Mesh:
    """Box mesh with interior vertices moved randomly by ``amplitude`` x spacing."""
    dim = 3 if element in ("tet", "hex") else 2
    lengths = (1.0,) * dim if lengths is None else lengths
    mesh = box_mesh(lengths, (divisions,) * dim, element)
    p = mesh.p.copy()
    lo, hi = p.min(axis=1, keepdims=True), p.max(axis=1, keepdims=True)
    inner = np.all((p > lo + 1e-12) & (p < hi - 1e-12), axis=0)
    h = (hi - lo) / divisions
    rng = np.random.default_rng(seed)
    p[:, inner] += amplitude * h * rng.uniform(-1.0, 1.0, size=(dim, int(inner.sum())))
    out = type(mesh)(p, mesh.t)
    check_mesh(out)
    return out


def _on_boundary(mesh: skfem.Mesh) -> Callable[[np.ndarray], np.ndarray]:
    lo, hi = mesh.p.min(axis=1), mesh.p.max(axis=1)

    def where(x):
        return np.any(np.isclose(x.T, lo, atol=1e-12) | np.isclose(x.T, hi, atol=1e-12), axis=1)

    return where


def _hooke(material: ElasticMaterial, eps: np.ndarray) -> np.ndarray:
    e3 = np.zeros((3, 3))
    d = eps.shape[0]
    e3[:d, :d] = eps
    return 2 * material.shear_modulus * e3 + material.lame_lambda * np.trace(e3) * np.eye(3)


PATCH_MESHES: dict[str, tuple[Callable[[], skfem.Mesh], int]] = {
    "hex Q1 MacNeal-Harder": (macneal_harder_hex, 1),
    "tet P1 irregular": (lambda: distorted_box("tet", 3), 1),
    "tet P2 irregular": (lambda: distorted_box("tet", 2), 2),
    "hex Q1 irregular": (lambda: distorted_box("hex", 3), 1),
    "quad Q1 MacNeal-Harder": (lambda: macneal_harder_quad(False), 1),
    "tri P1 MacNeal-Harder": (lambda: macneal_harder_quad(True), 1),
    "tri P2 MacNeal-Harder": (lambda: macneal_harder_quad(True), 2),
}


# ---------------------------------------------------------------------- cases
def patch_test(youngs_modulus: float = 1e6, poisson_ratio: float = 0.25,
               strain: float = 1e-3) -> list[dict]:
    """Constant-strain patch test: linear displacement on the boundary nodes only.

    ``u = strain * (x + y/2 + z/2, y + x/2 + z/2, z + x/2 + y/2)`` (MacNeal &
    Harder 1985); interior displacements and the stress at every quadrature
    point must be exact (1e-10 relative; a direct solve reaches round-off).
    """
    material = ElasticMaterial(youngs_modulus, poisson_ratio, 1000.0)
    records = []
    for name, (make, order) in PATCH_MESHES.items():
        t0 = time.perf_counter()
        mesh = make()
        dim = mesh.dim()
        grad = strain * (np.eye(dim) + 0.5 * (1 - np.eye(dim)))
        body = ElasticBody(mesh, material, order=order, integrator="static")
        boundary = _on_boundary(mesh)
        body.prescribe(boundary, lambda x, g=grad: g @ x)
        u = body.solve()
        exact = (grad @ body.nodes).T
        interior = ~boundary(body.nodes)
        u_err = np.abs(u[interior] - exact[interior]).max() / np.abs(exact).max()
        sig = _hooke(material, grad)
        s_err = max(np.abs(body.stress("quadrature") - sig).max(),
                    np.abs(body.stress("nodes") - sig).max()) / np.abs(sig).max()
        wall = time.perf_counter() - t0
        params = {"element": name, "n_dofs": body.n_dofs, "n_interior_nodes": int(interior.sum())}
        records.append(_record("patch_test", f"{name}: max interior |u - u_exact| / max|u| "
                               "(abs. error, reference 0)", u_err, 0.0, 1e-10, wall, params))
        records.append(_record("patch_test", f"{name}: max |sigma - sigma_exact| / max|sigma| "
                               "at quadrature points and nodes (abs., ref 0)", s_err, 0.0, 1e-10,
                               wall, params))
    return records


def traction_patch_test(traction: float = 1e4, poisson_ratio: float = 0.3) -> list[dict]:
    """Uniform normal traction on x = 1 with symmetry supports on x, y (, z) = 0.

    The exact stress is uniaxial, ``sigma_xx = t`` (and in plane strain
    ``sigma_zz = nu t``) everywhere; checked at quadrature points to 1e-10 of t.
    """
    material = ElasticMaterial(1e7, poisson_ratio, 1000.0)
    cases = {"tet P1": ("tet", 1), "tet P2": ("tet", 2), "hex Q1": ("hex", 1),
             "tri P1": ("tri", 1), "tri P2": ("tri", 2), "quad Q1": ("quad", 1)}
    records = []
    for name, (element, order) in cases.items():
        t0 = time.perf_counter()
        mesh = distorted_box(element, 3 if order == 1 else 2, seed=3)
        dim = mesh.dim()
        body = ElasticBody(mesh, material, order=order, integrator="static")
        for c in range(dim):
            body.fix(lambda x, c=c: np.isclose(x[c], 0.0), components=c)
        load = np.zeros(dim)
        load[0] = traction
        body.apply_traction(lambda x: np.isclose(x[0], 1.0), load)
        body.solve()
        sig = np.zeros((3, 3))
        sig[0, 0] = traction
        if dim == 2:
            sig[2, 2] = poisson_ratio * traction
        err = np.abs(body.stress("quadrature") - sig).max() / traction
        records.append(_record(
            "traction_patch_test", f"{name}: max |sigma - sigma_exact| / t (abs., ref 0)",
            err, 0.0, 1e-10, time.perf_counter() - t0, {"element": name, "n_dofs": body.n_dofs}))
    return records


def _surface_points(surface, rng, n_points: int):
    """Random points on the FE boundary surface (on the parent facets' isoparametric map)."""
    topo = surface._topo
    facets = rng.integers(0, len(surface.facets), n_points)
    lam = rng.dirichlet(np.ones(surface.facets.shape[1]), n_points)
    xi = np.einsum("mk,mkp->mp", lam, topo.sub_ref[facets])
    n, _ = shape_functions(topo.kind, xi)
    xp = surface.vertices[topo.parent_nodes[topo.sub_parent[facets]]]
    return facets, np.einsum("mk,mkd->md", n, xp)


def consistent_nodal_forces(n_points: int = 200, seed: int = 7) -> list[dict]:
    """Point forces to nodal loads: total force and moment exact to round-off.

    Points are drawn anywhere on the boundary of distorted meshes whose boundary
    nodes are also moved (warped hexahedron faces), for P1/P2 tets and Q1 hexes,
    undeformed and after a random nodal displacement of 0.01 m (3% of the
    element size: curved P2 faces). Tolerance 1e-12 (round-off).
    """
    rng = np.random.default_rng(seed)
    material = ElasticMaterial(1e6, 0.3, 1000.0)
    records = []
    for name, element, order in (("tet P1", "tet", 1), ("tet P2", "tet", 2),
                                 ("hex Q1", "hex", 1), ("tri P1", "tri", 1),
                                 ("tri P2", "tri", 2), ("quad Q1", "quad", 1)):
        t0 = time.perf_counter()
        mesh = box_mesh((1.0,) * (3 if element in ("tet", "hex") else 2),
                        (3,) * (3 if element in ("tet", "hex") else 2), element)
        p = mesh.p + 0.08 * rng.uniform(-1, 1, mesh.p.shape)
        mesh = type(mesh)(p, mesh.t)
        body = ElasticBody(mesh, material, order=order, integrator="newmark")
        f_err = m_err = 0.0
        for deformed in (False, True):
            if deformed:
                body.displacement = 0.01 * rng.normal(size=body.displacement.shape)
            surf = body.surface()
            facets, points = _surface_points(surf, rng, n_points)
            forces = rng.normal(size=points.shape)
            nodal = surf.nodal_forces(facets, points, forces)
            x = body.nodes.T + body.displacement
            centre = rng.normal(size=body.dim)
            scale = np.abs(forces).sum()

            def moment(r, f, centre=centre):
                r = r - centre
                if r.shape[1] == 3:
                    return np.cross(r, f).sum(axis=0)
                return np.array([(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]).sum()])

            f_err = max(f_err, np.abs(nodal.sum(axis=0) - forces.sum(axis=0)).max() / scale)
            m_err = max(m_err, np.abs(moment(x, nodal) - moment(points, forces)).max() / scale)
        wall = time.perf_counter() - t0
        params = {"element": name, "n_points": n_points, "mesh_size_m": 1.0}
        records.append(_record("consistent_nodal_forces",
                               f"{name}: |sum F_i - sum f| / sum|f| (abs., ref 0)",
                               f_err, 0.0, 1e-12, wall, params))
        records.append(_record("consistent_nodal_forces",
                               f"{name}: |moment error| / (sum|f| * 1 m) about a random point "
                               "(abs., ref 0)", m_err, 0.0, 1e-12, wall, params))
    return records


# One-dimensional factors g, g', g'' of the manufactured solutions phi = prod_i g(x_i).
_PROFILES = {
    "sine": (lambda s: np.sin(np.pi * s), lambda s: np.pi * np.cos(np.pi * s),
             lambda s: -np.pi**2 * np.sin(np.pi * s)),
    "bubble": (lambda s: 4.0 * s * (1.0 - s), lambda s: 4.0 - 8.0 * s,
               lambda s: -8.0 + 0.0 * s),
}


def _manufactured(dim: int, material: ElasticMaterial, profile: str = "sine"):
    """u = c phi(x) + A x with phi = prod g(x_i) on the unit box; body force b = -div sigma.

    ``g(s) = sin(pi s)`` ("sine") or ``4 s (1 - s)`` ("bubble"). With
    ``div sigma = mu lap u + (lambda + mu) grad div u`` and ``u = c phi + A x``
    the linear part drops out: ``lap u = c sum_i d_ii phi`` and
    ``(grad div u)_i = sum_j c_j d_i d_j phi``.
    """
    lam, mu = material.lame_lambda, material.shear_modulus
    c = np.array([1.0, -0.7, 0.5][:dim]) * 1e-3
    grad_a = 1e-3 * np.array([[0.3, 0.1, -0.2], [0.2, -0.1, 0.1], [0.1, 0.2, 0.3]])[:dim, :dim]
    g, dg, ddg = _PROFILES[profile]

    def exact(x):
        phi = np.prod(g(x), axis=0)
        return np.einsum("i,...->i...", c, phi) + np.einsum("ij,j...->i...", grad_a, x)

    def body_force(x):
        gx, dgx, ddgx = g(x), dg(x), ddg(x)
        hess = np.empty((dim, dim, *x.shape[1:]))
        for i in range(dim):
            for j in range(dim):
                factors = [gx[k] for k in range(dim) if k not in (i, j)]
                rest = np.prod(factors, axis=0) if factors else 1.0
                hess[i, j] = (ddgx[i] if i == j else dgx[i] * dgx[j]) * rest
        lap = np.trace(hess)
        div_sigma = (mu * np.einsum("i,...->i...", c, lap)
                     + (lam + mu) * np.einsum("ij...,j->i...", hess, c))
        return -div_sigma

    return exact, body_force


def manufactured_error(element: str, order: int, divisions: int,
                       material: ElasticMaterial | None = None,
                       profile: str = "sine") -> tuple[float, float, int]:
    """L2 error of the manufactured solution; returns (relative L2 error, wall time [s], dofs)."""
    material = material or ElasticMaterial(1e6, 0.3, 1000.0)
    t0 = time.perf_counter()
    dim = 3 if element in ("tet", "hex") else 2
    mesh = box_mesh((1.0,) * dim, (divisions,) * dim, element)
    exact, force = _manufactured(dim, material, profile)
    body = ElasticBody(mesh, material, order=order, integrator="static")
    body.prescribe(_on_boundary(mesh), exact)
    body.apply_body_force(force)
    body.solve()
    wall = time.perf_counter() - t0
    fine = skfem.Basis(mesh, body.basis.elem, intorder=2 * order + 3)
    uh = fine.interpolate(body._u)

    @skfem.Functional
    def err2(w):
        return ((w["uh"] - exact(w.x)) ** 2).sum(axis=0)

    @skfem.Functional
    def ref2(w):
        return (exact(w.x) ** 2).sum(axis=0)

    e = math.sqrt(err2.assemble(fine, uh=uh) / ref2.assemble(fine))
    return e, wall, body.n_dofs


def convergence(divisions_2d=((8, 16, 32, 64), (4, 8, 16, 32)),
                divisions_3d=((8, 12, 16), (2, 4, 6))) -> list[dict]:
    """Manufactured solution: fitted L2 order (np.polyfit of log error on log h).

    Theory (smooth solution, Ciarlet): order p + 1, i.e. 2 for P1 and 3 for
    P2; tolerance 7% of the order (coarse, pre-asymptotic meshes in 3D).
    ``divisions_*`` hold the refinement levels for (P1, P2).
    """
    records = []
    for element, levels in (("tri", divisions_2d), ("tet", divisions_3d)):
        for order, divs in zip((1, 2), levels, strict=True):
            t0 = time.perf_counter()
            errs = [manufactured_error(element, order, n)[0] for n in divs]
            slope = np.polyfit(np.log(1.0 / np.asarray(divs, dtype=float)), np.log(errs), 1)[0]
            records.append(_record(
                "convergence", f"{element} P{order}: fitted L2 order of manufactured solution",
                slope, order + 1.0, 0.07, time.perf_counter() - t0,
                {"element": element, "order": order, "divisions": list(divs),
                 "l2_errors": [float(e) for e in errs]}))
    return records


def timoshenko_tip_deflection(load: float, length: float, height: float, width: float,
                              material: ElasticMaterial) -> float:
    """Tip deflection of a cantilever under an end shear load (Timoshenko beam).

    ``delta = P L^3 / (3 E I) + P L / (kappa G A)``, kappa = 5/6 (rectangle).
    """
    e, g = material.youngs_modulus, material.shear_modulus
    inertia = width * height**3 / 12.0
    return load * length**3 / (3 * e * inertia) + load * length / (5.0 / 6.0 * g * width * height)


def cantilever_deflection(element: str, order: int, poisson_ratio: float,
                          divisions=(20, 2, 2), length: float = 1.0, height: float = 0.1,
                          width: float = 0.1) -> tuple[float, float, int]:
    """3D cantilever (x from 0 to L, deflection along z), end shear traction.

    Supports: u_x = 0 on x = 0; u_z = 0 on the line x = 0, z = h/2 (neutral
    axis); u_y = 0 on x = 0, y = 0. So the root may contract laterally
    (no Poisson clamp stiffening) and shear freely. Returns (ratio of FE to
    Timoshenko tip deflection, wall time [s], dofs).
    """
    t0 = time.perf_counter()
    material = ElasticMaterial(1e9, poisson_ratio, 1000.0)
    mesh = box_mesh((length, width, height), divisions, element)
    body = ElasticBody(mesh, material, order=order, integrator="static")
    body.fix(lambda x: np.isclose(x[0], 0.0), components=0)
    body.fix(lambda x: np.isclose(x[0], 0.0) & np.isclose(x[2], height / 2), components=2)
    body.fix(lambda x: np.isclose(x[0], 0.0) & np.isclose(x[1], 0.0), components=1)
    load = 1e3
    body.apply_traction(lambda x: np.isclose(x[0], length), (0.0, 0.0, load / (width * height)))
    u = body.solve()
    tip = np.isclose(body.nodes[0], length)
    delta = u[tip, 2].mean()
    ref = timoshenko_tip_deflection(load, length, height, width, material)
    return delta / ref, time.perf_counter() - t0, body.n_dofs


def cantilever(divisions=(20, 2, 2)) -> list[dict]:
    """Cantilever tip deflection against Timoshenko beam theory (L/h = 10, nu = 0.3).

    P2 tetrahedra: within 1.5% (beam theory ignores the 3D end effects of
    the load and the supports, about 1% at L/h = 10).
    """
    ratio, wall, ndofs = cantilever_deflection("tet", 2, 0.3, divisions)
    return [_record("cantilever", "tet P2: tip deflection / Timoshenko beam theory", ratio, 1.0,
                    0.015, wall, {"divisions": list(divisions), "n_dofs": ndofs,
                                  "poisson_ratio": 0.3, "slenderness": 10})]


def locking(divisions=(20, 2, 2), poisson_ratios=(0.49, 0.499)) -> list[dict]:
    """Volumetric locking: the same cantilever with P1 and P2 tetrahedra near nu = 0.5.

    P2 stays within 1.5% of beam theory for every nu. P1 tetrahedra are stiff
    in bending already at nu = 0.3 on this coarse mesh (shear locking); near
    nu = 0.5 they lock volumetrically as well. The P1 record's value is its
    deflection ratio at nu divided by its ratio at nu = 0.3; it passes when
    that is below 0.5, i.e. the suite reproduces the locking the docs warn
    about (rel_error = excess over 0.5).
    """
    records = []
    base, _, _ = cantilever_deflection("tet", 1, 0.3, divisions)
    for nu in poisson_ratios:
        r2, w2, n2 = cantilever_deflection("tet", 2, nu, divisions)
        r1, w1, n1 = cantilever_deflection("tet", 1, nu, divisions)
        records.append(_record("locking", f"tet P2 nu={nu}: tip deflection / beam theory",
                               r2, 1.0, 0.015, w2, {"n_dofs": n2, "poisson_ratio": nu}))
        rel = r1 / base
        records.append(_record(
            "locking", f"tet P1 nu={nu}: deflection ratio / ratio at nu=0.3 (locks: pass if "
            "< 0.5; rel_error = excess over 0.5)", rel, 0.5, 0.0, w1,
            {"n_dofs": n1, "poisson_ratio": nu, "p1_ratio_to_beam_theory": r1,
             "p1_ratio_to_beam_theory_nu_0.3": base}, rel_error=max(0.0, (rel - 0.5) / 0.5)))
    return records


def thin_plate(thickness: float = 0.01, divisions=(20, 4, 1)) -> list[dict]:
    """Thin cantilever plate strip (L = 1 m, b = 0.2 m, t/L = 0.01) in bending, P2 tets.

    Reference: plate-strip bending, ``delta = P L^3 / (3 D b)`` with
    ``D = E t^3 / (12 (1 - nu^2))`` (cylindrical bending; Timoshenko &
    Woinowsky-Krieger, Theory of Plates, ch. 1) and nu = 0 so that beam and
    plate theory coincide and the root support does not matter. Tolerance 2%:
    one element through the thickness.
    """
    t0 = time.perf_counter()
    length, width = 1.0, 0.2
    material = ElasticMaterial(1e9, 0.0, 1000.0)
    mesh = box_mesh((length, width, thickness), divisions, "tet")
    body = ElasticBody(mesh, material, order=2, integrator="static")
    body.fix(lambda x: np.isclose(x[0], 0.0))
    load = 1.0
    body.apply_traction(lambda x: np.isclose(x[0], length),
                        (0.0, 0.0, load / (width * thickness)))
    u = body.solve()
    delta = u[np.isclose(body.nodes[0], length), 2].mean()
    rigidity = material.youngs_modulus * thickness**3 / 12.0
    ref = load * length**3 / (3 * rigidity * width)
    return [_record("thin_plate", "tet P2 plate strip t/L=0.01: tip deflection / plate theory",
                    delta / ref, 1.0, 0.02, time.perf_counter() - t0,
                    {"divisions": list(divisions), "n_dofs": body.n_dofs,
                     "thickness_m": thickness})]


def bar_period(integrator: str, n_elements: int = 40, dt_fraction: float = 0.01,
               periods: float = 2.0, element: str = "hex",
               order: int = 1) -> tuple[float, float, ElasticBody]:
    """First longitudinal mode period of a fixed-free bar (nu = 0, lateral motion fixed).

    Exact: ``T = 4 L / c``, ``c = sqrt(E / rho)``. The bar starts in the mode
    shape ``u_x = U sin(pi x / 2L)``; the period is measured from the zero
    crossings of the tip displacement. For ``central`` dt = 0.95 stable_dt,
    for ``newmark`` dt = dt_fraction * T. Returns (period [s], wall [s], body).
    """
    t0 = time.perf_counter()
    length, side = 1.0, 0.05
    material = ElasticMaterial(2e11, 0.0, 7800.0)
    mesh = box_mesh((length, side, side), (n_elements, 1, 1), element)
    body = ElasticBody(mesh, material, order=order, integrator=integrator)
    body.fix(lambda x: np.isclose(x[0], 0.0))
    body.fix(lambda x: np.ones(x.shape[1], dtype=bool), components=(1, 2))
    period = 4 * length / material.bar_wave_speed
    u0 = np.zeros((body.n_nodes, 3))
    u0[:, 0] = 1e-4 * np.sin(np.pi * body.nodes[0] / (2 * length))
    body.displacement = u0
    dt = 0.95 * body.stable_dt() if integrator == "central" else dt_fraction * period
    tip = np.flatnonzero(np.isclose(body.nodes[0], length))
    times, values = [0.0], [body.displacement[tip, 0].mean()]
    while body.time < periods * period:
        body.step(dt)
        times.append(body.time)
        values.append(body.displacement[tip, 0].mean())
    times, values = np.array(times), np.array(values)
    k = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    crossings = times[k] - values[k] * (times[k + 1] - times[k]) / (values[k + 1] - values[k])
    measured = 2.0 * np.mean(np.diff(crossings))
    return measured, time.perf_counter() - t0, body


def bar_mode(n_elements: int = 40) -> list[dict]:
    """Fixed-free bar: first longitudinal mode period within 1% (Newmark and central).

    Q1 hexahedra (40 along the bar) and P2 tetrahedra (20 along the bar, HRZ
    lumped mass for central). Error budget: spatial ~ (pi h / 4L)^2 / 24 and
    Newmark period elongation ~ (omega dt)^2 / 12 = 0.3% at dt = T/100.
    """
    records = []
    material_speed = math.sqrt(2e11 / 7800.0)
    exact = 4.0 / material_speed
    for element, order, n in (("hex", 1, n_elements), ("tet", 2, max(n_elements // 2, 2))):
        name = "hex Q1" if element == "hex" else "tet P2"
        for integrator in ("newmark", "central"):
            measured, wall, body = bar_period(integrator, n, element=element, order=order)
            records.append(_record("bar_mode", f"{name} {integrator}: first longitudinal "
                                   "period [s]", measured, exact, 0.01, wall,
                                   {"n_elements": n, "n_steps": body.n_steps,
                                    "element": name}))
    return records


def newmark_energy(n_steps: int = 200, seed: int = 5) -> list[dict]:
    """Undamped average-acceleration Newmark conserves energy (Hughes, The FEM, 9.3).

    From a random initial displacement and velocity under a constant load,
    ``kinetic + strain - external work`` stays at its initial value to 1e-8
    relative (round-off of the direct solve).
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    material = ElasticMaterial(1e7, 0.3, 1000.0)
    body = ElasticBody(distorted_box("tet", 3), material, order=2, integrator="newmark")
    body.fix(lambda x: np.isclose(x[0], 0.0))
    body.apply_traction(lambda x: np.isclose(x[0], 1.0), (0.0, 1e3, 0.0))
    body.displacement = 1e-3 * rng.normal(size=body.displacement.shape)
    body.velocity = 1e-2 * rng.normal(size=body.velocity.shape)

    def total(b):
        d = b.diagnostics()
        return d["kinetic_energy_J"] + d["strain_energy_J"] - d["external_work_J"]

    e0 = total(body)
    dt = 1e-4
    drift = 0.0
    for _ in range(n_steps):
        body.step(dt)
        drift = max(drift, abs(total(body) - e0) / abs(e0))
    return [_record("newmark_energy", "max |E(t) - E(0)| / E(0), E = kinetic + strain - work "
                    "(abs., ref 0)", drift, 0.0, 1e-8, time.perf_counter() - t0,
                    {"n_steps": n_steps, "dt_s": dt, "n_dofs": body.n_dofs})]


def central_stability(n_steps: int = 1000, seed: int = 11) -> list[dict]:
    """Central difference: bounded at 0.95 stable_dt, divergence detected at 1.05 stable_dt.

    From a random initial displacement (all modes excited) on a distorted P1
    tet mesh. Stable run: the energy stays below 20 x its initial value (the
    standard energy of central difference oscillates by up to
    1/(1 - (omega dt / 2)^2) ~ 10 near the limit). Unstable run: a
    DivergenceError must be raised before any NaN appears.
    """
    records = []
    material = ElasticMaterial(1e7, 0.3, 1000.0)
    rng = np.random.default_rng(seed)
    mesh = distorted_box("tet", 3)
    u0 = None
    for factor in (0.95, 1.05):
        t0 = time.perf_counter()
        body = ElasticBody(mesh, material, order=1, integrator="central", check_dt=False)
        body.fix(lambda x: np.isclose(x[0], 0.0))
        if u0 is None:
            u0 = 1e-4 * rng.normal(size=body.displacement.shape)
        body.displacement = u0
        e0 = body.diagnostics()["strain_energy_J"]
        dt = factor * body.stable_dt()
        ratio, raised, finite = 0.0, False, True
        try:
            for _ in range(n_steps):
                body.step(dt)
                d = body.diagnostics()
                ratio = max(ratio, (d["strain_energy_J"] + d["kinetic_energy_J"]) / e0)
        except DivergenceError:
            raised = True
        finite = bool(np.all(np.isfinite(body.displacement)))
        wall = time.perf_counter() - t0
        params = {"dt_over_stable_dt": factor, "n_steps": body.n_steps, "n_dofs": body.n_dofs}
        if factor < 1:
            ok = (not raised) and finite
            records.append(_record(
                "central_stability", "0.95 stable_dt: max energy / initial energy over the run "
                "(bound 20)", ratio, 20.0, 0.0, wall, params,
                rel_error=0.0 if ok and ratio <= 20.0 else max(1.0, ratio / 20.0)))
        else:
            ok = raised and finite
            records.append(_record(
                "central_stability", "1.05 stable_dt: DivergenceError raised with finite last "
                "state (1 = yes)", float(ok), 1.0, 0.0, wall, params))
    return records


CASES: dict[str, Callable[..., list[dict]]] = {
    "patch_test": patch_test,
    "traction_patch_test": traction_patch_test,
    "consistent_nodal_forces": consistent_nodal_forces,
    "convergence": convergence,
    "cantilever": cantilever,
    "locking": locking,
    "thin_plate": thin_plate,
    "bar_mode": bar_mode,
    "newmark_energy": newmark_energy,
    "central_stability": central_stability,
}


def sweep(out_dir: Path, divisions_2d=(4, 8, 16, 32, 64), divisions_3d=(2, 4, 6, 8)) -> list[Path]:
    """Error against wall time over mesh refinement (manufactured solution), CSV and PNG.

    Parameters
    ----------
    out_dir : pathlib.Path
        Folder for ``fem_convergence.csv`` and ``fem_convergence.png``.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for element, divs in (("tri", divisions_2d), ("tet", divisions_3d)):
        for order in (1, 2):
            for n in divs:
                err, wall, ndofs = manufactured_error(element, order, n)
                rows.append({"element": element, "order": order, "divisions": n,
                             "h_m": 1.0 / n, "n_dofs": ndofs, "l2_rel_error": err,
                             "wall_time_s": wall})
    csv_path = out_dir / "fem_convergence.csv"
    with open(csv_path, "w", newline="", encoding="ascii") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for element, marker in (("tri", "o"), ("tet", "s")):
        for order in (1, 2):
            sel = [r for r in rows if r["element"] == element and r["order"] == order]
            label = f"{element} P{order}"
            axes[0].loglog([r["h_m"] for r in sel], [r["l2_rel_error"] for r in sel],
                           marker=marker, label=label)
            axes[1].loglog([r["wall_time_s"] for r in sel], [r["l2_rel_error"] for r in sel],
                           marker=marker, label=label)
    axes[0].set_xlabel("element size h [m]")
    axes[1].set_xlabel("wall time (assembly + solve) [s]")
    for ax in axes:
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_ylabel("relative L2 error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("fem: manufactured-solution error against resolution and cost")
    fig.tight_layout()
    png_path = out_dir / "fem_convergence.png"
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    return [csv_path, png_path]
