r"""Tangent-space baselines that the paper compares its method against.

* :func:`tangent_space_fit` -- the linear system (LS) of Arnould et al. (GSI 2015),
  generalised to fitting: solve the Euclidean problem in one tangent space and map
  the control points back (paper, section 5, Figs 7 and 10).

The paper's other comparison method, the blended cubic splines of Gousenbourger,
Massart & Absil (J. Math. Imaging Vision 2019, [GMA18]; section 5.3, Fig. 11), is
:func:`casteljau.blended.blended_fit` (its control points as a Bézier curve) and
:func:`casteljau.blended.blended_spline` (the blended curve itself), in
:mod:`casteljau.blended`; ``fit(..., init="blended")`` starts from it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .convert import prepare_inputs
from .curve import BezierCurve
from .manifolds.base import Manifold
from .manifolds.euclidean import Euclidean
from .objective import FittingProblem
from .result import FitResult, solve
from .validation import check_data, check_manifold, check_on_manifold


def tangent_space_fit(
    manifold: Manifold,
    data: ArrayLike,
    t: ArrayLike | None = None,
    lam: float = 10.0,
    degree: int = 3,
    samples: int | None = None,
    *,
    base: ArrayLike | None = None,
    knots: ArrayLike | None = None,
    segments: int | None = None,
    weights: ArrayLike | None = None,
) -> BezierCurve:
    r"""The tangent-space linear method (LS) of Arnould et al. (GSI 2015), for fitting.

    With a base point :math:`q` (default :math:`d_0`), the data are mapped to one
    tangent space, :math:`v_i = \log_q d_i \in T_q\mathcal M`, flattened to
    :math:`D = \prod` ``point_shape`` ambient coordinates.  There the Euclidean model
    of :func:`casteljau.fit` (same λ, degree, samples ``N``, knots, weights),

    .. math:: \hat{\mathbf c} = \operatorname*{arg\,min}_{\mathbf c}\;
        A(\mathbf c) + \frac\lambda2 \sum_i w_i \|\mathbf C(t_i) - v_i\|^2,

    is a linear least-squares problem (the linear system of eq. (20) in ℝᴰ),
    solved exactly by :func:`casteljau.fit` on ``Euclidean(D)``.  Every control
    point is mapped back, :math:`b^i_j = \exp_q \hat c^i_j`, and the curve is the
    composite Bézier curve of these points, evaluated by De Casteljau with
    geodesics on :math:`\mathcal M`.

    This is the "LS" / "tangent version" curve of the paper's section 5 (Fig. 7 on
    ℝ³, where it equals the optimum, and Fig. 10 on S², where it is clearly worse
    than the proposed method; the paper notes that it fails when
    :math:`\log_{d_0} d_3` is undefined).  On :math:`\mathbb R^n` (``Euclidean``)
    the map is a translation and the result is exactly the optimum of
    :func:`casteljau.fit`, the smoothing spline.

    The junctions are shared, so the result is continuous, but it is in general
    **not exactly C¹ on the manifold**: the Euclidean C¹ condition
    :math:`c^i_1 - p_i = -(h_i/h_{i-1})(c^{i-1}_{K-1} - p_i)` holds in
    :math:`T_q\mathcal M` and is not preserved by :math:`\exp_q` away from
    :math:`q`.  To use it as a start of :class:`~casteljau.objective.FittingProblem`
    (``fit(..., init="tangent")``) its free points are taken,
    ``problem.layout.free_points(curve.control_points)``, which rebuilds the C¹
    curve from them (:meth:`FittingProblem.from_curve` would refuse it).

    Parameters
    ----------
    manifold : Manifold
        Where the data live.
    data : array_like, shape ``(m, *point_shape)``
        Data points (plain arrays; tangent vectors may be matrices, e.g. on SO(3)).
    t, lam, degree, samples : optional
        As for :func:`casteljau.fit` (``lam = numpy.inf`` interpolates the logs).
    base : array_like, shape ``point_shape``, optional
        The base point :math:`q` of the tangent space; default ``data[0]``.  A data
        point in the cut locus of ``base`` raises ``ValueError``.
    knots, segments, weights : optional
        As for :func:`casteljau.fit`.

    Returns
    -------
    BezierCurve
        On ``manifold``, with the knots (and origin) of the Euclidean fit.

    Raises
    ------
    ValueError
        For a data point in the cut locus of ``base`` (on the sphere: antipodal to
        it), and for whatever :func:`casteljau.fit` refuses.
    TypeError
        As for :func:`casteljau.fit`.

    See Also
    --------
    fit : The proposed method; ``fit(..., init="tangent")`` starts from this curve.

    Examples
    --------
    On the sphere the tangent-space curve costs more than the optimum of the same
    model; on ℝⁿ the two are the same curve:

    >>> import numpy as np, casteljau
    >>> S2 = casteljau.Sphere(2)
    >>> data = casteljau.lonlat_to_sphere([0, 20, 40, 60, 80], [0, 10, 5, 15, 10])
    >>> curve = casteljau.tangent_space_fit(S2, data, lam=10.0)
    >>> problem = casteljau.FittingProblem(S2, data, lam=10.0)
    >>> tangent = problem.cost(problem.layout.free_points(curve.control_points))
    >>> optimum = casteljau.fit(S2, data, lam=10.0).cost
    >>> round(tangent, 4), round(optimum, 4)
    (0.0472, 0.0468)
    >>> plane = casteljau.Euclidean(2)
    >>> points = np.c_[np.arange(5.0), np.sin(np.arange(5.0))]
    >>> flat = casteljau.tangent_space_fit(plane, points, lam=3.0)
    >>> bool(np.allclose(flat([0.5, 2.5]), casteljau.fit(plane, points, lam=3.0).curve([0.5, 2.5])))
    True

    The paper's Table 1 data fail, as the paper notes: :math:`d_3 = -d_0`.

    >>> table1 = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])
    >>> casteljau.tangent_space_fit(S2, table1, lam=10.0)
    Traceback (most recent call last):
    ...
    ValueError: tangent_space_fit: log at the base point is undefined for some data point ...
    """
    manifold = check_manifold(manifold)
    data = check_data(manifold, data)
    q = data[0] if base is None else check_on_manifold(manifold, np.asarray(base, float), "base")
    if q.shape != manifold.point_shape:
        raise ValueError(f"base must have shape {manifold.point_shape}, got {q.shape}")
    shape = manifold.point_shape
    D = int(np.prod(shape))
    try:
        logs = manifold.log(q, data).reshape(len(data), D)
    except ValueError as error:
        raise ValueError(
            f"tangent_space_fit: log at the base point is undefined for some data point "
            f"(cut locus; the paper notes this for d_3 = -d_0); choose another base= ({error})"
        ) from error
    if not np.all(np.isfinite(logs)):
        raise ValueError("tangent_space_fit: log at the base point is not finite (cut locus)")
    flat = euclidean_fit(
        logs, t, lam, degree, samples, knots=knots, segments=segments, weights=weights
    ).curve
    vectors = flat.control_points.reshape(*flat.control_points.shape[:2], *shape)
    vectors = manifold.to_tangent(q, vectors)
    control = manifold.exp(q, vectors)
    # consecutive segments share their junction exactly (the same tangent vector)
    control[1:, 0] = control[:-1, -1]
    curve = BezierCurve(manifold, control, flat.knots, origin=flat.origin)
    curve.time_axis = getattr(flat, "time_axis", None)
    return curve


def euclidean_fit(
    values: ArrayLike,
    t: ArrayLike | None = None,
    lam: float = 10.0,
    degree: int = 3,
    samples: int | None = None,
    **problem_options,
) -> FitResult:
    """The model's optimum for vectors ``values`` ``(m, D)`` on ``Euclidean(D)``, at a given λ.

    The flat fit behind the tangent-space and blended baselines: on ℝᴰ the objective is
    quadratic and the preconditioned solver ends in one or two steps.  ``t`` as for
    :func:`casteljau.fit` (numbers or dates/times in hours); ``problem_options`` are
    ``knots``, ``segments``, ``weights`` of :class:`~casteljau.objective.FittingProblem`.
    """
    values = np.asarray(values, dtype=float)
    space = Euclidean(values.shape[1])
    values, t, axis = prepare_inputs(space, values, t)
    if problem_options.get("knots") is not None:
        problem_options["knots"] = axis.to_float(problem_options["knots"])
    problem = FittingProblem(
        space, values, t, lam=lam, degree=degree, samples=samples, **problem_options
    )
    return solve(problem, problem.initial_point(), time_axis=axis)
