"""Compiled kernels for the hot maps of SO(3) (numba; see :mod:`._compiled`).

A fit on SO(3) evaluates thousands of geodesics and their adjoints per gradient, each on
3×3 matrices; in NumPy every one of the formulas' steps is a pass over memory with tiny
inner dimensions, here one fused loop per row.  The formulas are exactly those of the
``n = 3`` branches of :meth:`Rotations.geodesic_tape`, :meth:`Rotations.adjoint_geodesic`
and :func:`_log_vector3` (tests compare them).  With the environment variable
``CASTELJAU_NUMBA=0`` (or without numba), :data:`AVAILABLE` is false and the rotations use
NumPy alone.

The two whole passes of a fit, the De Casteljau tree of every evaluation with its adjoint
(:func:`bezier`) and the discrete acceleration with its gradient
(:func:`second_differences`), compute internally in unit quaternions: a product is 16
flops instead of 27 for 3×3 matrices, a geodesic takes 3 transcendental calls instead of
5, and a point is 4 doubles instead of 9.  Rotations enter and leave as matrices, tangent
vectors as axis vectors of the left-trivialised skew matrices (the metric ½tr(XᵀY) is
their dot product), and the adjoint formulas are those of :func:`adjoint_kernel`.
"""

from __future__ import annotations

import numpy as np

from ._compiled import ENABLED, inner, kernel, ready, rows, tree_levels, writable

AVAILABLE = ENABLED


def usable() -> bool:
    """Whether the maps take these kernels now: :data:`AVAILABLE` (the tests switch it off
    to compare with NumPy) and compiled (:func:`._compiled.ready`)."""
    return AVAILABLE and ready()


#: Batches (of rotations) smaller than this stay in NumPy (the call overhead would dominate).
MIN_BATCH = 8
#: Fewer evaluations (resp. stencils) than this leave the fused passes to the generic
#: composition of the maps.
MIN_FUSED = 64


@inner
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
        a0 = (0.5 * (q[0, col] + q[col, 0]) - (c if col == 0 else 0.0)) / (1.0 - c)
        a1 = (0.5 * (q[1, col] + q[col, 1]) - (c if col == 1 else 0.0)) / (1.0 - c)
        a2 = (0.5 * (q[2, col] + q[col, 2]) - (c if col == 2 else 0.0)) / (1.0 - c)
        norm = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        a0, a1, a2 = a0 / norm, a1 / norm, a2 / norm
        sign = -1.0 if a0 * w0 + a1 * w1 + a2 * w2 < 0.0 else 1.0
        v[b, 0], v[b, 1], v[b, 2] = sign * a0 * theta, sign * a1 * theta, sign * a2 * theta
    return True


@inner
def _half_sinc(s, theta, sin_s):
    if theta < 1e-6:
        return 0.5 * s * (1.0 - s * s * theta * theta / 24.0)
    return sin_s / theta


@inner
def _half_sin_ratio(s, theta, sin_s, sin_1):
    if theta < 1e-6:
        return s * (1.0 - theta * theta * (s * s - 1.0) / 24.0)
    return sin_s / sin_1


@inner
def _relative_quaternion(aw, ax, ay, az, bw, bx, by, bz):
    """``r = ā ⊗ b``, the rotation from ``a`` to ``b``, on the hemisphere ``r_w ≥ 0``."""
    rw = aw * bw + ax * bx + ay * by + az * bz
    rx = aw * bx - ax * bw - ay * bz + az * by
    ry = aw * by + ax * bz - ay * bw - az * bx
    rz = aw * bz - ax * by + ay * bx - az * bw
    if rw < 0.0:
        return -rw, -rx, -ry, -rz
    return rw, rx, ry, rz


@inner
def _quaternion_product(aw, ax, ay, az, bw, bx, by, bz):
    """``a ⊗ b``: the quaternion of the rotation ``R(a) R(b)``."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@inner
def _relative(x, y, b, q):  # pragma: no cover - compiled
    """``q = x[b]ᵀ y[b]``, the rotation from ``x[b]`` to ``y[b]``."""
    for i in range(3):
        for j in range(3):
            q[i, j] = x[b, 0, i] * y[b, 0, j] + x[b, 1, i] * y[b, 1, j]
            q[i, j] += x[b, 2, i] * y[b, 2, j]


@kernel
def geodesic_tape_kernel(x, y, t, out, v, scalars, q, step):  # pragma: no cover - compiled
    """x exp(t log(xᵀy)) row by row.

    ``v`` gets the axis vectors, ``scalars`` rows (θ, cos θ/2, sin θ/2, cos tθ/2,
    sin tθ/2); ``q`` and ``step`` are 3×3 work arrays (kernels that allocate take longer
    to compile).  Returns the number of angles π (the caller raises).
    """
    rows = x.shape[0]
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


@kernel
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


@kernel
def transport_kernel(v, w, out, omega, half, left):  # pragma: no cover - compiled
    """e^{-V/2} W e^{V/2} row by row, Rodrigues' formula as in ``_expm_skew3``; ``omega``,
    ``half`` and ``left`` are 3×3 work arrays."""
    rows = v.shape[0]
    for b in range(rows):
        for i in range(3):
            for j in range(3):
                omega[i, j] = -0.5 * v[b, i, j]
        a0, a1, a2 = omega[2, 1], omega[0, 2], omega[1, 0]
        theta = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if theta < 1e-6:
            sa = 1.0 - theta * theta / 6.0
            sb = 0.5 - theta * theta / 24.0
        else:
            sa = np.sin(theta) / theta
            sb = (1.0 - np.cos(theta)) / (theta * theta)
        for i in range(3):
            for j in range(3):
                sq = omega[i, 0] * omega[0, j] + omega[i, 1] * omega[1, j]
                sq += omega[i, 2] * omega[2, j]
                half[i, j] = (sa * omega[i, j] + sb * sq) + (1.0 if i == j else 0.0)
        for i in range(3):
            for j in range(3):
                left[i, j] = (half[i, 0] * w[b, 0, j] + half[i, 1] * w[b, 1, j]) + half[i, 2] * w[
                    b, 2, j
                ]
        for i in range(3):
            for j in range(3):
                out[b, i, j] = (left[i, 0] * half[j, 0] + left[i, 1] * half[j, 1]) + left[
                    i, 2
                ] * half[j, 2]


@inner
def _hat_into(out, b, a0, a1, a2):
    out[b, 0, 0] = out[b, 1, 1] = out[b, 2, 2] = 0.0
    out[b, 2, 1], out[b, 0, 2], out[b, 1, 0] = a0, a1, a2
    out[b, 1, 2], out[b, 2, 0], out[b, 0, 1] = -a0, -a1, -a2


# -- the fused passes, in unit quaternions q = (w, x, y, z) ----------------------
#
# A rotation by θ about the unit axis a is q = (cos θ/2, sin θ/2 · a) (or -q), and
# R(p ⊗ q) = R(p) R(q).  The rotation from p to q, pᵀq, is r = p̄ ⊗ q; with the sign
# chosen so that r_w ≥ 0 its angle is θ = 2 atan2(|r_vec|, r_w) ∈ [0, π], accurate at
# every angle (no separate branch near π as in ``_log_row``), and the axis vector of
# log(pᵀq) is v = θ r_vec/|r_vec|.  The geodesic is p ⊗ (cos tθ/2, sin tθ/2 · a).


@kernel
def quaternions_kernel(m, q):  # pragma: no cover - compiled
    """Unit quaternions of the rotation matrices ``m`` ``(rows, 3, 3)`` into ``q``.

    Shepperd's method: of 4w² = 1 + tr, 4x² = 1 + 2m₀₀ - tr, ... the largest is taken
    from the diagonal (it is at least 1/4, so the division is well conditioned), the
    other three components from sums and differences of off-diagonal pairs.
    """
    for b in range(m.shape[0]):
        m00, m11, m22 = m[b, 0, 0], m[b, 1, 1], m[b, 2, 2]
        trace = m00 + m11 + m22
        if trace >= m00 and trace >= m11 and trace >= m22:
            root = np.sqrt(1.0 + trace)  # 2|w|
            f = 0.5 / root
            w = 0.5 * root
            x = (m[b, 2, 1] - m[b, 1, 2]) * f
            y = (m[b, 0, 2] - m[b, 2, 0]) * f
            z = (m[b, 1, 0] - m[b, 0, 1]) * f
        elif m00 >= m11 and m00 >= m22:
            root = np.sqrt(1.0 + m00 - m11 - m22)  # 2|x|
            f = 0.5 / root
            x = 0.5 * root
            w = (m[b, 2, 1] - m[b, 1, 2]) * f
            y = (m[b, 0, 1] + m[b, 1, 0]) * f
            z = (m[b, 0, 2] + m[b, 2, 0]) * f
        elif m11 >= m22:
            root = np.sqrt(1.0 - m00 + m11 - m22)  # 2|y|
            f = 0.5 / root
            y = 0.5 * root
            w = (m[b, 0, 2] - m[b, 2, 0]) * f
            x = (m[b, 0, 1] + m[b, 1, 0]) * f
            z = (m[b, 1, 2] + m[b, 2, 1]) * f
        else:
            root = np.sqrt(1.0 - m00 - m11 + m22)  # 2|z|
            f = 0.5 / root
            z = 0.5 * root
            w = (m[b, 1, 0] - m[b, 0, 1]) * f
            x = (m[b, 0, 2] + m[b, 2, 0]) * f
            y = (m[b, 1, 2] + m[b, 2, 1]) * f
        scale = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
        q[b, 0], q[b, 1], q[b, 2], q[b, 3] = w * scale, x * scale, y * scale, z * scale


@kernel
def tree_level_kernel(
    nodes, below, size, u, relative, parts, angles, tape, matrices, points
):  # pragma: no cover - compiled
    """One level of the trees in quaternions, for every evaluation at once (``tree_levels``).

    ``nodes`` ``(L, S, 4)`` holds the trees level-major; the ``size + 1`` end points of the
    level's geodesics start at ``below``, and geodesic ``g`` (the one that makes node
    ``K + 1 + g``) runs from ``a = nodes[below + j]`` to ``b = nodes[below + j + 1]``.

    With ``points``, first the level's points ``a ⊗ (cos(tθ/2), sin(tθ/2) a_r)`` from its
    relative rotations and ``angles[:, g]`` = (θ/2, cos(tθ/2), sin(tθ/2)), and their tape;
    at the top level also the rotation matrices of the curve points into ``matrices``
    ``(S, 3, 3)`` (2/|q|²: orthogonal even where |q| drifted from 1).  ``tape[b, g]``
    gets what the adjoint needs, folded into nine numbers ``(v, px, ax, cx, py, ay, cy)``
    with

        w_x = px ω + ax (v·ω) v + cx v × ω,     w_y = py ω + ay (v·ω) v - cy v × ω,

    ``px = r_x cos(tθ/2)``, ``cx = r_x sin(tθ/2)/θ``, ``ax = (1 - t - px)/θ²``, and
    ``py = r_y cos((1-t)θ/2)``, ``cy = r_y sin((1-t)θ/2)/θ``, ``ay = (t - py)/θ²``,
    ``r_x = sin((1-t)θ/2)/sin(θ/2)``, ``r_y = sin(tθ/2)/sin(θ/2)``: ``adjoint_kernel``'s
    split of ω into its part along v (weights 1 - t, t) and the rest, written once per
    geodesic instead of once per backward pass.

    Then (or without ``points``, only) the relative rotations of the level above: geodesic
    ``g`` gets ``r = ā ⊗ b`` on the hemisphere ``r_w ≥ 0``, ``relative[g] = r_vec`` and
    ``parts[:, g] = (|r_vec|, r_w)``, whose ``arctan2`` (NumPy's, vectorised) is θ/2.
    Returns the number of angles π (the caller raises).
    """
    count = nodes.shape[1]
    width = nodes.shape[0] - relative.shape[0]
    if points:
        for j in range(size):
            a = below + j
            node = a + size + 1
            g = node - width
            for b in range(count):
                tb = u[b]
                sb = 1.0 - tb
                aw, ax, ay, az = nodes[a, b, 0], nodes[a, b, 1], nodes[a, b, 2], nodes[a, b, 3]
                rx, ry, rz = relative[g, b, 0], relative[g, b, 1], relative[g, b, 2]
                nv = parts[0, g, b]
                rw = parts[1, g, b]
                norm = np.sqrt(rw * rw + nv * nv)
                theta = 2.0 * angles[0, g, b]
                cos_th = angles[1, g, b]
                sin_th = angles[2, g, b]
                sin_h = nv / norm
                cos_h = rw / norm
                r_y = _half_sin_ratio(tb, theta, sin_th, sin_h)
                # the step (cos tθ/2, sin tθ/2 · a_r), a_r = r_vec/|r_vec|, and a ⊗ step
                k = r_y / norm
                sw, sx, sy, sz = cos_th, k * rx, k * ry, k * rz
                qw, qx, qy, qz = _quaternion_product(aw, ax, ay, az, sw, sx, sy, sz)
                nodes[node, b, 0] = qw
                nodes[node, b, 1] = qx
                nodes[node, b, 2] = qy
                nodes[node, b, 3] = qz
                # the adjoint's coefficients (adjoint_kernel's, folded)
                sin_sh = sin_h * cos_th - cos_h * sin_th  # sin((1 - t)θ/2)
                cos_sh = cos_h * cos_th + sin_h * sin_th  # cos((1 - t)θ/2)
                r_x = _half_sin_ratio(sb, theta, sin_sh, sin_h)
                px = r_x * cos_th
                py = r_y * cos_sh
                d2 = theta * theta
                inverse = 1.0 / d2 if d2 > 0.0 else 1.0
                ratio = theta / nv if nv > 0.0 else 0.0
                tape[b, g, 0] = ratio * rx
                tape[b, g, 1] = ratio * ry
                tape[b, g, 2] = ratio * rz
                tape[b, g, 3] = px
                tape[b, g, 4] = (sb - px) * inverse
                tape[b, g, 5] = r_x * _half_sinc(tb, theta, sin_th)
                tape[b, g, 6] = py
                tape[b, g, 7] = (tb - py) * inverse
                tape[b, g, 8] = r_y * _half_sinc(sb, theta, sin_sh)
        if size == 1:
            top = nodes.shape[0] - 1
            for b in range(count):
                w, x, y, z = nodes[top, b, 0], nodes[top, b, 1], nodes[top, b, 2], nodes[top, b, 3]
                f = 2.0 / (w * w + x * x + y * y + z * z)
                matrices[b, 0, 0] = 1.0 - f * (y * y + z * z)
                matrices[b, 1, 1] = 1.0 - f * (x * x + z * z)
                matrices[b, 2, 2] = 1.0 - f * (x * x + y * y)
                matrices[b, 0, 1] = f * (x * y - w * z)
                matrices[b, 1, 0] = f * (x * y + w * z)
                matrices[b, 0, 2] = f * (x * z + w * y)
                matrices[b, 2, 0] = f * (x * z - w * y)
                matrices[b, 1, 2] = f * (y * z - w * x)
                matrices[b, 2, 1] = f * (y * z + w * x)
        below += size + 1
        size -= 1
    failed = 0
    for j in range(size):
        a = below + j
        g = a + size + 1 - width
        for b in range(count):
            rw, rx, ry, rz = _relative_quaternion(
                nodes[a, b, 0],
                nodes[a, b, 1],
                nodes[a, b, 2],
                nodes[a, b, 3],
                nodes[a + 1, b, 0],
                nodes[a + 1, b, 1],
                nodes[a + 1, b, 2],
                nodes[a + 1, b, 3],
            )
            n2 = rx * rx + ry * ry + rz * rz
            nv = np.sqrt(n2)
            norm2 = rw * rw + n2
            # sin θ < 1e-12 and cos θ < 0, as in _log_row
            if 2.0 * rw * nv < 1e-12 * norm2 and rw * rw < n2:
                failed += 1
            relative[g, b, 0] = rx
            relative[g, b, 1] = ry
            relative[g, b, 2] = rz
            parts[0, g, b] = nv
            parts[1, g, b] = rw
    return failed


@kernel
def bezier_adjoint_kernel(cotangent, segment, tape, total, grad, w):  # pragma: no cover
    """The backward pass of the trees taped by ``tree_level_kernel``, summed by segment.

    Evaluation by evaluation, from the root down: the cotangents of a row of the tree
    live in one row of ``K + 1`` axis vectors, updated in place from the right
    (geodesic ``i`` sends its cotangent to nodes ``i`` and ``i + 1`` of the row
    below; node ``i + 1`` is done with by then), so node ``i`` gets ``w_x`` of
    geodesic ``i`` plus ``w_y`` of geodesic ``i - 1``, as in ``de_casteljau_adjoint``.
    The control points' axis vectors are summed into ``total``
    ``(n_segments, K + 1, 3)``, zero on entry, in the order of the evaluations (as the
    segment-sum matrix does), and ``grad`` (``(n_segments·(K + 1), 3, 3)``) gets them as
    skew matrices.  ``w`` ``(K + 1, 3)`` is a work array.
    """
    count = total.shape[1]
    geodesics = tape.shape[1]
    for b in range(cotangent.shape[0]):
        w[0, 0] = 0.5 * (cotangent[b, 2, 1] - cotangent[b, 1, 2])
        w[0, 1] = 0.5 * (cotangent[b, 0, 2] - cotangent[b, 2, 0])
        w[0, 2] = 0.5 * (cotangent[b, 1, 0] - cotangent[b, 0, 1])
        for level in range(1, count):
            first = geodesics - level * (level + 1) // 2  # the row's first geodesic
            w[level, 0] = w[level, 1] = w[level, 2] = 0.0
            for i in range(level - 1, -1, -1):
                g = first + i
                v0, v1, v2 = tape[b, g, 0], tape[b, g, 1], tape[b, g, 2]
                o0, o1, o2 = w[i, 0], w[i, 1], w[i, 2]
                dot = v0 * o0 + v1 * o1 + v2 * o2
                cr0 = v1 * o2 - v2 * o1
                cr1 = v2 * o0 - v0 * o2
                cr2 = v0 * o1 - v1 * o0
                px, ax, cx = tape[b, g, 3], tape[b, g, 4] * dot, tape[b, g, 5]
                py, ay, cy = tape[b, g, 6], tape[b, g, 7] * dot, tape[b, g, 8]
                w[i + 1, 0] += py * o0 + ay * v0 - cy * cr0
                w[i + 1, 1] += py * o1 + ay * v1 - cy * cr1
                w[i + 1, 2] += py * o2 + ay * v2 - cy * cr2
                w[i, 0] = px * o0 + ax * v0 + cx * cr0
                w[i, 1] = px * o1 + ax * v1 + cx * cr1
                w[i, 2] = px * o2 + ax * v2 + cx * cr2
        s = segment[b]
        for i in range(count):
            for k in range(3):
                total[s, i, k] += w[i, k]
    for s in range(total.shape[0]):
        for i in range(count):
            _hat_into(grad, s * count + i, total[s, i, 0], total[s, i, 1], total[s, i, 2])


@kernel
def second_differences_kernel(
    left, centre, right, weight, g_left, g_centre, g_right, ql, qc, qr
):  # pragma: no cover - compiled
    """The weighted sum of squared second differences and (if wanted) its gradients, fused.

    Row by row the generic formulas, in quaternions, for the stencil ``j`` of
    ``p = left[j]``, ``x = centre[j]``, ``q = right[j]``: the midpoint ``g(1/2; p, q)``
    is ``p ⊗ (|r| + r)/‖|r| + r‖`` (r the rotation between them, r_w ≥ 0: the half-way
    quaternion, no transcendental call), the residual ``e_j = log(xᵀ mid)`` one
    ``atan2``.  The midpoint's cotangent is ``ω = 2 weight[j]·e_j`` (transport along the
    residual's own geodesic leaves its left-trivialised axis vector unchanged), and
    ``adjoint_kernel`` at t = 1/2 is ``ω/2 ± tan(θ/4)/2 · a × ω``, with
    ``tan(θ/4) a = r_vec/(|r| + r_w)``.  ``g_centre`` gets ``-ω`` and ``g_left``,
    ``g_right`` the two adjoints, as skew matrices (each ``(J, 3, 3)``, or all three
    empty for the value alone); ``ql``, ``qc``, ``qr`` ``(J, 4)`` get the stencils'
    quaternions.  Returns ``(Σ weight·|e|², angles π)``.
    """
    rows = centre.shape[0]
    gradient = g_centre.shape[0] > 0
    quaternions_kernel(left, ql)
    quaternions_kernel(centre, qc)
    quaternions_kernel(right, qr)
    total = 0.0
    failed = 0
    for j in range(rows):
        aw, ax, ay, az = ql[j, 0], ql[j, 1], ql[j, 2], ql[j, 3]
        bw, bx, by, bz = qr[j, 0], qr[j, 1], qr[j, 2], qr[j, 3]
        rw, rx, ry, rz = _relative_quaternion(aw, ax, ay, az, bw, bx, by, bz)
        n2 = rx * rx + ry * ry + rz * rz
        norm2 = rw * rw + n2
        if 2.0 * rw * np.sqrt(n2) < 1e-12 * norm2 and rw * rw < n2:
            failed += 1  # the caller raises: nothing more to compute here
            continue
        norm = np.sqrt(norm2)
        den = norm + rw  # ≥ |r|: r_w ≥ 0
        h = 1.0 / np.sqrt(2.0 * norm * den)
        sw, sx, sy, sz = den * h, rx * h, ry * h, rz * h
        mw, mx, my, mz = _quaternion_product(aw, ax, ay, az, sw, sx, sy, sz)
        # the residual: the axis vector of xᵀ mid
        jw, jx, jy, jz = qc[j, 0], qc[j, 1], qc[j, 2], qc[j, 3]
        ew, ex, ey, ez = _relative_quaternion(jw, jx, jy, jz, mw, mx, my, mz)
        e_sq = ex * ex + ey * ey + ez * ez
        ev = np.sqrt(e_sq)
        if 2.0 * ew * ev < 1e-12 * (ew * ew + e_sq) and ew * ew < e_sq:
            failed += 1
            continue
        ratio = 2.0 * np.arctan2(ev, ew) / ev if ev > 0.0 else 0.0
        e0, e1, e2 = ratio * ex, ratio * ey, ratio * ez
        total += weight[j] * (e0 * e0 + e1 * e1 + e2 * e2)
        if not gradient:
            continue
        scale = 2.0 * weight[j]
        o0, o1, o2 = scale * e0, scale * e1, scale * e2
        f = 0.5 / den
        c0 = f * (ry * o2 - rz * o1)
        c1 = f * (rz * o0 - rx * o2)
        c2 = f * (rx * o1 - ry * o0)
        _hat_into(g_centre, j, -o0, -o1, -o2)
        _hat_into(g_left, j, 0.5 * o0 + c0, 0.5 * o1 + c1, 0.5 * o2 + c2)
        _hat_into(g_right, j, 0.5 * o0 - c0, 0.5 * o1 - c1, 0.5 * o2 - c2)
    return total, failed


_PI_MESSAGE = "Rotations.log: rotations differ by an angle of π, the logarithm is not unique"


class KernelTape:
    """The tape of a compiled geodesic: flattened times, axis vectors and scalars."""

    __slots__ = ("scalars", "shape", "t", "v")

    def __init__(self, t, v, scalars, shape):
        self.t, self.v, self.scalars, self.shape = t, v, scalars, shape


def _work(count: int) -> list[np.ndarray]:
    """``count`` 3×3 work arrays for a kernel."""
    return [np.empty((3, 3)) for _ in range(count)]


def _shape(*shapes):
    """The broadcast shape, without NumPy's general machinery when all agree."""
    first = shapes[0]
    if all(s == first for s in shapes[1:]):
        return first
    return np.broadcast_shapes(*shapes)


def log_vector(x, y):
    """Compiled ``_log_vector3(xᵀ y)``: axis vectors of shape ``(..., 3)``.

    The axis vectors of ``geodesic_tape_kernel`` at t = 0: its few more operations per row
    cost less than compiling a kernel of their own.
    """
    shape = _shape(np.shape(x), np.shape(y))
    xs = rows(x, shape, 2)
    count = len(xs)
    v = np.empty((count, 3))
    scalars = np.empty((count, 5))
    if geodesic_tape_kernel(
        xs, rows(y, shape, 2), np.zeros(count), np.empty_like(xs), v, scalars, *_work(2)
    ):
        raise ValueError(_PI_MESSAGE)
    return v.reshape(*shape[:-2], 3)


def transport_direction(v, w):
    """Compiled ``Rotations(3).transport_direction``: e^{-V/2} W e^{V/2}."""
    shape = _shape(np.shape(v), np.shape(w))
    ws = rows(w, shape, 2)
    out = np.empty_like(ws)
    transport_kernel(rows(v, shape, 2), ws, out, *_work(3))
    return out.reshape(shape)


def geodesic_tape(x, y, t):
    """Compiled ``Rotations(3).geodesic_tape``: the point and a :class:`KernelTape`."""
    t = np.asarray(t, dtype=float)
    shape = _shape(np.shape(x), np.shape(y))
    if t.ndim:
        shape = np.broadcast_shapes(shape, (*t.shape, 1, 1))
    xs, ys = rows(x, shape, 2), rows(y, shape, 2)
    ts = writable(np.broadcast_to(t, shape[:-2])).ravel()
    out = np.empty_like(xs)
    v = np.empty((len(xs), 3))
    scalars = np.empty((len(xs), 5))
    if geodesic_tape_kernel(xs, ys, ts, out, v, scalars, *_work(2)):
        raise ValueError(_PI_MESSAGE)
    return out.reshape(shape), KernelTape(ts, v, scalars, shape)


def adjoint(tape: KernelTape, w):
    """Compiled ``Rotations(3).adjoint_geodesic`` from a :class:`KernelTape`."""
    ws = rows(w, tape.shape, 2)
    w_x = np.empty_like(ws)
    w_y = np.empty_like(ws)
    adjoint_kernel(ws, tape.t, tape.v, tape.scalars, w_x, w_y)
    return w_x.reshape(tape.shape), w_y.reshape(tape.shape)


def bezier(control, segment, u):
    """Compiled :meth:`Rotations.fused_bezier`: the points and the backward function.

    ``control`` ``(n_segments, K + 1, 3, 3)``, ``segment`` and ``u`` ``(S,)``.  The trees of
    all evaluations in quaternions, level by level: per level one compiled pass for the
    relative rotations, NumPy's vectorised ``arctan2``, ``cos`` and ``sin`` for the angles
    (several times faster than a compiled scalar loop's), one compiled pass for the points
    and the tape.  The tape (nine numbers per geodesic of every tree) stays alive in the
    closure for the backward pass.
    """
    control = writable(control)
    segment = writable(segment, np.int64)
    u = writable(u)
    n_segments, width = control.shape[:2]
    count = len(u)
    geodesics = width * (width - 1) // 2
    quaternions = np.empty((n_segments * width, 4))
    quaternions_kernel(control.reshape(-1, 3, 3), quaternions)
    nodes = np.empty((width + geodesics, count, 4))
    nodes[:width] = quaternions.reshape(n_segments, width, 4)[segment].transpose(1, 0, 2)
    relative = np.empty((geodesics, count, 3))  # r_vec
    parts = np.empty((2, geodesics, count))  # |r_vec|, r_w
    angles = np.empty((3, geodesics, count))  # θ/2, cos(tθ/2), sin(tθ/2)
    tape = np.empty((count, geodesics, 9))
    points = np.empty((count, 3, 3))

    def level(below, size, at_points):
        return tree_level_kernel(
            nodes, below, size, u, relative, parts, angles, tape, points, at_points
        )

    if not tree_levels(width, u, level, parts[0], parts[1], angles):
        raise ValueError(_PI_MESSAGE)

    def backward(cotangent):
        total = np.zeros((n_segments, width, 3))
        grad = np.empty((n_segments, width, 3, 3))
        cotangent = rows(cotangent, (count, 3, 3), 2)
        w = np.empty((width, 3))
        bezier_adjoint_kernel(cotangent, segment, tape, total, grad.reshape(-1, 3, 3), w)
        return grad

    return points, backward


def second_differences(left, centre, right, weight, gradient: bool):
    """Compiled :func:`casteljau.discretisation.second_differences` on SO(3).

    ``(A, grads)`` for stencils of rotations ``left``, ``centre``, ``right`` (each
    ``(J, 3, 3)``) and weights ``weight`` ``(J,)``: ``A`` the weighted sum of squared
    second differences, ``grads`` ``None`` unless ``gradient``, else the gradients
    ``(g_left, g_centre, g_right)`` with respect to the three arrays (skew matrices).
    """
    left, centre, right = writable(left), writable(centre), writable(right)
    count = len(centre)
    weight = writable(np.broadcast_to(np.asarray(weight, dtype=float), (count,)))
    shape = (count, 3, 3) if gradient else (0, 3, 3)
    g_left, g_centre, g_right = np.empty(shape), np.empty(shape), np.empty(shape)
    total, failed = second_differences_kernel(
        left, centre, right, weight, g_left, g_centre, g_right, *np.empty((3, count, 4))
    )
    if failed:
        raise ValueError(_PI_MESSAGE)
    return total, ((g_left, g_centre, g_right) if gradient else None)
