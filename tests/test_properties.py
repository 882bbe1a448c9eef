"""Property battery of the fitting objective and of ``fit``, on every manifold, degrees 2-5.

The generators and checks live in ``properties_battery.py`` (shared with
``benchmarks/battery.py``); see there for what each property means.  By default a few
problems per manifold and degree (well under a minute in all); the tests marked
``sweep`` run many more, all time changes at every degree, and 10001 and 30001 samples
(several minutes: ``pytest -m sweep tests/test_properties.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from properties_battery import (
    DEGREES,
    ENTRIES,
    EPS,
    ISOMETRY_GRADIENT_TOLERANCE,
    LARGE_SAMPLES,
    MANIFOLDS,
    TANGENCY_TOLERANCE,
    TIME_CHANGE_DISTANCE_TOLERANCE,
    TIME_CHANGES,
    Isometry,
    Spec,
    Tally,
    TimeChangeProblem,
    build_problem,
    case_rng,
    cost_rounding,
    draw_admissible,
    dyadic_times,
    gradient_check,
    isometry_check,
    measured_rounding,
    off_tangent,
    random_isometry,
    run_gradient_case,
    run_isometry_case,
    run_time_change_case,
    time_change_check,
    unit_tangent,
)

from casteljau import FittingProblem


def _case(entry, degree, *more):
    tags = [f"a{m[0]:.3g}-b{m[1]:g}" if isinstance(m, tuple) else f"N{m}" for m in more]
    return pytest.param(entry, degree, *more, id="-".join([entry.name, f"K{degree}", *tags]))


CASES = [_case(e, k) for e in MANIFOLDS for k in DEGREES]
ENTRY_PARAMS = [pytest.param(e, id=e.name) for e in MANIFOLDS]
# Default run: two fit pairs per manifold; every time change meets five or six
# manifolds, and every degree is there.
TIME_CASES = [
    _case(e, DEGREES[(i + j) % 4], TIME_CHANGES[(i + 2 * j) % 4])
    for i, e in enumerate(MANIFOLDS)
    for j in range(2)
]
ALL_TIME_CASES = [_case(e, k, c) for e in MANIFOLDS for k in DEGREES for c in TIME_CHANGES]
# Many samples: 10001 at every degree, 30001 at one degree per manifold (each degree on
# two or three manifolds): one cost at 30001 samples takes seconds on SO(4).
LARGE_CASES = [_case(e, k, LARGE_SAMPLES[0]) for e in MANIFOLDS for k in DEGREES] + [
    _case(e, DEGREES[i % 4], LARGE_SAMPLES[1]) for i, e in enumerate(MANIFOLDS)
]


def _assert_clean(tally, what: str) -> None:
    assert tally.checks > 0, f"{what}: no check counted (all noisy): {tally.summary()}"
    assert tally.failures == 0, f"{what}: {tally.summary()}"


# -- the battery, default size ---------------------------------------------------------


@pytest.mark.parametrize(("entry", "degree"), CASES)
def test_gradient(entry, degree):
    """Gradient against two central differences; uneven, offset and scaled times."""
    _assert_clean(run_gradient_case(entry, degree, problems=3), "gradient")


@pytest.mark.parametrize(("entry", "degree"), CASES)
def test_isometry(entry, degree):
    """Cost invariant and gradient equivariant under an isometry of the manifold."""
    _assert_clean(run_isometry_case(entry, degree, problems=2), "isometry")


@pytest.mark.parametrize(("entry", "degree", "change"), TIME_CASES)
def test_time_change(entry, degree, change):
    """t -> a t + b with λ/a³: one fitted curve, costs scaled by a³, both converged."""
    _assert_clean(run_time_change_case(entry, degree, [change]), "time change")


# -- the sweep ------------------------------------------------------------------------------


@pytest.mark.sweep
@pytest.mark.parametrize(("entry", "degree"), CASES)
def test_gradient_sweep(entry, degree):
    _assert_clean(run_gradient_case(entry, degree, problems=12, seed=1), "gradient")


@pytest.mark.sweep
@pytest.mark.parametrize(("entry", "degree", "samples"), LARGE_CASES)
def test_gradient_many_samples(entry, degree, samples):
    # ordinary problems (a hard one has more segments, so fewer samples per segment);
    # one counted check is enough, but a noisy one is no check: then another problem
    tally = Tally()
    for seed in range(2, 5):
        tally.merge(
            run_gradient_case(
                entry, degree, 1, seed, (samples,), optimised_share=0.0, hard_first=False
            )
        )
        if tally.checks or tally.failures:
            break
    _assert_clean(tally, f"gradient at {samples} samples")


@pytest.mark.sweep
@pytest.mark.parametrize(("entry", "degree"), CASES)
def test_isometry_sweep(entry, degree):
    _assert_clean(run_isometry_case(entry, degree, problems=8, seed=1), "isometry")


@pytest.mark.sweep
@pytest.mark.parametrize(("entry", "degree", "samples"), LARGE_CASES)
def test_isometry_many_samples(entry, degree, samples):
    tally = run_isometry_case(entry, degree, 1, seed=2, samples=(samples,), hard_first=False)
    _assert_clean(tally, f"isometry at {samples} samples")


@pytest.mark.sweep
@pytest.mark.parametrize(("entry", "degree", "change"), ALL_TIME_CASES)
def test_time_change_sweep(entry, degree, change):
    _assert_clean(run_time_change_case(entry, degree, [change], seed=1), "time change")


# -- the checks themselves can fail -------------------------------------------------------


def _unit_problem(entry, seed: int = 0, degree: int = 3, samples: int | None = 201):
    """A problem at unit times with moderate steps, and a perturbed initial point
    (``samples=None``: the default discretisation)."""
    rng = case_rng("meta", entry, seed)
    spec = Spec(5, degree, 10.0, samples, 1.0, 0.0, True, None, (0.1, 0.4 * entry.max_step))
    problem = build_problem(entry, spec, rng)
    x0 = problem.initial_point()
    return problem, problem.base.exp(x0, 0.05 * unit_tangent(problem.base, x0, rng)), rng


@pytest.mark.parametrize("entry", ENTRY_PARAMS)
def test_gradient_check_catches_a_wrong_gradient(entry):
    """1.001 × the gradient fails the check (relative error 1e-3 ≫ 1e-5)."""
    problem, x, rng = _unit_problem(entry)
    check = gradient_check(problem, x, rng, gradient=lambda y: 1.001 * problem.gradient(y))
    assert not check.noisy
    assert check.failed
    assert 5e-4 < check.error < 2e-3


def test_gradient_check_passes_a_right_gradient():
    """The check does not always fail: on ℝ³ the gradient is exact to rounding, and the
    gradient scaled by 1 + 1e-7 (an error below the tolerance) passes too."""
    problem, x, rng = _unit_problem(ENTRIES["R3"])
    check = gradient_check(problem, x, rng)
    assert not check.failed and not check.noisy and check.error < 1e-7
    slightly = gradient_check(problem, x, rng, gradient=lambda y: (1 + 1e-7) * problem.gradient(y))
    assert not slightly.failed and slightly.error < 10 * 1e-7


@pytest.mark.parametrize("entry", [p for p in ENTRY_PARAMS if p.id != "R3"])
def test_tangency_check_catches_a_normal_component(entry):
    """A gradient with a part off the tangent spaces fails, whatever its projection."""
    problem, x, rng = _unit_problem(entry)
    M = problem.manifold
    grad = problem.gradient(x)
    assert off_tangent(M, x, grad) < TANGENCY_TOLERANCE
    ambient = rng.standard_normal(np.shape(x))
    normal = ambient - M.to_tangent(x, ambient)
    bad = grad + 1e-3 * np.linalg.norm(grad) / np.linalg.norm(normal) * normal
    check = gradient_check(problem, x, rng, gradient=lambda y: bad)
    assert not check.tangent and check.failed


@pytest.mark.parametrize("entry", ENTRY_PARAMS)
def test_isometry_check_catches_a_wrong_differential(entry):
    """Moving the points but not the gradient fails (every differential here is
    a non-trivial linear map)."""
    problem, x, rng = _unit_problem(entry)
    phi = random_isometry(entry.manifold, rng)
    assert not isometry_check(problem, x, phi).failed
    wrong = Isometry(phi.point, lambda v: v, "without its differential")
    assert isometry_check(problem, x, wrong).gradient_error > 1e3 * ISOMETRY_GRADIENT_TOLERANCE


def test_isometry_check_catches_a_non_isometry():
    """A dilation of ℝ³ changes the cost."""
    problem, x, _ = _unit_problem(ENTRIES["R3"])
    check = isometry_check(problem, x, Isometry(lambda p: 1.1 * p, lambda v: 1.1 * v, "dilation"))
    assert check.failed and check.cost_error > 0.1


@pytest.mark.parametrize("samples", [201, None], ids=["grid", "gauss"])
@pytest.mark.parametrize("name", ["R3", "S2", "SO3"])
def test_cost_rounding_accounts_for_the_measured_noise(name, samples):
    """The expected rounding of F (A = Σ ω_j r_j², each residual off by εX, in quadrature)
    is no less than a tenth of the measured noise on these well-conditioned problems (or
    they would count as ill-conditioned), and on the paper's grid it is the former
    2εX/‖r‖ · A/F with ‖r‖² = AΔs³."""
    problem, x, _ = _unit_problem(ENTRIES[name], samples=samples)
    assert problem.samples == samples
    expected = cost_rounding(problem, x)
    assert 0.0 < expected < 1e-11
    assert not measured_rounding(problem, x)[2]
    if samples is not None:
        acc, data_term = problem.parts(x)
        step = np.ptp(problem.knots) / (samples - 1)
        size = 1.0 + np.max(np.abs(problem.control_points(x)))
        former = 2 * EPS * size / np.sqrt(acc * step**3) * acc / (acc + data_term)
        assert expected == pytest.approx(former, rel=1e-9)


def test_time_change_check_catches_a_wrong_lambda():
    """On ℝ³ (an exact, quick fit): t -> 2t with λ/8 is one problem, with λ another."""
    entry = ENTRIES["R3"]
    rng = case_rng("meta-time")
    data = rng.standard_normal((5, 3))
    case = TimeChangeProblem(data, dyadic_times(rng, 5), 10.0, 3, 201)
    right = time_change_check(entry, case, 2.0, 0.0)
    assert not right.failed, str(right)
    wrong = time_change_check(entry, case, 2.0, 0.0, lam_power=0.0)
    assert wrong.failed and wrong.distance > 1e3 * TIME_CHANGE_DISTANCE_TOLERANCE, str(wrong)


@pytest.mark.parametrize("entry", ENTRY_PARAMS)
def test_isometries_are_isometries(entry):
    """The battery's own isometries: points to points, distances and norms kept,
    tangents to tangents, and Φ(exp_x v) = exp_Φx(dΦ v)."""
    M = entry.manifold
    rng = case_rng("isometries", entry)
    phi = random_isometry(M, rng)
    x = M.random_point(rng, 4)
    v = 0.7 * unit_tangent(M, x, rng)
    y = M.exp(x, v)
    w = M.random_tangent(x, rng)
    px, py, pv, pw = phi.point(x), phi.point(y), phi.tangent(v), phi.tangent(w)
    M.check_point(px)
    np.testing.assert_allclose(M.dist(px, py), M.dist(x, y), rtol=1e-9)
    np.testing.assert_allclose(M.norm(px, pw), M.norm(x, w), rtol=1e-9)
    np.testing.assert_allclose(M.inner(px, pv, pw), M.inner(x, v, w), rtol=1e-8, atol=1e-12)
    assert off_tangent(M, px, pw) < 1e-12
    assert np.max(M.dist(M.exp(px, pv), py)) < 1e-9


def test_cases_are_repeatable_and_times_exact():
    """Same key, same problem; dyadic times survive the offset 1e12 exactly."""
    entry = ENTRIES["S2"]

    def draw():
        return draw_admissible(entry, case_rng("again", 7), 3, (201,), ((1.0, 1e12),), Tally())

    (spec_a, problem_a, x_a), (spec_b, problem_b, x_b) = draw(), draw()
    assert str(spec_a) == str(spec_b)
    np.testing.assert_array_equal(problem_a.data, problem_b.data)
    np.testing.assert_array_equal(x_a, x_b)
    tau = dyadic_times(case_rng("times"), 6)
    np.testing.assert_array_equal((tau + 1e12) - 1e12, tau)
    assert isinstance(problem_a, FittingProblem) and spec_a.offset == 1e12
