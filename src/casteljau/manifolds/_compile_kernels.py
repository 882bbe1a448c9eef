"""Compile the kernels into numba's cache in the background (see :mod:`._compiled`).

Started by :func:`._compiled.ready` as
``python -m casteljau.manifolds._compile_kernels STAMP``, with ``CASTELJAU_NUMBA=1`` and
at low priority: it runs small fits that call the kernels with the argument types every
fit passes (numba caches each kernel as it compiles it), then writes the file STAMP.  If
anything fails, STAMP's ``.failed`` file holds the traceback, and no process starts the
compiler again for these sources.  Its ``.lock`` file is removed either way.
"""

from __future__ import annotations

import os
import sys
import traceback
from pathlib import Path


def sphere_walk(m: int = 31):
    """``m`` points of a smooth walk on S² at irregular (hourly-like) times."""
    import numpy as np

    rng = np.random.default_rng(0)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(3.0, 9.0, m - 1))])
    lon = 0.02 * t + 0.1 * np.sin(0.05 * t)
    lat = 0.3 + 0.005 * t + 0.002 * rng.standard_normal(m)
    x = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1)
    return x, t


def rotation_walk(m: int = 20):
    """``m`` rotations (a seeded random walk, Rodrigues' formula) at irregular times."""
    import numpy as np

    rng = np.random.default_rng(0)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, m - 1))])
    R = [np.eye(3)]
    for v in 0.6 * rng.standard_normal((m - 1, 3)) / np.sqrt(3):
        theta = np.linalg.norm(v)
        k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / theta
        step = np.eye(3) + np.sin(theta) * k + (1 - np.cos(theta)) * (k @ k)
        R.append(step @ R[-1])
    return np.array(R), t


def exercise() -> None:
    """The calls that reach every kernel: fits with λ by GCV, a fixed λ and interpolation,
    and the speeds of a resampled curve (as ``casteljau fit`` writes them), on S² and on
    SO(3)."""
    import numpy as np

    from .. import fit, interpolate
    from .rotations import Rotations
    from .sphere import Sphere

    for manifold, (points, t) in [(Sphere(2), sphere_walk()), (Rotations(3), rotation_walk())]:
        fit(manifold, points, t)
        curve = fit(manifold, points, t, lam=10.0).curve
        curve.speed(np.linspace(*curve.domain, 101))
        interpolate(manifold, points, t)


def main(argv: list[str]) -> int:
    stamp = Path(argv[1])
    lock, failed = stamp.with_suffix(".lock"), stamp.with_suffix(".failed")
    try:
        os.nice(10)  # the user's work first
    except (AttributeError, OSError):
        pass
    try:
        exercise()
        partial = stamp.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text("the kernels of these sources are in numba's cache\n")
        os.replace(partial, stamp)
        return 0
    except BaseException:
        failed.write_text(traceback.format_exc())
        return 1
    finally:
        lock.unlink(missing_ok=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
