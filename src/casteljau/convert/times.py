"""Date/times ↔ float times: :func:`to_float_times` and :class:`TimeAxis` (a unit and an
origin); ``numpy.datetime64``, Python ``datetime``, ISO-8601 strings and pandas objects.

pandas is imported only when a pandas object is passed; once it is loaded, many ISO-8601
strings are read in one pandas call (to exactly the values of reading them one by one)."""

from __future__ import annotations

import datetime as _dt
import sys
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..manifolds.base import Array
from ..validation import first_index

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
        raise ValueError(f"times: row {first_index(missing)} is missing (NaT)")
    return out


def _datetime64_ns(arr: Array) -> Array:
    """``datetime64`` of any unit as ``datetime64[ns]``, refusing what does not fit."""
    unit = np.datetime_data(arr.dtype)[0]
    if unit in ("ns", "ps", "fs", "as"):
        return arr.astype("datetime64[ns]")
    outside = _outside_ns(arr)
    if np.any(outside):
        i = first_index(outside)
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
                i = first_index(wrapped)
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
    from ..validation import as_real_array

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
