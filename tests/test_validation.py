"""Bad input raises ValueError naming the problem, never a silent NaN."""

import numpy as np
import pytest

from casteljau import (
    SPD,
    Euclidean,
    FittingProblem,
    Grassmann,
    Hyperbolic,
    Power,
    Product,
    Rotations,
    SpecialEuclidean,
    Sphere,
    fit,
)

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
        ({"t": [0, 1, 1, 2], "lam": np.inf}, r"distinct times, but t\[1\] = t\[2\]"),
        ({"t": [0, 1, 1, 2], "knots": [0, 1, 1, 2]}, "knots must be strictly increasing"),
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


# -- every bad input names its parameter ---------------------------------------------


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"data": DATA + 0j}, TypeError, "data must be real numbers, got complex"),
        ({"t": np.arange(4) + 0j}, TypeError, "t must be real numbers, got complex"),
        ({"weights": np.ones(4) + 0j}, TypeError, "weights must be real numbers, got complex"),
        ({"data": [["a", "b", "c"]] * 4}, TypeError, "data must be an array of numbers"),
        ({"t": "0123"}, TypeError, "t must be an array of numbers, got the string"),
        ({"weights": "1111"}, TypeError, "weights must be an array of numbers, got the string"),
        ({"weights": ["1", "1", "1", "1"]}, TypeError, "weights must be an array of numbers"),
        ({"weights": [1, 1, 1]}, ValueError, r"weights must have one weight per data point"),
        ({"degree": np.inf}, ValueError, "degree must be an integer ≥ 2, got inf"),
        ({"degree": np.nan}, ValueError, "degree must be an integer ≥ 2, got nan"),
        ({"degree": "3"}, TypeError, "degree must be an integer"),
        ({"samples": np.nan}, ValueError, "samples must be an integer, got nan"),
        ({"samples": 100.5}, ValueError, "samples must be an integer, got 100.5"),
        ({"samples": "101"}, TypeError, "samples must be an integer, got '101'"),
        ({"segments": np.nan}, ValueError, "segments must be an integer ≥ 1, got nan"),
        ({"segments": 2.5}, ValueError, "segments must be an integer ≥ 1, got 2.5"),
        ({"lam": "10"}, TypeError, "lam must be a real number"),
        ({"lam": 1j}, TypeError, "lam must be a real number"),
        ({"t": [-1e308, -5e307, 5e307, 1e308]}, ValueError, "t must span a finite interval"),
        ({"knots": [-1e308, 1e308]}, ValueError, "knots must span a finite interval"),
        ({"t": [0, 1e200, 2e200, 3e200]}, ValueError, "t span 3e.200: .* too large"),
        ({"t": [0, 1e-200, 2e-200, 3e-200]}, ValueError, "t span 3e-200: .* too small"),
        ({"manifold": Sphere}, TypeError, "manifold must be a manifold instance, got the class"),
        ({"manifold": "S2"}, TypeError, "manifold must be a casteljau Manifold"),
    ],
)
def test_bad_input_names_the_parameter(kwargs, error, message):
    args = {"manifold": Sphere(2), "data": DATA, "lam": 10.0, "samples": 100, **kwargs}
    with pytest.raises(error, match=message):
        FittingProblem(**args)


@pytest.mark.parametrize("t", [[0, 1e-80, 2e-80, 3e-80], [0, 1e110, 2e110, 3e110]])
def test_default_discretisation_refuses_segments_beyond_floating_point(t):
    with pytest.raises(ValueError, match=r"t: a segment of length .* express the times"):
        FittingProblem(Sphere(2), DATA, t, lam=10.0)


def test_scipy_rotations_are_taken_on_so3_and_refused_elsewhere():
    from scipy.spatial.transform import Rotation

    rotations = Rotation.random(4, random_state=0)
    for data in (rotations, list(rotations)):
        result = fit(Rotations(3), data, samples=100, max_iterations=1)
        assert result.curve(0.0).shape == (3, 3)
        with pytest.raises(TypeError, match=r"data is a scipy Rotation, .* Rotations\(3\) only"):
            fit(Rotations(4), data, samples=100)
        with pytest.raises(TypeError, match=r"data is a scipy Rotation"):
            FittingProblem(Rotations(3), data, samples=100)


@pytest.mark.parametrize(
    "make, error, message",
    [
        (lambda: Sphere(2.5), ValueError, "Sphere: n must be an integer ≥ 1, got 2.5"),
        (lambda: Sphere(0), ValueError, "Sphere: n must be an integer ≥ 1, got 0"),
        (lambda: Rotations(3.7), ValueError, "Rotations: n must be an integer ≥ 2, got 3.7"),
        (lambda: Grassmann(5.5, 2), ValueError, "Grassmann: n must be an integer ≥ 2, got 5.5"),
        (lambda: Grassmann(5, 2.5), ValueError, "Grassmann: k must be an integer ≥ 1, got 2.5"),
        (lambda: Grassmann(5, 5), ValueError, "Grassmann: need 1 ≤ k < n"),
        (lambda: Euclidean(2.5), ValueError, "Euclidean: n must be an integer ≥ 1, got 2.5"),
        (lambda: Euclidean(shape=(2, 1.5)), ValueError, "Euclidean: each entry of shape"),
        (lambda: Hyperbolic(np.nan), ValueError, "Hyperbolic: n must be an integer ≥ 1, got nan"),
        (lambda: SPD("3"), TypeError, "SPD: n must be an integer ≥ 1, got '3'"),
        (lambda: SPD(np.inf), ValueError, "SPD: n must be an integer ≥ 1, got inf"),
        (lambda: Power(Sphere(2), 2.5), ValueError, "Power: k must be an integer ≥ 1, got 2.5"),
        (lambda: Power(Sphere, 2), TypeError, "Power: base must be a manifold instance"),
        (lambda: Product(Sphere(2), 3), TypeError, "Product: factor 1 must be a casteljau"),
        (lambda: SpecialEuclidean(3.5), ValueError, "SpecialEuclidean: n must be an integer"),
    ],
)
def test_manifold_sizes_must_be_integers(make, error, message):
    with pytest.raises(error, match=message):
        make()


def test_integral_sizes_are_accepted():
    assert Sphere(2.0).point_shape == Sphere(np.int64(2)).point_shape == (3,)
    assert Grassmann(np.array(5), 2).point_shape == (5, 2)


def test_spd_eigenvalues_must_be_representable():
    big = np.stack([np.eye(2), np.diag([1e300, 1.0]), np.eye(2)])
    with pytest.raises(ValueError, match=r"data: SPD\(2\): points must have eigenvalues in"):
        FittingProblem(SPD(2), big)
    with pytest.raises(ValueError, match=r"condition number at most 1e\+15"):
        SPD(2).check_point(np.diag([1e10, 1e-10]))
    SPD(2).check_point(np.diag([1e7, 1e-7]))  # condition 1e14: fine


@pytest.fixture(scope="module")
def problem_and_x():
    problem = FittingProblem(Sphere(2), DATA, lam=10.0, samples=100)
    return problem, problem.initial_point()


@pytest.mark.parametrize("method", ["cost", "gradient", "cost_and_gradient", "parts"])
def test_public_evaluations_check_x(problem_and_x, method):
    problem, x = problem_and_x
    evaluate = getattr(problem, method)
    with pytest.raises(ValueError, match=r"x: Sphere\(2\): points must have unit norm"):
        evaluate(3 * x)
    with pytest.raises(ValueError, match=r"x must have shape \(8, 3\) .*got \(2, 3\)"):
        evaluate(np.zeros((2, 3)))
    with pytest.raises(TypeError, match="x must be real numbers, got complex"):
        evaluate(x + 0j)
    evaluate(x)


def test_unchecked_evaluations_agree_with_the_checked_ones(problem_and_x):
    problem, x = problem_and_x
    f, g = problem.cost_and_gradient(x)
    f_u, g_u = problem._cost_and_gradient_unchecked(x)
    assert f == f_u == problem._cost_unchecked(x) == problem.cost(x)
    np.testing.assert_array_equal(g, g_u)
    np.testing.assert_array_equal(problem._gradient_unchecked(x), problem.gradient(x))


def test_fit_names_bad_options_init_and_callback():
    with pytest.raises(
        TypeError, match="unknown keyword argument 'lamda' to fit; did you mean 'lam'"
    ):
        fit(Sphere(2), DATA, lamda=1)
    with pytest.raises(TypeError, match="'max_iteration' to fit; did you mean 'max_iterations'"):
        fit(Sphere(2), DATA, max_iteration=3)
    with pytest.raises(TypeError, match="'method' to fit; did you mean 'solver'"):
        fit(Sphere(2), DATA, method="cg")
    with pytest.raises(TypeError, match="callback must be callable, got 1"):
        fit(Sphere(2), DATA, samples=100, callback=1)
    with pytest.raises(TypeError, match="init must be an array of numbers, got the string"):
        fit(Sphere(2), DATA, samples=100, init="abc")
    problem = FittingProblem(Sphere(2), DATA, samples=100)
    with pytest.raises(ValueError, match=r"init: Sphere\(2\): points must have unit norm"):
        fit(Sphere(2), DATA, samples=100, init=3 * problem.initial_point())
    # options of a method are still passed on, and checked by minimize for the method
    fit(Sphere(2), DATA, samples=100, memory=3, max_iterations=2)
    with pytest.raises(ValueError, match="unknown option"):
        fit(Sphere(2), DATA, samples=100, solver="gradient_descent", memory=3)


def test_curve_evaluation_names_its_times():
    curve = fit(Sphere(2), DATA, samples=100, max_iterations=2).curve
    with pytest.raises(TypeError, match=r"t \(the evaluation times\) must be an array of numbers"):
        curve("a")
    with pytest.raises(TypeError, match="complex"):
        curve(1.5 + 0j)


# -- the caller's arrays are copied ----------------------------------------------------


def test_problem_and_curve_keep_copies_of_the_caller_arrays():
    data, t, weights = DATA.copy(), np.arange(4.0), np.ones(4)
    result = fit(Sphere(2), data, t, samples=100, weights=weights)
    problem, cost = result.problem, result.cost
    data[1], t[2], weights[:] = [1.0, 0, 0], 2.5, 5.0
    assert problem.cost(result.x) == cost
    curve = result.curve
    for array in (problem.data, problem.t, problem.knots, problem.weights):
        assert not array.flags.writeable
    for array in (curve.control_points, curve.knots):
        assert not array.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        problem.data[0, 0] = 1.0
    control = curve.control_points.copy()
    from casteljau import BezierCurve

    copied = BezierCurve(Sphere(2), control)
    before = copied(1.5)
    control[1, 1] = control[1, 0]
    np.testing.assert_array_equal(copied(1.5), before)


# -- where time starts ---------------------------------------------------------------


def test_where_time_starts_does_not_matter():
    """The paper's S² data at t = 1e12 + [0, 1, 2, 3]: the same fit as at [0, 1, 2, 3]."""
    at_zero = fit(Sphere(2), DATA, t=[0, 1, 2, 3], lam=10.0, samples=401)
    far = fit(Sphere(2), DATA, t=1e12 + np.arange(4.0), lam=10.0, samples=401)
    assert at_zero.cost == pytest.approx(2.6496, abs=2e-4)
    assert far.cost == pytest.approx(at_zero.cost, rel=1e-8)
    assert far.problem.origin == 1e12
    np.testing.assert_array_equal(far.problem.layout.knots, [0, 1, 2, 3])
    np.testing.assert_array_equal(far.problem.t, 1e12 + np.arange(4.0))
    curve = far.curve
    assert curve.origin == 1e12
    np.testing.assert_array_equal(curve.knots, [0, 1, 2, 3])
    np.testing.assert_array_equal(curve.times, 1e12 + np.arange(4.0))
    assert curve.domain == (1e12, 1e12 + 3)
    np.testing.assert_allclose(curve(1e12 + 1.5), at_zero.curve(1.5), atol=1e-8)
    np.testing.assert_allclose(curve(1e12 + np.arange(4.0)), at_zero.curve([0, 1, 2, 3]), atol=1e-8)
    times, points = curve.sample(5)
    np.testing.assert_array_equal(times, 1e12 + np.linspace(0, 3, 5))
    np.testing.assert_allclose(points, at_zero.curve(np.linspace(0, 3, 5)), atol=1e-8)
    with pytest.raises(ValueError, match="domain"):
        curve(1.5)
    # warm starts keep working, and the problem's cost of its own curve is the fit's
    warm = fit(Sphere(2), DATA, t=1e12 + np.arange(4.0), lam=10.0, samples=401, init=far)
    assert warm.cost <= far.cost and warm.iterations <= 1
    assert far.problem.cost(far.problem.from_curve(curve)) == pytest.approx(far.cost, rel=1e-12)


def test_time_origin_with_explicit_knots_and_segments():
    t = 5e9 + np.array([0.0, 0.7, 1.9, 3.0])
    with_knots = FittingProblem(Sphere(2), DATA, t, knots=5e9 + np.array([-1.0, 1.5, 4.0]))
    assert with_knots.origin == 5e9 - 1 and with_knots.layout.knots[0] == 0
    with_segments = FittingProblem(Sphere(2), DATA, t, segments=3)
    np.testing.assert_array_equal(with_segments.layout.knots, [0, 1, 2, 3])
    np.testing.assert_array_equal(with_segments.knots, 5e9 + np.arange(4.0))
    shifted = FittingProblem(Sphere(2), DATA, t - 5e9, segments=3)
    x = shifted.initial_point()
    np.testing.assert_allclose(with_segments.initial_point(), x, atol=1e-6)
    assert with_segments.cost(x) == pytest.approx(shifted.cost(x), rel=1e-6)


def test_init_curve_knots_are_compared_in_absolute_time():
    """A curve with origin 0 and absolute knots, or its own origin, fits the shifted problem."""
    from casteljau import BezierCurve

    far = fit(Sphere(2), DATA, t=1e6 + np.arange(4.0), lam=10.0, samples=401)
    curve = far.curve
    absolute = BezierCurve(Sphere(2), curve.control_points, curve.times)  # origin 0
    assert absolute.origin == 0.0
    np.testing.assert_array_equal(far.problem.from_curve(absolute), far.problem.from_curve(curve))
    moved = BezierCurve(Sphere(2), curve.control_points, curve.knots, origin=1e6 + 0.5)
    with pytest.raises(ValueError, match=r"knots \(times .*\) differ from the problem's knots"):
        far.problem.from_curve(moved)
    with pytest.raises(ValueError, match="origin must be one finite number"):
        BezierCurve(Sphere(2), curve.control_points, origin=np.nan)
