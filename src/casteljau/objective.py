r"""The fitting objective: discrete mean squared acceleration plus a data term.

.. math::

    F(\mathbf b) = A(\mathbf b) + \frac{\lambda}{2}\sum_i w_i\, d\big(\mathbf B(t_i), d_i\big)^2,

with :math:`A` the discrete acceleration of :mod:`casteljau.discretisation`: by default
second differences at Gauss nodes inside every segment (exact on ℝⁿ for cubics, so that
the optimum is the natural cubic smoothing spline with ``lam = 1/(2λ)`` of
``scipy.interpolate.make_smoothing_spline`` at any spacing of the times), or with
``samples=N`` the paper's N equispaced samples (eqs. (6), (7), (22)), for reproduction.
As in the paper's printed numbers there is no factor 2 inside the distance, so
:math:`A \approx \tfrac14\int\|\ddot{\mathbf B}\|^2`.  λ = ∞ means interpolation: the
junctions are fixed to the data and only :math:`A` is minimised (eq. (23)).

The gradient is computed in closed form, in reverse mode: the gradients of the
squared distances, then the adjoint differentials of the midpoints, then the
De Casteljau tree of every sample, then the C¹ map (paper, sections 3–4).
"""

from __future__ import annotations

import copy
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from .bernstein import bernstein
from .curve import (
    BezierCurve,
    C1Layout,
    bezier_with_adjoint,
    locate,
    segment_sum_matrix,
)
from .discretisation import DEFAULT_PANELS, AccelerationRule
from .initial import start_curve
from .knots import default_knots, merge_repeated, tie_groups, tie_tolerance
from .manifolds.base import Array, Manifold
from .manifolds.euclidean import Euclidean
from .manifolds.power import Power
from .preconditioner import FlatModel, FlatPreconditioner
from .validation import (
    check_count,
    check_data,
    check_degree,
    check_free_points,
    check_lam,
    check_manifold,
    check_sample_step,
    check_samples,
    check_times,
    check_weights,
    frozen,
)


def rule_panels(samples: int | None, panels: int | None) -> int | None:
    """``panels`` checked against ``samples``: ``None`` for the paper's grid, else a count."""
    if samples is not None:
        if panels is not None:
            raise ValueError(
                "give either samples (the paper's uniform grid) or panels (per segment), not both"
            )
        return None
    return DEFAULT_PANELS if panels is None else check_count("panels", panels, 1)


def acceleration_rule(
    knots: Array, degree: int, samples: int | None = None, panels: int | None = None
) -> AccelerationRule:
    """The rule of the discrete acceleration: the paper's grid of ``samples`` equispaced
    times, or (``samples=None``) Gauss stencils in ``panels`` panels of every segment
    (:mod:`casteljau.discretisation`)."""
    panels = rule_panels(samples, panels)
    if samples is not None:
        return AccelerationRule.uniform(knots, samples)
    return AccelerationRule.per_segment(knots, degree, panels)


def acceleration(
    curve: BezierCurve, samples: int | None = None, panels: int | None = None
) -> float:
    r"""Discrete mean squared acceleration :math:`A \approx \tfrac14\int\|\ddot B\|^2` of a curve.

    By default second differences at Gauss nodes inside every segment of the curve
    (:meth:`~casteljau.discretisation.AccelerationRule.per_segment`, ``panels`` per segment);
    with ``samples=N`` the paper's eq. (7),

    .. math::

        A = \frac{1}{\Delta s^3} \sum_{j=1}^{N-2}
            d\bigl(\operatorname{mid}(B(s_{j-1}), B(s_{j+1})),\, B(s_j)\bigr)^2,
        \qquad s_j = t_0 + j\Delta s,\quad \Delta s = \frac{t_n - t_0}{N - 1},

    at ``N`` equispaced times over the curve's domain (ends included), with
    :math:`\operatorname{mid}` the geodesic midpoint, without the factor 2 of eq. (6)
    (see :mod:`casteljau.discretisation`).  Both rules approximate
    :math:`\tfrac14\int_{t_0}^{t_n} \|\nabla_t \dot B\|^2\,dt`; the default one is exact
    on :math:`\mathbb R^n` for degree ≤ 3.  The unit is distance² / time³.

    Parameters
    ----------
    curve : BezierCurve
        The curve (any, not only a C¹ one).
    samples : int, optional
        ``N ≥ 3`` for the paper's equispaced rule; default: Gauss stencils per segment.
    panels : int, optional
        Panels per segment of the default rule (default 1); not with ``samples``.

    Returns
    -------
    float
        The discrete acceleration :math:`A`.

    Raises
    ------
    TypeError
        For ``samples`` or ``panels`` that are not integers.
    ValueError
        For ``samples < 3``, ``panels < 1``, or both given.

    Examples
    --------
    On the line, :math:`B(u) = u^3` on [0, 1] has :math:`\tfrac14\int_0^1 (6u)^2\,du = 3`;
    the default rule gives it exactly, the paper's grid approximately:

    >>> import casteljau
    >>> cubic = casteljau.BezierCurve(casteljau.Euclidean(1), [[[0.0], [0.0], [0.0], [1.0]]])
    >>> round(casteljau.acceleration(cubic), 10)
    3.0
    >>> round(casteljau.acceleration(cubic, samples=101), 5)
    2.95515
    """
    if samples is not None:
        samples = check_count("samples", samples, 3)
    degree = getattr(curve, "degree", 3)
    rule = acceleration_rule(curve.knots, degree, samples, panels)
    return rule.value_and_gradient(curve.manifold, curve._evaluate(rule.times))[0]


class FittingProblem:
    r"""The variational model of the paper on the free control points of a C¹ curve.

    The cost, its parts and its Riemannian gradient as functions of the free control
    points ``x`` (paper, eqs. (21)–(22)); :func:`fit` builds one and hands it to
    :func:`minimize`, and it can be built by hand to evaluate the objective or to
    run another solver.  The cost is

    .. math::

        F(\mathbf b) = A(\mathbf b)
            + \frac\lambda2 \sum_{i=0}^{m-1} w_i\, d\bigl(\mathbf B(t_i), d_i\bigr)^2

    (:func:`acceleration` for :math:`A`), with :math:`\mathbf B` the C¹ composite
    Bézier curve of the free points: :math:`(p_0, b^0_1, \dots, b^0_{K-1}, p_1, \dots,
    p_n)`, :math:`M = n(K-1) + 2` points for fitting, the :math:`n(K-2) + 1` inner ones
    for interpolation (the junctions :math:`p_i` are then the data); the first inner
    point after every junction follows from the C¹ condition
    :math:`b_i^+ = g(1 + h_i/h_{i-1};\, b_i^-, p_i)` (eq. (15)).  The gradient is exact:
    reverse mode through the De Casteljau trees with the adjoint Jacobi fields of
    every geodesic (paper, sections 3–4).

    Parameters
    ----------
    manifold : Manifold
        Where the data live.
    data : array_like, shape ``(m, *point_shape)``
        Data points :math:`d_0, \dots, d_{m-1}`, at least 2.
    t : array_like, shape ``(m,)``, optional
        Increasing data times; default ``0, 1, …, m-1``.  Equal times are allowed
        except for interpolation (see below).
    lam : float
        Data weight λ ≥ 0; ``numpy.inf`` means interpolation.  A finite λ whose data
        weight ``λ·max(weights)`` exceeds the acceleration's largest weight by more than
        1/ε (:data:`LAM_RATIO_LIMIT`; the weights scale as time⁻³) raises ``ValueError``:
        the acceleration would be lost to rounding (use ``numpy.inf`` to interpolate).
    degree : int
        Degree ``K ≥ 2`` of every Bézier segment.
    samples : int, optional
        The paper's discretisation: ``N`` equispaced samples over the whole domain
        (eq. (7)), at least ``degree · n_segments + 1``; for reproducing the paper.
        Default ``None``: Gauss stencils inside every segment
        (:mod:`casteljau.discretisation`), exact on ℝⁿ at any spacing of the times.
    knots : array_like, optional
        Segment boundaries, strictly increasing, covering the data times.
    weights : array_like, shape ``(m,)``, optional
        Per-point weights :math:`w_i \ge 0` of the data term; default 1.
    segments : int, optional
        Number of segments at equally spaced knots over ``[t_0, t_{m-1}]``
        (instead of ``knots``).  Default rule (neither given): a knot at every
        distinct data time, as R's ``smooth.spline(all.knots=TRUE)`` and scipy's
        smoothing spline have them (:func:`~casteljau.knots.default_knots`).
    panels : int, optional
        For the default discretisation: panels per segment, each with its own Gauss
        stencils (default 1).  More panels make :math:`A` closer to
        :math:`\tfrac14\int\|\nabla_t\dot B\|^2` on a curved manifold (second order);
        on ℝⁿ cubics are exact with one.

    Attributes
    ----------
    manifold : Power
        The manifold of the free points, :math:`\mathcal M^{n_{free}}`.
    base : Manifold
        The manifold of the data.
    data, t, weights : ndarray
        What the objective fits (points at repeated times merged); read-only.
    input_data, input_t, input_weights, input_index : ndarray
        The input as given, and the row of ``data`` of each input point.
    lam : float
        λ (``inf`` for interpolation).
    degree : int
        Degree of every segment.
    samples : int or None
        ``N`` of the paper's grid, or ``None`` for the default rule.
    knots : ndarray
        The knots, in the times given.
    origin : float
        ``knots[0]``; the computation uses times shifted by it.
    interpolation : bool
        Whether λ = ∞.
    layout : C1Layout
        Which free point is which control point (``layout.n_free`` of them).

    Raises
    ------
    TypeError
        For arguments of the wrong kind (as for :func:`fit`).
    ValueError
        For data of the wrong shape, off the manifold or not finite; times that are
        not increasing or of the wrong length; a negative or too large λ; equal times
        with interpolation; ``degree < 2``; too few ``samples``; ``samples`` and
        ``panels`` together; knots not covering the data, or both ``knots`` and
        ``segments``; bad ``weights``.

    See Also
    --------
    fit : Builds the problem and solves it.
    minimize : The solvers.

    Notes
    -----
    Repeated times: with the default knots, points that share a time are merged
    into their weighted Riemannian mean with the weights summed
    (:func:`~casteljau.knots.merge_repeated`, as R's ``smooth.spline``); with
    ``segments`` or ``knots`` they are fitted as they are; interpolation raises
    ``ValueError``.  :attr:`data`, :attr:`t` and :attr:`weights` are what the
    objective fits (the merged points); the input as given is kept as
    :attr:`input_data`, :attr:`input_t` and :attr:`input_weights` (the same arrays
    when nothing was merged), for residuals at every original point, and
    :attr:`input_index` maps each input point to its row of :attr:`data`.

    Where time starts does not matter: the problem keeps ``t`` and ``knots`` as given
    (read-only copies, like ``data`` and ``weights``) and computes with times shifted
    by ``origin = knots[0]`` (normally ``t[0]``), so that ``t = 1e12 + [0, 1, 2, 3]``
    and ``t = [0, 1, 2, 3]`` are the same problem.  The shifted knots are
    ``layout.knots``; :meth:`curve` returns curves with this ``origin``.
    :meth:`cost`, :meth:`gradient`, :meth:`cost_and_gradient` and :meth:`parts`
    check that ``x`` is a point of :attr:`manifold` (shape included).

    The point of the optimisation is the array ``x`` of shape
    ``(n_free, *point_shape)`` of free control points (:class:`C1Layout`), a point
    of :attr:`manifold` (the power manifold :math:`\mathcal M^{n_{free}}`).

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> problem = casteljau.FittingProblem(casteljau.Sphere(2), data, lam=10.0, samples=101)
    >>> problem.manifold  # 3 segments of degree 3: 3·2 + 2 free points
    Power(Sphere(2), 8)
    >>> x0 = problem.initial_point()
    >>> problem.gradient(x0).shape
    (8, 3)
    >>> A, D = problem.parts(x0)
    >>> bool(np.isclose(problem.cost(x0), A + D))
    True
    >>> solved = casteljau.minimize(problem, x0)
    >>> round(solved.cost, 4)
    2.6497
    >>> problem.curve(solved.x)
    BezierCurve(Sphere(2), degree=3, n_segments=3, domain=(0.0, 3.0))
    """

    def __init__(
        self,
        manifold: Manifold,
        data: ArrayLike,
        t: ArrayLike | None = None,
        lam: float = 10.0,
        degree: int = 3,
        samples: int | None = None,
        knots: ArrayLike | None = None,
        weights: ArrayLike | None = None,
        segments: int | None = None,
        panels: int | None = None,
    ):
        manifold = check_manifold(manifold)
        data = check_data(manifold, data)
        m = data.shape[0]
        if t is None:
            t = np.arange(float(m))
        else:
            t = check_times(t, "t", strict=False)
            if t.shape != (m,):
                raise ValueError(f"t must have one time per data point ({m}), got {t.size}")
        lam = check_lam(lam)
        degree = check_degree(degree)
        weights = check_weights(weights, m)
        self.input_data = frozen(data)
        self.input_t = frozen(t)
        self.input_weights = frozen(weights)
        self.input_index = np.arange(m)
        repeated = np.diff(t) == 0
        if np.isfinite(lam) and knots is None and segments is None:
            tolerance = tie_tolerance(t)  # R's sameness of times, for knots at the data
            repeated = np.diff(tie_groups(t, tolerance)) == 0
        if np.any(repeated) and np.isinf(lam):
            i = int(np.argmax(repeated))
            raise ValueError(
                f"lam = inf (interpolation) needs distinct times, but t[{i}] = t[{i + 1}] = "
                f"{t[i]:g}: a curve cannot pass through two points at one time; use a "
                "finite lam (points sharing a time are then merged into their mean)"
            )
        if np.any(repeated) and knots is None and segments is None:
            t, data, weights, self.input_index = merge_repeated(
                manifold, t, data, weights, tolerance
            )
            m = len(t)
            if m < 2:
                raise ValueError("t: need at least 2 distinct times, got 1")
        self.input_index.flags.writeable = False
        # Time starts at 0 inside: every time below is relative to the origin.
        origin, shifted_knots = _knots(t, knots, segments, np.isinf(lam))
        shifted_t = t - origin
        if shifted_t[0] < shifted_knots[0] or shifted_t[-1] > shifted_knots[-1]:
            raise ValueError(
                f"data times [{t[0]:g}, {t[-1]:g}] must lie within the knots "
                f"[{origin + shifted_knots[0]:g}, {origin + shifted_knots[-1]:g}]"
            )
        n_segments = len(shifted_knots) - 1
        times_name = "t" if knots is None else "knots"
        if samples is not None:
            samples = check_samples(samples, degree, n_segments)
            check_sample_step(shifted_knots[-1], samples, times_name)
        interpolation = np.isinf(lam)
        if interpolation and (
            shifted_t.shape != shifted_knots.shape or np.any(shifted_t != shifted_knots)
        ):
            raise ValueError(
                "lam = inf (interpolation) needs one data point on every knot; "
                "with data between the knots use a finite lam, or knots=t"
            )

        self.base = manifold
        self.data = frozen(data)
        self.t = frozen(t)
        self.lam = lam
        self.degree = degree
        self.samples = samples
        self.panels = rule_panels(samples, panels)
        self.origin = origin
        self.knots = frozen(origin + shifted_knots)
        self.weights = frozen(weights)
        self.interpolation = interpolation
        self._t = frozen(shifted_t)
        knots = frozen(shifted_knots)
        self.layout = C1Layout(knots, degree, interpolation)
        self.manifold = Power(manifold, self.layout.n_free)
        # how far a rounding moves a datum, in the manifold's distance (over ε)
        self._point_scale = self.base.rounding_scale(data)
        self._last_parts: tuple[Array, float, float] | None = None
        weight = self.rule.weight
        if not (np.all(np.isfinite(weight)) and np.all(weight > 0)):
            short = float(np.min(np.diff(shifted_knots)))
            raise ValueError(
                f"{times_name}: a segment of length {short:g} makes the "
                "acceleration's weights (∝ length⁻³) overflow or vanish in floating point; "
                "express the times in another unit"
            )
        if not interpolation:
            _check_lam_representable(lam, weights, weight)
        self._sites  # noqa: B018 - located now, so that a bad problem fails here

    # -- where the curve is evaluated ------------------------------------------------

    @cached_property
    def rule(self) -> AccelerationRule:
        """Where the discrete acceleration samples the curve (:mod:`casteljau.discretisation`)."""
        return acceleration_rule(self.layout.knots, self.degree, self.samples, self.panels)

    @property
    def n_acceleration(self) -> int:
        """Number of curve evaluations of the discrete acceleration (the first of the sites)."""
        return len(self.rule.times)

    @cached_property
    def _sites(self) -> tuple[Array, Array]:
        """Segment and local time of every evaluation (the acceleration's, then the data
        times): fixed by the times alone, so located once (and again after unpickling, see
        ``__getstate__``)."""
        times = self.rule.times
        if not self.interpolation:
            times = np.concatenate([times, self._t])
        return locate(self.layout.knots, times)

    @property
    def _segment(self) -> Array:
        return self._sites[0]

    @property
    def _u(self) -> Array:
        return self._sites[1]

    @cached_property
    def _on_knot(self) -> tuple[Array, Array, Array, Array]:
        """``(tree, knot, segment, slot)``: the sites evaluated through De Casteljau trees,
        and the data sites that sit on a knot (``u`` 0 or 1), where the curve is the control
        point ``slot`` (0 or K) of ``segment`` itself.  With the default knots every datum
        is on one: its tree would only copy that point forward and its cotangent back."""
        segment, u = self._sites
        on_knot = np.zeros(len(u), dtype=bool)
        n_acc = self.n_acceleration
        on_knot[n_acc:] = (u[n_acc:] == 0.0) | (u[n_acc:] == 1.0)
        knot = np.flatnonzero(on_knot)
        slot = np.where(u[knot] == 0.0, 0, self.degree)
        return np.flatnonzero(~on_knot), knot, segment[knot], slot

    @cached_property
    def _data_rows(self) -> Array | None:
        """The free point that is the curve at each datum, when every datum sits on a knot
        whose control point is free (fitting with knots at the data times, the default:
        the junctions), else ``None``.  The residuals of any free points are then the
        distances of those rows to the data, without the C¹ map or any tree."""
        tree, _, segment, slot = self._on_knot
        if self.interpolation or len(tree) > self.n_acceleration:
            return None
        rows = self.layout.source[segment, slot]
        if np.any(rows < 0) or np.any(rows >= self.layout.n_free):
            return None
        return rows

    @cached_property
    def _segment_sum(self):
        """The sparse map that sums per-evaluation cotangents into segments (built when the
        level-by-level backward pass first needs it: compiled trees sum as they go)."""
        return segment_sum_matrix(self._plan_all[5], self.layout.n_segments)

    @cached_property
    def _plan_all(self) -> tuple:
        """``(n, tree, knot, knot_segment, slot, tree_segment, tree_u)`` of all the sites:
        made once, so that every evaluation passes the same arrays (a manifold may keep
        what it derives from them, see ``Euclidean.fused_bezier``)."""
        tree, knot, knot_segment, slot = self._on_knot
        segment, u = self._sites
        return len(u), tree, knot, knot_segment, slot, segment[tree], u[tree]

    @cached_property
    def _plan_data(self) -> tuple:
        """:attr:`_plan_all` of the data sites alone (indices relative to the first)."""
        tree, knot, knot_segment, slot = self._on_knot
        n_acc = self.n_acceleration
        segment, u = self._sites[0][n_acc:], self._sites[1][n_acc:]
        tree = tree[tree >= n_acc] - n_acc
        return len(u), tree, knot - n_acc, knot_segment, slot, segment[tree], u[tree]

    def _evaluate(self, control: Array, data_only: bool = False):
        """The curve at every site (``data_only``: at the data times only) and the backward
        pass of a cotangent there to ``control`` (:func:`~casteljau.curve.bezier_with_adjoint`;
        data sites on a knot read their control point directly)."""
        plan = self._plan_data if data_only else self._plan_all
        n, tree, knot, knot_segment, slot, tree_segment, tree_u = plan
        segment_sum = None if data_only else lambda: self._segment_sum
        if len(knot) == 0:
            return bezier_with_adjoint(self.base, control, tree_segment, tree_u, segment_sum)
        points = np.empty((n, *control.shape[2:]))
        points[knot] = control[knot_segment, slot]
        if len(tree) == 0:
            backward_tree = None
        else:
            points[tree], backward_tree = bezier_with_adjoint(
                self.base, control, tree_segment, tree_u, segment_sum
            )

        def backward(cotangent: Array) -> Array:
            if backward_tree is None:
                grad = np.zeros(control.shape)
            else:
                grad = backward_tree(cotangent[tree])
            np.add.at(grad, (knot_segment, slot), cotangent[knot])
            return grad

        return points, backward

    def __getstate__(self) -> dict:
        # What the times determine is rebuilt when needed: a pickled problem (every
        # FitResult holds one, and fit_many sends results between processes) keeps only
        # its inputs, about a fifth of the bytes.
        state = self.__dict__.copy()
        for derived in (
            "rule",
            "_sites",
            "_on_knot",
            "_plan_all",
            "_plan_data",
            "_data_rows",
            "_segment_sum",
            "flat_model",
            "_flat",
            "_last_parts",
            "_near",
        ):
            state.pop(derived, None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._last_parts = None

    def with_lam(self, lam: float) -> FittingProblem:
        """This problem with another finite λ > 0: the same data, times, knots, weights and
        discretisation, and what they determine (the sites, the flat model) shared."""
        lam = check_lam(lam)
        if self.interpolation or not np.isfinite(lam):
            raise ValueError(
                "with_lam: both λ must be finite (interpolation has other free points)"
            )
        other = copy.copy(self)
        other.lam = lam
        for derived in ("_flat", "_last_parts"):
            other.__dict__.pop(derived, None)
        other._last_parts = None
        return other

    # -- preconditioning -----------------------------------------------------------

    @cached_property
    def flat_model(self) -> FlatModel:
        """The banded pieces of the flat Hessian (:class:`~casteljau.preconditioner.FlatModel`)."""
        return FlatModel(self.layout, self._segment, self._u, self.rule, self.weights)

    @cached_property
    def _flat(self) -> FlatPreconditioner:
        """The flat Hessian, assembled and factored once (:mod:`casteljau.preconditioner`)."""
        return FlatPreconditioner(self.flat_model, self.lam)

    @property
    def flat_hessian(self):
        r"""Hessian of :math:`F` in the flat case, ``(n_free, n_free)``, the same per coordinate.

        On ℝⁿ, :math:`F` is quadratic in the free points:
        :math:`F = \|\Omega^{1/2} D E_s L x\|^2 + \tfrac\lambda2\|W^{1/2}(E_d L x - d)\|^2`,
        with ``L`` the (linear) C¹ layout, ``E`` the Bernstein evaluation at the rule's and
        the data's times, ``D`` the stencils' second differences and ``Ω`` their weights;
        its Hessian is :math:`H = 2 (DE_sL)^\top\Omega DE_sL + \lambda (E_dL)^\top W E_dL`.
        A sparse banded matrix, or for degree 2 fitting (where the C¹ chain makes it dense) a
        ``LinearOperator``; see :class:`~casteljau.preconditioner.FlatPreconditioner`.
        """
        return self._flat.hessian

    def preconditioner(self, x: ArrayLike, gradient: ArrayLike) -> Array:
        r"""The inverse flat Hessian applied to a gradient, across tangent spaces.

        :math:`(Pg)_j = \sum_k (H^{-1})_{jk}\, T_{k\to j}\, g_k` with :math:`H` the
        :attr:`flat_hessian` and :math:`T` the manifold's
        :meth:`~casteljau.manifolds.Manifold.vector_transport` (by default the projection
        onto :math:`T_{x_j}\mathcal M`), in :math:`O(n)` time
        (:meth:`~casteljau.preconditioner.FlatPreconditioner.apply`): exact on ℝⁿ, where
        :math:`P = \operatorname{Hess}F^{-1}` and one preconditioned step solves the problem.
        Solvers use it as the initial inverse Hessian (L-BFGS) or as the preconditioner of
        conjugate gradients.
        """
        return self._flat.apply(self.base, np.asarray(x, dtype=float), gradient)

    # -- the map between free points and curves ---------------------------------

    @property
    def junction_data(self) -> Array | None:
        """The fixed junction points (the data) for interpolation, else ``None``."""
        return self.data if self.interpolation else None

    def control_points(self, x: ArrayLike) -> Array:
        """All control points ``(n_segments, degree + 1, *point_shape)`` of free points ``x``."""
        return self.layout.control_points(self.base, np.asarray(x, dtype=float), self.junction_data)

    def curve(self, x: ArrayLike) -> BezierCurve:
        """The C¹ composite Bézier curve of the free points ``x``.

        Parameters
        ----------
        x : array_like, shape ``(n_free, *point_shape)``
            Free control points, a point of :attr:`manifold`.

        Returns
        -------
        BezierCurve
            The curve, on the problem's knots (with its ``origin``).
        """
        return BezierCurve(self.base, self.control_points(x), self.layout.knots, origin=self.origin)

    def from_curve(self, curve: BezierCurve, atol: float = 1e-8) -> Array:
        """The free points of a C¹ curve with this problem's knots and degree.

        Raises ``ValueError`` when the curve has other knots or degree, is not C¹
        at a junction (in the sense of :class:`C1Layout`), or -- for interpolation --
        does not pass through the data.
        """
        if curve.degree != self.degree or curve.knots.shape != self.knots.shape:
            raise ValueError(
                f"init curve has degree {curve.degree} and {curve.n_segments} segments; "
                f"the problem needs degree {self.degree} and {len(self.knots) - 1} segments"
            )
        # compare absolute times, as origin difference + relative knots (exact for equal
        # origins), to 1e-12 of the span plus the rounding of the origins themselves
        gap = np.max(np.abs((curve.origin - self.origin) + curve.knots - self.layout.knots))
        scale = max(abs(curve.origin), abs(self.origin), float(np.max(np.abs(self.knots))))
        if gap > 1e-12 * float(np.ptp(self.layout.knots)) + 4 * np.spacing(scale):
            raise ValueError(
                f"init curve's knots (times {np.array2string(curve.times, precision=6)}) "
                f"differ from the problem's knots {np.array2string(self.knots, precision=6)}"
            )
        x = self.layout.free_points(curve.control_points)
        if self.interpolation:
            gap = float(np.max(self.base.dist(curve.junctions(), self.data)))
            if gap > atol:
                raise ValueError(
                    f"init curve does not interpolate the data (distance up to {gap:.3g})"
                )
        rebuilt = self.control_points(x)
        mismatch = self.base.dist(rebuilt[:, 1], curve.control_points[:, 1])
        if np.max(mismatch) > 1e-6:
            i = int(np.argmax(mismatch))
            raise ValueError(
                f"init curve is not C¹ at junction {i} (b⁺ off by {mismatch[i]:.3g} from "
                "g(1 + h_i/h_(i-1); b⁻, p))"
            )
        return x

    def initial_point(self, tangent: bool = True) -> Array:
        r"""Where a fit starts by default, as free points.

        Fitting, with every datum well inside the injectivity domain of the middle one
        :math:`q`: the optimum of the flat model in :math:`T_q\mathcal M`, mapped back
        (:meth:`_tangent_start`; on ℝⁿ the solution itself).  Otherwise, and for
        interpolation, or with ``tangent=False``: a C¹ curve through (near) the data
        (:func:`initial.start_curve`), which depends on no λ.
        """
        start = self._tangent_start() if tangent else None
        if start is not None:
            return start
        t, data = self._t, self.data
        if np.any(np.diff(t) == 0):  # data between the knots at repeated times
            t, data, _, _ = merge_repeated(self.base, t, data, self.weights)
        control = start_curve(self.base, t, data, self.layout.knots, self.degree)
        return self.layout.free_points(control)

    def _tangent_start(self) -> Array | None:
        r"""The flat model's optimum in the tangent space at the middle datum :math:`q`.

        With :math:`v_i = \log_q d_i`, the free points :math:`z` minimising
        :math:`A + \frac\lambda2\sum_i w_i\|E_i L z - v_i\|^2` in the flat model solve
        :math:`H z = \lambda L^\top E^\top W v` with the problem's own factored flat Hessian
        ``H``; the start is :math:`\exp_q z`.  Its error is of the order of the curvature
        times the data's spread squared: one Newton step less than from a curve through
        the data, at the cost of one banded solve.  ``None`` for interpolation, a singular
        ``H`` (λ = 0), or data closer to the cut locus of :math:`q` than half its margin at
        :math:`q` itself (:meth:`~casteljau.manifolds.Manifold.cut_locus_margin`: beyond a
        quarter circle on the unit sphere, a rotation by π/2 on SO(n), principal angles of
        π/4 on the Grassmannian; never on ℝⁿ or a Hadamard manifold).
        """
        if self.interpolation or not self.flat_model.definite(self.lam):
            return None
        M, data = self.base, self.data
        q = np.broadcast_to(data[len(data) // 2], data.shape)
        with np.errstate(all="ignore"):
            try:
                v = M.log(q, data)
            except ValueError:
                return None
            reach = 0.5 * float(np.max(M.cut_locus_margin(q[:1], q[:1])))
            if not (np.all(np.isfinite(v)) and np.all(M.cut_locus_margin(q, data) >= reach)):
                return None
        n_acc, K = self.n_acceleration, self.degree
        segment, u = self._segment[n_acc:], self._u[n_acc:]
        flat_v = v.reshape(len(v), -1)
        weighted = (self.lam * self.weights)[:, None, None] * bernstein(K, u)[:, :, None]
        at_control = np.zeros((self.layout.n_segments, K + 1, flat_v.shape[1]))
        np.add.at(at_control, segment, weighted * flat_v[:, None, :])
        flat = Euclidean(shape=(flat_v.shape[1],))
        rhs = self.layout.adjoint(flat, at_control, at_control)  # Lᵀ, the flat C¹ map's
        z = self._flat.solve(rhs).reshape(len(rhs), *M.point_shape)
        q = np.broadcast_to(q[0], z.shape)
        with np.errstate(all="ignore"):
            x = M.exp(q, M.to_tangent(q, z))
        return x if np.all(np.isfinite(x)) else None

    # -- objective ------------------------------------------------------------------

    def _forward(self, x: Array, gradient: bool = False):
        # Far out on a non-compact manifold (a line search's trial point) cosh/exp can
        # overflow: silence the warnings here and turn any breakdown into one ValueError.
        with np.errstate(over="ignore", invalid="ignore"):
            return self._forward_unchecked(x, gradient)

    @cached_property
    def _near(self) -> tuple[Array | None, Array]:
        """``(c, data - c)``: the offset of :meth:`~casteljau.manifolds.Manifold.centring_offset`
        (``None`` where the manifold has none) and the data moved by it.  The objective is
        evaluated at ``x - c`` against them: the same cost and gradient, with the rounding
        of points next to the origin (far out, a datum's ε·|x| reaches the acceleration
        multiplied by its stencils' weights)."""
        offset = self.base.centring_offset(self.data)
        return (None, self.data) if offset is None else (offset, self.data - offset)

    def _forward_unchecked(self, x: Array, gradient: bool = False):
        self._last_parts = None
        offset, data = self._near
        near = x if offset is None else x - offset
        junctions = data if self.interpolation else None
        control = self.layout.control_points(self.base, near, junctions)
        self._check_off_cut_locus(control[:, :-1], control[:, 1:], "consecutive control points")
        points, backward = self._evaluate(control)
        n_acc = self.n_acceleration
        acc, acc_gradient = self.rule.value_and_gradient(self.base, points[:n_acc], gradient)
        if self.interpolation:
            data_log, data_term = None, 0.0
        else:
            at_data = points[n_acc:]
            data_log = self.base.log(at_data, data)
            sq = self.base.inner(at_data, data_log, data_log)
            data_term = 0.5 * self.lam * float(np.sum(self.weights * sq))
        if not (np.isfinite(acc) and np.isfinite(data_term) and acc >= 0 and data_term >= 0):
            # sums of squares: anything else is floating-point breakdown (overflow far out
            # on a non-compact manifold), never a value to optimise
            raise ValueError(
                f"numerical breakdown evaluating the objective (A = {acc:.3g}, data term = "
                f"{data_term:.3g}): control points too far apart for floating point"
            )
        # the parts of the last point evaluated: ``parts`` of a solver's result is free
        self._last_parts = (np.array(x), acc, data_term)
        return control, backward, points, acc_gradient, data_log, acc, data_term

    def _check_off_cut_locus(self, a, b, what: str) -> None:
        # At the cut locus the logarithms jump and the cost is not smooth; a solver that
        # reaches it stalls with a large gradient.  Points within CUT_LOCUS_MARGIN of it
        # count as outside the domain (a line search backtracks from them).
        margin = float(np.min(self.base.cut_locus_margin(a, b), initial=np.inf))
        if margin < CUT_LOCUS_MARGIN:
            raise ValueError(
                f"{what} are within {max(margin, 0.0):.3g} of each other's cut locus, where "
                "the cost is not smooth"
            )

    # Public entry points check x (shape, on the manifold); the solvers, whose points
    # are on the manifold by construction, call the unchecked ones (``_..._unchecked``).

    def _check_x(self, x: ArrayLike) -> Array:
        return check_free_points(self.manifold, x, "x")

    def parts(self, x: ArrayLike) -> tuple[float, float]:
        """``(A, data_term)`` at the free points ``x``.

        Parameters
        ----------
        x : array_like, shape ``(n_free, *point_shape)``
            Free control points, a point of :attr:`manifold`.

        Returns
        -------
        acceleration : float
            The discrete acceleration :math:`A`.
        data_term : float
            :math:`\\tfrac\\lambda2\\sum_i w_i d(B(t_i), d_i)^2` (0 for interpolation).

        Raises
        ------
        ValueError
            For ``x`` of the wrong shape or off the manifold.
        """
        return self._parts_unchecked(self._check_x(x))

    def _parts_unchecked(self, x: ArrayLike) -> tuple[float, float]:
        x = np.asarray(x, dtype=float)
        last = self._last_parts
        if last is not None and np.array_equal(last[0], x):  # a solver's final point
            return last[1], last[2]
        out = self._forward(x)
        return out[5], out[6]

    def cost_noise(self, cost: float) -> float:
        r"""Absolute rounding noise of a computed cost value ``cost`` (for the solvers).

        Every squared distance :math:`d^2` in :math:`F` comes from points stored to a
        precision :math:`\delta \approx 4\varepsilon s` in the manifold's distance, ``s``
        the data's :meth:`~casteljau.manifolds.Manifold.rounding_scale` (the largest
        coordinate on most manifolds, the largest condition number on SPD), so it carries
        an error of about :math:`2d\delta` of random sign, plus :math:`\delta^2`.  Summed
        over the acceleration's stencils (weights :math:`\omega_j`) and the data terms
        (weight :math:`\lambda w_i/2`), errors of random sign add in quadrature; with both
        parts bounded by ``cost``:

        .. math:: 2\delta\sqrt{F\max_j\omega_j} + \delta^2\textstyle\sum_j\omega_j
                  + \delta\sqrt{2\lambda F\max_i w_i}
                  + \tfrac\lambda2\delta^2\textstyle\sum w_i .

        It scales like the cost under a change of the unit of time (with λ scaled to
        match), and it is what tells a cost that is zero up to rounding (identical data)
        from one that can still decrease.
        """
        f = max(float(cost), 0.0)
        delta = self._rounding_delta()
        omega = self.rule.weight
        noise = 2.0 * delta * np.sqrt(f * float(np.max(omega))) + delta**2 * float(np.sum(omega))
        if not self.interpolation and self.lam > 0:
            noise += delta * np.sqrt(2.0 * self.lam * f * float(np.max(self.weights)))
            noise += 0.5 * self.lam * float(np.sum(self.weights)) * delta**2
        return float(noise)

    def _rounding_delta(self) -> float:
        r"""The rounding :math:`\delta = 4\varepsilon s` of a point (:meth:`cost_noise`),
        ``s`` the data's :meth:`~casteljau.manifolds.Manifold.rounding_scale`: relative to
        the data on ℝⁿ (data scaled by 1e-15 have floors scaled by 1e-15, and the fit is
        the scaled fit), in the manifold's own distance elsewhere."""
        return 4.0 * np.finfo(float).eps * self._point_scale

    def decrement_floor(self) -> float:
        r"""Rounding floor of the Newton decrement :math:`\tfrac12\langle g, Pg\rangle`.

        A rounding error :math:`\delta = 4\varepsilon s` (as in :meth:`cost_noise`:
        a few units of rounding of the points' coordinates, which every geodesic of the
        De Casteljau tree adds to) in one second difference or one data residual moves the
        gradient by :math:`2\omega_j\delta` times its row, and the decrement by at most
        about :math:`\omega_j\delta^2` (the flat Hessian holds that row with weight
        :math:`2\omega_j`): summed, :math:`\delta^2(\sum_j\omega_j +
        \tfrac\lambda2\sum_i w_i)`.  Below it the gradient is rounding noise.  Short
        segments have large weights, and so a higher floor.
        """
        delta = self._rounding_delta()
        floor = float(np.sum(self.rule.weight))
        if not self.interpolation:
            floor += 0.5 * self.lam * float(np.sum(self.weights))
        return delta**2 * floor

    def cost(self, x: ArrayLike) -> float:
        """The objective :math:`F = A + \\tfrac\\lambda2\\sum_i w_i d(B(t_i), d_i)^2`.

        Parameters
        ----------
        x : array_like, shape ``(n_free, *point_shape)``
            Free control points, a point of :attr:`manifold`.

        Returns
        -------
        float
            :math:`F` at ``x``.

        Raises
        ------
        ValueError
            For ``x`` of the wrong shape or off the manifold.
        """
        return self._cost_unchecked(self._check_x(x))

    def _cost_unchecked(self, x: ArrayLike) -> float:
        acc, data_term = self._parts_unchecked(x)
        return acc + data_term

    def cost_and_gradient(self, x: ArrayLike) -> tuple[float, Array]:
        """Cost and Riemannian gradient (one tangent vector per free point), in one pass.

        Parameters
        ----------
        x : array_like, shape ``(n_free, *point_shape)``
            Free control points, a point of :attr:`manifold`.

        Returns
        -------
        cost : float
            :meth:`cost` at ``x``.
        gradient : ndarray
            :meth:`gradient` at ``x``.

        Raises
        ------
        ValueError
            For ``x`` of the wrong shape or off the manifold, or a gradient that is not
            finite.
        """
        return self._cost_and_gradient_unchecked(self._check_x(x))

    def _cost_and_gradient_unchecked(self, x: ArrayLike) -> tuple[float, Array]:
        x = np.asarray(x, dtype=float)
        control, backward, points, acc_gradient, data_log, acc, data_term = self._forward(
            x, gradient=True
        )
        with np.errstate(over="ignore", invalid="ignore"):  # checked below, as in _forward
            data_weights = None if data_log is None else self.lam * self.weights
            cotangent = self._cotangent(points.shape, acc_gradient, data_log, data_weights)
            grad = self._pull_back(x, control, backward, cotangent)
        if not np.all(np.isfinite(grad)):
            raise ValueError("numerical breakdown evaluating the gradient (not finite)")
        return acc + data_term, grad

    def gradient_parts(self, x: ArrayLike, weights: ArrayLike | None = None) -> tuple[Array, Array]:
        r"""The Riemannian gradients of :math:`A` and of :math:`D = \tfrac12\sum_i w_i
        d(B(t_i), d_i)^2` (the data term without λ) at ``x``, each shaped like ``x``.

        ``weights`` replaces :attr:`weights` in :math:`D` (e.g. zero for held-out points);
        the gradient of :math:`F` at any λ is ``grad_A + λ grad_D``.
        """
        if self.interpolation:
            raise ValueError("gradient_parts needs a finite lam (no data term otherwise)")
        x = self._check_x(x)
        weights = self.weights if weights is None else np.asarray(weights, dtype=float)
        control, backward, points, acc_gradient, data_log, _, _ = self._forward(x, gradient=True)
        of_acceleration = self._cotangent(points.shape, acc_gradient, None, None)
        of_data = self._cotangent(points.shape, None, data_log, weights)
        return (
            self._pull_back(x, control, backward, of_acceleration),
            self._pull_back(x, control, backward, of_data),
        )

    def _cotangent(self, shape, acc_gradient, data_log, data_weights) -> Array:
        r"""The cotangent at every evaluated point: the acceleration's gradient (if given) at
        its points, then :math:`\nabla \tfrac12 w d(B, d)^2 = -w\log_B d` at the data (if
        ``data_weights`` are given)."""
        cotangent = np.zeros(shape)
        n_acc = self.n_acceleration
        if acc_gradient is not None:
            cotangent[:n_acc] = acc_gradient
        if data_weights is not None:
            cotangent[n_acc:] = -self.base.expand(data_weights) * data_log
        return cotangent

    def _pull_back(self, x, control, backward, cotangent) -> Array:
        """The Riemannian gradient at the free points ``x`` of a cotangent at the evaluated
        points: through the De Casteljau trees, then the C¹ map."""
        grad = self.layout.adjoint(self.base, control, backward(cotangent))
        # Sums of many large cotangents leave rounding normal to the manifold (in the
        # ambient coordinates); the Riemannian gradient is the tangent part.
        return self.manifold.to_tangent(x, grad)

    def residuals(self, x: ArrayLike) -> Array:
        """Distances :math:`d(B(t_i), d_i)` of every input point (:attr:`input_data`) to the
        curve of the free points ``x``: points merged at a repeated time each keep their own.

        Parameters
        ----------
        x : array_like, shape ``(n_free, *point_shape)``
            Free control points, a point of :attr:`manifold`.

        Returns
        -------
        ndarray, shape ``(len(input_data),)``
            The distances.
        """
        if self.interpolation:
            return np.zeros(len(self.input_data))
        return self._residuals_unchecked(self._check_x(x))

    def _residuals_unchecked(self, x: Array, step: Array | None = None) -> Array:
        """:meth:`residuals` of ``x``, or with ``step`` of ``exp_x(step)``; with
        the data on free points (:attr:`_data_rows`) only those rows are mapped."""
        if self.interpolation:
            return np.zeros(len(self.input_data))
        rows = self._data_rows
        if step is not None and rows is not None:
            at = self.base.exp(x[rows], step[rows])
        else:
            x = x if step is None else self.manifold.exp(x, step)
            at = self._evaluate(self.control_points(x), data_only=True)[0]
        return self.base.dist(at[self.input_index], self.input_data)

    def gradient(self, x: ArrayLike) -> Array:
        """Riemannian gradient of :meth:`cost`, shaped like ``x``.

        Parameters
        ----------
        x : array_like, shape ``(n_free, *point_shape)``
            Free control points, a point of :attr:`manifold`.

        Returns
        -------
        ndarray
            One tangent vector per free point, in the manifold's representation.

        Raises
        ------
        ValueError
            For ``x`` of the wrong shape or off the manifold, or a gradient that is not
            finite.
        """
        return self._cost_and_gradient_unchecked(self._check_x(x))[1]

    def _gradient_unchecked(self, x: ArrayLike) -> Array:
        return self._cost_and_gradient_unchecked(x)[1]

    def __repr__(self) -> str:
        return (
            f"FittingProblem({self.base!r}, m={len(self.t)}, lam={self.lam}, degree={self.degree}, "
            f"segments={self.layout.n_segments}, "
            + (f"samples={self.samples})" if self.samples else f"panels={self.panels})")
        )


#: Largest ratio λ·max(w) / max(ω) (data weight over the acceleration's largest weight)
#: a finite λ may have: beyond 1/ε the data term outweighs the acceleration by more than
#: floating point resolves, the acceleration is rounding noise in the cost and gradient,
#: and the fit is interpolation up to rounding.
LAM_RATIO_LIMIT = 1.0 / float(np.finfo(float).eps)


def _check_lam_representable(lam: float, weights: Array, omega: Array) -> None:
    """``ValueError`` naming ``lam`` when λ is beyond :data:`LAM_RATIO_LIMIT`."""
    scale = float(np.max(omega))
    with np.errstate(over="ignore"):
        ratio = lam * float(np.max(weights)) / scale
    if ratio > LAM_RATIO_LIMIT:
        bound = LAM_RATIO_LIMIT * scale / float(np.max(weights))
        raise ValueError(
            f"lam = {lam:g} is too large to represent: the data term would outweigh the "
            f"acceleration by {ratio:.2g}, beyond 1/ε ≈ {LAM_RATIO_LIMIT:.2g}, where the "
            "acceleration is lost to rounding and the fit is interpolation up to rounding; "
            f"use lam at most {bound:.3g} (with these units of time; λ scales as time⁻³), "
            "or lam=numpy.inf (casteljau.interpolate) to interpolate"
        )


#: Distance (radians) to the cut locus below which the objective is not evaluated.
CUT_LOCUS_MARGIN = 1e-3


def _knots(
    t: Array, knots: ArrayLike | None, segments: int | None, interpolation: bool = False
) -> tuple[float, Array]:
    """``(origin, knots - origin)`` from explicit ``knots``, ``segments`` or the default rule.

    The origin is the first knot (``t[0]`` unless ``knots`` are given); the knots are
    returned relative to it, equally spaced ones computed in relative time.  The default
    (:func:`~casteljau.knots.default_knots`) needs distinct times ``t``; for interpolation
    it is the data times themselves.
    """
    if knots is not None and segments is not None:
        raise ValueError("give either knots or segments, not both")
    if knots is not None:
        knots = check_times(knots, "knots")
        return float(knots[0]), knots - knots[0]
    origin = float(t[0])
    if segments is None:
        shifted = t - origin
        return origin, (shifted if interpolation else default_knots(shifted))
    segments = check_count("segments", segments, 1)
    return origin, np.linspace(0.0, t[-1] - origin, segments + 1)


__all__ = ["CUT_LOCUS_MARGIN", "FittingProblem", "acceleration", "acceleration_rule"]
