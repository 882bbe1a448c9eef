r"""The line searches: backtracking Armijo, and strong Wolfe with cubic interpolation.

Both run along the retraction curve :math:`\gamma(\alpha) = \exp_x(\alpha\eta)` and
return the accepted :class:`_Step` (point, cost, gradient) or ``None``.  The slope
:math:`\varphi'(\alpha) = \langle\operatorname{grad}F(\gamma(\alpha)),
P_{0\to\alpha}\eta\rangle` uses the parallel transport of :math:`\eta` along the curve
itself (``transport_direction(x, αη, η)``), exact for every step length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..manifolds.base import Manifold
from .evaluation import Array, _Evaluator

_EPS = float(np.finfo(float).eps)
# relative cost change below which the Armijo test is rounding noise (Hager–Zhang)
_APPROXIMATE_WOLFE = 1e-10


@dataclass
class _Step:
    """An accepted step :math:`x_+ = \\exp_x(\\alpha\\eta)` with its cost and gradient."""

    alpha: float
    eta: Array
    x: Array
    cost: float
    gradient: Array
    slope: float = math.nan  # φ'(α), when known
    #: taken below the cost's rounding floor, accepted by the Newton decrement (the cost
    #: may then have risen by at most its rounding noise)
    floor: bool = False

    def length(self, manifold: Manifold, x: Array) -> float:
        r""":math:`d(x, x_+)`, or :math:`\alpha\|\eta\|_x` where the distance is undefined
        (e.g. antipodal points on a sphere)."""
        try:
            return float(manifold.dist(x, self.x))
        except ValueError:  # use the length of the step taken
            return self.alpha * float(manifold.norm(x, self.eta))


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
