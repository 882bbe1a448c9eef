"""Command line: ``casteljau demo``, ``casteljau paper`` and ``casteljau fit``.

The fit command is in :mod:`.fit_command`; it reads INPUT into tracks with
:mod:`.tables`, writes OUTPUT with :mod:`.output`, and checks options, paths and
signals with :mod:`.checks`.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import numpy as np

from .fit_command import add_fit_parser


def _demo(args: argparse.Namespace) -> int:
    from .. import Sphere, acceleration, fit, interpolate
    from ..experiments import DATA_TABLE1, curve_table1

    print("casteljau demo: the paper's S² example (Table 1), four points on the unit sphere")
    print("data:", np.array2string(DATA_TABLE1, separator=", ").replace("\n", ""))
    init = curve_table1()
    rows = [("initial curve A, N=100", 10.6122, acceleration(init, 100), "")]
    for lam, paper, label in [
        (np.inf, 4.1339, "λ=∞ (interpolation) A"),
        (10.0, 1.6592, "λ=10 A part"),
    ]:
        start = time.perf_counter()
        if np.isinf(lam):
            result = interpolate(Sphere(2), DATA_TABLE1, samples=100, init=init, solver=args.solver)
        else:
            result = fit(
                Sphere(2), DATA_TABLE1, lam=lam, samples=100, init=init, solver=args.solver
            )
        took = time.perf_counter() - start
        status = "converged" if result.converged else f"NOT converged: {result.reason}"
        info = f"{result.iterations} iterations, {took:.2f} s, {status}"
        rows.append((label, paper, result.acceleration, info))
        if not np.isinf(lam):
            rows.append(("λ=10 F", 2.6497, result.cost, ""))
    print(f"\n{'quantity':26s} {'paper':>8s} {'casteljau':>12s}  solver ({args.solver})")
    for name, paper, ours, info in rows:
        print(f"{name:26s} {paper:8.4f} {ours:12.6f}  {info}")
    print("\nAll of the paper's experiments: casteljau paper")
    return 0


def _paper(args: argparse.Namespace) -> int:
    from ..experiments import reproduce

    rows = reproduce(solver=args.solver)
    if getattr(args, "figures", None):
        from ..figures import write_figures

        written = write_figures(args.figures, rows=rows, solver=args.solver)
        print(f"\nwrote {', '.join(path.name for path in written)} to {args.figures}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``casteljau`` command."""
    parser = argparse.ArgumentParser(
        prog="casteljau",
        description="Fit smooth composite Bézier curves to data on Riemannian manifolds.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"casteljau {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, func, text in [
        ("demo", _demo, "fit the paper's S² example and compare with the paper"),
        ("paper", _paper, "reproduce every experiment of the paper as a table"),
    ]:
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("--solver", default="lbfgs", choices=["lbfgs", "cg", "gradient_descent"])
        if name == "paper":
            p.add_argument(
                "--figures",
                metavar="DIR",
                help="also write the paper's Figs 7–11 as PNGs and report.md into DIR",
            )
        p.set_defaults(func=func)
    add_fit_parser(sub)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        print(f"casteljau: error: {err}", file=sys.stderr)
        return 2
