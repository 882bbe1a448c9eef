"""
ℝⁿ: the cubic smoothing spline, against scipy
=============================================

On a flat space geodesics are straight lines, De Casteljau's algorithm is the
Bernstein form of a polynomial, and casteljau's default discretisation of the
acceleration is exact for cubics: :math:`A(B) = \\frac14\\int \\|B''\\|^2` (the
paper's convention, without a factor 2 in the second differences).  The minimiser of
:math:`A(B) + \\frac\\lambda2 \\sum_i \\|B(t_i) - d_i\\|^2` is then the natural
cubic smoothing spline of ``scipy.interpolate.make_smoothing_spline``, which minimises
:math:`\\sum_i \\|B(t_i) - d_i\\|^2 + \\mathrm{lam} \\int \\|B''\\|^2`, with
``lam = 1/(2λ)``.

Here a noisy planar path, 40 points at uneven times, is fitted both ways on
``Euclidean(2)`` at the same λ = 20.  The curves agree to the solver's tolerance,
and both are closer to the true path than the data.

Run: ``python examples/euclidean_smoothing.py [--out euclidean_smoothing.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.interpolate import make_smoothing_spline

import casteljau
from casteljau import Euclidean, FittingProblem

LAM = 20.0
OPTIONS = dict(lam=LAM)  # a knot at every data time, the exact acceleration of cubics
R2 = Euclidean(2)

# %%
# The data
# --------
# A path in the plane, sampled at 40 uneven times in [0, 6] with Gaussian noise of
# standard deviation 0.08 in each coordinate.


def truth(t: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(t) + 0.3 * t, np.sin(1.5 * t)], axis=-1)


def simulate(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    steps = rng.uniform(0.5, 1.5, 39)  # uneven, but no segment tiny beside its neighbours
    t = 6.0 * np.concatenate([[0.0], np.cumsum(steps)]) / np.sum(steps)
    return t, truth(t) + 0.08 * rng.standard_normal((40, 2))


# %%
# Both fits
# ---------
# scipy fits one coordinate at a time; casteljau fits the points of ℝ² as they are.


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(2)
    t, data = simulate(rng)
    problem = FittingProblem(R2, data, t, **OPTIONS)
    initial = problem.cost(problem.initial_point(tangent=False))
    result = casteljau.fit(R2, data, t, **OPTIONS)

    splines = [make_smoothing_spline(t, data[:, k], lam=1 / (2 * LAM)) for k in range(2)]
    s = np.linspace(t[0], t[-1], 500)
    ours = result.curve(s)
    theirs = np.stack([sp(s) for sp in splines], axis=-1)
    gap = float(np.max(np.linalg.norm(ours - theirs, axis=-1)))
    err_fit = float(np.sqrt(np.mean(np.sum((ours - truth(s)) ** 2, axis=-1))))
    err_data = float(np.sqrt(np.mean(np.sum((data - truth(t)) ** 2, axis=-1))))
    if verbose:
        print(f"ℝ²: {len(t)} noisy points, λ = {LAM}")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(f"  largest distance to scipy's make_smoothing_spline(lam=1/(2λ)): {gap:.2e}")
        print(f"  RMS error to the truth: data {err_data:.3f}, curve {err_fit:.3f}")
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "gap_to_scipy": gap,
        "error_data": err_data,
        "error_fit": err_fit,
        "result": result,
        "curves": (t, data, s, ours, theirs),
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
# The true path (grey), the data (dots), casteljau's curve (solid) and scipy's
# (dashed, on top of it).


def draw(found: dict):
    import matplotlib.pyplot as plt

    _, data, s, ours, theirs = found["curves"]
    fig, ax = plt.subplots(figsize=(7, 4.2), layout="constrained")
    ax.plot(*truth(s).T, color="0.75", lw=4, label="truth")
    ax.plot(*data.T, "o", ms=3.5, color="black", label="data")
    ax.plot(*ours.T, color="C0", lw=1.8, label="casteljau, Euclidean(2)")
    ax.plot(*theirs.T, "--", color="C3", lw=1.2, label="scipy make_smoothing_spline")
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"a noisy path in the plane, λ = {LAM:g} (scipy: lam = {1 / (2 * LAM):g})")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="ℝⁿ: the cubic smoothing spline, against scipy")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
