r"""Fit results of many tracks as a directory of Parquet partitions.

:func:`casteljau.fit_many` with ``out=DIR`` writes one partition per finished batch
of tracks, ``DIR/part-<run>-<n>.parquet``, with one row per track; this module writes
and reads them (pyarrow, and pandas for :func:`read_results`: ``pip install
'casteljau[table]'``).

Columns of a row:

============================  ===========================================================
``track_id``                  the track's id, as a string (``str(id)``)
``position``                  the track's position in the input of ``fit_many``
``ok``                        ``True`` for a fitted track, ``False`` for an error record
``manifold``                  ``repr`` of the manifold, e.g. ``"Sphere(2)"``
``manifold_spec``             :func:`casteljau.io.manifold_spec` as JSON (to rebuild it)
``degree``, ``n_segments``    of the curve
``control_points``            the control points, flattened (C order) ...
``control_shape``             ... and their shape ``(n_segments, degree + 1, *point_shape)``
``knots``, ``origin``         the curve's relative knots and its time origin
``time_unit``, ``time_origin``  the time axis (``time_origin``: ISO date/time with ns,
                              null for numeric times)
``lam``, ``cost``, ``acceleration``, ``data_term``, ``gradient_norm``  of the optimum
``iterations``, ``converged``, ``reason``  the solver's record
``samples``, ``data_points``  the paper's grid N (null: per segment), number of data
``error``, ``error_type``     for an error record: why, and the exception's type name
============================  ===========================================================

Floats are stored as float64, so :func:`curve_from_row` rebuilds a curve that evaluates
bit-identically to the fitted one.  Each partition is written to a temporary file
(``.part-….parquet.….tmp``) and renamed when complete (:func:`casteljau.io.write_atomically`):
a partition file is either complete or absent, and readers ignore the temporaries
left by an interrupted run.  ``DIR/casteljau-results.json`` records the manifold and
the options, so that a resumed run can check that it continues the same fit.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .convert import TimeAxis
from .curve import BezierCurve
from .io import manifold_from_spec, manifold_spec, write_atomically
from .manifolds.base import Manifold

__all__ = ["curve_from_row", "load_curves", "read_results", "written_ids"]

#: Name of the file that records what a results directory holds.
META_NAME = "casteljau-results.json"
_FORMAT = "casteljau-results"
_VERSION = 1
_PREFIX, _SUFFIX = "part-", ".parquet"

_FLOATS = ("lam", "cost", "acceleration", "data_term", "gradient_norm")


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ImportError("Parquet results need pyarrow: pip install 'casteljau[table]'") from None
    return pa, pq


#: The columns of a row and their Arrow types.
_COLUMNS = (
    ("track_id", "string"),
    ("position", "int64"),
    ("ok", "bool"),
    ("manifold", "string"),
    ("manifold_spec", "string"),
    ("degree", "int64"),
    ("n_segments", "int64"),
    ("control_points", "list<float64>"),
    ("control_shape", "list<int64>"),
    ("knots", "list<float64>"),
    ("origin", "float64"),
    ("time_unit", "string"),
    ("time_origin", "string"),
    ("lam", "float64"),
    ("cost", "float64"),
    ("acceleration", "float64"),
    ("data_term", "float64"),
    ("gradient_norm", "float64"),
    ("iterations", "int64"),
    ("converged", "bool"),
    ("reason", "string"),
    ("samples", "int64"),
    ("data_points", "int64"),
    ("error", "string"),
    ("error_type", "string"),
)


def _schema():
    pa, _ = _pyarrow()
    types = {
        "string": pa.string(),
        "int64": pa.int64(),
        "bool": pa.bool_(),
        "float64": pa.float64(),
        "list<float64>": pa.list_(pa.float64()),
        "list<int64>": pa.list_(pa.int64()),
    }
    return pa.schema([(name, types[kind]) for name, kind in _COLUMNS])


def _manifold_text(manifold: Manifold) -> tuple[str, str | None]:
    """``repr`` of the manifold and its spec as JSON (``None`` for a manifold of one's own)."""
    try:
        spec = json.dumps(manifold_spec(manifold), sort_keys=True)
    except ValueError:
        spec = None
    return repr(manifold), spec


def result_row(track_id: Any, position: int, outcome: Any, manifold: Manifold) -> dict:
    """One row (a dict of the columns in the module docstring) for a track's outcome.

    ``outcome`` is a :class:`~casteljau.FitResult` or a
    :class:`~casteljau.many.TrackError` (an error record: only the id, the position,
    the manifold and ``error`` / ``error_type`` are set).
    """
    name, spec = _manifold_text(manifold)
    row: dict[str, Any] = dict.fromkeys(name for name, _ in _COLUMNS)
    row.update(track_id=str(track_id), position=int(position), manifold=name, manifold_spec=spec)
    curve = getattr(outcome, "curve", None)
    if not isinstance(curve, BezierCurve):
        row.update(
            ok=False,
            error=str(getattr(outcome, "reason", outcome)),
            error_type=str(getattr(outcome, "exception_type", type(outcome).__name__)),
        )
        return row
    control = np.asarray(curve.control_points, dtype=np.float64)
    axis = getattr(curve, "time_axis", None)
    problem = getattr(outcome, "problem", None)
    row.update(
        ok=True,
        degree=int(curve.degree),
        n_segments=int(curve.n_segments),
        control_points=control.ravel().tolist(),
        control_shape=list(control.shape),
        knots=np.asarray(curve.knots, dtype=np.float64).tolist(),
        origin=float(getattr(curve, "origin", 0.0)),
        time_unit=None if axis is None else axis.unit,
        time_origin=None if axis is None else axis.to_dict()["origin"],
        iterations=int(outcome.iterations),
        converged=bool(outcome.converged),
        reason=str(outcome.reason),
        samples=None if problem is None or problem.samples is None else int(problem.samples),
        data_points=None if problem is None else len(problem.data),
    )
    lam = (
        outcome.lam if getattr(outcome, "lam", None) is not None else getattr(problem, "lam", None)
    )
    for key, value in (("lam", lam), *((k, getattr(outcome, k, None)) for k in _FLOATS[1:])):
        row[key] = None if value is None else float(value)
    return row


# -- writing --------------------------------------------------------------------------------


def _jsonable(options: Mapping[str, Any]) -> dict:
    """The options that JSON can record faithfully (numbers, strings, lists of them)."""

    def plain(value):
        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, (int, np.integer)):
            return int(value)
        if isinstance(value, (float, np.floating)):
            value = float(value)
            return value if np.isfinite(value) else repr(value)
        if isinstance(value, (list, tuple, np.ndarray)):
            items = [plain(v) for v in np.asarray(value, dtype=object).ravel().tolist()]
            return _SKIP if any(i is _SKIP for i in items) else items
        return _SKIP

    out = {}
    for key in sorted(options):
        value = plain(options[key])
        if value is not _SKIP:
            out[key] = value
    return out


_SKIP = object()


def _partitions(directory: Path) -> list[Path]:
    """The finished partition files (temporaries start with a dot and are ignored)."""
    if not directory.is_dir():
        return []
    return sorted(
        p
        for p in directory.iterdir()
        if p.name.startswith(_PREFIX) and p.name.endswith(_SUFFIX) and p.is_file()
    )


class ResultsWriter:
    """Writes the rows of :func:`casteljau.fit_many` to ``directory``, a partition per batch.

    Without ``resume`` the directory must be absent or empty (``ValueError`` naming
    ``out`` otherwise).  With ``resume`` an existing directory must hold results of
    the same manifold and options (``ValueError`` naming ``resume`` otherwise), and
    :attr:`done` holds the ids (as strings) already written.
    """

    def __init__(
        self,
        directory: str | os.PathLike,
        manifold: Manifold,
        options: Mapping[str, Any],
        resume: bool = False,
    ):
        _pyarrow()
        self.directory = Path(directory)
        self.manifold = manifold
        self.count = 0
        # partitions of a run sort after those of earlier runs, and never collide with them
        self.run = f"{time.time_ns():x}-{uuid.uuid4().hex[:8]}"
        name, spec = _manifold_text(manifold)
        meta = {
            "format": _FORMAT,
            "version": _VERSION,
            "manifold": name,
            "manifold_spec": spec,
            "options": _jsonable(options),
        }
        if self.directory.exists() and not self.directory.is_dir():
            raise ValueError(f"out={str(directory)!r} exists and is not a directory")
        entries = list(self.directory.iterdir()) if self.directory.is_dir() else []
        meta_path = self.directory / META_NAME
        if entries and not resume:
            raise ValueError(
                f"out={str(directory)!r} is not empty: pass resume=True to continue the "
                "results in it, or choose a new directory"
            )
        if entries:
            if not meta_path.is_file():
                raise ValueError(
                    f"resume=True, but out={str(directory)!r} holds no fit_many results "
                    f"(no {META_NAME}): choose an empty or new directory"
                )
            old = _read_meta(self.directory)
            for key in ("manifold", "options"):
                if old.get(key) != meta[key]:
                    raise ValueError(
                        f"resume=True, but out={str(directory)!r} holds results fitted with "
                        f"{key} {old.get(key)!r}, not {meta[key]!r}: resume with the same "
                        "manifold and options, or choose a new directory"
                    )
        else:
            self.directory.mkdir(parents=True, exist_ok=True)
            text = json.dumps(meta, indent=1, sort_keys=True).encode()
            write_atomically(meta_path, lambda f: f.write(text))
        self.done: set[str] = written_ids(self.directory) if entries else set()

    def write(self, rows: Iterable[dict]) -> Path | None:
        """Write ``rows`` (from :func:`result_row`) as one new partition; returns its path."""
        pa, pq = _pyarrow()
        rows = list(rows)
        if not rows:
            return None
        table = pa.Table.from_pylist(rows, schema=_schema())
        path = self.directory / f"{_PREFIX}{self.run}-{self.count:06d}{_SUFFIX}"
        write_atomically(path, lambda f: pq.write_table(table, f))
        self.count += 1
        self.done.update(row["track_id"] for row in rows)
        return path


def _read_meta(directory: Path) -> dict:
    try:
        meta = json.loads((directory / META_NAME).read_text())
    except (OSError, ValueError) as err:
        raise ValueError(f"cannot read {directory / META_NAME}: {err}") from None
    if not isinstance(meta, dict) or meta.get("format") != _FORMAT:
        raise ValueError(f"{directory / META_NAME} is not a fit_many results record")
    if meta.get("version", 0) > _VERSION:
        raise ValueError(
            f"{directory}: results format version {meta['version']} is newer than this "
            "casteljau reads; upgrade casteljau"
        )
    return meta


# -- reading --------------------------------------------------------------------------------


def _read_table(path: Path, columns: list[str] | None = None):
    _, pq = _pyarrow()
    try:
        return pq.read_table(path, columns=columns)
    except Exception as err:  # pyarrow raises its own error types for a bad file
        raise ValueError(f"cannot read the results partition {path}: {err}") from None


def written_ids(directory: str | os.PathLike) -> set[str]:
    """The track ids (strings) that the partitions in ``directory`` hold."""
    ids: set[str] = set()
    for path in _partitions(Path(directory)):
        ids.update(_read_table(path, ["track_id"]).column("track_id").to_pylist())
    return ids


def _check_directory(directory: str | os.PathLike) -> Path:
    path = Path(directory)
    if not path.is_dir():
        raise ValueError(f"directory={str(directory)!r} is not a directory of fit_many results")
    return path


def read_results(directory: str | os.PathLike, columns: list[str] | None = None):
    """All rows of the results in ``directory`` as a pandas DataFrame, in input order.

    One row per track (columns in the module docstring; list columns hold numpy
    arrays), sorted by ``position``, with a fresh ``RangeIndex``.  ``columns`` reads
    only those (``position`` is always read, for the order).  Temporary files of an
    interrupted run are ignored.
    """
    pa, _ = _pyarrow()
    path = _check_directory(directory)
    wanted = None if columns is None else list(dict.fromkeys([*columns, "position"]))
    tables = [_read_table(p, wanted) for p in _partitions(path)]
    if tables:
        table = pa.concat_tables(tables)
    else:
        schema = _schema()
        if wanted is not None:
            schema = pa.schema([schema.field(c) for c in wanted])
        table = schema.empty_table()
    import pandas as pd

    # nullable integers and booleans: an error record's empty cells must not turn the
    # iteration counts into floats
    nullable = {pa.int64(): pd.Int64Dtype(), pa.bool_(): pd.BooleanDtype()}
    frame = table.to_pandas(types_mapper=nullable.get)
    frame = frame.sort_values("position", kind="stable").reset_index(drop=True)
    if columns is not None:
        frame = frame[list(columns)]
    return frame


def _value(row: Any, key: str) -> Any:
    value = row[key] if key in row else None
    if value is None or type(value).__name__ == "NAType":  # pandas' missing value
        return None
    if isinstance(value, float) and np.isnan(value):
        return None
    return value


def curve_from_row(row: Mapping[str, Any], manifold: Manifold | None = None) -> BezierCurve:
    """The fitted :class:`~casteljau.BezierCurve` of one row of :func:`read_results`.

    ``row`` is a mapping (a DataFrame row, a dict).  The manifold is rebuilt from the
    row's ``manifold_spec`` unless ``manifold`` is given (needed for manifolds outside
    :mod:`casteljau.manifolds`), which must then have the row's ``repr``.  The curve's
    ``time_axis`` is restored, so that a curve fitted to dates/times evaluates at
    them.  An error record raises ``ValueError`` with its reason.
    """
    track = _value(row, "track_id")
    if not bool(_value(row, "ok")):
        raise ValueError(
            f"track {track!r} was not fitted ({_value(row, 'error_type')}: {_value(row, 'error')})"
        )
    if manifold is None:
        spec = _value(row, "manifold_spec")
        if spec is None:
            raise ValueError(
                f"track {track!r}: the manifold {_value(row, 'manifold')} cannot be rebuilt "
                "from the row; pass manifold="
            )
        manifold = manifold_from_spec(json.loads(spec))
    elif repr(manifold) != _value(row, "manifold"):
        raise ValueError(
            f"manifold={manifold!r}, but track {track!r} was fitted on {_value(row, 'manifold')}"
        )
    shape = tuple(int(n) for n in _value(row, "control_shape"))
    control = np.asarray(_value(row, "control_points"), dtype=np.float64).reshape(shape)
    knots = np.asarray(_value(row, "knots"), dtype=np.float64)
    curve = BezierCurve(manifold, control, knots, origin=float(_value(row, "origin") or 0.0))
    unit = _value(row, "time_unit")
    if unit is not None:
        origin = _value(row, "time_origin")
        curve.time_axis = TimeAxis(None if origin is None else np.datetime64(origin, "ns"), unit)
    return curve


def load_curves(
    directory: str | os.PathLike, manifold: Manifold | None = None
) -> dict[str, BezierCurve]:
    """``{track_id: curve}`` of every fitted track in ``directory``, in input order.

    Error records are left out (see :func:`read_results` for them); ``manifold`` as in
    :func:`curve_from_row`.
    """
    frame = read_results(directory)
    frame = frame[frame["ok"].fillna(False).astype(bool)]
    return {
        str(row["track_id"]): curve_from_row(row, manifold)
        for row in frame.to_dict(orient="records")
    }
