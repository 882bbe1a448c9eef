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
from casteljau.knots import default_knots, default_segments, merge_repeated, riemannian_mean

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


def clustered_times(rng: np.random.Generator) -> np.ndarray:
    """Uneven times with a cluster: steps 0.5-1.5, a gap of 20, two steps of 2e-4, a gap
    of 20 (gap ratio 1e5 on both sides of the cluster), steps 0.5-1.5."""
    steps = [rng.uniform(0.5, 1.5, 8), [20.0, 2e-4, 2e-4, 20.0], rng.uniform(0.5, 1.5, 8)]
    return np.concatenate([[0.0], np.cumsum(np.concatenate(steps))])


def r_tie_tolerance(t: np.ndarray) -> float:
    """R's smooth.spline sameness of times, 1e-6 · IQR(t): times closer are ties."""
    return 1e-6 * float(np.subtract(*np.percentile(t, [75, 25])))


def test_default_knots_are_every_distinct_time_however_clustered():
    rng = np.random.default_rng(1)
    t = clustered_times(rng)
    steps = np.diff(t)
    ratio = np.maximum(steps[1:] / steps[:-1], steps[:-1] / steps[1:])
    assert np.max(ratio) == pytest.approx(1e5, rel=1e-6)
    assert steps.min() > 4 * r_tie_tolerance(t)  # distinct times, not ties
    # no dropped knots, no split gaps: the times themselves, exactly
    np.testing.assert_array_equal(default_knots(t), t)
    np.testing.assert_array_equal(default_knots(np.arange(30.0)), np.arange(30.0))
    assert [default_segments(m) for m in (1, 2, 3, 64, 5001)] == [1, 1, 2, 63, 5000]
    data = S2.random_point(rng, len(t))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # uneven knots no longer warn (no step-ratio warning)
        problem = FittingProblem(S2, data, t)
    np.testing.assert_array_equal(problem.knots, t)
    assert problem.layout.n_segments == default_segments(len(t)) == len(t) - 1
    # the default discretisation: K - 1 = 2 Gauss stencils in every segment, however short
    assert problem.samples is None and problem.panels == 1
    rule = problem.rule
    assert problem.n_acceleration == len(rule.times) == 3 * rule.count
    per_segment = np.bincount(problem._segment[rule.centre], minlength=len(t) - 1)
    np.testing.assert_array_equal(per_segment, 2)
    left, right = problem._segment[rule.left], problem._segment[rule.right]
    np.testing.assert_array_equal(left, right)  # each stencil inside its own segment
    # ties (equal times, here in and next to the cluster): merged, and the knots are the
    # distinct times, the clustered ones included
    tied = np.sort(np.concatenate([t, t[[3, 3, 9, 10, 11]]]))
    data = S2.random_point(rng, len(tied))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        merged = FittingProblem(S2, data, tied)
    np.testing.assert_array_equal(merged.knots, t)
    np.testing.assert_array_equal(merged.t, t)
    assert len(merged.input_t) == len(t) + 5


@pytest.mark.parametrize(
    ("name", "short"),
    [("R3", 2e-4), ("S2", 2e-3)],
    ids=["R3-ratio1e5", "S2-ratio1e4"],
)
def test_fit_at_clustered_times_converges(name, short):
    """A segment far shorter than its neighbours (gaps of 20, knots at every time): the
    flat preconditioner absorbs the C¹ map's extrapolation, and the fit converges near
    the data."""
    rng = np.random.default_rng(6)
    manifold = Euclidean(3) if name == "R3" else S2
    t = np.concatenate([np.arange(10.0), [29.0, 29.0 + short], 49.0 + short + np.arange(10.0)])
    assert short > 4 * r_tie_tolerance(t)
    s = t / 60.0
    x = casteljau.lonlat_to_sphere(150 - 30 * s + 5 * np.sin(5 * s), 10 + 20 * s)
    x = S2.exp(x, S2.to_tangent(x, 1e-3 * rng.standard_normal(x.shape)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = fit(manifold, x, t, lam=10.0)
    assert result.converged, result.reason
    assert result.curve.n_segments == len(t) - 1
    assert np.max(manifold.dist(result.curve(t), x)) < 1e-2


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
    fit(S2, x, t, lam=10.0)  # compile / warm up
    start = time.perf_counter()
    result = fit(S2, x, t, lam=10.0)  # default knots and discretisation; λ as the bound below
    seconds = time.perf_counter() - start
    print(f"polar wander: {seconds:.3f} s, {result.iterations} iterations")
    assert result.converged
    assert seconds < 3.0
    # a sanity bound (how much λ = 10 smooths depends on the unit of time, here [0, 1])
    degrees = np.degrees(S2.dist(result.curve(t), x))
    assert np.sqrt(np.mean(degrees**2)) < 12
    assert np.all(result.curve(np.linspace(0, 1, 200)) @ [0, 0, 1.0] > np.cos(np.radians(40)))
