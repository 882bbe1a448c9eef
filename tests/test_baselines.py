"""The tangent-space (LS) baseline of Arnould et al., and ``init="tangent"``."""

import numpy as np
import pytest

import casteljau
from casteljau.baselines import tangent_space_fit
from casteljau.experiments import DATA_25, DATA_TABLE1
from casteljau.objective import FittingProblem


def test_exact_on_euclidean():
    rng = np.random.default_rng(3)
    data = rng.normal(size=(7, 3))
    t = np.cumsum(rng.uniform(0.5, 1.5, 7))
    M = casteljau.Euclidean(3)
    for base in (None, rng.normal(size=3)):
        curve = tangent_space_fit(M, data, t, lam=5.0, samples=401, base=base)
        best = casteljau.fit(M, data, t, lam=5.0, samples=401)
        np.testing.assert_allclose(curve.control_points, best.curve.control_points, atol=1e-8)
        problem = best.problem
        x = problem.layout.free_points(np.asarray(curve.control_points))
        assert abs(problem.cost(x) - best.cost) <= 1e-8 * best.cost


def test_fig10_value_above_optimum():
    S2 = casteljau.Sphere(2)
    curve = tangent_space_fit(S2, DATA_25, lam=10.0, samples=1601)
    problem = FittingProblem(S2, DATA_25, lam=10.0, samples=1601)
    value = problem.cost(problem.layout.free_points(np.asarray(curve.control_points)))
    best = casteljau.fit(S2, DATA_25, lam=10.0, samples=1601)
    assert np.isfinite(value)
    assert value > best.cost > 2.78


def test_cut_locus_raises():
    with pytest.raises(ValueError, match="cut locus"):
        tangent_space_fit(casteljau.Sphere(2), DATA_TABLE1, lam=10.0, samples=100)


@pytest.mark.parametrize("lam", [10.0, np.inf])
def test_init_tangent_reaches_the_optimum(lam):
    S2 = casteljau.Sphere(2)
    a = casteljau.fit(S2, DATA_TABLE1, lam=lam, samples=100, init="tangent")
    b = casteljau.fit(S2, DATA_TABLE1, lam=lam, samples=100)
    assert abs(a.cost - b.cost) <= 1e-8 * b.cost


def test_matrix_shaped_tangent_vectors():
    SO3 = casteljau.Rotations(3)
    rng = np.random.default_rng(0)
    data = SO3.exp(np.eye(3), 0.3 * SO3.to_tangent(np.eye(3), rng.normal(size=(5, 3, 3))))
    curve = tangent_space_fit(SO3, data, lam=10.0, samples=201)
    assert curve.control_points.shape[2:] == (3, 3)
    result = casteljau.fit(SO3, data, lam=10.0, samples=201, init="tangent")
    assert np.isfinite(result.cost)


def test_bad_init_string():
    with pytest.raises(TypeError, match="init must be an array of numbers"):
        casteljau.fit(casteljau.Sphere(2), DATA_25, init="tangential")
