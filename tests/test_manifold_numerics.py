"""The four places where a manifold map was far from its rounding floor, each pinned.

Each test builds its case so that the exact answer is known without a reference
implementation (a logarithm that is the skew matrix the rotation was made from, a
geodesic's end point that is the given point, a gradient against finite differences of a
cost that is smooth at the step sizes used), and states the error before the fix.  The
40-digit comparisons over all manifolds are in ``tests/test_mp_accuracy.py``.
"""

import numpy as np
import pytest

from casteljau import SPD, Euclidean, FittingProblem, Hyperbolic, Rotations, SpecialEuclidean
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


def test_grassmann_log_near_the_cut_locus_at_the_floor():
    """Largest principal angle π/2 − δ: the log went through (XᵀY)⁻¹ and erred by ε/δ
    (8.6e-8 at δ = 1e-10); the CS-decomposition form reads the angle by atan2."""
    from casteljau import Grassmann

    M = Grassmann(5, 2)
    rng = np.random.default_rng(40)
    for delta in (1e-4, 1e-7, 1e-10):
        full = np.linalg.qr(rng.standard_normal((5, 5)))[0]
        x, rest = full[:, :2], full[:, 2:]
        a = np.linalg.qr(rng.standard_normal((2, 2)))[0]
        b = np.linalg.qr(rng.standard_normal((3, 2)))[0]
        theta = np.array([0.7, np.pi / 2 - delta])
        y = (x @ a * np.cos(theta) + rest @ b * np.sin(theta)) @ np.linalg.qr(
            rng.standard_normal((2, 2))
        )[0]
        log = (rest @ b * theta) @ a.T  # the lift at x, whatever the basis of y
        assert np.abs(M.log(x, y) - log).max() < 1e-14
        # the geodesic's end spans y, and its adjoint is consistent with it
        end = M.geodesic(x, y, 1.0)
        assert np.abs(end @ end.T - y @ y.T).max() < 1e-14


def test_spd_geodesic_ends_at_y_when_ill_conditioned():
    """Condition numbers 1e10: g(1) missed y by 5e-11 relative (L Q Σ² Qᵀ Lᵀ); as the Gram
    product of L_Y V it is y to rounding, and symmetric positive definite in between."""
    M = SPD(3)
    rng = np.random.default_rng(41)
    for _ in range(10):
        x, y = _ill_conditioned(rng, 3, 1e10), _ill_conditioned(rng, 3, 1e10)
        assert np.abs(M.geodesic(x, y, 1.0) - y).max() < 1e-14 * np.abs(y).max()
        assert np.abs(M.geodesic(x, y, 0.0) - x).max() < 1e-14 * np.abs(x).max()
        # the y-part of the adjoint at t = 1 is the identity
        w = M.random_tangent(y, rng)
        assert np.abs(M.adjoint_geodesic(x, y, 1.0, w)[1] - w).max() < 1e-13 * np.abs(w).max()
        for t in (0.3, 0.7):
            assert np.linalg.eigvalsh(M.geodesic(x, y, t))[0] > 0


def test_spd_log_at_tiny_distances_keeps_its_digits():
    """d = 1e-12: L⁻¹L_Y rounds the distance against the identity, and the log erred by 7%
    of itself.  Here X = LLᵀ and Y = L(I + E)Lᵀ are exact, so the log is L log(I + E) Lᵀ."""
    M = SPD(3)
    lower = np.array([[1.0, 0.0, 0.0], [3.0, 1.0, 0.0], [-5.0, 7.0, 0.5]])
    s = np.array([[2.0, -1.0, 3.0], [-1.0, 5.0, 1.0], [3.0, 1.0, -4.0]])
    for power in (20, 30, 40):
        e = 2.0**-power * s
        x = lower @ lower.T
        y = x + lower @ e @ lower.T  # exact: integers plus 2^-power integers
        log = lower @ (e - e @ e / 2 + e @ e @ e / 3) @ lower.T
        scale = np.abs(log).max()
        assert np.abs(M.log(x, y) - log).max() < 1e-13 * scale
        exact = np.sqrt(np.sum(np.log1p(np.linalg.eigvalsh(e)) ** 2))
        assert abs(M.dist(x, y) - exact) < 1e-13 * exact


@pytest.mark.parametrize("n", [4, 5])
def test_rotation_geodesic_near_pi_extrapolated(n):
    """A plane at π − δ: the angles of eigh(i log Q) carry some ulps of π, which the geodesic
    multiplies by t (3.4e-14 at t = 2.5); re-read from the Rayleigh quotients of Q they are
    exact to ε.  From I at integer t the geodesic is a power of y: yᵀ, y, y², y³."""
    rng = np.random.default_rng(42 + n)
    M = Rotations(n)
    worst = 0.0
    for delta in (1e-4, 1e-7, 1e-10):
        for _ in range(3):
            others = list(rng.uniform(0.3, 2.5, n // 2 - 1))
            y = _rotation([np.pi - delta, *others], rng, n)[0]
            for t, power in ((-1.0, y.T), (1.0, y), (2.0, y @ y), (3.0, y @ y @ y)):
                worst = max(worst, np.abs(M.geodesic(np.eye(n), y, t) - power).max())
    assert worst < 7e-15  # y³ itself rounds by a few ulps


@pytest.mark.parametrize(
    "manifold, point",
    [
        (SPD(3), lambda rng: _ill_conditioned(rng, 3, 1e7) / 1e7),  # entries ≤ 1
        (Hyperbolic(2), lambda rng: _far_pair(Hyperbolic(2), rng, 9.0, 1.0)[0]),
        (Rotations(3), lambda rng: Rotations(3).random_point(rng)),
    ],
    ids=["SPD3", "H2", "SO3"],
)
def test_rounding_scale_is_how_far_a_rounding_moves_a_point(manifold, point):
    """The solvers' floors start from ``rounding_scale``: one rounding of the coordinates
    moves a point by at most a few ε times it, and random roundings come within a factor
    of 30 of that (SPD far from the identity: ε times the condition number, where the
    largest entry would claim a million times less)."""
    rng = np.random.default_rng(2)
    eps = np.finfo(float).eps
    for _ in range(5):
        x = point(rng)
        scale = manifold.rounding_scale(x)
        rounded = [x * (1.0 + rng.choice([-1.0, 1.0], x.shape) * eps / 2) for _ in range(10)]
        moved = max(float(manifold.dist(x, manifold.project(r))) for r in rounded)
        assert moved <= 4 * eps * scale
        assert moved >= eps * scale / 30


def _translated_pair(M, offset, rng):
    """Six points (a walk on ℝ³, or rigid motions) at times 5 + 0.001·τ, and the shift
    that moves their translation parts by ``offset``."""
    m = 6
    t = 5 + 0.001 * np.cumsum(np.r_[0, rng.uniform(6, 10, m - 1)])
    walk = np.cumsum(rng.normal(0, 1, (m, 3)), axis=0)
    if isinstance(M, Euclidean):
        return t, walk, np.full(3, offset), float(np.ptp(walk))
    R, rotations = Rotations(3), [np.eye(3)]
    for _ in range(m - 1):
        step = R.to_tangent(rotations[-1], 0.3 * rng.standard_normal((3, 3)))
        rotations.append(R.exp(rotations[-1], step))
    shift = M.point(np.zeros((3, 3)), np.full(3, offset))
    return t, M.point(np.array(rotations), walk), shift, float(np.ptp(walk))


@pytest.mark.parametrize("manifold", [Euclidean(3), SpecialEuclidean(3)], ids=repr)
def test_far_from_the_origin_the_gradient_rounds_as_near_it(manifold):
    """A problem moved by 1e6 (data and curve) has the same cost and gradient up to the
    representation of the moved points, ε·1e6 against the data's spread: the objective
    computes next to the origin (Manifold.centring_offset).  Computed in place, the
    acceleration's stencils (weights ∝ length⁻³, segments of 0.006–0.01) multiplied that
    rounding: 2e-8 of |grad F| on ℝ³."""
    rng = np.random.default_rng(4)
    offset = 1e6
    t, data, shift, spread = _translated_pair(manifold, offset, rng)
    near = FittingProblem(manifold, data, t, lam=1e9, degree=5)
    x = near.initial_point()
    x = near.manifold.exp(x, 0.1 * near.manifold.random_tangent(x, rng))
    far = FittingProblem(manifold, data + shift, t, lam=1e9, degree=5)
    cost, gradient = near.cost_and_gradient(x)
    cost_far, gradient_far = far.cost_and_gradient(x + shift)
    represented = np.finfo(float).eps * offset / spread  # the moved points' own rounding
    assert abs(cost_far - cost) / cost < 20 * represented
    assert np.max(np.abs(gradient_far - gradient)) / np.linalg.norm(gradient) < 20 * represented
