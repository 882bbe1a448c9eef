"""The input of :func:`~casteljau.fit_many`.

Tracks from pairs, triples, mappings or a DataFrame, cut into batches.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import numpy as np

from ..manifolds.base import Manifold
from .records import PER_TRACK_OPTIONS, TRACK_KEYS, Batch, Track, TrackError, error_record

#: Tracks are sorted by length within windows of this many batches, so that a batch
#: holds tracks of similar lengths (what a vectorised kernel pads to) while the input
#: is still read as a stream.
WINDOW_BATCHES = 16


def plain_id(value: Any) -> Any:
    if isinstance(value, np.generic):
        value = value.item()
    try:
        hash(value)
    except TypeError:
        raise TypeError(f"tracks: a track id must be hashable, got {value!r}") from None
    return value


def track_size(t: Any, data: Any) -> int:
    """Number of data points (for batching only: a guess is good enough)."""
    for obj in (t, data[1] if isinstance(data, tuple) and len(data) == 2 else data):
        if obj is None:
            continue
        shape = np.shape(obj) if not hasattr(obj, "__len__") else (len(obj),)
        return int(shape[0]) if shape else 1
    return 1


def is_frame(obj: Any) -> bool:
    return type(obj).__module__.split(".")[0] == "pandas" and hasattr(obj, "groupby")


def from_items(tracks: Iterable) -> Iterator[tuple[int, Any, Any, Any, Any, tuple]]:
    """``(position, id, t, data, weights, own options)`` of pairs, triples or mappings.

    ``TypeError`` at once for what is no iterable of tracks; a malformed track raises
    when it is reached.
    """
    if isinstance(tracks, (np.ndarray, str, bytes, Mapping)) or not isinstance(tracks, Iterable):
        raise TypeError(
            "tracks must be an iterable of (t, data) pairs or of mappings "
            f"{{'t': ..., 'data': ...}}, or a pandas DataFrame; got {type(tracks).__name__}"
        )
    return _items(tracks)


def _items(tracks: Iterable) -> Iterator[tuple[int, Any, Any, Any, Any, tuple]]:
    for position, item in enumerate(tracks):
        if isinstance(item, Mapping):
            unknown = [k for k in item if k not in TRACK_KEYS]
            if unknown:
                raise TypeError(
                    f"tracks[{position}]: unknown key {unknown[0]!r}; a track mapping takes "
                    + ", ".join(repr(k) for k in TRACK_KEYS)
                )
            if "data" not in item:
                raise TypeError(f"tracks[{position}]: a track mapping needs 'data'")
            own = tuple((key, plain_id(item[key])) for key in PER_TRACK_OPTIONS if key in item)
            track_id = plain_id(item["id"]) if "id" in item else position
            yield position, track_id, item.get("t"), item["data"], item.get("weights"), own
        elif isinstance(item, (tuple, list)) and len(item) in (2, 3):
            weights = item[2] if len(item) == 3 else None
            yield position, position, item[0], item[1], weights, ()
        else:
            raise TypeError(
                f"tracks[{position}]: a track is a (t, data) pair, a (t, data, weights) "
                f"triple or a mapping with 'data', got {type(item).__name__}"
            )


class TableTracks:
    """A table cut into tracks at once: the rows of track ``k`` are the table's rows
    ``order[starts[k]:starts[k + 1]]``, sorted by time (stably), except in a track with
    a time that is missing or cannot be read (``bad[k]``), which keeps the table's order.

    ``keys`` are the ids in the order they first appear (``groupby(sort=False,
    dropna=False)``'s), ``ids`` the same as an Index of the id column's dtype.

    ``times`` is the time column in ``order`` as ``datetime64[ns]``, ``timedelta64[ns]``
    or ``float64`` (NaT or NaN where a row is missing or unreadable), read in one
    vectorised call; ``None`` without a time column or for a column that mixes numbers
    and dates, whose tracks are read one by one as :func:`~casteljau.to_float_times`
    reads them.  ``raw`` is the column as given, in ``order``, for the messages of the
    bad tracks.  ``key`` is the sort key: the float times (relative to each track's
    first row, in ``time_unit``) that ``to_float_times`` gives, so that the order and
    the ties are those of sorting each track by them.
    """

    def __init__(self, frame: Any, id_column: Any, time_column: Any, time_unit: str = "h"):
        import pandas as pd

        from ..convert.times import _from_pandas, _read_objects, _unit, to_float_times

        rows = len(frame)
        if id_column is None:
            codes, self.ids = np.zeros(rows, dtype=np.intp), pd.Index([None], dtype=object)
        else:
            codes, self.ids = pd.factorize(frame[id_column], sort=False, use_na_sentinel=False)
        self.keys = list(self.ids)
        count = len(self.keys)
        grouped = np.argsort(codes, kind="stable")  # the rows track by track, in table order
        self.starts = np.searchsorted(codes[grouped], np.arange(count + 1))
        self.times = self.raw = self.key = None
        self.bad = np.zeros(count, dtype=bool)
        if time_column is None or rows == 0:
            self.order = grouped
            return
        column = frame[time_column]
        raw = column.to_numpy()
        values = _from_pandas(column)  # datetime64[ns], timedelta64[ns], float64 or objects
        if values.dtype == object:
            kind = pd.api.types.infer_dtype(values, skipna=True)
            values = _read_objects(values) if kind in ("string", "empty") else None
        unread = column.isna().to_numpy().copy()  # missing; then also unreadable
        nanoseconds = _unit(time_unit)[1]
        if values is None:  # numbers and dates mixed: per track, as to_float_times reads them
            key = np.zeros(rows)
            for k in range(count):
                track = grouped[self.starts[k] : self.starts[k + 1]]
                try:
                    key[track] = to_float_times(raw[track], time_unit)[0]
                except ValueError:
                    unread[track] = True
        elif values.dtype.kind == "M":
            unread |= np.isnat(values)
            first = values[grouped[self.starts[:-1]]]  # each track's first time in the table
            key = (values - first[codes]).astype(np.int64) / nanoseconds
        elif values.dtype.kind == "m":
            unread |= np.isnat(values)
            key = values.astype(np.int64) / nanoseconds
        else:
            values = values.astype(float)
            unread |= np.isnan(values)
            key = values
        self.bad = np.logical_or.reduceat(unread[grouped], self.starts[:-1])
        key = np.where(self.bad[codes], 0.0, key)  # bad tracks keep the table's order
        self.order = np.lexsort((key, codes))  # stable: ties keep the table's order too
        self.key = key[self.order]
        self.raw = raw[self.order]
        if values is not None:
            self.times = values[self.order]

    def __len__(self) -> int:
        return len(self.keys)

    def rows(self, k: int) -> slice:
        """Track ``k``'s rows in ``order`` (and in every array taken in that order)."""
        return slice(int(self.starts[k]), int(self.starts[k + 1]))

    def fit_times(self, k: int) -> Any:
        """Track ``k``'s times for the fit: as read for the whole column, or as given (a
        column that mixes numbers and dates, a bad track: the fit names the bad time)."""
        given = self.times is None or self.bad[k]
        return (self.raw if given else self.times)[self.rows(k)]


def from_frame(
    frame: Any,
    manifold: Manifold,
    *,
    id_column: Any,
    time_column: Any,
    lonlat: Any,
    quat: Any,
    columns: Any,
    weight_column: Any,
    time_unit: str,
) -> Iterator[tuple[int, Any, Any, Any, Any, tuple] | tuple[int, Any, TrackError, tuple]]:
    """The tracks of a DataFrame, one per value of ``id_column``, rows sorted by time.

    Checks the columns at once (``ValueError`` naming the parameter), then returns a
    generator; a track whose coordinates cannot be converted comes as an error, with its
    ``(t, values, weights)`` as given.  The
    table is cut, its times read and its coordinates converted all at once
    (:class:`TableTracks`); a track with a time that cannot be read keeps its rows and
    times as given, for the fit to name the bad time as ``fit()`` would.
    """
    from ..convert import lonlat_to_sphere
    from ..manifolds.rotations import Rotations
    from ..manifolds.sphere import Sphere

    given = [(n, v) for n, v in (("lonlat", lonlat), ("quat", quat), ("columns", columns)) if v]
    if len(given) != 1:
        raise ValueError(
            "for a DataFrame give exactly one of lonlat=(LON, LAT), quat=(QX, QY, QZ, QW) or "
            f"columns=[...]; got {', '.join(n for n, _ in given) or 'none'}"
        )
    kind, names = given[0]
    names = [names] if isinstance(names, str) else list(names)
    size = int(np.prod(manifold.point_shape))
    sphere = isinstance(manifold, Sphere) and manifold.n == 2
    if kind == "lonlat" and (len(names) != 2 or not sphere):
        raise ValueError(
            f"lonlat= names 2 columns and fits on Sphere(2); got {names} on {manifold!r}"
        )
    rotations = isinstance(manifold, Rotations) and manifold.n == 3
    if kind == "quat" and (len(names) != 4 or not rotations):
        raise ValueError(
            f"quat= names 4 columns and fits on Rotations(3); got {names} on {manifold!r}"
        )
    if kind == "columns" and len(names) != size:
        raise ValueError(
            f"columns= names {len(names)} columns, but a point of {manifold!r} has {size} numbers"
        )
    wanted = [
        ("id_column", id_column),
        ("time_column", time_column),
        ("weight_column", weight_column),
        *((kind, n) for n in names),
    ]
    for parameter, column in wanted:
        if column is not None and column not in frame.columns:
            raise ValueError(
                f"{parameter}={column!r}: the DataFrame has no such column; its columns are "
                + ", ".join(map(str, frame.columns))
            )

    if id_column is not None:
        refuse_missing_ids(frame, id_column)

    def generate():
        table = TableTracks(frame, id_column, time_column, time_unit)
        values = frame[names].to_numpy(dtype=float, na_value=np.nan)[table.order]
        weights = None
        if weight_column is not None:
            weights = frame[weight_column].to_numpy(dtype=float, na_value=np.nan)[table.order]
        errors: dict[int, Exception] = {}
        if kind == "lonlat":
            data, errors = convert_by_track(
                lambda v: lonlat_to_sphere(v[:, 0], v[:, 1]), values, table.starts,
                lonlat_refused(values), fill=0.0,
            )  # fmt: skip
        elif kind == "quat":
            data = values  # fit() converts quaternions on Rotations(3)
        else:
            data = values.reshape((len(values), *manifold.point_shape))
        for position in range(len(table)):
            key = 0 if id_column is None else plain_id(table.keys[position])
            rows = table.rows(position)
            t = None if time_column is None else table.fit_times(position)
            w = None if weights is None else weights[rows]
            if position in errors:  # with the input as given, for its digest on resume
                yield position, key, error_record(key, errors[position]), (t, values[rows], w)
                continue
            yield position, key, t, data[rows], w, ()

    return generate()


def refuse_missing_ids(frame: Any, id_column: Any) -> None:
    """``ValueError`` naming the rows (0-based positions) without an id: NaN, None or an
    empty string.  Those rows would otherwise make one track of rows that belong to
    different tracks."""
    import pandas as pd

    ids = frame[id_column]
    missing = ids.isna().to_numpy().copy()
    if ids.dtype == object or pd.api.types.is_string_dtype(ids.dtype):
        text = ids.astype(object).where(~ids.isna(), "").astype(str).str.strip()
        missing = missing | (text == "").to_numpy()
    if not missing.any():
        return
    rows = np.flatnonzero(missing)
    shown = ", ".join(map(str, rows[:10])) + (", ..." if len(rows) > 10 else "")
    raise ValueError(
        f"id_column={id_column!r}: {len(rows)} row{'s' if len(rows) > 1 else ''} "
        f"{'have' if len(rows) > 1 else 'has'} no track id (missing or empty): row"
        f"{'s' if len(rows) > 1 else ''} {shown} (0-based positions in the DataFrame); give "
        "every row its track's id or drop those rows"
    )


def lonlat_refused(values: np.ndarray) -> np.ndarray:
    """The rows of ``(lon, lat)`` degrees that :func:`~casteljau.lonlat_to_sphere` refuses."""
    lon, lat = values[:, 0], values[:, 1]
    return ~np.isfinite(lon) | ~((lat >= -90.0) & (lat <= 90.0))


def convert_by_track(
    convert: Any, values: np.ndarray, starts: np.ndarray, refused: np.ndarray, fill: Any
) -> tuple[np.ndarray, dict[int, Exception]]:
    """``convert`` applied to the rows of all tracks in one call, and its error per track.

    ``refused`` marks the rows that ``convert`` refuses (raising ``ValueError`` naming
    the row): each track that has one is converted alone, for the error to name its row
    within the track; in the one call those rows are ``fill`` instead.  ``convert`` must
    work row by row, so that a row's result does not depend on the others.
    """
    errors: dict[int, Exception] = {}
    bad_tracks = (
        np.flatnonzero(np.logical_or.reduceat(refused, starts[:-1])) if len(refused) else []
    )
    for k in bad_tracks:
        try:
            convert(values[starts[k] : starts[k + 1]])
        except ValueError as error:
            errors[int(k)] = error
    if np.any(refused):
        values = values.copy()
        values[refused] = fill
    return convert(values), errors


def cut_batches(tracks: Iterable[Track], batch_size: int, batch_points: int) -> Iterator[Batch]:
    """Cut the tracks into batches: same own options, similar lengths, bounded size.

    Within a window the longest tracks come first: the batches that take longest start
    first, so that the last ones to finish are short (less time with idle workers).
    """
    index = itertools.count()

    def cut(window: list[Track]) -> Iterator[Batch]:
        groups: dict[tuple, list[Track]] = {}
        for track in window:
            groups.setdefault(track.options, []).append(track)
        for key, group in groups.items():
            group.sort(key=lambda track: track.size, reverse=True)
            batch: list[Track] = []
            points = 0
            for track in group:
                if batch and (len(batch) >= batch_size or points + track.size > batch_points):
                    yield Batch(next(index), batch, dict(key))
                    batch, points = [], 0
                batch.append(track)
                points += track.size
            if batch:
                yield Batch(next(index), batch, dict(key))

    window: list[Track] = []
    for track in tracks:
        if track.error is not None:
            yield Batch(next(index), [track], {}, ready=[track.error])
            continue
        window.append(track)
        if len(window) >= WINDOW_BATCHES * batch_size:
            yield from cut(window)
            window = []
    yield from cut(window)
