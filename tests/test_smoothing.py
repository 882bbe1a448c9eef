"""λ from the data (GCV, k-fold CV) and λ paths."""

import warnings

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline

import casteljau
from casteljau import Euclidean, Sphere
from casteljau.experiments import DATA_TABLE1, curve_table1


def _sphere_data(m=30, seed=3, noise=0.05):
    rng = np.random.default_rng(seed)
    M = Sphere(2)
    s = np.linspace(0, 1, m)
    a, b = 2.0 * s, 0.6 * np.sin(2 * np.pi * s)
    clean = np.stack([np.cos(a) * np.cos(b), np.sin(a) * np.cos(b), np.sin(b)], -1)
    data = M.exp(clean, M.to_tangent(clean, noise * rng.standard_normal((m, 3))))
    return M, data


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gcv_is_scipy_smoothing_spline_on_r1(seed):
    rng = np.random.default_rng(seed)
    m = 30
    t = np.linspace(0, 10, m) + rng.uniform(-0.1, 0.1, m)
    y = np.sin(t) + 0.3 * rng.standard_normal(m)
    spline = make_smoothing_spline(t, y, lam=None)
    result = casteljau.fit(Euclidean(1), y[:, None], t, lam="gcv", knots=t, samples=1201)
    s = np.linspace(t[0], t[-1], 1001)
    difference = np.max(np.abs(result.curve(s)[:, 0] - spline(s))) / np.ptp(y)
    assert difference < 1e-4
    assert result.lam == pytest.approx(result.lam_search.lams[np.argmin(result.lam_search.scores)])
    assert len(result.lam_search.lams) == len(result.lam_search.scores)


def test_gcv_curve_does_not_depend_on_the_unit_of_time():
    M, data = _sphere_data()
    hours = np.arange(len(data), dtype=float) * 3.0
    curves, lams = [], []
    for t in (hours, hours / 24.0, hours / hours[-1]):
        result = casteljau.fit(M, data, t, lam="gcv", knots=t, samples=401)
        curves.append(result.curve(np.linspace(t[0], t[-1], 301)))
        lams.append(result.lam * (t[-1] / hours[-1]) ** 3)  # λ in the unit of hours
    for c in curves[1:]:
        assert np.max(M.dist(c, curves[0])) < 1e-6
    assert lams[1] == pytest.approx(lams[0], rel=1e-4)
    assert lams[2] == pytest.approx(lams[0], rel=1e-4)


def test_cv_is_deterministic_given_random_state():
    M, data = _sphere_data(m=20)
    kw = dict(samples=201, folds=4)
    a = casteljau.fit(M, data, lam="cv", random_state=1, **kw)
    b = casteljau.fit(M, data, lam="cv", random_state=1, **kw)
    assert a.lam == b.lam
    np.testing.assert_array_equal(a.lam_search.scores, b.lam_search.scores)
    assert a.lam_search.method == "cv" and a.lam_search.folds == 4
    assert np.isfinite(a.lam) and a.lam > 0


def test_fit_path_warm_starts_match_cold_fits():
    S2, init = Sphere(2), curve_table1()
    lams = [0.1, 10.0, 1.0]  # any order; returned in this order
    path = casteljau.fit_path(S2, DATA_TABLE1, lams, samples=100, init=init)
    assert list(path.lams) == lams and len(path.results) == 3
    order = np.argsort(lams)
    assert np.all(np.diff(path.data_term[order]) >= -1e-12)  # data term ↑ as λ ↓ ...
    assert np.all(np.diff(path.acceleration[order]) >= 0)  # ... acceleration ↑ as λ ↑
    lam_data = path.data_term / np.asarray(lams)  # Σ w d² / 2: non-increasing as λ grows
    assert np.all(np.diff(lam_data[order]) <= 1e-12)
    for lam, result in zip(lams, path.results, strict=True):
        cold = casteljau.fit(S2, DATA_TABLE1, lam=lam, samples=100, init=init)
        assert result.lam == lam
        assert result.cost == pytest.approx(cold.cost, rel=1e-8)


def test_bad_lam_choice():
    M, data = _sphere_data(m=6)
    with pytest.raises(ValueError, match=r"lam.*'gcv', 'cv'.*'gvc'"):
        casteljau.fit(M, data, lam="gvc")
    with pytest.raises(ValueError, match="folds"):
        casteljau.fit(M, data, lam="cv", folds=10)
    with pytest.raises(ValueError, match="lams"):
        casteljau.fit_path(M, data, [1.0, np.inf])


def test_influence_trace_limits():
    t = np.arange(12.0)  # the problem's scale λ₀ ≈ 73 (time⁻³)
    y = np.zeros((12, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        small = casteljau.FittingProblem(Euclidean(1), y, t, lam=1e-4, knots=t)
        large = casteljau.FittingProblem(Euclidean(1), y, t, lam=1e8, knots=t)
    assert casteljau.influence_trace(small) == pytest.approx(2.0, abs=0.05)
    assert casteljau.influence_trace(large) == pytest.approx(12.0, abs=0.05)
