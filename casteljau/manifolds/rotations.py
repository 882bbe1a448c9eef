"""The rotation group SO(n) with its bi-invariant metric, scaled so that d = rotation angle."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold, beta_weight


def _skew(a: Array) -> Array:
    return 0.5 * (a - np.swapaxes(a, -1, -2))


def _vee3(omega: Array) -> Array:
    """Axis vector of a 3×3 skew matrix (hat⁻¹)."""
    return np.stack([omega[..., 2, 1], omega[..., 0, 2], omega[..., 1, 0]], axis=-1)


def _hat3(w: Array) -> Array:
    """3×3 skew matrix of an axis vector."""
    zero = np.zeros(w.shape[:-1])
    return np.stack(
        [
            np.stack([zero, -w[..., 2], w[..., 1]], axis=-1),
            np.stack([w[..., 2], zero, -w[..., 0]], axis=-1),
            np.stack([-w[..., 1], w[..., 0], zero], axis=-1),
        ],
        axis=-2,
    )


def _expm_skew3(omega: Array) -> Array:
    """Rodrigues' formula for the matrix exponential of 3×3 skew matrices."""
    w = _vee3(omega)
    theta = np.sqrt(np.sum(w * w, axis=-1))[..., None, None]
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * omega + b * (omega @ omega)


def _logm_rotation3(q: Array) -> Array:
    """Principal logarithm of 3×3 rotations; raises at angle π, where it is not unique."""
    a = _skew(q)
    w = _vee3(a)  # sin(θ) · axis
    s = np.sqrt(np.sum(w * w, axis=-1))
    c = 0.5 * (np.trace(q, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(s, c)
    if np.any((s < 1e-12) & (c < 0)):
        raise ValueError(
            "Rotations.log: rotations differ by an angle of π, the logarithm is not unique"
        )
    small = s < 1e-300
    axis_times_theta = np.where(
        small[..., None], w, (theta / np.where(small, 1.0, s))[..., None] * w
    )
    # Near θ = π, sin θ loses the axis: read it from the symmetric part instead,
    # (Q + Qᵀ)/2 = cos θ I + (1 - cos θ) a aᵀ, with the sign taken from w.
    near_pi = theta > 2.5
    if np.any(near_pi):
        qs = q[near_pi]
        cs = c[near_pi][..., None, None]
        aat = (0.5 * (qs + np.swapaxes(qs, -1, -2)) - cs * np.eye(3)) / (1.0 - cs)
        col = np.argmax(np.diagonal(aat, axis1=-2, axis2=-1), axis=-1)
        axis = np.take_along_axis(aat, col[:, None, None], axis=-1)[..., 0]
        axis /= np.sqrt(np.sum(axis * axis, axis=-1, keepdims=True))
        sign = np.sign(np.sum(axis * w[near_pi], axis=-1, keepdims=True))
        axis_times_theta[near_pi] = np.where(sign == 0, 1.0, sign) * axis * theta[near_pi][..., None]
    return _hat3(axis_times_theta)


class Rotations(Manifold):
    r"""The special orthogonal group :math:`\mathrm{SO}(n)`.

    Points are rotation matrices of shape ``(n, n)``.  A tangent vector at ``R``
    is stored *left-trivialised*, as the skew matrix :math:`\Omega` of
    :math:`R\Omega \in T_R\mathrm{SO}(n)`, so tangent vectors are skew ``(n, n)``
    arrays.  The metric is :math:`\langle X, Y\rangle = \tfrac12 \operatorname{tr}(X^\top Y)`,
    in which the distance is the rotation angle:
    :math:`\exp_R \Omega = R \exp(\Omega)`, :math:`\log_R S = \log(R^\top S)`,
    :math:`d(R, S) = \angle(R^\top S)`.

    Parallel transport along :math:`R\exp(s V)` is
    :math:`\Omega \mapsto e^{-V/2}\,\Omega\,e^{V/2}`, and the curvature operator is
    :math:`R(\cdot, V)V = -\tfrac14\operatorname{ad}_V^2`; for ``n = 3`` its
    eigenvalues are 0 along the axis of ``V`` and :math:`\|V\|^2/4` across it.
    """

    def __init__(self, n: int = 3):
        n = int(n)
        if n != 3:
            raise NotImplementedError(f"Rotations: only n = 3 is implemented so far, got {n}")
        self.n = n
        self.point_shape = (n, n)
        self.dim = n * (n - 1) // 2

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        return np.asarray(x, dtype=float) @ _expm_skew3(np.asarray(v, dtype=float))

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        return _logm_rotation3(np.swapaxes(x, -1, -2) @ np.asarray(y, dtype=float))

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return 0.5 * np.sum(np.asarray(u) * v, axis=(-2, -1))

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        half = _expm_skew3(-0.5 * np.asarray(v, dtype=float))
        return half @ np.asarray(w, dtype=float) @ np.swapaxes(half, -1, -2)

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        return self.transport_direction(x, self.log(x, y), w)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        s = self.expand(s)
        d2 = self.inner(x, v, v)[..., None, None]
        along = (self.inner(x, w, v)[..., None, None] / np.where(d2 > 0, d2, 1.0)) * v
        return s * along + beta_weight(d2 / 4.0, s) * (w - along)

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        gram = np.swapaxes(x, -1, -2) @ x
        err = np.max(np.abs(gram - np.eye(self.n)), axis=(-2, -1), initial=0.0)
        if np.any(err > atol):
            raise ValueError(
                f"{self!r}: points must be orthogonal matrices (largest |RᵀR - I| {np.max(err):.3g})"
            )
        if np.any(np.linalg.det(x) <= 0):
            raise ValueError(f"{self!r}: points must have determinant +1")
        return x

    def project(self, x: ArrayLike) -> Array:
        u, _, vt = np.linalg.svd(np.asarray(x, dtype=float))
        d = np.sign(np.linalg.det(u @ vt))
        u[..., :, -1] *= d[..., None]
        return u @ vt

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        return _skew(np.asarray(v, dtype=float))

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        size = (size,) if np.isscalar(size) else tuple(size)
        return self.project(rng.standard_normal(size + self.point_shape))

    def __repr__(self) -> str:
        return f"Rotations({self.n})"
