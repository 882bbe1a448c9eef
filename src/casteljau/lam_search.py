r"""λ from the data: generalised and leave-one-out cross-validation (and k-fold), on the flat model.

The model :math:`F = A + \frac\lambda2\sum_i w_i d(B(t_i), d_i)^2` leaves λ to the user, and
its meaning depends on the unit of time (:math:`A` scales as time⁻³).  This module chooses
it from the data, in a way that does not depend on that unit.

The criteria (R's ``smooth.spline`` definitions)
------------------------------------------------

With :math:`r_i = d(B_\lambda(t_i), d_i)` at every input point (points that share a time,
merged into one data point of the fit, keep their own residual, so the scatter within a
tie counts), :math:`W = \sum_i w_i`, :math:`m_+` the number of points with :math:`w_i > 0`
and the leverages :math:`S_{kk}` of the flat model (:mod:`casteljau.influence`; a merged
point's leverage is shared among its members in proportion to their weights,
:math:`s_i = S_{kk} w_i/\bar w_k = \lambda w_i e_k^\top H^{-1} e_k`):

.. math::

    \operatorname{GCV}(\lambda) = \frac{\sum_i w_i r_i^2 / W}{(1 - \operatorname{tr}S/m_+)^2},
    \qquad
    \operatorname{CV}(\lambda) = \frac1W\sum_i w_i\Big(\frac{r_i}{1 - s_i}\Big)^2 .

On ℝⁿ both are exact: the same as ``smooth.spline(..., all.knots=TRUE)`` computes (GCV
also as ``scipy.interpolate.make_smoothing_spline(lam=None)`` with unit weights), and CV is
the exact leave-one-out error of a linear smoother.  With ``folds=k``, ``"cv"`` is k-fold
cross-validation instead: the interior distinct times in ``k`` folds drawn with
``numpy.random.default_rng(random_state)``, each scored by the weighted mean squared
distance of its points to the fit without them.

The search, on the flat model
-----------------------------

A criterion is evaluated without solving the nonlinear problem: at the current point ``x``
(first the default start, then each fit), the flat model predicts the fit at any λ by one
preconditioned Newton step,
:math:`x(\lambda) = \exp_x\big(-P_\lambda(\operatorname{grad}A + \lambda\operatorname{grad}D)\big)`,
with :math:`P_\lambda` the banded inverse flat Hessian; the residuals are those of
:math:`x(\lambda)`, the leverages those of :math:`H(\lambda)`.  On ℝⁿ that step is exact, so
the criterion is too; on a manifold it is the criterion of the problem linearised at ``x``.
Each λ costs one banded factorisation, one solve and one evaluation of the curve at the
data times -- with the default knots (a knot at every datum) only the exponential map at
the junctions, which are the curve there; the whole predicted point is mapped only for the
λ a pass chooses.

The criterion is evaluated at :data:`GRID_PER_DECADE` values per decade over the whole
admissible range -- from where :math:`\operatorname{tr}S` is within 0.05 of 2 (the straight
lines the acceleration does not see) to where it is :data:`INTERPOLATION_MARGIN` below its
upper limit (the number of distinct data times; closer to interpolation the criterion is
0/0) -- in decades of the problem's own scale
:math:`\lambda_0 = \operatorname{median}\operatorname{diag}H_A/\operatorname{median}
\operatorname{diag}H_D` (over their nonzero entries),
which scales as time⁻³, so that the same λ/λ₀ are tried in any unit of time.  Bounded
Brent then refines around every local minimum of the grid that scores within
:data:`BASIN_MARGIN` of the best, and the choice is the best λ evaluated: never one that
scores worse than another λ tried (up to the criterion's rounding, :data:`SCORE_TIES`).
Then the problem is solved at that λ (one nonlinear fit, from the predicted point or the
current one, whichever costs less), linearised again at the fit, and searched again,
until a search keeps the last fit's λ (or moves it by less than :data:`LAM_TOLERANCE`
decades: one more fit there) or after :data:`MAX_FITS` fits.  On ℝⁿ that is one or two
fits; on S² and SO(3) three to five (the first search, at the default start, is far off).
A fit that does not converge where the previous one did ends the search with the previous
one (its table is then that of the search that left it).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .influence import Influence
from .manifolds.base import Array
from .objective import FittingProblem
from .preconditioner import FlatModel, FlatPreconditioner
from .result import FitResult, solve
from .validation import check_count

#: The automatic choices of ``fit(lam=...)``.
LAM_CHOICES = ("gcv", "cv")

#: Values of the criterion per decade of λ on the first pass over the admissible range.
GRID_PER_DECADE = 2

#: Local minima of the grid within this fraction of the best are all refined.
BASIN_MARGIN = 0.05

#: Absolute tolerance of the Brent refinement, in decades of λ.
SEARCH_XATOL = 1e-5

#: Scores closer than this (relative) are equal: the criterion's rounding.
SCORE_TIES = 1e-10

#: The search ends when the choice moves by less than this many decades between two fits.
LAM_TOLERANCE = 1e-2

#: A fit whose own criterion is this much (relative) above another fit's is not returned.
ACTUAL_MARGIN = 1e-3

#: At most this many nonlinear fits per choice of λ.
MAX_FITS = 5

#: Limits of the bracket, in decades around the problem's own scale λ₀.
BRACKET_DECADES = 20

#: The admissible range ends where tr S is this far below its upper limit.
INTERPOLATION_MARGIN = 0.5

#: Fewest distinct data times for which the data can choose λ (R's smooth.spline: 4).
MIN_DISTINCT_TIMES = 4


def check_lam_choice(lam: str) -> str:
    """The name of an automatic choice of λ, or ``ValueError`` naming ``lam`` and the choices."""
    key = lam.strip().lower()
    if key not in LAM_CHOICES:
        raise ValueError(
            f"lam must be a number ≥ 0, numpy.inf, or one of "
            f"{', '.join(repr(c) for c in LAM_CHOICES)}; got {lam!r}"
        )
    return key


@dataclass
class LamSearch:
    r"""The search behind an automatic λ (``FitResult.lam_search``).

    ``fit(..., lam="gcv")`` (the default) or ``lam="cv"`` chooses λ by minimising a
    criterion over λ on the flat model of the problem, R's ``smooth.spline``
    definitions: with the residuals :math:`r_i = d(B_\lambda(t_i), d_i)`,
    :math:`W = \sum_i w_i`, :math:`m_+` the number of points of positive weight and the
    leverages :math:`s_i` of the influence matrix :math:`S(\lambda)`,

    .. math::

        \operatorname{GCV}(\lambda) = \frac{\sum_i w_i r_i^2 / W}
            {\bigl(1 - \operatorname{tr}S(\lambda)/m_+\bigr)^2},
        \qquad
        \operatorname{CV}(\lambda) = \frac1W\sum_i w_i\Bigl(\frac{r_i}{1 - s_i}\Bigr)^2

    (see :mod:`casteljau.lam_search` for the search and k-fold CV).  Both are exact on
    :math:`\mathbb R^n`; the choice does not depend on the unit of time (λ itself
    scales as time⁻³).

    Attributes
    ----------
    method : str
        ``"gcv"`` or ``"cv"``.
    lams, scores, traces : ndarray
        Every λ the last pass evaluated, in the order evaluated, its criterion (GCV, or
        the cross-validated mean squared distance) on the flat model linearised at the
        last fit, and :math:`\\operatorname{tr}S(\\lambda)`.
    bounds : tuple of float
        The admissible range of λ searched.
    scale : float
        The problem's own scale λ₀ (time⁻³).
    fits : int
        Nonlinear fits solved (every one at a chosen λ).
    passes : int
        Searches over the flat model (one per linearisation point).
    choices : ndarray
        The λ chosen by each pass.
    score : float
        The criterion at the final fit itself (its actual residuals).
    time : float
        Seconds spent choosing λ, the fits included.
    folds : int or None
        Folds of k-fold CV (``None``: leave-one-out, or GCV).

    See Also
    --------
    fit : ``lam="gcv"`` or ``"cv"``.
    influence_trace : :math:`\operatorname{tr}S(\lambda)` of a problem.

    Examples
    --------
    Noisy samples of a sine on the line; GCV chooses λ, and with the times in other
    units (here × 24) it chooses the same curve, λ scaled by :math:`24^{-3}`:

    >>> import numpy as np, casteljau
    >>> rng = np.random.default_rng(1)
    >>> t = np.linspace(0, 1, 25)
    >>> y = np.sin(2 * np.pi * t) + 0.3 * rng.standard_normal(25)
    >>> result = casteljau.fit(casteljau.Euclidean(1), y[:, None], t)
    >>> search = result.lam_search
    >>> search.method, search.folds
    ('gcv', None)
    >>> bool(search.bounds[0] < result.lam < search.bounds[1])
    True
    >>> bool(np.isclose(search.score, search.scores.min()))  # the best λ tried
    True
    >>> hours = casteljau.fit(casteljau.Euclidean(1), y[:, None], 24 * t)
    >>> round(hours.lam / result.lam * 24**3, 6)
    1.0
    >>> bool(np.allclose(hours.curve(24 * t), result.curve(t)))
    True
    """

    method: str
    lams: Array
    scores: Array
    traces: Array
    bounds: tuple[float, float]
    scale: float
    fits: int
    passes: int
    choices: Array
    score: float
    time: float
    folds: int | None = None

    def table(self) -> Array:
        """``(λ, score)`` rows of the last pass, sorted by λ."""
        order = np.argsort(self.lams)
        return np.column_stack([self.lams[order], self.scores[order]])


# -- the criteria on the flat model ----------------------------------------------------


class _Criterion:
    """GCV or cross-validation of one problem, on its flat model linearised at a point."""

    def __init__(self, problem: FittingProblem, method: str, folds: int | None, random_state):
        self.problem = problem
        self.method = method
        self.influence = Influence(problem.flat_model)
        model = problem.flat_model
        # medians over the coordinates each term touches, not means: a few very short
        # segments (weights ∝ h⁻³) must not move it
        acceleration, data = model.acceleration_band[-1], model.data_band[-1]
        self.scale = float(
            np.median(acceleration[acceleration > 0]) / max(np.median(data[data > 0]), 1e-300)
        )
        w_in = np.asarray(problem.input_weights, dtype=float)
        self.input_weights = w_in
        self.total_weight = float(np.sum(w_in))
        self.count = int(np.count_nonzero(w_in > 0))
        self.upper = float(min(model.data_sites, model.n_y))
        self.folds = None if folds is None else _folds(len(problem.t), folds, random_state)
        if self.folds is not None:
            self.fold_models = []
            for held in self.folds:
                weights = np.array(problem.weights, dtype=float)
                weights[held] = 0.0
                self.fold_models.append((held, weights, _with_weights(problem, weights)))
        self.at: Array | None = None

    # the point the flat model is linearised at, with the gradients of A and D there
    def linearise(self, x: Array) -> None:
        if x is self.at:  # already (k-fold's actual() linearises at the fit it scores)
            return
        p = self.problem
        self.at = x
        self.grad_acc, self.grad_data = p.gradient_parts(x)
        if self.folds is not None:
            self.fold_grads = [p.gradient_parts(x, w)[1] for _, w, _ in self.fold_models]

    def _step(self, flat: FlatPreconditioner, lam: float, grad_data: Array) -> Array:
        """The flat model's Newton step at λ from the linearisation point (a tangent vector
        at every free point): the prediction is :meth:`point` of it."""
        return -flat.apply(self.problem.base, self.at, self.grad_acc + lam * grad_data)

    def point(self, step: Array) -> Array:
        """The predicted free points :math:`\\exp_x(\\mathrm{step})` of a :meth:`_step`."""
        return self.problem.manifold.exp(self.at, step)

    def _residuals(self, step: Array) -> Array:
        """The residuals at every input point of the prediction ``exp_x(step)``."""
        return self.problem._residuals_unchecked(self.at, step)

    def trace(self, lam: float) -> float:
        return self.influence.trace(lam)

    def __call__(self, lam: float) -> tuple[float, float, Array]:
        """``(score, tr S, step)`` at λ, the prediction being :meth:`point` of the step; the
        score is ∞ where the prediction leaves the domain (a Newton step far out on a
        non-compact manifold)."""
        with np.errstate(over="ignore", invalid="ignore"):
            try:
                score, trace, step = self._evaluate(lam)
            except (ValueError, np.linalg.LinAlgError):
                return np.inf, np.nan, np.zeros_like(self.at)
        return (score if np.isfinite(score) else np.inf), trace, step

    def _evaluate(self, lam: float) -> tuple[float, float, Array]:
        p = self.problem
        flat = FlatPreconditioner(p.flat_model, lam)
        leverage = self.influence.leverages(lam, flat.factor)
        trace = float(np.sum(leverage))
        step = self._step(flat, lam, self.grad_data)
        if self.folds is None:
            return self._score(lam, leverage, self._residuals(step)), trace, step
        w = self.input_weights
        err, weight = 0.0, 0.0
        for (held, _, model), grad_data in zip(self.fold_models, self.fold_grads, strict=True):
            fold_step = self._step(FlatPreconditioner(model, lam), lam, grad_data)
            members = np.isin(p.input_index, held)
            r = self._residuals(fold_step)[members]
            err += float(np.sum(w[members] * r**2))
            weight += float(np.sum(w[members]))
        return err / max(weight, 1e-300), trace, step

    def actual(self, result: FitResult) -> float:
        """The criterion at a fit itself: its own residuals (k-fold: the flat model's
        held-out fits, linearised at it)."""
        if self.folds is not None:
            self.linearise(result.x)
            return self(result.lam)[0]
        leverage = self.influence.leverages(result.lam)
        return self._score(result.lam, leverage, self.problem.residuals(result.x))

    def _score(self, lam: float, leverage: Array, r: Array) -> float:
        """GCV or leave-one-out CV (module docstring) from the merged points' leverages
        and the residuals ``r`` of every input point."""
        p, w = self.problem, self.input_weights
        if self.method == "gcv":
            denominator = max(1.0 - float(np.sum(leverage)) / self.count, 1e-12) ** 2
            return float(np.sum(w * r**2)) / self.total_weight / denominator
        # R's cv=TRUE: each point's share of its merged point's leverage
        q = leverage / (lam * p.weights)  # e_kᵀH⁻¹e_k of every merged point
        share = lam * w * q[p.input_index]
        return float(np.sum(w * (r / np.maximum(1.0 - share, 1e-12)) ** 2)) / self.total_weight

    def bracket(self) -> tuple[float, float]:
        """Decades ``(lo, hi)`` of λ/λ₀: from tr S ≈ 2 to tr S = its upper limit − margin."""
        lower = min(2.0, self.upper) + 0.05
        upper = self.upper - INTERPOLATION_MARGIN
        lo = 0
        while lo > -BRACKET_DECADES and self.trace(self.scale * 10.0**lo) > lower:
            lo -= 1
        hi = 0
        while hi < BRACKET_DECADES and self.trace(self.scale * 10.0**hi) < upper:
            hi += 1
        if hi > lo + 1:  # the decade where tr S crosses the margin: cut it there
            hi = _crossing(lambda s: self.trace(self.scale * 10.0**s) - upper, hi - 1.0, hi)
        return float(lo), float(max(hi, lo + 1))


def _crossing(f: Callable[[float], float], a: float, b: float) -> float:
    """Where the increasing ``f`` crosses 0 in ``[a, b]`` (bisection, to 0.01)."""
    if f(b) <= 0:
        return b
    while b - a > 0.01:
        mid = 0.5 * (a + b)
        if f(mid) < 0:
            a = mid
        else:
            b = mid
    return a


def _with_weights(problem: FittingProblem, weights: Array):
    """The flat model of ``problem`` with other data weights (a fold held out)."""
    return FlatModel(problem.layout, problem._segment, problem._u, problem.rule, weights)


def _folds(m: int, folds: int, random_state: int | None) -> list[Array]:
    """Held-out index sets: the interior points ``1 … m-2``, permuted, in ``folds`` parts."""
    folds = check_count("folds", folds, 2)
    if m - 2 < folds:
        raise ValueError(
            f"folds = {folds} needs at least {folds + 2} distinct data times (the first and "
            f"last are never held out), got {m}"
        )
    order = np.random.default_rng(random_state).permutation(np.arange(1, m - 1))
    return [np.sort(part) for part in np.array_split(order, folds)]


def _search(criterion: _Criterion, lo: float, hi: float, current: float | None = None):
    """One pass over the admissible range: grid, then Brent around the best grid value.

    Returns ``(best, tried)`` with ``tried`` the ``(s, score, tr S, step)`` of every λ
    evaluated (in decades ``s`` of λ/λ₀) and ``best`` the entry of the lowest score; the
    decade ``current`` (the last fit's) is evaluated too, and kept as the best where no
    other scores lower by more than the criterion's rounding (:data:`SCORE_TIES`).
    """
    from scipy.optimize import minimize_scalar  # here: it imports much of scipy

    tried: list[tuple[float, float, float, Array]] = []

    def score(s: float) -> float:
        value, trace, step = criterion(criterion.scale * 10.0**s)
        tried.append((s, value, trace, step))
        return value

    count = max(2, int(np.ceil((hi - lo) * GRID_PER_DECADE)) + 1)
    grid = np.linspace(lo, hi, count)
    values = np.array([score(float(s)) for s in grid])
    step = grid[1] - grid[0]
    # every local minimum of the grid that comes near the best one is refined: two basins
    # can score alike, and the coarse grid need not rank them right
    padded = np.concatenate([[np.inf], values, [np.inf]])
    minima = np.flatnonzero((values <= padded[:-2]) & (values <= padded[2:]))
    for k in minima[values[minima] <= np.min(values) * (1.0 + BASIN_MARGIN)]:
        around = (float(max(lo, grid[k] - step)), float(min(hi, grid[k] + step)))
        minimize_scalar(score, bounds=around, method="bounded", options={"xatol": SEARCH_XATOL})
    best = min(tried, key=lambda entry: entry[1])
    if current is not None:
        score(current)
        if tried[-1][1] <= best[1] * (1.0 + SCORE_TIES):
            best = tried[-1]
    return best, tried


def select_lam(
    problem: FittingProblem,
    x0: Array | None,
    method: str,
    *,
    solver: str = "lbfgs",
    time_axis=None,
    folds: int | None = None,
    random_state: int | None = 0,
    **options: Any,
) -> FitResult:
    """λ by GCV or cross-validation for ``problem`` (its own λ is ignored); the fit at it,
    from ``x0`` (``None``: a curve through the data, ``initial_point(tangent=False)``).

    Called by :func:`casteljau.fit` for ``lam="gcv"`` and ``lam="cv"`` (module docstring);
    the result has ``lam`` (the choice) and ``lam_search`` (a :class:`LamSearch`).
    """
    method = check_lam_choice(method)
    if problem.interpolation:
        raise ValueError("an automatic lam needs data to weigh (not interpolation)")
    if len(problem.t) < MIN_DISTINCT_TIMES:
        raise ValueError(
            f"lam={method!r} needs at least {MIN_DISTINCT_TIMES} distinct data times (as R's "
            f"smooth.spline), got {len(problem.t)}: give lam a number (or numpy.inf to "
            "interpolate)"
        )
    begin = time.perf_counter()
    criterion = _Criterion(problem, method, folds if method == "cv" else None, random_state)
    lo, hi = criterion.bracket()
    if x0 is None:
        # a curve through the data: a start that depends on no λ (nor on the unit of time),
        # and from which the flat model's first pass is well conditioned
        x0 = problem.initial_point(tangent=False)
    x, result, choices, fits = x0, None, [], 0
    tried: list = []
    # every fit: its actual criterion, and the last pass that evaluated its λ (its table)
    fitted: list[list] = []
    while True:
        criterion.linearise(x)
        current = None if result is None else float(np.log10(result.lam / criterion.scale))
        best, tried = _search(criterion, lo, hi, current)
        if fitted:  # linearised at the last fit, this pass evaluated its λ too
            fitted[-1][2] = tried
        s, x_pred = best[0], criterion.point(best[3])
        lam = criterion.scale * 10.0**s
        choices.append(lam)
        confirmed = result is not None and abs(np.log10(lam / result.lam)) < LAM_TOLERANCE
        if result is not None and (lam == result.lam or fits == MAX_FITS):
            break
        # the fit at the best λ of this pass; when the pass confirms the last fit's λ (its
        # own linearisation), this last fit starts at its optimum and moves only a little
        fit_problem = problem.with_lam(lam)
        # the flat prediction far from the linearisation point can be poor (a curved
        # problem, or a gradient that is rounding noise): start from the better point
        start = x_pred if _cheaper(fit_problem, x_pred, x) else x
        attempt = solve(fit_problem, start, solver, time_axis, options)
        fits += 1
        if result is not None and result.converged and not attempt.converged:
            # the flat model led where the problem itself does not solve (a degree-2 chain
            # at the cut locus): keep the last fit that converged, with its own search
            break
        result, x = attempt, attempt.x
        fitted.append([criterion.actual(result), result, tried])
        if confirmed:
            break
    # The flat model far from its linearisation point can mislead a pass (an ill-conditioned
    # step towards the straight lines): the last fit unless another one's own residuals
    # score better by more than the linearisation's accuracy (ACTUAL_MARGIN).
    best_actual = min(entry[0] for entry in fitted)
    actual, result, tried = next(
        entry for entry in reversed(fitted) if entry[0] <= best_actual * (1.0 + ACTUAL_MARGIN)
    )
    result.lam_search = LamSearch(
        method=method,
        lams=np.array([criterion.scale * 10.0 ** entry[0] for entry in tried]),
        scores=np.array([entry[1] for entry in tried]),
        traces=np.array([entry[2] for entry in tried]),
        bounds=(criterion.scale * 10.0**lo, criterion.scale * 10.0**hi),
        scale=criterion.scale,
        fits=fits,
        passes=len(choices),
        choices=np.array(choices),
        score=actual,
        time=time.perf_counter() - begin,
        folds=None if criterion.folds is None else len(criterion.folds),
    )
    return result


def _cheaper(problem: FittingProblem, a: Array, b: Array) -> bool:
    """Whether ``a`` costs no more than ``b`` (a point where the cost fails costs ∞)."""
    costs = []
    for x in (a, b):
        try:
            costs.append(problem._cost_unchecked(x))
        except ValueError:
            costs.append(np.inf)
    return bool(costs[0] <= costs[1])
