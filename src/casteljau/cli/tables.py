"""INPUT of ``casteljau fit``: the table read, cut into tracks, checked and converted."""

from __future__ import annotations

import numpy as np

from . import checks
from .checks import UsageError


def column_names(text: str, count: int | None, option: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if any(not n for n in names) or (count is not None and len(names) != count):
        need = f"{count} column names" if count else "column names"
        raise UsageError(f"{option} takes {need} separated by commas, got {text!r}")
    return names


def import_pandas():
    try:
        import pandas as pd
    except ImportError:
        raise UsageError(
            "casteljau fit reads tables with pandas: pip install 'casteljau[table]'"
        ) from None
    return pd


def read_table(path: str):
    pd = import_pandas()
    checks.check_input_path(path)
    try:
        if checks.is_parquet(path):
            table = pd.read_parquet(path)
        else:
            table = pd.read_csv(path)
    except ImportError as err:
        raise UsageError(f"reading Parquet needs pyarrow ({err}): pip install pyarrow") from None
    except Exception as err:  # a table that pandas cannot read
        raise UsageError(f"cannot read {path!r}: {err}") from None
    return checks.strip_header(table)


#: INPUT of this many bytes holds more tracks than one batch, as a rule: a pool will fit them.
_LARGE_INPUT = 1_000_000


def is_large(path: str) -> bool:
    import os

    try:
        return os.path.getsize(path) >= _LARGE_INPUT
    except OSError:
        return False


class PreparedTracks:
    """The table cut into tracks, checked and converted all at once (:func:`prepare_tracks`).

    ``split`` is the :class:`~casteljau.many.tracks.TableTracks` of the table; ``points``
    the points of all its rows (in ``split.order``); ``refused`` the reason per track
    that cannot be fitted; ``conventions`` the longitude convention per track (--lonlat).
    """

    def __init__(self, split, points, refused, conventions):
        self.split, self.points = split, points
        self.refused, self.conventions = refused, conventions

    def name(self, k: int) -> str:
        key = self.split.keys[k]
        return "the table" if key is None else f"track {key}"

    def label(self, k: int) -> str:
        key = self.split.keys[k]
        return "track" if key is None else str(key)


def prepare_tracks(args, table, columns, manifold) -> PreparedTracks:
    """Check every track and convert its points, the whole table in a few vectorised calls.

    A track is refused, with the first reason that applies, for: too few points; a time
    that is missing; a time that cannot be read; coordinates that cannot be converted (its
    rows sorted by time); all its points at one time.  The messages name the row of
    INPUT (:class:`~casteljau.cli.checks.RowNames`).
    """
    from ..convert import longitude_conventions, to_float_times
    from ..many.tracks import TableTracks

    pd = import_pandas()
    split = TableTracks(table, args.id, args.time, args.time_unit)
    rows = checks.RowNames(args.input)
    counts = np.diff(split.starts)
    refused: dict[int, str] = {}
    in_track: set[int] = set()  # the messages that name a row within the track
    for k in np.flatnonzero(counts < 2):
        refused[int(k)] = f"too few points ({counts[k]}; need at least 2)"
    for k in np.flatnonzero(split.bad):
        if int(k) in refused:
            continue
        raw = split.raw[split.rows(k)]  # a bad track keeps the table's order
        missing = pd.isna(raw)
        if np.any(missing):
            refused[int(k)] = f"row {int(np.argmax(missing))}: time is missing"
            in_track.add(int(k))
            continue
        try:
            to_float_times(raw, args.time_unit)
        except ValueError as err:
            refused[int(k)] = str(err)
            in_track.add(int(k))
    values, reason = checks.numeric_columns(table, columns, rows)
    if args.lonlat:
        checks.lonlat_problems(values, reason, columns, rows)
    for k, message in checks.first_problem_per_track(reason, split.order, split.starts).items():
        refused.setdefault(k, message)
    values = values[split.order]
    points, errors = _points(args, values, split.starts, manifold)
    for k, err in errors.items():
        if k not in refused:
            refused[k] = str(err)
            in_track.add(k)
    for k in in_track:  # name the row of INPUT, not the row within the track
        refused[k] = checks.file_rows(refused[k], split.order[split.rows(k)], rows)
    if split.key is not None and len(values):  # sorted: one time iff the first is the last
        one_time = split.key[split.starts[:-1]] == split.key[np.maximum(split.starts[1:] - 1, 0)]
        for k in np.flatnonzero(one_time & (counts >= 2)):
            refused.setdefault(int(k), f"all {counts[k]} points share one time")
    conventions = longitude_conventions(values[:, 0], split.starts) if args.lonlat else None
    return PreparedTracks(split, points, refused, conventions)


def _points(args, values, starts, manifold):
    """Points of all rows and the error of each track whose coordinates are refused."""
    from ..convert import as_manifold_points, lonlat_to_sphere, quaternions_to_matrices
    from ..many.tracks import convert_by_track, lonlat_refused

    if args.lonlat:
        return convert_by_track(
            lambda v: lonlat_to_sphere(v[:, 0], v[:, 1]),
            values,
            starts,
            lonlat_refused(values),
            0.0,
        )
    if args.quat:
        norm = np.sqrt(np.sum(values * values, axis=-1))
        refused = ~(np.isfinite(norm) & (norm > 0))
        return convert_by_track(
            quaternions_to_matrices, values, starts, refused, (0.0, 0.0, 0.0, 1.0)
        )

    def convert(v):
        bad = ~np.all(np.isfinite(v), axis=1)
        if np.any(bad):
            raise ValueError(f"row {int(np.argmax(bad))}: NaN or inf in the coordinates")
        return as_manifold_points(manifold, v)

    refused = ~np.all(np.isfinite(values), axis=1)
    try:
        return convert_by_track(convert, values, starts, refused, 0.0)
    except ValueError:  # points off the manifold: find the tracks that hold them
        errors = {}
        out = np.zeros((len(values), *manifold.point_shape))
        for k in range(len(starts) - 1):
            rows = slice(int(starts[k]), int(starts[k + 1]))
            try:
                out[rows] = convert(values[rows])
            except ValueError as err:
                errors[k] = err
        return out, errors
