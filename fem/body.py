"""Linear elastic body on a scikit-fem mesh: static, Newmark and central-difference solvers.

Small-strain isotropic elasticity, ``div sigma + b = rho u''``, with
``sigma = lambda tr(eps) I + 2 mu eps`` (2D meshes are plane strain). The
stiffness ``K`` and mass ``M`` are assembled once with scikit-fem
(``skfem.models.elasticity.linear_elasticity``); a time step then costs one
sparse back-solve (Newmark, effective stiffness factorised once per dt) or one
sparse mat-vec (central difference with a lumped mass).

Nodal arrays
------------
``displacement`` and ``velocity`` have shape ``(n_nodes, dim)``. Rows
``0 .. n_vertices-1`` are the mesh vertices, in the order of ``mesh.p``. For
``order=2`` the rows after them are the mid-edge nodes: in 3D node
``n_vertices + e`` sits at the midpoint of ``mesh.edges[:, e]``, in 2D node
``n_vertices + f`` at the midpoint of ``mesh.facets[:, f]``. ``body.nodes``
holds the reference coordinates of all nodes, shape ``(dim, n_nodes)``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path

import meshio
import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem
import skfem.io.meshio
from skfem.helpers import ddot, div, dot, sym_grad

from .errors import (
    DivergenceError,
    FemInputError,
    LinearSolverError,
    SingularStiffnessError,
    TimeStepError,
)
from .material import ElasticMaterial
from .mesh import check_mesh, mesh_kind, pair_ids
from .surface import Surface, SurfaceTopology

logger = logging.getLogger(__name__)

INTEGRATORS = ("newmark", "central", "static")

# Scalar element and quadrature order per (mesh kind, order). The quadrature
# integrates the consistent mass exactly on affine elements.
_ELEMENTS = {
    ("tet", 1): (skfem.ElementTetP1, 2),
    ("tet", 2): (skfem.ElementTetP2, 4),
    ("hex", 1): (skfem.ElementHex1, 3),
    ("tri", 1): (skfem.ElementTriP1, 2),
    ("tri", 2): (skfem.ElementTriP2, 4),
    ("quad", 1): (skfem.ElementQuad1, 3),
}

# Newmark average acceleration (trapezoidal rule), Newmark (1959).
_BETA, _GAMMA = 0.25, 0.5

# A step is declared divergent when the mechanical energy exceeds this factor
# times the initial energy plus the absolute external work put in since.
_DIVERGENCE_FACTOR = 1e3

Where = str | Callable[[np.ndarray], np.ndarray] | np.ndarray


def elasticity_form(lame_lambda: float, shear_modulus: float) -> skfem.BilinearForm:
    """Weak form ``int lambda div(u) div(v) + 2 mu eps(u) : eps(v) dx`` [N/m].

    The same bilinear form as ``skfem.models.elasticity.linear_elasticity``
    (a test checks the matrices agree to round-off), written without the
    intermediate stress tensor: assembly is about 3x faster.
    """

    @skfem.BilinearForm
    def form(u, v, w):
        return lame_lambda * div(u) * div(v) + 2.0 * shear_modulus * ddot(sym_grad(u), sym_grad(v))

    return form


def _cg_solve(matrix: sp.spmatrix, rhs: np.ndarray, name: str) -> np.ndarray:
    """Solve an SPD, well-conditioned system (a mass matrix) by Jacobi-preconditioned CG."""
    if rhs.size == 0:
        return rhs.copy()
    inv_diag = 1.0 / matrix.diagonal()
    precond = spla.LinearOperator(matrix.shape, matvec=lambda x: inv_diag * x)
    x, info = spla.cg(matrix, rhs, rtol=1e-14, atol=0.0, maxiter=2000, M=precond)
    if info != 0:
        raise LinearSolverError(
            f"CG on the {name} matrix did not converge in 2000 iterations (info={info}); "
            "check the mesh for degenerate or badly shaped elements"
        )
    return x


@skfem.BilinearForm
def _unit_mass(u, v, w):
    return dot(u, v)


@skfem.BilinearForm
def _scalar_mass(u, v, w):
    return u * v


class ElasticBody:
    """A linear elastic body, driven by the coupling scheduler or on its own.

    Parameters
    ----------
    mesh : skfem.Mesh
        Linear-geometry ``MeshTet``/``MeshHex`` (3D) or ``MeshTri``/``MeshQuad``
        (2D plane strain), e.g. from :func:`fem.box_mesh` or :func:`fem.load_mesh`.
    material : ElasticMaterial
        Young's modulus [Pa], Poisson ratio [-], density [kg/m^3].
    order : {1, 2}
        Polynomial order: 1 (P1 tet/tri, Q1 hex/quad) or 2 (P2 tet/tri only).
        Use 2 for Poisson ratios near 0.5 and for bending: P1 tetrahedra lock.
    integrator : {"newmark", "central", "static"}
        ``"newmark"``: average acceleration (beta = 1/4, gamma = 1/2),
        unconditionally stable, consistent mass. ``"central"``: explicit
        central difference (velocity Verlet) with a lumped mass, stable for
        ``dt <= stable_dt()``. ``"static"``: every ``step`` is a static solve.
    rayleigh : (alpha, beta), optional
        Rayleigh damping ``C = alpha M + beta K``; alpha [1/s], beta [s].
    check_dt : bool
        If True (default), ``step(dt)`` with the central integrator refuses
        ``dt > stable_dt()``. Set False only to study instability.

    Attributes
    ----------
    time : float [s]
        Simulated time.
    fixed_dt : None
        The body imposes no step size.
    nodes : (dim, n_nodes) float64 [m]
        Reference coordinates of the FE nodes.
    n_nodes, n_vertices, dim, n_dofs : int
        Sizes; ``n_dofs = dim * n_nodes``.
    stiffness, mass : scipy.sparse.csr_matrix (n_dofs, n_dofs)
        Assembled ``K`` [N/m] and consistent ``M`` [kg], dof ``dim * node + c``.
    lumped_mass : (n_dofs,) float64 [kg]
        Diagonally scaled (HRZ) lumped mass used by the central integrator.
    """

    fixed_dt: float | None = None

    def __init__(
        self,
        mesh: skfem.Mesh,
        material: ElasticMaterial,
        order: int = 1,
        integrator: str = "newmark",
        rayleigh: tuple[float, float] | None = None,
        check_dt: bool = True,
    ) -> None:
        if not isinstance(material, ElasticMaterial):
            raise FemInputError(
                f"material={material!r} is not an ElasticMaterial; "
                "use fem.ElasticMaterial(youngs_modulus, poisson_ratio, density)"
            )
        kind = mesh_kind(mesh)
        if order not in (1, 2):
            raise FemInputError(f"order={order!r} is not 1 or 2")
        if (kind, order) not in _ELEMENTS:
            raise FemInputError(
                f"order={order} is not available on {kind} meshes; order 2 needs a tet or "
                "tri mesh (box_mesh(..., element='tet'|'tri')), hex/quad meshes use order=1"
            )
        if integrator not in INTEGRATORS:
            raise FemInputError(f"integrator={integrator!r} is not one of {INTEGRATORS}")
        if rayleigh is None:
            rayleigh = (0.0, 0.0)
        try:
            alpha, beta = (float(c) for c in rayleigh)
        except (TypeError, ValueError) as exc:
            raise FemInputError(f"rayleigh={rayleigh!r} must be a pair (alpha, beta)") from exc
        if not (math.isfinite(alpha) and math.isfinite(beta)) or alpha < 0 or beta < 0:
            raise FemInputError(
                f"rayleigh=({alpha}, {beta}) must be finite and >= 0 (alpha [1/s], beta [s])"
            )
        check_mesh(mesh)

        self.mesh = mesh
        self.material = material
        self.order = int(order)
        self.integrator = integrator
        self.rayleigh = (alpha, beta)
        self.check_dt = bool(check_dt)
        self.kind = kind
        self.dim = mesh.dim()

        element, intorder = _ELEMENTS[(kind, order)]
        self.scalar_basis = skfem.Basis(mesh, element(), intorder=intorder)
        self.basis = self.scalar_basis.with_element(skfem.ElementVector(element()))
        self.nodes = np.ascontiguousarray(self.scalar_basis.doflocs)
        self.n_nodes = self.nodes.shape[1]
        self.n_vertices = mesh.p.shape[1]
        self.n_dofs = self.basis.N
        if self.n_dofs != self.dim * self.n_nodes:
            raise FemInputError("internal: vector dofs are not dim x scalar dofs")

        lam, mu = material.lame_lambda, material.shear_modulus
        self.stiffness = skfem.asm(elasticity_form(lam, mu), self.basis).tocsr()
        self.mass = (material.density * skfem.asm(_unit_mass, self.basis)).tocsr()
        diag = self.mass.diagonal()
        self.lumped_mass = diag * (self.mass.sum() / diag.sum())
        self.total_mass = float(self.mass.sum()) / self.dim

        n = self.n_dofs
        self.time = 0.0
        self._u = np.zeros(n)
        self._v = np.zeros(n)
        self._a = np.zeros(n)
        self._f_int = np.zeros(n)
        self._f_const = np.zeros(n)  # tractions and body forces
        self._f_nodal = np.zeros(n)  # set by outside code (apply_nodal_forces)
        self._f_prev = np.zeros(n)  # external force of the last step (work integral)
        self._constrained = np.zeros(n, dtype=bool)
        self._u_prescribed = np.zeros(n)
        self._n_steps = 0
        self._external_work = 0.0
        self._work_abs = 0.0  # sum of |dW| since the energy reference was taken
        self._energy_ref = math.nan  # energy when integration (re)started; nan: not yet
        self._accel_valid = False
        self._setup_version = 0
        self._cache: dict = {}
        self._surface_topology: SurfaceTopology | None = None

    # ------------------------------------------------------------------ selection
    def _node_selection(self, where: Where, name: str = "where") -> np.ndarray:
        """FE node ids selected by a tag, a predicate on node coordinates or an index array."""
        if isinstance(where, str):
            facets = self._tagged_facets(where, name)
            nodes = np.unique(self.scalar_basis.get_dofs(facets).flatten())
        elif callable(where):
            mask = np.asarray(where(self.nodes))
            if mask.shape != (self.n_nodes,):
                raise FemInputError(
                    f"{name}(x) returned shape {mask.shape}; expected ({self.n_nodes},) booleans "
                    f"for x of shape {self.nodes.shape}"
                )
            nodes = np.flatnonzero(mask)
        else:
            arr = np.asarray(where)
            if arr.dtype == bool:
                if arr.shape != (self.n_nodes,):
                    raise FemInputError(
                        f"{name} mask has shape {arr.shape}; expected ({self.n_nodes},)"
                    )
                nodes = np.flatnonzero(arr)
            elif np.issubdtype(arr.dtype, np.integer) and arr.ndim == 1:
                if arr.size and (arr.min() < 0 or arr.max() >= self.n_nodes):
                    raise FemInputError(
                        f"{name} node ids span [{arr.min()}, {arr.max()}], outside "
                        f"[0, {self.n_nodes})"
                    )
                nodes = np.unique(arr)
            else:
                raise FemInputError(
                    f"{name}={where!r} is not a boundary tag, a predicate where(x) -> bool "
                    "with x of shape (dim, n), or an array of node ids"
                )
        if nodes.size == 0:
            raise FemInputError(
                f"{name}={where!r} selects no node; check the predicate (x has shape "
                f"{self.nodes.shape} [m], use np.isclose for coordinates) or the tag"
            )
        return nodes.astype(np.int64)

    def _tagged_facets(self, tag: str, name: str) -> np.ndarray:
        tags = self.mesh.boundaries or {}
        if tag not in tags:
            raise FemInputError(f"{name}={tag!r} is not a boundary tag; have {sorted(tags)}")
        return np.asarray(tags[tag], dtype=np.int64)

    def _facet_selection(self, where: Where, name: str = "where") -> np.ndarray:
        """Boundary facet ids selected by a tag, a predicate on facet midpoints or ids."""
        if isinstance(where, str):
            facets = self._tagged_facets(where, name)
        elif callable(where):
            facets = self.mesh.facets_satisfying(where, boundaries_only=True)
        else:
            facets = np.asarray(where)
            if not np.issubdtype(facets.dtype, np.integer) or facets.ndim != 1:
                raise FemInputError(
                    f"{name}={where!r} is not a boundary tag, a predicate on facet "
                    "midpoints or an array of facet ids"
                )
            if facets.size and (facets.min() < 0 or facets.max() >= self.mesh.facets.shape[1]):
                raise FemInputError(
                    f"{name} facet ids outside [0, {self.mesh.facets.shape[1]})"
                )
        if len(facets) == 0:
            raise FemInputError(
                f"{name}={where!r} selects no boundary facet; the predicate is evaluated at "
                "facet midpoints x of shape (dim, n) [m]"
            )
        return np.asarray(facets, dtype=np.int64)

    def _components(self, components) -> list[int]:
        if components is None:
            return list(range(self.dim))
        comps = [components] if np.isscalar(components) else list(components)
        for c in comps:
            if not (isinstance(c, int | np.integer) and 0 <= c < self.dim):
                raise FemInputError(
                    f"components={components!r}: each entry must be an int in [0, {self.dim})"
                )
        return sorted({int(c) for c in comps})

    def _setup_changed(self) -> None:
        self._setup_version += 1
        self._cache.clear()
        self._accel_valid = False
        self._energy_ref = math.nan

    # --------------------------------------------------------- boundary conditions
    def fix(self, where: Where, components=None) -> np.ndarray:
        """Clamp displacement components of the selected nodes to zero.

        Parameters
        ----------
        where : str, callable or array
            A boundary tag (all nodes of the tagged facets, e.g. ``"left"``), a
            predicate ``where(x) -> (n_nodes,) bool`` on node coordinates
            ``x`` of shape (dim, n_nodes) [m], or node ids / a boolean mask.
        components : int or sequence of int, optional
            Displacement components to fix (0 = x, 1 = y, 2 = z); default all.

        Returns
        -------
        (k,) int64
            The selected node ids.
        """
        return self.prescribe(where, np.zeros(self.dim), components)

    def prescribe(self, where: Where, displacement, components=None) -> np.ndarray:
        """Prescribe the displacement of the selected nodes (constant in time).

        Parameters
        ----------
        where : str, callable or array
            Node selection, as in :meth:`fix`.
        displacement : (dim,) float, (k, dim) float or callable [m]
            A constant vector, one vector per selected node, or a callable
            ``g(x) -> (dim, k)`` of the node coordinates x of shape (dim, k).
        components : int or sequence of int, optional
            Components to prescribe; default all.

        Returns
        -------
        (k,) int64
            The selected node ids.
        """
        nodes = self._node_selection(where)
        comps = self._components(components)
        if callable(displacement):
            values = np.asarray(displacement(self.nodes[:, nodes]), dtype=float)
            if values.shape != (self.dim, nodes.size):
                raise FemInputError(
                    f"displacement(x) returned shape {values.shape}; expected "
                    f"({self.dim}, {nodes.size}) for x of shape ({self.dim}, {nodes.size})"
                )
            values = values.T
        else:
            values = np.asarray(displacement, dtype=float)
            if values.shape == (self.dim,):
                values = np.broadcast_to(values, (nodes.size, self.dim))
            elif values.shape != (nodes.size, self.dim):
                raise FemInputError(
                    f"displacement has shape {values.shape}; expected ({self.dim},) or "
                    f"({nodes.size}, {self.dim}) for the {nodes.size} selected nodes"
                )
        if not np.all(np.isfinite(values)):
            raise FemInputError("displacement contains NaN or inf; prescribe finite values [m]")
        for c in comps:
            dofs = self.dim * nodes + c
            self._constrained[dofs] = True
            self._u_prescribed[dofs] = values[:, c]
            self._u[dofs] = values[:, c]
            self._v[dofs] = 0.0
            self._a[dofs] = 0.0
        self._setup_changed()
        return nodes

    def _load_vector(self, fn, basis, name: str) -> np.ndarray:
        @skfem.LinearForm
        def form(v, w):
            return dot(fn(w.x), v)

        vec = skfem.asm(form, basis)
        if not np.all(np.isfinite(vec)):
            raise FemInputError(f"{name} gives NaN or inf loads; pass finite values")
        return vec

    def _as_field(self, value, name: str, unit: str):
        if callable(value):
            return value
        arr = np.asarray(value, dtype=float)
        if arr.shape != (self.dim,):
            raise FemInputError(
                f"{name} has shape {arr.shape}; expected ({self.dim},) [{unit}] or a callable "
                f"of x (dim, ...) returning (dim, ...)"
            )
        if not np.all(np.isfinite(arr)):
            raise FemInputError(f"{name}={arr.tolist()} contains NaN or inf")
        return lambda x: np.einsum("i,i...->i...", arr, np.ones_like(x))

    def apply_traction(self, where: Where, traction) -> None:
        """Add a surface traction on boundary facets (consistent loads ``int N_i t dA``).

        Parameters
        ----------
        where : str, callable or array
            A boundary tag, a predicate on facet midpoints ``x`` (dim, n) [m],
            or facet ids.
        traction : (dim,) float or callable [Pa]
            Force per unit area in the reference configuration, or ``t(x)``
            returning (dim, ...) for x of shape (dim, ...).
        """
        facets = self._facet_selection(where)
        fn = self._as_field(traction, "traction", "Pa")
        element, intorder = _ELEMENTS[(self.kind, self.order)]
        fbasis = skfem.FacetBasis(self.mesh, skfem.ElementVector(element()), facets=facets,
                                  intorder=intorder + 2)
        self._f_const += self._load_vector(fn, fbasis, "traction")
        self._accel_valid = False

    def apply_body_force(self, force_density) -> None:
        """Add a body force per unit volume (e.g. ``density * g`` for gravity).

        Parameters
        ----------
        force_density : (dim,) float or callable [N/m^3]
            Constant vector or ``b(x)`` returning (dim, ...) for x (dim, ...).
        """
        fn = self._as_field(force_density, "force_density", "N/m^3")
        element, intorder = _ELEMENTS[(self.kind, self.order)]
        vbasis = skfem.Basis(self.mesh, skfem.ElementVector(element()), intorder=intorder + 2)
        self._f_const += self._load_vector(fn, vbasis, "force_density")
        self._accel_valid = False

    def apply_nodal_forces(self, forces: np.ndarray) -> None:
        """Set the nodal forces applied by outside code (replaces the previous ones).

        Parameters
        ----------
        forces : (n_nodes, dim) float [N]
            Force on each FE node, e.g. from ``surface().nodal_forces(...)``;
            stays in effect until the next call.
        """
        forces = np.asarray(forces, dtype=float)
        if forces.shape != (self.n_nodes, self.dim):
            raise FemInputError(
                f"forces has shape {forces.shape}; expected (n_nodes, dim) = "
                f"({self.n_nodes}, {self.dim})"
            )
        if not np.all(np.isfinite(forces)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(forces), axis=1))[0])
            raise FemInputError(f"forces contain NaN or inf (first at node {bad}); pass finite [N]")
        self._f_nodal[:] = forces.ravel()

    def clear_loads(self) -> None:
        """Remove all tractions, body forces and nodal forces."""
        self._f_const[:] = 0.0
        self._f_nodal[:] = 0.0
        self._accel_valid = False

    # ------------------------------------------------------------------ state access
    @property
    def displacement(self) -> np.ndarray:
        """Nodal displacement, (n_nodes, dim) float64 [m] (a read-only view)."""
        view = self._u.reshape(self.n_nodes, self.dim)
        view.flags.writeable = False
        return view

    @displacement.setter
    def displacement(self, value: np.ndarray) -> None:
        self._u[:] = self._check_nodal(value, "displacement")
        self._u[self._constrained] = self._u_prescribed[self._constrained]
        self._accel_valid = False
        self._energy_ref = math.nan

    @property
    def velocity(self) -> np.ndarray:
        """Nodal velocity, (n_nodes, dim) float64 [m/s] (a read-only view)."""
        view = self._v.reshape(self.n_nodes, self.dim)
        view.flags.writeable = False
        return view

    @velocity.setter
    def velocity(self, value: np.ndarray) -> None:
        self._v[:] = self._check_nodal(value, "velocity")
        self._v[self._constrained] = 0.0
        self._accel_valid = False
        self._energy_ref = math.nan

    @property
    def acceleration(self) -> np.ndarray:
        """Nodal acceleration of the last step, (n_nodes, dim) float64 [m/s^2]."""
        view = self._a.reshape(self.n_nodes, self.dim)
        view.flags.writeable = False
        return view

    @property
    def n_steps(self) -> int:
        """Number of steps taken."""
        return self._n_steps

    def _check_nodal(self, value, name: str) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (self.n_nodes, self.dim):
            raise FemInputError(
                f"{name} has shape {arr.shape}; expected ({self.n_nodes}, {self.dim})"
            )
        if not np.all(np.isfinite(arr)):
            raise FemInputError(f"{name} contains NaN or inf")
        return arr.ravel()

    def external_force(self) -> np.ndarray:
        """Current external nodal force vector, (n_nodes, dim) float64 [N]."""
        return (self._f_const + self._f_nodal).reshape(self.n_nodes, self.dim)

    # ------------------------------------------------------------------ linear algebra
    def _free(self) -> np.ndarray:
        key = ("free", self._setup_version)
        if key not in self._cache:
            self._cache[key] = np.flatnonzero(~self._constrained)
        return self._cache[key]

    def _damping_apply(self, x: np.ndarray, mass_vec: np.ndarray | None) -> np.ndarray | None:
        alpha, beta = self.rayleigh
        if alpha == 0.0 and beta == 0.0:
            return None
        out = np.zeros_like(x)
        if alpha:
            out += alpha * (mass_vec * x if mass_vec is not None else self.mass @ x)
        if beta:
            out += beta * (self.stiffness @ x)
        return out

    def rigid_body_modes(self) -> np.ndarray:
        """Rigid-body modes, (n_dofs, 3 or 6) float64: translations, then rotations."""
        x = self.nodes - self.nodes.mean(axis=1, keepdims=True)
        scale = max(float(np.abs(x).max()), 1e-300)
        x = x / scale
        d, n = self.dim, self.n_nodes
        modes = []
        for c in range(d):
            m = np.zeros((n, d))
            m[:, c] = 1.0
            modes.append(m.ravel())
        rot_axes = [(0, 1)] if d == 2 else [(1, 2), (2, 0), (0, 1)]
        for i, j in rot_axes:
            m = np.zeros((n, d))
            m[:, i] = -x[j]
            m[:, j] = x[i]
            modes.append(m.ravel())
        return np.stack(modes, axis=1)

    def _check_constraints(self) -> None:
        """Raise SingularStiffnessError if the constraints leave rigid-body modes free."""
        modes = self.rigid_body_modes()
        names = (["translation along x", "translation along y", "translation along z"][: self.dim]
                 + (["rotation about z"] if self.dim == 2 else
                    ["rotation about x", "rotation about y", "rotation about z"]))
        restricted = modes[self._constrained]
        if restricted.shape[0] == 0:
            free = names
        else:
            # modes left free by the constraints: null space of the small Gram matrix
            gram = restricted.T @ restricted
            eigval, eigvec = np.linalg.eigh(gram)
            null = eigvec[:, eigval <= 1e-12 * max(eigval.max(), 1.0)].T
            free = [names[int(np.argmax(np.abs(vec)))] for vec in null]
        if free:
            raise SingularStiffnessError(
                f"static solve: the stiffness is singular because the constraints leave "
                f"{len(free)} rigid-body mode(s) free ({', '.join(free)}); add constraints with "
                "body.fix(where, components) (e.g. body.fix('left') clamps a face), or use "
                "integrator='newmark' for a free body"
            )

    def _factor(self, key: tuple, matrix_fn: Callable[[], sp.spmatrix]):
        full_key = (*key, self._setup_version)
        if full_key not in self._cache:
            for old in [k for k in self._cache if k[0] == key[0]]:
                del self._cache[old]
            free = self._free()
            a = matrix_fn().tocsr()[free][:, free].tocsc()
            try:
                # K, M and K_eff are symmetric positive definite on the free dofs:
                # symmetric ordering and no pivoting (SuperLU's symmetric mode).
                lu = spla.splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True})
            except RuntimeError as exc:  # SuperLU reports an exactly singular factor
                raise SingularStiffnessError(
                    f"factorising the {key[0]} matrix failed ({exc}); check the constraints "
                    "and the mesh (disconnected parts need their own constraints)"
                ) from exc
            coupling = matrix_fn().tocsr()[free][:, np.flatnonzero(self._constrained)]
            self._cache[full_key] = (lu, coupling.tocsr())
        return self._cache[full_key]

    # ------------------------------------------------------------------ solvers
    def solve(self) -> np.ndarray:
        """Static equilibrium ``K u = f`` under the current constraints and loads.

        Returns
        -------
        (n_nodes, dim) float64 [m]
            The displacement (also stored in :attr:`displacement`).

        Raises
        ------
        SingularStiffnessError
            If the constraints leave a rigid-body mode free.
        """
        if ("constraints_ok", self._setup_version) not in self._cache:
            self._check_constraints()
            self._cache[("constraints_ok", self._setup_version)] = True
        free = self._free()
        lu, k_fd = self.factorise()
        f = self._f_const + self._f_nodal
        u_d = self._u_prescribed[self._constrained]
        u_new = self._u.copy()
        u_new[self._constrained] = u_d
        u_new[free] = lu.solve(f[free] - k_fd @ u_d)
        if not np.all(np.isfinite(u_new)):
            raise SingularStiffnessError(
                "static solve produced NaN or inf; the stiffness is numerically singular - "
                "check constraints and degenerate elements"
            )
        self._external_work += 0.5 * float((self._f_prev + f) @ (u_new - self._u))
        self._f_prev = f.copy()
        self._u = u_new
        self._f_int = self.stiffness @ self._u
        self._a[:] = 0.0
        self._accel_valid = False
        return self.displacement

    def stable_dt(self) -> float:
        """Largest stable step [s]; ``math.inf`` for ``newmark`` and ``static``.

        For ``central``: ``dt_crit = (2 / omega_max) (sqrt(1 + xi^2) - xi)``
        (Belytschko, Liu & Moran, Nonlinear Finite Elements, eq. 6.3.30) with
        ``omega_max^2`` the largest eigenvalue of ``M_L^-1 K`` on the free dofs
        (Lanczos, ARPACK, relative accuracy 1e-8, inflated by 1e-6; a
        Gershgorin upper bound if Lanczos fails) and ``xi`` the Rayleigh
        damping ratio at ``omega_max``. Computed once per set of constraints.
        """
        if self.integrator != "central":
            return math.inf
        key = ("stable_dt", self._setup_version)
        if key not in self._cache:
            omega = math.sqrt(self._largest_eigenvalue())
            alpha, beta = self.rayleigh
            xi = 0.5 * (alpha / omega + beta * omega) if omega > 0 else 0.0
            dt_crit = (2.0 / omega) * (math.sqrt(1.0 + xi * xi) - xi) if omega else math.inf
            self._cache[key] = dt_crit
        return self._cache[key]

    def _largest_eigenvalue(self) -> float:
        free = self._free()
        if free.size == 0:
            return 0.0
        s = 1.0 / np.sqrt(self.lumped_mass[free])
        a = sp.diags(s) @ self.stiffness.tocsr()[free][:, free] @ sp.diags(s)
        if free.size <= 300:
            return float(scipy.linalg.eigvalsh(a.toarray())[-1]) * (1.0 + 1e-12)
        try:
            # fixed start vector: stable_dt() is reproducible bitwise (restarts)
            v0 = np.random.default_rng(0).uniform(0.5, 1.5, free.size)
            lam = spla.eigsh(a, k=1, which="LA", tol=1e-8, v0=v0, return_eigenvectors=False)
            return float(lam[0]) * (1.0 + 1e-6)
        except spla.ArpackNoConvergence:
            logger.warning("Lanczos did not converge; using the Gershgorin bound for stable_dt")
            return float(np.max(np.asarray(abs(a).sum(axis=1)).ravel()))

    def _initial_acceleration(self) -> None:
        """a = M^-1 (f - K u - C v) on the free dofs (consistent or lumped mass)."""
        free = self._free()
        f = self._f_const + self._f_nodal
        self._f_int = self.stiffness @ self._u
        lumped = self.lumped_mass if self.integrator == "central" else None
        rhs = f - self._f_int
        damp = self._damping_apply(self._v, lumped)
        if damp is not None:
            rhs -= damp
        a = np.zeros(self.n_dofs)
        if self.integrator == "central":
            a[free] = rhs[free] / self.lumped_mass[free]
        else:
            key = ("mass_free", self._setup_version)
            if key not in self._cache:
                self._cache[key] = self.mass.tocsr()[free][:, free].tocsr()
            a[free] = _cg_solve(self._cache[key], rhs[free], "mass")
        self._a = a
        self._f_prev = f.copy()
        self._accel_valid = True

    def _energy(self, u, v, f_int) -> float:
        mass_v = self.lumped_mass * v if self.integrator == "central" else self.mass @ v
        return 0.5 * float(v @ mass_v) + 0.5 * float(u @ f_int)

    def step(self, dt: float) -> None:
        """Advance by one step of ``dt`` [s].

        ``newmark``: one back-solve with the effective stiffness
        ``K + 4/dt^2 M + 2/dt C`` (factorised once per dt). ``central``: one
        mat-vec ``K u`` (velocity Verlet with lumped mass). ``static``: one
        back-solve with ``K`` (quasi-static; velocity = du/dt).

        Raises
        ------
        TimeStepError
            If dt is not positive and finite, or above ``stable_dt()`` for
            ``central`` (with ``check_dt=True``).
        DivergenceError
            If the mechanical energy grows beyond 1000 times the initial energy
            plus the absolute external work (an unstable step) or becomes
            NaN; the body keeps the last good state.
        """
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise TimeStepError(f"dt={dt} must be positive and finite [s]")
        if self.integrator == "static":
            u_old = self._u.copy()
            self.solve()
            self._v = (self._u - u_old) / dt
            self.time += dt
            self._n_steps += 1
            return
        if self.integrator == "central" and self.check_dt:
            limit = self.stable_dt()
            if dt > limit:
                raise TimeStepError(
                    f"dt={dt:.6g} s is above the central-difference stability limit "
                    f"stable_dt()={limit:.6g} s; use dt <= stable_dt() or integrator='newmark'"
                )
        if not self._accel_valid:
            self._initial_acceleration()
        if math.isnan(self._energy_ref):
            self._energy_ref = self._energy(self._u, self._v, self._f_int)
            self._work_abs = 0.0
        f = self._f_const + self._f_nodal
        if self.integrator == "newmark":
            u, v, a, f_int = self._newmark(dt, f)
        else:
            u, v, a, f_int = self._central(dt, f)
        d_work = 0.5 * float((self._f_prev + f) @ (u - self._u))
        energy = self._energy(u, v, f_int)
        budget = self._energy_ref + self._work_abs + abs(d_work)
        if not math.isfinite(energy) or energy > _DIVERGENCE_FACTOR * budget and energy > 0:
            node = int(np.argmax(np.nan_to_num(np.abs(u), nan=np.inf))) // self.dim
            cause = (f"dt={dt:.6g} s above the stable limit {self.stable_dt():.6g} s, or loads "
                     "growing without bound" if self.integrator == "central" else
                     "loads growing without bound (Newmark is unconditionally stable)")
            raise DivergenceError(
                f"{self.integrator} integration diverged at t={self.time + dt:.6g} s, step "
                f"{self._n_steps + 1}: energy {energy:.3e} J exceeds {_DIVERGENCE_FACTOR:g} x "
                f"(initial energy + |external work|) = {_DIVERGENCE_FACTOR * budget:.3e} J; "
                f"largest displacement at node {node} (x={self.nodes[:, node].tolist()}). "
                f"Likely cause: {cause}. The body keeps the last good state."
            )
        self._u, self._v, self._a, self._f_int = u, v, a, f_int
        self._external_work += d_work
        self._work_abs += abs(d_work)
        self._f_prev = f.copy()
        self.time += dt
        self._n_steps += 1

    def advance(self, dt: float, n_steps: int) -> None:
        """Take ``n_steps`` steps of ``dt`` [s] (the scheduler's ``Advancing`` protocol).

        Parameters
        ----------
        dt : float [s]
            Step size, as for :meth:`step`.
        n_steps : int
            Number of steps (>= 0); nodal forces stay as last applied.
        """
        for _ in range(int(n_steps)):
            self.step(dt)

    def factorise(self, dt: float | None = None):
        """Factorise the matrix a step will back-solve with, now (else on first use).

        Parameters
        ----------
        dt : float [s], optional
            Newmark step; the effective stiffness ``K + 4/dt^2 M + 2/dt C`` is
            factorised (SuperLU, symmetric mode) and kept until dt or the
            constraints change. Ignored for ``static`` (factorises ``K``).

        Returns
        -------
        (SuperLU, scipy.sparse.csr_matrix)
            The factor on the free dofs and the free-constrained coupling block.
        """
        if self.integrator == "static" or dt is None:
            return self._factor(("static",), lambda: self.stiffness)
        dt = float(dt)
        a0 = 1.0 / (_BETA * dt * dt)
        a1 = _GAMMA / (_BETA * dt)
        alpha, beta = self.rayleigh
        c_m, c_k = a0 + a1 * alpha, a1 * beta

        def k_eff():
            return self.stiffness * (1.0 + c_k) + self.mass * c_m

        return self._factor(("newmark", dt), k_eff)

    def _newmark(self, dt: float, f: np.ndarray):
        """Newmark (1959) average acceleration; Bathe, Finite Element Procedures, table 9.3."""
        a0 = 1.0 / (_BETA * dt * dt)
        a1 = _GAMMA / (_BETA * dt)
        a2 = 1.0 / (_BETA * dt)
        a3 = 1.0 / (2.0 * _BETA) - 1.0
        a4 = _GAMMA / _BETA - 1.0
        a5 = 0.5 * dt * (_GAMMA / _BETA - 2.0)
        alpha, beta = self.rayleigh
        lu, k_fd = self.factorise(dt)
        free = self._free()
        u, v, a = self._u, self._v, self._a
        rhs = f + self.mass @ (a0 * u + a2 * v + a3 * a)
        if alpha or beta:
            y = a1 * u + a4 * v + a5 * a
            if alpha:
                rhs += alpha * (self.mass @ y)
            if beta:
                rhs += beta * (self.stiffness @ y)
        u_d = self._u_prescribed[self._constrained]
        u_new = np.empty_like(u)
        u_new[self._constrained] = u_d
        u_new[free] = lu.solve(rhs[free] - k_fd @ u_d)
        a_new = a0 * (u_new - u) - a2 * v - a3 * a
        v_new = v + dt * ((1.0 - _GAMMA) * a + _GAMMA * a_new)
        a_new[self._constrained] = 0.0
        v_new[self._constrained] = 0.0
        return u_new, v_new, a_new, self.stiffness @ u_new

    def _central(self, dt: float, f: np.ndarray):
        """Central difference as velocity Verlet; Belytschko, Liu & Moran, box 6.1."""
        free = self._free()
        m = self.lumped_mass
        alpha, beta = self.rayleigh
        rhs = f - self._f_int
        if alpha or beta:
            rhs -= self._damping_apply(self._v, m)
        a = np.zeros_like(self._a)
        a[free] = rhs[free] / m[free]
        v_half = self._v + 0.5 * dt * a
        u_new = self._u + dt * v_half
        f_int = self.stiffness @ u_new
        rhs = f - f_int
        if alpha or beta:
            rhs -= self._damping_apply(v_half, m)
        a_new = np.zeros_like(a)
        a_new[free] = rhs[free] / m[free]
        v_new = v_half + 0.5 * dt * a_new
        return u_new, v_new, a_new, f_int

    # ------------------------------------------------------------------ outputs
    def _grad(self) -> np.ndarray:
        """Displacement gradient at quadrature points, (dim, dim, n_elements, n_qp)."""
        return np.asarray(self.basis.interpolate(self._u).grad)

    def strain(self, at: str = "nodes") -> np.ndarray:
        """Small strain ``eps = (grad u + grad u^T) / 2`` as 3 x 3 tensors [-].

        Parameters
        ----------
        at : {"nodes", "quadrature"}
            ``"quadrature"``: (n_elements, n_qp, 3, 3) at the quadrature
            points (see :meth:`quadrature_points`); ``"nodes"``: (n_nodes, 3, 3)
            recovered by L2 projection onto the FE space. 2D (plane strain):
            the zz, xz, yz entries are zero.
        """
        g = self._grad()
        eps = 0.5 * (g + g.transpose(1, 0, 2, 3))
        full = np.zeros((3, 3, *eps.shape[2:]))
        full[: self.dim, : self.dim] = eps
        return self._place(full.transpose(2, 3, 0, 1), at)

    def stress(self, at: str = "nodes") -> np.ndarray:
        """Cauchy stress ``sigma = lambda tr(eps) I + 2 mu eps`` as 3 x 3 tensors [Pa].

        Parameters
        ----------
        at : {"nodes", "quadrature"}
            ``"quadrature"``: (n_elements, n_qp, 3, 3) at the quadrature
            points; ``"nodes"``: (n_nodes, 3, 3) recovered by L2 projection
            (exact for a constant stress). In 2D (plane strain)
            ``sigma_zz = lambda (eps_xx + eps_yy)``.
        """
        eps = self.strain(at="quadrature")
        lam, mu = self.material.lame_lambda, self.material.shear_modulus
        tr = np.trace(eps, axis1=2, axis2=3)
        sig = 2.0 * mu * eps + lam * tr[..., None, None] * np.eye(3)
        return self._place(sig, at)

    def von_mises(self, at: str = "nodes") -> np.ndarray:
        """Von Mises stress ``sqrt(3/2 s:s)``, s the deviatoric stress [Pa].

        Returns (n_nodes,) for ``at="nodes"`` (from the recovered stress) or
        (n_elements, n_qp) for ``at="quadrature"``.
        """
        sig = self.stress(at)
        dev = sig - np.trace(sig, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) / 3.0
        return np.sqrt(1.5 * np.einsum("...ij,...ij->...", dev, dev))

    def quadrature_points(self) -> np.ndarray:
        """Quadrature point coordinates, (n_elements, n_qp, dim) float64 [m]."""
        return np.asarray(self.scalar_basis.global_coordinates()).transpose(1, 2, 0)

    def _place(self, q: np.ndarray, at: str) -> np.ndarray:
        if at == "quadrature":
            return q
        if at != "nodes":
            raise FemInputError(f"at={at!r} is not 'nodes' or 'quadrature'")
        return self._project(q)

    def _project(self, q: np.ndarray) -> np.ndarray:
        """L2 projection of quadrature values (n_elements, n_qp, ...) onto the nodes."""
        key = ("projection",)
        if key not in self._cache:
            sb = self.scalar_basis
            dofs = sb.element_dofs  # (n_local, n_elements)
            n_el, n_qp = sb.dx.shape
            rows, cols, vals = [], [], []
            qp = np.arange(n_el * n_qp).reshape(n_el, n_qp)
            for i in range(dofs.shape[0]):
                phi = np.asarray(sb.basis[i][0])  # (n_el, n_qp)
                rows.append(np.repeat(dofs[i], n_qp))
                cols.append(qp.ravel())
                vals.append((phi * sb.dx).ravel())
            b = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(self.n_nodes, n_el * n_qp))
            self._cache[key] = (b, skfem.asm(_scalar_mass, sb).tocsr())
        b, mass = self._cache[key]
        rhs = np.asarray(b @ q.reshape(q.shape[0] * q.shape[1], -1))
        out = np.stack([_cg_solve(mass, rhs[:, k], "scalar mass")
                        for k in range(rhs.shape[1])], axis=1)
        return out.reshape(self.n_nodes, *q.shape[2:])

    def reaction_forces(self) -> np.ndarray:
        """Support reactions on the constrained dofs, (n_nodes, dim) float64 [N].

        ``r = K u + M a + C v - f`` on constrained dofs, zero elsewhere: the
        force the supports exert on the body (from ``M a + C v + K u = f + r``).
        In statics ``sum r = -sum f``.
        """
        f = self._f_const + self._f_nodal
        r = self.stiffness @ self._u - f
        if self.integrator != "static":
            if self.integrator == "central":
                r += self.lumped_mass * self._a
            else:
                r += self.mass @ self._a
            damp = self._damping_apply(
                self._v, self.lumped_mass if self.integrator == "central" else None)
            if damp is not None:
                r += damp
        r[~self._constrained] = 0.0
        return r.reshape(self.n_nodes, self.dim)

    def diagnostics(self) -> dict[str, float]:
        """Scalar diagnostics of the current state.

        Returns
        -------
        dict
            ``time_s``, ``n_steps``, ``strain_energy_J`` (1/2 u.Ku),
            ``kinetic_energy_J`` (1/2 v.Mv, lumped M for central),
            ``external_work_J`` (trapezoidal integral of f.du),
            ``max_displacement_m``, ``reaction_force_{x,y,z}_N`` (total
            support reaction: the sum of :meth:`reaction_forces`, which equals
            the total applied load in statics), ``momentum_{x,y,z}_kg_m_per_s``.
        """
        mass_v = self.lumped_mass * self._v if self.integrator == "central" else self.mass @ self._v
        out = {
            "time_s": float(self.time),
            "n_steps": float(self._n_steps),
            "strain_energy_J": 0.5 * float(self._u @ (self.stiffness @ self._u)),
            "kinetic_energy_J": 0.5 * float(self._v @ mass_v),
            "external_work_J": float(self._external_work),
            "max_displacement_m": float(
                np.max(np.linalg.norm(self.displacement, axis=1), initial=0.0)),
        }
        react = self.reaction_forces().sum(axis=0)
        mom = mass_v.reshape(self.n_nodes, self.dim).sum(axis=0)
        for c, name in enumerate("xyz"[: self.dim]):
            out[f"reaction_force_{name}_N"] = float(react[c])
            out[f"momentum_{name}_kg_m_per_s"] = float(mom[c])
        return out

    # ------------------------------------------------------------------ restart
    def state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue the run bitwise.

        Constraints, tractions and body forces are set-up, not state: rebuild
        the body the same way, then call :meth:`load_state`. Nodal forces
        from :meth:`apply_nodal_forces` are part of the state.

        Returns
        -------
        dict of str -> np.ndarray
            ``time`` (), ``n_steps`` (), ``displacement``, ``velocity``,
            ``acceleration``, ``internal_force``, ``nodal_forces``,
            ``previous_force`` (n_dofs,), ``external_work``, ``work_abs``,
            ``energy_ref``, ``accel_valid`` (), ``constrained`` (n_dofs,) bool.
        """
        return {
            "time": np.array(self.time),
            "n_steps": np.array(self._n_steps, dtype=np.int64),
            "displacement": self._u.copy(),
            "velocity": self._v.copy(),
            "acceleration": self._a.copy(),
            "internal_force": self._f_int.copy(),
            "nodal_forces": self._f_nodal.copy(),
            "previous_force": self._f_prev.copy(),
            "external_work": np.array(self._external_work),
            "work_abs": np.array(self._work_abs),
            "energy_ref": np.array(self._energy_ref),
            "accel_valid": np.array(self._accel_valid),
            "constrained": self._constrained.copy(),
        }

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a dict returned by :meth:`state` (same mesh, order and constraints).

        Raises
        ------
        FemInputError
            If a key is missing, an array has the wrong shape or the
            constraints differ from those of the saved run.
        """
        vectors = ("displacement", "velocity", "acceleration", "internal_force",
                   "nodal_forces", "previous_force")
        for key in (*vectors, "time", "n_steps", "external_work", "work_abs", "energy_ref",
                    "accel_valid", "constrained"):
            if key not in state:
                raise FemInputError(f"state is missing {key!r}; pass a dict from body.state()")
        for key in (*vectors, "constrained"):
            if np.shape(state[key]) != (self.n_dofs,):
                raise FemInputError(
                    f"state[{key!r}] has shape {np.shape(state[key])}; this body has "
                    f"{self.n_dofs} dofs - load into a body built on the same mesh and order"
                )
        if not np.array_equal(np.asarray(state["constrained"], dtype=bool), self._constrained):
            raise FemInputError(
                "state['constrained'] differs from this body's constraints; apply the same "
                "fix()/prescribe() calls before load_state()"
            )
        self.time = float(state["time"])
        self._n_steps = int(state["n_steps"])
        self._u = np.array(state["displacement"], dtype=float)
        self._v = np.array(state["velocity"], dtype=float)
        self._a = np.array(state["acceleration"], dtype=float)
        self._f_int = np.array(state["internal_force"], dtype=float)
        self._f_nodal = np.array(state["nodal_forces"], dtype=float)
        self._f_prev = np.array(state["previous_force"], dtype=float)
        self._external_work = float(state["external_work"])
        self._work_abs = float(state["work_abs"])
        self._energy_ref = float(state["energy_ref"])
        self._accel_valid = bool(state["accel_valid"])

    # ------------------------------------------------------------------ surface
    def surface(self) -> Surface:
        """The current boundary as flat triangles (3D) or segments (2D).

        The topology is built on the first call and reused; each call only
        gathers the current positions ``X + u`` and velocities of the
        boundary nodes.

        Returns
        -------
        Surface
            With ``facets``, ``vertices``, ``velocities``, ``node_ids`` and
            ``nodal_forces(facets, points, forces)``.
        """
        if self._surface_topology is None:
            self._surface_topology = self._build_surface_topology()
        topo = self._surface_topology
        ids = topo.node_ids
        u = self._u.reshape(self.n_nodes, self.dim)
        v = self._v.reshape(self.n_nodes, self.dim)
        vertices = self.nodes.T[ids] + u[ids]
        return Surface(topo, vertices, v[ids], self.n_nodes)

    def _build_surface_topology(self) -> SurfaceTopology:
        mesh = self.mesh
        bf = mesh.boundary_facets()
        corners = mesh.facets[:, bf]  # (n_facet_vertices, n)
        if self.dim == 3 and self.kind == "tet":
            if self.order == 1:
                kind, nodes = "tri3", corners.T
            else:
                pairs = [(0, 1), (1, 2), (0, 2)]
                mids = [self.n_vertices + pair_ids(mesh.edges, corners[[i, j]])
                        for i, j in pairs]
                kind, nodes = "tri6", np.vstack([corners, *mids]).T
        elif self.kind == "hex":
            kind, nodes = "quad4", corners.T
        else:  # 2D
            if self.order == 1:
                kind, nodes = "seg2", corners.T
            else:
                kind, nodes = "seg3", np.vstack([corners, self.n_vertices + bf]).T
        # orientation: compare the facet normal with the direction away from its element
        elem = mesh.f2t[0, bf]
        centroid = mesh.p[:, mesh.t[:, elem]].mean(axis=1)  # (dim, n)
        x = mesh.p[:, corners]  # (dim, k, n)
        if self.dim == 3:
            normal = np.cross((x[:, 1] - x[:, 0]).T, (x[:, 2] - x[:, 0]).T).T
        else:
            t = x[:, 1] - x[:, 0]
            normal = np.stack([t[1], -t[0]])
        outward = np.einsum("dn,dn->n", normal, x.mean(axis=1) - centroid) > 0
        return SurfaceTopology.build(kind, bf, nodes.astype(np.int64), outward)

    # ------------------------------------------------------------------ output
    def _vtk_cells(self) -> tuple[str, np.ndarray]:
        mesh = self.mesh
        if self.order == 1:
            mio = skfem.io.meshio.to_meshio(mesh, encode_cell_data=False)
            cell_type, cells = next(iter(mio.cells_dict.items()))
            return cell_type, cells
        t = mesh.t
        if self.kind == "tet":
            pairs = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]  # VTK tetra10 order
            mids = [self.n_vertices + pair_ids(mesh.edges, t[[i, j]]) for i, j in pairs]
            return "tetra10", np.vstack([t, *mids]).T
        pairs = [(0, 1), (1, 2), (2, 0)]  # VTK triangle6 order
        mids = [self.n_vertices + pair_ids(mesh.facets, t[[i, j]]) for i, j in pairs]
        return "triangle6", np.vstack([t, *mids]).T

    def write_output(self, path_stem: Path) -> list[Path]:
        """Write the current frame as a VTU file (meshio).

        Point data: ``displacement`` [m], ``velocity`` [m/s] (3 components),
        ``stress`` [Pa] (9 components, L2-recovered), ``von_mises`` [Pa].
        P2 bodies are written with quadratic cells (tetra10 / triangle6).

        Parameters
        ----------
        path_stem : pathlib.Path
            File name without suffix; ``.vtu`` is appended.

        Returns
        -------
        list of pathlib.Path
            The file written.
        """
        path = Path(f"{path_stem}.vtu")
        path.parent.mkdir(parents=True, exist_ok=True)
        points = np.zeros((self.n_nodes, 3))
        points[:, : self.dim] = self.nodes.T
        pad = np.zeros((self.n_nodes, 3))
        disp, vel = pad.copy(), pad.copy()
        disp[:, : self.dim] = self.displacement
        vel[:, : self.dim] = self.velocity
        sig = self.stress(at="nodes")
        dev = sig - np.trace(sig, axis1=1, axis2=2)[:, None, None] * np.eye(3) / 3.0
        vm = np.sqrt(1.5 * np.einsum("nij,nij->n", dev, dev))
        cell_type, cells = self._vtk_cells()
        out = meshio.Mesh(points, [(cell_type, cells)],
                          point_data={"displacement": disp, "velocity": vel,
                                      "stress": sig.reshape(self.n_nodes, 9), "von_mises": vm})
        out.write(path)
        return [path]
