"""Compiled kernels for the sphere's hot maps (numba; see :mod:`._compiled`).

The De Casteljau tree of a fit evaluates tens of thousands of geodesics and their adjoints
per gradient; in NumPy each is some twenty passes over memory, here one fused loop.  The
formulas are exactly those of :meth:`Sphere.geodesic_tape` and
:meth:`Sphere.adjoint_geodesic` (tests compare the two).  With the environment variable
``CASTELJAU_NUMBA=0`` (or without numba), :data:`AVAILABLE` is false and the sphere uses
NumPy alone.
"""

from __future__ import annotations

import numpy as np

from ._compiled import ENABLED, inner, kernel, ready, rows, tree_levels, writable

AVAILABLE = ENABLED


def usable() -> bool:
    """Whether the maps take these kernels now: :data:`AVAILABLE` (the tests switch it off
    to compare with NumPy) and compiled (:func:`._compiled.ready`)."""
    return AVAILABLE and ready()


#: Batches smaller than this stay in NumPy (the call overhead would dominate: a kernel
#: call costs about as much as five small NumPy operations).
MIN_BATCH = 8
#: Fewer evaluations than this go through the tree level by level.
MIN_TREE = 16
#: The error of ``Sphere.log`` (and of every path that needs it) at antipodal points.
ANTIPODAL_MESSAGE = (
    "Sphere.log: points are antipodal, the logarithm (shortest geodesic) is undefined"
)


@inner
def _sin_ratio(sin_ds, d, sin_d, s):
    if d < 1e-6:
        return s * (1.0 - d * d * (s * s - 1.0) / 6.0)
    return sin_ds / sin_d


@inner
def _adjoint_weights(cos_d, sin_d, d, cos_td, sin_td, t, a):
    """The coefficients of the geodesic's adjoint: ``w_x = r_x w + ux û + xx x`` and
    ``w_y = r_y w + uy û + xy x``, with ``a = ⟨w, ġ/d⟩`` (see ``Sphere.adjoint_geodesic``)."""
    r_x = _sin_ratio(sin_d * cos_td - cos_d * sin_td, d, sin_d, 1.0 - t)
    r_y = _sin_ratio(sin_td, d, sin_d, t)
    ux = a * (1.0 - t - r_x * cos_td)
    xx = a * r_x * sin_td
    uy = a * (t * cos_d - r_y * cos_td)
    xy = a * (r_y * sin_td - t * sin_d)
    return r_x, r_y, ux, xx, uy, xy


@kernel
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
        scalars[b, 0] = np.cos(d)  # as Sphere.geodesic_tape: exact weights at the ends
        scalars[b, 1] = np.sin(d)
        scalars[b, 2] = d
        scalars[b, 3] = cos_td
        scalars[b, 4] = sin_td
    return antipodal


@kernel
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
        r_x, r_y, ux, xx, uy, xy = _adjoint_weights(cos_d, sin_d, d, cos_td, sin_td, tb, a)
        for i in range(n):
            w_x[b, i] = r_x * w[b, i] + ux * unit[b, i] + xx * x[b, i]
            w_y[b, i] = r_y * w[b, i] + uy * unit[b, i] + xy * x[b, i]


@kernel
def residual_frames_kernel(left, centre, right, unit, direction, scalars):  # pragma: no cover
    """The midpoints and residual frames of the second differences, row by row.

    For the stencil ``j`` of ``p = left[j]``, ``x = centre[j]``, ``q = right[j]``: the
    midpoint ``g(1/2; p, q) = (p + q)/|p + q|`` (no angle needed), the unit
    ``û = log_p q / d`` of the outer points' geodesic, the unit direction of the
    residual ``log_x mid`` in ``direction``, and ``scalars`` = (⟨x, mid⟩,
    |mid - ⟨x, mid⟩x|, cos d, sin d, |p + q| = 2 cos(d/2), |q - p| = 2 sin(d/2)).
    The residual's angle is left to NumPy's vectorised ``arctan2``.  Returns the
    number of antipodal pairs (the caller raises).
    """
    rows, n = centre.shape
    antipodal = 0
    for j in range(rows):
        c = 0.0
        for i in range(n):
            c += left[j, i] * right[j, i]
        s2 = 0.0
        h2 = 0.0
        k2 = 0.0
        for i in range(n):
            e = right[j, i] - c * left[j, i]
            unit[j, i] = e
            s2 += e * e
            m = left[j, i] + right[j, i]
            direction[j, i] = m  # the midpoint, for now
            h2 += m * m
            k = right[j, i] - left[j, i]
            k2 += k * k
        s = np.sqrt(s2)
        h = np.sqrt(h2)
        if (s < 1e-12 and c < 0.0) or h == 0.0:
            antipodal += 1  # the caller raises: nothing more to compute here
            h = 1.0
        inverse = 1.0 / s if s > 0.0 else 0.0
        c2 = 0.0
        for i in range(n):
            unit[j, i] *= inverse
            direction[j, i] /= h
            c2 += centre[j, i] * direction[j, i]
        r2 = 0.0
        for i in range(n):
            e = direction[j, i] - c2 * centre[j, i]
            direction[j, i] = e
            r2 += e * e
        r = np.sqrt(r2)
        if r < 1e-12 and c2 < 0.0:
            antipodal += 1
        inverse = 1.0 / (r if r > 0.0 else 1.0)
        for i in range(n):
            direction[j, i] *= inverse
        scalars[0, j] = c2
        scalars[1, j] = r
        scalars[2, j] = c
        scalars[3, j] = s
        scalars[4, j] = h
        scalars[5, j] = np.sqrt(k2)
    return antipodal


@kernel
def residual_gradient_kernel(
    left, centre, unit, direction, scalars, angle, weight, g_left, g_centre, g_right, res
):  # pragma: no cover
    """The gradients of the second differences from ``residual_frames_kernel``'s frames
    and the residuals' angles ``angle[0]`` with their cosines and sines ``angle[1:3]``.

    Row by row the formulas of the NumPy path on the sphere, with ``scale = 2 weight[j]``:
    the residual ``log_x mid`` (angle times direction), the midpoint's cotangent as the
    residual carried along its own geodesic (``Sphere.transport_direction``), and its
    adjoint as ``adjoint_kernel`` at t = 1/2, where ``sin(d/2)/sin d = 1/|p + q|`` and
    the weights need no angle.  ``g_centre`` gets ``-scale·residual``, ``g_left`` and
    ``g_right`` the two adjoints; ``res`` (of the size of a point) is a work array.
    """
    rows, n = centre.shape
    for j in range(rows):
        scale = 2.0 * weight[j]
        d2 = angle[0, j]
        square = 0.0
        for i in range(n):
            res[i] = d2 * direction[j, i]
            square += res[i] * res[i]
        length = np.sqrt(square)
        inverse = 1.0 / (length if length > 0.0 else 1.0)
        along = 0.0
        for i in range(n):
            along += res[i] * (res[i] * inverse)
        cos_l = angle[1, j] - 1.0
        sin_l = angle[2, j]
        c = scalars[2, j]
        s = scalars[3, j]
        h = scalars[4, j]
        k = scalars[5, j]
        wu = 0.0
        wx = 0.0
        for i in range(n):
            w = scale * (res[i] + along * (cos_l * (res[i] * inverse) - sin_l * centre[j, i]))
            g_right[j, i] = w  # the midpoint's cotangent, for now
            wu += w * unit[j, i]
            wx += w * left[j, i]
        a = 0.5 * h * wu - 0.5 * k * wx  # cos(d/2) ⟨w, û⟩ - sin(d/2) ⟨w, p⟩
        ratio = 1.0 / h  # sin(d/2)/sin d, both ends
        xx = a * 0.5 * k * ratio
        uy = a * 0.5 * (c - 1.0)
        xy = a * 0.5 * (k * ratio - s)
        for i in range(n):
            w = g_right[j, i]
            g_centre[j, i] = -scale * res[i]
            g_left[j, i] = ratio * w + xx * left[j, i]
            g_right[j, i] = ratio * w + uy * unit[j, i] + xy * left[j, i]


@inner
def _tree_frame(scalars, g, b):
    """Geodesic ``g`` of evaluation ``b`` in the trees of ``tree_level_kernel``:
    ``(cos d, sin d, d, cos td, sin td)``."""
    return scalars[0, g, b], scalars[1, g, b], scalars[2, g, b], scalars[3, g, b], scalars[4, g, b]


@kernel
def tree_level_kernel(nodes, below, size, units, scalars, points):  # pragma: no cover
    """One level of De Casteljau trees, for every evaluation at once (``tree_levels``).

    ``nodes`` ``(L, S, n)`` holds the trees level-major (the ``K + 1`` control points,
    then the ``K`` points of level 1, ...); the ``size + 1`` end points of the level's
    geodesics start at ``below``, and geodesic ``g`` (the one that makes node
    ``K + 1 + g``) runs from ``a = nodes[below + j]`` to ``b = nodes[below + j + 1]``.
    With ``points``, first the level's points ``cos(td) a + sin(td) û`` from its frames
    and ``scalars[3] = cos td``, ``scalars[4] = sin td``; the frames are then those of the
    level above.  A level's frames: the unit directions ``units[g]`` (``log_a b / d``),
    ``scalars[0, g] = cos d`` and ``scalars[1, g] = sin d`` (unnormalised, as in
    ``geodesic_tape_kernel``).  The angles and their sines and cosines are left to NumPy,
    whose vectorised transcendental functions are several times faster than a scalar
    loop's.  Returns the number of antipodal pairs.
    """
    count, n = nodes.shape[1], nodes.shape[2]
    width = nodes.shape[0] - units.shape[0]
    if points:
        for j in range(size):
            a = below + j
            node = a + size + 1
            g = node - width
            for b in range(count):
                cos_td = scalars[3, g, b]
                sin_td = scalars[4, g, b]
                for i in range(n):
                    nodes[node, b, i] = cos_td * nodes[a, b, i] + sin_td * units[g, b, i]
        below += size + 1
        size -= 1
    antipodal = 0
    for j in range(size):
        a = below + j
        g = a + size + 1 - width
        for b in range(count):
            c = 0.0
            for i in range(n):
                c += nodes[a, b, i] * nodes[a + 1, b, i]
            s2 = 0.0
            for i in range(n):
                e = nodes[a + 1, b, i] - c * nodes[a, b, i]
                units[g, b, i] = e
                s2 += e * e
            s = np.sqrt(s2)
            if s < 1e-12 and c < 0.0:
                antipodal += 1
            inverse = 1.0 / s if s > 0.0 else 0.0
            for i in range(n):
                units[g, b, i] *= inverse
            scalars[0, g, b] = c
            scalars[1, g, b] = s
    return antipodal


@kernel
def tree_adjoint_kernel(segment, u, nodes, units, scalars, w, grad):  # pragma: no cover
    """Backward pass through the trees of ``tree_level_kernel``, summed into ``grad``.

    ``w`` ``(L, S, n)`` holds the cotangent at the curve points in its last level and
    zeros elsewhere.  Every geodesic's cotangent goes to its two ends as in
    ``adjoint_kernel``, level by level from the curve points down; the control points'
    cotangents of evaluation ``b`` are added to ``grad[segment[b]]``
    (``(n_segments, K + 1, n)``, zero on entry).
    """
    size_all, count, n = w.shape
    width = grad.shape[1]
    top = size_all - 1  # the first node of the level being pushed down
    for size in range(1, width):
        below = top - (size + 1)
        for j in range(size):
            node = top + j
            a = below + j
            g = node - width
            for b in range(count):
                tb = u[b]
                cos_d, sin_d, d, cos_td, sin_td = _tree_frame(scalars, g, b)
                wu = 0.0
                wx = 0.0
                for i in range(n):
                    wu += w[node, b, i] * units[g, b, i]
                    wx += w[node, b, i] * nodes[a, b, i]
                alpha = cos_td * wu - sin_td * wx
                r_x, r_y, ux, xx, uy, xy = _adjoint_weights(
                    cos_d, sin_d, d, cos_td, sin_td, tb, alpha
                )
                for i in range(n):
                    wn = w[node, b, i]
                    e = units[g, b, i]
                    p = nodes[a, b, i]
                    w[a, b, i] += r_x * wn + ux * e + xx * p
                    w[a + 1, b, i] += r_y * wn + uy * e + xy * p
        top = below
    for b in range(count):
        k = segment[b]
        for j in range(width):
            for i in range(n):
                grad[k, j, i] += w[j, b, i]


@kernel
def tree_velocity_kernel(u, nodes, units, scalars, velocity):  # pragma: no cover - compiled
    r"""Forward differential through the trees of ``tree_level_kernel``: ``dB/du`` per node.

    ``velocity`` ``(L, S, n)`` holds zeros at the control points (its first ``K + 1``
    nodes) on entry; every geodesic node gets :math:`D_a g[\dot a] + D_b g[\dot b] +
    \partial_u g` in the closed form of ``Sphere.differential_geodesic``: the components of
    the end points' velocities along the geodesic (``ξ`` along ``û`` at ``a``, ``η`` along
    ``ġ(1) = cos d û - sin d a`` at ``b``) get the linear weights, the normal parts
    ``sin(d s)/sin d``, and the tangential sum plus ``d`` (the rate of ``u``) rides on
    ``ġ(u) = cos(ud) û - sin(ud) a``.  The last node's velocity is the curve's ``dB/du``.
    """
    count, n = nodes.shape[1], nodes.shape[2]
    width = nodes.shape[0] - units.shape[0]
    below = 0
    size = width - 1
    while size > 0:
        for j in range(size):
            a = below + j
            node = a + size + 1
            g = node - width
            for b in range(count):
                t = u[b]
                cos_d, sin_d, d, cos_td, sin_td = _tree_frame(scalars, g, b)
                xi_along = 0.0
                eta_along = 0.0
                for i in range(n):
                    e = units[g, b, i]
                    p = nodes[a, b, i]
                    xi_along += velocity[a, b, i] * e
                    eta_along += velocity[a + 1, b, i] * (cos_d * e - sin_d * p)
                r_x = _sin_ratio(sin_d * cos_td - cos_d * sin_td, d, sin_d, 1.0 - t)
                r_y = _sin_ratio(sin_td, d, sin_d, t)
                along = (1.0 - t) * xi_along + t * eta_along + d
                for i in range(n):
                    e = units[g, b, i]
                    p = nodes[a, b, i]
                    xi_normal = velocity[a, b, i] - xi_along * e
                    eta_normal = velocity[a + 1, b, i] - eta_along * (cos_d * e - sin_d * p)
                    velocity[node, b, i] = (
                        r_x * xi_normal + r_y * eta_normal + along * (cos_td * e - sin_td * p)
                    )
        below += size + 1
        size -= 1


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
    ts = writable(np.broadcast_to(t[..., None], shape)[..., 0]).ravel()
    out = np.empty_like(xs)
    unit = np.empty_like(xs)
    scalars = np.empty((len(xs), 5))
    if geodesic_tape_kernel(xs, ys, ts, out, unit, scalars):
        raise ValueError(ANTIPODAL_MESSAGE)
    return out.reshape(shape), KernelTape(xs, ts, unit, scalars, shape)


def adjoint(tape: KernelTape, w):
    """Compiled :meth:`Sphere.adjoint_geodesic` from a :class:`KernelTape`."""
    ws = rows(w, tape.shape, 1)
    w_x = np.empty_like(ws)
    w_y = np.empty_like(ws)
    adjoint_kernel(tape.x, ws, tape.t, tape.unit, tape.scalars, w_x, w_y)
    return w_x.reshape(tape.shape), w_y.reshape(tape.shape)


def second_differences(left, centre, right, weight, gradient: bool):
    """Compiled :func:`casteljau.discretisation.second_differences` on the sphere.

    ``(A, grads)`` for stencils of points ``left``, ``centre``, ``right`` (each
    ``(J, n + 1)``) and weights ``weight`` ``(J,)``: ``A`` the weighted sum of squared
    second differences, ``grads`` ``None`` unless ``gradient``, else the gradients
    ``(g_left, g_centre, g_right)`` with respect to the three arrays.  Two compiled
    passes around NumPy's vectorised angles: the midpoints and residual frames, then
    (with ``gradient``) the gradients.
    """
    left, centre, right = writable(left), writable(centre), writable(right)
    count, n = centre.shape
    weight = writable(np.broadcast_to(np.asarray(weight, dtype=float), (count,)))
    unit = np.empty((count, n))
    direction = np.empty((count, n))
    scalars = np.empty((6, count))
    if residual_frames_kernel(left, centre, right, unit, direction, scalars):
        raise ValueError(ANTIPODAL_MESSAGE)
    angle = np.empty((3, count))  # d(mid, x), its cosine and sine
    np.arctan2(scalars[1], scalars[0], out=angle[0])
    total = float(np.dot(weight, angle[0] * angle[0]))
    if not gradient:
        return total, None
    np.cos(angle[0], out=angle[1])
    np.sin(angle[0], out=angle[2])
    g_left = np.empty((count, n))
    g_centre = np.empty((count, n))
    g_right = np.empty((count, n))
    residual_gradient_kernel(
        left,
        centre,
        unit,
        direction,
        scalars,
        angle,
        weight,
        g_left,
        g_centre,
        g_right,
        np.empty(n),
    )
    return total, (g_left, g_centre, g_right)


def _trees(control, segment, u):
    """The De Casteljau trees of every evaluation, level by level (``tree_levels``):
    ``(segment, u, nodes, units, scalars)`` as ``tree_level_kernel`` and the adjoint and
    velocity kernels take them."""
    control = np.asarray(control, dtype=float)
    segment = writable(segment, np.int64)
    u = writable(u)
    width, n = control.shape[1:]
    count = len(u)
    geodesics = width * (width - 1) // 2
    nodes = np.empty((width + geodesics, count, n))
    nodes[:width] = control[segment].transpose(1, 0, 2)  # the trees' first level
    units = np.empty((geodesics, count, n))
    scalars = np.empty((5, geodesics, count))  # cos d, sin d, d, cos td, sin td
    if not tree_levels(
        width,
        u,
        lambda below, size, points: tree_level_kernel(nodes, below, size, units, scalars, points),
        scalars[1],
        scalars[0],
        scalars[2:],
    ):
        raise ValueError(ANTIPODAL_MESSAGE)
    return segment, u, nodes, units, scalars


def bezier(control, segment, u):
    """Compiled :func:`casteljau.curve.bezier_with_adjoint` on the sphere: ``(points, backward)``.

    The trees of all evaluations level by level (``tree_levels``): per level NumPy's
    vectorised ``arctan2``, ``cos`` and ``sin`` for the angles between compiled passes for
    the frames and the points; the backward pass in one compiled loop.
    """
    n_segments, width, n = np.shape(control)
    segment, u, nodes, units, scalars = _trees(control, segment, u)

    def backward(cotangent):
        w = np.zeros(nodes.shape)
        w[-1] = cotangent
        grad = np.zeros((n_segments, width, n))
        tree_adjoint_kernel(segment, u, nodes, units, scalars, w, grad)
        return grad

    return nodes[-1].copy(), backward


def bezier_velocity(control, segment, u):
    """Compiled :meth:`Sphere.fused_velocity`: the points of :func:`bezier` (the same
    trees) and ``dB/du``, forward through the trees in one compiled pass."""
    width = np.shape(control)[1]
    segment, u, nodes, units, scalars = _trees(control, segment, u)
    velocity = np.empty(nodes.shape)
    velocity[:width] = 0.0  # the control points do not move with u
    tree_velocity_kernel(u, nodes, units, scalars, velocity)
    return nodes[-1].copy(), velocity[-1].copy()
