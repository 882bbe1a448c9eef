"""The compiled kernels: numba (a dependency of casteljau), unless switched off.

The hot maps of the sphere and of SO(3) (``_sphere_kernels``, ``_rotation_kernels``) and the
selected inversion of the influence matrix have kernels compiled by numba.  The environment
variable ``CASTELJAU_NUMBA=0`` turns them off: then every manifold computes in NumPy alone,
with the same formulas (the reference that the tests compare the kernels with).

Kernels compile on their first call, not at import.  :func:`kernel` (called from Python)
and :func:`inner` (called from kernels only) mark a function; the first call of a marked
function imports numba and makes every marked function of its module a numba dispatcher,
which compiles on its own first call.  So ``import casteljau`` does not import numba, and a
process compiles only the kernels it calls.  Each kernel is called with one set of argument
types (C-contiguous, writable float64 arrays of fixed dimensions, from :func:`rows` and
:func:`writable`, int64 integers and bools), so it compiles once.  Numba caches the machine
code of each :func:`kernel` on disk (next to the package, or in the user's cache directory),
and later processes load it instead of compiling it; an :func:`inner` function is not
cached, since its callers' cached code contains it.  The wrappers that nothing calls are not
built: no C callback for any (``no_cfunc_wrapper``), no Python entry point for
:func:`inner` functions (``no_cpython_wrapper``); together they take a tenth of a kernel's
compile time.  ``benchmarks/first_use.py`` measures first use with an empty cache: it is
mostly compiling, about 0.1 s for the smallest kernel and 0.3–1 s for the larger ones, more
for a kernel that allocates arrays (so the callers pass work arrays instead).
"""

from __future__ import annotations

import os
import threading
from importlib.util import find_spec

import numpy as np

#: Whether the kernels are used: numba is installed and ``CASTELJAU_NUMBA`` is not ``0``.
ENABLED = os.environ.get("CASTELJAU_NUMBA", "1") != "0" and find_spec("numba") is not None

_lock = threading.Lock()


class _Lazy:
    """A kernel before its module is compiled: the first call compiles and calls it."""

    __slots__ = ("func", "options")

    def __init__(self, func, options: dict):
        self.func, self.options = func, options

    def __call__(self, *args):
        return _dispatchers(self.func.__globals__)[self.func.__name__](*args)


def kernel(func):
    """Mark ``func`` as a kernel of its module, called from Python (a no-op when the kernels
    are off)."""
    return _Lazy(func, {}) if ENABLED else func


def inner(func):
    """Mark ``func`` as a kernel called from other kernels only (no Python entry point)."""
    return _Lazy(func, {"no_cpython_wrapper": True, "cache": False}) if ENABLED else func


def _dispatchers(namespace: dict) -> dict:
    """Replace the marked functions of a module's ``namespace`` by numba dispatchers.

    All at once, since kernels call each other through the module's globals.
    """
    with _lock:
        lazy = {name: f for name, f in namespace.items() if isinstance(f, _Lazy)}
        if lazy:
            import numba

            for name, f in lazy.items():
                options = {"cache": True, "no_cfunc_wrapper": True, **f.options}
                namespace[name] = numba.njit(**options)(f.func)
    return namespace


def writable(a, dtype=float) -> np.ndarray:
    """``a`` as a C-contiguous, writable array of ``dtype``: one compiled specialisation."""
    return np.require(a, dtype=dtype, requirements=("C", "W"))


def rows(a, shape: tuple[int, ...], point_ndim: int) -> np.ndarray:
    """``a`` broadcast to ``shape`` as a C-contiguous, writable float array ``(rows, *point)``."""
    a = np.asarray(a, dtype=float)
    if a.shape != shape:
        a = np.broadcast_to(a, shape)
    return writable(a).reshape(-1, *shape[len(shape) - point_ndim :])


def tree_levels(width: int, u: np.ndarray, level, y, x, angles: np.ndarray) -> bool:
    """Build De Casteljau trees of ``width = K + 1`` control points level by level.

    ``level(below, size, points)`` is a compiled pass over the level of ``size`` geodesics
    whose end points start at node ``below`` of the level-major node array: with
    ``points`` false, it computes the level's frames; with ``points`` true, the level's
    points and then the frames of the level above (if any).  It returns true on failure,
    which stops here and returns false.  Between frames and points, for the level's
    geodesics ``part``, ``angles[0] = arctan2(y, x)``, ``angles[1] = cos(u·angles[0])``,
    ``angles[2] = sin(u·angles[0])`` in NumPy's vectorised functions, several times faster
    than a compiled scalar loop's.
    """
    below, size = 0, width - 1
    if level(below, size, False):
        return False
    while size:
        part = slice(below + size + 1 - width, below + 2 * size + 1 - width)
        angle = np.arctan2(y[part], x[part], out=angles[0, part])
        scaled = angle * u
        np.cos(scaled, out=angles[1, part])
        np.sin(scaled, out=angles[2, part])
        if level(below, size, True):
            return False
        below += size + 1
        size -= 1
    return True
