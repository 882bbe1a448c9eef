r"""The fitting objective: discrete mean squared acceleration plus a data term.

.. math::

    F(\mathbf b) = A(\mathbf b) + \frac{\lambda}{2}\sum_i w_i\, d\big(\mathbf B(t_i), d_i\big)^2,
    \qquad
    A(\mathbf b) = \sum_{j=1}^{N-2}
        \frac{d\big(\operatorname{mid}(\mathbf B(s_{j-1}), \mathbf B(s_{j+1})),
                    \mathbf B(s_j)\big)^2}{\Delta s^3},

with :math:`N` equispaced samples :math:`s_j = t_0 + j\Delta s`,
:math:`\Delta s = (t_n - t_0)/(N-1)`, endpoints included (paper, eqs. (6), (7), (22)).
As in the paper's printed numbers (and the public Julia port) there is **no
factor 2** inside the distance, although eq. (6) writes :math:`d_2 = 2d(c, y)`:
so :math:`A \approx \tfrac14\int\|\ddot{\mathbf B}\|^2`, and on ℝⁿ the optimum is
the natural cubic smoothing spline of ``scipy.interpolate.make_smoothing_spline``
with ``lam = 1/(2λ)``.  λ = ∞ means interpolation: the junctions are fixed to the
data and only :math:`A` is minimised (eq. (23)).

The gradient is computed in closed form, in reverse mode: the gradients of the
squared distances, then the adjoint differentials of the midpoints, then the
De Casteljau tree of every sample, then the C¹ map (paper, sections 3–4).
"""

from __future__ import annotations

import warnings
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import comb

from .curve import (
    BezierCurve,
    C1Layout,
    de_casteljau,
    de_casteljau_adjoint,
    gather_control,
    locate,
    segment_sum_matrix,
    validate_knots,
)
from .manifolds.base import Array, Manifold, adjoint_with_tape
from .manifolds.euclidean import Euclidean
from .manifolds.power import Power


def _acceleration_terms(manifold: Manifold, points: Array, step: float):
    """Second differences of equispaced curve points: midpoints, residuals and A."""
    mid, tape = manifold.geodesic_tape(points[:-2], points[2:], 0.5)
    residual = manifold.log(points[1:-1], mid)  # d(mid, B_j) = ‖residual‖
    value = float(np.sum(manifold.inner(points[1:-1], residual, residual))) / step**3
    return (mid, tape), residual, value


def _acceleration_gradient(
    manifold: Manifold, points: Array, mid_tape: tuple, residual: Array, step: float
) -> Array:
    """Gradient of A with respect to the sample points (grad of d² is -2 log)."""
    mid, tape = mid_tape
    grad = np.zeros(points.shape)
    scale = 2.0 / step**3
    grad[1:-1] = -scale * residual
    w_start, w_end = adjoint_with_tape(
        manifold, points[:-2], points[2:], 0.5, -scale * manifold.log(mid, points[1:-1]), tape
    )
    grad[:-2] += w_start
    grad[2:] += w_end
    return grad


def sample_times(knots: Array, samples: int) -> Array:
    """The ``samples`` equispaced times of the discrete acceleration, endpoints included."""
    return np.linspace(knots[0], knots[-1], int(samples))


def acceleration(curve: BezierCurve, samples: int = 1601) -> float:
    r"""Discrete mean squared acceleration :math:`A` of a curve (paper, eq. (7)).

    :math:`A = \sum_{j=1}^{N-2} d(\operatorname{mid}(B(s_{j-1}), B(s_{j+1})), B(s_j))^2/\Delta s^3`
    at ``N = samples`` equispaced times over the curve's domain, without the
    factor 2 of eq. (6) (see the module docstring).
    """
    samples = int(samples)
    if samples < 3:
        raise ValueError(f"samples must be at least 3, got {samples}")
    t = sample_times(curve.knots, samples)
    return _acceleration_terms(curve.manifold, curve(t), float(t[1] - t[0]))[2]


class FittingProblem:
    r"""The variational model of the paper on the free control points of a C¹ curve.

    Parameters
    ----------
    manifold : Manifold
        Where the data live.
    data : array_like, shape ``(m, *point_shape)``
        Data points :math:`d_0, \dots, d_{m-1}`, at least 2.
    t : array_like, shape ``(m,)``, optional
        Strictly increasing data times; default ``0, 1, …, m-1``.
    lam : float
        Data weight λ ≥ 0; ``numpy.inf`` means interpolation.
    degree : int
        Degree ``K ≥ 2`` of every Bézier segment.
    samples : int
        Number ``N`` of equispaced samples of the discrete acceleration; at least
        ``degree · n_segments + 1`` so that every segment is seen.
    knots : array_like, optional
        Segment boundaries, strictly increasing, covering the data times.
    segments : int, optional
        Number of segments at equally spaced knots over ``[t_0, t_{m-1}]``
        (instead of ``knots``).  Default rule (neither given): with at most
        :data:`MAX_KNOTS_AT_DATA` data points the knots are the data times (one
        segment between consecutive points, as in the paper); with more,
        :func:`default_segments` equally spaced segments.
    weights : array_like, shape ``(m,)``, optional
        Per-point weights :math:`w_i \ge 0` of the data term; default 1.

    The point of the optimisation is the array ``x`` of shape
    ``(n_free, *point_shape)`` of free control points (:class:`C1Layout`), a point
    of :attr:`manifold` (the power manifold :math:`\mathcal M^{n_{free}}`).
    """

    def __init__(
        self,
        manifold: Manifold,
        data: ArrayLike,
        t: ArrayLike | None = None,
        lam: float = 10.0,
        degree: int = 3,
        samples: int = 1601,
        knots: ArrayLike | None = None,
        weights: ArrayLike | None = None,
        segments: int | None = None,
    ):
        if not isinstance(manifold, Manifold):
            raise ValueError(
                f"manifold must be a casteljau Manifold, got {type(manifold).__name__}"
            )
        data = manifold.check_point(data)
        if data.ndim != manifold.ndim + 1:
            raise ValueError(
                f"data must have shape (m, {', '.join(map(str, manifold.point_shape))}), "
                f"got {data.shape}"
            )
        m = data.shape[0]
        if m < 2:
            raise ValueError(f"need at least 2 data points, got {m}")
        t = np.arange(float(m)) if t is None else validate_knots(t, "t")
        if t.shape != (m,):
            raise ValueError(f"t must have one time per data point ({m}), got {t.size}")
        try:
            lam = float(lam)
        except (TypeError, ValueError):
            raise ValueError(f"lam must be a number, got {lam!r}") from None
        if np.isnan(lam) or lam < 0:
            raise ValueError(f"lam must be ≥ 0 (or numpy.inf for interpolation), got {lam}")
        if int(degree) != degree or degree < 2:
            raise ValueError(f"degree must be an integer ≥ 2, got {degree}")
        degree = int(degree)
        knots = _knots(t, knots, segments)
        if t[0] < knots[0] or t[-1] > knots[-1]:
            raise ValueError(
                f"data times [{t[0]:g}, {t[-1]:g}] must lie within the knots "
                f"[{knots[0]:g}, {knots[-1]:g}]"
            )
        n_segments = len(knots) - 1
        if int(samples) != samples or samples < degree * n_segments + 1 or samples < 3:
            raise ValueError(
                f"samples = {samples} is too few for {n_segments} segments of degree {degree}: "
                f"need at least {max(3, degree * n_segments + 1)}"
            )
        if weights is None:
            weights = np.ones(m)
        else:
            weights = np.asarray(weights, dtype=float)
            if weights.shape != (m,) or not np.all(np.isfinite(weights)) or np.any(weights < 0):
                raise ValueError(f"weights must be {m} finite numbers ≥ 0")
            if not np.any(weights > 0):
                raise ValueError("weights must not all be zero")
        interpolation = np.isinf(lam)
        if interpolation and (t.shape != knots.shape or np.any(np.abs(t - knots) > 0)):
            raise ValueError(
                "lam = inf (interpolation) needs one data point on every knot; "
                "with data between the knots use a finite lam"
            )

        self.base = manifold
        self.data = data
        self.t = t
        self.lam = lam
        self.degree = degree
        self.samples = int(samples)
        self.knots = knots
        self.weights = weights
        self.interpolation = interpolation
        self.layout = C1Layout(knots, degree, interpolation)
        steps = np.diff(knots)
        ratio = float(np.max(np.maximum(steps[1:] / steps[:-1], steps[:-1] / steps[1:]), initial=1))
        if ratio > MAX_STEP_RATIO:
            warnings.warn(
                f"adjacent segments differ in length by a factor {ratio:.0f}: the C¹ condition "
                f"extrapolates by that factor, which makes the problem ill-conditioned and "
                f"slow to solve; for irregular times consider segments=k (equally spaced "
                f"knots, data between them)",
                RuntimeWarning,
                stacklevel=2,
            )
        self.manifold = Power(manifold, self.layout.n_free)
        self.sample_step = float((knots[-1] - knots[0]) / (self.samples - 1))
        # Where every evaluation sits is fixed by the times alone: locate once.
        times = sample_times(knots, self.samples)
        if not interpolation:
            times = np.concatenate([times, t])
        self._segment, self._u = locate(knots, times)
        self._segment_sum = segment_sum_matrix(self._segment, self.layout.n_segments)

    # -- preconditioning -----------------------------------------------------------

    @cached_property
    def flat_hessian(self) -> Array:
        r"""Hessian of :math:`F` in the flat case, an ``(n_free, n_free)`` matrix.

        On ℝⁿ, :math:`F` is quadratic in the free points:
        :math:`F = \|D E_s L x\|^2/\Delta s^3 + \tfrac\lambda2\|W^{1/2}(E_d L x - d)\|^2`,
        with ``L`` the (linear) C¹ layout, ``E`` the Bernstein evaluation at the sample and
        data times and ``D`` the second difference; its Hessian is
        :math:`H = 2 (DE_sL)^\top DE_sL/\Delta s^3 + \lambda (E_dL)^\top W E_dL`, the same
        for every coordinate.  On a manifold it is the Hessian of the model in normal
        coordinates at vanishing curvature -- a good, cheap preconditioner.
        """
        layout, K = self.layout, self.degree
        line = Euclidean(1)
        unit = np.eye(layout.n_free)[:, :, None]
        zeros = None if not self.interpolation else np.zeros((layout.n_segments + 1, 1))
        # control[i, j, k]: weight of free point k in control point j of segment i
        control = np.stack(
            [layout.control_points(line, unit[k], zeros)[..., 0] for k in range(layout.n_free)],
            axis=-1,
        )
        j = np.arange(K + 1)
        u = self._u[:, None]
        bernstein = comb(K, j) * u**j * (1.0 - u) ** (K - j)
        evaluation = np.einsum("sj,sjk->sk", bernstein, control[self._segment])
        samples = evaluation[: self.samples]
        second = 0.5 * (samples[:-2] + samples[2:]) - samples[1:-1]
        hessian = 2.0 * second.T @ second / self.sample_step**3
        if not self.interpolation:
            at_data = evaluation[self.samples :]
            hessian += self.lam * at_data.T @ (self.weights[:, None] * at_data)
        return hessian

    @cached_property
    def _flat_inverse(self) -> Array:
        hessian = self.flat_hessian
        # A alone is blind to affine motions (λ = 0): a small ridge keeps H invertible.
        ridge = 1e-10 * np.trace(hessian) / len(hessian)
        return np.linalg.inv(hessian + ridge * np.eye(len(hessian)))

    def preconditioner(self, x: ArrayLike, gradient: ArrayLike) -> Array:
        r"""The inverse flat Hessian applied to a gradient, across tangent spaces.

        :math:`(Pg)_j = \sum_k (H^{-1})_{jk}\, T_{k\to j}\, g_k` with :math:`H` the
        :attr:`flat_hessian` and :math:`T_{k\to j}` the manifold's
        :meth:`~casteljau.manifolds.Manifold.vector_transport` from the k-th to the j-th
        free point (by default the projection onto :math:`T_{x_j}\mathcal M`): cheap,
        defined for any two points (parallel transport is not, between far-apart control
        points), and exact on ℝⁿ, where :math:`P = \operatorname{Hess}F^{-1}` and one
        preconditioned step solves the problem.  Solvers use it as the initial inverse
        Hessian (L-BFGS) or as the preconditioner of conjugate gradients.
        """
        x = np.asarray(x, dtype=float)
        g = np.asarray(gradient, dtype=float)
        k, nd = len(x), self.base.ndim
        pairs = (k, k, *x.shape[1:])  # [j, k]: from free point k to free point j
        moved = self.base.vector_transport(
            np.broadcast_to(x[None, :], pairs),
            np.broadcast_to(x[:, None], pairs),
            np.broadcast_to(g[None, :], pairs),
        )
        weights = self._flat_inverse.reshape(k, k, *(1,) * nd)
        return np.sum(weights * moved, axis=1)

    # -- the map between free points and curves ---------------------------------

    @property
    def junction_data(self) -> Array | None:
        """The fixed junction points (the data) for interpolation, else ``None``."""
        return self.data if self.interpolation else None

    def control_points(self, x: ArrayLike) -> Array:
        """All control points ``(n_segments, degree + 1, *point_shape)`` of free points ``x``."""
        return self.layout.control_points(self.base, np.asarray(x, dtype=float), self.junction_data)

    def curve(self, x: ArrayLike) -> BezierCurve:
        """The C¹ composite Bézier curve of the free points ``x``."""
        return BezierCurve(self.base, self.control_points(x), self.knots)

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
        if np.max(np.abs(curve.knots - self.knots)) > 1e-12 * max(1.0, np.ptp(self.knots)):
            raise ValueError("init curve's knots differ from the problem's knots")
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

    def initial_point(self) -> Array:
        r"""A C¹ curve through (near) the data, as free points.

        Junctions :math:`p_i` are the piecewise-geodesic interpolant of the data at
        the knots; velocities are central differences over both neighbouring segments,
        :math:`v_i = (\log_{p_i}p_{i+1} - \log_{p_i}p_{i-1})/(h_{i-1} + h_i)` (one-sided
        at the ends), which stay moderate next to a very short segment of noisy data;
        :math:`b^i_1 = \exp_{p_i}(h_i v_i/K)`, :math:`b^i_{K-1} = \exp_{p_{i+1}}(-h_i v_{i+1}/K)`,
        inner points on the geodesic between them -- a C¹ curve by construction.
        """
        M, K, knots = self.base, self.degree, self.knots
        p = _piecewise_geodesic(M, self.t, self.data, knots)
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
        else:
            control[:, 1] = M.exp(p[:-1], M.expand(h / K) * velocity[:-1])
            control[:, K - 1] = M.exp(p[1:], -M.expand(h / K) * velocity[1:])
            for j in range(2, K - 1):
                control[:, j] = M.geodesic(control[:, 1], control[:, K - 1], (j - 1) / (K - 2))
        return self.layout.free_points(control)

    # -- objective ------------------------------------------------------------------

    def _forward(self, x: Array):
        # Far out on a non-compact manifold (a line search's trial point) cosh/exp can
        # overflow: silence the warnings here and turn any breakdown into one ValueError.
        with np.errstate(over="ignore", invalid="ignore"):
            return self._forward_unchecked(x)

    def _forward_unchecked(self, x: Array):
        control = self.control_points(x)
        levels, tapes = de_casteljau(self.base, gather_control(control, self._segment), self._u)
        points = levels[-1][0]
        samples = points[: self.samples]
        mid, residual, acc = _acceleration_terms(self.base, samples, self.sample_step)
        if self.interpolation:
            data_log, data_term = None, 0.0
        else:
            at_data = points[self.samples :]
            data_log = self.base.log(at_data, self.data)
            sq = self.base.inner(at_data, data_log, data_log)
            data_term = 0.5 * self.lam * float(np.sum(self.weights * sq))
        if not (np.isfinite(acc) and np.isfinite(data_term) and acc >= 0 and data_term >= 0):
            # sums of squares: anything else is floating-point breakdown (overflow far out
            # on a non-compact manifold), never a value to optimise
            raise ValueError(
                f"numerical breakdown evaluating the objective (A = {acc:.3g}, data term = "
                f"{data_term:.3g}): control points too far apart for floating point"
            )
        return control, (levels, tapes), points, mid, residual, data_log, acc, data_term

    def parts(self, x: ArrayLike) -> tuple[float, float]:
        """``(A, data_term)`` at the free points ``x``."""
        out = self._forward(np.asarray(x, dtype=float))
        return out[6], out[7]

    def cost(self, x: ArrayLike) -> float:
        """The objective :math:`F = A + \\tfrac\\lambda2\\sum_i w_i d(B(t_i), d_i)^2`."""
        acc, data_term = self.parts(x)
        return acc + data_term

    def cost_and_gradient(self, x: ArrayLike) -> tuple[float, Array]:
        """Cost and Riemannian gradient (one tangent vector per free point), in one pass."""
        x = np.asarray(x, dtype=float)
        control, (levels, tapes), points, mid, residual, data_log, acc, data_term = self._forward(x)
        M = self.base
        with np.errstate(over="ignore", invalid="ignore"):  # checked below, as in _forward
            grad_points = np.zeros(points.shape)
            grad_points[: self.samples] = _acceleration_gradient(
                M, points[: self.samples], mid, residual, self.sample_step
            )
            if data_log is not None:
                # ∇ ½λw d(B, d)² = -λ w log_B d
                grad_points[self.samples :] = -M.expand(self.lam * self.weights) * data_log
            grad_tree = de_casteljau_adjoint(M, levels, self._u, grad_points, tapes)
            per_evaluation = np.moveaxis(grad_tree, 0, 1).reshape(len(self._u), -1)  # (S, ...)
            grad_control = (self._segment_sum @ per_evaluation).reshape(
                (self.layout.n_segments, *grad_tree.shape[0:1], *grad_tree.shape[2:])
            )
            grad = self.layout.adjoint(M, control, grad_control)
        if not np.all(np.isfinite(grad)):
            raise ValueError("numerical breakdown evaluating the gradient (not finite)")
        return acc + data_term, grad

    def gradient(self, x: ArrayLike) -> Array:
        """Riemannian gradient of :meth:`cost`, shaped like ``x``."""
        return self.cost_and_gradient(x)[1]

    def __repr__(self) -> str:
        return (
            f"FittingProblem({self.base!r}, m={len(self.t)}, lam={self.lam}, degree={self.degree}, "
            f"segments={self.layout.n_segments}, samples={self.samples})"
        )


#: Adjacent segments whose lengths differ by more than this factor trigger a warning.
MAX_STEP_RATIO = 20.0

#: Up to this many data points the default knots are the data times.
MAX_KNOTS_AT_DATA = 50


def default_segments(m: int) -> int:
    """Default number of segments for ``m`` data points beyond :data:`MAX_KNOTS_AT_DATA`.

    About one segment per ten points, at most 100: ``min(100, ceil(m / 10))``.
    """
    return int(min(100, np.ceil(m / 10)))


def _knots(t: Array, knots: ArrayLike | None, segments: int | None) -> Array:
    """The knots from explicit ``knots``, a number of ``segments``, or the default rule."""
    if knots is not None and segments is not None:
        raise ValueError("give either knots or segments, not both")
    if knots is not None:
        return validate_knots(knots)
    if segments is None:
        if len(t) <= MAX_KNOTS_AT_DATA:
            return t.copy()
        segments = default_segments(len(t))
    if int(segments) != segments or segments < 1:
        raise ValueError(f"segments must be a positive integer, got {segments}")
    return np.linspace(t[0], t[-1], int(segments) + 1)


def _piecewise_geodesic(manifold: Manifold, t: Array, data: Array, times: Array) -> Array:
    """The piecewise-geodesic interpolant of ``data`` at ``t``, evaluated at ``times``."""
    index = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    u = np.clip((times - t[index]) / (t[index + 1] - t[index]), 0.0, 1.0)
    return manifold.geodesic(data[index], data[index + 1], u)
