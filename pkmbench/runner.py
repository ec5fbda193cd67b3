"""Plan and execute problem x solver x seed runs; each run becomes one flat record."""

from __future__ import annotations

import hashlib
import json
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .counting import CountedProblem
from .errors import BudgetExhausted, ConfigError

__all__ = ["RunSpec", "BenchmarkConfig", "plan", "execute", "failed_record", "run_benchmark"]

#: keys of a run record, in the order they are written (the published format)
RECORD_KEYS = (
    "run_id", "problem", "params", "solver", "options", "seed", "master_seed", "budget",
    "x", "fun", "feasible", "violation", "nfev", "nit", "wall_s", "cpu_s", "objective_s",
    "status", "message", "traceback", "trace", "diagnostics",
)


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines a run's result (and nothing else).

    ``params`` and ``options`` are the fully resolved values, ``seed`` is the run's
    index k: its generator is ``default_rng(SeedSequence(master_seed, spawn_key=(k,)))``,
    i.e. the k-th child of ``SeedSequence(master_seed).spawn``.
    """

    problem: str
    params: dict[str, Any]
    solver: str
    options: dict[str, Any]
    seed: int
    master_seed: int
    budget: int | None

    @property
    def run_id(self) -> str:
        d = asdict(self)
        return hashlib.sha1(_canonical(d).encode()).hexdigest()[:16]

    def rng(self) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.master_seed, spawn_key=(self.seed,)))


@dataclass
class BenchmarkConfig:
    """One benchmark: a problem (possibly swept over one parameter), solvers and seeds."""

    problem: str
    solvers: Sequence[str]
    params: dict[str, Any] = field(default_factory=dict)
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    seeds: int = 10
    master_seed: int = 0
    budget: int | None = None
    sweep: tuple[str, Sequence[Any]] | None = None

    def __post_init__(self) -> None:
        if self.seeds < 1:
            raise ConfigError(f"--seeds {self.seeds} is not accepted; expected a positive integer")
        if self.budget is not None and self.budget < 1:
            raise ConfigError(f"--budget {self.budget} is not accepted; expected a positive integer")
        if self.master_seed < 0:
            raise ConfigError(f"--seed {self.master_seed} is not accepted; expected an integer >= 0")
        unknown = sorted(set(self.options) - set(self.solvers))
        if unknown:
            raise ConfigError(
                f"--option for solver {unknown[0]!r}, which is not among --solvers "
                f"({', '.join(self.solvers)})"
            )


def plan(config: BenchmarkConfig) -> list[RunSpec]:
    """Resolve and validate every problem parameter and solver option; list the runs.

    Raises `ConfigError` / `UnknownNameError` before anything runs.
    """
    from . import get_problem, get_solver

    param_sets = [dict(config.params)]
    if config.sweep is not None:
        key, values = config.sweep
        param_sets = [{**config.params, key: v} for v in values]
    resolved_params = [get_problem(config.problem, **p).params for p in param_sets]
    specs = []
    for params in resolved_params:
        for name in config.solvers:
            solver = get_solver(name, **config.options.get(name, {}))
            budget = config.budget if config.budget is not None else type(solver).default_budget
            for k in range(config.seeds):
                specs.append(
                    RunSpec(config.problem, dict(params), name, dict(solver.options), k,
                            config.master_seed, budget)
                )
    return specs


def _base_record(spec: RunSpec) -> dict[str, Any]:
    return {
        "run_id": spec.run_id, "problem": spec.problem, "params": spec.params,
        "solver": spec.solver, "options": spec.options, "seed": spec.seed,
        "master_seed": spec.master_seed, "budget": spec.budget,
    }


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def failed_record(spec: RunSpec, message: str, tb: str = "") -> dict[str, Any]:
    """A record for a run that produced nothing (its worker died, its task was lost)."""
    rec = _base_record(spec)
    rec.update(x=None, fun=None, feasible=False, violation=None, nfev=0, nit=None,
               wall_s=0.0, cpu_s=0.0, objective_s=0.0, status="failed", message=message,
               traceback=tb, trace=[], diagnostics={})
    return rec


def _tb_summary(exc: BaseException, limit: int = 4) -> str:
    frames = traceback.extract_tb(exc.__traceback__)[-limit:]
    lines = [f"{fr.filename.rsplit('/', 1)[-1]}:{fr.lineno} in {fr.name}" for fr in frames]
    return " <- ".join(reversed(lines))


def execute(spec: RunSpec, problem: Any = None, solver: Any = None) -> dict[str, Any]:
    """Run one spec to its record. Never raises for a solver or objective error.

    ``problem`` and ``solver`` may be given as instances (unregistered ones too);
    otherwise they are built from the spec through the registries.
    """
    from . import get_problem, get_solver

    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        problem = problem if problem is not None else get_problem(spec.problem, **spec.params)
        solver = solver if solver is not None else get_solver(spec.solver, **spec.options)
    except Exception as e:  # e.g. a plugin missing on a worker
        return failed_record(spec, f"{type(e).__name__}: {e}", _tb_summary(e))
    counted = CountedProblem(problem, spec.budget)
    status, message, tb, nit = "ok", "", "", None
    try:
        out = solver.minimize(counted, spec.budget, spec.rng()) or {}
        message = str(out.get("message", ""))
        nit = out.get("nit")
    except BudgetExhausted:
        message = f"stopped at the evaluation budget ({spec.budget})"
    except Exception as e:
        if counted.exhausted:  # a library re-raised our budget stop as its own error
            message = f"stopped at the evaluation budget ({spec.budget})"
        else:
            status, message, tb = "failed", f"{type(e).__name__}: {e}", _tb_summary(e)
    feasible = counted.x is not None
    x = counted.x if feasible else counted.x_least
    rec = _base_record(spec)
    rec.update(
        x=None if x is None else [float(v) for v in x],
        fun=_finite(counted.fun),
        feasible=feasible,
        violation=0.0 if feasible else _finite(counted.v_least),
        nfev=counted.nfev,
        nit=None if nit is None else int(nit),
        wall_s=time.perf_counter() - wall0,
        cpu_s=time.process_time() - cpu0,
        objective_s=counted.objective_s,
        status=status,
        message=message,
        traceback=tb,
        trace=counted.trace,
        diagnostics=_diagnostics(problem, x),
    )
    return rec


def _diagnostics(problem: Any, x: Any) -> dict[str, Any]:
    """The problem's diagnostics of the reported design, JSON-safe (non-finite -> None)."""
    if x is None:
        return {}
    try:
        d = problem.diagnostics(x)
    except Exception as e:  # diagnostics are a courtesy; never lose the run for them
        return {"error": f"{type(e).__name__}: {e}"}
    d.pop("x", None)
    return json_safe(d)


def json_safe(obj: Any) -> Any:
    """Numbers as floats, non-finite ones as None, containers recursively (for strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj


def run_benchmark(
    specs: Iterable[RunSpec],
    store: Any,
    executor: Any,
    on_record: Callable[[RunSpec, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Execute the specs not yet in ``store`` and append each record as it finishes."""
    done = []
    for spec, rec in executor.run(execute, list(specs)):
        store.append(rec)
        done.append(rec)
        if on_record is not None:
            on_record(spec, rec)
    return done
