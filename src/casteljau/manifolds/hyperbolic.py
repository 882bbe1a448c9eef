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

    with the distance evaluated as :math:`2\operatorname{arsinh}(\|y - x\|_M / 2)`
    below 1 (accurate for nearby points) and as the ``arcosh`` above.  ``log`` is
    defined everywhere (Hadamard manifold).  Parallel transport along
    :math:`\exp_x(sv)` rotates only the component along :math:`u = v/\|v\|`:
    :math:`u \mapsto \cosh\|v\|\,u + \sinh\|v\|\,x`.  (Accuracy is that of the
    model: coordinates grow like :math:`\cosh r` at distance ``r`` from the origin
    :math:`(1, 0, \dots)`, and distances carry errors of order
    :math:`\varepsilon\cosh^2 r`.)
    The curvature operator :math:`R(\cdot, v)v` has eigenvalue 0 along ``v`` and
    :math:`-\|v\|^2` on its orthogonal complement, so the Jacobi weights are the
    linear one and :math:`\sinh(\|v\| s)/\sinh\|v\|`.
    """

    def __init__(self, n: int = 2):
        from ..validation import check_count

        self.n = check_count("Hyperbolic: n", n, 1)
        self.point_shape = (self.n + 1,)
        self.dim = self.n

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        d = np.sqrt(np.maximum(_minkowski(v, v), 0.0))[..., None]
        # sinh(d)/d with its limit 1 at d = 0
        small = d < 1e-8
        shc = np.where(small, 1.0 + d * d / 6.0, np.sinh(d) / np.where(small, 1.0, d))
        y = np.cosh(d) * x + shc * v
        # re-lift the time coordinate, y_0 = sqrt(1 + |ȳ|²): keeps long descents on the
        # hyperboloid (rescaling by sqrt(-<y, y>) would cancel catastrophically far out)
        return self._lift(y[..., 1:])

    def _frame(self, x: Array, y: Array) -> tuple[Array, Array, Array, Array]:
        """``cosh d``, ``sinh d``, ``d = d(x, y)`` (each ``(..., 1)``), unit ``log_x y / d``."""
        u = self.to_tangent(x, y - x)  # = y - cosh(d) x, Minkowski norm sinh(d)
        nu = np.sqrt(np.maximum(_minkowski(u, u), 0.0))[..., None]
        d = self.dist(x, y)[..., None]
        unit = u / np.where(nu > 1e-300, nu, 1.0)
        return np.cosh(d), np.sinh(d), d, unit

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        _, _, d, unit = self._frame(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return d * unit

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self.geodesic_tape(x, y, t)[0]

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, tuple]:
        r""":math:`\cosh(td)\,x + \sinh(td)\,u` (time coordinate re-lifted, as in ``exp``)."""
        x = np.asarray(x, dtype=float)
        cosh_d, sinh_d, d, unit = self._frame(x, np.asarray(y, dtype=float))
        td = self.expand(t) * d
        cosh_td, sinh_td = np.cosh(td), np.sinh(td)
        point = self._lift((cosh_td * x + sinh_td * unit)[..., 1:])
        return point, (cosh_d, sinh_d, d, unit, cosh_td, sinh_td)

    def adjoint_geodesic(self, x, y, t, w, tape=None):
        r"""Closed form of the generic adjoint (the sphere's, with cosh and sinh).

        The geodesic runs in the plane of ``x`` and the unit :math:`u = \log_x y/d`.
        The component :math:`a = \langle w, \dot g\rangle` along the unit velocity
        :math:`\dot g = \sinh(td)\,x + \cosh(td)\,u` gets the linear weights and is
        carried to ``x`` (as ``u``) and to ``y`` (as :math:`\sinh d\,x + \cosh d\,u`);
        the normal part :math:`w - a\dot g` is unchanged by transport and gets
        :math:`\sinh(ds)/\sinh d`, ``s = 1 - t``, resp. ``t``.
        """
        x = np.asarray(x, dtype=float)
        w = np.asarray(w, dtype=float)
        if tape is None:
            _, tape = self.geodesic_tape(x, y, t)
        cosh_d, sinh_d, d, unit, cosh_td, sinh_td = tape
        t = self.expand(t)
        a = sinh_td * _minkowski(w, x)[..., None] + cosh_td * _minkowski(w, unit)[..., None]
        r_x = _sinh_ratio(sinh_d * cosh_td - cosh_d * sinh_td, d, sinh_d, 1.0 - t)
        r_y = _sinh_ratio(sinh_td, d, sinh_d, t)
        w_x = r_x * w + (a * (1.0 - t - r_x * cosh_td)) * unit - (a * r_x * sinh_td) * x
        w_y = (
            r_y * w
            + (a * (t * cosh_d - r_y * cosh_td)) * unit
            + (a * (t * sinh_d - r_y * sinh_td)) * x
        )
        return w_x, w_y

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return _minkowski(u, v)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        diff = y - x
        near = 2.0 * np.arcsinh(0.5 * np.sqrt(np.maximum(_minkowski(diff, diff), 0.0)))
        # far apart, |y - x|_M cancels; arcosh(-<x, y>) is accurate there
        far = np.arccosh(np.maximum(-_minkowski(x, y), 1.0))
        return np.where(near < 1.0, near, far)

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
        d = np.sqrt(np.maximum(_minkowski(v, v), 0.0))[..., None]
        unit = v / np.where(d > 0, d, 1.0)
        return w + _minkowski(w, unit)[..., None] * ((np.cosh(d) - 1.0) * unit + np.sinh(d) * x)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        s = self.expand(s)
        d2 = np.maximum(_minkowski(v, v), 0.0)[..., None]
        along = (_minkowski(w, v)[..., None] / np.where(d2 > 0, d2, 1.0)) * v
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
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        return v + _minkowski(x, v)[..., None] * x

    @staticmethod
    def _lift(bar: Array) -> Array:
        """The point of the upper sheet with spatial part ``bar``."""
        x0 = np.sqrt(1.0 + np.sum(bar * bar, axis=-1, keepdims=True))
        return np.concatenate([x0, bar], axis=-1)

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        """Spatial part standard normal, lifted to the upper sheet."""
        size = (size,) if np.isscalar(size) else tuple(size)
        return self._lift(rng.standard_normal((*size, self.n)))

    def __repr__(self) -> str:
        return f"Hyperbolic({self.n})"
