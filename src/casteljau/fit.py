"""User-facing fitting: ``fit`` and ``interpolate`` return a :class:`FitResult`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .convert import prepare_inputs
from .curve import BezierCurve
from .lam_search import check_lam_choice, select_lam
from .manifolds.base import Manifold
from .manifolds.rotations import Rotations
from .objective import FittingProblem
from .result import FitResult, SavedResult, solve
from .starts import start_point
from .validation import (
    check_callback,
    check_keywords,
    check_manifold,
    convert_rotation,
    is_rotation,
    refuse_complex,
    solver_option_names,
)

__all__ = ["FitResult", "fit", "interpolate"]


def fit(
    manifold: Manifold,
    data: ArrayLike,
    t: ArrayLike | None = None,
    lam: float | str = "gcv",
    degree: int = 3,
    samples: int | None = None,
    init: BezierCurve | FitResult | ArrayLike | str | None = None,
    *,
    knots: ArrayLike | None = None,
    segments: int | None = None,
    weights: ArrayLike | None = None,
    panels: int | None = None,
    solver: str = "lbfgs",
    time_unit: str = "h",
    scalar_first: bool = False,
    folds: int | None = None,
    random_state: int | None = 0,
    **solver_options: Any,
) -> FitResult:
    r"""Fit a C¹ composite Bézier curve to manifold-valued data.

    Minimises the paper's objective (eq. (22)) over the free control points
    :math:`\mathbf b` of the curve, by a Riemannian solver on their product manifold:

    .. math::

        F(\mathbf b) = A(\mathbf b)
            + \frac\lambda2 \sum_{i} w_i\, d\bigl(\mathbf B(t_i), d_i\bigr)^2,

    where :math:`A` is the discrete mean squared acceleration of the curve
    (:func:`acceleration`; :math:`A \approx \tfrac14\int\|\ddot{\mathbf B}\|^2\,dt`),
    :math:`d` the Riemannian distance and :math:`w_i` the data weights (default 1).
    A large λ follows the data closely, a small one gives a curve close to a
    geodesic; ``lam=numpy.inf`` interpolates.  Since :math:`A` scales as time⁻³ and
    the data term does not, λ has units of time⁻³: the same data with times in
    other units need another λ.  The default, ``lam="gcv"``, chooses λ by
    generalised cross-validation and does not depend on the unit.

    On :math:`\mathbb R^n` (:class:`Euclidean`) with the default discretisation the
    optimum is the natural cubic smoothing spline of
    ``scipy.interpolate.make_smoothing_spline`` with ``lam = 1/(2λ)``.

    Parameters
    ----------
    manifold : Manifold
        Where the data live, e.g. ``casteljau.Sphere(2)``.
    data : array_like, shape ``(m, *point_shape)``
        Data points.
        On ``Rotations(3)`` also a scipy ``Rotation`` (a stack) or quaternions of
        shape ``(m, 4)``; on ``SpecialEuclidean(3)`` also ``(rotations,
        translations)`` pairs (see :func:`casteljau.convert.prepare_inputs`).
    t : array_like, shape ``(m,)``, optional
        Increasing times; default ``0, …, m-1``.  Points sharing a time are merged
        into their mean with the default knots, fitted as they are with ``segments``
        or ``knots``, and refused by interpolation (see :class:`FittingProblem`).
        Numbers, or dates/times
        (``numpy.datetime64``, ``datetime``, ISO-8601 strings, pandas), which become
        float times in ``time_unit`` since the first one; the curve records them in
        ``curve.time_axis`` and then accepts dates/times too.
    lam : {"gcv", "cv"} or float
        ``"gcv"`` (default) chooses λ by generalised cross-validation, ``"cv"`` by
        leave-one-out cross-validation (k-fold with ``folds=k``), both as R's
        ``smooth.spline`` defines them and on the banded flat model
        (:mod:`casteljau.lam_search`); the result's ``lam`` is the choice and
        ``lam_search`` the scores against λ.  Or a data weight λ ≥ 0;
        ``numpy.inf`` interpolates (see :func:`interpolate`).  A fixed λ depends on the
        unit of time (the acceleration scales as time⁻³: λ = 10 with hours is
        λ = 138,240 with days); the automatic choices do not.
    degree : int
        Degree of every Bézier segment (≥ 2); 3 = cubic.
    samples : int, optional
        The paper's discretisation of the acceleration: ``N`` equispaced samples over
        the whole domain (for reproducing its numbers).  Default: Gauss stencils in
        every segment (:mod:`casteljau.discretisation`), exact on ℝⁿ at any spacing.
    init : BezierCurve, FitResult, array, "tangent" or "blended", optional
        Start: a C¹ curve with the problem's knots and degree, a previous result
        (warm start; also one read back by :func:`casteljau.load`), free control
        points, ``"tangent"``: the free points of the tangent-space curve
        (:func:`casteljau.baselines.tangent_space_fit`), or
        ``"blended"``: those of the blended cubic spline of Gousenbourger, Massart &
        Absil (:func:`casteljau.blended.blended_fit`; needs the knots at the data
        times and every data point off the others' cut locus); default
        :meth:`FittingProblem.initial_point`.
    knots, segments, weights, panels : array_like or int, optional
        Segment boundaries, or their number (equally spaced), per-point data weights,
        and panels per segment of the default discretisation; see
        :class:`FittingProblem` (default knots: every distinct data time).
    solver : str
        ``"lbfgs"`` (default), ``"cg"`` or ``"gradient_descent"`` (the paper's, with
        Armijo steps; for reproduction).
    time_unit : str
        Unit of the float times when ``t`` holds dates/times (``"h"``, ``"min"``,
        ``"s"``, ``"D"``, ...).
    scalar_first : bool
        Quaternion data in ``(w, x, y, z)`` order instead of scipy's ``(x, y, z, w)``.
    folds, random_state : int, optional
        For ``lam="cv"``: ``folds=k`` for k-fold instead of leave-one-out
        cross-validation, and the seed of the folds' (deterministic) draw.
    **solver_options :
        Passed to :func:`casteljau.solvers.minimize` (tolerances, ``max_iterations``,
        ``verbose``, ``callback``, ...).  A name that is neither a parameter of
        ``fit`` nor an option of a solver raises ``TypeError`` with the closest valid
        name (``lamda=1``: "did you mean 'lam'?").

    Returns
    -------
    FitResult
        The fitted curve (``result.curve``, callable at times), the optimal free
        control points, the cost :math:`F` and its parts :math:`A` and the data term,
        the λ used (the chosen one for ``"gcv"`` / ``"cv"``), and the solver's record
        (``converged``, ``reason``, ``iterations``, ``history``).

    Raises
    ------
    TypeError
        For an argument of the wrong kind: ``manifold`` not a manifold instance (a
        class, say), complex or string ``data`` or ``t``, a scipy ``Rotation`` as data
        of a manifold other than ``Rotations(3)``, ``lam`` neither a number nor a
        string, a ``callback`` that is not callable, or an unknown keyword (the
        message names the closest valid one).
    ValueError
        For a value of the right kind that is out of range: ``data`` of the wrong
        shape, with NaN or inf, off the manifold or fewer than 2 points; ``t`` of
        another length than ``data``, not increasing, or all equal; equal times with
        interpolation; ``lam`` negative, NaN, an unknown name, or so large that the
        acceleration is lost to rounding; ``degree < 2``; ``samples`` too few for the
        segments; ``knots`` not increasing or not covering the data times, or both
        ``knots`` and ``segments``; negative or all-zero ``weights``; an ``init`` of
        another shape, knots or degree; an unknown ``solver`` or solver option; a
        date/time in ``t`` that cannot be read.

    See Also
    --------
    interpolate : The same with ``lam=numpy.inf``.
    fit_path : Fits for many λ, warm-started along the path.
    fit_many : One fit per track, for many tracks.
    FittingProblem : The objective and its gradient, for own solvers.

    Examples
    --------
    The paper's Table 1 data on the sphere, with the paper's discretisation
    (``samples=101``) and λ = 10:

    >>> import numpy as np, casteljau
    >>> S2 = casteljau.Sphere(2)
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> result = casteljau.fit(S2, data, lam=10.0, samples=101)
    >>> result.converged
    True
    >>> round(result.cost, 4), round(result.acceleration, 4), round(result.data_term, 4)
    (2.6497, 1.6592, 0.9905)
    >>> result.curve
    BezierCurve(Sphere(2), degree=3, n_segments=3, domain=(0.0, 3.0))

    The curve is callable at times in its domain and stays on the sphere:

    >>> points = result.curve([0.5, 1.5, 2.5])
    >>> points.shape
    (3, 3)
    >>> bool(np.allclose(np.linalg.norm(points, axis=1), 1.0))
    True

    Without ``lam``, λ is chosen by generalised cross-validation:

    >>> auto = casteljau.fit(S2, data)
    >>> auto.lam_search.method, auto.converged
    ('gcv', True)
    >>> auto.lam > 0
    True
    """
    check_keywords(solver_options, fit, solver_option_names(), hints={"method": "solver"})
    check_callback(solver_options.get("callback"))
    manifold = check_manifold(manifold)
    refuse_complex(data, "data")
    refuse_complex(t, "t")
    data = _rotation_data(manifold, data)
    data, t, time_axis = prepare_inputs(manifold, data, t, time_unit, scalar_first=scalar_first)
    if knots is not None:
        knots = time_axis.to_float(knots)
    choice = None
    if isinstance(lam, str):
        choice, lam = check_lam_choice(lam), 1.0  # the search sets λ
    problem = FittingProblem(
        manifold,
        data,
        t,
        lam=lam,
        degree=degree,
        samples=samples,
        knots=knots,
        weights=weights,
        segments=segments,
        panels=panels,
    )
    if isinstance(init, SavedResult):  # a result read back by casteljau.load: its curve
        init = init.curve
    # an automatic λ picks its own start (the curve through the data), not one at λ = 1
    x0 = None if choice is not None and init is None else start_point(problem, init)
    if choice is not None:
        return select_lam(
            problem,
            x0,
            choice,
            solver=solver,
            time_axis=time_axis,
            folds=folds,
            random_state=random_state,
            **solver_options,
        )
    return solve(problem, x0, solver, time_axis, solver_options)


def interpolate(
    manifold: Manifold,
    data: ArrayLike,
    t: ArrayLike | None = None,
    degree: int = 3,
    samples: int | None = None,
    init: BezierCurve | FitResult | ArrayLike | None = None,
    **options: Any,
) -> FitResult:
    r"""Interpolate: the C¹ composite Bézier curve through the data with least acceleration.

    Minimises the discrete mean squared acceleration subject to passing through
    every data point (paper, eq. (23)),

    .. math::

        \min_{\mathbf b}\; A(\mathbf b)
        \quad\text{subject to}\quad \mathbf B(t_i) = d_i, \quad i = 0, \dots, m-1:

    :func:`fit` with ``lam = numpy.inf``.  The junctions of the segments are the data
    points (the knots are the data times) and only the inner control points are free.
    On :math:`\mathbb R^n` with the default discretisation the result is the natural
    cubic interpolating spline.

    Parameters
    ----------
    manifold : Manifold
        Where the data live, e.g. ``casteljau.Sphere(2)``.
    data : array_like, shape ``(m, *point_shape)``
        Data points, at least 2 (on ``Rotations(3)`` also a scipy ``Rotation`` or
        quaternions, as for :func:`fit`).
    t : array_like, shape ``(m,)``, optional
        Strictly increasing times (numbers or dates/times); default ``0, …, m-1``.
    degree : int
        Degree of every Bézier segment (≥ 2); 3 = cubic.
    samples : int, optional
        The paper's equispaced discretisation with ``N`` samples; default: Gauss
        stencils in every segment (see :func:`fit`).
    init : BezierCurve, FitResult, array or str, optional
        Start of the solver, as for :func:`fit`.
    **options
        Any other keyword of :func:`fit` except ``lam`` (``solver``, ``time_unit``,
        solver options, ...).

    Returns
    -------
    FitResult
        As for :func:`fit`, with ``lam = inf`` and ``data_term = 0``.

    Raises
    ------
    TypeError
        As for :func:`fit` (also for ``lam`` passed here).
    ValueError
        As for :func:`fit`; also for two data points at the same time (a curve cannot
        pass through both), and for ``knots`` or ``segments`` that do not put a data
        point on every knot.

    See Also
    --------
    fit : The same with a finite λ (or one chosen by cross-validation).

    Examples
    --------
    The paper's Table 1 interpolation on the sphere (:math:`A = 4.1339`):

    >>> import numpy as np, casteljau
    >>> data = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> result = casteljau.interpolate(casteljau.Sphere(2), data, samples=101)
    >>> round(result.acceleration, 4), result.data_term
    (4.1339, 0.0)
    >>> bool(np.allclose(result.curve([0, 1, 2, 3]), data))
    True
    """
    return fit(manifold, data, t, lam=np.inf, degree=degree, samples=samples, init=init, **options)


def _rotation_data(manifold: Manifold, data: Any) -> Any:
    """scipy ``Rotation`` data (one stack or a list): matrices on SO(3), else ``TypeError``."""
    many = isinstance(data, (list, tuple)) and len(data) > 0 and is_rotation(data[0])
    if not (is_rotation(data) or many):
        return data
    if not (isinstance(manifold, Rotations) and manifold.n == 3):
        convert_rotation(data, "data")
    if many:
        return np.stack([np.asarray(r.as_matrix(), dtype=float) for r in data])
    return data
