"""Input checks of the public entry points.

Every check names the parameter and says what is wrong with it: ``TypeError`` for a
value of the wrong kind (a string, complex numbers, a scipy ``Rotation``, a
non-callable callback, an unknown keyword), ``ValueError`` for a value of the right
kind that is out of range (a shape, NaN or inf, non-increasing times, a negative λ,
too few samples, a point off the manifold).  The checks return the value converted
(float arrays, ints); :func:`frozen` makes the read-only copies the problem and the
curve keep, so that editing the caller's arrays afterwards changes nothing.
"""

from __future__ import annotations

import difflib
import functools
import inspect
import math
import numbers
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from .manifolds.base import Manifold

Array = NDArray[np.float64]

__all__ = [
    "as_real_array",
    "check_callback",
    "check_count",
    "check_data",
    "check_degree",
    "check_free_points",
    "check_keywords",
    "check_lam",
    "check_manifold",
    "check_on_manifold",
    "check_representable",
    "check_sample_step",
    "check_samples",
    "check_times",
    "check_weights",
    "convert_rotation",
    "first_index",
    "frozen",
    "is_rotation",
    "refuse_complex",
    "solver_option_names",
    "validate_knots",
]


def _show(value: Any) -> str:
    """A short rendering of a bad value for a message."""
    if isinstance(value, (str, bytes)):
        return repr(value)
    if isinstance(value, (numbers.Number, np.generic)):
        return str(value)
    text = repr(value)
    return text if len(text) <= 60 else f"{type(value).__name__} {text[:50]}…"


def frozen(array: ArrayLike) -> Array:
    """A read-only float copy of ``array`` (never a view of the caller's data)."""
    out = np.array(array, dtype=float, copy=True)
    out.flags.writeable = False
    return out


# -- kinds of values --------------------------------------------------------------


def is_rotation(value: Any) -> bool:
    """Whether ``value`` is a scipy ``Rotation``."""
    cls = type(value)
    return cls.__name__ == "Rotation" and cls.__module__.startswith("scipy.spatial.transform")


_is_rotation = is_rotation


def first_index(mask: ArrayLike) -> int:
    """The position of the first true entry of ``mask``, flattened: the row that an error
    names (``mask`` has one)."""
    return int(np.flatnonzero(np.ravel(mask))[0])


def convert_rotation(value: Any, name: str) -> Any:
    """``value`` unchanged, or ``TypeError`` for a scipy ``Rotation`` (or a list of them).

    ``fit`` / ``interpolate`` on ``Rotations(3)`` convert rotations (and quaternions)
    to matrices first (:func:`casteljau.convert.prepare_inputs`); whatever reaches
    this check elsewhere is refused, with the conversion to use.
    """
    if _is_rotation(value) or (
        isinstance(value, (list, tuple)) and len(value) > 0 and _is_rotation(value[0])
    ):
        raise TypeError(
            f"{name} is a scipy Rotation, which is data for Rotations(3) only "
            "(fit and interpolate convert it there); elsewhere pass rotation.as_matrix(), "
            "rotation matrices of shape (m, 3, 3)"
        )
    return value


def as_real_array(value: Any, name: str) -> Array:
    """``value`` as a float array (no copy when it is one), or an error naming ``name``.

    Refuses, with ``TypeError``, what NumPy would convert silently or with a message
    that does not say which argument is meant: complex numbers (NumPy drops the
    imaginary part), strings, dates, objects and scipy ``Rotation`` objects; and,
    with ``ValueError``, ragged nested sequences.
    """
    value = convert_rotation(value, name)
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of numbers, got the string {value!r}")
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be a rectangular array of numbers ({err})") from None
    kind = array.dtype.kind
    if kind in "biuf":
        return array.astype(float, copy=False)
    if kind == "c":
        raise TypeError(f"{name} must be real numbers, got complex values (dtype {array.dtype})")
    if kind in "US":
        raise TypeError(f"{name} must be an array of numbers, got strings (dtype {array.dtype})")
    if kind in "mM":
        raise TypeError(
            f"{name} must be an array of numbers, got {array.dtype} values; fit and "
            "interpolate convert dates/times (casteljau.to_float_times does it by hand)"
        )
    if kind == "O":
        for item in array.flat:
            convert_rotation(item, name)
            if isinstance(item, (numbers.Complex, np.complexfloating)) and not isinstance(
                item, numbers.Real
            ):
                raise TypeError(f"{name} must be real numbers, got the complex value {item}")
            if not isinstance(item, numbers.Real):
                raise TypeError(
                    f"{name} must be an array of numbers, got an element {_show(item)} "
                    f"of type {type(item).__name__}"
                )
        return array.astype(float)
    raise TypeError(f"{name} must be an array of numbers, got dtype {array.dtype}")


def _scalar(value: Any) -> Any:
    """A 0-d array's element; anything else unchanged."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value.item()
    return value


def check_count(name: str, value: Any, minimum: int | None = None) -> int:
    """An integer parameter: ``int`` (an integral float such as ``3.0`` is accepted).

    ``TypeError`` for anything that is not a real number (strings, ``None``,
    booleans, arrays), ``ValueError`` for a non-integral, NaN or infinite number or
    one below ``minimum``.
    """
    value = _scalar(value)
    need = "an integer" if minimum is None else f"an integer ≥ {minimum}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be {need}, got {_show(value)}")
    if not isinstance(value, numbers.Integral):
        number = float(value)
        if not math.isfinite(number) or number != math.floor(number):
            raise ValueError(f"{name} must be {need}, got {_show(value)}")
    count = int(value)
    if minimum is not None and count < minimum:
        raise ValueError(f"{name} must be {need}, got {count}")
    return count


def check_callback(callback: Any, name: str = "callback") -> Callable | None:
    """``None`` or a callable; otherwise ``TypeError``."""
    if callback is not None and not callable(callback):
        raise TypeError(f"{name} must be callable, got {_show(callback)}")
    return callback


def check_keywords(
    options: Iterable[str], function: Callable, accepted: Iterable[str], hints: dict | None = None
) -> None:
    """``TypeError`` for the first name in ``options`` not in ``accepted``.

    The message suggests the closest of ``function``'s own parameters and the
    accepted names (``difflib.get_close_matches``), or the entry of ``hints``.
    """
    accepted = set(accepted)
    for key in options:
        if key in accepted:
            continue
        own = [  # read only for the message: a signature costs more than a small fit's step
            p.name
            for p in inspect.signature(function).parameters.values()
            if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)
        ]
        if hints and key in hints:
            match = [hints[key]]
        else:
            match = difflib.get_close_matches(key, [*own, *sorted(accepted)], n=1)
        hint = f"; did you mean {match[0]!r}?" if match else ""
        raise TypeError(f"unknown keyword argument {key!r} to {function.__name__}{hint}")


@functools.cache
def solver_option_names() -> frozenset[str]:
    """The keyword options of :func:`casteljau.solvers.minimize` and of its methods.

    Read from ``minimize``'s signature (its keyword-only parameters) and the
    methods' option tables, so that there is no second list to keep up to date.
    """
    from . import solvers

    parameters = inspect.signature(solvers.minimize).parameters.values()
    names = {p.name for p in parameters if p.kind is p.KEYWORD_ONLY}
    for method in solvers._METHOD_CLASSES.values():
        names |= set(method.options)
    return frozenset(names)


# -- the fitting problem's parameters ------------------------------------------------


def check_manifold(manifold: Any, name: str = "manifold") -> Manifold:
    """A casteljau manifold instance, or ``TypeError`` (also for a class or a name given
    by mistake), saying to pass an instance such as ``Sphere(2)``."""
    from .manifolds.base import Manifold

    if isinstance(manifold, type) and issubclass(manifold, Manifold):
        raise TypeError(
            f"{name} must be a manifold instance, got the class {manifold.__name__} "
            f"(pass an instance, e.g. {manifold.__name__}(2))"
        )
    if not isinstance(manifold, Manifold):
        raise TypeError(
            f"{name} must be a casteljau Manifold, got {_show(manifold)} "
            f"({type(manifold).__name__}); pass an instance such as casteljau.Sphere(2)"
        )
    return manifold


def refuse_complex(value: Any, name: str) -> None:
    """``TypeError`` naming ``name`` for complex numbers, *before* any conversion to float
    (which would drop the imaginary parts with only a ``ComplexWarning``)."""
    if isinstance(value, (str, bytes)):
        return
    try:
        kind = value.dtype.kind if isinstance(value, np.ndarray) else np.asarray(value).dtype.kind
    except (TypeError, ValueError):  # ragged or odd input: the later checks say what is wrong
        return
    complex_ = kind == "c"
    if kind == "O" and isinstance(value, (list, tuple)):  # mixed objects: look at each
        complex_ = any(
            isinstance(item, (complex, np.complexfloating)) for item in _flat_items(value)
        )
    if complex_:
        raise TypeError(
            f"{name} must be real numbers, got complex values; pass the real part "
            f"explicitly ({name}.real) if the imaginary parts are meant to be dropped"
        )


def _flat_items(value: Any, depth: int = 0):
    for item in value:
        if isinstance(item, (list, tuple)) and depth < 3:
            yield from _flat_items(item, depth + 1)
        else:
            yield item


def check_on_manifold(manifold: Manifold, points: ArrayLike, name: str) -> Array:
    """``manifold.check_point(points)`` with ``name`` in front of its message.

    Quietly: a point far out on a non-compact manifold may overflow in the check's
    arithmetic; whatever is not representable fails there or in the evaluation.
    """
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            return manifold.check_point(points)
    except ValueError as err:
        raise ValueError(f"{name}: {err}") from None


def check_data(manifold: Manifold, data: Any, name: str = "data") -> Array:
    """At least two points of ``manifold``, shape ``(m, *point_shape)``."""
    data = as_real_array(data, name)
    shape = manifold.point_shape
    if data.ndim != len(shape) + 1 or data.shape[1:] != shape:
        raise ValueError(
            f"{name} must have shape (m, {', '.join(map(str, shape))}), got {data.shape}"
        )
    if len(data) < 2:
        raise ValueError(f"{name}: need at least 2 data points, got {len(data)}")
    data = check_on_manifold(manifold, data, name)
    check_representable(manifold, data, name)
    return data


def check_representable(manifold: Manifold, points: Array, name: str) -> None:
    """``ValueError`` naming ``name`` when the distances between consecutive points overflow.

    Finite coordinates can still be too far out for the manifold's arithmetic: on the
    hyperboloid the Minkowski product of two points at ``1e150`` is ``1e300``, and its
    square overflows; such data would only fail later, inside the fit, as "NaN or inf".
    """
    with np.errstate(all="ignore"):
        try:
            distance = np.asarray(manifold.dist(points[:-1], points[1:]), dtype=float)
        except (ValueError, ArithmeticError):  # what the manifold refuses, later checks say
            return
    finite = np.isfinite(distance)
    if np.all(finite):
        return
    i = int(np.argmin(finite))
    size = float(np.max(np.abs(points[i : i + 2])))
    raise ValueError(
        f"{name}: points too far out to represent: the distance between {name}[{i}] and "
        f"{name}[{i + 1}] (coordinates up to {size:.3g}) overflows floating point (products and "
        "squares of their coordinates overflow); move the data nearer the origin or rescale them"
    )


def check_times(times: Any, name: str = "t", strict: bool = True) -> Array:
    """Finite, strictly increasing 1-D float array of at least two times.

    With ``strict=False`` (data times) equal neighbours are allowed, but not a
    decrease, and the times must not all be equal.  The span ``times[-1] - times[0]``
    must be finite (``±1e308`` overflows): the problem works with differences of times,
    never with the times themselves.
    """
    times = as_real_array(times, name)
    if times.ndim != 1 or times.size < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 times, got shape {times.shape}")
    finite = np.isfinite(times)
    if not np.all(finite):
        i = int(np.argmin(finite))
        raise ValueError(f"{name} must not contain NaN or inf: {name}[{i}] = {times[i]}")
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(times)
        span = times[-1] - times[0]
    bad = steps <= 0 if strict else steps < 0
    if np.any(bad):
        i = int(np.argmax(bad))
        kind = "duplicate" if steps[i] == 0 else "decreasing"
        need = "strictly increasing" if strict else "increasing (equal times allowed)"
        raise ValueError(
            f"{name} must be {need}: {name}[{i}] = {times[i]:g} and "
            f"{name}[{i + 1}] = {times[i + 1]:g} are {kind}"
        )
    if not strict and not span > 0:
        raise ValueError(f"{name} must not all be equal (all {name} = {times[0]:g})")
    if not np.isfinite(span):
        raise ValueError(
            f"{name} must span a finite interval: {name}[-1] - {name}[0] = "
            f"{times[-1]:g} - ({times[0]:g}) overflows floating point"
        )
    return times


def validate_knots(knots: Any, name: str = "knots") -> Array:
    """:func:`check_times` under its older name, naming ``knots`` by default."""
    return check_times(knots, name)


def check_lam(lam: Any) -> float:
    """λ ≥ 0 as a float (``numpy.inf`` for interpolation)."""
    lam = _scalar(lam)
    if isinstance(lam, (bool, np.bool_)) or not isinstance(lam, numbers.Real):
        kind = "complex" if isinstance(lam, numbers.Complex) else type(lam).__name__
        raise TypeError(f"lam must be a real number, got {_show(lam)} ({kind})")
    lam = float(lam)
    if math.isnan(lam) or lam < 0:
        raise ValueError(f"lam must be ≥ 0 (or numpy.inf for interpolation), got {lam}")
    return lam


def check_degree(degree: Any) -> int:
    """The degree ``K ≥ 2`` of every segment."""
    return check_count("degree", degree, 2)


def check_samples(samples: Any, degree: int, n_segments: int) -> int:
    """Samples of the acceleration: an integer, at least ``degree · n_segments + 1`` and 3."""
    samples = check_count("samples", samples)
    need = max(3, degree * n_segments + 1)
    if samples < need:
        raise ValueError(
            f"samples = {samples} is too few for {n_segments} segments of degree {degree}: "
            f"need at least {need}"
        )
    return samples


def check_sample_step(span: float, samples: int, name: str = "t") -> float:
    """The sample step ``Δs = span/(samples - 1)``; ``Δs³`` must be a normal float.

    The acceleration divides by :math:`\\Delta s^3`: beyond about ``1e±100`` it
    overflows or underflows, and the times need another unit.
    """
    step = np.float64(span) / (samples - 1)
    with np.errstate(over="ignore", under="ignore"):
        cube = step**3
    if not (np.finfo(float).tiny <= cube < math.inf):
        size = "small" if cube < 1 else "large"
        raise ValueError(
            f"{name} span {span:g}: the acceleration's sample step Δs = {step:g} is too {size} "
            f"for floating point (Δs³ = {cube:g}); express the times in another unit"
        )
    return float(step)


def check_weights(weights: Any, m: int) -> Array:
    """Per-point weights ``w_i ≥ 0``, not all zero; default (``None``) all 1."""
    if weights is None:
        return np.ones(m)
    weights = as_real_array(weights, "weights")
    if weights.shape != (m,):
        raise ValueError(
            f"weights must have one weight per data point, shape ({m},), got {weights.shape}"
        )
    if not np.all(np.isfinite(weights)):
        raise ValueError("weights must be finite numbers (got NaN or inf)")
    if np.any(weights < 0):
        i = int(np.argmax(weights < 0))
        raise ValueError(f"weights must be ≥ 0, got weights[{i}] = {weights[i]:g}")
    if not np.any(weights > 0):
        raise ValueError("weights must not all be zero")
    return weights


def check_free_points(manifold: Manifold, x: Any, name: str = "x") -> Array:
    """Free control points: exactly ``manifold.point_shape``, on the (power) manifold."""
    x = as_real_array(x, name)
    if x.shape != manifold.point_shape:
        raise ValueError(
            f"{name} must have shape {manifold.point_shape} (the free control points), "
            f"got {x.shape}"
        )
    return check_on_manifold(manifold, x, name)
