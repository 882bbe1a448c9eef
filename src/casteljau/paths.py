r"""λ paths: fits for a sequence of λ, each warm-started from the previous optimum.

Fits for a sequence of λ, from the largest to the smallest, each started from the previous
optimum (same knots and degree, so the free points carry over unchanged) or its
extrapolation along the path.  Every fit stops by the same scale-free test as a cold one
(the Newton decrement relative to the cost, :func:`casteljau.solvers.minimize`), so warm
fits are as accurate as cold ones, only cheaper.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .fit import fit
from .manifolds.base import Array, Manifold
from .objective import FittingProblem
from .result import FitResult, solve


@dataclass
class PathResult:
    """The fits of :func:`fit_path`, in the order of the λ given.

    Attributes
    ----------
    results : list of FitResult
    lams, acceleration, data_term, cost : ndarray
        λ and, at each optimum, :math:`A`, the data term and :math:`F` (the trade-off of
        the paper's Fig. 9b).
    iterations : ndarray
        Solver iterations per fit.
    time : float
        Seconds for the whole path.
    """

    results: list[FitResult] = field(repr=False)
    lams: Array
    acceleration: Array
    data_term: Array
    cost: Array
    iterations: Array
    time: float


def _predict(problem: FittingProblem, solved: list[tuple[float, Array]]) -> Array:
    r"""A start for ``problem`` from the last two optima of the path.

    The last optimum, or the geodesic through the last two extrapolated linearly in λ
    (right near λ = 0, where the optimum is smooth in λ) or in log λ, whichever has the
    lowest cost.
    """
    lam, x1 = solved[-1]
    if len(solved) < 2:
        return x1
    lam0, x0 = solved[-2]
    candidates = [x1]
    M = problem.manifold
    for a, b, c in ((lam0, lam, problem.lam), (np.log(lam0), np.log(lam), np.log(problem.lam))):
        if np.isfinite(a) and np.isfinite(c) and a != b:
            step = (c - a) / (b - a)
            if 1.0 < step <= 4.0:
                candidates.append(M.geodesic(x0, x1, step))
    best, best_cost = x1, np.inf
    for x in candidates:
        try:
            cost = problem._cost_unchecked(x)
        except ValueError:  # off the domain (cut locus, breakdown)
            continue
        if cost < best_cost:
            best, best_cost = x, cost
    return best


def fit_path(
    manifold: Manifold,
    data: ArrayLike,
    lams: ArrayLike,
    t: ArrayLike | None = None,
    **fit_kwargs: Any,
) -> PathResult:
    r"""Fits for every λ of ``lams``, warm-started along the path.

    The λ are solved from the largest to the smallest (the large-λ optimum is close to the
    default start, and each smaller λ moves the curve a little further from the data);
    each fit starts from the previous optimum (or its extrapolation along the path) and
    stops by the same test as a cold fit (module docstring).  ``fit_kwargs`` are those of
    :func:`casteljau.fit` (``init`` is the start of the first, largest λ).

    Returns
    -------
    PathResult
        ``results``, ``acceleration`` and ``data_term`` in the order of ``lams``.
    """
    begin = time.perf_counter()
    values = np.asarray(lams, dtype=float).ravel()
    if values.size == 0:
        raise ValueError("lams must hold at least one λ")
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ValueError(
            f"lams must be finite and ≥ 0 (interpolation, lam = inf, has other free "
            f"points: use interpolate), got {values}"
        )
    order = np.argsort(-values, kind="stable")
    first = fit(manifold, data, t, lam=float(values[order[0]]), **fit_kwargs)
    own = {"degree", "samples", "panels", "init", "knots", "segments", "weights"}
    own |= {"time_unit", "scalar_first", "solver", "folds", "random_state"}
    options = {k: v for k, v in fit_kwargs.items() if k not in own}
    solver = fit_kwargs.get("solver", "lbfgs")
    problem = first.problem
    results: list[FitResult | None] = [None] * len(values)
    results[order[0]] = first
    solved = [(float(values[order[0]]), first.x)]
    for i in order[1:]:
        problem_i = problem.with_lam(float(values[i]))
        result = solve(
            problem_i, _predict(problem_i, solved), solver, first.curve.time_axis, options
        )
        results[i] = result
        solved.append((problem_i.lam, result.x))
    return PathResult(
        results=results,
        lams=values,
        acceleration=np.array([r.acceleration for r in results]),
        data_term=np.array([r.data_term for r in results]),
        cost=np.array([r.cost for r in results]),
        iterations=np.array([r.iterations for r in results]),
        time=time.perf_counter() - begin,
    )
