"""Gradient accuracy against the number of acceleration samples N, on several manifolds.

For each manifold, a random 5-point problem (degree 3, λ = 5) at N = 1601, 10001 and
30001: the relative error of ⟨grad F, ξ⟩ along a random unit tangent ξ against the
central difference at step 2.5e-5, and how well the central differences at 1e-4 and
2.5e-5 agree with each other (their own noise level).  An error far above the
differences' disagreement is a wrong gradient; one at that level is the differences'
noise.  Run: ``python benchmarks/gradient_samples.py [names]``.
"""

from __future__ import annotations

import sys

import numpy as np

from casteljau import SPD, Euclidean, FittingProblem, Grassmann, Hyperbolic, Rotations, Sphere

MANIFOLDS = {
    "S2": Sphere(2),
    "S5": Sphere(5),
    "SPD3": SPD(3),
    "Gr52": Grassmann(5, 2),
    "H2": Hyperbolic(2),
    "SO3": Rotations(3),
    "R3": Euclidean(3),
}


def check(problem: FittingProblem, rng: np.random.Generator) -> tuple[float, float]:
    M = problem.manifold
    x = problem.initial_point()
    x = M.exp(x, 0.1 * M.random_tangent(x, rng))
    xi = M.random_tangent(x, rng)
    xi /= M.norm(x, xi)
    grad = problem.gradient(x)
    analytic = float(M.inner(x, grad, xi))
    coarse, fine = (
        (problem.cost(M.exp(x, eps * xi)) - problem.cost(M.exp(x, -eps * xi))) / (2 * eps)
        for eps in (1e-4, 2.5e-5)
    )
    scale = max(abs(fine), 1e-3 * float(M.norm(x, grad)))
    return abs(analytic - fine) / scale, abs(coarse - fine) / abs(fine)


def main(names: list[str]) -> None:
    print(f"{'manifold':<9}{'N':>7}{'error':>10}{'differences agree':>20}")
    for name in names or MANIFOLDS:
        M = MANIFOLDS[name]
        for samples in (1601, 10001, 30001):
            rng = np.random.default_rng(3)
            base = M.random_point(rng)
            v = M.random_tangent(base, rng)
            v *= 0.3 / M.norm(base, v)
            t = np.arange(5.0)
            path = M.exp(np.broadcast_to(base, (5, *M.point_shape)), M.expand(t) * v)
            data = M.exp(path, 0.2 * np.stack([M.random_tangent(p, rng) for p in path]))
            problem = FittingProblem(M, data, t, lam=5.0, degree=3, samples=samples)
            error, agreement = check(problem, rng)
            print(f"{name:<9}{samples:>7}{error:>10.1e}{agreement:>20.1e}")


if __name__ == "__main__":
    main(sys.argv[1:])
