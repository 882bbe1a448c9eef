"""The per-segment discretisation of the acceleration: exact on ℝⁿ at any spacing, second
order on a curved manifold, every segment penalised; the paper's grid kept for reproduction."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, make_smoothing_spline

import casteljau
from casteljau import BezierCurve, Euclidean, Sphere
from casteljau.discretisation import AccelerationRule
from casteljau.objective import FittingProblem, acceleration


def gapped_times(rng, n, ratio, span=10.0):
    """``n`` increasing times whose longest step is ``ratio`` × the shortest."""
    if ratio == 1:
        steps = np.ones(n - 1)
    else:
        steps = np.exp(rng.uniform(0.0, np.log(ratio), n - 1))
        steps[0], steps[1] = 1.0, ratio
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return span * t / t[-1]


def bezier_second_derivative_energy(control, knots):
    r""":math:`\tfrac14\int\|B''\|^2` of a composite cubic in closed form (per segment, the
    quadratic :math:`B''` integrated exactly by Simpson's rule)."""
    total = 0.0
    for c, h in zip(control, np.diff(knots), strict=True):
        d2 = 6.0 * (c[:-2] - 2.0 * c[1:-1] + c[2:]) / h**2  # B'' at u = 0 and u = 1
        mid = 0.5 * (d2[0] + d2[1])
        total += h / 6.0 * (d2[0] @ d2[0] + 4.0 * mid @ mid + d2[1] @ d2[1])
    return 0.25 * total


@pytest.mark.parametrize("ratio", [1, 1e2, 1e5])
def test_acceleration_of_a_cubic_is_its_energy_exactly(ratio):
    rng = np.random.default_rng(7)
    knots = gapped_times(rng, 12, ratio)
    control = rng.standard_normal((11, 4, 3))
    control[1:, 0] = control[:-1, -1]  # joined (not C¹: the rule does not need it)
    curve = BezierCurve(Euclidean(3), control, knots)
    exact = bezier_second_derivative_energy(control, knots)
    assert acceleration(curve) == pytest.approx(exact, rel=1e-9)


def test_every_segment_has_its_own_stencils_inside_it():
    knots = np.array([0.0, 1e-6, 1.0, 1.0 + 1e-9, 3.0])
    rule = AccelerationRule.per_segment(knots, degree=3)
    centre = rule.times[rule.centre]
    segment = np.searchsorted(knots, centre) - 1
    assert np.array_equal(np.bincount(segment, minlength=4), [2, 2, 2, 2])
    for part in (rule.left, rule.right):
        inside = np.searchsorted(knots, rule.times[part]) - 1
        assert np.array_equal(inside, segment)  # the stencil does not cross a knot
    # the paper's grid, by contrast, has no sample inside the short segments
    grid = AccelerationRule.uniform(knots, 1601).times
    assert not np.any((grid > knots[0]) & (grid < knots[1]))


@pytest.mark.parametrize("ratio", [1, 10, 1e3, 1e5])
def test_interpolation_is_the_natural_cubic_spline_at_any_spacing(ratio):
    rng = np.random.default_rng(int(np.log10(ratio)) + 1)
    t = gapped_times(rng, 40, ratio)
    y = np.sin(t) + 0.3 * rng.standard_normal(len(t))
    result = casteljau.interpolate(Euclidean(1), y[:, None], t=t)
    grid = np.linspace(t[0], t[-1], 2001)
    spline = CubicSpline(t, y, bc_type="natural")
    assert result.converged, result.reason
    assert result.iterations <= 3
    assert np.max(np.abs(result.curve(grid)[:, 0] - spline(grid))) < 1e-6 * np.ptp(y)


@pytest.mark.parametrize("ratio", [1, 10, 1e3])
@pytest.mark.parametrize("lam", [1e-3, 0.5, 1e3])
def test_fixed_lam_fit_is_the_exact_smoothing_spline(ratio, lam):
    rng = np.random.default_rng(11)
    t = gapped_times(rng, 40, ratio)
    y = np.cos(t) + 0.2 * rng.standard_normal(len(t))
    result = casteljau.fit(Euclidean(1), y[:, None], t=t, lam=lam)
    grid = np.linspace(t[0], t[-1], 2001)
    spline = make_smoothing_spline(t, y, lam=1.0 / (2.0 * lam))
    assert result.converged, result.reason
    assert result.reason.startswith("Newton decrement")
    assert np.max(np.abs(result.curve(grid)[:, 0] - spline(grid))) < 1e-6 * np.ptp(y)


def test_knots_are_the_distinct_times_and_short_segments_stay_solvable():
    rng = np.random.default_rng(5)
    t = np.sort(np.concatenate([rng.uniform(0, 10, 30), [4.0, 4.0 + 1e-5]]))
    y = np.sin(t)[:, None] + 0.1 * rng.standard_normal((len(t), 1))
    problem = FittingProblem(Euclidean(1), y, t, lam=2.0)
    assert np.array_equal(problem.layout.knots, t - t[0])  # every distinct time, no other
    result = casteljau.fit(Euclidean(1), y, t=t, lam=2.0)
    assert result.converged and result.iterations <= 6


def continuous_energy_on_sphere(curve, pieces=400):
    r""":math:`\tfrac14\int\|\nabla_t\dot B\|^2` by many panels (the limit of the rule)."""
    return acceleration(curve, panels=pieces)


def test_second_order_on_the_sphere():
    S2 = Sphere(2)
    rng = np.random.default_rng(3)
    t = np.arange(6.0) * 0.3
    data = S2.exp(
        np.broadcast_to([0.0, 0.0, 1.0], (6, 3)),
        np.column_stack([t, 0.4 * np.sin(3 * t), np.zeros(6)]),
    )
    data = S2.exp(data, 0.02 * S2.to_tangent(data, rng.standard_normal(data.shape)))
    curve = casteljau.fit(S2, data, t=t, lam=50.0).curve
    limit = continuous_energy_on_sphere(curve)
    errors = np.array([abs(acceleration(curve, panels=p) - limit) for p in (1, 2, 4, 8)])
    order = np.log2(errors[:-1] / errors[1:])
    assert np.all((order > 1.7) & (order < 2.3)), order
    assert errors[0] < 2e-3 * limit  # the docstring's 9.0e-4 at one panel


def test_samples_keeps_the_papers_grid():
    from casteljau.experiments import DATA_TABLE1, curve_table1

    problem = FittingProblem(Sphere(2), DATA_TABLE1, lam=10.0, samples=100)
    x = problem.from_curve(curve_table1())
    assert problem.parts(x)[0] == pytest.approx(10.6122, abs=5e-5)  # Table 1's initial A
    assert problem.rule.samples == 100 and problem.panels is None
    with pytest.raises(ValueError, match=r"samples.*panels"):
        FittingProblem(Sphere(2), DATA_TABLE1, lam=10.0, samples=100, panels=2)
    with pytest.raises(ValueError, match="panels"):
        FittingProblem(Sphere(2), DATA_TABLE1, lam=10.0, panels=0)


def test_times_closer_than_rs_tolerance_are_always_one_tie():
    from casteljau.knots import tie_tolerance

    base = np.linspace(0.0, 10.0, 21)
    tol = tie_tolerance(base)
    for offset in np.linspace(0.0, 1.0, 7):  # wherever R's bin edges fall
        t = np.sort(np.concatenate([base, [5.05 + offset * tol, 5.05 + (offset + 0.5) * tol]]))
        y = np.sin(t)[:, None]
        problem = FittingProblem(Euclidean(1), y, t, lam=1.0)
        assert len(problem.t) == 22 and problem.input_index.max() == 21
