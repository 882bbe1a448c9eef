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
