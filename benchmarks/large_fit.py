"""A large fit: 2000 noisy points on S², 20 cubic segments, N = 4001 acceleration samples.

Run: ``python benchmarks/large_fit.py [--points 2000] [--segments 20] [--samples 4001]``.
Prints the time of one cost+gradient evaluation, of 100 solver iterations, and the peak
memory of the fit (tracemalloc), for each solver.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

from casteljau import FittingProblem, Sphere, fit


def noisy_track(m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    t = np.sort(rng.uniform(0, 10, m))
    lon, lat = 0.5 * t, 0.5 * np.sin(0.7 * t)
    clean = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1)
    S2 = Sphere(2)
    return t, S2.exp(clean, S2.to_tangent(clean, 0.03 * rng.standard_normal(clean.shape)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=2000)
    parser.add_argument("--segments", type=int, default=20)
    parser.add_argument("--samples", type=int, default=4001)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    t, data = noisy_track(args.points, rng)
    S2 = Sphere(2)
    problem = FittingProblem(S2, data, t, lam=10.0, segments=args.segments, samples=args.samples)
    x = problem.initial_point()
    problem.cost_and_gradient(x)
    start = time.perf_counter()
    for _ in range(20):
        problem.cost_and_gradient(x)
    per_eval = (time.perf_counter() - start) / 20
    print(f"{args.points} points on S², {args.segments} cubic segments, N = {args.samples}")
    print(f"  one cost+gradient: {per_eval * 1e3:.2f} ms")
    for solver in ("lbfgs", "cg", "gradient_descent"):
        tracemalloc.start()
        start = time.perf_counter()
        result = fit(
            S2,
            data,
            t,
            lam=10.0,
            segments=args.segments,
            samples=args.samples,
            solver=solver,
            max_iterations=100,
        )
        took = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        per100 = took / max(result.iterations, 1) * 100
        print(
            f"  {solver:17s} {result.iterations:4d} it. {took:6.2f} s "
            f"({per100:5.2f} s / 100 it.)  F = {result.cost:.8g}  "
            f"peak memory {peak / 2**20:.1f} MiB"
            f"  [{result.reason}]"
        )


if __name__ == "__main__":
    main()
