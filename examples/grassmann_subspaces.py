"""
Grassmannian: reduced bases of a parametric model on Gr(40, 3)
==============================================================

Parametric model order reduction (in the spirit of Amsallem & Farhat's subspace
interpolation): a 1-D Schrödinger-type operator A(μ) = -d²/dx² + V_μ(x) on 40 grid
points, whose potential well moves with the parameter μ ∈ [0, 1].  The reduced basis
at μ spans its three lowest eigenmodes (the dominant modes of A(μ)⁻¹).  Computing it
is the expensive step, so it is done at only 9 scattered parameter values, and the
"snapshots" are perturbed (a noisy operator, as from a coarse or stochastic solver).

What matters is the *subspace*, not the basis: eigenvectors come with arbitrary
signs (and rotations within clusters), and Gr(n, k) ignores them -- entrywise
interpolation of the basis matrices would not.  We fit a C¹ Bézier curve of four
segments on Gr(40, 3) near the snapshot subspaces, evaluate it at unseen parameters,
and compare with the true subspace there (principal angles), against the curve
interpolating the snapshots and the piecewise-geodesic interpolant.

Run: ``python examples/grassmann_subspaces.py [--out grassmann_subspaces.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import FittingProblem, Grassmann

N, K = 40, 3
GRID = np.linspace(0.0, 1.0, N + 2)[1:-1]

# %%
# The model and its reduced bases
# -------------------------------
# The operator on the 40 interior points of a uniform grid of [0, 1], and the
# orthonormal basis of its three lowest eigenmodes, exact or from a perturbed operator.


def operator(mu: float) -> np.ndarray:
    """Finite-difference -d²/dx² (Dirichlet) plus a potential well centred at 0.3 + 0.4μ."""
    h = GRID[1] - GRID[0]
    laplacian = (
        np.diag(np.full(N, 2.0)) - np.diag(np.ones(N - 1), 1) - np.diag(np.ones(N - 1), -1)
    ) / h**2
    potential = 400.0 * (GRID - 0.3 - 0.4 * mu) ** 2 + 50.0 * mu * np.sin(6.0 * GRID)
    return laplacian + np.diag(potential)


def reduced_basis(mu: float, rng: np.random.Generator | None = None, noise: float = 0.0):
    """Orthonormal basis of the K lowest eigenmodes of A(μ) (plus a symmetric perturbation)."""
    a = operator(mu)
    if rng is not None:
        e = rng.standard_normal((N, N))
        a = a + noise * (e + e.T)
        # the eigensolver's arbitrary signs: harmless on the Grassmannian
        return np.linalg.eigh(a)[1][:, :K] * rng.choice([-1.0, 1.0], K)
    return np.linalg.eigh(a)[1][:, :K]


# %%
# Three curves through or near the snapshots
# ------------------------------------------
# The smoothing fit (four segments, λ = 200), the C¹ curve interpolating the
# snapshots, and geodesics between neighbouring snapshots (continuous only), all
# compared with the exact subspaces at 201 parameters by the Grassmann distance: the
# root sum of squares of the principal angles.


def piecewise_geodesic(gr: Grassmann, t: np.ndarray, data: np.ndarray, s: np.ndarray):
    i = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 2)
    return gr.geodesic(data[i], data[i + 1], (s - t[i]) / (t[i + 1] - t[i]))


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(4)
    gr = Grassmann(N, K)
    mu = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 0.95, 7)), [1.0]])
    data = np.stack([reduced_basis(m, rng, noise=1.0) for m in mu])

    options = dict(lam=200.0, segments=4, samples=201)
    problem = FittingProblem(gr, data, mu, **options)
    initial = problem.cost(problem.initial_point(tangent=False))
    result = casteljau.fit(gr, data, mu, **options)
    through = casteljau.interpolate(gr, data, mu, samples=201)

    test = np.linspace(0.0, 1.0, 201)
    truth = np.stack([reduced_basis(m) for m in test])
    errors = {
        "fit": gr.dist(result.curve(test), truth),
        "interpolate": gr.dist(through.curve(test), truth),
        "piecewise geodesic": gr.dist(piecewise_geodesic(gr, mu, data, test), truth),
    }
    snapshot_error = gr.dist(data, np.stack([reduced_basis(m) for m in mu]))
    if verbose:
        print(f"Gr({N}, {K}): reduced bases at {len(mu)} scattered parameters, {options}")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(f"  snapshots are off the true subspaces by up to {snapshot_error.max():.4f} rad")
        print(f"  distance to the true subspace at {len(test)} parameters (rad):  max     RMS")
        for name, err in errors.items():
            print(
                f"    {name:20s}                            {err.max():.4f}   "
                f"{np.sqrt(np.mean(err**2)):.4f}"
            )
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": float(np.sqrt(np.mean(snapshot_error**2))),
        "error_fit": float(np.sqrt(np.mean(errors["fit"] ** 2))),
        "errors": {k: float(np.sqrt(np.mean(v**2))) for k, v in errors.items()},
        "curves": (mu, snapshot_error, test, errors),
        "result": result,
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
    return found


# %%
# The picture
# -----------
# The distance from each curve to the true subspace along the parameter, and the
# snapshots' own error (dots).  Interpolation passes through the snapshots and keeps
# their error; the fit averages it away between them.


def draw(found: dict):
    import matplotlib.pyplot as plt

    mu, snapshot_error, test, errors = found["curves"]
    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    ax.plot(mu, snapshot_error, "o", ms=5, color="black", label="snapshots", zorder=3)
    styles = {
        "fit": ("C0", "-", 2.0, "fit, 4 segments, λ = 200"),
        "interpolate": ("C1", "--", 1.4, "C¹ interpolation"),
        "piecewise geodesic": ("C3", ":", 1.6, "piecewise geodesic"),
    }
    for key, (colour, style, width, label) in styles.items():
        ax.plot(test, errors[key], style, color=colour, lw=width, label=label)
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("parameter μ")
    ax.set_ylabel("distance to the true subspace (rad)")
    ax.set_title("Gr(40, 3): error of the reduced basis along the parameter")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Reduced bases on the Grassmannian")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
