"""casteljau next to scipy's own splines, side by side: times, ratios, agreement.

Run: ``python benchmarks/peers.py [--repeat 15]``.  Prints a markdown table; with
``--profile``, where the SO(3) case's time goes instead (cProfile, by own time).

* ℝ³, 1000 noisy points at irregular times, knots at the data times (the exact smoothing
  spline), ``4·999 + 1`` acceleration samples: ``casteljau.fit`` against
  ``scipy.interpolate.make_smoothing_spline(t, y, lam=1/(2λ))``; the difference of the
  two curves (on a fine grid), relative to the data's spread.
* SO(3), interpolating 20 rotations at irregular times: ``casteljau.interpolate``
  against ``scipy.spatial.transform.RotationSpline``; both curves' discrete acceleration
  (paper, eq. (7)) at the same 1601 sample times, with the manifold's geodesic midpoint
  and distance.
* S², the paper's problems (Table 1 with λ = 10, N = 100, and Fig. 10): casteljau alone
  (no scipy peer), its optimum against the paper's.

Every case is timed as a whole call (set-up, solve, result), repetitions interleaved
(ours, peer, ours, peer, ...), medians reported.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np
import scipy
from scipy.interpolate import make_smoothing_spline
from scipy.spatial.transform import Rotation, RotationSpline

import casteljau
from casteljau import Euclidean, Rotations, Sphere
from casteljau.experiments import DATA_25, DATA_TABLE1, curve_26, curve_table1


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


def discrete_acceleration(manifold, points: np.ndarray, step: float) -> float:
    """:math:`\\sum_j d(\\mathrm{mid}(p_{j-1}, p_{j+1}), p_j)^2/\\Delta s^3` (paper, eq. (7))."""
    mid = manifold.geodesic(points[:-2], points[2:], 0.5)
    return float(np.sum(manifold.dist(mid, points[1:-1]) ** 2)) / step**3


def smoothing_case(repeat: int) -> list[str]:
    rng = np.random.default_rng(0)
    m, lam = 1000, 10.0
    t = np.cumsum(rng.uniform(0.5, 1.5, m)) * 0.01
    t -= t[0]
    y = np.stack([np.sin(t), np.cos(1.3 * t), 0.5 * t], -1) + 0.05 * rng.standard_normal((m, 3))
    samples = 4 * (m - 1) + 1
    R3 = Euclidean(3)

    def ours():
        return casteljau.fit(R3, y, t, lam=lam, knots=t, samples=samples)

    def peer():
        return make_smoothing_spline(t, y, lam=1 / (2 * lam))

    ours_s, peer_s = interleaved([ours, peer], repeat)
    result, spline = ours(), peer()
    s = np.linspace(t[0], t[-1], 10 * m)
    gap = np.max(np.abs(result.curve(s) - spline(s))) / np.max(np.ptp(y, axis=0))
    return [
        f"ℝ³, {m} noisy points, irregular times, knots at the data, N = {samples}",
        f"{ours_s * 1e3:.1f} ms, {result.iterations} it.",
        f"`make_smoothing_spline` {peer_s * 1e3:.1f} ms",
        f"{ours_s / peer_s:.1f}×",
        f"curves differ by {gap:.1e} of the data's spread",
    ]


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
    samples = 1601

    def ours():
        return casteljau.interpolate(SO3, matrices, t, samples=samples)

    def peer():
        return RotationSpline(t, scipy_rotations)

    ours_s, peer_s = interleaved([ours, peer], repeat)
    result, spline = ours(), peer()
    s = np.linspace(t[0], t[-1], samples)
    step = float(s[1] - s[0])
    ours_a = casteljau.acceleration(result.curve, samples)
    peer_a = discrete_acceleration(SO3, spline(s).as_matrix(), step)
    return [
        f"SO(3), interpolating {m} rotations at irregular times",
        f"{ours_s * 1e3:.1f} ms, {result.iterations} it.",
        f"`RotationSpline` {peer_s * 1e3:.2f} ms",
        f"{ours_s / peer_s:.1f}×",
        f"acceleration {ours_a:.4f} vs {peer_a:.4f} ({100 * (ours_a / peer_a - 1):+.1f}%)",
    ]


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


def rotation_profile(fits: int = 50, lines: int = 12) -> None:
    """Where the SO(3) interpolation's time goes: cProfile of ``fits`` fits, by own time."""
    import cProfile
    import pstats

    t, matrices = rotation_data()
    SO3 = Rotations(3)
    casteljau.interpolate(SO3, matrices, t, samples=1601)  # compiled, caches warm
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    for _ in range(fits):
        casteljau.interpolate(SO3, matrices, t, samples=1601)
    profile.disable()
    elapsed = time.perf_counter() - start
    print(f"SO(3) interpolation, {fits} fits, {elapsed / fits * 1e3:.1f} ms each under cProfile")
    pstats.Stats(profile).strip_dirs().sort_stats("tottime").print_stats(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=15, help="timed repetitions per case")
    parser.add_argument(
        "--profile", action="store_true", help="profile the SO(3) case instead of the table"
    )
    args = parser.parse_args()
    if args.profile:
        rotation_profile()
        return
    rows = [smoothing_case(args.repeat), rotation_case(args.repeat), *sphere_case(args.repeat)]
    numba = "numba on" if os.environ.get("CASTELJAU_NUMBA", "1") != "0" else "numba off"
    print(
        f"{os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, SciPy {scipy.__version__}, {numba}; medians of "
        f"{args.repeat} interleaved runs"
    )
    print()
    header = ["problem", "casteljau", "peer", "ratio", "agreement"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")


if __name__ == "__main__":
    main()
