"""The optional compiled SO(3) kernels agree with the NumPy formulas they replace."""

import numpy as np
import pytest
from kernel_helpers import assert_agree as agree
from kernel_helpers import printed_without_numba

from casteljau import Rotations
from casteljau.manifolds import _rotation_kernels as kernels

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="kernels off (CASTELJAU_NUMBA=0)")

SO3 = Rotations(3)


def pairs(kind: str, n: int = 600, seed: int = 0):
    """``n`` pairs (x, y) at random angles, or at angles near 0 or near π."""
    rng = np.random.default_rng(seed)
    x = SO3.random_point(rng, (2, n // 2))
    if kind == "random":
        y = SO3.random_point(rng, (2, n // 2))
        y[0, :3] = x[0, :3]  # coincident rotations: the series branches
    else:
        axis = rng.standard_normal((2, n // 2, 3))
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        angle = 1e-9 if kind == "identity" else np.pi - 1e-7
        y = x @ SO3._expm(_hat(angle * axis))
    t = rng.uniform(-0.5, 1.5, (2, n // 2))
    w = SO3.to_tangent(x, rng.standard_normal(x.shape))
    return x, y, t, w


def _hat(a):
    out = np.zeros((*a.shape[:-1], 3, 3))
    out[..., 2, 1], out[..., 0, 2], out[..., 1, 0] = a[..., 0], a[..., 1], a[..., 2]
    out[..., 1, 2], out[..., 2, 0], out[..., 0, 1] = -a[..., 0], -a[..., 1], -a[..., 2]
    return out


def both(monkeypatch, f):
    """``f()`` with the kernels, then with NumPy alone."""
    with_kernels = f()
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    try:
        return with_kernels, f()
    finally:
        monkeypatch.setattr(kernels, "AVAILABLE", True)


@pytest.mark.parametrize("kind", ["random", "identity", "near_pi"])
def test_geodesic_and_adjoint_match_numpy(kind, monkeypatch):
    x, y, t, w = pairs(kind)

    def run():
        point, tape = SO3.geodesic_tape(x, y, t)
        return point, tape, *SO3.adjoint_geodesic(x, y, t, w, tape)

    (point, tape, w_x, w_y), (point_np, tape_np, w_x_np, w_y_np) = both(monkeypatch, run)
    assert isinstance(tape, kernels.KernelTape)
    assert not isinstance(tape_np, kernels.KernelTape)
    np.testing.assert_allclose(point, point_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(w_x, w_x_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(w_y, w_y_np, rtol=0, atol=1e-13)
    # the same axis vectors as the NumPy tape
    np.testing.assert_allclose(tape.v.reshape(tape_np[0].shape), tape_np[0], rtol=0, atol=1e-13)


@pytest.mark.parametrize("kind", ["random", "identity", "near_pi"])
def test_adjoint_without_tape_matches_numpy(kind, monkeypatch):
    x, y, t, w = pairs(kind, seed=1)
    (w_x, w_y), (w_x_np, w_y_np) = both(monkeypatch, lambda: SO3.adjoint_geodesic(x, y, t, w))
    np.testing.assert_allclose(w_x, w_x_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(w_y, w_y_np, rtol=0, atol=1e-13)


@pytest.mark.parametrize("kind", ["random", "identity", "near_pi"])
def test_log_and_transport_match_numpy(kind, monkeypatch):
    x, y, _, w = pairs(kind, seed=2)

    def run():
        return SO3.log(x, y), SO3.transport(x, y, w), SO3.geodesic(x, y, 0.5)

    (log, moved, mid), (log_np, moved_np, mid_np) = both(monkeypatch, run)
    np.testing.assert_allclose(log, log_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(moved, moved_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(mid, mid_np, rtol=0, atol=1e-13)


def test_broadcast_arguments():
    x, y, t, _ = pairs("random")
    point, _ = SO3.geodesic_tape(x[0, :1], y[0], t[0])  # one start, many ends
    expected = np.stack([SO3.geodesic(x[0, 0], y[0, i], t[0, i]) for i in range(5)])
    np.testing.assert_allclose(point[:5], expected, atol=1e-13)


def test_kernel_raises_at_angle_pi():
    x, y, t, _ = pairs("random")
    y[1, 4] = x[1, 4] @ np.diag([1.0, -1.0, -1.0])
    with pytest.raises(ValueError, match="angle of π"):
        SO3.geodesic_tape(x, y, t)
    with pytest.raises(ValueError, match="angle of π"):
        SO3.log(x, y)


def test_paper_experiment_unchanged_without_numba(monkeypatch):
    from casteljau import fit
    from casteljau.experiments import data_so3

    def run():
        return fit(SO3, data_so3(), lam=10.0, samples=401)

    with_kernels, without = both(monkeypatch, run)
    assert with_kernels.cost == pytest.approx(2.14841703, abs=5e-9)
    # rounding-level differences may move the stopping test by an iteration, not the optimum
    assert with_kernels.cost == pytest.approx(without.cost, rel=1e-10)
    np.testing.assert_allclose(
        with_kernels.curve.control_points, without.curve.control_points, atol=1e-6
    )


# -- the fused quaternion passes: the De Casteljau tree and the discrete acceleration --


def chain(kind: str, shape, rng):
    """Rotations along the last axis of ``shape``, consecutive ones at random angles or at
    angles near 0 or near π."""
    x = SO3.random_point(rng, shape)
    if kind == "random":
        return x
    axis = rng.standard_normal((*shape, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = 1e-9 if kind == "identity" else np.pi - 1e-7
    steps = SO3._expm(_hat(angle * axis))
    for j in range(1, shape[-1]):
        x[..., j, :, :] = x[..., j - 1, :, :] @ steps[..., j, :, :]
    return x


def generic_bezier(monkeypatch, control, segment, u, cotangent):
    """Points and backward pass of ``bezier_with_adjoint``: fused, then the generic NumPy path."""
    from casteljau.curve import bezier_with_adjoint

    def run():
        points, backward = bezier_with_adjoint(SO3, control, segment, u)
        return points, backward(cotangent)

    return both(monkeypatch, run)


@pytest.mark.parametrize("degree", [2, 3, 5])
@pytest.mark.parametrize("kind", ["random", "identity", "near_pi"])
def test_fused_bezier_matches_generic(degree, kind, monkeypatch):
    rng = np.random.default_rng(degree)
    n_segments, count = 5, 300
    control = chain(kind, (n_segments, degree + 1), rng)
    segment = rng.integers(0, n_segments, count)
    u = rng.uniform(-0.5, 1.5, count)  # extrapolation too
    u[:3] = 0.0, 1.0, 0.5
    cotangent = SO3.to_tangent(None, rng.standard_normal((count, 3, 3)))
    assert SO3.fused_bezier(control, segment, u) is not None
    (points, grad), (points_np, grad_np) = generic_bezier(
        monkeypatch, control, segment, u, cotangent
    )
    assert grad.shape == control.shape
    np.testing.assert_allclose(points, points_np, rtol=0, atol=1e-12)
    np.testing.assert_allclose(grad, grad_np, rtol=0, atol=1e-12)
    np.testing.assert_allclose(grad, -np.swapaxes(grad, -1, -2), atol=0)  # skew
    SO3.check_point(points, atol=1e-13)


def test_fused_bezier_raises_at_angle_pi():
    rng = np.random.default_rng(0)
    control = SO3.random_point(rng, (3, 4))
    control[1, 2] = control[1, 1] @ np.diag([1.0, -1.0, -1.0])
    segment = np.repeat(np.arange(3), 40)
    u = np.tile(np.linspace(0, 1, 40), 3)
    with pytest.raises(ValueError, match="angle of π"):
        SO3.fused_bezier(control, segment, u)


def test_fused_paths_leave_small_batches_and_other_n_to_the_generic_path(monkeypatch):
    rng = np.random.default_rng(0)
    control = SO3.random_point(rng, (2, 4))
    few = kernels.MIN_FUSED - 1
    assert SO3.fused_bezier(control, np.zeros(few, int), np.zeros(few)) is None
    stencils = SO3.random_point(rng, (3, few))
    assert SO3.fused_second_differences(*stencils, np.ones(few), True) is None
    so4 = Rotations(4)
    many = 2 * kernels.MIN_FUSED
    control4 = so4.random_point(rng, (2, 4))
    assert so4.fused_bezier(control4, np.zeros(many, int), np.zeros(many)) is None
    stencils4 = so4.random_point(rng, (3, many))
    assert so4.fused_second_differences(*stencils4, np.ones(many), True) is None
    stencils = SO3.random_point(rng, (3, many))
    assert SO3.fused_second_differences(*stencils, np.ones(many), True) is not None
    batched = stencils.reshape(3, 2, many // 2, 3, 3)  # not one row per stencil
    assert SO3.fused_second_differences(*batched, np.ones((2, many // 2)), True) is None
    left, centre, right = stencils
    assert SO3.fused_second_differences(left[:1], centre, right, np.ones(many), True) is None
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    assert SO3.fused_bezier(control, np.zeros(many, int), np.zeros(many)) is None
    assert SO3.fused_second_differences(*stencils, np.ones(many), True) is None


def test_no_fused_second_differences_with_numba_switched_off():
    code = (
        "import numpy as np; from casteljau import Rotations;"
        "from casteljau.manifolds import _rotation_kernels as k; R = Rotations(3);"
        "p = R.random_point(np.random.default_rng(0), 200);"
        "print(k.AVAILABLE, R.fused_second_differences(p, p, p, np.ones(200), True))"
    )
    assert printed_without_numba(code) == ["False", "None"]


def curve_points(kind: str, count: int, rng):
    """Equispaced points of a smooth curve with noise, random points, or one point repeated."""
    if kind == "random":
        return SO3.random_point(rng, count)
    base = SO3.random_point(rng)
    if kind == "constant":
        return np.broadcast_to(base, (count, 3, 3)).copy()
    s = np.linspace(0.0, 1.0, count)[:, None]
    path = _hat(np.concatenate([np.sin(3 * s), np.cos(2 * s), s * s], axis=-1))
    noise = _hat(1e-3 * rng.standard_normal((count, 3)))
    return base @ SO3._expm(path) @ SO3._expm(noise)


def fused_and_generic(monkeypatch, left, centre, right, weight):
    """``second_differences`` with its gradients through the fused pass, then the generic path."""
    from casteljau.discretisation import second_differences

    args = (SO3, left, centre, right, weight)
    assert SO3.fused_second_differences(left, centre, right, weight, False) is not None

    def run():
        return second_differences(*args, gradient=True), second_differences(*args)

    ((value, grads), (alone, none)), ((value_np, grads_np), _) = both(monkeypatch, run)
    assert none is None and alone == value
    return (value, grads), (value_np, grads_np)


def assert_agree(fused, generic, weight):
    """:func:`kernel_helpers.assert_agree`, and every gradient skew (a tangent of SO(3))."""
    agree(fused, generic, weight)
    for grad in fused[1]:
        np.testing.assert_allclose(grad, -np.swapaxes(grad, -1, -2), atol=0)


@pytest.mark.parametrize("kind", ["smooth", "random", "constant"])
def test_fused_second_differences_of_consecutive_triples(kind, monkeypatch):
    """The paper's grid: the consecutive triples of equispaced points, weight 1/Δs³."""
    rng = np.random.default_rng(3)
    points = curve_points(kind, 400, rng)
    step = 1.0 / 399
    weight = np.full(398, 1.0 / step**3)
    left, centre, right = points[:-2], points[1:-1], points[2:]
    assert_agree(*fused_and_generic(monkeypatch, left, centre, right, weight), weight)


def random_stencils(rng, count=500, kind="random"):
    """Independent stencils: ``left``, ``right`` rotated from ``centre`` about random axes by
    random angles (``kind="near_pi"``: outer points π - 1e-7 apart), some symmetric (a small
    residual), some degenerate; random positive weights."""
    centre = SO3.random_point(rng, count)
    delta = np.exp(rng.uniform(np.log(1e-3), np.log(1.0), (count, 1)))
    v, u, w = (delta * rng.standard_normal((count, 3)) for _ in range(3))
    symmetric = rng.random((count, 1)) < 0.5
    if kind == "near_pi":  # -a and a with |a| = π/2 - 5e-8, then the centre's own noise
        v = (np.pi / 2 - 5e-8) * v / np.linalg.norm(v, axis=-1, keepdims=True)
        symmetric[:] = True
        u = w = np.zeros((count, 3))
        centre = centre @ SO3._expm(_hat(1e-2 * rng.standard_normal((count, 3))))
    left = centre @ SO3._expm(_hat(np.where(symmetric, -v + 0.1 * u, u)))
    right = centre @ SO3._expm(_hat(np.where(symmetric, v + 0.1 * w, w)))
    left[:3] = right[:3] = centre[:3]  # all three the same rotation
    left[3:6] = right[3:6]  # a zero-length outer geodesic
    weight = np.exp(rng.uniform(-3.0, 3.0, count))
    return left, centre, right, weight


@pytest.mark.parametrize("kind", ["random", "near_pi"])
def test_fused_second_differences_of_random_stencils(kind, monkeypatch):
    left, centre, right, weight = random_stencils(np.random.default_rng(7), kind=kind)
    assert_agree(*fused_and_generic(monkeypatch, left, centre, right, weight), weight)


def test_fused_second_differences_take_non_contiguous_views():
    left, centre, right, weight = random_stencils(np.random.default_rng(8), 300)
    value, grads = SO3.fused_second_differences(left, centre, right, weight, True)
    # strided, transposed-layout and read-only inputs: the same numbers
    wide = np.zeros((300, 3, 5))
    wide[..., 1:4] = right
    frozen = centre.copy()
    frozen.flags.writeable = False
    stacked = np.zeros((600, 2))
    stacked[::2] = weight[:, None]
    views = (np.asfortranarray(left), frozen, wide[..., 1:4], stacked[::2, 0])
    assert not views[0].flags.c_contiguous and not views[2].flags.c_contiguous
    value_v, grads_v = SO3.fused_second_differences(*views, True)
    assert value_v == value
    for grad, grad_v in zip(grads, grads_v, strict=True):
        np.testing.assert_array_equal(grad_v, grad)


def test_fused_second_differences_raise_at_angle_pi():
    from casteljau.discretisation import second_differences

    left, centre, right, weight = random_stencils(np.random.default_rng(4), 200)
    flip = np.diag([1.0, -1.0, -1.0])
    outer = right.copy()
    outer[100] = left[100] @ flip  # the geodesic from left to right
    residual = (left.copy(), centre.copy(), right.copy())
    residual[0][101] = residual[2][101] = np.eye(3)
    residual[1][101] = flip  # the midpoint of left and right is π from the centre
    for bad in ((left, centre, outer), residual):
        for gradient in (False, True):
            with pytest.raises(ValueError, match="angle of π"):
                SO3.fused_second_differences(*bad, weight, gradient)
            with pytest.raises(ValueError, match="angle of π"):
                second_differences(SO3, *bad, weight, gradient)


@pytest.mark.parametrize("samples", [201, 1601])
def test_objective_gradient_with_the_fused_passes(samples, monkeypatch):
    """Cost and gradient of a fit through the fused passes: as the generic path's, and as
    finite differences at two step sizes."""
    from casteljau import FittingProblem

    rng = np.random.default_rng(samples)
    m = 8
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, m - 1))])
    data = chain("random", (m,), rng)
    data = data[0] @ SO3._expm(_hat(0.3 * np.cumsum(rng.standard_normal((m, 3)), axis=0)))
    problem = FittingProblem(SO3, data, t, lam=5.0, degree=3, samples=samples)
    x = problem.initial_point()
    x = SO3.exp(x, 0.1 * SO3.random_tangent(x, rng))
    calls = []
    for name in ("bezier", "second_differences"):
        original = getattr(kernels, name)
        monkeypatch.setattr(kernels, name, lambda *a, f=original, n=name: calls.append(n) or f(*a))
    (cost, grad), (cost_np, grad_np) = both(monkeypatch, lambda: problem.cost_and_gradient(x))
    assert set(calls) == {"bezier", "second_differences"}
    assert cost == pytest.approx(cost_np, rel=1e-12)
    np.testing.assert_allclose(grad, grad_np, rtol=0, atol=1e-10 * np.max(np.abs(grad_np)))
    xi = SO3.random_tangent(x, rng)
    xi /= np.sqrt(np.sum(SO3.inner(x, xi, xi)))
    analytic = float(np.sum(SO3.inner(x, grad, xi)))
    errors = []
    for eps in (1e-4, 1e-5):
        numeric = (problem.cost(SO3.exp(x, eps * xi)) - problem.cost(SO3.exp(x, -eps * xi))) / (
            2 * eps
        )
        errors.append(abs(analytic - numeric) / abs(numeric))
    assert max(errors) < 1e-6, errors
