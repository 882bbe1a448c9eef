"""Rigid motions SE(n) as the product SO(n) × ℝⁿ."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array
from .euclidean import Euclidean
from .product import Product
from .rotations import Rotations


class SpecialEuclidean(Product):
    r"""Rigid motions :math:`\mathrm{SE}(n) = \mathrm{SO}(n) \times \mathbb R^n`, product metric.

    A point is the flat vector ``(R.ravel(), p)`` of length :math:`n^2 + n`
    (:meth:`point` builds it, :meth:`rotation` / :meth:`translation` /
    :meth:`split` take it apart, :meth:`to_matrix` / :meth:`from_matrix` convert to
    homogeneous :math:`(n+1)\times(n+1)` matrices).  The metric is
    :math:`\tfrac12\operatorname{tr}(\Omega_1^\top\Omega_2) + \langle u_1, u_2\rangle`,
    rotation part left-trivialised as in :class:`Rotations`.  Geodesics are
    :math:`(R\exp(t\Omega),\ p + t u)`: rotation and translation interpolated
    independently.  The metric is left-invariant; the screw motions of the group
    exponential are not its geodesics (SE(n) has no bi-invariant metric).
    With a point :math:`(R, p)` and a tangent vector :math:`(\Omega, u)`,

    .. math::

        \exp_{(R, p)}(\Omega, u) = \bigl(R\exp(\Omega),\ p + u\bigr), \qquad
        \log_{(R, p)}(S, q) = \bigl(\log(R^\top S),\ q - p\bigr), \qquad
        d^2 = d_{\mathrm{SO}(n)}(R, S)^2 + \|q - p\|^2.

    Parameters
    ----------
    n : int
        The dimension of the space moved (≥ 2): ``SpecialEuclidean(3)`` for rigid
        motions in space.

    Attributes
    ----------
    n : int
        As given.
    factors : tuple of Manifold
        ``(Rotations(n), Euclidean(n))``.
    point_shape : tuple of int
        ``(n * n + n,)``.
    dim : int
        :math:`n(n-1)/2 + n`.

    Raises
    ------
    TypeError
        For ``n`` that is not a number.
    ValueError
        For ``n`` < 2 or not integral.

    See Also
    --------
    poses_to_se3, se3_to_poses : (quaternion, translation) pairs to and from points.

    Examples
    --------
    From the identity to a quarter turn about z with a translation (1, 2, 3): half-way
    is the eighth turn and half the translation:

    >>> import numpy as np, casteljau
    >>> from scipy.spatial.transform import Rotation
    >>> SE3 = casteljau.SpecialEuclidean(3)
    >>> quarter = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    >>> start, end = SE3.point(np.eye(3), [0.0, 0, 0]), SE3.point(quarter, [1.0, 2, 3])
    >>> end.shape
    (12,)
    >>> middle = SE3.geodesic(start, end, 0.5)
    >>> SE3.translation(middle)
    array([0.5, 1. , 1.5])
    >>> round(float(SE3.dist(start, end)), 6)  # sqrt((π/2)² + 14)
    4.058005
    >>> SE3.to_matrix(end).shape
    (4, 4)
    """

    def __init__(self, n: int = 3):
        from ..validation import check_count

        n = check_count("SpecialEuclidean: n", n, 2)
        super().__init__(Rotations(n), Euclidean(n))
        self.n = n

    def point(self, rotation: ArrayLike, translation: ArrayLike) -> Array:
        """The point of a rotation ``(..., n, n)`` and a translation ``(..., n)``."""
        return self.join([rotation, translation])

    def rotation(self, x: ArrayLike) -> Array:
        """Rotation parts, shape ``(..., n, n)``."""
        return self.split(x)[0]

    def translation(self, x: ArrayLike) -> Array:
        """Translation parts, shape ``(..., n)``."""
        return self.split(x)[1]

    def to_matrix(self, x: ArrayLike) -> Array:
        """Homogeneous matrices ``[[R, p], [0, 1]]``, shape ``(..., n + 1, n + 1)``."""
        r, p = self.split(x)
        out = np.zeros((*r.shape[:-2], self.n + 1, self.n + 1))
        out[..., : self.n, : self.n] = r
        out[..., : self.n, self.n] = p
        out[..., self.n, self.n] = 1.0
        return out

    def from_matrix(self, h: ArrayLike) -> Array:
        """Points from homogeneous matrices (the last row is not checked)."""
        h = np.asarray(h, dtype=float)
        return self.point(h[..., : self.n, : self.n], h[..., : self.n, self.n])

    def __repr__(self) -> str:
        return f"SpecialEuclidean({self.n})"
