"""When to stop: the tolerances, the stopping tests and their reasons, the history, the result.

:class:`Criteria` holds the options of :func:`~casteljau.solvers.minimize` that
decide stopping; :class:`StoppingTest` applies them to one run, at the start, after
every accepted step and after a failed step, and returns a :class:`Stop` (converged
or not, and the reason) or ``None`` to go on.  :class:`History` records the
iterates' values; :class:`SolverResult` is what a run returns.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .evaluation import _Evaluator

_TINY = float(np.finfo(float).tiny)
# predicted relative decrease below which a failed line search counts as converged
# (the cost is at its rounding floor; see ``minimize``)
FLOOR_TOLERANCE = 1e-9
# gradient, relative to the start's, below which a step that changes nothing is convergence
# (above it, a kink of the cost or an inaccurate gradient: "stalled, not converged")
STATIONARY_FRACTION = 1e-3
#: Default Newton decrement, relative to the cost, at which a preconditioned problem has
#: converged (F - F* ≈ ½⟨g, Pg⟩ ≤ 1e-18 |F|), unless the decrement's own rounding floor is
#: higher: far below the cost's rounding, since the minimiser, not the cost, is the answer.
DECREMENT_TOLERANCE = 1e-15
#: Accepted steps without a new lowest Newton decrement after which a run has stalled.
STALLED_ITERATIONS = 50
#: Default gradient tolerance (relative to the start's) of problems without a preconditioner.
GRADIENT_TOLERANCE = 1e-9

Callback = Callable[[int, NDArray[np.float64], float, float], bool | None]


@dataclass
class SolverResult:
    """Outcome of :func:`minimize`: the point found, its cost, and why the solver stopped.

    Returned by :func:`minimize`, and kept as ``FitResult.solver`` by :func:`fit`.

    Attributes
    ----------
    x : ndarray
        Final iterate (the best point found: the cost never increases, up to its
        rounding noise in steps at the rounding floor).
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
        ``"step_length"`` (:math:`d(x_k, x_{k+1})`, NaN at 0), ``"floor"`` (whether the
        step was taken at the rounding floor of the cost, found by the slope alone) and
        ``"time"`` (seconds since start).

    See Also
    --------
    FitResult : What :func:`fit` returns, with this record as ``solver``.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> problem = casteljau.FittingProblem(casteljau.Sphere(2), data, lam=10.0, samples=101)
    >>> result = casteljau.minimize(problem, problem.initial_point(), max_iterations=3)
    >>> result.converged, result.iterations, result.reason
    (False, 3, 'maximum number of iterations 3 reached')
    >>> len(result.history["cost"])  # the start and 3 iterations
    4
    >>> result.history["cost"][0] > result.cost
    True
    """

    x: NDArray[np.float64]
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


class History:
    """Per iteration: cost, gradient norm, step size and length, seconds since ``start``."""

    KEYS = ("iteration", "cost", "gradient_norm", "step_size", "step_length", "floor", "time")

    def __init__(self, start: float):
        self.start = start
        self.data: dict[str, list[float]] = {key: [] for key in self.KEYS}

    def record(
        self, k: int, f: float, gnorm: float, alpha: float, length: float, floor: bool = False
    ) -> None:
        """Iteration ``k`` reached cost ``f``, gradient norm ``gnorm`` by the step ``alpha``
        of length ``length`` (NaN for both at the start), a step below the cost's rounding
        floor if ``floor`` (found by the slope alone; the cost may have risen by its noise)."""
        self.data["iteration"].append(k)
        self.data["cost"].append(f)
        self.data["gradient_norm"].append(gnorm)
        self.data["step_size"].append(alpha)
        self.data["step_length"].append(length)
        self.data["floor"].append(bool(floor))
        self.data["time"].append(time.perf_counter() - self.start)

    @property
    def previous_cost(self) -> float | None:
        """The cost before the last recorded step, ``None`` at the start."""
        costs = self.data["cost"]
        return costs[-2] if len(costs) > 1 else None

    def log(self, method: str) -> None:
        """Print the last recorded iteration (``verbose``)."""
        k = self.data["iteration"][-1]
        f = self.data["cost"][-1]
        gnorm = self.data["gradient_norm"][-1]
        step = self.data["step_length"][-1]
        step_text = "-" if math.isnan(step) else f"{step:.3e}"
        print(f"{method} {k:>6d}  cost {f:.12e}  |grad| {gnorm:.3e}  step {step_text}")


@dataclass(frozen=True)
class Stop:
    """The verdict of a stopping test: whether the run converged, and why it stops."""

    converged: bool
    reason: str


@dataclass
class Criteria:
    """The stopping options of :func:`~casteljau.solvers.minimize` (see there), checked."""

    max_iterations: int
    gradient_tolerance: float | None = None
    cost_change_tolerance: float = 1e-15
    step_tolerance: float = 1e-13
    max_time: float | None = None
    callback: Callback | None = None
    decrement_tolerance: float = DECREMENT_TOLERANCE

    def __post_init__(self) -> None:
        if int(self.max_iterations) < 0:
            raise ValueError(
                f"minimize: max_iterations must be non-negative, got {self.max_iterations}"
            )
        self.max_iterations = int(self.max_iterations)
        for name, value in (
            ("gradient_tolerance", self.gradient_tolerance or 0.0),
            ("decrement_tolerance", self.decrement_tolerance),
            ("cost_change_tolerance", self.cost_change_tolerance),
            ("step_tolerance", self.step_tolerance),
        ):
            if not value >= 0.0:
                raise ValueError(f"minimize: {name} must be non-negative, got {value}")
        if self.max_time is not None and not self.max_time >= 0.0:
            raise ValueError(f"minimize: max_time must be non-negative, got {self.max_time}")


class StoppingTest:
    """The stopping test of one run, from its start's gradient norm ``gnorm0``.

    Every criterion is relative, so that none depends on the units of the cost (or, for
    a fitting problem, of time): the gradient against the start's, decreases against
    the cost or the problem's own estimate of its rounding noise (``cost_noise``, through
    the evaluator ``ev``'s ``rounding_floor``).  ``start`` is the run's
    ``time.perf_counter()`` at the start, for ``max_time``.
    """

    def __init__(self, criteria: Criteria, ev: _Evaluator, gnorm0: float, start: float):
        self.criteria = criteria
        self.rounding_floor = ev.rounding_floor
        self.cost_noise = ev.cost_noise
        self.gnorm0 = gnorm0
        self.start = start
        # A preconditioned problem is converged by its Newton decrement (scale-free), unless
        # a gradient tolerance is asked for; others by the gradient relative to the start's.
        self.by_decrement = ev.has_decrement and criteria.gradient_tolerance is None
        self.decrement_floor = ev.decrement_floor() if self.by_decrement else 0.0
        tolerance = criteria.gradient_tolerance
        tolerance = GRADIENT_TOLERANCE if tolerance is None else tolerance
        self.gradient_tolerance = 0.0 if self.by_decrement else tolerance
        self.gradient_threshold = self.gradient_tolerance * gnorm0
        self.near_stationary = STATIONARY_FRACTION * gnorm0  # see minimize's Returns section
        self.best_decrement, self.best_cost, self.best_at = math.inf, math.inf, 0

    # -- the Newton decrement -----------------------------------------------------------

    def decrement_threshold(self, f: float) -> float:
        """The decrement below which the cost ``f`` is at its minimum: ``decrement_tolerance``
        relative to ``f``, or the decrement's own rounding floor if larger."""
        return max(self.criteria.decrement_tolerance * abs(f), self.decrement_floor, _TINY)

    def stationary(self, f: float, decrement: float | None) -> bool:
        r"""Whether the decrement (``None`` unless :attr:`by_decrement`) says converged: at
        most its threshold, or at most the cost itself where that is rounding noise (a sum
        of squares at zero: :math:`F - F_* \le F`)."""
        if decrement is None:
            return False
        if decrement <= self.decrement_threshold(f):
            return True
        return self.cost_noise is not None and abs(f) <= float(self.cost_noise(f))

    def decrement_reason(self, f: float, decrement: float) -> str:
        return (
            f"Newton decrement {decrement:.2g} ≤ {self.decrement_threshold(f):.2g} "
            f"({self.criteria.decrement_tolerance:.2g} × the cost, or its rounding floor)"
        )

    def not_at_minimum(self, what: str, f: float, decrement: float) -> str:
        return (
            f"stopped, not converged: {what}, but the Newton decrement {decrement:.2g} is above "
            f"{self.decrement_threshold(f):.2g}"
        )

    # -- the reasons ------------------------------------------------------------------

    def gradient_reason(self, gnorm: float) -> str:
        tolerance = self.gradient_tolerance
        return (
            f"gradient norm {gnorm:.2g} ≤ {tolerance:.2g} × the start's "
            f"({self.gradient_threshold / max(tolerance, _TINY):.2g})"
        )

    def not_stationary(self, what: str, gnorm: float) -> str:
        return (
            f"stalled, not converged: {what}, but the gradient norm {gnorm:.2g} is still "
            f"{gnorm / max(self.gnorm0, _TINY):.2g} of the start's -- a point "
            "where the cost is not smooth, or an inaccurate gradient"
        )

    def _limits(self, k: int, x: NDArray[np.float64], f: float, gnorm: float) -> Stop | None:
        """The callback, ``max_iterations`` and ``max_time``, in this order."""
        criteria = self.criteria
        if criteria.callback is not None and criteria.callback(k, x, f, gnorm):
            return Stop(False, "callback")
        if k >= criteria.max_iterations:
            return Stop(False, f"maximum number of iterations {criteria.max_iterations} reached")
        max_time = criteria.max_time
        if max_time is not None and time.perf_counter() - self.start >= max_time:
            return Stop(False, f"maximum time {max_time:.3g} s reached")
        return None

    # -- the tests --------------------------------------------------------------------

    def at_start(
        self, x: NDArray[np.float64], f: float, gnorm: float, decrement: float | None = None
    ) -> Stop | None:
        """Before the first step (iteration 0)."""
        if self.stationary(f, decrement):
            return Stop(True, self.decrement_reason(f, decrement))
        if gnorm <= self.gradient_threshold:
            return Stop(True, self.gradient_reason(gnorm))
        if self.cost_noise is not None and abs(f) <= float(self.cost_noise(f)):
            return Stop(True, f"the cost {f:.2g} is zero up to its rounding noise")
        return self._limits(0, x, f, gnorm)

    def after_step(
        self,
        k: int,
        x: NDArray[np.float64],
        f_old: float,
        f: float,
        gnorm: float,
        length: float,
        predicted_decrease: float,
        decrement: float | None = None,
    ) -> Stop | None:
        """After the accepted step ``k`` from cost ``f_old`` to ``(x, f)`` of length ``length``;
        ``predicted_decrease`` is the method's for that step, ``decrement`` the Newton
        decrement at ``x`` (``None`` unless :attr:`by_decrement`)."""
        criteria = self.criteria
        change = abs(f_old - f)
        if self.stationary(f, decrement):
            return Stop(True, self.decrement_reason(f, decrement))
        # a step that changes nothing is convergence only where little was promised
        smooth = predicted_decrease <= self.rounding_floor(f_old) or gnorm <= self.near_stationary
        if gnorm <= self.gradient_threshold:
            return Stop(True, self.gradient_reason(gnorm))
        if decrement is not None:
            # Small cost changes and short steps are expected below the cost's rounding
            # floor, where the decrement still falls: only a run where neither the cost
            # (beyond its rounding) nor the decrement has fallen for a while has stalled.
            if decrement < self.best_decrement:
                self.best_decrement, self.best_at = decrement, k
            if not math.isfinite(self.best_cost) or f < self.best_cost - self.rounding_floor(f):
                self.best_cost, self.best_at = f, k
            if k - self.best_at >= STALLED_ITERATIONS:
                what = (
                    f"neither the cost nor the Newton decrement fell in {STALLED_ITERATIONS} steps"
                )
                return Stop(False, self.not_at_minimum(what, f, decrement))
            return self._limits(k, x, f, gnorm)
        for what, met in (
            (
                f"relative cost change {change / max(abs(f_old), _TINY):.2g} ≤ "
                f"{criteria.cost_change_tolerance:.2g}",
                change <= criteria.cost_change_tolerance * max(abs(f_old), _TINY),
            ),
            (
                f"step length {length:.2g} ≤ {criteria.step_tolerance:.2g}",
                length <= criteria.step_tolerance,
            ),
        ):
            if met:
                return Stop(smooth, what if smooth else self.not_stationary(what, gnorm))
        return self._limits(k, x, f, gnorm)

    def after_failure(
        self,
        f: float,
        gnorm: float,
        previous_cost: float | None,
        predicted_decrease: float,
        model_at_floor: bool,
        last_error: str = "",
        decrement: float | None = None,
    ) -> Stop:
        """When the method found no step from cost ``f`` (see ``minimize``'s Returns).

        ``previous_cost`` is the cost before the last accepted step (``None`` at the
        start), ``predicted_decrease`` and ``model_at_floor`` the method's,
        ``last_error`` the last error at a trial point, and ``decrement`` the Newton
        decrement (``None`` unless :attr:`by_decrement`: then it alone decides).
        """
        if decrement is not None:
            what = (
                "the model's predicted decrease is at the rounding floor of the cost"
                if model_at_floor
                else "no step decreases the cost further"
            )
            if last_error and not model_at_floor:
                what += f" (last error at a trial point: {last_error})"
            if self.stationary(f, decrement):
                return Stop(True, self.decrement_reason(f, decrement) + f"; {what}")
            return Stop(False, self.not_at_minimum(what, f, decrement))
        scale = max(abs(f), _TINY)
        floor = self.rounding_floor(f) / scale
        predicted = predicted_decrease / scale
        last = (previous_cost - f) / scale if previous_cost is not None else math.inf
        # a tiny last decrease means the floor only where the gradient is small too:
        # at a kink the last steps also gain almost nothing
        stalled = last <= floor and gnorm <= self.near_stationary
        converged = predicted <= floor or stalled
        detail = f"gradient norm {gnorm:.2g}, predicted relative decrease {predicted:.2g}"
        if converged:
            which = "predicted" if predicted <= floor else f"last step's ({last:.2g})"
            found = (
                "the next step's predicted decrease is below it"
                if model_at_floor
                else "no step decreases it further"
            )
            reason = (
                f"converged to the rounding floor of the cost: {found} "
                f"({detail}; {which} relative decrease ≤ {floor:.2g})"
            )
        elif last <= floor:
            reason = self.not_stationary("no step decreases the cost any more", gnorm)
        else:
            reason = f"line search failed: no decrease of the cost found ({detail})"
        if last_error:
            reason += f"; last error at a trial point: {last_error}"
        return Stop(converged, reason)
