"""
Hyperbolic plane: a drifting Gaussian as a curve in H²
======================================================

The univariate normal distributions N(μ, σ) with the Fisher–Rao metric
ds² = (dμ² + 2 dσ²)/σ² form a hyperbolic plane: with x = μ/√2 it is twice the
Poincaré half-plane metric (dx² + dσ²)/σ², so d_Fisher = √2 d_H².  A sensor signal
whose mean and volatility drift is cut into 45 windows of 15 readings; each window's
sample mean and standard deviation is a noisy point of H².  The fitted C¹ curve is a
smooth estimate of the distribution over time, and every point of it is a valid
Gaussian (σ > 0), by construction.

Points of H² are stored on the hyperboloid; :func:`to_hyperboloid` and
:func:`to_gaussian` convert.

Run: ``python examples/hyperbolic_gaussians.py [--out hyperbolic_gaussians.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import FittingProblem, Hyperbolic

# %%
# Gaussians as points of H²
# -------------------------
# The half-plane point :math:`(\\mu/\\sqrt2, \\sigma)`, lifted to the hyperboloid
# :math:`-x_0^2 + x_1^2 + x_2^2 = -1` in which ``Hyperbolic(2)`` stores its points.


def to_hyperboloid(mu: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """N(μ, σ) as a point of the hyperboloid, via the half-plane point (μ/√2, σ)."""
    x, y = mu / np.sqrt(2.0), sigma
    r2 = x * x + y * y
    return np.stack([(r2 + 1.0) / (2.0 * y), (r2 - 1.0) / (2.0 * y), x / y], axis=-1)


def to_gaussian(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`to_hyperboloid`: ``(μ, σ)``."""
    sigma = 1.0 / (points[..., 0] - points[..., 1])
    return np.sqrt(2.0) * points[..., 2] * sigma, sigma


# %%
# The signal and the fit
# ----------------------
# The true mean and standard deviation drift smoothly; each window of 15 readings
# gives a sample mean and standard deviation.  The fit has 8 segments and λ = 10.


def true_parameters(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return 2.0 * np.sin(0.8 * t) + 0.3 * t, 0.3 + 0.25 * (1.0 + np.cos(1.1 * t))


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(3)
    h2 = Hyperbolic(2)
    t = np.linspace(0.0, 6.0, 45)
    mu, sigma = true_parameters(t)
    readings = mu[:, None] + sigma[:, None] * rng.standard_normal((len(t), 15))
    data = to_hyperboloid(readings.mean(axis=1), readings.std(axis=1, ddof=1))

    options = dict(lam=10.0, segments=8, samples=801)
    problem = FittingProblem(h2, data, t, **options)
    initial = problem.cost(problem.initial_point(tangent=False))
    result = casteljau.fit(h2, data, t, **options)

    s = np.linspace(t[0], t[-1], 300)
    exact = to_hyperboloid(*true_parameters(s))
    fisher_fit = np.sqrt(2.0) * h2.dist(result.curve(s), exact)
    fisher_data = np.sqrt(2.0) * h2.dist(data, to_hyperboloid(mu, sigma))
    mu_fit, sigma_fit = to_gaussian(result.curve(s))
    if verbose:
        print(f"H²: {len(t)} windowed (mean, std) estimates, {options}")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(
            f"  RMS Fisher–Rao distance to the truth: data {np.sqrt(np.mean(fisher_data**2)):.4f},"
            f" curve {np.sqrt(np.mean(fisher_fit**2)):.4f}"
        )
        print(f"  σ along the curve in [{sigma_fit.min():.3f}, {sigma_fit.max():.3f}]")
        for time in (1.0, 3.0, 5.0):
            m_t, s_t = to_gaussian(result.curve(time))
            m_true, s_true = true_parameters(np.array(time))
            print(f"  t = {time}: N({m_t:.3f}, {s_t:.3f}²), truth N({m_true:.3f}, {s_true:.3f}²)")
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": float(np.sqrt(np.mean(fisher_data**2))),
        "error_fit": float(np.sqrt(np.mean(fisher_fit**2))),
        "mu": mu_fit,
        "sigma": sigma_fit,
        "curves": (t, to_gaussian(data), s),
        "result": result,
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
    return found


# %%
# The picture
# -----------
# The mean and the standard deviation along time: the window estimates (dots), the
# fitted curve read back as Gaussians (solid) and the truth (grey).  The fitted σ
# stays positive by construction.


def draw(found: dict):
    import matplotlib.pyplot as plt

    t, (mu_data, sigma_data), s = found["curves"]
    mu_true, sigma_true = true_parameters(s)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, layout="constrained")
    for ax, data, fitted, true, name in [
        (axes[0], mu_data, found["mu"], mu_true, "mean μ"),
        (axes[1], sigma_data, found["sigma"], sigma_true, "standard deviation σ"),
    ]:
        ax.plot(s, true, color="0.75", lw=4, label="truth")
        ax.plot(t, data, "o", ms=3.5, color="black", label="window estimates")
        ax.plot(s, fitted, color="C0", lw=1.8, label="fit on H²")
        ax.set_ylabel(name)
    axes[1].set_ylim(bottom=0.0)
    axes[1].set_xlabel("t")
    axes[1].set_xlim(s[0], s[-1])
    axes[0].set_title("N(μ, σ²) over time, fitted as a curve in the hyperbolic plane")
    axes[0].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="A drifting Gaussian as a curve in H²")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
