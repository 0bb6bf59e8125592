"""The one place that sets Numba options for :mod:`fluid`.

- ``cache=True`` everywhere, so compiled kernels are reused across runs
  (compile time is user-visible).
- ``error_model='numpy'`` on hot kernels: a division by zero gives inf/NaN
  instead of a checked Python exception (the checked model costs ~1.9x); the
  solver detects NaN itself through a status check.
- ``fastmath=False``: no test has shown that reassociation changes nothing that
  matters, and it would break bitwise reproducibility across thread counts.
- The threading layer is set explicitly to ``omp`` when Numba's OpenMP pool is
  available (under TBB a two-chunk ``prange`` was seen to run on one thread);
  an explicit ``NUMBA_THREADING_LAYER`` environment variable wins.
"""

from __future__ import annotations

import logging
import os

import numba

_log = logging.getLogger(__name__)


def _select_threading_layer() -> str:
    if os.environ.get("NUMBA_THREADING_LAYER"):
        return numba.config.THREADING_LAYER
    try:
        from numba.np.ufunc import omppool  # noqa: F401
    except ImportError:
        _log.info("Numba OpenMP threading layer unavailable; keeping %s",
                  numba.config.THREADING_LAYER)
        return numba.config.THREADING_LAYER
    numba.config.THREADING_LAYER = "omp"
    return "omp"


THREADING_LAYER = _select_threading_layer()

#: options of ordinary (cold-path) kernels
JIT = {"cache": True, "fastmath": False}
#: options of hot serial kernels
HOT = {"cache": True, "fastmath": False, "error_model": "numpy"}
#: options of hot parallel kernels (``prange`` over the outer axis)
PARALLEL = {"cache": True, "fastmath": False, "error_model": "numpy", "parallel": True}
