"""The four places where a manifold map was far from its rounding floor, each pinned.

Each test builds its case so that the exact answer is known without a reference
implementation (a logarithm that is the skew matrix the rotation was made from, a
geodesic's end point that is the given point, a gradient against finite differences of a
cost that is smooth at the step sizes used), and states the error before the fix.  The
40-digit comparisons over all manifolds are in ``tests/test_mp_accuracy.py``.
"""

import numpy as np
import pytest

from casteljau import SPD, FittingProblem, Hyperbolic, Rotations
from casteljau.manifolds.hyperbolic import _minkowski
from casteljau.manifolds.rotations import _logm_rotation, _logm_rotation_schur


def _far_pair(M, rng, radius, separation):
    """Two points ``radius`` from the origin and ``separation`` apart."""
    # cosh d = cosh² r - sinh² r cos θ for directions θ apart at the origin
    cos_angle = (np.cosh(radius) ** 2 - np.cosh(separation)) / np.sinh(radius) ** 2
    first, other = np.linalg.qr(rng.standard_normal((M.n, 2)))[0].T
    second = cos_angle * first + np.sqrt(1.0 - cos_angle**2) * other
    return M._lift(np.sinh(radius) * first), M._lift(np.sinh(radius) * second)


def test_hyperbolic_transport_far_out_is_tangent_and_isometric():
    """7 from the origin and 13.7 apart, unit ``w``: the error was about 20 and the result
    not tangent at ``y`` (⟨y, out⟩ ≈ 20)."""
    M = Hyperbolic(3)
    rng = np.random.default_rng(7)
    for _ in range(20):
        x, y = _far_pair(M, rng, 7.0, 13.7)
        w = M.random_tangent(x, rng)
        w /= M.norm(x, w)
        assert M.dist(x, y) == pytest.approx(13.7, rel=1e-9)
        out = M.transport(x, y, w)
        scale = np.abs(y).max() * np.abs(out).max()
        assert abs(_minkowski(y, out)) < 1e-12 * scale  # tangent at y
        assert abs(M.norm(y, out) - 1.0) < 1e-6
        # transport back is the inverse
        back = M.transport(y, x, out)
        assert np.abs(back - w).max() < 1e-9 * np.abs(w).max() * np.abs(x).max()
        # the velocity goes to the velocity: -log_y x is log_x y transported
        v = M.log(x, y)
        np.testing.assert_allclose(M.transport(x, y, v), -M.log(y, x), atol=1e-6)


def test_hyperbolic_geodesic_ends_at_its_end_point_far_out():
    """``g(1; x, y) = y``: 1.5 off in the coordinates for points 14.6 apart, 8 out."""
    M = Hyperbolic(5)
    rng = np.random.default_rng(8)
    for _ in range(20):
        x, y = _far_pair(M, rng, 8.0, 14.6)
        assert np.abs(M.geodesic(x, y, 1.0) - y).max() < 1e-12 * np.abs(y).max()
        assert np.abs(M.geodesic(x, y, 0.0) - x).max() < 1e-12 * np.abs(x).max()
        mid = M.geodesic(x, y, 0.5)
        assert M.dist(x, mid) == pytest.approx(0.5 * M.dist(x, y), rel=1e-9)


def test_hyperbolic_gradient_far_out_matches_differences():
    """Control points 2000 out in the coordinates: gradients were off by up to 1e20 there
    (geodesics between far-apart points missed their end points)."""
    M = Hyperbolic(2)
    rng = np.random.default_rng(3)
    origin = M._lift(np.zeros(2))
    data = [M.exp(origin, np.array([0.0, 6.0, 0.0]))]
    for step in (2.5, 2.0, 2.8):
        v = M.random_tangent(data[-1], rng)
        data.append(M.exp(data[-1], step * v / M.norm(data[-1], v)))
    problem = FittingProblem(M, np.array(data), [0, 1, 2, 4.5], lam=4.0, degree=5, samples=201)
    x = problem.initial_point()
    assert np.max(problem.control_points(x)[..., 0]) > 1000  # far out indeed
    grad = problem.gradient(x)
    # the cost itself is noisy here at the 1e-11 level: compare against differences at
    # 1e-3 (truncation ~1e-8), relative to the whole gradient
    scale = 1e-5 * float(np.sqrt(np.sum(M.inner(x, grad, grad))))
    for i in range(len(x)):
        xi = np.zeros_like(x)
        xi[i] = M.random_tangent(x[i], rng)
        xi[i] /= M.norm(x[i], xi[i])
        analytic = float(np.sum(M.inner(x, grad, xi)))
        h = 1e-3
        numeric = (problem.cost(M.exp(x, h * xi)) - problem.cost(M.exp(x, -h * xi))) / (2 * h)
        assert abs(analytic - numeric) < scale, f"free point {i}"


def _rotation(angles, rng, n):
    """A rotation of SO(n) with the given plane angles, and its exact logarithm."""
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    omega = np.zeros((n, n))
    for k, angle in enumerate(angles):
        omega[2 * k + 1, 2 * k], omega[2 * k, 2 * k + 1] = angle, -angle
    log = q @ omega @ q.T
    return Rotations(n).exp(np.eye(n), log), log


@pytest.mark.parametrize("n", [4, 5, 6])
@pytest.mark.parametrize("delta", [1e-4, 1e-7, 1e-10])
def test_rotation_log_near_pi_at_the_floor(n, delta):
    """One plane at π - δ: the error was π ε/δ (2.3e-6 at δ = 1e-10)."""
    rng = np.random.default_rng(n)
    for _ in range(5):
        others = list(rng.uniform(0.1, 2.5, n // 2 - 1))
        y, log = _rotation([np.pi - delta, *others], rng, n)
        assert np.abs(Rotations(n).log(np.eye(n), y) - log).max() < 1e-13


@pytest.mark.parametrize("n", [4, 5])
def test_rotation_log_with_two_planes_near_pi(n):
    """Two planes within 1e-6 of π go through the real Schur form: 4e-4 before."""
    rng = np.random.default_rng(10 + n)
    for _ in range(5):
        y, log = _rotation([np.pi - 1e-6, np.pi - 2e-6], rng, n)
        assert np.abs(Rotations(n).log(np.eye(n), y) - log).max() < 1e-8


def test_rotation_log_schur_agrees_with_the_batched_form():
    """The Schur path is the same function as the eigenvector path where both are accurate."""
    rng = np.random.default_rng(5)
    for n in (4, 5, 6):
        for _ in range(10):
            y, log = _rotation(list(rng.uniform(0.0, 3.0, n // 2)), rng, n)
            np.testing.assert_allclose(_logm_rotation_schur(y), log, atol=1e-13)
            np.testing.assert_allclose(_logm_rotation(y[None])[0], log, atol=1e-13)
    with pytest.raises(ValueError, match="angle of π"):
        _logm_rotation_schur(np.diag([-1.0, -1.0, 1.0, 1.0]))


def _ill_conditioned(rng, n, condition):
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    values = np.exp(rng.uniform(0.0, np.log(condition), n))
    values[0], values[-1] = 1.0, condition
    x = (q * values) @ q.T
    return 0.5 * (x + x.T)


def _rounded(a, rng):
    """``a`` with every entry moved by one rounding, up or down at random (kept symmetric)."""
    moved = a * (1.0 + rng.choice([-1.0, 1.0], a.shape) * 2.0**-53)
    return 0.5 * (moved + np.swapaxes(moved, -1, -2))


def _spread(f, args, rng):
    """How far ``f`` moves when every entry of its arguments moves by one rounding."""
    value = f(*args)
    return max(np.max(np.abs(f(*[_rounded(a, rng) for a in args]) - value)) for _ in range(3))


@pytest.mark.parametrize("condition", [1e6, 1e10, 1e13])
def test_spd_maps_work_wherever_check_point_accepts(condition):
    """Condition numbers near 1e10: ``log`` raised on 28% of pairs, transport erred by 8e2.

    Every round trip must come back to within a small multiple of how far one rounding
    of its inputs moves it (its input-rounding floor, measured here)."""
    M = SPD(3)
    rng = np.random.default_rng(int(np.log10(condition)))
    for _ in range(30):
        x, y = _ill_conditioned(rng, 3, condition), _ill_conditioned(rng, 3, condition)
        M.check_point(np.stack([x, y]))

        def there_and_back(x, y):
            return M.exp(x, M.log(x, y))

        error = np.max(np.abs(there_and_back(x, y) - y))
        assert error < 20 * _spread(there_and_back, (x, y), rng) + 1e-15 * np.abs(y).max()
        # transport is an isometry that transport back undoes
        w = M.random_tangent(x, rng)
        w /= M.norm(x, w)

        def length(x, y, w):
            return M.norm(y, M.transport(x, y, w))

        assert abs(length(x, y, w) - 1.0) < 20 * _spread(length, (x, y, w), rng) + 1e-14

        def round_trip(x, y, w):
            return M.transport(y, x, M.transport(x, y, w))

        error = np.max(np.abs(round_trip(x, y, w) - w))
        assert error < 20 * _spread(round_trip, (x, y, w), rng) + 1e-15 * np.abs(w).max()
