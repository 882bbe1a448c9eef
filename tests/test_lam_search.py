"""λ from the data: the exact influence on ℝⁿ, GCV and CV on the flat model, on manifolds."""

import warnings

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline
from scipy.linalg import cholesky_banded
from scipy.spatial.transform import Rotation

import casteljau
from casteljau import Euclidean, Rotations, Sphere
from casteljau.experiments import DATA_TABLE1, curve_table1
from casteljau.influence import banded_inverse
from casteljau.lam_search import SCORE_TIES


def _sphere_data(m=30, seed=3, noise=0.05):
    rng = np.random.default_rng(seed)
    M = Sphere(2)
    s = np.linspace(0, 1, m)
    a, b = 2.0 * s, 0.6 * np.sin(2 * np.pi * s)
    clean = np.stack([np.cos(a) * np.cos(b), np.sin(a) * np.cos(b), np.sin(b)], -1)
    data = M.exp(clean, M.to_tangent(clean, noise * rng.standard_normal((m, 3))))
    return M, data


def chosen_score(search, lam):
    """The last pass's score at the chosen λ (which it evaluated: the fit's own)."""
    at = np.flatnonzero(search.lams == lam)
    assert at.size, "the last pass evaluated the chosen λ"
    return search.scores[at[0]]


def scipy_hat_trace(t, lam_scipy, w=None):
    """tr S of scipy's exact smoothing spline: its fits to the unit vectors."""
    unit = np.eye(len(t))
    return sum(make_smoothing_spline(t, e, w=w, lam=lam_scipy)(t)[i] for i, e in enumerate(unit))


def test_banded_inverse_is_the_inverse_inside_the_band():
    rng = np.random.default_rng(0)
    n, b = 40, 4
    A = np.zeros((n, n))
    for k in range(b + 1):
        d = rng.uniform(-1, 1, n - k)
        A += np.diag(d, k) + (np.diag(d, -k) if k else 0)
    A += (2 * b + 2) * np.eye(n)  # diagonally dominant: positive definite
    band = np.array([np.concatenate([np.zeros(b - k), np.diag(A, b - k)]) for k in range(b + 1)])
    Z = banded_inverse(cholesky_banded(band))
    inverse = np.linalg.inv(A)
    for k in range(b + 1):
        assert np.allclose(Z[b - k, k:], np.diag(inverse, k), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("spacing", ["even", "random", "clustered"])
def test_influence_trace_is_scipys_exactly(spacing):
    rng = np.random.default_rng(4)
    n = 25
    if spacing == "even":
        t = np.linspace(0.0, 10.0, n)
    elif spacing == "random":
        t = np.sort(rng.uniform(0.0, 10.0, n))
    else:
        t = np.sort(np.concatenate([rng.uniform(0, 0.05, 8), rng.uniform(5, 10, n - 8)]))
    w = rng.uniform(0.5, 2.0, n)
    for lam in (1e-3, 1.0, 1e3):
        problem = casteljau.FittingProblem(Euclidean(1), np.zeros((n, 1)), t, lam=lam, weights=w)
        ours = casteljau.influence_trace(problem)
        assert ours == pytest.approx(scipy_hat_trace(t, 1 / (2 * lam), w), rel=1e-6)
        assert 2.0 - 1e-9 <= ours <= n + 1e-9


def test_influence_trace_limits_without_a_ridge():
    t = np.arange(12.0)
    y = np.zeros((12, 1))
    small = casteljau.FittingProblem(Euclidean(1), y, t, lam=1e-6)
    large = casteljau.FittingProblem(Euclidean(1), y, t, lam=1e8)
    assert casteljau.influence_trace(small) == pytest.approx(2.0, abs=1e-3)
    assert casteljau.influence_trace(large) == pytest.approx(12.0, abs=1e-3)
    # no ridge: at n = 2000 the trace stays above the straight lines' 2 (it was 0.79 with
    # the old ridge of 1e-10 × the mean diagonal, where the exact trace is 5.22)
    many = np.sort(np.random.default_rng(1).uniform(0, 100, 2000))
    big = casteljau.FittingProblem(Euclidean(1), np.zeros((2000, 1)), many, lam=1e-8)
    assert 2.0 < casteljau.influence_trace(big) < 2.1


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gcv_is_scipys_smoothing_spline_on_r1(seed):
    rng = np.random.default_rng(seed)
    m = 30
    t = np.linspace(0, 10, m) + rng.uniform(-0.1, 0.1, m)
    y = np.sin(t) + 0.3 * rng.standard_normal(m)
    spline = make_smoothing_spline(t, y, lam=None)
    result = casteljau.fit(Euclidean(1), y[:, None], t)  # the default: GCV
    s = np.linspace(t[0], t[-1], 1001)
    difference = np.max(np.abs(result.curve(s)[:, 0] - spline(s))) / np.ptp(y)
    assert difference < 1e-5
    search = result.lam_search
    assert search.method == "gcv" and search.fits <= 2
    assert chosen_score(search, result.lam) <= np.min(search.scores) * (1 + SCORE_TIES)
    assert result.converged


def test_the_choice_is_the_best_lam_evaluated_over_the_whole_range():
    M, data = _sphere_data(m=40, noise=0.02)
    result = casteljau.fit(M, data, np.sort(np.random.default_rng(2).uniform(0, 20, 40)))
    search = result.lam_search
    assert chosen_score(search, result.lam) <= np.min(search.scores) * (1 + SCORE_TIES)
    low, high = search.bounds
    traces = search.traces
    assert np.min(traces) < 2.1  # from the straight lines ...
    assert np.max(traces) > 40 - 1.0  # ... to just short of interpolation
    assert low <= result.lam <= high
    assert 1 <= search.fits <= 5


def test_default_fit_does_not_depend_on_the_unit_of_time():
    M, data = _sphere_data()
    hours = np.cumsum(np.random.default_rng(9).uniform(0.5, 6.0, len(data)))
    curves, lams = [], []
    for scale in (1.0, 3600.0, 1.0 / hours[-1]):  # hours, seconds, [0, 1]
        t = hours * scale
        result = casteljau.fit(M, data, t)
        curves.append(result.curve(np.linspace(t[0], t[-1], 301)))
        lams.append(result.lam * scale**3)  # λ in the unit of hours
    for c in curves[1:]:
        assert np.max(M.dist(c, curves[0])) < 1e-7
    assert lams[1] == pytest.approx(lams[0], rel=1e-5)
    assert lams[2] == pytest.approx(lams[0], rel=1e-5)


def test_ties_count_every_point_as_r_does():
    """R's smooth.spline: RSS over every point (the scatter within a tie included) and
    m₊ = all points in GCV's denominator, the leverage of a tie shared by its members."""
    rng = np.random.default_rng(6)
    t = np.repeat(np.sort(rng.uniform(0, 10, 15)), rng.integers(1, 4, 15))
    y = np.sin(t) + 0.2 * rng.standard_normal(len(t))
    result = casteljau.fit(Euclidean(1), y[:, None], t)
    lam = result.lam
    # the same criterion by hand, from scipy's exact spline on the merged points
    times, inverse = np.unique(t, return_inverse=True)
    counts = np.bincount(inverse).astype(float)
    means = np.bincount(inverse, weights=y) / counts
    spline = make_smoothing_spline(times, means, w=counts, lam=1 / (2 * lam))
    rss = np.sum((y - spline(t)) ** 2)
    trace = scipy_hat_trace(times, 1 / (2 * lam), counts)
    gcv = rss / len(t) / (1 - trace / len(t)) ** 2
    assert result.lam_search.score == pytest.approx(gcv, rel=1e-7)


def test_cv_is_leave_one_out_exactly_on_r1():
    rng = np.random.default_rng(8)
    t = np.sort(rng.uniform(0, 10, 20))
    y = np.cos(t) + 0.2 * rng.standard_normal(20)
    result = casteljau.fit(Euclidean(1), y[:, None], t, lam="cv")
    lam_scipy = 1 / (2 * result.lam)
    held_out = []
    for i in range(20):  # the refit without point i: its weight ~0 (so its knot stays)
        w = np.where(np.arange(20) == i, 1e-13, 1.0)
        held_out.append(y[i] - make_smoothing_spline(t, y, w=w, lam=lam_scipy)(t[i]))
    assert result.lam_search.score == pytest.approx(np.mean(np.square(held_out)), rel=1e-6)
    assert result.lam_search.method == "cv" and result.lam_search.folds is None


def test_k_fold_cv_is_deterministic_given_random_state():
    M, data = _sphere_data(m=20)
    a = casteljau.fit(M, data, lam="cv", folds=4, random_state=1)
    b = casteljau.fit(M, data, lam="cv", folds=4, random_state=1)
    assert a.lam == b.lam
    np.testing.assert_array_equal(a.lam_search.scores, b.lam_search.scores)
    assert a.lam_search.folds == 4 and np.isfinite(a.lam) and a.lam > 0


def so3_path(seed, m=60, noise_degrees=0.5):
    rng = np.random.default_rng(seed)
    amplitude = rng.uniform(0.3, 1.2, (3, 3))
    frequency = rng.uniform(0.3, 1.5, (3, 1))
    phase = rng.uniform(0, 2 * np.pi, (3, 3))

    def truth(t):
        t = np.asarray(t)[:, None, None]
        return Rotation.from_rotvec(np.sum(amplitude * np.sin(frequency * t + phase), 1))

    t = np.sort(rng.uniform(0, 10, m))
    noise = Rotation.from_rotvec(np.deg2rad(noise_degrees) * rng.standard_normal((m, 3)) / 3**0.5)
    return t, (truth(t) * noise).as_matrix(), truth


@pytest.mark.parametrize("seed", [1000, 1005, 1007])
def test_gcv_on_so3_finds_the_smooth_truth(seed):
    t, data, truth = so3_path(seed)
    result = casteljau.fit(Rotations(3), data, t)
    grid = np.linspace(t[0], t[-1], 401)
    fitted = Rotation.from_matrix(result.curve(grid))
    error = np.rad2deg(np.mean((fitted.inv() * truth(grid)).magnitude()))
    assert error < 0.6  # 0.5° of noise; λ = 10 is 1.9°-2.7° off on these paths
    search = result.lam_search
    assert search.fits <= 5
    assert chosen_score(search, result.lam) <= np.min(search.scores) * (1 + SCORE_TIES)


def test_too_few_distinct_times_for_an_automatic_lam():
    M, data = _sphere_data(m=3)
    with pytest.raises(ValueError, match="at least 4 distinct data times"):
        casteljau.fit(M, data)
    assert casteljau.fit(M, data, lam=10.0).converged  # a number still works


def test_fit_path_warm_starts_match_cold_fits():
    S2, init = Sphere(2), curve_table1()
    lams = [0.1, 10.0, 1.0]  # any order; returned in this order
    path = casteljau.fit_path(S2, DATA_TABLE1, lams, samples=100, init=init)
    assert list(path.lams) == lams and len(path.results) == 3
    order = np.argsort(lams)
    assert np.all(np.diff(path.data_term[order]) >= -1e-12)  # data term ↑ as λ ↓ ...
    assert np.all(np.diff(path.acceleration[order]) >= 0)  # ... acceleration ↑ as λ ↑
    for lam, result in zip(lams, path.results, strict=True):
        cold = casteljau.fit(S2, DATA_TABLE1, lam=lam, samples=100, init=init)
        assert result.lam == lam and result.converged
        assert result.cost == pytest.approx(cold.cost, rel=1e-10)


def test_bad_lam_choice():
    M, data = _sphere_data(m=6)
    with pytest.raises(ValueError, match=r"lam.*'gcv', 'cv'.*'gvc'"):
        casteljau.fit(M, data, lam="gvc")
    with pytest.raises(ValueError, match="folds"):
        casteljau.fit(M, data, lam="cv", folds=10)
    with pytest.raises(ValueError, match="lams"):
        casteljau.fit_path(M, data, [1.0, np.inf])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="interpolation"):
            casteljau.lam_search.select_lam(
                casteljau.FittingProblem(M, data, lam=np.inf), None, "gcv"
            )


def test_a_very_short_segment_does_not_move_the_search_range():
    """Two fixes 1e-5 apart among unit steps: the problem's own scale λ₀ must not follow the
    short segment's h⁻³ weights, or the bracket misses the minimum (it chose its edge)."""
    rng = np.random.default_rng(1)
    t = np.concatenate([np.arange(20.0), 19 + np.array([1e-5, 2e-5]), 20 + np.arange(20.0)])
    y = np.stack([np.sin(t / 10), np.cos(3 * t / 50)], -1) + 1e-2 * rng.standard_normal((42, 2))
    result = casteljau.fit(Euclidean(2), y, t)
    low, high = result.lam_search.bounds
    assert low * 1e3 < result.lam < high * 1e-3
    # the exact GCV over scipy's splines on a fine grid of λ: its best score is ours
    times, first = np.unique(t, return_index=True)
    best = np.inf
    for lam_scipy in np.logspace(0, 2, 21):
        fitted = [make_smoothing_spline(times, y[first, k], lam=lam_scipy)(t) for k in range(2)]
        rss = np.sum((y - np.stack(fitted, -1)) ** 2)
        trace = scipy_hat_trace(times, lam_scipy)
        best = min(best, rss / len(t) / (1 - trace / len(t)) ** 2)
    assert result.lam_search.score <= best * (1 + 1e-9)


def test_criterion_on_junction_rows_is_the_one_on_the_whole_curve():
    """With knots at the data, the criterion maps only the junctions of its Newton step
    (``FittingProblem._data_rows``): the residuals are those of the whole predicted curve."""
    from casteljau.lam_search import _Criterion

    M, data = _sphere_data(m=25)
    t = np.sort(np.random.default_rng(5).uniform(0, 30, 25))
    problem = casteljau.FittingProblem(M, data, t, lam=3.0)
    assert problem._data_rows is not None
    criterion = _Criterion(problem, "gcv", None, 0)
    criterion.linearise(problem.initial_point(tangent=False))
    for lam in (0.1, 3.0, 300.0):
        step = criterion(lam)[2]
        whole = problem.residuals(criterion.point(step))
        np.testing.assert_allclose(criterion._residuals(step), whole, rtol=1e-12, atol=1e-15)
    # data between the knots: no shortcut
    assert casteljau.FittingProblem(M, data, t, lam=3.0, segments=6)._data_rows is None


def test_the_search_returns_no_fit_that_scores_clearly_worse_than_another():
    """Every fit of the search is scored by its own residuals; the result is never one
    that scores worse than another fit by more than ACTUAL_MARGIN."""
    from casteljau.lam_search import ACTUAL_MARGIN, _Criterion

    M, data = _sphere_data(m=40, noise=0.02)
    t = np.sort(np.random.default_rng(2).uniform(0, 20, 40))
    result = casteljau.fit(M, data, t)
    search = result.lam_search
    for lam in search.choices:
        other = casteljau.fit(M, data, t, lam=float(lam))
        score = _Criterion(other.problem, "gcv", None, 0).actual(other)
        assert search.score <= score * (1 + ACTUAL_MARGIN) * (1 + 1e-9)
