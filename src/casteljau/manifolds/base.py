"""The manifold interface every algorithm in casteljau is written against.

Points are arrays of shape ``point_shape``; every method is batched over any
number of leading axes, so a stack of points has shape ``(..., *point_shape)``.
Tangent vectors have the shape of points.  Nothing outside ``casteljau.manifolds``
may know which manifold it is working on.

A manifold supplies five pieces of geometry (``exp``, ``log``, ``inner``,
``transport_direction`` and ``jacobi_scale``); the geodesic, the distance, the
transport between two points and -- the one place where curvature enters --
the adjoint differentials of a geodesic (paper, section 4.2) are written once,
here, in terms of them.  A manifold may override any of them with a faster
closed form.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def beta_weight(kappa: Array, s: ArrayLike) -> Array:
    r"""Jacobi-field weight of one curvature eigen-direction (the paper's equation (11)).

    For a geodesic of length :math:`L` and an eigenvalue :math:`\kappa` of the
    curvature operator :math:`R(\cdot, \dot g)\dot g` (unit speed), let
    :math:`K = \kappa L^2` (the eigenvalue for the speed-:math:`L` velocity).
    The weight of the Jacobi field vanishing at the far end, at the fraction
    ``s`` of the way from that far end, is

    .. math::

        \beta(K, s) = \begin{cases}
            \sin(\sqrt{K}\,s) / \sin(\sqrt{K})    & K > 0, \\
            s                                        & K = 0, \\
            \sinh(\sqrt{-K}\,s) / \sinh(\sqrt{-K}) & K < 0.
        \end{cases}

    The start-point differential of :math:`g(t; x, y)` uses ``s = 1 - t``, the
    end-point differential ``s = t``.  ``s`` may lie outside [0, 1]
    (extrapolation, e.g. the C¹ map at ``t = 2``).  Small :math:`|K|` use the
    series :math:`s\,(1 - K (s^2 - 1)/6)`, so coincident points give the
    Euclidean weight ``s`` and never NaN.

    Parameters
    ----------
    kappa : array_like
        The eigenvalues :math:`K` (for the velocity of the whole geodesic).
    s : float or array_like
        The fractions, broadcast against ``kappa``.

    Returns
    -------
    ndarray
        :math:`\beta(K, s)`, broadcast shape.

    See Also
    --------
    Manifold.adjoint_geodesic : Where the weights enter the gradient.

    Examples
    --------
    Flat, positively curved (a quarter circle, :math:`K = (\pi/2)^2`) and negatively
    curved directions, half-way:

    >>> import numpy as np, casteljau
    >>> casteljau.beta_weight(np.array([0.0, (np.pi / 2) ** 2, -1.0]), 0.5).round(6)
    array([0.5     , 0.707107, 0.443409])
    """
    kappa = np.asarray(kappa, dtype=float)
    s = np.asarray(s, dtype=float)
    small = np.abs(kappa) < 1e-8
    root = np.sqrt(np.abs(np.where(small, 1.0, kappa)))
    with np.errstate(over="ignore", invalid="ignore"):
        positive = np.sin(root * s) / np.sin(root)
        negative = np.sinh(root * s) / np.sinh(root)
    series = s * (1.0 - kappa * (s * s - 1.0) / 6.0)
    return np.where(small, series, np.where(kappa > 0, positive, negative))


def adjoint_with_tape(manifold: Manifold, x, y, t, w, tape: object) -> tuple[Array, Array]:
    """``manifold.adjoint_geodesic`` with the forward tape, passed only when there is one.

    A manifold whose :meth:`Manifold.geodesic_tape` returns no tape (``None``) need not
    accept the ``tape`` argument at all.
    """
    if tape is None:
        return manifold.adjoint_geodesic(x, y, t, w)
    return manifold.adjoint_geodesic(x, y, t, w, tape=tape)


class Manifold(ABC):
    r"""A Riemannian manifold, batched over leading axes.

    The interface every algorithm of the package is written against: points are
    arrays of shape ``point_shape`` and tangent vectors arrays of the same shape (in
    each manifold's representation), and every map is batched over leading axes (a
    stack of points of shape ``(..., *point_shape)`` gives one result per point,
    broadcast NumPy-style).  From the exponential and logarithmic maps and the metric
    come the geodesic, the distance and the norm,

    .. math::

        g(t; x, y) = \exp_x\bigl(t\log_x y\bigr), \qquad
        d(x, y) = \|\log_x y\|_x, \qquad \|v\|_x = \sqrt{\langle v, v\rangle_x},

    :math:`g(0) = x`, :math:`g(1) = y`, any real ``t`` allowed (``t > 1`` extrapolates).
    The adjoint differentials of the geodesic (the gradient of the fit, paper,
    section 4.2) come from parallel transport and the Jacobi weights of the
    curvature operator (:func:`beta_weight`).

    Subclasses set ``point_shape`` and ``dim`` and implement ``exp``, ``log``,
    ``inner``, ``transport_direction``, ``jacobi_scale``, ``check_point``,
    ``project``, ``to_tangent`` and ``random_point``.

    Attributes
    ----------
    point_shape : tuple of int
        Shape of one point (and of one tangent vector).
    dim : int
        Dimension of the manifold.
    ndim : int
        ``len(point_shape)``: the trailing axes a point occupies.
    ambient_metric : float or None
        ``c`` when the metric is ``c`` times the ambient inner product everywhere.

    See Also
    --------
    Sphere, Euclidean, Rotations, SpecialEuclidean, SPD, Grassmann, Hyperbolic,
    Product, Power : The manifolds provided.

    Examples
    --------
    The maps of the sphere :math:`\mathbb S^2`, from the north pole to a point on
    the equator, a quarter of a great circle away:

    >>> import numpy as np, casteljau
    >>> S2 = casteljau.Sphere(2)
    >>> S2.point_shape, S2.dim
    ((3,), 2)
    >>> north, east = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    >>> v = S2.log(north, east)
    >>> v
    array([1.57079633, 0.        , 0.        ])
    >>> bool(np.allclose(S2.exp(north, v), east))
    True
    >>> round(float(S2.dist(north, east)), 6)  # π/2
    1.570796
    >>> S2.geodesic(north, east, 0.5)
    array([0.70710678, 0.        , 0.70710678])

    Every map is batched: two points against one give two distances.

    >>> S2.dist(np.array([north, east]), east)
    array([1.57079633, 0.        ])
    """

    point_shape: tuple[int, ...]
    dim: int
    #: ``c`` when the metric is ``c`` times the ambient (Frobenius) inner product at every
    #: point, :math:`\langle u, v\rangle_x = c\sum u v`; ``None`` when it depends on the
    #: point.  Lets a power manifold take a solver's inner products in one ``vdot``.
    ambient_metric: float | None = None

    # -- geometry a manifold must supply --------------------------------------

    @abstractmethod
    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        """Exponential map :math:`\\exp_x v`.

        The end point at time 1 of the geodesic that starts at ``x`` with velocity ``v``.

        Parameters
        ----------
        x : array_like, shape ``(..., *point_shape)``
            Base points.
        v : array_like, shape ``(..., *point_shape)``
            Tangent vectors at ``x``.

        Returns
        -------
        ndarray
            Points, shape of ``x`` and ``v`` broadcast.
        """

    @abstractmethod
    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Logarithmic map :math:`\\log_x y`; raises ``ValueError`` where it is undefined.

        The inverse of :meth:`exp`: the initial velocity at ``x`` of the shortest
        geodesic that reaches ``y`` at time 1, so that :math:`\\|\\log_x y\\|_x = d(x, y)`.

        Parameters
        ----------
        x, y : array_like, shape ``(..., *point_shape)``
            Points, broadcast against each other.

        Returns
        -------
        ndarray
            Tangent vectors at ``x``.

        Raises
        ------
        ValueError
            Where ``y`` is in the cut locus of ``x`` (antipodal points on the sphere, a
            rotation by π on SO(n), ...): the shortest geodesic is not unique there.
        """

    @abstractmethod
    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        """Riemannian inner product :math:`\\langle u, v\\rangle_x`, one value per point.

        Parameters
        ----------
        x : array_like, shape ``(..., *point_shape)``
            Base points.
        u, v : array_like, shape ``(..., *point_shape)``
            Tangent vectors at ``x``.

        Returns
        -------
        ndarray
            One inner product per point, shape ``(...)``.
        """

    @abstractmethod
    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        """Parallel transport of ``w`` along :math:`s \\mapsto \\exp_x(s v)`, s from 0 to 1."""

    @abstractmethod
    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        r"""Apply the Jacobi weights to ``w`` in the curvature eigenbasis.

        With :math:`\{\xi_\ell\}` an orthonormal eigenbasis of :math:`T_x\mathcal M` for
        :math:`R(\cdot, v)v` with eigenvalues :math:`K_\ell`, return
        :math:`\sum_\ell \beta(K_\ell, s)\langle w, \xi_\ell\rangle_x\,\xi_\ell`
        (see :func:`beta_weight`).  ``s`` is broadcast against the batch shape.
        """

    @abstractmethod
    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        """Return ``x`` as a float array, or raise ``ValueError`` saying why it is not a point.

        Parameters
        ----------
        x : array_like, shape ``(..., *point_shape)``
            Candidate points.
        atol : float
            Tolerance of the defining equations (unit norm, orthogonality, ...).

        Returns
        -------
        ndarray
            ``x`` as floats.

        Raises
        ------
        ValueError
            For the wrong trailing shape, NaN or inf, or a point off the manifold.
        """

    @abstractmethod
    def project(self, x: ArrayLike) -> Array:
        """The nearest point of the manifold to an ambient array.

        Parameters
        ----------
        x : array_like, shape ``(..., *point_shape)``
            Arrays near the manifold.

        Returns
        -------
        ndarray
            Points of the manifold.
        """

    @abstractmethod
    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        """Orthogonal projection of an ambient array onto :math:`T_x\\mathcal M`.

        Parameters
        ----------
        x : array_like, shape ``(..., *point_shape)``
            Base points.
        v : array_like, shape ``(..., *point_shape)``
            Ambient arrays.

        Returns
        -------
        ndarray
            Tangent vectors at ``x``.
        """

    @abstractmethod
    def random_point(self, rng: np.random.Generator, size: int | tuple[int, ...] = ()) -> Array:
        """Random points, shape ``(*size, *point_shape)``.

        Parameters
        ----------
        rng : numpy.random.Generator
            The source of randomness (``numpy.random.default_rng(seed)``).
        size : int or tuple of int
            Batch shape; default one point.

        Returns
        -------
        ndarray
            Points, shape ``(*size, *point_shape)``.
        """

    # -- derived, written once -------------------------------------------------

    @property
    def ndim(self) -> int:
        """Number of trailing axes a point occupies."""
        return len(self.point_shape)

    def batch_shape(self, x: ArrayLike) -> tuple[int, ...]:
        """Leading (batch) axes of a stack of points."""
        shape = np.shape(x)
        return shape[: len(shape) - self.ndim]

    def expand(self, t: ArrayLike) -> Array:
        """Append ``ndim`` singleton axes so a per-point scalar broadcasts against points."""
        t = np.asarray(t, dtype=float)
        return t.reshape(t.shape + (1,) * self.ndim)

    def norm(self, x: ArrayLike, v: ArrayLike) -> Array:
        """Norm :math:`\\|v\\|_x = \\sqrt{\\langle v, v\\rangle_x}`, one value per point.

        Parameters
        ----------
        x : array_like, shape ``(..., *point_shape)``
            Base points.
        v : array_like, shape ``(..., *point_shape)``
            Tangent vectors at ``x``.

        Returns
        -------
        ndarray
            Norms, shape ``(...)``.
        """
        return np.sqrt(np.maximum(self.inner(x, v, v), 0.0))

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        """Geodesic distance :math:`d(x, y) = \\|\\log_x y\\|_x`.

        Manifolds override it with a closed form that is accurate at small and large
        distances and defined also where ``log`` is not (e.g. antipodal points).

        Parameters
        ----------
        x, y : array_like, shape ``(..., *point_shape)``
            Points, broadcast against each other.

        Returns
        -------
        ndarray
            Distances, shape ``(...)``.
        """
        return self.norm(x, self.log(x, y))

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        """Point :math:`g(t; x, y) = \\exp_x(t \\log_x y)`; ``t`` any real, broadcast per point.

        Parameters
        ----------
        x, y : array_like, shape ``(..., *point_shape)``
            Start and end points (:math:`g(0) = x`, :math:`g(1) = y`).
        t : float or array_like, shape ``(...)``
            Times; outside [0, 1] the geodesic is extended.

        Returns
        -------
        ndarray
            Points, shape ``(..., *point_shape)``.

        Raises
        ------
        ValueError
            Where ``log`` is undefined (``y`` in the cut locus of ``x``).
        """
        return self.exp(x, self.expand(t) * self.log(x, y))

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, object]:
        """:meth:`geodesic` and a *tape*: whatever :meth:`adjoint_geodesic` can reuse.

        The De Casteljau tree keeps the tapes of its forward pass for the backward
        pass.  The default tape is ``None`` (nothing reused); a manifold with a
        cheaper adjoint given the forward quantities returns them here.
        """
        return self.geodesic(x, y, t), None

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        """Parallel transport of ``w`` from :math:`T_x` to :math:`T_y` along the geodesic.

        An isometry :math:`T_x\\mathcal M \\to T_y\\mathcal M` along the shortest
        geodesic from ``x`` to ``y``.

        Parameters
        ----------
        x, y : array_like, shape ``(..., *point_shape)``
            Start and end points.
        w : array_like, shape ``(..., *point_shape)``
            Tangent vectors at ``x``.

        Returns
        -------
        ndarray
            Tangent vectors at ``y``.
        """
        return self.transport_direction(x, self.log(x, y), w)

    def vector_transport(
        self, x: ArrayLike, y: ArrayLike, v: ArrayLike, *, ambient: bool = False
    ) -> Array:
        r"""A cheap vector transport from :math:`T_x` to :math:`T_y`, defined for any two points.

        Default: projection, ``to_tangent(y, v)`` (Absil, Mahony & Sepulchre 2008, §8.1.3).
        For approximations between possibly far-apart points (preconditioners), where
        parallel transport along the shortest geodesic may be undefined.

        Every vector transport here is ``to_tangent(y, A v)`` for a linear map ``A`` of the
        ambient space; ``ambient=True`` returns ``A v`` alone (by default ``A`` is the
        identity).  ``A`` is invertible, :math:`A_{y\to x} = A_{x\to y}^{-1}`, so a chain of
        them composes like moving one frame along the chain: the preconditioner carries
        vectors from neighbour to neighbour that way and projects once at the end.
        """
        return np.asarray(v, dtype=float) if ambient else self.to_tangent(y, v)

    def fused_second_differences(
        self, left: Array, centre: Array, right: Array, weight: Array, gradient: bool
    ) -> tuple[float, tuple[Array, Array, Array] | None] | None:
        r"""Optional fast path of the discrete acceleration: weighted second differences.

        :math:`A = \sum_j \omega_j\, d(\operatorname{mid}(l_j, r_j), c_j)^2` for the
        stencils of points ``left``, ``centre`` and ``right`` (each ``(J, *point_shape)``,
        possibly non-contiguous views) with weights ``weight`` ``(J,)``, ``mid`` the
        geodesic midpoint.  Returns ``(A, None)``, or with ``gradient``
        ``(A, (g_left, g_centre, g_right))``, the gradients with respect to the three
        arrays (each ``(J, *point_shape)``), computed exactly as
        :func:`casteljau.discretisation.second_differences` does from this manifold's
        maps, in compiled passes.  ``None`` (the default): no fast path here (or not for
        these arguments), the caller composes the maps itself.
        """
        return None

    def fused_bezier(self, control: Array, segment: Array, u: Array) -> tuple | None:
        r"""Optional fast path of the De Casteljau tree of many evaluations, and its adjoint.

        ``control`` ``(n_segments, K + 1, *point_shape)`` are the control points of a
        composite curve, ``segment`` (ints) and ``u`` (floats), both ``(S,)``, the segment
        and local time of every evaluation.  Returns ``(points, backward)``: the points
        ``B(u)`` ``(S, *point_shape)`` of :func:`casteljau.curve.de_casteljau`, and a function
        that takes a cotangent ``(S, *point_shape)`` at them and returns its gradient with
        respect to ``control`` (per-evaluation gradients of
        :func:`casteljau.curve.de_casteljau_adjoint` summed by segment), each computed in
        one compiled pass over the evaluations.  ``None`` (the default): no fast path
        here, :func:`casteljau.curve.bezier_with_adjoint` composes the geodesics itself.
        """
        return None

    def fused_velocity(self, control: Array, segment: Array, u: Array) -> tuple | None:
        r"""Optional fast path of points and velocities of a composite curve.

        Arguments as for :meth:`fused_bezier`.  Returns ``(points, velocity)``: the points
        exactly as :meth:`fused_bezier` computes them (the same trees, bit for bit) and
        :math:`dB/du` at them ``(S, *point_shape)``, the forward differential of the trees
        (:func:`casteljau.curve.point_and_velocity`), in compiled passes.  ``None`` (the
        default): no fast path, :func:`casteljau.curve.point_and_velocity` composes
        :meth:`differential_geodesic` level by level.
        """
        return None

    def cut_locus_margin(self, x: ArrayLike, y: ArrayLike) -> Array:
        """How far ``y`` is from the cut locus of ``x`` (0 on it), one value per pair.

        At the cut locus the shortest geodesic stops being unique: ``log`` jumps and
        every cost built on it is not smooth there; the fitting objective keeps its
        control points away.  Default: ``inf`` (no cut locus, e.g. Hadamard manifolds).
        """
        shape = np.broadcast_shapes(self.batch_shape(x), self.batch_shape(y))
        return np.full(shape, np.inf)

    def rounding_scale(self, x: ArrayLike) -> float:
        r"""How far one rounding of the coordinates moves a point of the stack ``x``, at most.

        In this manifold's distance and in units of the rounding ε.  The solvers'
        rounding floors start from it (:meth:`casteljau.FittingProblem.cost_noise`).
        Default: the largest coordinate, right
        where the metric is the ambient one up to a bounded factor (ℝⁿ, Sⁿ, SO(n), the
        Grassmannian) and on the hyperboloid, where a coordinate of size :math:`x_0`
        carries an error of about :math:`\varepsilon x_0` in the distance.
        """
        return max(1.0, float(np.max(np.abs(np.asarray(x, dtype=float)), initial=0.0)))

    def centring_offset(self, x: ArrayLike) -> Array | None:
        r"""An offset ``c`` (point-shaped) whose subtraction from every point is an
        isometry that every map commutes with, or ``None`` (the default, where there is
        none).

        The objective computes on ``x - c`` (:class:`casteljau.FittingProblem`): the same
        cost and gradient, but points next to the origin round to ``ε`` of the data's
        spread instead of ``ε`` of their coordinates, which the acceleration's stencils
        amplify by their weights.  On ℝⁿ ``c`` is a datum; on a product, the factors'
        offsets, zero where a factor has none.
        """
        return None

    def zero_vector(self, x: ArrayLike) -> Array:
        """The zero tangent vector at ``x``."""
        return np.zeros(np.shape(x))

    def random_tangent(self, x: ArrayLike, rng: np.random.Generator) -> Array:
        """A random tangent vector at ``x`` (Gaussian in the ambient space, projected)."""
        x = np.asarray(x, dtype=float)
        return self.to_tangent(x, rng.standard_normal(x.shape))

    def adjoint_geodesic(
        self, x: ArrayLike, y: ArrayLike, t: ArrayLike, w: ArrayLike, tape: object = None
    ) -> tuple[Array, Array]:
        r"""Adjoint differentials of :math:`t \mapsto g(t; x, y)` applied to ``w``.

        ``w`` is a tangent vector at :math:`g(t; x, y)`.  Returns
        :math:`\big((D_x g(t))^*[w],\,(D_y g(t))^*[w]\big)`, tangent at ``x`` and ``y``
        (paper, section 4.2): the cotangent is parallel-transported back to the
        end point along the geodesic, split along the eigenbasis of the curvature
        operator, each component scaled by its Jacobi weight (eq. (11)) --
        :math:`\beta(K, 1-t)` for ``x`` and :math:`\beta(K, t)` for ``y`` -- and summed.
        Valid for every real ``t``, including extrapolation ``t > 1``.  ``tape`` is
        what :meth:`geodesic_tape` returned for the same arguments, or ``None``.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        t = np.asarray(t, dtype=float)
        v = self.log(x, y)
        tv = self.expand(t) * v
        p = self.exp(x, tv)
        velocity_p = self.transport_direction(x, tv, v)  # g'(t), tangent at p
        velocity_y = self.transport_direction(x, v, v)  # g'(1) = -log_y x
        w_at_x = self.transport_direction(p, -self.expand(t) * velocity_p, w)
        w_at_y = self.transport_direction(p, self.expand(1.0 - t) * velocity_p, w)
        w_x = self.jacobi_scale(x, v, w_at_x, 1.0 - t)
        w_y = self.jacobi_scale(y, velocity_y, w_at_y, t)
        return w_x, w_y

    def differential_geodesic(
        self,
        x: ArrayLike,
        y: ArrayLike,
        t: ArrayLike,
        xi: ArrayLike | None = None,
        eta: ArrayLike | None = None,
        rate: ArrayLike | None = None,
    ) -> Array:
        r"""Forward differential of :math:`g(t; x, y)`: the transpose of :meth:`adjoint_geodesic`.

        Returns :math:`D_x g(t)[\xi] + D_y g(t)[\eta] + r\,\partial_t g(t)`, a tangent
        vector at :math:`p = g(t; x, y)` (at the representative :meth:`geodesic` returns);
        ``xi`` is tangent at ``x``, ``eta`` at ``y``, ``rate`` a per-point scalar ``r``,
        and any of them may be omitted (zero).

        The adjoint is :math:`(D_x g)^* = S_x(1-t)\,P_{p\to x}` and
        :math:`(D_y g)^* = S_y(t)\,P_{p\to y}`, with :math:`P` parallel transport along
        the geodesic and :math:`S(s)` the (self-adjoint) Jacobi weights in the curvature
        eigenbasis (:meth:`jacobi_scale`).  Transposing, since transport is an isometry,
        :math:`D_x g[\xi] = P_{x\to p}\,S_x(1-t)\,\xi` and
        :math:`D_y g[\eta] = P_{y\to p}\,S_y(t)\,\eta`: the Jacobi fields along
        :math:`g` with :math:`J(0) = \xi, J(1) = 0`, resp. :math:`J(0) = 0, J(1) = \eta`.  On
        a symmetric space the curvature eigenbasis is parallel along the geodesic, so
        :math:`S_y(t) = P_{x\to y} S_x(t) P_{y\to x}` and everything is assembled at ``x``
        with a single transport at the end,

        .. math::

            P_{x\to p}\bigl(S_x(1-t)\,\xi + S_x(t)\,P_{y\to x}\eta + r\,v\bigr),
            \qquad v = \log_x y,

        where the last term is the velocity :math:`\partial_t g(t) = P_{x\to p}\,v`.  Valid
        for every real ``t`` (extrapolation included).
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        t = np.asarray(t, dtype=float)
        v = self.log(x, y)
        at_x = np.zeros(v.shape)
        if xi is not None:
            at_x = at_x + self.jacobi_scale(x, v, xi, 1.0 - t)
        if eta is not None:
            at_x = at_x + self.jacobi_scale(x, v, self.transport(y, x, eta), t)
        if rate is not None:
            at_x = at_x + self.expand(rate) * v
        return self.transport_direction(x, self.expand(t) * v, at_x)

    # -- shared input checks -----------------------------------------------------

    def _as_points(self, x: ArrayLike) -> Array:
        """Float array with the right trailing shape and only finite entries."""
        try:
            x = np.asarray(x, dtype=float)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{self!r}: points must be numeric arrays ({err})") from None
        if x.shape[x.ndim - self.ndim :] != self.point_shape or x.ndim < self.ndim:
            raise ValueError(
                f"{self!r}: points must have trailing shape {self.point_shape}, got {x.shape}"
            )
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{self!r}: points contain NaN or inf")
        return x

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
