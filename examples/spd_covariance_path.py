"""A smooth path of 3×3 covariance matrices from noisy sample covariances, on SPD(3).

A sensor array's noise covariance drifts over time: its principal axes turn and its
variances grow and shrink.  At each of 40 times we only see the sample covariance of
25 readings -- a noisy SPD matrix (Wishart-distributed around the truth).  Fitting a
C¹ Bézier curve on SPD(3) with the affine-invariant metric smooths the estimates and
keeps every matrix on the path positive definite, which entrywise smoothing does not
promise.

Run: ``python examples/spd_covariance_path.py``.
"""

from __future__ import annotations

import numpy as np

import casteljau
from casteljau import SPD, FittingProblem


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


def main(verbose: bool = True) -> dict:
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
    return {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": err_data,
        "error_fit": err_fit,
    }


if __name__ == "__main__":
    main()
