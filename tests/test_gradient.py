"""The closed-form gradient against central finite differences along random directions."""

import numpy as np
import pytest

from casteljau import Euclidean, FittingProblem, Rotations, Sphere

CORE_MANIFOLDS = [
    pytest.param(Euclidean(3), id="R3"),
    pytest.param(Sphere(2), id="S2"),
    pytest.param(Rotations(3), id="SO3"),
]


def finite_difference_check(problem, rng, eps=1e-5, spread=0.1):
    """Relative error between ⟨grad F, ξ⟩ and the central difference along exp(±εξ)."""
    M = problem.manifold
    x = problem.initial_point()
    x = M.exp(x, spread * M.random_tangent(x, rng))  # away from any special start
    xi = M.random_tangent(x, rng)
    xi /= M.norm(x, xi)
    grad = problem.gradient(x)
    analytic = float(M.inner(x, grad, xi))
    numeric = (problem.cost(M.exp(x, eps * xi)) - problem.cost(M.exp(x, -eps * xi))) / (2 * eps)
    return abs(analytic - numeric) / max(abs(numeric), 1e-3 * float(M.norm(x, grad)))


def random_problem(manifold, rng, segments, degree, lam, uniform):
    m = segments + 1
    steps = np.ones(segments) if uniform else rng.uniform(0.3, 2.0, segments)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    # data along a random smooth-ish path, so the start curve is well inside injectivity radii
    base = manifold.random_point(rng)
    direction = manifold.random_tangent(base, rng)
    direction *= 0.4 / manifold.norm(base, direction)
    path = manifold.exp(
        np.broadcast_to(base, (m, *manifold.point_shape)),
        manifold.expand(t / t[-1] * 2.0) * direction,
    )
    data = manifold.exp(path, 0.2 * np.stack([manifold.random_tangent(p, rng) for p in path]))
    return FittingProblem(manifold, data, t, lam=lam, degree=degree, samples=40 * segments + 1)


@pytest.mark.parametrize("manifold", CORE_MANIFOLDS)
@pytest.mark.parametrize("degree", [2, 3, 4, 5])
@pytest.mark.parametrize("lam", [7.5, np.inf], ids=["fit", "interp"])
def test_gradient_matches_finite_differences(manifold, degree, lam):
    rng = np.random.default_rng(degree + (0 if np.isinf(lam) else 100))
    for segments in range(1, 7):
        problem = random_problem(manifold, rng, segments, degree, lam, uniform=segments % 2 == 0)
        err = finite_difference_check(problem, rng)
        assert err < 1e-6, f"{segments} segments: relative error {err:.2e}"


def test_gradient_check_detects_a_wrong_gradient():
    """The check itself must fail on a gradient that is off (guards against a vacuous test)."""
    rng = np.random.default_rng(0)
    problem = random_problem(Sphere(2), rng, 3, 3, 5.0, uniform=False)
    original = problem.gradient

    problem.gradient = lambda x: 1.01 * original(x)
    assert finite_difference_check(problem, rng) > 1e-3
