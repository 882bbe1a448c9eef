"""How the work grows with the number of segments: set-up, evaluation, preconditioner, memory.

Run: ``python benchmarks/scaling.py [--segments 10 100 1000 10000] [--markdown]``.

For n cubic segments (equally spaced knots) and N = 4n + 1 acceleration samples, fits
2n + 1 noisy points at random times, on S² and on ℝ³.  Columns: the problem's set-up
(``FittingProblem`` and its initial point), one cost + gradient, the flat-Hessian
preconditioner's assembly and factorisation and one application (medians of repeated
runs), and the peak memory (tracemalloc) of the set-up, of one cost + gradient and of the
factorisation, and the memory the factor keeps.  Everything should grow linearly: ×10
segments, ×10 time and memory.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import tracemalloc
import warnings

import numpy as np

from casteljau import Euclidean, FittingProblem, Sphere
from casteljau.preconditioner import FlatModel, FlatPreconditioner

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")


def track(manifold, m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``m`` noisy points at random times in [0, 10] along a smooth path."""
    t = np.sort(rng.uniform(0.0, 10.0, m))
    t[0], t[-1] = 0.0, 10.0
    lon, lat = 0.5 * t, 0.5 * np.sin(0.7 * t)
    clean = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1)
    if isinstance(manifold, Sphere):
        noise = manifold.to_tangent(clean, 0.03 * rng.standard_normal(clean.shape))
        return t, manifold.exp(clean, noise)
    return t, clean + 0.03 * rng.standard_normal(clean.shape)


def median_time(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def peak(f) -> float:
    """Peak traced memory of ``f()`` in MiB."""
    tracemalloc.start()
    try:
        f()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def row(manifold, n: int, rng: np.random.Generator) -> list[str]:
    t, data = track(manifold, 2 * n + 1, rng)
    samples = 4 * n + 1
    repeat = 7 if n <= 1000 else 3

    def setup():
        problem = FittingProblem(manifold, data, t, lam=10.0, segments=n, samples=samples)
        return problem, problem.initial_point()

    problem, x = setup()
    problem.cost_and_gradient(x)  # warm (numba, caches)
    g = problem.gradient(x)

    def factor():  # assembled and factored, as a new problem does
        model = FlatModel(
            problem.layout, problem._segment, problem._u, problem.rule, problem.weights
        )
        return FlatPreconditioner(model, problem.lam)

    flat = factor()
    return [
        repr(manifold),
        str(n),
        str(samples),
        f"{median_time(setup, repeat) * 1e3:.2f}",
        f"{median_time(lambda: problem.cost_and_gradient(x), repeat) * 1e3:.2f}",
        f"{median_time(factor, repeat) * 1e3:.2f}",
        f"{median_time(lambda: flat.apply(manifold, x, g), repeat) * 1e3:.3f}",
        f"{peak(setup):.2f}",
        f"{peak(lambda: problem.cost_and_gradient(x)):.2f}",
        f"{peak(factor):.2f}",
        f"{flat.nbytes / 2**20:.3f}",
    ]


HEADER = [
    "manifold",
    "segments",
    "N",
    "set-up ms",
    "cost+grad ms",
    "factor ms",
    "apply ms",
    "set-up MiB",
    "cost+grad MiB",
    "factor MiB",
    "factor kept MiB",
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--segments", type=int, nargs="+", default=[10, 100, 1000, 10000])
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    args = parser.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)
    rng = np.random.default_rng(0)
    rows = [row(m, n, rng) for m in (Sphere(2), Euclidean(3)) for n in args.segments]
    if args.markdown:
        print("| " + " | ".join(HEADER) + " |")
        print("|" + "---|" * len(HEADER))
        for r in rows:
            print("| " + " | ".join(r) + " |")
        return
    widths = [max(len(r[i]) for r in [HEADER, *rows]) for i in range(len(HEADER))]
    for r in [HEADER, *rows]:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


if __name__ == "__main__":
    main()
