"""Adapter overhead: each library's own loop run directly against the same run through pkmbench.

For every library adapter (scipy-nm, scipy-de, pymoo-ga, pyswarms-pso, the four
nevergrad ones, and the variants fed with the constraint vector G: pymoo-ga-g, optuna-tpe-g,
nevergrad-cma-g) this times, on crc-eai with the adapter's default options:

* **direct**: the library driven as its own documentation shows, with the same
  settings, seed and start, on a plain vectorized objective ``penalty(evaluate(X))``
  (the problem's public ``evaluate``, the adapter's static penalty; for the ``-g`` variants
  ``evaluate(X, constraints=True)`` and G handed to the library's own constraint interface) that
  stops the library at the same evaluation budget;
* **pkmbench**: the same run through ``pkmbench.runner.execute`` in-process (the
  adapter, the runner's counted wrapper and the record), run index 0 of master seed 0.

Both use the run's Generator from the same spec, so they follow the same trajectory:
the script checks that both evaluated the same number of designs and reached the
same best value. Each is timed best of ``--repeats`` (more for runs under 0.2 s,
until each side has run about a second), interleaved, after one warm-up run of each
(compilation, imports). The ratio pkmbench / direct is the framework's
overhead; the goal is at most 1.10. The core's share of the difference (the counted
wrapper per evaluate call, timed on its own at each population size the run used, and
the run record) is printed beside it, and for a ratio above 1.10 the reason in numbers.
On a shared machine a nevergrad run's time varies by 10 to 30 % between identical
repeats (its ask/tell is pure Python), so its ratio is only as good as that.

    python benchmarks/adapters.py [--repeats 5] [--only scipy-nm,scipy-de]
"""

from __future__ import annotations

import argparse
import gc
import math
import platform
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

import pkmbench
from pkmbench.plugin import isolated_global_rng
from pkmbench.plugin import feasible_start, initial_simplex, penalty
from pkmbench.run import RunSpec, execute

#: crc-eai's default budget: what `pkmbench run --problem crc-eai` gives every solver
DEFAULT = pkmbench.get_problem("crc-eai").default_budget
#: evaluation budget per adapter for the timing (None: the solver's own termination, which
#: for scipy-nm comes long before the default budget); nevergrad's at a fraction of the
#: default, or the script would take most of an hour (its runs are long: fixed costs vanish)
BUDGETS: dict[str, int | None] = {
    "scipy-nm": None, "scipy-de": DEFAULT, "pymoo-ga": DEFAULT, "pyswarms-pso": DEFAULT,
    "nevergrad-ngopt": 600, "nevergrad-cma": 3_000, "nevergrad-de": 3_000, "nevergrad-pso": 3_000,
    # the variants fed with the constraint vector G (issue 22), at small budgets (on a loaded machine
    # a nevergrad evaluation costs about 20 ms, a TPE trial with G more than 0.1 s): TPE's
    # ask cost grows with the trials (and with G's 171 values per trial stored in each)
    "pymoo-ga-g": DEFAULT, "optuna-tpe-g": 100, "nevergrad-cma-g": 600,
}


class _Stop(Exception):
    """Raised by the direct objective at the budget (what a direct user would do)."""


class Objective:
    """The plain objective of a direct run: the problem's evaluate, a budget, the best f.

    Calling it gives the penalized values of a population; ``evaluate`` gives the
    `Evaluation` (for a feasible start or pymoo's F and G). Either stops at the budget.
    """

    def __init__(self, problem: Any, budget: int | None) -> None:
        self.problem, self.budget = problem, budget
        self.lower, self.upper, self.dim = problem.lower, problem.upper, problem.dim
        self.nfev, self.best = 0, np.inf
        self.sizes: dict[int, int] = {}  # evaluate calls by population size

    def evaluate(self, X: np.ndarray, **extras: bool) -> Any:
        X = np.atleast_2d(X)
        stop = self.budget is not None and self.nfev + len(X) >= self.budget
        if stop:
            X = X[: self.budget - self.nfev]
        ev = self.problem.evaluate(X, **extras) if extras else self.problem.evaluate(X)
        self.sizes[len(X)] = self.sizes.get(len(X), 0) + 1
        self.nfev += len(X)
        if len(X):
            self.best = min(self.best, float(ev.f.min()))
        if stop:
            raise _Stop
        return ev

    def __call__(self, X: np.ndarray) -> np.ndarray:
        ev = self.evaluate(X)
        return penalty(ev.f, ev.violation)


def direct_scipy_nm(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
    from scipy.optimize import Bounds, minimize

    x0 = feasible_start(obj, rng)
    d = problem.dim
    minimize(lambda x: float(obj(x)[0]), x0, method="Nelder-Mead",
             bounds=Bounds(problem.lower, problem.upper),
             options={"xatol": o["xatol"], "fatol": o["fatol"], "adaptive": o["adaptive"],
                      "maxiter": o["maxiter_per_dim"] * d, "maxfev": o["maxiter_per_dim"] * d,
                      "initial_simplex": initial_simplex(x0, problem.lower, problem.upper)})


def direct_scipy_de(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
    from scipy.optimize import differential_evolution

    npop = o["popsize"] * problem.dim
    differential_evolution(lambda xT: obj(xT.T), list(zip(problem.lower, problem.upper)),
                           strategy=o["strategy"], popsize=o["popsize"], tol=o["tol"],
                           mutation=o["mutation"], recombination=o["recombination"],
                           maxiter=max(1, obj.budget // npop), polish=False, vectorized=True,
                           updating="deferred", rng=rng)


def direct_pymoo_ga(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize

    class P(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=problem.dim, n_obj=1, n_ieq_constr=1, xl=problem.lower, xu=problem.upper)

        def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            ev = obj.evaluate(x)
            out["F"] = penalty(ev.f, ev.violation)[:, None]
            out["G"] = ev.violation[:, None]

    minimize(P(), GA(pop_size=o["pop_size"], eliminate_duplicates=o["eliminate_duplicates"]),
             ("n_gen", o["n_gen"]), seed=int(rng.integers(0, 2**31 - 1)), verbose=False)


def direct_pyswarms(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
    from pyswarms.single import GlobalBestPSO

    from pkmbench_solvers.pyswarms_pso import iterations

    n = o["n_particles"]
    vmax = float(np.max(problem.upper - problem.lower))
    with isolated_global_rng(int(rng.integers(0, 2**32 - 1))):  # pyswarms draws from np.random
        opt = GlobalBestPSO(n_particles=n, dimensions=problem.dim,
                            options={"c1": o["c1"], "c2": o["c2"], "w": o["w_start"]},
                            bounds=(problem.lower.copy(), problem.upper.copy()),
                            velocity_clamp=(-vmax, vmax), bh_strategy="nearest", vh_strategy="zero",
                            oh_strategy={"w": "lin_variation"})
        oh = opt.oh
        opt.oh = lambda start, **kw: oh(start, end_opts={"w": o["w_end"]}, **kw)
        opt.optimize(obj, iters=iterations(obj.budget, n), verbose=False)


def direct_nevergrad(optimizer: str) -> Callable[..., None]:
    def run(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
        import nevergrad as ng

        from pkmbench_solvers.nevergrad_opt import apply_numpy_compat, shutdown

        apply_numpy_compat()  # NGOpt's metamodel under numpy >= 2.4, for direct users too
        k, budget = o["num_workers"], obj.budget
        lb, ub = problem.lower, problem.upper
        span = ub - lb
        seed = int(rng.integers(0, 2**32 - 1))
        # nevergrad draws from the global RNG too
        with isolated_global_rng(int(rng.integers(0, 2**32 - 1))):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                param = ng.p.Array(init=np.full(problem.dim, 0.5), lower=0.0, upper=1.0)
                param.random_state = np.random.RandomState(seed)
                opt = ng.optimizers.registry[optimizer](parametrization=param, budget=budget, num_workers=k)
                try:
                    told = 0
                    while told < budget:
                        cands = [opt.ask() for _ in range(min(k, budget - told))]
                        losses = obj(np.clip(lb + np.array([c.value for c in cands]) * span, lb, ub))
                        for c, loss in zip(cands, losses.tolist()):
                            opt.tell(c, loss)
                        told += len(cands)
                finally:
                    shutdown(opt)  # recast optimizers' threads would keep the process alive
    return run


def direct_pymoo_ga_g(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize

    class P(PymooProblem):
        def __init__(self) -> None:
            super().__init__(n_var=problem.dim, n_obj=1, n_ieq_constr=len(problem.constraint_names),
                             xl=problem.lower, xu=problem.upper)

        def _evaluate(self, x: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
            ev = obj.evaluate(x, constraints=True)
            out["F"] = penalty(ev.f, ev.violation)[:, None]
            out["G"] = ev.G

    minimize(P(), GA(pop_size=o["pop_size"], eliminate_duplicates=o["eliminate_duplicates"]),
             ("n_gen", o["n_gen"]), seed=int(rng.integers(0, 2**31 - 1)), verbose=False)


def direct_optuna_tpe_g(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
    import optuna
    from optuna.distributions import FloatDistribution

    names = [f"x{i}" for i in range(problem.dim)]
    dists = {k: FloatDistribution(float(lo), float(hi)) for k, lo, hi in zip(names, problem.lower, problem.upper)}
    cons: dict[int, list[float]] = {}
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sampler = optuna.samplers.TPESampler(n_startup_trials=o["n_startup_trials"], seed=int(rng.integers(0, 2**31 - 1)),
                                             multivariate=o["multivariate"], constraints_func=lambda t: cons[t.number])
        study = optuna.create_study(directions=["minimize"], sampler=sampler)
        done = 0
        while done < obj.budget:
            trials = [study.ask(dists) for _ in range(min(o["batch"], obj.budget - done))]
            X = np.array([[t.params[k] for k in names] for t in trials])
            ev = obj.evaluate(X, constraints=True)
            for t, g, val in zip(trials, ev.G.tolist(), penalty(ev.f, ev.violation).tolist()):
                cons[t.number] = g
                study.tell(t, val)
            done += len(trials)


def direct_nevergrad_cma_g(problem: Any, obj: Objective, rng: np.random.Generator, o: dict[str, Any]) -> None:
    import nevergrad as ng

    from pkmbench_solvers.nevergrad_opt import shutdown

    k, budget = o["num_workers"], obj.budget
    lb, ub = problem.lower, problem.upper
    span = ub - lb
    seed = int(rng.integers(0, 2**32 - 1))
    with isolated_global_rng(int(rng.integers(0, 2**32 - 1))), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        param = ng.p.Array(init=np.full(problem.dim, 0.5), lower=0.0, upper=1.0)
        param.random_state = np.random.RandomState(seed)
        opt = ng.optimizers.registry["CMA"](parametrization=param, budget=budget, num_workers=k)
        try:
            told = 0
            while told < budget:
                cands = [opt.ask() for _ in range(min(k, budget - told))]
                X = np.clip(lb + np.array([c.value for c in cands]) * span, lb, ub)
                ev = obj.evaluate(X, constraints=True, pointwise=True)  # crc-eai gives both
                for c, loss, g in zip(cands, ev.values.max(axis=1).tolist(), ev.G):
                    opt.tell(c, loss, constraint_violation=g)
                told += len(cands)
        finally:
            shutdown(opt)


DIRECT: dict[str, Callable[..., None]] = {
    "scipy-nm": direct_scipy_nm, "scipy-de": direct_scipy_de, "pymoo-ga": direct_pymoo_ga,
    "pyswarms-pso": direct_pyswarms, "nevergrad-ngopt": direct_nevergrad("NGOpt"),
    "nevergrad-cma": direct_nevergrad("CMA"), "nevergrad-de": direct_nevergrad("TwoPointsDE"),
    "nevergrad-pso": direct_nevergrad("PSO"), "pymoo-ga-g": direct_pymoo_ga_g,
    "optuna-tpe-g": direct_optuna_tpe_g, "nevergrad-cma-g": direct_nevergrad_cma_g,
}


def run_direct(name: str, spec: Any, problem: Any) -> tuple[float, Objective]:
    obj = Objective(problem, spec.budget)
    gc.collect()  # both sides start from a collected heap (nevergrad makes many cycles)
    t = time.perf_counter()
    try:
        DIRECT[name](problem, obj, spec.rng(), dict(spec.options))
    except _Stop:
        pass
    return time.perf_counter() - t, obj


def run_pkmbench(spec: Any, problem: Any, solver: Any) -> tuple[float, dict[str, Any]]:
    gc.collect()
    t = time.perf_counter()
    rec = execute(spec, problem=problem, solver=solver)
    wall = time.perf_counter() - t
    if rec["status"] != "ok":
        raise RuntimeError(f"{spec.solver}: {rec['message']}")
    return wall, rec


def core_share(spec: Any, problem: Any, solver: Any, repeats: int) -> tuple[float, float]:
    """The core's own time in a pkmbench run, measured inside the run (best of ``repeats``).

    Returns (counted wrapper's own time: its evaluate calls minus the problem's evaluate
    inside them, the run's fixed cost: ``execute`` minus ``solver.minimize``). The
    instrumentation adds two clock reads per call (about 0.1 us).
    """
    from pkmbench.run.counting import CountedProblem

    acc = {"counted": 0.0, "problem": 0.0, "minimize": 0.0}

    def timed(key: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[key] += time.perf_counter() - t
        return call

    patched = [(CountedProblem, "evaluate", "counted"), (type(problem), "evaluate", "problem"),
               (type(solver), "minimize", "minimize")]
    saved = [(cls, attr, vars(cls).get(attr)) for cls, attr, _ in patched]
    for cls, attr, key in patched:
        setattr(cls, attr, timed(key, getattr(cls, attr)))
    best = None
    try:
        for _ in range(repeats):
            for k in acc:
                acc[k] = 0.0
            gc.collect()
            t = time.perf_counter()
            execute(spec, problem=problem, solver=solver)
            wall = time.perf_counter() - t
            share = (acc["counted"] - acc["problem"], wall - acc["minimize"])
            if best is None or sum(share) < sum(best):
                best = share
    finally:
        for cls, attr, own in saved:  # put back what the class itself defined, or inherit again
            if own is None:
                delattr(cls, attr)
            else:
                setattr(cls, attr, own)
    assert best is not None
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", default="", help="comma-separated adapter names (default: all)")
    args = ap.parse_args()
    names = [n for n in DIRECT if not args.only or n in args.only.split(",")]
    problem = pkmbench.get_problem("crc-eai")
    print(f"adapter overhead on crc-eai, best of >= {args.repeats} interleaved repeats after a warm-up, "
          f"one BLAS thread, {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print("core = the counted wrapper's own time (measured inside a run) + the run's fixed cost "
          "(execute minus solver.minimize); adapter = the rest of the difference")
    print(f"{'adapter':<16} {'budget':>6} {'nfev':>5} {'calls':>5} {'direct s':>9} {'pkmbench s':>10} "
          f"{'ratio':>6} {'core ms':>8} {'adapter ms':>10} {'ratio w/o core':>14}  same run", flush=True)
    reasons = []
    with threadpool_limits(1):
        for name in names:
            solver = pkmbench.get_solver(name)
            spec = RunSpec(instance=problem.name, problem=problem.name, params=dict(problem.params),
                           solver=name, options=dict(solver.options), run_index=0, master_seed=0,
                           budget=BUDGETS[name])
            d_runs, p_runs = [run_direct(name, spec, problem)], [run_pkmbench(spec, problem, solver)]
            # short runs are repeated until each side has had about a second (at most 40 times)
            repeats = min(40, max(args.repeats, math.ceil(1.0 / d_runs[0][0])))
            for _ in range(repeats):
                d_runs.append(run_direct(name, spec, problem))
                p_runs.append(run_pkmbench(spec, problem, solver))
            d = min(t for t, _ in d_runs[1:])
            p = min(t for t, _ in p_runs[1:])
            obj, rec = d_runs[-1][1], p_runs[-1][1]
            pf = np.inf if rec["fun"] is None else rec["fun"]
            same = "yes" if (obj.nfev, obj.best) == (rec["nfev"], pf) else \
                f"NO (direct {obj.nfev} evals f={obj.best:.6g}, pkmbench {rec['nfev']} f={pf:.6g})"
            wrapper, per_run = core_share(spec, problem, solver, min(repeats, 10))
            core = wrapper + per_run
            adapter = p - d - core
            ncalls = sum(obj.sizes.values())
            shown = "own" if spec.budget is None else str(spec.budget)
            print(f"{name:<16} {shown:>6} {rec['nfev']:>5} {ncalls:>5} {d:9.4f} {p:10.4f} "
                  f"{p / d:6.3f} {core * 1e3:8.2f} {adapter * 1e3:10.2f} {(p - core) / d:14.3f}  {same}",
                  flush=True)
            if p / d > 1.10:
                calls = ", ".join(f"{c} of {n}" for n, c in sorted(obj.sizes.items()))
                reasons.append(
                    f"{name}: {p / d:.3f} > 1.10: a short run ({d * 1e3:.1f} ms direct) of {ncalls} "
                    f"evaluate calls ({calls} designs); the counted wrapper's own time is "
                    f"{wrapper * 1e3:.2f} ms ({wrapper / ncalls * 1e6:.1f} us per call), the run's fixed "
                    f"cost (rng, record, diagnostics, versions) {per_run * 1e3:.2f} ms; the adapter's "
                    f"share is {adapter * 1e3:.1f} ms (ratio {(p - core) / d:.3f} without the core)")
    for r in reasons:
        print(r)


if __name__ == "__main__":
    main()
