"""Gradients on Hⁿ far from the origin, control point by control point.

Three families of random fitting problems on H² and H⁵ (``samples=201``, every free point
moved off the start by a random tangent of length 0.1):

* ``walk``: a random point, then 3 geodesic steps of length 0.5, times 0 and then
  cumulative uniform(0.5, 2) steps, degrees 2, 3, 5, λ ∈ {4, ∞};
* ``junction``: the same with steps uniform(0.5, 2.5) and the last segment 2.5 times
  longer than the one before (the C¹ map extrapolates to 3.5), degree 5;
* ``chain``: degree 2 with data steps uniform(1.5, 2.5): the C¹ chain of degree 2
  extrapolates at every junction, so control points go far out;
* ``far``: 4 points 7 from the origin and 1.5 to 3 apart, degrees 3 and 5.

Every free point in turn gets a random unit tangent ξ (zero elsewhere), and
:math:`\\langle\\operatorname{grad}F, \\xi\\rangle` is compared with central differences of
the cost at steps 1e-3 and 1e-4.  Where the two differences agree to 1e-6 (relative to
the larger of the difference and 1e-3 times the gradient's norm) the check counts; it
*fails* when the gradient is off by more than 1e-5 there.  Problems whose cost breaks
down in floating point (a ValueError) are counted apart.

Run ``python benchmarks/hyperbolic_gradients.py [--problems N]``; it runs against whatever
``casteljau`` is importable, so ``PYTHONPATH=<old checkout>/src`` gives the "before".
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from casteljau import FittingProblem, Hyperbolic

AGREE, FAIL = 1e-6, 1e-5
STEPS = (1e-3, 1e-4)


def walk(M, rng, count, lo, hi):
    points = [M.random_point(rng)]
    for _ in range(count):
        v = M.random_tangent(points[-1], rng)
        points.append(M.exp(points[-1], rng.uniform(lo, hi) * v / M.norm(points[-1], v)))
    return np.array(points)


def problem(family, M, degree, lam, rng):
    if family == "walk":
        data = walk(M, rng, 3, 0.5, 0.5)
        h = rng.uniform(0.5, 2.0, 3)
    elif family == "junction":
        data = walk(M, rng, 3, 0.5, 2.5)
        h = rng.uniform(0.5, 2.0, 3)
        h[2] = 2.5 * h[1]
    elif family == "chain":
        data = walk(M, rng, int(rng.integers(2, 5)), 1.5, 2.5)
        h = rng.uniform(0.5, 2.0, len(data) - 1)
    else:  # far: a walk of long steps about 7 from the origin
        origin = M._lift(np.zeros(M.n))
        out = M.random_tangent(origin, rng)
        start = M.exp(origin, 7.0 * out / M.norm(origin, out))
        points = [start]
        for _ in range(3):
            v = M.random_tangent(points[-1], rng)
            points.append(M.exp(points[-1], rng.uniform(1.5, 3.0) * v / M.norm(points[-1], v)))
        data = np.array(points)
        h = rng.uniform(0.5, 2.0, 3)
    t = np.concatenate([[0.0], np.cumsum(h)])
    P = FittingProblem(M, data, t, lam=lam, degree=degree, samples=201)
    x = P.initial_point()
    step = M.random_tangent(x, rng)
    return P, M.exp(x, 0.1 * step / M.norm(x, step)[:, None])


def check(P, x, rng):
    """``(checked, failed, worst relative error)`` over the free points of one problem."""
    M = P.manifold
    g = P.gradient(x)
    scale = 1e-3 * np.sqrt(max(float(np.sum(M.inner(x, g, g))), 0.0))
    checked = failed = 0
    worst = 0.0
    for i in range(x.shape[0]):
        xi = np.zeros_like(x)
        xi[i] = M.random_tangent(x[i], rng)
        xi[i] /= M.norm(x[i], xi[i])
        analytic = float(np.sum(M.inner(x, g, xi)))
        diffs = [(P.cost(M.exp(x, h * xi)) - P.cost(M.exp(x, -h * xi))) / (2 * h) for h in STEPS]
        ref = max(abs(diffs[1]), scale, 1e-300)
        if abs(diffs[0] - diffs[1]) / ref > AGREE:
            continue
        checked += 1
        err = abs(analytic - diffs[1]) / ref
        worst = max(worst, err)
        failed += err > FAIL
    return checked, failed, worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", type=int, default=40, help="problems per row")
    parser.add_argument("--seed", type=int, default=4242)
    args = parser.parse_args()
    rows = [("walk", d, lam) for d in (2, 3, 5) for lam in (4.0, np.inf)]
    rows += [("junction", 5, 4.0), ("junction", 5, np.inf), ("chain", 2, 4.0), ("chain", 2, np.inf)]
    rows += [("far", d, lam) for d in (3, 5) for lam in (4.0, np.inf)]
    print(
        "| family | degree | λ | problems | broke down | largest x₀ | problems failing | checks "
        "| failed | worst |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for family, degree, lam in rows:
        rng = np.random.default_rng([args.seed, degree, int(np.isinf(lam)), len(family)])
        broke = bad = checks = fails = 0
        worst = far = 0.0
        for k in range(args.problems):
            M = Hyperbolic(2 if k % 2 == 0 else 5)
            try:
                with warnings.catch_warnings(), np.errstate(all="ignore"):
                    warnings.simplefilter("ignore")
                    P, x = problem(family, M, degree, lam, rng)
                    c, f, w = check(P, x, rng)
                    far = max(far, float(np.max(P.control_points(x)[..., 0])))
            except ValueError:
                broke += 1
                continue
            checks, fails, worst = checks + c, fails + f, max(worst, w)
            bad += f > 0
        lam_text = "∞" if np.isinf(lam) else f"{lam:g}"
        print(
            f"| {family} | {degree} | {lam_text} | {args.problems} | {broke} | {far:.3g} | {bad} "
            f"| {checks} "
            f"| {fails} | {worst:.1e} |"
        )


if __name__ == "__main__":
    main()
