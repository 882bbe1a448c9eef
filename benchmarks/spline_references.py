"""casteljau on ℝ¹ against R's ``smooth.spline`` and scipy's exact splines, on 26 stored sets.

The sets and what R 4.2.2 and scipy computed for them are in
``tests/data/spline_references.json`` (made by ``benchmarks/reference_sets.py``: n from 8
to 2000, noise 1e-3 to 1 of the range, regular, irregular and clustered times up to gap
ratios of 10⁵, weights, ties).  Two tables:

* **fixed λ**: ``fit(Euclidean(1), y, t, lam=λ, weights=w)`` at R's fixed λ (10 × its GCV
  λ), converted to our convention, against scipy's ``make_smoothing_spline`` at the same λ
  (ties merged into weighted means, as both R and we do), largest distance on R's grid of
  201 times relative to the range of y; and whether the fit said it converged.
* **GCV**: ``fit(Euclidean(1), y, t, weights=w)`` (λ by GCV) against the exact GCV optimum
  (scipy's splines and exact traces on a grid of 20 λ per decade, refined): the ratio of
  λ, the criterion at our choice over the optimum's, the curve difference relative to the
  range, and R's own choice (its criterion over the optimum's).

Only the public API is used, so an older version runs it too::

    python benchmarks/spline_references.py
    PYTHONPATH=/path/to/old/src python benchmarks/spline_references.py
"""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.interpolate import make_smoothing_spline

import casteljau
from casteljau import Euclidean

DATA = Path(__file__).resolve().parent.parent / "tests" / "data" / "spline_references.json"


def merged(x, y, w):
    """Ties merged into weighted means with summed weights (R's smooth.spline)."""
    times, inverse = np.unique(x, return_inverse=True)
    wsum = np.bincount(inverse, weights=w)
    return times, np.bincount(inverse, weights=w * y) / wsum, wsum


def main() -> None:
    sets = json.loads(DATA.read_text())["fitting"]
    print(f"casteljau from {casteljau.__file__}\n")
    print(
        "| set | n | fixed λ: distance to scipy | converged | GCV: λ / optimum "
        "| GCV score / optimum's | distance to the optimum's curve | R's score / optimum's "
        "| fits | s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    worst_fixed, worst_gcv = 0.0, 0.0
    for s in sets:
        x, y = np.asarray(s["x"]), np.asarray(s["y"])
        w = np.ones(len(x)) if s["w"] is None else np.asarray(s["w"])
        order = np.argsort(x, kind="stable")
        x, y, w = x[order], y[order], w[order]
        grid = np.asarray(s["grid"])
        spread = np.ptp(y)
        ux, uy, uw = merged(x, y, w)
        lam = s["r"]["fixed"]["lam_ours"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fixed = casteljau.fit(Euclidean(1), y[:, None], x, lam=lam, weights=w)
        exact = make_smoothing_spline(ux, uy, w=uw, lam=1 / (2 * lam))(grid)
        d_fixed = np.max(np.abs(fixed.curve(grid)[:, 0] - exact)) / spread
        reference = s["scipy_gcv"]
        best_lam_ours = 1 / (2 * reference["refined_lam"])
        begin = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            chosen = casteljau.fit(Euclidean(1), y[:, None], x, lam="gcv", weights=w)
        seconds = time.perf_counter() - begin
        optimum = make_smoothing_spline(ux, uy, w=uw, lam=reference["refined_lam"])(grid)
        d_gcv = np.max(np.abs(chosen.curve(grid)[:, 0] - optimum)) / spread
        search = chosen.lam_search
        score = getattr(search, "score", None)
        score_ratio = "" if score is None else f"{score / reference['refined_score']:.8f}"
        r_ratio = s["r"]["gcv"]["exact_at_lambda"]["gcv"] / reference["refined_score"]
        worst_fixed, worst_gcv = max(worst_fixed, d_fixed), max(worst_gcv, d_gcv)
        print(
            f"| {s['name']} | {len(x)} | {d_fixed:.1e} | {fixed.converged} "
            f"| {chosen.lam / best_lam_ours:.4f} | {score_ratio} | {d_gcv:.1e} "
            f"| {r_ratio:.6f} | {search.fits} | {seconds:.2f} |"
        )
    print(f"\nworst distance: fixed λ {worst_fixed:.1e}, GCV {worst_gcv:.1e} (of the range)")


if __name__ == "__main__":
    main()
