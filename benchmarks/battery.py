"""The property battery at larger counts: a table per property, a row per manifold and degree.

Run: ``python benchmarks/battery.py [--problems 10] [--isometry-problems 5] [--large]
[--time-changes all|rotate|none] [--manifolds S2 H2 ...] [--degrees 2 3] [--seed 0]
[--max-points N] [--regimes far long ...]``.

The generators and checks are those of ``tests/test_properties.py`` (they live in
``tests/properties_battery.py``): gradient against central differences at two steps
along a random direction of all free points, and control point by control point (one
free point perturbed at a time, a count of points; ``--max-points`` limits the points
per problem), ``noisy`` = unresolved -- the two differences disagree or the analytic
derivative moves under rounding -- and the error within ten times that noise, not
counted; ``off-tan`` = gradients off the tangent spaces, counted as failures;
invariance under an isometry of the manifold, and under t -> a t + b with λ/a³ (two fits
each).  Problems are drawn in the regimes of ``properties_battery.REGIMES`` in turn
(ordinary; far data; long steps; unequal segments; all three), and every property ends
with its counts per manifold and regime (``checks/noisy/failures``).  ``--large`` adds
gradient and isometry checks at 10001 and 30001 samples.  Every failure's note names its
case and problem number: ``python tests/properties_battery.py MANIFOLD K SEED PROBLEM``
shows it point by point.  About ten minutes by default on two cores.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from properties_battery import (
    AGREEMENT_TOLERANCE,
    DEGREES,
    ENTRIES,
    GRADIENT_TOLERANCE,
    ISOMETRY_COST_TOLERANCE,
    ISOMETRY_GRADIENT_TOLERANCE,
    LARGE_SAMPLES,
    MANIFOLDS,
    NOISE_MARGIN,
    REGIMES,
    SMALL_SAMPLES,
    TANGENCY_TOLERANCE,
    TIME_CHANGE_COST_TOLERANCE,
    TIME_CHANGE_DISTANCE_TOLERANCE,
    TIME_CHANGES,
    Tally,
    run_gradient_case,
    run_isometry_case,
    run_time_change_case,
)


def _worst(tally: Tally, name: str) -> str:
    return f"{tally.worst[name]:.1e}" if name in tally.worst else "-"


class Table:
    """Rows printed as they come (long runs show progress), a total at the end."""

    def __init__(self, title: str, columns: list[tuple[str, str]]):
        self.columns = columns  # (header, "count" attribute or "worst:" measure)
        self.total = Tally()
        print(f"\n{title}")
        header = f"{'manifold':<8} {'K':>2} " + " ".join(f"{h:>9}" for h, _ in columns)
        print(header)
        print("-" * len(header))

    def _cells(self, tally: Tally) -> str:
        cells = []
        for _, what in self.columns:
            if what.startswith("worst:"):
                cells.append(f"{_worst(tally, what[6:]):>9}")
            else:
                cells.append(f"{getattr(tally, what):>9d}")
        return " ".join(cells)

    def row(self, name: str, degree: int, tally: Tally, seconds: float | None) -> None:
        self.total.merge(tally)
        took = "" if seconds is None else f"   {seconds:5.1f} s"
        print(f"{name:<8} {degree:>2} {self._cells(tally)}{took}", flush=True)

    def finish(self, notes: int, by_regime: dict[str, Tally] | None = None) -> None:
        print(f"{'total':<8} {'':>2} {self._cells(self.total)}")
        if by_regime:
            print_regimes(by_regime)
        if self.total.notes and notes:
            print(f"first failures ({len(self.total.notes)} notes in all):")
            for note in self.total.notes[:notes]:
                print(note[:400])


def print_regimes(by_manifold: dict[str, Tally]) -> None:
    """checks/noisy/failures per manifold (all degrees) and regime, and in all."""
    regimes = [r for r in REGIMES if any(r in t.by_regime for t in by_manifold.values())]
    print("by regime (checks/noisy/failures, all degrees):")
    print(f"{'manifold':<8} " + " ".join(f"{r:>16}" for r in regimes))
    total = {r: [0, 0, 0] for r in regimes}
    for name, tally in by_manifold.items():
        cells = []
        for r in regimes:
            counts = tally.by_regime.get(r, [0, 0, 0])
            total[r] = [a + b for a, b in zip(total[r], counts, strict=True)]
            cells.append(f"{'/'.join(map(str, counts)):>16}")
        print(f"{name:<8} " + " ".join(cells))
    print(f"{'total':<8} " + " ".join(f"{'/'.join(map(str, total[r])):>16}" for r in regimes))


POINTWISE_COLUMNS = [
    ("points", "checks"),
    ("noisy", "noisy"),
    ("failures", "failures"),
    ("off-tan", "off_tangent"),
    ("worst", "worst:error"),
    ("worst-tan", "worst:off-tangent"),
]
GRADIENT_COLUMNS = [
    ("checks", "checks"),
    ("noisy", "noisy"),
    ("failures", "failures"),
    ("off-tan", "off_tangent"),
    ("worst", "worst:error"),
    ("worst-tan", "worst:off-tangent"),
    ("rejected", "rejected"),
]
ISOMETRY_COLUMNS = [
    ("checks", "checks"),
    ("failures", "failures"),
    ("off-tan", "off_tangent"),
    ("cost", "worst:cost"),
    ("gradient", "worst:gradient"),
    ("rejected", "rejected"),
]
TIME_COLUMNS = [
    ("checks", "checks"),
    ("failures", "failures"),
    ("not-conv", "not_converged"),
    ("distance", "worst:distance"),
    ("cost", "worst:cost"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--problems", type=int, default=10, help="gradient problems per manifold and degree"
    )
    parser.add_argument(
        "--isometry-problems", type=int, default=5, help="isometry problems per case"
    )
    parser.add_argument(
        "--large",
        action="store_true",
        help=f"also check gradients and isometries at {' and '.join(map(str, LARGE_SAMPLES))} "
        "samples (about ten minutes more on two cores)",
    )
    parser.add_argument(
        "--large-problems", type=int, default=1, help="problems per large sample size and case"
    )
    parser.add_argument(
        "--time-changes",
        choices=["all", "rotate", "none"],
        default="all",
        help="fits per case: all four time changes at every degree, one per degree "
        "(each manifold still meets all four), or none",
    )
    parser.add_argument("--manifolds", nargs="+", choices=list(ENTRIES), default=None)
    parser.add_argument("--degrees", nargs="+", type=int, choices=DEGREES, default=DEGREES)
    parser.add_argument("--regimes", nargs="+", choices=REGIMES, default=list(REGIMES))
    parser.add_argument(
        "--max-points",
        type=int,
        default=None,
        help="control points checked one by one per problem (default all; at 10001 and "
        "30001 samples at most 4)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--notes", type=int, default=10, help="failures to print per table")
    args = parser.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)

    entries = [ENTRIES[n] for n in args.manifolds] if args.manifolds else list(MANIFOLDS)
    start = time.perf_counter()
    print(
        f"tolerances: gradient {GRADIENT_TOLERANCE:g} (differences agree to "
        f"{AGREEMENT_TOLERANCE:g}; unresolved checks fail beyond {NOISE_MARGIN:g}× their "
        f"noise), tangency {TANGENCY_TOLERANCE:g}; isometry cost "
        f"{ISOMETRY_COST_TOLERANCE:g} (or 10× its rounding), gradient "
        f"{ISOMETRY_GRADIENT_TOLERANCE:g}; time change "
        f"distance {TIME_CHANGE_DISTANCE_TOLERANCE:g}, cost {TIME_CHANGE_COST_TOLERANCE:g}"
    )

    def cases():
        for entry in entries:
            for degree in args.degrees:
                yield entry, degree

    regimes = tuple(args.regimes)

    def gradient_run(problems, seed, samples, hard_first=True, max_points=args.max_points):
        return lambda e, k: run_gradient_case(
            e,
            k,
            problems,
            seed,
            samples,
            hard_first=hard_first,
            regimes=regimes,
            max_points=max_points,
        )

    # (title, columns, run, title of the pointwise table or None)
    runs = [
        (
            f"gradient: {args.problems} problems per case, samples "
            f"{', '.join(map(str, SMALL_SAMPLES))}; relative error of <grad F, xi>, xi "
            "a random direction of all free points",
            GRADIENT_COLUMNS,
            gradient_run(args.problems, args.seed, SMALL_SAMPLES),
            "gradient control point by control point (the same problems and points; "
            "counts of points): relative error of <grad_i F, xi_i>",
        ),
        (
            f"isometry: {args.isometry_problems} problems per case; relative change of the "
            "cost and of the moved gradient",
            ISOMETRY_COLUMNS,
            lambda e, k: run_isometry_case(
                e, k, args.isometry_problems, seed=args.seed, regimes=regimes
            ),
            None,
        ),
    ]
    if args.large:
        large_points = 4 if args.max_points is None else args.max_points
        for n in LARGE_SAMPLES:
            runs.append(
                (
                    f"gradient at {n} samples: {args.large_problems} problems per case",
                    GRADIENT_COLUMNS,
                    gradient_run(args.large_problems, args.seed + 1, (n,), False, large_points),
                    f"gradient control point by control point at {n} samples (at most "
                    f"{large_points} points per problem)",
                )
            )
            runs.append(
                (
                    f"isometry at {n} samples: {args.large_problems} problems per case",
                    ISOMETRY_COLUMNS,
                    lambda e, k, n=n: run_isometry_case(
                        e,
                        k,
                        args.large_problems,
                        args.seed + 1,
                        (n,),
                        hard_first=False,
                        regimes=regimes,
                    ),
                    None,
                )
            )
    if args.time_changes != "none":

        def changes(entry, degree):
            if args.time_changes == "all":
                return TIME_CHANGES
            i = (MANIFOLDS.index(entry) + DEGREES.index(degree)) % len(TIME_CHANGES)
            return [TIME_CHANGES[i]]

        runs.append(
            (
                "time change t -> a t + b, λ/a³ ("
                + ", ".join(f"a={a:g} b={b:g}" for a, b in TIME_CHANGES)
                + f"; {'all' if args.time_changes == 'all' else 'one'} per case): distance of "
                "the fitted curves / data spread, relative cost difference",
                TIME_COLUMNS,
                lambda e, k: run_time_change_case(
                    e, k, changes(e, k), seed=args.seed, regimes=regimes
                ),
                None,
            )
        )

    failures = 0
    for title, columns, run, pointwise_title in runs:
        table = Table(title, columns)
        by_manifold: dict[str, Tally] = {}
        rows: list[tuple[str, int, Tally]] = []
        for entry, degree in cases():
            began = time.perf_counter()
            tally = run(entry, degree)
            table.row(entry.name, degree, tally, time.perf_counter() - began)
            by_manifold.setdefault(entry.name, Tally()).merge(tally)
            rows.append((entry.name, degree, tally))
        table.finish(args.notes, by_manifold)
        failures += table.total.failures
        if pointwise_title is not None:
            points = Table(pointwise_title, POINTWISE_COLUMNS)
            points_by_manifold: dict[str, Tally] = {}
            for name, degree, tally in rows:
                if tally.pointwise is not None:
                    points.row(name, degree, tally.pointwise, None)
                    points_by_manifold.setdefault(name, Tally()).merge(tally.pointwise)
            points.finish(args.notes, points_by_manifold)
            failures += points.total.failures
    took = time.perf_counter() - start
    print(f"\n{failures} failures in all (control points count one by one); {took:.0f} s")


if __name__ == "__main__":
    main()
