"""Accuracy of every manifold's maps against 40-digit mpmath references: a table per manifold.

Run: ``python benchmarks/accuracy.py [--quick] [--seed 0] [--all] [--manifolds S2 H2 ...]
[--failures K]`` (``--failures``: the K worst failing checks of each row, each with a line of
Python that reproduces it).

The checks of ``tests/test_mp_accuracy.py`` (the references, the input-rounding floor and the
acceptance ``error ≤ C·floor + C ulps``, ``C = 32``, live in ``tests/mp_reference.py``), at
more cases: per manifold, map and regime, the case with the largest error relative to what
is allowed -- its error (largest absolute ambient coordinate of the output; Grassmann points
as projectors; adjoints as pairings with random unit tangent vectors), the floor there, and
``ratio`` = error / (floor + one ulp of the output), which passes up to 32 -- and how many
checks fail.  A check is one output: one case, one ``t`` of a geodesic
(t ∈ {0, 0.3, 1, -1.5, 2.5}, or [0, 1] where marked), one part (x or y) of an adjoint; every
map is run unbatched and on a batch of 8 copies (the compiled kernels' path), the worse
counted.  Ends with a summary grid, manifold by map.

Only the maps every version has are called (``exp``, ``log``, ``dist``, ``transport``,
``geodesic``, ``adjoint_geodesic``), so an older commit can be measured for a before/after
table: ``git worktree add /tmp/old <commit>`` and ``PYTHONPATH=/tmp/old/src python
benchmarks/accuracy.py``.  About a minute by default (two with ``--all``), fifteen seconds
with ``--quick``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from mp_reference import OPERATIONS, C, describe_failures, measure, subjects

COUNTS = {"default": (6, 3), "quick": (1, 1)}  # cases per regime: (maps, adjoint)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _verdict(measures) -> str:
    failing = [m for m in measures if not m.ok]
    if not failing:
        return "ok"
    raised = sum(1 for m in failing if m.raised)
    note = f", {raised} raise" if raised else ""
    return f"**FAIL** {len(failing)}/{len(measures)}{note}"


def _worst(measures):
    return max(measures, key=lambda m: m.ratio)


def table(subject, counts, seed: int, failures: int = 0) -> dict[str, bool]:
    """Print one manifold's table (and up to ``failures`` failing checks per row, each with a
    line of Python reproducing it); return, per map, whether every check passed."""
    try:
        manifold = subject.build()
    except Exception as err:  # an older version without this manifold
        print(f"\n### {subject.label}: not in this version ({type(err).__name__})")
        return {}
    print(f"\n### {subject.label}: `{manifold!r}`\n")
    print("| map | domain | checks | worst error | floor there | ratio | verdict |")
    print("|---|---|---:|---:|---:|---:|---|")
    passed, shown = {}, []
    for op in OPERATIONS:
        passed[op] = True
        count = counts[1] if op == "adjoint" else counts[0]
        for regime, domain in subject.reference.regimes.items():
            measures = measure(subject, op, regime, count, seed=seed)
            worst = _worst(measures)
            if worst.raised:
                error, floor, ratio = "raises", "-", "-"
            else:
                error, floor = f"{worst.error:.1e}", f"{worst.floor:.1e}"
                ratio = f"{worst.ratio:.3g}"
            verdict = _verdict(measures)
            shown += sorted((m for m in measures if not m.ok), key=lambda m: -m.ratio)[:failures]
            passed[op] = passed[op] and verdict == "ok"
            print(
                f"| {op} | {_cell(domain)} | {len(measures)} | {error} | {floor} | {ratio} "
                f"| {verdict} |",
                flush=True,
            )
    if shown:
        print("\n```")
        print(describe_failures(shown))
        print("```")
    return passed


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="one case per map and regime")
    parser.add_argument("--seed", type=int, default=0, help="seed of the cases")
    parser.add_argument("--all", action="store_true", help="also the sweep's other sizes")
    parser.add_argument("--manifolds", nargs="+", default=None, help="labels, e.g. S2 SO4")
    parser.add_argument(
        "--failures",
        type=int,
        default=0,
        metavar="K",
        help="show the K worst failing checks per row",
    )
    args = parser.parse_args(argv)
    import casteljau

    chosen = [
        s for s in subjects(sweep=args.all) if args.manifolds is None or s.label in args.manifolds
    ]
    counts = COUNTS["quick" if args.quick else "default"]
    print(f"## Accuracy against 40-digit references (casteljau {casteljau.__version__})\n")
    print(
        f"A check passes when error ≤ {C:g}·floor + {C:g} ulps of the output, i.e. ratio = "
        f"error / (floor + 1 ulp) ≤ {C:g}; floor = how far the exact answer moves when the "
        "float64 inputs move by one rounding (per case).  Worst = the check of largest ratio."
    )
    start = time.perf_counter()
    grid = {s.label: table(s, counts, args.seed, args.failures) for s in chosen}
    print("\n### Summary (ok: every check at the rounding floor)\n")
    print("| manifold | " + " | ".join(OPERATIONS) + " |")
    print("|---|" + "---|" * len(OPERATIONS))
    for label, passed in grid.items():
        cells = [("ok" if passed[op] else "**FAIL**") if op in passed else "-" for op in OPERATIONS]
        print(f"| {label} | " + " | ".join(cells) + " |")
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
