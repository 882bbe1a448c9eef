"""One picture per function of ``casteljau.plot``, from the data the package ships.

Typhoon Goni (2015) on a lon/lat map and its speed, the polar wander path on the sphere,
and orientations on SO(3) as frames.  Goni's times are shipped rescaled to [0, 1], one
six-hourly fix being 1/54, so ``t · 324`` is hours since the first fix.

Run: ``python docs/make_pictures.py [--out-dir docs]`` (writes ``plot_lonlat.png``,
``plot_speed.png``, ``plot_sphere.png`` and ``plot_frames.png``).
"""

from __future__ import annotations

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import numpy as np

import casteljau
from casteljau import Rotations, Sphere, datasets, plot

HOURS_PER_UNIT = 6.0 * 54  # Goni's fixes are six-hourly, 1/54 apart in the shipped times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out-dir", default="docs", help="folder for the PNGs")
    args = parser.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)

    t, goni = datasets.typhoon_goni()
    goni_fit = casteljau.fit(Sphere(2), goni, HOURS_PER_UNIT * t)  # λ by GCV
    ax = plot.plot_lonlat({"Goni (2015)": goni_fit})
    ax.set_title("plot_lonlat: typhoon Goni, six-hourly fixes and the fitted curve", fontsize=9)
    plot.save_figure(ax.figure, os.path.join(args.out_dir, "plot_lonlat.png"), dpi=110)

    ax = plot.plot_speed(goni_fit, scale=plot.EARTH_RADIUS_KM, unit="km/h")
    ax.set_xlabel("hours since the first fix")
    plot.save_figure(ax.figure, os.path.join(args.out_dir, "plot_speed.png"), dpi=110)

    ages, poles = datasets.polar_wander()
    wander = casteljau.fit(Sphere(2), poles, ages, lam=1e3, knots=np.linspace(0, 1, 7))
    ax = plot.plot_sphere(wander, title="plot_sphere: apparent polar wander, 6 segments")
    plot.save_figure(ax.figure, os.path.join(args.out_dir, "plot_sphere.png"), dpi=110)

    rng = np.random.default_rng(3)
    M = Rotations(3)
    rotations = [M.random_point(rng)]
    for _ in range(11):
        step = M.random_tangent(rotations[-1], rng)
        rotations.append(M.exp(rotations[-1], 0.35 * step / M.norm(rotations[-1], step)))
    times = np.cumsum(rng.uniform(0.5, 1.5, 12))
    frames = casteljau.fit(M, np.array(rotations), times, lam=10.0)
    ax = plot.plot_frames(frames)
    ax.set_title("plot_frames: 12 noisy orientations and the fitted curve", fontsize=9)
    plot.save_figure(ax.figure, os.path.join(args.out_dir, "plot_frames.png"), dpi=110)


if __name__ == "__main__":
    main()
