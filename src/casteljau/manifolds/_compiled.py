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

When the kernels are used is set by ``CASTELJAU_NUMBA``:

* unset or ``auto`` (the default): once they are compiled.  A process that finds no
  compiled kernels in numba's cache fits with NumPy alone (the first fits of a fresh
  install take a fraction of a second instead of the seconds of compiling) and starts one
  background process, at low priority, that compiles them into the cache
  (:mod:`._compile_kernels`) and then leaves a stamp file there.  Every process that sees
  the stamp, including the one that started the compiler (it looks every
  :data:`RECHECK_SECONDS`), uses the kernels from then on, loading them from the cache;
* ``1``: from the first call, compiled then and there (the tests, and benchmarks of the
  kernels themselves);
* ``0``: never.
"""

from __future__ import annotations

import functools
import hashlib
import os
import subprocess
import sys
import threading
import time
from importlib.util import find_spec
from pathlib import Path

import numpy as np


def mode() -> str:
    """``CASTELJAU_NUMBA``: ``auto`` (unset), ``1`` or ``0``, as the module docstring says."""
    return os.environ.get("CASTELJAU_NUMBA", "auto").strip().lower() or "auto"


#: Whether the kernels may be used: numba is installed and ``CASTELJAU_NUMBA`` is not ``0``
#: at import (the kernels' modules are built so).  Between ``auto`` and ``1`` the first
#: :func:`ready` decides: a script may set ``CASTELJAU_NUMBA=1`` after ``import casteljau``.
ENABLED = mode() != "0" and find_spec("numba") is not None
#: How often a process without compiled kernels looks for them (seconds).
RECHECK_SECONDS = 2.0
#: A compiler that has not finished in this long has died (its lock is taken over).
COMPILE_TIMEOUT_SECONDS = 600.0

_lock = threading.Lock()
_ready: bool | None = None  # None until the first ready()
_next_check = 0.0


def ready() -> bool:
    """Whether the compiled kernels are used now (see the module docstring).

    Cheap enough for every call of a hot map: a flag, and at most every
    :data:`RECHECK_SECONDS` the look for the stamp file."""
    global _ready, _next_check
    if _ready or not ENABLED:
        return bool(_ready)
    if _ready is None:
        _ready = mode() == "1"
        if _ready:
            return True
    now = time.monotonic()
    if now < _next_check:
        return False
    _next_check = now + RECHECK_SECONDS
    stamp = stamp_path()
    if stamp.exists():
        _ready = True
    else:
        _start_compiler(stamp)
    return _ready


def _kernel_sources() -> list[Path]:
    """The modules whose kernels the compiler compiles: their text keys the stamp."""
    here = Path(__file__).resolve().parent
    return [
        here / "_compiled.py",
        here / "_sphere_kernels.py",
        here / "_rotation_kernels.py",
        here.parent / "influence.py",
        here.parent / "preconditioner.py",
    ]


@functools.cache
def stamp_path() -> Path:
    """The stamp that says the kernels of these sources are in numba's cache.

    In ``NUMBA_CACHE_DIR`` when it is set (numba's cache is there), else in the
    ``__pycache__`` beside the kernels (where numba puts its cache) when it can be
    written, else in the user's cache folder.  Its name holds a hash of the kernels'
    sources and of the numba and Python versions: a changed kernel is compiled again.
    Computed once per process."""
    key = hashlib.sha256(sys.version.encode())
    try:
        from importlib.metadata import version

        key.update(version("numba").encode())
    except Exception:  # numba without metadata: the sources still key the stamp
        pass
    for path in _kernel_sources():
        key.update(path.read_bytes())
    name = f"casteljau-kernels-{key.hexdigest()[:20]}.ready"
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / name
    beside = Path(__file__).resolve().parent / "__pycache__"
    try:
        beside.mkdir(exist_ok=True)
        if os.access(beside, os.W_OK):
            return beside / name
    except OSError:
        pass
    return Path.home() / ".cache" / "casteljau" / name


def _start_compiler(stamp: Path) -> None:
    """Start the background compiler unless one runs, or one failed on these sources (its
    ``.failed`` file says why: this process and later ones keep to NumPy)."""
    lock, failed = stamp.with_suffix(".lock"), stamp.with_suffix(".failed")
    if failed.exists():
        return
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        try:
            if time.time() - lock.stat().st_mtime < COMPILE_TIMEOUT_SECONDS:
                return  # compiling now
            lock.unlink()  # a compiler that died
        except FileNotFoundError:
            pass
        descriptor = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except OSError:  # taken by another process just now, or no folder to write in
        return
    os.close(descriptor)
    try:
        subprocess.Popen(
            [sys.executable, "-m", "casteljau.manifolds._compile_kernels", str(stamp)],
            env={**os.environ, "CASTELJAU_NUMBA": "1"},
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # not stopped with this process, nor by its Ctrl-C
        )
    except OSError:  # no new processes here: NumPy alone
        lock.unlink(missing_ok=True)


class _Lazy:
    """A kernel before its module is compiled: the first call compiles and calls it."""

    __slots__ = ("func", "options")

    def __init__(self, func, options: dict):
        self.func, self.options = func, options

    def __call__(self, *args):
        if not ready() or "no_cpython_wrapper" in self.options:
            # not compiled yet: the same code in Python (an inner function is called from
            # Python only so, from a kernel that runs in Python)
            return self.func(*args)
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
    if (
        type(a) is np.ndarray
        and a.dtype == dtype
        and a.flags.c_contiguous
        and a.flags.writeable
        and a.flags.aligned
    ):
        return a  # the common case, without np.require's checks (a tenth of a kernel call)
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
