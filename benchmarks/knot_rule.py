"""The default knots: no cliff as points are added, and the polar wander path in well under 1 s.

Run: ``python benchmarks/knot_rule.py [--ibtracs PATH]``.

1. The longest track of the IBTrACS file (times in hours since its first fix), fitted with
   the default knots (one at every distinct time) on its first m points, for m around the
   old 50-point threshold and beyond: the number of segments, the acceleration's curve
   evaluations, and the largest residual (km) at λ = 10 and at a smoother λ = 1e-4.  The
   longest track has 153 fixes; the 200/201 and 1000–1002 rows (an old threshold of the
   knot rule) use a longer smooth path with noise, labelled "synthetic".
2. The shipped polar wander path (31 poles at 23 distinct ages) with the default call
   ``fit(Sphere(2), x, t)`` (λ by GCV): time, iterations, whether it converged; the same
   with the repeated ages jittered apart by 1e-7 (distinct but nearly equal times, which
   R's tolerance for ties merges again).
"""

from __future__ import annotations

import argparse
import csv
import time
import warnings
from importlib import resources
from pathlib import Path

import numpy as np

import casteljau
from casteljau import Sphere, fit

S2 = Sphere(2)
EARTH_KM = 6371.0
DEFAULT_IBTRACS = Path(__file__).resolve().parents[2] / "shared" / "data" / "ibtracs_wmo_1980.csv"


def longest_track(path: Path) -> tuple[str, np.ndarray, np.ndarray]:
    """``(track_id, hours, points)`` of the track with the most fixes."""
    tracks: dict[str, list[tuple[str, float, float]]] = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            tracks.setdefault(row["track_id"], []).append(
                (row["time"], float(row["lon"]), float(row["lat"]))
            )
    name = max(tracks, key=lambda k: len(tracks[k]))
    rows = tracks[name]
    times = np.array([np.datetime64(r[0].replace(" ", "T")) for r in rows])
    hours = (times - times[0]) / np.timedelta64(1, "h")
    lon = np.array([r[1] for r in rows])
    lat = np.array([r[2] for r in rows])
    return name, hours.astype(float), casteljau.lonlat_to_sphere(lon, lat)


def synthetic_track(m: int) -> tuple[np.ndarray, np.ndarray]:
    """``m`` six-hourly points along a smooth path, 5 km noise (the same path for every m)."""
    rng = np.random.default_rng(0)
    t = 6.0 * np.arange(m)
    s = t / 6000.0
    lon = 150 - 40 * s + 10 * np.sin(7 * s)
    lat = 10 + 30 * s + 5 * np.sin(11 * s)
    x = casteljau.lonlat_to_sphere(lon, lat)
    noise = S2.to_tangent(x, rng.standard_normal(x.shape) * 5.0 / EARTH_KM)
    return t, S2.exp(x, noise)


def residual_row(label: str, t: np.ndarray, x: np.ndarray) -> str:
    cells = []
    for lam in (10.0, 1e-4):
        start = time.perf_counter()
        result = fit(S2, x, t, lam=lam)
        seconds = time.perf_counter() - start
        km = float(np.max(S2.dist(result.curve(t), x))) * EARTH_KM
        cells.append(f"{km:8.2f} km {result.iterations:3d} it. {seconds:5.2f} s")
    p = result.problem
    return (
        f"| {label} | {len(t)} | {p.layout.n_segments} | {p.n_acceleration} | "
        + " | ".join(cells)
        + " |"
    )


def polar_wander() -> tuple[np.ndarray, np.ndarray]:
    path = resources.files("casteljau") / "data" / "polar_wander_apw.csv"
    with path.open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    colat = np.array([float(r["latitude"]) for r in rows])
    lon = np.array([float(r["longitude"]) for r in rows])
    return t, casteljau.lonlat_to_sphere(lon, colat, degrees=False, colatitude=True)


def timed_fit(x: np.ndarray, t: np.ndarray, repeats: int = 5) -> tuple[float, object, list[str]]:
    fit(S2, x, t)  # warm (numba, caches)
    best, result, messages = np.inf, None, []
    for _ in range(repeats):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            start = time.perf_counter()
            result = fit(S2, x, t)
            best = min(best, time.perf_counter() - start)
        messages = [str(w.message)[:70] for w in caught]
    return best, result, messages


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ibtracs", type=Path, default=DEFAULT_IBTRACS)
    args = parser.parse_args()

    print(
        "| track | m | segments | acceleration evaluations | λ = 10: max residual "
        "| λ = 1e-4: max residual |"
    )
    print("|---|---|---|---|---|---|")
    if args.ibtracs.exists():
        name, hours, points = longest_track(args.ibtracs)
        for m in (49, 50, 51, 52, 100, 101, 152, 153):
            print(residual_row(name, hours[:m], points[:m]))
    else:
        print(f"(no {args.ibtracs}: IBTrACS rows skipped)")
    t_all, x_all = synthetic_track(1002)
    for m in (200, 201, 1000, 1001, 1002):
        print(residual_row("synthetic", t_all[:m], x_all[:m]))

    print()
    t, x = polar_wander()
    print(f"polar wander: {len(t)} poles, {len(np.unique(t))} distinct ages")
    print("| call | segments | time | iterations | converged | warnings |")
    print("|---|---|---|---|---|---|")
    jitter = t + 1e-7 * np.arange(len(t))
    for label, tt in (("fit(Sphere(2), x, t)", t), ("repeated ages jittered by 1e-7", jitter)):
        seconds, result, messages = timed_fit(x, tt)
        print(
            f"| {label} | {result.curve.n_segments} | {seconds:.3f} s | {result.iterations} | "
            f"{result.converged} | {'; '.join(messages) or 'none'} |"
        )


if __name__ == "__main__":
    main()
