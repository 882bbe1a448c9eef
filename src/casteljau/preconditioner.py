r"""The flat-Hessian preconditioner of the fitting problem, built and applied in linear time.

On ℝⁿ the objective is quadratic in the free control points ``z`` of the C¹ layout,

.. math::

    F = \|\Omega^{1/2} D E_s L z\|^2 + \tfrac\lambda2\|W^{1/2}(E_d L z - d)\|^2,

with ``L`` the (linear, in the flat case) C¹ layout, ``E`` the Bernstein evaluation at the
acceleration's and the data's times, ``D`` the second differences of the stencils and
``Ω`` their weights (:mod:`casteljau.discretisation`; ``1/Δs³`` on the paper's grid), so
its Hessian is

.. math:: H = 2 (D E_s L)^\top \Omega\, D E_s L + \lambda (E_d L)^\top W E_d L,

the same for every ambient coordinate.  On a manifold it is the Hessian of the model in
normal coordinates at vanishing curvature, and :math:`H^{-1}` is a good, cheap
preconditioner (exact on ℝⁿ: one preconditioned step solves the problem).

Every factor is sparse: a sample or datum touches the ``K + 1`` control points of its
segment, a stencil three points of one segment (of a few neighbouring ones on the paper's
grid).  So ``H`` is *banded* whenever
``L`` is local: it is summed block by block (one small Gram matrix per segment, carried
through ``L``), stored as a band and factored once (LAPACK's ``pbtrf``, :func:`banded_cholesky`),
in :math:`O(n + N)` time and memory for ``n`` segments and ``N`` samples, without ever
evaluating the layout on unit vectors.

``L`` is local for degree ``K ≥ 3``: the C¹ map
:math:`b_i^+ = g(1 + h_i/h_{i-1}; b_i^-, p_i)` is, in the flat case,
:math:`b_i^+ = p_i + (h_i/h_{i-1})(p_i - b_i^-)`, and both :math:`b_i^-` and :math:`p_i` are
free.  For ``K = 2`` fitting it is not: :math:`b_i^-` is the previous junction's
:math:`b^+`, so the map is a chain and ``H`` is dense in the free points.  There the
coordinates are changed to the quadratic B-spline control points
:math:`y = (p_0, b^0_1, \dots, b^{n-1}_1, p_n)`: each inner junction is the weighted
average of its neighbours, :math:`p_i = (b^i_1 + r\, b^{i-1}_1)/(1 + r)`, ``r = h_i/h_{i-1}``,
a local map ``z = M y`` (``M`` banded and invertible), in which the Hessian
:math:`H_y = M^\top H M` is banded again, and
:math:`(H + \rho I)^{-1} = M (H_y + \rho M^\top M)^{-1} M^\top`.  (``K = 2`` interpolation
has one free point.)  ``H`` is factored as it is wherever it is positive definite
(:class:`FlatModel`, :meth:`FlatModel.definite`); a small ridge :math:`\rho` (relative
``1e-10`` of the mean diagonal) keeps it invertible where ``A`` alone is blind to affine
motions (λ = 0).

Across tangent spaces the preconditioner is
:math:`(Pg)_j = \sum_k (H^{-1})_{jk} T_{k\to j}\, g_k`, with ``T`` the manifold's
:meth:`~casteljau.manifolds.Manifold.vector_transport`.

* With the default transport, the projection :math:`T_{k\to j} = \Pi_j` onto
  :math:`T_{x_j}\mathcal M`, the transports factor out:
  :math:`(Pg)_j = \Pi_j \sum_k (H^{-1})_{jk} g_k` -- one banded solve in ambient
  coordinates, then one projection per point.  This is the same operator as the sum
  over all pairs, in :math:`O(n)` instead of :math:`O(n^2)` transports.
* Any other transport (alignment of representatives on the Grassmannian, parallel
  transport on SO(n), SPD and hyperbolic space) is used between *neighbouring* points only:
  the two triangular solves with the Cholesky factor, :math:`H + \rho I = U^\top U`,
  run along the curve, and every vector combined at a point has been carried there
  through the chain of its neighbours, :math:`T_{k\to j} \approx T_{j-1\to j}\circ\dots
  \circ T_{k\to k+1}`, then projected once.  The chain uses the transport's *ambient*
  map ``A`` (``vector_transport(..., ambient=True)``, the transport being
  ``to_tangent(y, A v)``): ``A`` is invertible with :math:`A_{y\to x} = A_{x\to y}^{-1}`,
  so going forward along the chain and back again is the identity, as for one frame
  moved along the curve, and the two sweeps compute :math:`\Phi^{-1} H^{-1}\Phi` for
  that moving frame :math:`\Phi` exactly.  (Projecting at every step instead loses a
  little at each one, differently forward and backward; the uneven knots that make
  ``H`` ill-conditioned amplify that into a useless step.)  ``2 n`` transports of at
  most ``bandwidth`` vectors each; for small points (SPD(3), Hⁿ) the ``2 (n - 1)``
  neighbour maps are tabulated as matrices in two batched calls instead, and the sweeps
  run in one compiled pass (``_chain_sweeps``).  For ``K = 2``
  the B-spline coordinate ``k`` is carried in the frame of free point ``k``.
  Against the sum over all pairs with direct transports, this needs as many L-BFGS
  iterations on the Grassmannian and fewer on SPD and Hⁿ (parallel transports along a
  chain compose without the holonomy of direct ones).  On SO(n) the projection would be
  the identity on body-frame skew matrices, which turns a vector by half the angle between
  the points: a first-order error, against the sphere's second-order one (the projection
  shortens the component along the path by cos d), so the sphere keeps the projection.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.linalg import LinAlgError  # scipy.linalg's is this one

from .bernstein import bernstein
from .curve import C1Layout
from .manifolds._compiled import ENABLED, kernel, ready, writable
from .manifolds.base import Array, Manifold
from .manifolds.power import Power
from .manifolds.product import Product

if TYPE_CHECKING:
    from scipy import sparse
    from scipy.sparse.linalg import LinearOperator

# scipy is imported where it is first used, not with casteljau: it is half the time of
# ``import casteljau``, and a process that only reads, resamples or writes curves (the
# main process of ``casteljau fit``) needs none of it.

#: The ridge added to ``H``, relative to its mean diagonal.
RIDGE = 1e-10


def banded_cholesky(band: Array) -> Array:
    """The upper Cholesky factor of a symmetric positive definite matrix in upper band
    storage: LAPACK's ``pbtrf``, as ``scipy.linalg.cholesky_banded`` calls it, without that
    function's per-call wrapping (a λ search factors hundreds of small bands).
    ``LinAlgError`` where the matrix is not positive definite."""
    from scipy.linalg.lapack import dpbtrf

    factor, info = dpbtrf(band, lower=0)
    if info != 0:
        raise LinAlgError(f"banded matrix not positive definite (LAPACK pbtrf info {info})")
    return factor


def banded_solve(factor: Array, b: Array) -> Array:
    r""":math:`(U^\top U)^{-1} b` for the factor ``U`` of :func:`banded_cholesky` (``pbtrs``)."""
    from scipy.linalg.lapack import dpbtrs

    x, info = dpbtrs(factor, b, lower=0)
    if info != 0:
        raise LinAlgError(f"banded solve failed (LAPACK pbtrs info {info})")
    return x


def flat_layout(layout: C1Layout) -> tuple[Array, Array, sparse.csr_matrix | None]:
    r"""The flat C¹ layout: ``(index, weight, M)``.

    The distinct control values of the curve are ``v``, ``v[iK + j]`` the control point
    ``j`` of segment ``i`` (junctions shared), ``nK + 1`` of them.  Each is a combination
    of at most two coordinates ``y`` of the preconditioner,
    ``v[a] = Σ_c weight[a, c] · y[index[a, c]]`` (``v = L y``; fixed junctions of
    interpolation do not vary: weight 0), and the free points are ``z = M y``.  For
    ``K ≥ 3`` (and ``K = 2`` interpolation) ``y = z`` and ``M`` is ``None`` (the identity);
    for ``K = 2`` fitting ``y`` are the B-spline points (module docstring).
    """
    n, K, n_free = layout.n_segments, layout.degree, layout.n_free
    h = np.diff(layout.knots)
    index = np.zeros((n * K + 1, 2), dtype=int)
    weight = np.zeros((n * K + 1, 2))
    if K == 2 and not layout.interpolation:
        # y = (p_0, q_0, ..., q_{n-1}, p_n) with q_i = b^i_1 = v[2i + 1]
        i = np.arange(n)
        index[2 * i + 1, 0], weight[2 * i + 1, 0] = 1 + i, 1.0
        index[0, 0], weight[0, 0] = 0, 1.0
        index[2 * n, 0], weight[2 * n, 0] = n + 1, 1.0
        i = np.arange(1, n)
        r = h[1:] / h[:-1]  # p_i = (r q_{i-1} + q_i) / (1 + r)
        index[2 * i] = np.stack([i, 1 + i], axis=-1)
        weight[2 * i] = np.stack([r / (1 + r), 1 / (1 + r)], axis=-1)
        # free point k is the control value v[iK + j] of its (segment, slot)
        seg, j = np.nonzero(layout.stored)
        z_to_v = np.empty(n_free, dtype=int)
        z_to_v[layout.source[seg, j]] = seg * K + j
        from scipy import sparse

        rows = np.repeat(np.arange(n_free), 2)
        M = sparse.csr_matrix(
            (weight[z_to_v].ravel(), (rows, index[z_to_v].ravel())), shape=(n_free, n + 2)
        )
        M.eliminate_zeros()
        return index, weight, M
    if K == 2:  # interpolation: one free point q_0, q_i = (-1)^i (h_i / h_0) q_0
        i = np.arange(n)
        weight[2 * i + 1, 0] = (-1.0) ** i * h / h[0]
        return index, weight, None
    seg, j = np.nonzero(layout.stored)
    src = layout.source[seg, j]
    free = src < n_free
    index[(seg * K + j)[free], 0] = src[free]
    weight[(seg * K + j)[free], 0] = 1.0
    if n > 1:  # b_i^+ = (1 - τ) b_i^- + τ p_i, τ = 1 + h_i/h_{i-1}
        i = np.arange(1, n)
        tau = layout.extrapolation
        for c, src, w in (
            (0, layout.source[i - 1, K - 1], 1.0 - tau),
            (1, layout.source[i, 0], tau),
        ):
            free = src < n_free
            index[(i * K + 1)[free], c] = src[free]
            weight[(i * K + 1)[free], c] = w[free]
    return index, weight, None


def _gram_blocks(start: Array, rows: Array) -> tuple[Array, Array]:
    r""":math:`\sum_r g_r g_r^\top` of rows given as dense windows ``rows[r]`` at columns
    ``start[r] + (0, 1, …)``, ``start`` nondecreasing: the summed ``W × W`` block of every
    distinct start, ``(starts, blocks)``."""
    first = np.flatnonzero(np.concatenate([[True], start[1:] != start[:-1]]))
    if len(first) <= 32:  # few long groups: one product each
        ends = [*first[1:], len(start)]
        blocks = np.stack([rows[a:b].T @ rows[a:b] for a, b in zip(first, ends, strict=True)])
        return start[first], blocks
    return start[first], np.add.reduceat(rows[:, :, None] * rows[:, None, :], first, axis=0)


def _second_difference_rows(segment: Array, u: Array, rule, degree: int) -> tuple[Array, Array]:
    r"""The rows of :math:`\sqrt{2\omega}\,D E_s` on ``v`` as dense windows ``(start, rows)``.

    ``segment``, ``u`` are the sites of the rule's evaluations; a stencil's three points
    usually lie in one segment (always, for the per-segment rule), on the paper's grid
    they may reach into the next ones.
    """
    K = degree
    basis = bernstein(K, u)
    ends = (rule.left, rule.centre, rule.right)
    first = segment[rule.left]
    start = first * K
    span = segment[rule.right] - first  # segments crossed by a stencil
    rows = np.zeros((rule.count, int(np.max(span, initial=0)) * K + K + 1))
    scale = np.sqrt(2.0 * rule.weight)[:, None]
    for where, coefficient in zip(ends, (0.5, -1.0, 0.5), strict=True):
        terms = coefficient * scale * basis[where]
        shift = segment[where] - first
        rows[:, : K + 1] += terms  # the stencil's point in its first segment: most rows
        moved = np.flatnonzero(shift)  # the few in a later one
        if moved.size:
            rows[moved, : K + 1] -= terms[moved]
            rows[moved[:, None], shift[moved, None] * K + np.arange(K + 1)] += terms[moved]
    return start, rows


def _blocks_to_band(index: Array, weight: Array, starts: Array, blocks: Array, n_y: int) -> Array:
    """Blocks on the control values ``v`` carried to ``y`` and summed, in upper band storage."""
    if ENABLED and ready():  # compiled passes (for a small problem, the dozens of NumPy
        # calls below cost more than all its arithmetic); the NumPy path is the reference
        index, weight = writable(index, np.int64), writable(weight)
        starts, blocks = writable(starts, np.int64), writable(blocks)
        band = np.zeros((_band_width(index, weight, starts, blocks.shape[1]) + 1, n_y))
        _accumulate_band(index, weight, starts, blocks, band)
        return band
    return _blocks_to_band_numpy(index, weight, starts, blocks, n_y)


def _blocks_to_band_numpy(
    index: Array, weight: Array, starts: Array, blocks: Array, n_y: int
) -> Array:
    """:func:`_blocks_to_band` in vectorised NumPy (without the kernels; their reference)."""
    # windows may reach past the last value: pad with values of weight 0
    pad = max(0, int(np.max(starts, initial=0)) + blocks.shape[1] - len(index))
    index = np.concatenate([index, np.zeros((pad, 2), dtype=int)])
    weight = np.concatenate([weight, np.zeros((pad, 2))])
    offset, column, values, width_y = _to_coordinates(index, weight, starts, blocks, n_y)
    bandwidth = width_y - 1
    flat = ((bandwidth + offset) * n_y + column).ravel()
    return np.bincount(flat, values.ravel(), (bandwidth + 1) * n_y).reshape(bandwidth + 1, n_y)


def _band_width(index: Array, weight: Array, starts: Array, width: int) -> int:  # pragma: no cover
    """The widest span of coordinates ``y`` that one block's values touch (compiled)."""
    n_v, n_y = index.shape[0], 1 << 62
    bandwidth = 0
    for b in range(starts.shape[0]):
        lo, hi = n_y, -1
        for r in range(width):
            a = starts[b] + r
            if a >= n_v:
                break
            for c in range(2):
                if weight[a, c] != 0.0:
                    i = index[a, c]
                    if i < lo:
                        lo = i
                    if i > hi:
                        hi = i
        if hi - lo > bandwidth:
            bandwidth = hi - lo
    return bandwidth


def _accumulate_band(
    index: Array, weight: Array, starts: Array, blocks: Array, band: Array
) -> None:  # pragma: no cover - compiled
    r"""Add :math:`\sum_b L_b^\top B_b L_b` to ``band`` (upper band storage), entry by entry.

    Block ``b`` sits on the control values ``v[starts[b] : starts[b] + W]``; value ``a`` is
    ``Σ_c weight[a, c] · y[index[a, c]]`` (values past the end, or of weight 0, are none);
    every product ``weight · B · weight`` with its coordinates ``i ≤ j`` goes to ``H[i, j]``.
    """
    count, width = blocks.shape[0], blocks.shape[1]
    n_v, bandwidth = index.shape[0], band.shape[0] - 1
    for b in range(count):
        for r in range(width):
            a = starts[b] + r
            if a >= n_v:
                break
            for c in range(2):
                w_a = weight[a, c]
                if w_a == 0.0:
                    continue
                i = index[a, c]
                for q in range(width):
                    a2 = starts[b] + q
                    if a2 >= n_v:
                        break
                    for d in range(2):
                        w_b = weight[a2, d]
                        j = index[a2, d]
                        if w_b != 0.0 and i <= j:
                            band[bandwidth + i - j, j] += w_a * w_b * blocks[b, r, q]


_band_width = kernel(_band_width)
_accumulate_band = kernel(_accumulate_band)


def add_bands(a: Array, b: Array, scale: float = 1.0) -> Array:
    """``a + scale·b`` of two upper bands of one matrix size (padded to the wider one)."""
    height = max(a.shape[0], b.shape[0])
    out = np.zeros((height, a.shape[1]))
    out[height - a.shape[0] :] += a
    out[height - b.shape[0] :] += scale * b
    return out


def _trim(band: Array) -> Array:
    """The band without its empty outer diagonals."""
    used = np.flatnonzero(np.any(band != 0.0, axis=1))
    return band[used[0] :] if used.size else band[-1:]


class FlatModel:
    r"""The flat (ℝⁿ) model of a fitting problem: :math:`H(\lambda) = H_A + \lambda H_D` banded.

    Everything here depends on the times, the knots, the degree, the discretisation and
    the weights only, not on the data or on λ: the Hessian of the acceleration
    :math:`H_A = 2(DE_s)^\top\Omega DE_s` and of the data term :math:`H_D = E^\top W E`
    (``E = E_d L``, the curve at the data times), both in the preconditioner's coordinates
    ``y`` (the free points for degree ≥ 3; module docstring), in upper band storage.  The
    preconditioner factors :math:`H(\lambda)` for one λ; the choice of λ
    (:mod:`casteljau.lam_search`) factors it for many.

    Parameters
    ----------
    layout : C1Layout
    segment, u : arrays, shape ``(S,)``
        Where the acceleration's evaluations, then the data times, sit.
    rule : AccelerationRule
        The stencils of the discrete acceleration (:mod:`casteljau.discretisation`).
    weights : array, shape ``(m,)``
        The data weights :math:`w_i` (none for interpolation).
    """

    def __init__(self, layout: C1Layout, segment: Array, u: Array, rule, weights: Array):
        K = layout.degree
        self.layout = layout
        self.n_free = layout.n_free
        self.index, self.weight, self.coordinates = flat_layout(layout)
        #: size of ``y``: ``n_free`` unless ``K = 2`` fitting
        self.n_y = self.n_free if self.coordinates is None else layout.n_segments + 2
        n_acc = len(rule.times)
        start, rows = _second_difference_rows(segment[:n_acc], u[:n_acc], rule, K)
        starts, blocks = _gram_blocks(start, rows)  # both rules' stencils come in time order
        self.acceleration_band = _trim(
            _blocks_to_band(self.index, self.weight, starts, blocks, self.n_y)
        )
        #: panels per segment of the rule (``None``: the paper's grid)
        self.rule_panels = rule.panels
        self.weights = np.asarray(weights, dtype=float)
        self.data_segment, self.data_u = segment[n_acc:], u[n_acc:]
        if len(self.data_u):
            data_rows = np.sqrt(self.weights)[:, None] * bernstein(K, self.data_u)
            data_starts, data_blocks = _gram_blocks(self.data_segment * K, data_rows)
            self.data_band = _trim(
                _blocks_to_band(self.index, self.weight, data_starts, data_blocks, self.n_y)
            )
        else:
            self.data_band = np.zeros((1, self.n_y))
        seen = self.weights > 0 if len(self.data_u) else np.zeros(0, dtype=bool)
        # two distinct weighted data sites fix the straight lines the acceleration is blind to
        self.data_sites = len(np.unique(self.data_segment[seen] + self.data_u[seen]))

    def band(self, lam: float) -> Array:
        r""":math:`H(\lambda)` in upper band storage (``lam = inf``: :math:`H_A` alone)."""
        if not np.isfinite(lam):
            return self.acceleration_band.copy()
        return add_bands(self.acceleration_band, self.data_band, float(lam))

    def definite(self, lam: float) -> bool:
        r"""Whether :math:`H(\lambda)` is positive definite (no ridge needed)."""
        return not np.isfinite(lam) or (lam > 0 and self.data_sites >= 2)


def _to_coordinates(index: Array, weight: Array, starts: Array, blocks: Array, n_y: int):
    r"""The blocks :math:`B` on the values ``v[s : s + W]`` as blocks :math:`L_s^\top B L_s` on
    the coordinates ``y[y_0 : y_0 + W_y]`` they touch, ``L_s`` the rows of ``L`` at the
    window: their upper triangles as ``(diagonal offset, column, value, W_y)``."""
    count, width, _ = blocks.shape
    window = starts[:, None] + np.arange(width)
    idx, wts = index[window], weight[window]  # (count, W, 2)
    used = wts != 0.0
    last = np.iinfo(idx.dtype).max
    first = np.min(np.where(used, idx, last), axis=(1, 2))
    first = np.where(first == last, 0, first)
    local = np.where(used, idx - first[:, None, None], 0)
    width_y = int(np.max(local, initial=0)) + 1
    L = np.zeros((count, width, width_y))
    block, row = np.arange(count)[:, None], np.arange(width)[None, :]
    for c in range(2):
        L[block, row, local[:, :, c]] += wts[:, :, c]  # one entry per (block, row) each
    H = np.swapaxes(L, 1, 2) @ (blocks @ L)
    i, j = np.triu_indices(width_y)
    column = np.minimum(first[:, None] + j, n_y - 1)  # past the end: zeros, kept in range
    return np.broadcast_to(i - j, column.shape), column, H[:, i, j], width_y


def _banded_upper(matrix: sparse.spmatrix) -> Array:
    """Upper band storage ``ab[u + i - j, j] = A[i, j]`` of a symmetric sparse matrix."""
    from scipy import sparse

    coo = sparse.csr_matrix(matrix).tocoo()  # duplicates summed
    upper = coo.row <= coo.col
    row, col = coo.row[upper], coo.col[upper]
    bandwidth = int(np.max(col - row, initial=0))
    ab = np.zeros((bandwidth + 1, matrix.shape[0]))
    ab[bandwidth + row - col, col] = coo.data[upper]  # canonical: no duplicates
    return ab


def _band_to_sparse(band: Array) -> sparse.csr_matrix:
    """The symmetric sparse matrix of an upper band ``band[u + i - j, j] = A[i, j]``."""
    from scipy import sparse

    u, n = band.shape[0] - 1, band.shape[1]
    offsets = np.arange(u, -1, -1)
    upper = sparse.dia_matrix((band, offsets), shape=(n, n))
    return (upper + sparse.triu(upper, 1).T).tocsr()


def uses_projection(manifold: Manifold) -> bool:
    """Whether ``vector_transport`` is the default projection (of every factor, for products)."""
    method = type(manifold).vector_transport
    if method is Manifold.vector_transport:
        return True
    if method is Product.vector_transport:
        return all(uses_projection(f) for f in manifold.factors)
    if method is Power.vector_transport:
        return uses_projection(manifold.base)
    return False


class FlatPreconditioner:
    r"""The factored flat Hessian of a fitting problem and its application to gradients.

    Parameters
    ----------
    model : FlatModel
        The banded pieces of the problem's flat Hessian.
    lam : float
        λ (``inf``: interpolation, no data rows).

    Assembly, factorisation, memory and every application are :math:`O(n + N)`.  Where
    :math:`H(\lambda)` is positive definite it is factored as it is, else (λ = 0) with a
    small ridge (module docstring).
    """

    def __init__(self, model: FlatModel, lam: float):
        self._maps: _NeighbourMaps | None = None  # of the last points (_neighbour_maps)
        self.n_free = model.n_free
        self.coordinates = M = model.coordinates
        #: :math:`H_y` in upper band storage: ``H`` itself unless ``K = 2`` fitting
        self.band = band = model.band(lam)
        # No ridge where H is positive definite: the factor is then that of H itself, which
        # the influence trace needs exactly.  Where rounding still fails the factorisation
        # (segments 10⁴ and more apart in length), the diagonal is raised by a few units of
        # rounding, relative to each entry; a singular H (λ = 0) gets a ridge relative to
        # the mean diagonal of H_y (= H for K >= 3).  Ridges are built only when needed.
        definite = model.definite(lam)
        if definite:
            try:
                self.factor = banded_cholesky(band)
                self.ridge = 0.0
                return
            except LinAlgError:
                pass
        if M is None:
            ridge_band = np.ones((1, band.shape[1]))
        else:
            ridge_band = _banded_upper(M.T @ M)
            if ridge_band.shape[0] > band.shape[0]:
                pad = np.zeros((ridge_band.shape[0] - band.shape[0], band.shape[1]))
                band = np.vstack([pad, band])
        scale = float(np.mean(band[-1]))
        ridges = [RIDGE * boost * scale * ridge_band for boost in (1.0, 1e2, 1e4, 1e6)]
        if definite:
            raised = [relative * band[-1:] for relative in (1e-15, 1e-14, 1e-13, 1e-12)]
            ridges = raised + ridges
        for ridge in ridges:  # rounding can make a singular H indefinite
            self.ridge = float(np.max(ridge))
            shifted = band.copy()
            shifted[band.shape[0] - ridge.shape[0] :] += ridge
            try:
                self.factor = banded_cholesky(shifted)
                break
            except LinAlgError:
                continue
        else:
            raise LinAlgError("flat Hessian of the fitting problem is not positive definite")

    # -- the Hessian, for inspection -------------------------------------------------

    @property
    def hessian(self) -> sparse.csr_matrix | LinearOperator:
        r"""The flat Hessian ``H`` in the free points (without the ridge).

        A sparse (banded) matrix for degree ``K ≥ 3`` and interpolation; for ``K = 2``
        fitting, where ``H`` is dense, a :class:`~scipy.sparse.linalg.LinearOperator`
        :math:`M^{-\top} H_y M^{-1}` (``H @ v`` works on both).
        """
        from scipy.sparse.linalg import LinearOperator, splu

        M = self.coordinates
        H_y = _band_to_sparse(self.band)
        if M is None:
            return H_y
        lu = splu(M.tocsc())
        lu_t = splu(M.T.tocsc())

        def matvec(v):
            return lu_t.solve(np.asarray(H_y @ lu.solve(np.asarray(v, dtype=float))))

        return LinearOperator((self.n_free, self.n_free), matvec=matvec, matmat=matvec, dtype=float)

    @property
    def bandwidth(self) -> int:
        """Number of super-diagonals of the factored (banded) matrix."""
        return self.factor.shape[0] - 1

    @property
    def nbytes(self) -> int:
        """Memory held by the factor and the change of coordinates."""
        M = self.coordinates
        extra = 0 if M is None else M.data.nbytes + M.indices.nbytes + M.indptr.nbytes
        return self.factor.nbytes + extra

    # -- application --------------------------------------------------------------------

    def solve(self, b: Array) -> Array:
        r""":math:`(H + \rho I)^{-1} b` for ``b`` of shape ``(n_free, ...)`` (every column)."""
        b = np.asarray(b, dtype=float)
        flat = b.reshape(len(b), -1)
        M = self.coordinates
        if M is not None:
            flat = M.T @ flat
        out = banded_solve(self.factor, flat)
        if M is not None:
            out = M @ out
        return out.reshape(b.shape)

    def apply(self, manifold: Manifold, x: Array, gradient: Array) -> Array:
        r""":math:`Pg` at the free points ``x``, one tangent vector each (module docstring).

        For ``K = 2`` fitting the B-spline coordinate ``k`` is carried in the frame of free
        point ``k`` (both are ``n + 2``, in curve order: ``q_i`` at the junction ``p_i``):
        the inner control points themselves, extrapolated by the C¹ chain, can lie far
        from the curve, where no transport is reliable.
        """
        x = np.asarray(x, dtype=float)
        g = np.asarray(gradient, dtype=float)
        if uses_projection(manifold):
            return manifold.to_tangent(x, self.solve(g))
        M = self.coordinates
        maps = self._neighbour_maps(manifold, x)
        if M is None:
            return manifold.to_tangent(x, _chain_solve(manifold, x, self.factor, g, maps))
        rhs = _transported_product(manifold, M.T.tocsr(), x, g)
        chained = _chain_solve(manifold, x, self.factor, rhs, maps)
        return manifold.to_tangent(x, _transported_product(manifold, M, x, chained))

    def _neighbour_maps(self, manifold: Manifold, x: Array) -> _NeighbourMaps:
        """The neighbour maps at ``x``, kept for the next call at the same points: a solver
        applies the preconditioner two or three times at each iterate (the decrement, the
        direction, the scaling of the next one)."""
        kept = self._maps
        if kept is not None and kept.manifold is manifold and np.array_equal(kept.points, x):
            return kept
        self._maps = _NeighbourMaps(manifold, x.copy())
        return self._maps


def _transported_product(
    manifold: Manifold, matrix: sparse.csr_matrix, points: Array, v: Array
) -> Array:
    r""":math:`w_a = \sum_b A_{ab}\, T_{b\to a} v_b` over the entries of a sparse matrix."""
    coo = matrix.tocoo()
    moved = manifold.vector_transport(points[coo.col], points[coo.row], v[coo.col], ambient=True)
    out = np.zeros((matrix.shape[0], *v.shape[1:]))
    np.add.at(out, coo.row, manifold.expand(coo.data) * moved)
    return out


def _chain_solve(
    manifold: Manifold,
    points: Array,
    factor: Array,
    b: Array,
    maps: _NeighbourMaps | None = None,
) -> Array:
    r""":math:`(U^\top U)^{-1} b` with vectors carried along the chain of ``points``.

    ``factor`` is the upper Cholesky factor ``U`` in band storage,
    ``factor[u + i - j, j] = U[i, j]``.  Forward, :math:`U^\top w = b`: the last ``u``
    values ``w_i`` are kept at the current point and moved on by one transport per
    step; backward, :math:`U s = w`, likewise from the other end.
    """
    n = len(points)
    u = factor.shape[0] - 1
    diagonal = factor[u]
    maps = _NeighbourMaps(manifold, points) if maps is None else maps
    b = np.asarray(b, dtype=float).reshape(n, -1)
    if maps.tables is not None and ENABLED and ready():
        # one compiled pass for the tabulated maps (the loop below costs a few µs a step)
        s = np.empty(b.shape)
        scratch = np.empty((2, max(u, 1), b.shape[1]))
        forward, backward = (writable(table) for table in maps.tables)
        _chain_sweeps(writable(factor), forward, backward, writable(b), s, scratch)
        return s.reshape(points.shape[:1] + tuple(points.shape[1:]))
    w = np.empty(b.shape)
    window = b[:0]  # w_{j-k}, ..., w_{j-1}, at points[j - 1]
    for j in range(n):
        k = len(window)
        if k:
            window = maps.forward(j, window)
            w[j] = (b[j] - factor[u - k : u, j] @ window) / diagonal[j]
        else:
            w[j] = b[j] / diagonal[j]
        window = np.concatenate([window, w[j : j + 1]])[-u:] if u else window
    s = np.empty(b.shape)
    window = b[:0]  # s_{j+1}, ..., s_{j+k}, at points[j + 1]
    for j in range(n - 1, -1, -1):
        k = len(window)
        if k:
            window = maps.backward(j, window)
            i = np.arange(k)
            s[j] = (w[j] - factor[u - 1 - i, j + 1 + i] @ window) / diagonal[j]
        else:
            s[j] = w[j] / diagonal[j]
        window = np.concatenate([s[j : j + 1], window[: u - 1]]) if u else window
    return s.reshape(points.shape[:1] + tuple(points.shape[1:]))


def _chain_sweeps(
    factor: Array, forward: Array, backward: Array, b: Array, s: Array, work: Array
) -> None:  # pragma: no cover - compiled
    r""":func:`_chain_solve`'s two sweeps with tabulated neighbour maps, into ``s``.

    ``forward[j]`` (``backward[j]``) maps a row vector at point ``j`` (``j + 1``) to
    point ``j + 1`` (``j``) by right multiplication; ``work`` is ``(2, max(u, 1), D)``
    scratch (the window of the last ``u`` values, and the window moved on).  The
    forward values ``w`` are kept in ``s`` until the backward sweep overwrites them.
    """
    n, size = b.shape
    u = factor.shape[0] - 1
    window, moved = work[0], work[1]
    k = 0  # forward: window rows w_{j-k}, ..., w_{j-1} (oldest first), at point j - 1
    for j in range(n):
        for r in range(k):
            for c in range(size):
                acc = 0.0
                for a in range(size):
                    acc += window[r, a] * forward[j - 1, a, c]
                moved[r, c] = acc
        for c in range(size):
            acc = b[j, c]
            for r in range(k):
                acc -= factor[u - k + r, j] * moved[r, c]
            s[j, c] = acc / factor[u, j]
        if u > 0:
            drop = 1 if k == u else 0
            for r in range(k - drop):
                for c in range(size):
                    window[r, c] = moved[r + drop, c]
            k = k - drop
            for c in range(size):
                window[k, c] = s[j, c]
            k += 1
    k = 0  # backward: window rows s_{j+1}, ..., s_{j+k} (nearest first), at point j + 1
    for j in range(n - 1, -1, -1):
        for r in range(k):
            for c in range(size):
                acc = 0.0
                for a in range(size):
                    acc += window[r, a] * backward[j, a, c]
                moved[r, c] = acc
        for c in range(size):
            acc = s[j, c]
            for r in range(k):
                acc -= factor[u - 1 - r, j + 1 + r] * moved[r, c]
            s[j, c] = acc / factor[u, j]
        if u > 0:
            k = min(k + 1, u)
            for r in range(k - 1, 0, -1):
                for c in range(size):
                    window[r, c] = moved[r - 1, c]
            for c in range(size):
                window[0, c] = s[j, c]


_chain_sweeps = kernel(_chain_sweeps)


#: Points of at most this many ambient coordinates tabulate the neighbour maps.
TABULATE = 16


class _NeighbourMaps:
    """The ambient maps of the vector transport between consecutive ``points``.

    For small points (SPD(3), Hⁿ, …) they are tabulated once as ``D × D`` matrices, in
    two batched calls (the images of the ``D`` ambient basis vectors); the sweeps then
    multiply small matrices.  Larger points are transported by one call per step.
    """

    def __init__(self, manifold: Manifold, points: Array):
        self.manifold = manifold
        self.points = points
        self.shape = points.shape[1:]
        size = int(np.prod(self.shape))
        self.tables = None
        if size <= TABULATE and len(points) > 1:
            basis = np.eye(size).reshape(size, *self.shape)

            def table(source: Array, target: Array) -> Array:
                # the pairs broadcast against the basis (the maps broadcast leading axes):
                # what a map derives from a pair, a logarithm say, once per pair
                stack = (len(source), size, *self.shape)
                moved = manifold.vector_transport(
                    source[:, None], target[:, None], np.broadcast_to(basis, stack), ambient=True
                )
                return moved.reshape(len(source), size, size)  # [j, a]: image of e_a

            self.tables = (table(points[:-1], points[1:]), table(points[1:], points[:-1]))

    def forward(self, j: int, window: Array) -> Array:
        """Vectors (rows) at ``points[j - 1]``, moved to ``points[j]``."""
        if self.tables is not None:
            return window @ self.tables[0][j - 1]
        return self._move(j - 1, j, window)

    def backward(self, j: int, window: Array) -> Array:
        """Vectors (rows) at ``points[j + 1]``, moved to ``points[j]``."""
        if self.tables is not None:
            return window @ self.tables[1][j]
        return self._move(j + 1, j, window)

    def _move(self, source: int, target: int, window: Array) -> Array:
        vectors = window.reshape(len(window), *self.shape)
        moved = self.manifold.vector_transport(
            np.broadcast_to(self.points[source], vectors.shape),
            np.broadcast_to(self.points[target], vectors.shape),
            vectors,
            ambient=True,
        )
        return moved.reshape(len(window), -1)
