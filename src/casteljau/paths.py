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

    Returned by :func:`fit_path`: per λ, the fit and the parts of its cost,
    :math:`F = A + \\tfrac\\lambda2\\sum_i w_i d(B(t_i), d_i)^2`, to plot the trade-off
    between smoothness and closeness to the data.

    Attributes
    ----------
    results : list of FitResult
        One fit per λ.
    lams, acceleration, data_term, cost : ndarray
        λ and, at each optimum, :math:`A`, the data term and :math:`F` (the trade-off of
        the paper's Fig. 9b).
    iterations : ndarray
        Solver iterations per fit.
    time : float
        Seconds for the whole path.

    See Also
    --------
    fit_path : Computes it.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> path = casteljau.fit_path(casteljau.Sphere(2), data, [1.0, 10.0], samples=101)
    >>> [type(r).__name__ for r in path.results]
    ['FitResult', 'FitResult']
    >>> bool(np.allclose(path.cost, path.acceleration + path.data_term))
    True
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
    r"""Fit the data for every λ of ``lams``, warm-started along the path.

    The λ are solved from the largest to the smallest (the large-λ optimum is close to the
    default start, and each smaller λ moves the curve a little further from the data);
    each fit starts from the previous optimum (or its extrapolation along the path) and
    stops by the same test as a cold fit (module docstring).  ``fit_kwargs`` are those of
    :func:`casteljau.fit` (``init`` is the start of the first, largest λ).

    Every fit minimises :math:`F = A + \frac\lambda2\sum_i w_i d(B(t_i), d_i)^2` as in
    :func:`fit`, with the same knots, degree and discretisation; a smaller λ gives a
    smoother curve farther from the data (the paper's Fig. 9).

    Parameters
    ----------
    manifold : Manifold
        Where the data live.
    data : array_like, shape ``(m, *point_shape)``
        Data points.
    lams : array_like
        The λ, finite and ≥ 0, in any order.
    t : array_like, shape ``(m,)``, optional
        Data times, as for :func:`fit`.
    **fit_kwargs
        Keywords of :func:`fit` other than ``lam`` (``degree``, ``samples``, ``knots``,
        ``weights``, ``solver``, solver options, ...).

    Returns
    -------
    PathResult
        ``results``, ``acceleration`` and ``data_term`` in the order of ``lams``.

    Raises
    ------
    ValueError
        For an empty ``lams``, a λ that is negative, NaN or infinite (use
        :func:`interpolate` for λ = ∞), and whatever :func:`fit` refuses.
    TypeError
        As for :func:`fit`.

    See Also
    --------
    fit : One λ.

    Examples
    --------
    The paper's Table 1 data on the sphere at three λ (its λ = 10 row: acceleration
    1.6592, cost 2.6497):

    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> path = casteljau.fit_path(casteljau.Sphere(2), data, [0.1, 1.0, 10.0], samples=101)
    >>> [round(float(a), 4) for a in path.acceleration]
    [0.001, 0.0773, 1.6592]
    >>> [round(float(f), 4) for f in path.cost]
    [0.0668, 0.59, 2.6497]
    >>> all(r.converged for r in path.results)
    True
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
