"""
Choosing λ by generalised cross-validation
==========================================

The weight λ of the data term sets how closely the curve follows the data, and a fixed
value means little on its own: the acceleration scales as time⁻³, so the same curve
needs another λ when the times are in other units.  By default :func:`casteljau.fit`
lets the data choose λ by generalised cross-validation (GCV), as R's ``smooth.spline``
and ``scipy.interpolate.make_smoothing_spline(lam=None)`` do.  ``result.lam`` is the
choice and ``result.lam_search`` (a :class:`casteljau.LamSearch`) the search behind
it, with every λ it scored.

This example shows that

* on ℝ¹ the choice is scipy's own: the two GCV splines are the same curve, and
  casteljau's λ is scipy's ``lam`` read through ``lam = 1/(2λ)``;
* the GCV score is lowest close to where the true error (known here, as the data are
  simulated) is lowest;
* on the sphere S² the same call chooses λ for a noisy track, with a few nonlinear
  fits.

Run: ``python examples/lam_gcv.py [--out lam_gcv.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.interpolate import make_smoothing_spline

import casteljau
from casteljau import Euclidean, Sphere

R1, S2 = Euclidean(1), Sphere(2)

# %%
# Simulated data with a known truth
# ---------------------------------
# A signal sampled at 60 uneven times in [0, 10] s with noise of standard deviation
# 0.15, and a track on S² (a drifting, wavering path over 10 days) with Gaussian noise
# of 100 km in each direction on an Earth of radius 6371 km.


def signal(t: np.ndarray) -> np.ndarray:
    return np.sin(t) + 0.3 * np.cos(2.3 * t)


def track(t: np.ndarray) -> np.ndarray:
    """Longitude and latitude (degrees) of the true track at times ``t`` (days)."""
    return 130.0 + 3.0 * t + 2.0 * np.sin(0.9 * t), 15.0 + 1.6 * t + 3.0 * np.sin(0.5 * t)


def simulate(rng: np.random.Generator):
    t = np.sort(rng.uniform(0.0, 10.0, 60))
    y = signal(t) + 0.15 * rng.standard_normal(len(t))
    days = np.sort(rng.uniform(0.0, 10.0, 50))
    clean = casteljau.lonlat_to_sphere(*track(days))
    # isotropic Gaussian noise in the tangent plane, 100 km per direction
    noise = rng.standard_normal(clean.shape)
    noise -= np.sum(noise * clean, axis=-1, keepdims=True) * clean
    return t, y, days, clean, S2.exp(clean, (100.0 / 6371.0) * noise)


# %%
# The fits
# --------
# ``casteljau.fit(M, data, t)`` with no λ uses GCV.  On ℝ¹ the data are an array of
# shape ``(m, 1)``.  For the comparison with the truth, the same data are fitted again
# at a grid of fixed λ (cheap on ℝ¹: the optimum is the exact smoothing spline, found
# in one preconditioned step).


def rms_error(curve, s: np.ndarray, truth: np.ndarray) -> float:
    return float(np.sqrt(np.mean((curve(s)[:, 0] - truth) ** 2)))


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(0)
    t, y, days, clean, noisy = simulate(rng)

    result = casteljau.fit(R1, y[:, None], t, time_unit="s")  # lam="gcv", the default
    scipy_gcv = make_smoothing_spline(t, y, lam=None)  # scipy's own GCV
    scipy_same = make_smoothing_spline(t, y, lam=1 / (2 * result.lam))
    s = np.linspace(t[0], t[-1], 500)
    gap_gcv = float(np.max(np.abs(result.curve(s)[:, 0] - scipy_gcv(s))))
    gap_same = float(np.max(np.abs(result.curve(s)[:, 0] - scipy_same(s))))

    lams = np.geomspace(1e-2, 1e5, 36)
    errors = np.array(
        [rms_error(casteljau.fit(R1, y[:, None], t, lam=lam).curve, s, signal(s)) for lam in lams]
    )
    best = float(lams[np.argmin(errors)])

    sphere = casteljau.fit(S2, noisy, days, time_unit="D")  # λ by GCV, on S²
    km = 6371.0
    u = np.linspace(days[0], days[-1], 400)
    truth_u = casteljau.lonlat_to_sphere(*track(u))
    sphere_error = km * float(np.sqrt(np.mean(S2.dist(sphere.curve(u), truth_u) ** 2)))
    data_error = km * float(np.sqrt(np.mean(S2.dist(noisy, clean) ** 2)))
    # the same data at λ a hundred times smaller and larger than the choice
    others = {
        f: casteljau.fit(S2, noisy, days, lam=f * sphere.lam, time_unit="D") for f in (0.01, 100.0)
    }

    problem = result.problem
    initial = sphere.problem.cost(sphere.problem.initial_point(tangent=False))
    if verbose:
        search = result.lam_search
        print(f"ℝ¹: {len(t)} points, λ = {result.lam:.4g} by GCV ({search.fits} fit)")
        print(f"  scipy's GCV spline and casteljau's differ by at most {gap_gcv:.1e}")
        print(f"  scipy at lam = 1/(2λ) = {1 / (2 * result.lam):.4g}: by {gap_same:.1e}")
        print(f"  the λ of least true error on a grid of 36: {best:.3g}")
        print(
            f"S²: {len(days)} positions, λ = {sphere.lam:.4g} by GCV "
            f"({sphere.lam_search.fits} nonlinear fits, {sphere.lam_search.passes} searches, "
            f"{sphere.lam_search.time:.2f} s)"
        )
        print(
            f"  RMS distance to the true track (km): data {data_error:.0f}, fit {sphere_error:.0f}"
        )
        print(f"  initial cost {initial:.6g}  ->  final cost {sphere.cost:.6g}")
    found = {
        "initial_cost": initial,
        "final_cost": sphere.cost,
        "iterations": sphere.iterations,
        "reason": sphere.reason,
        "error_data": data_error,
        "error_fit": sphere_error,
        "result": sphere,
        "line": result,
        "problem": problem,
        "scipy": scipy_gcv,
        "gap_to_scipy": gap_gcv,
        "lams": lams,
        "errors": errors,
        "others": others,
        "data": (t, y, days, noisy),
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
    return found


# %%
# The pictures
# ------------
# Top: the data on ℝ¹ (dots), the GCV fits of casteljau (solid) and of scipy (dashed,
# on top of it) and the truth (grey); beside it the GCV score of every λ the search
# tried (``lam_search.table()``) and the true RMS error of the fit at each λ, with the
# choice marked.  Bottom: the track on S² with the fits at the chosen λ and at λ a
# hundred times larger (the data weigh more: it follows the noise) and smaller (it
# cuts the bends), and the score on S².


def draw(found: dict):
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_lonlat

    t, y, days, _ = found["data"]
    line, sphere = found["line"], found["result"]
    s = np.linspace(t[0], t[-1], 500)
    fig = plt.figure(figsize=(11, 6.6), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[1.0, 1.15])
    ax = top.subplots(1, 2)

    ax[0].plot(s, signal(s), color="0.75", lw=4, label="truth")
    ax[0].plot(t, y, "o", ms=3.5, color="black", label="data")
    ax[0].plot(s, line.curve(s)[:, 0], color="C0", lw=1.8, label="casteljau, λ by GCV")
    ax[0].plot(s, found["scipy"](s), "--", color="C3", lw=1.2, label="scipy, lam=None (GCV)")
    ax[0].set_xlabel("t (s)")
    ax[0].set_ylabel("signal")
    ax[0].set_title("ℝ¹: 60 noisy samples")
    ax[0].legend(fontsize="small", loc="lower left")  # the one corner without data

    table = line.lam_search.table()
    ax[1].semilogx(table[:, 0], table[:, 1], ".-", color="C0", ms=4, label="GCV score")
    ax[1].semilogx(
        found["lams"], found["errors"] ** 2, color="C2", lw=1.4, label="true mean squared error"
    )
    ax[1].axvline(line.lam, color="C0", lw=0.8, ls=":")
    ax[1].annotate(
        f"λ = {line.lam:.3g}",
        (line.lam, 0.9),
        xycoords=("data", "axes fraction"),
        xytext=(4, 0),
        textcoords="offset points",
        fontsize="small",
    )
    ax[1].set_yscale("log")
    ax[1].set_xlim(1e-2, 1e5)
    ax[1].set_xlabel("λ (s⁻³)")
    ax[1].set_ylabel("GCV score, squared error")
    ax[1].set_title("the GCV score and the true error against λ")
    ax[1].legend(fontsize="small", loc="lower right")

    left, right = bottom.subplots(1, 2, width_ratios=[1.5, 1.0])
    tracks = {f"λ = {sphere.lam:.3g} (GCV)": sphere}
    for factor, other in found["others"].items():
        tracks[f"λ = {other.lam:.3g} ({factor:g} × GCV)"] = other.curve
    plot_lonlat(tracks, ax=left)  # the data drawn once, with the GCV fit's colour
    u = np.linspace(days[0], days[-1], 300)
    left.plot(*track(u), color="0.7", lw=4, zorder=1, label="truth")
    left.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    left.set_title("S²: 50 noisy positions (dots) over 10 days")
    sphere_table = sphere.lam_search.table()
    right.semilogx(sphere_table[:, 0], sphere_table[:, 1], ".-", color="C0", ms=4)
    right.axvline(sphere.lam, color="C0", lw=0.8, ls=":")
    right.set_xlabel("λ (day⁻³)")
    right.set_ylabel("GCV score (rad²)")
    right.set_yscale("log")
    right.set_title("the GCV score on S²")
    right.set_box_aspect(0.8)
    return fig


# %%
# Run
# ---
# The numbers above the pictures come from ``main``.  On ℝ¹ casteljau and scipy agree
# to the solver's tolerance: their GCV criteria are the same function of λ.

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Choosing λ by generalised cross-validation")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
