r"""What the methods share: the option handling and transport of :class:`_Method`, and
the Wolfe search, preconditioning and steepest-descent fallback of :class:`_WolfeMethod`.

The same transport along the accepted step carries L-BFGS pairs, CG directions and
old gradients to the new iterate.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from .evaluation import Array, _Evaluator
from .line_search import _Step, _wolfe
from .stopping import _TINY, FLOOR_TOLERANCE

# cosine below which a direction counts as "not a descent direction"
_DESCENT_COSINE = 1e-12
# below the cost's rounding floor, a step is accepted where the slope has fallen to this
# fraction of the start's, and found within this many evaluations
FLOOR_SLOPE = 0.5
FLOOR_EVALUATIONS = 10
# line-search evaluations allowed when the predicted decrease is already at the
# rounding floor of the cost (``FLOOR_TOLERANCE``)
_FLOOR_EVALUATIONS = 4


class _Method:
    r"""One method: ``step(x, f, g, gnorm)`` returns the accepted step or ``None``.

    An instance serves one run: it keeps what the method carries from step to step
    (L-BFGS pairs, the last CG direction) and is asked for one step at a time, from
    the current iterate ``x`` with its cost ``f``, gradient ``g`` and gradient norm
    ``gnorm`` -- by :func:`~casteljau.solvers.minimize` or by any other driver.
    After a step, ``predicted_decrease`` holds the largest first-order decrease
    :math:`\alpha_0|\varphi'(0)|` of the first trial steps it tried, and
    ``model_at_floor`` whether it declined to search because its model's predicted
    decrease is at the rounding floor of the cost; the stopping test reads both.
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

    def _floor_step(self, x, f, g, eta, alpha) -> _Step | None:
        r"""A step along ``eta`` below the cost's rounding floor, found by the slope alone.

        Where cost differences are rounding noise but the gradient is not (the usual case
        near a minimum: the gradient is accurate far below the cost's resolution), the
        line search drops the decrease test and looks for a zero of the slope
        :math:`\varphi'(\alpha) = \langle\operatorname{grad}F(\exp_x(\alpha\eta)),
        P_{0\to\alpha}\eta\rangle` (bracketing, then safeguarded secant steps): accepted
        where :math:`|\varphi'(\alpha)| \le` :data:`FLOOR_SLOPE` :math:`|\varphi'(0)|` and the
        cost has risen by no more than its rounding noise (Hager & Zhang's approximate
        Wolfe conditions).  From ``alpha`` (1: the model's step).  Only for problems with a
        Newton decrement, which then judges convergence; ``None`` otherwise, or when no
        such step is found in :data:`FLOOR_EVALUATIONS` evaluations.
        """
        ev, M = self.ev, self.M
        if g is None or not ev.has_decrement:
            return None
        slope0 = self._inner(x, g, eta)
        if not slope0 < 0.0:
            return None
        limit = f + ev.rounding_floor(f)
        lo, d_lo, hi, d_hi = 0.0, slope0, math.inf, math.nan
        a = alpha
        for _ in range(FLOOR_EVALUATIONS):
            y = ev.trial_point(x, a * eta)
            fy, gy = ev.trial_cost_and_gradient(y)
            if gy is None or not fy <= limit:  # too far: the cost rose beyond its noise
                hi, d_hi = a, math.nan
            else:
                d = float(M.inner(y, gy, M.transport_direction(x, a * eta, eta)))
                if abs(d) <= -FLOOR_SLOPE * slope0:
                    return _Step(a, eta, y, fy, gy, d, floor=True)
                if d < 0.0:
                    lo, d_lo = a, d
                else:
                    hi, d_hi = a, d
            if not math.isfinite(hi):
                a = 2.0 * a
                continue
            width = hi - lo
            a = 0.5 * (lo + hi)
            if math.isfinite(d_hi) and d_hi != d_lo:  # secant on the slope, kept inside
                secant = lo - d_lo * width / (d_hi - d_lo)
                a = min(max(secant, lo + 0.1 * width), hi - 0.1 * width)
        return None

    def _newton_floor_step(self, x, f, g) -> _Step | None:
        """:meth:`_floor_step` along the problem's preconditioned direction :math:`-Pg`."""
        if not self.ev.has_decrement:
            return None
        return self._floor_step(x, f, g, -self.ev.precondition(x, g), 1.0)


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

    def _search(
        self, x, f, eta, slope, alpha0, model: bool = False, g: Array | None = None
    ) -> _Step | None:
        self.predicted_decrease = max(self.predicted_decrease, -alpha0 * slope)
        evaluations = int(self.max_line_search_evaluations)
        at_floor = -alpha0 * slope <= FLOOR_TOLERANCE * max(abs(f), _TINY)
        if (
            model
            and self.ev.cost_noise is not None
            and -alpha0 * slope <= self.ev.rounding_floor(f)
        ):
            # A (quasi-)Newton model predicts a decrease at the rounding floor of a problem
            # that knows its noise (a fitting problem): the cost cannot tell a better point
            # any more, trials would only measure noise.  The gradient still can: a problem
            # with a Newton decrement takes the model's step if it shrinks the decrement.
            step = self._floor_step(x, f, g, eta, alpha0)
            if step is None:
                self.model_at_floor = True
            return step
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
            return self._search(x, f, -z, -self._inner(x, g, z), 1.0, model=True, g=g)
        if math.isfinite(scale) and scale > 0.0:
            alpha0 = scale
        else:
            alpha0 = min(1.0, self.initial_step_length / gnorm)
        return self._search(x, f, -g, -(gnorm**2), alpha0)
