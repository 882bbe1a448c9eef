"""Smoothing a slowly turning 4×4 rotation, on SO(4).

In blind source separation of four whitened channels the unmixing matrix is a
rotation in SO(4); when the mixing drifts, estimating it per time window gives a
noisy sequence of rotations.  SO(4) rotates in two planes at once (two angles), and
its curvature is not the round one of SO(3).  Here the true path turns both planes
at different, varying rates; 35 window estimates carry about 4° of noise.  A C¹
Bézier fit on SO(4) (bi-invariant metric, distance = root sum of squares of the
plane angles) recovers the path, and every point of it is exactly a rotation.

Run: ``python examples/rotations_so4.py``.
"""

from __future__ import annotations

import numpy as np

import casteljau
from casteljau import FittingProblem, Rotations

SO4 = Rotations(4)
RNG_SEED = 5


def skew(rng: np.random.Generator) -> np.ndarray:
    a = rng.standard_normal((4, 4))
    return 0.5 * (a - a.T)


def true_rotation(t: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """R(t) = exp(t A) exp(sin(t) B): two non-commuting turns."""
    t = np.asarray(t, dtype=float)[..., None, None]
    eye = np.broadcast_to(np.eye(4), (*t.shape[:-2], 4, 4))
    return SO4.exp(eye, t * a) @ SO4.exp(eye, np.sin(t) * b)


def main(verbose: bool = True) -> dict:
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
    return {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": float(np.sqrt(np.mean(err_data**2))),
        "error_fit": float(np.sqrt(np.mean(err_fit**2))),
    }


if __name__ == "__main__":
    main()
