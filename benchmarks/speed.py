"""Objective speed of every registered problem against its per-point reference, in one run.

For each problem of the registry (``pkmbench.problems.load_all()``, default parameters
unless ``--param`` says otherwise) this prints, measured side by side on this machine:

* microseconds per design of ``problem.evaluate`` (the public call, with the core's box
  and contract checks) and of the plugin's own ``_evaluate``, at populations of 30 and
  1,000 designs (best of ``--repeats``, one thread);
* microseconds per design of the runner's counted call (``CountedProblem.evaluate``: counting,
  budget, trace on top of ``evaluate``) and its ratio to the plugin's raw ``_evaluate``, the
  per-call overhead a population solver pays (issue 19's goal: at most 1.3 at 30 designs);
* microseconds per design of the per-point reference,
  ``pkmbench_problems.<package>.reference.reference_evaluate(problem, X)`` (a problem
  without one is listed as such), the ratio reference / evaluate, the largest absolute
  difference of f where both are finite and the number of feasibility disagreements;
* the one-time cost of the first evaluation in a fresh process (import, compile), with
  numba's cache empty (``NUMBA_CACHE_DIR`` pointed at a new directory) and then warm;
* for a problem with a ``backend`` attribute (crc-eai), the same per-design times of its
  numpy fallback (``PKMBENCH_NO_NUMBA=1``).

The designs are feasible ones near the problem's best-known design (or in the box when
none is known), filled up with uniform box samples if too few are feasible.

    python benchmarks/speed.py [--problems crc-eai,delta-cyl] [--param workspace=full]
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from typing import Any, Callable

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

import pkmbench  # noqa: E402
from pkmbench.run.counting import CountedProblem  # noqa: E402

POPULATIONS = (30, 1000)
#: issue 19 point 8: the counted call at 30 designs within this factor of the raw kernel
GOAL = 1.3


def best_time(fn: Callable[[], Any], repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls of ``fn`` (seconds)."""
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def best_times(fns: list[Callable[[], Any]], repeats: int) -> list[float]:
    """Smallest wall time of each of ``fns`` over ``repeats`` rounds, the calls interleaved (one
    call of each per round), so that a change of load on a shared machine hits all of them alike."""
    clock = time.perf_counter
    best = [np.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t = clock()
            fn()
            dt = clock() - t
            if dt < best[i]:
                best[i] = dt
    return best


def designs(problem: Any, n: int, seed: int = 0) -> np.ndarray:
    """``n`` designs: feasible ones near the best-known design (or anywhere in the box)."""
    rng = np.random.default_rng(seed)
    lo, hi = problem.lower, problem.upper
    bk = problem.best_known() if hasattr(problem, "best_known") else None
    center = None if bk is None or bk.x is None else np.asarray(bk.x, float)
    out: list[np.ndarray] = []
    for _ in range(50):
        if center is None:
            X = lo + rng.random((4 * n, len(lo))) * (hi - lo)
        else:
            X = np.clip(center + rng.normal(0.0, 0.05, (4 * n, len(lo))) * (hi - lo), lo, hi)
        out.append(X[problem.evaluate(X).feasible])
        if sum(map(len, out)) >= n:
            break
    X = np.vstack(out)[:n]
    if len(X) < n:
        X = np.vstack([X, lo + rng.random((n - len(X), len(lo))) * (hi - lo)])
    return X


def reference_of(cls: type) -> Callable | None:
    """``reference_evaluate`` of the package that defines ``cls``, or None."""
    pkg = cls.__module__.rsplit(".", 1)[0]
    try:
        mod = importlib.import_module(pkg + ".reference")
    except ImportError:
        return None
    return getattr(mod, "reference_evaluate", None)


_FIRST_CALL = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np, pkmbench
p = pkmbench.get_problem({name!r}, **json.loads({params!r}))
X = np.array(json.loads({x!r}))
t1 = time.perf_counter()
p.evaluate(X)
t2 = time.perf_counter()
p.evaluate(X)
t3 = time.perf_counter()
print(json.dumps({{"setup": t1 - t0, "first": t2 - t1, "second": t3 - t2}}))
"""


def first_call_costs(name: str, params: dict[str, Any], x: np.ndarray) -> dict[str, float] | str:
    """First-evaluation time in a fresh process, numba cache empty then warm (seconds)."""
    code = _FIRST_CALL.format(name=name, params=json.dumps(params), x=json.dumps(np.atleast_2d(x).tolist()))
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
        for key in ("cold", "warm"):
            proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                  timeout=600)
            if proc.returncode != 0:
                return f"failed: {proc.stderr.strip().splitlines()[-1] if proc.stderr else proc.returncode}"
            out[key] = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"cold_first": out["cold"]["first"], "warm_first": out["warm"]["first"],
            "steady": out["warm"]["second"]}


def measure(name: str, params: dict[str, Any], n_ref: int, repeats: int, compile_cost: bool) -> dict[str, Any]:
    cls = pkmbench.problems.get(name)
    p = cls(**params)
    X = designs(p, max(POPULATIONS))
    # a multi-objective problem's package reference is that of its single-objective sibling
    ref = reference_of(cls) if p.n_obj == 1 else None
    row: dict[str, Any] = {"name": name, "params": params, "dim": p.dim, "n_obj": p.n_obj,
                           "backend": getattr(p, "backend", "")}
    with threadpool_limits(1):
        p.evaluate(X[:2])  # compile or load the kernel before timing
        for n in POPULATIONS:
            reps = repeats * (100 if n <= 30 else 1)
            Xn = X[:n]
            counted = CountedProblem(p)  # no budget: every call is a full one
            ev, hook, cnt = best_times([lambda: p.evaluate(Xn), lambda: p._evaluate(np.ascontiguousarray(Xn)),
                                        lambda: counted.evaluate(Xn)], reps)
            row[f"eval_{n}"], row[f"hook_{n}"], row[f"counted_{n}"] = ev / n, hook / n, cnt / n
        if row["backend"]:
            old = os.environ.get("PKMBENCH_NO_NUMBA")
            os.environ["PKMBENCH_NO_NUMBA"] = "1"
            try:
                if getattr(p, "backend", "") != row["backend"]:
                    for n in POPULATIONS:
                        row[f"numpy_{n}"] = best_time(lambda: p.evaluate(X[:n]), max(3, repeats // 2)) / n
            finally:
                if old is None:
                    del os.environ["PKMBENCH_NO_NUMBA"]
                else:
                    os.environ["PKMBENCH_NO_NUMBA"] = old
        if ref is not None:
            t1 = best_time(lambda: ref(p, X[:1]), 1)
            k = int(np.clip(2.0 / max(t1, 1e-6), 5, n_ref))  # about 2 s of reference per repeat at most
            Xr = X[:k]
            row["ref_designs"] = k
            row["ref"] = best_time(lambda: ref(p, Xr), 3) / k
            fr, vr = ref(p, Xr)
            ev = p.evaluate(Xr)
            both = np.isfinite(fr) & np.isfinite(ev.f)
            row["max_abs_diff"] = float(np.max(np.abs(fr[both] - ev.f[both]))) if both.any() else float("nan")
            row["feasibility_mismatch"] = int(np.sum((np.asarray(vr) == 0) != ev.feasible))
    if compile_cost:
        row["first_call"] = first_call_costs(name, params, X[:30])
    return row


def parse_params(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, _, val = item.partition("=")
        try:
            out[key] = json.loads(val)
        except json.JSONDecodeError:
            out[key] = val
    return out


def print_row(r: dict[str, Any]) -> None:
    us = 1e6
    print(f"\n{r['name']}  {r['params'] or '(defaults)'}  d = {r['dim']}"
          + (f"  {r['n_obj']} objectives (the counted call includes the archive and COCO indicator)"
             if r.get("n_obj", 1) > 1 else "")
          + (f"  backend: {r['backend']}" if r["backend"] else ""))
    for n in POPULATIONS:
        line = (f"  population {n:5d}: evaluate {r[f'eval_{n}'] * us:9.3f} us/design "
                f"(plugin's _evaluate {r[f'hook_{n}'] * us:9.3f}; counted call {r[f'counted_{n}'] * us:9.3f}, "
                f"x{r[f'counted_{n}'] / r[f'hook_{n}']:.2f} the raw kernel"
                + (f", goal <= x{GOAL:.1f} {'met' if r[f'counted_{n}'] <= GOAL * r[f'hook_{n}'] else 'NOT met'}"
                   if n == 30 and r.get("n_obj", 1) == 1 else "") + ")")
        if "ref" in r:
            line += (f"   reference / evaluate x{r['ref'] / r[f'eval_{n}']:6.0f} "
                     f"(/ _evaluate x{r['ref'] / r[f'hook_{n}']:6.0f})")
        if f"numpy_{n}" in r:
            line += f"   numpy fallback {r[f'numpy_{n}'] * us:8.3f} us/design"
        print(line)
    if "ref" in r:
        print(f"  per-point reference: {r['ref'] * us:10.1f} us/design (best of 3 over {r['ref_designs']} "
              f"designs); max |f - f_ref| {r['max_abs_diff']:.2e}; feasibility disagreements "
              f"{r['feasibility_mismatch']}")
    elif r.get("n_obj", 1) > 1:
        print("  per-point reference: none for a multi-objective problem")
    else:
        print("  per-point reference: none (no reference.reference_evaluate in its package)")
    fc = r.get("first_call")
    if isinstance(fc, dict):
        print(f"  first evaluate in a fresh process: {fc['cold_first']:.2f} s with an empty numba cache, "
              f"{fc['warm_first']:.2f} s with a warm one (steady call {fc['steady'] * 1e3:.2f} ms)")
    elif fc is not None:
        print(f"  first evaluate in a fresh process: {fc}")


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", default="", help="comma-separated names (default: every registered problem)")
    ap.add_argument("--param", action="append", default=[], help="KEY=VALUE for the problems (repeatable)")
    ap.add_argument("--reference-designs", type=int, default=60, help="designs timed with the reference (max)")
    ap.add_argument("--repeats", type=int, default=10, help="repeats at population 1000 (x20 at 30)")
    ap.add_argument("--no-compile-cost", action="store_true", help="skip the fresh-process first-call timing")
    ap.add_argument("--json", default="", help="also write the measurements to this JSON file")
    args = ap.parse_args(argv)
    names = [n for n in args.problems.split(",") if n] or list(pkmbench.problems.load_all())
    params = parse_params(args.param)
    print(f"objective speed, one thread, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}")
    for name, err in sorted(pkmbench.problems.failures.items()):
        print(f"\n{name}: failed to load ({err.splitlines()[-1] if err else ''})")
    rows = []
    for name in names:
        try:
            row = measure(name, params, args.reference_designs, args.repeats, not args.no_compile_cost)
        except Exception as exc:  # one problem's failure must not hide the others
            print(f"\n{name}: failed: {type(exc).__name__}: {exc}")
            continue
        print_row(row)
        rows.append(row)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2, default=str)
    return rows


if __name__ == "__main__":
    main()
