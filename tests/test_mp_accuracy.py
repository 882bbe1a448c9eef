"""Every manifold's maps against 40-digit mpmath references, to the input-rounding floor.

For each manifold, map (``exp``, ``log``, ``dist``, ``transport``, ``geodesic``, the adjoint
differentials) and regime (random, tiny distances, near the cut locus, far out,
ill-conditioned), a float64 result is accepted when its error is within ``C = 32`` times the
floor -- how far the exact answer moves when the inputs move by one rounding, measured per
case -- plus ``C`` ulps of the output (``tests/mp_reference.py`` has the references, the floor
and the reasons).  The default run takes one or two cases per manifold, map and regime (the
first values of the tiny distances and cut-locus margins: 1e-12, 0, and δ = 1e-10, 1e-4); the
sweep (``pytest -m sweep tests/test_mp_accuracy.py``, a few minutes) more cases, other seeds and
more sizes.  ``python benchmarks/accuracy.py`` prints the same checks as a table.
"""

from __future__ import annotations

import numpy as np
import pytest
from mp_reference import (
    DIGITS,
    OPERATIONS,
    ULP,
    C,
    GrassmannRef,
    HyperbolicRef,
    RotationsRef,
    SPDRef,
    SphereRef,
    describe_failures,
    max_abs,
    measure,
    measure_adjoint,
    measure_map,
    mpa,
    subjects,
)
from mpmath import mp

from casteljau.manifolds import SPD, Grassmann, Hyperbolic, Rotations, Sphere

#: cases per manifold, map and regime: (maps, adjoint)
DEFAULT = (2, 1)
SWEEP = (10, 4)


def _count(counts, op):
    return counts[1] if op == "adjoint" else counts[0]


def _grid(sweep: bool):
    return [
        pytest.param(subject, op, regime, id=f"{subject.label}-{op}-{regime}")
        for subject in subjects(sweep)
        for op in OPERATIONS
        for regime in subject.reference.regimes
    ]


@pytest.mark.parametrize(("subject", "op", "regime"), _grid(sweep=False))
def test_map_at_the_rounding_floor(subject, op, regime):
    measures = measure(subject, op, regime, _count(DEFAULT, op))
    assert measures
    failures = describe_failures(measures)
    assert not failures, f"{len([m for m in measures if not m.ok])} failing:\n{failures}"


@pytest.mark.sweep
@pytest.mark.parametrize(("subject", "op", "regime"), _grid(sweep=True))
def test_map_at_the_rounding_floor_sweep(subject, op, regime):
    measures = measure(subject, op, regime, _count(SWEEP, op), seed=1)
    failures = describe_failures(measures)
    assert not failures, f"{len([m for m in measures if not m.ok])} failing:\n{failures}"


# -- the check itself ---------------------------------------------------------------------------


class Bumped:
    """A manifold whose map ``op`` returns its result moved by ``size`` times its largest entry
    (every entry, fixed random signs): a deliberately wrong result."""

    def __init__(self, manifold, op: str, size: float):
        self.manifold, self.op, self.size = manifold, op, size

    def __getattr__(self, name):
        method = getattr(self.manifold, name)
        if name != self.op:
            return method

        def bumped(*args):
            result = method(*args)
            parts = result if isinstance(result, tuple) else (result,)
            moved = []
            for part in parts:
                part = np.asarray(part, dtype=float)
                signs = np.random.default_rng(0).choice([-1.0, 1.0], size=part.shape)
                moved.append(part + self.size * np.max(np.abs(part)) * signs)
            return tuple(moved) if isinstance(result, tuple) else moved[0]

        return bumped

    def __repr__(self):
        return repr(self.manifold)


@pytest.mark.parametrize(
    ("manifold", "ref", "op", "regime"),
    [
        (Sphere(2), SphereRef(2), "log", "random"),
        (Hyperbolic(2), HyperbolicRef(2), "transport", "origin"),
        (SPD(3), SPDRef(3), "geodesic", "random"),
        (Rotations(3), RotationsRef(3), "adjoint_geodesic", "random"),
    ],
    ids=["S2-log", "H2-transport", "SPD3-geodesic", "SO3-adjoint"],
)
def test_the_check_rejects_a_result_off_by_a_few_hundred_ulps(manifold, ref, op, regime):
    """The same case passes as computed and fails with a relative error of 1e-13 (≈ 450 ulps,
    above the C·floor + C ulps it allows): the check is not vacuous."""
    case = ref.cases(regime, np.random.default_rng(3), 1)[0]
    rng = np.random.default_rng(4)

    def run(m):
        if op == "adjoint_geodesic":
            return measure_adjoint(m, ref, case, rng, ts=(0.3,))
        return measure_map(m, ref, op, case, rng, ts=(0.3,))

    assert all(m.ok for m in run(manifold))
    assert all(m.ok for m in run(Bumped(manifold, op, 2 * ULP)))  # two ulps: within rounding
    rejected = run(Bumped(manifold, op, 1e-13))
    assert not any(m.ok for m in rejected)
    assert all(m.error > C * m.floor for m in rejected)


def test_the_floor_is_the_conditioning_of_the_case():
    """The floor measures the problem, not the code: the sphere's log near the antipode moves
    by about π ε/δ under input rounding, at a random pair by about ε."""
    ref = SphereRef(2)
    sphere = Sphere(2)
    far = ref.cases("antipodal", np.random.default_rng(0), 1)[0]  # δ = 1e-10
    near = ref.cases("random", np.random.default_rng(0), 1)[0]
    rng = np.random.default_rng(1)
    floor_far = measure_map(sphere, ref, "log", far, rng)[0].floor
    floor_near = measure_map(sphere, ref, "log", near, rng)[0].floor
    assert 1e-8 < floor_far < 1e-4
    assert 1e-18 < floor_near < 1e-15


# -- the references themselves ------------------------------------------------------------------


REFERENCES = [
    (SphereRef(2), "antipodal"),
    (HyperbolicRef(2), "far"),
    (HyperbolicRef(2), "close"),
    (RotationsRef(4), "near-pi"),
    (SPDRef(3), "ill"),
    (GrassmannRef(4, 2), "near-cut"),
]


@pytest.mark.parametrize(
    ("ref", "regime"), REFERENCES, ids=[f"{type(r).__name__}-{g}" for r, g in REFERENCES]
)
def test_references_are_consistent(ref, regime):
    r"""The mp maps agree with each other to far below float64 rounding: exp inverts log, the
    distance is the norm of the log, transport is an isometry taking :math:`\log_x y` to
    :math:`-\log_y x`, and the geodesic passes through ``x`` and ``y``."""
    case = ref.cases(regime, np.random.default_rng(2), 1)[0]

    def close(a, b):
        a, b = np.asarray(a, dtype=object), np.asarray(b, dtype=object)
        return max_abs(a - b) <= mp.mpf("1e-24") * (1 + max_abs(a) + max_abs(b))

    with mp.workdps(DIGITS):
        x, y = ref.point(mpa(case["x"])), ref.point(mpa(case["y"]))
        w = ref.tangent(x, mpa(case["w"]))
        v = ref.log(x, y)
        assert close(ref.key(ref.exp(x, v)), ref.key(y))
        assert close(ref.dist(x, y), mp.sqrt(ref.inner(x, v, v)))
        moved = ref.transport(x, y, w)
        assert close(ref.inner(y, moved, moved), ref.inner(x, w, w))
        assert close(ref.transport(x, y, v), -ref.log(y, x))
        start, end = ref.geodesic(x, y, (0, 1))
        assert close(ref.key(start), ref.key(x))
        assert close(ref.key(end), ref.key(y))


@pytest.mark.parametrize(
    ("ref", "regime"), REFERENCES, ids=[f"{type(r).__name__}-{g}" for r, g in REFERENCES]
)
def test_references_hold_many_more_digits_than_float64(ref, regime):
    """Recomputed at twice the precision, the 40-digit references change by less than 1e-24
    of their scale even in the hardest regimes (tiny distances far out, condition 1e10,
    rotations by π − 1e-10): far below any floor."""
    case = ref.cases(regime, np.random.default_rng(2), 1)[0]
    values = []
    for digits in (DIGITS, 2 * DIGITS):
        with mp.workdps(digits):
            x, y = ref.point(mpa(case["x"])), ref.point(mpa(case["y"]))
            values.append([ref.log(x, y), ref.transport(x, y, ref.tangent(x, mpa(case["w"])))])
            values[-1] += [ref.key(g) for g in ref.geodesic(x, y, ref.times(regime))]
    with mp.workdps(2 * DIGITS):
        for low, high in zip(*values, strict=True):
            assert max_abs(low - high) <= mp.mpf("1e-24") * (1 + max_abs(high))


def test_grassmann_results_are_compared_as_subspaces():
    """A Grassmann point is compared by its projector, so another basis of the same subspace
    is the same answer (the package's ``exp`` returns the horizontal endpoint, not ``y``)."""
    gr = Grassmann(4, 2)
    ref = GrassmannRef(4, 2)
    case = ref.cases("random", np.random.default_rng(5), 1)[0]
    x, y = case["x"], case["y"]
    q, _ = np.linalg.qr(np.random.default_rng(6).standard_normal((2, 2)))
    end = gr.exp(x, gr.log(x, y))
    assert np.max(np.abs(end - y @ q)) > 1e-3  # another basis
    with mp.workdps(DIGITS):
        assert max_abs(ref.key(mpa(end)) - ref.key(mpa(y @ q))) < 1e-14
