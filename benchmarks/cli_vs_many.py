"""Does ``casteljau fit`` keep up with the library?  The command on the whole IBTrACS file
against ``fit_many`` on the same tracks with the same options, interleaved.

Run: ``python benchmarks/cli_vs_many.py [--file PATH] [--lam gcv] [--repeats 3]
[--limit N] [--workers N]``.

Each repeat runs, in alternating order, the command as a user does (a new process:
start-up and imports, reading the CSV, the times, the fits, resampling every curve at
101 times, writing the CSV) and, in this process, ``fit_many`` on the tracks already
in arrays (float hours and unit vectors of the tracks with at least 2 fixes, as the
command fits them), with the command's options: ``lam`` (default ``gcv``, the
command's), the default degree and knots, and the default pool.  It prints both wall
times per repeat, the CPU time of each (all its processes) and of the other processes
of the machine meanwhile (other work slows either), their medians and the median of the
ratios.  ``--limit`` takes the first N tracks of the file (written to a temporary CSV
for the command).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from many_tracks import Usage  # beside this file

import casteljau

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "ibtracs_wmo_1980.csv"


def tracks_of(table) -> list[tuple[np.ndarray, np.ndarray]]:
    """Float hours and unit vectors of every track with at least 2 fixes, rows by time."""
    out = []
    for _, group in table.groupby("track_id", sort=False):
        if len(group) < 2:
            continue
        hours, _ = casteljau.to_float_times(group["time"].to_numpy(), "h")
        order = np.argsort(hours, kind="stable")
        lon, lat = group["lon"].to_numpy()[order], group["lat"].to_numpy()[order]
        out.append((hours[order], casteljau.lonlat_to_sphere(lon, lat)))
    return out


def timed(run) -> tuple[float, float, float | None]:
    """Wall time of ``run()``, the CPU time of this process and those it started, and the
    CPU time other processes of the machine took meanwhile (None where unknown)."""
    with Usage() as usage:
        start = time.perf_counter()
        run()
        wall = time.perf_counter() - start
    return wall, usage.cpu, usage.others


def run_command(path: Path, lam: str, workers: int | None, out: Path) -> tuple:
    command = [sys.executable, "-m", "casteljau.cli", "fit", str(path), "--lonlat", "lon,lat"]
    command += ["--time", "time", "--id", "track_id", "--lam", lam, "--out", str(out)]
    if workers is not None:
        command += ["--workers", str(workers)]

    def run():
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode not in (0, 1):  # 1: some tracks skipped (single fixes)
            raise RuntimeError(f"casteljau fit failed:\n{done.stderr}")

    return timed(run)


def run_many(tracks, lam: float | str, workers: int | None) -> tuple:
    manifold = casteljau.Sphere(2)
    return timed(
        lambda: casteljau.fit_many(manifold, tracks, lam=lam, workers=workers, progress=False)
    )


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path, default=DEFAULT, help="the IBTrACS CSV")
    parser.add_argument("--lam", default="gcv", help="gcv (the command's default), cv or λ")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--limit", type=int, help="only the first N tracks of the file")
    parser.add_argument("--workers", type=int, help="processes (default: every core)")
    args = parser.parse_args(argv)
    if not args.file.is_file():
        print(f"IBTrACS: {args.file} not found (pass --file)")
        return
    import pandas as pd

    lam = args.lam if args.lam in ("gcv", "cv") else float(args.lam)
    with tempfile.TemporaryDirectory() as directory:
        path = args.file
        table = pd.read_csv(path)
        if args.limit is not None:
            keep = table["track_id"].drop_duplicates().iloc[: args.limit]
            table = table[table["track_id"].isin(keep)]
            path = Path(directory) / "tracks.csv"
            table.to_csv(path, index=False)
        tracks = tracks_of(table)
        points = sum(len(t) for t, _ in tracks)
        print(
            f"# casteljau fit against fit_many: {len(tracks)} tracks, {points} fixes, "
            f"lam={args.lam}, {os.cpu_count()} cores, {args.repeats} interleaved repeats\n"
        )
        casteljau.fit(casteljau.Sphere(2), tracks[0][1], tracks[0][0], lam=lam)  # kernels
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import casteljau.cli, pandas"], check=True)
        took = time.perf_counter() - start
        print(f"(a new process importing casteljau.cli and pandas: {took:.2f} s, in every command)")
        print(
            "\n| repeat | casteljau fit (s) | fit_many (s) | ratio | CPU (s), command / "
            "fit_many | other processes' CPU (s) meanwhile | load before |"
        )
        print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        command, many, ratios = [], [], []
        for repeat in range(args.repeats):
            load = os.getloadavg()[0]
            out = Path(directory) / "out.csv"
            if repeat % 2 == 0:
                command.append(run_command(path, args.lam, args.workers, out))
                many.append(run_many(tracks, lam, args.workers))
            else:
                many.append(run_many(tracks, lam, args.workers))
                command.append(run_command(path, args.lam, args.workers, out))
            (a, cpu_a, others_a), (b, cpu_b, others_b) = command[-1], many[-1]
            ratios.append(a / b)
            others = "" if others_a is None else f"{others_a:.0f} / {others_b:.0f}"
            print(
                f"| {repeat + 1} | {a:.2f} | {b:.2f} | {a / b:.3f} | {cpu_a:.1f} / {cpu_b:.1f} "
                f"| {others} | {load:.1f} |"
            )
        a = statistics.median(run[0] for run in command)
        b = statistics.median(run[0] for run in many)
        print(f"| median | {a:.2f} | {b:.2f} | {statistics.median(ratios):.3f} | | | |")


if __name__ == "__main__":
    main(sys.argv[1:])
