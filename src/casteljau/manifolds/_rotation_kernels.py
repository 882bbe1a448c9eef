"""Optional compiled kernels for the hot maps of SO(3) (``pip install casteljau[fast]``).

A fit on SO(3) evaluates thousands of geodesics and their adjoints per gradient, each on
3×3 matrices; in NumPy every one of the formulas' steps is a pass over memory with tiny
inner dimensions, here one fused loop per row.  The formulas are exactly those of the
``n = 3`` branches of :meth:`Rotations.geodesic_tape`, :meth:`Rotations.adjoint_geodesic`
and :func:`_log_vector3` (tests compare them).  Without numba, or with the environment
variable ``CASTELJAU_NUMBA=0``, :data:`AVAILABLE` is false and the rotations use NumPy
alone.
"""

from __future__ import annotations

import numpy as np

from ._compiled import numba, rows

AVAILABLE = numba is not None
#: Batches (of rotations) smaller than this stay in NumPy (the call overhead would dominate).
MIN_BATCH = 8

if AVAILABLE:

    @numba.njit(cache=True)
    def _log_row(q, v, b):  # pragma: no cover - compiled
        """Axis vector of log q into ``v`` (as ``_log_vector3``); False at an angle π."""
        w0 = 0.5 * (q[2, 1] - q[1, 2])
        w1 = 0.5 * (q[0, 2] - q[2, 0])
        w2 = 0.5 * (q[1, 0] - q[0, 1])
        s = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        c = 0.5 * (q[0, 0] + q[1, 1] + q[2, 2] - 1.0)
        theta = np.arctan2(s, c)
        if s < 1e-12 and c < 0.0:
            v[b, 0] = v[b, 1] = v[b, 2] = 0.0
            return False
        ratio = 1.0 if s < 1e-300 else theta / s
        v[b, 0], v[b, 1], v[b, 2] = ratio * w0, ratio * w1, ratio * w2
        if theta > 2.5:
            # (Q + Qᵀ)/2 = cos θ I + (1 - cos θ) a aᵀ: the axis from the largest diagonal
            # entry's column, the sign from w
            col = 0
            best = -np.inf
            for i in range(3):
                d = (q[i, i] - c) / (1.0 - c)
                if d > best:
                    best, col = d, i
            a = np.empty(3)
            for i in range(3):
                a[i] = (0.5 * (q[i, col] + q[col, i]) - (c if i == col else 0.0)) / (1.0 - c)
            norm = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
            dot = 0.0
            for i in range(3):
                a[i] /= norm
                dot += a[i] * (w0 if i == 0 else (w1 if i == 1 else w2))
            sign = -1.0 if dot < 0.0 else 1.0
            for i in range(3):
                v[b, i] = sign * a[i] * theta
        return True

    @numba.njit(cache=True)
    def _half_sinc(s, theta, sin_s):
        if theta < 1e-6:
            return 0.5 * s * (1.0 - s * s * theta * theta / 24.0)
        return sin_s / theta

    @numba.njit(cache=True)
    def _half_sin_ratio(s, theta, sin_s, sin_1):
        if theta < 1e-6:
            return s * (1.0 - theta * theta * (s * s - 1.0) / 24.0)
        return sin_s / sin_1

    @numba.njit(cache=True)
    def _relative(x, y, b, q):  # pragma: no cover - compiled
        """``q = x[b]ᵀ y[b]``, the rotation from ``x[b]`` to ``y[b]``."""
        for i in range(3):
            for j in range(3):
                q[i, j] = x[b, 0, i] * y[b, 0, j] + x[b, 1, i] * y[b, 1, j]
                q[i, j] += x[b, 2, i] * y[b, 2, j]

    @numba.njit(cache=True)
    def log_kernel(x, y, v):  # pragma: no cover - compiled
        """Axis vectors of log(xᵀy) row by row; returns the number of angles π."""
        rows = x.shape[0]
        q = np.empty((3, 3))
        failed = 0
        for b in range(rows):
            _relative(x, y, b, q)
            if not _log_row(q, v, b):
                failed += 1
        return failed

    @numba.njit(cache=True)
    def geodesic_tape_kernel(x, y, t, out, v, scalars):  # pragma: no cover - compiled
        """x exp(t log(xᵀy)) row by row.

        ``v`` gets the axis vectors, ``scalars`` rows (θ, cos θ/2, sin θ/2, cos tθ/2,
        sin tθ/2).  Returns the number of angles π (the caller raises).
        """
        rows = x.shape[0]
        q = np.empty((3, 3))
        step = np.empty((3, 3))
        failed = 0
        for b in range(rows):
            _relative(x, y, b, q)
            if not _log_row(q, v, b):
                failed += 1
            v0, v1, v2 = v[b, 0], v[b, 1], v[b, 2]
            theta = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            half = 0.5 * theta
            t_half = t[b] * half
            cos_th = np.cos(t_half)
            sin_th = np.sin(t_half)
            scalars[b, 0] = theta
            scalars[b, 1] = np.cos(half)
            scalars[b, 2] = np.sin(half)
            scalars[b, 3] = cos_th
            scalars[b, 4] = sin_th
            sinc = _half_sinc(t[b], theta, sin_th)  # sin(tθ/2)/θ
            a = 2.0 * cos_th * sinc  # sin(tθ)/θ
            bb = 2.0 * sinc * sinc  # (1 - cos tθ)/θ²
            c = 1.0 - 2.0 * sin_th * sin_th  # cos(tθ)
            step[0, 0] = c + bb * (v0 * v0)
            step[1, 1] = c + bb * (v1 * v1)
            step[2, 2] = c + bb * (v2 * v2)
            step[0, 1] = -a * v2 + bb * (v0 * v1)
            step[1, 0] = a * v2 + bb * (v1 * v0)
            step[0, 2] = a * v1 + bb * (v0 * v2)
            step[2, 0] = -a * v1 + bb * (v2 * v0)
            step[1, 2] = -a * v0 + bb * (v1 * v2)
            step[2, 1] = a * v0 + bb * (v2 * v1)
            for i in range(3):
                for j in range(3):
                    out[b, i, j] = (x[b, i, 0] * step[0, j] + x[b, i, 1] * step[1, j]) + x[
                        b, i, 2
                    ] * step[2, j]
        return failed

    @numba.njit(cache=True)
    def adjoint_kernel(w, t, v, scalars, w_x, w_y):  # pragma: no cover - compiled
        """The adjoint differentials of the geodesics taped by ``geodesic_tape_kernel``."""
        rows = w.shape[0]
        for b in range(rows):
            theta = scalars[b, 0]
            cos_h = scalars[b, 1]
            sin_h = scalars[b, 2]
            cos_th = scalars[b, 3]
            sin_th = scalars[b, 4]
            tb = t[b]
            s = 1.0 - tb
            sin_sh = sin_h * cos_th - cos_h * sin_th  # sin((1 - t)θ/2)
            cos_sh = cos_h * cos_th + sin_h * sin_th  # cos((1 - t)θ/2)
            o0 = 0.5 * (w[b, 2, 1] - w[b, 1, 2])
            o1 = 0.5 * (w[b, 0, 2] - w[b, 2, 0])
            o2 = 0.5 * (w[b, 1, 0] - w[b, 0, 1])
            v0, v1, v2 = v[b, 0], v[b, 1], v[b, 2]
            d2 = theta * theta
            k = (v0 * o0 + v1 * o1 + v2 * o2) / (d2 if d2 > 0.0 else 1.0)
            al0, al1, al2 = k * v0, k * v1, k * v2
            re0, re1, re2 = o0 - al0, o1 - al1, o2 - al2
            cr0 = v1 * o2 - v2 * o1  # θ · (axis × rest)
            cr1 = v2 * o0 - v0 * o2
            cr2 = v0 * o1 - v1 * o0
            r_x = _half_sin_ratio(s, theta, sin_sh, sin_h)
            r_y = _half_sin_ratio(tb, theta, sin_th, sin_h)
            px = r_x * cos_th
            cx = r_x * _half_sinc(tb, theta, sin_th)
            py = r_y * cos_sh
            cy = r_y * _half_sinc(s, theta, sin_sh)
            x0 = s * al0 + px * re0 + cx * cr0
            x1 = s * al1 + px * re1 + cx * cr1
            x2 = s * al2 + px * re2 + cx * cr2
            y0 = tb * al0 + py * re0 - cy * cr0
            y1 = tb * al1 + py * re1 - cy * cr1
            y2 = tb * al2 + py * re2 - cy * cr2
            _hat_into(w_x, b, x0, x1, x2)
            _hat_into(w_y, b, y0, y1, y2)

    @numba.njit(cache=True)
    def transport_kernel(v, w, out):  # pragma: no cover - compiled
        """e^{-V/2} W e^{V/2} row by row, Rodrigues' formula as in ``_expm_skew3``."""
        rows = v.shape[0]
        omega = np.empty((3, 3))
        half = np.empty((3, 3))
        left = np.empty((3, 3))
        for b in range(rows):
            for i in range(3):
                for j in range(3):
                    omega[i, j] = -0.5 * v[b, i, j]
            a0, a1, a2 = omega[2, 1], omega[0, 2], omega[1, 0]
            theta = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if theta < 1e-6:
                sa = 1.0 - theta**2 / 6.0
                sb = 0.5 - theta**2 / 24.0
            else:
                sa = np.sin(theta) / theta
                sb = (1.0 - np.cos(theta)) / theta**2
            for i in range(3):
                for j in range(3):
                    sq = omega[i, 0] * omega[0, j] + omega[i, 1] * omega[1, j]
                    sq += omega[i, 2] * omega[2, j]
                    half[i, j] = (sa * omega[i, j] + sb * sq) + (1.0 if i == j else 0.0)
            for i in range(3):
                for j in range(3):
                    left[i, j] = (half[i, 0] * w[b, 0, j] + half[i, 1] * w[b, 1, j]) + half[
                        i, 2
                    ] * w[b, 2, j]
            for i in range(3):
                for j in range(3):
                    out[b, i, j] = (left[i, 0] * half[j, 0] + left[i, 1] * half[j, 1]) + left[
                        i, 2
                    ] * half[j, 2]

    @numba.njit(cache=True)
    def _hat_into(out, b, a0, a1, a2):
        out[b, 0, 0] = out[b, 1, 1] = out[b, 2, 2] = 0.0
        out[b, 2, 1], out[b, 0, 2], out[b, 1, 0] = a0, a1, a2
        out[b, 1, 2], out[b, 2, 0], out[b, 0, 1] = -a0, -a1, -a2


_PI_MESSAGE = "Rotations.log: rotations differ by an angle of π, the logarithm is not unique"


class KernelTape:
    """The tape of a compiled geodesic: flattened times, axis vectors and scalars."""

    __slots__ = ("scalars", "shape", "t", "v")

    def __init__(self, t, v, scalars, shape):
        self.t, self.v, self.scalars, self.shape = t, v, scalars, shape


def _shape(*shapes):
    """The broadcast shape, without NumPy's general machinery when all agree."""
    first = shapes[0]
    if all(s == first for s in shapes[1:]):
        return first
    return np.broadcast_shapes(*shapes)


def log_vector(x, y):
    """Compiled ``_log_vector3(xᵀ y)``: axis vectors of shape ``(..., 3)``."""
    shape = _shape(np.shape(x), np.shape(y))
    v = np.empty((int(np.prod(shape[:-2])), 3))
    if log_kernel(rows(x, shape, 2), rows(y, shape, 2), v):
        raise ValueError(_PI_MESSAGE)
    return v.reshape(*shape[:-2], 3)


def transport_direction(v, w):
    """Compiled ``Rotations(3).transport_direction``: e^{-V/2} W e^{V/2}."""
    shape = _shape(np.shape(v), np.shape(w))
    ws = rows(w, shape, 2)
    out = np.empty_like(ws)
    transport_kernel(rows(v, shape, 2), ws, out)
    return out.reshape(shape)


def geodesic_tape(x, y, t):
    """Compiled ``Rotations(3).geodesic_tape``: the point and a :class:`KernelTape`."""
    t = np.asarray(t, dtype=float)
    shape = _shape(np.shape(x), np.shape(y))
    if t.ndim:
        shape = np.broadcast_shapes(shape, (*t.shape, 1, 1))
    xs, ys = rows(x, shape, 2), rows(y, shape, 2)
    ts = np.ascontiguousarray(np.broadcast_to(t, shape[:-2])).ravel()
    out = np.empty_like(xs)
    v = np.empty((len(xs), 3))
    scalars = np.empty((len(xs), 5))
    if geodesic_tape_kernel(xs, ys, ts, out, v, scalars):
        raise ValueError(_PI_MESSAGE)
    return out.reshape(shape), KernelTape(ts, v, scalars, shape)


def adjoint(tape: KernelTape, w):
    """Compiled ``Rotations(3).adjoint_geodesic`` from a :class:`KernelTape`."""
    ws = rows(w, tape.shape, 2)
    w_x = np.empty_like(ws)
    w_y = np.empty_like(ws)
    adjoint_kernel(ws, tape.t, tape.v, tape.scalars, w_x, w_y)
    return w_x.reshape(tape.shape), w_y.reshape(tape.shape)
