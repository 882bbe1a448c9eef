"""``casteljau fit``: its options, their checks, and the run from INPUT to OUTPUT."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..curve import BezierCurve
from ..many.progress import Progress
from . import checks, tables
from .checks import UsageError
from .output import Output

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
    from ..many import TrackError, fit_many
    from ..results_store import ResultsLocked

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
            # the resampling needs the curves only (a quarter of a result to send back);
            # --curves saves each result's summary too
            return_results=True if args.curves is not None else "curves",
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
        from ..results_store import curve_from_row, read_results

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
        step = args.every_ns / checks.unit_ns(args.time_unit) if dated else args.every_float
        with np.errstate(over="ignore", invalid="ignore"):
            total = float(np.sum(np.floor(span / step) + 1))
        option = f"--every {args.every}"
    if not total <= checks.MAX_OUTPUT_ROWS:
        raise UsageError(
            f"{option} would resample the {len(wanted)} track(s) to {total:,.0f} rows, more "
            f"than {checks.MAX_OUTPUT_ROWS:,}: choose a longer step or fewer samples"
        )


def _fit(args: argparse.Namespace) -> int:
    from ..manifolds import Euclidean, Rotations, Sphere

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
    if args.scheduler is None and args.workers != 1 and tables.is_large(args.input):
        from ..many.executors import start_server

        start_server()  # the pool's processes start while pandas reads the table
    pd = tables.import_pandas()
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
        checks.unit_ns(args.time_unit)
    except ValueError as err:
        raise UsageError(f"--time-unit: {err}") from None
    if args.lonlat:
        columns, manifold = tables.column_names(args.lonlat, 2, "--lonlat"), Sphere(2)
    elif args.quat:
        columns, manifold = tables.column_names(args.quat, 4, "--quat"), Rotations(3)
    else:
        columns = tables.column_names(args.columns, None, "--columns")
        if args.manifold == "sphere":
            if len(columns) < 2:
                raise UsageError("--manifold sphere needs at least 2 columns")
            manifold = Sphere(len(columns) - 1)
        else:
            manifold = Euclidean(len(columns))
    table = tables.read_table(args.input)
    needed = [*columns, args.time, *([args.id] if args.id else [])]
    missing = [c for c in needed if c not in table.columns]
    if missing:
        raise UsageError(
            f"INPUT has no column {missing[0]!r}; its columns are "
            + ", ".join(map(str, table.columns))
        )
    if args.id:
        checks.check_ids(table, args.id, checks.RowNames(args.input))
    prepared = tables.prepare_tracks(args, table, columns, manifold)
    split = prepared.split
    _check_resampling(args, prepared)
    progress = Progress(len(split), True, label="casteljau fit", failures="skipped")
    skipped = 0
    outcomes, labels, tracks = {}, {}, []
    output = Output(args, columns, prepared)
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
        from ..io import save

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
    from ..plot import _pyplot, save_figure

    plt = _pyplot()
    if args.lonlat:
        from ..plot import plot_lonlat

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
