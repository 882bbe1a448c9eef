"""
Apparent polar wander: a smooth path of palaeomagnetic poles on S²
==================================================================

31 palaeopoles (Kent & Irving 2010), as bundled with the package
(``casteljau/data/polar_wander_apw.csv``): ages rescaled to [0, 1], angles in
radians, the ``latitude`` column holding the colatitude (``casteljau.datasets``
reads it).  Several poles share an age (one age has four different poles): with
knots at the data, ``fit`` merges poles of one age into their Riemannian mean,
weighted by how many they are -- for the data term, what the repeated poles amount to
to second order in their spread.  The default call converges in well under a second.

Run: ``python examples/sphere_polar_wander.py [--out sphere_polar_wander.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import Sphere

S2 = Sphere(2)
OPTIONS: dict = {}  # the defaults: a knot at every distinct age, λ by GCV

# %%
# The fit
# -------
# ``result.problem`` holds the merged data the objective fits (one point per distinct
# age); the residuals are taken at every pole as given.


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
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "residual_deg_rms": float(np.sqrt(np.mean(residual**2))),
        "result": result,
        "poles": poles,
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
# Left: every pole as given (hollow dots) and the fitted path on a longitude/latitude
# map, its ends marked with their rescaled ages.  Right: the path on the sphere,
# seen from high above the northern hemisphere, with the merged poles, the control
# points and the tangents at the junctions.


def draw(found: dict):
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_lonlat, plot_sphere

    result = found["result"]
    fig = plt.figure(figsize=(11, 4.5), layout="constrained")
    ax = plot_lonlat({"APW path": result.curve}, ax=fig.add_subplot(1, 2, 1), data=[found["poles"]])
    ax.set_title("palaeopoles 243–144 Ma and the fitted path")
    line = ax.lines[0].get_xydata()  # the path as drawn (longitudes unwrapped)
    for point, text in ((line[0], "t = 0"), (line[-1], "t = 1")):
        ax.plot(*point, "s", color="C0", ms=5)
        ax.annotate(text, point, xytext=(4, -13), textcoords="offset points", fontsize="small")
    ax = plot_sphere(result, ax=fig.add_subplot(1, 2, 2, projection="3d"), view=(60, 100))
    ax.set_title("on S²")
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Apparent polar wander on S²")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
