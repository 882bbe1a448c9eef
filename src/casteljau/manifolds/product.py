"""Products M₁ × M₂ × … of manifolds, with points stored as one flat vector."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold, adjoint_with_tape


class Product(Manifold):
    r"""The product manifold :math:`\mathcal M_1 \times \dots \times \mathcal M_m`.

    A point is one flat array of shape ``(N,)``, the concatenation of the factors'
    points, each flattened (C order); :meth:`split` and :meth:`join` convert.
    Tangent vectors are laid out the same way.  The metric is the sum,
    :math:`\langle u, v\rangle = \sum_i \langle u_i, v_i\rangle_{x_i}`, so geodesics,
    ``exp``, ``log``, transport, the curvature eigen-structure and the adjoint
    differentials are those of the factors, side by side, and
    :math:`d(x, y)^2 = \sum_i d_i(x_i, y_i)^2`.  Every method splits its arguments,
    delegates to the factors (batched) and joins the results, so factor
    overrides (closed forms, representative handling) are kept.

    Parameters
    ----------
    *factors : Manifold
        The factors, at least one.

    Attributes
    ----------
    factors : tuple of Manifold
        As given.
    point_shape : tuple of int
        ``(N,)``, ``N`` the total number of coordinates of the factors.
    dim : int
        The sum of the factors' dimensions.

    Raises
    ------
    ValueError
        For no factors.
    TypeError
        For a factor that is not a manifold instance.

    See Also
    --------
    SpecialEuclidean : SO(n) × ℝⁿ.
    Power : A product of copies of one manifold.

    Examples
    --------
    A direction and a height, :math:`\mathbb S^2 \times \mathbb R`:

    >>> import numpy as np, casteljau
    >>> M = casteljau.Product(casteljau.Sphere(2), casteljau.Euclidean(1))
    >>> M.point_shape, M.dim
    ((4,), 3)
    >>> a = M.join([np.array([0, 0, 1.0]), np.array([0.0])])
    >>> b = M.join([np.array([1.0, 0, 0]), np.array([2.0])])
    >>> a
    array([0., 0., 1., 0.])
    >>> round(float(M.dist(a, b)), 6)  # sqrt((π/2)² + 2²)
    2.543109
    >>> [part.shape for part in M.split(b)]
    [(3,), (1,)]
    """

    def __init__(self, *factors: Manifold):
        if not factors:
            raise ValueError("Product: need at least one factor")
        from ..validation import check_manifold

        for i, f in enumerate(factors):
            check_manifold(f, f"Product: factor {i}")
        self.factors: tuple[Manifold, ...] = tuple(factors)
        sizes = [int(np.prod(f.point_shape)) for f in self.factors]
        self._bounds = list(zip(np.cumsum([0, *sizes[:-1]]), np.cumsum(sizes), strict=True))
        self.point_shape = (int(sum(sizes)),)
        self.dim = sum(f.dim for f in self.factors)

    # -- layout ------------------------------------------------------------------

    def split(self, x: ArrayLike) -> list[Array]:
        """The factors' parts of points (or tangent vectors), each in its own shape."""
        x = np.asarray(x, dtype=float)
        if x.ndim < 1 or x.shape[-1] != self.point_shape[0]:
            raise ValueError(
                f"{self!r}: arrays must have trailing shape {self.point_shape}, got {x.shape}"
            )
        batch = x.shape[:-1]
        return [
            x[..., a:b].reshape(batch + f.point_shape)
            for f, (a, b) in zip(self.factors, self._bounds, strict=True)
        ]

    def join(self, parts: Sequence[ArrayLike]) -> Array:
        """Inverse of :meth:`split`: flatten the parts and concatenate (batches broadcast)."""
        if len(parts) != len(self.factors):
            raise ValueError(f"{self!r}: need {len(self.factors)} parts, got {len(parts)}")
        parts = [np.asarray(p, dtype=float) for p in parts]
        batch = np.broadcast_shapes(
            *(f.batch_shape(p) for f, p in zip(self.factors, parts, strict=True))
        )
        return np.concatenate(
            [
                np.broadcast_to(p, batch + f.point_shape).reshape((*batch, -1))
                for f, p in zip(self.factors, parts, strict=True)
            ],
            axis=-1,
        )

    def _map(self, name: str, *arrays: ArrayLike, extra: tuple = ()) -> Array:
        split = [self.split(a) for a in arrays]
        return self.join(
            [getattr(f, name)(*(s[i] for s in split), *extra) for i, f in enumerate(self.factors)]
        )

    # -- geometry ----------------------------------------------------------------

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        return self._map("exp", x, v)

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        return self._map("log", x, y)

    def cut_locus_margin(self, x: ArrayLike, y: ArrayLike) -> Array:
        """The smallest of the factors' margins (a pair is cut where any factor is)."""
        parts = zip(self.factors, self.split(x), self.split(y), strict=True)
        return np.min([f.cut_locus_margin(a, b) for f, a, b in parts], axis=0)

    def centring_offset(self, x: ArrayLike) -> Array | None:
        """The factors' offsets (:meth:`Manifold.centring_offset`), zero in a factor
        without one; ``None`` if no factor has one."""
        offsets = [
            f.centring_offset(part) for f, part in zip(self.factors, self.split(x), strict=True)
        ]
        if all(c is None for c in offsets):
            return None
        return self.join(
            [
                np.zeros(f.point_shape) if c is None else c
                for f, c in zip(self.factors, offsets, strict=True)
            ]
        )

    def rounding_scale(self, x: ArrayLike) -> float:
        """The largest of the factors' (:meth:`Manifold.rounding_scale`)."""
        parts = zip(self.factors, self.split(x), strict=True)
        return max(f.rounding_scale(part) for f, part in parts)

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        parts = zip(self.factors, self.split(x), self.split(u), self.split(v), strict=True)
        return sum(f.inner(xi, ui, vi) for f, xi, ui, vi in parts)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        parts = zip(self.factors, self.split(x), self.split(y), strict=True)
        return np.sqrt(sum(f.dist(xi, yi) ** 2 for f, xi, yi in parts))

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self._map("geodesic", x, y, extra=(t,))

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        return self._map("transport_direction", x, v, w)

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        return self._map("transport", x, y, w)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        return self._map("jacobi_scale", x, v, w, extra=(s,))

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, tuple]:
        """The factors' geodesics, joined, and the tuple of their tapes."""
        parts = zip(self.factors, self.split(x), self.split(y), strict=True)
        results = [f.geodesic_tape(xi, yi, t) for f, xi, yi in parts]
        return self.join([r[0] for r in results]), tuple(r[1] for r in results)

    def adjoint_geodesic(
        self, x: ArrayLike, y: ArrayLike, t: ArrayLike, w: ArrayLike, tape: object = None
    ) -> tuple[Array, Array]:
        tapes = (None,) * len(self.factors) if tape is None else tape
        parts = zip(self.factors, self.split(x), self.split(y), self.split(w), tapes, strict=True)
        pairs = [adjoint_with_tape(f, xi, yi, t, wi, ti) for f, xi, yi, wi, ti in parts]
        return self.join([p[0] for p in pairs]), self.join([p[1] for p in pairs])

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        for i, (f, xi) in enumerate(zip(self.factors, self.split(x), strict=True)):
            try:
                f.check_point(xi, atol)
            except ValueError as err:
                raise ValueError(f"{self!r}, factor {i}: {err}") from None
        return x

    def project(self, x: ArrayLike) -> Array:
        return self._map("project", x)

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        return self._map("to_tangent", x, v)

    def vector_transport(
        self, x: ArrayLike, y: ArrayLike, v: ArrayLike, *, ambient: bool = False
    ) -> Array:
        parts = zip(self.factors, self.split(x), self.split(y), self.split(v), strict=True)
        return self.join(
            [f.vector_transport(xi, yi, vi, ambient=ambient) for f, xi, yi, vi in parts]
        )

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        return self.join([f.random_point(rng, size) for f in self.factors])

    def random_tangent(self, x: ArrayLike, rng: np.random.Generator) -> Array:
        parts = zip(self.factors, self.split(x), strict=True)
        return self.join([f.random_tangent(xi, rng) for f, xi in parts])

    def __repr__(self) -> str:
        return f"Product({', '.join(repr(f) for f in self.factors)})"
