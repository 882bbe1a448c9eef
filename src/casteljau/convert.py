r"""Conversions between the formats users have and the arrays the core works on.

* Longitude/latitude (degrees or radians, latitude or colatitude) ↔ unit vectors on
  :math:`\mathbb S^2`: :func:`lonlat_to_sphere`, :func:`sphere_to_lonlat`, and
  :func:`longitude_convention` (:func:`longitude_conventions` for many tracks) to give
  results back in the input's convention.
* Datetimes ↔ float times: :func:`to_float_times` and :class:`TimeAxis` (a unit and an
  origin).  ``numpy.datetime64``, Python ``datetime``, ISO-8601 strings and pandas
  ``Timestamp`` / ``DatetimeIndex`` / datetime ``Series`` are accepted; numbers pass
  through unchanged.
* Rotations: scipy ``Rotation`` or quaternions (scipy's scalar-last order by default)
  ↔ SO(3) matrices (:func:`rotations_to_matrices`, :func:`matrices_to_rotation`,
  :func:`matrices_to_quaternions`), and (quaternion, translation) pairs ↔ points of
  ``SpecialEuclidean(3)`` (:func:`poses_to_se3`, :func:`se3_to_poses`).
* :func:`as_manifold_points`: data cast to float64 and checked on the manifold; single
  precision data on the manifold to their precision are projected, not refused.
* :func:`prepare_inputs`: all of the above for ``fit`` / ``interpolate``.

Every conversion is exact to rounding both ways.  pandas is imported only when a
pandas object is passed; once it is loaded, many ISO-8601 strings are read in one
pandas call (to exactly the values of reading them one by one).
"""

from __future__ import annotations

import datetime as _dt
import sys
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .manifolds.base import Array, Manifold
from .manifolds.rotations import Rotations
from .manifolds.special_euclidean import SpecialEuclidean

#: The Earth's mean radius in km: speeds and distances of lon/lat tracks on S².
EARTH_RADIUS_KM = 6371.0

__all__ = [
    "TimeAxis",
    "as_manifold_points",
    "curve_times",
    "longitude_convention",
    "longitude_conventions",
    "lonlat_to_sphere",
    "matrices_to_quaternions",
    "matrices_to_rotation",
    "poses_to_se3",
    "prepare_inputs",
    "quaternions_to_matrices",
    "rotations_to_matrices",
    "se3_to_poses",
    "sphere_to_lonlat",
    "to_float_times",
]


# -- longitude / latitude ---------------------------------------------------------------


def _first_bad(mask: Array) -> int:
    return int(np.flatnonzero(np.ravel(mask))[0])


def lonlat_to_sphere(
    lon: ArrayLike, lat: ArrayLike, degrees: bool = True, colatitude: bool = False
) -> Array:
    r"""Unit vectors :math:`(\cos\varphi\cos\lambda,\ \cos\varphi\sin\lambda,\ \sin\varphi)`.

    Converts longitudes :math:`\lambda` and latitudes :math:`\varphi` to points of
    ``Sphere(2)``, the data :func:`fit` takes; :func:`sphere_to_lonlat` converts back.

    .. math::

        x = \bigl(\cos\varphi\cos\lambda,\ \cos\varphi\sin\lambda,\ \sin\varphi\bigr)

    Parameters
    ----------
    lon, lat : array_like, broadcastable
        Longitudes :math:`\lambda` (any value, any convention) and latitudes
        :math:`\varphi` in [-90, 90] (or colatitudes :math:`90 - \varphi` in [0, 180]
        with ``colatitude=True``), in degrees, or radians with ``degrees=False``.
    degrees : bool
        Angles in degrees (default) or radians.
    colatitude : bool
        ``lat`` holds colatitudes (angles from the north pole).

    Returns
    -------
    ndarray, shape ``(*broadcast shape, 3)``
        Points on :math:`\mathbb S^2` (north pole ``(0, 0, 1)``, ``(1, 0, 0)`` at
        longitude 0 on the equator).

    Raises
    ------
    ValueError
        For a latitude out of range, or NaN / inf anywhere, naming the first bad row
        (and suggesting ``colatitude=True`` for a latitude in (90, 180]).

    See Also
    --------
    sphere_to_lonlat : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> casteljau.lonlat_to_sphere([0, 90, 10], [0, 0, 90]).round(6) + 0.0
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    >>> np.round(casteljau.lonlat_to_sphere(45, 30), 6)
    array([0.612372, 0.612372, 0.5     ])
    """
    lon, lat = np.broadcast_arrays(np.asarray(lon, dtype=float), np.asarray(lat, dtype=float))
    quarter = 90.0 if degrees else np.pi / 2
    name = "colatitude" if colatitude else "latitude"
    lo, hi = (0.0, 2 * quarter) if colatitude else (-quarter, quarter)
    bad_lon = ~np.isfinite(lon)
    bad_lat = ~((lat >= lo) & (lat <= hi))  # also NaN
    bad = bad_lon | bad_lat
    if np.any(bad):
        i = _first_bad(bad)
        if bad_lon.ravel()[i]:
            raise ValueError(f"row {i}: longitude is {lon.ravel()[i]} (must be finite)")
        unit = "degrees" if degrees else "radians"
        value = lat.ravel()[i]
        hint = (
            "; pass colatitude=True if the column holds colatitudes"
            if not colatitude and hi < value <= 2 * hi
            else ""
        )
        raise ValueError(f"row {i}: {name} {value:g} is not in [{lo:g}, {hi:g}] ({unit}){hint}")
    if degrees:
        lon, lat = np.deg2rad(lon), np.deg2rad(lat)
    if colatitude:
        sin_lat, cos_lat = np.cos(lat), np.sin(lat)
    else:
        sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    return np.stack([cos_lat * np.cos(lon), cos_lat * np.sin(lon), sin_lat], axis=-1)


def longitude_convention(lon: ArrayLike, degrees: bool = True) -> str | float:
    """The convention of a track's longitudes, for :func:`sphere_to_lonlat`.

    So that a fitted track can be given back in the longitudes its data came in:

    * ``"360"`` for a track in [0, 360), ``"180"`` for one in (-180, 180] (a track in
      both, i.e. in [0, 180], gets the one whose boundary it stays away from);
    * for an unwrapped track, continuous across 0 or ±180 and outside both ranges
      (say 350 → 370), the first longitude as a float: a *reference*, so that points
      converted back continue the track continuously from there.

    Parameters
    ----------
    lon : array_like
        The track's longitudes (NaN and inf are ignored).
    degrees : bool
        Degrees (default) or radians.

    Returns
    -------
    str or float
        ``"180"``, ``"360"``, or a reference longitude; ``"180"`` for no finite
        longitude.

    See Also
    --------
    sphere_to_lonlat : Takes the convention.

    Examples
    --------
    >>> import casteljau
    >>> casteljau.longitude_convention([10, 200, 350])
    '360'
    >>> casteljau.longitude_convention([-170, 10])
    '180'
    >>> casteljau.longitude_convention([350, 365, 370])  # unwrapped past 360
    350.0
    >>> points = casteljau.lonlat_to_sphere([350, 365, 370], [0, 0, 0])
    >>> casteljau.sphere_to_lonlat(points, convention=350.0)[0]
    array([350., 365., 370.])
    """
    lon = np.asarray(lon, dtype=float).ravel()
    lon = lon[np.isfinite(lon)]
    half = 180.0 if degrees else np.pi
    if lon.size == 0:
        return "180"
    in_360 = bool(np.all((lon >= 0) & (lon < 2 * half)))
    in_180 = bool(np.all((lon > -half) & (lon <= half)))
    jumps = bool(np.any(np.abs(np.diff(lon)) > half))
    if in_360 and in_180:
        return "360" if np.mean(lon) > half / 2 else "180"
    if in_360:
        return "360"
    if in_180:
        return "180"
    if jumps:  # wrapped, in neither range: the closer one
        return "360" if np.mean(lon) > 0 else "180"
    return float(lon[0])


def longitude_conventions(lon: ArrayLike, starts: ArrayLike, degrees: bool = True) -> list:
    """:func:`longitude_convention` of many tracks at once, track ``k`` being
    ``lon[starts[k]:starts[k + 1]]`` (finite, at least one longitude each).

    The same answers as one call per track: the tests of the ranges and the jumps are
    exact, and a track whose mean lies within rounding of a boundary (where a sum in
    another order could fall on the other side) gets its mean as ``numpy.mean`` has it.
    """
    lon = np.asarray(lon, dtype=float)
    starts = np.asarray(starts)
    if lon.size == 0:
        return ["180"] * max(len(starts) - 1, 0)
    half = 180.0 if degrees else np.pi
    first, count = starts[:-1], np.diff(starts)
    in_360 = np.logical_and.reduceat((lon >= 0) & (lon < 2 * half), first)
    in_180 = np.logical_and.reduceat((lon > -half) & (lon <= half), first)
    step = np.zeros(len(lon), dtype=bool)
    step[1:] = np.abs(np.diff(lon)) > half
    step[first] = False  # no jump between two tracks
    jumps = np.logical_or.reduceat(step, first)
    mean = np.add.reduceat(lon, first) / count
    for boundary in (half / 2, 0.0):
        for k in np.flatnonzero(np.abs(mean - boundary) <= 1e-9 * half):
            mean[k] = np.mean(lon[starts[k] : starts[k + 1]])
    out: list = []
    for k in range(len(first)):
        if in_360[k] and in_180[k]:
            out.append("360" if mean[k] > half / 2 else "180")
        elif in_360[k]:
            out.append("360")
        elif in_180[k]:
            out.append("180")
        elif jumps[k]:
            out.append("360" if mean[k] > 0 else "180")
        else:
            out.append(float(lon[first[k]]))
    return out


def sphere_to_lonlat(
    x: ArrayLike,
    degrees: bool = True,
    convention: str | float = "180",
    colatitude: bool = False,
) -> tuple[Array, Array]:
    r"""Longitudes and latitudes of unit vectors (inverse of :func:`lonlat_to_sphere`).

    With :math:`x = (x_1, x_2, x_3)`,
    :math:`\lambda = \operatorname{atan2}(x_2, x_1)` and
    :math:`\varphi = \operatorname{atan2}\bigl(x_3, \sqrt{x_1^2 + x_2^2}\bigr)`, the
    longitudes then put in the requested convention.

    Parameters
    ----------
    x : array_like, shape ``(..., 3)``
        Points on :math:`\mathbb S^2` (not checked; the direction is what counts).
    degrees : bool
        Degrees (default) or radians.
    convention : ``"180"``, ``"360"``, ``"unwrap"`` or float
        Longitudes in (-180, 180] (``"180"``) or [0, 360) (``"360"``); or continuous
        along the first axis (a track), ``numpy.unwrap``-ed, starting within half a turn
        of a reference longitude (a float, e.g. from :func:`longitude_convention`;
        ``"unwrap"`` is reference 0).
    colatitude : bool
        Return colatitudes (angle from the north pole) instead of latitudes.

    Returns
    -------
    lon : ndarray, shape ``(...)``
        Longitudes in the convention asked for (at the poles the longitude is
        arbitrary: ``arctan2(y, x)`` of rounding-level components).
    lat : ndarray, shape ``(...)``
        Latitudes (or colatitudes) from ``arctan2(z, hypot(x, y))``, accurate up to
        the poles.

    Raises
    ------
    ValueError
        For ``x`` whose last axis is not of length 3, or an unknown ``convention``.

    See Also
    --------
    lonlat_to_sphere : The inverse.
    longitude_convention : The convention of given longitudes.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> points = casteljau.lonlat_to_sphere([170, 190, 200], [10, 20, 30])
    >>> lon, lat = casteljau.sphere_to_lonlat(points)
    >>> lon.round(6), lat.round(6)
    (array([ 170., -170., -160.]), array([10., 20., 30.]))
    >>> casteljau.sphere_to_lonlat(points, convention="360")[0].round(6)
    array([170., 190., 200.])
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (3,):
        raise ValueError(f"points on S² must have trailing shape (3,), got {x.shape}")
    lon = np.arctan2(x[..., 1], x[..., 0])
    lat = np.arctan2(x[..., 2], np.hypot(x[..., 0], x[..., 1]))
    turn = 360.0 if degrees else 2 * np.pi
    if degrees:
        lon, lat = np.rad2deg(lon), np.rad2deg(lat)
    if colatitude:
        lat = turn / 4 - lat
    if isinstance(convention, str):
        if convention == "180":
            r = np.mod(turn / 2 - lon, turn)
            lon = turn / 2 - np.where(r >= turn, r - turn, r)
        elif convention == "360":
            lon = np.mod(lon, turn)
            lon = np.where(lon >= turn, lon - turn, lon)
        elif convention == "unwrap":
            lon = _unwrap(lon, 0.0, turn)
        else:
            raise ValueError(
                f'convention must be "180", "360", "unwrap" or a reference longitude, '
                f"got {convention!r}"
            )
    else:
        lon = _unwrap(lon, float(convention), turn)
    return lon, lat


def _unwrap(lon: Array, reference: float, turn: float) -> Array:
    """Continuous along axis 0, the first value within half a turn of ``reference``."""
    if lon.ndim == 0:
        return lon + turn * np.round((reference - lon) / turn)
    lon = np.unwrap(lon, period=turn, axis=0)
    return lon + turn * np.round((reference - lon[:1]) / turn)


# -- times ----------------------------------------------------------------------------

_UNITS = {
    "ns": ("ns", 1),
    "us": ("us", 10**3),
    "µs": ("us", 10**3),
    "ms": ("ms", 10**6),
    "s": ("s", 10**9),
    "sec": ("s", 10**9),
    "second": ("s", 10**9),
    "seconds": ("s", 10**9),
    "min": ("min", 60 * 10**9),
    "minute": ("min", 60 * 10**9),
    "minutes": ("min", 60 * 10**9),
    "h": ("h", 3600 * 10**9),
    "hour": ("h", 3600 * 10**9),
    "hours": ("h", 3600 * 10**9),
    "D": ("D", 86400 * 10**9),
    "d": ("D", 86400 * 10**9),
    "day": ("D", 86400 * 10**9),
    "days": ("D", 86400 * 10**9),
    "W": ("W", 7 * 86400 * 10**9),
    "week": ("W", 7 * 86400 * 10**9),
    "weeks": ("W", 7 * 86400 * 10**9),
}


def _unit(unit: str) -> tuple[str, int]:
    """Canonical name and length in nanoseconds of a time unit."""
    try:
        return _UNITS[unit]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown time unit {unit!r}; use one of ns, us, ms, s, min, h, D, W"
        ) from None


def _is_pandas(obj: Any) -> bool:
    return type(obj).__module__.split(".")[0] == "pandas"


def _from_pandas(obj: Any) -> Any:
    """A numpy array (datetime64[ns], timedelta64[ns] or plain) from a pandas object."""
    import pandas as pd

    if isinstance(obj, pd.Timestamp):
        if obj.tzinfo is not None:
            obj = obj.tz_convert("UTC").tz_localize(None)
        return np.datetime64(obj.as_unit("ns").value, "ns")
    if isinstance(obj, pd.Timedelta):
        return np.timedelta64(obj.as_unit("ns").value, "ns")
    if isinstance(obj, pd.DataFrame):
        raise ValueError("times must be one column (a Series), not a DataFrame")
    if isinstance(obj, (pd.Series, pd.Index)):
        dtype = obj.dtype
        if isinstance(dtype, pd.DatetimeTZDtype):
            obj = obj.dt.tz_convert(None) if isinstance(obj, pd.Series) else obj.tz_convert(None)
            dtype = obj.dtype
        if pd.api.types.is_datetime64_dtype(dtype):
            return obj.to_numpy(dtype="datetime64[ns]")
        if pd.api.types.is_timedelta64_dtype(dtype):
            return obj.to_numpy(dtype="timedelta64[ns]")
        if pd.api.types.is_numeric_dtype(dtype):
            return obj.to_numpy(dtype=float, na_value=np.nan)
        return obj.to_numpy(dtype=object)
    return obj


def _utc_naive(value: _dt.datetime) -> _dt.datetime:
    if value.tzinfo is not None and value.utcoffset() is not None:
        value = value.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return value


#: The first and last microsecond that ``datetime64[ns]`` holds (1677-09-21 to 2262-04-11):
#: later or earlier times would wrap around silently when converted to nanoseconds.
_NS_FIRST_US = np.datetime64(-(2**63 // 1000) + 1, "us")
_NS_LAST_US = np.datetime64((2**63 - 1) // 1000, "us")
_NS_RANGE = "1677-09-22 to 2262-04-11, the dates that datetime64[ns] holds"


def _outside_ns(stamps: Array) -> Array:
    """Where ``datetime64`` values of a unit coarser than ns lie outside ``datetime64[ns]``."""
    us = stamps.astype("datetime64[us]")
    return (us < _NS_FIRST_US) | (us > _NS_LAST_US)  # NaT compares False


def _to_ns(stamp: np.datetime64, value: Any, row: int) -> np.datetime64:
    if _outside_ns(np.asarray(stamp)):
        shown = repr(str(value)) if isinstance(value, str) else repr(value)
        raise ValueError(f"times: row {row}: {shown} is outside {_NS_RANGE}")
    return stamp.astype("datetime64[ns]")


def _parse_one(value: Any, row: int) -> np.datetime64:
    """One datetime-like object to ``datetime64[ns]`` (aware times converted to UTC)."""
    if value is None or (isinstance(value, float) and np.isnan(value)):
        raise ValueError(f"times: row {row} is missing")
    if _is_pandas(value):
        value = _from_pandas(value)
    if isinstance(value, np.datetime64):
        if np.isnat(value):
            raise ValueError(f"times: row {row} is missing (NaT)")
        return _to_ns(value, value, row)
    if isinstance(value, _dt.datetime):
        return _to_ns(np.datetime64(_utc_naive(value), "us"), value, row)
    if isinstance(value, _dt.date):
        return _to_ns(np.datetime64(value, "D"), value, row)
    if isinstance(value, (str, bytes)):
        text = value.decode() if isinstance(value, bytes) else value
        text = text.strip()
        if text.endswith("Z"):  # Python < 3.11 does not read the "Z" suffix
            text = text[:-1] + "+00:00"
        try:
            parsed = _dt.datetime.fromisoformat(text)
        except ValueError:
            raise ValueError(
                f"times: row {row}: cannot parse {str(value)!r} as an ISO-8601 date/time"
            ) from None
        return _to_ns(np.datetime64(_utc_naive(parsed), "us"), value, row)
    raise ValueError(f"times: row {row}: {value!r} is not a date/time")


def _datetimes(t: Any) -> Array | None:
    """``t`` as ``datetime64[ns]`` if it holds dates/times, else ``None`` (numbers)."""
    if _is_pandas(t):
        t = _from_pandas(t)
    if isinstance(t, (np.datetime64, _dt.datetime, _dt.date, str, bytes)):
        return _parse_one(t, 0)
    arr = np.asarray(t) if not isinstance(t, np.ndarray) else t
    kind = arr.dtype.kind
    if kind == "M":
        out = _datetime64_ns(arr)
    elif kind in "US":
        out = _numpy_strings(arr)
        if out is None:
            out = _parse_objects(arr)
    elif kind == "O":
        flat = arr.ravel()
        probe = next((v for v in flat if v is not None), None)
        if isinstance(probe, (int, float, np.number)) and not isinstance(probe, np.datetime64):
            return None
        out = _parse_objects(arr)
    else:
        return None
    missing = np.isnat(out)
    if np.any(missing):
        raise ValueError(f"times: row {_first_bad(missing)} is missing (NaT)")
    return out


def _datetime64_ns(arr: Array) -> Array:
    """``datetime64`` of any unit as ``datetime64[ns]``, refusing what does not fit."""
    unit = np.datetime_data(arr.dtype)[0]
    if unit in ("ns", "ps", "fs", "as"):
        return arr.astype("datetime64[ns]")
    outside = _outside_ns(arr)
    if np.any(outside):
        i = _first_bad(outside)
        raise ValueError(f"times: row {i}: {arr.ravel()[i]} is outside {_NS_RANGE}")
    return arr.astype("datetime64[ns]")


def _numpy_strings(arr: Array) -> Array | None:
    """NumPy's reading of an array of naive ISO strings, or ``None`` where the one-by-one
    parser must decide: time zones, NumPy's words ``now`` and ``today`` (no ISO-8601),
    times outside ``datetime64[ns]``."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            out = arr.astype("datetime64")  # the unit the strings need
    except (ValueError, UserWarning, DeprecationWarning):
        return None
    short = np.char.str_len(arr) <= 7
    if np.any(short):
        words = np.char.lower(np.char.strip(arr[short].astype(str)))
        if np.any((words == "now") | (words == "today")):
            return None
    if np.datetime_data(out.dtype)[0] not in ("ns", "ps", "fs", "as") and np.any(_outside_ns(out)):
        return None
    return out.astype("datetime64[ns]")


#: The ISO-8601 forms that pandas reads, many strings in one call, to exactly the value that
#: the parser of one string (``datetime.fromisoformat``, on every supported Python) gives: a
#: date, optionally a time to the minute, second, millisecond or microsecond after "T" or a
#: space, then optionally "Z" or a UTC offset ``±HH:MM``.  Other strings go one by one.
_ISO_COMMON = (
    r"\d{4}-\d{2}-\d{2}(?:[T ]\d{2}:\d{2}(?::\d{2}(?:\.\d{3}|\.\d{6})?)?(?:Z|[+-]\d{2}:\d{2})?)?"
)

#: Below this many values one pandas call costs more than reading them one by one.
_VECTORISED_FROM = 128


def _parse_strings(flat: Array) -> Array:
    """``datetime64[ns]`` of the common ISO-8601 strings of ``flat`` (one object array), read
    by pandas in one call; NaT for every other entry (and for all of them without pandas
    or for a short array).  pandas is used only if it is imported already."""
    out = np.full(len(flat), np.datetime64("NaT", "ns"))
    pd = sys.modules.get("pandas")
    if pd is None or len(flat) < _VECTORISED_FROM:
        return out
    strings = pd.api.types.infer_dtype(flat, skipna=True) == "string"
    series = pd.Series(flat, dtype="str" if strings else object, copy=False)  # "str": faster
    common = series.str.fullmatch(_ISO_COMMON).to_numpy(dtype=bool, na_value=False)
    if not np.any(common):
        return out
    parsed = pd.to_datetime(series[common], format="ISO8601", utc=True, errors="coerce")
    stamps = parsed.dt.tz_convert(None).to_numpy()  # pandas' own unit: no wrap-around yet
    if np.datetime_data(stamps.dtype)[0] != "ns":
        stamps = np.where(_outside_ns(stamps), np.datetime64("NaT"), stamps)
    out[common] = stamps.astype("datetime64[ns]")
    return out


def _read_objects(flat: Array) -> Array:
    """``datetime64[ns]`` of a 1-d object array, NaT where an entry is missing or is not a
    date/time (:func:`_parse_one` says why): common ISO strings read in one pandas call,
    the others one by one."""
    out = _parse_strings(flat)
    for i in np.flatnonzero(np.isnat(out)):
        try:
            out[i] = _parse_one(flat[i], int(i))
        except ValueError:
            pass
    return out


def _parse_objects(arr: Array) -> Array:
    """:func:`_read_objects` of any shape, raising for the first entry that is no date/time."""
    flat = arr.ravel()
    out = _read_objects(flat)
    for i in np.flatnonzero(np.isnat(out)):
        _parse_one(flat[i], int(i))  # raises, unless the entry is a NaT itself
    return out.reshape(arr.shape)


def _timedeltas(t: Any) -> Array | None:
    if _is_pandas(t):
        t = _from_pandas(t)
    arr = np.asarray(t)
    return arr.astype("timedelta64[ns]") if arr.dtype.kind == "m" else None


def _numbers(t: Any, name: str = "times") -> Array:
    try:
        return np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be numbers or dates/times (datetime64, datetime, ISO-8601 strings, "
            f"pandas), got {type(t).__name__}"
        ) from None


@dataclass(frozen=True)
class TimeAxis:
    """How float times relate to calendar times: ``t = (time - origin) / unit``.

    A curve fitted to dates/times keeps one as ``curve.time_axis``, so that it can be
    evaluated at dates/times and give its domain in them.  The unit matters for a
    fixed λ (the acceleration scales as time⁻³), not for an automatic one.

    Parameters
    ----------
    origin : numpy.datetime64 or None
        The date/time of ``t = 0`` (stored with nanosecond resolution, UTC for
        time-zone-aware input), or ``None`` for times that were numbers to begin
        with, in which case ``unit`` only labels them.
    unit : str
        One of ``ns, us, ms, s, min, h, D, W`` (aliases such as ``"hours"`` are
        accepted and normalised).

    Attributes
    ----------
    origin : numpy.datetime64 or None
        As given, in nanoseconds.
    unit : str
        The canonical name of the unit.
    nanoseconds : int
        The length of one unit.

    Raises
    ------
    ValueError
        For an unknown unit, or an origin that is not one date/time.

    See Also
    --------
    to_float_times : Float times and their axis from dates/times.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> axis = casteljau.TimeAxis(np.datetime64("2024-01-01"), "hours")
    >>> axis.unit
    'h'
    >>> float(axis.to_float(np.datetime64("2024-01-02T06:00")))
    30.0
    >>> axis.to_datetime([1.5])
    array(['2024-01-01T01:30:00.000000000'], dtype='datetime64[ns]')
    """

    origin: np.datetime64 | None
    unit: str = "h"

    def __post_init__(self):
        unit, _ = _unit(self.unit)
        object.__setattr__(self, "unit", unit)
        if self.origin is not None:
            origin = _datetimes(self.origin)
            if origin is None or np.ndim(origin) != 0:
                raise ValueError(f"TimeAxis: origin must be one date/time, got {self.origin!r}")
            object.__setattr__(self, "origin", np.datetime64(origin, "ns"))

    @property
    def nanoseconds(self) -> int:
        """Length of one unit in nanoseconds."""
        return _unit(self.unit)[1]

    def to_float(self, t: Any) -> Array:
        """Float times of dates/times (or durations); numbers are returned as they are."""
        delta = _timedeltas(t)
        if delta is None:
            stamps = _datetimes(t)
            if stamps is None:
                return _numbers(t)
            if self.origin is None:
                raise ValueError(
                    "these times are dates/times, but the time axis has no date origin "
                    "(the curve was fitted with numeric times)"
                )
            delta = stamps - self.origin
            # 2**63 ns are 292 years: a difference beyond wraps around (its sign flips)
            wrapped = (stamps > self.origin) != (delta > np.timedelta64(0, "ns"))
            if np.any(wrapped):
                i = _first_bad(wrapped)
                raise ValueError(
                    f"times: row {i}: {np.ravel(stamps)[i]} is more than 292 years from "
                    f"{self.origin}, further than nanosecond differences reach"
                )
        return delta.astype(np.int64) / self.nanoseconds

    def to_datetime(self, t: ArrayLike) -> Array:
        """Dates/times (``datetime64[ns]``) of float times (rounded to the nanosecond)."""
        if self.origin is None:
            raise ValueError("the time axis has no date origin (times were numbers)")
        t = _numbers(t)
        if not np.all(np.isfinite(t)):
            raise ValueError("times contain NaN or inf")
        ns = np.round(t * self.nanoseconds).astype(np.int64)
        return self.origin + ns.astype("timedelta64[ns]")

    def to_dict(self) -> dict:
        """``{"origin": ISO string with nanoseconds or None, "unit": str}`` (for saving)."""
        origin = None if self.origin is None else str(np.datetime_as_string(self.origin, "ns"))
        return {"origin": origin, "unit": self.unit}

    @classmethod
    def from_dict(cls, d: dict) -> TimeAxis:
        """Inverse of :meth:`to_dict`."""
        origin = d.get("origin")
        return cls(None if origin is None else np.datetime64(origin, "ns"), d.get("unit", "h"))


def to_float_times(t: Any, unit: str = "h") -> tuple[Array, TimeAxis]:
    """Float times and their :class:`TimeAxis`.

    Dates/times (``numpy.datetime64``, Python ``datetime`` / ``date``, ISO-8601 strings,
    pandas ``Timestamp`` / ``DatetimeIndex`` / datetime ``Series``; time-zone-aware
    ones are taken in UTC) become float times in ``unit`` since the first time, which
    is the origin.  Durations (``timedelta64``, pandas ``Timedelta``) become floats in
    ``unit``, with no origin.  Integer and float arrays are returned as they are (as
    floats), with ``TimeAxis(None, unit)``.  A missing or unparseable time raises
    ``ValueError`` naming its row.

    :func:`fit` does this itself for dates/times in ``t``; this function is for
    doing it by hand (to choose the origin, or to evaluate a curve at float times).

    Parameters
    ----------
    t : array_like
        Dates/times, durations, or numbers.
    unit : str
        The unit of the float times (``"h"``, ``"min"``, ``"s"``, ``"D"``, ...).

    Returns
    -------
    times : ndarray
        Float times, the first date/time at 0.
    axis : TimeAxis
        Their origin and unit.

    Raises
    ------
    ValueError
        For an unknown unit, or a missing or unparseable time (naming its row).

    Examples
    --------
    >>> import casteljau
    >>> t, axis = casteljau.to_float_times(["2024-03-01T00:00", "2024-03-01T06:30", "2024-03-02"])
    >>> t
    array([ 0. ,  6.5, 24. ])
    >>> axis
    TimeAxis(origin=np.datetime64('2024-03-01T00:00:00.000000000'), unit='h')
    >>> casteljau.to_float_times(["2024-03-01", "2024-03-03"], unit="D")[0]
    array([0., 2.])
    """
    _unit(unit)
    delta = _timedeltas(t)
    if delta is not None:
        return delta.astype(np.int64) / _unit(unit)[1], TimeAxis(None, unit)
    stamps = _datetimes(t)
    if stamps is None:
        return _numbers(t), TimeAxis(None, unit)
    axis = TimeAxis(stamps.ravel()[0] if stamps.ndim else stamps, unit)
    return axis.to_float(stamps), axis


def curve_times(curve: Any, t: Any) -> Array:
    """Evaluation times of a curve as floats (absolute: the curve's ``origin`` included).

    Dates/times and durations go through the curve's ``time_axis`` (set when it was
    fitted to dates/times); numbers are checked as ``curve(t)`` checks them.
    """
    from .validation import as_real_array

    axis = getattr(curve, "time_axis", None)
    dated = axis is not None and axis.origin is not None
    try:
        is_time = _timedeltas(t) is not None or _datetimes(t) is not None
    except ValueError:
        if dated:
            raise
        is_time = False  # e.g. a string that is no date: refused below as not a number
    if is_time:
        if axis is None or (axis.origin is None and _datetimes(t) is not None):
            raise ValueError(
                "this curve has numeric times (it was not fitted to dates/times); "
                "evaluate it at numbers"
            )
        return axis.to_float(t)
    return as_real_array(t, "t (the evaluation times)")


# -- rotations ----------------------------------------------------------------------------


def _is_rotation(obj: Any) -> bool:
    return type(obj).__module__.startswith("scipy.spatial.transform") and hasattr(obj, "as_matrix")


def quaternions_to_matrices(q: ArrayLike, scalar_first: bool = False) -> Array:
    r"""Rotation matrices ``(..., 3, 3)`` of quaternions ``(..., 4)``, normalised first.

    Order ``(x, y, z, w)`` as scipy (``scalar_first=True``: ``(w, x, y, z)``); ``q`` and
    ``-q`` give the same rotation.  A zero or non-finite quaternion raises ``ValueError``.
    For a unit quaternion :math:`(x, y, z, w)`,

    .. math::

        R = \begin{pmatrix}
            1 - 2(y^2 + z^2) & 2(xy - zw) & 2(xz + yw) \\
            2(xy + zw) & 1 - 2(x^2 + z^2) & 2(yz - xw) \\
            2(xz - yw) & 2(yz + xw) & 1 - 2(x^2 + y^2)
        \end{pmatrix}.

    Parameters
    ----------
    q : array_like, shape ``(..., 4)``
        Quaternions, not necessarily of unit norm.
    scalar_first : bool
        ``(w, x, y, z)`` order instead of scipy's ``(x, y, z, w)``.

    Returns
    -------
    ndarray, shape ``(..., 3, 3)``
        Rotation matrices, points of ``Rotations(3)``.

    Raises
    ------
    ValueError
        For a last axis not of length 4, or a zero or non-finite quaternion.

    See Also
    --------
    matrices_to_quaternions : The inverse.

    Examples
    --------
    A quarter turn about z, in both orders:

    >>> import numpy as np, casteljau
    >>> c = np.cos(np.pi / 4)
    >>> casteljau.quaternions_to_matrices([0, 0, c, c]).round(6) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    >>> bool(np.allclose(casteljau.quaternions_to_matrices([c, 0, 0, c], scalar_first=True),
    ...                  casteljau.quaternions_to_matrices([0, 0, c, c])))
    True
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have trailing shape (4,), got {q.shape}")
    norm = np.sqrt(np.sum(q * q, axis=-1))
    bad = ~(np.isfinite(norm) & (norm > 0))
    if np.any(bad):
        raise ValueError(f"quaternion {_first_bad(bad)} is zero or not finite")
    q = q / norm[..., None]
    if scalar_first:
        w, x, y, z = np.moveaxis(q, -1, 0)
    else:
        x, y, z, w = np.moveaxis(q, -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def rotations_to_matrices(rotations: Any, scalar_first: bool = False) -> Array:
    """SO(3) matrices from a scipy ``Rotation`` (one or a stack), quaternions or matrices.

    Quaternions have shape ``(..., 4)``, scalar-last as scipy unless ``scalar_first``;
    arrays of shape ``(..., 3, 3)`` are returned as float arrays.

    Parameters
    ----------
    rotations : scipy.spatial.transform.Rotation or array_like
        A ``Rotation``, quaternions ``(..., 4)`` or matrices ``(..., 3, 3)``.
    scalar_first : bool
        Quaternions in ``(w, x, y, z)`` order.

    Returns
    -------
    ndarray, shape ``(..., 3, 3)``
        Rotation matrices.

    Raises
    ------
    ValueError
        For an array of another shape, or a zero or non-finite quaternion.

    See Also
    --------
    matrices_to_rotation : Back to a scipy ``Rotation``.

    Examples
    --------
    >>> import casteljau
    >>> from scipy.spatial.transform import Rotation
    >>> turns = Rotation.from_euler("z", [[0], [90]], degrees=True)
    >>> casteljau.rotations_to_matrices(turns).shape
    (2, 3, 3)
    """
    if _is_rotation(rotations):
        return np.asarray(rotations.as_matrix(), dtype=float)
    arr = np.asarray(rotations, dtype=float)
    if arr.shape[-1:] == (4,):
        return quaternions_to_matrices(arr, scalar_first)
    if arr.shape[-2:] == (3, 3):
        return arr
    raise ValueError(
        "rotations must be a scipy Rotation, quaternions of shape (..., 4) or matrices of "
        f"shape (..., 3, 3), got shape {arr.shape}"
    )


def matrices_to_rotation(matrices: ArrayLike):
    """A scipy ``Rotation`` (a stack for ``(m, 3, 3)``) of SO(3) matrices, such as ``curve(t)``.

    Parameters
    ----------
    matrices : array_like, shape ``(3, 3)`` or ``(m, 3, 3)``
        Rotation matrices.

    Returns
    -------
    scipy.spatial.transform.Rotation
        One rotation, or a stack of ``m``.

    Raises
    ------
    ValueError
        For another shape.

    See Also
    --------
    rotations_to_matrices : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> quarter = casteljau.quaternions_to_matrices([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    >>> rotation = casteljau.matrices_to_rotation(quarter)
    >>> rotation.as_euler("xyz", degrees=True).round(6) + 0.0
    array([ 0.,  0., 90.])
    """
    from scipy.spatial.transform import Rotation

    m = np.asarray(matrices, dtype=float)
    if m.shape[-2:] != (3, 3) or m.ndim > 3:
        raise ValueError(f"need matrices of shape (3, 3) or (m, 3, 3), got {m.shape}")
    return Rotation.from_matrix(m)


def matrices_to_quaternions(
    matrices: ArrayLike, scalar_first: bool = False, continuous: bool = True
) -> Array:
    """Unit quaternions ``(..., 4)`` of SO(3) matrices.

    With ``continuous`` (default), signs are chosen along the first axis so that
    consecutive quaternions have a non-negative inner product (no jumps from ``q`` to
    ``-q`` in a resampled track); the first has a non-negative scalar part.

    Parameters
    ----------
    matrices : array_like, shape ``(..., 3, 3)``
        Rotation matrices (e.g. a fitted curve's points).
    scalar_first : bool
        Return ``(w, x, y, z)`` instead of scipy's ``(x, y, z, w)``.
    continuous : bool
        Choose the signs for continuity along the first axis.

    Returns
    -------
    ndarray, shape ``(..., 4)``
        Unit quaternions.

    Raises
    ------
    ValueError
        For matrices of another shape.

    See Also
    --------
    quaternions_to_matrices : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> quarter = casteljau.quaternions_to_matrices([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    >>> casteljau.matrices_to_quaternions(np.stack([np.eye(3), quarter])).round(6)
    array([[0.      , 0.      , 0.      , 1.      ],
           [0.      , 0.      , 0.707107, 0.707107]])
    >>> casteljau.matrices_to_quaternions(quarter, scalar_first=True).round(6)
    array([0.707107, 0.      , 0.      , 0.707107])
    """
    m = np.asarray(matrices, dtype=float)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"need matrices of shape (..., 3, 3), got {m.shape}")
    flat = m.reshape(-1, 3, 3)
    q = np.asarray(matrices_to_rotation(flat).as_quat()).reshape((*m.shape[:-2], 4))
    if continuous and q.ndim == 1:
        q = -q if q[3] < 0 else q
    elif continuous and len(q) > 0:
        flips = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0, -1.0, 1.0)
        sign = np.cumprod(np.concatenate([np.ones((1, *flips.shape[1:])), flips]), axis=0)
        sign = sign * np.where(q[0, ..., 3] < 0, -1.0, 1.0)
        q = q * sign[..., None]
    if scalar_first:
        q = np.concatenate([q[..., 3:], q[..., :3]], axis=-1)
    return q


def poses_to_se3(rotations: Any, translations: ArrayLike, scalar_first: bool = False) -> Array:
    """Points of ``SpecialEuclidean(3)``, flat ``(..., 12)``, from rotations and translations.

    ``rotations`` as for :func:`rotations_to_matrices` (a ``Rotation``, quaternions or
    matrices), ``translations`` of shape ``(..., 3)``.  The layout is
    ``(R.ravel(), p)`` (:meth:`SpecialEuclidean.point`).

    Parameters
    ----------
    rotations : scipy.spatial.transform.Rotation or array_like
        Orientations: a ``Rotation``, quaternions ``(..., 4)`` or matrices ``(..., 3, 3)``.
    translations : array_like, shape ``(..., 3)``
        Positions, one per rotation.
    scalar_first : bool
        Quaternions in ``(w, x, y, z)`` order.

    Returns
    -------
    ndarray, shape ``(..., 12)``
        Points of ``SpecialEuclidean(3)``.

    Raises
    ------
    ValueError
        For rotations or translations of the wrong shape, or different batch shapes.

    See Also
    --------
    se3_to_poses : The inverse.

    Examples
    --------
    >>> import casteljau
    >>> from scipy.spatial.transform import Rotation
    >>> turns = Rotation.from_euler("z", [[0], [90]], degrees=True)
    >>> poses = casteljau.poses_to_se3(turns, [[0, 0, 0], [1, 2, 3]])
    >>> poses.shape
    (2, 12)
    >>> quaternions, translations = casteljau.se3_to_poses(poses)
    >>> quaternions.round(6)
    array([[0.      , 0.      , 0.      , 1.      ],
           [0.      , 0.      , 0.707107, 0.707107]])
    >>> translations
    array([[0., 0., 0.],
           [1., 2., 3.]])
    """
    r = rotations_to_matrices(rotations, scalar_first)
    p = np.asarray(translations, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"translations must have trailing shape (3,), got {p.shape}")
    if r.shape[:-2] != p.shape[:-1]:
        raise ValueError(
            f"rotations of batch shape {r.shape[:-2]} but translations of batch shape "
            f"{p.shape[:-1]}"
        )
    return SpecialEuclidean(3).point(r, p)


def se3_to_poses(points: ArrayLike, scalar_first: bool = False) -> tuple[Array, Array]:
    """Quaternions ``(..., 4)`` (continuous signs) and translations ``(..., 3)`` of SE(3) points.

    The inverse of :func:`poses_to_se3`, e.g. for a fitted curve's points
    ``curve(t)`` on ``SpecialEuclidean(3)``.

    Parameters
    ----------
    points : array_like, shape ``(..., 12)``
        Points of ``SpecialEuclidean(3)``.
    scalar_first : bool
        Return quaternions in ``(w, x, y, z)`` order.

    Returns
    -------
    quaternions : ndarray, shape ``(..., 4)``
        Unit quaternions, signs continuous along the first axis
        (:func:`matrices_to_quaternions`).
    translations : ndarray, shape ``(..., 3)``
        Positions.

    See Also
    --------
    poses_to_se3 : The inverse.

    Examples
    --------
    >>> import numpy as np, casteljau
    >>> pose = casteljau.poses_to_se3(np.eye(3), [1.0, 2.0, 3.0])
    >>> casteljau.se3_to_poses(pose)
    (array([0., 0., 0., 1.]), array([1., 2., 3.]))
    """
    se3 = SpecialEuclidean(3)
    r, p = se3.split(points)
    return matrices_to_quaternions(r, scalar_first), p


# -- data on a manifold ----------------------------------------------------------------------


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
        raise ValueError(f"{manifold!r}: data point {_first_bad(bad)} contains NaN or inf")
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
                f"homogeneous matrix {_first_bad(bad)} does not end in the row (0, 0, 0, 1)"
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
