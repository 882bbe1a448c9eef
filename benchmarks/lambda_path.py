"""λ path with warm starts against the same fits started cold (the paper's Fig. 9 family).

Table 1 / Fig. 9 data on S², λ = 10, 1, 0.1, 0.01, 0.001, from the paper's initial curve,
``N = 100`` and ``N = 1601`` acceleration samples.  Cold: one ``fit`` per λ; warm:
``fit_path`` (largest λ first, each fit from the previous optimum, stopped at the same
absolute gradient norm as the cold fit).  Prints times, iterations and the costs' largest
relative difference.

    python benchmarks/lambda_path.py
"""

from __future__ import annotations

import time

import numpy as np

import casteljau
from casteljau.experiments import DATA_TABLE1, curve_table1

LAMS = [10.0, 1.0, 0.1, 0.01, 0.001]


def main(repeats: int = 3):
    S2, init = casteljau.Sphere(2), curve_table1()
    for samples in (100, 1601):
        cold_times, warm_times = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            cold = [
                casteljau.fit(S2, DATA_TABLE1, lam=lam, samples=samples, init=init) for lam in LAMS
            ]
            cold_times.append(time.perf_counter() - start)
            start = time.perf_counter()
            path = casteljau.fit_path(S2, DATA_TABLE1, LAMS, samples=samples, init=init)
            warm_times.append(time.perf_counter() - start)
        cold_cost = np.array([r.cost for r in cold])
        diff = (path.cost - cold_cost) / cold_cost
        rel = diff[np.argmax(np.abs(diff))]
        tc, tw = min(cold_times), min(warm_times)
        print(f"N = {samples}: cold {tc:.3f} s, path {tw:.3f} s, speed-up {tc / tw:.1f}×")
        print(f"  iterations cold {[r.iterations for r in cold]}, path {path.iterations.tolist()}")
        print(f"  costs: path − cold, largest relative {rel:+.1e} (negative: path lower)")
        print(f"  per λ {np.array2string(diff, precision=1)}")
        print(f"  acceleration {np.array2string(path.acceleration, precision=5)}")
        print(f"  data term    {np.array2string(path.data_term, precision=5)}")


if __name__ == "__main__":
    main()
