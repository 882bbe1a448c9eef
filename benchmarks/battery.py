"""The property battery at larger counts: a table per property, a row per manifold and degree.

Run: ``python benchmarks/battery.py [--problems 10] [--isometry-problems 5] [--large]
[--time-changes all|rotate|none] [--manifolds S2 H2 ...] [--degrees 2 3] [--seed 0]``.

The generators and checks are those of ``tests/test_properties.py`` (they live in
``tests/properties_battery.py``): gradient against central differences at two steps
(``noisy`` = the two differences disagree, not counted; ``off-tan`` = gradients off the
tangent spaces, counted as failures), invariance under an isometry of the manifold, and
under t -> a t + b with λ/a³ (two fits each).  ``--large`` adds gradient and isometry
checks at 10001 and 30001 samples.  About three minutes by default on two cores.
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

    def row(self, name: str, degree: int, tally: Tally, seconds: float) -> None:
        self.total.merge(tally)
        print(f"{name:<8} {degree:>2} {self._cells(tally)}   {seconds:5.1f} s", flush=True)

    def finish(self, notes: int) -> None:
        print(f"{'total':<8} {'':>2} {self._cells(self.total)}")
        if self.total.notes and notes:
            print(f"first failures ({len(self.total.notes)} in all):")
            for note in self.total.notes[:notes]:
                print(note[:300])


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
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--notes", type=int, default=10, help="failures to print per table")
    args = parser.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)

    entries = [ENTRIES[n] for n in args.manifolds] if args.manifolds else list(MANIFOLDS)
    start = time.perf_counter()
    print(
        f"tolerances: gradient {GRADIENT_TOLERANCE:g} (differences agree to "
        f"{AGREEMENT_TOLERANCE:g}), tangency {TANGENCY_TOLERANCE:g}; isometry cost "
        f"{ISOMETRY_COST_TOLERANCE:g} (or 10× its rounding), gradient "
        f"{ISOMETRY_GRADIENT_TOLERANCE:g}; time change "
        f"distance {TIME_CHANGE_DISTANCE_TOLERANCE:g}, cost {TIME_CHANGE_COST_TOLERANCE:g}"
    )

    def cases():
        for entry in entries:
            for degree in args.degrees:
                yield entry, degree

    runs = [
        (
            f"gradient: {args.problems} problems per case, samples "
            f"{', '.join(map(str, SMALL_SAMPLES))}; relative error of <grad F, xi>",
            GRADIENT_COLUMNS,
            lambda e, k: run_gradient_case(e, k, args.problems, seed=args.seed),
        ),
        (
            f"isometry: {args.isometry_problems} problems per case; relative change of the "
            "cost and of the moved gradient",
            ISOMETRY_COLUMNS,
            lambda e, k: run_isometry_case(e, k, args.isometry_problems, seed=args.seed),
        ),
    ]
    if args.large:
        for n in LARGE_SAMPLES:
            runs.append(
                (
                    f"gradient at {n} samples: {args.large_problems} problems per case",
                    GRADIENT_COLUMNS,
                    lambda e, k, n=n: run_gradient_case(
                        e, k, args.large_problems, args.seed + 1, (n,), hard_first=False
                    ),
                )
            )
            runs.append(
                (
                    f"isometry at {n} samples: {args.large_problems} problems per case",
                    ISOMETRY_COLUMNS,
                    lambda e, k, n=n: run_isometry_case(
                        e, k, args.large_problems, args.seed + 1, (n,), hard_first=False
                    ),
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
                lambda e, k: run_time_change_case(e, k, changes(e, k), seed=args.seed),
            )
        )

    failures = 0
    for title, columns, run in runs:
        table = Table(title, columns)
        for entry, degree in cases():
            began = time.perf_counter()
            tally = run(entry, degree)
            table.row(entry.name, degree, tally, time.perf_counter() - began)
        table.finish(args.notes)
        failures += table.total.failures
    print(f"\n{failures} failures in all; {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
