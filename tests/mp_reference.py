r"""mpmath references for every manifold's maps, and the input-rounding floor that judges them.

Shared by ``tests/test_mp_accuracy.py`` and ``benchmarks/accuracy.py``.  Only the public maps
of the manifolds are called (``exp``, ``log``, ``dist``, ``transport``, ``geodesic``,
``adjoint_geodesic``), so this runs against any version of the package.

**References.**  Every map is recomputed from its closed form in mpmath at ``DIGITS`` = 40
significant digits (``FD_DIGITS`` = 60 for the adjoints, see below), with the float64 inputs
taken as exact and first projected onto the manifold (resp. the tangent space) *in mp*: a
float64 point is a rounded point of the manifold, and the reference evaluates the map at the
nearby exact one.  The formulas are the mathematics of the docstrings, implemented
independently of the package (different factorisations: ``expm`` of skew matrices through a
Hermitian eigensolver, ``logm`` of rotations through a Hermitian matrix with the same
eigenvectors, SPD matrix functions through the symmetric eigensolver, Grassmann geodesics as
:math:`e^{t\hat V}X`).

**Adjoints** are checked through their defining identity
:math:`\langle (D_x g(t))^*[w], \xi\rangle_x = \langle w, D_x g(t)[\xi]\rangle_{g(t)}`
(and the same at ``y``) for random tangent :math:`\xi`: the right side is the forward
differential of the mp geodesic by central differences at 60 digits with step 1e-20
(truncation :math:`\sim h^2 = 10^{-40}`, rounding :math:`\sim 10^{-60}/h = 10^{-40}`
relative, both negligible), along a curve through ``x`` with velocity :math:`\xi`.

**Input-rounding floor.**  For each case, the float64 inputs are perturbed coordinatewise by
random relative amounts :math:`\pm(\tfrac12 \ldots 1)\,2^{-53}` (``DRAWS`` = 3 draws),
projected back onto the manifold and tangent spaces in mp (the perturbed input stays on the
manifold), and the reference recomputed; the floor is the largest deviation from
the unperturbed reference.  It is how far the exact answer moves when the inputs move by one
rounding, so no float64 algorithm can promise better.  Errors and floors are measured in the
same norm: the largest absolute ambient coordinate of the output (a tangent vector in the
package's convention, a point as itself, a Grassmann point as its projector
:math:`XX^\top`, a distance or an adjoint pairing as a number).

**Acceptance.**  A float64 result passes when its error is at most ``C * floor + tiny``, with
``C = 32`` and ``tiny = C * 2**-52 * scale``: ``scale`` is the output's own size (its largest
coordinate; for a pairing :math:`\langle a, \xi\rangle`, the larger of
:math:`\sum_i|a_i (G\xi)_i|`, ``G`` the metric, and :math:`\|w\|\|\xi\|`, the pairing being
linear in ``w``).  ``tiny`` is the output's own rounding, which the floor does not always see:
an exact answer may not move at all under input rounding (the ``x``-part of the adjoint at
``t = 1`` is 0 for all inputs) and yet a float64 result is at best rounded.  ``C = 32``: a
backward-stable algorithm of a few dozen operations has a backward error of a few ulps per
input, and a few random perturbations can underestimate the most sensitive direction by a
factor up to about the root of the number of input coordinates; unstable formulas miss the
floor by orders of magnitude (e.g. :math:`\pi\varepsilon/\delta` against
:math:`\varepsilon` at a rotation angle :math:`\pi - \delta`).

**Cases.**  Each reference class generates its float64 cases per regime (seeded; see
``regimes`` for the domains), geodesics and adjoints at ``TIMES`` (ends, inside, extrapolated;
[0, 1] only where a regime says so), ``w`` of an adjoint a random unit tangent vector at the
float64 :math:`g(t)` the package returns.  Every map runs unbatched and on a batch of
``BATCH`` copies (the compiled kernels' path); the larger error counts.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from mpmath import mp

DIGITS = 40
FD_DIGITS = 60
FD_STEP = "1e-20"
DRAWS = 3
C = 32.0
UNIT_ROUNDOFF = 2.0**-53
ULP = 2.0**-52
#: the times of geodesics and adjoints: ends, inside, and extrapolated on both sides
TIMES = (0.0, 0.3, 1.0, -1.5, 2.5)
INTERPOLATION_TIMES = (0.0, 0.3, 1.0)
#: batch size of the second (batched) float64 evaluation: the compiled kernels take batches
#: from 8 points on (Sphere, Rotations(3)); every case is also evaluated unbatched
BATCH = 8
OPERATIONS = ("exp", "log", "dist", "transport", "geodesic", "adjoint")

_mpf = np.frompyfunc(mp.mpf, 1, 1)  # mp.mpf(float) is exact at any precision above 53 bits
_re = np.frompyfunc(mp.re, 1, 1)


def mpa(a) -> np.ndarray:
    """A float array as an object array of exact mpf numbers."""
    a = np.asarray(a, dtype=float)
    return np.asarray(_mpf(a), dtype=object).reshape(a.shape)


def ufunc(f, a) -> np.ndarray:
    """``f`` applied to each entry of an object array."""
    return np.asarray(np.frompyfunc(f, 1, 1)(a), dtype=object).reshape(np.shape(a))


def max_abs(a) -> mp.mpf:
    """Largest absolute entry (0 for an empty array)."""
    return max((abs(z) for z in np.ravel(a)), default=mp.zero)


def _mat(a):
    return mp.matrix(np.asarray(a, dtype=object).tolist())


def _arr(m) -> np.ndarray:
    return np.array(m.tolist(), dtype=object)


def _eigh(a) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and orthonormal eigenvectors of a real symmetric or Hermitian matrix."""
    e, q = mp.eigh(_mat(a))
    return _arr(e).ravel(), _arr(q)


def _sym(a) -> np.ndarray:
    return (a + a.T) / 2


def _skew(a) -> np.ndarray:
    return (a - a.T) / 2


def _spectral(a, f) -> np.ndarray:
    r""":math:`f(A) = Q\,\mathrm{diag}(f(\lambda))\,Q^\top` of a symmetric matrix."""
    lam, q = _eigh(a)
    return _sym((q * ufunc(f, lam)[None, :]) @ q.T)


def _expm_skew(omega, ts) -> list[np.ndarray]:
    r""":math:`e^{t\Omega}` of a real skew matrix for each ``t``: with
    :math:`i\Omega = U\,\mathrm{diag}(\mu)\,U^H` (Hermitian), :math:`e^{t\Omega} =
    U\,\mathrm{diag}(e^{-it\mu})\,U^H`."""
    mu, u = _eigh(omega * mp.mpc(0, 1))
    uh = ufunc(mp.conj, u).T
    return [_re((u * ufunc(lambda m, t=t: mp.exp(-1j * t * m), mu)[None, :]) @ uh) for t in ts]


def _polar(a) -> np.ndarray:
    r"""Orthonormal polar factor :math:`A (A^\top A)^{-1/2}` (the nearest orthonormal basis)."""
    return a @ _spectral(a.T @ a, lambda s: 1 / mp.sqrt(s))


# -- references ----------------------------------------------------------------------------


class Reference:
    r"""The maps of one manifold in mp, on mp (object) arrays lying on the manifold.

    Subclasses give ``point`` (projection of an ambient array onto the manifold), ``tangent``
    (onto :math:`T_x`), ``exp``, ``log``, ``dist``, ``transport``, ``geodesic`` (a list, one
    point per ``t``), ``curve`` (a smooth curve through ``x`` with velocity :math:`\xi`), and
    the float64 case generators ``float_point_pair`` / ``float_tangent``.
    """

    #: regime name -> the domain it covers (shown in the table)
    regimes: dict[str, str]
    #: regimes whose geodesics and adjoints are taken at t in [0, 1] only: extrapolating a
    #: long geodesic of a Hadamard manifold leaves the domain float64 can represent
    interpolation_only: ClassVar[frozenset[str]] = frozenset()

    def times(self, regime: str) -> tuple[float, ...]:
        return INTERPOLATION_TIMES if regime in self.interpolation_only else TIMES

    def key(self, p):
        """A point in a representative-independent form, for comparisons."""
        return p

    def dual(self, x, u):
        r""":math:`Gu` with :math:`\langle u, v\rangle_x = \sum (Gu)_i v_i`."""
        return u

    def inner(self, x, u, v):
        return np.sum(self.dual(x, u) * v)

    def velocity(self, p, dp):
        """The tangent vector (package convention) of an ambient derivative ``dp`` at ``p``."""
        return dp

    def align(self, p_ref, p_float, u):
        """A tangent vector at ``p_ref`` re-expressed at the float64 representative ``p_float``."""
        return u

    def curve(self, x, xi, h):
        return self.point(x + h * xi)

    def cases(self, regime: str, rng: np.random.Generator, count: int) -> list[dict]:
        """``count`` float64 cases ``{x, y, v, w}`` (``v``, ``w`` tangent at ``x``)."""
        out = []
        for i in range(count):
            x, y, v_norm = self.float_point_pair(regime, rng, i)
            out.append(
                {
                    "x": x,
                    "y": y,
                    "v": self.float_tangent(x, rng, v_norm),
                    "w": self.float_tangent(x, rng, 1.0),
                }
            )
        return out


def _unit(g):
    return g / np.linalg.norm(g)


def _cycle(values, i):
    return values[i % len(values)]


# in this order: the small default sets take the first one or two
TINY_DISTANCES = (1e-12, 0.0, 1e-8)
CUT_MARGINS = (1e-10, 1e-4, 1e-7)


class EuclideanRef(Reference):
    """ℝⁿ: :math:`x + v`, :math:`y - x`, :math:`|y - x|`, transport the identity."""

    regimes: ClassVar[dict[str, str]] = {
        "random": "ℝⁿ: coordinates of size ≤ 10³",
        "tiny": "ℝⁿ: |y − x| ∈ {1e-8, 1e-12, 0} at |x| ~ 1",
    }

    def __init__(self, n: int):
        self.n = n

    def point(self, a):
        return a

    def tangent(self, x, a):
        return a

    def exp(self, x, v):
        return x + v

    def log(self, x, y):
        return y - x

    def dist(self, x, y):
        return mp.sqrt(np.sum((y - x) ** 2))

    def transport(self, x, y, w):
        return w

    def geodesic(self, x, y, ts):
        return [x + t * (y - x) for t in ts]

    def float_point_pair(self, regime, rng, i):
        if regime == "random":
            scale = 10.0 ** rng.uniform(-1, 3)
            return scale * rng.standard_normal(self.n), scale * rng.standard_normal(self.n), scale
        d = _cycle(TINY_DISTANCES, i)
        x = rng.standard_normal(self.n)
        return x, x + d * _unit(rng.standard_normal(self.n)), d

    def float_tangent(self, x, rng, norm):
        return norm * _unit(rng.standard_normal(self.n))


class _FramedRef(Reference):
    """A reference whose ``log`` and ``dist`` come from ``_frame(x, y) = (d, unit)``, the
    distance and the unit initial velocity (the sphere's and the hyperboloid's)."""

    def log(self, x, y):
        d, unit = self._frame(x, y)
        return d * unit

    def dist(self, x, y):
        return self._frame(x, y)[0]


class SphereRef(_FramedRef):
    r"""Sⁿ ⊂ ℝⁿ⁺¹: :math:`\exp_x v = \cos|v|\,x + \sin|v|\,v/|v|`; with
    :math:`u = y - \langle x, y\rangle x`,
    :math:`d = \operatorname{atan2}(|u|, \langle x, y\rangle)`, :math:`\log_x y = d\,u/|u|`;
    transport :math:`w + \langle w, \hat u\rangle((\cos d - 1)\hat u - \sin d\,x)`;
    :math:`g(t) = \cos(td)\,x + \sin(td)\,\hat u`."""

    regimes: ClassVar[dict[str, str]] = {
        "random": "Sⁿ: d(x, y) ≤ 3, |v| ≤ 7",
        "tiny": "Sⁿ: d(x, y) ∈ {1e-8, 1e-12, 0}",
        "antipodal": "Sⁿ: d(x, y) = π − δ, δ ∈ {1e-4, 1e-7, 1e-10}",
    }

    def __init__(self, n: int):
        self.n = n

    def point(self, a):
        return a / mp.sqrt(np.sum(a * a))

    def tangent(self, x, a):
        return a - np.sum(x * a) * x

    def _frame(self, x, y):
        c = np.sum(x * y)
        u = y - c * x
        s = mp.sqrt(np.sum(u * u))
        if s == 0 and c < 0:
            raise ValueError("antipodal")
        return mp.atan2(s, c), (u / s if s > 0 else u * 0)

    def exp(self, x, v):
        d = mp.sqrt(np.sum(v * v))
        return mp.cos(d) * x + (mp.sin(d) / d if d > 0 else 1) * v

    def transport(self, x, y, w):
        d, unit = self._frame(x, y)
        return w + np.sum(w * unit) * ((mp.cos(d) - 1) * unit - mp.sin(d) * x)

    def geodesic(self, x, y, ts):
        d, unit = self._frame(x, y)
        return [mp.cos(t * d) * x + mp.sin(t * d) * unit for t in ts]

    def float_point_pair(self, regime, rng, i):
        x = _unit(rng.standard_normal(self.n + 1))
        if regime == "random":
            d, v_norm = rng.uniform(0.1, 3.0), rng.uniform(0.0, 7.0)
        elif regime == "tiny":
            d = v_norm = _cycle(TINY_DISTANCES, i)
        else:
            d = v_norm = np.pi - _cycle(CUT_MARGINS, i)
        u = self.float_tangent(x, rng, 1.0)
        return x, _unit(np.cos(d) * x + np.sin(d) * u), v_norm

    def float_tangent(self, x, rng, norm):
        g = rng.standard_normal(x.shape)
        return norm * _unit(g - (g @ x) * x)


def _minkowski(a, b):
    return np.sum(a[1:] * b[1:]) - a[0] * b[0]


class HyperbolicRef(_FramedRef):
    r"""Hⁿ, hyperboloid model: with :math:`u = y + \langle x, y\rangle_M x` (computed as
    :math:`(y - x) + \langle x, y - x\rangle_M x`, no cancellation at small distances),
    :math:`d = \operatorname{arsinh}\|u\|_M`, :math:`\log_x y = d\,u/\|u\|_M`;
    :math:`\exp_x v = \cosh\|v\|\,x + \sinh\|v\|\,v/\|v\|`; transport
    :math:`w + \langle w, \hat u\rangle_M((\cosh d - 1)\hat u + \sinh d\,x)`;
    :math:`g(t) = \cosh(td)\,x + \sinh(td)\,\hat u`.  Points are projected by re-lifting the
    time coordinate, tangent vectors by the Euclidean-orthogonal projection onto
    :math:`\{v : \langle x, v\rangle_M = 0\}` (the nearest tangent vector: the Minkowski
    projection would stretch a rounding error by :math:`|x|^2`)."""

    regimes: ClassVar[dict[str, str]] = {
        "origin": "Hⁿ: points within distance 1.5 of the origin, d(x, y) ≤ 3, |v| ≤ 3",
        "far": "Hⁿ: points within distance 10 of the origin (5 ≤ r ≤ 10), |v| ≤ 10, t ∈ [0, 1]",
        "close": "Hⁿ: d(x, y) ∈ {1, 1e-8, 1e-12, 0}, points within distance 10 of the origin",
    }
    interpolation_only = frozenset({"far"})

    def __init__(self, n: int):
        self.n = n

    def point(self, a):
        out = a.copy()
        out[0] = mp.sqrt(1 + np.sum(a[1:] * a[1:]))
        return out

    def tangent(self, x, a):
        normal = x.copy()
        normal[0] = -x[0]  # the Euclidean normal of the tangent space: J x
        return a - (np.sum(normal * a) / np.sum(normal * normal)) * normal

    def dual(self, x, u):
        out = u.copy()
        out[0] = -u[0]
        return out

    def _frame(self, x, y):
        diff = y - x
        u = diff + _minkowski(x, diff) * x
        s = mp.sqrt(max(_minkowski(u, u), 0))
        return mp.asinh(s), (u / s if s > 0 else u * 0)

    def exp(self, x, v):
        d = mp.sqrt(max(_minkowski(v, v), 0))
        return mp.cosh(d) * x + (mp.sinh(d) / d if d > 0 else 1) * v

    def transport(self, x, y, w):
        d, unit = self._frame(x, y)
        return w + _minkowski(w, unit) * ((mp.cosh(d) - 1) * unit + mp.sinh(d) * x)

    def geodesic(self, x, y, ts):
        d, unit = self._frame(x, y)
        return [mp.cosh(t * d) * x + mp.sinh(t * d) * unit for t in ts]

    def _float_at(self, r, rng):
        direction = _unit(rng.standard_normal(self.n))
        return np.concatenate([[np.cosh(r)], np.sinh(r) * direction])

    def float_point_pair(self, regime, rng, i):
        if regime == "origin":
            x, y = (
                self._float_at(rng.uniform(0, 1.5), rng),
                self._float_at(rng.uniform(0, 1.5), rng),
            )
            return x, y, rng.uniform(0, 3)
        if regime == "far":
            x, y = self._float_at(rng.uniform(5, 10), rng), self._float_at(rng.uniform(5, 10), rng)
            return x, y, rng.uniform(0, 10)
        x = self._float_at(rng.uniform(0, 10), rng)
        d = _cycle((1.0, *TINY_DISTANCES), i)
        u = self.float_tangent(x, rng, 1.0)
        return x, np.cosh(d) * x + np.sinh(d) * u, d

    def float_tangent(self, x, rng, norm):
        # isotropic in T_x: the boost taking the origin to x applied to a random direction
        zeta = _unit(rng.standard_normal(self.n))
        radius = np.linalg.norm(x[1:])
        e = x[1:] / radius if radius > 0 else np.eye(self.n)[0]
        along = zeta @ e
        v = np.concatenate([[along * radius], zeta + along * (x[0] - 1.0) * e])
        return norm * v


class RotationsRef(Reference):
    r"""SO(n), tangent vectors left-trivialised (skew), metric :math:`\tfrac12\operatorname{tr}`:
    :math:`\exp_R\Omega = R\,e^\Omega`; with :math:`R^\top S = U\operatorname{diag}(\lambda)U^H`
    (unitary, see ``_eig``), :math:`\log_R S = U\operatorname{diag}(\log\lambda)U^H`
    (principal branch), :math:`d = (\tfrac12\sum|\log\lambda|^2)^{1/2}`, transport
    :math:`e^{-L/2}\,\Omega\,e^{L/2}` and :math:`g(t) = R\,U\operatorname{diag}(\lambda^t)U^H`.
    Points are projected by the polar factor."""

    regimes: ClassVar[dict[str, str]] = {
        "random": "SO(n): independent random rotations, |Ω| ≤ 6",
        "tiny": "SO(n): d(R, S) ∈ {1e-8, 1e-12, 0}",
        "near-pi": "SO(n): largest angle of RᵀS = π − δ, δ ∈ {1e-4, 1e-7, 1e-10}",
    }

    def __init__(self, n: int):
        self.n = n

    def point(self, a):
        return _polar(a)

    def tangent(self, x, a):
        return _skew(a)

    def dual(self, x, u):
        return u / 2

    def velocity(self, p, dp):
        return _skew(p.T @ dp)

    def curve(self, x, xi, h):
        # x exp(h ξ) to O(h³); orthogonal to O(h⁴), far below the working precision
        step = h * xi
        return x @ (np.eye(self.n, dtype=object) + step + step @ step / 2)

    def _eig(self, x, y):
        r"""Principal logarithms of the eigenvalues of :math:`Q = R^\top S` and its unitary
        eigenvectors ``U``, ``U^H``.  ``Q`` is normal: its eigenvectors are those of the
        Hermitian :math:`H = \tfrac12(Q + Q^\top) - \tfrac{ic}2(Q - Q^\top)`, with eigenvalues
        :math:`\cos\varphi + c\sin\varphi` for :math:`e^{i\varphi}` (distinct for distinct
        :math:`e^{i\varphi}` but for a non-generic coincidence; ``c`` fixed, irrational), and
        :math:`\lambda_j = u_j^H Q u_j`.  A Hermitian eigensolver is backward stable and far
        faster in mp than the general one."""
        q = x.T @ y
        c = (mp.sqrt(5) - 1) / 2
        _, u = _eigh(_sym(q) - (c * mp.mpc(0, 1)) * _skew(q))
        uh = ufunc(mp.conj, u).T
        lam = [np.sum(uh[j] * (q @ u[:, j])) for j in range(self.n)]
        return np.array([mp.log(z) for z in lam], dtype=object), u, uh

    def _power(self, logs, v, vi, t):
        return _re((v * np.array([mp.exp(t * z) for z in logs], dtype=object)[None, :]) @ vi)

    def exp(self, x, v):
        return x @ _expm_skew(v, (1,))[0]

    def log(self, x, y):
        logs, v, vi = self._eig(x, y)
        return _skew(_re((v * logs[None, :]) @ vi))

    def dist(self, x, y):
        logs = self._eig(x, y)[0]
        return mp.sqrt(sum(abs(z) ** 2 for z in logs) / 2)

    def transport(self, x, y, w):
        half = self._power(*self._eig(x, y), mp.mpf(-0.5))
        return half @ w @ half.T

    def geodesic(self, x, y, ts):
        logs, v, vi = self._eig(x, y)
        return [x @ self._power(logs, v, vi, t) for t in ts]

    def _float_rotation(self, rng):
        q, r = np.linalg.qr(rng.standard_normal((self.n, self.n)))
        q = q * np.sign(np.diag(r))
        if np.linalg.det(q) < 0:
            q[:, 0] = -q[:, 0]
        return q

    def _float_angles(self, angles, rng):
        """A rotation with the given plane angles, in random planes."""
        block = np.eye(self.n)
        for j, a in enumerate(angles):
            c, s = np.cos(a), np.sin(a)
            block[2 * j : 2 * j + 2, 2 * j : 2 * j + 2] = [[c, -s], [s, c]]
        p = self._float_rotation(rng)
        return p @ block @ p.T

    def float_point_pair(self, regime, rng, i):
        x = self._float_rotation(rng)
        planes = self.n // 2
        if regime == "random":
            return x, self._float_rotation(rng), rng.uniform(0, 6)
        if regime == "tiny":
            d = _cycle(TINY_DISTANCES, i)
            angles = d * _unit(rng.uniform(0.5, 1.0, planes))
            return x, x @ self._float_angles(angles, rng), d
        angles = np.sort(rng.uniform(0.3, 2.5, planes))
        angles[-1] = np.pi - _cycle(CUT_MARGINS, i)
        return x, x @ self._float_angles(angles, rng), np.pi - _cycle(CUT_MARGINS, i)

    def float_tangent(self, x, rng, norm):
        g = rng.standard_normal((self.n, self.n))
        g = g - g.T
        return norm * g / np.sqrt(0.5 * np.sum(g * g))


class SPDRef(Reference):
    r"""SPD(n), affine-invariant metric :math:`\operatorname{tr}(X^{-1}UX^{-1}V)`: with
    :math:`M = X^{-1/2}YX^{-1/2}` (matrix functions by the symmetric eigensolver),
    :math:`\exp_X V = X^{1/2}e^{X^{-1/2}VX^{-1/2}}X^{1/2}`,
    :math:`\log_X Y = X^{1/2}\log(M)X^{1/2}`, :math:`d = \|\log M\|_F`,
    transport :math:`EWE^\top` with :math:`E = X^{1/2}M^{1/2}X^{-1/2} = (YX^{-1})^{1/2}`, and
    :math:`g(t) = X^{1/2}M^tX^{1/2}`.  Points and tangent vectors are projected by
    symmetrising."""

    regimes: ClassVar[dict[str, str]] = {
        "random": "SPD(n): exp(S), S standard normal symmetric",
        "far": "SPD(n): points at distance 5 to 10 from I (condition ≤ 1e6), |v| ≤ 10, t ∈ [0, 1]",
        "ill": "SPD(n): condition numbers 1e2 … 1e10 (each point), |v| = 1, t ∈ [0, 1]",
        "tiny": "SPD(n): d(X, Y) ∈ {1e-8, 1e-12, 0}, condition ≤ 1e4",
    }

    interpolation_only = frozenset({"far", "ill"})

    def __init__(self, n: int):
        self.n = n

    def point(self, a):
        return _sym(a)

    def tangent(self, x, a):
        return _sym(a)

    def _roots(self, x):
        lam, q = _eigh(x)
        root = _sym((q * ufunc(mp.sqrt, lam)[None, :]) @ q.T)
        inverse = _sym((q * ufunc(lambda s: 1 / mp.sqrt(s), lam)[None, :]) @ q.T)
        return root, inverse

    def dual(self, x, u):
        _, inverse = self._roots(x)
        xi = inverse @ inverse
        return xi @ u @ xi

    def _whitened(self, x, y):
        root, inverse = self._roots(x)
        return root, inverse, _sym(inverse @ y @ inverse)

    def exp(self, x, v):
        root, _, m = self._whitened(x, v)
        return _sym(root @ _spectral(m, mp.exp) @ root)

    def log(self, x, y):
        root, _, m = self._whitened(x, y)
        return _sym(root @ _spectral(m, mp.log) @ root)

    def dist(self, x, y):
        lam, _ = _eigh(self._whitened(x, y)[2])
        return mp.sqrt(sum(mp.log(s) ** 2 for s in lam))

    def transport(self, x, y, w):
        root, inverse, m = self._whitened(x, y)
        e = root @ _spectral(m, mp.sqrt) @ inverse
        return _sym(e @ w @ e.T)

    def geodesic(self, x, y, ts):
        root, _, m = self._whitened(x, y)
        lam, q = _eigh(m)
        return [
            _sym(root @ ((q * ufunc(lambda s, t=t: s**t, lam)[None, :]) @ q.T) @ root) for t in ts
        ]

    def _float_spd(self, log_eigenvalues, rng):
        q, _ = np.linalg.qr(rng.standard_normal((self.n, self.n)))
        return _float_sym((q * np.exp(log_eigenvalues)) @ q.T)

    def _float_condition(self, kappa, rng):
        logs = np.linspace(-0.5, 0.5, self.n) * np.log(kappa)
        return self._float_spd(logs + rng.normal(0, 1), rng)

    def float_point_pair(self, regime, rng, i):
        if regime == "random":
            lam = [
                np.linalg.eigvalsh(_float_sym(rng.standard_normal((self.n, self.n)))) for _ in "xy"
            ]
            return self._float_spd(lam[0], rng), self._float_spd(lam[1], rng), rng.uniform(0, 3)
        if regime == "far":
            pair = [
                self._float_spd(rng.uniform(5, 10) * _unit(rng.standard_normal(self.n)), rng)
                for _ in "xy"
            ]
            return pair[0], pair[1], rng.uniform(0, 10)
        if regime == "ill":
            kappa = 10.0 ** _cycle((10, 4, 8, 2, 6), i)
            return self._float_condition(kappa, rng), self._float_condition(kappa, rng), 1.0
        x = self._float_condition(10.0 ** rng.uniform(0, 4), rng)
        d = _cycle(TINY_DISTANCES, i)
        lam, q = np.linalg.eigh(x)
        root = (q * np.sqrt(lam)) @ q.T
        s = _float_sym(rng.standard_normal((self.n, self.n)))
        mu, p = np.linalg.eigh(d * s / np.linalg.norm(s))
        return x, _float_sym(root @ ((p * np.exp(mu)) @ p.T) @ root), d

    def float_tangent(self, x, rng, norm):
        lower = np.linalg.cholesky(x)
        s = _float_sym(rng.standard_normal((self.n, self.n)))
        return _float_sym(lower @ (norm * s / np.linalg.norm(s)) @ lower.T)


def _float_sym(a):
    return 0.5 * (a + a.T)


class GrassmannRef(Reference):
    r"""Gr(n, k), points as orthonormal (n, k) bases, tangent vectors as horizontal lifts at the
    given representative.  With :math:`\hat V = VX^\top - XV^\top` (skew, n × n),
    :math:`\exp_X V = e^{\hat V}X` and :math:`g(t) = e^{t\hat V}X`, :math:`V = \log_X Y` (the
    horizontal geodesic); :math:`\log_X Y = U\arctan(\Sigma)W^\top` for the thin SVD
    :math:`U\Sigma W^\top = (I - XX^\top)Y(X^\top Y)^{-1}`; :math:`d = \|\arctan\Sigma\|`;
    transport :math:`e^{\hat V}w`, a lift at the representative :math:`E = e^{\hat V}X`,
    re-expressed at ``Y`` as :math:`e^{\hat V}w\,E^\top Y`.  Points are compared by their
    projectors :math:`XX^\top`, points projected by the polar factor."""

    regimes: ClassVar[dict[str, str]] = {
        "random": "Gr(n, k): independent random subspaces, |v| ≤ 3",
        "tiny": "Gr(n, k): d(X, Y) ∈ {1e-8, 1e-12, 0}",
        "near-cut": "Gr(n, k): largest principal angle π/2 − δ, δ ∈ {1e-4, 1e-7, 1e-10}",
    }

    def __init__(self, n: int, k: int):
        self.n, self.k = n, k

    def point(self, a):
        return _polar(a)

    def tangent(self, x, a):
        return a - x @ (x.T @ a)

    def key(self, p):
        return p @ p.T

    def velocity(self, p, dp):
        return self.tangent(p, dp)

    def align(self, p_ref, p_float, u):
        return u @ _polar(p_ref.T @ p_float)

    def curve(self, x, xi, h):
        # polar factor of x + h ξ (ξ horizontal) to O(h⁴), far below the working precision
        a = x + h * xi
        return a @ (np.eye(self.k, dtype=object) - (h * h) * (xi.T @ xi) / 2)

    def _hat(self, x, v):
        return v @ x.T - x @ v.T

    def exp(self, x, v):
        return _expm_skew(self._hat(x, v), (1,))[0] @ x

    def _log_svd(self, x, y):
        m = x.T @ y
        tangent = (y - x @ m) @ _arr(mp.inverse(_mat(m)))
        u, s, w = mp.svd_r(_mat(tangent), full_matrices=False)
        return _arr(u), np.array([mp.atan(z) for z in s], dtype=object), _arr(w)

    def log(self, x, y):
        u, theta, w = self._log_svd(x, y)
        return (u * theta[None, :]) @ w

    def dist(self, x, y):
        return mp.sqrt(sum(z**2 for z in self._log_svd(x, y)[1]))

    def transport(self, x, y, w):
        q = _expm_skew(self._hat(x, self.log(x, y)), (1,))[0]
        end = q @ x
        return self.tangent(y, q @ w @ (end.T @ y))

    def geodesic(self, x, y, ts):
        return [q @ x for q in _expm_skew(self._hat(x, self.log(x, y)), ts)]

    def _float_basis(self, rng, rows, cols):
        q, _ = np.linalg.qr(rng.standard_normal((rows, cols)))
        return q

    def float_point_pair(self, regime, rng, i):
        full = self._float_basis(rng, self.n, self.n)
        x, rest = full[:, : self.k], full[:, self.k :]
        if regime == "random":
            return x, self._float_basis(rng, self.n, self.k), rng.uniform(0, 3)
        if regime == "tiny":
            d = _cycle(TINY_DISTANCES, i)
            theta = d * _unit(rng.uniform(0.5, 1.0, self.k))
        else:
            d = np.pi / 2 - _cycle(CUT_MARGINS, i)
            theta = np.sort(rng.uniform(0.2, 1.3, self.k))
            theta[-1] = d
        a = self._float_basis(rng, self.k, self.k)
        b = self._float_basis(rng, self.n - self.k, self.k)
        y = x @ a * np.cos(theta) + rest @ b * np.sin(theta)
        return x, y @ self._float_basis(rng, self.k, self.k), d  # another representative

    def float_tangent(self, x, rng, norm):
        g = rng.standard_normal(x.shape)
        g = g - x @ (x.T @ g)
        return norm * g / np.linalg.norm(g)


class CompositeRef(Reference):
    """Products and powers: every map factor by factor, :math:`d^2 = \\sum d_i^2`.

    ``power=False``: points are flat vectors, the factors' points flattened and concatenated
    (``Product``); ``power=True``: points stack the factors' along the first axis (``Power``).
    ``regimes`` maps a regime to the factors' regimes.
    """

    def __init__(self, factors, shapes, regimes: dict[str, tuple[tuple[str, ...], str]], power):
        self.factors, self.shapes, self.power = list(factors), list(shapes), power
        self.factor_regimes = {name: spec[0] for name, spec in regimes.items()}
        self.regimes = {name: spec[1] for name, spec in regimes.items()}
        self.sizes = [math.prod(s) for s in self.shapes]
        self.interpolation_only = frozenset(
            name
            for name, spec in regimes.items()
            if any(r in f.interpolation_only for f, r in zip(self.factors, spec[0], strict=True))
        )

    def split(self, a):
        if self.power:
            return [a[i] for i in range(len(self.factors))]
        bounds = np.cumsum([0, *self.sizes])
        return [
            a[b0:b1].reshape(s)
            for b0, b1, s in zip(bounds[:-1], bounds[1:], self.shapes, strict=True)
        ]

    def join(self, parts):
        if self.power:
            return np.stack(parts)
        return np.concatenate([np.ravel(p) for p in parts])

    def _map(self, name, *arrays, extra=()):
        split = [self.split(a) for a in arrays]
        return self.join(
            [getattr(f, name)(*(s[i] for s in split), *extra) for i, f in enumerate(self.factors)]
        )

    def point(self, a):
        return self._map("point", a)

    def tangent(self, x, a):
        return self._map("tangent", x, a)

    def dual(self, x, u):
        return self._map("dual", x, u)

    def velocity(self, p, dp):
        return self._map("velocity", p, dp)

    def align(self, p_ref, p_float, u):
        return self._map("align", p_ref, p_float, u)

    def curve(self, x, xi, h):
        return self._map("curve", x, xi, extra=(h,))

    def key(self, p):
        return np.concatenate(
            [np.ravel(f.key(q)) for f, q in zip(self.factors, self.split(p), strict=True)]
        )

    def exp(self, x, v):
        return self._map("exp", x, v)

    def log(self, x, y):
        return self._map("log", x, y)

    def dist(self, x, y):
        parts = zip(self.factors, self.split(x), self.split(y), strict=True)
        return mp.sqrt(sum(f.dist(a, b) ** 2 for f, a, b in parts))

    def transport(self, x, y, w):
        return self._map("transport", x, y, w)

    def geodesic(self, x, y, ts):
        parts = zip(self.factors, self.split(x), self.split(y), strict=True)
        per_factor = [f.geodesic(a, b, ts) for f, a, b in parts]
        return [self.join([g[j] for g in per_factor]) for j in range(len(ts))]

    def cases(self, regime, rng, count):
        per_factor = [
            f.cases(r, rng, count)
            for f, r in zip(self.factors, self.factor_regimes[regime], strict=True)
        ]
        return [
            {key: self.join([c[j][key] for c in per_factor]) for key in ("x", "y", "v", "w")}
            for j in range(count)
        ]

    def float_tangent(self, x, rng, norm):
        scale = norm / np.sqrt(len(self.factors))
        parts = zip(self.factors, self.split(x), strict=True)
        return self.join([f.float_tangent(a, rng, scale) for f, a in parts])


# -- subjects: a manifold of the package and its reference --------------------------------------


@dataclass
class Subject:
    """A manifold (built from the package on demand) and its reference."""

    label: str
    build: object  # () -> the package's manifold (raises if this version lacks it)
    reference: Reference


def _package(name):
    from casteljau import manifolds

    return getattr(manifolds, name)


def _sphere(n):
    return Subject(f"S{n}", lambda: _package("Sphere")(n), SphereRef(n))


def _hyperbolic(n):
    return Subject(f"H{n}", lambda: _package("Hyperbolic")(n), HyperbolicRef(n))


def _rotations(n):
    return Subject(f"SO{n}", lambda: _package("Rotations")(n), RotationsRef(n))


def _spd(n):
    return Subject(f"SPD{n}", lambda: _package("SPD")(n), SPDRef(n))


def _grassmann(n, k):
    return Subject(f"Gr({n},{k})", lambda: _package("Grassmann")(n, k), GrassmannRef(n, k))


def _product():
    regimes: ClassVar[dict[str, str]] = {
        "random": (("random", "origin"), "S² × H²: random pairs on both"),
        "hard": (("antipodal", "far"), "S² × H²: near-antipodal × far from the origin, t ∈ [0, 1]"),
    }
    ref = CompositeRef([SphereRef(2), HyperbolicRef(2)], [(3,), (3,)], regimes, power=False)
    return Subject(
        "S2xH2", lambda: _package("Product")(_package("Sphere")(2), _package("Hyperbolic")(2)), ref
    )


def _special_euclidean():
    regimes: ClassVar[dict[str, str]] = {
        "random": (("random", "random"), "SE(3): random rotations and translations"),
        "near-pi": (("near-pi", "random"), "SE(3): rotation angle π − δ, δ ≥ 1e-10"),
    }
    ref = CompositeRef([RotationsRef(3), EuclideanRef(3)], [(3, 3), (3,)], regimes, power=False)
    return Subject("SE3", lambda: _package("SpecialEuclidean")(3), ref)


def _power():
    regimes: ClassVar[dict[str, str]] = {
        "random": (("random",) * 3, "SPD(2)³: random"),
        "ill": (("ill",) * 3, "SPD(2)³: condition numbers 1e2 … 1e10, t ∈ [0, 1]"),
    }
    ref = CompositeRef([SPDRef(2)] * 3, [(2, 2)] * 3, regimes, power=True)
    return Subject("SPD2^3", lambda: _package("Power")(_package("SPD")(2), 3), ref)


def _euclidean(n):
    return Subject(f"R{n}", lambda: _package("Euclidean")(n), EuclideanRef(n))


def subjects(sweep: bool = False) -> list[Subject]:
    """The manifolds checked: a small set by default, more sizes in the sweep."""
    out = [
        _euclidean(3),
        _sphere(2),
        _hyperbolic(2),
        _rotations(3),
        _rotations(4),
        _rotations(5),
        _spd(3),
        _grassmann(4, 2),
        _product(),
        _special_euclidean(),
        _power(),
    ]
    if sweep:
        out += [_sphere(5), _hyperbolic(4), _rotations(2), _spd(2), _spd(4)]
        out += [_grassmann(3, 1), _grassmann(5, 2)]
    return out


# -- measuring ----------------------------------------------------------------------------------


@dataclass
class Measure:
    """One float64 output against its reference."""

    error: float
    floor: float
    tiny: float
    where: str  # which case, time and part
    repro: str  # a line of Python that computes the float64 result
    raised: str = ""

    @property
    def allowed(self) -> float:
        return C * self.floor + self.tiny

    @property
    def ok(self) -> bool:
        return not self.raised and self.error <= self.allowed

    @property
    def ratio(self) -> float:
        """Error over the floor plus one ulp of the output (``allowed / C``): passes up to ``C``."""
        if self.raised or not np.isfinite(self.error):
            return math.inf
        return self.error / (self.allowed / C) if self.allowed > 0 else math.inf


def seed_of(*names) -> int:
    """A fixed seed per case family (stable across runs and Python versions)."""
    return zlib.crc32("/".join(map(str, names)).encode())


def _float_repr(a) -> str:
    return f"np.array({np.asarray(a, dtype=float).tolist()!r})"


def repro_line(manifold, op: str, **arrays) -> str:
    """A self-contained line of Python computing one float64 result."""
    args = "; ".join(f"{k} = {_float_repr(v)}" for k, v in arrays.items())
    call = {
        "exp": "M.exp(x, v)",
        "log": "M.log(x, y)",
        "dist": "M.dist(x, y)",
        "transport": "M.transport(x, y, w)",
        "geodesic": "M.geodesic(x, y, t)",
        "adjoint": "M.adjoint_geodesic(x, y, t, w)",
    }[op]
    return (
        "import numpy as np; from casteljau.manifolds import *; "
        f"M = {manifold!r}; {args}; print({call})"
    )


def _tile(a):
    return np.broadcast_to(a, (BATCH, *np.shape(a))).copy()


def _float_call(manifold, op, args, batched):
    """The float64 map, unbatched or on ``BATCH`` copies of the inputs (the first returned)."""
    if batched:
        args = [_tile(a) for a in args]
    result = getattr(manifold, {"adjoint": "adjoint_geodesic"}.get(op, op))(*args)
    if batched:
        return tuple(r[0] for r in result) if isinstance(result, tuple) else result[0]
    return result


def _perturb(a, rng):
    """``a (1 + r 2⁻⁵³)`` coordinatewise in mp, ``|r|`` uniform in [1/2, 1], random sign.

    Not exactly ±1: with a few coordinates, sign patterns cancel exactly with fair odds (a
    rotation of the plane keeps its angle under a quarter of them), and the floor would be 0.
    """
    r = rng.uniform(0.5, 1.0, size=np.shape(a)) * rng.choice([-1.0, 1.0], size=np.shape(a))
    return mpa(a) * (1 + mpa(r) * mp.mpf(UNIT_ROUNDOFF))


_INPUTS = {  # the inputs of each map: (name, kind); kind "point" or the name of the base point
    "exp": (("x", "point"), ("v", "x")),
    "log": (("x", "point"), ("y", "point")),
    "dist": (("x", "point"), ("y", "point")),
    "transport": (("x", "point"), ("y", "point"), ("w", "x")),
    "geodesic": (("x", "point"), ("y", "point")),
}


def _lift(ref, op, values):
    """Project mp inputs onto the manifold (points) and the tangent spaces (vectors)."""
    out = {}
    for name, kind in _INPUTS[op]:
        a = values[name]
        out[name] = ref.point(a) if kind == "point" else ref.tangent(out[kind], a)
    return out


def _reference_outputs(ref, op, v, ts):
    """The comparable outputs of a map: a list of mp arrays (points through ``key``)."""
    if op == "exp":
        return [ref.key(ref.exp(v["x"], v["v"]))]
    if op == "log":
        return [ref.log(v["x"], v["y"])]
    if op == "dist":
        return [np.array(ref.dist(v["x"], v["y"]), dtype=object)]
    if op == "transport":
        return [ref.transport(v["x"], v["y"], v["w"])]
    return [ref.key(g) for g in ref.geodesic(v["x"], v["y"], ts)]


def _float_outputs(manifold, ref, op, case, ts, batched):
    names = [name for name, _ in _INPUTS[op]]
    args = [case[n] for n in names]
    if op == "geodesic":
        return [ref.key(mpa(_float_call(manifold, op, [*args, t], batched))) for t in ts]
    out = mpa(_float_call(manifold, op, args, batched))
    return [ref.key(out) if op == "exp" else out]


def measure_map(manifold, ref, op, case, rng, *, where="", ts=TIMES, draws=DRAWS):
    """Error, floor and tiny of one case of ``exp``, ``log``, ``dist``, ``transport`` or
    ``geodesic`` (one :class:`Measure` per output, per ``t`` for the geodesic)."""
    names = [name for name, _ in _INPUTS[op]]
    times = ts if op == "geodesic" else (None,)
    lines = [
        repro_line(
            manifold, op, **{n: case[n] for n in names}, **({"t": t} if t is not None else {})
        )
        for t in times
    ]
    labels = [f"{where} t={t}" if t is not None else where for t in times]
    try:
        floats = [_float_outputs(manifold, ref, op, case, ts, batched=b) for b in (False, True)]
    except Exception as err:  # a raise is a failure of the map, recorded as such
        return [
            Measure(math.inf, 0.0, 0.0, lab, line, f"{type(err).__name__}: {err}")
            for lab, line in zip(labels, lines, strict=True)
        ]
    with mp.workdps(DIGITS):
        exact = _reference_outputs(ref, op, _lift(ref, op, {n: mpa(case[n]) for n in names}), ts)
        floors = [mp.zero] * len(exact)
        for _ in range(draws):
            moved = _lift(ref, op, {n: _perturb(case[n], rng) for n in names})
            outs = _reference_outputs(ref, op, moved, ts)
            floors = [max(f, max_abs(o - e)) for f, o, e in zip(floors, outs, exact, strict=True)]
        out = []
        for j, e in enumerate(exact):
            errors = [max_abs(f[j] - e) for f in floats]
            finite = all(np.all(np.isfinite(np.asarray(f[j], dtype=float))) for f in floats)
            error = float(max(errors)) if finite else math.inf
            tiny = C * ULP * float(max_abs(e))
            out.append(Measure(error, float(floors[j]), tiny, labels[j], lines[j]))
    return out


def adjoint_inputs(manifold, ref, case, rng, ts=TIMES):
    """Float64 inputs of the adjoint check: ``w`` tangent at each float ``g(t)`` (the
    representative the package returns), test directions ``xi`` at ``x`` and ``eta`` at ``y``."""
    x, y = case["x"], case["y"]
    points = [np.asarray(manifold.geodesic(x, y, t), dtype=float) for t in ts]
    ws = [ref.float_tangent(p, rng, 1.0) for p in points]
    return points, ws, ref.float_tangent(x, rng, 1.0), ref.float_tangent(y, rng, 1.0)


def _adjoint_pairings(ref, x, y, ws, xi, eta, points, ts):
    r""":math:`\langle w, D_xg(t)[\xi]\rangle` and :math:`\langle w, D_yg(t)[\eta]\rangle` per
    ``t``, the differentials by central differences (at the current, high precision)."""
    h = mp.mpf(FD_STEP)
    base = ref.geodesic(x, y, ts)
    ends = {
        "x": (ref.geodesic(ref.curve(x, xi, h), y, ts), ref.geodesic(ref.curve(x, xi, -h), y, ts)),
        "y": (
            ref.geodesic(x, ref.curve(y, eta, h), ts),
            ref.geodesic(x, ref.curve(y, eta, -h), ts),
        ),
    }
    out = {}
    for part, (plus, minus) in ends.items():
        values = []
        for j in range(len(ts)):
            dg = ref.velocity(base[j], (plus[j] - minus[j]) / (2 * h))
            dg = ref.align(base[j], mpa(points[j]), dg)
            values.append(ref.inner(base[j], ws[j], dg))
        out[part] = values
    return out


def measure_adjoint(manifold, ref, case, rng, *, where="", ts=TIMES, draws=DRAWS):
    r"""The adjoint differentials of one case, as pairings with random tangent vectors: per ``t``
    and part, :math:`\langle (D_x g)^*[w], \xi\rangle_x` against
    :math:`\langle w, D_x g[\xi]\rangle_{g(t)}` (resp. ``y``, :math:`\eta`)."""
    x, y = case["x"], case["y"]
    try:
        points, ws, xi, eta = adjoint_inputs(manifold, ref, case, rng, ts)
        floats = [
            [
                _float_call(manifold, "adjoint", [x, y, np.float64(t), w], b)
                for t, w in zip(ts, ws, strict=True)
            ]
            for b in (False, True)
        ]
    except Exception as err:
        line = repro_line(manifold, "geodesic", x=x, y=y, t=ts[0])
        return [
            Measure(math.inf, 0.0, 0.0, f"{where} (inputs)", line, f"{type(err).__name__}: {err}")
        ]
    with mp.workdps(FD_DIGITS):
        px, py = ref.point(mpa(x)), ref.point(mpa(y))
        mxi, meta = ref.tangent(px, mpa(xi)), ref.tangent(py, mpa(eta))
        exact = _adjoint_pairings(ref, px, py, [mpa(w) for w in ws], mxi, meta, points, ts)
        points_mp = [ref.point(mpa(p)) for p in points]
        floors = {part: [mp.zero] * len(ts) for part in exact}
        for _ in range(draws):
            qx, qy = ref.point(_perturb(x, rng)), ref.point(_perturb(y, rng))
            # w needs no projection: pairing with the tangent D g[ξ] ignores its normal part
            moved = _adjoint_pairings(
                ref,
                qx,
                qy,
                [_perturb(w, rng) for w in ws],
                ref.tangent(qx, mxi),
                ref.tangent(qy, meta),
                points,
                ts,
            )
            for part, values in moved.items():
                floors[part] = [
                    max(f, abs(v - e))
                    for f, v, e in zip(floors[part], values, exact[part], strict=True)
                ]
        out = []
        for j, (t, w) in enumerate(zip(ts, ws, strict=True)):
            line = repro_line(manifold, "adjoint", x=x, y=y, t=t, w=w)
            for k, (part, base, direction) in enumerate((("x", px, mxi), ("y", py, meta))):
                errors, tiny, finite = [], mp.zero, True
                for f in floats:
                    a = np.asarray(f[j][k], dtype=float)
                    finite = finite and bool(np.all(np.isfinite(a)))
                    if finite:
                        am = mpa(a)
                        errors.append(abs(ref.inner(base, am, direction) - exact[part][j]))
                        tiny = max(tiny, np.sum(ufunc(abs, am * ref.dual(base, direction))))
                # the pairing is linear in w: its rounding at the scale |w| |ξ| (both unit)
                tiny = max(
                    tiny,
                    mp.sqrt(abs(ref.inner(points_mp[j], mpa(w), mpa(w))))
                    * mp.sqrt(abs(ref.inner(base, direction, direction))),
                )
                error = float(max(errors)) if finite else math.inf
                out.append(
                    Measure(
                        error,
                        float(floors[part][j]),
                        C * ULP * float(tiny),
                        f"{where} t={t} part={part}",
                        line,
                    )
                )
    return out


def measure(subject: Subject, op: str, regime: str, count: int, seed: int = 0) -> list[Measure]:
    """Every :class:`Measure` of ``count`` cases of one manifold, map and regime (fixed seeds)."""
    manifold = subject.build()
    ref = subject.reference
    cases = ref.cases(regime, np.random.default_rng(seed_of(seed, subject.label, regime)), count)
    rng = np.random.default_rng(seed_of(seed, subject.label, regime, op))
    out = []
    ts = ref.times(regime)
    for i, case in enumerate(cases):
        where = f"{subject.label} {regime} case {i}"
        if op == "adjoint":
            out += measure_adjoint(manifold, ref, case, rng, where=where, ts=ts)
        else:
            out += measure_map(manifold, ref, op, case, rng, where=where, ts=ts)
    return out


def describe_failures(measures: list[Measure]) -> str:
    """The failing measures, one line each, with a reproduction."""
    lines = []
    for m in measures:
        if not m.ok:
            what = m.raised or f"error {m.error:.3g} > {C:g}·floor {m.floor:.3g} + {m.tiny:.3g}"
            lines.append(f"{m.where}: {what}\n    {m.repro}")
    return "\n".join(lines)
