"""Symmetric positive definite matrices with the affine-invariant metric."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold, beta_weight


def _sym(a: Array) -> Array:
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def _apply(q: Array, values: Array) -> Array:
    """:math:`Q \\operatorname{diag}(\\text{values}) Q^\\top`."""
    return (q * values[..., None, :]) @ np.swapaxes(q, -1, -2)


def _roots(x: ArrayLike) -> tuple[Array, Array]:
    """:math:`X^{1/2}` and :math:`X^{-1/2}` of SPD matrices."""
    lam, q = np.linalg.eigh(np.asarray(x, dtype=float))
    root = np.sqrt(lam)
    return _apply(q, root), _apply(q, 1.0 / root)


class SPD(Manifold):
    r"""Symmetric positive definite ``(n, n)`` matrices, affine-invariant metric.

    Tangent vectors are symmetric ``(n, n)`` matrices, with
    :math:`\langle U, V\rangle_X = \operatorname{tr}(X^{-1}UX^{-1}V)`.  Everything is
    computed in the *whitened* frame :math:`V' = X^{-1/2} V X^{-1/2}`, an isometry of
    :math:`T_X` onto the symmetric matrices with the Frobenius product (the tangent
    space at ``I``):

    .. math::

        \exp_X V = X^{1/2} \exp(V') X^{1/2}, \qquad
        \log_X Y = X^{1/2} \log(X^{-1/2} Y X^{-1/2}) X^{1/2}, \qquad
        d(X, Y) = \Bigl(\sum_i \log^2 \lambda_i\Bigr)^{1/2},

    :math:`\lambda_i` the eigenvalues of :math:`X^{-1/2}YX^{-1/2}`.  A Hadamard
    manifold: ``log`` is defined everywhere.  Parallel transport along
    :math:`\exp_X(sV)` to its end is :math:`W \mapsto EWE^\top` with
    :math:`E = X^{1/2}\exp(V'/2)X^{-1/2}`.

    Curvature.  The orbit map :math:`g \mapsto g g^\top` of :math:`GL(n)/O(n)`
    sends the curve :math:`\exp(tA)` (``A`` symmetric) to :math:`\exp(2tA)`, so the
    tangent vector ``V`` at ``I`` is the Lie algebra element :math:`A = V/2`, and
    the symmetric-space curvature :math:`R(A, B)C = -[[A, B], C]` becomes
    :math:`R(W, V)V = -\tfrac14 [[W, V], V] = -\tfrac14 \operatorname{ad}_V^2 W`.  With
    :math:`V' = Q\operatorname{diag}(\sigma)Q^\top` and :math:`\tilde W = Q^\top W' Q`,
    :math:`\operatorname{ad}_{V'}` multiplies :math:`\tilde W_{ij}` by
    :math:`\sigma_i - \sigma_j`; so the eigenvectors are (whitened)
    :math:`Q(E_{ij} + E_{ji})Q^\top/\sqrt2` and :math:`QE_{ii}Q^\top`, with eigenvalues
    :math:`K_{ij} = -\tfrac14(\sigma_i - \sigma_j)^2 \le 0` (0 on the diagonal, the
    flat of ``V``), and ``jacobi_scale`` multiplies :math:`\tilde W_{ij}` by
    :math:`\beta(K_{ij}, s)`.  (Check: sectional curvatures lie in
    :math:`[-\tfrac12, 0]`, the minimum at :math:`\sigma = (1, -1, 0, \dots)/\sqrt2`.)
    """

    def __init__(self, n: int = 3):
        if int(n) < 1:
            raise ValueError(f"SPD: size must be at least 1, got {n}")
        self.n = int(n)
        self.point_shape = (self.n, self.n)
        self.dim = self.n * (self.n + 1) // 2

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        half, ihalf = _roots(x)
        mu, q = np.linalg.eigh(_sym(ihalf @ np.asarray(v, dtype=float) @ ihalf))
        return _sym(half @ _apply(q, np.exp(mu)) @ half)

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        half, ihalf = _roots(x)
        mu, q = np.linalg.eigh(_sym(ihalf @ np.asarray(y, dtype=float) @ ihalf))
        if np.any(mu <= 0):
            raise ValueError("SPD.log: the second argument is not positive definite")
        return _sym(half @ _apply(q, np.log(mu)) @ half)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        _, ihalf = _roots(x)
        mu = np.linalg.eigvalsh(_sym(ihalf @ np.asarray(y, dtype=float) @ ihalf))
        if np.any(mu <= 0):
            raise ValueError("SPD.dist: the second argument is not positive definite")
        return np.sqrt(np.sum(np.log(mu) ** 2, axis=-1))

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        a = np.linalg.solve(x, np.asarray(u, dtype=float))
        b = np.linalg.solve(x, np.asarray(v, dtype=float))
        # tr(A B) = sum_ij A_ij B_ji
        return np.sum(a * np.swapaxes(b, -1, -2), axis=(-2, -1))

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        half, ihalf = _roots(x)
        mu, q = np.linalg.eigh(_sym(ihalf @ np.asarray(v, dtype=float) @ ihalf))
        e = half @ _apply(q, np.exp(0.5 * mu)) @ ihalf
        return _sym(e @ np.asarray(w, dtype=float) @ np.swapaxes(e, -1, -2))

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        half, ihalf = _roots(x)
        sigma, q = np.linalg.eigh(_sym(ihalf @ np.asarray(v, dtype=float) @ ihalf))
        qt = np.swapaxes(q, -1, -2)
        wt = qt @ ihalf @ np.asarray(w, dtype=float) @ ihalf @ q
        kappa = -0.25 * (sigma[..., :, None] - sigma[..., None, :]) ** 2
        scaled = beta_weight(kappa, self.expand(s)) * wt
        return _sym(half @ q @ scaled @ qt @ half)

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        scale = np.maximum(1.0, np.max(np.abs(x), axis=(-2, -1), initial=0.0))
        asym = np.max(np.abs(x - np.swapaxes(x, -1, -2)), axis=(-2, -1), initial=0.0) / scale
        if np.any(asym > atol):
            raise ValueError(
                f"{self!r}: points must be symmetric (largest relative asymmetry "
                f"{np.max(asym):.3g})"
            )
        if np.any(np.linalg.eigvalsh(_sym(x))[..., 0] <= 0):
            raise ValueError(f"{self!r}: points must be positive definite")
        return x

    def project(self, x: ArrayLike) -> Array:
        """Symmetric part with its eigenvalues floored at ``1e-12`` times the largest.

        The nearest positive *semi*-definite matrix clips negative eigenvalues to 0;
        the open set of definite ones has no nearest point there, so the floor keeps
        the result a point.
        """
        lam, q = np.linalg.eigh(_sym(np.asarray(x, dtype=float)))
        top = np.maximum(np.max(np.abs(lam), axis=-1, keepdims=True), 1e-300)
        return _sym(_apply(q, np.maximum(lam, 1e-12 * top)))

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        return _sym(np.asarray(v, dtype=float))

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        r""":math:`\exp(S)`, ``S`` the symmetric part of a standard normal matrix."""
        size = (size,) if np.isscalar(size) else tuple(size)
        lam, q = np.linalg.eigh(_sym(rng.standard_normal(size + self.point_shape)))
        return _sym(_apply(q, np.exp(lam)))

    def __repr__(self) -> str:
        return f"SPD({self.n})"
