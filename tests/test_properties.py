"""Property battery of the fitting objective and of ``fit``, on every manifold, degrees 2-5.

The generators and checks live in ``properties_battery.py`` (shared with
``benchmarks/battery.py``); see there for what each property means.  Problems are drawn
in every regime (``REGIMES``: ordinary, far data, long steps, unequal segments, all
three) on every manifold and at every degree, and gradients are checked along a random
direction and control point by control point.  By default a few problems per manifold
and degree, at most four points of each checked one by one (under a minute in all); the
tests marked ``sweep`` run many more, every point, all time changes at every degree, and
10001 and 30001 samples (several minutes: ``pytest -m sweep tests/test_properties.py``).
A failing problem's note names its case and number; ``python tests/properties_battery.py
MANIFOLD DEGREE SEED K`` shows it point by point.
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
    REGIMES,
    TANGENCY_TOLERANCE,
    TIME_CHANGE_DISTANCE_TOLERANCE,
    TIME_CHANGES,
    UNEQUAL_RATIO,
    Isometry,
    RoundingProbe,
    Spec,
    Tally,
    TimeChangeProblem,
    build_problem,
    case_rng,
    cost_rounding,
    draw_admissible,
    draw_spec,
    dyadic_times,
    gradient_check,
    gradient_problem,
    isometry_check,
    length_scale,
    measured_rounding,
    off_tangent,
    point_labels,
    pointwise_check,
    random_isometry,
    regime_of,
    run_gradient_case,
    run_isometry_case,
    run_time_change_case,
    time_change_check,
    unequal_times,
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
    if tally.pointwise is not None:
        points = tally.pointwise
        assert points.checks > 0, f"{what} point by point: all noisy: {points.summary()}"
        assert points.failures == 0, f"{what} point by point: {points.summary()}"


# -- the battery, default size ---------------------------------------------------------


@pytest.mark.parametrize(("entry", "degree"), CASES)
def test_gradient(entry, degree):
    """Gradient against two central differences, along a random direction and, at the
    perturbed initial point, at three control points one by one (those by the junctions
    first; one on grids of over 1000 samples, where a cost takes up to 0.2 s); uneven,
    offset and scaled times; the problems in three of the regimes (the four degrees meet
    all five)."""
    tally = run_gradient_case(
        entry, degree, 3, max_points=_default_points, pointwise_at=("initial",)
    )
    _assert_clean(tally, "gradient")


def _default_points(problem) -> int:
    return 1 if (problem.samples or 0) > 1000 else 3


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
    # every point, at both points; on grids of over 1000 samples four (0.2 s a cost on SO(4))
    tally = run_gradient_case(entry, degree, problems=12, seed=1, max_points=_sweep_points)
    _assert_clean(tally, "gradient")


def _sweep_points(problem) -> int | None:
    return 4 if (problem.samples or 0) > 1000 else None


@pytest.mark.sweep
@pytest.mark.parametrize(("entry", "degree", "samples"), LARGE_CASES)
def test_gradient_many_samples(entry, degree, samples):
    # ordinary problems (a hard one has more segments, so fewer samples per segment);
    # one counted check is enough, but a noisy one is no check: then another problem
    tally = Tally()
    for seed in range(2, 5):
        tally.merge(
            run_gradient_case(
                entry,
                degree,
                1,
                seed,
                (samples,),
                optimised_share=0.0,
                hard_first=False,
                max_points=4,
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


@pytest.mark.parametrize("orthogonal", [False, True], ids=["any", "orthogonal"])
@pytest.mark.parametrize("entry", ENTRY_PARAMS)
def test_isometries_are_isometries(entry, orthogonal):
    """The battery's own isometries: points to points, distances and norms kept,
    tangents to tangents, and Φ(exp_x v) = exp_Φx(dΦ v); the orthogonal ones also keep
    the size of the points' coordinates."""
    M = entry.manifold
    rng = case_rng("isometries", entry)
    phi = random_isometry(M, rng, orthogonal)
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
    if orthogonal:
        size = np.linalg.norm(x.reshape(len(x), -1), axis=1)
        np.testing.assert_allclose(np.linalg.norm(px.reshape(len(x), -1), axis=1), size)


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


# -- control point by control point, and noise that hides nothing ---------------------------


def _junction_point(problem) -> int:
    """A free point next to an inner junction if there is one (else the middle one)."""
    labels = point_labels(problem)
    near = [i for i, label in enumerate(labels) if "<p_" in label]
    return near[len(near) // 2] if near else len(labels) // 2


def _one_point_wrong(problem, i: int, factor: float):
    def gradient(y):
        g = problem.gradient(y).copy()
        g[i] = factor * g[i]
        return g

    return gradient


@pytest.mark.parametrize("entry", ENTRY_PARAMS)
def test_pointwise_check_finds_the_wrong_point(entry):
    """One point's gradient 0.5 % wrong (by a junction, where the C¹ map joins two
    segments): the pointwise check fails there and nowhere else, and names it worst."""
    problem, x, _ = _unit_problem(entry, samples=None)
    i = _junction_point(problem)
    assert not pointwise_check(problem, x, case_rng("points", entry)).failures
    check = pointwise_check(
        problem, x, case_rng("points", entry), _one_point_wrong(problem, i, 1.005)
    )
    assert [check.checks[j].point for j in check.failures] == [i]
    assert check.checks[check.worst].point == i
    assert 2e-3 < check.checks[check.worst].error < 1e-2


@pytest.mark.parametrize("name", ["R3", "S2", "SO3", "SPD3", "Gr52"])
def test_noise_excuses_no_larger_error(name):
    """At a step so small that rounding spoils the differences (1e-7 of the length scale)
    every check of the right gradient is unresolved, and none fails; a point's gradient
    2 % wrong, an error beyond ten times that noise, still fails: noise excuses errors of
    its own size only."""
    problem, x, _ = _unit_problem(ENTRIES[name], samples=None)
    eps = 1e-7 * length_scale(problem, x)
    right = pointwise_check(problem, x, case_rng("noise", name), eps=eps)
    assert right.noisy == len(right.checks) and not right.failures
    i = _junction_point(problem)
    wrong = pointwise_check(
        problem, x, case_rng("noise", name), _one_point_wrong(problem, i, 1.02), eps=eps
    )
    assert [wrong.checks[j].point for j in wrong.failures] == [i]
    assert 1e-6 < wrong.checks[wrong.failures[0]].resolution < 2e-3  # unresolved, failed


def _far_spd_problem():
    """A far SPD(3) problem of the battery (data 6 to 8 from the identity): ill-conditioned
    (its cost noisier than a well-conditioned evaluation's), its gradient right."""
    case = gradient_problem(
        ENTRIES["SPD3"],
        4,
        0,
        99,
        (None, 101, 201),
        optimised_share=0.0,
        hard_first=False,
        regimes=("far",),
    )
    return case.problem, case.points[0][1]


def test_a_noisy_gradient_is_no_excuse():
    """Where the problem is ill-conditioned the check measures how much the gradient
    moves under rounding, and an error of that size is noise -- but only as much as the
    cost's own noise explains: a gradient with errors of 1e-3 that jump at every call
    fails, while the library's passes."""
    problem, x = _far_spd_problem()
    assert RoundingProbe(problem, x).ill
    right = gradient_check(problem, x, case_rng("wobble"))
    assert not right.failed and right.error < 1e-6
    noise = case_rng("wobble-noise")

    def noisy(y):
        g = problem.gradient(y)
        return g * (1.0 + 1e-3 * noise.standard_normal(g.shape[:1]))[:, None, None]

    check = gradient_check(problem, x, case_rng("wobble"), gradient=noisy)
    assert check.gradient_noise > 1e-4  # the gradient moves under rounding ...
    assert check.failed and not check.noisy  # ... and is no less wrong for it
    points = pointwise_check(problem, x, case_rng("wobble"), gradient=noisy)
    assert len(points.failures) >= len(points.checks) // 2


@pytest.mark.parametrize("entry", ENTRY_PARAMS)
def test_regimes_reach_far_long_and_unequal(entry):
    """The generators deliver their regimes: on Hⁿ and SPD the far data from 6 to 8 from
    the origin, on compact manifolds far steps 0.85 to 0.97 of the injectivity radius, long
    steps from the upper 40 % of ``long_step``, unequal segments in ratios 2.5 to 4."""
    M = entry.manifold
    rng = case_rng("regimes", entry)
    far = draw_spec(entry, rng, 3, regime="far")
    long = draw_spec(entry, rng, 3, regime="long")
    extreme = draw_spec(entry, rng, 5, regime="extreme")
    if entry.far_steps is not None:
        assert far.steps == entry.far_steps and 0.85 * entry.injectivity <= far.steps[0]
    if entry.far_distance is not None:
        assert entry.far_distance[0] <= far.start <= entry.far_distance[1]
        data = build_problem(entry, far, rng).data
        if entry.origin is not None:  # (a step keeps the nearest of 30 tries if none is in)
            d = M.dist(entry.origin, data)
            assert 6.0 - 1e-9 <= d[0] <= 8.0 + 1e-9 and np.all(d <= 8.0 + far.steps[1])
    assert long.steps == (0.6 * entry.long_step, entry.long_step)
    assert extreme.unequal and extreme.segments is None and extreme.degree == 5
    steps = np.diff(unequal_times(rng, 8))
    ratio = steps[1:] / steps[:-1]
    assert np.all(np.maximum(ratio, 1 / ratio) > 0.9 * UNEQUAL_RATIO[0])
    assert np.all(np.maximum(ratio, 1 / ratio) < 1.1 * UNEQUAL_RATIO[1])
    assert np.all((ratio[1:] > 1) != (ratio[:-1] > 1))  # alternately longer and shorter


def test_every_case_meets_every_regime():
    """Three problems per case (the default run): the four degrees of a manifold meet all
    five regimes; one per case meets four."""
    met = {regime_of(REGIMES, degree, k) for degree in DEGREES for k in range(3)}
    assert met == set(REGIMES)
    assert len({regime_of(REGIMES, degree, 0) for degree in DEGREES}) == 4


def test_gradient_problems_do_not_depend_on_the_run():
    """Problem k of a case is the same problem in a run of 2 or of 12: a failure's repro
    is its case and number."""
    entry = ENTRIES["H2"]
    a = gradient_problem(entry, 3, 1)
    b = gradient_problem(entry, 3, 1)
    np.testing.assert_array_equal(a.problem.data, b.problem.data)
    np.testing.assert_array_equal(a.points[0][1], b.points[0][1])
    assert str(a.spec) == str(b.spec)


def test_the_gradient_rounding_is_measured_under_isometries():
    """At a neighbour's optimum on unequal segments (SPD(3), degree 5) one point's analytic
    derivative carries rounding beyond the tolerance -- up to 2e-5 of its scale, where the
    gradient is small and its terms cancel -- that neither the cost's noise nor the
    differences show (they may agree by chance).  The probe measures it as the spread of
    the same derivative in the problem moved by exact orthogonal isometries; checks of the
    library's gradient are excused by it and fail none, and at the well-conditioned start
    the spread is rounding."""
    from properties_battery import FRAMES, GRADIENT_NOISE_TOLERANCE, SMALL_SAMPLES

    case = gradient_problem(ENTRIES["SPD3"], 5, 0, 1, SMALL_SAMPLES, FRAMES, 0.3, True, REGIMES)
    (first, start), (second, optimum) = case.points
    assert (first, second) == ("initial", "optimised")
    checks = pointwise_check(case.problem, optimum, case_rng("spread"))
    assert max(c.gradient_noise for c in checks.checks) > GRADIENT_NOISE_TOLERANCE
    assert not checks.failures
    assert any(c.noisy and c.resolution == c.gradient_noise > c.disagreement for c in checks.checks)
    at_start = pointwise_check(case.problem, start, case_rng("spread"))
    assert max(c.gradient_noise for c in at_start.checks) < 1e-9
