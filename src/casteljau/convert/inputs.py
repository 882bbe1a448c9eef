"""The inputs of ``fit`` and ``interpolate`` as the core takes them: data cast to float64
and checked on the manifold (:func:`as_manifold_points`), times converted, and rotations
or poses given as scipy objects or quaternions turned into matrices (:func:`prepare_inputs`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..manifolds.base import Array, Manifold
from ..manifolds.rotations import Rotations
from ..manifolds.special_euclidean import SpecialEuclidean
from ..validation import first_index
from .rotations import _is_rotation, poses_to_se3, quaternions_to_matrices, rotations_to_matrices
from .times import TimeAxis, to_float_times


def as_manifold_points(manifold: Manifold, data: Any) -> Array:
    """``data`` as float64 points of ``manifold``, or ``ValueError`` saying how far off.

    Data that pass ``manifold.check_point`` are returned as float64, unchanged.  Single
    (or half) precision data within about ``1e-6`` (relative to their size; ``8 eps`` of
    their type if that is larger) of the manifold are cast to float64 and projected
    (``manifold.project``); anything further off raises, with the distance and the
    suggestion to project explicitly.
    """
    arr = np.asarray(data)
    if arr.dtype.kind not in "biuf":
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError):
            raise ValueError(
                f"{manifold!r}: data must be numeric arrays, got dtype {arr.dtype}"
            ) from None
    low = arr.dtype.kind == "f" and arr.dtype.itemsize < 8
    tol = max(1e-6, 8 * float(np.finfo(arr.dtype).eps)) if low else 0.0
    x = arr.astype(np.float64)
    nd = manifold.ndim
    if x.ndim < nd or x.shape[x.ndim - nd :] != manifold.point_shape:
        raise ValueError(
            f"{manifold!r}: data must have shape (m, {', '.join(map(str, manifold.point_shape))}), "
            f"got {x.shape}"
        )
    axes = tuple(range(x.ndim - nd, x.ndim))
    bad = ~np.all(np.isfinite(x), axis=axes)
    if np.any(bad):
        raise ValueError(f"{manifold!r}: data point {first_index(bad)} contains NaN or inf")
    if not low:
        try:
            return manifold.check_point(x)
        except ValueError as err:
            problem = err
    else:
        problem = None
    try:
        projected = manifold.project(x)
    except ValueError as err:
        raise ValueError(f"{problem or err}") from None
    scale = np.maximum(1.0, np.max(np.abs(x), axis=axes, initial=0.0))
    off = np.max(np.abs(x - projected), axis=axes, initial=0.0) / scale
    worst = float(np.max(off, initial=0.0))
    if low and worst <= tol:
        return manifold.check_point(projected)
    i = int(np.argmax(off.ravel())) if off.ndim else 0
    precision = f" (more than the {tol:.1g} allowed for {arr.dtype} data)" if low else ""
    detail = f" [{problem}]" if problem is not None else ""
    raise ValueError(
        f"{manifold!r}: data are off the manifold by up to {worst:.3g} (relative, at data "
        f"point {i}){precision}{detail}. If that is only rounding, project them first: "
        "data = M.project(data)"
    )


def _manifold_data(manifold: Manifold, data: Any, scalar_first: bool) -> Any:
    """Rotations, quaternions, (rotation, translation) pairs and 4×4 matrices to points."""
    so3 = isinstance(manifold, Rotations) and manifold.n == 3
    se3 = isinstance(manifold, SpecialEuclidean) and manifold.n == 3
    if _is_rotation(data):
        if not so3:
            raise ValueError(
                f"a scipy Rotation is data for Rotations(3), not {manifold!r}"
                + ("; for SE(3) pass (rotations, translations)" if se3 else "")
            )
        return rotations_to_matrices(data)
    if se3 and isinstance(data, tuple) and len(data) == 2:
        first = data[0]
        if _is_rotation(first) or np.shape(first)[-1:] == (4,) or np.shape(first)[-2:] == (3, 3):
            return poses_to_se3(first, data[1], scalar_first)
    if so3 and np.shape(data)[-1:] == (4,):
        return quaternions_to_matrices(data, scalar_first)
    if se3 and np.shape(data)[-2:] == (4, 4):
        h = np.asarray(data, dtype=float)
        last = h[..., 3, :]
        bad = np.any(np.abs(last - [0.0, 0.0, 0.0, 1.0]) > 1e-12, axis=-1)
        if np.any(bad):
            raise ValueError(
                f"homogeneous matrix {first_index(bad)} does not end in the row (0, 0, 0, 1)"
            )
        return SpecialEuclidean(3).from_matrix(h)
    return data


def prepare_inputs(
    manifold: Manifold,
    data: Any,
    t: Any = None,
    time_unit: str = "h",
    *,
    scalar_first: bool = False,
) -> tuple[Array, Array | None, TimeAxis]:
    """Data and times as the core takes them, for ``fit`` / ``interpolate``.

    * ``data``: an array of points; on ``Rotations(3)`` also a scipy ``Rotation``
      (a stack) or quaternions ``(m, 4)`` (scalar-last unless ``scalar_first``); on
      ``SpecialEuclidean(3)`` also a tuple ``(rotations, translations)`` or homogeneous
      ``(m, 4, 4)`` matrices.  Then :func:`as_manifold_points`.
    * ``t``: ``None`` (kept), numbers (kept, as floats) or dates/times (float times in
      ``time_unit`` since the first one), see :func:`to_float_times`.

    Returns ``(points, times, time_axis)``: ``times`` is ``None`` if ``t`` was, and
    ``time_axis.origin`` is ``None`` unless ``t`` held dates/times.
    """
    points = as_manifold_points(manifold, _manifold_data(manifold, data, scalar_first))
    if t is None:
        return points, None, TimeAxis(None, time_unit)
    times, axis = to_float_times(t, time_unit)
    if axis.origin is not None and np.ndim(times) == 1:
        # an order error said in the dates given, not in hours since the first one
        back = np.flatnonzero(np.diff(times) < 0)
        if len(back):
            i = int(back[0])
            first, second = (str(d)[:19] for d in axis.to_datetime(times[i : i + 2]))
            raise ValueError(
                f"t must be increasing (equal times allowed): t[{i}] = {first} and "
                f"t[{i + 1}] = {second} are decreasing"
            )
    return points, times, axis
