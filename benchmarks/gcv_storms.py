"""λ by GCV on real storm tracks: time and nonlinear fits per track, beside scipy's GCV.

The first ``--tracks`` IBTrACS tracks with at least 5 distinct times (scipy's least; hours
since their first fix), each fitted with ``fit(Sphere(2), x, hours, lam="gcv")`` (the
default), and, as the peer,
``scipy.interpolate.make_smoothing_spline(lam=None)`` on each of the three coordinates of
the unit vectors (GCV per coordinate, on ℝ³).  Medians and totals in the same run::

    python benchmarks/gcv_storms.py [--tracks 200] [--data ../shared/data/ibtracs_wmo_1980.csv]
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.interpolate import make_smoothing_spline

import casteljau
from casteljau import Sphere

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "ibtracs_wmo_1980.csv"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracks", type=int, default=200)
    parser.add_argument("--data", type=Path, default=DEFAULT)
    args = parser.parse_args()
    from many_tracks import ibtracs  # the benchmarks' one loader

    tracks = [(t, x) for t, x in ibtracs(args.data, None) if len(np.unique(t)) >= 5]
    tracks = tracks[: args.tracks]
    ours, peer, fits, lams = [], [], [], []
    warnings.simplefilter("ignore")
    casteljau.fit(Sphere(2), tracks[0][1], tracks[0][0])  # compile the kernels first
    for t, x in tracks:
        begin = time.perf_counter()
        result = casteljau.fit(Sphere(2), x, t, lam="gcv")
        ours.append(time.perf_counter() - begin)
        fits.append(getattr(result.lam_search, "fits", np.nan))
        lams.append(result.lam)
        times, first = np.unique(t, return_index=True)
        begin = time.perf_counter()
        for k in range(3):
            make_smoothing_spline(times, x[first, k], lam=None)
        peer.append(time.perf_counter() - begin)
    m = np.mean([len(t) for t, _ in tracks])
    print(f"casteljau from {casteljau.__file__}: {len(tracks)} tracks, {m:.1f} fixes on average")
    print("| | casteljau, lam='gcv' | make_smoothing_spline(lam=None) ×3 | ratio |")
    print("|---|---|---|---|")
    print(
        f"| median per track | {1e3 * np.median(ours):.1f} ms | {1e3 * np.median(peer):.1f} ms "
        f"| {np.median(ours) / np.median(peer):.1f}× |"
    )
    print(
        f"| total | {np.sum(ours):.2f} s | {np.sum(peer):.2f} s "
        f"| {np.sum(ours) / np.sum(peer):.1f}× |"
    )
    print(f"\nnonlinear fits per choice: median {np.median(fits):.0f}, max {np.max(fits):.0f}")


if __name__ == "__main__":
    main()
