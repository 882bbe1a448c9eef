"""Optional compiled kernels for the sphere's two hot maps (``pip install casteljau[fast]``).

The De Casteljau tree of a fit evaluates tens of thousands of geodesics and their adjoints
per gradient; in NumPy each is some twenty passes over memory, here one fused loop.  The
formulas are exactly those of :meth:`Sphere.geodesic_tape` and
:meth:`Sphere.adjoint_geodesic` (tests compare the two).  Without numba, or with the
environment variable ``CASTELJAU_NUMBA=0``, :data:`AVAILABLE` is false and the sphere
uses NumPy alone.
"""

from __future__ import annotations

import numpy as np

from ._compiled import numba, rows

AVAILABLE = numba is not None
#: Batches smaller than this stay in NumPy (the call overhead would dominate).
MIN_BATCH = 512

if AVAILABLE:

    @numba.njit(cache=True)
    def _sin_ratio(sin_ds, d, sin_d, s):
        if d < 1e-6:
            return s * (1.0 - d * d * (s * s - 1.0) / 6.0)
        return sin_ds / sin_d

    @numba.njit(cache=True)
    def geodesic_tape_kernel(x, y, t, out, unit, scalars):  # pragma: no cover - compiled
        """g(t; x, y) row by row; ``scalars`` rows get (cos d, sin d, d, cos td, sin td).

        Returns the number of antipodal pairs (the caller raises).
        """
        rows, n = x.shape
        antipodal = 0
        for b in range(rows):
            c = 0.0
            for i in range(n):
                c += x[b, i] * y[b, i]
            s2 = 0.0
            for i in range(n):
                u = y[b, i] - c * x[b, i]
                unit[b, i] = u
                s2 += u * u
            s = np.sqrt(s2)
            if s < 1e-12 and c < 0.0:
                antipodal += 1
            inverse = 1.0 / s if s > 0.0 else 0.0
            d = np.arctan2(s, c)
            td = t[b] * d
            cos_td = np.cos(td)
            sin_td = np.sin(td)
            for i in range(n):
                unit[b, i] *= inverse
                out[b, i] = cos_td * x[b, i] + sin_td * unit[b, i]
            scalars[b, 0] = c
            scalars[b, 1] = s
            scalars[b, 2] = d
            scalars[b, 3] = cos_td
            scalars[b, 4] = sin_td
        return antipodal

    @numba.njit(cache=True)
    def adjoint_kernel(x, w, t, unit, scalars, w_x, w_y):  # pragma: no cover - compiled
        """The adjoint differentials of the geodesics taped by ``geodesic_tape_kernel``."""
        rows, n = x.shape
        for b in range(rows):
            cos_d = scalars[b, 0]
            sin_d = scalars[b, 1]
            d = scalars[b, 2]
            cos_td = scalars[b, 3]
            sin_td = scalars[b, 4]
            tb = t[b]
            wu = 0.0
            wx = 0.0
            for i in range(n):
                wu += w[b, i] * unit[b, i]
                wx += w[b, i] * x[b, i]
            a = cos_td * wu - sin_td * wx
            r_x = _sin_ratio(sin_d * cos_td - cos_d * sin_td, d, sin_d, 1.0 - tb)
            r_y = _sin_ratio(sin_td, d, sin_d, tb)
            ux = a * (1.0 - tb - r_x * cos_td)
            xx = a * r_x * sin_td
            uy = a * (tb * cos_d - r_y * cos_td)
            xy = a * (r_y * sin_td - tb * sin_d)
            for i in range(n):
                w_x[b, i] = r_x * w[b, i] + ux * unit[b, i] + xx * x[b, i]
                w_y[b, i] = r_y * w[b, i] + uy * unit[b, i] + xy * x[b, i]


class KernelTape:
    """The tape of a compiled geodesic: flattened inputs and forward quantities."""

    __slots__ = ("scalars", "shape", "t", "unit", "x")

    def __init__(self, x, t, unit, scalars, shape):
        self.x, self.t, self.unit, self.scalars, self.shape = x, t, unit, scalars, shape


def geodesic_tape(x, y, t):
    """Compiled :meth:`Sphere.geodesic_tape`: the point and a :class:`KernelTape`."""
    t = np.asarray(t, dtype=float)
    shape = np.broadcast_shapes(np.shape(x), np.shape(y), (*t.shape, 1))
    xs, ys = rows(x, shape, 1), rows(y, shape, 1)
    ts = np.ascontiguousarray(np.broadcast_to(t[..., None], shape)[..., 0], dtype=float).ravel()
    out = np.empty_like(xs)
    unit = np.empty_like(xs)
    scalars = np.empty((len(xs), 5))
    if geodesic_tape_kernel(xs, ys, ts, out, unit, scalars):
        raise ValueError(
            "Sphere.log: points are antipodal, the logarithm (shortest geodesic) is undefined"
        )
    return out.reshape(shape), KernelTape(xs, ts, unit, scalars, shape)


def adjoint(tape: KernelTape, w):
    """Compiled :meth:`Sphere.adjoint_geodesic` from a :class:`KernelTape`."""
    ws = rows(w, tape.shape, 1)
    w_x = np.empty_like(ws)
    w_y = np.empty_like(ws)
    adjoint_kernel(tape.x, ws, tape.t, tape.unit, tape.scalars, w_x, w_y)
    return w_x.reshape(tape.shape), w_y.reshape(tape.shape)
