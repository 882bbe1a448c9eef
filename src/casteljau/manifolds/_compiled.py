"""The optional accelerator: numba, when it is installed and not switched off.

``pip install casteljau[fast]`` installs it; the environment variable ``CASTELJAU_NUMBA=0``
turns it off (then every manifold computes in NumPy alone).  Kernels are compiled with
``cache=True``: once per installation, then loaded from numba's cache.
"""

from __future__ import annotations

import os

import numpy as np


def _load_numba():
    if os.environ.get("CASTELJAU_NUMBA", "1") == "0":
        return None
    try:
        import numba
    except ImportError:  # the optional dependency is absent: NumPy only
        return None
    return numba


numba = _load_numba()


def rows(a, shape: tuple[int, ...], point_ndim: int) -> np.ndarray:
    """``a`` broadcast to ``shape`` as a C-contiguous float array of ``(rows, *point)``."""
    a = np.asarray(a, dtype=float)
    if a.shape != shape:
        a = np.broadcast_to(a, shape)
    return np.ascontiguousarray(a).reshape(-1, *shape[len(shape) - point_ndim :])
