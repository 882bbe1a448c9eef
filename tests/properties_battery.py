"""Random fitting problems and the property checks run on them.

Shared by ``tests/test_properties.py`` (small counts by default, a larger sweep behind
the ``sweep`` marker) and ``benchmarks/battery.py`` (a table of counts per manifold and
degree).  Every case draws from its own ``numpy.random.Generator``, seeded by the
case's name, manifold, degree and a seed number: every failure is repeatable.

The problems: data a random geodesic walk (steps up to 2.5, or well inside the
injectivity radius where it is smaller; on Hⁿ and SPD within a distance 4 or 5 of the
origin, beyond which the coordinates' rounding swamps any tolerance), 2 to 8 points,
uneven times, times far from 0 (offsets 1e6, 1e12) and spans from 1e-3 to 1e6 (λ
scaled with the span so that acceleration and data term keep their balance), knots at
the data or equally spaced with data between them, fitting and interpolation, and both
discretisations of the acceleration: the default Gauss stencils in every segment (1 or 2
panels) and the paper's uniform grid of 101 to 30001 samples.

Three properties of :class:`casteljau.FittingProblem` and :func:`casteljau.fit`:

* **gradient** -- the directional derivative :math:`\\langle\\operatorname{grad}F, \\xi\\rangle`
  along a random unit tangent ξ of the power manifold of free points, against central
  differences of ``cost`` along :math:`s \\mapsto \\exp_x(s\\xi)` at two steps ε and ε/2
  (:func:`gradient_check`).  Where the two differences disagree the check is *noisy*
  and is not counted; otherwise it *fails* when the relative error exceeds
  :data:`GRADIENT_TOLERANCE`.  The gradient must also be tangent (:func:`off_tangent`).
  Checked at the perturbed initial point and, for some problems, at the optimum of a
  neighbouring problem (:func:`optimised`).
* **isometry** -- moving the data and the free points by an isometry Φ leaves the cost
  unchanged and moves the gradient by the differential of Φ (:func:`isometry_check`).
* **time change** -- with :math:`t' = at + b` and :math:`\\lambda' = \\lambda/a^3`,
  :math:`A' = A/a^3` and :math:`F' = F/a^3` on the same curves, so the two fits are one
  curve, their costs agree after scaling, and both report convergence
  (:func:`time_change_check`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from casteljau import FittingProblem, fit, minimize
from casteljau.manifolds import (
    SPD,
    Euclidean,
    Grassmann,
    Hyperbolic,
    Manifold,
    Product,
    Rotations,
    SpecialEuclidean,
    Sphere,
)

Array = np.ndarray
TINY = np.finfo(float).tiny
EPS = np.finfo(float).eps

#: Largest relative error of a directional derivative that passes.
GRADIENT_TOLERANCE = 1e-5
#: The two central differences agree when they differ by at most this (relative).
AGREEMENT_TOLERANCE = 1e-6
#: A check does not count (noisy) where the analytic derivative itself moves by more than
#: this (relative) between points a rounding step apart: the problem is too ill-conditioned
#: for any derivative to be resolved to GRADIENT_TOLERANCE.
GRADIENT_NOISE_TOLERANCE = GRADIENT_TOLERANCE / 4
#: Step ε of the coarser difference, relative to the problem's :func:`length_scale`.
DIFFERENCE_STEP = 1e-2
#: Largest part of a gradient off the tangent spaces (see :func:`off_tangent`).
TANGENCY_TOLERANCE = 1e-5
#: Isometry: largest relative change of the cost (or 10 times its rounding error,
#: :func:`cost_rounding`, where that is larger), and of the moved gradient.
ISOMETRY_COST_TOLERANCE = 1e-9
ISOMETRY_GRADIENT_TOLERANCE = 1e-6
#: Time change: largest distance between corresponding points of the two fitted
#: curves relative to the spread of the data, and largest relative difference of the
#: scaled costs.
TIME_CHANGE_DISTANCE_TOLERANCE = 1e-6
TIME_CHANGE_COST_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class Entry:
    """A manifold of the battery and the geometry its generators respect."""

    name: str
    manifold: Manifold
    max_step: float  # largest geodesic step between consecutive data points
    injectivity: float  # injectivity radius (inf on Hadamard manifolds)
    # Far out on Hⁿ and SPD coordinates grow exponentially with the distance from the
    # origin, and their rounding swamps every tolerance (distances on the hyperboloid
    # carry errors of order ε|x|²): the data stay within ``radius`` of ``origin``, and
    # problems whose control points have coordinates beyond ``max_coordinate`` are
    # drawn again.
    radius: float = np.inf
    origin: Array | None = None
    max_coordinate: float = np.inf

    def __str__(self) -> str:
        return self.name


MANIFOLDS: tuple[Entry, ...] = (
    Entry("R3", Euclidean(3), 2.5, np.inf),
    Entry("S2", Sphere(2), 2.5, np.pi),
    Entry("S5", Sphere(5), 2.5, np.pi),
    Entry("SO3", Rotations(3), 2.5, np.pi),
    Entry("SO4", Rotations(4), 2.5, np.pi),
    Entry("H2", Hyperbolic(2), 2.5, np.inf, 4.0, np.eye(3)[0], 1e3),
    Entry("H5", Hyperbolic(5), 2.5, np.inf, 4.0, np.eye(6)[0], 1e3),
    Entry("SPD3", SPD(3), 2.5, np.inf, 5.0, np.eye(3), 1e3),
    Entry("Gr52", Grassmann(5, 2), 1.2, np.pi / 2),  # injectivity radius π/2
    Entry("S2xR2", Product(Sphere(2), Euclidean(2)), 2.5, np.pi),
    Entry("SE3", SpecialEuclidean(3), 2.5, np.pi),
)
ENTRIES = {entry.name: entry for entry in MANIFOLDS}
DEGREES = (2, 3, 4, 5)

#: Time frames ``t = offset + scale·τ`` of the gradient checks (τ from 0, steps ~1).
FRAMES: tuple[tuple[float, float], ...] = (
    (1.0, 0.0),
    (1.0, 1e6),
    (1.0, 1e12),
    (1e-3, 0.0),
    (1e6, 0.0),
    (1e-3, 5.0),
    (1.0 / 24.0, 0.0),
)
UNIT_FRAME = ((1.0, 0.0),)
#: ``(a, b)`` of the time changes ``t -> a t + b``.
TIME_CHANGES: tuple[tuple[float, float], ...] = (
    (1.0, 1e12),
    (1e6, 0.0),
    (1e-3, 5.0),
    (1.0 / 24.0, 0.0),
)
#: Discretisations of the acceleration the checks draw from: ``None`` is the default rule
#: (Gauss stencils in every segment, :mod:`casteljau.discretisation`), a number ``N`` the
#: paper's uniform grid of ``N`` samples.
SMALL_SAMPLES = (None, 101, 201, 401, 1601)
#: Panels per segment of the default rule, drawn when a problem uses it.
PANELS = (1, 2)
LARGE_SAMPLES = (10001, 30001)


def case_rng(*key: object) -> np.random.Generator:
    """A generator seeded by a case's key (names and numbers): repeatable, independent."""
    words = [sum((i + 1) * ord(c) for i, c in enumerate(str(k))) for k in key]
    return np.random.default_rng(words)


# -- random problems -----------------------------------------------------------------


def unit_tangent(M: Manifold, x: Array, rng: np.random.Generator, count: int = 0) -> Array:
    """Random unit tangent vectors at the points ``x`` (batched); ``count`` > 0: that many
    at the one point ``x``."""
    if count:
        x = np.broadcast_to(x, (count, *np.shape(x)))
    v = M.random_tangent(x, rng)
    return v / M.expand(M.norm(x, v))


def random_walk(entry: Entry, rng: np.random.Generator, m: int, lo: float, hi: float) -> Array:
    """``m`` points, consecutive ones a geodesic step drawn from ``[lo, hi]`` apart, all
    within ``entry.radius`` of ``entry.origin`` (a step is redrawn until it lands there,
    or the nearest of 30 tries is kept)."""
    M = entry.manifold
    points = [M.random_point(rng)]
    for step in rng.uniform(lo, hi, m - 1):
        x = points[-1]
        tries = M.exp(np.broadcast_to(x, (30, *x.shape)), step * unit_tangent(M, x, rng, 30))
        if np.isfinite(entry.radius):
            d = M.dist(entry.origin, tries)
            inside = np.flatnonzero(d <= entry.radius)
            points.append(tries[inside[0] if inside.size else np.argmin(d)])
        else:
            points.append(tries[0])
    return np.stack(points)


def dyadic_times(rng: np.random.Generator, m: int, uneven: bool = True) -> Array:
    """Times ``0 = τ_0 < … < τ_{m-1}``: multiples of 1/64, steps in [1/4, 2] when uneven.

    Dyadic times stay exact after an offset as large as 1e12, so a shifted problem
    is the same problem, not a rounded one.
    """
    steps = rng.integers(16, 129, m - 1) / 64.0 if uneven else np.ones(m - 1)
    return np.concatenate([[0.0], np.cumsum(steps)])


@dataclass
class Spec:
    """How one random problem was drawn (printed with any failure)."""

    m: int
    degree: int
    lam: float  # before the division by scale³
    samples: int | None  # None: the default rule (Gauss stencils in every segment)
    scale: float
    offset: float
    uneven: bool
    segments: int | None  # None: one segment between consecutive data
    steps: tuple[float, float]  # range of the geodesic steps between data
    panels: int | None = None  # panels per segment of the default rule (None: its default)

    def __str__(self) -> str:
        knots = "data" if self.segments is None else f"{self.segments} equal"
        rule = rule_name(self.samples, self.panels)
        return (
            f"m={self.m} K={self.degree} λ={self.lam:g}/scale³ {rule} "
            f"t={self.offset:g}+{self.scale:g}·τ {'uneven' if self.uneven else 'even'} "
            f"knots={knots} steps {self.steps[0]:.2f}-{self.steps[1]:.2f}"
        )


def draw_spec(
    entry: Entry,
    rng: np.random.Generator,
    degree: int,
    samples: Sequence[int | None] = SMALL_SAMPLES,
    frames: Sequence[tuple[float, float]] = FRAMES,
    hard: bool = False,
) -> Spec:
    """A random problem shape: data count, λ, discretisation, time frame, knots, step range.

    ``hard``: the longest chain of segments (8 data, one segment between neighbours),
    uneven times and the largest steps -- where errors along the C¹ chain build up.
    """
    m = 8 if hard else int(rng.integers(2, 9))
    interpolate = rng.random() < 0.25
    segments = None
    if not hard and not interpolate and m >= 4 and rng.random() < 0.3:
        segments = int(rng.integers(1, m - 1))  # data between the knots
    n_segments = m - 1 if segments is None else segments
    scale, offset = frames[rng.integers(len(frames))]
    lam = np.inf if interpolate else float(rng.choice([0.1, 1.0, 10.0, 100.0]))
    size = samples[rng.integers(len(samples))]
    panels = None
    if size is None:  # the default rule
        panels = int(rng.choice(PANELS))
    else:
        size = max(int(size), degree * n_segments + 1)
    return Spec(
        m=m,
        degree=degree,
        lam=lam,
        samples=size,
        scale=scale,
        offset=offset,
        uneven=hard or bool(rng.random() < 0.75),
        segments=segments,
        steps=(0.1, entry.max_step * (1.0 if hard else float(rng.choice([0.4, 0.7, 1.0])))),
        panels=panels,
    )


def rule_name(samples: int | None, panels: int | None) -> str:
    """``N=…`` for the paper's grid, ``gauss×panels`` for the default rule."""
    return f"N={samples}" if samples is not None else f"gauss×{panels or 1}"


def build_problem(entry: Entry, spec: Spec, rng: np.random.Generator) -> FittingProblem:
    """The problem of ``spec``: data a random walk, times ``offset + scale·τ``, λ/scale³."""
    data = random_walk(entry, rng, spec.m, *spec.steps)
    t = spec.offset + spec.scale * dyadic_times(rng, spec.m, spec.uneven)
    return FittingProblem(  # (uneven segments no longer warn: nothing to silence)
        entry.manifold,
        data,
        t,
        lam=spec.lam / spec.scale**3,
        degree=spec.degree,
        samples=spec.samples,
        segments=spec.segments,
        panels=spec.panels,
    )


def length_scale(problem: FittingProblem, x: Array) -> float:
    """Median distance between neighbouring control points, within [1e-3, 1]."""
    control = problem.control_points(x)
    d = problem.base.dist(control[:, :-1], control[:, 1:])
    return float(np.clip(np.median(d), 1e-3, 1.0))


def admissible(entry: Entry, problem: FittingProblem, x: Array) -> bool:
    """Whether the cost is smooth near ``x`` and representable: neighbouring control
    points well inside the injectivity radius, coordinates within
    ``entry.max_coordinate``, and the cost finite (no breakdown)."""
    try:
        control = problem.control_points(x)
        if not np.max(np.abs(control)) <= entry.max_coordinate:
            return False
        if np.isfinite(entry.injectivity):
            d = problem.base.dist(control[:, :-1], control[:, 1:])
            if not np.all(d < 0.8 * entry.injectivity):
                return False
        return bool(np.isfinite(problem.cost(x)))
    except (ValueError, FloatingPointError):
        return False


def perturbed(problem: FittingProblem, x: Array, rng: np.random.Generator, size: float) -> Array:
    """``x`` moved by a random tangent of norm ``size`` at every free point."""
    return problem.base.exp(x, size * unit_tangent(problem.base, x, rng))


def optimised(
    problem: FittingProblem, rng: np.random.Generator, size: float, max_iterations: int = 10
) -> Array:
    """Near the optimum of a neighbouring problem (``max_iterations`` solver steps): the
    data moved by ``size``, λ halved (for a finite λ), the same discretisation (on the
    paper's grid at most 101 samples: cheaper, and the curve is as smooth).

    Free points of the same layout, so a point of ``problem`` too: a smooth curve close
    to its optimum, where the gradient is small but well above rounding (at
    ``problem``'s own optimum every difference would be noise).
    """
    M = problem.base
    data = M.exp(problem.data, size * unit_tangent(M, problem.data, rng))
    samples = problem.samples  # None: the default rule, with the problem's panels
    if samples is not None:
        samples = max(min(samples, 101), problem.degree * problem.layout.n_segments + 1)
    near = FittingProblem(
        M,
        data,
        problem.t,
        lam=problem.lam if problem.interpolation else 0.5 * problem.lam,
        degree=problem.degree,
        samples=samples,
        knots=problem.knots,
        weights=problem.weights,
        panels=problem.panels,
    )
    return minimize(near, near.initial_point(), max_iterations=max_iterations).x


def draw_admissible(
    entry: Entry,
    rng: np.random.Generator,
    degree: int,
    samples: Sequence[int | None],
    frames: Sequence[tuple[float, float]],
    tally: Tally,
    hard: bool = False,
) -> tuple[Spec, FittingProblem, Array]:
    """A random problem and its perturbed initial point, where the cost is smooth.

    Problems whose control points come near the cut locus are drawn again (counted in
    ``tally.rejected``): there the cost is not smooth, and no derivative is defined.
    """
    for attempt in range(50):
        # a hard shape may keep reaching the cut locus (long C¹ chains of degree 2 on
        # spheres and rotations): then draw ordinary ones
        spec = draw_spec(entry, rng, degree, samples, frames, hard and attempt < 20)
        problem = build_problem(entry, spec, rng)
        try:
            x = perturbed(problem, problem.initial_point(), rng, 0.04 * spec.steps[1])
        except ValueError:
            x = None
        if x is not None and admissible(entry, problem, x):
            return spec, problem, x
        tally.rejected += 1
    raise RuntimeError(f"{entry}, degree {degree}: no admissible problem in 50 draws")


# -- the gradient check ----------------------------------------------------------------


@dataclass
class GradientCheck:
    """One directional-derivative check, and the tangency of the same gradient."""

    error: float  # relative error of the analytic derivative against the reference
    noisy: bool  # the two differences disagree at every step tried: not counted
    analytic: float
    reference: float  # Richardson extrapolation of the two differences
    disagreement: float  # relative |D(ε) - D(ε/2)|
    eps: float  # the step ε used
    off_tangent: float  # see off_tangent()
    gradient_noise: float = 0.0  # relative change of the analytic derivative under rounding

    @property
    def tangent(self) -> bool:
        return self.off_tangent <= TANGENCY_TOLERANCE

    @property
    def failed(self) -> bool:
        return not self.tangent or (not self.noisy and self.error > GRADIENT_TOLERANCE)


def off_tangent(M: Manifold, x: Array, v: Array) -> float:
    """Relative size of the part of ``v`` off the tangent spaces at ``x``.

    ``|v - P_x v| / |v|`` in ambient coordinates, divided by ``1 + max|x|²`` (the
    rounding of the projection itself grows with the coordinates, e.g. far out on Hⁿ).
    """
    x, v = np.asarray(x, dtype=float), np.asarray(v, dtype=float)
    size = max(float(np.linalg.norm(v)), TINY)
    grow = 1.0 + float(np.max(np.abs(x))) ** 2
    return float(np.linalg.norm(v - M.to_tangent(x, v))) / size / grow


def gradient_check(
    problem: FittingProblem,
    x: Array,
    rng: np.random.Generator,
    eps: float | None = None,
    gradient: Callable[[Array], Array] | None = None,
) -> GradientCheck:
    r"""Check ``problem.gradient`` (or ``gradient``) at ``x`` along a random unit tangent ξ.

    With :math:`f(s) = F(\exp_x s\xi)`, the central difference of fourth order
    :math:`D(h) = (8(f(h) - f(-h)) - (f(2h) - f(-2h)))/12h` (truncation error
    :math:`ch^4`; second-order differences at any step where rounding is small have
    truncation errors above the tolerance on the longer curves) is taken at ``h = ε``
    and ``ε/2`` (six costs: ``±ε/2, ±ε, ±2ε``).  The two *agree* when
    :math:`|D(\varepsilon) - D(\varepsilon/2)|` is at most :data:`AGREEMENT_TOLERANCE`
    relative to the reference :math:`(16D(\varepsilon/2) - D(\varepsilon))/15`, which is
    then good to better than that, a tenth of :data:`GRADIENT_TOLERANCE`.  Unless
    ``eps`` is given, ε is :data:`DIFFERENCE_STEP` times :func:`length_scale`, then 3,
    10 and 1/10 times that while the two disagree; the check is noisy when they never
    agree.  Errors are relative to ``max(|reference|, 1e-3 ‖grad‖)`` (a direction
    nearly orthogonal to the gradient makes no tiny denominator).
    """
    M = problem.manifold
    base = DIFFERENCE_STEP * length_scale(problem, x)
    steps = [base, 3 * base, 10 * base, 0.1 * base] if eps is None else [eps]
    xi = M.random_tangent(x, rng)
    xi = xi / M.norm(x, xi)
    grad = problem.gradient(x) if gradient is None else gradient(x)
    analytic = float(M.inner(x, grad, xi))
    floor = max(1e-3 * float(M.norm(x, grad)), TINY)
    costs: dict[float, float] = {}

    def f(s: float) -> float:
        if s not in costs:
            with warnings.catch_warnings():  # overflow next to a breakdown: see below
                warnings.simplefilter("ignore", RuntimeWarning)
                costs[s] = problem.cost(M.exp(x, s * xi))
        return costs[s]

    def difference(h: float) -> float:
        return (8 * (f(h) - f(-h)) - (f(2 * h) - f(-2 * h))) / (12 * h)

    best = None
    for h in steps:
        try:
            coarse, fine = difference(h), difference(h / 2)
        except ValueError:  # breakdown next to x: no derivative to compare with
            continue
        reference = (16 * fine - coarse) / 15
        scale = max(abs(reference), floor)
        disagreement = abs(coarse - fine) / scale
        if best is None or disagreement < best[2]:
            best = (reference, scale, disagreement, h)
        if disagreement <= AGREEMENT_TOLERANCE:
            break
    reference, scale, disagreement, h = best or (np.nan, floor, np.inf, np.nan)
    # The gradient's own rounding noise, where the problem is ill-conditioned (its cost is
    # noisier than a well-conditioned evaluation's, see measured_rounding): its derivative
    # along ξ at two points a rounding step away.  Where that reaches the tolerance, no
    # check can count.
    wobble = 0.0
    if gradient is None and measured_rounding(problem, x)[2]:  # only if ill-conditioned
        nudge = 1e-10 * length_scale(problem, x)
        for _ in range(2):
            y = M.exp(x, nudge * unit_tangent(M, x, rng))
            g = problem.gradient(y)
            wobble = max(wobble, abs(float(M.inner(y, g, M.to_tangent(y, xi))) - analytic) / scale)
    return GradientCheck(
        error=abs(analytic - reference) / scale,
        noisy=bool(disagreement > AGREEMENT_TOLERANCE or wobble > GRADIENT_NOISE_TOLERANCE),
        analytic=analytic,
        reference=reference,
        disagreement=disagreement,
        eps=h,
        off_tangent=off_tangent(M, x, grad),
        gradient_noise=wobble,
    )


# -- isometries ------------------------------------------------------------------------


@dataclass
class Isometry:
    """An isometry Φ on points and its differential on stored tangent vectors (batched).

    For every isometry here the differential is one linear map applied to the stored
    tangent vector, whatever the base point.
    """

    point: Callable[[Array], Array]
    tangent: Callable[[Array], Array]
    name: str


def random_orthogonal(rng: np.random.Generator, n: int, special: bool = False) -> Array:
    """A Haar-random orthogonal ``(n, n)`` matrix (determinant +1 if ``special``)."""
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    q = q * np.sign(np.diag(r))
    if special and np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def lorentz_boost(rng: np.random.Generator, n: int) -> Array:
    """A Lorentz transformation of the hyperboloid model ``(x_0, x_1, …, x_n)``, ``x_0``
    time-like: a boost of rapidity in [0.3, 1] along a random spatial direction, then a
    random rotation of the spatial coordinates."""
    phi = rng.uniform(0.3, 1.0)
    u = rng.standard_normal(n)
    u /= np.linalg.norm(u)
    boost = np.eye(n + 1)
    boost[0, 0] = np.cosh(phi)
    boost[0, 1:] = boost[1:, 0] = np.sinh(phi) * u
    boost[1:, 1:] += (np.cosh(phi) - 1.0) * np.outer(u, u)
    rotation = np.eye(n + 1)
    rotation[1:, 1:] = random_orthogonal(rng, n)
    return rotation @ boost


def random_isometry(M: Manifold, rng: np.random.Generator) -> Isometry:
    """A random isometry of ``M``; on products, one per factor."""
    if isinstance(M, Product):  # also SpecialEuclidean: rotation part and translation part
        parts = [random_isometry(f, rng) for f in M.factors]

        def point(x: Array) -> Array:
            return M.join([p.point(xi) for p, xi in zip(parts, M.split(x), strict=True)])

        def tangent(v: Array) -> Array:
            return M.join([p.tangent(vi) for p, vi in zip(parts, M.split(v), strict=True)])

        return Isometry(point, tangent, " × ".join(p.name for p in parts))
    if isinstance(M, Euclidean):
        n = M.point_shape[-1]
        q, b = random_orthogonal(rng, n), rng.standard_normal(n)
        return Isometry(lambda x: x @ q.T + b, lambda v: v @ q.T, "rigid motion x -> Qx + b")
    if isinstance(M, Sphere):
        q = random_orthogonal(rng, M.point_shape[0])
        return Isometry(lambda x: x @ q.T, lambda v: v @ q.T, "x -> Qx")
    if isinstance(M, Rotations):
        # R -> Q₁ R Q₂ (the metric is bi-invariant); tangents are left-trivialised, Ω for
        # RΩ, and Q₁ R Ω Q₂ = (Q₁ R Q₂)(Q₂ᵀ Ω Q₂)
        q1, q2 = (random_orthogonal(rng, M.n, special=True) for _ in range(2))
        return Isometry(lambda r: q1 @ r @ q2, lambda w: q2.T @ w @ q2, "R -> Q₁RQ₂")
    if isinstance(M, Hyperbolic):
        lorentz = lorentz_boost(rng, M.n)
        return Isometry(lambda x: x @ lorentz.T, lambda v: v @ lorentz.T, "Lorentz boost")
    if isinstance(M, SPD):
        a = (
            random_orthogonal(rng, M.n)
            @ np.diag(np.exp(rng.uniform(-0.5, 0.5, M.n)))
            @ random_orthogonal(rng, M.n)
        )
        return Isometry(lambda x: a @ x @ a.T, lambda v: a @ v @ a.T, "X -> AXAᵀ")
    if isinstance(M, Grassmann):
        q = random_orthogonal(rng, M.n)
        return Isometry(lambda y: q @ y, lambda v: q @ v, "Y -> QY")
    raise NotImplementedError(f"no isometry for {M!r}")


def cost_rounding(problem: FittingProblem, x: Array) -> float:
    r"""The relative rounding error to expect in ``F(x)``: ``2εX·sqrt(Σ ω_j² r_j²)/F``.

    The acceleration is a weighted sum of squared second differences,
    :math:`A = \sum_j \omega_j r_j^2` over stencils :math:`(s_j - \delta_j, s_j, s_j +
    \delta_j)` with residuals :math:`r_j = d(\operatorname{mid}(B(s_j - \delta_j), B(s_j +
    \delta_j)), B(s_j))` (:mod:`casteljau.discretisation`; on the paper's grid
    :math:`\omega_j = 1/\Delta s^3`, per segment :math:`\omega_j = h c_k/\delta^4`).  Every
    ``r_j`` (of order δ²) is a difference of curve points whose coordinates, of size
    ``X``, carry rounding errors of order ``εX``, so it carries an absolute error of about
    ``εX``; then :math:`\delta A = 2\sum_j \omega_j r_j\,\delta r_j`, errors of random sign
    adding in quadrature, is about :math:`2\varepsilon X\sqrt{\sum_j \omega_j^2 r_j^2}`, in
    any implementation that evaluates points and then differences them.  On the grid this
    is the former estimate :math:`2\varepsilon X/\|r\|` of the relative error of ``A``
    (:math:`\|r\|^2 = \sum_j r_j^2 = A\Delta s^3`); with uneven weights (short segments
    weigh :math:`h^{-3}`) the stencils with the largest :math:`\omega_j r_j` dominate.
    The residuals are computed here from the curve at the rule's times; the relative error
    of ``F`` is that of ``A`` times ``A/F``.  It is about 1e-9 for a short, nearly
    straight curve at 30001 samples.
    """
    M, rule = problem.base, problem.rule
    size = 1.0 + float(np.max(np.abs(problem.control_points(x))))
    points = problem.curve(x)._evaluate(rule.times)  # times relative to the origin
    mid = M.geodesic(points[rule.left], points[rule.right], 0.5)
    residual = M.dist(mid, points[rule.centre])
    # sqrt(Σ ω_j² r_j²): the stencils' rounding errors added in quadrature (see above)
    spread = float(np.sqrt(np.sum((rule.weight * residual) ** 2)))
    acc, data_term = problem.parts(x)
    return 2 * EPS * size * spread / max(acc + data_term, TINY)


@dataclass
class IsometryCheck:
    cost_error: float  # |F'(Φx) - F(x)| / |F(x)|
    gradient_error: float  # |grad F'(Φx) - dΦ grad F(x)| / |grad F(x)|, tangent parts
    off_tangent: float  # the larger off_tangent() of the two gradients
    name: str
    cost_tolerance: float = ISOMETRY_COST_TOLERANCE
    gradient_tolerance: float = ISOMETRY_GRADIENT_TOLERANCE

    @property
    def failed(self) -> bool:
        return (
            self.cost_error > self.cost_tolerance
            or self.gradient_error > self.gradient_tolerance
            or self.off_tangent > TANGENCY_TOLERANCE
        )


def moved_problem(problem: FittingProblem, phi: Isometry) -> FittingProblem:
    """The same problem with its data moved by ``phi``."""
    return FittingProblem(
        problem.base,
        phi.point(problem.data),
        problem.t,
        lam=problem.lam,
        degree=problem.degree,
        samples=problem.samples,
        knots=problem.knots,
        weights=problem.weights,
        panels=problem.panels,
    )


def isometry_check(problem: FittingProblem, x: Array, phi: Isometry) -> IsometryCheck:
    """Cost and gradient of the moved problem at the moved point against the original's.

    The gradients are compared through their tangent parts (a part off the tangent space
    has no meaningful norm, e.g. a time-like one on Hⁿ) and must be tangent themselves.
    """
    M = problem.manifold
    y = phi.point(x)
    cost, grad = problem.cost_and_gradient(x)
    moved = moved_problem(problem, phi)
    moved_cost, moved_grad = moved.cost_and_gradient(y)
    difference = M.to_tangent(y, moved_grad - phi.tangent(grad))
    # each side is resolved only to its own rounding (the moved one may sit farther out)
    (cost_x, grad_x, ill_x), (cost_y, grad_y, ill_y) = (
        measured_rounding(problem, x),
        measured_rounding(moved, y),
    )
    cost_noise = max(cost_rounding(problem, x), cost_rounding(moved, y), cost_x, cost_y)
    gradient_noise = max(grad_x, grad_y) if (ill_x or ill_y) else 0.0
    return IsometryCheck(
        cost_error=abs(moved_cost - cost) / max(abs(cost), TINY),
        gradient_error=float(M.norm(y, difference))
        / max(float(M.norm(x, M.to_tangent(x, grad))), TINY),
        off_tangent=max(off_tangent(M, x, grad), off_tangent(M, y, moved_grad)),
        name=phi.name,
        cost_tolerance=max(ISOMETRY_COST_TOLERANCE, 10 * cost_noise),
        gradient_tolerance=max(ISOMETRY_GRADIENT_TOLERANCE, 10 * gradient_noise),
    )


def measured_rounding(problem: FittingProblem, x: Array) -> tuple[float, float, bool]:
    """The cost's and the gradient's relative rounding noise at ``x``, measured, and
    whether the problem is ill-conditioned there.

    With ``x±`` a rounding step (1e-10 of the length scale) either way along a random
    tangent: the cost noise is :math:`|F(x_+) + F(x_-) - 2F(x)|/2|F|` (first order cancels),
    the gradient's the larger relative change of the gradient.  The problem is
    *ill-conditioned* where the measured cost noise is over 10 times what
    :func:`cost_rounding` expects of a well-conditioned evaluation -- e.g. a degree-2 chain
    far out on Hⁿ, where the hyperboloid's coordinates lose digits and the chain amplifies
    them.  Only there may a check allow for the gradient's noise: a gradient noisier than
    its cost (as the acceleration's was at many samples) is a defect, not conditioning.
    """
    M = problem.manifold
    rng = np.random.default_rng(0)
    cost, grad = problem.cost_and_gradient(x)
    scale = max(float(M.norm(x, M.to_tangent(x, grad))), TINY)
    step = 1e-10 * length_scale(problem, x) * unit_tangent(M, x, rng)
    (plus, grad_plus), (minus, grad_minus) = (
        problem.cost_and_gradient(M.exp(x, sign * step)) for sign in (1.0, -1.0)
    )
    cost_noise = abs(plus + minus - 2 * cost) / (2 * max(abs(cost), TINY))
    gradient_noise = max(
        float(M.norm(y, M.to_tangent(y, g - grad))) / scale
        for y, g in ((M.exp(x, step), grad_plus), (M.exp(x, -step), grad_minus))
    )
    ill = cost_noise > 10 * max(cost_rounding(problem, x), EPS)
    return cost_noise, gradient_noise, ill


# -- time changes ------------------------------------------------------------------------


@dataclass
class TimeChangeCheck:
    distance: float  # largest distance of corresponding curve points / data spread
    cost_error: float  # |a³ F' - F| / F
    converged: tuple[bool, bool]
    reasons: tuple[str, str]
    iterations: tuple[int, int]

    @property
    def failed(self) -> bool:
        return (
            self.distance > TIME_CHANGE_DISTANCE_TOLERANCE
            or self.cost_error > TIME_CHANGE_COST_TOLERANCE
            or not all(self.converged)
        )

    def __str__(self) -> str:
        return (
            f"distance {self.distance:.2e}, cost error {self.cost_error:.2e}, converged "
            f"{self.converged[0]}/{self.converged[1]} after {self.iterations[0]}/"
            f"{self.iterations[1]} iterations ({self.reasons[0]!r} / {self.reasons[1]!r})"
        )


@dataclass
class TimeChangeProblem:
    data: Array
    tau: Array  # dyadic times from 0
    lam: float
    degree: int
    samples: int | None  # None: the default rule (Gauss stencils in every segment)

    def __str__(self) -> str:
        rule = rule_name(self.samples, None)
        return f"m={len(self.tau)} K={self.degree} λ={self.lam:g} {rule}"


def time_change_problem(entry: Entry, rng: np.random.Generator, degree: int) -> TimeChangeProblem:
    """3-5 data, steps up to half the manifold's largest, dyadic uneven times, λ ≤ ∞, and
    the default discretisation or the paper's grid (even odds).

    Shorter steps than the gradient checks use: a fit is to end at a smooth optimum,
    away from the cut locus (convergence there is another matter).
    """
    m = int(rng.integers(3, 6))
    data = random_walk(entry, rng, m, 0.1, 0.5 * entry.max_step)
    tau = dyadic_times(rng, m)
    lam = float(rng.choice([1.0, 10.0, 100.0, np.inf]))
    samples = None if rng.random() < 0.5 else max(101, 10 * degree * (m - 1) + 1)
    return TimeChangeProblem(data=data, tau=tau, lam=lam, degree=degree, samples=samples)


def time_change_check(
    entry: Entry, case: TimeChangeProblem, a: float, b: float, lam_power: float = 3.0
) -> TimeChangeCheck:
    """Fit at times τ and at ``aτ + b`` with ``λ/a³``; compare the curves, the costs and
    the convergence reports.  ``lam_power`` is the exponent of ``a`` in the scaled λ (3
    is right; any other makes a different problem, which shows the check can fail)."""
    M, data, tau = entry.manifold, case.data, case.tau
    ref = fit(M, data, tau, lam=case.lam, degree=case.degree, samples=case.samples)
    moved = fit(
        M,
        data,
        a * tau + b,
        lam=case.lam / a**lam_power,
        degree=case.degree,
        samples=case.samples,
    )
    # dyadic evaluation times (exact after the shift): the data times and midpoints
    s = np.sort(np.concatenate([tau, 0.5 * (tau[:-1] + tau[1:])]))
    spread = float(np.max(M.dist(data[:, None], data[None, :])))
    distance = float(np.max(M.dist(ref.curve(s), moved.curve(a * s + b)))) / spread
    return TimeChangeCheck(
        distance=distance,
        cost_error=abs(moved.cost * a**3 - ref.cost) / max(abs(ref.cost), TINY),
        converged=(bool(ref.converged), bool(moved.converged)),
        reasons=(str(ref.reason), str(moved.reason)),
        iterations=(int(ref.iterations), int(moved.iterations)),
    )


# -- running cases and counting -----------------------------------------------------------


@dataclass
class Tally:
    """Counts of one case (a manifold and a degree) over many problems."""

    checks: int = 0  # counted checks (not noisy)
    noisy: int = 0  # gradient checks whose differences disagreed: not counted
    failures: int = 0
    off_tangent: int = 0  # gradients off the tangent spaces (also failures)
    not_converged: int = 0  # time changes: fits reporting no convergence (also failures)
    rejected: int = 0  # problems redrawn: control points near the cut locus
    worst: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def record(self, failed: bool, note: str, counted: bool = True, **errors: float) -> None:
        """One check: its errors update the worst values; failures keep their note."""
        if counted:
            self.checks += 1
        else:
            self.noisy += 1
        for name, value in errors.items():
            self.worst[name] = max(self.worst.get(name, 0.0), value)
        if failed:
            self.failures += 1
            self.notes.append(note)

    def merge(self, other: Tally) -> None:
        for name in ("checks", "noisy", "failures", "off_tangent", "not_converged", "rejected"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        for name, value in other.worst.items():
            self.worst[name] = max(self.worst.get(name, 0.0), value)
        self.notes.extend(other.notes)

    def summary(self, limit: int = 5) -> str:
        worst = ", ".join(f"worst {k} {v:.2e}" for k, v in self.worst.items())
        head = (
            f"{self.failures} failures in {self.checks} checks (noisy {self.noisy}, off "
            f"tangent {self.off_tangent}, not converged {self.not_converged}, rejected "
            f"{self.rejected}); {worst}"
        )
        more = [f"  … and {len(self.notes) - limit} more"] if len(self.notes) > limit else []
        return "\n".join([head, *self.notes[:limit], *more])


def sample_schedule(
    rng: np.random.Generator, samples: Sequence[int | None], problems: int
) -> list[int | None]:
    """The discretisation per problem: the first (the hard one: long, so costly already)
    gets the cheapest -- the default rule (``None``, a few stencils per segment) if it is
    among ``samples``, else the fewest samples -- and the others every remaining size once,
    in random order, before any twice.  The default rule, the library's, is among the
    remaining ones as well: it is not only tried on the hard shape."""
    default = [None] if any(n is None for n in samples) else []
    sizes = default + sorted(int(n) for n in samples if n is not None)
    remaining = default + sizes[1:] if default else sizes[1:]
    rest = [remaining[int(i)] for i in rng.permutation(len(remaining))] if remaining else sizes
    return [sizes[0]] + [rest[k % len(rest)] for k in range(problems - 1)]


def run_gradient_case(
    entry: Entry,
    degree: int,
    problems: int,
    seed: int = 0,
    samples: Sequence[int | None] = SMALL_SAMPLES,
    frames: Sequence[tuple[float, float]] = FRAMES,
    optimised_share: float = 0.3,
    hard_first: bool = True,
) -> Tally:
    """Gradient checks on ``problems`` random problems of one manifold and degree, at the
    perturbed initial point and, for a share of them, at a neighbour's optimum.  The
    first problem is a hard one (:func:`draw_spec`) if ``hard_first``."""
    rng = case_rng("gradient", entry, degree, seed, *samples)
    schedule = sample_schedule(rng, samples, problems)
    tally = Tally()
    for k in range(problems):
        spec, problem, x = draw_admissible(
            entry, rng, degree, (schedule[k],), frames, tally, hard_first and k == 0
        )
        points = [("initial", x)]
        if rng.random() < optimised_share:
            try:
                y = optimised(problem, rng, 0.05 * spec.steps[1])
            except ValueError:
                y = None
            if y is not None and admissible(entry, problem, y):
                points.append(("optimised", y))
        for where, point in points:
            try:
                check = gradient_check(problem, point, rng)
            except ValueError as err:  # the cost is finite here: the gradient must be too
                tally.record(True, f"  problem {k} ({where}): {spec}: {err}")
                continue
            tally.off_tangent += not check.tangent
            errors = {"off-tangent": check.off_tangent}
            if not check.noisy:
                errors["error"] = check.error
            tally.record(
                check.failed,
                f"  problem {k} ({where}): {spec}: error {check.error:.2e} (analytic "
                f"{check.analytic:.6g}, differences {check.reference:.6g}"
                f"{', noisy' if check.noisy else ''}), off tangent {check.off_tangent:.1e}",
                counted=not check.noisy,
                **errors,
            )
    return tally


def run_isometry_case(
    entry: Entry,
    degree: int,
    problems: int,
    seed: int = 0,
    samples: Sequence[int | None] = SMALL_SAMPLES,
    hard_first: bool = True,
) -> Tally:
    """Isometry checks on ``problems`` random problems (unit time frame), the first a
    hard one if ``hard_first``."""
    rng = case_rng("isometry", entry, degree, seed, *samples)
    schedule = sample_schedule(rng, samples, problems)
    tally = Tally()
    for k in range(problems):
        spec, problem, x = draw_admissible(
            entry, rng, degree, (schedule[k],), UNIT_FRAME, tally, hard_first and k == 0
        )
        phi = random_isometry(entry.manifold, rng)
        try:
            check = isometry_check(problem, x, phi)
        except ValueError as err:  # the original's cost is finite: the moved one's must be
            tally.record(True, f"  problem {k}: {spec}: {phi.name}: {err}")
            continue
        tally.off_tangent += check.off_tangent > TANGENCY_TOLERANCE
        tally.record(
            check.failed,
            f"  problem {k}: {spec}: {check.name}: cost changes by {check.cost_error:.2e} "
            f"(tolerance {check.cost_tolerance:.1e}), gradient by {check.gradient_error:.2e}, "
            f"off tangent {check.off_tangent:.1e}",
            cost=check.cost_error,
            gradient=check.gradient_error,
        )
    return tally


def run_time_change_case(
    entry: Entry,
    degree: int,
    changes: Iterable[tuple[float, float]] = TIME_CHANGES,
    seed: int = 0,
) -> Tally:
    """One pair of fits per time change ``(a, b)``, each on its own random problem."""
    tally = Tally()
    for a, b in changes:
        case = time_change_problem(entry, case_rng("time", entry, degree, a, b, seed), degree)
        try:
            check = time_change_check(entry, case, a, b)
        except ValueError as err:
            tally.record(True, f"  t -> {a:g} t + {b:g}, {case}: {err}")
            continue
        tally.not_converged += not all(check.converged)
        tally.record(
            check.failed,
            f"  t -> {a:g} t + {b:g}, {case}: {check}",
            distance=check.distance,
            cost=check.cost_error,
        )
    return tally
