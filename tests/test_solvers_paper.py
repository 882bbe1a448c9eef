"""L-BFGS and CG against the paper's gradient descent on the paper's problems."""

import numpy as np
import pytest

from casteljau import Euclidean, Rotations, Sphere, fit
from casteljau.experiments import (
    DATA_25,
    DATA_TABLE1,
    curve_26,
    curve_table1,
    data_so3,
)

S2 = Sphere(2)
CASES = {
    "R3-lam50": (Euclidean(3), DATA_25, 50.0, 1601, curve_26(Euclidean(3))),
    "S2-interp": (S2, DATA_TABLE1, np.inf, 100, curve_table1()),
    "S2-lam10": (S2, DATA_TABLE1, 10.0, 100, curve_table1()),
    "S2-lam1": (S2, DATA_TABLE1, 1.0, 100, curve_table1()),
    "S2-lam0.1": (S2, DATA_TABLE1, 0.1, 100, curve_table1()),
    "Fig10": (S2, DATA_25, 10.0, 1601, curve_26(S2)),
    "SO3": (Rotations(3), data_so3(), 10.0, 401, None),
}


def run(name, solver, **options):
    manifold, data, lam, samples, init = CASES[name]
    options.setdefault("init", init)
    return fit(manifold, data, lam=lam, samples=samples, solver=solver, **options)


def first_within(result, best, rtol=1e-8):
    """First iteration whose cost is within ``rtol`` (relative) of ``best``, or None."""
    costs = np.asarray(result.history["cost"])
    hits = np.flatnonzero(costs <= best * (1 + rtol))
    return int(hits[0]) if hits.size else None


PARAMS = [
    pytest.param(
        name,
        marks=pytest.mark.xfail(
            strict=True,
            reason="gradient descent needs only ~14 iterations here: 10x would mean one "
            "L-BFGS step",
        ),
    )
    if name == "S2-interp"
    else name
    for name in CASES
]


@pytest.mark.parametrize("name", PARAMS)
def test_lbfgs_needs_ten_times_fewer_iterations_than_gradient_descent(name):
    lbfgs, cg = run(name, "lbfgs"), run(name, "cg")
    assert lbfgs.converged and cg.converged
    best = min(lbfgs.cost, cg.cost)
    k_lbfgs = first_within(lbfgs, best)
    assert k_lbfgs is not None
    # gradient descent, run for 10x as many iterations, must not get there sooner
    gd = run(name, "gradient_descent", max_iterations=10 * k_lbfgs, cost_change_tolerance=0.0)
    k_gd = first_within(gd, best)
    assert k_gd is None or k_gd >= 10 * k_lbfgs, (k_lbfgs, k_gd)


@pytest.mark.parametrize("solver", ["lbfgs", "cg"])
@pytest.mark.parametrize("name", ["S2-lam1", "Fig10", "SO3"])
def test_accepted_iterates_never_increase_the_cost(name, solver):
    result = run(name, solver)
    costs = np.asarray(result.history["cost"])
    floor = np.asarray(result.history["floor"][1:])
    assert len(costs) > 3
    rise = np.diff(costs)
    # line-searched steps never raise the cost; steps below its rounding floor (found by
    # the slope alone) raise it by no more than the problem's own estimate of that noise
    assert np.all(rise[~floor] <= 0)
    noise = np.array([result.problem.cost_noise(c) for c in costs[:-1]])
    assert np.all(rise[floor] <= noise[floor])
    assert np.max(rise[floor], initial=0.0) < 1e-11 * costs[-1]


@pytest.mark.parametrize("solver", ["lbfgs", "cg", "gradient_descent"])
def test_warm_start_from_the_optimum_stops_at_once_with_a_reason(solver):
    first = run("S2-lam10", "lbfgs")
    again = run("S2-lam10", solver, init=first)
    # At the cost's rounding floor a line search may still accept a few steps whose
    # "decrease" is rounding noise; it must stop there, converged, without moving away.
    assert again.iterations <= 5
    assert again.converged
    assert again.reason
    assert again.cost <= first.cost * (1 + 1e-12)


def test_warm_start_continues_a_stopped_run():
    partial = run("S2-lam1", "lbfgs", max_iterations=5)
    assert not partial.converged and "maximum number of iterations" in partial.reason
    rest = run("S2-lam1", "lbfgs", init=partial)
    full = run("S2-lam1", "lbfgs")
    assert rest.cost == pytest.approx(full.cost, rel=1e-9)
    assert rest.history["cost"][0] == pytest.approx(partial.cost, rel=1e-12)
