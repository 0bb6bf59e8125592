"""Meshes: structured boxes, meshes from files, and the degenerate-element check.

Meshes are scikit-fem meshes (``MeshTet``, ``MeshHex`` in 3D; ``MeshTri``,
``MeshQuad`` in 2D) with linear geometry. scikit-fem meshes legitimately mix
element orientations (``MeshTet.init_tensor`` does), so the check rejects only
elements whose volume is (near) zero or, for quadrilaterals and hexahedra,
whose Jacobian changes sign inside the element (a tangled element).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import skfem

from .errors import DegenerateMeshError, FemInputError

#: Element families of the supported meshes, by scikit-fem mesh class.
SUPPORTED_MESHES = {
    skfem.MeshTet1: "tet",
    skfem.MeshHex1: "hex",
    skfem.MeshTri1: "tri",
    skfem.MeshQuad1: "quad",
}

_BOX_MESHES = {"tet": skfem.MeshTet1, "hex": skfem.MeshHex1,
               "tri": skfem.MeshTri1, "quad": skfem.MeshQuad1}


def mesh_kind(mesh: skfem.Mesh) -> str:
    """Return ``"tet"``, ``"hex"``, ``"tri"`` or ``"quad"`` for a supported mesh.

    Raises
    ------
    FemInputError
        For any other mesh type (quadratic geometry, wedges, lines).
    """
    for cls, kind in SUPPORTED_MESHES.items():
        if type(mesh) is cls:
            return kind
    raise FemInputError(
        f"mesh of type {type(mesh).__name__} is not supported; use a linear-geometry "
        "MeshTet, MeshHex (3D) or MeshTri, MeshQuad (2D); for quadratic elements pass "
        "the linear mesh with order=2"
    )


def box_mesh(
    lengths: Sequence[float],
    divisions: Sequence[int],
    element: str = "hex",
    origin: Sequence[float] | None = None,
) -> skfem.Mesh:
    """Structured mesh of a box (3D) or rectangle (2D) with tagged faces.

    Parameters
    ----------
    lengths : (dim,) float [m]
        Edge lengths ``(Lx, Ly[, Lz])``; dim = 2 or 3.
    divisions : (dim,) int
        Number of element layers along each axis (>= 1).
    element : {"hex", "tet"} in 3D, {"quad", "tri"} in 2D
        Element shape. ``"tet"`` splits each hexahedron into tetrahedra.
    origin : (dim,) float [m], optional
        Lower corner; default the coordinate origin.

    Returns
    -------
    skfem.Mesh
        With boundary tags ``left``/``right`` (x min/max), ``bottom``/``top``
        (y min/max) and, in 3D, ``front``/``back`` (z min/max).

    Raises
    ------
    FemInputError
        On non-positive lengths or divisions, mismatched sizes or an element
        shape that does not fit the dimension.
    """
    lengths = np.asarray(lengths, dtype=float)
    divisions = np.asarray(divisions)
    dim = lengths.size
    if dim not in (2, 3) or lengths.shape != (dim,):
        raise FemInputError(f"lengths={lengths.tolist()} must have 2 or 3 entries")
    if divisions.shape != (dim,):
        raise FemInputError(
            f"divisions={divisions.tolist()} must have {dim} entries, one per axis of lengths"
        )
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise FemInputError(f"lengths={lengths.tolist()} must be finite and positive [m]")
    if not np.issubdtype(divisions.dtype, np.integer) or np.any(divisions < 1):
        raise FemInputError(f"divisions={divisions.tolist()} must be integers >= 1")
    allowed = ("hex", "tet") if dim == 3 else ("quad", "tri")
    if element not in allowed:
        raise FemInputError(f"element={element!r} is not one of {allowed} for a {dim}D box")
    origin = np.zeros(dim) if origin is None else np.asarray(origin, dtype=float)
    if origin.shape != (dim,) or not np.all(np.isfinite(origin)):
        raise FemInputError(f"origin={origin.tolist()} must be {dim} finite numbers [m]")
    axes = [o + np.linspace(0.0, length, int(n) + 1)
            for o, length, n in zip(origin, lengths, divisions, strict=True)]
    return _BOX_MESHES[element].init_tensor(*axes).with_defaults()


def load_mesh(path: str | Path) -> skfem.Mesh:
    """Read a mesh from any file format meshio reads and check it.

    Parameters
    ----------
    path : str or pathlib.Path
        Mesh file (``.msh``, ``.vtu``, ``.xdmf``, ...). Cell sets and facet sets
        stored in the file become ``mesh.subdomains`` / ``mesh.boundaries``.

    Returns
    -------
    skfem.Mesh
        A linear tet/hex (3D) or tri/quad (2D) mesh, checked by
        :func:`check_mesh`.

    Raises
    ------
    FemInputError
        If the file does not exist or holds an unsupported element type.
    DegenerateMeshError
        If an element has (near) zero volume.
    """
    path = Path(path)
    if not path.is_file():
        raise FemInputError(f"path={str(path)!r} is not a file; give an existing mesh file")
    mesh = skfem.Mesh.load(path)
    mesh_kind(mesh)
    check_mesh(mesh)
    return mesh


def element_jacobians(mesh: skfem.Mesh) -> np.ndarray:
    """Jacobian determinants of the reference-to-physical map of each element.

    Evaluated at the vertices for simplices (constant) and at the 2-point
    Gauss points per direction for quadrilaterals and hexahedra (the points
    the stiffness is integrated at).

    Parameters
    ----------
    mesh : skfem.Mesh
        A supported linear mesh.

    Returns
    -------
    (n_elements, n_points) float [m^dim / reference measure]
        Signed determinants.
    """
    kind = mesh_kind(mesh)
    if kind in ("tet", "tri"):
        points = type(mesh).init_refdom().p
    else:
        g = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)
        grids = np.meshgrid(*([g] * mesh.dim()), indexing="ij")
        points = np.stack([c.ravel() for c in grids])
    with np.errstate(divide="ignore", invalid="ignore"):  # the mapping inverts J of flat elements
        return np.asarray(mesh._mapping().detDF(points))


def check_mesh(mesh: skfem.Mesh, rtol: float = 1e-10) -> None:
    """Reject degenerate (zero-volume) and tangled elements.

    An element fails if ``|det J| <= rtol * h**dim`` (see
    :func:`element_jacobians`), with ``h`` its longest vertex distance, or
    (quadrilaterals, hexahedra) if ``det J`` changes sign between its Gauss
    points. Mixed orientations between elements are accepted.

    Parameters
    ----------
    mesh : skfem.Mesh
        Mesh to check.
    rtol : float [-]
        Relative volume threshold.

    Raises
    ------
    DegenerateMeshError
        Naming the first bad element, its vertices and its volume measure.
    """
    kind = mesh_kind(mesh)
    if mesh.t.shape[1] == 0:
        raise DegenerateMeshError("mesh has no elements; give a mesh with at least one element")
    detj = element_jacobians(mesh)
    pts = mesh.p[:, mesh.t]  # (dim, n_corners, n_elements)
    diffs = pts[:, :, None, :] - pts[:, None, :, :]
    h = np.sqrt((diffs**2).sum(axis=0)).max(axis=(0, 1))  # (n_elements,)
    scale = rtol * h**mesh.dim()
    bad = np.any(np.abs(detj) <= scale[:, None], axis=1)
    if kind in ("hex", "quad"):
        bad |= ~(np.all(detj > 0, axis=1) | np.all(detj < 0, axis=1))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise DegenerateMeshError(
            f"{int(bad.sum())} degenerate or tangled element(s); element {k} with vertices "
            f"{mesh.t[:, k].tolist()} has Jacobians {detj[k].tolist()} "
            f"(allowed: |det J| > {scale[k]:.3g} and one sign per element); "
            "remove or re-mesh these elements"
        )


def pair_ids(entities: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Index of each vertex pair among the 2-vertex entities (edges or 2D facets).

    Parameters
    ----------
    entities : (2, n_entities) int
        Vertex pairs of the mesh, e.g. ``mesh.edges`` (3D) or ``mesh.facets`` (2D).
    pairs : (2, m) int
        Vertex pairs to look up, in any order within a pair.

    Returns
    -------
    (m,) int64
        Column of ``entities`` holding each pair.
    """
    n = int(max(entities.max(), pairs.max())) + 1
    keys = np.sort(entities, axis=0)
    keys = keys[0].astype(np.int64) * n + keys[1]
    order = np.argsort(keys)
    query = np.sort(pairs, axis=0)
    query = query[0].astype(np.int64) * n + query[1]
    pos = np.searchsorted(keys, query, sorter=order)
    ids = order[np.clip(pos, 0, len(order) - 1)]
    if not np.array_equal(keys[ids], query):
        raise FemInputError("vertex pair not found among the mesh edges; the mesh is inconsistent")
    return ids.astype(np.int64)
