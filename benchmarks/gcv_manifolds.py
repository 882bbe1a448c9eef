"""λ by GCV on S² and SO(3) against known smooth truths: the error of the chosen curve.

Each run draws a smooth path (a sum of a few slow sines in the Lie algebra of SO(3), or
mapped to S² from a tangent plane), samples it at 60 irregular times (sorted uniform on
[0, 10] hours), adds 0.5° of noise, and fits it with ``lam="gcv"``, ``lam="cv"`` and the
former default ``lam=10``.  Reported per run: the λ chosen, the mean angle between the
fitted curve and the truth on a fine grid (degrees), the nonlinear fits the choice cost,
and the seconds.  The same public API runs on older versions of casteljau, so::

    python benchmarks/gcv_manifolds.py                      # this checkout
    PYTHONPATH=/path/to/old/src python benchmarks/gcv_manifolds.py   # another version

prints comparable tables.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

import casteljau
from casteljau import Rotations, Sphere

NOISE_DEGREES = 0.5


def smooth_truth(rng: np.random.Generator, dim: int):
    """A smooth vector-valued function of time: a few slow sines per coordinate."""
    amplitude = rng.uniform(0.3, 1.2, (3, dim))
    frequency = rng.uniform(0.3, 1.5, (3, 1))
    phase = rng.uniform(0, 2 * np.pi, (3, dim))

    def f(t):
        t = np.asarray(t, dtype=float)[:, None, None]
        return np.sum(amplitude * np.sin(frequency * t + phase), axis=1)

    return f


def so3_case(rng: np.random.Generator, m: int):
    f = smooth_truth(rng, 3)

    def truth(t):
        return Rotation.from_rotvec(f(t)).as_matrix()

    t = np.sort(rng.uniform(0.0, 10.0, m))
    noise = Rotation.from_rotvec(
        np.deg2rad(NOISE_DEGREES) * rng.standard_normal((m, 3)) / np.sqrt(3)
    )
    data = (Rotation.from_matrix(truth(t)) * noise).as_matrix()
    return Rotations(3), t, data, truth


def sphere_case(rng: np.random.Generator, m: int):
    f = smooth_truth(rng, 2)
    north = np.array([0.0, 0.0, 1.0])
    S2 = Sphere(2)

    def truth(t):
        v = f(t)
        return S2.exp(np.broadcast_to(north, (len(v), 3)), np.column_stack([v, np.zeros(len(v))]))

    t = np.sort(rng.uniform(0.0, 10.0, m))
    clean = truth(t)
    step = S2.to_tangent(clean, rng.standard_normal(clean.shape))
    step *= np.deg2rad(NOISE_DEGREES) / np.sqrt(2)
    return S2, t, S2.exp(clean, step), truth


def run_case(manifold, t, data, truth, lam):
    begin = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = casteljau.fit(manifold, data, t=t, lam=lam)
    seconds = time.perf_counter() - begin
    grid = np.linspace(t[0], t[-1], 801)
    error = np.rad2deg(np.mean(manifold.dist(result.curve(grid), truth(grid))))
    search = getattr(result, "lam_search", None)
    fits = getattr(search, "fits", 1) if search is not None else 1
    return result.lam, error, fits, seconds, result.converged


def units_table() -> None:
    """One SO(3) track of 20 s with date-time stamps, fitted by default with its float times
    in hours (the default ``time_unit``), in seconds, and rescaled to [0, 1]."""
    rng = np.random.default_rng(2024)
    manifold, t, data, truth = so3_case(rng, 60)
    seconds = 2.0 * t  # 20 s of motion
    stamps = np.datetime64("2026-01-01T00:00:00") + (seconds * 1e6).astype("timedelta64[us]")
    print("\n### One SO(3) track of 20 s with date-time stamps, default fit\n")
    print("| times given as | λ chosen | mean error to the truth ° | λ = 10 instead: error ° |")
    print("|---|---|---|---|")
    grid = np.linspace(seconds[0], seconds[-1], 801)
    truth_s = truth(grid / 2.0)
    cases = (
        ("date-times, time_unit='h'", stamps, dict(time_unit="h"), grid / 3600.0),
        ("date-times, time_unit='s'", stamps, dict(time_unit="s"), grid),
        ("floats in [0, 1]", seconds / seconds[-1], {}, grid / seconds[-1]),
    )
    for label, times, options, float_grid in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            chosen = casteljau.fit(manifold, data, times, **options)
            fixed = casteljau.fit(manifold, data, times, lam=10.0, **options)
        errors = []
        for result in (chosen, fixed):
            relative = float_grid - float_grid[0] + result.curve.domain[0]
            errors.append(np.rad2deg(np.mean(manifold.dist(result.curve(relative), truth_s))))
        print(f"| {label} | {chosen.lam:.4g} | {errors[0]:.3f} | {errors[1]:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9, help="runs per manifold (default 9)")
    parser.add_argument("--points", type=int, default=60, help="samples per path (default 60)")
    parser.add_argument("--units", action="store_true", help="only the time-unit table")
    args = parser.parse_args()
    print(f"casteljau {getattr(casteljau, '__version__', '?')} from {casteljau.__file__}")
    units_table()
    if args.units:
        return
    for name, make in (("S²", sphere_case), ("SO(3)", so3_case)):
        print(f"\n### {name}: {args.points} irregular samples, {NOISE_DEGREES}° noise\n")
        print(
            "| run | GCV λ | GCV error ° | GCV fits | GCV s | CV error ° | CV fits | λ=10 error ° |"
        )
        print("|---|---|---|---|---|---|---|---|")
        errors = {"gcv": [], "cv": [], 10.0: []}
        for run in range(args.runs):
            rng = np.random.default_rng(1000 + run)
            manifold, t, data, truth = make(rng, args.points)
            cells = {lam: run_case(manifold, t, data, truth, lam) for lam in errors}
            for lam, cell in cells.items():
                errors[lam].append(cell[1])
            g, c, f = cells["gcv"], cells["cv"], cells[10.0]
            print(
                f"| {run} | {g[0]:.3g} | {g[1]:.3f} | {g[2]} | {g[3]:.2f} | {c[1]:.3f} | {c[2]} "
                f"| {f[1]:.3f} |"
            )
        median = {k: np.median(v) for k, v in errors.items()}
        worst = {k: np.max(v) for k, v in errors.items()}
        print(
            f"\nmedian error: GCV {median['gcv']:.3f}°, CV {median['cv']:.3f}°, "
            f"λ=10 {median[10.0]:.3f}°; worst: GCV {worst['gcv']:.3f}°, "
            f"CV {worst['cv']:.3f}°, λ=10 {worst[10.0]:.3f}°"
        )


if __name__ == "__main__":
    main()
