"""The Grassmannian Gr(n, k) of k-dimensional subspaces of ℝⁿ, as orthonormal bases."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .base import Array, Manifold, beta_weight


def _t(a: Array) -> Array:
    return np.swapaxes(a, -1, -2)


def _svd(v: ArrayLike) -> tuple[Array, Array, Array]:
    """Thin SVD ``v = u diag(sigma) wt`` of ``(n, k)`` matrices."""
    return np.linalg.svd(np.asarray(v, dtype=float), full_matrices=False)


class Grassmann(Manifold):
    r"""The Grassmann manifold :math:`\mathrm{Gr}(n, k)`, ``0 < k < n``.

    **Representation.**  A point (a ``k``-dimensional subspace of
    :math:`\mathbb R^n`) is stored as an ``(n, k)`` matrix ``X`` with orthonormal
    columns spanning it (a Stiefel representative, unique only up to
    :math:`X \mapsto XQ`, :math:`Q \in O(k)`).  A tangent vector at the subspace is
    stored as its *horizontal lift at the given representative*: an ``(n, k)``
    matrix ``V`` with :math:`X^\top V = 0`; at :math:`XQ` the same tangent vector is
    :math:`VQ`.  The metric is the canonical one,
    :math:`\langle U, V\rangle = \operatorname{tr}(U^\top V)`.

    Every method takes tangent vectors at exactly the representatives it is given
    and returns them there: ``log(x, y)`` is the lift at ``x`` (it depends on ``y``
    only through its span), ``transport(x, y, w)`` and the ``y``-part of
    ``adjoint_geodesic`` are lifts at the representative ``y`` passed in.  ``exp``
    returns the endpoint of the *horizontal* lift of the geodesic, so
    ``exp(x, log(x, y))`` spans the same subspace as ``y`` but is in general a
    different matrix; compare subspaces by ``dist`` (or projectors :math:`XX^\top`),
    not entrywise.  ``check_point`` accepts any orthonormal basis.  ``dist`` and all
    gradients are functions of the subspaces only, which is all the curve and the
    objective use.

    **Maps** (Edelman, Arias & Smith 1998, Absil, Mahony & Sepulchre 2004).  With
    the thin SVD :math:`V = U\Sigma W^\top`,

    .. math::

        \exp_X V = XW\cos(\Sigma)W^\top + U\sin(\Sigma)W^\top, \qquad
        \log_X Y = U\arctan(\Sigma)W^\top \text{ where }
        U\Sigma W^\top = (I - XX^\top)Y(X^\top Y)^{-1},

    :math:`d(X, Y) = \|\theta\|` for the principal angles :math:`\theta_i`
    (:math:`\cos\theta_i` the singular values of :math:`X^\top Y`, :math:`\sin\theta_i`
    those of :math:`(I - XX^\top)Y`; evaluated by ``arctan2``).  ``log`` raises
    ``ValueError`` where :math:`X^\top Y` is singular (a principal angle π/2: the
    cut locus).  Parallel transport along the horizontal geodesic to
    :math:`\exp_X V` is
    :math:`\Delta \mapsto \Delta - (XW\sin\Sigma + U(I - \cos\Sigma))U^\top\Delta`.

    **Curvature** (derived here).  Write
    :math:`\mathrm{Gr}(n,k) = O(n)/(O(k)\times O(n-k))`; at :math:`X_0 = [I_k; 0]` the
    horizontal vector :math:`[0; B]` is the element
    :math:`\hat B = \begin{pmatrix}0 & -B^\top\\ B & 0\end{pmatrix}` of
    :math:`\mathfrak m` (the curve :math:`e^{t\hat B}X_0` has velocity :math:`[0; B]`,
    and :math:`\tfrac12\operatorname{tr}(\hat B^\top\hat C) = \operatorname{tr}(B^\top C)`).
    The symmetric-space curvature :math:`R(\hat C, \hat B)\hat B = -[\hat B, [\hat B, \hat C]]`
    has lower-left block :math:`BB^\top C + CB^\top B - 2BC^\top B`; by equivariance,
    in lifts at any representative,

    .. math::

        \mathcal J_v(w) = R(w, v)v = vv^\top w + wv^\top v - 2vw^\top v.

    (For ``k = 1``, :math:`\mathbb{RP}^{n-1}`, this is :math:`\|v\|^2 w - \langle v, w\rangle v`,
    the unit sphere's.)  Let :math:`v = U\Sigma W^\top` be a *full* SVD
    (``U`` ``(n, n)``, :math:`\sigma_i = 0` for ``i > k``) and :math:`w = U\tilde C W^\top`.
    Then :math:`\mathcal J_v` maps :math:`E_{ij}` (in these coordinates) to
    :math:`(\sigma_i^2 + \sigma_j^2)E_{ij} - 2\sigma_i\sigma_j E_{ji}`, so its
    eigenvalues and (orthonormal) eigenvectors are

    * :math:`(\sigma_i - \sigma_j)^2` on :math:`(E_{ij} + E_{ji})/\sqrt2` and
      :math:`(\sigma_i + \sigma_j)^2` on :math:`(E_{ij} - E_{ji})/\sqrt2`, ``i < j <= k``;
    * 0 on :math:`E_{ii}` (the flat containing ``v``);
    * :math:`\sigma_j^2` on :math:`E_{ij}`, ``i > k`` (directions leaving the span of ``v``).

    :math:`\mathcal J_v` is Frobenius-symmetric on all ``(n, k)`` matrices and
    maps horizontal ones to horizontal ones, so applying :math:`\beta(\mathcal J_v, s)`
    through this eigenbasis is exact on lifts even though ``U`` need not be
    horizontal; the ``i > k`` block is handled without forming it, as
    :math:`(I - U_kU_k^\top)\,w\,W\operatorname{diag}(\beta(\sigma_j^2, s))W^\top`.
    The eigenvalues lie in :math:`[0, 2\|v\|^2]` (sectional curvatures in [0, 2]).

    **Tapes.**  :meth:`geodesic_tape` keeps the thin SVD of :math:`\log_X Y`; the
    geodesic reuses it for every ``t`` and :meth:`adjoint_geodesic` is the generic
    adjoint in closed form on it (no further SVD, see there).

    Parameters
    ----------
    n : int
        Dimension of the ambient space (≥ 2).
    k : int
        Dimension of the subspaces, ``1 ≤ k < n``.

    Attributes
    ----------
    n, k : int
        As given.
    point_shape : tuple of int
        ``(n, k)``.
    dim : int
        :math:`k(n-k)`.

    Raises
    ------
    TypeError
        For ``n`` or ``k`` that is not a number.
    ValueError
        For ``n`` < 2, ``k`` < 1, ``k >= n``, or either not integral.

    Examples
    --------
    Two planes of ℝ³ that share the x axis and are tilted by 0.3 rad: one principal
    angle, the distance.  A basis and its negative span the same subspace:

    >>> import numpy as np, casteljau
    >>> G = casteljau.Grassmann(3, 2)
    >>> xy = np.eye(3)[:, :2]
    >>> tilted = np.array([[1, 0], [0, np.cos(0.3)], [0, np.sin(0.3)]])
    >>> round(float(G.dist(xy, tilted)), 6)
    0.3
    >>> round(float(G.dist(xy, -xy)), 6)
    0.0
    >>> bool(np.allclose(G.log(xy, tilted).T @ xy, 0))  # horizontal: Xᵀ V = 0
    True
    """

    ambient_metric = 1.0

    def __init__(self, n: int, k: int):
        from ..validation import check_count

        n, k = check_count("Grassmann: n", n, 2), check_count("Grassmann: k", k, 1)
        if not k < n:
            raise ValueError(f"Grassmann: need 1 ≤ k < n, got n = {n}, k = {k}")
        self.n = n
        self.k = k
        self.point_shape = (n, k)
        self.dim = k * (n - k)

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        u, sigma, wt = _svd(v)
        y = ((x @ _t(wt)) * np.cos(sigma)[..., None, :] + u * np.sin(sigma)[..., None, :]) @ wt
        return self._polar_step(y)

    @staticmethod
    def _log_matrix(x: Array, y: Array) -> Array:
        r""":math:`\log_X Y`, horizontal at ``X`` to rounding.

        From the CS decomposition rather than :math:`(I - XX^\top)Y(X^\top Y)^{-1}`: that
        inverse amplifies the rounding of :math:`X^\top Y` by :math:`1/\cos\theta_k`, which
        blows up near the cut locus (a principal angle :math:`\pi/2 - \delta`: errors
        :math:`\varepsilon/\delta` where the logarithm itself moves by ε).  Instead, with the
        SVD :math:`X^\top Y = A\cos(\Theta)B^\top`, the columns of
        :math:`P = (I - XX^\top)YB` are orthogonal with norms :math:`\sin\theta_i`, so
        :math:`\log_X Y = P\,\Theta/\sin(\Theta)\,A^\top` with
        :math:`\theta_i = \operatorname{atan2}(\|P_i\|, \cos\theta_i)` (no division by a
        small cosine; :math:`\Theta/\sin\Theta \to 1` for tiny angles, where ``B`` is
        ill-determined but only the polar factor :math:`BA^\top` matters).

        Raises ``ValueError`` at the cut locus: where a principal angle is within about
        1e-12 of π/2 (:math:`\tan\theta > 10^{12}`).
        """
        m = _t(x) @ y
        b = y - x @ m  # (I - X X^T) Y
        with np.errstate(invalid="ignore"):
            a, cos, bt = _svd(m)
            p = b @ _t(bt)  # columns: sin θ_i times orthonormal directions
            sin = np.sqrt(np.sum(p * p, axis=-2))
            singular = not np.all(sin < 1e12 * cos)  # also catches NaN
        if singular:
            raise ValueError(
                "Grassmann.log: the subspaces have a principal angle π/2, "
                "the logarithm is not unique"
            )
        theta = np.arctan2(sin, cos)
        ratio = np.divide(theta, sin, out=np.ones_like(sin), where=sin > 0)
        return (p * ratio[..., None, :]) @ _t(a)

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        return self.to_tangent(x, self._log_matrix(x, np.asarray(y, dtype=float)))

    @classmethod
    def _log_factors(cls, x: Array, y: Array) -> tuple[Array, Array, Array]:
        r"""Thin SVD factors ``(U, Θ, Wᵀ)`` of :math:`\log_X Y = U\Theta W^\top`.

        Where all principal angles are below about 1 (:math:`\tan\theta \le 1.5`), as the
        SVD of :math:`(I - XX^\top)Y(X^\top Y)^{-1} = U\tan(\Theta)W^\top` (one small solve:
        the inverse amplifies rounding by at most :math:`1/\cos\theta \le 1.8` there);
        elsewhere -- towards the cut locus, where that amplification grows without bound --
        as the SVD of :meth:`_log_matrix` (the SVD keeps ``U`` orthonormal also where tiny
        angles cluster, which ``P`` with its columns normalised would not).
        """
        m = _t(x) @ y
        try:
            tangent = _t(np.linalg.solve(_t(m), _t(y - x @ m)))
            with np.errstate(invalid="ignore"):
                u, tan, wt = _svd(tangent)
        except np.linalg.LinAlgError:
            return _svd(cls._log_matrix(x, y))
        theta = np.arctan(tan)
        far = ~(tan[..., 0] <= 1.5)  # also NaN
        if np.any(far):
            if np.ndim(far) == 0:
                return _svd(cls._log_matrix(x, y))
            x, y = np.broadcast_arrays(x, y)
            u[far], theta[far], wt[far] = _svd(cls._log_matrix(x[far], y[far]))
        return u, theta, wt

    def dist(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        m = _t(x) @ y
        cosines = np.linalg.svd(m, compute_uv=False)[..., ::-1]  # ascending
        sines = np.linalg.svd(y - x @ m, compute_uv=False)  # descending
        theta = np.arctan2(sines, cosines)
        return np.sqrt(np.sum(theta * theta, axis=-1))

    def cut_locus_margin(self, x: ArrayLike, y: ArrayLike) -> Array:
        """``π/2`` minus the largest principal angle (a principal angle of π/2 is the cut
        locus: :math:`X^\\top Y` is singular there)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        m = _t(x) @ y
        smallest_cosine = np.linalg.svd(m, compute_uv=False)[..., -1]
        largest_sine = np.linalg.svd(y - x @ m, compute_uv=False)[..., 0]
        return np.pi / 2 - np.arctan2(largest_sine, smallest_cosine)

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return np.sum(np.asarray(u) * v, axis=(-2, -1))

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        w = np.asarray(w, dtype=float)
        u, sigma, wt = _svd(v)
        moved = (x @ _t(wt)) * np.sin(sigma)[..., None, :] + u * (1.0 - np.cos(sigma))[..., None, :]
        return w - moved @ (_t(u) @ w)

    def _align(self, y_from: Array, y_to: Array, w: Array) -> Array:
        """Re-express a lift at the representative ``y_from`` at ``y_to`` (same subspace)."""
        y_to = np.asarray(y_to, dtype=float)
        return self.to_tangent(y_to, w @ (_t(y_from) @ y_to))

    def vector_transport(
        self, x: ArrayLike, y: ArrayLike, w: ArrayLike, *, ambient: bool = False
    ) -> Array:
        r"""Projection after aligning the representatives: ``to_tangent(y, w Q)``.

        ``Q`` is the orthogonal polar factor of :math:`x^\top y`, the rotation of the
        basis ``x`` that best matches ``y``; without it a lift at ``x`` would be read in
        the wrong basis of its subspace.  ``ambient=True``: ``w Q`` alone, unprojected
        (:math:`Q_{y\to x} = Q_{x\to y}^\top`, so these compose consistently along a chain).
        """
        u, _, vt = _svd(_t(np.asarray(x, dtype=float)) @ np.asarray(y, dtype=float))
        aligned = np.asarray(w, dtype=float) @ (u @ vt)
        return aligned if ambient else self.to_tangent(y, aligned)

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        """Parallel transport to the lift at the given representative ``y``."""
        v = self.log(x, y)
        return self._align(self.exp(x, v), y, self.transport_direction(x, v, w))

    # -- geodesics and their adjoints, reusing the forward pass ------------------

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self.geodesic_tape(x, y, t)[0]

    def _tape(self, x: Array, y: Array, t: ArrayLike) -> tuple[Array, ...]:
        """``U``, ``Θ``, ``Wᵀ`` of the logarithm, ``XW`` and ``cos tΘ``, ``sin tΘ``."""
        u, theta, wt = self._log_factors(x, y)
        angle = np.asarray(t, dtype=float)[..., None] * theta
        return u, theta, wt, x @ _t(wt), np.cos(angle), np.sin(angle)

    def _polar_step(self, y: Array) -> Array:
        """One Newton step towards the polar factor: keeps the columns orthonormal."""
        return y @ (1.5 * np.eye(self.k) - 0.5 * (_t(y) @ y))

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, tuple]:
        r"""The horizontal geodesic :math:`XW\cos(t\Theta)W^\top + U\sin(t\Theta)W^\top`.

        ``exp(x, t log(x, y))`` without a second SVD (the one of the logarithm is
        reused, for every real ``t``); the tape keeps it for the adjoint.
        """
        x = np.asarray(x, dtype=float)
        tape = self._tape(x, np.asarray(y, dtype=float), t)
        u, _, wt, xw, cos_t, sin_t = tape
        point = (xw * cos_t[..., None, :] + u * sin_t[..., None, :]) @ wt
        return self._polar_step(point), tape

    @staticmethod
    def _rotate(u: Array, xw: Array, cos: Array, sin: Array, z: Array, vertical: bool) -> Array:
        r""":math:`e^{s\hat V}Z` for :math:`\hat V = VX^\top - XV^\top`, from the SVD of ``V``.

        :math:`e^{s\hat V}` rotates each plane :math:`(XW_i, U_i)` by :math:`s\theta_i`
        (``cos``, ``sin`` of those angles) and fixes their orthogonal complement; it
        maps ``X`` onto the horizontal geodesic and is the parallel transport along
        it.  ``vertical=False`` skips the part of ``Z`` in the span of ``X`` (zero for
        vectors horizontal at ``X``).
        """
        c, s = (cos - 1.0)[..., None, :], sin[..., None, :]
        out = z + (u * c - xw * s) @ (_t(u) @ z)
        if vertical:
            out = out + (xw * c + u * s) @ (_t(xw) @ z)
        return out

    def adjoint_geodesic(
        self, x: ArrayLike, y: ArrayLike, t: ArrayLike, w: ArrayLike, tape: object = None
    ) -> tuple[Array, Array]:
        r"""Closed form of the generic adjoint, with the ``y``-part lifted at ``y`` itself.

        ``w`` is a lift at the representative :meth:`geodesic` returns.  With
        :math:`Q(s) = e^{s\hat V}` (see :meth:`_rotate`) the horizontal geodesic is
        :math:`Q(s)X`, parallel transport along it is :math:`Q(s)`, and the curvature
        operator is equivariant, :math:`\mathcal J_{Qv}(Qz) = Q\mathcal J_v(z)`.  So the
        generic adjoint becomes, with :math:`z = Q(t)^\top w` (``w`` carried back to
        ``x``) and :math:`\beta_s` the Jacobi weights of ``V`` (:meth:`jacobi_scale`):
        :math:`w_x = \beta_{1-t}(z)`, and the ``y``-part :math:`Q(1)\beta_t(z)`, a lift at
        the horizontal endpoint :math:`Q(1)X = YR`, re-expressed at ``Y`` by
        :math:`\,\cdot\,(Q(1)X)^\top Y`.  All from the SVD of the forward pass.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        w = np.asarray(w, dtype=float)
        if tape is None:
            tape = self._tape(x, y, t)
        u, theta, wt, xw, cos_t, sin_t = tape
        t = self.expand(t)
        z = self._rotate(u, xw, cos_t, -sin_t, w, vertical=True)
        w_x, scaled = self._jacobi(u, theta, wt, z, 1.0 - t, t)
        cos_1, sin_1 = np.cos(theta), np.sin(theta)
        w_end = self._rotate(u, xw, cos_1, sin_1, scaled, vertical=False)
        end = self._polar_step((xw * cos_1[..., None, :] + u * sin_1[..., None, :]) @ wt)
        return w_x, self.to_tangent(y, w_end @ (_t(end) @ y))

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        u, sigma, wt = _svd(v)
        return self._jacobi(u, sigma, wt, np.asarray(w, dtype=float), self.expand(s))[0]

    @staticmethod
    def _jacobi(u: Array, sigma: Array, wt: Array, w: Array, *weights: Array) -> list[Array]:
        """:meth:`jacobi_scale` from the thin SVD of ``v``, for each ``s`` of shape (..., 1, 1)."""
        wm = _t(wt)
        c = _t(u) @ w @ wm  # coordinates in the span of v, (k, k)
        rest = (w - u @ (_t(u) @ w)) @ wm  # the part leaving the span of v
        sym = 0.5 * (c + _t(c))
        skew = c - sym
        minus = (sigma[..., :, None] - sigma[..., None, :]) ** 2
        plus = (sigma[..., :, None] + sigma[..., None, :]) ** 2
        out = []
        for s in weights:
            scaled = beta_weight(minus, s) * sym + beta_weight(plus, s) * skew
            across = beta_weight(sigma**2, s[..., 0])  # s has shape (..., 1, 1)
            out.append((u @ scaled + rest * across[..., None, :]) @ wt)
        return out

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        err = np.max(np.abs(_t(x) @ x - np.eye(self.k)), axis=(-2, -1), initial=0.0)
        if np.any(err > atol):
            raise ValueError(
                f"{self!r}: points must be (n, k) matrices with orthonormal columns "
                f"(largest |XᵀX - I| {np.max(err):.3g})"
            )
        return x

    def project(self, x: ArrayLike) -> Array:
        """The nearest orthonormal basis (polar factor :math:`UV^\\top` of the SVD)."""
        u, _, vt = _svd(x)
        return u @ vt

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        return v - x @ (_t(x) @ v)

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        size = (size,) if np.isscalar(size) else tuple(size)
        return self.project(rng.standard_normal(size + self.point_shape))

    def __repr__(self) -> str:
        return f"Grassmann({self.n}, {self.k})"
