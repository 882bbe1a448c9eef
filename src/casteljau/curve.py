"""Composite Bézier curves on a manifold: De Casteljau, its adjoint, and the C¹ layout.

The curve is evaluated by the De Casteljau algorithm with geodesics (paper,
eq. (3)); the *tree* of intermediate points is kept so that the backward pass
(paper, Theorem 7 and section 4.2) can push a cotangent at ``B(t)`` back to the
control points through the adjoint differentials of every geodesic in it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .manifolds.base import Array, Manifold, adjoint_with_tape
from .validation import as_real_array, check_count, frozen, validate_knots

if TYPE_CHECKING:  # imported where used: see casteljau.preconditioner
    from scipy import sparse


def locate(knots: Array, t: ArrayLike) -> tuple[Array, Array]:
    """Segment index and local parameter ``u = (t - t_i)/h_i`` of each time ``t``.

    Segment ``i`` covers ``[t_i, t_{i+1}]``; a time on an interior knot goes to
    the segment on its right (both give the same point, ``p_i``).  Times outside
    ``[t_0, t_n]`` go to the first or last segment, with ``u`` outside [0, 1].
    """
    t = np.asarray(t, dtype=float)
    segment = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    u = (t - knots[segment]) / (knots[segment + 1] - knots[segment])
    return segment, u


def de_casteljau(
    manifold: Manifold, control: Array, u: ArrayLike
) -> tuple[list[Array], list[object]]:
    r"""De Casteljau's algorithm with geodesics, batched over curves.

    ``control`` has shape ``(K+1, S, *point_shape)``: control point ``j`` of each of
    ``S`` Bézier curves of degree ``K`` (level-major, so that the two ends of every
    geodesic of a level are contiguous blocks), and ``u`` shape ``(S,)``.  Returns the
    levels :math:`x^{[0]}, \dots, x^{[K]}` of eq. (3),
    :math:`x_i^{[k]} = g(u; x_i^{[k-1]}, x_{i+1}^{[k-1]})`, level ``k`` of shape
    ``(K+1-k, S, *point_shape)``; the curve points are ``levels[-1][0]``.
    Also returns the geodesics' tapes (:meth:`Manifold.geodesic_tape`), one per
    level step, for :func:`de_casteljau_adjoint`.
    """
    u = np.asarray(u, dtype=float)[None, :]
    levels, tapes = [control], []
    for _ in range(control.shape[0] - 1):
        level = levels[-1]
        point, tape = manifold.geodesic_tape(level[:-1], level[1:], u)
        levels.append(point)
        tapes.append(tape)
    return levels, tapes


def de_casteljau_adjoint(
    manifold: Manifold,
    levels: Sequence[Array],
    u: ArrayLike,
    cotangent: Array,
    tapes: Sequence[object] | None = None,
) -> Array:
    r"""Backward pass through the De Casteljau tree (paper, Theorem 7, section 4.2).

    ``cotangent`` (shape ``(S, *point_shape)``) is a gradient at the curve points
    ``levels[-1][0]``.  Every geodesic :math:`g(u; a, b)` of the tree sends the
    cotangent at its point to ``a`` and ``b`` through the adjoint differentials
    :math:`(D_a g)^*` and :math:`(D_b g)^*`; the contributions that meet at a
    point are summed.  Returns the gradient with respect to the control points,
    level-major like ``levels[0]``: shape ``(K+1, S, *point_shape)``.
    """
    u = np.asarray(u, dtype=float)[None, :]
    w = cotangent[None]
    tapes = [None] * (len(levels) - 1) if tapes is None else tapes
    for level, tape in zip(reversed(levels[:-1]), reversed(tapes), strict=True):
        w_start, w_end = adjoint_with_tape(manifold, level[:-1], level[1:], u, w, tape)
        w = np.empty(level.shape)
        w[:-1] = w_start
        w[-1] = 0.0
        w[1:] += w_end
    return w


def bezier_with_adjoint(
    manifold: Manifold,
    control: Array,
    segment: Array,
    u: Array,
    segment_sum: Callable[[], sparse.csr_matrix] | None = None,
):
    """Points of a composite curve at many sites, and the backward pass to its control points.

    ``control`` ``(n_segments, K + 1, *point_shape)``; ``segment`` and ``u`` ``(S,)`` (from
    :func:`locate`); ``segment_sum`` a function that returns the matrix of
    :func:`segment_sum_matrix` (called only by the level-by-level backward pass; built here
    when not given).  Returns ``(points, backward)``: ``points`` ``(S, *point_shape)`` and
    ``backward(cotangent)``, the gradient ``(n_segments, K + 1, *point_shape)`` with respect
    to ``control`` of a cotangent ``(S, *point_shape)`` at the points.  The manifold's
    compiled tree where it has one (:meth:`~casteljau.manifolds.Manifold.fused_bezier`),
    else :func:`de_casteljau` and :func:`de_casteljau_adjoint` level by level.
    """
    fused = manifold.fused_bezier(control, segment, u)
    if fused is not None:
        return fused
    levels, tapes = de_casteljau(manifold, gather_control(control, segment), u)

    def backward(cotangent: Array) -> Array:
        grad_tree = de_casteljau_adjoint(manifold, levels, u, cotangent, tapes)  # (K+1, S, ...)
        per_evaluation = np.moveaxis(grad_tree, 0, 1).reshape(len(u), -1)
        summed = segment_sum() if segment_sum else segment_sum_matrix(segment, control.shape[0])
        return (summed @ per_evaluation).reshape(control.shape)

    return levels[-1][0], backward


def point_and_velocity(
    manifold: Manifold, control: Array, segment: Array, u: Array, h: Array
) -> tuple[Array, Array]:
    r"""Points and velocities :math:`dB/dt` of composite curves at local times ``u`` of
    ``segment`` (segments of length ``h``, one per evaluation), by De Casteljau with the
    differential of every geodesic carried along (:meth:`BezierCurve._point_and_velocity`;
    ``control`` may stack the segments of many curves).  With the manifold's compiled
    trees (:meth:`~casteljau.manifolds.Manifold.fused_velocity`) the points are bit for
    bit those of :func:`bezier_with_adjoint`."""
    at, per_u = manifold.fused_velocity(control, segment, u) or _velocity_by_levels(
        manifold, control, segment, u
    )
    return at, manifold.expand(1.0 / h) * per_u


def points_and_velocities(
    manifold: Manifold, control: Array, segment: Array, u: Array, h: Array
) -> tuple[Array, Array]:
    """Points exactly as :func:`bezier_with_adjoint` computes them (and so the curve's
    call), and velocities :math:`dB/dt` as :func:`point_and_velocity`: one pass of the
    manifold's compiled trees when it has them, else the two."""
    fused = manifold.fused_velocity(control, segment, u)
    if fused is None:
        points = bezier_with_adjoint(manifold, control, segment, u)[0]
        fused = points, _velocity_by_levels(manifold, control, segment, u)[1]
    return fused[0], manifold.expand(1.0 / h) * fused[1]


def _velocity_by_levels(
    manifold: Manifold, control: Array, segment: Array, u: Array
) -> tuple[Array, Array]:
    """Points and :math:`dB/du`, level by level through :meth:`Manifold.differential_geodesic`
    (what :meth:`~casteljau.manifolds.Manifold.fused_velocity` compiles)."""
    M = manifold
    level = gather_control(control, segment)
    velocity = None
    for _ in range(control.shape[1] - 1):
        a, b = level[:-1], level[1:]
        uu = np.broadcast_to(u[None, :], M.batch_shape(a))
        xi = None if velocity is None else velocity[:-1]
        eta = None if velocity is None else velocity[1:]
        velocity = M.differential_geodesic(a, b, uu, xi, eta, rate=np.ones(uu.shape))
        level = M.geodesic(a, b, uu)
    return level[0], velocity[0]


def gather_control(control: Array, segment: Array) -> Array:
    """Level-major control points ``(K+1, S, *point_shape)`` of the segments ``segment``."""
    return np.moveaxis(control, 1, 0)[:, segment]


def segment_sum_matrix(segment: Array, n_segments: int) -> sparse.csr_matrix:
    """Sparse ``(n_segments, S)`` 0/1 matrix that sums per-evaluation rows by segment.

    Built once per problem; ``matrix @ values.reshape(S, -1)`` is many times faster
    than ``numpy.add.at`` for the backward pass's scatter.
    """
    count = len(segment)
    from scipy import sparse

    return sparse.csr_matrix(
        (np.ones(count), (segment, np.arange(count))), shape=(n_segments, count)
    )


class TimedCurve:
    """A curve on knots relative to an ``origin``: its domain and times, the check of
    evaluation times, evaluation and sampling, all through the subclass's
    ``_evaluate(relative)`` (:class:`BezierCurve`, :class:`casteljau.blended.BlendedSpline`).
    """

    knots: Array
    origin: float
    #: what ``extrapolate=True`` does beyond the domain (for the error message)
    _extrapolates = "continue the end segments"

    @property
    def domain(self) -> tuple[float, float]:
        """The interval :math:`[t_0, t_n]` in absolute time (``origin`` added)."""
        return self.origin + float(self.knots[0]), self.origin + float(self.knots[-1])

    @property
    def times(self) -> Array:
        """The knots in absolute time, ``origin + knots``."""
        return self.origin + self.knots

    def __call__(self, t: ArrayLike, extrapolate: bool = False) -> Array:
        """Evaluate the curve at times ``t`` (outside the domain only with ``extrapolate``).

        ``t`` is absolute time: the curve evaluates at ``t - origin``.  A curve fitted
        to dates/times (``curve.time_axis``) also takes dates/times here.

        Parameters
        ----------
        t : float or array_like
            Times in the domain (or dates/times, for a curve fitted to them).
        extrapolate : bool
            Allow times outside the domain: the end segments are continued (their
            Bézier polynomials evaluated beyond ``[0, 1]``).

        Returns
        -------
        ndarray
            One point (shape ``point_shape``) for a scalar time, else shape
            ``(t.size, *point_shape)`` (``t`` flattened).

        Raises
        ------
        ValueError
            For a time outside the domain (without ``extrapolate``), NaN or inf.

        Examples
        --------
        >>> import casteljau
        >>> line = casteljau.BezierCurve(casteljau.Euclidean(1), [[[0.0], [1.0], [2.0]]])
        >>> line(0.25), line([0.0, 1.0]).shape
        (array([0.5]), (2, 1))
        >>> line(2.0, extrapolate=True)
        array([4.])
        """
        relative, scalar = self._local_times(t, extrapolate)
        points = self._evaluate(relative)
        return points[0] if scalar else points

    def _evaluate(self, relative: Array) -> Array:
        """Points at times relative to ``origin``, shape ``(S,)``, unchecked."""
        raise NotImplementedError

    def sample(self, n: int = 201) -> tuple[Array, Array]:
        """``n`` equispaced (absolute) times over the domain and the curve's points there.

        Parameters
        ----------
        n : int
            Number of times (≥ 1), the ends of the domain included.

        Returns
        -------
        times : ndarray, shape ``(n,)``
            The times, ``origin`` added.
        points : ndarray, shape ``(n, *point_shape)``
            The curve there.
        """
        relative = np.linspace(self.knots[0], self.knots[-1], check_count("n", n, 1))
        return self.origin + relative, self._evaluate(relative)

    def _local_times(self, t: ArrayLike, extrapolate: bool) -> tuple[Array, bool]:
        """Times as stored (relative to ``origin``), flattened, checked against the domain."""
        from .convert import curve_times

        t = curve_times(self, t)
        scalar = t.ndim == 0
        t = np.atleast_1d(t).ravel()
        if not np.all(np.isfinite(t)):
            raise ValueError("evaluation times contain NaN or inf")
        relative = t - self.origin
        lo, hi = float(self.knots[0]), float(self.knots[-1])
        # rounding of t itself is up to an ulp of the origin's size
        slack = 1e-12 * max(1.0, hi - lo) + 4 * np.spacing(abs(self.origin))
        if not extrapolate and (np.any(relative < lo - slack) or np.any(relative > hi + slack)):
            lo, hi = self.domain
            axis = getattr(self, "time_axis", None)
            when = ""
            if axis is not None and axis.origin is not None:  # say it in dates as well
                first, last = (str(d)[:19] for d in axis.to_datetime([lo, hi]))
                when = f" {axis.unit}, {first} to {last}"
            raise ValueError(
                f"times must lie in the curve's domain [{lo:g}, {hi:g}]{when} "
                f"(pass extrapolate=True to {self._extrapolates})"
            )
        return relative, scalar


class BezierCurve(TimedCurve):
    r"""A composite Bézier curve :math:`\mathbf B: [t_0, t_n] \to \mathcal M`, the paper's (2).

    Segment :math:`i` is the Bézier curve of degree :math:`K` with control points
    :math:`b^i_0, \dots, b^i_K`, evaluated by De Casteljau's algorithm with geodesics
    :math:`g(u; x, y) = \exp_x(u\log_x y)` (paper, eq. (3)):

    .. math::

        x^{[0]}_j = b^i_j, \qquad
        x^{[k]}_j = g\bigl(u;\, x^{[k-1]}_j, x^{[k-1]}_{j+1}\bigr), \qquad
        \mathbf B(t) = x^{[K]}_0, \qquad u = \frac{t - t_i}{h_i},\ h_i = t_{i+1} - t_i.

    On :math:`\mathbb R^n` this is the ordinary Bézier curve
    :math:`\sum_j \binom Kj u^j (1-u)^{K-j} b^i_j`.  :func:`fit` and
    :func:`interpolate` return C¹ curves (``result.curve``); one can also be built
    from control points, as here.

    Calling the curve with times of shape ``(m,)`` returns points of shape
    ``(m, *point_shape)``; a scalar time returns one point.  ``domain`` and ``times``
    are absolute (``origin`` added), ``knots`` relative.  The control points and knots
    are read-only copies of the arrays given.

    Parameters
    ----------
    manifold : Manifold
        Where the curve lives.
    control_points : array_like, shape ``(n_segments, degree + 1, *point_shape)``
        Control points :math:`b^i_0, \dots, b^i_K` of each segment.  Consecutive
        segments must share their junction point, :math:`b^{i-1}_K = b^i_0`.
    knots : array_like, shape ``(n_segments + 1,)``, optional
        Increasing times :math:`t_0 < \dots < t_n`, **relative to** ``origin``;
        default ``0, 1, …, n``.
    origin : float, optional
        Where time starts: the curve's time ``t`` is ``origin + knots`` at the knots,
        and ``curve(t)`` evaluates at ``t - origin``.  Default 0.  A fitted curve has
        ``origin`` = its first knot and ``knots[0] = 0``, so that the arithmetic never
        sees large absolute times (``1e12 + 1.5`` is ``1.5`` after the origin).

    Attributes
    ----------
    manifold : Manifold
        Where the curve lives.
    control_points : ndarray, shape ``(n_segments, degree + 1, *point_shape)``
        The control points (read-only).
    knots : ndarray, shape ``(n_segments + 1,)``
        The knots relative to ``origin`` (read-only).
    origin : float
        Where time starts.
    degree : int
        Degree ``K`` of every segment.
    n_segments : int
        Number of segments.
    domain : tuple of float
        :math:`[t_0, t_n]` in absolute time.
    time_axis : TimeAxis or None
        Set on a curve fitted to dates/times: their origin and unit
        (:class:`TimeAxis`); the curve then also takes dates/times.

    Raises
    ------
    TypeError
        For control points or knots that are not real numbers.
    ValueError
        For control points of the wrong shape or off the manifold, consecutive
        segments that do not share their junction point, knots that are not strictly
        increasing or not ``n_segments + 1`` long, or an ``origin`` that is not one
        finite number.

    See Also
    --------
    fit : Fit a C¹ curve of this kind to data.

    Examples
    --------
    One cubic segment in the plane, evaluated, differentiated and sampled:

    >>> import numpy as np, casteljau
    >>> plane = casteljau.Euclidean(2)
    >>> curve = casteljau.BezierCurve(plane, [[[0, 0], [1, 1], [2, 1], [3, 0]]])
    >>> curve
    BezierCurve(Euclidean(2), degree=3, n_segments=1, domain=(0.0, 1.0))
    >>> curve(0.5)
    array([1.5 , 0.75])
    >>> curve.derivative(0.5)
    array([3., 0.])
    >>> curve([0.0, 1.0])
    array([[0., 0.],
           [3., 0.]])

    On the sphere, control points spaced evenly along the equator give the
    geodesic, at constant speed; here on the knots ``[0, 2]``:

    >>> angles = np.deg2rad([0, 30, 60, 90])
    >>> control = np.stack([np.cos(angles), np.sin(angles), np.zeros(4)], axis=-1)
    >>> arc = casteljau.BezierCurve(casteljau.Sphere(2), control[None], knots=[0, 2])
    >>> np.round(arc(1.0), 4)
    array([0.7071, 0.7071, 0.    ])
    >>> round(float(arc.speed(1.0)), 6), round(arc.arc_length(), 6)  # π/4 and π/2
    (0.785398, 1.570796)
    >>> times, points = arc.sample(5)
    >>> times
    array([0. , 0.5, 1. , 1.5, 2. ])
    """

    def __init__(
        self,
        manifold: Manifold,
        control_points: ArrayLike,
        knots: ArrayLike | None = None,
        *,
        origin: float = 0.0,
    ):
        control = as_real_array(control_points, "control_points")
        nd = manifold.ndim
        if control.ndim != nd + 2 or control.shape[2:] != manifold.point_shape:
            raise ValueError(
                "control_points must have shape (n_segments, degree + 1, *point_shape) = "
                f"(n, K + 1, {', '.join(map(str, manifold.point_shape))}), got {control.shape}"
            )
        if control.shape[1] < 2:
            raise ValueError("each segment needs at least 2 control points (degree ≥ 1)")
        manifold.check_point(control)
        n = control.shape[0]
        knots = np.arange(n + 1.0) if knots is None else validate_knots(knots)
        if knots.shape != (n + 1,):
            raise ValueError(f"knots must have length n_segments + 1 = {n + 1}, got {knots.size}")
        ends, starts = control[:-1, -1], control[1:, 0]
        differ = np.any(ends != starts, axis=tuple(range(1, ends.ndim)))  # shared: joined
        gap = np.max(manifold.dist(ends[differ], starts[differ]), initial=0.0)
        if gap > 1e-8:
            raise ValueError(
                f"segments do not join: last and first control points of consecutive "
                f"segments differ by up to {gap:.3g}"
            )
        origin = as_real_array(origin, "origin")
        if origin.ndim != 0 or not np.isfinite(origin):
            raise ValueError(f"origin must be one finite number, got {origin}")
        self.manifold = manifold
        self.control_points = frozen(control)
        self.knots = frozen(knots)
        self.origin = float(origin)

    @property
    def degree(self) -> int:
        """Degree ``K`` of every segment."""
        return self.control_points.shape[1] - 1

    @property
    def n_segments(self) -> int:
        """Number of Bézier segments."""
        return self.control_points.shape[0]

    def _evaluate(self, relative: Array) -> Array:
        """Points at times relative to ``origin``, shape ``(S,)``, unchecked."""
        segment, u = locate(self.knots, relative)
        return bezier_with_adjoint(self.manifold, self.control_points, segment, u)[0]

    def junctions(self) -> Array:
        """The junction points :math:`p_0, \\dots, p_n`, shape ``(n + 1, *point_shape)``."""
        return np.concatenate([self.control_points[:, 0], self.control_points[-1:, -1]])

    def __repr__(self) -> str:
        return (
            f"BezierCurve({self.manifold!r}, degree={self.degree}, "
            f"n_segments={self.n_segments}, domain={self.domain})"
        )

    # -- curve calculus: velocity, speed, arc length ---------------------------

    def _point_and_velocity(self, t: Array) -> tuple[Array, Array]:
        r"""Points :math:`B(t)` and velocities :math:`B'(t)` at stored times ``t``, shape ``(S,)``.

        Forward mode through the De Casteljau tree: every node
        :math:`x^{[k]}_i = g(u; x^{[k-1]}_i, x^{[k-1]}_{i+1})` has the derivative
        :math:`D_a g[\dot a] + D_b g[\dot b] + \partial_u g`
        (:meth:`Manifold.differential_geodesic`), the control points having none; the
        root's derivative is :math:`dB/du`, and :math:`dB/dt = (dB/du)/h_i`.
        """
        segment, u = locate(self.knots, t)
        h = np.diff(self.knots)[segment]
        return point_and_velocity(self.manifold, self.control_points, segment, u, h)

    def derivative(self, t: ArrayLike, extrapolate: bool = False) -> Array:
        r"""Velocity :math:`\mathbf B'(t)`, a tangent vector at :math:`\mathbf B(t)` per time.

        Exact (to rounding): the forward differential of the De Casteljau tree
        (paper, eq. (3)), each geodesic contributing its Jacobi fields
        (:meth:`Manifold.differential_geodesic`), divided by the segment length
        :math:`h_i` for the time scale.  Tangent vectors use the manifold's
        representation (e.g. left-trivialised skew matrices on SO(n), lifts at the
        returned representative on the Grassmannian).  At an interior knot the
        right segment is used; C¹ curves give the same vector from both sides.
        The unit is manifold distance per unit of ``t``.  Shape as for ``curve(t)``.

        Parameters
        ----------
        t : float or array_like
            Times in the domain, as for calling the curve.
        extrapolate : bool
            Allow times outside the domain.

        Returns
        -------
        ndarray
            Tangent vectors, shape as for ``curve(t)``.

        Raises
        ------
        ValueError
            For a time outside the domain (without ``extrapolate``), NaN or inf.
        """
        t, scalar = self._local_times(t, extrapolate)
        velocity = self._point_and_velocity(t)[1]
        return velocity[0] if scalar else velocity

    def speed(self, t: ArrayLike, extrapolate: bool = False) -> Array:
        r"""Speed :math:`\|\mathbf B'(t)\|_{\mathbf B(t)}` (distance per unit of ``t``).

        Parameters
        ----------
        t : float or array_like
            Times in the domain, as for calling the curve.
        extrapolate : bool
            Allow times outside the domain.

        Returns
        -------
        float or ndarray
            The Riemannian norm of :meth:`derivative`, one per time.
        """
        t, scalar = self._local_times(t, extrapolate)
        points, velocity = self._point_and_velocity(t)
        speed = self.manifold.norm(points, velocity)
        return speed[0] if scalar else speed

    def arc_length(
        self,
        t0: ArrayLike | None = None,
        t1: ArrayLike | None = None,
        samples: int = 8,
        rtol: float = 1e-10,
        extrapolate: bool = False,
    ) -> float:
        r"""Length :math:`\int_{t_0}^{t_1} \|\mathbf B'(t)\|\,dt` (default: the whole domain).

        Adaptive Gauss–Legendre quadrature of the speed (:meth:`speed`), ``samples``
        nodes per piece, starting from the Bézier segments between ``t0`` and ``t1``:
        a piece whose rule disagrees with the rule on its two halves by more than its
        share of ``rtol`` times the length is halved, until all agree.  The speed is
        analytic inside a segment, except where the velocity nearly vanishes (a cusp:
        a kink of the norm), which the halving resolves.  Signed: swapping ``t0`` and
        ``t1`` flips the sign.

        Parameters
        ----------
        t0, t1 : float or datetime, optional
            Ends of the interval; default the ends of the domain.
        samples : int
            Gauss–Legendre nodes per piece.
        rtol : float
            Relative tolerance of the length.
        extrapolate : bool
            Allow ends outside the domain.

        Returns
        -------
        float
            The length, in units of the manifold's distance.
        """
        lo, hi = self.domain
        ends = [
            self._local_times(end, extrapolate)[0][0]
            for end in (lo if t0 is None else t0, hi if t1 is None else t1)
        ]
        a, b = float(min(ends)), float(max(ends))
        if a == b:
            return 0.0
        inner = self.knots[(self.knots > a) & (self.knots < b)]
        cuts = np.concatenate([[a], inner, [b]])
        left, right = cuts[:-1], cuts[1:]
        nodes, weights = np.polynomial.legendre.leggauss(int(samples))

        def rule(lo: Array, hi: Array) -> Array:
            half = 0.5 * (hi - lo)[:, None]
            times = (0.5 * (lo + hi))[:, None] + half * nodes
            points, velocity = self._point_and_velocity(times.ravel())
            speed = self.manifold.norm(points, velocity).reshape(times.shape)
            return np.sum(half * weights * speed, axis=1)

        length, scale = 0.0, None
        for _ in range(60):
            mid = 0.5 * (left + right)
            whole, halves = rule(left, right), rule(left, mid) + rule(mid, right)
            if scale is None:
                scale = max(float(np.sum(halves)), 1e-300)
            done = np.abs(whole - halves) <= rtol * scale * (right - left) / (b - a)
            length += float(np.sum(halves[done]))
            left, right, mid = left[~done], right[~done], mid[~done]
            if left.size == 0:
                break
            left, right = np.concatenate([left, mid]), np.concatenate([mid, right])
        else:
            length += float(np.sum(rule(left, right)))
        return length if ends[0] <= ends[1] else -length


class C1Layout:
    r"""The free control points of a C¹ composite Bézier curve, and the maps to all of them.

    Fitting (paper, eq. (21)) frees, in this order,
    :math:`(p_0, b^0_1, \dots, b^0_{K-1}, p_1, b^1_2, \dots, b^1_{K-1}, p_2, \dots, p_n)`:
    :math:`M = n(K-1) + 2` points.  Interpolation fixes the junctions
    :math:`p_i` to given points and frees the other :math:`M' = n(K-2) + 1`.
    The first inner point of every later segment is determined by the C¹
    condition (eq. (15), for unequal segment lengths)

    .. math:: b^i_1 = b_i^+ = g\big(1 + h_i/h_{i-1};\; b_i^-, p_i\big),
        \qquad b_i^- = b^{i-1}_{K-1},

    which makes :math:`\log_{p_i} b_i^+ = -(h_i/h_{i-1}) \log_{p_i} b_i^-`, i.e. equal
    one-sided derivatives :math:`K\log_{p_i} b_i^\pm / h`.  For ``K = 2``,
    :math:`b_i^-` is itself determined, so the map is a chain over the junctions.
    """

    def __init__(self, knots: Array, degree: int, interpolation: bool):
        self.knots = knots
        self.degree = K = int(degree)
        self.interpolation = bool(interpolation)
        self.n_segments = n = len(knots) - 1
        h = np.diff(knots)
        self.extrapolation = 1.0 + h[1:] / h[:-1]  # the C¹ map's geodesic time, per junction
        self.n_free = n * (K - 2) + 1 if interpolation else n * (K - 1) + 2
        # index of each control point in [free points, fixed junctions]; -1 = given by C¹.
        # Free points in order: (p_0,) b^0_1..b^0_{K-1}, (p_1,) b^1_2..b^1_{K-1}, ...
        i, j = np.arange(n)[:, None], np.arange(K + 1)[None, :]
        first_inner = np.where(i == 0, 1, 2)  # b^i_1 (i > 0) is given by the C¹ map
        if interpolation:
            junction = self.n_free + np.arange(n + 1)
            inner_start = np.where(i == 0, 0, (K - 1) + (i - 1) * (K - 2))
        else:
            junction = np.concatenate([[0], np.arange(1, n + 1) * (K - 1) + 1])
            inner_start = np.where(i == 0, 1, i * (K - 1) + 2)
        source = np.where(
            (j >= first_inner) & (j <= K - 1), inner_start + j - first_inner, -1
        ).astype(int)
        source[:, 0], source[:, K] = junction[:-1], junction[1:]
        self.source = source
        self.junction_index = junction
        self.stored = source >= 0

    @cached_property
    def _gather(self) -> Array:
        """Every slot's point (the C¹ ones: any), for :meth:`control_points`."""
        return np.where(self.stored, self.source, 0)

    @cached_property
    def _scatter(self) -> tuple[Array, Array, Array]:
        """``(first slot of every free point, the free points in two slots, their second
        slot)``, for :meth:`adjoint`: every free point sits in one slot, a free junction in
        two (the end of one segment, the start of the next)."""
        slots = np.flatnonzero(self.stored.ravel())
        points = self.source.ravel()[slots]
        slots, points = slots[points < self.n_free], points[points < self.n_free]
        order = np.argsort(points, kind="stable")
        slots, points = slots[order], points[order]
        first = np.searchsorted(points, np.arange(self.n_free))
        twice = np.flatnonzero(np.bincount(points, minlength=self.n_free) == 2)
        return slots[first], twice, slots[first[twice] + 1]

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for derived in ("_gather", "_scatter"):  # rebuilt from ``source`` when needed
            state.pop(derived, None)
        return state

    def control_points(self, manifold: Manifold, free: Array, junctions: Array | None) -> Array:
        """All control points ``(n, K+1, *point_shape)`` from the free ones (and junctions)."""
        points = free if junctions is None else np.concatenate([free, junctions])
        control = points[self._gather]
        if self.n_segments > 1:
            K, tau = self.degree, self.extrapolation
            if K >= 3:  # b_i^- are free: all junctions at once
                control[1:, 1] = manifold.geodesic(control[:-1, K - 1], control[1:, 0], tau)
            else:  # K = 2: b_i^- = b^{i-1}_1 was itself produced by the previous junction
                for i in range(1, self.n_segments):
                    # Extrapolating (τ > 1) along the chain amplifies any rounding off the
                    # manifold geometrically; projecting each link keeps it at rounding
                    # level (first order: the identity, so the adjoint is unchanged).
                    control[i, 1] = manifold.project(
                        manifold.geodesic(control[i - 1, 1], control[i, 0], tau[i - 1])
                    )
        return control

    def adjoint(self, manifold: Manifold, control: Array, grad_control: Array) -> Array:
        """Gradient w.r.t. the free points from the gradient w.r.t. all control points.

        The C¹ map is the outermost chain rule: the cotangent at
        :math:`b_i^+` is sent to :math:`b_i^-` and :math:`p_i` by the adjoint
        differentials of :math:`g(1 + h_i/h_{i-1}; b_i^-, p_i)` (paper, end of 4.2).
        """
        grad = np.array(grad_control)
        if self.n_segments > 1:
            K, tau = self.degree, self.extrapolation
            if K >= 3:
                w_minus, w_p = manifold.adjoint_geodesic(
                    control[:-1, K - 1], control[1:, 0], tau, grad[1:, 1]
                )
                grad[:-1, K - 1] += w_minus
                grad[1:, 0] += w_p
            else:
                for i in range(self.n_segments - 1, 0, -1):
                    w_minus, w_p = manifold.adjoint_geodesic(
                        control[i - 1, 1], control[i, 0], tau[i - 1], grad[i, 1]
                    )
                    grad[i - 1, 1] += manifold.to_tangent(control[i - 1, 1], w_minus)
                    grad[i, 0] += manifold.to_tangent(control[i, 0], w_p)
        first, twice, second = self._scatter
        flat = grad.reshape(-1, *grad.shape[2:])
        total = flat[first]
        total[twice] += flat[second]
        return total

    def free_points(self, control: Array) -> Array:
        """The free points among all control points (inverse of :meth:`control_points`)."""
        points = np.zeros((self.n_free + self.n_segments + 1, *control.shape[2:]))
        points[self.source[self.stored]] = control[self.stored]
        return points[: self.n_free]
