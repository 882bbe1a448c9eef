"""The rotation group SO(n), n ≥ 2, with the bi-invariant metric in which d = rotation angle."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _rotation_kernels as _kernels
from .base import Array, Manifold, beta_weight

#: What ``log`` says at the cut locus.
_AT_PI = "Rotations.log: rotations differ by an angle of π, the logarithm is not unique"


def _skew(a: Array) -> Array:
    return 0.5 * (a - np.swapaxes(a, -1, -2))


def _vee3(omega: Array) -> Array:
    """Axis vector of a 3×3 skew matrix (hat⁻¹)."""
    return np.stack([omega[..., 2, 1], omega[..., 0, 2], omega[..., 1, 0]], axis=-1)


def _hat3(w: Array) -> Array:
    """3×3 skew matrix of an axis vector."""
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 2, 1], out[..., 0, 2], out[..., 1, 0] = w[..., 0], w[..., 1], w[..., 2]
    out[..., 1, 2], out[..., 2, 0], out[..., 0, 1] = -w[..., 0], -w[..., 1], -w[..., 2]
    return out


def _skew_vee3(a: Array) -> Array:
    """Axis vector of the skew part of 3×3 matrices."""
    return 0.5 * np.stack(
        [a[..., 2, 1] - a[..., 1, 2], a[..., 0, 2] - a[..., 2, 0], a[..., 1, 0] - a[..., 0, 1]],
        axis=-1,
    )


def _dot3(a: Array, b: Array) -> Array:
    return np.einsum("...i,...i->...", a, b)[..., None]


def _cross3(a: Array, b: Array) -> Array:
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _expm_skew3(omega: Array) -> Array:
    """Rodrigues' formula for the matrix exponential of 3×3 skew matrices."""
    w = _vee3(omega)
    theta = np.sqrt(np.sum(w * w, axis=-1))[..., None, None]
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + a * omega + b * (omega @ omega)


def _log_vector3(q: Array) -> Array:
    """Axis vector (angle times unit axis) of the principal logarithm of 3×3 rotations.

    Raises at angle π, where it is not unique.
    """
    w = _skew_vee3(q)  # sin(θ) · axis
    s = np.sqrt(np.sum(w * w, axis=-1))
    c = 0.5 * (np.trace(q, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(s, c)
    if np.any((s < 1e-12) & (c < 0)):
        raise ValueError(_AT_PI)
    small = s < 1e-300
    axis_times_theta = np.where(
        small[..., None], w, (theta / np.where(small, 1.0, s))[..., None] * w
    )
    # Near θ = π, sin θ loses the axis: read it from the symmetric part instead,
    # (Q + Qᵀ)/2 = cos θ I + (1 - cos θ) a aᵀ, with the sign taken from w.
    near_pi = theta > 2.5
    if np.any(near_pi):
        qs = q[near_pi]
        cs = c[near_pi][..., None, None]
        aat = (0.5 * (qs + np.swapaxes(qs, -1, -2)) - cs * np.eye(3)) / (1.0 - cs)
        col = np.argmax(np.diagonal(aat, axis1=-2, axis2=-1), axis=-1)
        axis = np.take_along_axis(aat, col[:, None, None], axis=-1)[..., 0]
        axis /= np.sqrt(np.sum(axis * axis, axis=-1, keepdims=True))
        sign = np.sign(np.sum(axis * w[near_pi], axis=-1, keepdims=True))
        axis_times_theta[near_pi] = (
            np.where(sign == 0, 1.0, sign) * axis * theta[near_pi][..., None]
        )
    return axis_times_theta


def _logm_rotation3(q: Array) -> Array:
    """Principal logarithm of 3×3 rotations; raises at angle π, where it is not unique."""
    return _hat3(_log_vector3(q))


def _half_sin_ratio(s: Array, theta: Array, sin_s: Array, sin_1: Array) -> Array:
    """``sin(sθ/2)/sin(θ/2)`` from its parts, the series ``s (1 - θ²(s² - 1)/24)`` at small θ."""
    small = theta < 1e-6
    return np.where(
        small, s * (1.0 - theta * theta * (s * s - 1.0) / 24.0), sin_s / np.where(small, 1.0, sin_1)
    )


def _half_sinc(s: Array, theta: Array, sin_s: Array) -> Array:
    """``sin(sθ/2)/θ`` from ``sin_s = sin(sθ/2)``, the series ``s/2 (1 - s²θ²/24)`` at small θ."""
    small = theta < 1e-6
    return np.where(
        small, 0.5 * s * (1.0 - s * s * theta * theta / 24.0), sin_s / np.where(small, 1.0, theta)
    )


def _sym(a: Array) -> Array:
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def _eigh_skew(omega: Array) -> tuple[Array, Array]:
    r"""Unitary eigendecomposition of real skew matrices.

    :math:`i\Omega` is Hermitian, so ``eigh`` gives real :math:`\mu` and unitary
    :math:`U` with :math:`\Omega = U \operatorname{diag}(-i\mu) U^H` (the eigenvalues
    of :math:`\Omega` are :math:`\mp i\theta_k` for the rotation angles of its planes,
    and 0).  Backward stable, also for repeated or clustered eigenvalues.
    """
    return np.linalg.eigh(1j * omega)


def _eigh_skew_refined(omega: Array, q: Array) -> tuple[Array, Array]:
    r""":func:`_eigh_skew` of :math:`\Omega = \log Q`, with the angles re-read from ``Q``.

    The angles ``μ`` from ``eigh`` carry the backward error of :math:`\Omega` and of the
    eigensolver, some ulps of :math:`\|\Omega\|` (about π near the cut locus), which
    the geodesic multiplies by ``t`` -- 1e-14 at ``t = 2.5``, 50 ulps of the point.  The
    eigenvectors are accurate to that error over the gaps between the angles, and the
    Rayleigh quotients :math:`\lambda_j = u_j^HQu_j = e^{-i\mu_j}` to ε, so each angle is
    corrected by the small angle of :math:`\lambda_je^{i\mu_j}` (no branch to choose).
    """
    mu, u = _eigh_skew(omega)
    rayleigh = np.sum(np.conj(u) * (q @ u), axis=-2)
    return mu - np.angle(rayleigh * np.exp(1j * mu)), u


def _expm_skew(omega: Array) -> Array:
    r""":math:`\exp(\Omega) = U \operatorname{diag}(e^{-i\mu}) U^H` of skew matrices, any size."""
    mu, u = _eigh_skew(omega)
    return np.real((u * np.exp(-1j * mu)[..., None, :]) @ np.conj(np.swapaxes(u, -1, -2)))


def _angle_weight(sine: Array, cosine: Array) -> Array:
    r""":math:`\varphi/\sin\varphi` with :math:`\varphi = \operatorname{atan2}(\sin, \cos)`
    (1 where the sine vanishes)."""
    nonzero = sine > 1e-300
    return np.where(nonzero, np.arctan2(sine, cosine) / np.where(nonzero, sine, 1.0), 1.0)


def _logm_rotation(q: Array) -> Array:
    r"""Principal logarithm of rotations of any size; raises where it is not unique.

    A rotation is normal, so its symmetric part :math:`S = (Q + Q^\top)/2` and skew
    part :math:`A = (Q - Q^\top)/2` commute.  On a rotation plane with angle
    :math:`\varphi` they act as :math:`\cos\varphi\,I` and :math:`\sin\varphi\,J`,
    and :math:`\log Q = \varphi J`.  So with :math:`S = P\operatorname{diag}(c)P^\top`
    (real ``eigh``) and :math:`\tilde A = P^\top A P`, the column norms of
    :math:`\tilde A` are the :math:`\sin\varphi_j` of the columns' planes,
    :math:`\varphi_j = \operatorname{atan2}(\sin\varphi_j, c_j)`, and
    :math:`\log Q = P\,\tilde A\,\operatorname{diag}(\varphi_j/\sin\varphi_j)\,P^\top`
    (skew-symmetrised).  The weight :math:`\varphi/\sin\varphi` is a smooth function
    of the eigenvalue away from -1, so clustered angles do no harm; reading the sine
    from :math:`\tilde A` keeps the angle accurate near π.  Where two or more planes have
    angles near π, their eigenvalues of ``S`` cluster at -1 and the planes mix; those
    rotations go through the real Schur form (:func:`_logm_rotation_schur`).  An
    eigenvalue -1 (an angle π, the cut locus) raises ``ValueError``.
    """
    c, p = np.linalg.eigh(_sym(q))
    pt = np.swapaxes(p, -1, -2)
    a = pt @ _skew(q) @ p
    # S and A commute, so A has no entry between eigenvectors of S with different
    # eigenvalues -- except for rounding, and where eigh mixes the vectors of two planes
    # (by an angle θ ~ ε/gap), when entry (i, j) is about θ sin φ_i.  Column j gets the
    # weight w_j = φ_j/sin φ_j, which such an entry should not get: its value in the
    # logarithm is about θ φ_i = θ sin φ_i w_i.  Keeping it errs by θ sin φ_i |w_j - w_i|,
    # dropping it by θ sin φ_i w_i: drop it where w_j > 2 w_i.  That is a plane near π
    # (w = π/δ, δ = π - φ) against the others: an error πε/δ before (2e-6 at δ = 1e-10),
    # ε after; between planes of like angle the entries stay.
    weight = _angle_weight(np.sqrt(np.sum(a * a, axis=-2)), c)
    a = np.where(weight[..., None, :] > 2.0 * weight[..., :, None], 0.0, a)
    s = np.sqrt(np.sum(a * a, axis=-2))
    if np.any((s < 1e-12) & (c < 0)):
        raise ValueError(_AT_PI)
    log = _skew(p @ (a * _angle_weight(s, c)[..., None, :]) @ pt)
    # More than one plane near π: their eigenvalues of S cluster at -1 with gaps
    # (π - φ)², the planes mix, and the weights π/(π - φ) of the mixed columns make an
    # error ε/(π - φ)² (4e-4 at π - φ = 1e-6).  Those rare rotations take the real Schur
    # form instead (below), one by one.
    clustered = np.sum((c < 0) & (s < _NEAR_PI), axis=-1) > 2
    if np.any(clustered):
        log[clustered] = [_logm_rotation_schur(one) for one in q[clustered]]
    return log


#: Sine of the angle below which a plane of angle beyond π/2 counts as near π, for the
#: Schur form of :func:`_logm_rotation`.
_NEAR_PI = 1e-3


def _logm_rotation_schur(q: Array) -> Array:
    r"""Principal logarithm of one rotation from its real Schur form :math:`Q = ZTZ^\top`.

    For a normal matrix ``T`` is block diagonal to rounding, with blocks
    :math:`\begin{pmatrix}c & -s\\ s & c\end{pmatrix}` on the rotation planes (columns of
    ``Z``) and 1 on fixed axes; the logarithm is :math:`\varphi J` on each plane with
    :math:`\varphi = \operatorname{atan2}(s, c)` and ``J`` the exact quarter turn of its
    two columns.  Nothing divides by :math:`\sin\varphi`, so planes near π, however
    many, keep the accuracy ε.  Not batched (LAPACK's ``gees`` via SciPy).
    """
    from scipy.linalg import schur

    t, z = schur(q, output="real")
    n = len(t)
    blocks = np.zeros((n, n))
    k = 0
    while k < n:
        if k + 1 < n and abs(t[k + 1, k]) > 0.0:
            sine = 0.5 * (t[k + 1, k] - t[k, k + 1])
            if abs(sine) < 1e-12 and t[k, k] < 0:
                raise ValueError(_AT_PI)
            phi = np.arctan2(sine, 0.5 * (t[k, k] + t[k + 1, k + 1]))
            blocks[k + 1, k], blocks[k, k + 1] = phi, -phi
            k += 2
        else:
            if t[k, k] < 0:
                raise ValueError(_AT_PI)
            k += 1
    return _skew(z @ blocks @ z.T)


class Rotations(Manifold):
    r"""The special orthogonal group :math:`\mathrm{SO}(n)`, ``n >= 2``.

    Points are rotation matrices of shape ``(n, n)``.  A tangent vector at ``R``
    is stored *left-trivialised*, as the skew matrix :math:`\Omega` of
    :math:`R\Omega \in T_R\mathrm{SO}(n)`, so tangent vectors are skew ``(n, n)``
    arrays.  The metric is :math:`\langle X, Y\rangle = \tfrac12 \operatorname{tr}(X^\top Y)`,
    in which the distance is the rotation angle (for ``n > 3`` the root sum of
    squares of the angles of the rotation planes):
    :math:`\exp_R \Omega = R \exp(\Omega)`, :math:`\log_R S = \log(R^\top S)`,
    :math:`d(R, S) = \|\log(R^\top S)\|`.  ``log`` raises ``ValueError`` where
    :math:`R^\top S` has an eigenvalue -1 (an angle π: the cut locus).

    Parallel transport along :math:`R\exp(s V)` is
    :math:`\Omega \mapsto e^{-V/2}\,\Omega\,e^{V/2}`, and the curvature operator is
    :math:`R(\cdot, V)V = -\tfrac14\operatorname{ad}_V^2` (bi-invariant metric).  With
    :math:`iV = U\operatorname{diag}(\mu)U^H`, :math:`\operatorname{ad}_V` multiplies
    the entry :math:`(a, b)` of :math:`U^H\Omega U` by :math:`-i(\mu_a - \mu_b)`, so
    the eigenvalues are :math:`K_{ab} = (\mu_a - \mu_b)^2/4`: for rotation angles
    :math:`\theta_k` of ``V`` these are :math:`(\theta_a \pm \theta_b)^2/4`,
    :math:`\theta_a^2/4` (odd ``n``, against the fixed axis) and 0 (on the maximal
    torus of ``V``, and between fixed axes).  For ``n = 3`` that is 0 along the
    axis of ``V`` and :math:`\|V\|^2/4` across it (closed forms, Rodrigues'
    formula); ``SO(2)`` is flat.  Other ``n`` use batched Hermitian eigensolvers.

    :meth:`geodesic_tape` keeps the logarithm of the forward pass in decomposed form
    (axis and half-angle sines and cosines for ``n = 3``, the eigendecomposition of
    :math:`iV` otherwise), and :meth:`adjoint_geodesic` is the generic adjoint in
    closed form on it: no logarithm, exponential or eigensolver in the backward pass.

    Parameters
    ----------
    n : int
        The dimension of the rotated space (≥ 2): ``Rotations(3)`` is SO(3).

    Attributes
    ----------
    n : int
        As given.
    point_shape : tuple of int
        ``(n, n)``.
    dim : int
        :math:`n(n-1)/2`.

    Raises
    ------
    TypeError
        For ``n`` that is not a number.
    ValueError
        For ``n`` < 2 or not integral.

    See Also
    --------
    rotations_to_matrices, matrices_to_rotation : scipy ``Rotation`` and quaternions.

    Examples
    --------
    A quarter turn about the z axis: the tangent vector is the skew matrix of the
    rotation vector, the distance its angle, the geodesic midpoint the eighth turn:

    >>> import numpy as np, casteljau
    >>> from scipy.spatial.transform import Rotation
    >>> SO3 = casteljau.Rotations(3)
    >>> quarter = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    >>> np.round(SO3.log(np.eye(3), quarter), 6) + 0.0
    array([[ 0.      , -1.570796,  0.      ],
           [ 1.570796,  0.      ,  0.      ],
           [ 0.      ,  0.      ,  0.      ]])
    >>> round(float(SO3.dist(np.eye(3), quarter)), 6)  # π/2
    1.570796
    >>> half = SO3.geodesic(np.eye(3), quarter, 0.5)
    >>> np.round(Rotation.from_matrix(half).as_euler("xyz", degrees=True), 6) + 0.0
    array([ 0.,  0., 45.])

    :func:`fit` takes scipy rotations directly on ``Rotations(3)``:

    >>> turns = Rotation.from_euler("z", [[0], [30], [90], [100]], degrees=True)
    >>> result = casteljau.fit(SO3, turns, lam=10.0)
    >>> result.converged, result.curve(1.5).shape
    (True, (3, 3))
    """

    ambient_metric = 0.5

    def __init__(self, n: int = 3):
        from ..validation import check_count

        self.n = n = check_count("Rotations: n", n, 2)
        self.point_shape = (n, n)
        self.dim = n * (n - 1) // 2

    def _expm(self, omega: Array) -> Array:
        return _expm_skew3(omega) if self.n == 3 else _expm_skew(omega)

    def exp(self, x: ArrayLike, v: ArrayLike) -> Array:
        return np.asarray(x, dtype=float) @ self._expm(np.asarray(v, dtype=float))

    def _compiled(self, x: Array) -> bool:
        """Whether the SO(3) kernels take a batch of the size of ``x``."""
        return self.n == 3 and _kernels.usable() and x.size >= 9 * _kernels.MIN_BATCH

    def log(self, x: ArrayLike, y: ArrayLike) -> Array:
        x = np.asarray(x, dtype=float)
        if self._compiled(x):
            return _hat3(_kernels.log_vector(x, y))
        q = np.swapaxes(x, -1, -2) @ np.asarray(y, dtype=float)
        return _logm_rotation3(q) if self.n == 3 else _logm_rotation(q)

    def cut_locus_margin(self, x: ArrayLike, y: ArrayLike) -> Array:
        """``π`` minus the largest rotation angle of :math:`x^\\top y` (a rotation by π in
        some plane is the cut locus): the spectral norm of the skew logarithm."""
        if self.n == 3:  # the distance is the rotation angle
            return np.pi - self.dist(x, y)
        angles = np.linalg.svd(self.log(x, y), compute_uv=False)
        return np.pi - angles[..., 0]

    def inner(self, x: ArrayLike, u: ArrayLike, v: ArrayLike) -> Array:
        return 0.5 * np.sum(np.asarray(u) * v, axis=(-2, -1))

    def transport_direction(self, x: ArrayLike, v: ArrayLike, w: ArrayLike) -> Array:
        w = np.asarray(w, dtype=float)
        if self._compiled(w):
            return _kernels.transport_direction(v, w)
        half = self._expm(-0.5 * np.asarray(v, dtype=float))
        return half @ np.asarray(w, dtype=float) @ np.swapaxes(half, -1, -2)

    def transport(self, x: ArrayLike, y: ArrayLike, w: ArrayLike) -> Array:
        return self.transport_direction(x, self.log(x, y), w)

    def vector_transport(
        self, x: ArrayLike, y: ArrayLike, v: ArrayLike, *, ambient: bool = False
    ) -> Array:
        r"""Parallel transport along the geodesic, :math:`W \mapsto E^\top W E` with
        :math:`E = \exp(\tfrac12\log(x^\top y))` (:meth:`transport`), also as the ambient map.

        The conjugation is orthogonal on all :math:`n\times n` matrices, and its inverse is
        the transport back, so a chain of them moves a frame along the curve.  The
        projection (the identity on the skew matrices of the body frame) turns every
        vector by half the angle between the points, a first-order error that the
        preconditioner passes on to every L-BFGS step: 20 rotations about 0.5 rad apart
        took 9 iterations to interpolate (the gradient falling by only 0.15 in each), and
        take 4 with this transport.
        """
        return self.transport(x, y, v)

    def _fused(self, points: Array, ndim: int) -> bool:
        """Whether the compiled quaternion passes take ``points`` (``ndim`` axes, n = 3)."""
        return (
            self.n == 3
            and _kernels.usable()
            and points.ndim == ndim
            and len(points) >= _kernels.MIN_FUSED
        )

    def fused_bezier(self, control, segment, u):
        r"""The whole De Casteljau tree of every evaluation, and its adjoint, compiled (n = 3).

        In unit quaternions, :math:`g(t; p, q) = p \otimes (\cos\frac{t\theta}2,
        \sin\frac{t\theta}2 a)` with :math:`\bar p \otimes q = \pm(\cos\frac\theta2,
        \sin\frac\theta2 a)`: the geodesic of :meth:`geodesic_tape` at every node; the
        backward pass is :meth:`adjoint_geodesic` in axis vectors, summed by segment
        (:func:`casteljau.curve.bezier_with_adjoint`; tests compare the two).
        """
        u = np.asarray(u, dtype=float)
        control = np.asarray(control)
        if not self._fused(u, 1) or control.ndim != 4:
            return None
        return _kernels.bezier(control, segment, u)

    def fused_second_differences(self, left, centre, right, weight, gradient):
        """The weighted second differences and their gradients in one compiled pass (n = 3).

        The formulas of :func:`casteljau.discretisation.second_differences` in quaternions:
        the midpoints without a transcendental call, the residuals with one ``atan2``
        each, and the midpoint adjoint at t = 1/2 in closed form (tests compare the two).
        """
        centre = np.asarray(centre, dtype=float)
        if (
            not self._fused(centre, 3)
            or np.shape(left) != centre.shape
            or np.shape(right) != centre.shape
        ):
            return None
        return _kernels.second_differences(left, centre, right, weight, gradient)

    # -- geodesics and their adjoints, reusing the forward pass ------------------

    def geodesic(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> Array:
        return self.geodesic_tape(x, y, t)[0]

    def _tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple:
        r"""What the geodesic and its adjoint share: the logarithm, decomposed.

        ``n = 3``: the axis vector ``v`` of :math:`V = \log(X^\top Y)`, its angle
        :math:`\theta = \|v\|` and the half-angle sines and cosines
        :math:`\cos\frac\theta2, \sin\frac\theta2, \cos\frac{t\theta}2, \sin\frac{t\theta}2`
        (each ``(..., 1)``).  Other ``n``: :math:`iV = U\operatorname{diag}(\mu)U^H`.
        """
        x = np.asarray(x, dtype=float)
        q = np.swapaxes(x, -1, -2) @ np.asarray(y, dtype=float)
        if self.n != 3:
            return _eigh_skew_refined(_logm_rotation(q), q)
        v = _log_vector3(q)
        theta = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
        half = 0.5 * theta
        t_half = np.asarray(t, dtype=float)[..., None] * half
        return v, theta, np.cos(half), np.sin(half), np.cos(t_half), np.sin(t_half)

    def geodesic_tape(self, x: ArrayLike, y: ArrayLike, t: ArrayLike) -> tuple[Array, tuple]:
        r""":math:`X\exp(tV)` and the tape of :meth:`_tape`.

        ``n = 3``: Rodrigues' formula in half angles,
        :math:`\exp(tV) = \cos(t\theta) I + \frac{\sin t\theta}{\theta}V
        + \frac{1 - \cos t\theta}{\theta^2}vv^\top`; other ``n``:
        :math:`U\operatorname{diag}(e^{-it\mu})U^H`.
        """
        x = np.asarray(x, dtype=float)
        if self._compiled(x):
            return _kernels.geodesic_tape(x, y, t)
        tape = self._tape(x, y, t)
        if self.n != 3:
            mu, u = tape
            phase = np.exp(-1j * np.asarray(t, dtype=float)[..., None] * mu)
            step = np.real((u * phase[..., None, :]) @ np.conj(np.swapaxes(u, -1, -2)))
            return x @ step, tape
        v, theta, _, _, cos_th, sin_th = tape
        t = np.asarray(t, dtype=float)[..., None]
        sinc = _half_sinc(t, theta, sin_th)  # sin(tθ/2)/θ
        a = (2.0 * cos_th * sinc)[..., None]  # sin(tθ)/θ
        b = (2.0 * sinc * sinc)[..., None]  # (1 - cos tθ)/θ²
        c = (1.0 - 2.0 * sin_th * sin_th)[..., None]  # cos(tθ)
        step = c * np.eye(3) + a * _hat3(v) + b * (v[..., :, None] * v[..., None, :])
        return x @ step, tape

    def adjoint_geodesic(
        self, x: ArrayLike, y: ArrayLike, t: ArrayLike, w: ArrayLike, tape: object = None
    ) -> tuple[Array, Array]:
        r"""Closed form of the generic adjoint (:meth:`Manifold.adjoint_geodesic`).

        Along :math:`X\exp(sV)` the left-trivialised velocity is ``V`` itself and
        transport by ``s`` is :math:`\Omega \mapsto e^{-sV/2}\Omega e^{sV/2}`, so all
        of it is diagonal where ``V`` is.  ``n = 3``, in axis vectors: split
        :math:`\omega` (of ``w``) into its part along ``v`` and the rest; the part
        along gets the linear weights ``1 - t`` and ``t``, the rest is rotated about
        ``v`` by :math:`t\theta/2` (to ``x``), resp. :math:`-(1-t)\theta/2` (to ``y``), and
        scaled by :math:`\sin(s\theta/2)/\sin(\theta/2)`, ``s = 1 - t``, resp. ``t``.
        Other ``n``: with :math:`\tilde W = U^H w U` and
        :math:`\Delta_{ab} = \mu_a - \mu_b`, multiply :math:`\tilde W_{ab}` by
        :math:`e^{-it\Delta_{ab}/2}\beta(\Delta_{ab}^2/4, 1 - t)` (to ``x``), resp.
        :math:`e^{i(1-t)\Delta_{ab}/2}\beta(\Delta_{ab}^2/4, t)` (to ``y``), and
        transform back.  No logarithm, exponential or eigensolver given the tape.
        """
        w = np.asarray(w, dtype=float)
        if tape is None:
            tape = self.geodesic_tape(x, y, t)[1] if self._compiled(w) else self._tape(x, y, t)
        if isinstance(tape, _kernels.KernelTape):
            return _kernels.adjoint(tape, w)
        if self.n != 3:
            mu, u = tape
            uh = np.conj(np.swapaxes(u, -1, -2))
            coords = uh @ w @ u
            t = self.expand(t)
            delta = mu[..., :, None] - mu[..., None, :]
            kappa = 0.25 * delta * delta
            to_x = beta_weight(kappa, 1.0 - t) * np.exp(-0.5j * t * delta)
            to_y = beta_weight(kappa, t) * np.exp(0.5j * (1.0 - t) * delta)
            return (
                _skew(np.real(u @ (to_x * coords) @ uh)),
                _skew(np.real(u @ (to_y * coords) @ uh)),
            )
        v, theta, cos_h, sin_h, cos_th, sin_th = tape
        t = np.asarray(t, dtype=float)[..., None]
        s = 1.0 - t
        sin_sh = sin_h * cos_th - cos_h * sin_th  # sin((1 - t)θ/2)
        cos_sh = cos_h * cos_th + sin_h * sin_th  # cos((1 - t)θ/2)
        omega = _skew_vee3(w)
        d2 = theta * theta
        along = (_dot3(v, omega) / np.where(d2 > 0, d2, 1.0)) * v
        rest = omega - along
        cross = _cross3(v, omega)  # θ · (axis × rest)
        r_x = _half_sin_ratio(s, theta, sin_sh, sin_h)
        r_y = _half_sin_ratio(t, theta, sin_th, sin_h)
        w_x = s * along + (r_x * cos_th) * rest + (r_x * _half_sinc(t, theta, sin_th)) * cross
        w_y = t * along + (r_y * cos_sh) * rest - (r_y * _half_sinc(s, theta, sin_sh)) * cross
        return _hat3(w_x), _hat3(w_y)

    def jacobi_scale(self, x: ArrayLike, v: ArrayLike, w: ArrayLike, s: ArrayLike) -> Array:
        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        s = self.expand(s)
        if self.n == 2:
            return s * w
        if self.n == 3:
            d2 = self.inner(x, v, v)[..., None, None]
            along = (self.inner(x, w, v)[..., None, None] / np.where(d2 > 0, d2, 1.0)) * v
            return s * along + beta_weight(d2 / 4.0, s) * (w - along)
        mu, u = _eigh_skew(v)
        uh = np.conj(np.swapaxes(u, -1, -2))
        kappa = 0.25 * (mu[..., :, None] - mu[..., None, :]) ** 2
        scaled = beta_weight(kappa, s) * (uh @ w @ u)
        return _skew(np.real(u @ scaled @ uh))

    def check_point(self, x: ArrayLike, atol: float = 1e-8) -> Array:
        x = self._as_points(x)
        gram = np.swapaxes(x, -1, -2) @ x
        err = np.max(np.abs(gram - np.eye(self.n)), axis=(-2, -1), initial=0.0)
        if np.any(err > atol):
            raise ValueError(
                f"{self!r}: points must be orthogonal matrices "
                f"(largest |RᵀR - I| {np.max(err):.3g})"
            )
        if np.any(np.linalg.det(x) <= 0):
            raise ValueError(f"{self!r}: points must have determinant +1")
        return x

    def project(self, x: ArrayLike) -> Array:
        u, _, vt = np.linalg.svd(np.asarray(x, dtype=float))
        d = np.sign(np.linalg.det(u @ vt))
        u[..., :, -1] *= d[..., None]
        return u @ vt

    def to_tangent(self, x: ArrayLike, v: ArrayLike) -> Array:
        return _skew(np.asarray(v, dtype=float))

    def random_point(self, rng: np.random.Generator, size=()) -> Array:
        size = (size,) if np.isscalar(size) else tuple(size)
        return self.project(rng.standard_normal(size + self.point_shape))

    def __repr__(self) -> str:
        return f"Rotations({self.n})"
