"""crc-eai objective speed: the batch evaluator against a straightforward per-point one.

Prints, measured side by side in one run, the time per design of
``problem.evaluate`` on populations of 30 and 1,000 feasible designs drawn around
the paper's optimum, and of the per-point reference (Python loops over designs
and points, ``numpy.linalg.pinv`` and ``numpy.linalg.svd`` of the 6x42 matrix), as
a ratio. One BLAS thread, numpy only.

    python benchmarks/crc_eai_speed.py [--workspace paper|full]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from threadpoolctl import threadpool_limits

import pkmbench
from pkmbench_problems.crc_eai.reference import f_reference


def designs_near_optimum(problem, n, seed=0):
    rng = np.random.default_rng(seed)
    center = np.array([0.8770, 5.0, 2.9674, 2.7805])
    out = []
    while sum(map(len, out)) < n:
        X = np.clip(center + rng.normal(0, [0.05, 0.2, 0.2, 0.2], (4 * n, 4)), problem.lower, problem.upper)
        out.append(X[problem.evaluate(X).feasible])
    return np.vstack(out)[:n]


def best_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workspace", default="paper", choices=["paper", "full"])
    ap.add_argument("--reference-designs", type=int, default=60)
    args = ap.parse_args()
    p = pkmbench.get_problem("crc-eai", workspace=args.workspace)
    X = designs_near_optimum(p, 1000)
    offsets = p.offsets
    with threadpool_limits(1):
        ref_n = args.reference_designs
        t_ref = best_time(lambda: [f_reference(x, offsets=offsets) for x in X[:ref_n]], 3) / ref_n
        f_ref = np.array([f_reference(x, offsets=offsets) for x in X[:ref_n]])
        rows = []
        for n in (30, 1000):
            reps = 200 if n == 30 else 30
            t = best_time(lambda: p.evaluate(X[:n]), reps) / n
            rows.append((n, t))
        err = np.max(np.abs(p.evaluate(X[:ref_n]).f - f_ref))
    print(f"crc-eai objective speed, workspace={args.workspace} ({len(offsets)} points), "
          f"one thread, {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(f"per-point reference (loops, 6x42 SVD): {t_ref * 1e6:10.1f} us/design "
          f"(best of 3 over {ref_n} designs)")
    for n, t in rows:
        print(f"batch evaluate, population {n:5d}:     {t * 1e6:10.2f} us/design   "
              f"speed-up x{t_ref / t:8.0f}")
    print(f"max |f_batch - f_reference| over {ref_n} designs: {err:.2e}")


if __name__ == "__main__":
    main()
