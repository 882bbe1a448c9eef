"""Bad input raises ValueError naming the problem, never a silent NaN."""

import numpy as np
import pytest

from casteljau import Euclidean, FittingProblem, Rotations, Sphere, fit

DATA = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"data": DATA * 1.1}, "unit norm"),
        ({"data": np.where(DATA == 1, np.nan, DATA)}, "NaN"),
        ({"data": np.where(DATA == 1, np.inf, DATA)}, "inf"),
        ({"data": DATA[:, :2]}, "shape"),
        ({"data": DATA[:1]}, "at least 2"),
        ({"data": DATA[0]}, "shape"),
        ({"t": [0, 1, 1, 2]}, "duplicate"),
        ({"t": [0, 2, 1, 3]}, "increasing"),
        ({"t": [0, 1, 2]}, "one time per data point"),
        ({"t": [0, 1, np.nan, 3]}, "NaN"),
        ({"lam": -1.0}, "lam"),
        ({"lam": np.nan}, "lam"),
        ({"degree": 1}, "degree"),
        ({"degree": 2.5}, "degree"),
        ({"samples": 5}, "too few"),
        ({"weights": [1, 1, -1, 1]}, "weights"),
        ({"weights": [0, 0, 0, 0]}, "weights"),
        ({"knots": [0, 1.5, 3], "lam": np.inf}, "interpolation"),
        ({"knots": [0.5, 1.5, 3]}, "within the knots"),
    ],
)
def test_bad_input_is_rejected(kwargs, message):
    args = {"manifold": Sphere(2), "data": DATA, "lam": 10.0, "samples": 100, **kwargs}
    with pytest.raises(ValueError, match=message):
        FittingProblem(**args)


def test_points_off_other_manifolds_are_rejected():
    with pytest.raises(ValueError, match="orthogonal"):
        FittingProblem(Rotations(3), np.tile(2 * np.eye(3), (3, 1, 1)))
    with pytest.raises(ValueError, match="determinant"):
        FittingProblem(Rotations(3), np.tile(-np.eye(3), (3, 1, 1)))
    with pytest.raises(ValueError, match="shape"):
        FittingProblem(Euclidean(2), np.zeros((3, 3)))


def test_antipodal_neighbours_raise_instead_of_nan():
    data = np.array([[0, 0, 1.0], [0, 0, -1.0]])
    with pytest.raises(ValueError, match="antipodal"):
        fit(Sphere(2), data, lam=1.0, samples=50)


def test_bad_init_is_rejected():
    problem_data = DATA
    from casteljau.experiments import curve_table1

    curve = curve_table1()
    with pytest.raises(ValueError, match="degree"):
        fit(Sphere(2), problem_data, samples=100, degree=4, init=curve)
    control = curve.control_points.copy()
    control[1, 1] = Sphere(2).project(control[1, 1] + [0.1, 0, 0])  # break C¹ at p_1
    from casteljau import BezierCurve

    with pytest.raises(ValueError, match="not C¹ at junction 1"):
        fit(Sphere(2), problem_data, samples=100, init=BezierCurve(Sphere(2), control))
    with pytest.raises(ValueError, match="interpolate"):
        fit(Sphere(2), Sphere(2).project(DATA + 0.1), lam=np.inf, samples=100, init=curve)


@pytest.mark.parametrize("manifold", [Sphere(2), Rotations(3), Euclidean(3)])
def test_coincident_points_give_finite_fits(manifold):
    """Repeated data points (zero-length geodesics everywhere) never produce NaN."""
    point = manifold.random_point(np.random.default_rng(0))
    data = np.stack([point, point, point, manifold.random_point(np.random.default_rng(1))])
    if isinstance(manifold, Sphere):  # keep the last point away from the antipode
        data[3] = manifold.geodesic(point, data[3], 0.3)
    for lam in (5.0, np.inf):
        result = fit(manifold, data, lam=lam, samples=100)
        assert np.isfinite(result.cost)
        assert np.all(np.isfinite(result.x))
        assert result.converged, result.reason
    constant = fit(manifold, np.stack([point] * 4), lam=5.0, samples=100)
    assert constant.cost < 1e-20 and constant.iterations == 0
