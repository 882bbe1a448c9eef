r"""Riemannian optimisation: gradient descent (Armijo), L-BFGS and nonlinear CG.

Every solver minimises a smooth cost :math:`F` on a manifold :math:`\mathcal N`
(for curve fitting the power manifold :math:`\mathcal M^M` of the free control
points, paper section 4.1) and is written only against the
:class:`~casteljau.manifolds.Manifold` interface: ``exp`` (the retraction is the
exponential map), ``inner`` / ``norm``, ``dist``, ``transport_direction`` and
``to_tangent``.  A *problem* is any object with

* ``manifold`` -- a :class:`~casteljau.manifolds.Manifold` whose point is the whole
  iterate ``x``;
* ``cost(x) -> float``;
* ``gradient(x) -> array`` -- the Riemannian gradient, shaped like ``x``;
* optionally ``cost_and_gradient(x) -> (float, array)``, used whenever both are
  needed at one point (it is usually cheaper).

:class:`Problem` is a plain container of that shape.  :func:`minimize` is the one
entry point; it shares the stopping criteria between the methods and returns a
:class:`SolverResult`.

Line searches run along the retraction curve :math:`\gamma(\alpha) = \exp_x(\alpha\eta)`.
Its velocity is the parallel transport of :math:`\eta` along the curve itself,
:math:`\gamma'(\alpha) = P_{0\to\alpha}\eta` (``transport_direction(x, αη, η)``), so
the slope :math:`\varphi'(\alpha) = \langle\operatorname{grad}F(\gamma(\alpha)),
P_{0\to\alpha}\eta\rangle` is exact for every step length, also beyond the
injectivity radius.  The same transport (along the accepted step) carries
L-BFGS pairs, CG directions and old gradients to the new iterate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .manifolds.base import Manifold

Array = NDArray[np.float64]

__all__ = ["METHODS", "Problem", "ProblemLike", "SolverResult", "minimize"]

METHODS = ("gradient_descent", "lbfgs", "cg")
"""Names accepted by ``minimize(..., method=...)``."""

#: Default ``max_iterations`` per method (gradient descent converges only linearly).
DEFAULT_MAX_ITERATIONS = {"gradient_descent": 50_000, "lbfgs": 5_000, "cg": 5_000}

_TINY = float(np.finfo(float).tiny)
_EPS = float(np.finfo(float).eps)
# cosine below which a direction counts as "not a descent direction",
# and below which an L-BFGS pair counts as lacking positive curvature
_DESCENT_COSINE = 1e-12
_CURVATURE_COSINE = 1e-10
# relative cost change below which the Armijo test is rounding noise (Hager–Zhang)
_APPROXIMATE_WOLFE = 1e-10
# predicted relative decrease below which a failed line search counts as converged
# (the cost is at its rounding floor; see ``minimize``)
FLOOR_TOLERANCE = 1e-9
# gradient, relative to the start's, below which a step that changes nothing is convergence
# (above it, a kink of the cost or an inaccurate gradient: "stalled, not converged")
STATIONARY_FRACTION = 1e-3
# line-search evaluations allowed when the predicted decrease is already at that floor
_FLOOR_EVALUATIONS = 4


# ---------------------------------------------------------------------------
# problems and results
# ---------------------------------------------------------------------------


class ProblemLike(Protocol):
    """What :func:`minimize` needs from a problem (``cost_and_gradient`` is optional)."""

    manifold: Manifold

    def cost(self, x: Array) -> float: ...

    def gradient(self, x: Array) -> Array: ...


@dataclass
class Problem:
    """A cost and its Riemannian gradient on a manifold.

    Parameters
    ----------
    manifold : Manifold
        The manifold the whole iterate ``x`` lives on (e.g. ``Power(M, k)``).
    cost : callable
        ``cost(x) -> float``.
    gradient : callable
        ``gradient(x) -> array`` shaped like ``x``, the Riemannian gradient.
    cost_and_gradient : callable, optional
        ``cost_and_gradient(x) -> (float, array)``; built from the two above when omitted.
    """

    manifold: Manifold
    cost: Callable[[Array], float]
    gradient: Callable[[Array], Array]
    cost_and_gradient: Callable[[Array], tuple[float, Array]] | None = None

    def __post_init__(self) -> None:
        if self.cost_and_gradient is None:
            cost, gradient = self.cost, self.gradient
            self.cost_and_gradient = lambda x: (cost(x), gradient(x))


@dataclass
class SolverResult:
    """Outcome of :func:`minimize`.

    Attributes
    ----------
    x : ndarray
        Final iterate (the best point found: the cost never increases).
    cost : float
        :math:`F(x)`.
    gradient_norm : float
        :math:`\\|\\operatorname{grad} F(x)\\|_x`.
    iterations : int
        Number of accepted steps.
    converged : bool
        ``True`` when a tolerance (gradient norm, cost change or step length)
        stopped the solver, or a line search failed at the rounding floor of the
        cost (see :func:`minimize`); ``False`` for ``max_iterations``, ``max_time``,
        any other failed line search, or a callback.
    reason : str
        Human-readable stopping reason naming the criterion, e.g.
        ``"gradient norm 3.1e-10 ≤ 1e-09"``.
    cost_evaluations, gradient_evaluations : int
        Number of cost and gradient evaluations (a ``cost_and_gradient`` call counts once each).
    time : float
        Wall-clock seconds.
    method : str
        The method used.
    history : dict of lists
        Per iteration, the start (iteration 0) included: ``"iteration"``, ``"cost"``,
        ``"gradient_norm"``, ``"step_size"`` (the scalar :math:`\\alpha_k` of
        :math:`x_{k+1} = \\exp_{x_k}(\\alpha_k\\eta_k)`, NaN at iteration 0),
        ``"step_length"`` (:math:`d(x_k, x_{k+1})`, NaN at 0) and ``"time"`` (seconds since start).
    """

    x: Array
    cost: float
    gradient_norm: float
    iterations: int
    converged: bool
    reason: str
    cost_evaluations: int
    gradient_evaluations: int
    time: float
    method: str = ""
    history: dict[str, list[float]] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"SolverResult(method={self.method!r}, cost={self.cost:.10g}, "
            f"gradient_norm={self.gradient_norm:.3g}, iterations={self.iterations}, "
            f"converged={self.converged}, reason={self.reason!r})"
        )


class _Evaluator:
    """Counts evaluations.

    At trial points of a line search, a ``ValueError`` from the problem (a point
    where the cost is undefined, e.g. antipodal points on a sphere) or a
    non-finite value counts as an infinite cost.
    """

    def __init__(self, problem: Any, floor_tolerance: float = FLOOR_TOLERANCE):
        for name in ("manifold", "cost", "gradient"):
            if not hasattr(problem, name):
                raise TypeError(f"minimize: the problem has no attribute {name!r}")
        self.problem = problem
        self.manifold: Manifold = problem.manifold
        # A problem may offer unchecked evaluations for the solver's own points (on the
        # manifold by construction), beside public ones that check their input.
        self._cost = getattr(problem, "_cost_unchecked", problem.cost)
        self._gradient = getattr(problem, "_gradient_unchecked", problem.gradient)
        self._both = getattr(problem, "_cost_and_gradient_unchecked", None) or getattr(
            problem, "cost_and_gradient", None
        )
        self.cost_noise = getattr(problem, "cost_noise", None)
        self.floor_tolerance = floor_tolerance
        self.cost_evaluations = 0
        self.gradient_evaluations = 0
        self.last_error = ""

    def rounding_floor(self, f: float) -> float:
        """Decrease below which a cost value ``f`` counts as converged: ``floor_tolerance``
        relative to ``f``, or the problem's ``cost_noise(f)`` if larger."""
        floor = self.floor_tolerance * abs(f)
        if self.cost_noise is not None:
            floor = max(floor, float(self.cost_noise(f)))
        return max(floor, _TINY)

    def cost_and_gradient(self, x: Array) -> tuple[float, Array]:
        self.cost_evaluations += 1
        self.gradient_evaluations += 1
        if self._both is not None:
            f, g = self._both(x)
        else:
            f, g = self._cost(x), self._gradient(x)
        return float(f), np.asarray(g, dtype=float)

    def trial_point(self, x: Array, v: Array) -> Array:
        r""":math:`\exp_x v`, quietly: a step far out on a non-compact manifold may
        overflow, and the non-finite point then counts as infinitely expensive."""
        with np.errstate(over="ignore", invalid="ignore"):
            return self.manifold.exp(x, v)

    def trial_cost(self, x: Array) -> float:
        self.cost_evaluations += 1
        if not np.all(np.isfinite(x)):
            return math.inf
        try:
            f = float(self._cost(x))
        except ValueError as err:
            self.last_error = str(err)
            return math.inf
        return f if math.isfinite(f) else math.inf

    def trial_gradient(self, x: Array) -> Array | None:
        self.gradient_evaluations += 1
        try:
            g = np.asarray(self._gradient(x), dtype=float)
        except ValueError as err:
            self.last_error = str(err)
            return None
        return g if np.all(np.isfinite(g)) else None

    def trial_cost_and_gradient(self, x: Array) -> tuple[float, Array | None]:
        if not np.all(np.isfinite(x)):
            self.cost_evaluations += 1
            return math.inf, None
        try:
            f, g = self.cost_and_gradient(x)
        except ValueError as err:
            self.last_error = str(err)
            return math.inf, None
        if not (math.isfinite(f) and np.all(np.isfinite(g))):
            return math.inf, None
        return f, g


# ---------------------------------------------------------------------------
# line searches
# ---------------------------------------------------------------------------


@dataclass
class _Step:
    """An accepted step :math:`x_+ = \\exp_x(\\alpha\\eta)` with its cost and gradient."""

    alpha: float
    eta: Array
    x: Array
    cost: float
    gradient: Array
    slope: float = math.nan  # φ'(α), when known


def _armijo(
    ev: _Evaluator,
    x: Array,
    f: float,
    g: Array,
    gnorm: float,
    alpha: float,
    beta: float,
    sigma: float,
    max_backtracks: int,
) -> _Step | None:
    """Backtracking Armijo rule along :math:`-\\operatorname{grad}F` (paper, eq. (24))."""
    eta = -g
    s = alpha
    for _ in range(max_backtracks + 1):
        y = ev.trial_point(x, s * eta)
        fy = ev.trial_cost(y)
        if fy <= f and f - fy >= sigma * s * gnorm**2:
            gy = ev.trial_gradient(y)
            if gy is not None:
                return _Step(s, eta, y, fy, gy)
        s *= beta
    return None


def _cubic_minimizer(a: float, fa: float, da: float, b: float, fb: float, db: float) -> float:
    """Minimiser of the cubic through (a, fa, da), (b, fb, db) (Nocedal–Wright (3.59)), or NaN."""
    if a == b or not all(math.isfinite(v) for v in (fa, da, fb, db)):
        return math.nan
    d1 = da + db - 3.0 * (fa - fb) / (a - b)
    disc = d1 * d1 - da * db
    if disc < 0.0:
        return math.nan
    d2 = math.copysign(math.sqrt(disc), b - a)
    denom = db - da + 2.0 * d2
    if denom == 0.0:
        return math.nan
    return b - (b - a) * (db + d2 - d1) / denom


def _wolfe(
    ev: _Evaluator,
    x: Array,
    f0: float,
    eta: Array,
    slope0: float,
    alpha0: float,
    c1: float,
    c2: float,
    max_evaluations: int,
) -> _Step | None:
    r"""Strong Wolfe line search along :math:`\alpha \mapsto \exp_x(\alpha\eta)`.

    Bracketing (Nocedal–Wright Alg. 3.5) followed by zoom (Alg. 3.6) with
    safeguarded cubic interpolation, on :math:`\varphi(\alpha) = F(\exp_x(\alpha\eta))`,
    :math:`\varphi'(\alpha) = \langle\operatorname{grad}F, P_{0\to\alpha}\eta\rangle`.
    Accepts :math:`\alpha` with :math:`|\varphi'(\alpha)| \le c_2|\varphi'(0)|` and either
    the sufficient decrease :math:`\varphi(\alpha) \le \varphi(0) + c_1\alpha\varphi'(0)`
    or -- when the decrease is at the rounding level of the cost, where that test is
    noise -- Hager–Zhang's approximate Wolfe condition
    :math:`\varphi'(\alpha) \le (1 - 2c_1)|\varphi'(0)|` with
    :math:`0 \le \varphi(0) - \varphi(\alpha) \le 10^{-10}|\varphi(0)|`.  Never accepts
    :math:`\varphi(\alpha) > \varphi(0)`.  If the budget runs out, the best point
    with sufficient decrease is returned; ``None`` when there is none.
    """
    M = ev.manifold
    evaluations = 0
    best: _Step | None = None  # best point with sufficient decrease
    noise = _APPROXIMATE_WOLFE * abs(f0)

    def phi(alpha: float) -> tuple[float, float, _Step]:
        nonlocal evaluations, best
        evaluations += 1
        v = alpha * eta
        y = ev.trial_point(x, v)
        fy, gy = ev.trial_cost_and_gradient(y)
        dy = math.nan if gy is None else float(M.inner(y, gy, M.transport_direction(x, v, eta)))
        step = _Step(alpha, eta, y, fy, gy, dy)
        if sufficient(alpha, fy) and (best is None or fy < best.cost):
            best = step
        return fy, dy, step

    def sufficient(alpha: float, fa: float) -> bool:
        return fa <= f0 + c1 * alpha * slope0 and fa <= f0

    def acceptable(alpha: float, fa: float, da: float) -> bool:
        if not abs(da) <= -c2 * slope0:
            return False
        if sufficient(alpha, fa):
            return True
        return f0 - noise <= fa <= f0 and da <= -(1.0 - 2.0 * c1) * slope0

    def at_floor(fa: float, da: float) -> bool:
        """The slope says 'good step' but the cost rose by rounding noise only."""
        return abs(da) <= -c2 * slope0 and f0 < fa <= f0 + noise

    def zoom(lo, f_lo, d_lo, hi, f_hi, d_hi) -> _Step | None:
        while evaluations < max_evaluations:
            left, right = min(lo, hi), max(lo, hi)
            width = right - left
            if width <= 4.0 * _EPS * right:
                break
            trial = _cubic_minimizer(lo, f_lo, d_lo, hi, f_hi, d_hi)
            if not (left + 0.1 * width <= trial <= right - 0.1 * width):
                trial = 0.5 * (lo + hi)
            f_t, d_t, step = phi(trial)
            if acceptable(trial, f_t, d_t):
                return step
            if at_floor(f_t, d_t):
                break
            if not sufficient(trial, f_t) or f_t >= f_lo:
                hi, f_hi, d_hi = trial, f_t, d_t
            else:
                if d_t * (hi - lo) >= 0.0:
                    hi, f_hi, d_hi = lo, f_lo, d_lo
                lo, f_lo, d_lo = trial, f_t, d_t
        return None

    prev, f_prev, d_prev = 0.0, f0, slope0
    alpha = alpha0
    first = True
    found = None
    while evaluations < max_evaluations:
        f_a, d_a, step = phi(alpha)
        if acceptable(alpha, f_a, d_a):
            return step
        if at_floor(f_a, d_a):
            break
        if not sufficient(alpha, f_a) or (not first and f_a >= f_prev):
            found = zoom(prev, f_prev, d_prev, alpha, f_a, d_a)
            break
        if d_a >= 0.0:
            found = zoom(alpha, f_a, d_a, prev, f_prev, d_prev)
            break
        # still descending: extrapolate, between 2 and 10 times further
        trial = _cubic_minimizer(prev, f_prev, d_prev, alpha, f_a, d_a)
        if not math.isfinite(trial) or trial <= alpha:
            trial = 4.0 * alpha
        prev, f_prev, d_prev = alpha, f_a, d_a
        alpha = min(max(trial, 2.0 * alpha), 10.0 * alpha)
        first = False
    return found if found is not None else best


# ---------------------------------------------------------------------------
# the methods
# ---------------------------------------------------------------------------


class _Method:
    r"""One method: ``step(x, f, g, gnorm)`` returns the accepted step or ``None``.

    After a failed step, ``predicted_decrease`` holds the largest first-order
    decrease :math:`\alpha_0|\varphi'(0)|` of the first trial steps it tried.
    """

    name = ""
    options: ClassVar[dict[str, Any]] = {}

    def __init__(self, ev: _Evaluator, **options: Any):
        self.ev = ev
        self.M = ev.manifold
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            valid = ", ".join(sorted(self.options)) or "none"
            raise ValueError(
                f"minimize: unknown option(s) {', '.join(map(repr, unknown))} for method "
                f"{self.name!r}; valid options: {valid}"
            )
        for key, value in {**self.options, **options}.items():
            setattr(self, key, value)
        self.predicted_decrease = 0.0
        self.model_at_floor = False  # set when a model's predicted decrease is at the floor
        self.restarts = 0
        self.validate()

    def validate(self) -> None:
        pass

    def step(self, x: Array, f: float, g: Array, gnorm: float) -> _Step | None:
        raise NotImplementedError

    def _inner(self, x: Array, u: Array, v: Array) -> float:
        return float(self.M.inner(x, u, v))

    def _transport(self, x: Array, step: _Step, v: Array) -> Array:
        """Parallel transport of ``v`` from ``x`` to ``step.x`` along the accepted step."""
        w = self.M.transport_direction(x, step.alpha * step.eta, v)
        return self.M.to_tangent(step.x, w)


class _GradientDescent(_Method):
    name = "gradient_descent"
    options: ClassVar[dict[str, Any]] = {
        "armijo_beta": 0.5,
        "armijo_sigma": 1e-4,
        "initial_step": 1.0,
        "max_backtracks": 60,
    }

    def validate(self) -> None:
        if not 0.0 < self.armijo_beta < 1.0:
            raise ValueError(f"minimize: armijo_beta must lie in (0, 1), got {self.armijo_beta}")
        if not 0.0 < self.armijo_sigma < 1.0:
            raise ValueError(f"minimize: armijo_sigma must lie in (0, 1), got {self.armijo_sigma}")
        if not self.initial_step > 0.0:
            raise ValueError(f"minimize: initial_step must be positive, got {self.initial_step}")
        if int(self.max_backtracks) < 0:
            raise ValueError("minimize: max_backtracks must be non-negative")

    def step(self, x, f, g, gnorm):
        self.predicted_decrease = self.initial_step * gnorm**2
        if self.ev.cost_noise is not None and self.predicted_decrease <= self.ev.rounding_floor(f):
            # as for the Wolfe methods' models: a first trial step that can gain no more
            # than the rounding floor of a problem that knows its noise is not tried
            self.model_at_floor = True
            return None
        return _armijo(
            self.ev,
            x,
            f,
            g,
            gnorm,
            self.initial_step,
            self.armijo_beta,
            self.armijo_sigma,
            int(self.max_backtracks),
        )


class _WolfeMethod(_Method):
    """Shared pieces of the two methods with a Wolfe line search."""

    def validate(self) -> None:
        if not 0.0 < self.wolfe_c1 < self.wolfe_c2 < 1.0:
            raise ValueError(
                f"minimize: need 0 < wolfe_c1 < wolfe_c2 < 1, got {self.wolfe_c1}, {self.wolfe_c2}"
            )
        if not self.initial_step_length > 0.0:
            raise ValueError("minimize: initial_step_length must be positive")
        if int(self.max_line_search_evaluations) < 1:
            raise ValueError("minimize: max_line_search_evaluations must be at least 1")

    def _precondition(self, x: Array, g: Array) -> Array | None:
        r""":math:`Pg` from the problem's ``preconditioner(x, g)``, or ``None``.

        ``None`` when the option ``precondition`` is off, the problem has none, or
        :math:`Pg` is not a descent direction (:math:`\langle g, Pg\rangle \le 0`, possible
        for a preconditioner that is only positive definite near the optimum).
        """
        apply = getattr(self.ev.problem, "preconditioner", None)
        if not self.precondition or apply is None:
            return None
        z = self.M.to_tangent(x, np.asarray(apply(x, g), dtype=float))
        if not np.all(np.isfinite(z)) or not self._inner(x, g, z) > 0.0:
            return None
        return z

    def _search(self, x, f, eta, slope, alpha0, model: bool = False) -> _Step | None:
        self.predicted_decrease = max(self.predicted_decrease, -alpha0 * slope)
        evaluations = int(self.max_line_search_evaluations)
        at_floor = -alpha0 * slope <= FLOOR_TOLERANCE * max(abs(f), _TINY)
        if (
            model
            and self.ev.cost_noise is not None
            and -alpha0 * slope <= self.ev.rounding_floor(f)
        ):
            # A (quasi-)Newton model predicts a decrease at the rounding floor of a problem
            # that knows its noise (a fitting problem): converged as far as the cost can
            # resolve; trials would only measure noise.  (Without ``cost_noise`` the
            # searches go on: the gradient may still resolve the point better.)
            self.model_at_floor = True
            return None
        if at_floor:
            # the predicted decrease is at the cost's rounding floor: a few trials, not
            # max_line_search_evaluations of them, tell whether any decrease is left
            evaluations = min(evaluations, _FLOOR_EVALUATIONS)
        return _wolfe(
            self.ev,
            x,
            f,
            eta,
            slope,
            alpha0,
            self.wolfe_c1,
            self.wolfe_c2,
            evaluations,
        )

    def _descent_slope(self, x, g, eta, gnorm) -> float | None:
        r""":math:`\langle g, \eta\rangle` if ``eta`` is a descent direction, else ``None``."""
        slope = self._inner(x, g, eta)
        enorm = math.sqrt(max(self._inner(x, eta, eta), 0.0))
        return slope if slope < -_DESCENT_COSINE * gnorm * enorm else None

    def _steepest(
        self, x, f, g, gnorm, scale: float = math.nan, z: Array | None = None
    ) -> _Step | None:
        r"""Search along -grad, or along the preconditioned :math:`-z = -Pg` when given.

        First trial step :math:`\alpha_0 = 1` for :math:`-Pg` (a Newton step when
        :math:`P \approx \operatorname{Hess}F^{-1}`); for -grad, ``scale`` (an inverse
        curvature estimate from earlier steps) when known, else
        :math:`\min(1, \ell_0/\|g\|)`, a step of length :math:`\min(\|g\|, \ell_0)`,
        :math:`\ell_0` = ``initial_step_length``.
        """
        if z is not None:
            return self._search(x, f, -z, -self._inner(x, g, z), 1.0, model=True)
        if math.isfinite(scale) and scale > 0.0:
            alpha0 = scale
        else:
            alpha0 = min(1.0, self.initial_step_length / gnorm)
        return self._search(x, f, -g, -(gnorm**2), alpha0)


class _LBFGS(_WolfeMethod):
    name = "lbfgs"
    options: ClassVar[dict[str, Any]] = {
        "memory": 10,
        "precondition": True,
        "wolfe_c1": 1e-4,
        "wolfe_c2": 0.9,
        "initial_step_length": 1.0,
        "max_line_search_evaluations": 30,
    }

    def validate(self) -> None:
        super().validate()
        if int(self.memory) < 1:
            raise ValueError(f"minimize: memory must be at least 1, got {self.memory}")
        self.pairs: list[tuple[Array, Array, float]] = []  # (s, y, <s, y>) at the iterate
        self.gamma = math.nan  # scaling of H⁰ = γP (or γ id), from the newest pair
        self.gamma_preconditioned = False

    def _direction(self, x: Array, g: Array) -> Array:
        r"""Two-loop recursion: :math:`\eta = -H_k\operatorname{grad}F`, :math:`H^0 = \gamma P`."""
        q = g.copy()
        coefficients = []
        for s, y, sy in reversed(self.pairs):
            a = self._inner(x, s, q) / sy
            coefficients.append(a)
            q -= a * y
        z = self._precondition(x, q) if self.gamma_preconditioned else None
        r = self.gamma * (q if z is None else z)
        for (s, y, sy), a in zip(self.pairs, reversed(coefficients), strict=True):
            r += (a - self._inner(x, y, r) / sy) * s
        return -r

    def step(self, x, f, g, gnorm):
        self.predicted_decrease = 0.0
        self.model_at_floor = False
        step = None
        scale = math.nan
        if self.pairs:
            eta = self._direction(x, g)
            slope = self._descent_slope(x, g, eta, gnorm)
            if slope is not None:
                step = self._search(x, f, eta, slope, 1.0, model=True)
                if self.model_at_floor:
                    return None
            if step is None:  # not a descent direction, or the search failed: restart
                scale = self.gamma
                self.pairs.clear()
                self.restarts += 1
        if step is None:
            z = self._precondition(x, g)
            step = self._steepest(x, f, g, gnorm, scale, z)
            if self.model_at_floor:
                return None
            if step is None and z is not None:  # a poor preconditioner: plain gradient
                step = self._steepest(x, f, g, gnorm, scale)
        if step is None:
            return None
        # carry the memory to the new iterate and add the newest pair
        move = self._transport
        pairs = [(move(x, step, s), move(x, step, y)) for s, y, _ in self.pairs]
        pairs.append((move(x, step, step.alpha * step.eta), step.gradient - move(x, step, g)))
        self.pairs = []
        for s, y in pairs[-int(self.memory) :]:
            sy = self._inner(step.x, s, y)
            ss, yy = self._inner(step.x, s, s), self._inner(step.x, y, y)
            if yy > 0.0 and sy > _CURVATURE_COSINE * math.sqrt(ss * yy):
                self.pairs.append((s, y, sy))
        if self.pairs:
            # γ = <s, y>/<y, P y> of the newest pair (1 on a quadratic with P = Hess⁻¹)
            _, y, sy = self.pairs[-1]
            py = self._precondition(step.x, y)
            self.gamma_preconditioned = py is not None
            self.gamma = sy / self._inner(step.x, y, y if py is None else py)
        return step


class _CG(_WolfeMethod):
    name = "cg"
    options: ClassVar[dict[str, Any]] = {
        "restart_every": None,
        "beta_rule": "polak_ribiere",
        "precondition": True,
        "wolfe_c1": 1e-4,
        "wolfe_c2": 0.1,
        "initial_step_length": 1.0,
        "max_line_search_evaluations": 30,
    }

    def validate(self) -> None:
        super().validate()
        if self.restart_every is None:
            self.restart_every = int(getattr(self.M, "dim", 50) or 50)
        if int(self.restart_every) < 1:
            raise ValueError("minimize: restart_every must be at least 1")
        if self.beta_rule not in ("polak_ribiere", "hager_zhang"):
            raise ValueError(
                "minimize: beta_rule must be 'polak_ribiere' or 'hager_zhang', "
                f"got {self.beta_rule!r}"
            )
        # (P eta, beta, alpha, slope, curvature) of the last step, transported to the iterate
        self.previous: tuple[Array, float, float, float, float] | None = None
        self.since_restart = 0
        if self.beta_rule == "hager_zhang":  # preconditioned only with PR+
            self.precondition = False
        self.z: tuple[Array, Array | None] | None = None  # (point, P grad there)

    def _initial_alpha(self, x, eta, slope) -> float:
        """First trial step: minimiser of the model with the last step's curvature."""
        _, _, alpha_prev, slope_prev, curvature = self.previous
        if curvature > 0.0:
            alpha0 = -slope / (curvature * self._inner(x, eta, eta))
        else:  # Nocedal–Wright (3.60): the same first-order change as the last step
            alpha0 = alpha_prev * slope_prev / slope
        return alpha0 if math.isfinite(alpha0) and alpha0 > 0.0 else 1.0

    def _preconditioned(self, x: Array, g: Array) -> Array | None:
        """:math:`Pg` at ``x``: kept from the previous step when ``x`` is its end point."""
        if self.z is not None and self.z[0] is x:
            return self.z[1]
        return self._precondition(x, g)

    def step(self, x, f, g, gnorm):
        self.predicted_decrease = 0.0
        self.model_at_floor = False
        step = None
        slope = None
        pg = self._preconditioned(x, g)  # None: plain gradient
        d = g if pg is None else pg
        gd = gnorm**2 if pg is None else self._inner(x, g, pg)
        if self.previous is not None and self.since_restart < int(self.restart_every):
            eta_t, beta = self.previous[:2]
            eta = -d + beta * eta_t
            slope = self._descent_slope(x, g, eta, gnorm)
            if slope is not None:
                step = self._search(x, f, eta, slope, self._initial_alpha(x, eta, slope))
            if step is None:
                self.restarts += 1
        if step is None:
            self.since_restart = 0
            curvature = self.previous[4] if self.previous is not None else 0.0
            scale = 1.0 / curvature if curvature > 0 else math.nan
            step = self._steepest(x, f, g, gnorm, scale, pg)
            slope = -gd
            if self.model_at_floor:
                return None
            if step is None and pg is not None:  # a poor preconditioner: plain gradient
                step = self._steepest(x, f, g, gnorm, scale)
                d, gd, slope = g, gnorm**2, -(gnorm**2)
            if step is None:
                return None
        self.since_restart += 1
        x_new, g_new = step.x, step.gradient
        g_t = self._transport(x, step, g)
        eta_t = self._transport(x, step, step.eta)
        s_t = step.alpha * eta_t
        y = g_new - g_t
        pg_new = self._precondition(x_new, g_new)
        self.z = (x_new, pg_new)
        if self.beta_rule == "polak_ribiere":
            # PR+ (preconditioned): beta = max(0, <P g+, g+ - T g> / <g, P g>)
            d_new = g_new if pg_new is None else pg_new
            beta = max(0.0, self._inner(x_new, d_new, y) / gd)
        else:
            # Hager–Zhang (2005), eq. (1.5)-(1.6)
            ey = self._inner(x_new, eta_t, y)
            if ey > 0.0:  # guaranteed by the Wolfe conditions; restart-like otherwise
                yy = self._inner(x_new, y, y)
                beta = self._inner(x_new, y, g_new)
                beta -= 2.0 * yy * self._inner(x_new, eta_t, g_new) / ey
                beta /= ey
                enorm = math.sqrt(self._inner(x_new, eta_t, eta_t))
                beta = max(beta, -1.0 / (enorm * min(0.01, gnorm)))
            else:
                beta = 0.0
        ss = self._inner(x_new, s_t, s_t)
        curvature = self._inner(x_new, s_t, y) / ss if ss > 0.0 else 0.0
        self.previous = (eta_t, beta, step.alpha, slope, curvature)
        return step


_METHOD_CLASSES: dict[str, type[_Method]] = {
    "gradient_descent": _GradientDescent,
    "lbfgs": _LBFGS,
    "cg": _CG,
}


# ---------------------------------------------------------------------------
# the driver
# ---------------------------------------------------------------------------


def minimize(
    problem: ProblemLike,
    x0: ArrayLike,
    method: str = "lbfgs",
    *,
    max_iterations: int | None = None,
    gradient_tolerance: float = 1e-9,
    cost_change_tolerance: float = 1e-15,
    step_tolerance: float = 1e-13,
    max_time: float | None = None,
    callback: Callable[[int, Array, float, float], bool | None] | None = None,
    verbose: bool = False,
    log_every: int = 10,
    **method_options: Any,
) -> SolverResult:
    r"""Minimise a cost on a Riemannian manifold.

    Parameters
    ----------
    problem : ProblemLike
        Object with ``manifold``, ``cost(x)``, ``gradient(x)`` (Riemannian) and
        optionally ``cost_and_gradient(x)`` (see the module docstring).
    x0 : array_like
        Starting point on ``problem.manifold``.
    method : {"lbfgs", "cg", "gradient_descent"}
        ``"gradient_descent"`` -- the paper's Algorithm 1 with the Armijo rule (24):
        :math:`x_{k+1} = \exp_{x_k}(-s_k\operatorname{grad}F(x_k))`, :math:`s_k = \beta^m\alpha`
        with the smallest :math:`m \ge 0` such that

        .. math:: F(x_k) - F(\exp_{x_k}(-s_k\operatorname{grad}F(x_k)))
                  \ge \sigma s_k \|\operatorname{grad}F(x_k)\|_{x_k}^2 .

        The paper prints :math:`\|\operatorname{grad}F\|` without the square; the square
        is the Armijo rule of Absil–Mahony–Sepulchre (2008), Def. 4.2.2, which the paper
        cites and Manopt implements, and the only version invariant under scaling
        of :math:`F`.  The trial step restarts at :math:`\alpha` every iteration (the
        paper's rule).  Trial points cost one ``cost`` each, the accepted point one
        ``gradient``.  Options: ``armijo_beta`` (:math:`\beta`, 0.5),
        ``armijo_sigma`` (:math:`\sigma`, 1e-4), ``initial_step`` (:math:`\alpha`, 1.0),
        ``max_backtracks`` (60; :math:`\beta^{60} \approx 10^{-18}`).

        ``"lbfgs"`` -- Riemannian L-BFGS: :math:`x_{k+1} = \exp_{x_k}(\alpha_k\eta_k)`,
        :math:`\eta_k = -H_k\operatorname{grad}F(x_k)` by the two-loop recursion over the
        last ``memory`` pairs :math:`s_j = P(\alpha_j\eta_j)`,
        :math:`y_j = \operatorname{grad}F(x_{j+1}) - P\operatorname{grad}F(x_j)`
        (:math:`P` the parallel transport along the step; all pairs are transported
        to the current iterate every iteration), initial scaling
        :math:`H^0 = \gamma\,\mathrm{id}`, :math:`\gamma = \langle s, y\rangle/\langle y, y\rangle`
        of the newest pair; pairs with :math:`\langle s, y\rangle \le 10^{-10}\|s\|\|y\|`
        are dropped.  First trial step :math:`\alpha = 1`.  In the first iteration
        :math:`\eta = -\operatorname{grad}F` with first trial step length
        :math:`\min(\|\operatorname{grad}F\|, \ell_0)`, :math:`\ell_0` =
        ``initial_step_length`` (1.0: one unit of geodesic distance, a sane scale
        on compact manifolds, which neither overshoots wildly for a large gradient
        nor stalls -- the bracketing phase extends a short trial by 2–10× per
        evaluation).  When :math:`\eta` is not a descent direction or its line search
        fails, the memory is cleared and :math:`-\operatorname{grad}F` searched, first trial
        :math:`\alpha = \gamma` of the dropped memory.  Options: ``memory`` (10),
        ``wolfe_c1`` (1e-4), ``wolfe_c2`` (0.9), ``initial_step_length`` (1.0),
        ``max_line_search_evaluations`` (30).

        ``"cg"`` -- Riemannian nonlinear conjugate gradients, Polak–Ribière+:
        :math:`\eta_{k+1} = -g_{k+1} + \beta_{k+1}P\eta_k` with :math:`g = \operatorname{grad}F`,
        :math:`y = g_{k+1} - Pg_k` and
        :math:`\beta_{k+1} = \max\bigl(0, \langle g_{k+1}, y\rangle/\|g_k\|^2\bigr)`;
        ``beta_rule="hager_zhang"`` uses instead
        :math:`\beta = \langle y - 2P\eta_k\|y\|^2/\langle P\eta_k, y\rangle, g_{k+1}\rangle
        /\langle P\eta_k, y\rangle`, bounded below by
        :math:`-1/(\|\eta_k\|\min(0.01, \|g_k\|))` (Hager & Zhang 2005).
        Restarts with :math:`-g` every ``restart_every`` iterations (default: the
        manifold dimension, 50 if unknown), when :math:`\eta` is not a descent
        direction, or when its line search fails.  First trial step
        :math:`\alpha^0 = -\varphi'(0)/(\kappa\|\eta\|^2)`, the minimiser of the quadratic
        model with the curvature :math:`\kappa = \langle s, y\rangle/\langle s, s\rangle`
        measured along the last step :math:`s = P(\alpha_k\eta_k)` (Nocedal–Wright's
        (3.60) when :math:`\kappa \le 0`; the first iteration as for L-BFGS).  Options:
        ``restart_every``, ``beta_rule`` (``"polak_ribiere"``), ``wolfe_c1`` (1e-4),
        ``wolfe_c2`` (0.1 -- Nocedal–Wright's value for CG; 0.9 makes the directions
        far less conjugate: 5–10× more iterations in our tests),
        ``initial_step_length`` (1.0), ``max_line_search_evaluations`` (30).

        L-BFGS and CG share a strong Wolfe line search (bracketing and zoom with
        cubic interpolation, Nocedal–Wright Alg. 3.5/3.6) along
        :math:`\alpha \mapsto \exp_x(\alpha\eta)`.
    max_iterations : int, optional
        Default 5000 for ``"lbfgs"`` and ``"cg"``, 50000 for ``"gradient_descent"``
        (linear convergence: an ill-conditioned fit can need tens of thousands of
        Armijo steps to reach the default tolerances).
    gradient_tolerance : float
        Stop when :math:`\|\operatorname{grad}F(x_k)\| \le` this times
        :math:`\|\operatorname{grad}F(x_0)\|` (relative to the start, so that the test
        does not depend on the units of the cost).  Default 1e-9.
    cost_change_tolerance : float
        Stop when :math:`|F(x_k) - F(x_{k+1})| \le` this :math:`\cdot\max(|F(x_k)|, \text{tiny})`.
        Default 1e-15 (a few units of rounding: the cost no longer changes).
    step_tolerance : float
        Stop when :math:`d(x_k, x_{k+1}) \le` this. Default 1e-13 (the paper uses 1e-15
        for its R³ example).
    max_time : float, optional
        Stop after this many seconds (checked once per iteration).
    callback : callable, optional
        ``callback(iteration, x, cost, gradient_norm)``, called at iteration 0 and
        after every accepted step; returning ``True`` stops with reason ``"callback"``.
    verbose : bool
        Print one line every ``log_every`` iterations and the final reason.
    log_every : int
        See ``verbose``.
    **method_options
        Options of the chosen method, listed above; unknown ones raise ``ValueError``.

    Returns
    -------
    SolverResult
        ``converged`` is ``True`` when one of the three tolerances stopped the
        solver.  A cost change or step length below its tolerance counts only where
        the step promised little (a first-order decrease at the rounding floor) or the
        gradient has fallen to ``STATIONARY_FRACTION`` (1e-3) of the start's;
        otherwise the stop is reported as ``"stalled, not converged: ..."`` (a kink of
        the cost, e.g. at a cut locus, or an inaccurate gradient).  A problem may define
        ``cost_noise(f)``, the absolute rounding noise of a cost value ``f``, which raises
        the floor below; for such a problem a (quasi-)Newton or first Armijo step whose
        predicted decrease is already below the floor is not tried at all (the reason
        then says so), which saves the line-search evaluations that could only measure
        noise; such a cost is taken to be non-negative, and a start whose cost
        is below its noise (zero up to rounding: a sum of squares at its minimum)
        returns at iteration 0.  A line search that finds no decrease at all stops the solver: for a
        wrong gradient (reason ``"line search failed ..."``), or -- the usual case --
        at the rounding floor of the cost, where cost differences are
        rounding noise although the gradient is still above ``gradient_tolerance``.
        The failure counts as converged only in that second case, recognised by a
        predicted first-order decrease :math:`\alpha_0|\varphi'(0)|` of the first trial
        step (maximised over the directions tried; for L-BFGS this is the
        quasi-Newton decrement, about :math:`2(F - F_*)`) of at most
        :math:`\max(\text{cost\_change\_tolerance}, 10^{-9})\,|F(x)|`
        (``FLOOR_TOLERANCE``) or ``cost_noise(f)`` if larger, or by a last accepted step
        that decreased the cost by at most that much with a gradient fallen as above
        (superlinear convergence stalled at the floor, where the
        quasi-Newton model no longer predicts the noise-dominated cost); the reason
        then reads ``"converged to the rounding floor of the cost ..."``.  Costs built from second
        differences of many samples (the paper's N = 1601) carry rounding noise of
        order :math:`10^{-12}|F|`, far above
        :math:`\varepsilon`, and their gradients noise amplified by :math:`1/\Delta s^3`,
        which near the floor can make the quasi-Newton model promise a decrease
        hundreds of times the noise that no step delivers: such fits typically end
        this way, with gradient norms of 1e-4 to 1e-7 and costs correct to about
        1e-10 relative.

    Notes
    -----
    Every accepted step satisfies :math:`F(x_{k+1}) \le F(x_k)` (checked on the
    computed values), so ``history["cost"]`` is non-increasing and ``x`` is the
    best point visited among the iterates.

    The tolerance criteria are tested in the order gradient, cost change, step;
    then the callback, ``max_iterations`` and ``max_time``.  A start whose gradient
    is exactly zero returns at iteration 0.

    Precision: the cost is known to about :math:`\varepsilon|F|`, so near a minimiser
    with Hessian scale :math:`L` points are resolved to about
    :math:`\sqrt{2\varepsilon|F|/L}` only (``1e-8`` for :math:`F \approx 5`,
    :math:`L \approx 15`).  Problems whose gradient cannot reach ``gradient_tolerance``
    stop by the cost-change criterion or a line search at the rounding floor.  The
    cost-change criterion looks at a single step; with gradient descent on an
    ill-conditioned problem one Armijo step can decrease the cost by less than
    ``1e-15`` relative long before the minimiser (the Armijo test only asks for
    :math:`\sigma s\|g\|^2`): set ``cost_change_tolerance=0`` there and rely on the
    gradient and step tolerances.

    The line searches run along :math:`\alpha \mapsto \exp_x(\alpha\eta)`; points where
    the cost raises ``ValueError`` or is not finite count as infinitely expensive
    (the search backtracks), and a last such error is quoted in a failure reason.
    """
    if method not in _METHOD_CLASSES:
        raise ValueError(
            f"minimize: unknown method {method!r}; valid methods: {', '.join(map(repr, METHODS))}"
        )
    if max_iterations is None:
        max_iterations = DEFAULT_MAX_ITERATIONS[method]
    if int(max_iterations) < 0:
        raise ValueError(f"minimize: max_iterations must be non-negative, got {max_iterations}")
    max_iterations = int(max_iterations)
    for name, value in (
        ("gradient_tolerance", gradient_tolerance),
        ("cost_change_tolerance", cost_change_tolerance),
        ("step_tolerance", step_tolerance),
    ):
        if not value >= 0.0:
            raise ValueError(f"minimize: {name} must be non-negative, got {value}")
    if max_time is not None and not max_time >= 0.0:
        raise ValueError(f"minimize: max_time must be non-negative, got {max_time}")
    if int(log_every) < 1:
        raise ValueError(f"minimize: log_every must be at least 1, got {log_every}")
    log_every = int(log_every)

    ev = _Evaluator(problem, max(cost_change_tolerance, FLOOR_TOLERANCE))
    solver = _METHOD_CLASSES[method](ev, **method_options)
    M = ev.manifold

    start = time.perf_counter()
    x = np.array(M.check_point(x0), dtype=float)
    f, g = ev.cost_and_gradient(x)
    if g.shape != x.shape:
        raise ValueError(
            f"minimize: the gradient has shape {g.shape}, the point has shape {x.shape}"
        )
    if not (math.isfinite(f) and np.all(np.isfinite(g))):
        raise ValueError("minimize: the cost or gradient at the start point is not finite")
    gnorm = float(M.norm(x, g))
    history: dict[str, list[float]] = {
        "iteration": [],
        "cost": [],
        "gradient_norm": [],
        "step_size": [],
        "step_length": [],
        "time": [],
    }

    def record(k: int, alpha: float, length: float) -> None:
        history["iteration"].append(k)
        history["cost"].append(f)
        history["gradient_norm"].append(gnorm)
        history["step_size"].append(alpha)
        history["step_length"].append(length)
        history["time"].append(time.perf_counter() - start)

    def log(k: int) -> None:
        step = history["step_length"][-1]
        step_text = "-" if math.isnan(step) else f"{step:.3e}"
        print(f"{method} {k:>6d}  cost {f:.12e}  |grad| {gnorm:.3e}  step {step_text}")

    record(0, math.nan, math.nan)
    if verbose:
        log(0)

    # Every criterion is relative, so that none depends on the units of the cost (or, for
    # a fitting problem, of time): the gradient against the start's, decreases against
    # the cost or the problem's own estimate of its rounding noise (``cost_noise``).
    gradient_threshold = gradient_tolerance * gnorm
    near_stationary = STATIONARY_FRACTION * gnorm  # see the Returns section
    cost_noise = ev.cost_noise
    rounding_floor = ev.rounding_floor

    def gradient_reason() -> str:
        return (
            f"gradient norm {gnorm:.2g} ≤ {gradient_tolerance:.2g} × the start's "
            f"({gradient_threshold / max(gradient_tolerance, _TINY):.2g})"
        )

    def not_stationary(what: str) -> str:
        return (
            f"stalled, not converged: {what}, but the gradient norm {gnorm:.2g} is still "
            f"{gnorm / max(history['gradient_norm'][0], _TINY):.2g} of the start's -- a point "
            "where the cost is not smooth, or an inaccurate gradient"
        )

    k = 0
    converged = False
    reason = ""
    if gnorm <= gradient_threshold:
        converged, reason = True, gradient_reason()
    elif cost_noise is not None and abs(f) <= float(cost_noise(f)):
        converged, reason = True, f"the cost {f:.2g} is zero up to its rounding noise"
    elif callback is not None and callback(0, x, f, gnorm):
        reason = "callback"
    elif max_iterations == 0:
        reason = "maximum number of iterations 0 reached"
    elif max_time is not None and time.perf_counter() - start >= max_time:
        reason = f"maximum time {max_time:.3g} s reached"

    while not reason:
        step = solver.step(x, f, g, gnorm)
        if step is None:
            scale = max(abs(f), _TINY)
            floor = rounding_floor(f) / scale
            predicted = solver.predicted_decrease / scale
            costs = history["cost"]
            last = (costs[-2] - costs[-1]) / scale if len(costs) > 1 else math.inf
            # a tiny last decrease means the floor only where the gradient is small too:
            # at a kink the last steps also gain almost nothing
            stalled = last <= floor and gnorm <= near_stationary
            converged = predicted <= floor or stalled
            detail = f"gradient norm {gnorm:.2g}, predicted relative decrease {predicted:.2g}"
            if converged:
                which = "predicted" if predicted <= floor else f"last step's ({last:.2g})"
                found = (
                    "the next step's predicted decrease is below it"
                    if solver.model_at_floor
                    else "no step decreases it further"
                )
                reason = (
                    f"converged to the rounding floor of the cost: {found} "
                    f"({detail}; {which} relative decrease ≤ {floor:.2g})"
                )
            elif last <= floor:
                reason = not_stationary("no step decreases the cost any more")
            else:
                reason = f"line search failed: no decrease of the cost found ({detail})"
            if ev.last_error:
                reason += f"; last error at a trial point: {ev.last_error}"
            break
        if not step.cost <= f:  # the line searches guarantee this; keep it unconditional
            raise RuntimeError("minimize: internal error, a step increased the cost")
        try:
            length = float(M.dist(x, step.x))
        except ValueError:  # e.g. antipodal points: use the length of the step taken
            length = step.alpha * float(M.norm(x, step.eta))
        k += 1
        f_old = f
        x, f, g = step.x, step.cost, step.gradient
        gnorm = float(M.norm(x, g))
        record(k, step.alpha, length)
        change = abs(f_old - f)
        # a step that changes nothing is convergence only where little was promised
        smooth = solver.predicted_decrease <= rounding_floor(f_old) or gnorm <= near_stationary
        if gnorm <= gradient_threshold:
            converged, reason = True, gradient_reason()
        elif change <= cost_change_tolerance * max(abs(f_old), _TINY):
            relative = change / max(abs(f_old), _TINY)
            converged = smooth
            what = f"relative cost change {relative:.2g} ≤ {cost_change_tolerance:.2g}"
            reason = what if smooth else not_stationary(what)
        elif length <= step_tolerance:
            converged = smooth
            what = f"step length {length:.2g} ≤ {step_tolerance:.2g}"
            reason = what if smooth else not_stationary(what)
        elif callback is not None and callback(k, x, f, gnorm):
            reason = "callback"
        elif k >= max_iterations:
            reason = f"maximum number of iterations {max_iterations} reached"
        elif max_time is not None and time.perf_counter() - start >= max_time:
            reason = f"maximum time {max_time:.3g} s reached"
        if verbose and (k % log_every == 0 or reason):
            log(k)

    elapsed = time.perf_counter() - start
    if verbose:
        print(
            f"{method}: {'converged' if converged else 'stopped'} after {k} iterations "
            f"({elapsed:.3g} s): {reason}"
        )
    return SolverResult(
        x=x,
        cost=f,
        gradient_norm=gnorm,
        iterations=k,
        converged=converged,
        reason=reason,
        cost_evaluations=ev.cost_evaluations,
        gradient_evaluations=ev.gradient_evaluations,
        time=elapsed,
        method=method,
        history=history,
    )
