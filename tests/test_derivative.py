"""Velocity, speed and arc length of composite Bézier curves (forward mode through De Casteljau).

The velocity is checked against central differences of the curve itself,
``(log_{B(t)} B(t+ε) - log_{B(t)} B(t-ε)) / 2ε``, on every manifold of the battery.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_manifolds import MANIFOLDS

from casteljau import BezierCurve, Euclidean, Sphere
from casteljau.curve import C1Layout
from casteljau.manifolds import Manifold

KNOTS = np.array([0.0, 0.7, 1.5, 2.6])
TIMES = np.array([0.0, 0.21, 0.55, 0.93, 1.31, 1.77, 2.2, 2.6])


def _c1_curve(m: Manifold, degree: int = 3, knots=KNOTS, spread: float = 0.4, seed=0):
    """A random C¹ composite Bézier curve: free points near one base point, C¹ layout."""
    rng = np.random.default_rng([sum(map(ord, repr(m))), degree, seed])
    layout = C1Layout(knots, degree, interpolation=False)
    x0 = m.random_point(rng)
    base = np.broadcast_to(x0, (layout.n_free, *m.point_shape))
    v = m.random_tangent(base, rng)
    v = m.expand(spread / m.norm(base, v)) * v
    free = m.exp(base, v)
    return BezierCurve(m, layout.control_points(m, free, None), knots)


def _central_difference(curve: BezierCurve, t, eps=1e-5):
    m = curve.manifold
    p = curve(t, extrapolate=True)
    forward = m.log(p, curve(t + eps, extrapolate=True))
    backward = m.log(p, curve(t - eps, extrapolate=True))
    return (forward - backward) / (2 * eps)


def _relative_error(m, p, a, b):
    return m.norm(p, a - b) / np.maximum(m.norm(p, b), 1e-300)


@pytest.mark.parametrize("m", MANIFOLDS)
def test_velocity_matches_central_differences(m):
    curve = _c1_curve(m)
    t = TIMES[1:-1]  # away from the knots, where the second derivative jumps
    velocity = curve.derivative(t)
    reference = _central_difference(curve, t)
    error = _relative_error(m, curve(t), velocity, reference)
    assert velocity.shape == (len(t), *m.point_shape)
    assert np.max(error) < 1e-7
    # a tangent vector at B(t): unchanged by the projection onto the tangent space
    np.testing.assert_allclose(m.to_tangent(curve(t), velocity), velocity, atol=1e-12)


@pytest.mark.parametrize("degree", [2, 4, 5])
@pytest.mark.parametrize("m", [Sphere(2), MANIFOLDS[4].values[0], MANIFOLDS[11].values[0]])
def test_velocity_other_degrees(m, degree):
    curve = _c1_curve(m, degree)
    t = np.array([0.1, 0.9, 2.1])
    error = _relative_error(m, curve(t), curve.derivative(t), _central_difference(curve, t))
    assert np.max(error) < 1e-7


@pytest.mark.parametrize("m", MANIFOLDS[:12:3])
def test_velocity_is_continuous_at_knots_and_extrapolates(m):
    curve = _c1_curve(m)
    for knot in KNOTS[1:-1]:
        left, right = curve.derivative([knot - 1e-9, knot])
        p = curve(knot)
        assert m.norm(p, left - right) < 1e-6 * (1.0 + m.norm(p, right))
    outside = np.array([-0.2, 2.8])
    with pytest.raises(ValueError, match="domain"):
        curve.derivative(outside)
    error = _relative_error(
        m,
        curve(outside, extrapolate=True),
        curve.derivative(outside, extrapolate=True),
        _central_difference(curve, outside),
    )
    assert np.max(error) < 1e-7


def test_euclidean_velocity_is_the_bernstein_derivative():
    rng = np.random.default_rng(1)
    control = rng.standard_normal((1, 4, 2))
    curve = BezierCurve(Euclidean(2), control, [1.0, 3.0])
    u = np.linspace(0, 1, 7)
    b = control[0]
    d = 3 * ((1 - u) ** 2 * (b[1] - b[0])[:, None] + 2 * u * (1 - u) * (b[2] - b[1])[:, None])
    d = (d + 3 * u**2 * (b[3] - b[2])[:, None]).T / 2.0  # dB/dt = dB/du / h
    np.testing.assert_allclose(curve.derivative(1 + 2 * u), d, atol=1e-14)
    assert curve.derivative(2.0).shape == (2,)
    assert np.ndim(curve.speed(2.0)) == 0


def test_speed_and_arc_length_of_a_geodesic():
    # control points equally spaced on a great circle: B is that arc, at constant speed
    M = Sphere(2)
    angles = np.linspace(0, 2.4, 7)
    points = np.stack([np.cos(angles), np.sin(angles), 0 * angles], axis=-1)
    curve = BezierCurve(M, np.stack([points[:4], points[3:]]), [0.0, 1.0, 3.0])
    t = np.linspace(0, 3, 13)
    np.testing.assert_allclose(curve.speed(t[t < 1]), 1.2, rtol=1e-12)
    np.testing.assert_allclose(curve.speed(t[t > 1]), 0.6, rtol=1e-12)
    assert curve.arc_length() == pytest.approx(2.4, rel=1e-13)
    assert curve.arc_length(0.5, 2.0) == pytest.approx(1.2 * 0.5 + 0.6, rel=1e-13)
    assert curve.arc_length(2.0, 0.5) == pytest.approx(-(1.2 * 0.5 + 0.6), rel=1e-13)


@pytest.mark.parametrize("m", [Sphere(2), MANIFOLDS[9].values[0]])
def test_arc_length_matches_a_fine_polyline(m):
    curve = _c1_curve(m)
    p = curve(np.linspace(*curve.domain, 10001))
    polyline = float(np.sum(m.dist(p[:-1], p[1:])))  # short by O(h²), about 4e-8 here
    assert curve.arc_length() == pytest.approx(polyline, rel=2e-7)
    assert curve.arc_length() > polyline


def test_origin_and_dates():
    from casteljau.convert import TimeAxis

    curve = _c1_curve(Sphere(2))
    shifted = BezierCurve(curve.manifold, curve.control_points, curve.knots, origin=1e6)
    t = TIMES[1:-1]
    # 1e6 + t carries rounding errors of 1e-10 in t
    np.testing.assert_allclose(shifted.derivative(1e6 + t), curve.derivative(t), rtol=1e-8)
    np.testing.assert_allclose(shifted.speed(1e6 + t), curve.speed(t), rtol=1e-8)
    assert shifted.arc_length() == pytest.approx(curve.arc_length(), rel=1e-9)
    assert shifted.arc_length(1e6 + 0.5, 1e6 + 2.0) == pytest.approx(curve.arc_length(0.5, 2.0))
    with pytest.raises(ValueError, match="domain"):
        shifted.derivative(0.5)
    shifted.time_axis = TimeAxis(np.datetime64("2015-08-20T00:00"), "h")
    stamps = shifted.time_axis.to_datetime(1e6 + t)
    np.testing.assert_allclose(shifted.derivative(stamps), curve.derivative(t), rtol=1e-8)
    with pytest.raises(ValueError, match="numeric times"):
        curve.speed(stamps)


def _mp_geodesic_differential(x, y, t, xi, eta, digits=40):
    """``d/dε g(t; exp_x(εξ), exp_y(εη))`` at ε = 0 on the sphere, by 40-digit central
    differences of the great-circle formulas (independent of casteljau's maps)."""
    import mpmath as mp

    with mp.workdps(digits):

        def geodesic(a, b):
            c = mp.fsum(p * q for p, q in zip(a, b, strict=True))
            u = [q - c * p for p, q in zip(a, b, strict=True)]
            s = mp.sqrt(mp.fsum(q * q for q in u))
            d = mp.atan2(s, c)
            return [mp.cos(t * d) * p + mp.sin(t * d) * q / s for p, q in zip(a, u, strict=True)]

        def exp(a, v, e):
            n = mp.sqrt(mp.fsum(q * q for q in v)) * abs(e)
            sign = 1 if e > 0 else -1
            return [
                mp.cos(n) * p + mp.sin(n) * sign * q * abs(e) / n for p, q in zip(a, v, strict=True)
            ]

        x, y, xi, eta = ([mp.mpf(float(c)) for c in a] for a in (x, y, xi, eta))
        t, h = mp.mpf(float(t)), mp.mpf("1e-18")
        plus, minus = (
            geodesic(exp(x, xi, h), exp(y, eta, h)),
            geodesic(exp(x, xi, -h), exp(y, eta, -h)),
        )
        return np.array([float((p - q) / (2 * h)) for p, q in zip(plus, minus, strict=True)])


@pytest.mark.parametrize("distance", [1e-7, 0.4, 2.0, 3.1])
def test_sphere_geodesic_differential_is_the_generic_one_and_at_the_rounding_floor(distance):
    """Sphere's closed-form ``differential_geodesic`` (velocities and speeds on S²) is the
    generic composition of logarithm, transports and Jacobi weights, with and without each
    of ξ, η and the rate, extrapolation included; against 40-digit differences it is within
    1e-13 of |result| up to near the antipode (where the generic one loses digits to the
    transports: about 1e-13 at d = 3.1)."""
    rng = np.random.default_rng(int(distance * 1e7))
    M = Sphere(2)
    x = M.random_point(rng, (20,))
    v = M.to_tangent(x, rng.standard_normal(x.shape))
    y = M.exp(x, distance * v / np.linalg.norm(v, axis=-1, keepdims=True))
    t = rng.uniform(-0.5, 1.5, 20)
    xi = M.to_tangent(x, rng.standard_normal(x.shape))
    eta = M.to_tangent(y, rng.standard_normal(y.shape))
    rate = rng.standard_normal(20)
    for parts in [(xi, eta, rate), (xi, None, None), (None, eta, None), (None, None, rate)]:
        closed = M.differential_geodesic(x, y, t, *parts)
        generic = Manifold.differential_geodesic(M, x, y, t, *parts)
        scale = np.max(np.linalg.norm(generic, axis=-1))
        assert np.max(np.abs(closed - generic)) <= 1e-11 * scale
    for k in range(4):
        reference = _mp_geodesic_differential(x[k], y[k], t[k], xi[k], eta[k])
        closed = M.differential_geodesic(x[k], y[k], t[k], xi[k], eta[k])
        assert np.max(np.abs(closed - reference)) <= 1e-13 * np.linalg.norm(reference)
