"""
SO(4): smoothing a slowly turning 4×4 rotation
==============================================

In blind source separation of four whitened channels the unmixing matrix is a
rotation in SO(4); when the mixing drifts, estimating it per time window gives a
noisy sequence of rotations.  SO(4) rotates in two planes at once (two angles), and
its curvature is not the round one of SO(3).  Here the true path turns both planes
at different, varying rates; 35 window estimates carry about 4° of noise.  A C¹
Bézier fit on SO(4) (bi-invariant metric, distance = root sum of squares of the
plane angles) recovers the path, and every point of it is exactly a rotation.

Run: ``python examples/rotations_so4.py [--out rotations_so4.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import FittingProblem, Rotations

SO4 = Rotations(4)
RNG_SEED = 5


# %%
# The true path and the estimates
# -------------------------------
# Two non-commuting turns, with generators drawn at random; each estimate is the true
# rotation moved by 4° in a random direction.


def skew(rng: np.random.Generator) -> np.ndarray:
    a = rng.standard_normal((4, 4))
    return 0.5 * (a - a.T)


def true_rotation(t: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """R(t) = exp(t A) exp(sin(t) B): two non-commuting turns."""
    t = np.asarray(t, dtype=float)[..., None, None]
    eye = np.broadcast_to(np.eye(4), (*t.shape[:-2], 4, 4))
    return SO4.exp(eye, t * a) @ SO4.exp(eye, np.sin(t) * b)


def plane_angles(rotations: np.ndarray) -> np.ndarray:
    """The two rotation angles (radians, larger first) of each 4×4 rotation: its
    eigenvalues are :math:`e^{\\pm i\\theta_1}, e^{\\pm i\\theta_2}`."""
    angles = np.abs(np.angle(np.linalg.eigvals(rotations)))
    return np.sort(angles, axis=-1)[..., ::-2]  # each angle appears twice (±θ)


# %%
# The fit
# -------
# Six segments and λ = 30; the errors are distances on SO(4) to the true rotation.


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(RNG_SEED)
    a, b = 0.6 * skew(rng), 0.5 * skew(rng)
    t = np.sort(rng.uniform(0.0, 4.0, 35))
    truth = true_rotation(t, a, b)
    noise = np.stack([skew(rng) for _ in t])
    noise *= np.radians(4.0) / SO4.norm(truth, noise)[:, None, None]
    data = SO4.exp(truth, noise)

    options = dict(lam=30.0, segments=6, samples=301)
    problem = FittingProblem(SO4, data, t, **options)
    initial = problem.cost(problem.initial_point(tangent=False))
    result = casteljau.fit(SO4, data, t, **options)

    s = np.linspace(t[0], t[-1], 200)
    fitted = result.curve(s)
    err_fit = np.degrees(SO4.dist(fitted, true_rotation(s, a, b)))
    err_data = np.degrees(SO4.dist(data, truth))
    orthogonality = float(np.max(np.abs(np.swapaxes(fitted, -1, -2) @ fitted - np.eye(4))))
    if verbose:
        print(f"SO(4): {len(t)} noisy rotation estimates, {options}")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(
            f"  RMS angle to the truth: data {np.sqrt(np.mean(err_data**2)):.2f}°, "
            f"curve {np.sqrt(np.mean(err_fit**2)):.2f}°"
        )
        print(f"  largest |RᵀR - I| along the curve {orthogonality:.1e}")
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": float(np.sqrt(np.mean(err_data**2))),
        "error_fit": float(np.sqrt(np.mean(err_fit**2))),
        "curves": (t, data, err_data, s, fitted, true_rotation(s, a, b), err_fit),
        "result": result,
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
    return found


# %%
# The picture
# -----------
# Top: the two plane angles of the rotation along time -- of the estimates (dots),
# the fit (solid) and the truth (grey).  An angle lies in [0°, 180°]: the larger one
# turns past 180° near t = 2.1 and is read from the other side.  Bottom: the distance
# of the estimates (all 4° off, by construction) and of the fitted curve to the true
# rotation.


def draw(found: dict):
    import matplotlib.pyplot as plt

    t, data, err_data, s, fitted, truth, err_fit = found["curves"]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, layout="constrained")
    true_angles, fit_angles = plane_angles(truth), plane_angles(fitted)
    data_angles = plane_angles(data)
    for k, marker in enumerate(("o", "s")):
        name = ("larger", "smaller")[k]
        axes[0].plot(
            s, np.degrees(true_angles[:, k]), color="0.75", lw=4, label="truth" if k == 0 else None
        )
        axes[0].plot(
            t,
            np.degrees(data_angles[:, k]),
            marker,
            ms=3.5,
            color="black",
            mfc="white" if k else "black",
            linestyle="none",
            label=f"estimates, {name} angle",
        )
        axes[0].plot(
            s, np.degrees(fit_angles[:, k]), color=f"C{k}", lw=1.8, label=f"fit, {name} angle"
        )
    axes[0].set_ylabel("plane angle (°)")
    axes[0].set_title("SO(4): a rotation in two planes at once")
    axes[0].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    axes[1].plot(t, err_data, "o", ms=3.5, color="black", label="estimates")
    axes[1].plot(s, err_fit, color="C0", lw=1.8, label="fit")
    axes[1].set_ylim(0.0, 1.1 * max(err_data.max(), err_fit.max()))
    axes[1].set_ylabel("distance to the truth (°)")
    axes[1].set_xlabel("t")
    axes[1].set_xlim(s[0], s[-1])
    axes[1].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="SO(4): smoothing a turning 4×4 rotation")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
