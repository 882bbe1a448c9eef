"""The optional compiled SO(3) kernels agree with the NumPy formulas they replace."""

import numpy as np
import pytest

from casteljau import Rotations
from casteljau.manifolds import _rotation_kernels as kernels

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba not installed")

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
