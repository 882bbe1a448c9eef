"""casteljau next to scipy's own splines, side by side: times, ratios, agreement.

Run: ``python benchmarks/peers.py [--repeat 9] [--tracks 200] [--data PATH]``.  Prints a
markdown table (the README's performance table is its output); with ``--profile``, where a
storm fit's time goes instead (cProfile, by own time).  ``CASTELJAU_NUMBA=0`` measures the
NumPy-only path.

* Storm tracks one at a time: the first ``--tracks`` IBTrACS tracks with at least 5
  distinct times (hours since their first fix; ``../shared/data/ibtracs_wmo_1980.csv``
  beside the repository, or ``--data``; the rows are left out when it is absent), each
  ``casteljau.fit(Sphere(2), x, hours, lam=10)`` against
  ``scipy.interpolate.make_smoothing_spline(hours, x, lam=1/(2λ))`` on the unit vectors in
  ℝ³ (the same model, flat); then λ by GCV, ``fit(..., lam="gcv")`` (the default) against
  ``make_smoothing_spline(lam=None)`` on the same vectors (one GCV for the three
  coordinates).  Timed per pass over all tracks, reported per track.
* SO(3), interpolating 20 rotations at irregular times: ``casteljau.interpolate``
  against ``scipy.spatial.transform.RotationSpline``; both curves' acceleration
  :math:`\tfrac14\\int\\|\\ddot B\\|^2` in casteljau's default discretisation.
* ℝ³, 1000 noisy points at irregular times, λ = 10: ``casteljau.fit`` (knots at the data,
  the exact smoothing spline) against ``make_smoothing_spline(t, y, lam=1/(2λ))``; the
  difference of the two curves on a fine grid, relative to the data's spread.
* S², the paper's problems (Table 1 with λ = 10, N = 100, and Fig. 10): casteljau alone
  (no scipy peer), its optimum against the paper's.

Every case is timed as a whole call (set-up, solve, result), repetitions interleaved
(ours, peer, ours, peer, ...), medians reported; the ratio is casteljau's time over the
peer's in the same run.  The kernels are compiled before any timing
(``CASTELJAU_NUMBA=1`` unless it is set): these are the times of every fit after a fresh
install's first seconds (``benchmarks/first_use.py`` measures those).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
import warnings
from pathlib import Path

# the kernels compile in the warm-up fits, not in a background process while timing
os.environ.setdefault("CASTELJAU_NUMBA", "1")

import numpy as np
import scipy
from scipy.interpolate import make_smoothing_spline
from scipy.spatial.transform import Rotation, RotationSpline

import casteljau
from casteljau import Euclidean, Rotations, Sphere
from casteljau.experiments import DATA_25, DATA_TABLE1, curve_26, curve_table1

DEFAULT_TRACKS = Path(__file__).resolve().parents[2] / "shared" / "data" / "ibtracs_wmo_1980.csv"


def interleaved(functions, repeat: int) -> list[float]:
    """Median wall time of each function, the calls interleaved."""
    times = [[] for _ in functions]
    for f in functions:  # warm-up (imports, numba, caches)
        f()
    for _ in range(repeat):
        for i, f in enumerate(functions):
            start = time.perf_counter()
            f()
            times[i].append(time.perf_counter() - start)
    return [statistics.median(t) for t in times]


def smoothing_case(repeat: int) -> list[str]:
    rng = np.random.default_rng(0)
    m, lam = 1000, 10.0
    t = np.cumsum(rng.uniform(0.5, 1.5, m)) * 0.01
    t -= t[0]
    y = np.stack([np.sin(t), np.cos(1.3 * t), 0.5 * t], -1) + 0.05 * rng.standard_normal((m, 3))
    R3 = Euclidean(3)

    def ours():
        return casteljau.fit(R3, y, t, lam=lam)

    def peer():
        return make_smoothing_spline(t, y, lam=1 / (2 * lam))

    ours_s, peer_s = interleaved([ours, peer], repeat)
    result, spline = ours(), peer()
    s = np.linspace(t[0], t[-1], 10 * m)
    gap = np.max(np.abs(result.curve(s) - spline(s))) / np.max(np.ptp(y, axis=0))
    return [
        f"ℝ³, {m} noisy points at irregular times, λ = {lam:g}",
        f"{ours_s * 1e3:.1f} ms, {result.iterations} it.",
        f"`make_smoothing_spline` {peer_s * 1e3:.1f} ms",
        f"{ours_s / peer_s:.2f}×",
        f"curves differ by {gap:.1e} of the data's spread",
    ]


def storm_tracks(path: Path, count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The first ``count`` IBTrACS tracks with at least 5 distinct times (hours, unit vectors)."""
    from many_tracks import ibtracs  # the benchmarks' one loader

    tracks = [(t, x) for t, x in ibtracs(path, 2 * count + 50) if len(np.unique(t)) >= 5]
    return tracks[:count]


def storm_cases(repeat: int, path: Path, count: int) -> list[list[str]]:
    """Both storm rows: λ = 10 per hour, and λ by GCV, each against scipy's on ℝ³."""
    if not path.exists():
        print(f"(storm rows left out: {path} is absent)")
        return []
    tracks = storm_tracks(path, count)
    merged = []  # scipy needs strictly increasing times: the first fix of every time
    for t, x in tracks:
        times, first = np.unique(t, return_index=True)
        merged.append((times, x[first]))
    S2, lam = Sphere(2), 10.0
    warnings.simplefilter("ignore")  # a few tracks warn (e.g. a fix far off); not timed
    rows = []
    fixes = np.mean([len(t) for t, _ in tracks])
    for name, ours_lam, peer_lam, peer_name in (
        (f"λ = {lam:g} per hour", lam, 1 / (2 * lam), "`make_smoothing_spline`"),
        ("λ by GCV", "gcv", None, "`make_smoothing_spline(lam=None)`"),
    ):

        def ours(ours_lam=ours_lam):
            return [casteljau.fit(S2, x, t, lam=ours_lam) for t, x in tracks]

        def peer(peer_lam=peer_lam):
            return [make_smoothing_spline(t, x, lam=peer_lam) for t, x in merged]

        ours_s, peer_s = interleaved([ours, peer], max(3, repeat // 3))
        results = ours()
        iterations = np.mean([r.iterations for r in results])
        fits = [getattr(r.lam_search, "fits", 0) for r in results if r.lam_search is not None]
        work = f"{iterations:.1f} it." if not fits else f"{np.mean(fits):.1f} fits"
        converged = np.mean([r.converged for r in results])
        rows.append(
            [
                f"S², {len(tracks)} IBTrACS storm tracks one at a time ({fixes:.0f} fixes on "
                f"average), {name}",
                f"{ours_s / len(tracks) * 1e3:.2f} ms a track, {work}",
                f"{peer_name} on the unit vectors in ℝ³, {peer_s / len(tracks) * 1e3:.2f} ms",
                f"{ours_s / peer_s:.2f}×",
                f"{100 * converged:.0f}% converged",
            ]
        )
    return rows


def rotation_data(m: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """``m`` rotations (a seeded random walk) at irregular times."""
    rng = np.random.default_rng(0)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, m - 1))])
    steps = Rotation.from_rotvec(0.6 * rng.standard_normal((m, 3)) / np.sqrt(3))
    rotations = [Rotation.identity()]
    for step in steps[1:]:
        rotations.append(step * rotations[-1])
    return t, np.array([r.as_matrix() for r in rotations])


def rotation_case(repeat: int) -> list[str]:
    t, matrices = rotation_data()
    m = len(t)
    scipy_rotations = Rotation.from_matrix(matrices)
    SO3 = Rotations(3)

    def ours():
        return casteljau.interpolate(SO3, matrices, t)

    def peer():
        return RotationSpline(t, scipy_rotations)

    ours_s, peer_s = interleaved([ours, peer], repeat)
    result, spline = ours(), peer()
    ours_a = casteljau.acceleration(result.curve)
    peer_a = scipy_acceleration(SO3, spline, result.curve)
    return [
        f"SO(3), interpolating {m} rotations at irregular times",
        f"{ours_s * 1e3:.1f} ms, {result.iterations} it.",
        f"`RotationSpline` {peer_s * 1e3:.2f} ms",
        f"{ours_s / peer_s:.2f}×",
        f"acceleration {ours_a:.4f} vs {peer_a:.4f} ({100 * (ours_a / peer_a - 1):+.1f}%)",
    ]


def scipy_acceleration(manifold, spline, curve) -> float:
    """The acceleration of a scipy ``RotationSpline`` in casteljau's default rule: the same
    weighted second differences, at the same times, as ``casteljau.acceleration(curve)``."""
    from casteljau.objective import acceleration_rule

    rule = acceleration_rule(curve.knots, curve.degree)
    points = spline(curve.origin + rule.times).as_matrix()
    mid = manifold.geodesic(points[rule.left], points[rule.right], 0.5)
    return float(np.sum(rule.weight * manifold.dist(mid, points[rule.centre]) ** 2))


def sphere_case(repeat: int) -> list[list[str]]:
    S2 = Sphere(2)
    cases = [
        ("S², paper Table 1, λ = 10, N = 100", DATA_TABLE1, 100, curve_table1(), 2.6497),
        ("S², paper Fig. 10, λ = 10, N = 1601", DATA_25, 1601, curve_26(S2), 2.7908),
    ]
    rows = []
    for name, data, samples, init, paper in cases:

        def ours(data=data, samples=samples, init=init):
            return casteljau.fit(S2, data, lam=10.0, samples=samples, init=init)

        (ours_s,) = interleaved([ours], repeat)
        result = ours()
        rows.append(
            [
                name,
                f"{ours_s * 1e3:.1f} ms, {result.iterations} it.",
                "—",
                "—",
                f"F = {result.cost:.6f} (paper {paper})",
            ]
        )
    return rows


def storm_profile(path: Path, count: int, lines: int = 14) -> None:
    """Where a storm fit's time goes: cProfile of ``count`` tracks at λ = 10, by own time."""
    import cProfile
    import pstats

    tracks = storm_tracks(path, count)
    S2 = Sphere(2)
    warnings.simplefilter("ignore")
    casteljau.fit(S2, tracks[0][1], tracks[0][0], lam=10.0)  # compiled, caches warm
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    results = [casteljau.fit(S2, x, t, lam=10.0) for t, x in tracks]
    profile.disable()
    elapsed = time.perf_counter() - start
    iterations = np.mean([r.iterations for r in results])
    evaluations = np.mean([r.solver.cost_evaluations for r in results])
    print(
        f"{len(tracks)} storm fits, {elapsed / len(tracks) * 1e3:.2f} ms each under cProfile, "
        f"{iterations:.2f} iterations and {evaluations:.2f} evaluations per fit"
    )
    stats = pstats.Stats(profile).strip_dirs()
    stats.sort_stats("tottime").print_stats(lines)
    stats.sort_stats("cumulative").print_stats(lines + 10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9, help="timed repetitions per case")
    parser.add_argument("--tracks", type=int, default=200, help="storm tracks")
    parser.add_argument("--data", type=Path, default=DEFAULT_TRACKS, help="IBTrACS csv")
    parser.add_argument(
        "--profile", action="store_true", help="profile the storm fits instead of the table"
    )
    args = parser.parse_args()
    if args.profile:
        storm_profile(args.data, args.tracks)
        return
    rows = [
        *storm_cases(args.repeat, args.data, args.tracks),
        rotation_case(args.repeat),
        smoothing_case(args.repeat),
        *sphere_case(args.repeat),
    ]
    numba = "NumPy only" if os.environ.get("CASTELJAU_NUMBA", "1") == "0" else "numba on"
    print(
        f"{os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, SciPy {scipy.__version__}, {numba}; medians of "
        f"{args.repeat} interleaved runs ({max(3, args.repeat // 3)} passes over the tracks)"
    )
    print()
    header = ["problem", "casteljau", "peer", "ratio", "agreement"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
