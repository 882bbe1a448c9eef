"""λ chosen from the data: GCV and 5-fold CV against the best λ on a fine grid.

Noisy samples of a known smooth curve on S² and on SO(3) (60 times, knots at the data
times).  For each choice: the chosen λ, the RMS geodesic distance of the fitted curve to the
true curve (on 600 times), the best such error over a fine grid of λ (a warm-started
``fit_path``), their ratio, and the time of the choice.  Also ℝ¹: GCV against
``scipy.interpolate.make_smoothing_spline(lam=None)``.

    python benchmarks/lambda_choice.py
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.interpolate import make_smoothing_spline

import casteljau
from casteljau import Euclidean, Rotations, Sphere


def skew(v):
    x, y, z = np.moveaxis(np.asarray(v, dtype=float), -1, 0)
    zero = np.zeros_like(x)
    return np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)],
        -2,
    )


def sphere_case(rng, m=60, noise=0.05):
    M = Sphere(2)
    t = np.arange(float(m))

    def truth(s):
        s = np.asarray(s, dtype=float) / (m - 1)
        a, b = 3.0 * s, 0.8 * np.sin(2.0 * np.pi * s)
        return np.stack([np.cos(a) * np.cos(b), np.sin(a) * np.cos(b), np.sin(b)], -1)

    clean = truth(t)
    xi = rng.standard_normal((m, 3)) * noise
    data = M.exp(clean, M.to_tangent(clean, xi))
    return "S²", M, t, data, truth


def rotation_case(rng, m=60, noise=0.05):
    M = Rotations(3)
    t = np.arange(float(m))
    base = M.exp(np.eye(3), skew([0.3, -0.2, 0.5]))

    def truth(s):
        s = np.asarray(s, dtype=float) / (m - 1)
        w = np.stack([1.2 * np.sin(2.0 * s), 0.8 * np.cos(3.0 * s) - 0.8, 1.5 * s], -1)
        return M.exp(np.broadcast_to(base, (*s.shape, 3, 3)), skew(w))

    clean = truth(t)
    data = M.exp(clean, skew(rng.standard_normal((m, 3)) * noise))
    return "SO(3)", M, t, data, truth


def error(M, curve, truth, t):
    s = np.linspace(t[0], t[-1], 600)
    return float(np.sqrt(np.mean(M.dist(curve(s), truth(s)) ** 2)))


def run_manifold(case):
    name, M, t, data, truth = case
    rows = {}
    for method in ("gcv", "cv"):
        start = time.perf_counter()
        result = casteljau.fit(M, data, t, lam=method, knots=t)
        rows[method] = (result.lam, error(M, result.curve, truth, t), time.perf_counter() - start)
        bounds = result.lam_search.bounds
    lo, hi = np.log10(bounds[0]), np.log10(bounds[1])
    grid = np.logspace(lo, hi, round(8 * (hi - lo)) + 1)
    start = time.perf_counter()
    path = casteljau.fit_path(M, data, grid, t, knots=t)
    errors = np.array([error(M, r.curve, truth, t) for r in path.results])
    best = int(np.argmin(errors))
    # refine the grid's best on a finer grid around it
    fine = np.logspace(
        np.log10(grid[max(best - 1, 0)]), np.log10(grid[min(best + 1, len(grid) - 1)]), 17
    )
    path_fine = casteljau.fit_path(M, data, fine, t, knots=t)
    errors_fine = np.array([error(M, r.curve, truth, t) for r in path_fine.results])
    best_err = float(min(errors.min(), errors_fine.min()))
    best_lam = float(
        fine[np.argmin(errors_fine)] if errors_fine.min() < errors.min() else grid[best]
    )
    grid_time = time.perf_counter() - start
    print(f"\n{name}: 60 noisy samples (σ = 0.05 rad), knots at the data")
    print(
        f"  best λ on the grid {best_lam:.4g}: error {best_err:.5f}  "
        f"(grid of {len(grid) + 17} fits, {grid_time:.2f} s)"
    )
    for method, (lam, err, seconds) in rows.items():
        print(
            f"  {method:>3}: λ = {lam:.4g}  error {err:.5f}  ratio to best {err / best_err:.3f}  "
            f"time {seconds:.2f} s"
        )


def run_euclidean(n_sets=3, m=40):
    rng = np.random.default_rng(1)
    print("ℝ¹: GCV against make_smoothing_spline(lam=None), knots at the data")
    for k in range(n_sets):
        t = np.linspace(0, 10, m) + rng.uniform(-0.08, 0.08, m)
        y = np.sin(t) + 0.3 * rng.standard_normal(m)
        spline = make_smoothing_spline(t, y, lam=None)
        start = time.perf_counter()
        result = casteljau.fit(Euclidean(1), y[:, None], t, lam="gcv", knots=t)
        seconds = time.perf_counter() - start
        s = np.linspace(t[0], t[-1], 2001)
        diff = np.max(np.abs(result.curve(s)[:, 0] - spline(s))) / np.ptp(y)
        print(
            f"  set {k}: λ = {result.lam:.6g} (scipy lam = 1/(2λ) = {1 / (2 * result.lam):.6g}), "
            f"max |curve difference| / spread = {diff:.2e}, {seconds:.2f} s"
        )


def main():
    warnings.simplefilter("ignore", RuntimeWarning)
    run_euclidean()
    rng = np.random.default_rng(7)
    run_manifold(sphere_case(rng))
    run_manifold(rotation_case(rng))


if __name__ == "__main__":
    main()
