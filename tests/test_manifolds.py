"""One generic battery run on every manifold, plus a few manifold-specific checks.

Adding a manifold to the battery is adding one line to ``MANIFOLDS``.  Points are
compared through ``dist`` (not entrywise), so manifolds whose points have several
representatives (the Grassmannian's orthonormal bases) take part unchanged.

Besides the geometry itself the battery checks, on every manifold, the fitting
objective's gradient against finite differences (degrees 2-5, fitting and
interpolation, data on and between the knots) and that interpolating points of one
geodesic returns that geodesic; and, for the manifolds with closed-form geodesics
and adjoints, that these (with and without the forward pass's tape) equal the
generic formulas of the base class.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_gradient import finite_difference_check

import casteljau
from casteljau import FittingProblem
from casteljau.manifolds import (
    SPD,
    Euclidean,
    Grassmann,
    Hyperbolic,
    Manifold,
    Power,
    Product,
    Rotations,
    SpecialEuclidean,
    Sphere,
)
from casteljau.manifolds import rotations as rotations_module


def _param(manifold: Manifold):
    return pytest.param(manifold, id=repr(manifold).replace(" ", ""))


MANIFOLDS = [
    _param(Euclidean(3)),
    _param(Sphere(2)),
    _param(Sphere(5)),
    _param(Rotations(2)),
    _param(Rotations(3)),
    _param(Rotations(4)),
    _param(Rotations(5)),
    _param(Hyperbolic(2)),
    _param(Hyperbolic(5)),
    _param(SPD(2)),
    _param(SPD(5)),
    _param(Grassmann(4, 2)),
    _param(Grassmann(6, 3)),
    _param(Grassmann(5, 1)),
    _param(Grassmann(5, 3)),
    _param(Product(Sphere(2), Euclidean(2))),
    _param(Product(Grassmann(4, 2), SPD(2), Hyperbolic(2))),
    _param(SpecialEuclidean(3)),
    _param(Power(Sphere(2), 3)),
    _param(Power(Grassmann(4, 2), 2)),
]

TIMES = [0.3, 0.5, 2.0]


def _rng(manifold: Manifold, salt: int = 0) -> np.random.Generator:
    return np.random.default_rng([sum(map(ord, repr(manifold))), salt])


def _scaled(m: Manifold, x, v, norms):
    """``v`` rescaled to the given norms (one per point)."""
    return m.expand(np.asarray(norms) / m.norm(x, v)) * v


def _pair(m: Manifold, rng, size=4, lo=0.3, hi=1.0):
    """Random ``x``, a tangent ``v`` with ``lo <= |v| <= hi``, and ``y = exp_x v``.

    ``y`` is re-expressed as the end of the geodesic from a third point ``z``
    (``d(x, z) = 0.5``): the same point, but on a manifold with several
    representatives per point (the Grassmannian) not the representative that
    ``exp`` from ``x`` lands on (the triangle x, y, z has holonomy).
    """
    x = m.random_point(rng, size)
    v = _scaled(m, x, m.random_tangent(x, rng), rng.uniform(lo, hi, size))
    z = m.exp(x, _scaled(m, x, m.random_tangent(x, rng), np.full(size, 0.5)))
    return x, v, m.geodesic(z, m.exp(x, v), 1.0)


def _assert_same_points(m: Manifold, a, b, tol=1e-9):
    d = m.dist(a, b)
    assert np.all(np.isfinite(d))
    assert np.max(d) < tol, f"points differ by distance {np.max(d):.3g}"


def _assert_tangent(m: Manifold, x, v, tol=1e-10):
    scale = 1.0 + np.max(np.abs(v))
    assert np.max(np.abs(m.to_tangent(x, v) - v)) < tol * scale


@pytest.mark.parametrize("m", MANIFOLDS)
def test_exp_log_inverse(m):
    rng = _rng(m)
    x, v, y = _pair(m, rng)
    m.check_point(y)
    _assert_tangent(m, x, v)
    np.testing.assert_allclose(m.log(x, y), v, atol=1e-10)
    _assert_same_points(m, m.exp(x, m.log(x, y)), y)
    # and from two independent points close enough to have a logarithm
    _assert_tangent(m, x, m.log(x, y))


@pytest.mark.parametrize("m", MANIFOLDS)
def test_dist(m):
    rng = _rng(m)
    x, v, y = _pair(m, rng)
    d = m.dist(x, y)
    np.testing.assert_allclose(d, m.norm(x, v), rtol=1e-10)
    np.testing.assert_allclose(d, m.norm(x, m.log(x, y)), rtol=1e-10)
    np.testing.assert_allclose(m.dist(y, x), d, rtol=1e-10)
    np.testing.assert_allclose(m.norm(y, m.log(y, x)), d, rtol=1e-10)


@pytest.mark.parametrize("m", MANIFOLDS)
def test_geodesic(m):
    rng = _rng(m)
    x, _, y = _pair(m, rng)
    _assert_same_points(m, m.geodesic(x, y, 0.0), x)
    _assert_same_points(m, m.geodesic(x, y, 1.0), y)
    d = m.dist(x, y)
    mid = m.geodesic(x, y, 0.5)
    np.testing.assert_allclose(m.dist(x, mid), d / 2, rtol=1e-9)
    np.testing.assert_allclose(m.dist(mid, y), d / 2, rtol=1e-9)
    # per-point times broadcast
    t = np.array([0.0, 1.0, 0.25, -0.5])
    g = m.geodesic(x, y, t)
    np.testing.assert_allclose(m.dist(x, g), np.abs(t) * d, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("m", MANIFOLDS)
def test_check_point(m):
    rng = _rng(m)
    x, _, y = _pair(m, rng)
    for p in (x, y, m.geodesic(x, y, 0.3), m.geodesic(x, y, 2.0), m.exp(x, m.log(x, y))):
        assert m.check_point(p).shape == p.shape
    assert m.check_point(m.project(x)).shape == x.shape
    _assert_same_points(m, m.project(x), x)
    bad = np.array(x)
    bad[(0,) * bad.ndim] = np.nan
    with pytest.raises(ValueError):
        m.check_point(bad)
    with pytest.raises(ValueError):
        m.check_point(np.zeros((*m.point_shape[:-1], m.point_shape[-1] + 1)))
    if m.dim < np.prod(m.point_shape):  # not an open subset of its ambient space
        off = x + 1e-3 * rng.standard_normal(x.shape)
        with pytest.raises(ValueError):
            m.check_point(off)
        m.check_point(m.project(off))


@pytest.mark.parametrize("m", MANIFOLDS)
def test_transport(m):
    rng = _rng(m)
    x, v, y = _pair(m, rng)
    a, b = m.random_tangent(x, rng), m.random_tangent(x, rng)
    for move in (lambda w: m.transport(x, y, w), lambda w: m.transport_direction(x, v, w)):
        ta, tb = move(a), move(b)
        _assert_tangent(m, y, ta)
        np.testing.assert_allclose(m.inner(y, ta, tb), m.inner(x, a, b), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(m.norm(y, ta), m.norm(x, a), rtol=1e-10)
    # the velocity is transported to the velocity at the end: -log_y x
    np.testing.assert_allclose(m.transport(x, y, v), -m.log(y, x), atol=1e-10)


@pytest.mark.parametrize("m", MANIFOLDS)
def test_vector_transport(m):
    """The cheap transport lands in T_y, is linear, the identity at y = x, and close to
    parallel transport for nearby points (first order in their distance)."""
    rng = _rng(m, 7)
    x = m.random_point(rng, 4)
    a, b = m.random_tangent(x, rng), m.random_tangent(x, rng)
    np.testing.assert_allclose(m.vector_transport(x, x, a), a, atol=1e-12)
    for length in (0.3, 1e-3):
        y = m.exp(x, _scaled(m, x, m.random_tangent(x, rng), np.full(4, length)))
        moved = m.vector_transport(x, y, 2.0 * a - b)
        _assert_tangent(m, y, moved)
        np.testing.assert_allclose(
            moved, 2.0 * m.vector_transport(x, y, a) - m.vector_transport(x, y, b), atol=1e-12
        )
        gap = m.norm(y, moved - m.transport(x, y, 2.0 * a - b)) / m.norm(x, 2.0 * a - b)
        assert np.max(gap) < 3.0 * length


@pytest.mark.parametrize("m", MANIFOLDS)
def test_jacobi_scale_limits(m):
    rng = _rng(m)
    x, v, _ = _pair(m, rng)
    w = m.random_tangent(x, rng)
    np.testing.assert_allclose(m.jacobi_scale(x, v, w, 1.0), w, atol=1e-12)
    np.testing.assert_allclose(m.jacobi_scale(x, v, w, 0.0), 0.0, atol=1e-12)
    # the velocity direction is flat: weight s
    np.testing.assert_allclose(m.jacobi_scale(x, v, v, 0.3), 0.3 * v, atol=1e-12)
    ws = m.jacobi_scale(x, v, w, 0.3)
    _assert_tangent(m, x, ws)
    # self-adjoint in the metric
    u = m.random_tangent(x, rng)
    np.testing.assert_allclose(
        m.inner(x, ws, u), m.inner(x, w, m.jacobi_scale(x, v, u, 0.3)), atol=1e-12
    )


def _differential(m, x, y, t, moving_start, xi, eps=1e-5):
    """Central difference of g(t; x, y) w.r.t. one end point, in T_p (p = g(t; x, y))."""
    p = m.geodesic(x, y, t)

    def moved(sign):
        if moving_start:
            return m.geodesic(m.exp(x, sign * eps * xi), y, t)
        return m.geodesic(x, m.exp(y, sign * eps * xi), t)

    return (m.log(p, moved(1.0)) - m.log(p, moved(-1.0))) / (2 * eps), p


@pytest.mark.parametrize("t", TIMES)
@pytest.mark.parametrize("m", MANIFOLDS)
def test_adjoint_geodesic(m, t):
    rng = _rng(m, int(10 * t))
    x, _, y = _pair(m, rng, lo=0.5, hi=1.0)
    w = m.random_tangent(m.geodesic(x, y, t), rng)
    w_x, w_y = m.adjoint_geodesic(x, y, t, w)
    _assert_tangent(m, x, w_x)
    _assert_tangent(m, y, w_y)
    for start, base, adj in ((True, x, w_x), (False, y, w_y)):
        xi = m.random_tangent(base, rng)
        dg, p = _differential(m, x, y, t, start, xi)
        lhs = m.inner(p, dg, w)
        rhs = m.inner(base, xi, adj)
        scale = m.norm(base, xi) * m.norm(p, w)
        assert np.max(np.abs(lhs - rhs) / scale) < 1e-6, (start, lhs, rhs)
    # the forward pass's tape gives the same point and the same adjoint
    p, tape = m.geodesic_tape(x, y, t)
    np.testing.assert_allclose(p, m.geodesic(x, y, t), atol=1e-12)
    for taped, plain in zip(m.adjoint_geodesic(x, y, t, w, tape), (w_x, w_y), strict=True):
        np.testing.assert_allclose(taped, plain, atol=1e-12)


@pytest.mark.parametrize("m", MANIFOLDS)
def test_coincident_points(m):
    rng = _rng(m)
    x = m.random_point(rng, 3)
    with np.errstate(all="raise"):
        np.testing.assert_allclose(m.log(x, x), 0.0, atol=1e-12)
        np.testing.assert_allclose(m.dist(x, x), 0.0, atol=1e-10)
        for t in TIMES:
            g = m.geodesic(x, x, t)
            np.testing.assert_allclose(g, x, atol=1e-12)
            w = m.random_tangent(x, rng)
            w_x, w_y = m.adjoint_geodesic(x, x, t, w)
            np.testing.assert_allclose(w_x, (1 - t) * w, atol=1e-12)
            np.testing.assert_allclose(w_y, t * w, atol=1e-12)
            np.testing.assert_allclose(m.transport(x, x, w), w, atol=1e-12)
            np.testing.assert_allclose(m.jacobi_scale(x, m.zero_vector(x), w, t), t * w, atol=1e-12)


@pytest.mark.parametrize("m", MANIFOLDS)
def test_batching(m):
    rng = _rng(m)
    x, v, y = _pair(m, rng, size=(2, 3))
    t = rng.uniform(-0.5, 2.0, (2, 3))
    w = m.random_tangent(m.geodesic(x, y, t), rng)
    u = m.random_tangent(x, rng)
    batched = {
        "exp": m.exp(x, v),
        "log": m.log(x, y),
        "dist": m.dist(x, y),
        "inner": m.inner(x, u, v),
        "geodesic": m.geodesic(x, y, t),
        "transport": m.transport(x, y, u),
        "transport_direction": m.transport_direction(x, v, u),
        "jacobi_scale": m.jacobi_scale(x, v, u, t),
        "adjoint_x": m.adjoint_geodesic(x, y, t, w)[0],
        "adjoint_y": m.adjoint_geodesic(x, y, t, w)[1],
    }
    for i in range(2):
        for j in range(3):
            a, b, c, s = x[i, j], y[i, j], v[i, j], t[i, j]
            single = {
                "exp": m.exp(a, c),
                "log": m.log(a, b),
                "dist": m.dist(a, b),
                "inner": m.inner(a, u[i, j], c),
                "geodesic": m.geodesic(a, b, s),
                "transport": m.transport(a, b, u[i, j]),
                "transport_direction": m.transport_direction(a, c, u[i, j]),
                "jacobi_scale": m.jacobi_scale(a, c, u[i, j], s),
                "adjoint_x": m.adjoint_geodesic(a, b, s, w[i, j])[0],
                "adjoint_y": m.adjoint_geodesic(a, b, s, w[i, j])[1],
            }
            for name, value in single.items():
                assert np.shape(value) == np.shape(batched[name][i, j]), name
                np.testing.assert_allclose(batched[name][i, j], value, atol=1e-12, err_msg=name)
    # one point against a batch of vectors broadcasts
    np.testing.assert_allclose(m.exp(x[0, 0], v[0]), m.exp(x[0, :1], v[0]), atol=1e-12)


# -- manifold-specific checks ---------------------------------------------------------


def _rotation_block(angle: float, n: int) -> np.ndarray:
    q = np.eye(n)
    q[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    return q


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_rotations_cut_locus(n):
    m = Rotations(n)
    with pytest.raises(ValueError, match="π"):
        m.log(np.eye(n), _rotation_block(np.pi, n))
    # just short of π is fine and accurate
    v = m.log(np.eye(n), _rotation_block(np.pi - 1e-7, n))
    assert abs(v[1, 0] - (np.pi - 1e-7)) < 1e-12


def test_rotations_general_path_matches_closed_form():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((10, 3, 3))
    omega = a - np.swapaxes(a, -1, -2)
    angle = np.sqrt(0.5 * np.sum(omega**2, axis=(-2, -1), keepdims=True))
    omega *= rng.uniform(0, 3.1, (10, 1, 1)) / angle  # angles below π
    q = rotations_module._expm_skew3(omega)
    np.testing.assert_allclose(rotations_module._expm_skew(omega), q, atol=1e-14)
    np.testing.assert_allclose(rotations_module._logm_rotation(q), omega, atol=1e-12)
    np.testing.assert_allclose(rotations_module._logm_rotation3(q), omega, atol=1e-12)


def test_rotations_angles_and_flat_so2():
    m = Rotations(4)
    q = np.eye(4)
    q[:2, :2] = _rotation_block(0.3, 2)
    q[2:, 2:] = _rotation_block(-1.1, 2)
    np.testing.assert_allclose(m.dist(np.eye(4), q), np.hypot(0.3, 1.1), rtol=1e-12)
    m2 = Rotations(2)
    np.testing.assert_allclose(m2.dist(np.eye(2), _rotation_block(2.5, 2)), 2.5, rtol=1e-12)
    with pytest.raises(ValueError):
        Rotations(1)


def test_grassmann_representatives():
    m = Grassmann(6, 3)
    rng = np.random.default_rng(4)
    x, _, y = _pair(m, rng)
    q = Rotations(3).random_point(rng, 4) * np.array([1.0, 1.0, -1.0])  # O(3), det -1
    # log depends on y only through its span
    np.testing.assert_allclose(m.log(x, y @ q), m.log(x, y), atol=1e-12)
    np.testing.assert_allclose(m.dist(x, y @ q), m.dist(x, y), atol=1e-12)
    # exp(x, log(x, y)) is the same subspace, though not the same matrix
    z = m.exp(x, m.log(x, y @ q))
    projector = z @ np.swapaxes(z, -1, -2)
    np.testing.assert_allclose(projector, y @ np.swapaxes(y, -1, -2), atol=1e-12)
    # a lift at y Q is the lift at y times Q
    w = m.random_tangent(m.geodesic(x, y, 0.4), rng)
    w_y = m.adjoint_geodesic(x, y, 0.4, w)[1]
    np.testing.assert_allclose(m.adjoint_geodesic(x, y @ q, 0.4, w)[1], w_y @ q, atol=1e-12)
    u = m.random_tangent(x, rng)
    np.testing.assert_allclose(m.transport(x, y @ q, u), m.transport(x, y, u) @ q, atol=1e-12)


def test_grassmann_dist_is_principal_angles():
    from scipy.linalg import subspace_angles

    m = Grassmann(7, 3)
    rng = np.random.default_rng(5)
    x, y = m.random_point(rng, 5), m.random_point(rng, 5)
    expected = [np.linalg.norm(subspace_angles(a, b)) for a, b in zip(x, y, strict=True)]
    np.testing.assert_allclose(m.dist(x, y), expected, rtol=1e-10)
    # the cut locus: a principal angle π/2
    e = np.eye(7)
    with pytest.raises(ValueError, match="π/2"):
        m.log(e[:, :3], e[:, [0, 1, 3]])
    np.testing.assert_allclose(m.dist(e[:, :3], e[:, [0, 1, 3]]), np.pi / 2)


def test_grassmann_jacobi_operator_eigenvalues():
    """jacobi_scale matches β applied to the explicit matrix of R(·, v)v on the lifts."""
    from casteljau.manifolds import beta_weight

    m = Grassmann(5, 2)
    rng = np.random.default_rng(6)
    x = m.random_point(rng)
    v = m.random_tangent(x, rng)
    # orthonormal basis of the horizontal space at x
    basis = np.linalg.svd(np.eye(5) - x @ x.T)[0][:, :3]
    frame = np.stack([np.outer(basis[:, i], e) for i in range(3) for e in np.eye(2)])
    jac = np.stack([f @ v.T @ v + v @ v.T @ f - 2 * v @ f.T @ v for f in frame])
    matrix = np.einsum("aij,bij->ab", frame, jac)
    np.testing.assert_allclose(matrix, matrix.T, atol=1e-12)
    kappa, vecs = np.linalg.eigh(matrix)
    sig = np.linalg.svd(v, compute_uv=False)
    expected = np.sort([0, 0, (sig[0] - sig[1]) ** 2, (sig[0] + sig[1]) ** 2, *sig**2])
    np.testing.assert_allclose(kappa, expected, atol=1e-12)
    w = m.random_tangent(x, rng)
    coords = np.einsum("aij,ij->a", frame, w)
    want = np.einsum("ab,b,b->a", vecs, beta_weight(kappa, 0.3), vecs.T @ coords)
    np.testing.assert_allclose(
        np.einsum("a,aij->ij", want, frame), m.jacobi_scale(x, v, w, 0.3), atol=1e-12
    )


def test_spd_against_generalised_eigenvalues():
    from scipy.linalg import eigvalsh

    m = SPD(4)
    rng = np.random.default_rng(7)
    x, y = m.random_point(rng, 3), m.random_point(rng, 3)
    expected = [np.linalg.norm(np.log(eigvalsh(b, a))) for a, b in zip(x, y, strict=True)]
    np.testing.assert_allclose(m.dist(x, y), expected, rtol=1e-10)
    # affine invariance: d(A X Aᵀ, A Y Aᵀ) = d(X, Y)
    a = rng.standard_normal((4, 4))
    np.testing.assert_allclose(m.dist(a @ x @ a.T, a @ y @ a.T), m.dist(x, y), rtol=1e-8)
    with pytest.raises(ValueError):
        m.log(x, -y)


def test_hyperbolic_project_is_nearest():
    m = Hyperbolic(3)
    rng = np.random.default_rng(8)
    a = rng.standard_normal((50, 4)) * 3
    a[0, 1:] = 0.0
    a[0, 0] = 5.0  # the degenerate case: a sphere of nearest points
    p = m.check_point(m.project(a))
    best = np.sum((p - a) ** 2, axis=-1)
    for _ in range(20):
        q = m.exp(p, m.random_tangent(p, rng) * 1e-3)
        assert np.all(np.sum((q - a) ** 2, axis=-1) >= best - 1e-12)
    x = m.random_point(rng, 5)
    np.testing.assert_allclose(m.project(x), x, atol=1e-12)


def test_hyperbolic_far_from_origin():
    m = Hyperbolic(3)
    rng = np.random.default_rng(10)
    origin = np.array([1.0, 0.0, 0.0, 0.0])
    out = rng.standard_normal((5, 4)) * [0, 1, 1, 1]
    x = m.exp(origin, _scaled(m, origin, out, np.full(5, 7.0)))  # cosh(7) ≈ 550
    v = _scaled(m, x, m.random_tangent(x, rng), np.full(5, 20.0))
    y = m.check_point(m.exp(x, v))
    np.testing.assert_allclose(m.dist(x, y), 20.0, rtol=1e-6)
    np.testing.assert_allclose(m.log(x, y), v, rtol=1e-5, atol=1e-5 * np.max(np.abs(v)))


def test_product_layout_and_special_euclidean():
    rng = np.random.default_rng(9)
    se = SpecialEuclidean(3)
    assert repr(se) == "SpecialEuclidean(3)"
    assert se.point_shape == (12,) and se.dim == 6
    r = Rotations(3).random_point(rng, 4)
    p = rng.standard_normal((4, 3))
    x = se.point(r, p)
    np.testing.assert_array_equal(se.rotation(x), r)
    np.testing.assert_array_equal(se.translation(x), p)
    h = se.to_matrix(x)
    np.testing.assert_array_equal(h[:, 3], np.tile([0.0, 0, 0, 1], (4, 1)))
    np.testing.assert_array_equal(se.from_matrix(h), x)
    y = se.random_point(rng, 4)
    np.testing.assert_allclose(
        se.dist(x, y) ** 2,
        Rotations(3).dist(r, se.rotation(y)) ** 2 + np.sum((p - se.translation(y)) ** 2, -1),
    )
    m = Product(Sphere(2), Euclidean(2))
    assert repr(m) == "Product(Sphere(2), Euclidean(2))"
    with pytest.raises(ValueError, match="factor 0"):
        m.check_point(np.array([1.0, 1.0, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError):
        Product()


# -- the fitting objective on every manifold -------------------------------------------


def _noisy_path(m: Manifold, rng, t, length=0.6, noise=0.15):
    """Points near a geodesic of the given length over ``t``: every log is well defined.

    Each data point is moved off the geodesic by a random tangent vector of norm
    ``noise``, so all data lie within ``length + noise`` of the first point.
    """
    base = m.random_point(rng)
    direction = _scaled(m, base, m.random_tangent(base, rng), length)
    s = (t - t[0]) / (t[-1] - t[0])
    path = m.exp(np.broadcast_to(base, (len(t), *m.point_shape)), m.expand(s) * direction)
    offsets = np.stack([m.random_tangent(p, rng) for p in path])
    return m.exp(path, _scaled(m, path, offsets, np.full(len(t), noise)))


def _fd_problem(m: Manifold, rng, degree, lam, segments):
    """Data at non-uniform knots (one point per knot), fitting or interpolation."""
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.4, 1.6, segments))])
    data = _noisy_path(m, rng, t)
    return FittingProblem(m, data, t, lam=lam, degree=degree, samples=20 * segments + 1)


def _off_knot_fd_problem(m: Manifold, rng, degree, segments, n_data=7):
    """Explicit non-uniform knots, data at random times in between, random weights."""
    knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.4, 1.6, segments))])
    t = np.sort(rng.uniform(knots[0], knots[-1], n_data))
    data = _noisy_path(m, rng, t)
    return FittingProblem(
        m,
        data,
        t,
        lam=3.0,
        degree=degree,
        samples=20 * segments + 1,
        knots=knots,
        weights=rng.uniform(0.2, 2.0, n_data),
    )


def _fd_error(problem, rng):
    """``finite_difference_check`` with a moved start and a step suited to every manifold.

    ``spread`` scales an unnormalised random tangent: divided by the root of the
    dimension, the moved start stays a modest distance from the data.  The step
    is 1e-4: A is a sum of squared second differences over Δs³, so rounding in
    the logs (larger for ill-conditioned SPD points) dominates a step of 1e-5,
    while the truncation error of 1e-4 is about 1e-9 relative.
    """
    spread = 0.1 / np.sqrt(problem.base.dim)
    return finite_difference_check(problem, rng, eps=1e-4, spread=spread)


@pytest.mark.parametrize("lam", [7.5, np.inf], ids=["fit", "interp"])
@pytest.mark.parametrize("degree", [2, 3, 4, 5])
@pytest.mark.parametrize("m", MANIFOLDS)
def test_objective_gradient(m, degree, lam):
    rng = _rng(m, degree + (0 if np.isinf(lam) else 10))
    for segments in (1, 3):
        err = _fd_error(_fd_problem(m, rng, degree, lam, segments), rng)
        assert err < 1e-6, f"{segments} segments: relative error {err:.2e}"


@pytest.mark.parametrize("degree", [2, 3, 4, 5])
@pytest.mark.parametrize("m", MANIFOLDS)
def test_objective_gradient_off_knot(m, degree):
    rng = _rng(m, 20 + degree)
    for segments in (1, 3):
        err = _fd_error(_off_knot_fd_problem(m, rng, degree, segments), rng)
        assert err < 1e-6, f"{segments} segments: relative error {err:.2e}"


def _along(m: Manifold, x, y, t):
    """The geodesic through ``x`` (at 0) and ``y`` (at 1) at the times ``t``."""
    shape = (len(t), *m.point_shape)
    return m.geodesic(np.broadcast_to(x, shape), np.broadcast_to(y, shape), t)


@pytest.mark.parametrize("perturbed", [False, True], ids=["start", "perturbed"])
@pytest.mark.parametrize("times", [[0.0, 1.0, 2.0], [0.0, 0.6, 2.0]], ids=["equal", "uneven"])
@pytest.mark.parametrize("m", MANIFOLDS)
def test_interpolating_a_geodesic_gives_the_geodesic(m, times, perturbed):
    """Data on one geodesic (at its own parameter values): the interpolant is that geodesic.

    The default start is already the geodesic (central differences are exact along
    it); the perturbed start makes the solver find it.
    """
    rng = _rng(m, 30)
    t = np.array(times)
    x = m.random_point(rng)
    y = m.exp(x, _scaled(m, x, m.random_tangent(x, rng), 0.5))
    data = _along(m, x, y, t)
    init = None
    if perturbed:
        problem = FittingProblem(m, data, t, lam=np.inf, samples=201)
        start = problem.initial_point()
        n = problem.manifold
        init = n.exp(start, 0.05 / np.sqrt(m.dim) * n.random_tangent(start, rng))
    result = casteljau.interpolate(m, data, t, samples=201, init=init)
    assert result.acceleration <= 1e-10, result.reason
    s = np.linspace(t[0], t[-1], 201)
    assert np.max(m.dist(result.curve(s), _along(m, x, y, s))) <= 1e-6


# -- closed forms and tapes against the generic formulas -----------------------------

CLOSED_FORMS = [
    _param(Sphere(2)),
    _param(Rotations(2)),
    _param(Rotations(3)),
    _param(Rotations(4)),
    _param(Rotations(5)),
    _param(Hyperbolic(2)),
    _param(Hyperbolic(4)),
    _param(SPD(2)),
    _param(SPD(3)),
    _param(SPD(5)),
    _param(Grassmann(4, 2)),
    _param(Grassmann(6, 3)),
    _param(Grassmann(5, 1)),
]


def _generic_adjoint(m: Manifold, x, y, t, w):
    """The base class's adjoint, written once from exp, log, transport and jacobi_scale."""
    w_x, w_y = Manifold.adjoint_geodesic(m, x, y, t, w)
    if isinstance(m, Grassmann):  # the generic y-part is a lift at exp_x(log_x y) = y Q
        end = m.exp(x, m.log(x, y))
        w_y = m.to_tangent(y, w_y @ (np.swapaxes(end, -1, -2) @ y))
    return w_x, w_y


@pytest.mark.parametrize("length", [2.9, 1.2, 1e-3, 1e-7, 0.0])
@pytest.mark.parametrize("m", CLOSED_FORMS)
def test_closed_forms_match_the_generic_formulas(m, length):
    """Each manifold's geodesic and (taped) adjoint equal the generic ones, for any t."""
    if isinstance(m, Grassmann) and length > 1.5:
        pytest.skip("beyond the injectivity radius π/2 of the Grassmannian")
    rng = _rng(m, 40)
    x = m.random_point(rng, 6)
    v = m.random_tangent(x, rng)
    y = m.exp(x, _scaled(m, x, v, np.full(6, length))) if length > 0 else x
    if isinstance(m, Grassmann):  # another representative of the same subspace
        y = y @ Rotations(m.k).random_point(rng, 6) if m.k > 1 else -y
    t = np.array([0.0, 1.0, 0.5, 0.3, 2.0, -0.4])  # per point, extrapolation included
    p, tape = m.geodesic_tape(x, y, t)
    np.testing.assert_allclose(p, Manifold.geodesic(m, x, y, t), atol=1e-12)
    np.testing.assert_allclose(m.geodesic(x, y, t), p, atol=1e-12)
    w = m.random_tangent(p, rng)
    generic = _generic_adjoint(m, x, y, t, w)
    scale = np.max(np.abs(w))
    for fast in (m.adjoint_geodesic(x, y, t, w), m.adjoint_geodesic(x, y, t, w, tape)):
        for a, b in zip(fast, generic, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-11 * scale)
    # one scalar t for the whole batch
    p, tape = m.geodesic_tape(x, y, 0.7)
    w = m.random_tangent(p, rng)
    for a, b in zip(
        m.adjoint_geodesic(x, y, 0.7, w, tape), _generic_adjoint(m, x, y, 0.7, w), strict=True
    ):
        np.testing.assert_allclose(a, b, atol=1e-11 * np.max(np.abs(w)))


@pytest.mark.parametrize("m", MANIFOLDS)
@pytest.mark.parametrize("mode", ["knots", "segments"])
def test_fit_converges_quietly(m, mode):
    """Irregular times (steps 0.5–1.5), noisy data near a geodesic, data on the knots or
    between them: the default solver converges, without any floating-point warning."""
    import warnings

    import casteljau

    rng = _rng(m, 11)
    count = 8 if mode == "knots" else 30
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, count - 1))])
    base = m.random_point(rng)
    v = _scaled(m, base, m.random_tangent(base, rng), 0.8)
    path = m.exp(np.broadcast_to(base, (count, *m.point_shape)), m.expand(t / t[-1]) * v)
    data = m.exp(path, _scaled(m, path, m.random_tangent(path, rng), np.full(count, 0.1)))
    options = {"segments": 4} if mode == "segments" else {}
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        result = casteljau.fit(m, data, t, lam=50.0, samples=201, **options)
    assert result.converged, result.reason
    assert result.iterations < 100
    problem = casteljau.FittingProblem(m, data, t, lam=50.0, samples=201, **options)
    # never above the start (on ℝⁿ the default start is already the optimum)
    assert 0 < result.cost <= problem.cost(problem.initial_point())


@pytest.mark.parametrize("m", MANIFOLDS)
def test_power_inner_of_one_point_is_the_sum_of_the_base_inners(m):
    """The one-``vdot`` path of ``Power.inner`` (a constant ``ambient_metric``) agrees with
    the sum of the base manifold's own inner products, and any manifold declaring a
    constant metric has one."""
    from casteljau.manifolds.power import Power

    rng = _rng(m, 29)
    x = m.random_point(rng, 5)
    u, v = m.random_tangent(x, rng), m.random_tangent(x, rng)
    P = Power(m, 5)
    expected = float(np.sum(m.inner(x, u, v)))
    assert float(P.inner(x, u, v)) == pytest.approx(expected, rel=1e-13, abs=1e-15)
    if m.ambient_metric is not None:
        assert np.allclose(m.inner(x, u, v), m.ambient_metric * np.sum(u * v, axis=m_axes(m)))


def m_axes(m):
    return tuple(range(-len(m.point_shape), 0))
