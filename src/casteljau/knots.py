r"""The default knots of a fit, and the merging of repeated data times.

Default knots (neither ``knots`` nor ``segments`` given), as R's
``smooth.spline(all.knots=TRUE)`` and ``scipy.interpolate.make_smoothing_spline`` have
them: one knot at every distinct data time, whatever their spacing.  With the
per-segment discretisation of the acceleration (:mod:`casteljau.discretisation`) the
optimum on ℝⁿ is then the natural cubic smoothing spline exactly, and adding a point adds
a segment, so the fit changes little.  Short segments next to long ones make the C¹ map
extrapolate by the ratio of their lengths; the flat preconditioner absorbs that
(``benchmarks/gap_ratio.py`` measures iterations and accuracy at gap ratios 1 to 10⁵).

Repeated times: when the knots sit at the data (the default rule), the points sharing a
time are first merged into their weighted Riemannian mean, their weights summed, as R's
``smooth.spline`` does (:func:`merge_repeated`); with ``segments=k`` or ``knots=`` the
data lie between the knots and are fitted as they are.
"""

from __future__ import annotations

import numpy as np

from .manifolds.base import Array, Manifold


def default_segments(m: int) -> int:
    """Number of default segments for ``m`` distinct data times: ``m - 1`` (at least 1)."""
    return int(max(1, m - 1))


def default_knots(times: Array) -> Array:
    """The default knots for strictly increasing ``times``: the times themselves."""
    return np.array(times, dtype=float)


def riemannian_mean(
    manifold: Manifold,
    points: Array,
    weights: Array | None = None,
    iterations: int = 100,
    tolerance: float = 1e-13,
) -> Array:
    r"""Weighted Riemannian (Karcher) mean of ``points`` (shape ``(k, *point_shape)``).

    Fixed-point iterations :math:`x \leftarrow \exp_x\big(\sum_i w_i \log_x d_i/\sum_i w_i\big)`
    from the first point, until the step is below ``tolerance`` (radians) or after
    ``iterations``; zero weights in all are taken as equal weights.  Uses only the manifold
    interface (``exp``, ``log``, ``inner``).
    """
    points = np.asarray(points, dtype=float)
    w = np.ones(len(points)) if weights is None else np.asarray(weights, dtype=float)
    if not np.any(w > 0):
        w = np.ones(len(points))
    w = w / np.sum(w)
    x = points[0]
    if len(points) == 1:
        return x.copy()
    for _ in range(iterations):
        logs = manifold.log(np.broadcast_to(x, points.shape), points)
        step = np.tensordot(w, logs, axes=1)
        x = manifold.exp(x, step)
        if np.sqrt(max(float(manifold.inner(x, step, step)), 0.0)) < tolerance:
            break
    return x


def merge_repeated(
    manifold: Manifold, t: Array, data: Array, weights: Array
) -> tuple[Array, Array, Array, Array]:
    """Points sharing a time merged into their weighted mean, with their weights summed.

    ``t`` is non-decreasing.  Returns ``(times, points, weights, index)``: the distinct
    times, one point and weight per time, and for every input point the index of the
    point it was merged into.
    """
    times, start, index = np.unique(t, return_index=True, return_inverse=True)
    index = index.reshape(-1)
    points = np.array(data[start], dtype=float)
    summed = np.bincount(index, weights=weights, minlength=len(times)).astype(float)
    counts = np.bincount(index, minlength=len(times))
    for k in np.flatnonzero(counts > 1):
        members = np.flatnonzero(index == k)
        points[k] = riemannian_mean(manifold, data[members], weights[members])
    return times, points, summed, index
