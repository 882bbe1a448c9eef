"""The optional compiled sphere kernels agree with the NumPy formulas they replace."""

import numpy as np
import pytest

from casteljau import FittingProblem, Sphere
from casteljau.manifolds import _sphere_kernels as kernels

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")


@pytest.fixture
def numpy_only(monkeypatch):
    monkeypatch.setattr(kernels, "AVAILABLE", False)


def batch(rng, n=2000, dim=2):
    S = Sphere(dim)
    x, y = S.random_point(rng, (n, 3)), S.random_point(rng, (n, 3))
    y[:5] = x[:5]  # coincident points: the series branch
    t = rng.uniform(-0.5, 2.0, (n, 1))
    return S, x, y, t, S.random_tangent(S.geodesic(x, y, t), rng)


@pytest.mark.parametrize("dim", [2, 5])
def test_kernels_match_numpy(dim, monkeypatch):
    S, x, y, t, w = batch(np.random.default_rng(dim), dim=dim)
    point, tape = S.geodesic_tape(x, y, t)
    assert isinstance(tape, kernels.KernelTape)
    w_x, w_y = S.adjoint_geodesic(x, y, t, w, tape)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    point_np, tape_np = S.geodesic_tape(x, y, t)
    assert not isinstance(tape_np, kernels.KernelTape)
    w_x_np, w_y_np = S.adjoint_geodesic(x, y, t, w, tape_np)
    np.testing.assert_allclose(point, point_np, atol=1e-14)
    np.testing.assert_allclose(w_x, w_x_np, atol=1e-12)
    np.testing.assert_allclose(w_y, w_y_np, atol=1e-12)


def test_kernel_raises_on_antipodal_points():
    S, x, y, t, _ = batch(np.random.default_rng(0))
    y[7, 1] = -x[7, 1]
    with pytest.raises(ValueError, match="antipodal"):
        S.geodesic_tape(x, y, t)


def test_large_problem_same_cost_and_gradient_with_and_without_kernels(monkeypatch):
    rng = np.random.default_rng(3)
    S = Sphere(2)
    t = np.sort(rng.uniform(0, 4, 800))
    data = S.exp(
        np.tile([0.0, 0.0, 1.0], (800, 1)),
        S.to_tangent(
            np.tile([0.0, 0.0, 1.0], (800, 1)), np.stack([np.cos(t), np.sin(t), 0 * t], -1) * 0.8
        ),
    )
    problem = FittingProblem(S, data, t, lam=5.0, segments=8, samples=2001)
    x = problem.initial_point()
    f, g = problem.cost_and_gradient(x)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    f_np, g_np = problem.cost_and_gradient(x)
    assert f == pytest.approx(f_np, rel=1e-12)
    # Both sum per-sample terms of size ~ 2 d/Δs³ ≈ 1e3 whose rounding (~1e-13 relative
    # in d ~ Δs²) does not cancel: the gradient is known to ~1e-7 absolute here either way.
    np.testing.assert_allclose(g, g_np, atol=1e-5 * np.abs(g_np).max())


@pytest.mark.parametrize("dim", [2, 5])
@pytest.mark.parametrize("spread", [1e-4, 0.3])
def test_fused_second_differences_match_the_composed_maps(dim, spread, monkeypatch):
    from casteljau.objective import second_differences

    rng = np.random.default_rng(dim)
    S = Sphere(dim)
    # a smooth random curve, equispaced samples, plus a stretch of identical points
    steps = S.to_tangent(S.random_point(rng, 1), spread * rng.standard_normal((1, dim + 1)))
    start = S.random_point(rng)
    wiggle = 0.1 * spread * rng.standard_normal((1601, dim + 1))
    points = S.exp(start, np.linspace(0, 1, 1601)[:, None] * steps[0] + wiggle)
    points = S.project(points)
    points[100:104] = points[100]
    step = 1.0 / 1600
    value, grad = second_differences(S, points, step, gradient=True)
    alone, none = second_differences(S, points, step)
    assert none is None and alone == value
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    value_np, grad_np = second_differences(S, points, step, gradient=True)
    np.testing.assert_allclose(value, value_np, rtol=1e-12)
    scale = np.max(np.abs(grad_np))
    np.testing.assert_allclose(grad, grad_np, rtol=0, atol=1e-10 * scale)


def test_fused_second_differences_raise_on_antipodal_points():
    from casteljau.objective import second_differences

    S = Sphere(2)
    points = S.random_point(np.random.default_rng(1), 600)
    points[11] = -points[9]
    with pytest.raises(ValueError, match="antipodal"):
        second_differences(S, points, 0.01, gradient=True)


@pytest.mark.parametrize("dim", [2, 4])
@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_fused_bezier_matches_the_tree_level_by_level(dim, degree, monkeypatch):
    from casteljau.curve import bezier_with_adjoint

    rng = np.random.default_rng(10 * dim + degree)
    S = Sphere(dim)
    centres = S.random_point(rng, (9, 1))
    spread = rng.uniform(0.01, 0.8)
    control = S.project(centres + spread * rng.standard_normal((9, degree + 1, dim + 1)))
    control[2, 1] = control[2, 0]  # a zero-length geodesic: the series branch
    segment = rng.integers(0, 8, 700)  # the last segment is never evaluated
    u = rng.uniform(-0.3, 1.3, 700)  # extrapolation too, as the C¹ map does
    cotangent = rng.standard_normal((700, dim + 1))
    points, backward = S.fused_bezier(control, segment, u)
    grad = backward(cotangent)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    assert S.fused_bezier(control, segment, u) is None
    points_np, backward_np = bezier_with_adjoint(S, control, segment, u)
    grad_np = backward_np(cotangent)
    np.testing.assert_allclose(points, points_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(grad, grad_np, rtol=0, atol=1e-11 * np.abs(grad_np).max())
    # segments that no evaluation touches get no gradient at all
    assert np.all(grad[8] == 0.0) and np.all(grad[:8] != 0.0)


def test_fused_bezier_raises_on_antipodal_control_points():
    S = Sphere(2)
    rng = np.random.default_rng(4)
    control = S.random_point(rng, (3, 4))
    control[1, 2] = -control[1, 1]
    with pytest.raises(ValueError, match="antipodal"):
        S.fused_bezier(control, np.arange(60) % 3, np.linspace(0, 1, 60))
