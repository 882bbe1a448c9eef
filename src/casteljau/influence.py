r"""The influence (hat) matrix of the flat model: leverages and trace, exactly, in linear time.

On ℝⁿ the model is linear.  With the preconditioner's coordinates ``y`` (the free points
for degree ≥ 3), :math:`F = y^\top H_A y/2 + \frac\lambda2\|W^{1/2}(E y - d)\|^2`, ``E`` the
curve at the data times, and the fitted values are :math:`\hat d = S(\lambda)d` with

.. math:: S(\lambda) = \lambda\,E\,H(\lambda)^{-1}E^\top W, \qquad
          H(\lambda) = H_A + \lambda E^\top W E .

Its diagonal, the *leverages* :math:`S_{ii} = \lambda w_i\,e_i^\top H^{-1} e_i`, needs only
the entries of :math:`H^{-1}` inside the band of ``H``, since every row :math:`e_i` touches
the ``K + 1`` control points of one segment.  Those entries come from the banded Cholesky
factor :math:`H = U^\top U` by the recurrence of Hutchinson & de Hoog (1985), the
*selected inversion* (:func:`banded_inverse`): with :math:`Z = H^{-1}`, from the last row up,

.. math:: Z_{jk} = -\frac1{U_{jj}}\sum_{l=j+1}^{j+b} U_{jl} Z_{lk}\ (k > j), \qquad
          Z_{jj} = \frac1{U_{jj}^2} - \frac1{U_{jj}}\sum_{l=j+1}^{j+b} U_{jl} Z_{lj},

``b`` the bandwidth: :math:`O(n b^2)` for ``n`` coordinates, no ridge, no dense solve.  The
trace :math:`\operatorname{tr}S` is the effective number of parameters of GCV.  On a manifold
these are the leverages of the flat model: the problem linearised, with the curvature terms
of the Hessian dropped; they depend on the times, knots, degree, discretisation, weights
and λ only, not on the data.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .bernstein import bernstein
from .manifolds._compiled import kernel, writable
from .manifolds.base import Array
from .preconditioner import FlatModel, FlatPreconditioner, banded_cholesky


def _selected_inverse(factor: Array, out: Array) -> None:  # pragma: no cover - compiled
    """The recurrence of :func:`banded_inverse`, scalar by scalar (compiled unless the
    kernels are off)."""
    b, n = factor.shape[0] - 1, factor.shape[1]
    for j in range(n - 1, -1, -1):
        d = factor[b, j]
        last = j + b if j + b < n - 1 else n - 1  # (builtin min costs a compile)
        for k in range(last, j, -1):
            total = 0.0
            for m in range(j + 1, last + 1):  # Z[m, k], stored by its upper triangle
                z = out[b + m - k, k] if m <= k else out[b + k - m, m]
                total += factor[b + j - m, m] * z
            out[b + j - k, k] = -total / d
        total = 0.0
        for m in range(j + 1, last + 1):
            total += factor[b + j - m, m] * out[b + j - m, m]
        out[b, j] = (1.0 / d - total) / d


_selected_inverse = kernel(_selected_inverse)


def banded_inverse(factor: Array) -> Array:
    r"""The entries of :math:`H^{-1}` inside the band of :math:`H = U^\top U`.

    ``factor`` is the upper Cholesky factor in band storage, ``factor[b + i - j, j] = U[i, j]``
    (``scipy.linalg.cholesky_banded``); returns ``Z`` in the same storage,
    ``Z[b + i - j, j] = (H^{-1})[i, j]`` for ``0 ≤ j - i ≤ b`` (module docstring), in
    :math:`O(n b^2)`.
    """
    factor = writable(factor)
    out = np.zeros(factor.shape)
    _selected_inverse(factor, out)
    return out


def _data_windows(model: FlatModel) -> tuple[Array, Array]:
    """Rows of ``E`` (the flat curve at the data times) as dense windows ``(start, rows)``."""
    K = model.layout.degree
    values = model.data_segment[:, None] * K + np.arange(K + 1)  # (m, K + 1) control values
    entries = bernstein(K, model.data_u)[:, :, None] * model.weight[values]  # (m, K + 1, 2)
    m = len(values)
    rows = np.broadcast_to(np.arange(m)[:, None, None], entries.shape)
    from scipy import sparse

    E = sparse.csr_matrix(
        (entries.ravel(), (rows.ravel(), model.index[values].ravel())), shape=(m, model.n_y)
    )
    E.sum_duplicates()
    E.eliminate_zeros()
    counts = np.diff(E.indptr)
    start = np.zeros(m, dtype=int)
    has = counts > 0
    start[has] = E.indices[E.indptr[:-1][has]]
    width = int(np.max(E.indices - np.repeat(start, counts), initial=0)) + 1
    dense = np.zeros((m, width))
    dense[np.repeat(np.arange(m), counts), E.indices - np.repeat(start, counts)] = E.data
    return start, dense


class Influence:
    """Leverages and trace of the influence matrix of a problem's flat model, for any λ.

    Parameters
    ----------
    model : FlatModel
        ``problem.flat_model`` of a fitting problem with a finite λ (data term).

    Where the flat model is the natural cubic smoothing spline itself -- degree 3, the
    exact per-segment discretisation, one knot at every (positively weighted) data time,
    the default -- the leverages come from its value/second-derivative form
    (:func:`natural_spline_leverages`), whose matrices scale like the segment lengths
    instead of their inverse cubes, so that they keep their digits at any spacing of the
    times.  Otherwise from the control points' banded Hessian
    (:meth:`quadratic_forms`), which loses digits where segments differ in length by
    10⁴ and more.
    """

    def __init__(self, model: FlatModel):
        if not len(model.data_u):
            raise ValueError("the influence matrix needs a finite lam (no data term otherwise)")
        self.model = model
        self.weights = model.weights
        self.natural = _is_natural_spline(model)

    @cached_property
    def _natural(self) -> NaturalSplineLeverages:
        return NaturalSplineLeverages(self.model.layout.knots, self.weights)

    @cached_property
    def _windows(self) -> tuple[Array, Array]:
        """The rows of ``E`` as dense windows (for the banded path only)."""
        return _data_windows(self.model)

    def factor(self, lam: float) -> Array:
        r"""The upper banded Cholesky factor of :math:`H(\lambda)`, λ > 0: the
        preconditioner's (:class:`~casteljau.preconditioner.FlatPreconditioner`), without a
        ridge unless rounding fails the factorisation."""
        return FlatPreconditioner(self.model, lam).factor

    def quadratic_forms(self, factor: Array) -> Array:
        r""":math:`e_i^\top H^{-1} e_i` for every datum, from the factor of ``H``."""
        Z = banded_inverse(factor)
        b, n = Z.shape[0] - 1, Z.shape[1]
        start, rows = self._windows
        width = rows.shape[1]
        if width - 1 > b:
            raise ValueError("internal error: a data row is wider than the Hessian's band")
        total = np.zeros(len(start))
        for a in range(width):
            for c in range(a, width):
                i, j = start + a, start + c  # i ≤ j
                inside = j < n
                value = np.zeros(len(start))
                value[inside] = Z[b + i[inside] - j[inside], j[inside]]
                total += (1.0 if a == c else 2.0) * rows[:, a] * rows[:, c] * value
        return total

    def leverages(self, lam: float, factor: Array | None = None) -> Array:
        r"""The diagonal of :math:`S(\lambda)`: :math:`\lambda w_i e_i^\top H(\lambda)^{-1} e_i`.

        ``factor``, the Cholesky factor of :math:`H(\lambda)` where the caller has it, is
        used by the banded path only.
        """
        if self.natural:
            return self._natural(lam)
        factor = self.factor(lam) if factor is None else factor
        return float(lam) * self.weights * self.quadratic_forms(factor)

    def trace(self, lam: float, factor: Array | None = None) -> float:
        r""":math:`\operatorname{tr}S(\lambda)`, the effective number of parameters."""
        return float(np.sum(self.leverages(lam, factor)))


def _is_natural_spline(model: FlatModel) -> bool:
    """Whether the flat model is the natural cubic smoothing spline of its data times."""
    layout, n = model.layout, model.layout.n_segments
    if layout.degree != 3 or model.rule_panels is None or len(model.data_u) != n + 1:
        return False
    at_knots = np.array_equal(model.data_segment, np.minimum(np.arange(n + 1), n - 1))
    u = model.data_u
    return bool(at_knots and np.all(u[:-1] == 0.0) and u[-1] == 1.0 and np.all(model.weights > 0))


def natural_spline_leverages(knots: Array, weights: Array, lam: float) -> Array:
    r"""The leverages of the natural cubic smoothing spline with a knot at every datum.

    Our objective :math:`\tfrac14\int f''^2 + \frac\lambda2\sum_i w_i(f(t_i) - y_i)^2` is
    :math:`\sum_i w_i (y_i - f_i)^2 + \alpha\int f''^2` with :math:`\alpha = 1/(2\lambda)`.
    In Reinsch's form (Green & Silverman 1994, §2.3), with the values ``g`` and second
    derivatives ``γ`` at the inner knots, :math:`Q^\top g = R\gamma`, ``Q`` the second
    divided differences and ``R`` tridiagonal with entries ``h/3``, ``h/6``,

    .. math:: S = I - \alpha W^{-1} Q (R + \alpha Q^\top W^{-1} Q)^{-1} Q^\top,

    whose diagonal needs the entries of the inverse of the pentadiagonal
    :math:`R + \alpha Q^\top W^{-1}Q` inside its band (:func:`banded_inverse`, Hutchinson
    & de Hoog 1985): :math:`O(n)`.  (:class:`NaturalSplineLeverages` keeps what does not
    depend on λ, for many λ.)
    """
    return NaturalSplineLeverages(knots, weights)(lam)


class NaturalSplineLeverages:
    r""":func:`natural_spline_leverages` of one set of knots and weights, at any λ: the parts
    that do not depend on λ (``R``, :math:`Q^\top W^{-1} Q`, the rows of ``Q``) computed once,
    as a λ search evaluates many."""

    def __init__(self, knots: Array, weights: Array):
        h = np.diff(np.asarray(knots, dtype=float))
        self.inv_w = inv_w = 1.0 / np.asarray(weights, dtype=float)
        self.n = n = len(h) + 1
        if n < 3:
            return
        a, c = 1.0 / h[:-1], 1.0 / h[1:]  # column j (inner knot j + 1): rows j, j + 1, j + 2
        b = -a - c
        # the upper bands of R and of Qᵀ W⁻¹ Q (A = R + α Qᵀ W⁻¹ Q)
        self.r_band = np.zeros((3, n - 2))
        self.r_band[2] = (h[:-1] + h[1:]) / 3.0
        self.r_band[1, 1:] = h[1:-1] / 6.0
        self.q_band = np.zeros((3, n - 2))
        self.q_band[2] = a * a * inv_w[:-2] + b * b * inv_w[1:-1] + c * c * inv_w[2:]
        self.q_band[1, 1:] = b[:-1] * a[1:] * inv_w[1:-2] + c[:-1] * b[1:] * inv_w[2:-1]
        self.q_band[0, 2:] = c[:-2] * a[2:] * inv_w[2:-2]

        # row r of Q has, in the columns r - 2, r - 1, r, the entries c[r-2], b[r-1], a[r]
        # (zero outside 0 … n - 3); its quadratic form with A⁻¹ needs the band of A⁻¹ there
        def padded(values, offset):  # values[j] for column j, at index j + offset
            out = np.zeros(n + 2)
            out[offset : offset + len(values)] = values
            return out

        c_r, b_r, a_r = padded(c, 2)[:n], padded(b, 1)[:n], padded(a, 0)[:n]
        #: coefficients of (A⁻¹)[j, j] at j = r - 2, r - 1, r; of [j, j+1] at r - 2, r - 1;
        #: of [j, j + 2] at r - 2
        self.diagonal = (c_r * c_r, b_r * b_r, a_r * a_r)
        self.off = (c_r * b_r, b_r * a_r, c_r * a_r)

    def __call__(self, lam: float) -> Array:
        n = self.n
        if n < 3:
            return np.ones(n)
        alpha = 1.0 / (2.0 * float(lam))
        band = self.r_band + alpha * self.q_band
        # factored with unit diagonal (D A D, D = diag(A)^-1/2): the entries α/h² of very
        # short segments would otherwise dwarf the others' digits
        scale = 1.0 / np.sqrt(band[2])
        band[2] = 1.0
        band[1, 1:] *= scale[:-1] * scale[1:]
        band[0, 2:] *= scale[:-2] * scale[2:]
        Z = banded_inverse(banded_cholesky(band))
        d = np.zeros(n + 2)  # (A⁻¹)[j, j] at index j + 2, zero outside
        e = np.zeros(n + 2)  # (A⁻¹)[j, j + 1]
        f = np.zeros(n + 2)  # (A⁻¹)[j, j + 2]
        d[2:n] = Z[2] * scale * scale
        e[2 : n - 1] = Z[1, 1:] * scale[:-1] * scale[1:]
        f[2 : n - 2] = Z[0, 2:] * scale[:-2] * scale[2:]
        cc, bb, aa = self.diagonal
        cb, ba, ca = self.off
        quadratic = (  # in this order: clustered times leave few digits to lose
            cc * d[:n]
            + bb * d[1 : n + 1]
            + aa * d[2:]
            + 2.0 * (cb * e[:n] + ba * e[1 : n + 1] + ca * f[:n])
        )
        return 1.0 - alpha * self.inv_w * quadratic


def influence_trace(problem, lam: float | None = None) -> float:
    r"""``tr S(λ)`` of the flat (linearised) model of ``problem`` (module docstring).

    ``lam`` defaults to ``problem.lam``.  On ℝⁿ with knots at the data it is the trace of
    the influence matrix of the natural cubic smoothing spline (the effective degrees of
    freedom, per coordinate), exactly:

    .. math::

        S(\lambda) = \lambda\,E\,H(\lambda)^{-1}E^\top W, \qquad
        H(\lambda) = H_A + \lambda E^\top W E,

    with :math:`H_A` the Hessian of the acceleration, :math:`E` the curve at the data
    times and :math:`W` the diagonal of the weights.  It rises from 2 (a straight
    line, as λ → 0) to the number of distinct data times (interpolation, λ → ∞); GCV
    uses it (:class:`LamSearch`).  On a manifold it is the trace of the problem
    linearised with the curvature terms dropped, and depends on the times, knots,
    degree, discretisation, weights and λ, not on the data.

    Parameters
    ----------
    problem : FittingProblem
        The problem (a finite λ unless ``lam`` is given).
    lam : float, optional
        λ; default ``problem.lam``.

    Returns
    -------
    float
        :math:`\operatorname{tr}S(\lambda)`.

    See Also
    --------
    LamSearch : The automatic choice of λ that uses it.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> t = np.linspace(0, 1, 12)
    >>> problem = casteljau.FittingProblem(casteljau.Euclidean(1), np.sin(6 * t)[:, None], t)
    >>> round(casteljau.influence_trace(problem, lam=1e-8), 3)  # a straight line
    2.0
    >>> round(casteljau.influence_trace(problem, lam=1e8), 3)  # through all 12 points
    12.0
    >>> 2 < casteljau.influence_trace(problem, lam=100.0) < 12
    True
    """
    return Influence(problem.flat_model).trace(problem.lam if lam is None else float(lam))
