"""Where a fit starts: the default curve, a previous result or curve, the tangent-space or
blended baselines, or free control points (``fit(..., init=...)``)."""

from __future__ import annotations

import numpy as np

from .baselines import tangent_space_fit
from .blended import blended_start
from .curve import BezierCurve
from .manifolds.base import Array
from .objective import FittingProblem
from .result import FitResult
from .validation import as_real_array, check_on_manifold


def start_point(problem: FittingProblem, init=None) -> Array:
    """The free points a fit starts from: ``init`` as :func:`casteljau.fit` takes it."""
    if init is None:
        return problem.initial_point()
    if isinstance(init, str) and init == "tangent":
        return _tangent_start(problem)
    if isinstance(init, str) and init == "blended":
        return check_on_manifold(problem.manifold, blended_start(problem), "init")
    if isinstance(init, FitResult):
        init = init.curve
    if isinstance(init, BezierCurve):
        if init.manifold.point_shape != problem.base.point_shape:
            raise ValueError("init curve lives on a manifold with another point shape")
        return problem.from_curve(init)
    x = as_real_array(init, "init")
    if x.shape != problem.manifold.point_shape:
        raise ValueError(
            f"init as free control points must have shape {problem.manifold.point_shape}, "
            f"got {x.shape}"
        )
    return check_on_manifold(problem.manifold, x, "init")


def _tangent_start(problem: FittingProblem) -> Array:
    """Free points of the tangent-space (LS) curve with the problem's knots and degree.

    Base point ``d_0``, or when some data point lies in its cut locus the data point
    of least largest distance to the others that has none.  The mapped-back curve
    need not be C¹ on the manifold; its free points rebuild a C¹ curve (for
    interpolation the junctions, fixed to the data, are not among the free points).
    """
    M, data = problem.base, problem.data

    def tangent_curve(k: int) -> BezierCurve:
        return tangent_space_fit(
            M,
            data,
            problem.t,
            lam=problem.lam,
            degree=problem.degree,
            samples=problem.samples,
            base=data[k],
            knots=problem.knots,
            weights=problem.weights,
        )

    try:
        curve = tangent_curve(0)
    except ValueError as error:
        if "cut locus" not in str(error):
            raise
        # d_0 sees a point in its cut locus (as d_3 = -d_0 in the paper's Table 1):
        # try the data points in order of their largest distance to the others
        order = np.argsort([np.max(M.dist(d, data)) for d in data], kind="stable")
        for k in [int(i) for i in order if i != 0]:
            try:
                curve = tangent_curve(k)
                break
            except ValueError as again:
                if "cut locus" not in str(again):
                    raise
        else:
            raise
    x = problem.layout.free_points(np.asarray(curve.control_points))
    return check_on_manifold(problem.manifold, problem.manifold.project(x), "init")
