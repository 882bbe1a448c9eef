"""The optional compiled sphere kernels agree with the NumPy formulas they replace."""

import numpy as np
import pytest
from kernel_helpers import assert_agree, printed_without_numba

from casteljau import FittingProblem, Sphere
from casteljau.manifolds import _sphere_kernels as kernels

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="kernels off (CASTELJAU_NUMBA=0)")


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
    x = problem.initial_point(tangent=False)  # far from the optimum: A is not all rounding
    f, g = problem.cost_and_gradient(x)
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    f_np, g_np = problem.cost_and_gradient(x)
    assert f == pytest.approx(f_np, rel=1e-12)
    # Both sum per-sample terms of size ~ 2 d/Δs³ ≈ 1e3 whose rounding (~1e-13 relative
    # in d ~ Δs²) does not cancel: the gradient is known to ~1e-7 absolute here either way.
    np.testing.assert_allclose(g, g_np, atol=1e-5 * np.abs(g_np).max())


# -- the fused second differences: weighted stencils (left, centre, right) ----------------


def fused_and_numpy(monkeypatch, manifold, left, centre, right, weight):
    """``second_differences`` with its gradients through the fused hook, then in NumPy alone."""
    from casteljau.discretisation import second_differences

    args = (manifold, left, centre, right, weight)
    assert manifold.fused_second_differences(left, centre, right, weight, False) is not None
    value, grads = second_differences(*args, gradient=True)
    alone, none = second_differences(*args)
    assert none is None and alone == value
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    try:
        assert manifold.fused_second_differences(left, centre, right, weight, True) is None
        return (value, grads), second_differences(*args, gradient=True)
    finally:
        monkeypatch.setattr(kernels, "AVAILABLE", True)


@pytest.mark.parametrize("dim", [2, 5])
@pytest.mark.parametrize("spread", [1e-4, 0.3])
def test_fused_second_differences_of_consecutive_triples(dim, spread, monkeypatch):
    """The paper's grid: the consecutive triples of equispaced points, weight 1/Δs³."""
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
    weight = np.full(1599, 1.0 / step**3)
    left, centre, right = points[:-2], points[1:-1], points[2:]
    assert_agree(*fused_and_numpy(monkeypatch, S, left, centre, right, weight), weight)


def random_stencils(S, rng, count=700):
    """Independent stencils: ``left``, ``right`` along random tangents of ``centre`` at random
    distances, some symmetric (a small residual), some degenerate; random positive weights."""
    centre = S.random_point(rng, count)
    delta = np.exp(rng.uniform(np.log(1e-3), np.log(0.5), (count, 1)))
    v = delta * S.random_tangent(centre, rng)
    u = delta * S.random_tangent(centre, rng)
    w = delta * S.random_tangent(centre, rng)
    symmetric = rng.random((count, 1)) < 0.5
    left = S.exp(centre, np.where(symmetric, -v + 0.1 * delta * u, u))
    right = S.exp(centre, np.where(symmetric, v + 0.1 * delta * w, w))
    left[:3] = right[:3] = centre[:3]  # all three the same point
    left[3:6] = right[3:6]  # a zero-length outer geodesic
    weight = np.exp(rng.uniform(-3.0, 3.0, count))
    return left, centre, right, weight


@pytest.mark.parametrize("dim", [2, 5])
def test_fused_second_differences_of_random_stencils(dim, monkeypatch):
    S = Sphere(dim)
    left, centre, right, weight = random_stencils(S, np.random.default_rng(20 + dim))
    assert_agree(*fused_and_numpy(monkeypatch, S, left, centre, right, weight), weight)


def test_fused_second_differences_take_non_contiguous_views():
    rng = np.random.default_rng(5)
    S = Sphere(3)
    left, centre, right, weight = random_stencils(S, rng, 300)
    value, grads = S.fused_second_differences(left, centre, right, weight, True)
    # strided, Fortran-ordered and read-only inputs: the same numbers
    wide = np.zeros((300, 7))
    wide[:, 1:5] = right
    frozen = centre.copy()
    frozen.flags.writeable = False
    stacked = np.zeros((600, 4))
    stacked[::2] = weight[:, None]
    views = (np.asfortranarray(left), frozen, wide[:, 1:5], stacked[::2, 0])
    assert not views[0].flags.c_contiguous and not views[2].flags.c_contiguous
    value_v, grads_v = S.fused_second_differences(*views, True)
    assert value_v == value
    for grad, grad_v in zip(grads, grads_v, strict=True):
        np.testing.assert_array_equal(grad_v, grad)


def test_fused_second_differences_raise_on_antipodal_points():
    from casteljau.discretisation import second_differences

    S = Sphere(2)
    rng = np.random.default_rng(1)
    left, centre, right, weight = random_stencils(S, rng, 600)
    outer = right.copy()
    outer[11] = -left[11]  # the outer points' geodesic is undefined
    residual = centre.copy()
    residual[12] = -S.geodesic(left[12], right[12], 0.5)  # the midpoint is the antipode
    for bad in ((left, centre, outer), (left, residual, right)):
        for gradient in (False, True):
            with pytest.raises(ValueError, match="antipodal"):
                S.fused_second_differences(*bad, weight, gradient)
            with pytest.raises(ValueError, match="antipodal"):
                second_differences(S, *bad, weight, gradient)


def test_fused_second_differences_leave_other_arguments_to_numpy(monkeypatch):
    S = Sphere(2)
    left, centre, right, weight = random_stencils(S, np.random.default_rng(2), 40)
    assert S.fused_second_differences(left, centre, right, weight, True) is not None
    few = kernels.MIN_BATCH - 1
    short = (a[:few] for a in (left, centre, right, weight))
    assert S.fused_second_differences(*short, True) is None
    batched = (a.reshape(2, 20, 3) for a in (left, centre, right))  # not one row per stencil
    assert S.fused_second_differences(*batched, weight.reshape(2, 20), True) is None
    assert S.fused_second_differences(left[:1], centre, right, weight, True) is None  # broadcast
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    assert S.fused_second_differences(left, centre, right, weight, True) is None


def test_no_fused_second_differences_with_numba_switched_off():
    code = (
        "import numpy as np; from casteljau import Sphere;"
        "from casteljau.manifolds import _sphere_kernels as k; S = Sphere(2);"
        "p = S.random_point(np.random.default_rng(0), 50);"
        "print(k.AVAILABLE, S.fused_second_differences(p, p, p, np.ones(50), True))"
    )
    assert printed_without_numba(code) == ["False", "None"]


def test_no_fused_velocity_with_numba_switched_off():
    code = (
        "import numpy as np; from casteljau import Sphere;"
        "from casteljau.manifolds import _sphere_kernels as k; S = Sphere(2);"
        "c = S.random_point(np.random.default_rng(0), (3, 4));"
        "print(k.AVAILABLE, S.fused_velocity(c, np.arange(60) % 3, np.linspace(0, 1, 60)))"
    )
    assert printed_without_numba(code) == ["False", "None"]


def random_control(rng, S, degree, n_segments=9):
    """Control points of ``n_segments`` random Bézier segments on ``S``, clustered at a
    random spread, with one zero-length geodesic (the kernels' series branch)."""
    centres = S.random_point(rng, (n_segments, 1))
    spread = rng.uniform(0.01, 0.8)
    shape = (n_segments, degree + 1, *S.point_shape)
    control = S.project(centres + spread * rng.standard_normal(shape))
    control[2, 1] = control[2, 0]
    return control


@pytest.mark.parametrize("dim", [2, 4])
@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_fused_bezier_matches_the_tree_level_by_level(dim, degree, monkeypatch):
    from casteljau.curve import bezier_with_adjoint

    rng = np.random.default_rng(10 * dim + degree)
    S = Sphere(dim)
    control = random_control(rng, S, degree)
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


@pytest.mark.parametrize("dim", [2, 4])
@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_fused_velocity_is_the_forward_differential_level_by_level(dim, degree, monkeypatch):
    from casteljau.curve import point_and_velocity

    rng = np.random.default_rng(20 * dim + degree)
    S = Sphere(dim)
    control = random_control(rng, S, degree)
    segment = rng.integers(0, 9, 700)
    u = rng.uniform(-0.3, 1.3, 700)
    h = rng.uniform(0.1, 5.0, 700)
    points, velocity = S.fused_velocity(control, segment, u)
    # the points are fused_bezier's, bit for bit: the curve's own call and the resampling
    # of `casteljau fit` agree exactly
    assert np.array_equal(points, S.fused_bezier(control, segment, u)[0])
    at, per_time = point_and_velocity(S, control, segment, u, h)
    assert np.array_equal(at, points)
    np.testing.assert_array_equal(per_time, (1.0 / h)[:, None] * velocity)
    assert np.allclose(np.einsum("ij,ij->i", points, velocity), 0.0, atol=1e-13)  # tangent
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    assert S.fused_velocity(control, segment, u) is None
    at_np, per_time_np = point_and_velocity(S, control, segment, u, h)
    np.testing.assert_allclose(at, at_np, rtol=0, atol=1e-13)
    scale = np.abs(per_time_np).max()
    np.testing.assert_allclose(per_time, per_time_np, rtol=0, atol=1e-12 * scale)
    # and the derivative itself: central differences of the points in u, at two steps
    # whose errors shrink as h² (not a comparison of two codes only)
    monkeypatch.setattr(kernels, "AVAILABLE", True)
    errors = []
    for step in (1e-4, 5e-5):
        ahead = S.fused_bezier(control, segment, u + step)[0]
        behind = S.fused_bezier(control, segment, u - step)[0]
        errors.append(np.abs((ahead - behind) / (2 * step) - velocity).max())
    assert errors[1] < 0.3 * errors[0] and errors[1] < 1e-3 * max(1.0, np.abs(velocity).max())


def test_fused_bezier_raises_on_antipodal_control_points():
    S = Sphere(2)
    rng = np.random.default_rng(4)
    control = S.random_point(rng, (3, 4))
    control[1, 2] = -control[1, 1]
    with pytest.raises(ValueError, match="antipodal"):
        S.fused_bezier(control, np.arange(60) % 3, np.linspace(0, 1, 60))
