"""
Typhoon Goni: a smooth track on the sphere S²
=============================================

The RSMC Tokyo best track of typhoon Goni, 69 positions, as bundled with the
package (``casteljau/data/typhoon_goni_2015.csv``).  In that file the times are
rescaled to [0, 1] and the angles are in radians; the column named ``latitude`` is
the colatitude (the angle from the north pole).  Read that way the storm starts near
12°N 151°E, runs west to about 19°N 122°E and recurves north to 44°N 132°E.

The positions become unit vectors with ``lonlat_to_sphere(..., colatitude=True)``,
a C¹ cubic Bézier curve is fitted on S² with λ chosen by GCV (the default: a fixed
λ = 10 on these rescaled times would miss the track by up to 518 km), and the fit is
given back as longitudes and latitudes in degrees, with its speed (km per unit of the
rescaled time, on an Earth of radius 6371 km).

Run: ``python examples/sphere_typhoon_goni.py [--out sphere_typhoon_goni.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import Sphere

EARTH_KM = 6371.0
OPTIONS: dict = {}  # the defaults: a knot at every time, λ by GCV

# %%
# The fit
# -------
# :func:`casteljau.datasets.typhoon_goni` returns the times and the positions as unit
# vectors; the fit takes them as they are.  Distances on the unit sphere are angles in
# radians: times 6371 they are kilometres on the Earth.


def main(verbose: bool = True, out: str | None = None) -> dict:
    t, data = casteljau.datasets.typhoon_goni()
    S2 = Sphere(2)
    result = casteljau.fit(S2, data, t, **OPTIONS)
    problem = result.problem  # at the chosen λ
    initial = problem.cost(problem.initial_point(tangent=False))

    residual_km = S2.dist(result.curve(t), data) * EARTH_KM
    s = np.linspace(t[0], t[-1], 400)
    lon, lat = casteljau.sphere_to_lonlat(result.curve(s))
    speed = result.curve.speed(s) * EARTH_KM
    length_km = result.curve.arc_length() * EARTH_KM
    if verbose:
        dlon, dlat = casteljau.sphere_to_lonlat(data)
        print(f"typhoon Goni: {len(t)} positions, λ = {result.lam:.4g} by GCV")
        print(f"  start {dlat[0]:.1f}°N {dlon[0]:.1f}°E, end {dlat[-1]:.1f}°N {dlon[-1]:.1f}°E")
        print(f"  westernmost point of the fit {lon.min():.1f}°E at {lat[np.argmin(lon)]:.1f}°N")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(
            f"  distance of the fit to the positions: RMS {np.sqrt(np.mean(residual_km**2)):.1f}"
            f" km, largest {residual_km.max():.1f} km"
        )
        print(f"  length of the track {length_km:.0f} km, top speed {speed.max():.0f} km/unit")
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "residual_km_rms": float(np.sqrt(np.mean(residual_km**2))),
        "residual_km_max": float(residual_km.max()),
        "result": result,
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
# :func:`casteljau.plot.plot_lonlat` draws the track on a longitude/latitude map
# (hollow dots: the best-track positions; line: the fit), :func:`casteljau.plot.plot_sphere`
# on the sphere with the control points and the tangents at the junctions, and
# :func:`casteljau.plot.plot_speed` the speed along the track, in km per unit of the
# rescaled time (the whole track lasts one unit).


def draw(found: dict):
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_lonlat, plot_speed, plot_sphere

    result = found["result"]
    fig = plt.figure(figsize=(11, 7.5), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[1.3, 1.0])
    ax = plot_lonlat({"Goni 2015": result}, ax=top.add_subplot(1, 2, 1))
    ax.set_title("best track (dots) and fit (line)")
    ax = plot_sphere(result, ax=top.add_subplot(1, 2, 2, projection="3d"), view=(35, 140))
    ax.set_title("on S²: data, curve, control points")
    ax = plot_speed(
        result, ax=bottom.add_subplot(), scale=EARTH_KM, unit="km per unit of rescaled time"
    )
    ax.set_xlabel("rescaled time (0: first position, 1: last)")
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Typhoon Goni: a smooth track on S²")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
