"""Do OpenBLAS's threads help or hurt a small fit?  Default threads against one thread.

Run: ``python benchmarks/threads.py [--runs 50] [--busy]``.  Fits the paper's S² problem
(λ = 10, four data points) ``--runs`` times with the default BLAS threads and as often
under ``threadpoolctl.threadpool_limits(1)``, interleaved, and prints the median and worst
wall time of each.  With ``--busy`` a second process spins on one core meanwhile (a busy
machine).  Also prints what entering ``threadpool_limits`` costs per call.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

import casteljau

# timed with the kernels compiled (in the warm-up), not compiling in the background
os.environ.setdefault("CASTELJAU_NUMBA", "1")

DATA = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def one_fit() -> float:
    start = time.perf_counter()
    casteljau.fit(casteljau.Sphere(2), DATA, lam=10)
    return time.perf_counter() - start


def limited_fit() -> float:
    start = time.perf_counter()
    with threadpool_limits(1):
        casteljau.fit(casteljau.Sphere(2), DATA, lam=10)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--busy", action="store_true", help="keep one core busy meanwhile")
    args = parser.parse_args()
    spinner = None
    if args.busy:
        spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        one_fit(), limited_fit()  # warm-up
        default, limited = [], []
        for _ in range(args.runs):
            default.append(one_fit())
            limited.append(limited_fit())
        cost = []
        for _ in range(200):
            start = time.perf_counter()
            with threadpool_limits(1):
                pass
            cost.append(time.perf_counter() - start)
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()
    pools = ", ".join(f"{p['internal_api']} {p['num_threads']} threads" for p in threadpool_info())
    print(f"BLAS: {pools}; {'one core busy' if args.busy else 'idle'}; {args.runs} runs each")
    for name, times in [("default threads", default), ("threadpool_limits(1)", limited)]:
        print(
            f"{name:22s} median {1e3 * statistics.median(times):6.1f} ms, "
            f"worst {1e3 * max(times):6.1f} ms"
        )
    print(f"entering threadpool_limits(1): {1e3 * statistics.median(cost):.2f} ms per call")


if __name__ == "__main__":
    main()
