"""Regression tests for defects that returned wrong answers while claiming convergence.

Each case is a reproduction from the adversarial sweep (the property battery in
``test_properties.py`` covers the general sweep); the values asserted are computed
here, never stored.
"""

from __future__ import annotations

import numpy as np
import pytest

from casteljau import SPD, Euclidean, FittingProblem, Grassmann, Hyperbolic, Sphere, fit, minimize
from casteljau.solvers import Problem

PAPER_S2 = np.array([[0, 0, 1.0], [0, -1, 0], [-1, 0, 0], [0, 0, -1]])


def directional_check(problem, x, xi, steps=(1e-2, 2.5e-3)):
    """Analytic ⟨grad, ξ⟩ and Richardson-extrapolated central differences at two steps."""
    M = problem.manifold
    grad = problem.gradient(x)
    analytic = float(M.inner(x, grad, xi))

    def central(eps):
        return (problem.cost(M.exp(x, eps * xi)) - problem.cost(M.exp(x, -eps * xi))) / (2 * eps)

    coarse, fine = (central(e) for e in steps)
    ratio = (steps[0] / steps[1]) ** 2
    return analytic, (ratio * fine - coarse) / (ratio - 1), abs(fine - coarse)


def test_many_samples_reach_the_same_optimum_on_the_sphere():
    """samples=100001 used to stop at cost 4.466 'converged' with gradient norm 149."""
    coarse = fit(Sphere(2), PAPER_S2, lam=10.0, samples=1601)
    fine = fit(Sphere(2), PAPER_S2, lam=10.0, samples=100001)
    assert fine.converged, fine.reason
    # the 1601 optimum scored on the fine objective: the discretisation difference
    reference = fine.problem.cost(coarse.x)
    assert fine.cost <= reference * (1 + 1e-9)
    assert abs(fine.cost - coarse.cost) < 1e-4 * coarse.cost
    rng = np.random.default_rng(0)
    M = fine.problem.manifold
    x = M.exp(fine.x, 0.05 * M.random_tangent(fine.x, rng))
    xi = M.random_tangent(x, rng)
    xi /= M.norm(x, xi)
    analytic, numeric, spread = directional_check(fine.problem, x, xi, (1e-3, 5e-4))
    assert abs(analytic - numeric) < 1e-5 * abs(numeric) + 3 * spread, (analytic, numeric, spread)


@pytest.mark.parametrize("manifold", [Sphere(2), SPD(3), Grassmann(5, 2)], ids=repr)
def test_gradient_at_many_samples(manifold):
    rng = np.random.default_rng(3)
    base = manifold.random_point(rng) if not isinstance(manifold, SPD) else np.eye(3)
    v = manifold.random_tangent(base, rng)
    v *= 0.3 / manifold.norm(base, v)
    t = np.arange(5.0)
    path = manifold.exp(np.broadcast_to(base, (5, *manifold.point_shape)), manifold.expand(t) * v)
    data = manifold.exp(path, 0.2 * np.stack([manifold.random_tangent(p, rng) for p in path]))
    problem = FittingProblem(manifold, data, t, lam=5.0, degree=3, samples=30001)
    M = problem.manifold
    x = problem.initial_point()
    x = M.exp(x, 0.1 * M.random_tangent(x, rng))
    xi = M.random_tangent(x, rng)
    xi /= M.norm(x, xi)
    analytic, numeric, spread = directional_check(problem, x, xi, (2e-3, 1e-3))
    assert abs(analytic - numeric) < 1e-5 * abs(numeric) + 3 * spread, (analytic, numeric)


def test_degree_two_hyperbolic_gradient_matches_robust_differences():
    """The issue's H² case: −2421.8 analytic against −235.9 by differences before."""
    data = np.array(
        [
            [1.8099369223207213, -1.0000667503395795, 1.1294857934675577],
            [4.412369546723628, -3.1892380828522118, 2.8805842233372076],
            [2.653536195317324, -2.203134564086437, 1.089702910148818],
            [4.506045777676043, -3.2820384092729658, 2.92107384887289],
            [1.9210578102894884, -1.0342709825389118, 1.2730854822643445],
        ]
    )
    t = [0, 1.359267066430427, 1.9307936217413026, 2.835928209089036, 4.735516300057118]
    problem = FittingProblem(Hyperbolic(2), data, t, lam=4, degree=2, samples=201)
    M = problem.manifold
    x = problem.initial_point()
    rng = np.random.default_rng(0)
    for _ in range(3):
        xi = M.random_tangent(x, rng)
        xi /= M.norm(x, xi)
        analytic, numeric, spread = directional_check(problem, x, xi)
        assert abs(analytic - numeric) < 1e-4 * abs(numeric) + 3 * spread, (analytic, numeric)
    result = fit(Hyperbolic(2), data, t, lam=4, degree=2, samples=201)
    assert result.converged, result.reason


@pytest.mark.parametrize(
    "scale, offset", [(1.0, 1e12), (1e6, 0.0), (1e-3, 5.0), (1 / 24, 0.0), (1e9, -3e9)]
)
def test_where_time_starts_and_its_unit_change_nothing(scale, offset):
    """t = 1e12 + [0..3] gave 6.97 'converged'; t = 1e6·[0..3] stopped at iteration 0."""
    reference = fit(Sphere(2), PAPER_S2, lam=10.0, samples=401)
    t = scale * np.arange(4.0) + offset
    moved = fit(Sphere(2), PAPER_S2, t, lam=10.0 / scale**3, samples=401)
    assert moved.converged, moved.reason
    assert moved.iterations > 0
    assert moved.cost * scale**3 == pytest.approx(reference.cost, rel=1e-8)
    s = np.linspace(0, 3, 7)
    assert np.max(Sphere(2).dist(moved.curve(scale * s + offset), reference.curve(s))) < 1e-6


@pytest.mark.parametrize("span", [1e9, 1e-6])
def test_interpolation_at_any_span(span):
    reference = fit(Sphere(2), PAPER_S2, lam=np.inf, samples=401)
    moved = fit(Sphere(2), PAPER_S2, span * np.arange(4.0), lam=np.inf, samples=401)
    assert moved.converged and moved.iterations > 0
    assert moved.cost * span**3 == pytest.approx(reference.cost, rel=1e-8)


@pytest.mark.parametrize(
    "manifold, degree", [(SPD(3), 3), (Grassmann(5, 2), 2), (Sphere(2), 4)], ids=repr
)
def test_identical_data_is_converged(manifold, degree):
    """The exact answer (cost ~1e-23) used to be reported as converged=False."""
    point = manifold.random_point(np.random.default_rng(0))
    result = fit(manifold, np.stack([point] * 5), degree=degree)
    assert result.converged, result.reason
    assert result.cost < 1e-12


def test_cut_locus_is_not_reached_by_degree_two_interpolation():
    """The issue's S² case reached control points at distance π and claimed convergence
    with a gradient norm of 10 to 3e6."""
    data = np.array(
        [
            [0.694899588699548, -0.27588681134157444, -0.6640790833575301],
            [0.9285638513447863, 0.09069106500429301, -0.3599226371098723],
            [-0.1460839313388933, 0.48368291014319664, -0.8629660059585094],
            [0.7096726639829898, -0.24766238090936793, -0.6595665660701652],
            [-0.028787574173863517, -0.41174099429234234, -0.9108461062069364],
        ]
    )
    t = [0.46228082477879795, 1.9411139043395353, 3.9576725255201577, 5.79887724347204, 7.9079]
    result = fit(Sphere(2), data, t, lam=np.inf, degree=2, samples=101)
    control = result.curve.control_points
    gaps = Sphere(2).dist(control[:, :-1], control[:, 1:])
    assert np.max(gaps) < np.pi - 1e-3
    if result.converged:
        assert result.gradient_norm < 1e-6 * result.history["gradient_norm"][0]


def test_a_kink_is_reported_as_a_stall_not_convergence():
    """f(x) = |x₁| + x₂²: the solvers stall at x₁ = 0 with a gradient of norm ≥ 1."""
    M = Euclidean(2)

    def cost(x):
        return float(abs(x[0]) + x[1] ** 2)

    def gradient(x):
        return np.array([np.sign(x[0]) if x[0] != 0 else 1.0, 2 * x[1]])

    problem = Problem(M, cost, gradient)
    for method in ("lbfgs", "cg", "gradient_descent"):
        result = minimize(problem, np.array([0.7, 0.3]), method, max_iterations=2000)
        assert not result.converged, (method, result.reason)
        assert result.gradient_norm >= 1.0


def test_parts_of_the_last_point_are_reused_but_never_stale():
    problem = FittingProblem(Sphere(2), PAPER_S2, lam=10.0, samples=101)
    x = problem.initial_point()
    cost, _ = problem.cost_and_gradient(x)
    assert sum(problem.parts(x)) == cost
    y = problem.manifold.exp(x, 0.1 * problem.manifold.random_tangent(x, np.random.default_rng(1)))
    x[...] = y  # the same array, edited in place
    fresh = FittingProblem(Sphere(2), PAPER_S2, lam=10.0, samples=101)
    assert problem.parts(x) == fresh.parts(y)
