"""How fast are many small fits?  ``fit`` one by one against ``fit_many`` in one process,
on every core, and on a Dask LocalCluster of 1 and 2 workers.

Run: ``python benchmarks/many_tracks.py [--file PATH] [--synthetic 10000] [--so3 500]
[--limit N] [--lam 10] [--batch-size 64] [--repeats 3] [--skip-dask] [--skip-loop]``.

Data sets:

* the IBTrACS tracks with at least 2 fixes (``../shared/data/ibtracs_wmo_1980.csv`` beside
  the repository, or ``--file``), λ = ``--lam``, default knots, times in hours; skipped with a
  message when the file is absent;
* ``--synthetic`` seeded smooth random walks on S² of random length 5–150 (hourly);
* ``--so3`` seeded smooth random walks on SO(3) of random length 5–60.

``--limit`` takes only the first N tracks of every set; ``--lam`` sets λ (a number or
``gcv``; default 10).  For each set and way of running it prints a markdown table of the
wall time, tracks per second, the CPU time of this process and of the processes it
started (sampled), the CPU time other processes took meanwhile (``/proc/stat``: other
work on the machine, which slows a pool more than the loop), the load average before the
run, the peak memory (the resident memory of this process and its children, sampled;
``fit_many`` keeps only a summary of each result here), whether every track's cost
equals the loop's to 1e-8 relative and the convergence flags agree; then the throughput
of the pool over the loop's against 0.7 × cores, the memory one batch takes in-process
(tracemalloc), and the measured per-track cost and Dask per-task overhead with the
estimate for 10⁶ tracks on N workers that follows from them.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import threading
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np

import casteljau
from casteljau import Rotations, Sphere, TrackError, fit_many

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "ibtracs_wmo_1980.csv"
LAM = 10.0


# -- data -------------------------------------------------------------------------------


def ibtracs(path: Path, limit: int | None) -> list[tuple[np.ndarray, np.ndarray]]:
    import pandas as pd

    table = pd.read_csv(path, usecols=["track_id", "time", "lon", "lat"])
    out = []
    for _, group in table.groupby("track_id", sort=False):
        if limit is not None and len(out) >= limit:
            break
        if len(group) < 2:
            continue
        hours, _ = casteljau.to_float_times(group["time"].to_numpy(), "h")
        points = casteljau.lonlat_to_sphere(group["lon"].to_numpy(), group["lat"].to_numpy())
        out.append((hours, points))
    return out


def synthetic_s2(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Smooth random walks: a slowly turning heading, steps of about half a degree."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        m = int(rng.integers(5, 151))
        heading = rng.uniform(0, 2 * np.pi) + np.cumsum(rng.normal(0, 0.15, m))
        step = 0.5 + 0.1 * rng.standard_normal(m)
        lon = rng.uniform(0, 360) + np.cumsum(step * np.cos(heading))
        lat = np.clip(rng.uniform(-50, 50) + np.cumsum(step * np.sin(heading)), -85, 85)
        lat = lat + 0.05 * rng.standard_normal(m)  # fix noise
        out.append((np.arange(m, dtype=float), casteljau.lonlat_to_sphere(lon, lat)))
    return out


def synthetic_so3(n: int, seed: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    """Smooth random walks of rotations: an angular velocity that drifts, plus noise."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        m = int(rng.integers(5, 61))
        omega = rng.normal(0, 0.1, 3) + np.cumsum(rng.normal(0, 0.02, (m, 3)), axis=0)
        rotation = Rotation.from_rotvec(rng.normal(0, 1, 3))
        mats = []
        for k in range(m):
            noise = Rotation.from_rotvec(rng.normal(0, 0.01, 3))
            mats.append((noise * rotation).as_matrix())
            rotation = Rotation.from_rotvec(omega[k]) * rotation
        out.append((np.arange(m, dtype=float), np.array(mats)))
    return out


# -- measuring -----------------------------------------------------------------------------


def machine_cpu() -> float | None:
    """CPU seconds all processes of the machine have used (Linux ``/proc/stat``), or None."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()[1:]
    except OSError:
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = map(int, fields[:8])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


class Usage:
    """Peak resident memory (MB) and CPU time (s) of this process and its descendants.

    Sampled every 0.2 s, a cost of about 1 % of a core (a pool's processes are the
    children of its fork server, whose CPU time is lost once they exit: each one's is
    kept from its last sample, at most 0.2 s short).  Without psutil: the peak of this
    process over its life and the CPU time of this process alone.
    """

    def __init__(self):
        try:
            import psutil
        except ImportError:
            psutil = None
        self.psutil, self.peak, self.stop = psutil, 0.0, threading.Event()
        self.cpu_of: dict[int, float] = {}  # per descendant: its CPU time at the last sample

    def _sample(self) -> float:
        me = self.psutil.Process()
        total = me.memory_info().rss
        for child in me.children(recursive=True):
            try:
                total += child.memory_info().rss
                times = child.cpu_times()
                self.cpu_of[child.pid] = times.user + times.system
            except self.psutil.Error:
                pass
        return total / 2**20

    def __enter__(self):
        self.machine = machine_cpu()
        self.cpu = time.process_time()
        if self.psutil is not None:
            self.before = {c.pid for c in self.psutil.Process().children(recursive=True)}
            self.thread = threading.Thread(target=self._watch, daemon=True)
            self.thread.start()
        return self

    def _watch(self):
        while not self.stop.is_set():
            self.peak = max(self.peak, self._sample())
            self.stop.wait(0.2)

    def __exit__(self, *exc):
        self.cpu = time.process_time() - self.cpu
        if self.psutil is None:
            self.peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        else:
            self.stop.set()
            self.thread.join()
            self.peak = max(self.peak, self._sample())
            # processes started during the run (a fork server running before is not)
            self.cpu += sum(c for pid, c in self.cpu_of.items() if pid not in self.before)
        machine = machine_cpu()
        self.others = None if machine is None else max(machine - self.machine - self.cpu, 0.0)


def summary(result) -> tuple[float, bool] | str:
    if isinstance(result, TrackError):
        return f"error: {result.exception_type}"
    return float(result.cost), bool(result.converged)


def loop(manifold, tracks):
    out = []
    for t, data in tracks:
        try:
            out.append(summary(casteljau.fit(manifold, data, t, lam=LAM)))
        except ValueError as error:
            out.append(f"error: {type(error).__name__}")
    return out


def many(manifold, tracks, **options):
    out = [None] * len(tracks)
    for k, result in fit_many(
        manifold, tracks, lam=LAM, as_completed=True, progress=False, **options
    ):
        out[k] = summary(result)
    return out


def many_to_parquet(manifold, tracks, **options):
    """fit_many writing Parquet (workers send rows back, not results); costs read back."""
    with tempfile.TemporaryDirectory() as directory:
        out = Path(directory) / "results"
        fit_many(manifold, tracks, lam=LAM, progress=False, out=out, **options)
        frame = casteljau.read_results(out, columns=["ok", "cost", "converged", "error_type"])
    return [
        (float(r.cost), bool(r.converged)) if r.ok else f"error: {r.error_type}"
        for r in frame.itertuples()
    ]


def agreement(reference, results) -> str:
    worst, flags, errors = 0.0, 0, 0
    for a, b in zip(reference, results, strict=True):
        if isinstance(a, str) or isinstance(b, str):
            errors += a != b
            continue
        worst = max(worst, abs(a[0] - b[0]) / max(abs(a[0]), 1e-300))
        flags += a[1] != b[1]
    ok = worst <= 1e-8 and flags == 0 and errors == 0
    return f"{'yes' if ok else 'NO'} (max rel. {worst:.1e}, {flags} flags, {errors} errors differ)"


def batch_memory(manifold, tracks, batch_size: int) -> float:
    """Peak traced memory (MB) of fitting one batch in-process."""
    from casteljau.many.worker import run_batch

    items = [(t, x, None) for t, x in tracks[:batch_size]]
    tracemalloc.start()
    run_batch(
        manifold,
        items,
        list(range(len(items))),
        list(range(len(items))),
        {"lam": LAM},
        "results",
        False,
    )
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def dask_task_overhead(client, tasks: int = 200) -> float:
    """Seconds per no-op task, submitted and gathered in bulk."""
    futures = client.map(_noop, range(tasks), pure=False)
    client.gather(futures)  # warm-up
    start = time.perf_counter()
    futures = client.map(_noop, range(tasks), pure=False)
    client.gather(futures)
    return (time.perf_counter() - start) / tasks


def _noop(x):
    return x


# -- the benchmark -----------------------------------------------------------------------------


def measure(label, run, reference=None):
    load = os.getloadavg()[0]
    with Usage() as usage:
        start = time.perf_counter()
        results = run()
        wall = time.perf_counter() - start
    failures = sum(isinstance(r, str) for r in results)
    same = "(reference)" if reference is None else agreement(reference, results)
    return {
        "method": label,
        "wall": wall,
        "rate": len(results) / wall,
        "cpu": usage.cpu,
        "others": usage.others,
        "load": load,
        "peak": usage.peak,
        "failures": failures,
        "same": same,
        "results": results,
    }


def start_dask(workers: int):
    import distributed

    start = time.perf_counter()
    cluster = distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster, set_as_default=False)
    return cluster, client, time.perf_counter() - start


def median_run(runs: list[dict]) -> dict:
    """The run of median wall time (the lower middle one for an even count)."""
    ranked = sorted(runs, key=lambda row: row["wall"])
    row = dict(ranked[(len(ranked) - 1) // 2])
    if len(runs) > 1:
        row["method"] += f" (median of {len(runs)})"
    return row


def bench_set(name, manifold, tracks, args, overhead):
    n = len(tracks)
    points = sum(len(t) for t, _ in tracks)
    print(f"\n## {name}: {n} tracks, {points} points ({points / n:.0f} per track)\n")
    casteljau.fit(manifold, tracks[0][1], tracks[0][0], lam=LAM)  # compile / load the kernels
    b = args.batch_size
    cores = os.cpu_count() or 1
    batches = max(-(-n // b), -(-points // 50_000))
    where = f"a pool of {cores}" if batches > 1 else "in-process"
    default = f"fit_many, default (≈{batches} batches: {where})"
    # the loop and the default pool in alternating order, for their ratio in the same run
    loops, pools, reference = [], [], None
    for repeat in range(1 if args.skip_loop else args.repeats):
        order = ["loop", "pool"] if repeat % 2 == 0 else ["pool", "loop"]
        for what in [w for w in order if w == "pool" or not args.skip_loop]:
            if what == "loop":
                loops.append(measure("fit, one by one", lambda: loop(manifold, tracks)))
                reference = reference or loops[0]["results"]
            else:
                run = measure(default, lambda: many(manifold, tracks, batch_size=b), reference)
                pools.append(run)
    single = measure(
        "fit_many, workers=1", lambda: many(manifold, tracks, workers=1, batch_size=b), reference
    )
    if reference is None:  # without the loop: the pool against fit_many in-process
        reference = single["results"]
        single["same"] = "(reference)"
        for run in pools:
            run["same"] = agreement(reference, run["results"])
    rows = [median_run(loops)] if loops else []
    rows += [single, median_run(pools)]
    rows.append(
        measure(
            "fit_many, default, out=DIR",
            lambda: many_to_parquet(manifold, tracks, batch_size=b),
            reference,
        )
    )
    started = []
    for workers in () if args.skip_dask else (1, 2):
        cluster, client, took = start_dask(workers)
        started.append(f"{workers} worker(s) {took:.1f} s")
        try:
            if overhead is not None and overhead[0] is None:
                overhead[0] = dask_task_overhead(client)
            rows.append(
                measure(
                    f"fit_many, Dask LocalCluster, {workers} worker(s)",
                    lambda c=client: many(manifold, tracks, client=c, batch_size=b),
                    reference,
                )
            )
        finally:
            client.close()
            cluster.close()
    print(
        "| method | wall (s) | tracks/s | CPU (s) | CPU / wall | other CPU (s) | load before | "
        "peak memory (MB) | failures | costs = loop's |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    for row in rows:
        others = "" if row["others"] is None else f"{row['others']:.1f}"
        print(
            f"| {row['method']} | {row['wall']:.2f} | {row['rate']:.1f} | {row['cpu']:.1f} | "
            f"{row['cpu'] / row['wall']:.2f} | {others} | {row['load']:.1f} | "
            f"{row['peak']:.0f} | {row['failures']} | {row['same']} |"
        )
    if loops:
        ratios = [a["wall"] / b_["wall"] for a, b_ in zip(loops, pools, strict=True)]
        pool = statistics.median(ratios)
        verdict = "meets" if pool >= 0.7 * cores else "falls short of"
        walls = ", ".join(
            f"{a['wall']:.1f}/{b_['wall']:.1f}"
            + ("" if a["others"] is None else f" (others {a['others']:.0f}/{b_['others']:.0f})")
            for a, b_ in zip(loops, pools, strict=True)
        )
        print(
            f"\nThroughput of the default (a pool of {cores}) over the loop's: {pool:.2f} (median "
            f"of the ratios of {len(ratios)} interleaved pairs, loop/pool walls {walls} s), "
            f"which {verdict} 0.7 × cores = {0.7 * cores:.2f}.  CPU per track (all processes): "
            f"loop {1e3 * rows[0]['cpu'] / n:.2f} ms, pool {1e3 * rows[2]['cpu'] / n:.2f} ms; "
            "a CPU / wall under the cores means other load or idle workers."
        )
    memory = batch_memory(manifold, tracks, b)
    per_track = single["wall"] / n
    print(
        "\nWall times include starting the local pool, not the Dask clusters"
        + (f" (started in {', '.join(started)})." if started else ".")
    )
    print(f"One batch of {min(b, n)} tracks in-process: {memory:.1f} MB traced at its peak.")
    print(f"Per-track cost (fit_many, workers=1): c = {1e3 * per_track:.2f} ms.")
    return per_track


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path, default=DEFAULT, help="the IBTrACS CSV")
    parser.add_argument("--synthetic", type=int, default=10000, help="S² random walks")
    parser.add_argument("--so3", type=int, default=500, help="SO(3) random walks")
    parser.add_argument("--limit", type=int, default=None, help="at most N tracks per set")
    parser.add_argument("--lam", default="10", help="λ: a number or gcv (default 10)")
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--skip-dask", action="store_true")
    parser.add_argument("--skip-loop", action="store_true", help="no one-by-one reference")
    parser.add_argument(
        "--repeats", type=int, default=3, help="interleaved runs of the loop and the pool"
    )
    args = parser.parse_args(argv)
    global LAM
    LAM = args.lam if args.lam in ("gcv", "cv") else float(args.lam)
    warnings.simplefilter("ignore", RuntimeWarning)
    sets = []
    if args.file.is_file():
        name = f"IBTrACS (λ = {args.lam}, hours)"
        sets.append((name, Sphere(2), ibtracs(args.file, args.limit)))
    else:
        print(f"IBTrACS: {args.file} not found, skipped (pass --file)")
    cap = (lambda n: n) if args.limit is None else (lambda n: min(n, args.limit))
    if args.synthetic > 0:
        sets.append(("synthetic S²", Sphere(2), synthetic_s2(cap(args.synthetic))))
    if args.so3 > 0:
        sets.append(("synthetic SO(3)", Rotations(3), synthetic_so3(cap(args.so3))))
    print(f"# many_tracks: {os.cpu_count()} cores, batch size {args.batch_size}")
    overhead = None
    if not args.skip_dask:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print("Dask: distributed is not installed, skipped (pip install 'casteljau[dask]')")
            args.skip_dask = True
        else:
            overhead = [None]  # measured on the first cluster
    costs = [bench_set(name, manifold, tracks, args, overhead) for name, manifold, tracks in sets]
    if not costs:
        return
    c = max(costs)
    print("\n## Estimate for 10⁶ tracks\n")
    b = args.batch_size
    o = overhead[0] if overhead and overhead[0] is not None else 0.0
    if o:
        print(f"Dask per-task overhead (no-op tasks, 1 worker): o = {1e3 * o:.2f} ms per task.")
    print(
        f"T(N) ≈ 10⁶ · c / N + (10⁶ / {b}) · o / N, with the slowest set's c = "
        f"{1e3 * c:.2f} ms per track:"
    )
    for workers in (2, 16, 64, 256):
        total = 1e6 * c / workers + (1e6 / b) * o / workers
        print(f"  N = {workers:4d} workers: {total:9.0f} s ({total / 3600:.2f} h)")


if __name__ == "__main__":
    main(sys.argv[1:])
