r"""The discrete acceleration: where the curve is sampled, and its sum of second differences.

Every rule here is a sum of weighted *second differences*, stencils of three curve points
:math:`(B(s - \delta), B(s), B(s + \delta))`,

.. math::

    A(\mathbf b) = \sum_j \omega_j\,
        d\big(\operatorname{mid}(B(s_j - \delta_j), B(s_j + \delta_j)),\, B(s_j)\big)^2,

with :math:`\operatorname{mid}` the geodesic midpoint.  On ℝⁿ,
:math:`\operatorname{mid} - B(s) = \tfrac{\delta^2}{2} B''(s)
+ \tfrac{\delta^4}{24}B''''(s) + \dots`,
so with :math:`\omega_j = c_j/\delta_j^4` the sum is
:math:`\tfrac14\sum_j c_j\|B''(s_j)\|^2`: a quadrature of :math:`\tfrac14\int\|B''\|^2`.  As in
the paper's printed numbers (and the public Julia port) there is **no factor 2** inside
the distance, although eq. (6) writes :math:`d_2 = 2d(c, y)`: :math:`A \approx
\tfrac14\int\|\ddot{\mathbf B}\|^2`, and on ℝⁿ the optimum is the natural cubic smoothing
spline of ``scipy.interpolate.make_smoothing_spline`` with ``lam = 1/(2λ)``.

Two rules (:class:`AccelerationRule`):

**Per segment** (the default, :meth:`AccelerationRule.per_segment`).  Each segment
:math:`[t_i, t_{i+1}]` of length :math:`h_i` is cut into ``panels`` equal panels of length
:math:`\ell = h_i/\text{panels}`; each panel gets the :math:`q = \max(K - 1, 1)` Gauss–Legendre
nodes :math:`s = t + \ell x_k` (``x_k`` on [0, 1], weights :math:`c_k` summing to 1) of a
degree-``K`` curve, and each node a stencil of half-width
:math:`\delta = \tfrac12 \ell\, x_1` (half the distance of the first node to the panel's
end), so that every stencil lies inside its segment, where the curve is smooth.  The
weights are :math:`\omega = \ell c_k/\delta^4`.

* *Exact on ℝⁿ for degree ≤ 3*: a cubic's second difference is exactly
  :math:`\tfrac{\delta^2}2B''(s)` (the :math:`\delta^4` term needs :math:`B''''`), and
  :math:`q` Gauss nodes integrate the quadratic :math:`\|B''\|^2` exactly.  So the
  optimum is the natural cubic smoothing spline (fitting) or the natural cubic spline
  (interpolation) at *any* spacing of the times, with knots at the data.  For degree
  ``K > 3`` the :math:`\delta^4 B''''` term remains: a relative error
  :math:`O(\delta^2) = O((h/\text{panels})^2)`.
* *On a manifold*, :math:`\log_{B(s)}\operatorname{mid} = \tfrac{\delta^2}2\nabla_t\dot B
  + O(\delta^4)`, the remainder carrying the curvature and the third covariant
  derivative, and the Gauss rule of the smooth integrand :math:`\|\nabla_t\dot B\|^2`
  errs by :math:`O(\ell^{2q})`.  The discrete :math:`A` is therefore a second-order
  approximation of :math:`\tfrac14\int\|\nabla_t\dot B\|^2`: its relative error falls as
  :math:`\text{panels}^{-2}` (``tests/test_discretisation.py``: on a fitted curve of S²
  with speed about 1.2 and segments 0.3 long, 9.0e-4, 2.2e-4, 5.5e-5 and 1.4e-5 at 1, 2, 4
  and 8 panels, against 400 panels).
* The work is :math:`3q\cdot\text{panels}` evaluations per segment: it grows with the
  segments, and no segment, however short, goes unpenalised.

**Uniform grid** (the paper's, :meth:`AccelerationRule.uniform`, ``samples=N``):
:math:`N` equispaced samples :math:`s_j = t_0 + j\Delta s` over the whole domain, endpoints
included, the stencils the consecutive triples and :math:`\omega = 1/\Delta s^3`
(:math:`\delta = \Delta s`, :math:`c = \Delta s`): the paper's eq. (7), which reproduces its
printed numbers.  A segment shorter than :math:`\Delta s` may contain no sample and is
then not penalised, so this rule is for reproduction, not for uneven times.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .manifolds.base import Array, Manifold, adjoint_with_tape

#: Panels per segment of the default rule.
DEFAULT_PANELS = 1

#: Half-width of a stencil, as a fraction of the distance of the first Gauss node to the
#: end of its panel: a stencil inside the panel, and second differences far above rounding.
STENCIL_FRACTION = 0.5


def second_differences(
    manifold: Manifold,
    left: Array,
    centre: Array,
    right: Array,
    weight: Array,
    gradient: bool = False,
) -> tuple[float, tuple[Array, Array, Array] | None]:
    r"""``(A, grads)``: the weighted sum of squared second differences and its gradient.

    :math:`A = \sum_j \omega_j\, d(\operatorname{mid}(l_j, r_j), c_j)^2` for stencils of
    points ``left``, ``centre``, ``right`` (each ``(J, *point_shape)``) and weights
    ``weight`` ``(J,)``; ``grads`` is ``None`` unless ``gradient``, else the gradients with
    respect to the three arrays, ``(g_left, g_centre, g_right)``.

    The manifold's compiled pass where it has one
    (:meth:`~casteljau.manifolds.Manifold.fused_second_differences`), else composed here
    from its maps.
    """
    fused = manifold.fused_second_differences(left, centre, right, weight, gradient)
    if fused is not None:
        return fused
    mid, tape = manifold.geodesic_tape(left, right, 0.5)
    residual = manifold.log(centre, mid)  # d(mid, c) = ‖residual‖
    value = float(np.sum(weight * manifold.inner(centre, residual, residual)))
    if not gradient:
        return value, None
    # grad of d² is -2 log
    scale = manifold.expand(2.0 * np.asarray(weight, dtype=float))
    # The cotangent at the midpoint is -scale·log_mid(c), the residual carried along its own
    # geodesic.  Computing it by transport from the residual, rather than by a second log,
    # keeps the two ends of every term consistent: their rounding errors (absolute, O(ε))
    # then cancel in the second-difference structure instead of being amplified by 1/δ⁴.
    w_mid = scale * manifold.transport(centre, mid, residual)
    w_left, w_right = adjoint_with_tape(manifold, left, right, 0.5, w_mid, tape)
    return value, (w_left, -scale * residual, w_right)


@functools.lru_cache(maxsize=16)
def _gauss_on_unit_interval(q: int) -> tuple[Array, Array]:
    """Gauss–Legendre nodes and weights on [0, 1] (computed once per order: every problem
    asks, and ``leggauss`` costs as much as the rest of the rule)."""
    nodes, weights = np.polynomial.legendre.leggauss(q)
    nodes, weights = 0.5 * (nodes + 1.0), 0.5 * weights
    nodes.flags.writeable = weights.flags.writeable = False
    return nodes, weights


@dataclass(frozen=True)
class AccelerationRule:
    r"""Where the discrete acceleration samples a curve, and the weight of each stencil.

    ``times`` ``(S,)`` are the evaluation times (relative to the knots' origin); the
    stencils are the rows ``left``, ``centre`` and ``right`` of the evaluated points (three
    slices of the ``S`` evaluations) with weights ``weight``.  Build one with
    :meth:`per_segment` (the default) or :meth:`uniform` (the paper's grid); see the
    module docstring for both.
    """

    times: Array
    left: slice
    centre: slice
    right: slice
    weight: Array
    #: ``N`` for the paper's uniform grid, ``None`` for the per-segment rule
    samples: int | None = None
    #: panels per segment of the per-segment rule
    panels: int | None = None

    @classmethod
    def uniform(cls, knots: Array, samples: int) -> AccelerationRule:
        """The paper's ``samples`` equispaced times over ``[knots[0], knots[-1]]``."""
        n = int(samples)
        times = np.linspace(knots[0], knots[-1], n)
        step = float(times[1] - times[0])
        weight = np.full(n - 2, 1.0 / step**3)
        return cls(times, slice(0, n - 2), slice(1, n - 1), slice(2, n), weight, samples=n)

    @classmethod
    def per_segment(
        cls, knots: Array, degree: int, panels: int = DEFAULT_PANELS
    ) -> AccelerationRule:
        """Gauss–Legendre stencils inside every segment (module docstring)."""
        knots = np.asarray(knots, dtype=float)
        q = max(int(degree) - 1, 1)
        nodes, node_weights = _gauss_on_unit_interval(q)
        delta = STENCIL_FRACTION * float(nodes[0])
        panels = int(panels)
        h = np.diff(knots)
        length = np.repeat(h / panels, panels)  # every panel, in order
        start = (knots[:-1, None] + h[:, None] * np.arange(panels) / panels).ravel()
        centre = (start[:, None] + length[:, None] * nodes).ravel()
        half = np.repeat(length * delta, q)
        with np.errstate(over="ignore", divide="ignore"):  # the problem checks them
            weight = np.repeat(length, q) * np.tile(node_weights, len(length)) / half**4
        times = np.concatenate([centre - half, centre, centre + half])
        count = len(centre)
        return cls(
            times,
            slice(0, count),
            slice(count, 2 * count),
            slice(2 * count, 3 * count),
            weight,
            panels=panels,
        )

    @property
    def count(self) -> int:
        """Number of stencils."""
        return len(self.weight)

    def value_and_gradient(
        self, manifold: Manifold, points: Array, gradient: bool = False
    ) -> tuple[float, Array | None]:
        """``(A, grad)`` of the curve's points at :attr:`times`; ``grad`` w.r.t. those points."""
        value, parts = second_differences(
            manifold,
            points[self.left],
            points[self.centre],
            points[self.right],
            self.weight,
            gradient,
        )
        if parts is None:
            return value, None
        grad = np.zeros(points.shape)
        for where, part in zip((self.left, self.centre, self.right), parts, strict=True):
            grad[where] += part
        return value, grad
