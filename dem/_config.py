"""Numba options for the DEM kernels: the one place they are set.

``error_model='numpy'`` on hot kernels: Numba's default Python error model
checks every division for zero, which cost 1.8-1.95x on the contact loop.
``fastmath`` stays off: no test has shown that it changes nothing that matters.
The threading layer is chosen explicitly (OpenMP when available): under TBB a
two-chunk ``prange`` was measured to run on one thread.
"""

from __future__ import annotations

import numba

JIT = {"cache": True}
HOT = {"cache": True, "error_model": "numpy"}
PARALLEL = {"cache": True, "error_model": "numpy", "parallel": True}


def _select_threading_layer() -> None:
    if numba.config.THREADING_LAYER not in ("default", ""):
        return  # chosen by the user through NUMBA_THREADING_LAYER
    try:
        from numba.np.ufunc import omppool  # noqa: F401
    except ImportError:
        numba.config.THREADING_LAYER = "workqueue"
    else:
        numba.config.THREADING_LAYER = "omp"


_select_threading_layer()
