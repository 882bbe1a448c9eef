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
