"""The unit sphere Sⁿ ⊂ ℝⁿ⁺¹ with the round metric (sectional curvature 1)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _sphere_kernels as _kernels
from .base import Array, Manifold, beta_weight


def _dot(a: ArrayLike, b: ArrayLike) -> Array:
    if np.ndim(a) == 2 and np.ndim(b) == 2:  # rows of points: half the cost of "..." parsing
        return np.einsum("ij,ij->i", a, b)
    return np.einsum("...i,...i->...", a, b)


def _sin_ratio(sin_ds: Array, d: Array, sin_d: Array, s: Array) -> Array:
    """``sin(d s)/sin(d)`` from its parts, with the series ``s (1 - d² (s² - 1)/6)`` at small d."""
    small = d < 1e-6
    return np.where(
        small, s * (1.0 - d * d * (s * s - 1.0) / 6.0), sin_ds / np.where(small, 1.0, sin_d)
    )


class Sphere(Manifold):
    r"""The unit sphere :math:`\mathbb S^n = \{x \in \mathbb R^{n+1} : \|x\| = 1\}`.

    Points and tangent vectors are arrays of shape ``(n + 1,)``; a tangent vector
    ``v`` at ``x`` has :math:`\langle x, v\rangle = 0`, and the metric is the
    Euclidean inner product of :math:`\mathbb R^{n+1}` (sectional curvature 1).
    Geodesics are great circles:

    .. math::

        \exp_x v = \cos(\|v\|)\,x + \sin(\|v\|)\,\frac{v}{\|v\|}, \qquad
        \log_x y = \frac{d}{\sin d}\,\bigl(y - \cos(d)\,x\bigr), \qquad
        d(x, y) = \arccos\langle x, y\rangle,

    so that :math:`g(t; x, y) = \bigl(\sin((1-t)d)\,x + \sin(td)\,y\bigr)/\sin d`
    with :math:`d = d(x, y)`.  The distance is computed as an ``arctan2`` for
    accuracy at small and large angles.  The curvature operator
    :math:`R(\cdot, v)v` has eigenvalue 0 along ``v`` and :math:`\|v\|^2` on its
    orthogonal complement, so the Jacobi weights of eq. (11) are the linear one
    and :math:`\sin(\|v\| s)/\sin\|v\|`.  ``log`` is undefined for antipodal points
    and raises ``ValueError`` there.

    Parameters
    ----------
    n : int
        The dimension (≥ 1): ``Sphere(2)`` is the unit sphere in ℝ³.

    Attributes
    ----------
    n : int
        The dimension.
    point_shape : tuple of int
        ``(n + 1,)``.
    dim : int
        ``n``.

    Raises
    ------
    TypeError
        For ``n`` that is not a number.
    ValueError
        For ``n`` < 1 or not integral.

    See Also
    --------
    lonlat_to_sphere, sphere_to_lonlat : Longitudes and latitudes to and from points of S².

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> S2 = casteljau.Sphere(2)
    >>> x, y = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    >>> S2.geodesic(x, y, [0.5, 2.0]).round(6) + 0.0  # half-way, and on to the south pole
    array([[ 0.707107,  0.      ,  0.707107],
           [ 0.      ,  0.      , -1.      ]])
    >>> round(float(S2.dist(x, -x)), 6)  # antipodal: π, although log is undefined there
    3.141593
    >>> S2.transport(x, y, np.array([0, 1.0, 0]))  # perpendicular to the path: unchanged
    array([0., 1., 0.])
    """

    ambient_metric = 1.0

    def __init__(self, n: int = 2):
        from ..validation import check_count

        self.n = check_count("Sphere: n", n, 1)
        self.point_shape = (self.n + 1,)
        self.dim = self.n

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        d = np.sqrt(_dot(v, v))[..., None]
        # sin(d)/d, with its limit 1 at d = 0 (np.sinc costs more than the rest of exp)
        positive = d > 0.0
        sinc = np.where(positive, np.sin(d) / np.where(positive, d, 1.0), 1.0)
        y = np.cos(d) * x + sinc * v
        # one renormalisation keeps long descents on the sphere to rounding error
        return y / np.sqrt(_dot(y, y))[..., None]

    @staticmethod
    def _frame(x: Array, y: Array) -> tuple[Array, Array, Array, Array]:
        """``cos d``, ``sin d``, ``d = d(x, y)`` (each ``(..., 1)``) and the unit ``log_x y / d``.

        One pass shared by log, geodesic and the adjoint; raises for antipodal points.
        """
        c = _dot(x, y)[..., None]
        u = y - c * x
        s = np.sqrt(_dot(u, u))
        if np.any((s < 1e-12) & (c[..., 0] < 0)):
            raise ValueError(_kernels.ANTIPODAL_MESSAGE)
        s = s[..., None]
        unit = u / np.where(s > 0, s, 1.0)
        return c, s, np.arctan2(s, c), unit

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        _, _, d, unit = self._frame(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return d * unit

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self.geodesic_tape(x, y, t)[0]

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, object]:
        # g(t) = cos(td) x + sin(td) û; the tape spares the adjoint every trigonometric call
        x = np.asarray(x, dtype=float)
        if _kernels.usable() and x.size >= _kernels.MIN_BATCH * self.point_shape[0]:
            return _kernels.geodesic_tape(x, y, t)
        _, _, d, unit = self._frame(x, np.asarray(y, dtype=float))
        td = self.expand(t) * d
        cos_td, sin_td = np.cos(td), np.sin(td)
        # cos d and sin d of the angle itself, as cos td and sin td at t = 1, not the
        # <x, y> and |y - <x, y> x| it came from: then the adjoint's weights are exactly 0
        # and 1 at the ends (near antipodal points sin(arctan2(s, c)) and s differ by ε/s)
        return cos_td * x + sin_td * unit, (np.cos(d), np.sin(d), d, unit, cos_td, sin_td)

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return _dot(u, v)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        c = _dot(x, y)
        u = y - c[..., None] * x
        return np.arctan2(np.sqrt(_dot(u, u)), c)

    def fused_second_differences(self, left, centre, right, weight, gradient):
        # two compiled passes instead of a geodesic, a logarithm, a transport and an
        # adjoint over all stencils (the same formulas; tests compare the two)
        centre = np.asarray(centre, dtype=float)
        if (
            not _kernels.usable()
            or centre.ndim != 2
            or len(centre) < _kernels.MIN_BATCH
            or np.shape(left) != centre.shape
            or np.shape(right) != centre.shape
        ):
            return None
        return _kernels.second_differences(left, centre, right, weight, gradient)

    def fused_bezier(self, control, segment, u):
        # the whole tree of every evaluation, compiled passes level by level forward and
        # one backward (the formulas of geodesic_tape and adjoint_geodesic; tests compare)
        control = np.asarray(control)
        if not _kernels.usable() or control.ndim != 3 or len(u) < _kernels.MIN_TREE:
            return None
        return _kernels.bezier(control, segment, u)

    def fused_velocity(self, control, segment, u):
        # the trees of fused_bezier and one compiled forward pass of the closed-form
        # differential_geodesic through them (tests compare with the level-by-level path)
        control = np.asarray(control)
        if not _kernels.usable() or control.ndim != 3 or len(u) < _kernels.MIN_TREE:
            return None
        return _kernels.bezier_velocity(control, segment, u)

    def cut_locus_margin(self, x: ArrayLike, y: ArrayLike) -> Array:
        """``π - d(x, y)``: the cut locus of ``x`` is its antipode."""
        return np.pi - self.dist(x, y)

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        # Along the great circle only the component of w along v rotates:
        # v/|v| -> cos|v| v/|v| - sin|v| x.
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        d = np.sqrt(_dot(v, v))[..., None]
        unit = v / np.where(d > 0, d, 1.0)
        return w + _dot(w, unit)[..., None] * ((np.cos(d) - 1.0) * unit - np.sin(d) * x)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        s = self.expand(s)
        d2 = _dot(v, v)[..., None]
        along = (_dot(w, v)[..., None] / np.where(d2 > 0, d2, 1.0)) * v
        return s * along + beta_weight(d2, s) * (w - along)

    def adjoint_geodesic(self, x, y, t, w, tape=None):
        # Closed form of the generic adjoint.  The geodesic runs in the plane of x and
        # û = log_x y / d.  The component a = ⟨w, ġ⟩ of w along the unit velocity
        # ġ = cos(td) û - sin(td) x gets the linear weight and is carried to x (as û) and
        # to y (as cos d û - sin d x); the normal part w - a ġ is unchanged by transport
        # and gets sin(d s)/sin d.  Collecting terms, each result is r w + α û + β x with
        # per-point coefficients -- few full-size array operations.
        x = np.asarray(x, dtype=float)
        w = np.asarray(w, dtype=float)
        if tape is None:
            _, tape = self.geodesic_tape(x, y, t)
        if isinstance(tape, _kernels.KernelTape):
            return _kernels.adjoint(tape, w)
        cos_d, sin_d, d, unit, cos_td, sin_td = tape
        t = self.expand(t)
        a = cos_td * _dot(w, unit)[..., None] - sin_td * _dot(w, x)[..., None]
        r_x = _sin_ratio(sin_d * cos_td - cos_d * sin_td, d, sin_d, 1.0 - t)  # sin(d - td)
        r_y = _sin_ratio(sin_td, d, sin_d, t)
        w_x = r_x * w + (a * (1.0 - t - r_x * cos_td)) * unit + (a * r_x * sin_td) * x
        w_y = (
            r_y * w + (a * (t * cos_d - r_y * cos_td)) * unit + (a * (r_y * sin_td - t * sin_d)) * x
        )
        return w_x, w_y

    def differential_geodesic(self, x, y, t, xi=None, eta=None, rate=None):
        # Closed form of the generic differential (the transpose of adjoint_geodesic), in
        # the plane of x and û = log_x y / d: the components along the geodesic (ξ along û
        # at x, η along ġ(1) = cos d û - sin d x at y) get the linear weights and the
        # normal parts sin(d s)/sin d; transported to g(t) the normal parts are unchanged
        # and the tangential sum rides on ġ(t) = cos(td) û - sin(td) x.  A few array
        # operations instead of a logarithm, two transports and two Jacobi scalings.
        x = np.asarray(x, dtype=float)
        _, _, d, unit = self._frame(x, np.asarray(y, dtype=float))
        t = self.expand(t)
        td = t * d
        cos_td, sin_td = np.cos(td), np.sin(td)
        cos_d, sin_d = np.cos(d), np.sin(d)
        along = np.zeros(d.shape)  # the coefficient of ġ(t)
        normal = np.zeros(np.broadcast_shapes(x.shape, td.shape))
        if xi is not None:
            xi = np.asarray(xi, dtype=float)
            b = _dot(xi, unit)[..., None]
            r_x = _sin_ratio(sin_d * cos_td - cos_d * sin_td, d, sin_d, 1.0 - t)
            along = along + (1.0 - t) * b
            normal = normal + r_x * (xi - b * unit)
        if eta is not None:
            eta = np.asarray(eta, dtype=float)
            end = cos_d * unit - sin_d * x  # ġ(1), the unit velocity at y
            a = _dot(eta, end)[..., None]
            along = along + t * a
            normal = normal + _sin_ratio(sin_td, d, sin_d, t) * (eta - a * end)
        if rate is not None:
            along = along + self.expand(rate) * d
        return normal + along * (cos_td * unit - sin_td * x)

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        err = np.abs(np.sqrt(_dot(x, x)) - 1.0)
        if np.any(err > atol):
            raise ValueError(
                f"{self!r}: points must have unit norm (largest deviation {np.max(err):.3g})"
            )
        return x

    def project(self, x: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        norm = np.sqrt(_dot(x, x))[..., None]
        if np.any(norm == 0):
            raise ValueError("Sphere.project: the zero vector has no nearest point on the sphere")
        return x / norm

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        return v - _dot(x, v)[..., None] * x

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        size = (size,) if np.isscalar(size) else tuple(size)
        return self.project(rng.standard_normal(size + self.point_shape))

    def __repr__(self) -> str:
        return f"Sphere({self.n})"
