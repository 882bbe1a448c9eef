"""OUTPUT of ``casteljau fit``: the fitted curves resampled, vectorised over many curves,
formatted and written atomically."""

from __future__ import annotations

import numpy as np

from ..convert import EARTH_RADIUS_KM
from ..curve import BezierCurve, points_and_velocities
from ..io import write_atomically
from . import checks, tables
from .checks import UsageError


def searchsorted_right(flat, first, count, values, owner):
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


def resample_times(args, curves):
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
    if (
        step is None
    ):  # a column that mixes numbers and dates (else the fit command's resampling check says)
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


def evaluate_all(curves, times, owner):
    """Points and speeds of every curve at its resampled times, many curves per call.

    What ``curve(s)`` and ``curve.speed(s)`` compute curve by curve, from the same times
    relative to each origin, the same segment and local time (an exact vectorised search
    of the knots): bit for bit where a curve's own call would take the same kernels (the
    compiled trees take calls of at least 16 evaluations, as 101 samples or 6-hourly
    tracks resampled hourly are), else to rounding.
    """
    manifold = curves[0].manifold
    knots = [np.asarray(c.knots) for c in curves]
    n_knots = np.array([len(k) for k in knots])
    flat = np.concatenate(knots)
    first = np.cumsum(n_knots) - n_knots
    control = np.concatenate([c.control_points for c in curves])
    origin = np.array([c.origin for c in curves])
    relative = times - origin[owner]
    found = searchsorted_right(flat, first, n_knots, relative, owner)
    local = np.clip(found - 1, 0, n_knots[owner] - 2)  # as curve.locate
    k = first[owner] + local
    h = flat[k + 1] - flat[k]
    u = (relative - flat[k]) / h
    segment = (first - np.arange(len(curves)))[owner] + local  # segments before: knots - 1
    points = np.empty((len(times), *manifold.point_shape))
    speed = np.empty(len(times))
    for start in range(0, len(times), _CHUNK):
        chunk = slice(start, start + _CHUNK)
        at, velocity = points_and_velocities(manifold, control, segment[chunk], u[chunk], h[chunk])
        points[chunk] = at
        speed[chunk] = manifold.norm(at, velocity)
    return points, speed


def resampled_columns(args, curves, conventions, columns):
    """The output columns of the fitted curves, resampled: times, points and speed."""
    from ..convert import matrices_to_quaternions, sphere_to_lonlat

    times, owner = resample_times(args, curves)
    points, speed = evaluate_all(curves, times, owner)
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
        q = continuous_signs(matrices_to_quaternions(points, continuous=False), owner)
        for k, name in enumerate(columns):
            out[name] = q[:, k]
        out[f"speed_rad_per_{axis.unit}" if axis.origin is not None else "speed"] = speed
    else:
        for k, name in enumerate(columns):
            out[name] = points[:, k]
        out[f"speed_per_{axis.unit}" if axis.origin is not None else "speed"] = speed
    return out, owner


def continuous_signs(q, owner):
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


def csv_lines(frame) -> list[str] | None:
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
        elif values.dtype.kind in "OU" and set(map(type, strings := values.tolist())) == {str}:
            joined = "".join(strings)  # one scan of all the text for what pandas quotes
            if any(c in joined for c in _QUOTED) or "" in strings:
                break
            columns.append(strings)
        else:
            break
    else:
        return [",".join(row) + "\n" for row in zip(*columns, strict=True)]
    lines = frame.to_csv(index=False, header=False).splitlines(keepends=True)
    return lines if len(lines) == len(frame) else None


class Output:
    """OUTPUT, resampled and formatted a few dozen curves at a time as the fits arrive.

    While a pool fits the tracks this process only waits: the curves that are done are
    resampled (:func:`resampled_columns`, vectorised over them) and formatted as CSV lines in
    the meantime, which costs a fraction of the time it takes after the fits.
    :meth:`write` writes the rows in the order of the tracks, atomically.
    """

    #: Curves per resampling call.
    EVERY = 64

    def __init__(self, args, columns, prepared):
        self.args, self.columns, self.prepared = args, columns, prepared
        self.csv = not checks.is_parquet(args.out)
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
        pd = tables.import_pandas()
        tracks, self.pending = self.pending, []
        args, split = self.args, self.prepared.split
        conventions = [self.prepared.conventions[k] for k in tracks] if args.lonlat else None
        out, owner = resampled_columns(
            args, [self.curves[k] for k in tracks], conventions, self.columns
        )
        if args.id:  # the ids as the column holds them (its dtype kept)
            out = {args.id: split.ids.take(np.asarray(tracks)[owner]), **out}
        frame = pd.DataFrame(out)
        ends = np.cumsum(np.bincount(owner, minlength=len(tracks)))
        for k, start, end in zip(tracks, np.r_[0, ends[:-1]], ends, strict=True):
            self.where[k] = (len(self.frames), int(start), int(end))
        self.frames.append(frame)
        if self.csv:
            self.lines.append(csv_lines(frame))

    def write(self, order: list[int]) -> int:
        """Write the rows of the tracks ``order``, in that order; returns their number."""
        pd = tables.import_pandas()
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
