"""The flat-Hessian preconditioner: banded assembly, exactness on ℝⁿ, linear cost."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.special import comb

from casteljau import Euclidean, FittingProblem, Grassmann, Manifold, Sphere, fit
from casteljau.preconditioner import FlatPreconditioner, uses_projection


def reference_stencils(problem: FittingProblem) -> tuple[np.ndarray, ...]:
    """The stencils of the discrete acceleration from their definition
    (:mod:`casteljau.discretisation`), not from ``problem.rule``: times ``(left, centre,
    right)`` relative to the origin and weights ω.

    Paper's grid (``samples=N``): N equispaced times, the consecutive triples, ω = 1/Δs³.
    Default: in each of the ``panels`` equal panels (length ℓ) of every segment, the
    ``max(K - 1, 1)`` Gauss–Legendre nodes ``s = a + ℓx_k`` (x_k on [0, 1], weights c_k
    summing to 1), each with the half-width δ = ℓx_1/2 and ω = ℓc_k/δ⁴.
    """
    knots = problem.layout.knots
    if problem.samples is not None:
        s = np.linspace(knots[0], knots[-1], problem.samples)
        step = (knots[-1] - knots[0]) / (problem.samples - 1)
        return s[:-2], s[1:-1], s[2:], np.full(len(s) - 2, step**-3.0)
    nodes, weights = np.polynomial.legendre.leggauss(max(problem.degree - 1, 1))
    nodes, weights = (nodes + 1) / 2, weights / 2
    fraction = np.arange(problem.panels + 1) / problem.panels
    ends = knots[:-1, None] + np.diff(knots)[:, None] * fraction  # panel ends, per segment
    start, length = ends[:, :-1].reshape(-1, 1), np.diff(ends, axis=1).reshape(-1, 1)
    centre = start + length * nodes
    delta = 0.5 * length * nodes[0] * np.ones_like(centre)
    weight = length * weights / delta**4
    return (centre - delta).ravel(), centre.ravel(), (centre + delta).ravel(), weight.ravel()


def dense_evaluation(problem: FittingProblem, times: np.ndarray) -> np.ndarray:
    """The flat curve at ``times`` (relative) as a dense ``(len(times), n_free)`` matrix:
    the layout applied to every unit vector, located and evaluated here (Bernstein)."""
    layout, K = problem.layout, problem.degree
    unit = np.eye(layout.n_free)[:, :, None]
    zeros = np.zeros((layout.n_segments + 1, 1)) if problem.interpolation else None
    line = Euclidean(1)
    control = np.stack(
        [layout.control_points(line, unit[k], zeros)[..., 0] for k in range(layout.n_free)],
        axis=-1,
    )
    knots = layout.knots
    segment = np.clip(np.searchsorted(knots, times, side="right") - 1, 0, len(knots) - 2)
    u = ((times - knots[segment]) / np.diff(knots)[segment])[:, None]
    j = np.arange(K + 1)
    bernstein = comb(K, j) * u**j * (1.0 - u) ** (K - j)
    return np.einsum("sj,sjk->sk", bernstein, control[segment])


def dense_flat_hessian(problem: FittingProblem) -> np.ndarray:
    """The flat Hessian the slow way: H = 2 Σ_j ω_j r_j r_jᵀ + λ E_dᵀ W E_d, dense, with
    r_j = ½B(left_j) − B(centre_j) + ½B(right_j) over the stencils of the rule."""
    left, centre, right, weight = reference_stencils(problem)
    rows = (
        0.5 * dense_evaluation(problem, left)
        - dense_evaluation(problem, centre)
        + 0.5 * dense_evaluation(problem, right)
    )
    hessian = 2.0 * rows.T @ (weight[:, None] * rows)
    if not problem.interpolation:
        at_data = dense_evaluation(problem, problem._t)
        hessian += problem.lam * at_data.T @ (problem.weights[:, None] * at_data)
    return hessian


def definite(problem: FittingProblem) -> bool:
    """Whether the flat Hessian is positive definite: interpolation, or λ > 0 with two
    distinct weighted data times (the straight lines, invisible to A, are then fixed)."""
    if problem.interpolation:
        return True
    return problem.lam > 0 and len(np.unique(problem._t[problem.weights > 0])) >= 2


def dense_preconditioner(problem: FittingProblem, x: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(Pg)_j = Σ_k (H + ρI)⁻¹_jk T_{k→j} g_k over all pairs (quadratic cost); no ridge
    (ρ = 0) where H is positive definite, as the library's."""
    hessian = dense_flat_hessian(problem)
    ridge = 0.0 if definite(problem) else 1e-10 * np.trace(hessian) / len(hessian)
    inverse = np.linalg.inv(hessian + ridge * np.eye(len(hessian)))
    k, M = len(x), problem.base
    pairs = (k, k, *x.shape[1:])
    moved = M.vector_transport(
        np.broadcast_to(x[None, :], pairs),
        np.broadcast_to(x[:, None], pairs),
        np.broadcast_to(g[None, :], pairs),
    )
    return np.sum(inverse.reshape(k, k, *(1,) * M.ndim) * moved, axis=1)


def uneven_problem(manifold, degree, interpolation, n=5, seed=0, data=None, rule="grid"):
    """Uneven knots; data on them (interpolation) or between them (λ = 3, weights).
    ``rule``: ``"grid"`` the paper's 3Kn + 1 samples, ``"gauss"`` the default per-segment
    rule, ``"gauss2"`` with 2 panels per segment."""
    rng = np.random.default_rng(seed)
    knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, n))])
    if interpolation:
        t, lam = knots, np.inf
    else:
        t = np.sort(rng.uniform(knots[0], knots[-1], 3 * n + 2))
        t[0], t[-1] = knots[0], knots[-1]
        lam = 3.0
    if data is None:
        data = manifold.random_point(rng, len(t))
    weights = None if interpolation else rng.uniform(0.5, 2.0, len(t))
    samples = 3 * degree * n + 1 if rule == "grid" else None
    panels = {"grid": None, "gauss": None, "gauss2": 2}[rule]
    return FittingProblem(
        manifold,
        data,
        t,
        lam=lam,
        degree=degree,
        samples=samples,
        knots=knots,
        weights=weights,
        panels=panels,
    )


CASES = [(K, interp, n) for K in (2, 3, 4, 5) for interp in (False, True) for n in (1, 2, 6)]
RULES = ["grid", "gauss", "gauss2"]


@pytest.mark.parametrize("rule", RULES)
def test_reference_stencils_are_the_problems(rule):
    """The reference stencils are those of the problem's rule, and for the per-segment
    rule every stencil lies inside one segment."""
    for degree in (2, 3, 5):
        problem = uneven_problem(Euclidean(3), degree, False, n=4, rule=rule)
        left, centre, right, weight = reference_stencils(problem)
        rule_ = problem.rule
        times = rule_.times
        # the grid's stencils share their samples; the default rule's have their own three
        evaluations = len(weight) + 2 if rule == "grid" else 3 * len(weight)
        assert problem.n_acceleration == len(times) == evaluations
        for where, expected in ((rule_.left, left), (rule_.centre, centre), (rule_.right, right)):
            np.testing.assert_allclose(times[where], expected, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(rule_.weight, weight, rtol=1e-12)
        if rule != "grid":
            knots = problem.layout.knots
            segment = np.searchsorted(knots, centre) - 1
            assert np.all(knots[segment] < left) and np.all(right < knots[segment + 1])
            per_segment = max(degree - 1, 1) * (problem.panels or 1)
            assert len(weight) == per_segment * problem.layout.n_segments


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize(("degree", "interpolation", "n"), CASES)
def test_banded_hessian_is_the_dense_one(degree, interpolation, n, rule):
    problem = uneven_problem(Euclidean(3), degree, interpolation, n, rule=rule)
    reference = dense_flat_hessian(problem)
    hessian = problem.flat_hessian @ np.eye(problem.layout.n_free)
    hessian = hessian.toarray() if hasattr(hessian, "toarray") else np.asarray(hessian)
    np.testing.assert_allclose(hessian, reference, rtol=0, atol=1e-12 * np.max(np.abs(reference)))


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize(("degree", "interpolation", "n"), CASES)
def test_compiled_band_assembly_is_the_numpy_one(degree, interpolation, n, rule, monkeypatch):
    """The compiled accumulation of the flat Hessian's bands and the vectorised NumPy one
    (the path without the kernels) give the same bands, bandwidths included."""
    from casteljau import preconditioner
    from casteljau.preconditioner import FlatModel

    problem = uneven_problem(Euclidean(3), degree, interpolation, n, rule=rule)
    args = (problem.layout, problem._segment, problem._u, problem.rule, problem.weights)
    compiled = FlatModel(*args)
    monkeypatch.setattr(preconditioner, "ENABLED", False)
    numpy_only = FlatModel(*args)
    for name in ("acceleration_band", "data_band"):
        a, b = getattr(compiled, name), getattr(numpy_only, name)
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.max(np.abs(b)))


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize(("degree", "interpolation", "n"), CASES)
def test_preconditioner_is_the_dense_one_with_projection(degree, interpolation, n, rule):
    S2 = Sphere(2)
    problem = uneven_problem(S2, degree, interpolation, n, seed=1, rule=rule)
    x = problem.initial_point(tangent=False)
    g = problem.gradient(x)
    reference = dense_preconditioner(problem, x, g)
    scale = np.max(np.abs(reference))
    np.testing.assert_allclose(problem.preconditioner(x, g), reference, rtol=0, atol=1e-7 * scale)


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("degree", [2, 3, 4])
@pytest.mark.parametrize("interpolation", [False, True])
def test_one_preconditioned_step_solves_the_euclidean_problem(degree, interpolation, rule):
    problem = uneven_problem(Euclidean(3), degree, interpolation, n=8, seed=2, rule=rule)
    x = problem.initial_point(tangent=False)
    step = x - problem.preconditioner(x, problem.gradient(x))
    g0, g1 = problem.gradient(x), problem.gradient(step)
    assert np.max(np.abs(g1)) < 1e-7 * np.max(np.abs(g0))


def scrambled_subspace(n_points, rng, n=7, k=3):
    """Bases of one and the same k-plane, each rotated by its own orthogonal k×k matrix."""
    gr = Grassmann(n, k)
    plane = gr.random_point(rng)
    rotations = np.linalg.qr(rng.standard_normal((n_points, k, k)))[0]
    return gr, plane @ rotations


@pytest.mark.parametrize("rule", ["grid", "gauss"])
@pytest.mark.parametrize("degree", [2, 3])
def test_chain_of_neighbour_transports_is_exact_on_one_subspace(degree, rule):
    """With every point on one subspace, the alignments compose exactly (Q_kj = R_kᵀ R_j),
    so the neighbour chain must reproduce the sum over all pairs."""
    rng = np.random.default_rng(3)
    gr, data = scrambled_subspace(3 * 5 + 2, rng)  # the data count of uneven_problem
    problem = uneven_problem(gr, degree, False, n=5, seed=3, data=data, rule=rule)
    x = problem.initial_point(tangent=False)
    assert not uses_projection(gr)
    g = gr.random_tangent(x, rng)
    reference = dense_preconditioner(problem, x, g)
    result = problem.preconditioner(x, g)
    np.testing.assert_allclose(result, reference, atol=1e-9 * np.max(np.abs(reference)))


class CountingGrassmann(Grassmann):
    """Counts the vectors moved by vector_transport."""

    moved = 0

    def vector_transport(self, x, y, w, *, ambient=False):
        CountingGrassmann.moved += int(np.prod(self.batch_shape(w)))
        return super().vector_transport(x, y, w, ambient=ambient)


def _transports_per_application(segments: int) -> int:
    rng = np.random.default_rng(4)
    gr = CountingGrassmann(5, 2)
    base = gr.random_point(rng)
    v = gr.random_tangent(base, rng)
    t = np.linspace(0.0, 1.0, segments + 1)
    data = gr.exp(np.broadcast_to(base, (segments + 1, 5, 2)), t[:, None, None] * v)
    problem = FittingProblem(gr, data, t, lam=10.0, samples=3 * segments + 1)
    x = problem.initial_point(tangent=False)
    g = gr.random_tangent(x, rng)
    CountingGrassmann.moved = 0
    problem.preconditioner(x, g)
    return CountingGrassmann.moved


def test_application_is_linear_in_the_segments():
    """Count the transported vectors (not time): a sum over all pairs moves n_free² of them."""
    small, large = _transports_per_application(50), _transports_per_application(200)
    assert large < 4.5 * small
    assert large < 20 * (2 * 200 + 2)  # a few per free point


@pytest.mark.parametrize("grid", [True, False], ids=["grid", "gauss"])
def test_factor_memory_and_bandwidth_do_not_grow_with_the_segments(grid):
    sizes = {}
    for segments in (100, 1000):
        t = np.linspace(0.0, 1.0, 4 * segments + 1)
        data = np.stack([np.sin(5 * t), np.cos(3 * t), t], axis=-1)
        samples = len(t) if grid else None
        problem = FittingProblem(Euclidean(3), data, t, segments=segments, samples=samples)
        flat = problem._flat
        assert isinstance(flat, FlatPreconditioner)
        sizes[segments] = (flat.bandwidth, flat.nbytes, problem.layout.n_free)
    assert sizes[100][0] == sizes[1000][0]
    assert sizes[1000][1] < 11 * sizes[100][1]


@pytest.mark.parametrize("samples", [4 * 299 + 1, None], ids=["grid", "gauss"])
def test_fit_on_euclidean_knots_at_the_data_is_one_step(samples):
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.5, 1.5, 300))
    data = np.stack([np.sin(t / 20), np.cos(t / 30), t / 100], -1) + 0.01 * rng.standard_normal(
        (300, 3)
    )
    result = fit(Euclidean(3), data, t, lam=10.0, knots=t, samples=samples)
    assert result.converged, result.reason
    assert result.iterations <= 2


def test_uses_projection_follows_products_and_overrides():
    from casteljau import SPD, Product, Rotations, SpecialEuclidean

    assert uses_projection(Sphere(2))
    assert uses_projection(Product(Sphere(2), Euclidean(2)))
    # SO(n) has parallel transport as its own, also through products
    assert not uses_projection(SpecialEuclidean(3))
    assert not uses_projection(Product(Rotations(3), Euclidean(2)))
    assert not uses_projection(Product(Sphere(2), SPD(2)))
    assert not uses_projection(Grassmann(4, 2))


@pytest.mark.parametrize("tabulate", [True, False])
def test_chain_sweeps_with_identity_transport_are_the_banded_solve(tabulate, monkeypatch):
    """On ℝⁿ (identity ambient maps) the two sweeps along the chain are the banded solve,
    with the maps tabulated as matrices or applied one step at a time."""
    import casteljau.preconditioner as pre

    monkeypatch.setattr(pre, "TABULATE", 16 if tabulate else 0)
    problem = uneven_problem(Euclidean(3), 3, False, n=7, seed=6)
    x = problem.initial_point(tangent=False)
    g = np.random.default_rng(6).standard_normal(x.shape)
    flat = problem._flat
    np.testing.assert_allclose(
        pre._chain_solve(Euclidean(3), x, flat.factor, g), flat.solve(g), atol=1e-12
    )


def test_tabulated_and_stepwise_transports_agree(monkeypatch):
    import casteljau.preconditioner as pre
    from casteljau import Hyperbolic

    H2 = Hyperbolic(2)
    problem = uneven_problem(H2, 3, False, n=4, seed=7)
    x = problem.initial_point(tangent=False)
    g = problem.gradient(x)
    tabulated = problem.preconditioner(x, g)
    monkeypatch.setattr(pre, "TABULATE", 0)
    np.testing.assert_allclose(problem.preconditioner(x, g), tabulated, atol=1e-9)


def _uneven_geodesic_data(manifold, seed, signs=False):
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0.05, 0.95, 7)), [1.0]])
    base = manifold.random_point(rng)
    v = manifold.random_tangent(base, rng)
    v *= 0.8 / manifold.norm(base, v)
    path = manifold.exp(
        np.broadcast_to(base, (len(t), *manifold.point_shape)), manifold.expand(t) * v
    )
    data = manifold.exp(path, 0.05 * manifold.random_tangent(path, rng))
    if signs:  # the same subspaces in other bases
        data = data * rng.choice([-1.0, 1.0], (len(t), 1, manifold.point_shape[1]))
    return data, t


@pytest.mark.parametrize("samples", [201, None], ids=["grid", "gauss"])
@pytest.mark.parametrize(("name", "most"), [("grassmann", 12), ("hyperbolic", 10)])
def test_chain_preconditioner_keeps_lbfgs_fast_on_uneven_knots(name, most, samples):
    """Uneven data-time knots, where the flat Hessian is ill-conditioned: the neighbour
    chain must do what the sum over all pairs did (8 and 7 L-BFGS iterations)."""
    from casteljau import Hyperbolic

    manifold = Grassmann(12, 3) if name == "grassmann" else Hyperbolic(2)
    data, t = _uneven_geodesic_data(manifold, 4, signs=name == "grassmann")
    result = fit(manifold, data, t, lam=200.0, samples=samples)
    assert result.converged, result.reason
    assert result.iterations <= most


@pytest.mark.parametrize("grid", [True, False], ids=["grid", "gauss"])
@pytest.mark.parametrize("degree", [2, 3, 4])
@pytest.mark.parametrize("lam", [0.0, 5.0, np.inf])
def test_banded_hessian_with_segments_shorter_than_the_sample_step(degree, lam, grid):
    """Segments 1000 times shorter than their neighbours.  On the paper's grid some hold
    no sample, and second-difference stencils then span several segments; the default rule
    puts its own stencils inside each of them.  Neither warns any more."""
    knots = np.array([0.0, 1.0, 1.001, 1.002, 2.0, 3.5])
    t = knots if np.isinf(lam) else np.array([0.0, 0.5, 1.0005, 1.5, 2.2, 3.0, 3.5])
    data = np.random.default_rng(8).standard_normal((len(t), 2))
    samples = degree * 5 + 1 if grid else None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the step-ratio warning is gone
        problem = FittingProblem(
            Euclidean(2), data, t, lam=lam, degree=degree, samples=samples, knots=knots
        )
    if grid:  # some stencil reaches over a whole short segment
        assert np.any(
            problem._segment[problem.rule.right] - problem._segment[problem.rule.left] > 1
        )
    reference = dense_flat_hessian(problem)
    hessian = problem.flat_hessian @ np.eye(problem.layout.n_free)
    hessian = hessian.toarray() if hasattr(hessian, "toarray") else np.asarray(hessian)
    np.testing.assert_allclose(hessian, reference, rtol=0, atol=1e-11 * np.max(np.abs(reference)))
    if lam > 0:  # (at λ = 0 the ridge decides: H is singular)
        x = problem.initial_point(tangent=False)
        g0 = problem.gradient(x)
        g1 = problem.gradient(x - problem.preconditioner(x, g0))
        assert np.max(np.abs(g1)) < 1e-6 * np.max(np.abs(g0))


def test_mixed_product_goes_along_the_chain():
    """Sphere × SPD: the sphere's part by its (identity) ambient map, the SPD part by
    parallel transport, through the product's vector_transport."""
    from casteljau import SPD, Product

    M = Product(Sphere(2), SPD(2))
    problem = uneven_problem(M, 3, False, n=4, seed=9)
    x = problem.initial_point(tangent=False)
    g = problem.gradient(x)
    z = problem.preconditioner(x, g)
    np.testing.assert_allclose(M.to_tangent(x, z), z, atol=1e-10 * np.max(np.abs(z)))
    assert float(np.sum(M.inner(x, g, z))) > 0.0


@pytest.mark.parametrize("name", ["S2", "SO3", "SE3", "SPD3", "H2"])
@pytest.mark.parametrize("lam", [3.0, np.inf], ids=["fit", "interpolate"])
def test_compiled_chain_sweeps_are_the_numpy_loop(name, lam, monkeypatch):
    """The compiled sweeps along the chain (tabulated neighbour maps) and the NumPy loop
    (the path without the kernels) give the same preconditioned gradient."""
    from casteljau import SPD, Hyperbolic, Rotations, SpecialEuclidean
    from casteljau import preconditioner as pre

    manifold = {
        "S2": Sphere(2),
        "SO3": Rotations(3),
        "SE3": SpecialEuclidean(3),
        "SPD3": SPD(3),
        "H2": Hyperbolic(2),
    }[name]
    problem = uneven_problem(manifold, 3, np.isinf(lam), n=6, seed=3)
    x = problem.initial_point(tangent=False)
    g = problem.gradient(x)
    compiled = pre._chain_solve(manifold, x, problem._flat.factor, g)
    monkeypatch.setattr(pre, "ENABLED", False)
    loop = pre._chain_solve(manifold, x, problem._flat.factor, g)
    np.testing.assert_allclose(compiled, loop, rtol=0, atol=1e-12 * np.max(np.abs(loop)))


@pytest.mark.parametrize("n", [3, 4])
def test_rotation_vector_transport_moves_a_frame_along_a_chain(n):
    """SO(n)'s vector transport: parallel transport on tangent vectors, and an ambient map
    whose way back is its inverse (on any ambient vector), which the chain of the
    preconditioner needs."""
    from casteljau import Rotations

    manifold = Rotations(n)
    rng = np.random.default_rng(11)
    x, y = manifold.random_point(rng, 8), manifold.random_point(rng, 8)
    v = manifold.random_tangent(x, rng)
    np.testing.assert_allclose(
        manifold.vector_transport(x, y, v), manifold.transport(x, y, v), atol=1e-12
    )
    ambient = rng.standard_normal(x.shape)
    there = manifold.vector_transport(x, y, ambient, ambient=True)
    back = manifold.vector_transport(y, x, there, ambient=True)
    np.testing.assert_allclose(back, ambient, atol=1e-12)


def test_rotation_spline_converges_in_few_iterations():
    """Interpolating 20 rotations about 0.5 rad apart (the walk the kernels' compiler fits,
    as the peers' benchmark's): the preconditioner relates the points' tangent spaces by
    parallel transport, and L-BFGS converges in 4 iterations.  With the projection (the
    identity on body-frame skew matrices, which turns vectors by half the angle between
    the points) it took 9, converging linearly."""
    from casteljau import Rotations, interpolate
    from casteljau.manifolds._compile_kernels import rotation_walk

    class ProjectedRotations(Rotations):
        vector_transport = Manifold.vector_transport

    data, t = rotation_walk()
    parallel = interpolate(Rotations(3), data, t)
    projected = interpolate(ProjectedRotations(3), data, t)
    assert parallel.converged and projected.converged
    assert parallel.iterations <= 5 < projected.iterations
    np.testing.assert_allclose(parallel.cost, projected.cost, rtol=1e-12)


@pytest.mark.parametrize("points", [7, 40])
def test_neighbour_tables_broadcast_the_pairs_against_the_basis(points):
    """The tables of the neighbour maps, built with each pair broadcast against the ambient
    basis, are the transports of every basis vector from pairs repeated in full, on every
    manifold with small points."""
    from test_manifolds import MANIFOLDS

    from casteljau.preconditioner import TABULATE, _NeighbourMaps

    rng = np.random.default_rng(points)
    for param in MANIFOLDS:
        manifold = param.values[0]
        size = int(np.prod(manifold.point_shape))
        if size > TABULATE:
            continue
        x = manifold.random_point(rng, points)
        x[1:] = manifold.exp(x[:-1], 0.3 * manifold.random_tangent(x[:-1], rng))
        basis = np.eye(size).reshape(size, *manifold.point_shape)
        stack = (points - 1, size, *manifold.point_shape)
        tables = _NeighbourMaps(manifold, x).tables
        for table, (a, b) in zip(tables, ((x[:-1], x[1:]), (x[1:], x[:-1])), strict=True):
            full = manifold.vector_transport(
                np.broadcast_to(a[:, None], stack),
                np.broadcast_to(b[:, None], stack),
                np.broadcast_to(basis, stack),
                ambient=True,
            )
            np.testing.assert_allclose(table, full.reshape(points - 1, size, size), atol=1e-12)
