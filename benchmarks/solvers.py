"""Solvers on the paper's problems: iterations, evaluations, time, final cost and gradient.

Run: ``make bench`` or ``python benchmarks/solvers.py [--markdown]``.  Gradient descent is
the paper's (Armijo, β = ½, σ = 1e-4, α = 1); L-BFGS and CG use the flat-Hessian
preconditioner of the problem (``precondition=True``, their default).  The last column is
the first iteration whose cost is within 1e-8 (relative) of the best cost found.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from casteljau import Euclidean, Rotations, Sphere, fit
from casteljau.experiments import DATA_25, DATA_TABLE1, curve_26, curve_table1, data_so3

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")

S2 = Sphere(2)
PROBLEMS = [
    ("R³ λ=50, N=1601", Euclidean(3), DATA_25, 50.0, 1601, curve_26(Euclidean(3))),
    ("S² Table 1 λ=∞, N=100", S2, DATA_TABLE1, np.inf, 100, curve_table1()),
    ("S² Table 1 λ=10, N=100", S2, DATA_TABLE1, 10.0, 100, curve_table1()),
    ("S² Table 1 λ=1, N=100", S2, DATA_TABLE1, 1.0, 100, curve_table1()),
    ("S² Table 1 λ=0.1, N=100", S2, DATA_TABLE1, 0.1, 100, curve_table1()),
    ("S² Fig. 10 λ=10, N=1601", S2, DATA_25, 10.0, 1601, curve_26(S2)),
    ("SO(3) λ=10, N=401", Rotations(3), data_so3(), 10.0, 401, None),
]
SOLVERS = [
    ("gradient_descent", {}),
    ("lbfgs", {}),
    ("cg", {}),
    ("lbfgs", {"precondition": False}),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    args = parser.parse_args()
    header = [
        "problem",
        "solver",
        "iter.",
        "costs",
        "grads",
        "time s",
        "final F",
        "|grad|",
        "1e-8 at",
    ]
    rows = []
    for name, manifold, data, lam, samples, init in PROBLEMS:
        results = []
        for solver, options in SOLVERS:
            start = time.perf_counter()
            result = fit(
                manifold, data, lam=lam, samples=samples, init=init, solver=solver, **options
            )
            results.append((solver, options, result, time.perf_counter() - start))
        best = min(r.cost for _, _, r, _ in results)
        for solver, options, result, took in results:
            costs = np.asarray(result.history["cost"])
            hits = np.flatnonzero(costs <= best * (1 + 1e-8))
            label = solver + ("" if options.get("precondition", True) else " (no precond.)")
            rows.append(
                [
                    name,
                    label,
                    str(result.iterations),
                    str(result.solver.cost_evaluations),
                    str(result.solver.gradient_evaluations),
                    f"{took:.3f}",
                    f"{result.cost:.10f}",
                    f"{result.gradient_norm:.1e}",
                    str(hits[0]) if hits.size else "-",
                ]
            )
    if args.markdown:
        print("| " + " | ".join(header) + " |")
        print("|" + "---|" * len(header))
        for row in rows:
            print("| " + " | ".join(row) + " |")
        return
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    for row in [header, *rows]:
        print(
            "  ".join(
                cell.ljust(w) if i < 2 else cell.rjust(w)
                for i, (cell, w) in enumerate(zip(row, widths, strict=True))
            )
        )


if __name__ == "__main__":
    main()
