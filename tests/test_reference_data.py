"""The stored spline references (tests/data/spline_references.json) checked against scipy.

No casteljau code here: these tests check the reference data themselves -- R's fits against
scipy's exact smoothing splines at the converted λ, R's criteria against their formulas, and
the stored GCV curve against make_smoothing_spline and its hat matrix.

R's ``smooth.spline`` does not minimise exactly Σ w r² + λ ∫ f''²: its Gram matrix (Fortran
``sgram``) integrates the square of the linear B'' on each knot interval with ``.3330`` in place
of 1/3 (penalty 0-0.4 % too small, not a multiple of the exact one).  So scipy at ``lam_scipy``
matches R's fitted values only to ~1e-4 of the range of y (up to 6e-5 here), while the same
B-spline problem with the ``.333`` Gram matrix (``penalised_bspline`` below) reproduces them to
~1e-8, which pins down the λ conversion.
"""

import numpy as np
import pytest
from reference_data import (
    fitting_set,
    fitting_sets,
    interpolation_sets,
    load_references,
    scipy_ok_mask,
)
from scipy import sparse
from scipy.interpolate import BSpline, CubicSpline, make_smoothing_spline
from scipy.linalg import solveh_banded

DATA = load_references()
NAMES = [s["name"] for s in DATA["fitting"]]
TIE_FREE = [s["name"] for s in DATA["fitting"] if not s["has_ties"]]
KINDS = ("gcv", "cv", "fixed")
FITS = [
    (s["name"], kind)
    for s in DATA["fitting"]
    for kind in (*KINDS, "cv_with_ties")
    if s["r"].get(kind) is not None
]
# tolerances, times the range of y
SCIPY_TOL = 1e-4  # scipy vs R's fitted values: R's .3330 (see the module docstring); max 8e-5
# scipy vs R's predictions between the data: the .3330 shifts the shape inside wide gaps and,
# near interpolation, the end conditions (max 4e-3, clustered design with gap ratio 1e5)
SCIPY_PRED_TOL = 1e-2
R_PENALTY_TOL = 3e-7  # the .333 reproduction vs R's fitted values (max 7e-8)
R_PENALTY_PRED_TOL = 1e-5  # ... and predictions (max 4e-6, gap ratio 1e5)

# sets where R's GCV choice is not the global minimum of the exact GCV curve, and why
R_GCV_ELSEWHERE = {
    # spar at its upper bound 1.5: the minimum lies beyond R's search interval
    "irr_sine_n2000_offset": "search bound",
    # a local minimum; the global one lies beyond R's search interval
    "clu_sine_r1e5_n150": "search bound",
    "clu_mix_r1e5_n200_offset": "search bound",
    # Brent's search drifted into the interpolation plateau (lambda -> 0), whose criterion
    # values R computes with round-off noise
    "irr_sine_n75_y1e3": "interpolation",
}


def merged(s):
    """Unique sorted x, summed original weights, weighted means (y itself at untied x),
    within-tie scatter."""
    w = np.ones(s["n"]) if s["w"] is None else s["w"]
    ux, inverse, counts = np.unique(s["x"], return_inverse=True, return_counts=True)
    W = np.bincount(inverse, w)
    ybar = np.bincount(inverse, w * s["y"]) / W
    single = counts[inverse] == 1
    ybar[inverse[single]] = s["y"][single]
    r = np.where(single, 0.0, s["y"] - ybar[inverse])
    return ux, W, ybar, float(np.sum(w * r**2))


def penalised_bspline(x, y, w, lam, third):
    """min Σ w (y - f)² + lam cᵀGc over cubic splines with knots at all x, G as R's sgram:
    per knot interval B'' = a + b s (s ∈ [0, 1]) and ∫ = h (a² + a b + third · b²)."""
    nk = len(x) + 2
    t = np.r_[[x[0]] * 3, x, [x[-1]] * 3]
    B = BSpline.design_matrix(x, t, 3)
    second = sparse.csr_matrix(BSpline(t, np.eye(nk), 3).derivative(2)(x))
    h = sparse.diags(np.diff(x))
    a, b = second[:-1], second[1:] - second[:-1]
    G = a.T @ h @ a + 0.5 * (b.T @ h @ a + a.T @ h @ b) + third * (b.T @ h @ b)
    M = sparse.dia_matrix(B.T @ sparse.diags(w) @ B + lam * G)
    bands = np.zeros((4, nk))  # upper banded form for solveh_banded
    for k in range(4):
        bands[3 - k, k:] = M.diagonal(k)
    return BSpline(t, solveh_banded(bands, B.T @ (w * y)), 3)


def span(s):
    return float(np.ptp(s["y"]))


# ---------------------------------------------------------------------------- the file


def test_json_loads_and_is_complete():
    assert DATA["grid_points"] == 201
    assert len(DATA["fitting"]) == 26
    assert len(DATA["interpolation"]) == 25
    assert len(set(NAMES)) == len(NAMES)
    for s in fitting_sets():
        n, nx = s["n"], s["n_unique"]
        assert len(s["x"]) == len(s["y"]) == n
        assert s["w"] is None or (len(s["w"]) == n and np.all(s["w"] > 0))
        r = s["r"]
        assert r["echo_exact"]
        np.testing.assert_array_equal(r["x"], np.unique(s["x"]))
        assert len(r["w"]) == len(r["yin"]) == nx
        assert len(s["grid"]) == 201
        for kind in (*KINDS, "cv_with_ties"):
            fit = r.get(kind)
            if kind == "cv" and s["has_ties"]:
                assert fit is None and r["cv_with_ties"] is not None
                continue
            if fit is None:
                continue
            assert len(fit["y"]) == len(fit["lev"]) == nx
            assert len(fit["pred"]) == 201
            assert np.all(np.isfinite(fit["y"])) and np.all(np.isfinite(fit["pred"]))
            assert fit["lambda"] > 0 and fit["lam_scipy"] > 0
        curve = s["scipy_gcv"]
        assert len(curve["lams"]) == len(curve["scores"]) == len(curve["traces"])


def test_designs_cover_the_brief():
    fit = fitting_sets()
    ns = {s["n"] for s in fit}
    assert {8, 12, 20, 50, 100, 300, 1000, 2000} <= ns
    assert min(s["noise"] for s in fit) == pytest.approx(1e-3)
    assert max(s["noise"] for s in fit) == pytest.approx(1.0)
    assert {s["design"] for s in fit} == {"regular", "irregular", "clustered"}
    assert max(s["gap_ratio"] for s in fit if s["design"] == "clustered") > 0.9e5
    assert sum(s["w"] is not None for s in fit) >= 4
    ties = [s for s in fit if s["has_ties"]]
    assert len(ties) >= 4
    for s in ties:
        counts = np.unique(s["x"], return_counts=True)[1]
        assert counts.max() <= 4 and counts.max() >= 2
    interp = interpolation_sets()
    assert min(s["n"] for s in interp) == 4 and max(s["n"] for s in interp) == 500
    ratios = np.array([s["gap_ratio"] for s in interp])
    for target in (1.0, 1e1, 1e2, 1e3, 1e4, 1e5):
        assert np.any(np.abs(ratios / target - 1) < 1e-6), target


def test_interpolation_sets():
    for s in interpolation_sets():
        x, y = s["x"], s["y"]
        h = np.diff(x)
        assert np.all(h > 0)
        assert s["gap_ratio"] == h.max() / h.min()
        spline = CubicSpline(x, y, bc_type="natural")
        np.testing.assert_allclose(spline(x), y, rtol=0, atol=1e-9 * np.ptp(y))


# ---------------------------------------------------------------------------- λ conventions


@pytest.mark.parametrize("name", NAMES)
def test_lambda_conversions(name):
    s = fitting_set(name)
    w = np.ones(s["n"]) if s["w"] is None else s["w"]
    r = np.ptp(s["x"])
    for kind in (*KINDS, "cv_with_ties"):
        fit = s["r"].get(kind)
        if fit is None:
            continue
        lam_scipy = fit["lambda"] * r**3 * w.sum() / np.count_nonzero(w > 0)
        assert fit["lam_scipy"] == pytest.approx(lam_scipy, rel=1e-14)
        assert fit["lam_ours"] == pytest.approx(1.0 / (2.0 * fit["lam_scipy"]), rel=1e-14)
    assert s["r"]["fixed"]["lambda"] == pytest.approx(10 * s["r"]["gcv"]["lambda"], rel=1e-15)


# ---------------------------------------------------------------------------- R vs scipy


@pytest.mark.parametrize("name", TIE_FREE)
def test_scipy_at_r_gcv_lambda_matches_r(name):
    """The brief's check: make_smoothing_spline(x, y, w, lam_scipy) at R's GCV λ."""
    s = fitting_set(name)
    order = np.argsort(s["x"])
    x, y = s["x"][order], s["y"][order]
    w = None if s["w"] is None else s["w"][order]
    fit = s["r"]["gcv"]
    spline = make_smoothing_spline(x, y, w, lam=fit["lam_scipy"])
    np.testing.assert_allclose(spline(s["r"]["x"]), fit["y"], rtol=0, atol=SCIPY_TOL * span(s))


@pytest.mark.parametrize(("name", "kind"), FITS)
def test_r_fits_against_scipy_and_r_penalty(name, kind):
    s = fitting_set(name)
    fit = s["r"][kind]
    ux, W, ybar, _ = merged(s)
    np.testing.assert_array_equal(ux, s["r"]["x"])
    np.testing.assert_allclose(s["r"]["yin"], ybar, rtol=1e-14, atol=1e-14 * span(s))
    np.testing.assert_allclose(s["r"]["w"], W * s["n"] / W.sum(), rtol=1e-14)
    spline = make_smoothing_spline(ux, ybar, W, lam=fit["lam_scipy"])
    np.testing.assert_allclose(spline(ux), fit["y"], rtol=0, atol=SCIPY_TOL * span(s))
    pred = spline(s["grid"])
    np.testing.assert_allclose(pred, fit["pred"], rtol=0, atol=SCIPY_PRED_TOL * span(s))
    r_like = penalised_bspline(ux, ybar, W, fit["lam_scipy"], third=0.333)
    np.testing.assert_allclose(r_like(ux), fit["y"], rtol=0, atol=R_PENALTY_TOL * span(s))
    pred = r_like(s["grid"])
    np.testing.assert_allclose(pred, fit["pred"], rtol=0, atol=R_PENALTY_PRED_TOL * span(s))


@pytest.mark.parametrize("name", ["reg_sine_n8", "wgt_reg_sine_n50", "tie_wgt_poly_n120"])
def test_exact_third_is_scipy(name):
    """With 1/3 the B-spline problem is scipy's (the natural smoothing spline)."""
    s = fitting_set(name)
    ux, W, ybar, _ = merged(s)
    lam = s["r"]["gcv"]["lam_scipy"]
    exact = penalised_bspline(ux, ybar, W, lam, third=1.0 / 3.0)
    spline = make_smoothing_spline(ux, ybar, W, lam=lam)
    np.testing.assert_allclose(exact(s["grid"]), spline(s["grid"]), atol=1e-10 * span(s))


# ---------------------------------------------------------------------------- R's criteria


@pytest.mark.parametrize("name", NAMES)
def test_r_criteria_formulas(name):
    """GCV = [(SSW + Σ W̃ (ȳ - f)²)/m₊] / (1 - df/m₊)², CV = mean W̃ (ȳ - f)²/(1 - lev)², with
    W̃ the weights normalised to sum to m₊ and df = Σ lev, from R's own stored outputs."""
    s = fitting_set(name)
    r = s["r"]
    m = s["n"]
    _, W, _, ssw = merged(s)
    ssw_normalised = ssw * m / W.sum()
    assert r["ssw"] == pytest.approx(ssw_normalised, rel=1e-10, abs=1e-300)
    for kind in (*KINDS, "cv_with_ties"):
        fit = r.get(kind)
        if fit is None:
            continue
        df = fit["lev"].sum()
        assert fit["df"] == pytest.approx(df, rel=1e-13)
        rss = ssw_normalised + np.sum(r["w"] * (r["yin"] - fit["y"]) ** 2)
        gcv = (rss / m) / (1 - df / m) ** 2
        assert fit["crit_at_lambda"]["gcv"] == pytest.approx(gcv, rel=1e-12)
        assert fit["pen_crit"] == pytest.approx(np.sum(r["w"] * (r["yin"] - fit["y"]) ** 2))
        if kind in ("gcv", "fixed"):
            # R's cv.crit is the same GCV on the original points (all weights positive)
            assert fit["cv_crit"] == pytest.approx(gcv, rel=1e-9)
        if kind == "fixed":
            assert fit["crit"] == pytest.approx(gcv, rel=1e-9)
        if kind in ("gcv", "cv", "cv_with_ties") and not fit["near_interpolation"]:
            # crit belongs to Brent's best spar, the fit to the last one evaluated (close)
            own = gcv if kind == "gcv" else fit["crit_at_lambda"]["cv"]
            assert fit["crit"] == pytest.approx(own, rel=1e-5)
        if kind == "cv" and not fit["near_interpolation"]:
            cv = np.mean(r["w"] * (r["yin"] - fit["y"]) ** 2 / (1 - fit["lev"]) ** 2)
            assert fit["cv_crit"] == pytest.approx(cv, rel=1e-9)


# ---------------------------------------------------------------------------- the GCV curve


@pytest.mark.parametrize("name", NAMES)
def test_gcv_curve_shape(name):
    s = fitting_set(name)
    curve = s["scipy_gcv"]
    lams, scores, traces = curve["lams"], curve["scores"], curve["traces"]
    k = np.log10(lams) * DATA["per_decade"]
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    assert np.all(np.diff(np.round(k)) == 1)
    assert np.all(np.diff(traces) < 0)
    quarter = DATA["per_decade"] // 4  # the ends are placed to a quarter decade
    assert traces[0] >= s["n_unique"] - 0.5 > traces[quarter]
    assert traces[-1] <= 2.02 < traces[-1 - quarter]
    i = int(np.argmin(scores))
    assert curve["best_lam"] == lams[i] and curve["best_score"] == scores[i]
    assert curve["refined_score"] <= curve["best_score"]
    assert lams[max(i - 1, 0)] <= curve["refined_lam"] <= lams[min(i + 1, len(lams) - 1)]
    assert not curve["best_at_edge"]
    limit = curve["interpolation_limit_score"]
    assert (limit is None) == s["has_ties"]
    if limit is not None:
        assert limit > curve["refined_score"]  # the global minimum is inside the grid


def gcv_with_scipy(s, lam):
    """GCV with make_smoothing_spline and the exact trace of its hat matrix."""
    ux, W, ybar, ssw = merged(s)
    n = len(ux)
    spline = make_smoothing_spline(ux, np.column_stack([ybar, np.eye(n)]), W, lam=lam)
    values = spline(ux)
    trace = np.trace(values[:, 1:])
    rss = ssw + np.sum(W * (ybar - values[:, 0]) ** 2)
    return (rss / W.sum()) / (1 - trace / s["n"]) ** 2, trace


@pytest.mark.parametrize("name", [s["name"] for s in DATA["fitting"] if s["n_unique"] <= 300])
def test_gcv_curve_against_scipy(name):
    s = fitting_set(name)
    curve = s["scipy_gcv"]
    ok = scipy_ok_mask(curve)
    assert ok[np.argmin(curve["scores"])]
    picks = np.unique(
        np.r_[np.argmin(curve["scores"]), np.nonzero(ok)[0][:: max(ok.sum() // 4, 1)]]
    )
    for i in picks:
        score, trace = gcv_with_scipy(s, curve["lams"][i])
        assert score == pytest.approx(curve["scores"][i], rel=1e-8)
        assert trace == pytest.approx(curve["traces"][i], abs=1e-6)
    i = np.argmin(curve["scores"])
    # scipy loses digits at large lam; near the end of its accurate range allow 1e-6
    rel = 1e-8 if ok[max(i - 3, 0) : i + 4].all() else 1e-6
    score, _ = gcv_with_scipy(s, curve["refined_lam"])
    assert score == pytest.approx(curve["refined_score"], rel=rel)


@pytest.mark.parametrize("name", NAMES)
def test_r_gcv_choice_against_exact_minimum(name):
    """R's GCV λ (converted) is the exact GCV minimum to ~0.5 % in λ and ~1e-7 in criterion,
    except for the sets in R_GCV_ELSEWHERE."""
    s = fitting_set(name)
    fit, curve = s["r"]["gcv"], s["scipy_gcv"]
    excess = fit["exact_at_lambda"]["gcv"] / curve["refined_score"] - 1
    assert excess >= -1e-12
    ratio = fit["lam_scipy"] / curve["refined_lam"]
    lo, hi = s["r"]["search_lam_scipy"]
    if name in R_GCV_ELSEWHERE:
        assert excess > 1e-4
        if R_GCV_ELSEWHERE[name] == "search bound":
            assert not lo <= curve["refined_lam"] <= hi
        else:
            assert fit["near_interpolation"]
    else:
        assert abs(np.log(ratio)) < 5e-3
        assert excess < 2e-7
