"""Command line: ``casteljau demo``, ``casteljau paper`` and ``casteljau fit``."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

import numpy as np

from .curve import BezierCurve
from .io import write_atomically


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
it the whole table is one track. The resampled times are every --every (a duration:
1h, 30min, 6h, 1D; a number for numeric times) or --samples equispaced times per
track (default 101).

INPUT and OUTPUT are CSV, or Parquet when the name ends in .parquet or .pq (needs
pyarrow). pandas is needed: pip install 'casteljau[table]'. OUTPUT is written
atomically (a temporary file, then a rename) and never over INPUT. --curves writes
the fitted curves, keyed by track id, with casteljau.save (.npz or .json); --plot
draws the tracks and their fits to a PNG (needs matplotlib).

The tracks are fitted in batches by casteljau.fit_many: on every core when there are
more tracks than one batch (--workers N processes; 1 fits in this process), or on a
Dask cluster with --scheduler ADDRESS (pip install 'casteljau[dask]'). --results DIR
also writes each fit (control points, knots, λ, cost, convergence; or the reason of a
failure) to DIR as Parquet partitions, batch by batch and atomically; after an
interruption, --resume fits only the tracks DIR does not hold yet and reads the others
from it, so that OUTPUT is the same as without the interruption.

A bad track (too few points, NaN, a latitude out of range, times that cannot be
parsed or that repeat) is skipped with one line on stderr naming it and the reason.
Progress over the tracks goes to stderr: a bar on a terminal (with tqdm installed),
otherwise a line every few seconds.

Exit status: 0 every track fitted, 1 some tracks skipped (or none fitted), 2 usage
errors (bad options, missing columns, unreadable INPUT, OUTPUT = INPUT).
"""


class UsageError(Exception):
    """A mistake in the command line or the input table: exit status 2."""


class TrackError(Exception):
    """A track that cannot be fitted: skipped."""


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
    every.add_argument("--every", metavar="DURATION", help="resample every DURATION (1h, 30min)")
    every.add_argument("--samples", type=int, metavar="N", help="N equispaced times per track")
    p.add_argument(
        "--out", required=True, metavar="OUTPUT", help="resampled curves (.csv, .parquet)"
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


def _is_parquet(path: str) -> bool:
    return path.lower().endswith((".parquet", ".pq"))


def _read_table(path: str):
    import os

    pd = _pandas()
    if not os.path.isfile(path):
        raise UsageError(f"cannot read {path!r}: no such file")
    try:
        if _is_parquet(path):
            return pd.read_parquet(path)
        return pd.read_csv(path)
    except ImportError as err:
        raise UsageError(f"reading Parquet needs pyarrow ({err}): pip install pyarrow") from None
    except Exception as err:  # a table that pandas cannot read
        raise UsageError(f"cannot read {path!r}: {err}") from None


def _same_file(a: str, b: str) -> bool:
    import os

    return os.path.realpath(a) == os.path.realpath(b) or (
        os.path.exists(b) and os.path.exists(a) and os.path.samefile(a, b)
    )


class _Progress:
    """A tqdm bar on a terminal, else a line on stderr every few seconds."""

    def __init__(self, total: int, every: float = 5.0):
        self.total, self.done, self.skipped, self.every = total, 0, 0, every
        self.start = self.last = time.perf_counter()
        self.bar = None
        if sys.stderr.isatty():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="track", file=sys.stderr, leave=False)
            except ImportError:
                pass

    def write(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr)

    def step(self, skipped: bool) -> None:
        self.done += 1
        self.skipped += skipped
        if self.bar is not None:
            self.bar.update(1)
            return
        now = time.perf_counter()
        if now - self.last >= self.every and self.done < self.total:
            self.last = now
            print(
                f"casteljau fit: {self.done}/{self.total} tracks, {self.skipped} skipped, "
                f"{now - self.start:.0f} s",
                file=sys.stderr,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _track_points(args, frame, columns, manifold):
    """Points of one track (and the longitude convention for --lonlat)."""
    from .convert import as_manifold_points, longitude_convention, lonlat_to_sphere

    values = frame[columns].to_numpy(dtype=float, na_value=np.nan)
    if args.lonlat:
        lon, lat = values[:, 0], values[:, 1]
        return lonlat_to_sphere(lon, lat), longitude_convention(lon)
    if args.quat:
        from .convert import quaternions_to_matrices

        return quaternions_to_matrices(values), None
    bad = ~np.all(np.isfinite(values), axis=1)
    if np.any(bad):
        raise ValueError(f"row {int(np.argmax(bad))}: NaN or inf in the coordinates")
    return as_manifold_points(manifold, values), None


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


def _resample_times(args, curve, axis):
    lo, hi = curve.domain
    if args.every is None:
        n = 101 if args.samples is None else args.samples
        return np.linspace(lo, hi, n)
    step = args.every_float if axis.origin is None else args.every_ns / axis.nanoseconds
    times = lo + step * np.arange(int(np.floor((hi - lo) / step * (1 + 1e-12))) + 1)
    return np.minimum(times, hi)


def _prepare_track(args, frame, columns, manifold):
    """Check one track; returns its times as given (sorted), its points and the longitude
    convention (``TrackError`` for a track that cannot be fitted)."""
    from .convert import to_float_times

    if len(frame) < 2:
        raise TrackError(f"too few points ({len(frame)}; need at least 2)")
    raw_times = frame[args.time]
    if raw_times.isna().any():
        i = int(np.argmax(raw_times.isna().to_numpy()))
        raise TrackError(f"row {i}: time is missing")
    try:
        times, _ = to_float_times(raw_times.to_numpy(), args.time_unit)
    except ValueError as err:
        raise TrackError(str(err)) from None
    order = np.argsort(times, kind="stable")
    frame, times = frame.iloc[order], times[order]
    try:
        points, convention = _track_points(args, frame, columns, manifold)
    except ValueError as err:
        raise TrackError(str(err)) from None
    if len(np.unique(times)) < 2:  # repeated times are merged by the fit; one time is not a track
        raise TrackError(f"all {len(times)} points share one time")
    # the times as given (dates stay dates): the fit records their time axis in the curve
    return raw_times.to_numpy()[order], points, convention


def _resampled(args, curve, columns, convention):
    """The output table of one fitted curve: resampled points and speed."""
    from .convert import matrices_to_quaternions, sphere_to_lonlat

    pd = _pandas()
    axis = curve.time_axis
    s = _resample_times(args, curve, axis)
    out_points = curve(s)
    speed = curve.speed(s)
    out = {}
    out[args.time] = (
        np.datetime_as_string(axis.to_datetime(s), unit="s") if axis.origin is not None else s
    )
    if args.lonlat:
        lon, lat = sphere_to_lonlat(out_points, convention=convention)
        out[columns[0]], out[columns[1]] = lon, lat
        if axis.origin is not None:
            out["speed_km_h"] = speed * EARTH_RADIUS_KM * 3.6e12 / axis.nanoseconds
        else:
            out["speed_km_per_time_unit"] = speed * EARTH_RADIUS_KM
    elif args.quat:
        q = matrices_to_quaternions(out_points)
        for k, name in enumerate(columns):
            out[name] = q[:, k]
        out[f"speed_rad_per_{axis.unit}" if axis.origin is not None else "speed"] = speed
    else:
        for k, name in enumerate(columns):
            out[name] = out_points[:, k]
        out[f"speed_per_{axis.unit}" if axis.origin is not None else "speed"] = speed
    return pd.DataFrame(out)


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
    except ValueError as err:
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


def _fit(args: argparse.Namespace) -> int:
    from .manifolds import Euclidean, Rotations, Sphere

    try:
        return _fit_tables(args, Euclidean, Rotations, Sphere)
    except UsageError as err:
        print(f"casteljau fit: error: {err}", file=sys.stderr)
        return 2


def _fit_tables(args, Euclidean, Rotations, Sphere) -> int:
    for option in ("out", "plot", "curves", "results"):
        target = getattr(args, option)
        if target is not None and _same_file(args.input, target):
            raise UsageError(f"--{option} {target!r} is the INPUT file; refusing to overwrite it")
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
        groups = list(table.groupby(args.id, sort=False, dropna=False))
    else:
        groups = [(None, table)]
    progress = _Progress(len(groups))
    results, tables, data, times = {}, [], {}, {}
    skipped = 0
    try:
        tracks, prepared = [], {}
        for key, frame in groups:
            key = key[0] if isinstance(key, tuple) and len(key) == 1 else key
            name = "the table" if key is None else f"track {key}"
            try:
                raw, points, convention = _prepare_track(args, frame, columns, manifold)
            except TrackError as err:
                skipped += 1
                progress.write(f"casteljau fit: skipped {name}: {err}")
                progress.step(True)
                continue
            label = "track" if key is None else str(key)
            prepared[label] = (key, name, raw, points, convention)
            tracks.append({"id": label, "t": raw, "data": points})
        outcomes = {}
        for label, outcome in _fit_all(args, manifold, tracks):
            outcomes[label] = outcome
            if isinstance(outcome, _Refused):
                progress.write(f"casteljau fit: skipped {prepared[label][1]}: {outcome.reason}")
            progress.step(isinstance(outcome, _Refused))
    finally:
        progress.close()
    for label, (key, _, raw, points, convention) in prepared.items():
        outcome = outcomes[label]
        if isinstance(outcome, _Refused):
            skipped += 1
            continue
        curve = outcome if isinstance(outcome, BezierCurve) else outcome.curve
        out = _resampled(args, curve, columns, convention)
        if args.id:
            out.insert(0, args.id, key)
        tables.append(out)
        results[label], data[label] = outcome, points
        times[label] = curve.time_axis.to_float(raw)
    if tables:
        output = pd.concat(tables, ignore_index=True)
    else:
        output = pd.DataFrame(columns=[*([args.id] if args.id else []), args.time, *columns])
    try:
        if _is_parquet(args.out):
            write_atomically(args.out, lambda f: output.to_parquet(f, index=False))
        else:
            write_atomically(args.out, lambda f: output.to_csv(f, index=False))
    except ImportError as err:
        raise UsageError(f"writing Parquet needs pyarrow ({err}): pip install pyarrow") from None
    except OSError as err:
        raise UsageError(f"cannot write {args.out!r}: {err}") from None
    if args.curves is not None and results:
        from .io import save

        save(results, args.curves)
    if args.plot is not None and results:
        _plot(args, results, data, times, manifold)
    print(
        f"casteljau fit: {len(results)} fitted, {skipped} skipped, {len(output)} rows "
        f"to {args.out}",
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
