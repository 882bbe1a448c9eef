"""On ℝⁿ the model is the cubic smoothing spline: casteljau against scipy.

On a flat space geodesics are straight lines, De Casteljau is the Bernstein form,
and the acceleration is :math:`\\int |B''|^2`; the minimiser of
:math:`\\int |B''|^2 + \\frac\\lambda2 \\sum_i |B(t_i) - d_i|^2` is the natural cubic
smoothing spline of ``scipy.interpolate.make_smoothing_spline`` with its
``lam = 1/(2λ)``.  Here a noisy planar path (40 points at uneven times) is fitted
both ways; the curves agree to the discretisation of the acceleration, and both are
closer to the true path than the data.

Run: ``python examples/euclidean_smoothing.py [--out out/euclidean_smoothing.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.interpolate import make_smoothing_spline

import casteljau
from casteljau import Euclidean, FittingProblem

LAM = 20.0
OPTIONS = dict(lam=LAM, samples=4001)


def truth(t: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(t) + 0.3 * t, np.sin(1.5 * t)], axis=-1)


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(2)
    steps = rng.uniform(0.5, 1.5, 39)  # uneven, but no segment tiny beside its neighbours
    t = 6.0 * np.concatenate([[0.0], np.cumsum(steps)]) / np.sum(steps)
    data = truth(t) + 0.08 * rng.standard_normal((40, 2))
    R2 = Euclidean(2)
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
        print(f"ℝ²: {len(t)} noisy points, {OPTIONS}")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(f"  largest distance to scipy's make_smoothing_spline(lam=1/(2λ)): {gap:.2e}")
        print(f"  RMS error to the truth: data {err_data:.3f}, curve {err_fit:.3f}")
    if out is not None:
        save_figure(t, data, s, ours, theirs, out)
        if verbose:
            print(f"  picture: {out}")
    return {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "gap_to_scipy": gap,
        "error_data": err_data,
        "error_fit": err_fit,
        "result": result,
    }


def save_figure(t, data, s, ours, theirs, out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from casteljau.plot import save_figure

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(*truth(s).T, color="0.7", lw=3, label="truth")
    ax.plot(*data.T, "o", ms=3, color="k", label="data")
    ax.plot(*ours.T, color="C0", lw=1.6, label="casteljau, Euclidean(2)")
    ax.plot(*theirs.T, "--", color="C3", lw=1.2, label="scipy make_smoothing_spline")
    ax.set_aspect("equal")
    ax.legend(fontsize="small")
    fig.tight_layout()
    save_figure(fig, out)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/euclidean_smoothing.png", help="PNG to write")
    main(out=parser.parse_args().out)
