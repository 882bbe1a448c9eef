"""A large fit: 2000 noisy points on S², 20 cubic segments, N = 4001 acceleration samples.

Run: ``python benchmarks/large_fit.py [--points 2000] [--segments 20] [--samples 4001]``.
Prints the time of one cost+gradient evaluation, of 100 solver iterations, and the peak
memory of the fit (tracemalloc), for each solver.
"""

from __future__ import annotations

import argparse
import os
import time
import tracemalloc

import numpy as np

from casteljau import FittingProblem, Sphere, fit

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")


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
    print("  peak memory of one cost+gradient (linear in points + samples):")
    for scale in (0.5, 1, 2):
        m, n = int(args.points * scale), int((args.samples - 1) * scale) + 1
        t_s, d_s = noisy_track(m, rng)
        p_s = FittingProblem(S2, d_s, t_s, lam=10.0, segments=args.segments, samples=n)
        x_s = p_s.initial_point()
        tracemalloc.start()
        p_s.cost_and_gradient(x_s)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f"    {m:6d} points, N = {n:6d}: {peak / 2**20:7.1f} MiB")
    # Whole fits, then the per-iteration cost: (fit time - set-up) / iterations, the
    # set-up being the problem, its start point and its preconditioner.
    start = time.perf_counter()
    setup = FittingProblem(S2, data, t, lam=10.0, segments=args.segments, samples=args.samples)
    setup.preconditioner(setup.initial_point(), setup.initial_point())
    setup_time = time.perf_counter() - start
    print(f"  set-up (problem, start, preconditioner): {setup_time:.3f} s")
    for solver, options in [
        ("lbfgs", {}),
        ("cg", {}),
        ("lbfgs", {"precondition": False}),
        ("gradient_descent", {}),
    ]:
        start = time.perf_counter()
        result = fit(
            S2,
            data,
            t,
            lam=10.0,
            segments=args.segments,
            samples=args.samples,
            solver=solver,
            max_iterations=300,
            **options,
        )
        took = time.perf_counter() - start
        per100 = (took - setup_time) / max(result.iterations, 1) * 100
        label = solver + ("" if options.get("precondition", True) else " (no precond.)")
        print(
            f"  {label:26s} {result.iterations:4d} it. {took:6.2f} s in all, "
            f"{per100:5.2f} s / 100 it., {result.solver.cost_evaluations} evaluations, "
            f"F = {result.cost:.10g} [{'converged' if result.converged else 'NOT converged'}]"
        )


if __name__ == "__main__":
    main()
