"""ℝ¹ against R's ``smooth.spline`` and scipy's exact splines on the 26 + 25 stored sets.

``tests/data/spline_references.json`` holds what R 4.2.2 and scipy computed for them
(``benchmarks/reference_sets.py`` made it; R is not needed here).  The sets with 1000 and
more points run behind the ``sweep`` marker.
"""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, make_smoothing_spline

import casteljau
from casteljau import Euclidean

DATA = json.loads((Path(__file__).parent / "data" / "spline_references.json").read_text())


def _marks(s):
    return [pytest.mark.sweep] if len(s["x"]) >= 1000 else []


FITTING = [pytest.param(s, id=s["name"], marks=_marks(s)) for s in DATA["fitting"]]
INTERPOLATION = [pytest.param(s, id=s["name"]) for s in DATA["interpolation"]]


def arrays(s):
    x, y = np.asarray(s["x"], dtype=float), np.asarray(s["y"], dtype=float)
    w = np.ones(len(x)) if s["w"] is None else np.asarray(s["w"], dtype=float)
    order = np.argsort(x, kind="stable")
    return x[order], y[order], w[order], np.asarray(s["grid"], dtype=float)


def merged(x, y, w):
    """Ties as R's smooth.spline merges them: weighted means, summed weights."""
    times, inverse = np.unique(x, return_inverse=True)
    total = np.bincount(inverse, weights=w)
    return times, np.bincount(inverse, weights=w * y) / total, total


@pytest.mark.parametrize("s", FITTING)
def test_fixed_lam_is_the_exact_smoothing_spline(s):
    x, y, w, grid = arrays(s)
    lam = s["r"]["fixed"]["lam_ours"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning either
        result = casteljau.fit(Euclidean(1), y[:, None], x, lam=lam, weights=w)
    ux, uy, uw = merged(x, y, w)
    exact = make_smoothing_spline(ux, uy, w=uw, lam=1 / (2 * lam))(grid)
    assert result.converged, result.reason
    assert np.max(np.abs(result.curve(grid)[:, 0] - exact)) < 1e-6 * np.ptp(y)


@pytest.mark.parametrize("s", FITTING)
def test_gcv_finds_the_exact_global_minimum(s):
    x, y, w, grid = arrays(s)
    result = casteljau.fit(Euclidean(1), y[:, None], x, weights=w)  # λ by GCV
    reference = s["scipy_gcv"]
    search = result.lam_search
    # our criterion at our choice: not above the exact optimum's (scipy's splines, exact
    # traces, 20 λ a decade then refined), up to rounding
    assert search.score <= reference["refined_score"] * (1 + 1e-6)
    assert search.fits <= 5 and result.converged
    # the curve is scipy's exact smoothing spline at the λ chosen (to 1e-4: scipy merges
    # equal times only, R's rule and ours also times within 1e-6 of their IQR)
    ux, uy, uw = merged(x, y, w)
    exact = make_smoothing_spline(ux, uy, w=uw, lam=1 / (2 * result.lam))(grid)
    assert np.max(np.abs(result.curve(grid)[:, 0] - exact)) < 1e-4 * np.ptp(y)
    # where the optimum is clear (no second minimum within 1e-4 of it), a λ where the
    # reference's grid has its scores within 1e-4 of the optimum's (one grid step either
    # way).  Not closer: on clustered data the criterion is so flat that a λ 1e-4 apart, a
    # matter of its rounding, moves the curve by 1e-4 of the data's range.
    scores = np.asarray(reference["scores"])
    lams = np.log10(np.asarray(reference["lams"]))
    near = scores <= reference["refined_score"] * (1 + 1e-4)
    if near.any() and np.ptp(lams[near]) < 0.5:
        step = float(np.max(np.diff(lams)))
        ours = np.log10(1 / (2 * result.lam))  # in scipy's λ, as the reference's
        assert np.min(lams[near]) - step <= ours <= np.max(lams[near]) + step


@pytest.mark.parametrize("s", FITTING)
def test_gcv_criterion_is_rs_definition(s):
    """At R's own GCV λ, our criterion (ties, weights and all) is the exact one R's
    definition gives there (R's own number differs by its Gram matrix's 0.333)."""
    x, y, w, _ = arrays(s)
    r = s["r"]["gcv"]
    from casteljau.lam_search import _Criterion

    fitted = casteljau.fit(Euclidean(1), y[:, None], x, lam=r["lam_ours"], weights=w)
    criterion = _Criterion(fitted.problem, "gcv", None, 0)
    criterion.linearise(fitted.x)  # as the search does: at a fit
    score, trace, _ = criterion(r["lam_ours"])
    assert score == pytest.approx(r["exact_at_lambda"]["gcv"], rel=1e-6)
    assert trace == pytest.approx(r["exact_at_lambda"]["trace"], rel=1e-6)


@pytest.mark.parametrize("s", INTERPOLATION)
def test_interpolation_is_the_natural_cubic_spline(s):
    x, y = np.asarray(s["x"], dtype=float), np.asarray(s["y"], dtype=float)
    result = casteljau.interpolate(Euclidean(1), y[:, None], t=x)
    grid = np.linspace(x[0], x[-1], 2001)
    natural = CubicSpline(x, y, bc_type="natural")(grid)
    assert result.converged, result.reason
    assert np.max(np.abs(result.curve(grid)[:, 0] - natural)) < 1e-6 * np.ptp(y)
