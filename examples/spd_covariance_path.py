"""
SPD matrices: a smooth path of 3×3 covariance matrices
======================================================

A sensor array's noise covariance drifts over time: its principal axes turn and its
variances grow and shrink.  At each of 40 times we only see the sample covariance of
25 readings -- a noisy SPD matrix (Wishart-distributed around the truth).  Fitting a
C¹ Bézier curve on SPD(3) with the affine-invariant metric smooths the estimates and
keeps every matrix on the path positive definite, which entrywise smoothing does not
promise.

Run: ``python examples/spd_covariance_path.py [--out spd_covariance_path.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import SPD, FittingProblem

# %%
# The drifting covariance and its estimates
# -----------------------------------------
# The principal axes turn about the third channel's axis at 0.8 rad per unit of time;
# the three variances rise and fall.


def true_covariance(t: np.ndarray) -> np.ndarray:
    """Σ(t) = R(t) diag(exp(a(t))) R(t)ᵀ: turning axes, breathing variances."""
    angle = 0.8 * t
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(t), np.ones_like(t)
    rotation = np.stack(
        [np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)],
        -2,
    )
    log_var = np.stack([1.0 + 0.5 * np.sin(t), 0.3 * np.cos(1.3 * t), -1.0 + 0.2 * t], -1)
    return (rotation * np.exp(log_var)[..., None, :]) @ np.swapaxes(rotation, -1, -2)


def sample_covariances(truth: np.ndarray, readings: int, rng: np.random.Generator) -> np.ndarray:
    """Sample covariance of ``readings`` zero-mean Gaussian draws from each matrix."""
    root = np.linalg.cholesky(truth)
    draws = root[:, None] @ rng.standard_normal((len(truth), readings, 3, 1))
    draws = draws[..., 0]
    return np.einsum("mri,mrj->mij", draws, draws) / readings


# %%
# The fit
# -------
# Six segments and λ = 20, with the affine-invariant metric of ``SPD(3)``.


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(1)
    m = SPD(3)
    t = np.linspace(0.0, 4.0, 40)
    truth = true_covariance(t)
    data = sample_covariances(truth, readings=25, rng=rng)

    options = dict(lam=20.0, segments=6, samples=401)
    problem = FittingProblem(m, data, t, **options)
    initial = problem.cost(problem.initial_point(tangent=False))
    result = casteljau.fit(m, data, t, **options)

    s = np.linspace(t[0], t[-1], 200)
    fitted = result.curve(s)
    err_data = float(np.sqrt(np.mean(m.dist(data, truth) ** 2)))
    err_fit = float(np.sqrt(np.mean(m.dist(fitted, true_covariance(s)) ** 2)))
    smallest = float(np.min(np.linalg.eigvalsh(fitted)))
    if verbose:
        print(f"SPD(3): {len(t)} sample covariances, {options}")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(f"  RMS distance to the truth: data {err_data:.4f}, fitted curve {err_fit:.4f}")
        print(f"  smallest eigenvalue along the curve {smallest:.4f} (> 0: all SPD)")
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": err_data,
        "error_fit": err_fit,
        "curves": (t, data, s, fitted),
        "result": result,
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
    return found


# %%
# The picture
# -----------
# Top: the covariance of the first two channels (the upper left 2×2 block, where the
# axes turn) as ellipses of one standard deviation along time, for the sample
# covariances (grey), the fitted curve (blue) and the truth (black, dashed), at every
# fourth time.  Bottom: the three eigenvalues (the variances along the principal axes)
# of the samples (dots), the fit (lines) and the truth (grey).


def ellipse(cov: np.ndarray, centre: tuple[float, float], scale: float) -> np.ndarray:
    """Points ``(2, 100)`` of the one-standard-deviation ellipse of a 2×2 covariance."""
    values, vectors = np.linalg.eigh(cov)
    angle = np.linspace(0.0, 2 * np.pi, 100)
    circle = np.stack([np.cos(angle), np.sin(angle)])
    return np.asarray(centre)[:, None] + scale * vectors @ (np.sqrt(values)[:, None] * circle)


def draw(found: dict):
    import matplotlib.pyplot as plt

    t, data, s, fitted = found["curves"]
    truth_s = true_covariance(s)
    fig, axes = plt.subplots(
        2, 1, figsize=(9, 6.5), layout="constrained", height_ratios=[0.45, 1.0]
    )
    shown = np.arange(0, len(t), 4)
    fit_t, truth_t = found["result"].curve(t[shown]), true_covariance(t[shown])
    # the largest ellipse spans about one spacing of the times shown
    spacing = float(np.min(np.diff(t[shown])))
    scale = 0.5 * spacing / np.sqrt(np.max(np.linalg.eigvalsh(data[shown, :2, :2])))
    for k, i in enumerate(shown):
        centre = (t[i], 0.0)
        labels = ("sample covariance", "fit", "truth") if k == 0 else (None, None, None)
        axes[0].plot(*ellipse(data[i, :2, :2], centre, scale), color="0.6", lw=1.0, label=labels[0])
        axes[0].plot(*ellipse(fit_t[k, :2, :2], centre, scale), color="C0", lw=1.8, label=labels[1])
        axes[0].plot(
            *ellipse(truth_t[k, :2, :2], centre, scale),
            "--",
            color="black",
            lw=1.0,
            label=labels[2],
        )
    axes[0].set_aspect("equal", adjustable="datalim")  # true shapes, the panel filled
    axes[0].set_yticks([])
    axes[0].set_xlabel("t")
    axes[0].set_title("covariance of channels 1 and 2: one-σ ellipses along time")
    axes[0].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)

    for k, marker in enumerate(("o", "s", "^")):
        axes[1].plot(
            s,
            np.linalg.eigvalsh(truth_s)[:, 2 - k],
            color="0.75",
            lw=4,
            label="truth" if k == 0 else None,
        )
        axes[1].plot(
            t,
            np.linalg.eigvalsh(data)[:, 2 - k],
            marker,
            ms=3.5,
            color=f"C{k}",
            mfc="white",
            linestyle="none",
            label=f"samples, eigenvalue {k + 1}",
        )
        axes[1].plot(
            s,
            np.linalg.eigvalsh(fitted)[:, 2 - k],
            color=f"C{k}",
            lw=1.8,
            label=f"fit, eigenvalue {k + 1}",
        )
    axes[1].set_yscale("log")
    ticks = [0.1, 0.2, 0.5, 1, 2, 5, 10]
    axes[1].set_yticks(ticks, labels=[f"{v:g}" for v in ticks])
    axes[1].minorticks_off()
    axes[1].set_xlabel("t")
    axes[1].set_ylabel("variance along a principal axis")
    axes[1].set_xlim(s[0], s[-1])
    axes[1].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="SPD(3): a smooth path of covariance matrices")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
