"""The starting curve of a fit: C¹ through (near) the data, built from geodesics."""

from __future__ import annotations

import numpy as np

from .manifolds.base import Array, Manifold


def start_curve(manifold: Manifold, t: Array, data: Array, knots: Array, degree: int) -> Array:
    r"""All control points of a C¹ curve through (near) the data.

    Junctions :math:`p_i` are the piecewise-geodesic interpolant of the data at
    the knots; velocities are central differences over both neighbouring segments,
    :math:`v_i = (\log_{p_i}p_{i+1} - \log_{p_i}p_{i-1})/(h_{i-1} + h_i)` (one-sided
    at the ends), which stay moderate next to a very short segment of noisy data;
    :math:`b^i_1 = \exp_{p_i}(h_i v_i/K)`, :math:`b^i_{K-1} = \exp_{p_{i+1}}(-h_i v_{i+1}/K)`,
    inner points on the geodesic between them -- a C¹ curve by construction.  For
    degree 2 the first inner point is chosen by :func:`_quadratic_chain_start`.

    Times are the problem's (shifted) data times ``t`` and ``knots``; returns all control
    points, shape ``(n_segments, degree + 1, *point_shape)``.
    """
    M, K = manifold, degree
    p = _piecewise_geodesic(M, t, data, knots)
    h = np.diff(knots)
    forward = M.log(p[:-1], p[1:])  # at p_i, towards p_{i+1}
    backward = M.log(p[1:], p[:-1])  # at p_{i+1}, towards p_i
    velocity = np.zeros(p.shape)
    velocity[:-1] += forward
    velocity[1:] -= backward
    span = np.concatenate([h[:1], h[:-1] + h[1:], h[-1:]])
    velocity /= M.expand(span)
    n = len(h)
    control = np.zeros((n, K + 1, *M.point_shape))
    control[:, 0] = p[:-1]
    control[:, K] = p[1:]
    if K == 2:  # one inner point: the first is free, the rest follow from C¹
        control[:, 1] = M.geodesic(p[:-1], p[1:], 0.5)
        control[0, 1] = _quadratic_chain_start(M, p, h, velocity)
    else:
        control[:, 1] = M.exp(p[:-1], M.expand(h / K) * velocity[:-1])
        control[:, K - 1] = M.exp(p[1:], -M.expand(h / K) * velocity[1:])
        for j in range(2, K - 1):
            control[:, j] = M.geodesic(control[:, 1], control[:, K - 1], (j - 1) / (K - 2))
    return control


def _piecewise_geodesic(manifold: Manifold, t: Array, data: Array, times: Array) -> Array:
    """The piecewise-geodesic interpolant of ``data`` at ``t``, evaluated at ``times``."""
    index = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    u = np.clip((times - t[index]) / (t[index + 1] - t[index]), 0.0, 1.0)
    return manifold.geodesic(data[index], data[index + 1], u)


def _quadratic_chain_start(manifold: Manifold, p: Array, h: Array, velocity: Array) -> Array:
    r"""The free inner point :math:`b^0_1` of a C¹ quadratic curve whose chain stays tame.

    For degree 2 the C¹ condition fixes every later inner point from the first one:
    in the flat model, with :math:`q_i = (b^i_1 - p_i)/h_i` (half the velocity at
    :math:`p_i`), :math:`q_i = (p_i - p_{i-1})/h_{i-1} - q_{i-1}`, so
    :math:`q_i = a_i + (-1)^i q_0` with :math:`a_0 = 0`.  A poor :math:`q_0` makes the
    velocities oscillate with growing amplitude along the curve (and, with uneven
    steps on a negatively curved manifold, sends control points far out, where the
    cost is ill-conditioned).  The least-squares choice against the central-difference
    velocities :math:`v_i`, :math:`q_0 = \operatorname{mean}_i (-1)^i (v_i/2 - a_i)`,
    computed in the tangent space at :math:`p_0`, keeps them near the data's.
    Falls back to the midpoint of the first segment where a logarithm is undefined.
    """
    M = manifold
    try:
        at_start = M.log(np.broadcast_to(p[0], p.shape), p)  # p_i in T_{p_0}
        v = M.transport(p, np.broadcast_to(p[0], p.shape), velocity)
    except ValueError:
        return M.geodesic(p[0], p[1], 0.5)
    n = len(h)
    a = np.zeros((n, *M.point_shape))
    for i in range(1, n):
        a[i] = (at_start[i] - at_start[i - 1]) / h[i - 1] - a[i - 1]
    sign = M.expand((-1.0) ** np.arange(n))
    q0 = np.mean(sign * (0.5 * v[:n] - a), axis=0)
    q0 = M.to_tangent(p[0], q0)
    if not np.all(np.isfinite(q0)):
        return M.geodesic(p[0], p[1], 0.5)
    return M.exp(p[0], h[0] * q0)
