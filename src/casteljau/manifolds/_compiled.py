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


def tree_levels(width: int, u: np.ndarray, frames, points, y, x, angles: np.ndarray) -> bool:
    """Build De Casteljau trees of ``width = K + 1`` control points level by level.

    For each level from the bottom, with ``below`` its first node in the level-major node
    array and ``size`` its number of geodesics: ``frames(below, size)`` (a compiled pass;
    true on failure, which stops here and returns false), then, for the level's geodesics
    ``level``, ``angles[0] = arctan2(y, x)``, ``angles[1] = cos(u·angles[0])``,
    ``angles[2] = sin(u·angles[0])`` in NumPy's vectorised functions, several times faster
    than a compiled scalar loop's, then ``points(below, size)`` (a compiled pass).
    """
    below = 0
    for size in range(width - 1, 0, -1):
        if frames(below, size):
            return False
        level = slice(below + size + 1 - width, below + 2 * size + 1 - width)
        angle = np.arctan2(y[level], x[level], out=angles[0, level])
        scaled = angle * u
        np.cos(scaled, out=angles[1, level])
        np.sin(scaled, out=angles[2, level])
        points(below, size)
        below += size + 1
    return True
