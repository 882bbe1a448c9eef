"""Apparent polar wander, 243–144 Ma: a smooth path of palaeomagnetic poles on S².

31 palaeopoles (Kent & Irving 2010), as bundled with the package
(``casteljau/data/polar_wander_apw.csv``): ages rescaled to [0, 1], angles in
radians, the ``latitude`` column holding the colatitude.  Several poles share an
age (one age has four different poles), so the data cannot sit on knots: the fit
uses a few equally spaced segments with the data between the knots.  The fitting
problem wants strictly increasing times, so poles of the same age are merged into
their mean on the sphere, weighted by how many they are; for the data term this is
what the repeated poles amount to, to second order in their spread.

Run: ``python examples/sphere_polar_wander.py [--out out/sphere_polar_wander.png]``.
"""

from __future__ import annotations

import argparse
import csv
from importlib import resources

import numpy as np

import casteljau
from casteljau import FittingProblem, Sphere

S2 = Sphere(2)
OPTIONS = dict(lam=100.0, segments=5, samples=501)


def load_poles() -> tuple[np.ndarray, np.ndarray]:
    """Ages (rescaled to [0, 1]) and unit vectors of the palaeopoles."""
    path = resources.files("casteljau") / "data" / "polar_wander_apw.csv"
    with path.open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    colat = np.array([float(r["latitude"]) for r in rows])
    lon = np.array([float(r["longitude"]) for r in rows])
    return t, casteljau.lonlat_to_sphere(lon, colat, degrees=False, colatitude=True)


def merge_repeated(t: np.ndarray, points: np.ndarray):
    """One point per distinct time: the spherical mean, weighted by the multiplicity."""
    times, index, counts = np.unique(t, return_inverse=True, return_counts=True)
    merged = np.empty((len(times), 3))
    for k in range(len(times)):
        group = points[index == k]
        mean = group[0]
        for _ in range(50):  # Karcher mean: mean of the logs, then exp
            step = np.mean(S2.log(np.broadcast_to(mean, group.shape), group), axis=0)
            mean = S2.exp(mean, step)
            if np.linalg.norm(step) < 1e-14:
                break
        merged[k] = mean
    return times, merged, counts.astype(float)


def main(verbose: bool = True, out: str | None = None) -> dict:
    t_all, poles = load_poles()
    t, data, weights = merge_repeated(t_all, poles)
    problem = FittingProblem(S2, data, t, weights=weights, **OPTIONS)
    initial = problem.cost(problem.initial_point())
    result = casteljau.fit(S2, data, t, weights=weights, **OPTIONS)

    residual = np.degrees(S2.dist(result.curve(t_all), poles))
    if verbose:
        print(
            f"polar wander: {len(t_all)} poles at {len(t)} distinct ages, "
            f"{OPTIONS} (weights = poles per age)"
        )
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(
            f"  angle from the path to the poles: RMS {np.sqrt(np.mean(residual**2)):.1f}°, "
            f"largest {residual.max():.1f}°; path length "
            f"{np.degrees(result.curve.arc_length()):.0f}°"
        )
    if out is not None:
        save_figure(result, t_all, poles, out)
        if verbose:
            print(f"  picture: {out}")
    return {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "residual_deg_rms": float(np.sqrt(np.mean(residual**2))),
        "result": result,
    }


def save_figure(result, t_all, poles, out: str) -> None:
    import os

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_lonlat, plot_sphere

    fig = plt.figure(figsize=(10, 4.2))
    ax = plot_lonlat({"APW path": result.curve}, ax=fig.add_subplot(1, 2, 1), data=[poles])
    ax.set_title("palaeopoles 243–144 Ma and the fitted path")
    ax = plot_sphere(result, ax=fig.add_subplot(1, 2, 2, projection="3d"), view=(60, 100))
    ax.set_title("on S²")
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/sphere_polar_wander.png", help="PNG to write")
    main(out=parser.parse_args().out)
