"""The power manifold Mᵏ: k points of one manifold, the space solvers work on."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold


class Power(Manifold):
    r"""The product :math:`\mathcal M^k` of ``k`` copies of one manifold.

    A point is an array of shape ``(k, *M.point_shape)``.  Every map acts
    point-wise (the base manifold is already batched); the metric is the sum,
    :math:`\langle u, v\rangle = \sum_i \langle u_i, v_i\rangle_{x_i}`, so
    :math:`d(x, y)^2 = \sum_i d(x_i, y_i)^2`.  The free control points of a
    composite Bézier curve live here (paper, section 4.1).

    Parameters
    ----------
    base : Manifold
        The manifold copied.
    k : int
        The number of copies (≥ 1).

    Attributes
    ----------
    base : Manifold
        As given.
    k : int
        As given.
    point_shape : tuple of int
        ``(k, *base.point_shape)``.
    dim : int
        ``k * base.dim``.

    Raises
    ------
    TypeError
        For a ``base`` that is not a manifold instance, or a ``k`` that is not a number.
    ValueError
        For ``k`` < 1 or not integral.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> M = casteljau.Power(casteljau.Sphere(2), 2)
    >>> M.point_shape, M.dim
    ((2, 3), 4)
    >>> x = np.array([[0, 0, 1.0], [1.0, 0, 0]])
    >>> y = np.array([[1.0, 0, 0], [1.0, 0, 0]])
    >>> round(float(M.dist(x, y)), 6)  # the first points are π/2 apart, the second equal
    1.570796
    """

    def __init__(self, base: Manifold, k: int):
        from ..validation import check_count, check_manifold

        self.base = check_manifold(base, "Power: base")
        self.k = check_count("Power: k", k, 1)
        self.point_shape = (self.k, *base.point_shape)
        self.dim = self.k * base.dim

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        return self.base.exp(x, v)

    def cut_locus_margin(self, x: ArrayLike, y: ArrayLike) -> Array:
        return np.min(self.base.cut_locus_margin(x, y), axis=-1)

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        return self.base.log(x, y)

    def rounding_scale(self, x: ArrayLike) -> float:
        return self.base.rounding_scale(x)

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        scale = self.base.ambient_metric
        if scale is not None and np.shape(u) == np.shape(v) == self.point_shape:
            return scale * np.vdot(u, v)  # one point of the power: a solver's inner product
        return np.sum(self.base.inner(x, u, v), axis=-1)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        return np.sqrt(np.sum(self.base.dist(x, y) ** 2, axis=-1))

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self.base.geodesic(x, y, np.asarray(t, dtype=float)[..., None])

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        return self.base.transport_direction(x, v, w)

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        return self.base.transport(x, y, w)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        return self.base.jacobi_scale(x, v, w, np.asarray(s, dtype=float)[..., None])

    def geodesic_tape(self, x, y, t):
        return self.base.geodesic_tape(x, y, np.asarray(t, dtype=float)[..., None])

    def adjoint_geodesic(self, x, y, t, w, tape=None):
        return self.base.adjoint_geodesic(x, y, np.asarray(t, dtype=float)[..., None], w, tape)

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        self.base.check_point(x, atol)
        return x

    def project(self, x: ArrayLike) -> Array:
        return self.base.project(x)

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        return self.base.to_tangent(x, v)

    def vector_transport(
        self, x: ArrayLike, y: ArrayLike, v: ArrayLike, *, ambient: bool = False
    ) -> Array:
        return self.base.vector_transport(x, y, v, ambient=ambient)

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        size = (size,) if np.isscalar(size) else tuple(size)
        return self.base.random_point(rng, (*size, self.k))

    def random_tangent(self, x: ArrayLike, rng: np.random.Generator) -> Array:
        return self.base.random_tangent(x, rng)

    def __repr__(self) -> str:
        return f"Power({self.base!r}, {self.k})"
