"""Time one cost and one cost+gradient evaluation on the paper's S² Table-1 problem.

Run: ``make bench`` or ``python benchmarks/objective.py [--samples N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import os
import timeit

import numpy as np

from casteljau import FittingProblem, Sphere
from casteljau.experiments import DATA_TABLE1, curve_table1

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")


def best_time(func, repeat: int) -> float:
    """Best of ``repeat`` runs of the mean over a loop long enough to be timed reliably."""
    timer = timeit.Timer(func)
    number, _ = timer.autorange()
    return min(timer.repeat(repeat=repeat, number=number)) / number


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=1601)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    problem = FittingProblem(Sphere(2), DATA_TABLE1, lam=10.0, samples=args.samples)
    x = problem.from_curve(curve_table1())
    # Two points taken in turn: the problem keeps the parts of the last point it evaluated
    # (a solver's result reads them), so the same point twice would time a cache hit.
    points = [x, problem.manifold.exp(x, 1e-6 * problem.gradient(x))]
    turn = iter(range(10**12))

    def cost():
        return problem.cost(points[next(turn) % 2])

    cost_time = best_time(cost, args.repeat)
    both = best_time(lambda: problem.cost_and_gradient(points[next(turn) % 2]), args.repeat)
    print(
        f"S² Table-1 problem, N = {args.samples}, {problem.layout.n_free} free points, "
        f"numpy {np.__version__}"
    )
    print(f"  cost             {cost_time * 1e3:8.3f} ms")
    print(f"  cost + gradient  {both * 1e3:8.3f} ms")
    print(f"  ratio            {both / cost_time:8.2f}")


if __name__ == "__main__":
    main()
