"""Hyperbolic space Hⁿ in the hyperboloid model (sectional curvature -1)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold, beta_weight


def _minkowski(a: ArrayLike, b: ArrayLike) -> Array:
    """Minkowski product :math:`-a_0 b_0 + \\sum_{i \\ge 1} a_i b_i` over the last axis."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.sum(a[..., 1:] * b[..., 1:], axis=-1) - a[..., 0] * b[..., 0]


def _tangent_inner(x: Array, u: Array, v: Array) -> Array:
    r""":math:`\langle u, v\rangle_M` of tangent vectors at ``x``, from their spatial parts.

    Tangency fixes the time part, :math:`u_0 = \bar x\cdot\bar u/x_0`, so with
    :math:`\hat x = \bar x/|\bar x|` the product is
    :math:`\bar u_\perp\cdot\bar v_\perp + (\hat x\cdot\bar u)(\hat x\cdot\bar v)/x_0^2`
    (``⊥``: orthogonal to :math:`\hat x`): the radial parts, whose coordinates grow like
    :math:`x_0`, enter divided by :math:`x_0^2` instead of cancelling against the time
    part (a relative error :math:`\varepsilon x_0^2` in :math:`\|v\|^2`, 2e-5 in ``exp``
    7 from the origin).
    """
    xs, us, vs = x[..., 1:], u[..., 1:], v[..., 1:]
    nx2 = np.sum(xs * xs, axis=-1, keepdims=True)
    unit = xs / np.sqrt(np.where(nx2 > 0, nx2, 1.0))
    ur = np.sum(unit * us, axis=-1, keepdims=True)
    vr = np.sum(unit * vs, axis=-1, keepdims=True)
    perp = np.sum((us - ur * unit) * (vs - vr * unit), axis=-1)
    return perp + (ur * vr)[..., 0] / (1.0 + nx2[..., 0])


def _polar_pair(x: Array, y: Array) -> tuple[Array, ...]:
    r"""What the accurate pair formulas of :class:`Hyperbolic` share, from spatial parts:
    ``x0, y0`` (lifted), the radii ``|x̄|, |ȳ|`` (``(..., 1)``), the unit :math:`\hat x`,
    :math:`\hat x - \hat y`, :math:`\sinh(r_x - r_y)`, :math:`|\bar y|^2 - |\bar x|^2`
    and :math:`\bar y - \bar x`."""
    xs, ys = x[..., 1:], y[..., 1:]
    sq_x = np.sum(xs * xs, axis=-1, keepdims=True)
    sq_y = np.sum(ys * ys, axis=-1, keepdims=True)
    x0, y0, nx, ny = np.sqrt(1.0 + sq_x), np.sqrt(1.0 + sq_y), np.sqrt(sq_x), np.sqrt(sq_y)
    step = ys - xs
    radial = np.sum(step * (xs + ys), axis=-1, keepdims=True)  # |ȳ|² - |x̄|², no cancelling
    weight = nx * y0 + ny * x0
    sinh_dr = -radial / np.where(weight > 0, weight, 1.0)
    ux = xs / np.where(nx > 0, nx, 1.0)
    turn = ux - ys / np.where(ny > 0, ny, 1.0)
    return x0, y0, nx, ny, ux, turn, sinh_dr, radial, step


def _sinh_ratio(sinh_ds: Array, d: Array, sinh_d: Array, s: Array) -> Array:
    """``sinh(d s)/sinh(d)`` from its parts, the series ``s (1 + d² (s² - 1)/6)`` at small d."""
    small = d < 1e-6
    return np.where(
        small, s * (1.0 + d * d * (s * s - 1.0) / 6.0), sinh_ds / np.where(small, 1.0, sinh_d)
    )


class Hyperbolic(Manifold):
    r"""Hyperbolic space :math:`\mathbb H^n`, the upper sheet of the hyperboloid.

    Points are :math:`x \in \mathbb R^{n+1}` with :math:`\langle x, x\rangle_M = -1`
    and :math:`x_0 > 0`, where :math:`\langle u, v\rangle_M = -u_0v_0 + \sum_{i\ge1} u_iv_i`
    is the Minkowski product; tangent vectors at ``x`` are the ``v`` with
    :math:`\langle x, v\rangle_M = 0` (shape ``(n + 1,)``), and the metric is the
    Minkowski product restricted to them (positive definite there).  Then

    .. math::

        \exp_x v = \cosh(\|v\|)\,x + \sinh(\|v\|)\,\frac{v}{\|v\|}, \qquad
        \log_x y = \frac{d}{\sinh d}\,\bigl(y - \cosh(d)\,x\bigr), \qquad
        d(x, y) = \operatorname{arcosh}(-\langle x, y\rangle_M),

    with the distance evaluated as :math:`2\operatorname{arsinh}\sqrt{(z - 1)/2}`,
    ``z - 1`` from the spatial parts, a sum of two terms that are never negative
    (:meth:`_frame`).  ``log`` is
    defined everywhere (Hadamard manifold).  Parallel transport along
    :math:`\exp_x(sv)` rotates only the component along :math:`u = v/\|v\|`:
    :math:`u \mapsto \cosh\|v\|\,u + \sinh\|v\|\,x`.  Geodesics, their adjoints
    and transport between points are written as weighted sums of the end points and
    their velocities (:meth:`geodesic_tape`, :meth:`transport`), which cancel nothing
    far from the origin.  (Accuracy is still that of the model: coordinates grow like
    :math:`\cosh r` at distance ``r`` from the origin :math:`(1, 0, \dots)`, a rounding
    of them moves a point by :math:`\varepsilon\cosh r`, and Minkowski products carry
    errors of order :math:`\varepsilon\cosh^2 r`.)
    The curvature operator :math:`R(\cdot, v)v` has eigenvalue 0 along ``v`` and
    :math:`-\|v\|^2` on its orthogonal complement, so the Jacobi weights are the
    linear one and :math:`\sinh(\|v\| s)/\sinh\|v\|`.

    Parameters
    ----------
    n : int
        The dimension (≥ 1): ``Hyperbolic(2)`` is the hyperbolic plane, points in ℝ³.

    Attributes
    ----------
    n : int
        As given.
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

    Examples
    --------
    From the origin :math:`(1, 0, 0)` one unit along the first spatial axis:

    >>> import numpy as np, casteljau
    >>> H2 = casteljau.Hyperbolic(2)
    >>> origin, v = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    >>> x = H2.exp(origin, v)  # (cosh 1, sinh 1, 0)
    >>> np.round(x, 6)
    array([1.543081, 1.175201, 0.      ])
    >>> round(float(H2.dist(origin, x)), 6)
    1.0
    >>> round(float(-x[0] ** 2 + x[1] ** 2 + x[2] ** 2), 6)  # on the hyperboloid
    -1.0
    """

    def __init__(self, n: int = 2):
        from ..validation import check_count

        self.n = check_count("Hyperbolic: n", n, 1)
        self.point_shape = (self.n + 1,)
        self.dim = self.n

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        x, v = np.broadcast_arrays(x, v)
        d = np.sqrt(np.maximum(_tangent_inner(x, v, v), 0.0))[..., None]
        # sinh(d)/d with its limit 1 at d = 0
        small = d < 1e-8
        shc = np.where(small, 1.0 + d * d / 6.0, np.sinh(d) / np.where(small, 1.0, d))
        y = np.cosh(d) * x + shc * v
        # re-lift the time coordinate, y_0 = sqrt(1 + |ȳ|²): keeps long descents on the
        # hyperboloid (rescaling by sqrt(-<y, y>) would cancel catastrophically far out)
        return self._lift(y[..., 1:])

    @staticmethod
    def _frame(x: Array, y: Array, polar: tuple | None = None) -> tuple[Array, Array, Array, Array]:
        r"""``(z - 1, d, sinh d, y - x)`` of every pair (the first three ``(..., 1)``), with
        :math:`z = \cosh d = -\langle x, y\rangle_M`, all from the spatial parts.

        With radii :math:`r_x = \operatorname{arsinh}|\bar x|` and the angle α between
        :math:`\bar x` and :math:`\bar y`,

        .. math::

            z - 1 = \bigl(\cosh(r_x - r_y) - 1\bigr)
                + |\bar x|\,|\bar y|\,\tfrac12|\hat x - \hat y|^2,
            \qquad \sinh(r_x - r_y) = \frac{-(\bar y - \bar x)\cdot(\bar x + \bar y)}
                {|\bar x|\,y_0 + |\bar y|\,x_0},

        a sum of two terms that are never negative, each to a few roundings.  Neither
        :math:`-\langle x, y\rangle_M - 1` (a cancellation of :math:`\varepsilon x_0y_0`)
        nor :math:`\tfrac12\|y - x\|_M^2` (of :math:`\varepsilon|y - x|^2`) keeps its digits
        far from the origin: 7e-11 for points 900 out in the coordinates and 0.9 apart.
        The time part of ``y - x`` is likewise :math:`(\bar y - \bar x)\cdot(\bar x +
        \bar y)/(x_0 + y_0)`, not :math:`y_0 - x_0`.  Then
        :math:`d = 2\operatorname{arsinh}\sqrt{(z-1)/2}` and
        :math:`\sinh d = \sqrt{(z - 1)(z + 1)}`: ``sinh d`` from ``z``, never from the
        Minkowski norm of :math:`y - zx`, whose coordinates far out are of order
        :math:`z\cosh r` (a relative error 1e-9 for points 14 apart, 8 out).
        """
        polar = _polar_pair(x, y) if polar is None else polar  # transport shares it
        x0, y0, nx, ny, _, turn, sinh_dr, radial, step = polar
        along = sinh_dr * sinh_dr / (1.0 + np.sqrt(1.0 + sinh_dr * sinh_dr))
        zm1 = along + 0.5 * nx * ny * np.sum(turn * turn, axis=-1, keepdims=True)
        sinh_d = np.sqrt(zm1) * np.sqrt(zm1 + 2.0)
        # beyond z ~ 1e154 (d ~ 355) squares of coordinates overflow: no number here means
        # anything, so none is returned (NaN, which the objective reports as a breakdown)
        zm1 = np.where(np.isfinite(sinh_d) & (sinh_d < 1e154), zm1, np.nan)
        diff = np.concatenate([radial / (x0 + y0), step], axis=-1)
        return zm1, 2.0 * np.arcsinh(np.sqrt(0.5 * zm1)), sinh_d, diff

    @staticmethod
    def _directions(
        x: Array, y: Array, zm1: Array, sinh_d: Array, diff: Array
    ) -> tuple[Array, Array]:
        r"""The unit velocities of the geodesic at its ends, :math:`(y - zx)/\sinh d` at
        ``x`` and :math:`(zy - x)/\sinh d` at ``y`` (zero for coincident points), written
        with ``diff`` :math:`= y - x` (:meth:`_frame`) and :math:`z - 1` so that nearby
        points cancel nothing."""
        inverse = 1.0 / np.where(sinh_d > 0, sinh_d, np.inf)
        return (diff - zm1 * x) * inverse, (diff + zm1 * y) * inverse

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        zm1, d, sinh_d, diff = self._frame(x, y)
        return d * self._directions(x, y, zm1, sinh_d, diff)[0]

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self.geodesic_tape(x, y, t)[0]

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, tuple]:
        r"""The point :math:`g(t)` (time coordinate re-lifted, as in ``exp``) and, on the
        tape, its unit velocity.

        For ``t`` in [0, 1] the weighted sum of the end points and of their unit
        velocities :math:`u_x, u_y` (:meth:`_directions`),

        .. math::

            g(t) = r_x\,x + r_y\,y, \qquad \dot g(t)/d = r_x\,u_x + r_y\,u_y, \qquad
            r_x = \frac{\sinh((1-t)d)}{\sinh d}, \quad r_y = \frac{\sinh(td)}{\sinh d}:

        both weights are positive and at most 1, so nothing cancels, and ``g(1)`` is ``y``
        to rounding however far apart the points are (``cosh(td) x + sinh(td) u_x`` is off
        by 1.5 in the coordinates at ``t = 1`` for points 14.6 apart, 8 from the origin).
        Beyond an end (extrapolation, as in the C¹ map) the geodesic leaves that end,
        :math:`\cosh\tau\,y + \sinh\tau\,u_y` with :math:`\tau = (t - 1)d` beyond ``y``
        (and likewise before ``x``), where the weights of ``x`` and ``y`` would cancel.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        zm1, d, sinh_d, diff = self._frame(x, y)
        t = self.expand(t)
        td = t * d
        r_x = _sinh_ratio(np.sinh(d - td), d, sinh_d, 1.0 - t)
        r_y = _sinh_ratio(np.sinh(td), d, sinh_d, t)
        u_x, u_y = self._directions(x, y, zm1, sinh_d, diff)
        point, u_p = r_x * x + r_y * y, r_x * u_x + r_y * u_y
        if np.any((t < 0.0) | (t > 1.0)):
            beyond_y = t > 1.0
            tau = np.where(beyond_y, td - d, td)
            end, u_end = np.where(beyond_y, y, x), np.where(beyond_y, u_y, u_x)
            cosh_tau, sinh_tau = np.cosh(tau), np.sinh(tau)
            outside = (t < 0.0) | beyond_y
            point = np.where(outside, cosh_tau * end + sinh_tau * u_end, point)
            u_p = np.where(outside, sinh_tau * end + cosh_tau * u_end, u_p)
        point = self._lift(point[..., 1:])
        return point, (r_x, r_y, u_x, u_y, point, u_p)

    def adjoint_geodesic(self, x, y, t, w, tape=None):
        r"""Closed form of the generic adjoint (the sphere's, with cosh and sinh).

        The geodesic runs in the plane of ``x`` and ``y``.  The component
        :math:`a = \langle w, \dot g\rangle` along the unit velocity :math:`\dot g` at
        :math:`p = g(t)` (:meth:`geodesic_tape`) gets the linear weights and is carried to
        ``x`` and ``y`` as their unit velocities :math:`u_x, u_y`; the normal part ``n``,
        orthogonal to the plane, is unchanged by transport and gets
        :math:`\sinh(ds)/\sinh d`, ``s = 1 - t``, resp. ``t``:

        .. math::

            (D_x g)^*[w] = \frac{\sinh((1-t)d)}{\sinh d}\,n + (1 - t)\,a\,u_x, \qquad
            (D_y g)^*[w] = \frac{\sinh(td)}{\sinh d}\,n + t\,a\,u_y.

        ``n = w - a\dot g`` and ``a`` come from the product of tangent vectors at ``p``
        (:func:`_tangent_inner`), which reads them by their spatial parts: far out the
        Minkowski product of ``w`` and :math:`\dot g` would cancel to
        :math:`\varepsilon|w||p|`, and that rounding of ``a`` times :math:`\dot g` (of the
        size of ``p``) would land in ``n`` (errors of 5e-4 at the coordinates 3600).
        The results are read at ``x`` and ``y`` by their spatial parts (``to_tangent``).
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        w = np.asarray(w, dtype=float)
        if tape is None:
            _, tape = self.geodesic_tape(x, y, t)
        r_x, r_y, u_x, u_y, p, u_p = tape
        t = self.expand(t)
        a = _tangent_inner(*np.broadcast_arrays(p, w, u_p))[..., None]
        normal = w - a * u_p
        w_x = self.to_tangent(x, r_x * normal + (a * (1.0 - t)) * u_x)
        return w_x, self.to_tangent(y, r_y * normal + (a * t) * u_y)

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        """The Minkowski product of tangent vectors at ``x`` (:func:`_tangent_inner`)."""
        x, u, v = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, u, v)))
        return _tangent_inner(x, u, v)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        r""":math:`2\operatorname{arsinh}\sqrt{(z - 1)/2}`, ``z - 1`` as in :meth:`_frame`."""
        return self._frame(np.asarray(x, dtype=float), np.asarray(y, dtype=float))[1][..., 0]

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        r"""Parallel transport along the geodesic from ``x`` to ``y``:
        :math:`w + \frac{\langle y, w\rangle_M}{1 - \langle x, y\rangle_M}\,(x + y)`.

        Transport along a geodesic moves only the plane of ``x`` and ``y``, and in it sends
        the unit velocity :math:`u_x` at ``x`` to that at ``y``: with
        :math:`a = \langle w, u_x\rangle`, the result is :math:`(w - a u_x) + a u_y`, the
        same as the closed form since :math:`\langle y, w\rangle_M = a\sinh d` and
        :math:`u_y - u_x = (z - 1)(x + y)/\sinh d`.  The unit velocities are those of
        :meth:`_directions`, not a normalised logarithm, which cancels far out (an error of
        20 for unit ``w`` at points 7 from the origin and 13.7 apart), and ``a`` is a
        product of tangent vectors at ``x`` (:func:`_tangent_inner`).
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        w = np.asarray(w, dtype=float)
        x, y, w = np.broadcast_arrays(x, y, w)
        polar = _polar_pair(x, y)
        zm1, _, sinh_d, diff = self._frame(x, y, polar)
        u_x, u_y = self._directions(x, y, zm1, sinh_d, diff)
        along = self._along_direction(w, sinh_d, polar)
        # the normal part, then the part along the geodesic: w + a (u_y - u_x) in that
        # order, since u_y - u_x = (z - 1)(x + y)/sinh d is large where both are
        return self.to_tangent(y, (w - along * u_x) + along * u_y)

    @staticmethod
    def _along_direction(w: Array, sinh_d: Array, polar: tuple) -> Array:
        r""":math:`\langle w, u_x\rangle` for ``w`` tangent at ``x`` and :math:`u_x` the unit
        velocity towards ``y`` (``(..., 1)``), without forming :math:`u_x`; ``polar`` is
        :func:`_polar_pair` of ``(x, y)``.

        Far out, :math:`u_x = (y - zx)/\sinh d` is mostly radial and its part orthogonal
        to :math:`\hat x` is :math:`\bar y_\perp/\sinh d`, small beside its rounding
        :math:`\varepsilon|u_x|`.  Written out, with :math:`\bar y_\perp =
        |\bar y|\,((\hat x\cdot t)\hat x - t)`, :math:`t = \hat x - \hat y`,

        .. math::

            \sinh d\,\langle w, u_x\rangle = \bar w_\perp\cdot\bar y_\perp
                - \frac{\hat x\cdot\bar w}{x_0}\Bigl(\sinh(r_x - r_y)
                + |\bar y|\,x_0\,\tfrac12|t|^2\Bigr).
        """
        x0, _, _, ny, ux, turn, sinh_dr, _, _ = polar
        ws = w[..., 1:]
        w_radial = np.sum(ux * ws, axis=-1, keepdims=True)
        y_perp = ny * (np.sum(ux * turn, axis=-1, keepdims=True) * ux - turn)
        perp = np.sum((ws - w_radial * ux) * y_perp, axis=-1, keepdims=True)
        half_turn = 0.5 * np.sum(turn * turn, axis=-1, keepdims=True)
        radial = -(w_radial / x0) * (sinh_dr + ny * x0 * half_turn)
        return (perp + radial) / np.where(sinh_d > 0, sinh_d, np.inf)

    def vector_transport(
        self, x: ArrayLike, y: ArrayLike, w: ArrayLike, *, ambient: bool = False
    ) -> Array:
        r"""Parallel transport: defined for any two points (no cut locus), and isometric.

        The projection would not do: the Minkowski projection onto a far-away tangent
        space stretches vectors by about :math:`\cosh d(x, y)`.  It maps :math:`T_x` onto
        :math:`T_y` already: ``ambient`` changes nothing.
        """
        return self.transport(x, y, w)

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        x, v, w = np.broadcast_arrays(x, v, w)
        d = np.sqrt(np.maximum(_tangent_inner(x, v, v), 0.0))[..., None]
        unit = v / np.where(d > 0, d, 1.0)
        along = _tangent_inner(x, w, unit)[..., None]
        return w + along * ((np.cosh(d) - 1.0) * unit + np.sinh(d) * x)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        x, v, w = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, v, w)))
        s = self.expand(s)
        d2 = np.maximum(_tangent_inner(x, v, v), 0.0)[..., None]
        along = (_tangent_inner(x, w, v)[..., None] / np.where(d2 > 0, d2, 1.0)) * v
        return s * along + beta_weight(-d2, s) * (w - along)

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        # rounding in <x, x> grows with |x|², so the tolerance does too
        scale = np.maximum(1.0, np.sum(x * x, axis=-1))
        err = np.abs(_minkowski(x, x) + 1.0) / scale
        if np.any(err > atol):
            raise ValueError(
                f"{self!r}: points must satisfy <x, x>_M = -1 "
                f"(largest relative deviation {np.max(err):.3g})"
            )
        if np.any(x[..., 0] <= 0):
            raise ValueError(f"{self!r}: points must lie on the upper sheet (x_0 > 0)")
        return x

    def project(self, x: ArrayLike) -> Array:
        r"""The Euclidean-nearest point of the upper sheet.

        The nearest point has its spatial part along that of ``x``,
        :math:`(\sqrt{1 + r^2}, r\,\bar x/|\bar x|)`, where ``r`` is the unique root of
        :math:`h(r) = 2r - |\bar x| - x_0 r/\sqrt{1 + r^2}` on
        :math:`[0, |\bar x| + |x_0| + 1]` (``h`` is increasing, or convex with
        :math:`h(0) \le 0`), found by bisection.  If :math:`\bar x = 0` and
        :math:`x_0 > 2` the nearest points form a sphere; the one along the first
        spatial axis is returned.  Points already on the sheet to rounding are just
        re-lifted.
        """
        x = np.asarray(x, dtype=float)
        x0 = x[..., 0]
        bar = x[..., 1:]
        sq = np.sum(bar * bar, axis=-1)
        if np.all((x0 > 0) & (np.abs(sq - x0 * x0 + 1.0) <= 1e-12 * (1.0 + x0 * x0))):
            # on the sheet to rounding already (the usual case, e.g. the C¹ chain): the
            # nearest point is the lift, to that same rounding -- no bisection needed
            return self._lift(bar)
        r0 = np.sqrt(sq)
        lo = np.zeros_like(r0)
        hi = r0 + np.abs(x0) + 1.0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            below = 2.0 * mid - r0 - x0 * mid / np.sqrt(1.0 + mid * mid) <= 0
            lo = np.where(below, mid, lo)
            hi = np.where(below, hi, mid)
        r = 0.5 * (lo + hi)
        axis = np.zeros_like(bar)
        axis[..., 0] = 1.0
        direction = np.where(r0[..., None] > 0, bar / np.where(r0 > 0, r0, 1.0)[..., None], axis)
        return self._lift(r[..., None] * direction)

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        r"""The tangent vector at ``x`` with the spatial part of ``v``: time part
        :math:`\bar x\cdot\bar v/x_0`.

        A projection onto :math:`T_x` along the time axis, not the Minkowski-orthogonal
        :math:`v + \langle x, v\rangle_M x`: that one turns a rounding δ of ``v`` into
        :math:`\langle x, \delta\rangle_M x`, of order :math:`\varepsilon|v|x_0^2` far out,
        while every product here (:func:`_tangent_inner`) reads tangent vectors by their
        spatial parts alone.
        """
        x, v = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(v, dtype=float))
        xs, vs = x[..., 1:], v[..., 1:]
        x0 = np.sqrt(1.0 + np.sum(xs * xs, axis=-1, keepdims=True))
        return np.concatenate([np.sum(xs * vs, axis=-1, keepdims=True) / x0, vs], axis=-1)

    @staticmethod
    def _lift(bar: Array) -> Array:
        """The point of the upper sheet with spatial part ``bar``."""
        x0 = np.sqrt(1.0 + np.sum(bar * bar, axis=-1, keepdims=True))
        return np.concatenate([x0, bar], axis=-1)

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        """Spatial part standard normal, lifted to the upper sheet."""
        size = (size,) if np.isscalar(size) else tuple(size)
        return self._lift(rng.standard_normal((*size, self.n)))

    def random_tangent(self, x: ArrayLike, rng: np.random.Generator) -> Array:
        """A standard normal tangent vector at the origin, transported to ``x``: isotropic
        in :math:`T_x` (a projected ambient Gaussian is not: far out its directions
        depend on the projection, radial for the Minkowski one, angular for ``to_tangent``)."""
        x = np.asarray(x, dtype=float)
        origin = np.zeros(x.shape)
        origin[..., 0] = 1.0
        at_origin = np.concatenate(
            [np.zeros((*x.shape[:-1], 1)), rng.standard_normal((*x.shape[:-1], self.n))], axis=-1
        )
        return self.transport(origin, x, at_origin)

    def __repr__(self) -> str:
        return f"Hyperbolic({self.n})"
