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


def _t(a: Array) -> Array:
    return np.swapaxes(a, -1, -2)


def _factor(x: ArrayLike) -> tuple[Array, Array]:
    r"""Cholesky factor :math:`L` of :math:`X = LL^\top` and its inverse.

    Any factor :math:`X = GG^\top` whitens: :math:`W \mapsto G^{-1}WG^{-\top}` is an
    isometry of :math:`T_X` onto the symmetric matrices with the Frobenius product,
    and every formula below is independent of the choice of ``G``.  Cholesky and a
    triangular inverse (forward substitution, batched) are far cheaper than the
    eigendecomposition a symmetric square root needs.
    """
    x = np.asarray(x, dtype=float)
    try:
        lower = np.linalg.cholesky(x)
    except np.linalg.LinAlgError:
        raise ValueError("SPD: a base point is not positive definite") from None
    return lower, _lower_inverse(lower)


def _lower_inverse(lower: Array) -> Array:
    """Inverse of lower triangular matrices by forward substitution, row by row."""
    n = lower.shape[-1]
    inverse = np.zeros(lower.shape)
    for i in range(n):
        row = -lower[..., i : i + 1, :i] @ inverse[..., :i, :]
        row[..., 0, i] += 1.0
        inverse[..., i, :] = row[..., 0, :] / lower[..., i, i, None]
    return inverse


def _whitened_eigh(x: ArrayLike, a: ArrayLike) -> tuple[Array, Array, Array, Array]:
    """``L``, ``L⁻¹`` of ``x`` and the eigendecomposition ``(σ, Q)`` of ``L⁻¹ a L⁻ᵀ``."""
    lower, inverse = _factor(x)
    sigma, q = np.linalg.eigh(_sym(inverse @ np.asarray(a, dtype=float) @ _t(inverse)))
    return lower, inverse, sigma, q


def _whitened_point(x: ArrayLike, y: ArrayLike) -> tuple[Array, Array, Array, Array, Array]:
    r"""``L``, ``L⁻¹`` of ``x``, and :math:`\log` of the eigenvalues ``σ`` with eigenvectors
    ``Q`` of :math:`L^{-1} Y L^{-\top}`, and :math:`L_YV`.

    The whitened point is the Gram matrix :math:`MM^\top` of
    :math:`M = L^{-1}L_Y` (:math:`Y = L_YL_Y^\top`): its eigenvalues are the squared
    singular values of :math:`M = Q\Sigma V^\top`, so ``σ = 2 log Σ`` are logarithms of
    positive numbers for every pair of points, and the small ones keep a relative
    accuracy :math:`\varepsilon\sqrt{\kappa}` (κ the condition number of the whitened
    point).  Forming :math:`L^{-1}YL^{-\top}` first and taking its eigenvalues loses the
    square root -- :math:`\varepsilon\kappa` -- and at condition numbers near 1e10 turns a
    quarter of the small eigenvalues negative.  :math:`L_YV = LQ\Sigma` whitens ``y`` in
    the eigenbasis ``Q`` (:meth:`SPD.transport`).
    """
    lower, inverse, sigma, q, frame_y, _, _ = _whitened_pair(x, y)
    return lower, inverse, sigma, q, frame_y


def _whitened_pair(x: ArrayLike, y: ArrayLike, factor: tuple | None = None) -> tuple[Array, ...]:
    """:func:`_whitened_point`, and also :math:`L_Y^{-1}` and ``V`` (``factor``: ``L``, ``L⁻¹``
    of ``x`` if known)."""
    lower, inverse = _factor(x) if factor is None else factor
    lower_y, inverse_y = _factor(y)
    q, singular, vt = np.linalg.svd(inverse @ lower_y)
    if np.any(singular <= 0):
        raise ValueError("SPD: the second argument is not positive definite")
    sigma = 2.0 * np.log(singular)
    # The SVD has a normwise backward error: a singular value s_i of M comes with a relative
    # error ε s_1/s_i, which the logarithm turns into an absolute error of σ_i and then
    # ‖X‖ε s_1/s_i in log_X Y (5e-10 for s_1/s_3 = 4e3 against a floor of 3e-12).  The
    # reciprocal 1/s_i = ‖M⁻¹q_i‖ = ‖L_Y⁻¹(Lq_i)‖ (a singular vector: stationary in q_i)
    # errs by ε s_i/s_n instead: the lower half of the spectrum is read from that side.
    from_y = -2.0 * np.log(np.linalg.norm(inverse_y @ (lower @ q), axis=-2))
    lower_half = sigma < 0.5 * (sigma[..., :1] + sigma[..., -1:])
    sigma = np.where(lower_half, from_y, sigma)
    return lower, inverse, sigma, q, lower_y @ _t(vt), inverse_y, _t(vt)


#: Largest Frobenius norm of the whitened difference for which :func:`_near_log` is used
#: (its eigenvalues then lie in [-0.4, 0.4], their logarithms in [-0.51, 0.34]).
_NEAR = 0.4


def _whitened_difference(x: ArrayLike, y: ArrayLike) -> tuple[Array, ...]:
    r"""``L``, ``L⁻¹`` of ``x``, :math:`D = L^{-1}(Y - X)L^{-\top}`, where ``y`` is near
    ``x`` (:math:`\|D\|_F \le` ``_NEAR``, False also for NaN), and ``y``; all broadcast.

    :math:`L^{-1}YL^{-\top} = I + D`, and :math:`Y - X` carries the whole distance exactly
    (the subtraction of close numbers is exact), where :math:`L^{-1}L_Y` rounds it against
    the identity: :func:`_whitened_point` errs by ε times the condition number of ``L`` in
    ``σ``, all of the logarithm at tiny distances (7% at d = 1e-12).  Away from ``x`` the
    eigenvalues of :math:`I + D` lose the relative accuracy of the small ones (see there),
    hence the bound.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    lower, inverse = _factor(x)
    d = _sym(inverse @ (y - x) @ _t(inverse))
    lower, inverse, d, y = np.broadcast_arrays(lower, inverse, d, y)
    near = np.sqrt(np.sum(d * d, axis=(-2, -1))) <= _NEAR
    return lower, inverse, d, near, y


def _near_log(d: Array) -> tuple[Array, Array]:
    r"""``σ = log1p(λ)`` and ``Q`` of :math:`D = Q\operatorname{diag}(\lambda)Q^\top`."""
    lam, q = np.linalg.eigh(d)
    return np.log1p(lam), q


def _by_route(near: Array, near_route, far_route) -> Array:
    """``near_route(index)`` where ``near``, ``far_route(index)`` elsewhere."""
    if np.all(near):
        return near_route(...)
    if not np.any(near):
        return far_route(...)
    first = near_route(near)
    out = np.empty(near.shape + first.shape[1:])
    out[near] = first
    out[~near] = far_route(~near)
    return out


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

    :math:`\lambda_i` the eigenvalues of :math:`X^{-1/2}YX^{-1/2}`.  (The code
    whitens with the Cholesky factor, :math:`L^{-1}VL^{-\top}` for :math:`X = LL^\top`,
    instead of :math:`X^{-1/2}`: the same isometry up to a rotation, and cheaper.)  A Hadamard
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

    Parameters
    ----------
    n : int
        The size of the matrices (≥ 1).

    Attributes
    ----------
    n : int
        As given.
    point_shape : tuple of int
        ``(n, n)``.
    dim : int
        :math:`n(n+1)/2`.

    Raises
    ------
    TypeError
        For ``n`` that is not a number.
    ValueError
        For ``n`` < 1 or not integral.

    Examples
    --------
    Between the identity and :math:`\operatorname{diag}(e^2, 1)` the geodesic is
    :math:`\operatorname{diag}(e^{2t}, 1)` and the distance 2:

    >>> import numpy as np, casteljau
    >>> P2 = casteljau.SPD(2)
    >>> end = np.diag([np.exp(2.0), 1.0])
    >>> np.round(P2.geodesic(np.eye(2), end, 0.5), 6)
    array([[2.718282, 0.      ],
           [0.      , 1.      ]])
    >>> round(float(P2.dist(np.eye(2), end)), 6)
    2.0
    >>> np.round(P2.log(np.eye(2), end), 6)
    array([[2., 0.],
           [0., 0.]])
    """

    def __init__(self, n: int = 3):
        from ..validation import check_count

        self.n = check_count("SPD: n", n, 1)
        self.point_shape = (self.n, self.n)
        self.dim = self.n * (self.n + 1) // 2

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        lower, _, mu, q = _whitened_eigh(x, v)
        return _apply(lower @ q, np.exp(mu))

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        lower, inverse, d, near, y = _whitened_difference(x, y)

        def near_route(i):
            sigma, q = _near_log(d[i])
            return _sym(_apply(lower[i] @ q, sigma))

        def far_route(i):
            sigma, q = _whitened_pair(None, y[i], (lower[i], inverse[i]))[2:4]
            return _sym(_apply(lower[i] @ q, sigma))

        return _by_route(near, near_route, far_route)

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        _, inverse, d, near, y = _whitened_difference(x, y)

        def near_route(i):
            sigma = np.log1p(np.linalg.eigvalsh(d[i]))
            return np.sqrt(np.sum(sigma * sigma, axis=-1))

        def far_route(i):
            singular = np.linalg.svd(inverse[i] @ _factor(y[i])[0], compute_uv=False)
            return 2.0 * np.sqrt(np.sum(np.log(singular) ** 2, axis=-1))

        return _by_route(near, near_route, far_route)

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        r"""Parallel transport along the geodesic from ``x`` to ``y``: :math:`EWE^\top`,
        :math:`E = (YX^{-1})^{1/2}`, as :math:`F\,\bigl(Q^\top L^{-1}WL^{-\top}Q\bigr)\,F^\top`
        with :math:`F = L_YV` (:func:`_whitened_point`).

        Since :math:`E = LQ\Sigma Q^\top L^{-1}` and :math:`LQ\Sigma = L_YV`: whitened at
        ``x`` in the eigenbasis ``Q``, unwhitened at ``y``.  No logarithm and no
        exponential in between, whose rounding the congruence by ``E`` would scale by
        the condition number of the whitened point (errors of 8e2 near 1e10).
        """
        _, inverse, _, q, frame = _whitened_point(x, y)
        coords = _t(q) @ inverse @ np.asarray(w, dtype=float) @ _t(inverse) @ q
        return _sym(frame @ coords @ _t(frame))

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        _, inverse = _factor(x)
        a = inverse @ np.asarray(u, dtype=float) @ _t(inverse)
        b = inverse @ np.asarray(v, dtype=float) @ _t(inverse)
        return np.sum(a * b, axis=(-2, -1))

    def vector_transport(
        self, x: ArrayLike, y: ArrayLike, w: ArrayLike, *, ambient: bool = False
    ) -> Array:
        """Parallel transport: defined for any two points (no cut locus), and isometric.

        The projection (the identity on symmetric matrices) ignores that the metric
        rescales with the base point.  It maps :math:`T_x` onto :math:`T_y` already:
        ``ambient`` changes nothing.
        """
        return self.transport(x, y, w)

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        lower, inverse, mu, q = _whitened_eigh(x, v)
        e = ((lower @ q) * np.exp(0.5 * mu)[..., None, :]) @ (_t(q) @ inverse)
        return _sym(e @ np.asarray(w, dtype=float) @ _t(e))

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        lower, inverse, sigma, q = _whitened_eigh(x, v)
        a, b = lower @ q, _t(inverse) @ q
        kappa = -0.25 * (sigma[..., :, None] - sigma[..., None, :]) ** 2
        scaled = beta_weight(kappa, self.expand(s)) * (_t(b) @ np.asarray(w, dtype=float) @ b)
        return _sym(a @ scaled @ _t(a))

    # -- geodesics and their adjoints, reusing the forward pass ------------------

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self.geodesic_tape(x, y, t)[0]

    def _tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, ...]:
        r"""What the geodesic and its adjoint share.

        From the SVD :math:`L^{-1}L_Y = Q\Sigma V^\top` (:func:`_whitened_pair`):
        :math:`F_0 = LQ`, :math:`F_1 = L_YV = LQ\Sigma`, :math:`\sigma = 2\log\Sigma`, the
        factor :math:`F_t = LQ\Sigma^t` of :math:`g(t) = F_tF_t^\top` and its inverse
        transposed, each taken from the end nearer to ``t``: :math:`F_0\Sigma^t` and
        :math:`L^{-\top}Q\Sigma^{-t}` for :math:`t \le 1/2`, :math:`F_1\Sigma^{t-1}` and
        :math:`L_Y^{-\top}V\Sigma^{1-t}` beyond.
        """
        lower, inverse, sigma, q, frame_y, inverse_y, v = _whitened_pair(x, y)
        frame_x = lower @ q
        t = np.asarray(t, dtype=float)[..., None]
        late = t > 0.5
        half = 0.5 * sigma
        power = np.where(late, (t - 1.0) * half, t * half)[..., None, :]
        late = late[..., None]
        factor = np.where(late, frame_y, frame_x) * np.exp(power)
        cofactor = np.where(late, _t(inverse_y) @ v, _t(inverse) @ q) * np.exp(-power)
        return frame_x, frame_y, cofactor, sigma, factor

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, tuple]:
        r""":math:`g(t; X, Y) = F_tF_t^\top`, a Gram product (symmetric positive semidefinite
        for every ``t``, and ``y`` to rounding at ``t = 1``); one Cholesky per point, one SVD.

        :math:`g(t) = L Q\Sigma^{2t}Q^\top L^\top` evaluated as it stands amplifies the
        rounding of ``L``, ``Q`` and the small singular values by the condition number of
        the whitened point near ``t = 1`` (``g(1)`` then misses ``y`` by 1e-10 relative at
        condition 1e10, and far-apart points lose 1e-7): the factor :math:`F_t` is taken from
        the end nearer to ``t``, :math:`LQ\Sigma^t` or :math:`L_YV\Sigma^{t-1}` (same matrix:
        :math:`LQ\Sigma = L_YV`), so only the moderate powers :math:`\Sigma^{\pm1/2}` and the
        extrapolation's own growth meet the rounding.
        """
        tape = self._tape(x, y, t)
        factor = tape[4]
        return _sym(factor @ _t(factor)), tape

    def adjoint_geodesic(
        self, x: ArrayLike, y: ArrayLike, t: ArrayLike, w: ArrayLike, tape: object = None
    ) -> tuple[Array, Array]:
        r"""Closed form of the generic adjoint in the whitened eigenbasis of the forward pass.

        In the frame :math:`X = I` (isometry :math:`Z \mapsto L^{-1}ZL^{-\top}`) the
        geodesic is :math:`Q\operatorname{diag}(e^{s\sigma})Q^\top`, transport along it
        is a congruence by :math:`Qe^{s\sigma/2}Q^\top`, and the curvature eigenbasis is
        the entries in ``Q``-coordinates.  With :math:`\tilde W = F_t^{-1}wF_t^{-\top}` (``w``
        whitened at :math:`g(t) = F_tF_t^\top`, see :meth:`_tape`; in ``Q``-coordinates) and
        :math:`K_{ij} = -\tfrac14(\sigma_i - \sigma_j)^2`, that gives

        .. math::

            w_x = F_0\bigl[\tilde W \circ \beta(K, 1 - t)\bigr]F_0^\top,
            \qquad
            w_y = F_1\bigl[\tilde W \circ \beta(K, t)\bigr]F_1^\top

        (at ``y`` whitened by :math:`F_1 = L_YV`, :math:`F_1F_1^\top = Y`, in which the
        transported ``w`` has the same coordinates as at ``x``).  Whitening at :math:`g(t)`
        through ``x``'s factors for ``t`` near 1 scaled the rounding of :math:`L^{-1}` by
        :math:`e^{\sigma^+/2}`, up to the condition number of the whitened point (``w_y`` at
        ``t = 1``, the identity, off by 1e-12 relative at condition 1e10): ``y``'s factors
        are used there.  One congruence in, two out; no factorisation given the tape.
        """
        if tape is None:
            tape = self._tape(x, y, t)
        frame_x, frame_y, cofactor, sigma, _ = tape
        t = self.expand(t)
        coords = _t(cofactor) @ np.asarray(w, dtype=float) @ cofactor
        kappa = -0.25 * (sigma[..., :, None] - sigma[..., None, :]) ** 2
        w_x = frame_x @ (beta_weight(kappa, 1.0 - t) * coords) @ _t(frame_x)
        w_y = frame_y @ (beta_weight(kappa, t) * coords) @ _t(frame_y)
        return _sym(w_x), _sym(w_y)

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        scale = np.maximum(1.0, np.max(np.abs(x), axis=(-2, -1), initial=0.0))
        asym = np.max(np.abs(x - np.swapaxes(x, -1, -2)), axis=(-2, -1), initial=0.0) / scale
        if np.any(asym > atol):
            raise ValueError(
                f"{self!r}: points must be symmetric (largest relative asymmetry "
                f"{np.max(asym):.3g})"
            )
        eigenvalues = np.linalg.eigvalsh(_sym(x))
        low, high = eigenvalues[..., 0], eigenvalues[..., -1]
        if np.any(low <= 0):
            raise ValueError(f"{self!r}: points must be positive definite")
        # Beyond these the geometry (Cholesky, log, 1/λ, products of points) is not
        # representable in floating point, and the smallest eigenvalue of a matrix is
        # known only to ~1e-16 of the largest.
        smallest, largest, condition = 1e-150, 1e150, 1e15
        bad = (low < smallest) | (high > largest) | (high > condition * low)
        if np.any(bad):
            i = np.unravel_index(np.argmax(bad), bad.shape)
            raise ValueError(
                f"{self!r}: points must have eigenvalues in [{smallest:g}, {largest:g}] and "
                f"condition number at most {condition:g}; a point has eigenvalues from "
                f"{low[i]:.3g} to {high[i]:.3g}"
            )
        return x

    def rounding_scale(self, x: ArrayLike) -> float:
        r"""The largest condition number of the points (at least 1).

        A rounding :math:`|\delta X_{ij}| \le \varepsilon|X_{ij}|` of the entries moves
        ``X`` by :math:`\|X^{-1/2}\,\delta X\,X^{-1/2}\| \le \varepsilon\|X\|\,\|X^{-1}\|`
        in the affine-invariant distance: far from the identity, ε times the condition
        number, not ε times the largest entry.
        """
        eigenvalues = np.linalg.eigvalsh(_sym(np.asarray(x, dtype=float)))
        low, high = eigenvalues[..., 0], eigenvalues[..., -1]
        return max(1.0, float(np.max(high / np.maximum(low, 1e-300), initial=1.0)))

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
