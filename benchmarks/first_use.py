"""First use: ``import casteljau`` and the first fits of a fresh process, cold and warm.

Run: ``python benchmarks/first_use.py [--repeat 3]``.  Each measurement runs in a fresh
interpreter, with numba's cache in a folder of its own (``NUMBA_CACHE_DIR``):

* *cold* (the default, ``CASTELJAU_NUMBA`` unset) with an empty cache: what a fresh
  install does.  The fits run in NumPy while a background process compiles the kernels
  into the cache; the script then waits for that compiler and reports how long after the
  start of the process the kernels were ready (*compiled after*);
* *compile now* (``CASTELJAU_NUMBA=1``) with an empty cache: every kernel a fit needs is
  compiled on its first call, in the fit;
* *warm* (the default) with a cache filled by an earlier process: the kernels are loaded
  from numba's cache;
* *NumPy*: ``CASTELJAU_NUMBA=0``.

Each process times

* ``import casteljau`` (NumPy already imported);
* the first S² fit, ``fit(Sphere(2), x, t)`` on a smooth walk of 31 points (λ by GCV);
* a second S² fit of the same data with ``lam=10.0``;
* the first SO(3) fit, ``interpolate(Rotations(3), R, t)`` on 20 rotations at irregular
  times;

and the script prints the median of ``--repeat`` processes per step, interleaving the
modes, in wall time.  The budget for the first S² fit plus the first SO(3) fit of a fresh
install (*cold*) is 2 s.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

STEPS = ["import casteljau", "S² fit, λ by GCV", "S² fit, λ = 10", "SO(3) interpolate"]


def child() -> None:
    """Time the steps in this (fresh) process and print them as JSON: wall, then CPU."""
    import time

    import numpy  # noqa: F401  (not part of the import time measured)

    wall, cpu = [], []

    def lap(start: float, start_cpu: float) -> None:
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)

    start, start_cpu = time.perf_counter(), time.process_time()
    import casteljau

    lap(start, start_cpu)
    # the data of the background compiler's own fits (made after the import is timed)
    from casteljau.manifolds._compile_kernels import rotation_walk, sphere_walk

    x, t = sphere_walk()
    R, s = rotation_walk()
    for run in (
        lambda: casteljau.fit(casteljau.Sphere(2), x, t),
        lambda: casteljau.fit(casteljau.Sphere(2), x, t, lam=10.0),
        lambda: casteljau.interpolate(casteljau.Rotations(3), R, s),
    ):
        start, start_cpu = time.perf_counter(), time.process_time()
        run()
        lap(start, start_cpu)
    print(json.dumps([wall, cpu]))


def measure(cache_dir: str, mode: str | None) -> list[list[float]]:
    """The steps' wall and CPU times in a fresh interpreter with numba's cache in
    ``cache_dir`` and ``CASTELJAU_NUMBA=mode`` (unset for ``None``)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    env.pop("CASTELJAU_NUMBA", None)
    if mode is not None:
        env["CASTELJAU_NUMBA"] = mode
    out = subprocess.run(
        [sys.executable, __file__, "--child"], env=env, capture_output=True, text=True
    )
    if out.returncode:
        raise RuntimeError(out.stderr)
    return json.loads(out.stdout.splitlines()[-1])


def compiled_after(cache_dir: str, start: float, timeout: float = 600.0) -> float:
    """Seconds from ``start`` until the background compiler's stamp is in ``cache_dir``
    (it is waited for, so that it does not disturb the next measurement)."""
    while time.perf_counter() - start < timeout:
        names = os.listdir(cache_dir)
        if any(n.endswith(".failed") for n in names):
            raise RuntimeError(f"the background compiler failed: see {cache_dir}")
        if any(n.startswith("casteljau-kernels-") and n.endswith(".ready") for n in names):
            return time.perf_counter() - start
        time.sleep(0.05)
    raise RuntimeError(f"the background compiler did not finish in {timeout:.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child()
        return
    runs = {"cold": [], "compile now": [], "warm": [], "NumPy": []}
    ready = []
    with tempfile.TemporaryDirectory() as warm:
        start = time.perf_counter()
        measure(warm, None)  # fills the warm cache, in the background
        compiled_after(warm, start)
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as cold:
                start = time.perf_counter()
                runs["cold"].append(measure(cold, None)[0])
                ready.append(compiled_after(cold, start))
            with tempfile.TemporaryDirectory() as cold:
                runs["compile now"].append(measure(cold, "1")[0])
            runs["warm"].append(measure(warm, None)[0])
            with tempfile.TemporaryDirectory() as empty:
                runs["NumPy"].append(measure(empty, "0")[0])
    print(f"medians of {args.repeat} fresh processes per mode, wall time in seconds")
    print(f"| step | {' | '.join(runs)} |")
    print(f"|---|{'---|' * len(runs)}")
    medians = {m: [statistics.median(s) for s in zip(*r, strict=True)] for m, r in runs.items()}
    for i, step in enumerate(STEPS):
        print(f"| {step} | {' | '.join(f'{m[i]:.3f}' for m in medians.values())} |")
    first = {mode: m[1] + m[3] for mode, m in medians.items()}
    print(f"| first S² + first SO(3) fit | {' | '.join(f'{v:.3f}' for v in first.values())} |")
    worst = max(r[1] + r[3] for r in runs["cold"])
    print(f"cold first S² + first SO(3): median {first['cold']:.2f} s, worst {worst:.2f} s")
    print(
        f"cold: the kernels compiled in the background, ready {statistics.median(ready):.1f} s "
        "after the process started (median)"
    )


if __name__ == "__main__":
    main()
