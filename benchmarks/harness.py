"""Performance harness: objective throughput, the paper's benchmark wall time, --jobs 2 speed-up.

Prints, measured side by side in one run on this machine:

* objective throughput of crc-eai (designs per second, populations of 30 and 1,000);
* the wall time of ``pkmbench run --problem crc-eai --solvers paper-nms,paper-ga,paper-pso
  --seeds 10`` with the paper's settings, with ``--jobs 1`` and ``--jobs 2`` (best of
  ``--repeats`` interleaved runs, whole command including start-up and report), and the ratio;
* per solver, the ratio of solver overhead (wall - objective time) to objective time.

    python benchmarks/harness.py [--seeds 10] [--solvers paper-nms,paper-ga,paper-pso]

The two runs are identical in every non-timing field (checked here too).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import pkmbench
from pkmbench.store import machine_info


def throughput(n: int, repeats: int) -> float:
    p = pkmbench.get_problem("crc-eai")
    rng = np.random.default_rng(0)
    X = np.clip(np.array([0.877, 5.0, 2.9674, 2.7805]) + rng.normal(0, [0.05, 0.2, 0.2, 0.2], (n, 4)),
                p.lower, p.upper)
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        p.evaluate(X)
        best = min(best, time.perf_counter() - t)
    return n / best


def timed_run(out: Path, solvers: str, seeds: int, jobs: int) -> tuple[float, list[dict]]:
    cmd = [sys.executable, "-m", "pkmbench", "run", "--problem", "crc-eai", "--solvers", solvers,
           "--seeds", str(seeds), "--jobs", str(jobs), "--no-plots", "--out", str(out)]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t
    recs = [json.loads(l) for l in (out / "runs.jsonl").read_text().splitlines()]
    return wall, recs


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--solvers", default="paper-nms,paper-ga,paper-pso")
    ap.add_argument("--repeats", type=int, default=2, help="interleaved repeats; the best wall time counts")
    args = ap.parse_args()
    info = machine_info()
    print(f"machine: {info['cpu']}, {os.cpu_count()} cores, Python {info['python']}, "
          f"numpy {np.__version__}, {platform.platform()}")
    for n in (30, 1000):
        print(f"objective throughput, population {n:5d}: {throughput(n, 200 if n == 30 else 30):12,.0f} designs/s")
    walls: dict[int, list[float]] = {1: [], 2: []}
    r1: list[dict] = []
    r2: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeats):  # interleaved, so background load hits both alike
            for jobs in (1, 2):
                wall, recs = timed_run(Path(tmp) / f"j{jobs}-{rep}", args.solvers, args.seeds, jobs)
                walls[jobs].append(wall)
                if rep == 0:
                    (r1 if jobs == 1 else r2).extend(recs)
    w1, w2 = min(walls[1]), min(walls[2])
    strip = lambda rs: sorted(({k: v for k, v in r.items() if k not in ("wall_s", "cpu_s", "objective_s")}  # noqa: E731
                               for r in rs), key=lambda r: r["run_id"])
    same = strip(r1) == strip(r2)
    print(f"pkmbench run --solvers {args.solvers} --seeds {args.seeds} (paper settings):")
    print(f"  --jobs 1: {w1:7.1f} s wall   (the paper: 78.6 min in MATLAB)")
    print(f"  --jobs 2: {w2:7.1f} s wall   speed-up x{w1 / w2:.2f}   identical records: {same}")
    print(f"  (best of {args.repeats} interleaved runs each; all: jobs 1 "
          f"{', '.join(f'{w:.1f}' for w in walls[1])} s, jobs 2 {', '.join(f'{w:.1f}' for w in walls[2])} s)")
    print("solver overhead / objective time (from the --jobs 1 records):")
    for s in args.solvers.split(","):
        rs = [r for r in r1 if r["solver"] == s]
        wall = sum(r["wall_s"] for r in rs)
        obj = sum(r["objective_s"] for r in rs)
        nfev = sum(r["nfev"] for r in rs)
        print(f"  {s:<16} {wall:7.2f} s wall, {obj:6.2f} s objective, {nfev:8d} evaluations, "
              f"overhead/objective {(wall - obj) / obj:6.2f}")


if __name__ == "__main__":
    main()
