"""Throughput benchmarks of :mod:`fluid` (``grainlab bench fluid``).

``CASES`` maps a name to ``callable(threads) -> list[dict]``; each dict carries
``name, threads, mlups, bytes_per_update, bandwidth_gb_per_s, bandwidth_fraction,
peak_memory_mib`` and more, measured in the same process:

- MLUPS: median over ``repeats`` timed calls of ``n_steps`` steps each (one
  compiled call each, after a warm-up call that compiles), periodic box, TRT,
  double precision.
- bytes per update: ``q * 8 * 3`` (read one population set, write the other,
  plus the write-allocate read of the destination line), e.g. 456 for D3Q19.
- bandwidth: a Numba ``prange`` triad ``a = b + s c`` over 2^25 float64, counted
  as 32 bytes per element (two reads, one write, one write-allocate), median of
  5; ``bandwidth_fraction = mlups * bytes_per_update / bandwidth``.
"""

from __future__ import annotations

import resource
import statistics
import time

import numba
import numpy as np

from ._config import PARALLEL
from .solver import LBMSolver
from .units import Units


@numba.njit(**PARALLEL)
def _triad(a, b, c, s):  # pragma: no cover - compiled
    for i in numba.prange(a.size):
        a[i] = b[i] + s * c[i]


def triad_bandwidth(n: int = 2**25, repeats: int = 5) -> float:
    """Measured memory bandwidth [GB/s] of a parallel triad on the current thread count."""
    a = np.zeros(n)
    b = np.ones(n)
    c = np.full(n, 2.0)
    _triad(a, b, c, 3.0)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _triad(a, b, c, 3.0)
        times.append(time.perf_counter() - t0)
    return 32.0 * n / statistics.median(times) / 1e9


def lbm_throughput(shape, stencil: str, threads: int, n_steps: int = 10,
                   repeats: int = 5, name: str | None = None, triad_n: int = 2**25) -> dict:
    """MLUPS of a periodic TRT box of ``shape`` cells with ``threads`` Numba threads."""
    numba.set_num_threads(int(threads))
    units = Units.from_dt(1.0, 1.0, 1.0)
    s = LBMSolver(shape, units, 0.05, stencil=stencil, collision="trt",
                  check_every=10**9)
    s.advance(None, 2)  # compile / warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        s.advance(None, n_steps)
        times.append(time.perf_counter() - t0)
    s.check()
    cells = int(np.prod(shape))
    mlups = cells * n_steps / statistics.median(times) / 1e6
    q = s.stencil.q
    bytes_per_update = q * 8 * 3
    solver_bytes = sum(a.nbytes for a in (*s._f, s._rho, s._u, s._force))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    del s
    bw = triad_bandwidth(triad_n)
    return {
        "name": name or f"{stencil.lower()}_trt_periodic_{'x'.join(map(str, shape))}",
        "threads": int(threads),
        "mlups": mlups,
        "mlups_runs": [cells * n_steps / t / 1e6 for t in times],
        "bytes_per_update": bytes_per_update,
        "bandwidth_gb_per_s": bw,
        "bandwidth_fraction": mlups * bytes_per_update / 1e3 / bw,
        "mlups_bandwidth_limit": bw * 1e3 / bytes_per_update,
        "solver_memory_mib": solver_bytes / 2**20,
        "peak_memory_mib": peak,
        "cells": cells,
        "steps_per_call": n_steps,
        "precision": "float64",
        "threading_layer": numba.threading_layer(),
    }


def bench_d3q19(threads: int = 1, n: int = 128) -> list[dict]:
    """D3Q19 TRT periodic box of n^3 cells (issue target: 38.5 / 54.3 MLUPS on 1 / 2 threads)."""
    return [lbm_throughput((n, n, n), "D3Q19", threads, name=f"d3q19_trt_periodic_{n}^3")]


def bench_d2q9(threads: int = 1, n: int = 1024) -> list[dict]:
    """D2Q9 TRT periodic box of n^2 cells (lbmpy sits on the bandwidth line: 106 / 192)."""
    return [lbm_throughput((n, n), "D2Q9", threads, n_steps=20,
                           name=f"d2q9_trt_periodic_{n}^2")]


CASES = {
    "d3q19_128": bench_d3q19,
    "d2q9_1024": bench_d2q9,
}
