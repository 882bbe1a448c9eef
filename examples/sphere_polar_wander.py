"""Apparent polar wander, 243–144 Ma: a smooth path of palaeomagnetic poles on S².

31 palaeopoles (Kent & Irving 2010), as bundled with the package
(``casteljau/data/polar_wander_apw.csv``): ages rescaled to [0, 1], angles in
radians, the ``latitude`` column holding the colatitude (``casteljau.datasets``
reads it).  Several poles share an age (one age has four different poles): with
knots at the data, ``fit`` merges poles of one age into their Riemannian mean,
weighted by how many they are -- for the data term, what the repeated poles amount to
to second order in their spread.  The default call converges in well under a second.

Run: ``python examples/sphere_polar_wander.py [--out out/sphere_polar_wander.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import Sphere

S2 = Sphere(2)
OPTIONS: dict = {}  # the defaults: a knot at every distinct age, λ by GCV


def main(verbose: bool = True, out: str | None = None) -> dict:
    t_all, poles = casteljau.datasets.polar_wander()
    result = casteljau.fit(S2, poles, t_all, **OPTIONS)
    problem = result.problem  # at the chosen λ
    t = problem.t  # the distinct ages (the problem merged the repeated ones)
    initial = problem.cost(problem.initial_point(tangent=False))

    residual = np.degrees(S2.dist(result.curve(t_all), poles))
    if verbose:
        print(
            f"polar wander: {len(t_all)} poles at {len(t)} distinct ages, "
            f"λ = {result.lam:.4g} by GCV, {result.curve.n_segments} segments"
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_lonlat, plot_sphere, save_figure

    fig = plt.figure(figsize=(10, 4.2))
    ax = plot_lonlat({"APW path": result.curve}, ax=fig.add_subplot(1, 2, 1), data=[poles])
    ax.set_title("palaeopoles 243–144 Ma and the fitted path")
    ax = plot_sphere(result, ax=fig.add_subplot(1, 2, 2, projection="3d"), view=(60, 100))
    ax.set_title("on S²")
    fig.tight_layout()
    save_figure(fig, out)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/sphere_polar_wander.png", help="PNG to write")
    main(out=parser.parse_args().out)
