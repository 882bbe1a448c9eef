"""Tests of casteljau.solvers: gradient descent (Armijo), L-BFGS and CG on manifolds."""

from __future__ import annotations

import numpy as np
import pytest

from casteljau.manifolds import Euclidean, Power, Rotations, Sphere
from casteljau.solvers import METHODS, Problem, SolverResult, minimize

# -- problems -------------------------------------------------------------------


def quadratic_problem(condition: float = 1e3, k: int = 4, n: int = 3, seed: int = 0):
    """F(x) = ½ (x - x*)ᵀ A (x - x*) on Power(ℝⁿ, k), eigenvalues of A in [1, condition]."""
    rng = np.random.default_rng(seed)
    dim = k * n
    q, _ = np.linalg.qr(rng.standard_normal((dim, dim)))
    a = q @ np.diag(np.logspace(0.0, np.log10(condition), dim)) @ q.T
    minimiser = rng.standard_normal((k, n))

    def cost(x):
        d = (x - minimiser).ravel()
        return 0.5 * d @ a @ d

    def gradient(x):
        return (a @ (x - minimiser).ravel()).reshape(k, n)

    return Problem(Power(Euclidean(n), k), cost, gradient), minimiser


def karcher_problem(base, points, power: bool = True):
    """F(x) = ½ Σ d(x, p_i)², grad F = -Σ log_x p_i; on Power(base, 1) or on ``base`` itself."""

    def strip(x):
        return x[0] if power else x

    def wrap(v):
        return v[None] if power else v

    def cost(x):
        return 0.5 * float(np.sum(base.dist(strip(x), points) ** 2))

    def gradient(x):
        return wrap(-np.sum(base.log(strip(x), points), axis=0))

    manifold = Power(base, 1) if power else base
    return Problem(manifold, cost, gradient)


def scattered(base, centre, spread, count, rng, symmetric=False):
    """Points exp_c(v_i) with Gaussian tangent v_i; with ``symmetric`` also exp_c(-v_i)."""
    v = base.to_tangent(centre, spread * rng.standard_normal((count, *base.point_shape)))
    if symmetric:
        v = np.concatenate([v, -v])
    return base.exp(centre, v)


class CountingProblem:
    """Plain problem object (no Problem dataclass) counting its calls."""

    def __init__(self, problem, with_both: bool):
        self.inner = problem
        self.manifold = problem.manifold
        self.calls = {"cost": 0, "gradient": 0, "both": 0}
        if with_both:
            self.cost_and_gradient = self._both

    def cost(self, x):
        self.calls["cost"] += 1
        return self.inner.cost(x)

    def gradient(self, x):
        self.calls["gradient"] += 1
        return self.inner.gradient(x)

    def _both(self, x):
        self.calls["both"] += 1
        return self.inner.cost(x), self.inner.gradient(x)


@pytest.fixture(scope="module")
def sphere_case():
    rng = np.random.default_rng(3)
    s2 = Sphere(2)
    centre = np.array([0.2, -0.3, 0.9])
    centre /= np.linalg.norm(centre)
    points = scattered(s2, centre, 0.2, 10, rng)
    x0 = s2.exp(centre, s2.to_tangent(centre, np.array([0.9, 0.6, 0.1])))[None]
    return s2, karcher_problem(s2, points), x0


@pytest.fixture(scope="module")
def rotation_case():
    rng = np.random.default_rng(4)
    so3 = Rotations(3)
    centre = so3.random_point(rng)
    points = scattered(so3, centre, 0.4, 12, rng)
    x0 = so3.exp(centre, so3.to_tangent(centre, 1.2 * rng.standard_normal((3, 3))))
    return so3, karcher_problem(so3, points, power=False), x0


def riemannian_mean_residual(base, x, points):
    return float(np.linalg.norm(np.sum(base.log(x, points), axis=0)))


# -- (a) ill-conditioned quadratic ------------------------------------------------


@pytest.mark.parametrize("method", ["lbfgs", "cg"])
def test_quadratic_reaches_minimiser(method):
    problem, minimiser = quadratic_problem()
    # the gradient tolerance is relative to the start's gradient (here 580)
    result = minimize(problem, np.zeros_like(minimiser), method, gradient_tolerance=1e-12)
    assert isinstance(result, SolverResult)
    assert result.converged, result.reason
    assert result.reason.startswith("gradient norm")
    assert result.gradient_norm <= 1e-12 * result.history["gradient_norm"][0]
    assert np.max(np.abs(result.x - minimiser)) < 1e-8
    assert result.cost < 1e-16
    assert result.iterations < 250


def test_quasi_newton_and_cg_need_far_fewer_iterations_than_gradient_descent():
    problem, minimiser = quadratic_problem()
    x0 = np.zeros_like(minimiser)
    fast = [minimize(problem, x0, m) for m in ("lbfgs", "cg")]
    assert all(r.converged for r in fast)
    # after ten times the iterations gradient descent is still far from the minimiser
    budget = 10 * max(r.iterations for r in fast)
    slow = minimize(problem, x0, "gradient_descent", max_iterations=budget)
    assert slow.iterations == budget
    assert not slow.converged
    assert np.max(np.abs(slow.x - minimiser)) > 1e-4
    assert slow.gradient_norm > 1e3 * max(r.gradient_norm for r in fast)


def test_gradient_descent_converges_on_a_well_conditioned_quadratic():
    problem, minimiser = quadratic_problem(condition=5.0)
    result = minimize(problem, np.zeros_like(minimiser), "gradient_descent")
    assert result.converged, result.reason
    assert np.max(np.abs(result.x - minimiser)) < 1e-8


# -- (b) Riemannian means: the methods agree ---------------------------------------


def test_karcher_mean_on_sphere_methods_agree(sphere_case):
    s2, problem, x0 = sphere_case
    results = {m: minimize(problem, x0, m) for m in METHODS}
    for method, result in results.items():
        assert result.converged, (method, result.reason)
        assert np.allclose(np.linalg.norm(result.x, axis=-1), 1.0)
    reference = results["lbfgs"].x[0]
    for result in results.values():
        assert s2.dist(result.x[0], reference) < 1e-8
        assert abs(result.cost - results["lbfgs"].cost) <= 1e-12 * results["lbfgs"].cost


def test_karcher_mean_on_rotations_methods_agree(rotation_case):
    so3, problem, x0 = rotation_case
    results = {m: minimize(problem, x0, m) for m in METHODS}
    reference = results["lbfgs"].x
    for method, result in results.items():
        assert result.converged, (method, result.reason)
        so3.check_point(result.x)  # still a rotation
        assert so3.dist(result.x, reference) < 1e-8
        assert abs(result.cost - results["lbfgs"].cost) <= 1e-12 * results["lbfgs"].cost


@pytest.mark.parametrize("method", METHODS)
def test_symmetric_data_have_the_centre_as_mean(method):
    # The data are invariant under the geodesic symmetry at the centre, so the (unique)
    # mean is the centre itself: a minimiser known in closed form.
    rng = np.random.default_rng(7)
    s2 = Sphere(2)
    centre = np.array([0.0, 0.6, 0.8])
    points = scattered(s2, centre, 0.4, 6, rng, symmetric=True)
    x0 = s2.exp(centre, np.array([0.7, 0.3, -0.225]))[None]
    result = minimize(karcher_problem(s2, points), x0, method)
    assert s2.dist(result.x[0], centre) < 1e-8
    assert riemannian_mean_residual(s2, result.x[0], points) < 1e-7

    so3 = Rotations(3)
    centre = so3.random_point(rng)
    points = scattered(so3, centre, 0.3, 5, rng, symmetric=True)
    x0 = so3.exp(centre, so3.to_tangent(centre, rng.standard_normal((3, 3))))
    result = minimize(karcher_problem(so3, points, power=False), x0, method)
    assert so3.dist(result.x, centre) < 1e-8


def test_cost_and_gradient_is_used_when_present(sphere_case):
    _, problem, x0 = sphere_case
    with_both = CountingProblem(problem, with_both=True)
    result = minimize(with_both, x0, "lbfgs")
    assert with_both.calls["both"] == result.cost_evaluations > 0
    assert with_both.calls["cost"] == with_both.calls["gradient"] == 0

    without = CountingProblem(problem, with_both=False)
    result_without = minimize(without, x0, "lbfgs")
    assert without.calls["cost"] == result_without.cost_evaluations
    assert without.calls["gradient"] == result_without.gradient_evaluations
    np.testing.assert_allclose(result_without.x, result.x, atol=1e-14)


def test_gradient_descent_evaluates_gradient_only_at_accepted_points(sphere_case):
    _, problem, x0 = sphere_case
    result = minimize(problem, x0, "gradient_descent")
    assert result.gradient_evaluations == result.iterations + 1
    assert result.cost_evaluations > result.iterations


# -- (c) monotone costs ------------------------------------------------------------


def rosenbrock_problem(n: int = 4):
    def cost(x):
        z = x.ravel()
        return float(np.sum(100.0 * (z[1:] - z[:-1] ** 2) ** 2 + (1.0 - z[:-1]) ** 2))

    def gradient(x):
        z = x.ravel()
        g = np.zeros_like(z)
        g[:-1] = -400.0 * z[:-1] * (z[1:] - z[:-1] ** 2) - 2.0 * (1.0 - z[:-1])
        g[1:] += 200.0 * (z[1:] - z[:-1] ** 2)
        return g.reshape(x.shape)

    return Problem(Power(Euclidean(1), n), cost, gradient)


@pytest.mark.parametrize("method", METHODS)
def test_costs_never_increase(method, sphere_case, rotation_case):
    problems = [
        (sphere_case[1], sphere_case[2]),
        (rotation_case[1], rotation_case[2]),
        (quadratic_problem()[0], np.zeros((4, 3))),
        (rosenbrock_problem(), np.array([[-1.2], [1.0], [-1.2], [1.0]])),
    ]
    for problem, x0 in problems:
        result = minimize(problem, x0, method, max_iterations=400)
        costs = np.array(result.history["cost"])
        assert len(costs) == result.iterations + 1
        assert costs[0] == pytest.approx(problem.cost(x0))
        assert costs[-1] == result.cost
        assert np.all(np.diff(costs) <= 0.0)
        assert result.cost < costs[0]
        for key in ("iteration", "gradient_norm", "step_size", "step_length", "time"):
            assert len(result.history[key]) == len(costs)
        assert np.all(np.diff(result.history["time"]) >= 0.0)
        assert np.all(np.array(result.history["step_length"][1:]) > 0.0)


def test_rosenbrock_lbfgs_and_cg_find_the_minimum():
    problem = rosenbrock_problem()
    x0 = np.array([[-1.2], [1.0], [-1.2], [1.0]])
    for method in ("lbfgs", "cg"):
        result = minimize(problem, x0, method)
        assert result.converged, result.reason
        np.testing.assert_allclose(result.x, 1.0, atol=1e-8)
    assert minimize(problem, x0, "lbfgs").iterations < 100


# -- the Armijo rule --------------------------------------------------------------


def one_dimensional_quadratic(a: float) -> Problem:
    return Problem(Euclidean(1), lambda x: 0.5 * a * float(x @ x), lambda x: a * np.asarray(x))


def test_armijo_rule_halves_from_the_initial_step_each_iteration():
    # F = 3/2 x², x0 = 1: s = 1 overshoots to F(-2) = 6; s = 1/2 gives F(-1/2) = 3/8 ✓.
    # At x = -1/2 the trial restarts at s = 1 (to x = 1, rejected) and accepts s = 1/2 again.
    result = minimize(one_dimensional_quadratic(3.0), [1.0], "gradient_descent", max_iterations=2)
    assert result.history["step_size"][1:] == [0.5, 0.5]
    np.testing.assert_allclose(result.x, [0.25])
    assert result.cost_evaluations == 1 + 2 + 2


def test_armijo_rule_uses_the_squared_gradient_norm():
    # F = 3/4 x², x0 = 1, σ = 0.9: the decrease at s = 1/2 is 0.703 ≥ σ s ‖g‖ = 0.675 but
    # < σ s ‖g‖² = 1.0125; the squared rule (AMS08 Def. 4.2.2) backtracks on to s = 1/8.
    result = minimize(
        one_dimensional_quadratic(1.5),
        [1.0],
        "gradient_descent",
        max_iterations=1,
        armijo_sigma=0.9,
    )
    assert result.history["step_size"][1] == 0.125
    np.testing.assert_allclose(result.x, [1.0 - 0.125 * 1.5])


def test_gradient_descent_options_change_the_step():
    result = minimize(
        one_dimensional_quadratic(3.0),
        [1.0],
        "gradient_descent",
        max_iterations=1,
        initial_step=0.4,
        armijo_beta=0.1,
    )
    assert result.history["step_size"][1] == 0.4  # F(1 - 1.2) = 0.06 is accepted at once


# -- (d) stationary start -----------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_stationary_start_stops_at_iteration_zero(method):
    problem, minimiser = quadratic_problem()
    result = minimize(problem, minimiser, method)
    assert result.iterations == 0
    assert result.converged
    assert result.reason == "gradient norm 0 ≤ 1e-09 × the start's (0)"
    assert result.cost_evaluations == result.gradient_evaluations == 1
    np.testing.assert_array_equal(result.x, minimiser)
    assert result.history["cost"] == [0.0]


# -- (e) limits, callback, errors ------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_max_iterations(method, sphere_case):
    _, problem, x0 = sphere_case
    result = minimize(problem, x0, method, max_iterations=2)
    assert result.iterations == 2
    assert not result.converged
    assert result.reason == "maximum number of iterations 2 reached"
    assert result.gradient_norm > 1e-9


def test_max_time_zero_stops_at_start(sphere_case):
    _, problem, x0 = sphere_case
    result = minimize(problem, x0, "lbfgs", max_time=0.0)
    assert result.iterations == 0
    assert not result.converged
    assert result.reason.startswith("maximum time")


def test_callback_receives_iterates_and_can_stop(sphere_case):
    _, problem, x0 = sphere_case
    seen = []

    def callback(iteration, x, cost, gradient_norm):
        seen.append((iteration, cost, gradient_norm))
        assert cost == pytest.approx(problem.cost(x), rel=1e-14)
        return iteration == 3

    result = minimize(problem, x0, "cg", callback=callback)
    assert [s[0] for s in seen] == [0, 1, 2, 3]
    assert result.iterations == 3
    assert result.reason == "callback"
    assert not result.converged
    assert [s[1] for s in seen] == result.history["cost"]
    assert [s[2] for s in seen] == result.history["gradient_norm"]


def test_bad_method_and_options_raise(sphere_case):
    _, problem, x0 = sphere_case
    with pytest.raises(ValueError, match=r"gradient_descent.*lbfgs.*cg"):
        minimize(problem, x0, "newton")
    with pytest.raises(ValueError, match=r"'momentum'.*memory"):
        minimize(problem, x0, "lbfgs", momentum=0.9)
    with pytest.raises(ValueError, match="'memory'"):
        minimize(problem, x0, "cg", memory=5)
    with pytest.raises(ValueError, match="armijo_beta"):
        minimize(problem, x0, "gradient_descent", armijo_beta=1.5)
    with pytest.raises(ValueError, match="wolfe"):
        minimize(problem, x0, "lbfgs", wolfe_c1=0.5, wolfe_c2=0.1)
    with pytest.raises(ValueError, match="gradient_tolerance"):
        minimize(problem, x0, gradient_tolerance=-1.0)
    with pytest.raises(ValueError, match="max_iterations"):
        minimize(problem, x0, max_iterations=-1)
    with pytest.raises(ValueError):
        minimize(problem, np.array([[0.0, 0.0, 2.0]]))  # not on the sphere
    with pytest.raises(TypeError, match="gradient"):
        minimize(type("P", (), {"manifold": Sphere(2), "cost": None})(), x0[0])


@pytest.mark.parametrize("method", METHODS)
def test_wrong_gradient_fails_the_line_search(method):
    problem, minimiser = quadratic_problem()
    x0 = np.zeros_like(minimiser)
    uphill = Problem(problem.manifold, problem.cost, lambda x: -problem.gradient(x))
    result = minimize(uphill, x0, method)
    assert result.reason.startswith("line search failed")
    assert not result.converged
    assert result.iterations == 0
    assert result.cost == problem.cost(x0)
    np.testing.assert_array_equal(result.x, x0)


def test_lbfgs_memory_option_is_used():
    problem, minimiser = quadratic_problem()
    x0 = np.zeros_like(minimiser)
    short = minimize(problem, x0, "lbfgs", memory=1)
    long = minimize(problem, x0, "lbfgs", memory=30)  # more pairs than the dimension
    assert short.converged and long.converged
    # (scipy's L-BFGS-B needs 411 and 41 iterations for maxcor = 1 and 30 here)
    assert long.iterations < 60 < 300 < short.iterations


def test_loose_tolerances_stop_earlier(sphere_case):
    _, problem, x0 = sphere_case
    result = minimize(problem, x0, "lbfgs", gradient_tolerance=1e-3)
    assert result.converged
    assert result.reason.startswith("gradient norm")
    assert 1e-3 * result.history["gradient_norm"][0] >= result.gradient_norm
    result = minimize(problem, x0, "gradient_descent", gradient_tolerance=0.0, step_tolerance=1e-4)
    assert result.reason.startswith("step length")
    assert result.history["step_length"][-1] <= 1e-4
    result = minimize(
        problem, x0, "gradient_descent", gradient_tolerance=0.0, cost_change_tolerance=1e-6
    )
    assert result.reason.startswith("relative cost change")
    change = abs(result.history["cost"][-2] - result.history["cost"][-1])
    assert change <= 1e-6 * result.history["cost"][-2]


# -- (f) verbose -----------------------------------------------------------------


def test_verbose_prints_a_line_every_log_every_iterations(capsys, sphere_case):
    _, problem, x0 = sphere_case
    result = minimize(problem, x0, "gradient_descent", verbose=True, log_every=2, max_iterations=6)
    lines = capsys.readouterr().out.strip().splitlines()
    # iterations 0, 2, 4, 6 and the final reason
    assert len(lines) == 5
    assert lines[0].split()[:2] == ["gradient_descent", "0"]
    assert lines[3].split()[:2] == ["gradient_descent", "6"]
    assert "cost" in lines[1] and "|grad|" in lines[1]
    assert result.reason in lines[-1]


def test_quiet_by_default(capsys, sphere_case):
    _, problem, x0 = sphere_case
    minimize(problem, x0, "lbfgs")
    assert capsys.readouterr().out == ""


def test_hager_zhang_rule_and_periodic_restarts():
    problem, minimiser = quadratic_problem()
    x0 = np.zeros_like(minimiser)
    hz = minimize(problem, x0, "cg", beta_rule="hager_zhang", gradient_tolerance=1e-12)
    assert hz.converged
    assert np.max(np.abs(hz.x - minimiser)) < 1e-8
    # restarting after every step turns CG into steepest descent with a Wolfe search
    steepest = minimize(problem, x0, "cg", restart_every=1, max_iterations=hz.iterations)
    assert not steepest.converged
    assert steepest.gradient_norm > 1e3 * hz.gradient_norm
    with pytest.raises(ValueError, match="beta_rule"):
        minimize(problem, x0, "cg", beta_rule="fletcher")


def test_line_search_survives_points_where_the_cost_is_undefined():
    # cost undefined (ValueError) beyond x = 2; the minimiser x = 1.9 lies just inside
    def cost(x):
        if x[0] > 2.0:
            raise ValueError("outside the domain")
        return float((x[0] - 1.9) ** 2)

    problem = Problem(Euclidean(1), cost, lambda x: 2.0 * (x - 1.9))
    for method in METHODS:
        result = (
            minimize(problem, [0.0], method, initial_step=10.0)
            if method == ("gradient_descent")
            else minimize(problem, [0.0], method, initial_step_length=50.0)
        )
        assert result.converged, (method, result.reason)
        np.testing.assert_allclose(result.x, [1.9], atol=1e-8)


def test_rounding_floor_counts_as_converged():
    # A large constant offset puts the cost's rounding floor far above the gradient
    # tolerance: the solver must end there with converged = True, not fail.
    problem, minimiser = quadratic_problem(condition=10.0)
    offset = Problem(problem.manifold, lambda x: problem.cost(x) + 1e6, problem.gradient)
    for method in ("lbfgs", "cg"):
        result = minimize(offset, np.zeros_like(minimiser), method)
        assert result.converged, (method, result.reason)
        assert result.gradient_norm > 1e-9  # the gradient tolerance was not what stopped it
        assert np.max(np.abs(result.x - minimiser)) < 1e-4
