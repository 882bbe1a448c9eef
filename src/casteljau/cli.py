"""Command line: ``casteljau demo``, ``casteljau paper`` and ``casteljau fit``."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import numpy as np

from . import cli_checks as checks
from .cli_checks import UsageError
from .curve import BezierCurve, point_and_velocity
from .io import write_atomically
from .many.progress import Progress


def _demo(args: argparse.Namespace) -> int:
    from . import Sphere, acceleration, fit, interpolate
    from .experiments import DATA_TABLE1, curve_table1

    print("casteljau demo: the paper's S² example (Table 1), four points on the unit sphere")
    print("data:", np.array2string(DATA_TABLE1, separator=", ").replace("\n", ""))
    init = curve_table1()
    rows = [("initial curve A, N=100", 10.6122, acceleration(init, 100), "")]
    for lam, paper, label in [
        (np.inf, 4.1339, "λ=∞ (interpolation) A"),
        (10.0, 1.6592, "λ=10 A part"),
    ]:
        start = time.perf_counter()
        if np.isinf(lam):
            result = interpolate(Sphere(2), DATA_TABLE1, samples=100, init=init, solver=args.solver)
        else:
            result = fit(
                Sphere(2), DATA_TABLE1, lam=lam, samples=100, init=init, solver=args.solver
            )
        took = time.perf_counter() - start
        status = "converged" if result.converged else f"NOT converged: {result.reason}"
        info = f"{result.iterations} iterations, {took:.2f} s, {status}"
        rows.append((label, paper, result.acceleration, info))
        if not np.isinf(lam):
            rows.append(("λ=10 F", 2.6497, result.cost, ""))
    print(f"\n{'quantity':26s} {'paper':>8s} {'casteljau':>12s}  solver ({args.solver})")
    for name, paper, ours, info in rows:
        print(f"{name:26s} {paper:8.4f} {ours:12.6f}  {info}")
    print("\nAll of the paper's experiments: casteljau paper")
    return 0


def _paper(args: argparse.Namespace) -> int:
    from .experiments import reproduce

    rows = reproduce(solver=args.solver)
    if getattr(args, "figures", None):
        from .figures import write_figures

        written = write_figures(args.figures, rows=rows, solver=args.solver)
        print(f"\nwrote {', '.join(path.name for path in written)} to {args.figures}")
    return 0


# -- casteljau fit ----------------------------------------------------------------------

EARTH_RADIUS_KM = 6371.0

FIT_DESCRIPTION = """\
Fit one smooth C¹ composite Bézier curve per track of a table of trajectories and
write the curves resampled, in the input's own coordinates, with their speed.

The coordinates are one of
  --lonlat LON,LAT        longitude and latitude in degrees (S²); output lon/lat in
                          the input's longitude convention ([0, 360) or (-180, 180])
                          and the speed in km/h (km per time unit for numeric times)
                          on a sphere of radius 6371 km
  --quat QX,QY,QZ,QW      unit quaternions, scalar last (SO(3)); output quaternions
                          with continuous signs and the angular speed in rad per unit
  --columns C1,...,Cn     points of ℝⁿ (default) or, with --manifold sphere, of the
                          unit sphere Sⁿ⁻¹; speed per time unit

--time names the time column: ISO-8601 date/times (output as ISO date/times) or
numbers. --id groups the rows into tracks (one fit each, rows sorted by time); without
it the whole table is one track (a row without an id is an error). The resampled
times are every --every (a duration with its unit for date/times: 1h, 30min, 6h, 1D,
500ms; a number for numeric times) or --samples equispaced times per track (default
101), at most 20,000,000 rows in all; output date/times keep the finest of the input's
and --every's resolution (at least whole seconds).

INPUT and OUTPUT are CSV, or Parquet when the name ends in .parquet or .pq (needs
pyarrow); a CSV OUTPUT ending in .gz, .bz2 or .xz is compressed so. pandas is needed:
pip install 'casteljau[table]'. The spaces around INPUT's column names are ignored.
OUTPUT is written atomically (a temporary file, then a rename); it, --plot and --curves
must be distinct files, none of them INPUT, in folders that exist. --curves writes
the fitted curves, keyed by track id, with casteljau.save (.npz or .json); --plot
draws the tracks and their fits to a PNG (needs matplotlib).

The tracks are fitted in batches by casteljau.fit_many: on every core when there are
more tracks than one batch (--workers N processes; 1 fits in this process), or on a
Dask cluster with --scheduler ADDRESS (pip install 'casteljau[dask]'). --results DIR
also writes each fit (control points, knots, λ, cost, convergence; or the reason of a
failure) to DIR as Parquet partitions, batch by batch and atomically; after an
interruption, --resume fits only the tracks DIR does not hold yet and reads the others
from it, so that OUTPUT is the same as without the interruption.

A bad track (too few points, a missing or non-numeric coordinate, a longitude outside
[-180, 360] or a latitude outside [-90, 90], times that cannot be parsed or that all
repeat) is skipped with one line on stderr naming it, the reason and the row: "file
row N" counts the lines of a CSV INPUT, its header being file row 1 (Parquet: "row N",
from 1).
Progress over the tracks goes to stderr: a bar on a terminal (with tqdm installed),
otherwise a line every few seconds.

Exit status: 0 every track fitted, 1 some tracks skipped (or none fitted), 2 usage
errors (bad options, missing columns, unreadable INPUT, OUTPUT = INPUT, a --scheduler
that does not answer within 5 s), 130 after Ctrl-C and 143 after SIGTERM (the pool's
processes are stopped; OUTPUT is not written, --results keeps the batches done).
"""


def add_fit_parser(sub) -> None:
    p = sub.add_parser(
        "fit",
        help="fit curves to a table of trajectories (CSV or Parquet)",
        description=FIT_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", metavar="INPUT", help="table of positions (.csv, .parquet)")
    kind = p.add_mutually_exclusive_group(required=True)
    kind.add_argument(
        "--lonlat", metavar="LON,LAT", help="longitude and latitude columns (degrees)"
    )
    kind.add_argument("--quat", metavar="QX,QY,QZ,QW", help="quaternion columns (scalar last)")
    kind.add_argument("--columns", metavar="C1,...,Cn", help="coordinate columns (ℝⁿ or Sⁿ⁻¹)")
    p.add_argument(
        "--manifold",
        choices=["euclidean", "sphere"],
        default="euclidean",
        help="with --columns: ℝⁿ (default) or the unit sphere Sⁿ⁻¹ (rows must be unit vectors)",
    )
    p.add_argument("--time", required=True, metavar="TIME", help="time column (ISO or numbers)")
    p.add_argument("--id", metavar="ID", help="track id column: one fit per track")
    p.add_argument(
        "--lam",
        type=_lam_argument,
        default="gcv",
        metavar="LAM",
        help="data weight λ per track: gcv (default: generalised cross-validation), cv "
        "(leave-one-out cross-validation), or a number ≥ 0 in the unit of --time-unit "
        "(inf interpolates)",
    )
    p.add_argument(
        "--segments",
        type=int,
        help="Bézier segments per track, at equally spaced knots (default: one between "
        "every two distinct times, as smoothing splines have them)",
    )
    p.add_argument("--degree", type=int, default=3, help="degree of the segments (default 3)")
    p.add_argument(
        "--time-unit",
        default="h",
        help="unit of the fit's float times for date/time input (default h); λ is per this unit",
    )
    every = p.add_mutually_exclusive_group()
    every.add_argument(
        "--every",
        metavar="DURATION",
        help="resample every DURATION (1h, 30min, 10s, 500ms; a number for numeric times)",
    )
    every.add_argument("--samples", type=int, metavar="N", help="N equispaced times per track")
    p.add_argument(
        "--out",
        required=True,
        metavar="OUTPUT",
        help="resampled curves (.csv, .csv.gz, .csv.bz2, .csv.xz, .parquet)",
    )
    p.add_argument("--plot", metavar="PNG", help="draw the tracks and the fits to this file")
    p.add_argument("--curves", metavar="FILE", help="save the fitted curves (.npz or .json)")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="processes that fit the tracks (default: every core when there are more "
        "tracks than one batch; 1: this process)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="fit on the Dask cluster of this scheduler (tcp://host:8786; needs casteljau[dask])",
    )
    p.add_argument(
        "--results",
        metavar="DIR",
        help="also write every fit (control points, knots, cost, ...) to this directory "
        "as Parquet partitions, batch by batch (casteljau.read_results reads them)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run: the tracks already in --results DIR are not "
        "fitted again (their curves are read from there)",
    )
    p.set_defaults(func=_fit)


def _names(text: str, count: int | None, option: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if any(not n for n in names) or (count is not None and len(names) != count):
        need = f"{count} column names" if count else "column names"
        raise UsageError(f"{option} takes {need} separated by commas, got {text!r}")
    return names


def _pandas():
    try:
        import pandas as pd
    except ImportError:
        raise UsageError(
            "casteljau fit reads tables with pandas: pip install 'casteljau[table]'"
        ) from None
    return pd


_is_parquet = checks.is_parquet


def _read_table(path: str):
    pd = _pandas()
    checks.check_input_path(path)
    try:
        if _is_parquet(path):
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


def _large(path: str) -> bool:
    import os

    try:
        return os.path.getsize(path) >= _LARGE_INPUT
    except OSError:
        return False


def _lam_argument(text: str) -> float | str:
    """``--lam``: ``gcv``, ``cv`` or a number ≥ 0 (``inf`` interpolates)."""
    key = text.strip().lower()
    if key in ("gcv", "cv"):
        return key
    try:
        value = float(key)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected gcv, cv or a number ≥ 0 (inf interpolates), got {text!r}"
        ) from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be ≥ 0 (inf interpolates), got {text!r}")
    return value


class _Prepared:
    """The table cut into tracks, checked and converted all at once (:func:`_prepare`).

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


def _prepare(args, table, columns, manifold) -> _Prepared:
    """Check every track and convert its points, the whole table in a few vectorised calls.

    A track is refused, with the first reason that applies, for: too few points; a time
    that is missing; a time that cannot be read; coordinates that cannot be converted (its
    rows sorted by time); all its points at one time.  The messages name the row of
    INPUT (:class:`~casteljau.cli_checks.RowNames`).
    """
    from .convert import longitude_conventions, to_float_times
    from .many.tracks import TableTracks

    pd = _pandas()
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
    return _Prepared(split, points, refused, conventions)


def _points(args, values, starts, manifold):
    """Points of all rows and the error of each track whose coordinates are refused."""
    from .convert import as_manifold_points, lonlat_to_sphere, quaternions_to_matrices
    from .many.tracks import convert_by_track, lonlat_refused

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


def _searchsorted_right(flat, first, count, values, owner):
    """``np.searchsorted(flat[first[c]:first[c] + count[c]], v, side="right")`` for every
    value ``v`` of ``values``, ``c = owner`` of it: one vectorised binary search over the
    knots of many curves at once, as exact as the one-curve call."""
    lo = first[owner].copy()
    hi = lo + count[owner]
    last = len(flat) - 1
    while True:
        active = lo < hi
        if not np.any(active):
            return lo - first[owner]
        mid = (lo + hi) // 2
        right = flat[np.minimum(mid, last)] <= values
        lo = np.where(active & right, mid + 1, lo)
        hi = np.where(active & ~right, mid, hi)


def _resample_times(args, curves):
    """The resampled times of every curve, end to end, and the curve of each."""
    lo = np.array([c.origin + float(c.knots[0]) for c in curves])  # curve.domain
    hi = np.array([c.origin + float(c.knots[-1]) for c in curves])
    n = len(curves)
    if args.every is None:
        size = 101 if args.samples is None else args.samples
        times = np.linspace(lo, hi, size, axis=1).ravel()  # per curve as np.linspace(lo, hi)
        return times, np.repeat(np.arange(n), size)
    axis = curves[0].time_axis
    step = args.every_float if axis.origin is None else args.every_ns
    if step is None:  # a column that mixes numbers and dates (else _check_resampling says)
        kind = "numbers" if axis.origin is None else "date/times"
        raise UsageError(f"--every {args.every!r} does not fit times that are {kind}")
    step = step if axis.origin is None else step / axis.nanoseconds
    with np.errstate(over="ignore", invalid="ignore"):
        estimate = np.floor((hi - lo) / step * (1 + 1e-12)) + 1
    if not np.sum(estimate) <= checks.MAX_OUTPUT_ROWS:
        raise UsageError(
            f"--every {args.every} would resample to more than {checks.MAX_OUTPUT_ROWS:,} rows"
        )
    counts = estimate.astype(np.int64)
    owner = np.repeat(np.arange(n), counts)
    index = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)
    return np.minimum(lo[owner] + step * index, hi[owner]), owner


#: Evaluations per vectorised call of the resampling (bounds its memory, about 100 MB).
_CHUNK = 1 << 16


def _evaluate_all(curves, times, owner):
    """Points and speeds of every curve at its resampled times, many curves per call.

    What ``curve(s)`` and ``curve.speed(s)`` compute curve by curve, from the same times
    relative to each origin, the same segment and local time (an exact vectorised search
    of the knots): bit for bit where a curve's own call would take the same kernels (the
    compiled trees take calls of at least 16 evaluations, as 101 samples or 6-hourly
    tracks resampled hourly are), else to rounding.
    """
    from .curve import bezier_with_adjoint

    manifold = curves[0].manifold
    knots = [np.asarray(c.knots) for c in curves]
    n_knots = np.array([len(k) for k in knots])
    flat = np.concatenate(knots)
    first = np.cumsum(n_knots) - n_knots
    control = np.concatenate([c.control_points for c in curves])
    origin = np.array([c.origin for c in curves])
    relative = times - origin[owner]
    found = _searchsorted_right(flat, first, n_knots, relative, owner)
    local = np.clip(found - 1, 0, n_knots[owner] - 2)  # as curve.locate
    k = first[owner] + local
    h = flat[k + 1] - flat[k]
    u = (relative - flat[k]) / h
    segment = (first - np.arange(len(curves)))[owner] + local  # segments before: knots - 1
    points = np.empty((len(times), *manifold.point_shape))
    speed = np.empty(len(times))
    for start in range(0, len(times), _CHUNK):
        chunk = slice(start, start + _CHUNK)
        s, v = segment[chunk], u[chunk]
        points[chunk] = bezier_with_adjoint(manifold, control, s, v)[0]
        at, velocity = point_and_velocity(manifold, control, s, v, h[chunk])
        speed[chunk] = manifold.norm(at, velocity)
    return points, speed


def _resampled(args, curves, conventions, columns):
    """The output columns of the fitted curves, resampled: times, points and speed."""
    from .convert import matrices_to_quaternions, sphere_to_lonlat

    times, owner = _resample_times(args, curves)
    points, speed = _evaluate_all(curves, times, owner)
    axis = curves[0].time_axis
    out = {}
    if axis.origin is not None:
        origins = np.array([c.time_axis.origin for c in curves], dtype="datetime64[ns]")
        steps = np.round(times * axis.nanoseconds).astype(np.int64)  # TimeAxis.to_datetime
        stamps = origins[owner] + steps.astype("timedelta64[ns]")
        # to the finest unit of the input's times and of --every (at least seconds)
        unit = getattr(args, "time_resolution", "s")
        size = checks.unit_ns(unit)
        if size > 1:
            ns = stamps.astype(np.int64)
            stamps = ((ns + size // 2) // size * size).astype("datetime64[ns]")
        out[args.time] = np.datetime_as_string(stamps, unit=unit)
    else:
        out[args.time] = times
    if args.lonlat:
        lon, lat = np.empty(len(times)), np.empty(len(times))
        convention = np.array(conventions, dtype=object)
        for name in ("180", "360"):
            rows = np.flatnonzero(convention[owner] == name)
            lon[rows], lat[rows] = sphere_to_lonlat(points[rows], convention=name)
        for k in np.flatnonzero([not isinstance(c, str) for c in convention]):
            rows = np.flatnonzero(owner == k)  # an unwrapped track: continued from its start
            lon[rows], lat[rows] = sphere_to_lonlat(points[rows], convention=convention[k])
        out[columns[0]], out[columns[1]] = lon, lat
        if axis.origin is not None:
            out["speed_km_h"] = speed * EARTH_RADIUS_KM * 3.6e12 / axis.nanoseconds
        else:
            out["speed_km_per_time_unit"] = speed * EARTH_RADIUS_KM
    elif args.quat:
        q = _continuous(matrices_to_quaternions(points, continuous=False), owner)
        for k, name in enumerate(columns):
            out[name] = q[:, k]
        out[f"speed_rad_per_{axis.unit}" if axis.origin is not None else "speed"] = speed
    else:
        for k, name in enumerate(columns):
            out[name] = points[:, k]
        out[f"speed_per_{axis.unit}" if axis.origin is not None else "speed"] = speed
    return out, owner


def _continuous(q, owner):
    """Quaternion signs continuous along each track, the first with a non-negative scalar
    part: ``matrices_to_quaternions(continuous=True)`` of every track at once."""
    start = np.ones(len(q), dtype=bool)
    start[1:] = owner[1:] != owner[:-1]
    flip = np.empty(len(q), dtype=bool)  # the sign changes from the row before (or from +)
    flip[1:] = np.sum(q[1:] * q[:-1], axis=-1) < 0
    flip[start] = q[start, 3] < 0
    flips = np.cumsum(flip)
    before = (flips - flip)[start][np.cumsum(start) - 1]  # the changes of earlier tracks
    return q * np.where((flips - before) % 2 == 1, -1.0, 1.0)[:, None]


#: Characters that make pandas quote a CSV field.
_QUOTED = (",", '"', "\n", "\r")


def _csv_lines(frame) -> list[str] | None:
    """The rows of ``frame`` as ``frame.to_csv(index=False, header=False)`` writes them,
    one string per row, or ``None`` if a field would span lines.

    Finite floats are written by ``float.__repr__``, the shortest round trip, which is
    the text pandas writes, in half its time; strings and integers as they are.  Any
    other column, a non-finite float or a string that pandas would quote: pandas.
    """
    columns = []
    for name in frame.columns:
        values = frame[name].to_numpy()
        if values.dtype.kind == "f" and np.all(np.isfinite(values)):
            columns.append(list(map(float.__repr__, values.tolist())))
        elif values.dtype.kind in "iu":
            columns.append(list(map(str, values.tolist())))
        elif values.dtype.kind in "OU" and all(type(v) is str for v in values.tolist()):
            strings = values.tolist()
            if any(c in v for v in set(strings) for c in _QUOTED) or "" in strings:
                break
            columns.append(strings)
        else:
            break
    else:
        return [",".join(row) + "\n" for row in zip(*columns, strict=True)]
    lines = frame.to_csv(index=False, header=False).splitlines(keepends=True)
    return lines if len(lines) == len(frame) else None


class _Output:
    """OUTPUT, resampled and formatted a few dozen curves at a time as the fits arrive.

    While a pool fits the tracks this process only waits: the curves that are done are
    resampled (:func:`_resampled`, vectorised over them) and formatted as CSV lines in
    the meantime, which costs a fraction of the time it takes after the fits.
    :meth:`write` writes the rows in the order of the tracks, atomically.
    """

    #: Curves per resampling call.
    EVERY = 64

    def __init__(self, args, columns, prepared):
        self.args, self.columns, self.prepared = args, columns, prepared
        self.csv = not _is_parquet(args.out)
        self.pending: list[int] = []
        self.curves: dict[int, BezierCurve] = {}
        self.frames: list = []
        self.lines: list = []  # per frame its CSV lines, or None if a field spans lines
        self.where: dict[int, tuple[int, int, int]] = {}  # track: frame, first row, end

    def add(self, k: int, curve: BezierCurve) -> None:
        self.pending.append(k)
        self.curves[k] = curve
        if len(self.pending) >= self.EVERY:
            self.flush()

    def flush(self) -> None:
        if not self.pending:
            return
        pd = _pandas()
        tracks, self.pending = self.pending, []
        args, split = self.args, self.prepared.split
        conventions = [self.prepared.conventions[k] for k in tracks] if args.lonlat else None
        out, owner = _resampled(args, [self.curves[k] for k in tracks], conventions, self.columns)
        if args.id:  # the ids as the column holds them (its dtype kept)
            out = {args.id: split.ids.take(np.asarray(tracks)[owner]), **out}
        frame = pd.DataFrame(out)
        ends = np.cumsum(np.bincount(owner, minlength=len(tracks)))
        for k, start, end in zip(tracks, np.r_[0, ends[:-1]], ends, strict=True):
            self.where[k] = (len(self.frames), int(start), int(end))
        self.frames.append(frame)
        if self.csv:
            self.lines.append(_csv_lines(frame))

    def write(self, order: list[int]) -> int:
        """Write the rows of the tracks ``order``, in that order; returns their number."""
        pd = _pandas()
        self.flush()
        args = self.args
        if not self.frames:
            empty = pd.DataFrame(
                columns=[*([args.id] if args.id else []), args.time, *self.columns]
            )
            frames = [empty]
        elif self.csv and all(lines is not None for lines in self.lines):
            pieces = [self.frames[0].head(0).to_csv(index=False)]
            for k in order:
                frame, start, end = self.where[k]
                pieces.extend(self.lines[frame][start:end])
            text = checks.compress("".join(pieces).encode(), checks.compression(args.out))
            write_atomically(args.out, lambda f: f.write(text))
            return len(pieces) - 1
        else:
            frames = [self.frames[f].iloc[a:b] for f, a, b in map(self.where.get, order)]
        table = pd.concat(frames, ignore_index=True)
        if self.csv:  # compressed as the suffix says (.gz, .bz2, .xz), as pandas reads it
            text = checks.compress(table.to_csv(index=False).encode(), checks.compression(args.out))
            write_atomically(args.out, lambda f: f.write(text))
        else:
            write_atomically(args.out, lambda f: table.to_parquet(f, index=False))
        return len(table)


class _Refused:
    """A track that the fit refused (now or, with --resume, in the earlier run)."""

    def __init__(self, reason: str):
        self.reason = reason


def _fit_all(args, manifold, tracks):
    """``(id, outcome)`` per track as the batches finish: a FitResult or a ``_Refused``.

    The fits go through :func:`casteljau.fit_many` (a pool of processes for many
    tracks, or the Dask cluster of ``--scheduler``); with ``--resume`` the tracks that
    ``--results`` already holds come from there, as a BezierCurve or a ``_Refused``.
    """
    from .many import TrackError, fit_many
    from .results_store import ResultsLocked

    if not tracks:
        return
    segments = args.segments
    try:
        run = fit_many(
            manifold,
            tracks,
            workers=args.workers,
            scheduler=args.scheduler,
            out=args.results,
            resume=args.resume,
            return_results=True,
            as_completed=True,
            progress=False,  # the command's own progress counts the skipped tracks too
            lam=args.lam,
            degree=args.degree,
            segments=segments,
            time_unit=args.time_unit,
        )
    except ImportError as err:
        raise UsageError(str(err)) from None
    except (ValueError, ResultsLocked) as err:  # a second writer is refused like a bad folder
        raise UsageError(f"--results: {err}") from None
    fitted = set()
    for label, outcome in run:
        fitted.add(label)
        if isinstance(outcome, TrackError):
            yield label, _Refused(outcome.reason)
        else:
            yield label, outcome
    if args.resume:
        from .results_store import curve_from_row, read_results

        wanted = {track["id"] for track in tracks} - fitted
        for row in read_results(args.results).to_dict(orient="records"):
            if row["track_id"] not in wanted:
                continue
            if row["ok"]:
                yield row["track_id"], curve_from_row(row, manifold)
            else:
                yield row["track_id"], _Refused(row["error"])


def _check_resampling(args, prepared) -> None:
    """--every fits the time column (a duration for date/times, a number for numbers),
    and OUTPUT would not hold more than ``MAX_OUTPUT_ROWS`` rows."""
    from .convert import _unit

    split = prepared.split
    kind = None if split.times is None else split.times.dtype.kind
    dated = kind in ("M", "m")
    args.time_resolution = "s"
    if kind == "M" and len(split.times):
        stamps = split.times[~np.isnat(split.times)].astype(np.int64)
        args.time_resolution = checks.time_resolution(stamps)
    if args.every is not None and kind is not None:
        if dated and args.every_float is not None:
            raise UsageError(
                f"--every {args.every!r} has no unit, but the times in {args.time!r} are "
                "date/times: give a duration such as 1h, 30min, 10s or 500ms"
            )
        if not dated and args.every_float is None:
            raise UsageError(
                f"--every {args.every!r} is a duration, but the times in {args.time!r} are "
                "numbers: give a step in their unit, a number such as --every 1"
            )
        if kind == "M":
            args.time_resolution = checks.finer(
                args.time_resolution, checks.time_resolution([args.every_ns])
            )
    wanted = [k for k in range(len(split)) if k not in prepared.refused]
    if not wanted:
        return
    if args.every is None:
        total = len(wanted) * (101 if args.samples is None else args.samples)
        option = f"--samples {args.samples}"
    elif split.key is None:
        return  # numbers and dates mixed: these tracks are refused one by one
    else:
        first = split.starts[np.asarray(wanted)]
        last = split.starts[np.asarray(wanted) + 1] - 1
        span = split.key[last] - split.key[first]
        step = args.every_ns / _unit(args.time_unit)[1] if dated else args.every_float
        with np.errstate(over="ignore", invalid="ignore"):
            total = float(np.sum(np.floor(span / step) + 1))
        option = f"--every {args.every}"
    if not total <= checks.MAX_OUTPUT_ROWS:
        raise UsageError(
            f"{option} would resample the {len(wanted)} track(s) to {total:,.0f} rows, more "
            f"than {checks.MAX_OUTPUT_ROWS:,}: choose a longer step or fewer samples"
        )


def _fit(args: argparse.Namespace) -> int:
    from .manifolds import Euclidean, Rotations, Sphere

    try:
        with checks.Interrupts():
            return _fit_tables(args, Euclidean, Rotations, Sphere)
    except UsageError as err:
        print(f"casteljau fit: error: {err}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, checks.Terminated) as err:
        checks.stop_processes()
        what = "interrupted (Ctrl-C)" if isinstance(err, KeyboardInterrupt) else "terminated"
        kept = f"; the fits done are in --results {args.results!r}" if args.results else ""
        written = "was written" if getattr(args, "written", False) else "was not written"
        print(f"casteljau fit: {what}: OUTPUT {args.out!r} {written}{kept}", file=sys.stderr)
        return 130 if isinstance(err, KeyboardInterrupt) else 143


def _fit_tables(args, Euclidean, Rotations, Sphere) -> int:
    checks.check_outputs(args)
    if args.samples is not None and args.samples < 2:
        raise UsageError(f"--samples must be at least 2, got {args.samples}")
    if args.degree < 2:
        raise UsageError(f"--degree must be at least 2, got {args.degree}")
    if args.segments is not None and args.segments < 1:
        raise UsageError(f"--segments must be at least 1, got {args.segments}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        raise UsageError("--workers sizes the local pool: the --scheduler's cluster has its own")
    if args.resume and args.results is None:
        raise UsageError("--resume continues the fits in --results DIR: give --results")
    if args.results is not None:
        import os

        if os.path.isdir(args.results) and os.listdir(args.results) and not args.resume:
            raise UsageError(
                f"--results {args.results!r} is not empty: pass --resume to continue it, "
                "or choose a new directory"
            )
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise UsageError("--results writes Parquet: pip install 'casteljau[table]'") from None
    if args.curves is not None and not args.curves.lower().endswith((".npz", ".json")):
        raise UsageError(f"--curves {args.curves!r}: use a .npz or .json file name")
    if args.plot is not None:
        try:
            import matplotlib

            matplotlib.use("Agg")
        except ImportError:
            raise UsageError("--plot needs matplotlib: pip install 'casteljau[plot]'") from None
    if args.scheduler is not None:
        checks.check_scheduler(args.scheduler)
    if args.scheduler is None and args.workers != 1 and _large(args.input):
        from .many.executors import start_server

        start_server()  # the pool's processes start while pandas reads the table
    pd = _pandas()
    args.every_ns = args.every_float = None
    if args.every is not None:
        try:
            args.every_float = float(args.every)
        except ValueError:
            pass
        try:
            args.every_ns = pd.Timedelta(args.every).value
        except ValueError:
            if args.every_float is None:
                raise UsageError(
                    f"--every {args.every!r} is not a duration (e.g. 1h, 30min, 6h, 1D)"
                ) from None
        if (args.every_ns is not None and args.every_ns <= 0) or (
            args.every_float is not None and args.every_float <= 0
        ):
            raise UsageError(f"--every must be positive, got {args.every!r}")
    try:
        from .convert import _unit

        _unit(args.time_unit)
    except ValueError as err:
        raise UsageError(f"--time-unit: {err}") from None
    if args.lonlat:
        columns, manifold = _names(args.lonlat, 2, "--lonlat"), Sphere(2)
    elif args.quat:
        columns, manifold = _names(args.quat, 4, "--quat"), Rotations(3)
    else:
        columns = _names(args.columns, None, "--columns")
        if args.manifold == "sphere":
            if len(columns) < 2:
                raise UsageError("--manifold sphere needs at least 2 columns")
            manifold = Sphere(len(columns) - 1)
        else:
            manifold = Euclidean(len(columns))
    table = _read_table(args.input)
    needed = [*columns, args.time, *([args.id] if args.id else [])]
    missing = [c for c in needed if c not in table.columns]
    if missing:
        raise UsageError(
            f"INPUT has no column {missing[0]!r}; its columns are "
            + ", ".join(map(str, table.columns))
        )
    if args.id:
        checks.check_ids(table, args.id, checks.RowNames(args.input))
    prepared = _prepare(args, table, columns, manifold)
    split = prepared.split
    _check_resampling(args, prepared)
    progress = Progress(len(split), True, label="casteljau fit", failures="skipped")
    skipped = 0
    outcomes, labels, tracks = {}, {}, []
    output = _Output(args, columns, prepared)
    row_names, file_times = checks.RowNames(args.input), table[args.time].to_numpy()
    try:
        for k in range(len(split)):
            if k in prepared.refused:
                skipped += 1
                progress.write(f"casteljau fit: skipped {prepared.name(k)}: {prepared.refused[k]}")
                progress.update(1, 1)
                continue
            rows = split.rows(k)
            labels[prepared.label(k)] = k
            tracks.append(
                {"id": prepared.label(k), "t": split.fit_times(k), "data": prepared.points[rows]}
            )
        for label, outcome in _fit_all(args, manifold, tracks):
            k = labels[label]
            outcomes[k] = outcome
            if isinstance(outcome, _Refused):
                track_rows = split.order[split.rows(k)]
                reason = checks.file_rows(str(outcome.reason), track_rows, row_names, file_times)
                progress.write(f"casteljau fit: skipped {prepared.name(k)}: {reason}")
            else:
                output.add(k, outcome if isinstance(outcome, BezierCurve) else outcome.curve)
            progress.update(1, int(isinstance(outcome, _Refused)))
    finally:
        progress.close(last_line=False)  # the command's summary follows
    fitted = [k for k in labels.values() if not isinstance(outcomes[k], _Refused)]
    skipped += len(labels) - len(fitted)
    results = {prepared.label(k): outcomes[k] for k in fitted}
    try:
        rows = output.write(fitted)
        args.written = True
    except ImportError as err:
        raise UsageError(f"writing Parquet needs pyarrow ({err}): pip install pyarrow") from None
    except OSError as err:
        raise UsageError(f"cannot write {args.out!r}: {err}") from None
    if args.curves is not None and results:
        from .io import save

        save(results, args.curves)
    if args.plot is not None and results:
        data = {prepared.label(k): prepared.points[split.rows(k)] for k in fitted}
        times = {
            prepared.label(k): output.curves[k].time_axis.to_float(split.fit_times(k))
            for k in fitted
        }
        _plot(args, results, data, times, manifold)
    print(
        f"casteljau fit: {len(results)} fitted, {skipped} skipped, {rows} rows to {args.out}",
        file=sys.stderr,
    )
    return 0 if skipped == 0 and results else 1


def _plot(args, results, data, times, manifold) -> None:
    from .plot import _pyplot, save_figure

    plt = _pyplot()
    if args.lonlat:
        from .plot import plot_lonlat

        ax = plot_lonlat(results, data=data, legend=len(results) <= 12)
        lam = args.lam if isinstance(args.lam, str) else f"{args.lam:g}"
        ax.set_title(f"{len(results)} tracks (dots) and their fits (lines), λ = {lam}")
        fig = ax.figure
    else:
        fig, axes = plt.subplots(
            manifold.point_shape[0],
            1,
            sharex=True,
            squeeze=False,
            figsize=(7, 1.6 * manifold.point_shape[0] + 1),
        )
        for name, result in results.items():
            curve = result if isinstance(result, BezierCurve) else result.curve
            t, points = curve.sample(400)
            shown = points.reshape(len(points), -1)
            raw = data[name].reshape(len(data[name]), -1)
            for k, ax in enumerate(axes[:, 0]):
                line = ax.plot(t, shown[:, k], lw=1)[0]
                ax.plot(times[name], raw[:, k], ".", color=line.get_color(), ms=3)
        fig.tight_layout()
    save_figure(fig, args.plot, dpi=110)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``casteljau`` command."""
    parser = argparse.ArgumentParser(
        prog="casteljau",
        description="Fit smooth composite Bézier curves to data on Riemannian manifolds.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"casteljau {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, func, text in [
        ("demo", _demo, "fit the paper's S² example and compare with the paper"),
        ("paper", _paper, "reproduce every experiment of the paper as a table"),
    ]:
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("--solver", default="lbfgs", choices=["lbfgs", "cg", "gradient_descent"])
        if name == "paper":
            p.add_argument(
                "--figures",
                metavar="DIR",
                help="also write the paper's Figs 7–11 as PNGs and report.md into DIR",
            )
        p.set_defaults(func=func)
    add_fit_parser(sub)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        print(f"casteljau: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
