"""Throughput benchmarks of the FEM package (``grainlab bench fem``).

:data:`CASES` maps a name to a callable ``(threads: int) -> list[dict]``; each
dict holds ``name``, ``threads`` and figures whose key carries the unit.

The FEM path is NumPy/SciPy only (scikit-fem assembly, SuperLU, sparse
mat-vec), all single-threaded here, so ``threads`` is recorded but does not
change the work; it is kept for a uniform CLI.
"""

from __future__ import annotations

import resource
import statistics
import time
from collections.abc import Callable

import numpy as np

from .body import ElasticBody
from .material import ElasticMaterial
from .mesh import box_mesh


def _peak_memory_mib() -> float:
    """Peak resident memory of this process so far [MiB] (Linux ru_maxrss is in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def hex_plate(threads: int = 1, divisions: tuple[int, int, int] = (60, 60, 8),
              n_steps: int = 5) -> list[dict]:
    """Q1 hexahedral plate, 1 x 1 x 8/60 m, clamped on one face (~100,000 dofs).

    Measures: assembly of K and M (``assembly_s``, ``dofs_per_s`` = dofs /
    assembly time), the Newmark effective-stiffness factorisation
    (``factorisation_s``, SuperLU in symmetric mode), one Newmark step (a
    back-solve plus mat-vecs, median of ``n_steps``), the explicit
    ``stable_dt()`` estimate (Lanczos) and one central-difference step (one
    mat-vec, median). A plate rather than a cube: SuperLU has no nested
    dissection, and a cube of the same size fills in far more.
    """
    steel = ElasticMaterial(2e11, 0.3, 7800.0)
    lengths = (1.0, 1.0, divisions[2] / divisions[0])
    mesh = box_mesh(lengths, divisions, "hex")
    t0 = time.perf_counter()
    newmark = ElasticBody(mesh, steel, order=1, integrator="newmark")
    assembly = time.perf_counter() - t0
    newmark.fix("left")
    load = np.zeros((newmark.n_nodes, 3))
    top = np.isclose(newmark.nodes[2], lengths[2])
    load[top, 2] = -1e3 / top.sum()
    newmark.apply_nodal_forces(load)
    dt = 1e-6
    t0 = time.perf_counter()
    newmark.factorise(dt)
    factorisation = time.perf_counter() - t0
    newmark.step(dt)  # initial acceleration (CG on the mass) + first step
    times = []
    for _ in range(n_steps):
        t0 = time.perf_counter()
        newmark.step(dt)
        times.append(time.perf_counter() - t0)
    newmark_step = statistics.median(times)

    central = ElasticBody(mesh, steel, order=1, integrator="central")
    central.fix("left")
    central.apply_nodal_forces(load)
    t0 = time.perf_counter()
    dt_c = central.stable_dt()
    stable_dt_s = time.perf_counter() - t0
    central.step(0.9 * dt_c)
    times = []
    for _ in range(max(n_steps, 20)):
        t0 = time.perf_counter()
        central.step(0.9 * dt_c)
        times.append(time.perf_counter() - t0)
    central_step = statistics.median(times)
    return [{
        "name": "hex_plate",
        "threads": int(threads),
        "n_dofs": int(newmark.n_dofs),
        "n_elements": int(mesh.t.shape[1]),
        "assembly_s": assembly,
        "dofs_per_s": newmark.n_dofs / assembly,
        "factorisation_s": factorisation,
        "newmark_step_s": newmark_step,
        "stable_dt_estimate_s": stable_dt_s,
        "central_step_s": central_step,
        "central_stable_dt_s": dt_c,
        "peak_memory_mib": _peak_memory_mib(),
    }]


CASES: dict[str, Callable[..., list[dict]]] = {"hex_plate": hex_plate}
