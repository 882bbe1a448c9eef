"""On ℝⁿ the model is the natural cubic smoothing spline (paper, section 5.1)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, make_smoothing_spline

from casteljau import Euclidean, fit, interpolate


def smoothing_spline(t, data, lam, weights=None):
    """scipy's natural smoothing spline with lam = 1/(2λ), coordinate by coordinate."""
    columns = [
        make_smoothing_spline(t, data[:, k], w=weights, lam=1 / (2 * lam))
        for k in range(data.shape[1])
    ]
    return lambda s: np.stack([c(s) for c in columns], axis=-1)


@pytest.mark.parametrize("lam", [0.5, 10.0, 200.0])
def test_fit_is_the_smoothing_spline_uniform_knots(lam):
    rng = np.random.default_rng(3)
    t = np.arange(7.0)
    data = np.cumsum(rng.standard_normal((7, 3)), axis=0)
    result = fit(Euclidean(3), data, t, lam=lam, samples=1601, solver="lbfgs")
    s = np.linspace(t[0], t[-1], 1601)
    np.testing.assert_allclose(result.curve(s), smoothing_spline(t, data, lam)(s), atol=1e-4)


def test_interpolation_is_the_natural_cubic_spline():
    rng = np.random.default_rng(4)
    t = np.arange(6.0)
    data = rng.standard_normal((6, 2))
    result = interpolate(Euclidean(2), data, t, samples=1601, solver="lbfgs")
    s = np.linspace(0, 5, 801)
    expected = CubicSpline(t, data, bc_type="natural")(s)
    np.testing.assert_allclose(result.curve(s), expected, atol=1e-4)


@pytest.mark.parametrize("seed", [0, 1])
def test_default_start_of_a_fit_is_the_smoothing_spline(seed):
    """On ℝⁿ the flat model is the problem: the default start (its optimum in the tangent
    space) is already scipy's smoothing spline, and the solver keeps it."""
    from casteljau import FittingProblem

    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.2, 2.0, 40))
    y = np.stack([np.sin(t), np.cos(0.3 * t)], -1) + 0.1 * rng.standard_normal((40, 2))
    problem = FittingProblem(Euclidean(2), y, t, lam=4.0)
    start = problem.curve(problem.initial_point())
    grid = np.linspace(t[0], t[-1], 500)
    exact = make_smoothing_spline(t, y, lam=1 / (2 * 4.0))(grid)
    assert np.max(np.abs(start(grid) - exact)) < 1e-9 * np.ptp(y)
