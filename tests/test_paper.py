"""Every reference value of the paper's experiments (design notes, section 3)."""

import numpy as np
import pytest

from casteljau import Euclidean, Sphere, acceleration, fit, interpolate
from casteljau.experiments import (
    DATA_25,
    DATA_FIG8,
    DATA_TABLE1,
    cases,
    curve_26,
    curve_fig8,
    curve_table1,
    data_so3,
    great_circle_distance,
)
from casteljau.manifolds import Rotations


def test_r3_initial_acceleration():
    assert acceleration(curve_26(Euclidean(3)), 1601) == pytest.approx(18.8828, rel=1e-5)


@pytest.mark.parametrize("samples", [1600, 1601])
def test_r3_optimum(samples):
    result = fit(Euclidean(3), DATA_25, lam=50.0, samples=samples, init=curve_26(Euclidean(3)))
    assert result.cost == pytest.approx(4.981218, rel=1e-5)
    assert result.converged


def test_table1_initial_acceleration():
    assert acceleration(curve_table1(), 100) == pytest.approx(10.6122, rel=1e-5)


def test_table1_interpolation():
    result = interpolate(Sphere(2), DATA_TABLE1, samples=100, init=curve_table1())
    assert result.acceleration == pytest.approx(4.1339, rel=1e-5)
    assert result.data_term == 0.0
    np.testing.assert_allclose(result.curve.junctions(), DATA_TABLE1, atol=1e-15)


def test_table1_lambda_10_with_the_papers_descent():
    result = fit(
        Sphere(2),
        DATA_TABLE1,
        lam=10.0,
        samples=100,
        init=curve_table1(),
        solver="gradient_descent",
    )
    assert result.cost == pytest.approx(2.6497, rel=1e-5)
    # Table 1 prints the acceleration part to its 5 digits: agree to those
    assert round(result.acceleration, 4) == 1.6592
    assert result.converged


def test_table1_lambda_0_1():
    result = fit(Sphere(2), DATA_TABLE1, lam=0.1, samples=100, init=curve_table1())
    assert result.acceleration == pytest.approx(0.00098, rel=1e-2)
    assert round(result.acceleration, 4) == 0.0010  # as printed


def test_julia_tutorial_values():
    curve = curve_table1()
    assert acceleration(curve, 101) == pytest.approx(10.647244, rel=1e-7)
    result = fit(Sphere(2), DATA_TABLE1, lam=10.0, samples=101, init=curve)
    assert result.cost == pytest.approx(2.649700, rel=1e-6)


def test_fig10_optimum_on_the_sphere():
    result = fit(Sphere(2), DATA_25, lam=10.0, samples=1601, init=curve_26(Sphere(2)))
    assert result.cost == pytest.approx(2.7887, rel=1e-4)
    assert result.cost < 7.3293  # the paper's tangent-space (LS) value, beaten by far


def test_fig8_interpolation_is_the_great_circle():
    result = interpolate(Sphere(2), DATA_FIG8, samples=201, init=curve_fig8())
    assert result.acceleration <= 1e-10
    _, points = result.curve.sample(1001)
    assert great_circle_distance(points) <= 1e-6
    # constant speed: the geodesic is traversed uniformly, d(B(t), d_0) = t π/2
    t = np.linspace(0, 2, 9)
    np.testing.assert_allclose(
        Sphere(2).dist(result.curve(t), DATA_FIG8[0]), t * np.pi / 2, atol=1e-5
    )


def test_fig8_descent_never_increases_the_cost():
    result = interpolate(
        Sphere(2), DATA_FIG8, samples=201, init=curve_fig8(), solver="gradient_descent"
    )
    costs = np.asarray(result.history["cost"])
    assert len(costs) > 10
    assert np.all(np.diff(costs) <= 0)
    assert costs[-1] < 1e-8 * costs[0]


def test_so3_optimum():
    result = fit(Rotations(3), data_so3(), lam=10.0, samples=401)
    assert result.cost == pytest.approx(2.1484, rel=1e-3)
    assert result.x.shape == (6, 3, 3)  # the paper's SO(3)^6


def test_experiments_table_matches_references():
    """The printed reproduction table agrees with the references (fast cases only)."""
    fast = [
        c
        for c in cases()
        if "1601" not in c.name and "SO(3)" not in c.name and c.reference is not None
    ]
    for case in fast:
        value = case.compute()
        if case.digits is not None:
            assert round(value, case.digits) == case.reference, case.name
        elif case.rtol:
            assert value == pytest.approx(case.reference, rel=case.rtol), case.name
        else:
            assert abs(value) < 1e-10, case.name
