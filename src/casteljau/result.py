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
    """The outcome of :func:`fit` / :func:`interpolate`: the curve, its cost, the solver's record.

    Returned, not built by hand.  ``cost`` is the objective of the paper's eq. (22),

    .. math::

        F = A + \\frac\\lambda2 \\sum_i w_i\\, d\\bigl(B(t_i), d_i\\bigr)^2,

    split into ``acceleration`` (:math:`A`, see :func:`acceleration`) and
    ``data_term``.  A result can be saved (:func:`save`) and used as the start of
    another fit (``fit(..., init=result)``).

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

    See Also
    --------
    SavedResult : What :func:`load` returns for a saved result.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> result = casteljau.fit(casteljau.Sphere(2), data, lam=10.0, samples=101)
    >>> result.converged, result.lam
    (True, 10.0)
    >>> bool(np.isclose(result.cost, result.acceleration + result.data_term))
    True
    >>> result.x.shape  # M = n(K-1) + 2 = 8 free control points on the sphere
    (8, 3)
    >>> result.history["cost"][0] > result.cost  # the solver went downhill
    True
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


@dataclass
class SavedResult:
    """A fit result read back by :func:`casteljau.load` (from a saved :class:`FitResult`).

    Returned by :func:`load`, not built by hand.  It holds what the file records: the
    curve, λ, the cost and its parts, the solver's outcome and the fit's options; the
    problem and the solver's history are not saved.
    For backward compatibility (``load`` returned the bare curve before) it behaves as
    its curve where a curve is asked for: calling it evaluates the curve, and the
    curve's attributes (``knots``, ``control_points``, ``manifold``, ``derivative``,
    ``time_axis``, ...) are read through.

    Attributes
    ----------
    curve : BezierCurve
        The fitted curve.
    lam : float or None
        The λ of the fit (``numpy.inf`` for interpolation).
    cost, acceleration, data_term, gradient_norm : float or None
        As in :class:`FitResult`.
    iterations : int or None
    converged : bool or None
    reason : str or None
    options : dict
        The fit's options: ``degree``, ``samples``, ``solver``, ``interpolation``,
        ``data_points``.
    summary : dict
        Everything the file's summary holds (what ``load(..., summary=True)`` returns).

    See Also
    --------
    load : Returns it.
    FitResult : What was saved.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> result = casteljau.interpolate(casteljau.Sphere(2), data, samples=101)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = casteljau.save(result, pathlib.Path(folder) / "fit.npz")
    ...     saved = casteljau.load(path)
    >>> type(saved).__name__, saved.lam, saved.options["interpolation"]
    ('SavedResult', inf, True)
    >>> round(saved.acceleration, 4)
    4.1339
    >>> saved.domain, saved(0.0)  # read through to the curve
    ((0.0, 3.0), array([0., 0., 1.]))
    >>> refit = casteljau.fit(casteljau.Sphere(2), data, lam=10.0, samples=101, init=saved)
    >>> round(refit.cost, 4)
    2.6497
    """

    curve: BezierCurve
    lam: float | None
    cost: float | None
    acceleration: float | None = None
    data_term: float | None = None
    gradient_norm: float | None = None
    iterations: int | None = None
    converged: bool | None = None
    reason: str | None = None
    options: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict, repr=False)

    OPTION_NAMES = ("degree", "samples", "solver", "interpolation", "data_points")

    @classmethod
    def from_summary(cls, curve: BezierCurve, summary: dict[str, Any]) -> SavedResult:
        get = summary.get
        return cls(
            curve=curve,
            lam=get("lam"),
            cost=get("cost"),
            acceleration=get("acceleration"),
            data_term=get("data_term"),
            gradient_norm=get("gradient_norm"),
            iterations=get("iterations"),
            converged=get("converged"),
            reason=get("reason"),
            options={name: get(name) for name in cls.OPTION_NAMES if name in summary},
            summary=dict(summary),
        )

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.curve(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        # only for names the result lacks; never for the fields (nor while unpickling)
        if name.startswith("__") or name == "curve":
            raise AttributeError(name)
        return getattr(self.curve, name)
