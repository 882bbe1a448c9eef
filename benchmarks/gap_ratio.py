"""Interpolation and fixed-λ fits on ℝ¹ at gap ratios 1 to 10⁵, against exact splines.

For each gap ratio (longest step / shortest step of 40 times on [0, 10]) and a few seeds:
``interpolate(Euclidean(1), y, t=x)`` against the natural cubic spline (scipy's
``CubicSpline(bc_type="natural")``), and ``fit(..., lam=λ)`` against the natural cubic
smoothing spline computed by Reinsch's algorithm in 50-digit arithmetic (mpmath; scipy's
``make_smoothing_spline`` itself is shown beside it, since it loses digits at large gap
ratios).  Errors are the largest distance on a fine grid, relative to the range of the
data; iterations and ``converged`` are the fit's own.  Only the public API is used, so an
older version runs it too::

    python benchmarks/gap_ratio.py
    PYTHONPATH=/path/to/old/src python benchmarks/gap_ratio.py
"""

from __future__ import annotations

import argparse
import warnings

import mpmath as mp
import numpy as np
from scipy.interpolate import CubicSpline, make_smoothing_spline

import casteljau
from casteljau import Euclidean

mp.mp.dps = 50


def gapped_times(rng, n, ratio, span=10.0):
    steps = np.ones(n - 1) if ratio == 1 else np.exp(rng.uniform(0.0, np.log(ratio), n - 1))
    if ratio != 1:
        steps[0], steps[1] = 1.0, ratio
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return span * t / t[-1]


def reinsch(x, y, alpha):
    """Values and second derivatives at the knots of the natural smoothing spline
    minimising Σ (y - g)² + α ∫ g''², in 50-digit arithmetic (Green & Silverman, §2.3)."""
    X = [mp.mpf(float(v)) for v in x]
    Y = mp.matrix([mp.mpf(float(v)) for v in y])
    n, h = len(X), [X[i + 1] - X[i] for i in range(len(X) - 1)]
    Q, R = mp.zeros(n, n - 2), mp.zeros(n - 2, n - 2)
    for j in range(n - 2):
        i = j + 1
        Q[i - 1, j], Q[i, j], Q[i + 1, j] = 1 / h[i - 1], -1 / h[i - 1] - 1 / h[i], 1 / h[i]
        R[j, j] = (h[i - 1] + h[i]) / 3
        if j + 1 < n - 2:
            R[j, j + 1] = R[j + 1, j] = h[i] / 6
    gamma = mp.lu_solve(R + mp.mpf(alpha) * (Q.T * Q), Q.T * Y)
    g = Y - mp.mpf(alpha) * (Q * gamma)
    return X, [g[i] for i in range(n)], [mp.mpf(0)] + [gamma[j] for j in range(n - 2)] + [0]


def evaluate(X, g, gamma, t):
    knots = np.array([float(v) for v in X])
    out = []
    for s in t:
        i = int(np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(X) - 2))
        h = X[i + 1] - X[i]
        a, b = (X[i + 1] - mp.mpf(float(s))) / h, (mp.mpf(float(s)) - X[i]) / h
        out.append(
            a * g[i]
            + b * g[i + 1]
            + ((a**3 - a) * gamma[i] + (b**3 - b) * gamma[i + 1]) * h * h / 6
        )
    return np.array([float(v) for v in out])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--lam", type=float, default=0.5, help="λ of the fits (default 0.5)")
    args = parser.parse_args()
    print(f"casteljau from {casteljau.__file__}; 40 points, fits at λ = {args.lam}\n")
    print(
        "| gap ratio | interpolation error | iterations | converged | fit error | iterations "
        "| converged | scipy's make_smoothing_spline error |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for ratio in (1, 10, 1e2, 1e3, 1e4, 1e5):
        cells = []
        for seed in range(args.seeds):
            rng = np.random.default_rng(100 + seed)
            x = gapped_times(rng, 40, ratio)
            y = np.sin(x) + 0.3 * rng.standard_normal(len(x))
            grid = np.linspace(x[0], x[-1], 2001)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                interpolated = casteljau.interpolate(Euclidean(1), y[:, None], t=x)
                fitted = casteljau.fit(Euclidean(1), y[:, None], t=x, lam=args.lam)
            natural = CubicSpline(x, y, bc_type="natural")(grid)
            exact = evaluate(*reinsch(x, y, 1.0 / (2.0 * args.lam)), grid)
            scipy_fit = make_smoothing_spline(x, y, lam=1.0 / (2.0 * args.lam))(grid)
            spread = np.ptp(y)
            cells.append(
                (
                    np.max(np.abs(interpolated.curve(grid)[:, 0] - natural)) / spread,
                    interpolated.iterations,
                    interpolated.converged,
                    np.max(np.abs(fitted.curve(grid)[:, 0] - exact)) / spread,
                    fitted.iterations,
                    fitted.converged,
                    np.max(np.abs(scipy_fit - exact)) / spread,
                )
            )
        c = list(zip(*cells, strict=True))
        print(
            f"| {ratio:.0e} | {max(c[0]):.1e} | {max(c[1])} | {all(c[2])} | {max(c[3]):.1e} "
            f"| {max(c[4])} | {all(c[5])} | {max(c[6]):.1e} |"
        )


if __name__ == "__main__":
    main()
