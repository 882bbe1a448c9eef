"""Checks of ``casteljau fit``'s command line and INPUT before any work is done.

Every check raises :class:`UsageError` (exit status 2) with a message that names the
option, the column or the row of INPUT; :func:`coordinate_problems` finds the rows whose
coordinates cannot be used, for the tracks that hold them to be skipped with that row.

Rows of INPUT are named as in the file: ``row N`` counts the lines of a CSV file with
the header as row 1 (the first data row is row 2), and the rows of a Parquet file from 1.
"""

from __future__ import annotations

import os
import re
import socket

import numpy as np

from ..convert.times import _unit


class UsageError(Exception):
    """A mistake in the command line or the input table: exit status 2."""


#: The most rows that --every or --samples may ask OUTPUT to hold.
MAX_OUTPUT_ROWS = 20_000_000

#: Compressed CSV OUTPUT: suffix and module.
COMPRESSIONS = {".gz": "gzip", ".bz2": "bz2", ".xz": "lzma"}
_REFUSED_COMPRESSIONS = (".zip", ".zst", ".tar", ".tgz", ".tbz2", ".txz", ".z", ".lz4")


def is_parquet(path: str) -> bool:
    return path.lower().endswith((".parquet", ".pq"))


def compression(path: str) -> str | None:
    """The module that compresses OUTPUT ``path`` (from its suffix), or ``None``."""
    suffix = os.path.splitext(path)[1].lower()
    return COMPRESSIONS.get(suffix)


def compress(data: bytes, module: str | None) -> bytes:
    if module is None:
        return data
    import importlib

    return importlib.import_module(module).compress(data)


class RowNames:
    """``row N`` of INPUT for the table's row index ``i`` (0-based, in file order)."""

    def __init__(self, path: str):
        self.csv = not is_parquet(path)
        self.offset = 2 if self.csv else 1  # a CSV file's header is file row 1

    def __call__(self, i: int) -> str:
        return f"{'file row' if self.csv else 'row'} {int(i) + self.offset}"


def check_outputs(args) -> None:
    """OUTPUT, --plot, --curves and --results: distinct files (and none is INPUT), each
    in a folder that exists, with a suffix that is written as the name says."""
    given = [
        (f"--{name}", getattr(args, name))
        for name in ("out", "plot", "curves", "results")
        if getattr(args, name) is not None
    ]
    real = {option: os.path.realpath(path) for option, path in given}
    source = os.path.realpath(args.input)
    for option, path in given:
        if real[option] == source or (
            os.path.exists(path)
            and os.path.exists(args.input)
            and os.path.samefile(path, args.input)
        ):
            raise UsageError(f"{option} {path!r} is the INPUT file; refusing to overwrite it")
    for k, (option, path) in enumerate(given):
        for other, _ in given[:k]:
            if real[option] == real[other]:
                raise UsageError(
                    f"{other} and {option} are the same file {path!r}: one would replace "
                    "the other; give each its own name"
                )
    for option, path in given:
        if option == "--results":
            continue
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise UsageError(f"{option} {path!r}: the folder {folder!r} does not exist")
        if os.path.isdir(path):
            raise UsageError(f"{option} {path!r} is a directory; give a file name")
    out = args.out
    stem, suffix = os.path.splitext(out)
    if is_parquet(stem) and suffix.lower() in (*COMPRESSIONS, *_REFUSED_COMPRESSIONS):
        raise UsageError(
            f"--out {out!r}: a Parquet file compresses itself; name it .parquet, or .csv{suffix} "
            "for compressed CSV"
        )
    if not is_parquet(out) and compression(out) is None:
        suffix = os.path.splitext(out)[1].lower()
        if suffix in _REFUSED_COMPRESSIONS:
            raise UsageError(
                f"--out {out!r}: {suffix} is not written; compressed CSV OUTPUT is written for "
                + ", ".join(COMPRESSIONS)
                + " (or use .csv or .parquet)"
            )


def check_input_path(path: str) -> None:
    if os.path.isdir(path):
        raise UsageError(f"cannot read {path!r}: it is a directory, not a table file")
    if not os.path.exists(path):
        raise UsageError(f"cannot read {path!r}: no such file")
    if not os.path.isfile(path):
        raise UsageError(f"cannot read {path!r}: not a regular file")


def strip_header(table):
    """The column names without the spaces around them (``storm, when`` → ``when``)."""
    names = [c.strip() if isinstance(c, str) else c for c in table.columns]
    if names != list(table.columns):
        if len(set(names)) != len(names):
            raise UsageError(
                "INPUT's header names a column twice once the spaces around the names are "
                "removed: " + ", ".join(repr(c) for c in table.columns)
            )
        table.columns = names
    return table


def check_ids(table, column: str, rows: RowNames) -> None:
    """No row without a track id (they would be fitted as one track named nan)."""
    empty = np.flatnonzero(table[column].isna().to_numpy())
    if len(empty):
        shown = ", ".join(rows(i) for i in empty[:10])
        more = f" and {len(empty) - 10} more" if len(empty) > 10 else ""
        raise UsageError(
            f"--id {column!r}: {len(empty)} row(s) of INPUT have no track id "
            f"({shown}{more}); fill them in or remove those rows"
        )


def check_scheduler(address: str, timeout: float = 5.0) -> None:
    """A TCP connection to the --scheduler, in at most ``timeout`` seconds."""
    match = re.fullmatch(r"(?:(tcp|tls)://)?\[?([^\]/]+?)\]?(?::(\d+))?/?", address.strip())
    if match is None:
        return  # inproc://, ucx://, a scheduler file ...: Dask says what is wrong
    host, port = match.group(2), int(match.group(3) or 8786)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as err:
        reason = "timed out" if isinstance(err, TimeoutError) else (err.strerror or str(err))
        raise UsageError(
            f"--scheduler {address!r}: cannot connect to {host}:{port} ({reason}); "
            "is the Dask scheduler running there?"
        ) from None


def numeric_columns(table, columns, rows: RowNames):
    """The columns as floats (NaN where a row is missing or not a number) and, per row
    of the table that cannot be used, the reason naming the column and the row."""
    import pandas as pd

    values = np.empty((len(table), len(columns)))
    reason = np.full(len(table), None, dtype=object)
    for j, name in enumerate(columns):
        column = table[name]
        if column.dtype.kind in "fiub":
            values[:, j] = column.to_numpy(dtype=float, na_value=np.nan)
            text = None
        else:
            values[:, j] = pd.to_numeric(column, errors="coerce").to_numpy(
                dtype=float, na_value=np.nan
            )
            text = column.to_numpy()
        missing = column.isna().to_numpy()
        for i in np.flatnonzero(np.isnan(values[:, j]) & (reason == None)):  # noqa: E711
            if missing[i]:
                reason[i] = f"{rows(i)}: {name} is missing"
            elif text is not None:
                reason[i] = f"{rows(i)}: {name} {text[i]!r} is not a number"
        for i in np.flatnonzero(np.isinf(values[:, j]) & (reason == None)):  # noqa: E711
            reason[i] = f"{rows(i)}: {name} is {values[i, j]} (must be finite)"
    return values, reason


def lonlat_problems(values, reason, columns, rows: RowNames) -> None:
    """Add the rows of longitudes outside [-180, 360] and latitudes outside [-90, 90]."""
    lon, lat = values[:, 0], values[:, 1]
    free = reason == None  # noqa: E711
    with np.errstate(invalid="ignore"):
        bad_lon = free & np.isfinite(lon) & ~((lon >= -180) & (lon <= 360))
        bad_lat = free & ~bad_lon & np.isfinite(lat) & ~((lat >= -90) & (lat <= 90))
    for i in np.flatnonzero(bad_lon):
        reason[i] = f"{rows(i)}: {columns[0]} {lon[i]:g} is not a longitude in [-180, 360] degrees"
    for i in np.flatnonzero(bad_lat):
        hint = (
            " (casteljau fit reads latitudes: convert colatitudes with 90 - colatitude)"
            if 90 < lat[i] <= 180
            else ""
        )
        reason[i] = (
            f"{rows(i)}: {columns[1]} {lat[i]:g} is not a latitude in [-90, 90] degrees{hint}"
        )


def first_problem_per_track(reason, order, starts) -> dict[int, str]:
    """Per track with a row that cannot be used, the reason of its first row in the file."""
    bad = np.asarray([r is not None for r in reason], dtype=bool)
    if not np.any(bad):
        return {}
    found = {}
    tracks = np.flatnonzero(np.logical_or.reduceat(bad[order], starts[:-1]))
    for k in tracks:
        table_rows = order[starts[k] : starts[k + 1]]
        found[int(k)] = reason[int(np.min(table_rows[bad[table_rows]]))]
    return found


_ROW = re.compile(r"\b(?:row|data point) (\d+)\b")


_TIME = re.compile(r"\bt\[(\d+)\] = [-+0-9.eE]+(?:inf|nan)?")


def file_rows(message: str, table_rows, rows: RowNames, times=None) -> str:
    """A message that names ``row i`` (or ``data point i``) of a track (0-based, in the
    track's order) with the row of INPUT instead; with ``times`` (INPUT's time column),
    also ``t[i] = 306`` (a float time of the fit) as the row and its time in INPUT."""

    def replace(match):
        i = int(match.group(1))
        return rows(table_rows[i]) if i < len(table_rows) else match.group(0)

    def replace_time(match):
        i = int(match.group(1))
        if i >= len(table_rows):
            return match.group(0)
        return f"{rows(table_rows[i])} ({times[table_rows[i]]})"

    if times is not None:
        message, found = _TIME.subn(replace_time, message)
        if found:
            return message
    return _ROW.sub(replace, message, count=1)


def time_resolution(ns) -> str:
    """The coarsest of s, ms, us, ns that every value (integer nanoseconds) is a multiple of."""
    ns = np.asarray(ns, dtype=np.int64)
    for unit, size in (("s", 10**9), ("ms", 10**6), ("us", 10**3)):
        if np.all(ns % size == 0):
            return unit
    return "ns"


def finer(a: str, b: str) -> str:
    return a if unit_ns(a) <= unit_ns(b) else b


def unit_ns(unit: str) -> int:
    """Length of a time unit in nanoseconds (the library's table of units)."""
    return _unit(unit)[1]


# -- Ctrl-C and SIGTERM -----------------------------------------------------------------


class Terminated(BaseException):
    """SIGTERM, raised in the main thread (a BaseException, as KeyboardInterrupt is)."""


def stop_processes() -> None:
    """End the worker processes of the local pool and the fork server, without waiting
    for the fits in flight: after Ctrl-C or SIGTERM none of them keeps running."""
    import multiprocessing
    import signal
    import time

    children = multiprocessing.active_children()
    for child in children:
        try:
            child.terminate()
        except (OSError, ValueError):
            pass
    deadline = time.monotonic() + 2.0
    for child in children:
        try:
            child.join(max(0.0, deadline - time.monotonic()))
            if child.is_alive():
                child.kill()
                child.join(1.0)
        except (OSError, ValueError, AssertionError):
            pass
    try:
        from multiprocessing import forkserver

        server = forkserver._forkserver
    except (ImportError, AttributeError):
        return
    pid = getattr(server, "_forkserver_pid", None)
    if pid is None:
        return
    if server._lock.acquire(timeout=1.0):
        try:
            server._stop_unlocked()  # closes its "alive" pipe: it exits, and is reaped
            return
        except (OSError, ChildProcessError):
            pass
        finally:
            server._lock.release()
    try:
        os.kill(pid, signal.SIGTERM)
    except OSError:
        pass


class Interrupts:
    """While in use: SIGINT and SIGTERM stop the pool's processes, then raise
    KeyboardInterrupt or :class:`Terminated` in the main thread."""

    def __enter__(self):
        import signal
        import threading

        self.previous = {}
        if threading.current_thread() is not threading.main_thread():
            return self
        for number, error in ((signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, Terminated)):

            def handler(signum, frame, error=error):
                stop_processes()
                raise error()

            try:
                self.previous[number] = signal.signal(number, handler)
            except (ValueError, OSError):
                pass
        return self

    def __exit__(self, *exc):
        import signal

        for number, previous in self.previous.items():
            signal.signal(number, previous)
        return False
