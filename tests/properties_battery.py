"""Random fitting problems and the property checks run on them.

Shared by ``tests/test_properties.py`` (small counts by default, a larger sweep behind
the ``sweep`` marker) and ``benchmarks/battery.py`` (a table of counts per manifold and
degree).  Every case draws from its own ``numpy.random.Generator``, seeded by the
case's name, manifold, degree and a seed number: every failure is repeatable.

The problems: data a random geodesic walk, 2 to 8 points, uneven times, times far from
0 (offsets 1e6, 1e12) and spans from 1e-3 to 1e6 (λ scaled with the span so that
acceleration and data term keep their balance), knots at the data or equally spaced with
data between them, fitting and interpolation, and both discretisations of the
acceleration: the default Gauss stencils in every segment (1 or 2 panels) and the paper's
uniform grid of 101 to 30001 samples.  Each problem is drawn in one of the regimes of
:data:`REGIMES`, on every manifold and at every degree (2 to 5): *ordinary* (steps up to
2.5, or well inside the injectivity radius where it is smaller; on Hⁿ and SPD within a
distance 4 or 5 of the origin), *far* (on Hⁿ and SPD the data 6 to 8 from the origin,
coordinates up to 1e4; on Euclidean factors 1e2 to 1e4 away; on compact manifolds steps
of 0.85 to 0.97 times the injectivity radius), *long* (every step from the upper 40 % of
0.9 times the injectivity radius, of 5 on Hⁿ and SPD), *unequal* (neighbouring segments'
lengths in ratios 2.5 to 4, alternately), and *extreme* (all three).  Problem ``k`` of a
case is drawn from its own generator (:func:`gradient_problem`): ``python
tests/properties_battery.py MANIFOLD DEGREE SEED K`` shows any one point by point.

Three properties of :class:`casteljau.FittingProblem` and :func:`casteljau.fit`:

* **gradient** -- the directional derivative :math:`\\langle\\operatorname{grad}F, \\xi\\rangle`
  against central differences of ``cost`` along :math:`s \\mapsto \\exp_x(s\\xi)` at two
  steps ε and ε/2 (:func:`gradient_check`), ξ a random unit tangent of the power manifold
  of free points, and control point by control point (:func:`pointwise_check`): ξ a
  random unit tangent at one free point, zero at the others, the worst point reported.
  Where the two differences disagree, or the analytic derivative itself moves under
  rounding (an ill-conditioned problem), the check is unresolved; it is *noisy* and not
  counted if its error is within ten times that noise, and fails otherwise -- noise
  excuses errors of its own size only, and the gradient's own noise only as far as the
  cost's noise explains it (:func:`_decide`).  Counted checks fail when the relative
  error exceeds :data:`GRADIENT_TOLERANCE`.  The gradient must also be tangent
  (:func:`off_tangent`).  Checked at the perturbed initial point and, for some problems,
  at the optimum of a neighbouring problem (:func:`optimised`).
* **isometry** -- moving the data and the free points by an isometry Φ leaves the cost
  unchanged and moves the gradient by the differential of Φ (:func:`isometry_check`).
* **time change** -- with :math:`t' = at + b` and :math:`\\lambda' = \\lambda/a^3`,
  :math:`A' = A/a^3` and :math:`F' = F/a^3` on the same curves, so the two fits are one
  curve, their costs agree after scaling, and both report convergence
  (:func:`time_change_check`); the regimes as far as a fit to a smooth optimum allows
  (:func:`time_change_problem`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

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
    # The regimes beyond (see REGIMES): the largest step of the long steps (drawn from
    # its upper 40 %); on compact manifolds the steps of the far regime, approaching the
    # injectivity radius; on Hⁿ, SPD and Euclidean factors the distance from the origin
    # of the far regime's first datum (on Hⁿ and SPD its upper end is the far radius),
    # and the largest coordinate there.
    long_step: float = 2.5
    far_steps: tuple[float, float] | None = None
    far_distance: tuple[float, float] | None = None
    far_coordinate: float = np.inf

    def __str__(self) -> str:
        return self.name


_PI = np.pi
_COMPACT = {"long_step": 0.9 * _PI, "far_steps": (0.85 * _PI, 0.97 * _PI)}
_FLAT_FAR = (1e2, 1e4)  # Euclidean factors: translated this far from the origin
_HADAMARD = {"long_step": 5.0, "far_distance": (6.0, 8.0), "far_coordinate": 1e4}

MANIFOLDS: tuple[Entry, ...] = (
    Entry("R3", Euclidean(3), 2.5, np.inf, long_step=10.0, far_distance=_FLAT_FAR),
    Entry("S2", Sphere(2), 2.5, _PI, **_COMPACT),
    Entry("S5", Sphere(5), 2.5, _PI, **_COMPACT),
    Entry("SO3", Rotations(3), 2.5, _PI, **_COMPACT),
    Entry("SO4", Rotations(4), 2.5, _PI, **_COMPACT),
    Entry("H2", Hyperbolic(2), 2.5, np.inf, 4.0, np.eye(3)[0], 1e3, **_HADAMARD),
    Entry("H5", Hyperbolic(5), 2.5, np.inf, 4.0, np.eye(6)[0], 1e3, **_HADAMARD),
    Entry("SPD3", SPD(3), 2.5, np.inf, 5.0, np.eye(3), 1e3, **_HADAMARD),
    Entry(  # injectivity radius π/2
        "Gr52",
        Grassmann(5, 2),
        1.2,
        _PI / 2,
        long_step=0.9 * _PI / 2,
        far_steps=(0.85 * _PI / 2, 0.97 * _PI / 2),
    ),
    Entry("S2xR2", Product(Sphere(2), Euclidean(2)), 2.5, _PI, **_COMPACT, far_distance=_FLAT_FAR),
    Entry("SE3", SpecialEuclidean(3), 2.5, _PI, **_COMPACT, far_distance=_FLAT_FAR),
)
ENTRIES = {entry.name: entry for entry in MANIFOLDS}
DEGREES = (2, 3, 4, 5)

#: The regimes of the data a problem is drawn in (every manifold, every degree):
#:
#: * ``ordinary`` -- steps up to ``max_step`` within ``radius`` of the origin;
#: * ``far`` -- on Hⁿ and SPD the first datum 6 to 8 from the origin and all within 8
#:   (coordinates up to cosh 8 ≈ 1.5e3 and beyond), on Euclidean factors translated
#:   1e2 to 1e4 away; on compact manifolds (and factors) steps of 0.85 to 0.97 times the
#:   injectivity radius, neighbouring data all but antipodal;
#: * ``long`` -- every step from the upper 40 % of ``long_step`` (0.9 times the
#:   injectivity radius, 5 on Hⁿ and SPD);
#: * ``unequal`` -- knots at the data, consecutive segments' lengths in ratios 2.5 to 4
#:   (alternately longer and shorter), where the C¹ map extrapolates farthest;
#: * ``extreme`` -- all three at once.
REGIMES = ("ordinary", "far", "long", "unequal", "extreme")
#: Range of the ratio of consecutive segment lengths in the unequal regimes.
UNEQUAL_RATIO = (2.5, 4.0)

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


def far_point(M: Manifold, rng: np.random.Generator, distance: float) -> Array:
    """A random point ``distance`` from the origin of ``M`` (Hⁿ: the hyperboloid's
    vertex, SPD: the identity, ℝⁿ: 0), in a random direction; on a product every factor
    so; a random point of a compact manifold (or factor), which has no "far"."""
    if isinstance(M, Product):
        return M.join([far_point(f, rng, distance) for f in M.factors])
    if isinstance(M, Euclidean | Hyperbolic | SPD):
        if isinstance(M, Euclidean):
            origin = np.zeros(M.point_shape)
        elif isinstance(M, Hyperbolic):
            origin = np.eye(M.n + 1)[0]
        else:
            origin = np.eye(M.n)
        return M.exp(origin, distance * unit_tangent(M, origin, rng))
    return M.random_point(rng)


def random_walk(
    entry: Entry,
    rng: np.random.Generator,
    m: int,
    lo: float,
    hi: float,
    start: Array | None = None,
    radius: float | None = None,
) -> Array:
    """``m`` points from ``start`` (default: a random point), consecutive ones a geodesic
    step drawn from ``[lo, hi]`` apart, all within ``radius`` (default ``entry.radius``)
    of ``entry.origin`` (a step is redrawn until it lands there, or the nearest of 30
    tries is kept)."""
    M = entry.manifold
    radius = entry.radius if radius is None else radius
    points = [M.random_point(rng) if start is None else start]
    for step in rng.uniform(lo, hi, m - 1):
        x = points[-1]
        tries = M.exp(np.broadcast_to(x, (30, *x.shape)), step * unit_tangent(M, x, rng, 30))
        if np.isfinite(radius):
            d = M.dist(entry.origin, tries)
            inside = np.flatnonzero(d <= radius)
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


def unequal_times(rng: np.random.Generator, m: int) -> Array:
    """Dyadic times whose consecutive steps differ by ratios from :data:`UNEQUAL_RATIO`
    (after rounding to multiples of 1/64), alternately longer and shorter (the first
    either), within [1/8, 4]."""
    step = rng.integers(16, 49) / 64.0
    steps = [step]
    longer = bool(rng.random() < 0.5)
    for _ in range(m - 2):
        ratio = rng.uniform(*UNEQUAL_RATIO)
        step = step * ratio if longer else step / ratio
        step = float(np.clip(np.round(step * 64.0), 8, 256)) / 64.0
        steps.append(step)
        longer = not longer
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
    regime: str = "ordinary"  # see REGIMES
    start: float | None = None  # distance of the first datum from the origin (None: random)
    radius: float | None = None  # the data within this of the origin (None: entry.radius)
    max_coordinate: float | None = None  # None: entry.max_coordinate
    unequal: bool = False  # times from unequal_times()
    eased: bool = False  # the regime's steps replaced by ordinary ones (see draw_admissible)

    def __str__(self) -> str:
        knots = "data" if self.segments is None else f"{self.segments} equal"
        rule = rule_name(self.samples, self.panels)
        times = "unequal" if self.unequal else "uneven" if self.uneven else "even"
        start = "" if self.start is None else f" from {self.start:.3g}"
        return (
            f"[{self.regime}{' eased' if self.eased else ''}] m={self.m} K={self.degree} "
            f"λ={self.lam:g}/scale³ {rule} "
            f"t={self.offset:g}+{self.scale:g}·τ {times} "
            f"knots={knots} steps {self.steps[0]:.2f}-{self.steps[1]:.2f}{start}"
        )


def far_distance(entry: Entry, rng: np.random.Generator) -> float:
    """A distance from ``entry.far_distance``: uniform, or log-uniform where the range
    spans more than a factor 10 (Euclidean factors, 1e2 to 1e4)."""
    lo, hi = entry.far_distance
    if hi > 10 * lo:
        return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    return float(rng.uniform(lo, hi))


def draw_spec(
    entry: Entry,
    rng: np.random.Generator,
    degree: int,
    samples: Sequence[int | None] = SMALL_SAMPLES,
    frames: Sequence[tuple[float, float]] = FRAMES,
    hard: bool = False,
    regime: str = "ordinary",
    eased: bool = False,
) -> Spec:
    """A random problem shape: data count, λ, discretisation, time frame, knots, step range.

    ``hard``: the longest chain of segments (8 data, one segment between neighbours),
    uneven times and the largest steps -- where errors along the C¹ chain build up.
    ``regime``: one of :data:`REGIMES` -- far data, long steps, unequal segments or all;
    ``eased``: its steps the ordinary ones (for shapes that keep reaching the cut locus).
    """
    far = regime in ("far", "extreme")
    long = regime in ("long", "extreme")
    unequal = regime in ("unequal", "extreme")
    m = 8 if hard else int(rng.integers(3 if unequal else 2, 9))
    interpolate = rng.random() < 0.25
    segments = None
    if not hard and not interpolate and not unequal and m >= 4 and rng.random() < 0.3:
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
    steps = (0.1, entry.max_step * (1.0 if hard else float(rng.choice([0.4, 0.7, 1.0]))))
    if not eased and far and entry.far_steps is not None:  # compact: near the injectivity
        steps = entry.far_steps  # radius
    elif not eased and long:
        steps = (0.6 * entry.long_step, entry.long_step)
    start = radius = max_coordinate = None
    if far and entry.far_distance is not None:
        start = far_distance(entry, rng)
        if entry.origin is not None:  # Hⁿ, SPD: the data within the far radius
            radius = entry.far_distance[1]
        max_coordinate = entry.far_coordinate
    return Spec(
        m=m,
        degree=degree,
        lam=lam,
        samples=size,
        scale=scale,
        offset=offset,
        uneven=hard or unequal or bool(rng.random() < 0.75),
        segments=segments,
        steps=(float(steps[0]), float(steps[1])),
        panels=panels,
        regime=regime,
        start=start,
        radius=radius,
        max_coordinate=max_coordinate,
        unequal=unequal,
        eased=eased,
    )


def rule_name(samples: int | None, panels: int | None) -> str:
    """``N=…`` for the paper's grid, ``gauss×panels`` for the default rule."""
    return f"N={samples}" if samples is not None else f"gauss×{panels or 1}"


def build_problem(entry: Entry, spec: Spec, rng: np.random.Generator) -> FittingProblem:
    """The problem of ``spec``: data a random walk, times ``offset + scale·τ``, λ/scale³."""
    M = entry.manifold
    start = None if spec.start is None else far_point(M, rng, spec.start)
    data = random_walk(entry, rng, spec.m, *spec.steps, start=start, radius=spec.radius)
    tau = unequal_times(rng, spec.m) if spec.unequal else dyadic_times(rng, spec.m, spec.uneven)
    t = spec.offset + spec.scale * tau
    return FittingProblem(  # (uneven segments no longer warn: nothing to silence)
        M,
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


def admissible(entry: Entry, problem: FittingProblem, x: Array, spec: Spec | None = None) -> bool:
    """Whether the cost is smooth near ``x`` and representable: neighbouring control
    points well inside the injectivity radius, coordinates within ``spec.max_coordinate``
    (or ``entry.max_coordinate``), and the cost finite (no breakdown)."""
    limit = entry.max_coordinate
    if spec is not None and spec.max_coordinate is not None:
        limit = spec.max_coordinate
    try:
        control = problem.control_points(x)
        if not np.max(np.abs(control)) <= limit:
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
    regime: str = "ordinary",
) -> tuple[Spec, FittingProblem, Array]:
    """A random problem of ``regime`` and its perturbed initial point, where the cost is
    smooth.

    Problems whose control points come near the cut locus (or, far out, whose
    coordinates are too large) are drawn again (counted in ``tally.rejected``): there the
    cost is not smooth, and no derivative is defined.  After 20 draws a hard shape gives
    way to ordinary ones, after 35 the regime's steps to ordinary ones (degree 2 with
    segments 4 times longer than their neighbours extrapolates the C¹ chain 4 times past
    a junction: with steps near the injectivity radius every such chain crosses it).
    """
    for attempt in range(50):
        # a hard shape may keep reaching the cut locus (long C¹ chains of degree 2 on
        # spheres and rotations): then draw ordinary ones
        spec = draw_spec(
            entry, rng, degree, samples, frames, hard and attempt < 20, regime, attempt >= 35
        )
        problem = build_problem(entry, spec, rng)
        try:
            x = perturbed(problem, problem.initial_point(), rng, 0.04 * spec.steps[1])
        except ValueError:
            x = None
        if x is not None and admissible(entry, problem, x, spec):
            return spec, problem, x
        tally.rejected += 1
    raise RuntimeError(f"{entry}, degree {degree}, {regime}: no admissible problem in 50 draws")


# -- the gradient check ----------------------------------------------------------------


@dataclass
class GradientCheck:
    """One directional-derivative check, and the tangency of the same gradient."""

    error: float  # relative error of the analytic derivative against the reference
    noisy: bool  # unresolved (see below) and the error within its noise: not counted
    analytic: float
    reference: float  # Richardson extrapolation of the two differences
    disagreement: float  # relative |D(ε) - D(ε/2)|
    eps: float  # the step ε used
    off_tangent: float  # see off_tangent()
    gradient_noise: float = 0.0  # relative change of the analytic derivative under rounding
    resolution: float = 0.0  # the check's noise: see _decide()
    point: int | None = None  # the free point perturbed (None: all of them)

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


class RoundingProbe:
    """What rounding does at ``x``, measured once for all the checks made there.

    * :attr:`ill` -- whether the problem is ill-conditioned at ``x``
      (:func:`measured_rounding`); only then may a check allow for the gradient's own
      noise;
    * :attr:`nudged` -- where ill-conditioned, the gradient at two points a rounding step
      (1e-10 of the length scale) from ``x``: how much the analytic derivative along any
      ξ moves under rounding;
    * :attr:`isometric` -- the gradient of the same problem moved by two exact isometries
      that keep every coordinate's size (:func:`random_isometry` with ``orthogonal``): in
      exact arithmetic its derivative along dΦξ is the original's along ξ, so how far the
      two differ is the analytic derivative's own rounding.  A cost can be smooth to its
      rounding while the gradient's is far larger: near an optimum the gradient is small
      and its terms cancel, on short segments weighted ∝ length⁻³ (SPD(3), degree 5,
      unequal segments: up to 4.5e-5 of a check's scale, against a tolerance of 1e-5);
    * :attr:`cost_noise` -- the absolute rounding noise σ of the cost: the larger of
      :func:`cost_rounding`'s expectation and the RMS of four measured second differences
      ``(F(x+δ) + F(x-δ) - 2F(x))/√6`` along random tangents (one sample may vanish by
      chance, four seldom all do).  A central difference at step h then carries an
      error of about 2σ/h (:func:`_decide`).
    """

    def __init__(
        self,
        problem: FittingProblem,
        x: Array,
        gradient: Callable[[Array], Array] | None = None,
    ):
        self.problem, self.x = problem, x
        self.gradient = problem.gradient if gradient is None else gradient

    @cached_property
    def _measured(self) -> tuple[float, float, bool]:
        return measured_rounding(self.problem, self.x)

    @property
    def ill(self) -> bool:
        return self._measured[2]

    @cached_property
    def nudged(self) -> list[tuple[Array, Array]]:
        if not self.ill:
            return []
        M, x = self.problem.manifold, self.x
        rng = np.random.default_rng(1)
        nudge = 1e-10 * length_scale(self.problem, x)
        points = [M.exp(x, nudge * unit_tangent(M, x, rng)) for _ in range(2)]
        return [(y, self.gradient(y)) for y in points]

    @cached_property
    def isometric(self) -> list[tuple[Isometry, Array, Array]]:
        """``(Φ, Φx, grad F_Φ(Φx))`` for two isometries (none for a gradient other than the
        problem's own, which cannot be moved with it)."""
        if self.gradient != self.problem.gradient:
            return []
        rng = np.random.default_rng(3)
        moved = []
        for _ in range(2):
            try:
                phi = random_isometry(self.problem.base, rng, orthogonal=True)
            except NotImplementedError:
                return []
            y = phi.point(self.x)
            moved.append((phi, y, moved_problem(self.problem, phi).gradient(y)))
        return moved

    @cached_property
    def cost_noise(self) -> float:
        problem, x = self.problem, self.x
        M = problem.manifold
        cost = problem.cost(x)
        rng = np.random.default_rng(2)
        step = 1e-10 * length_scale(problem, x)
        seconds = []
        for _ in range(4):
            v = step * unit_tangent(M, x, rng)
            seconds.append(problem.cost(M.exp(x, v)) + problem.cost(M.exp(x, -v)) - 2 * cost)
        measured = float(np.sqrt(np.mean(np.square(seconds)) / 6.0))
        return max(measured, cost_rounding(problem, x) * abs(cost))


#: A check whose differences are unresolved still fails where its error exceeds this
#: many times its noise (:func:`_decide`): noise excuses errors of its own size only.
NOISE_MARGIN = 10.0
#: The analytic derivative's own noise (its movement under rounding) excuses an error
#: only up to this many times the noise the cost's implies for a derivative, σ/L (the
#: cost's measured noise over the length scale): a gradient much noisier than its cost
#: is a defect, not conditioning (:func:`_decide`).
WOBBLE_ALLOWANCE = 10.0


def _decide(
    error: float,
    disagreement: float,
    wobble: float,
    h: float,
    scale: float,
    length: float,
    probe: RoundingProbe,
    spread: float = 0.0,
) -> tuple[bool, float]:
    """``(noisy, resolution)`` of a check.

    *Unresolved* where the two differences disagree (beyond :data:`AGREEMENT_TOLERANCE`),
    or the analytic derivative moves under rounding (beyond
    :data:`GRADIENT_NOISE_TOLERANCE`, measured only where the cost is ill-conditioned,
    :class:`RoundingProbe`), or differs by as much between the problem and its copies
    moved by exact isometries (``spread``), or -- at steps below 1e-4 of the length
    scale, where that is possible -- the reference's expected rounding error exceeds the
    agreement tolerance (the differences then agree by chance).  An unresolved check is
    *noisy* (not counted) unless its error exceeds :data:`NOISE_MARGIN` times its
    resolution, the largest of

    * the disagreement of the two differences,
    * the reference's expected rounding error ``2σ/h`` (``σ`` the cost's measured
      noise; the Richardson combination of the differences at h and h/2 weighs the
      costs at ±h/2 by 64/45h, in all about 2.04σ/h),
    * the analytic derivative's movement under rounding, but at most
      :data:`WOBBLE_ALLOWANCE` times ``σ/L``: the noise of a derivative as noisy as the
      cost over the length scale ``L``;
    * its spread under exact isometries that keep the coordinates' sizes, in full: the
      same derivative of the same problem, computed twice more, so an error of that size
      is the evaluation's rounding, whatever the cost's noise says.  (Isometries that
      translate or rescale the coordinates are left out: rounding that grows with the
      coordinates, which centring removes on ℝⁿ, is a defect the check must still see.)

    So noise excuses errors of its own size only: a gradient off by 0.5 % where the
    differences resolve 1e-4 fails, and so does a gradient off by a factor 100 that
    also jumps by a factor 100 under rounding while the cost it differentiates is
    smooth to 1e-6.
    """
    unresolved = (
        disagreement > AGREEMENT_TOLERANCE
        or wobble > GRADIENT_NOISE_TOLERANCE
        or spread > GRADIENT_NOISE_TOLERANCE
    )
    if not unresolved and h > 1e-4 * length:  # rounding far below the agreement: see below
        return False, max(disagreement, wobble, spread)
    rounding = 2.0 * probe.cost_noise / (h * scale) if np.isfinite(h) else np.inf
    if not unresolved and rounding <= AGREEMENT_TOLERANCE:
        return False, max(disagreement, wobble, spread)
    implied = probe.cost_noise / (length * scale)
    resolution = max(disagreement, rounding, min(wobble, WOBBLE_ALLOWANCE * implied), spread)
    excused = not (error > NOISE_MARGIN * resolution)  # NaN: excused (no reference at all)
    return excused, resolution


def _directional(
    problem: FittingProblem,
    x: Array,
    xi: Array,
    grad: Array,
    floor: float,
    probe: RoundingProbe,
    eps: float | None = None,
    point: int | None = None,
) -> GradientCheck:
    """The check of :func:`gradient_check` along a given unit tangent ``xi``."""
    M = problem.manifold
    length = length_scale(problem, x)
    base = DIFFERENCE_STEP * length
    steps = [base, 3 * base, 10 * base, 0.1 * base] if eps is None else [eps]
    analytic = float(M.inner(x, grad, xi))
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
    # along ξ at two points a rounding step away.  Where that reaches the tolerance the
    # check does not count -- unless the error is beyond what noise explains (_decide).
    wobble = 0.0
    for y, g in probe.nudged:
        wobble = max(wobble, abs(float(M.inner(y, g, M.to_tangent(y, xi))) - analytic) / scale)
    # and its rounding measured exactly: the same derivative in the moved problems
    spread = 0.0
    for phi, y, g in probe.isometric:
        moved = float(M.inner(y, g, M.to_tangent(y, phi.tangent(xi))))
        spread = max(spread, abs(moved - analytic) / scale)
    error = abs(analytic - reference) / scale
    noisy, resolution = _decide(error, disagreement, wobble, h, scale, length, probe, spread)
    return GradientCheck(
        error=error,
        noisy=noisy,
        analytic=analytic,
        reference=reference,
        disagreement=disagreement,
        eps=h,
        off_tangent=off_tangent(M, x, grad),
        gradient_noise=max(wobble, spread),
        resolution=resolution,
        point=point,
    )


def gradient_check(
    problem: FittingProblem,
    x: Array,
    rng: np.random.Generator,
    eps: float | None = None,
    gradient: Callable[[Array], Array] | None = None,
    probe: RoundingProbe | None = None,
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
    agree (or the analytic derivative moves under rounding) and the error is within
    :data:`NOISE_MARGIN` times that noise (:func:`_decide`).  Errors are relative to
    ``max(|reference|, 1e-3 ‖grad‖)`` (a direction nearly orthogonal to the gradient
    makes no tiny denominator).
    """
    M = problem.manifold
    xi = M.random_tangent(x, rng)
    xi = xi / M.norm(x, xi)
    grad = problem.gradient(x) if gradient is None else gradient(x)
    floor = max(1e-3 * float(M.norm(x, grad)), TINY)
    if probe is None:
        probe = RoundingProbe(problem, x, gradient)
    return _directional(problem, x, xi, grad, floor, probe, eps)


@dataclass
class PointwiseCheck:
    """The gradient checked control point by control point (:func:`pointwise_check`)."""

    checks: list[GradientCheck]
    labels: list[str]  # each free point's place in the curve, see point_labels()
    sizes: list[float]  # each free point's largest coordinate

    @property
    def counted(self) -> int:
        return sum(not c.noisy for c in self.checks)

    @property
    def noisy(self) -> int:
        return sum(c.noisy for c in self.checks)

    @property
    def failures(self) -> list[int]:
        return [i for i, c in enumerate(self.checks) if c.failed]

    @property
    def worst(self) -> int:
        """The free point of the largest error among the counted checks (failures count),
        else of the largest error."""
        counted = [i for i, c in enumerate(self.checks) if not c.noisy] or range(len(self.checks))
        return max(counted, key=lambda i: np.nan_to_num(self.checks[i].error, nan=np.inf))

    def describe(self, i: int) -> str:
        c = self.checks[i]
        return (
            f"point {c.point} ({self.labels[i]}, |x| ≤ {self.sizes[i]:.3g}): error {c.error:.2e} "
            f"(analytic {c.analytic:.6g}, differences {c.reference:.6g}, noise "
            f"{c.resolution:.1e}{', noisy' if c.noisy else ''})"
        )


def point_labels(problem: FittingProblem) -> list[str]:
    """Each free point's place: ``p_i`` a junction (knot i), ``b^i_j`` the j-th control
    point of segment i (the one before an inner junction marked ``<p_{i+1}``: it
    determines the one after it by the C¹ map)."""
    layout = problem.layout
    K = layout.degree
    labels = [""] * layout.n_free
    for i in range(layout.n_segments):
        for j in range(K + 1):
            k = int(layout.source[i, j])
            if 0 <= k < layout.n_free and not labels[k]:
                if j == 0:
                    labels[k] = f"p_{i}"
                elif j == K:
                    labels[k] = f"p_{i + 1}"
                else:
                    side = f" <p_{i + 1}" if j == K - 1 and i < layout.n_segments - 1 else ""
                    labels[k] = f"b^{i}_{j}{side}"
    return labels


def pointwise_check(
    problem: FittingProblem,
    x: Array,
    rng: np.random.Generator,
    gradient: Callable[[Array], Array] | None = None,
    points: Sequence[int] | None = None,
    probe: RoundingProbe | None = None,
    eps: float | None = None,
) -> PointwiseCheck:
    """The gradient checked control point by control point: for every free point ``i``
    (or those of ``points``) a random unit tangent ξ at ``x_i`` only, zero at every other
    point, and ⟨grad F, ξ⟩ = ⟨grad_i F, ξ_i⟩ against central differences, classified as
    in :func:`gradient_check`.  Errors are relative to ``max(|reference|, 1e-3
    ‖grad_i F‖, 1e-4 ‖grad F‖)``: an error in one point's gradient cannot hide behind the
    others' larger gradients (as along a random ξ of all points), while a component
    below 1e-4 of the whole (inner points near an optimum) is not asked for digits it
    has no use for."""
    M, base = problem.manifold, problem.base
    grad = problem.gradient(x) if gradient is None else gradient(x)
    if probe is None:
        probe = RoundingProbe(problem, x, gradient)
    whole = float(M.norm(x, grad))
    indices = range(len(x)) if points is None else points
    checks = []
    for i in indices:
        xi = np.zeros_like(x)
        xi[i] = unit_tangent(base, x[i], rng)
        own = float(base.norm(x[i], base.to_tangent(x[i], grad[i])))
        floor = max(1e-3 * own, 1e-4 * whole, TINY)
        check = _directional(problem, x, xi, grad, floor, probe, eps, point=int(i))
        # tangency of this point's gradient only (the whole gradient's is checked too)
        check.off_tangent = off_tangent(base, x[i], grad[i])
        checks.append(check)
    labels = point_labels(problem)
    sizes = [float(np.max(np.abs(x[i]))) for i in range(len(x))]
    return PointwiseCheck(checks, [labels[i] for i in indices], [sizes[i] for i in indices])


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


def random_isometry(M: Manifold, rng: np.random.Generator, orthogonal: bool = False) -> Isometry:
    """A random isometry of ``M``; on products, one per factor.

    ``orthogonal``: only maps that are orthogonal on the coordinates (no translation on
    ℝⁿ, no boost on Hⁿ, ``A`` orthogonal on SPD), which keep the size of every
    coordinate and so the rounding the points carry: the moved problem is as well
    conditioned as the original (:class:`RoundingProbe`)."""
    if isinstance(M, Product):  # also SpecialEuclidean: rotation part and translation part
        parts = [random_isometry(f, rng, orthogonal) for f in M.factors]

        def point(x: Array) -> Array:
            return M.join([p.point(xi) for p, xi in zip(parts, M.split(x), strict=True)])

        def tangent(v: Array) -> Array:
            return M.join([p.tangent(vi) for p, vi in zip(parts, M.split(v), strict=True)])

        return Isometry(point, tangent, " × ".join(p.name for p in parts))
    if isinstance(M, Euclidean):
        n = M.point_shape[-1]
        q, b = random_orthogonal(rng, n), rng.standard_normal(n)
        if orthogonal:
            return Isometry(lambda x: x @ q.T, lambda v: v @ q.T, "rotation x -> Qx")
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
        if orthogonal:  # a rotation of the spatial coordinates
            lorentz = np.eye(M.n + 1)
            lorentz[1:, 1:] = random_orthogonal(rng, M.n)
            name = "spatial rotation"
        else:
            lorentz, name = lorentz_boost(rng, M.n), "Lorentz boost"
        return Isometry(lambda x: x @ lorentz.T, lambda v: v @ lorentz.T, name)
    if isinstance(M, SPD):
        a = random_orthogonal(rng, M.n)
        if not orthogonal:
            a = a @ np.diag(np.exp(rng.uniform(-0.5, 0.5, M.n))) @ random_orthogonal(rng, M.n)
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
    Where the problem is ill-conditioned the tolerances allow for ten times the measured
    rounding noise -- of the gradient no more than :data:`WOBBLE_ALLOWANCE` times what
    the cost's noise implies (see :func:`_decide`).
    """
    M = problem.manifold
    y = phi.point(x)
    cost, grad = problem.cost_and_gradient(x)
    moved = moved_problem(problem, phi)
    moved_cost, moved_grad = moved.cost_and_gradient(y)
    difference = M.to_tangent(y, moved_grad - phi.tangent(grad))
    # each side is resolved only to its own rounding (the moved one may sit farther out)
    probes = RoundingProbe(problem, x), RoundingProbe(moved, y)
    (cost_x, grad_x, ill_x), (cost_y, grad_y, ill_y) = (p._measured for p in probes)
    cost_noise = max(cost_rounding(problem, x), cost_rounding(moved, y), cost_x, cost_y)
    gradient_noise = max(grad_x, grad_y) if (ill_x or ill_y) else 0.0
    # ... but a gradient may be noisier than its cost only so much (WOBBLE_ALLOWANCE, as
    # in _decide): σ/L relative to the gradient's size
    if gradient_noise > 0.0:
        size = max(float(M.norm(x, M.to_tangent(x, grad))), TINY)
        implied = max(p.cost_noise for p in probes) / (length_scale(problem, x) * size)
        gradient_noise = min(gradient_noise, WOBBLE_ALLOWANCE * implied)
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
    regime: str = "ordinary"

    def __str__(self) -> str:
        rule = rule_name(self.samples, None)
        return f"[{self.regime}] m={len(self.tau)} K={self.degree} λ={self.lam:g} {rule}"


def time_change_problem(
    entry: Entry, rng: np.random.Generator, degree: int, regime: str = "ordinary"
) -> TimeChangeProblem:
    """3-5 data, steps up to half the manifold's largest, dyadic uneven times, λ ≤ ∞, and
    the default discretisation or the paper's grid (even odds).

    Shorter steps than the gradient checks use: a fit is to end at a smooth optimum,
    away from the cut locus (convergence there is another matter).  The ``regime``
    (:data:`REGIMES`) as far as that allows: far data on Hⁿ, SPD and Euclidean factors
    (as in the gradient checks), long steps of 0.35 to 0.55 times ``long_step`` (on
    compact manifolds half the injectivity radius and beyond; on Hⁿ and SPD up to 2.75),
    unequal segments (:func:`unequal_times`).
    """
    far = regime in ("far", "extreme")
    long = regime in ("long", "extreme")
    unequal = regime in ("unequal", "extreme")
    m = int(rng.integers(3, 6))
    steps = (0.35 * entry.long_step, 0.55 * entry.long_step) if long else None
    start = radius = None
    if far and entry.far_distance is not None:
        start = far_point(entry.manifold, rng, far_distance(entry, rng))
        radius = entry.far_distance[1] if entry.origin is not None else None
    data = random_walk(
        entry, rng, m, *(steps or (0.1, 0.5 * entry.max_step)), start=start, radius=radius
    )
    tau = unequal_times(rng, m) if unequal else dyadic_times(rng, m)
    lam = float(rng.choice([1.0, 10.0, 100.0, np.inf]))
    samples = None if rng.random() < 0.5 else max(101, 10 * degree * (m - 1) + 1)
    return TimeChangeProblem(
        data=data, tau=tau, lam=lam, degree=degree, samples=samples, regime=regime
    )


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
    # gradient cases: the checks control point by control point (counts of points)
    pointwise: Tally | None = None
    # [checks, noisy, failures] per regime (REGIMES)
    by_regime: dict[str, list[int]] = field(default_factory=dict)

    def record(
        self,
        failed: bool,
        note: str,
        counted: bool = True,
        regime: str | None = None,
        **errors: float,
    ) -> None:
        """One check: its errors update the worst values; failures keep their note (if
        any: the pointwise checks note each failing problem once, see record_pointwise)."""
        if counted:
            self.checks += 1
        else:
            self.noisy += 1
        if regime is not None:
            counts = self.by_regime.setdefault(regime, [0, 0, 0])
            counts[0 if counted else 1] += 1
            counts[2] += bool(failed)
        for name, value in errors.items():
            self.worst[name] = max(self.worst.get(name, 0.0), value)
        if failed:
            self.failures += 1
            if note:
                self.notes.append(note)

    def merge(self, other: Tally) -> None:
        for name in ("checks", "noisy", "failures", "off_tangent", "not_converged", "rejected"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        for name, value in other.worst.items():
            self.worst[name] = max(self.worst.get(name, 0.0), value)
        self.notes.extend(other.notes)
        for regime, counts in other.by_regime.items():
            mine = self.by_regime.setdefault(regime, [0, 0, 0])
            for i, c in enumerate(counts):
                mine[i] += c
        if other.pointwise is not None:
            if self.pointwise is None:
                self.pointwise = Tally()
            self.pointwise.merge(other.pointwise)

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


def regime_of(regimes: Sequence[str], degree: int, k: int) -> str:
    """The regime of problem ``k``: ``regimes`` in turn, starting at the degree's place in
    :data:`DEGREES` -- so that the degrees of one manifold, in consecutive cases, meet
    every regime even at two problems per case (and four at one)."""
    first = DEGREES.index(degree) if degree in DEGREES else 0
    return regimes[(first + k) % len(regimes)]


def record_pointwise(tally: Tally, where: str, check: PointwiseCheck, regime: str) -> None:
    """Every point's check in ``tally`` (counted or noisy, failed or not); one note per
    failing problem (``where`` names it): how many points failed, and the worst."""
    for c in check.checks:
        errors = {"off-tangent": c.off_tangent}
        if not c.noisy:
            errors["error"] = c.error
        tally.record(c.failed, "", counted=not c.noisy, regime=regime, **errors)
        tally.off_tangent += not c.tangent
    failing = check.failures
    if failing:
        worst = max(failing, key=lambda i: np.nan_to_num(check.checks[i].error, nan=np.inf))
        others = [f"{check.checks[i].point} ({check.labels[i]})" for i in failing if i != worst]
        tally.notes.append(
            f"{where}: {len(failing)} of {len(check.checks)} control points fail; worst "
            + check.describe(worst)
            + (f"; also {', '.join(others)}" if others else "")
        )


def checked_points(
    problem: FittingProblem, rng: np.random.Generator, limit: int | None
) -> list[int] | None:
    """The free points a pointwise check takes (None: all): at most ``limit`` of them,
    first those on either side of an inner junction (``b^{i-1}_{K-1}`` and ``p_i``, where
    the C¹ map joins the segments), in random order, then the others."""
    n = problem.layout.n_free
    if limit is None or n <= limit:
        return None
    labels = point_labels(problem)
    near = [i for i, label in enumerate(labels) if "<p_" in label or label.startswith("p_")]
    rest = [i for i in range(n) if i not in near]
    order = [near[i] for i in rng.permutation(len(near))] + [
        rest[i] for i in rng.permutation(len(rest))
    ]
    return sorted(order[:limit])


@dataclass
class GradientProblem:
    """Problem ``k`` of a gradient case and the points its gradient is checked at."""

    spec: Spec
    problem: FittingProblem
    points: list[tuple[str, Array]]  # ("initial" | "optimised", free points)
    rng: np.random.Generator  # the problem's own, for its checks
    rejected: int  # problems drawn again before this one


def gradient_problem(
    entry: Entry,
    degree: int,
    k: int,
    seed: int = 0,
    samples: Sequence[int | None] = SMALL_SAMPLES,
    frames: Sequence[tuple[float, float]] = FRAMES,
    optimised_share: float = 0.3,
    hard_first: bool = True,
    regimes: Sequence[str] = REGIMES,
) -> GradientProblem:
    """Problem ``k`` of the gradient case ``(entry, degree, seed)``: drawn from its own
    generator (the case's key and ``k``), so that it is the same problem whatever the
    number of problems of the run -- a failure's repro is its case and number,
    ``python tests/properties_battery.py MANIFOLD DEGREE SEED K``.  Its discretisation
    from :func:`sample_schedule`, its regime from :func:`regime_of`; hard if it is the
    first and ``hard_first``; a share of them also checked near a neighbour's optimum."""
    key = ("gradient", entry, degree, seed, *samples, *regimes)
    schedule = sample_schedule(case_rng(*key), samples, k + 1)
    rng = case_rng(*key, "problem", k)
    tally = Tally()
    regime = regime_of(regimes, degree, k)
    spec, problem, x = draw_admissible(
        entry, rng, degree, (schedule[k],), frames, tally, hard_first and k == 0, regime
    )
    points = [("initial", x)]
    if rng.random() < optimised_share:
        try:
            y = optimised(problem, rng, 0.05 * spec.steps[1])
        except ValueError:
            y = None
        if y is not None and admissible(entry, problem, y, spec):
            points.append(("optimised", y))
    return GradientProblem(spec, problem, points, rng, tally.rejected)


def run_gradient_case(
    entry: Entry,
    degree: int,
    problems: int,
    seed: int = 0,
    samples: Sequence[int | None] = SMALL_SAMPLES,
    frames: Sequence[tuple[float, float]] = FRAMES,
    optimised_share: float = 0.3,
    hard_first: bool = True,
    regimes: Sequence[str] = REGIMES,
    pointwise: bool = True,
    max_points: int | Callable[[FittingProblem], int | None] | None = None,
    first: int = 0,
    pointwise_at: Sequence[str] = ("initial", "optimised"),
) -> Tally:
    """Gradient checks on ``problems`` random problems of one manifold and degree
    (numbers ``first``, ``first + 1``, …: :func:`gradient_problem`), at the perturbed
    initial point and, for a share of them, at a neighbour's optimum: along a random
    direction of all free points and (``pointwise``) control point by control point
    (:func:`pointwise_check`, counted in ``tally.pointwise``, a count of points).
    ``max_points`` limits the points checked one by one per problem
    (:func:`checked_points`; a function: of the problem), ``pointwise_at`` where they
    are checked ("initial", "optimised")."""
    tally = Tally(pointwise=Tally() if pointwise else None)
    for k in range(first, first + problems):
        case = gradient_problem(
            entry, degree, k, seed, samples, frames, optimised_share, hard_first, regimes
        )
        spec, problem, rng = case.spec, case.problem, case.rng
        tally.rejected += case.rejected
        for where, point in case.points:
            name = f"  {entry} K={degree} seed {seed} problem {k} ({where}): {spec}"
            probe = RoundingProbe(problem, point)
            try:
                check = gradient_check(problem, point, rng, probe=probe)
            except ValueError as err:  # the cost is finite here: the gradient must be too
                tally.record(True, f"{name}: {err}", regime=spec.regime)
                continue
            tally.off_tangent += not check.tangent
            errors = {"off-tangent": check.off_tangent}
            if not check.noisy:
                errors["error"] = check.error
            tally.record(
                check.failed,
                f"{name}: error {check.error:.2e} (analytic "
                f"{check.analytic:.6g}, differences {check.reference:.6g}"
                f"{', noisy' if check.noisy else ''}, noise {check.resolution:.1e}), "
                f"off tangent {check.off_tangent:.1e}",
                counted=not check.noisy,
                regime=spec.regime,
                **errors,
            )
            if tally.pointwise is not None and where in pointwise_at:
                limit = max_points(problem) if callable(max_points) else max_points
                chosen = checked_points(problem, rng, limit)
                check = pointwise_check(problem, point, rng, points=chosen, probe=probe)
                record_pointwise(tally.pointwise, name, check, spec.regime)
    return tally


def run_isometry_case(
    entry: Entry,
    degree: int,
    problems: int,
    seed: int = 0,
    samples: Sequence[int | None] = SMALL_SAMPLES,
    hard_first: bool = True,
    regimes: Sequence[str] = REGIMES,
) -> Tally:
    """Isometry checks on ``problems`` random problems (unit time frame), in the
    ``regimes`` in turn, the first a hard one if ``hard_first``."""
    rng = case_rng("isometry", entry, degree, seed, *samples, *regimes)
    schedule = sample_schedule(rng, samples, problems)
    tally = Tally()
    for k in range(problems):
        regime = regime_of(regimes, degree, k)
        spec, problem, x = draw_admissible(
            entry, rng, degree, (schedule[k],), UNIT_FRAME, tally, hard_first and k == 0, regime
        )
        phi = random_isometry(entry.manifold, rng)
        try:
            check = isometry_check(problem, x, phi)
        except ValueError as err:  # the original's cost is finite: the moved one's must be
            tally.record(
                True,
                f"  {entry} K={degree} seed {seed} problem {k}: {spec}: {phi.name}: {err}",
                regime=spec.regime,
            )
            continue
        tally.off_tangent += check.off_tangent > TANGENCY_TOLERANCE
        tally.record(
            check.failed,
            f"  {entry} K={degree} seed {seed} problem {k}: {spec}: {check.name}: cost "
            f"changes by {check.cost_error:.2e} "
            f"(tolerance {check.cost_tolerance:.1e}), gradient by {check.gradient_error:.2e}, "
            f"off tangent {check.off_tangent:.1e}",
            regime=spec.regime,
            cost=check.cost_error,
            gradient=check.gradient_error,
        )
    return tally


def run_time_change_case(
    entry: Entry,
    degree: int,
    changes: Iterable[tuple[float, float]] = TIME_CHANGES,
    seed: int = 0,
    regimes: Sequence[str] = REGIMES,
) -> Tally:
    """One pair of fits per time change ``(a, b)``, each on its own random problem, in a
    regime that turns with the time change, the degree and the seed."""
    tally = Tally()
    for a, b in changes:
        i = TIME_CHANGES.index((a, b)) if (a, b) in TIME_CHANGES else 0
        j = DEGREES.index(degree) if degree in DEGREES else 0
        regime = regimes[(i + 2 * j + seed) % len(regimes)]
        rng = case_rng("time", entry, degree, a, b, seed, regime)
        case = time_change_problem(entry, rng, degree, regime)
        try:
            check = time_change_check(entry, case, a, b)
        except ValueError as err:
            tally.record(
                True,
                f"  {entry} K={degree} seed {seed}: t -> {a:g} t + {b:g}, {case}: {err}",
                regime=regime,
            )
            continue
        tally.not_converged += not all(check.converged)
        tally.record(
            check.failed,
            f"  {entry} K={degree} seed {seed}: t -> {a:g} t + {b:g}, {case}: {check}",
            regime=regime,
            distance=check.distance,
            cost=check.cost_error,
        )
    return tally


# -- one problem in detail -----------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> None:
    """``python tests/properties_battery.py MANIFOLD DEGREE SEED K``: gradient problem K
    of that case (:func:`gradient_problem`, the battery's defaults unless ``--samples`` or
    ``--regimes`` say otherwise), its checks along a random direction and point by
    point, every point's line."""
    import argparse

    parser = argparse.ArgumentParser(description=main.__doc__.split("\n")[0])
    parser.add_argument("manifold", choices=list(ENTRIES))
    parser.add_argument("degree", type=int)
    parser.add_argument("seed", type=int)
    parser.add_argument("k", type=int)
    parser.add_argument("--samples", nargs="+", default=None, help="e.g. none 101 201")
    parser.add_argument("--regimes", nargs="+", choices=REGIMES, default=REGIMES)
    args = parser.parse_args(argv)
    samples = SMALL_SAMPLES
    if args.samples:
        samples = tuple(None if s.lower() == "none" else int(s) for s in args.samples)
    warnings.simplefilter("ignore", RuntimeWarning)
    entry = ENTRIES[args.manifold]
    case = gradient_problem(
        entry, args.degree, args.k, args.seed, samples, regimes=tuple(args.regimes)
    )
    problem = case.problem
    print(f"{entry} K={args.degree} seed {args.seed} problem {args.k}: {case.spec}")
    print(f"  data within {np.max(np.abs(problem.data)):.3g} in coordinates, t = {problem.t}")
    for where, x in case.points:
        control = problem.control_points(x)
        probe = RoundingProbe(problem, x)
        check = gradient_check(problem, x, case.rng, probe=probe)
        print(
            f"{where}: cost {problem.cost(x):.6g}, control points within "
            f"{np.max(np.abs(control)):.3g}, ill-conditioned {probe.ill}; random direction: "
            f"error {check.error:.2e}, noise {check.resolution:.1e}, "
            f"{'FAILED' if check.failed else 'noisy' if check.noisy else 'passed'}"
        )
        points = pointwise_check(problem, x, case.rng, probe=probe)
        for i, c in enumerate(points.checks):
            verdict = "FAILED" if c.failed else "noisy" if c.noisy else "passed"
            print(f"  {verdict:6} {points.describe(i)}")


if __name__ == "__main__":
    main()
