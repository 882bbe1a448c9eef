r"""Blended cubic splines (Gousenbourger, Massart & Absil), the paper's second comparison method.

Gousenbourger, Massart & Absil, "Data fitting on manifolds with composite Bézier-like
curves and blended cubic splines", J. Math. Imaging Vision (2019),
doi:10.1007/s10851-018-0865-2 (preprint 2018, cited as [GMA18] in the paper; a short
companion is "Blended smoothing splines on Riemannian manifolds", arXiv:1812.04420), and
the authors' Matlab code (Manint: ``blended_spline.m``, ``cp_approx.m``, ``cp_interp.m``).
The paper compares with it in section 5.3 (Fig. 11, SO(3)).

The method, with data :math:`d_0, \dots, d_n` at times :math:`t_0 < \dots < t_n` and one
segment :math:`[t_i, t_{i+1}]` between consecutive data times:

1. **One Euclidean problem per data point.**  In every tangent space
   :math:`T_{d_k}\mathcal M` the data are seen through the logarithm,
   :math:`v^{(k)}_j = \log_{d_k} d_j` (all ``j``), and the Euclidean optimum of the fitting
   model is computed there: the C¹ composite Bézier curve
   :math:`\tilde{\mathbf B}^{(k)}` of degree ``K`` (cubic in GMA) with control points
   :math:`\tilde b^{(k),i}_0, \dots, \tilde b^{(k),i}_K` on segment ``i``, minimising

   .. math:: A(\tilde{\mathbf b}) + \frac\lambda2 \sum_j w_j
       \|\tilde{\mathbf B}(t_j) - v^{(k)}_j\|^2

   (for λ = ∞ subject to :math:`\tilde{\mathbf B}(t_j) = v^{(k)}_j`).  It is a linear
   least-squares problem -- a linear system -- whose solution is linear in the data,
   :math:`\tilde b^{(k),i}_l = \sum_j W^i_{lj}\, v^{(k)}_j`, with the *same* weights
   :math:`W` (they depend on the times, λ, ``K``, ``N`` and the weights only) in every
   tangent space.  :math:`W` is computed once, by :func:`casteljau.fit` on
   ``Euclidean(m)`` with the unit vectors as data, and applied to the logs in every
   tangent space.  Only the curves of the two segments next to :math:`d_k` are kept
   (GMA's "LR" variant, which gives the same curve).

2. **Blending.**  On segment ``i``, with :math:`u = (t - t_i)/h_i`,

   .. math::

       \mathbf B(t) = g\Big(w(u);\;
           \exp_{d_i}\tilde{\mathbf B}^{(i)}_i(u),\;
           \exp_{d_{i+1}}\tilde{\mathbf B}^{(i+1)}_i(u)\Big),
       \qquad w(u) = 3u^2 - 2u^3,

   :math:`g(s; x, y) = \exp_x(s \log_x y)` the geodesic, i.e. the two-point weighted
   Riemannian mean with weights :math:`(1 - w, w)`, and :math:`\tilde{\mathbf B}^{(k)}_i`
   the Euclidean Bézier curve of segment ``i`` in :math:`T_{d_k}\mathcal M` (Bernstein
   form).  Since :math:`w(0) = w'(0) = w'(1) = 0` and :math:`w(1) = 1`, near
   :math:`t_i` the curve agrees to first order, from both sides, with the single curve
   :math:`\exp_{d_i}\tilde{\mathbf B}^{(i)}`, which is C¹: so :math:`\mathbf B` is
   **C¹**, it passes through :math:`\exp_{d_i}\tilde{\mathbf B}^{(i)}(t_i)` at every
   knot, **through the data for λ = ∞** (there :math:`\tilde{\mathbf B}^{(i)}(t_i) = 0`),
   and on :math:`\mathbb R^n`, where every tangent-space curve is the same curve
   translated, it **is the Euclidean optimum** -- the natural cubic smoothing spline
   (interpolating spline for λ = ∞) of :func:`casteljau.fit` on ``Euclidean(n)``.

3. **Control points** (the "Bézier-like" representation the paper's Fig. 11 shows and
   evaluates).  Every control point is mapped back from the tangent space of the data
   point it belongs to: :math:`p_0, b_0^+` from :math:`T_{d_0}`; :math:`b_i^-, p_i, b_i^+`
   from :math:`T_{d_i}`; :math:`b_n^-, p_n` from :math:`T_{d_n}` -- for degree ``K``,
   control point ``l`` of segment ``i`` from :math:`T_{d_i}` if ``l < K/2``, from
   :math:`T_{d_{i+1}}` if ``l > K/2`` and, for even ``K``, the geodesic midpoint of both
   maps if ``l = K/2`` (our extension; GMA is cubic).  These are
   :attr:`BlendedSpline.gma_control_points`.  The composite Bézier curve of this package
   (De Casteljau with geodesics) is then built from them as the paper's optimisation
   sees a start: the free points of eq. (21) (``p_i`` and ``b_i^-``, …) are kept and
   :math:`b_i^+ = g(1 + h_i/h_{i-1}; b_i^-, p_i)` is rebuilt by the C¹ condition
   (:class:`~casteljau.curve.C1Layout`), so that it is exactly C¹ on the manifold.  For
   λ = ∞ and on ℝⁿ the rebuilt :math:`b_i^+` *is* GMA's, :math:`\exp_{d_i}\tilde b_i^+`
   (the three points lie on one geodesic through :math:`d_i`); for finite λ it differs
   from it at second order (:math:`\tilde p_i \ne 0`).  For ``K = 2`` the C¹ chain
   rebuilds every :math:`b^i_1`, ``i ≥ 1``, which is cruder.

   The blended curve itself is **not** a Bézier curve on a curved manifold: the Bézier
   curve of the control points is a different curve (equal on ℝⁿ).  The paper's value
   :math:`\tilde A(\mathbf b) = 0.6464` of Fig. 11 is, as we read section 5.3, the
   objective (22) of the *Bézier curve* of the blended control points on
   :math:`\mathrm{SO}(3)^6` (the start of its descent).  :func:`blended_fit` returns that
   Bézier curve; :func:`blended_spline` returns the blended curve itself
   (:class:`BlendedSpline`, callable, with :meth:`BlendedSpline.cost` its own
   objective from ``N`` samples) and that Bézier curve as :attr:`BlendedSpline.bezier`.

Conventions and what differs from GMA's own code (Manint, ``blended_spline.m`` /
``cp_approx.m``):

* λ: the tangent-space problems use this package's objective,
  :math:`F = A + \frac\lambda2\sum_i w_i d(\cdot)^2` with :math:`A \approx \frac14\int
  \|\ddot{\mathbf B}\|^2` (design notes, section 2).  GMA minimise
  :math:`\int\|\ddot{\mathbf B}\|^2 + \lambda_{\mathrm{GMA}}\sum_i\|\cdot\|^2`, so
  :math:`\lambda_{\mathrm{GMA}} = 2\lambda`.
* The acceleration in the tangent spaces is this package's discrete one with ``N``
  samples (so that on ℝⁿ the result *is* :func:`casteljau.fit`'s optimum), not GMA's
  exact integral; the two optima differ at :math:`O(\Delta s^2)`.
* Arbitrary increasing times (GMA: :math:`t_i = i`), per-point weights, and any degree
  ``K ≥ 2`` (GMA: cubic) are allowed; the knots are always the data times.

Cost: every data point is mapped to every tangent space, :math:`O(m^2)` logarithms
(as in GMA); evaluating the curve takes two exponentials and one geodesic per time.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .baselines import euclidean_fit
from .bernstein import bernstein
from .curve import BezierCurve, C1Layout, TimedCurve, locate
from .manifolds.base import Array, Manifold
from .validation import (
    check_count,
    check_data,
    check_degree,
    check_lam,
    check_manifold,
    check_times,
    check_weights,
    frozen,
)

__all__ = ["BlendedSpline", "blended_fit", "blended_spline", "blended_start", "blending_weight"]


def blending_weight(u: ArrayLike) -> Array:
    r"""GMA's blending weight :math:`w(u) = 3u^2 - 2u^3`, clipped to ``[0, 1]`` outside ``[0, 1]``.

    :math:`w(0) = 0`, :math:`w(1) = 1`, :math:`w'(0) = w'(1) = 0`: the blend is, to first
    order, the left tangent-space curve at :math:`t_i` and the right one at
    :math:`t_{i+1}`.  Outside the segment (extrapolation of the end segments) the weight
    stays 0 or 1, which continues the end tangent-space curve C¹.
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


class BlendedSpline(TimedCurve):
    r"""A blended spline :math:`\mathbf B: [t_0, t_n] \to \mathcal M` (GMA; module docstring).

    Made by :func:`blended_spline`; callable like a :class:`~casteljau.curve.BezierCurve`:
    ``spline(t)`` returns points of shape ``(len(t), *point_shape)`` (one point for a
    scalar ``t``), times absolute (``origin + knots`` at the knots).

    Attributes
    ----------
    manifold : Manifold
    data : ndarray, shape ``(n + 1, *point_shape)``
        The data points :math:`d_i`, the base points of the tangent spaces.
    knots : ndarray, shape ``(n + 1,)``
        The data times relative to ``origin`` (``knots[0] = 0``).
    origin : float
        The first data time.
    left, right : ndarray, shape ``(n, K + 1, *point_shape)``
        Control points of segment ``i`` of the Euclidean optima in
        :math:`T_{d_i}\mathcal M` (``left[i]``) and :math:`T_{d_{i+1}}\mathcal M`
        (``right[i]``), as tangent vectors there.
    gma_control_points : ndarray, shape ``(n, K + 1, *point_shape)``
        The control points mapped to the manifold as in GMA (step 3 of the module
        docstring), before the C¹ rebuild.
    bezier : BezierCurve
        The C¹ composite Bézier curve of those control points (:func:`blended_fit`).
    lam, weights, samples :
        The λ, data weights and ``N`` of the tangent-space problems (the defaults of
        :meth:`cost`).
    """

    def __init__(
        self,
        manifold: Manifold,
        data: Array,
        knots: Array,
        origin: float,
        left: Array,
        right: Array,
        lam: float,
        weights: Array,
        samples: int | None,
    ):
        self.manifold = manifold
        self.data = frozen(data)
        self.knots = frozen(knots)
        self.origin = float(origin)
        self.left = frozen(left)
        self.right = frozen(right)
        self.lam = float(lam)
        self.weights = frozen(weights)
        self.samples = None if samples is None else int(samples)
        self.gma_control_points = frozen(self._gma_control_points())
        layout = C1Layout(self.knots, self.degree, interpolation=False)
        control = layout.control_points(
            manifold, layout.free_points(np.array(self.gma_control_points)), None
        )
        self.bezier = BezierCurve(manifold, control, self.knots, origin=self.origin)

    _extrapolates = "continue the end tangent-space curves"

    # -- shape ----------------------------------------------------------------------

    @property
    def degree(self) -> int:
        """Degree ``K`` of the tangent-space Bézier segments."""
        return self.left.shape[1] - 1

    @property
    def n_segments(self) -> int:
        """Number of segments (data points minus one)."""
        return self.left.shape[0]

    def __repr__(self) -> str:
        return (
            f"BlendedSpline({self.manifold!r}, degree={self.degree}, "
            f"n_segments={self.n_segments}, domain={self.domain})"
        )

    # -- the control points of GMA --------------------------------------------------

    def _gma_control_points(self) -> Array:
        M, K, d = self.manifold, self.degree, self.data
        nd = M.ndim
        base_left = d[:-1].reshape(len(d) - 1, 1, *M.point_shape)
        base_right = d[1:].reshape(len(d) - 1, 1, *M.point_shape)
        on_left = M.exp(base_left, self.left)
        on_right = M.exp(base_right, self.right)
        j = np.arange(K + 1).reshape((1, K + 1) + (1,) * nd)
        control = np.where(2 * j < K, on_left, on_right)
        if K % 2 == 0:  # the middle point belongs to neither end: geodesic midpoint
            half = K // 2
            control[:, half] = M.geodesic(on_left[:, half], on_right[:, half], 0.5)
        if np.isinf(self.lam):  # the junctions are the data (log_{d_i} d_i = 0)
            control[:, 0], control[:, K] = d[:-1], d[1:]
        control[1:, 0] = control[:-1, K]  # shared junction (the same vector in T_{d_i})
        return control

    # -- evaluation -------------------------------------------------------------------

    def tangent_curves(self, t: ArrayLike, extrapolate: bool = False) -> tuple[Array, Array]:
        r"""The two curves blended at times ``t``: :math:`\exp_{d_i}\tilde{\mathbf B}^{(i)}_i`
        and :math:`\exp_{d_{i+1}}\tilde{\mathbf B}^{(i+1)}_i` of the segment ``i`` of each time.
        """
        relative, scalar = self._local_times(t, extrapolate)
        left, right, _ = self._parts_at(relative)
        return (left[0], right[0]) if scalar else (left, right)

    def _parts_at(self, relative: Array) -> tuple[Array, Array, Array]:
        M = self.manifold
        segment, u = locate(self.knots, relative)
        basis = bernstein(self.degree, u)  # (S, K + 1)
        v_left = np.einsum("sj,sj...->s...", basis, self.left[segment])
        v_right = np.einsum("sj,sj...->s...", basis, self.right[segment])
        x_left = M.exp(self.data[segment], v_left)
        x_right = M.exp(self.data[segment + 1], v_right)
        return x_left, x_right, blending_weight(u)

    def _evaluate(self, relative: Array) -> Array:
        """Points at times relative to ``origin``, shape ``(S,)``, unchecked."""
        x_left, x_right, w = self._parts_at(np.asarray(relative, dtype=float))
        return self.manifold.geodesic(x_left, x_right, w)

    # -- its objective ----------------------------------------------------------------

    def parts(self, lam: float | None = None, samples: int | None = None) -> tuple[float, float]:
        r"""``(A, data term)`` of the blended curve itself (not of :attr:`bezier`).

        :math:`A` is the discrete acceleration of :func:`casteljau.objective.acceleration`
        (at ``samples`` equispaced times, default :attr:`samples`; ``None``: per segment),
        the data term
        :math:`\frac\lambda2\sum_i w_i d(\mathbf B(t_i), d_i)^2` (default λ :attr:`lam`;
        0 for λ = ∞, where the curve interpolates).
        """
        from .objective import acceleration

        lam = self.lam if lam is None else check_lam(lam)
        samples = self.samples if samples is None else check_count("samples", samples, 3)
        acc = acceleration(self, samples)
        if np.isinf(lam):
            return acc, 0.0
        residual = self.manifold.dist(self._evaluate(self.knots), self.data)
        return acc, 0.5 * lam * float(np.sum(self.weights * residual**2))

    def cost(self, lam: float | None = None, samples: int | None = None) -> float:
        r""":math:`F = A + \frac\lambda2\sum_i w_i d(\mathbf B(t_i), d_i)^2` of the blended curve.

        The objective of :class:`~casteljau.objective.FittingProblem` evaluated on the
        blended curve itself (:meth:`parts`); for :attr:`bezier` use the problem's ``cost``.
        """
        acc, data_term = self.parts(lam, samples)
        return acc + data_term


def blended_spline(
    manifold: Manifold,
    data: ArrayLike,
    t: ArrayLike | None = None,
    lam: float = 10.0,
    degree: int = 3,
    samples: int | None = None,
    *,
    knots: ArrayLike | None = None,
    weights: ArrayLike | None = None,
) -> BlendedSpline:
    r"""The blended spline of Gousenbourger, Massart & Absil (module docstring), itself.

    Parameters
    ----------
    manifold : Manifold
        Where the data live.
    data : array_like, shape ``(m, *point_shape)``
        Data points, at least 2.  Every :math:`\log_{d_k} d_j` must exist: a pair of data
        points in each other's cut locus (antipodal points on the sphere, rotations by π
        relative to each other) raises ``ValueError``.
    t : array_like, shape ``(m,)``, optional
        Strictly increasing (numeric) times; default ``0, …, m-1``.
    lam : float
        Data weight λ > 0 of this package's objective (:math:`\lambda_{GMA} = 2\lambda`);
        ``numpy.inf`` interpolates.
    degree : int
        Degree ``K ≥ 2`` of the tangent-space Bézier segments; 3 (cubic) is GMA's.
    samples : int, optional
        ``N`` of the discrete acceleration of the tangent-space problems (and of
        :meth:`BlendedSpline.cost`); default as :func:`casteljau.fit`.
    knots : array_like, optional
        Only the data times are possible (the blend runs between consecutive data
        points); accepted so that a problem's knots can be passed, ``ValueError`` if they
        differ from ``t``.
    weights : array_like, shape ``(m,)``, optional
        Per-point weights of the data term; default 1.

    Returns
    -------
    BlendedSpline
    """
    manifold = check_manifold(manifold)
    data = check_data(manifold, data)
    m = len(data)
    if t is None:
        t = np.arange(float(m))
    else:
        t = check_times(t, "t", strict=True)
        if t.shape != (m,):
            raise ValueError(f"t must have one time per data point ({m}), got {t.size}")
    lam = check_lam(lam)
    if lam == 0:
        raise ValueError(
            "lam must be > 0 for the blended spline: with λ = 0 the tangent-space problems "
            "have no unique solution (every straight line is optimal)"
        )
    degree = check_degree(degree)
    weights = check_weights(weights, m)
    if knots is not None:
        knots = check_times(knots, "knots")
        span = float(t[-1] - t[0])
        if knots.shape != t.shape or np.max(np.abs(knots - t)) > 1e-12 * span + 4 * np.spacing(
            float(np.max(np.abs(t)))
        ):
            raise ValueError(
                "knots: the blended spline has one segment between consecutive data times, "
                "so its knots are the data times t; pass knots=None (or knots=t)"
            )
    origin = float(t[0])
    relative = t - origin
    # The weights W of the Euclidean optimum, linear in the data: the optimum for the
    # unit vectors e_0, …, e_{m-1} of ℝᵐ as data (control point l of segment i is
    # Σ_j W[i, l, j] v_j for data v_j in any vector space).
    unit = euclidean_fit(np.eye(m), relative, lam, degree, samples, knots=relative, weights=weights)
    W = np.asarray(unit.curve.control_points)  # (n, K + 1, m)
    n, shape = m - 1, manifold.point_shape
    left = np.empty((n, degree + 1, *shape))
    right = np.empty((n, degree + 1, *shape))
    for k in range(m):  # one tangent space per data point: all logs there
        try:
            with np.errstate(invalid="ignore", divide="ignore"):
                logs = manifold.log(data[k], data)
        except ValueError as error:
            raise ValueError(
                f"data: the blended spline maps every data point to the tangent space of "
                f"every other, but log at d_{k} is undefined for some data point (cut "
                f"locus) ({error})"
            ) from error
        if not np.all(np.isfinite(logs)):
            raise ValueError(
                f"data: log at d_{k} is not finite for some data point (cut locus); the "
                "blended spline needs every log_(d_k) d_j"
            )
        if k < n:
            left[k] = manifold.to_tangent(data[k], np.tensordot(W[k], logs, axes=1))
        if k > 0:
            right[k - 1] = manifold.to_tangent(data[k], np.tensordot(W[k - 1], logs, axes=1))
    return BlendedSpline(
        manifold, data, relative, origin, left, right, lam, weights, unit.problem.samples
    )


def blended_fit(
    manifold: Manifold,
    data: ArrayLike,
    t: ArrayLike | None = None,
    lam: float = 10.0,
    degree: int = 3,
    samples: int | None = None,
    *,
    knots: ArrayLike | None = None,
    weights: ArrayLike | None = None,
) -> BezierCurve:
    r"""The blended-spline control points of GMA as a C¹ composite Bézier curve.

    :attr:`BlendedSpline.bezier` of :func:`blended_spline` (same parameters): the control
    points of every junction mapped back from the tangent space of its data point
    (module docstring, step 3), :math:`b_i^+` rebuilt by the C¹ condition.  This is the
    curve whose objective the paper's Fig. 11 reports for the blended approach (0.6464,
    not reproducible from the printed data; see the design notes), and the start
    ``fit(..., init="blended")``.  On ℝⁿ it is the optimum of :func:`casteljau.fit`
    (the natural cubic smoothing spline), for every λ.  For the blended curve itself
    (not a Bézier curve on a curved manifold) use :func:`blended_spline`.

    Returns
    -------
    BezierCurve
        Knots at the data times (relative to ``origin = t[0]``).
    """
    return blended_spline(
        manifold, data, t, lam, degree, samples, knots=knots, weights=weights
    ).bezier


def blended_start(problem) -> Array:
    """Free points of the blended Bézier curve for a :class:`~casteljau.objective.FittingProblem`.

    ``fit(..., init="blended")``.  The problem's knots must be its data times (the
    default); ``ValueError`` otherwise.
    """
    knots, t = problem.layout.knots, np.asarray(problem.t) - problem.origin
    if knots.shape != t.shape or np.max(np.abs(knots - t)) > 1e-12 * float(np.ptp(knots)):
        raise ValueError(
            'init="blended" needs the knots at the data times (one segment between '
            "consecutive data points); this problem has other knots"
        )
    curve = blended_fit(
        problem.base,
        problem.data,
        problem.t,
        lam=problem.lam,
        degree=problem.degree,
        samples=problem.samples,
        weights=problem.weights,
    )
    x = problem.from_curve(curve)
    return problem.manifold.project(x)
