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
``input_hash``                a digest of the track's input (times, data, weights and its
                              own options), null in partitions of earlier versions
============================  ===========================================================

A track may have rows in several partitions (an error record of a crash, then its fit
on ``resume``; a track whose input changed, refitted on ``resume``): the last written
is the track's, and :func:`read_results` returns only that one.

What a resumed run counts as done, and skips: a track whose last row is a fit or an
error record of its input (a ``ValueError`` for bad data, ...), if its ``input_hash``
is that of the track's input now.  Error records of a failure of the run rather than
of the track (:data:`RETRIED`: a worker process that died, a broken pool, a Dask
worker lost or a task cancelled, an interruption, ``MemoryError``) are not done: those
tracks are fitted again, since a new run may well fit them.  An error record of bad
input stays done, since fitting the same input again would give the same error; a
changed input is fitted again anyway.  A track whose input changed since its row was
written is fitted again, with a warning (its new row supersedes the old).

Floats are stored as float64, so :func:`curve_from_row` rebuilds a curve that evaluates
bit-identically to the fitted one.  Each partition is written to a temporary file
(``.part-….parquet.….tmp``) and renamed when complete (:func:`casteljau.io.write_atomically`):
a partition file is either complete or absent, and readers ignore the temporaries
left by an interrupted run.  ``DIR/casteljau-results.json`` records the manifold and
the options, so that a resumed run can check that it continues the same fit.

A writer holds ``DIR/.casteljau-lock`` (``fcntl.flock``, released by the system when
its process ends, so a lock is never left stale by a process that died), and a second
``fit_many`` writing to the same directory at the same time is refused with an error
naming the directory and the process that holds it.  A file in ``DIR`` named like a
partition that is not one (other columns) is refused with an error naming it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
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

__all__ = [
    "RETRIED",
    "curve_from_row",
    "input_digest",
    "load_curves",
    "read_results",
    "written_ids",
]

#: Error types of error records that a failure of the run wrote, not the track's input:
#: ``resume`` fits those tracks again.
RETRIED = frozenset(
    {
        "BrokenProcessPool",
        "KilledWorker",
        "CancelledError",
        "CommClosedError",
        "TimeoutError",
        "KeyboardInterrupt",
        "MemoryError",
    }
)
#: Name of the lock file of a results directory being written.
LOCK_NAME = ".casteljau-lock"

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
    ("input_hash", "string"),
)
#: Columns that partitions written by earlier versions may lack (read as nulls).
_ADDED = ("input_hash",)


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


def _feed(digest: Any, value: Any) -> None:
    if value is None:
        digest.update(b"none;")
        return
    try:
        array = np.asarray(value)
    except Exception:  # ragged or odd: its repr
        array = None
    if array is not None and array.dtype != object:
        digest.update(f"{array.dtype.str}{array.shape};".encode())
        digest.update(np.ascontiguousarray(array).tobytes())
    elif array is not None and array.ndim > 0:
        digest.update(f"object{array.shape};".encode())
        digest.update("\x00".join(map(repr, array.ravel().tolist())).encode())
    else:
        digest.update(repr(value).encode())
    digest.update(b";")


def input_digest(t: Any, data: Any, weights: Any, own: Any = ()) -> str:
    """A digest of a track's input: its times, data, weights and own options."""
    digest = hashlib.blake2b(digest_size=16)
    for part in (t, data, weights):
        _feed(digest, part)
    digest.update(repr(tuple(own)).encode())
    return digest.hexdigest()


def result_row(
    track_id: Any, position: int, outcome: Any, manifold: Manifold, input_hash: str | None = None
) -> dict:
    """One row (a dict of the columns in the module docstring) for a track's outcome.

    ``outcome`` is a :class:`~casteljau.FitResult` or a
    :class:`~casteljau.many.TrackError` (an error record: only the id, the position,
    the manifold and ``error`` / ``error_type`` are set).
    """
    name, spec = _manifold_text(manifold)
    row: dict[str, Any] = dict.fromkeys(name for name, _ in _COLUMNS)
    row.update(
        track_id=str(track_id),
        position=int(position),
        manifold=name,
        manifold_spec=spec,
        input_hash=input_hash,
    )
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
    :attr:`done` maps the ids (as strings) of the tracks done to their ``input_hash``
    (see the module docstring for what is done).  The directory is locked against
    other writers until :meth:`close` (``RuntimeError`` naming it and the holder's pid
    when another process holds it).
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
        self.directory.mkdir(parents=True, exist_ok=True)
        self._lock = _Lock(self.directory)
        try:
            self._open(directory, meta, resume)
        except BaseException:
            self.close()
            raise

    def _open(self, directory: Any, meta: dict, resume: bool) -> None:
        entries = [p for p in self.directory.iterdir() if p.name != LOCK_NAME]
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
            text = json.dumps(meta, indent=1, sort_keys=True).encode()
            write_atomically(meta_path, lambda f: f.write(text))
        self.done: dict[str, str | None] = done_tracks(self.directory) if entries else {}

    def close(self) -> None:
        """Release the directory's lock (again: nothing)."""
        lock, self._lock = getattr(self, "_lock", None), None
        if lock is not None:
            lock.release()

    def __del__(self):
        with contextlib.suppress(Exception):
            self.close()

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
        self.done.update((row["track_id"], row.get("input_hash")) for row in rows)
        return path


class ResultsLocked(RuntimeError):
    """A results directory that another ``fit_many`` run is writing (its lock is held)."""


class _Lock:
    """An exclusive lock on a results directory: ``flock`` on ``DIR/.casteljau-lock``
    (released by the system when the process ends), which holds the holder's pid and
    host for the message of a second writer.  Where there is no ``fcntl`` (Windows),
    the file is created with ``O_EXCL`` and a lock of a process that no longer runs
    is taken over."""

    def __init__(self, directory: Path):
        self.path = directory / LOCK_NAME
        self.directory = directory
        self.fd: int | None = None
        try:
            import fcntl
        except ImportError:
            fcntl = None
        for _ in range(100):  # the file may be replaced between open and lock: again
            if fcntl is None:
                if self._exclusive():
                    return
                continue
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 200).decode(errors="replace")
                os.close(fd)
                self._refuse(holder)
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:  # released and removed by its holder meanwhile
                same = False
            if same:
                self.fd = fd
                os.ftruncate(fd, 0)
                os.write(fd, self._holder().encode())
                return
            os.close(fd)
        raise RuntimeError(f"cannot lock the results directory {str(directory)!r}")

    @staticmethod
    def _holder() -> str:
        return f"{os.getpid()} {socket.gethostname()}"

    def _refuse(self, holder: str) -> None:
        pid, _, host = holder.strip().partition(" ")
        raise ResultsLocked(
            f"out={str(self.directory)!r} is being written by another fit_many run (pid "
            f"{pid or '?'}{' on ' + host if host else ''}; lock file {self.path}): wait "
            "for it to finish, or write to another directory"
        )

    def _exclusive(self) -> bool:
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            try:
                holder = self.path.read_text()
            except FileNotFoundError:
                return False
            pid, _, host = holder.strip().partition(" ")
            if host == socket.gethostname() and pid.isdigit() and not _alive(int(pid)):
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()  # stale: its process died
                return False
            self._refuse(holder)
        os.write(fd, self._holder().encode())
        self.fd = fd
        return True

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            self.path.unlink()
        os.close(self.fd)
        self.fd = None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # e.g. another user's process
        return True
    return True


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
    """The columns of one partition, in the order of the schema (or of ``columns``);
    those of :data:`_ADDED` that an earlier version did not write are nulls.  A file
    that is no partition of fit_many (other columns or types): ``ValueError`` naming it."""
    pa, pq = _pyarrow()
    expected = _schema()
    try:
        schema = pq.read_schema(path)
    except Exception as err:  # pyarrow raises its own error types for a bad file
        raise ValueError(f"cannot read the results partition {path}: {err}") from None
    names = set(schema.names)
    missing = [f.name for f in expected if f.name not in names and f.name not in _ADDED]
    wrong = [
        f"{f.name} is {schema.field(f.name).type}, not {f.type}"
        for f in expected
        if f.name in names and not schema.field(f.name).type.equals(f.type)
    ]
    if missing or wrong:
        if wrong:
            what = "; ".join(wrong)
        else:
            more = f", ... ({len(missing)} of {len(expected)})" if len(missing) > 3 else ""
            what = f"it has no column {', '.join(missing[:3])}{more}"
        raise ValueError(
            f"{path} is not a fit_many results partition ({what}): move it out of the "
            "results directory"
        )
    wanted = [f.name for f in expected] if columns is None else list(columns)
    try:
        table = pq.read_table(path, columns=[c for c in wanted if c in names])
    except Exception as err:
        raise ValueError(f"cannot read the results partition {path}: {err}") from None
    for name in wanted:
        if name not in names:
            table = table.append_column(expected.field(name), pa.nulls(len(table), pa.string()))
    return table.select(wanted)


def written_ids(directory: str | os.PathLike) -> set[str]:
    """The track ids (strings) that the partitions in ``directory`` hold."""
    ids: set[str] = set()
    for path in _partitions(Path(directory)):
        ids.update(_read_table(path, ["track_id"]).column("track_id").to_pylist())
    return ids


def done_tracks(directory: str | os.PathLike) -> dict[str, str | None]:
    """``{track_id: input_hash}`` of the tracks that a resumed run skips: whose last row
    is a fit or an error record of the track, not one of :data:`RETRIED`."""
    last: dict[str, tuple[bool, str | None]] = {}
    for path in _partitions(Path(directory)):  # in the order they were written
        table = _read_table(path, ["track_id", "ok", "error_type", "input_hash"])
        columns = [table.column(name).to_pylist() for name in table.column_names]
        for track_id, ok, error_type, digest in zip(*columns, strict=True):
            last[track_id] = (bool(ok) or error_type not in RETRIED, digest)
    return {track_id: digest for track_id, (done, digest) in last.items() if done}


def _check_directory(directory: str | os.PathLike) -> Path:
    path = Path(directory)
    if not path.is_dir():
        raise ValueError(f"directory={str(directory)!r} is not a directory of fit_many results")
    return path


def read_results(directory: str | os.PathLike, columns: list[str] | None = None):
    """All rows of the results in ``directory`` as a pandas DataFrame, in input order.

    One row per track (columns in the module docstring; list columns hold numpy
    arrays), sorted by ``position``, with a fresh ``RangeIndex``: of a track written
    more than once (refitted on ``resume``), the last row.  ``columns`` reads only
    those (``position`` and ``track_id`` are always read).  Temporary files of an
    interrupted run are ignored.

    Parameters
    ----------
    directory : str or os.PathLike
        The ``out`` directory of :func:`fit_many`.
    columns : list of str, optional
        The columns to read; default all.

    Returns
    -------
    pandas.DataFrame
        One row per track, fitted or not (``ok``); empty for a directory without
        results.

    Raises
    ------
    ValueError
        For a path that is not a directory, or a partition that cannot be read or
        has other columns.
    ImportError
        Without pyarrow (or pandas).

    See Also
    --------
    load_curves : The fitted curves of the directory.
    curve_from_row : The curve of one row.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np, casteljau
    >>> t = np.arange(5.0)
    >>> tracks = [
    ...     {"id": "a", "t": t, "data": casteljau.lonlat_to_sphere(2 * t, t)},
    ...     {"id": "short", "t": t[:1], "data": casteljau.lonlat_to_sphere([0], [0])},
    ... ]
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     out = pathlib.Path(folder) / "results"
    ...     _ = casteljau.fit_many(
    ...         casteljau.Sphere(2), tracks, lam=10.0, workers=1, progress=False, out=out
    ...     )
    ...     table = casteljau.read_results(out)
    >>> table["track_id"].tolist(), table["ok"].tolist()
    (['a', 'short'], [True, False])
    >>> table["error"][1]
    'data: need at least 2 data points, got 1'
    """
    pa, _ = _pyarrow()
    path = _check_directory(directory)
    wanted = None
    if columns is not None:
        wanted = list(dict.fromkeys([*columns, "position", "track_id"]))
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
    frame = frame.drop_duplicates("track_id", keep="last")  # the partitions in written order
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

    Parameters
    ----------
    row : mapping
        A row of :func:`read_results` (``table.iloc[i]``, or a dict of its columns).
    manifold : Manifold, optional
        The manifold, instead of the one the row names.

    Returns
    -------
    BezierCurve
        The fitted curve; it evaluates bit-identically to the one fitted.

    Raises
    ------
    ValueError
        For an error record (with its reason), a manifold that the row cannot
        rebuild, or a ``manifold`` other than the row's.

    See Also
    --------
    read_results : The rows.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np, casteljau
    >>> t = np.arange(5.0)
    >>> tracks = [(t, casteljau.lonlat_to_sphere(2 * t, t))]
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     out = pathlib.Path(folder) / "results"
    ...     results = casteljau.fit_many(
    ...         casteljau.Sphere(2), tracks, lam=10.0, workers=1, progress=False,
    ...         out=out, return_results=True,
    ...     )
    ...     row = casteljau.read_results(out).iloc[0]
    >>> curve = casteljau.curve_from_row(row)
    >>> curve
    BezierCurve(Sphere(2), degree=3, n_segments=4, domain=(0.0, 4.0))
    >>> bool(np.array_equal(curve(2.5), results[0].curve(2.5)))
    True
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

    Parameters
    ----------
    directory : str or os.PathLike
        The ``out`` directory of :func:`fit_many`.
    manifold : Manifold, optional
        As for :func:`curve_from_row`.

    Returns
    -------
    dict of str to BezierCurve
        The curves, by track id (as strings).

    Raises
    ------
    ValueError
        As for :func:`read_results` and :func:`curve_from_row`.
    ImportError
        Without pyarrow (or pandas).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import numpy as np, casteljau
    >>> t = np.arange(5.0)
    >>> tracks = [(t, casteljau.lonlat_to_sphere(k + 2 * t, t)) for k in range(2)]
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     out = pathlib.Path(folder) / "results"
    ...     _ = casteljau.fit_many(
    ...         casteljau.Sphere(2), tracks, lam=10.0, workers=1, progress=False, out=out
    ...     )
    ...     curves = casteljau.load_curves(out)
    >>> list(curves)
    ['0', '1']
    >>> curves["1"].domain
    (0.0, 4.0)
    """
    frame = read_results(directory)
    frame = frame[frame["ok"].fillna(False).astype(bool)]
    return {
        str(row["track_id"]): curve_from_row(row, manifold)
        for row in frame.to_dict(orient="records")
    }
