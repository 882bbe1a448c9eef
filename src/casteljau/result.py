"""What a fit returns (:class:`FitResult`), and one solve of a fitting problem into one.

:func:`solve` is the one place where a :class:`~casteljau.objective.FittingProblem` meets a
solver; :func:`casteljau.fit`, the choice of λ, the baselines and λ paths all call it, so
none of them needs to import another.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .curve import BezierCurve
from .manifolds.base import Array
from .objective import FittingProblem
from .solvers import SolverResult, minimize


@dataclass
class FitResult:
    """The outcome of :func:`fit` / :func:`interpolate`.

    Attributes
    ----------
    curve : BezierCurve
        The fitted C¹ composite Bézier curve (callable: ``curve(t)``).
    x : ndarray
        The optimal free control points (``problem.layout`` says which is which).
    cost : float
        :math:`F = A + \\tfrac\\lambda2\\sum_i w_i d(B(t_i), d_i)^2` at the optimum.
    acceleration : float
        The discrete mean squared acceleration :math:`A` at the optimum.
    data_term : float
        :math:`\\tfrac\\lambda2\\sum_i w_i d(B(t_i), d_i)^2` (0 for interpolation).
    iterations : int
        Solver iterations.
    converged : bool
        Whether a tolerance (not an iteration or time limit) stopped the solver.
    reason : str
        Why the solver stopped.
    history : dict
        Per-iteration records of the solver (cost, gradient norm, step size, time).
    gradient_norm : float
        Norm of the Riemannian gradient at the optimum.
    problem : FittingProblem
        The problem that was solved (for ``cost``, ``gradient``, warm starts).
    solver : SolverResult
        The solver's own record (evaluation counts, time).
    lam : float
        The λ of the fit (the chosen one for ``lam="gcv"`` or ``"cv"``).
    lam_search : LamSearch or None
        For ``lam="gcv"`` / ``"cv"``: every λ tried and its score
        (:class:`casteljau.lam_search.LamSearch`).
    """

    curve: BezierCurve
    x: Array
    cost: float
    acceleration: float
    data_term: float
    iterations: int
    converged: bool
    reason: str
    gradient_norm: float
    history: dict[str, list[float]] = field(repr=False)
    problem: FittingProblem = field(repr=False)
    solver: SolverResult = field(repr=False)
    lam: float | None = None
    lam_search: Any = field(default=None, repr=False)


def solve(
    problem: FittingProblem, x0: Array, solver: str = "lbfgs", time_axis=None, solver_options=None
) -> FitResult:
    """Minimise ``problem`` from ``x0`` and wrap the outcome as a :class:`FitResult`."""
    result = minimize(problem, x0, method=solver, **(solver_options or {}))
    acc, data_term = problem.parts(result.x)
    curve = problem.curve(result.x)
    curve.time_axis = time_axis
    return FitResult(
        curve=curve,
        x=result.x,
        cost=acc + data_term,
        acceleration=acc,
        data_term=data_term,
        iterations=result.iterations,
        converged=result.converged,
        reason=result.reason,
        gradient_norm=result.gradient_norm,
        history=result.history,
        problem=problem,
        solver=result,
        lam=problem.lam,
    )
