"""
IBTrACS: a season of tropical cyclones with fit_many
====================================================

The IBTrACS best tracks (v04r00, WMO agency subset, NOAA NCEI, public domain) of the
2015 season ship with casteljau: :func:`casteljau.datasets.ibtracs_2015` returns them
as a pandas DataFrame, one row per six-hourly position (``track_id, season, basin,
time, lon, lat, wind, slp``), 109 tracks in six basins.

:func:`casteljau.fit_many` fits one curve per track on S² straight from the table:
the track ids, the times (dates: each curve is in hours since its first fix) and the
longitude/latitude columns are named, and every track gets λ by GCV.  A track that
cannot be fitted -- here one with three positions, too few for GCV -- comes back as a
:class:`casteljau.TrackError` saying why, and the others are not held up.

``fit_many`` runs the batches in a pool of processes by default; this example keeps
to one process (``workers=1``), which takes a few seconds for the season.

Run: ``python examples/sphere_ibtracs.py [--out sphere_ibtracs.png]``; with the full
IBTrACS WMO file (same columns, not shipped): ``--file PATH --season YEAR``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import casteljau
from casteljau import Sphere

EARTH_KM = 6371.0
S2 = Sphere(2)

# %%
# The tracks
# ----------
# The shipped season, or one season of a full IBTrACS file in the same columns (read
# ``basin`` as a string: ``NA``, the North Atlantic, is not a missing value).


def load(path: str | None = None, season: int = 2015):
    if path is None:
        return casteljau.datasets.ibtracs_2015()
    import pandas as pd

    table = pd.read_csv(path, keep_default_na=False, na_values={"wind": [""], "slp": [""]})
    table = table[table["season"] == season].copy()
    table["time"] = pd.to_datetime(table["time"])
    return table


# %%
# One fit per track
# -----------------
# ``fit_many`` returns one entry per track, in the order of the track ids: a
# :class:`casteljau.FitResult` or a :class:`casteljau.TrackError`.


def main(verbose: bool = True, out: str | None = None, path=None, season: int = 2015) -> dict:
    tracks = load(path, season)
    ids = list(dict.fromkeys(tracks["track_id"]))  # in the order of the table
    start = time.perf_counter()
    fitted = casteljau.fit_many(
        S2,
        tracks,
        id_column="track_id",
        time_column="time",
        lonlat=("lon", "lat"),
        workers=1,
        progress=False,
    )
    seconds = time.perf_counter() - start
    results = {k: r for k, r in zip(ids, fitted, strict=True) if isinstance(r, casteljau.FitResult)}
    errors = [r for r in fitted if isinstance(r, casteljau.TrackError)]

    initial = final = 0.0
    iterations, residuals, top_speed = 0, [], {}
    for key, result in results.items():
        problem = result.problem  # at the chosen λ
        initial += problem.cost(problem.initial_point(tangent=False))
        final += result.cost
        iterations += result.iterations
        residuals.append(S2.dist(result.curve(problem.t), problem.data))
        curve = result.curve
        hourly = np.arange(curve.domain[0], curve.domain[1], 1.0)  # hours since the first fix
        top_speed[key] = float(EARTH_KM * curve.speed(hourly).max())
    residual_km = EARTH_KM * np.concatenate(residuals)
    basins = tracks.groupby("track_id")["basin"].first()
    if verbose:
        print(
            f"{len(ids)} tracks of the {season} season, {len(tracks)} positions: "
            f"{len(results)} fitted, {len(errors)} not, in {seconds:.1f} s"
        )
        for error in errors:
            print(f"  {error.track_id}: {error.reason}")
        converged = sum(r.converged for r in results.values())
        lams = np.array([r.lam for r in results.values()])
        print(
            f"  {converged} converged; λ by GCV from {lams.min():.3g} to {lams.max():.3g} "
            f"h⁻³ (median {np.median(lams):.3g})"
        )
        print(
            f"  distance of the fits to the fixes: RMS {np.sqrt(np.mean(residual_km**2)):.1f} "
            f"km, largest {residual_km.max():.0f} km"
        )
        fastest = max(top_speed, key=top_speed.get)
        print(
            f"  fastest forward motion: {fastest} ({basins[fastest]}), "
            f"{top_speed[fastest]:.0f} km/h"
        )
    found = {
        "initial_cost": initial,
        "final_cost": final,
        "iterations": iterations,
        "results": results,
        "errors": errors,
        "basins": basins,
        "season": season,
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
        if verbose:
            print(f"  picture: {out}")
    return found


# %%
# The picture
# -----------
# Top: every fitted track on a longitude/latitude map, coloured by basin (hollow dots:
# the six-hourly fixes; lines: the fits), drawn with matplotlib and
# :func:`casteljau.sphere_to_lonlat`; the map is cut at 20°E, where no track of the
# season runs, so that the Atlantic and the Pacific tracks are whole.  Bottom: the
# longest track of the season (:func:`casteljau.plot.plot_lonlat`) and its forward
# speed along its dates (:func:`casteljau.plot.plot_speed`; km/h on the Earth on the
# right-hand axis).

BASINS = {
    "NA": "North Atlantic",
    "EP": "eastern Pacific",
    "WP": "western Pacific",
    "NI": "north Indian",
    "SI": "south Indian",
    "SP": "south Pacific",
}
CUT = 20.0  # degrees east: the map runs from here once round the globe


def lon_label(value: float, _position=None) -> str:
    east = (value + 180.0) % 360.0 - 180.0
    if abs(east) < 1e-9 or abs(abs(east) - 180.0) < 1e-9:
        return f"{abs(east):g}°"
    return f"{abs(east):g}°{'E' if east > 0 else 'W'}"


def lat_label(value: float, _position=None) -> str:
    return f"{abs(value):g}°" + ("N" if value > 0 else "S" if value < 0 else "")


def draw_season(ax, found: dict) -> None:
    from matplotlib.ticker import FuncFormatter

    colours = {basin: f"C{k}" for k, basin in enumerate(BASINS)}
    for key, result in found["results"].items():
        colour = colours[found["basins"][key]]
        _, line = result.curve.sample(300)
        lon, lat = casteljau.sphere_to_lonlat(line, convention=CUT + 180.0)
        ax.plot(lon, lat, color=colour, lw=1.1, zorder=3)
        dlon, dlat = casteljau.sphere_to_lonlat(result.problem.data, convention=float(lon[0]))
        ax.plot(dlon, dlat, "o", ms=2.2, mfc="white", mec=colour, mew=0.5, zorder=2)
    for basin, name in BASINS.items():
        ax.plot([], [], color=colours[basin], lw=2, label=f"{basin}: {name}")
    ax.axhline(0.0, color="0.6", lw=0.6, zorder=1)
    ax.set_xlim(CUT, CUT + 360.0)
    ax.set_ylim(-60.0, 70.0)
    ax.set_xticks(np.arange(40.0, 380.0, 40.0))
    ax.xaxis.set_major_formatter(FuncFormatter(lon_label))
    ax.yaxis.set_major_formatter(FuncFormatter(lat_label))
    ax.set_aspect("equal")
    ax.grid(True, lw=0.4, color="0.88")
    ax.set_xlabel("longitude")
    ax.set_ylabel("latitude")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)


def draw(found: dict):
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_lonlat, plot_speed

    results = found["results"]
    fig = plt.figure(figsize=(11, 8), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[1.0, 1.0])
    ax = top.add_subplot()
    draw_season(ax, found)
    ax.set_title(
        f"{len(results)} tropical cyclones of the {found['season']} season, "
        "each fitted with λ by GCV"
    )
    longest = max(results, key=lambda k: len(results[k].problem.t))
    left, right = bottom.subplots(1, 2, width_ratios=[1.0, 1.4])
    plot_lonlat(results[longest], ax=left, legend=False)
    left.set_title(f"the longest track, {longest} ({found['basins'][longest]})")
    plot_speed(results[longest], ax=right, differences=False, knots=False, legend=None)
    right.set_title("its forward speed ‖B′(t)‖")
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="IBTrACS: a season of cyclones with fit_many")
    parser.add_argument("--file", help="a full IBTrACS WMO CSV (default: the shipped 2015 season)")
    parser.add_argument("--season", type=int, default=2015, help="season to fit from --file")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out, path=args.file, season=args.season)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
