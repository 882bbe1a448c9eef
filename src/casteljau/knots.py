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
time -- closer than :data:`TIE_TOLERANCE` times the interquartile range of the times to
the previous one, R's ``smooth.spline`` tolerance for sameness (:func:`tie_groups`) -- are
first merged into their weighted Riemannian mean, their weights summed
(:func:`merge_repeated`); with ``segments=k`` or ``knots=``
the data lie between the knots and are fitted as they are.  Without that tolerance, two
fixes a few microseconds apart in a track of days would make a segment 10⁹ times shorter
than the others, where no basis of double precision keeps the influence matrix's digits.
"""

from __future__ import annotations

import numpy as np

from .manifolds.base import Array, Manifold

#: Times closer than this fraction of their interquartile range are ties (R's
#: ``smooth.spline``: ``tol = 1e-6 * IQR(x)``), merged with the default knots.
TIE_TOLERANCE = 1e-6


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


def tie_tolerance(t: Array) -> float:
    """R's ``smooth.spline`` tolerance for the sameness of times: ``1e-6 · IQR(t)`` (of the
    range where the interquartile range is 0)."""
    t = np.asarray(t, dtype=float)
    if np.all(t[1:] >= t[:-1]):  # sorted (the problems' times): R's quantiles (type 7) read off
        spread = _sorted_quantile(t, 0.75) - _sorted_quantile(t, 0.25)
    else:
        spread = float(np.subtract(*np.percentile(t, [75, 25])))
    return TIE_TOLERANCE * (spread if spread > 0 else float(np.ptp(t)))


def _sorted_quantile(t: Array, q: float) -> float:
    """The ``q`` quantile of sorted ``t``, linear between order statistics (R's type 7,
    ``numpy.percentile``'s default), without ``percentile``'s sort and checks (a tenth of
    a small fit's set-up)."""
    position = q * (len(t) - 1)
    below = int(position)
    above = min(below + 1, len(t) - 1)
    fraction = position - below
    return float(t[below] + fraction * (t[above] - t[below]))


def tie_groups(t: Array, tolerance: float) -> Array:
    """The group of every (non-decreasing) time: a time at most ``tolerance`` after the
    previous one is its tie.  R bins the times into bins of width ``tolerance`` instead,
    which can keep two times closer than that apart (on either side of a bin's edge);
    chaining by the gaps never does.  ``tolerance = 0``: equal times only."""
    t = np.asarray(t, dtype=float)
    return np.concatenate([[0], np.cumsum(np.diff(t) > tolerance)]).astype(int)


def merge_repeated(
    manifold: Manifold, t: Array, data: Array, weights: Array, tolerance: float = 0.0
) -> tuple[Array, Array, Array, Array]:
    """Points sharing a time merged into their weighted mean, with their weights summed.

    ``t`` is non-decreasing; times within one bin of width ``tolerance`` count as shared
    (:func:`tie_groups`) and the group takes its first time, as in R's ``smooth.spline``.
    Returns ``(times, points, weights, index)``: the distinct times, one point and weight
    per time, and for every input point the index of the point it was merged into.
    """
    index = tie_groups(t, tolerance)
    _, start = np.unique(index, return_index=True)
    times = np.asarray(t, dtype=float)[start]
    points = np.array(data[start], dtype=float)
    summed = np.bincount(index, weights=weights, minlength=len(times)).astype(float)
    counts = np.bincount(index, minlength=len(times))
    for k in np.flatnonzero(counts > 1):
        members = np.flatnonzero(index == k)
        points[k] = riemannian_mean(manifold, data[members], weights[members])
    return times, points, summed, index
