"""A few IBTrACS tropical-cyclone tracks, fitted with their real dates and times.

Reads the IBTrACS WMO subset (``ibtracs_wmo_1980.csv``: ``track_id, season, basin,
time, lon, lat, ...``, six-hourly positions in degrees), which is not shipped with
the package: give its path as the first argument, or keep it at
``../shared/data/ibtracs_wmo_1980.csv`` next to the repository.  Without it the
script says so and exits.

The longest tracks of one season are fitted on S² with the ISO times as they are
(``fit`` turns them into hours since the first fix), the curves are resampled every
hour, and the speed is reported in km/h.

Run: ``python examples/sphere_ibtracs.py [PATH] [--season 2015] [--out out/sphere_ibtracs.png]``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

import casteljau
from casteljau import Sphere

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "ibtracs_wmo_1980.csv"
EARTH_KM = 6371.0
S2 = Sphere(2)


def load_tracks(path: Path, season: int) -> dict[str, tuple[list[str], np.ndarray, np.ndarray]]:
    """``{track_id: (ISO times, lon, lat)}`` of one season."""
    rows = defaultdict(list)
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["season"] == str(season):
                rows[row["track_id"]].append((row["time"], float(row["lon"]), float(row["lat"])))
    tracks = {}
    for key, values in rows.items():
        values.sort()
        times = [v[0].replace(" ", "T") for v in values]
        tracks[key] = (times, np.array([v[1] for v in values]), np.array([v[2] for v in values]))
    return tracks


def main(verbose: bool = True, out: str | None = None, path=None, season: int = 2015, n=4):
    path = Path(path) if path is not None else DEFAULT
    if not path.is_file():
        print(f"IBTrACS file not found: {path} (give its path as the first argument)")
        return None
    tracks = load_tracks(path, season)
    longest = sorted(tracks, key=lambda k: -len(tracks[k][0]))[:n]
    results, initial, final, iterations = {}, 0.0, 0.0, 0
    for key in longest:
        times, lon, lat = tracks[key]
        data = casteljau.lonlat_to_sphere(lon, lat)
        result = casteljau.fit(S2, data, times)  # ISO strings as they are; λ by GCV
        problem = result.problem  # at the chosen λ
        initial += problem.cost(problem.initial_point(tangent=False))
        final += result.cost
        iterations += result.iterations
        results[key] = result
        curve = result.curve
        hourly = curve.time_axis.to_datetime(np.arange(0.0, curve.domain[1] + 1e-9, 1.0))
        speed = curve.speed(hourly) * EARTH_KM
        residual = S2.dist(curve(times), data) * EARTH_KM
        if verbose:
            print(
                f"{key}: {len(times)} fixes {times[0]} – {times[-1]}, {result.iterations} "
                f"iterations; {len(hourly)} hourly points, speed {speed.min():.0f}–"
                f"{speed.max():.0f} km/h, RMS distance to the fixes "
                f"{np.sqrt(np.mean(residual**2)):.1f} km"
            )
    if out is not None:
        save_figure(results, season, out)
        if verbose:
            print(f"picture: {out}")
    return {
        "initial_cost": initial,
        "final_cost": final,
        "iterations": iterations,
        "results": results,
    }


def save_figure(results, season, out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")

    from casteljau.plot import plot_lonlat, save_figure

    ax = plot_lonlat(results)
    ax.set_title(f"the {len(results)} longest tracks of {season} (dots: 6-hourly fixes)")
    save_figure(ax.figure, out)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", nargs="?", default=None, help="ibtracs_wmo_1980.csv")
    parser.add_argument("--season", type=int, default=2015)
    parser.add_argument("--out", default="out/sphere_ibtracs.png", help="PNG to write")
    args = parser.parse_args()
    sys.exit(0 if main(out=args.out, path=args.path, season=args.season) is not None else 1)
