"""Composite Bézier curves: De Casteljau, the C¹ layout, and evaluation."""

import numpy as np
import pytest
from scipy.special import comb

from casteljau import BezierCurve, Euclidean, FittingProblem, Sphere
from casteljau.curve import C1Layout


def bernstein(control, u):
    K = control.shape[0] - 1
    basis = np.array([comb(K, j) * u**j * (1 - u) ** (K - j) for j in range(K + 1)])
    return basis.T @ control


def test_euclidean_de_casteljau_is_the_bernstein_form():
    rng = np.random.default_rng(1)
    control = rng.standard_normal((2, 5, 3))
    control[1, 0] = control[0, -1]
    curve = BezierCurve(Euclidean(3), control, knots=[0.0, 0.5, 2.0])
    t = np.linspace(0.5, 2.0, 7)
    np.testing.assert_allclose(curve(t), bernstein(control[1], (t - 0.5) / 1.5), atol=1e-13)
    t = np.linspace(0.0, 0.5, 7)
    np.testing.assert_allclose(curve(t), bernstein(control[0], t / 0.5), atol=1e-13)


def test_scalar_and_vector_evaluation_and_domain():
    rng = np.random.default_rng(2)
    problem = FittingProblem(Sphere(2), Sphere(2).random_point(rng, 4), lam=1.0, samples=40)
    curve = problem.curve(problem.initial_point())
    assert curve(1.5).shape == (3,)
    assert curve([0.0, 1.5, 3.0]).shape == (3, 3)
    np.testing.assert_allclose(curve([0.0, 3.0]), curve.junctions()[[0, -1]], atol=1e-14)
    with pytest.raises(ValueError, match="domain"):
        curve(3.5)
    assert np.isfinite(curve(3.5, extrapolate=True)).all()


@pytest.mark.parametrize("degree", [2, 3, 4, 5])
def test_layout_curves_are_c1_with_unequal_segments(degree):
    """One-sided derivatives agree at every junction, for non-uniform knots."""
    rng = np.random.default_rng(degree)
    M = Sphere(2)
    knots = np.array([0.0, 0.4, 1.5, 2.0, 3.1])
    layout = C1Layout(knots, degree, interpolation=False)
    base = np.broadcast_to(M.random_point(rng), (layout.n_free, 3))
    x = M.exp(base, 0.3 * M.to_tangent(base, rng.standard_normal((layout.n_free, 3))))
    curve = BezierCurve(M, layout.control_points(M, x, None), knots)
    h = 1e-6
    for ti in knots[1:-1]:
        p = curve(ti)
        left = -M.log(p, curve(ti - h)) / h
        right = M.log(p, curve(ti + h)) / h
        np.testing.assert_allclose(left, right, atol=1e-4)
    # and a curve built from any free points round-trips through the layout
    np.testing.assert_allclose(layout.free_points(curve.control_points), x, atol=1e-14)


@pytest.mark.parametrize(
    "degree,interp", [(2, False), (3, False), (5, False), (3, True), (4, True)]
)
def test_free_point_counts(degree, interp):
    n = 4
    layout = C1Layout(np.arange(n + 1.0), degree, interp)
    expected = n * (degree - 2) + 1 if interp else n * (degree - 1) + 2  # paper, section 4.1
    assert layout.n_free == expected


def test_curve_rejects_bad_control_points():
    M = Sphere(2)
    with pytest.raises(ValueError, match="shape"):
        BezierCurve(M, np.zeros((3, 3)))
    control = np.tile([0.0, 0.0, 1.0], (2, 4, 1))
    control[1, 0] = [1.0, 0, 0]
    with pytest.raises(ValueError, match="do not join"):
        BezierCurve(M, control)
    with pytest.raises(ValueError, match="unit norm"):
        BezierCurve(M, 2 * np.tile([0.0, 0.0, 1.0], (2, 4, 1)))
    with pytest.raises(ValueError, match="increasing"):
        BezierCurve(M, np.tile([0.0, 0.0, 1.0], (2, 4, 1)), knots=[0, 2, 1])
