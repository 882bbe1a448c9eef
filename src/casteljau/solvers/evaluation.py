"""What a solver evaluates: the problem types and the counting evaluator.

A *problem* (:class:`ProblemLike`; :class:`Problem` is a plain container of that
shape) gives ``manifold``, ``cost``, ``gradient`` and optionally
``cost_and_gradient``.  :class:`_Evaluator` wraps one for a run: it counts cost and
gradient evaluations, evaluates trial points of the line searches quietly (a point
where the cost is undefined or not finite counts as infinitely expensive), and gives
the rounding floor of a cost value, below which a decrease is noise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..manifolds.base import Manifold
from .stopping import _TINY, FLOOR_TOLERANCE

Array = NDArray[np.float64]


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
        self._preconditioner = getattr(problem, "preconditioner", None)
        self._decrement_floor = getattr(problem, "decrement_floor", None)
        self.floor_tolerance = floor_tolerance
        self.cost_evaluations = 0
        self.gradient_evaluations = 0
        self.last_error = ""

    def rounding_floor(self, f: float) -> float:
        """Decrease below which a cost value ``f`` cannot be resolved: the problem's own
        ``cost_noise(f)`` where it has one, else ``floor_tolerance`` relative to ``f``."""
        if self.cost_noise is not None:
            return max(float(self.cost_noise(f)), _TINY)
        return max(self.floor_tolerance * abs(f), _TINY)

    @property
    def has_decrement(self) -> bool:
        """Whether the problem has a preconditioner, and so a Newton decrement."""
        return self._preconditioner is not None

    def precondition(self, x: Array, g: Array) -> Array:
        """:math:`Pg`, the problem's preconditioner applied to a gradient, as a tangent vector."""
        return self.manifold.to_tangent(x, np.asarray(self._preconditioner(x, g), dtype=float))

    def decrement(self, x: Array, g: Array) -> float:
        r"""The Newton decrement :math:`\tfrac12\langle g, Pg\rangle` of the problem's
        preconditioner ``P`` (an inverse Hessian): on a quadratic cost with the exact
        inverse, :math:`F(x) - F_*`."""
        return 0.5 * max(float(self.manifold.inner(x, g, self.precondition(x, g))), 0.0)

    def decrement_floor(self) -> float:
        """The decrement's own rounding floor (the problem's ``decrement_floor()``, else 0)."""
        return 0.0 if self._decrement_floor is None else float(self._decrement_floor())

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

    def start(self, x0: ArrayLike) -> tuple[Array, float, Array]:
        """The start point ``x0`` checked on the manifold, with its cost and gradient."""
        x = np.array(self.manifold.check_point(x0), dtype=float)
        f, g = self.cost_and_gradient(x)
        if g.shape != x.shape:
            raise ValueError(
                f"minimize: the gradient has shape {g.shape}, the point has shape {x.shape}"
            )
        if not (math.isfinite(f) and np.all(np.isfinite(g))):
            raise ValueError("minimize: the cost or gradient at the start point is not finite")
        return x, f, g
