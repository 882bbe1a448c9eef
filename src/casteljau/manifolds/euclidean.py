"""Euclidean space ℝⁿ: the flat case, where De Casteljau is the classical one."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..bernstein import bernstein
from .base import Array, Manifold

if TYPE_CHECKING:  # imported where used: see casteljau.preconditioner
    from scipy import sparse


class Euclidean(Manifold):
    r"""Euclidean space ℝⁿ (points of shape ``(n,)``), or of any ``shape``.

    The flat case, where De Casteljau's algorithm is the classical one and the fit is
    a cubic smoothing spline.  With the Euclidean inner product,

    .. math::

        \exp_x v = x + v, \qquad \log_x y = y - x, \qquad d(x, y) = \|y - x\|,
        \qquad g(t; x, y) = x + t\,(y - x):

    geodesics are straight lines, parallel transport is the identity, the curvature
    vanishes and the adjoint differentials of the geodesic are :math:`(1-t) w` and
    :math:`t w`.  With the default discretisation the optimum of :func:`fit` is the
    natural cubic smoothing spline of ``scipy.interpolate.make_smoothing_spline`` with
    ``lam = 1/(2λ)``, that of :func:`interpolate` the natural cubic spline.

    Parameters
    ----------
    n : int
        The dimension (≥ 1), for points of shape ``(n,)``.
    shape : tuple of int, optional
        Instead of ``n``: the shape of a point, e.g. ``(2, 2)`` for 2 × 2 matrices.

    Attributes
    ----------
    point_shape : tuple of int
        ``(n,)`` or ``shape``.
    dim : int
        The number of coordinates.

    Raises
    ------
    TypeError
        For a ``shape`` that is not a tuple of integers, or a non-numeric ``n``.
    ValueError
        For ``n`` (or an entry of ``shape``) < 1 or not integral.

    Examples
    --------
    A fit on the line is scipy's smoothing spline with ``lam = 1/(2λ)``:

    >>> import numpy as np, casteljau
    >>> from scipy.interpolate import make_smoothing_spline
    >>> t = np.linspace(0, 1, 12)
    >>> y = np.cos(3 * t)
    >>> result = casteljau.fit(casteljau.Euclidean(1), y[:, None], t, lam=50.0)
    >>> spline = make_smoothing_spline(t, y, lam=1 / (2 * 50.0))
    >>> bool(np.allclose(result.curve(t)[:, 0], spline(t), atol=1e-10))
    True
    >>> casteljau.Euclidean(shape=(2, 2)).dim
    4
    """

    ambient_metric = 1.0

    def __init__(self, n: int = 3, *, shape: tuple[int, ...] | None = None):
        from ..validation import check_count

        if shape is None:
            shape = (check_count("Euclidean: n", n, 1),)
        else:
            if isinstance(shape, (str, bytes)) or not hasattr(shape, "__iter__"):
                raise TypeError(f"Euclidean: shape must be a tuple of integers, got {shape!r}")
            shape = tuple(check_count("Euclidean: each entry of shape", s, 1) for s in shape)
        self.point_shape = shape
        self.dim = int(np.prod(shape))

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        return np.asarray(x, dtype=float) + v

    def rounding_scale(self, x: ArrayLike) -> float:
        """The data's largest coordinate, with no floor at 1: rounding on ℝⁿ is relative to
        the coordinates themselves, so data scaled by 1e-15 have rounding floors scaled by
        1e-15 (an absolute floor stopped such fits at the start, 7% off)."""
        top = float(np.max(np.abs(np.asarray(x, dtype=float)), initial=0.0))
        return max(top, np.finfo(float).tiny)

    def centring_offset(self, x: ArrayLike) -> Array:
        """The middle point of the stack ``x``: translations are isometries of ℝⁿ, and the
        differences of nearby coordinates to a datum are exact."""
        x = np.asarray(x, dtype=float).reshape(-1, *self.point_shape)
        return x[len(x) // 2].copy()

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        return np.asarray(y, dtype=float) - x

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        axes = tuple(range(-self.ndim, 0))
        return np.sum(np.asarray(u) * v, axis=axes)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        d = np.asarray(y, dtype=float) - x
        return np.sqrt(np.sum(d * d, axis=tuple(range(-self.ndim, 0))))

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        return x + self.expand(t) * (np.asarray(y) - x)

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        return np.array(w, dtype=float)

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        return np.array(w, dtype=float)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        return self.expand(s) * w

    def adjoint_geodesic(self, x, y, t, w, tape=None):
        w = np.asarray(w, dtype=float)
        t = self.expand(t)
        return (1.0 - t) * w, t * w

    def fused_bezier(self, control, segment, u):
        # Flat De Casteljau is the Bernstein form, B(u) = Σ_j β_j(u) b_j: one sparse
        # product forward and its transpose backward, instead of K levels of geodesics.
        control = np.asarray(control, dtype=float)
        n, width = control.shape[0], control.shape[1]
        evaluation = self._evaluation_matrix(segment, u, n, width)
        points = evaluation @ control.reshape(n * width, -1)

        def backward(cotangent: Array) -> Array:
            cotangent = np.asarray(cotangent, dtype=float).reshape(len(u), -1)
            return (evaluation.T @ cotangent).reshape(control.shape)

        return points.reshape(len(u), *control.shape[2:]), backward

    def _evaluation_matrix(self, segment, u, n: int, width: int) -> sparse.csr_matrix:
        """The sparse Bernstein evaluation at the sites ``(segment, u)``; the last one is kept,
        since a fit passes the same site arrays to every evaluation (checked by identity, the
        arrays held)."""
        last = getattr(self, "_last_evaluation", None)
        if last is not None and last[0] is segment and last[1] is u and last[2] == (n, width):
            return last[3]
        u_float = np.asarray(u, dtype=float)
        columns = np.asarray(segment)[:, None] * width + np.arange(width)
        rows = np.repeat(np.arange(len(u_float)), width)
        from scipy import sparse

        evaluation = sparse.csr_matrix(
            (bernstein(width - 1, u_float).ravel(), (rows, columns.ravel())),
            shape=(len(u_float), n * width),
        )
        self._last_evaluation = (segment, u, (n, width), evaluation)
        return evaluation

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state.pop("_last_evaluation", None)  # a cache, not part of the manifold
        return state

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        return self._as_points(x)

    def project(self, x: ArrayLike) -> Array:
        return np.array(x, dtype=float)

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        return np.array(v, dtype=float)

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        size = (size,) if np.isscalar(size) else tuple(size)
        return rng.standard_normal(size + self.point_shape)

    def __repr__(self) -> str:
        if len(self.point_shape) == 1:
            return f"Euclidean({self.point_shape[0]})"
        return f"Euclidean(shape={self.point_shape})"
