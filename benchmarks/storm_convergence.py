"""Do fits on real storm tracks report convergence honestly?

Fits every IBTrACS track with at least 2 fixes (``../shared/data/ibtracs_wmo_1980.csv``,
or a path given with ``--file``), times in hours, at λ = 10 and, on a seeded random subset
of ``--gcv-tracks`` tracks, at ``lam="gcv"``.  Counts the fits that report
``converged=False``, and warm-restarts each of those from its own result: a fit that was
really short of its optimum drops its cost by more than the rounding floor.

Run: ``python benchmarks/storm_convergence.py [--file PATH] [--gcv-tracks 200] [--limit N]``.
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import casteljau
from casteljau import Sphere

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "ibtracs_wmo_1980.csv"


def tracks(path: Path, limit: int | None):
    import pandas as pd

    table = pd.read_csv(path, usecols=["track_id", "time", "lon", "lat"])
    for k, (name, group) in enumerate(table.groupby("track_id", sort=False)):
        if limit is not None and k >= limit:
            break
        if len(group) < 2:
            continue
        hours, _ = casteljau.to_float_times(group["time"].to_numpy(), "h")
        yield (
            name,
            hours,
            casteljau.lonlat_to_sphere(group["lon"].to_numpy(), group["lat"].to_numpy()),
        )


def run(label: str, items, lam) -> None:
    S2 = Sphere(2)
    start = time.perf_counter()
    reasons: collections.Counter = collections.Counter()
    unconverged = []
    errors = 0
    for name, t, x in items:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                result = casteljau.fit(S2, x, t, lam=lam)
        except ValueError as err:
            errors += 1
            reasons[f"error: {str(err)[:60]}"] += 1
            continue
        reasons[result.reason.split(":")[0].split("(")[0].strip()[:50]] += 1
        if not result.converged:
            unconverged.append((name, result))
    elapsed = time.perf_counter() - start
    total = sum(reasons.values())
    print(f"\n{label}: {total} tracks in {elapsed:.1f} s, {len(unconverged)} not converged, "
          f"{errors} errors")  # fmt: skip
    for reason, count in reasons.most_common():
        print(f"  {count:6d}  {reason}")
    for name, result in unconverged:
        again = casteljau.fit(
            S2, result.problem.data, result.problem.t, lam=result.problem.lam, init=result
        )
        drop = (result.cost - again.cost) / max(abs(result.cost), 1e-300)
        print(f"  {name}: {result.reason[:70]}... warm restart: relative cost drop {drop:.2e}, "
              f"{again.iterations} iterations, converged={again.converged}")  # fmt: skip


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path, default=DEFAULT)
    parser.add_argument("--gcv-tracks", type=int, default=200)
    parser.add_argument("--limit", type=int, default=None, help="only the first N tracks")
    args = parser.parse_args(argv)
    if not args.file.is_file():
        sys.exit(f"{args.file} not found: pass --file")
    items = list(tracks(args.file, args.limit))
    run("λ = 10, times in hours", items, 10.0)
    rng = np.random.default_rng(0)
    subset = [items[i] for i in rng.choice(len(items), min(args.gcv_tracks, len(items)), False)]
    run(f'lam="gcv", {len(subset)} random tracks', subset, "gcv")


if __name__ == "__main__":
    main(sys.argv[1:])
