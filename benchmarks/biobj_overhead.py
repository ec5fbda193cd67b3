"""Bookkeeping cost of pkmbench.biobj per evaluation, beside the cost of a crc-eai evaluation.

For a realistic 2-objective stream (an optimiser converging onto the front f2 = (1 - sqrt f1)^2:
the noise around the front shrinks over the run, 10 % of the designs are infeasible) this prints
microseconds per evaluation of

* ``ParetoArchive.update`` alone (archive with designs, d = 6),
* ``CocoIndicator.update`` (archive + COCO normalisation + hypervolume/penalty trace),

for batches of 1, 10, 100 and 1,000 evaluations (CPU time, so that other load on the machine
counts less; best of ``--repeats``), with the final archive
size and the number of archive improvements; then a "large archive" stream (every point on the
front, so the archive grows to ``--n-front`` points); then microseconds per design of
``crc-eai``'s ``evaluate`` on a population of 100 (numba kernel warm, one thread), and the
bookkeeping as a percentage of it.

Then issue 21's acceptance measure, on whole runs: a real multi-objective solver (``--solver``,
default pymoo NSGA-II) at each instance's default budget on crc-eai-biobj, delta-cyl-biobj and
orthoglide-cube-biobj (whose model is slow), with the archive and indicator bookkeeping on (the
runner's counted problem as it is) and off (the counted problem with its multi-objective
bookkeeping replaced by counting only), the two alternated ``--run-repeats`` times in this
process. It prints CPU and wall seconds of ``solver.minimize`` per run (best of the repeats), the
difference on - off as a percentage of the run, and the bookkeeping's own time measured inside
the "on" runs (``_record_front`` timed), also as a percentage: the goal is at most 10 %.

    python benchmarks/biobj_overhead.py [--n 10000] [--repeats 5] [--run-repeats 3]
                                        [--instances crc-eai-biobj,...] [--no-streams]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from pkmbench.data.biobj import CocoIndicator, ParetoArchive  # noqa: E402

D = 6


def converging_stream(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    u = rng.random(n)
    front = np.column_stack([u, (1 - np.sqrt(u)) ** 2])
    gap = (1 - np.arange(n) / n)[:, None] ** 2 * rng.random((n, 2)) + 1e-3 * rng.random((n, 2))
    F = front + gap
    viol = np.where(rng.random(n) < 0.1, 1.0, 0.0)
    F[viol > 0] = np.inf
    return F, rng.random((n, D)), viol


def front_stream(n: int, seed: int = 1):
    """Points exactly on a convex front in random order: nearly every one stays archived."""
    rng = np.random.default_rng(seed)
    u = rng.random(n)
    F = np.column_stack([u, (1 - np.sqrt(u)) ** 2])
    return F, rng.random((n, D)), np.zeros(n)


def run(kind: str, F, X, viol, batch: int) -> tuple[float, int, int]:
    n = len(F)
    if kind == "archive":
        obj = ParetoArchive(2)
        upd = obj.update
    else:
        obj = CocoIndicator([0.0, 0.0], [1.0, 1.0], reference=1.0)
        upd = obj.update
    changed = 0
    t = time.process_time()
    for s in range(0, n, batch):
        changed += upd(F[s:s + batch], X[s:s + batch], s, viol[s:s + batch])
    dt = time.process_time() - t
    arch = obj if kind == "archive" else obj.archive
    n_impr = len(obj.trace) if kind == "indicator" else -1
    return dt / n * 1e6, len(arch), n_impr


def best_of(repeats, fn):
    best = None
    for _ in range(repeats):
        r = fn()
        best = r if best is None or r[0] < best[0] else best
    return best


def crc_eai_us_per_design(repeats: int) -> float | None:
    try:
        import pkmbench
        p = pkmbench.get_problem("crc-eai")
        rng = np.random.default_rng(0)
        X = p.lower + rng.random((100, len(p.lower))) * (p.upper - p.lower)
        p.evaluate(X)  # compile / warm
        best = np.inf
        for _ in range(max(repeats, 20)):
            t = time.process_time()
            for _ in range(10):
                p.evaluate(X)
            best = min(best, (time.process_time() - t) / 10)
        return best / 100 * 1e6
    except Exception as exc:  # the lead is moving the facade: report, don't crash
        print(f"(crc-eai not measured: {type(exc).__name__}: {exc})")
        return None


INSTANCES = ("crc-eai-biobj", "delta-cyl-biobj", "orthoglide-cube-biobj")


def whole_runs(instances, solver_name: str, repeats: int, seed: int = 0) -> list[dict]:
    """Whole runs with the bookkeeping on and off, alternated (see the module docstring)."""
    import pkmbench
    from pkmbench.run import counting

    real = counting._record_front
    spent = [0.0]

    def timed(led, X, ev):
        t = time.process_time()
        real(led, X, ev)
        spent[0] += time.process_time() - t

    def off(led, X, ev):  # what the counter still does without an archive: count
        led.nfev += len(X)

    rows = []
    for name in instances:
        problem = pkmbench.get_problem(name)
        problem.warm()
        budget = problem.default_budget
        best = {"on": (np.inf, np.inf), "off": (np.inf, np.inf)}
        book, size, nfev = np.inf, 0, 0
        for r in range(repeats):
            for mode in (("on", "off") if r % 2 == 0 else ("off", "on")):
                counting._record_front = timed if mode == "on" else off
                spent[0] = 0.0
                counted = counting.CountedProblem(problem, budget)
                solver = pkmbench.get_solver(solver_name)
                rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))
                w, c = time.perf_counter(), time.process_time()
                try:
                    solver.minimize(counted, budget, rng)
                except pkmbench.BudgetExhausted:
                    pass
                c, w = time.process_time() - c, time.perf_counter() - w
                counting._record_front = real
                best[mode] = (min(best[mode][0], c), min(best[mode][1], w))
                if mode == "on":
                    book = min(book, spent[0])
                    led = counting.ledger(counted)
                    size, nfev = len(led.archive), led.nfev
        rows.append({"instance": name, "budget": budget, "nfev": nfev, "archive": size,
                     "cpu_on": best["on"][0], "cpu_off": best["off"][0],
                     "wall_on": best["on"][1], "wall_off": best["off"][1], "bookkeeping": book})
    return rows


def print_runs(rows, solver_name: str, repeats: int) -> None:
    print(f"\nwhole runs: {solver_name} at each instance's default budget, bookkeeping on vs off "
          f"alternated, best of {repeats} each (seconds of solver.minimize)")
    print(f"{'instance':<23} {'budget':>6} {'archive':>7} {'cpu on':>7} {'cpu off':>7} {'wall on':>7} "
          f"{'wall off':>8} {'on-off':>7} {'bookkeeping':>11} {'share':>6}  goal <= 10 %")
    for r in rows:
        diff = 100 * (r["cpu_on"] - r["cpu_off"]) / r["cpu_on"]
        share = 100 * r["bookkeeping"] / r["cpu_on"]
        print(f"{r['instance']:<23} {r['budget']:>6} {r['archive']:>7} {r['cpu_on']:7.2f} {r['cpu_off']:7.2f} "
              f"{r['wall_on']:7.2f} {r['wall_off']:8.2f} {diff:6.1f}% {r['bookkeeping']:10.3f}s {share:5.1f}%"
              f"  {'met' if share <= 10 else 'NOT met'}")
    print("(on-off: CPU difference as % of the run with the bookkeeping, noisy on a loaded machine; "
          "share: the bookkeeping's own CPU time inside the 'on' runs as % of that run)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--n-front", type=int, default=3000,
                    help="length of the on-front stream (its archive keeps every point)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--run-repeats", type=int, default=3, help="whole runs per instance and mode")
    ap.add_argument("--instances", default=",".join(INSTANCES))
    ap.add_argument("--solver", default="pymoo-nsga2")
    ap.add_argument("--no-streams", action="store_true", help="only the whole runs")
    ap.add_argument("--no-runs", action="store_true", help="only the synthetic streams")
    a = ap.parse_args()
    if not a.no_streams:
        streams(a)
    if not a.no_runs:
        with threadpool_limits(1):
            rows = whole_runs([i for i in a.instances.split(",") if i], a.solver, a.run_repeats)
        print_runs(rows, a.solver, a.run_repeats)


def streams(a) -> None:
    with threadpool_limits(1):
        rows = []
        for name, stream in (("converging", converging_stream(a.n)),
                             ("on-front", front_stream(a.n_front))):
            for batch in (1, 10, 100, 1000):
                for kind in ("archive", "indicator"):
                    us, size, impr = best_of(a.repeats, lambda: run(kind, *stream, batch))
                    rows.append((name, batch, kind, us, size, impr))
        crc = crc_eai_us_per_design(a.repeats)
    print(f"converging: {a.n} evaluations, on-front: {a.n_front}; 2 objectives, designs d = {D}; "
          f"CPU time (process_time, one thread), best of {a.repeats}")
    print(f"{'stream':<11} {'batch':>5} {'what':<10} {'us/eval':>8} {'archive':>8} {'improvements':>12}"
          + ("   % of crc-eai" if crc else ""))
    for name, batch, kind, us, size, impr in rows:
        pct = f"   {100 * us / crc:9.1f} %" if crc else ""
        print(f"{name:<11} {batch:>5} {kind:<10} {us:8.3f} {size:8d} "
              f"{impr if impr >= 0 else '':>12}{pct}")
    if crc:
        print(f"crc-eai evaluate, population 100: {crc:.3f} us/design")


if __name__ == "__main__":
    main()
