r"""The default knots and samples of a fit, and the merging of repeated data times.

Default knots (neither ``knots`` nor ``segments`` given), as smoothing splines have them:
one knot at every distinct data time, so that adding a point adds a segment and the fit
changes little (no threshold where the number of segments drops).  Two adjustments keep
the problem well conditioned, since the C¹ condition extrapolates the control points
over a junction by the ratio of the adjacent segment lengths:

* a knot closer than :data:`MIN_KNOT_STEP` × the median step to the previous one is
  dropped (those data then lie inside a segment, and are fitted there);
* a step longer than :data:`MAX_KNOT_STEP` × the median step (a gap in the data) is
  split into equal parts no longer than that.  Knots without data do not change the
  flat optimum (in a gap it is the same cubic), only the conditioning.

Every default segment is then between ¼ and 4 median steps long, so adjacent lengths
differ by at most 16× (below the warning's :data:`~casteljau.objective.MAX_STEP_RATIO`).
With more than :data:`MAX_KNOTS_AT_DATA` distinct times the knots are that many segments
at quantiles of the distinct times (adjusted in the same way).  Interpolation keeps its
knots at the data times exactly: every junction is a data point.

Repeated times: when the knots sit at the data (the default rule), the points sharing a
time are first merged into their weighted Riemannian mean, their weights summed, as R's
``smooth.spline`` does (:func:`merge_repeated`); with ``segments=k`` or ``knots=`` the
data lie between the knots and are fitted as they are.
"""

from __future__ import annotations

import numpy as np

from .manifolds.base import Array, Manifold

#: Up to this many segments the default knots are the distinct data times; beyond, this
#: many segments at quantiles of the times.
MAX_KNOTS_AT_DATA = 1000

#: Default knots closer than this fraction of the median step to the previous one are dropped.
MIN_KNOT_STEP = 0.25

#: Default steps longer than this multiple of the median step are split into equal parts.
MAX_KNOT_STEP = 4.0

#: Least number of acceleration samples of the default rule (the paper's N = 1601).
MIN_SAMPLES = 1601

#: Acceleration samples per segment of the default rule.
SAMPLES_PER_SEGMENT = 8


def default_segments(m: int) -> int:
    """Number of default segments for ``m`` distinct, evenly spread data times.

    ``min(m - 1, MAX_KNOTS_AT_DATA)``: one segment between consecutive times, at most
    :data:`MAX_KNOTS_AT_DATA`.  Uneven times can give a few more or fewer
    (:func:`default_knots`).
    """
    return int(max(1, min(m - 1, MAX_KNOTS_AT_DATA)))


def default_knots(times: Array) -> Array:
    """The default knots for strictly increasing ``times`` (see the module docstring)."""
    u = np.asarray(times, dtype=float)
    n = len(u) - 1
    if n > MAX_KNOTS_AT_DATA:
        u = np.interp(np.linspace(0.0, n, MAX_KNOTS_AT_DATA + 1), np.arange(n + 1.0), u)
    if len(u) <= 2:
        return u.copy()
    h = float(np.median(np.diff(u)))
    short = MIN_KNOT_STEP * h
    kept = [u[0]]
    for s in u[1:-1]:
        if s - kept[-1] >= short:
            kept.append(s)
    if u[-1] - kept[-1] < short and len(kept) > 1:
        kept.pop()
    kept.append(u[-1])
    kept = np.array(kept)
    steps = np.diff(kept)
    parts = np.maximum(1, np.ceil(steps / (MAX_KNOT_STEP * h) * (1 - 1e-12))).astype(int)
    if np.all(parts == 1):
        return kept
    pieces = [kept[:1]]
    for a, step, k in zip(kept[:-1], steps, parts, strict=True):
        pieces.append(a + step * np.arange(1, k + 1) / k)
    out = np.concatenate(pieces)
    out[-1] = kept[-1]
    return out


def default_samples(knots: Array, degree: int) -> int:
    r"""Acceleration samples ``N`` when none are given, growing with the segments.

    ``max(1601, 8 n + 1, min(2 T/h_min + 1, 32 n + 1))`` for ``n`` segments over a span
    ``T`` with shortest segment ``h_min`` (and at least ``degree · n + 1``): the paper's
    N = 1601 up to 200 segments, eight samples per segment beyond, and about two samples in
    the shortest segment.
    """
    steps = np.diff(np.asarray(knots, dtype=float))
    n = len(steps)
    span = float(np.sum(steps))
    shortest = int(np.ceil(min(2.0 * span / float(np.min(steps)), 32.0 * n))) + 1
    return int(max(MIN_SAMPLES, SAMPLES_PER_SEGMENT * n + 1, degree * n + 1, shortest))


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
