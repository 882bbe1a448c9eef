"""The default knots (no cliff as points are added), repeated times, uneven times."""

from __future__ import annotations

import csv
import time
import warnings
from importlib import resources

import numpy as np
import pytest

import casteljau
from casteljau import Euclidean, FittingProblem, Sphere, fit, interpolate
from casteljau.knots import (
    MAX_KNOT_STEP,
    MIN_KNOT_STEP,
    default_knots,
    default_samples,
    merge_repeated,
    riemannian_mean,
)
from casteljau.objective import MAX_STEP_RATIO

S2 = Sphere(2)


def smooth_track(m: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``m`` six-hourly noisy points along one smooth path on S² (the same path for every m)."""
    rng = np.random.default_rng(seed)
    t = 6.0 * np.arange(m)
    s = t / 1000.0
    x = casteljau.lonlat_to_sphere(150 - 30 * s + 5 * np.sin(5 * s), 10 + 20 * s)
    return t, S2.exp(x, S2.to_tangent(x, 1e-3 * rng.standard_normal(x.shape)))


def polar_wander() -> tuple[np.ndarray, np.ndarray]:
    with (resources.files("casteljau") / "data" / "polar_wander_apw.csv").open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    colat = np.array([float(r["latitude"]) for r in rows])
    lon = np.array([float(r["longitude"]) for r in rows])
    return t, casteljau.lonlat_to_sphere(lon, colat, degrees=False, colatitude=True)


@pytest.mark.parametrize("lam", [10.0, 1e-3])
def test_no_cliff_as_points_are_added(lam):
    t, x = smooth_track(62)
    largest = []
    for m in (48, 49, 50, 51, 52, 60, 61):
        result = fit(S2, x[:m], t[:m], lam=lam)
        assert result.converged
        assert result.curve.n_segments == m - 1  # a knot at every data time
        largest.append(float(np.max(S2.dist(result.curve(t[:m]), x[:m]))))
    steps = np.array(largest[1:]) / np.array(largest[:-1])
    assert np.all((steps > 0.5) & (steps < 2.0)), largest


def test_interpolating_more_than_50_points_works_by_default():
    t, x = smooth_track(64)
    result = interpolate(S2, x, t)
    assert result.curve.n_segments == 63
    assert np.max(S2.dist(result.curve(t), x)) < 1e-9


def test_interpolation_on_other_knots_names_knots_t():
    t, x = smooth_track(10)
    with pytest.raises(ValueError, match="knots=t"):
        interpolate(S2, x, t, segments=3)


def test_default_knots_are_bounded_in_ratio_and_samples_grow():
    rng = np.random.default_rng(1)
    t = np.cumsum(np.concatenate([[0.0], rng.uniform(0.5, 1.5, 40), [1e-6, 60.0, 1e-5]]))
    t = np.concatenate([t, t[-1] + np.cumsum(rng.uniform(0.5, 1.5, 20))])
    knots = default_knots(t)
    steps = np.diff(knots)
    median = np.median(np.diff(t))
    assert steps.min() >= MIN_KNOT_STEP * median * (1 - 1e-12)
    assert steps.max() <= MAX_KNOT_STEP * median * (1 + 1e-12)
    assert np.max(steps[1:] / steps[:-1]) < MAX_STEP_RATIO
    assert knots[0] == t[0] and knots[-1] == t[-1]
    # regular times: exactly the data times; samples 1601 up to 200 segments, then 8 per segment
    np.testing.assert_array_equal(default_knots(np.arange(30.0)), np.arange(30.0))
    assert default_samples(np.arange(201.0), 3) == 1601
    assert default_samples(np.arange(501.0), 3) == 4001
    data = S2.random_point(rng, len(t))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ill-conditioning warning with the default knots
        problem = FittingProblem(S2, data, t)
    np.testing.assert_array_equal(problem.knots, knots)


def test_repeated_times_are_merged_into_the_weighted_mean():
    rng = np.random.default_rng(2)
    t = np.array([0.0, 1.0, 1.0, 1.0, 2.0, 3.0, 3.0, 4.0])
    centre = S2.random_point(rng, len(t))
    data = S2.exp(centre, S2.to_tangent(centre, 0.1 * rng.standard_normal(centre.shape)))
    data[1:4] = S2.exp(data[1], S2.to_tangent(data[1], 0.2 * rng.standard_normal((3, 3))))
    weights = rng.uniform(0.5, 2.0, len(t))
    problem = FittingProblem(S2, data, t, lam=10.0, weights=weights)
    np.testing.assert_array_equal(problem.t, [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(problem.input_t, t)
    np.testing.assert_array_equal(problem.input_data, data)
    np.testing.assert_array_equal(problem.input_index, [0, 1, 1, 1, 2, 3, 3, 4])
    np.testing.assert_allclose(
        problem.weights,
        [weights[0], weights[1:4].sum(), weights[4], weights[5:7].sum(), weights[7]],
    )
    # the merged point is the weighted Karcher mean: the weighted logs sum to zero there
    mean = problem.data[1]
    logs = S2.log(np.broadcast_to(mean, (3, 3)), data[1:4])
    assert np.linalg.norm(weights[1:4] @ logs) < 1e-12
    np.testing.assert_allclose(mean, riemannian_mean(S2, data[1:4], weights[1:4]))
    # on ℝⁿ the mean is the weighted average
    flat = rng.standard_normal((8, 2))
    _, merged, summed, _ = merge_repeated(Euclidean(2), t, flat, weights)
    np.testing.assert_allclose(summed, problem.weights)
    np.testing.assert_allclose(merged[1], weights[1:4] @ flat[1:4] / weights[1:4].sum())
    result = fit(S2, data, t, lam=10.0, weights=weights)
    assert result.converged and result.curve.n_segments == 4
    # residuals at every original point
    assert result.curve(problem.input_t).shape == data.shape


def test_repeated_times_between_the_knots_are_simply_fitted():
    rng = np.random.default_rng(3)
    t = np.repeat(np.linspace(0.0, 1.0, 11), 2)
    data = rng.standard_normal((22, 2))
    problem = FittingProblem(Euclidean(2), data, t, lam=50.0, segments=4)
    assert len(problem.data) == 22 and problem.weights.shape == (22,)
    result = fit(Euclidean(2), data, t, lam=50.0, segments=4)
    # on ℝⁿ fitting both points at a time is fitting their mean with weight 2
    means = data.reshape(11, 2, 2).mean(axis=1)
    merged = fit(Euclidean(2), means, t[::2], lam=50.0, segments=4, weights=np.full(11, 2.0))
    s = np.linspace(0, 1, 50)
    np.testing.assert_allclose(result.curve(s), merged.curve(s), atol=1e-6)


def test_interpolation_with_repeated_times_raises_naming_t():
    data = np.array([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]])
    with pytest.raises(ValueError, match=r"t\[1\] = t\[2\]"):
        interpolate(S2, data, [0.0, 1.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="increasing"):
        fit(S2, data, [0.0, 2.0, 1.0, 3.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        fit(S2, data, [0.0, 1.0, 2.0, 3.0], knots=[0.0, 1.0, 1.0, 3.0])
    with pytest.raises(ValueError, match="all be equal"):
        fit(S2, data, [1.0, 1.0, 1.0, 1.0])


def test_polar_wander_converges_quickly_by_default():
    t, x = polar_wander()
    assert len(np.unique(t)) < len(t)
    fit(S2, x, t)  # compile / warm up
    start = time.perf_counter()
    result = fit(S2, x, t)
    seconds = time.perf_counter() - start
    print(f"polar wander: {seconds:.3f} s, {result.iterations} iterations")
    assert result.converged
    assert seconds < 3.0
    # a sanity bound (how much λ = 10 smooths depends on the unit of time, here [0, 1])
    degrees = np.degrees(S2.dist(result.curve(t), x))
    assert np.sqrt(np.mean(degrees**2)) < 12
    assert np.all(result.curve(np.linspace(0, 1, 200)) @ [0, 0, 1.0] > np.cos(np.radians(40)))
