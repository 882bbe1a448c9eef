"""How much could stacking many small fits into large arrays gain?  An upper bound, measured.

Run: ``python benchmarks/batching_bound.py [--file PATH] [--tracks 300] [--stack 100]``.

A fit of one storm track (λ = 10, default knots, times in hours) spends its time in three
places: the set-up (``FittingProblem``, its start and its flat-Hessian preconditioner), the
cost + gradient evaluations, and the solver's own bookkeeping.  Batching many tracks into
one set of large arrays removes per-call overhead (Python, small NumPy calls) but not the
arithmetic: every track still needs its own ``N`` acceleration samples through the
De Casteljau tree.  So the best a stacked evaluation can do per track is the cost of the
same arithmetic inside one large array, which is measured here directly: one problem whose
curve has ``--stack`` times the segments and samples of a typical track (the same
per-segment work, one call), divided by ``--stack``.

Prints, per track: CPU time of the loop's fit and of its parts, evaluations per fit, the
per-track time of one evaluation alone and inside the stacked problem, and the largest
speed-up over the loop that a stacked solver could reach on one core (the loop's time over
the stacked problem's set-up and evaluations, with the loop's evaluation count and no
solver cost at all).  CPU time (``time.process_time``) keeps other load out of the numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path

import numpy as np
from many_tracks import DEFAULT, ibtracs  # the same tracks as the many-tracks benchmark

import casteljau
from casteljau import FittingProblem, Sphere


def storm_tracks(path: Path, count: int, rng: np.random.Generator):
    """``count`` IBTrACS tracks (hours, unit vectors), or smooth synthetic ones without the file."""
    if path.exists():
        return ibtracs(path, count), "IBTrACS"
    out = []
    for _ in range(count):
        m = int(rng.integers(5, 60))
        lon = np.cumsum(rng.normal(0.01, 0.005, m)) + rng.uniform(0, 6)
        lat = np.cumsum(rng.normal(0.005, 0.005, m)) + rng.uniform(-1, 1)
        xyz = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1)
        out.append((6.0 * np.arange(m), xyz))
    return out, "synthetic"


def cpu(f, repeat: int = 1) -> float:
    start = time.process_time()
    for _ in range(repeat):
        f()
    return (time.process_time() - start) / repeat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path, default=DEFAULT)
    parser.add_argument("--tracks", type=int, default=300)
    parser.add_argument("--stack", type=int, default=100)
    args = parser.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)
    S2 = Sphere(2)
    tracks, source = storm_tracks(args.file, args.tracks, np.random.default_rng(0))
    casteljau.fit(S2, tracks[0][1], tracks[0][0], lam=10.0)  # compile / warm caches

    fit_s, setup_s, eval_s, evaluations, segments, samples = [], [], [], [], [], []
    for t, x in tracks:
        fit_s.append(cpu(lambda t=t, x=x: casteljau.fit(S2, x, t, lam=10.0)))
        result = casteljau.fit(S2, x, t, lam=10.0)
        optimum = result.x

        def setup(t=t, x=x, optimum=optimum):
            problem = FittingProblem(S2, x, t, lam=10.0)
            problem.initial_point()
            problem.preconditioner(optimum, np.zeros_like(optimum))

        setup_s.append(cpu(setup, 3))
        problem = result.problem
        eval_s.append(cpu(lambda p=problem, x=optimum: p._cost_and_gradient_unchecked(x), 5))
        evaluations.append(result.solver.gradient_evaluations)
        segments.append(problem.layout.n_segments)
        samples.append(problem.n_acceleration)

    # the arithmetic of --stack typical tracks in one problem: a long smooth track with
    # stack × the median segments and samples
    n_typical = int(statistics.median(segments))
    n_samples = int(statistics.median(samples))
    k = args.stack
    m = k * n_typical + 1
    hours = 6.0 * np.arange(m)
    s = np.linspace(0.0, 1.0, m)
    lon, lat = 3.0 * s + 0.02 * np.sin(40 * s), 0.4 + 0.3 * np.sin(5 * s)
    xyz = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], -1)
    stacked = FittingProblem(S2, xyz, hours, lam=10.0)  # per segment: k × the evaluations
    x0 = stacked.initial_point()
    stacked_setup = cpu(lambda: FittingProblem(S2, xyz, hours, lam=10.0))
    stacked_setup += cpu(lambda: stacked.preconditioner(x0, np.zeros_like(x0)))
    stacked_eval = cpu(lambda: stacked._cost_and_gradient_unchecked(x0), 5)

    loop = statistics.mean(fit_s)
    setup = statistics.mean(setup_s)
    evaluation = statistics.mean(eval_s)
    count = statistics.mean(evaluations)
    bound = stacked_setup / k + count * stacked_eval / k
    rows = [
        ("fit, one by one", loop),
        ("  set-up (problem, start, preconditioner)", setup),
        (f"  evaluations ({count:.2f} per fit × one)", count * evaluation),
        ("  the rest (solver, result)", loop - setup - count * evaluation),
        ("one evaluation alone", evaluation),
        (f"one evaluation inside a {k}-track stack (per track)", stacked_eval / k),
        ("set-up inside the stack (per track)", stacked_setup / k),
        ("stacked fit, lower bound (set-up + evaluations, no solver)", bound),
    ]
    print(
        f"{len(tracks)} {source} tracks: median {n_typical} segments, {n_samples} acceleration "
        f"evaluations ({stacked.n_acceleration} in the stack of {k}); CPU time per track\n"
    )
    print("| | ms per track |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value * 1e3:.3f} |")
    print(
        f"\nlargest speed-up of a stacked solver over the loop, per core: {loop / bound:.2f}×"
        f"  (evaluation alone: {evaluation * k / stacked_eval:.2f}×)"
    )


if __name__ == "__main__":
    main()
