"""Plans: a benchmark's instances x solver variants x run indices, validated before anything runs."""

from __future__ import annotations

import functools
import itertools
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..data.manifest import style_slot
from ..data.schema import RUN_IDENTITY, canonical as _canonical, instance_name, run_id as _run_id
from ..errors import ConfigError, ContractError
from ..plugin.problem import BestKnown
from ..plugin.registry import get_problem, problems as _problems, shipped_packages, solvers as _solvers
from ..plugin.suite import Instance

__all__ = ["MAX_BUDGET", "RunSpec", "BenchmarkConfig", "SolverVariant", "Plan", "plan", "specs_for",
           "ProblemFacts", "ResolvedInstance", "resolve_instance", "problem_instances", "plan_description",
           "builtin", "plugin_call", "install_hint"]

#: the top-level modules whose plugins ship with pkmbench and run in the parent process


def builtin(cls: Any) -> bool:
    """Whether a plugin class ships with pkmbench (its code is trusted to run unisolated)."""
    return str(getattr(cls, "__module__", "")).split(".")[0] in shipped_packages()


def plugin_call(fn: Any, *args: Any, trusted: bool, what: str, hook: str, timeout: float | None = None,
                memory_mb: int | None = None) -> Any:
    """``fn(*args)`` here when ``trusted`` (built-in plugins only), else in an isolated child with a
    run's limits (`pkmbench.run.executors.hooks.call_isolated`): a plugin's construction,
    ``best_known`` or ``warm`` never crashes, hangs or exhausts the parent."""
    if trusted:
        return fn(*args)
    from .executors.hooks import call_isolated

    return call_isolated(fn, *args, what=what, hook=hook, timeout=timeout, memory_mb=memory_mb)


def _stage(what: str, hook: str) -> None:
    from .executors.hooks import hook_stage

    hook_stage(what, hook)


#: the largest evaluation budget accepted per run
MAX_BUDGET = 100_000_000


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines a run's result (and the instance it belongs to).

    ``run_index`` is the run's index k: its generator is
    ``default_rng(SeedSequence(master_seed, spawn_key=(k,)))``, the k-th child of
    ``SeedSequence(master_seed).spawn``. The run id hashes the problem, its resolved
    parameters, the solver, its resolved options, k, the master seed and the budget
    (not the instance name, so a run is shared by every suite that plans it).
    """

    instance: str
    problem: str
    params: dict[str, Any]
    solver: str
    options: dict[str, Any]
    run_index: int
    master_seed: int
    budget: int | None
    best_known: float | None = field(default=None, compare=False)
    #: the instance's number of objectives (not part of the run's identity): a failed run's
    #: record is then written as a multi-objective one, so the MO analysis counts it
    n_obj: int = field(default=1, compare=False)

    @property
    def run_id(self) -> str:
        return _run_id({k: getattr(self, k) for k in RUN_IDENTITY})

    def rng(self) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.master_seed,
                                                            spawn_key=(self.run_index,)))


@dataclass
class BenchmarkConfig:
    """One benchmark: instances x solver variants x run indices.

    ``options`` maps a solver to option values; a list of values is a grid (every
    combination is a solver variant). ``budget`` is ``None`` (each instance's default
    budget, for every solver alike), ``"own"`` (each solver's own default budget or
    termination, e.g. to reproduce a published study) or a number of evaluations for all.
    """

    instances: Sequence[Instance]
    solvers: Sequence[str]
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    seeds: int = 10
    master_seed: int = 0
    budget: int | str | None = None
    #: what the benchmark is called in reports (a suite's name, the problems)
    name: str = ""
    #: the finest target precision of the suite (`Suite.precision`; None: the analysis default),
    #: stored in the manifest so that ties are judged alike without the suite installed
    precision: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.seeds, bool) or not isinstance(self.seeds, int) or self.seeds < 1:
            raise ConfigError(f"--seeds {self.seeds!r} is not accepted; expected a positive integer "
                              "(the number of runs per solver and instance)")
        if self.budget is not None and self.budget != "own":
            if isinstance(self.budget, bool) or not isinstance(self.budget, int) or not (
                    1 <= self.budget <= MAX_BUDGET):
                raise ConfigError(f"--budget {self.budget!r} is not accepted; expected own or an "
                                  f"integer in [1, {MAX_BUDGET:,}]")
        if isinstance(self.master_seed, bool) or not isinstance(self.master_seed, int) \
                or self.master_seed < 0:
            raise ConfigError(f"--seed {self.master_seed!r} is not accepted; expected an integer >= 0")
        if not self.instances:
            raise ConfigError("no instance to run; give --problem or --suite")
        unknown = sorted(set(self.options) - set(self.solvers))
        if unknown:
            raise ConfigError(
                f"--option for solver {unknown[0]!r}, which is not among --solvers "
                f"({', '.join(self.solvers)})"
            )


@dataclass
class SolverVariant:
    """A solver with one combination of its options."""

    solver: str
    options: dict[str, Any]
    default_budget: int | None


@dataclass
class Plan:
    """A validated benchmark: its instances and solver variants; runs are generated lazily."""

    config: BenchmarkConfig
    instances: list[ResolvedInstance]
    variants: list[SolverVariant]

    @property
    def count(self) -> int:
        return len(self.instances) * len(self.variants) * self.config.seeds

    def budget_for(self, inst: ResolvedInstance, var: SolverVariant) -> int | None:
        b = self.config.budget
        if b == "own":
            return var.default_budget
        if b is not None:
            return int(b)
        return inst.default_budget if inst.default_budget is not None else var.default_budget

    def plugins(self) -> list[tuple[str, str, dict[str, Any]]]:
        """Each instance as ``("problem", name, params)``, each variant as ``("solver", name, options)``."""
        return ([("problem", i.problem_name, dict(i.params)) for i in self.instances]
                + [("solver", v.solver, dict(v.options)) for v in self.variants])

    def specs(self) -> Iterator[RunSpec]:
        """Every run, instance by instance, solver by solver, run index by run index."""
        for inst in self.instances:
            for var in self.variants:
                budget = self.budget_for(inst, var)
                for k in range(self.config.seeds):
                    yield RunSpec(inst.name, inst.problem_name, inst.params, var.solver, var.options,
                                  k, self.config.master_seed, budget, inst.f_best, inst.problem.n_obj)


@functools.lru_cache(maxsize=1)
def _distributions_of() -> Mapping[str, list[str]]:
    """``importlib.metadata.packages_distributions()``, read once (0.1 s: ``pkmbench list`` asks per solver)."""
    from importlib.metadata import packages_distributions

    return packages_distributions()


def install_hint(cls: type, missing: Sequence[str] | None = None) -> str:
    """How to install ``missing`` (default: the solver's `Solver.missing_backends`): the extra of
    the solver's own distribution that requires them (``pip install "pkmbench[nlopt]"``), read
    from its installed metadata; else the plain names."""
    import re
    from importlib.metadata import PackageNotFoundError, distribution

    def norm(s: str) -> str:
        return re.sub(r"[-_.]+", "-", s).lower()

    if missing is None:
        missing = getattr(cls, "missing_backends", list)()
    if not missing:  # available() said no, yet every module is found: a broken or custom backend
        return "install its backend"
    top = cls.__module__.split(".")[0]
    for dist_name in dict.fromkeys(_distributions_of().get(top, [])):
        try:
            requires = distribution(dist_name).requires or []
        except PackageNotFoundError:
            continue
        extras = []
        for req in requires:
            m = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)[^;]*;.*\bextra\s*==\s*[\"']([^\"']+)[\"']", req)
            if m and norm(m.group(1)) in {norm(x.split(".")[0]) for x in missing} and m.group(2) not in extras:
                extras.append(m.group(2))
        if extras:
            return f'pip install "{dist_name}[{",".join(extras)}]"'
    return "install " + " and ".join(repr(m.split(".")[0]) for m in missing)


def _variants(name: str, given: Mapping[str, Any]) -> list[SolverVariant]:
    cls = _solvers.get(name)
    if not cls.available():
        missing = getattr(cls, "missing_backends", list)()
        need = ", ".join(repr(m) for m in missing) or "its backend"
        raise ConfigError(f"solver {name!r} needs {need}, not installed here: {install_hint(cls, missing)}, "
                          "or choose another solver (pkmbench list solvers marks the available ones)")
    grid = {k: (list(v) if isinstance(v, (list, tuple)) else [v]) for k, v in given.items()}
    keys = list(grid)
    out, seen = [], set()
    for combo in itertools.product(*grid.values()):
        chosen = dict(zip(keys, combo))
        _stage(f"solver {name!r}", "construction")
        solver = cls(**chosen)
        key = _canonical(solver.options)
        if key in seen:
            raise ConfigError(f"--option {name}: the values {chosen} repeat an earlier combination")
        seen.add(key)
        out.append(SolverVariant(name, dict(solver.options), cls.default_budget))
    return out


def plan(config: BenchmarkConfig, *, timeout: float | None = None, memory_mb: int | None = None) -> Plan:
    """Resolve and validate every instance and solver option; nothing runs and nothing is written.

    The plugins' code this needs (each problem's construction and ``best_known``, each
    solver variant's construction) runs in a child process with a run's isolation,
    ``timeout`` (per hook, seconds) and ``memory_mb`` unless every plugin of the plan ships
    with pkmbench (`builtin`); see `plugin_call`.

    Raises `ConfigError` / `UnknownNameError` for anything unacceptable, `ContractError`
    (one line naming the plugin and the hook) for a plugin that fails there.
    """
    trusted = all(builtin(_problems.get(i.problem)) for i in config.instances) and \
        all(builtin(_solvers.get(s)) for s in config.solvers)
    return plugin_call(_plan_here, config, trusted=trusted, what="the plan", hook="construction",
                       timeout=timeout, memory_mb=memory_mb)


def _plan_here(config: BenchmarkConfig) -> Plan:
    instances = [resolve_instance(i) for i in config.instances]
    names = [i.name for i in instances]
    if len(set(names)) != len(names):
        raise ConfigError(f"instance {next(n for n in names if names.count(n) > 1)!r} is planned twice")
    keys = [(i.problem_name, _canonical(i.params)) for i in instances]
    if len(set(keys)) != len(keys):
        dup = next(i for i, k in zip(instances, keys) if keys.count(k) > 1)
        raise ConfigError(f"instance {dup.name!r} repeats the problem and parameters of another instance")
    variants = [v for name in config.solvers for v in _variants(name, config.options.get(name, {}))]
    for inst in instances:
        if inst.problem.n_obj == 1:
            multi = [v.solver for v in variants if not _solvers.get(v.solver).singleobjective]
            if multi:
                raise ConfigError(f"instance {inst.name!r} has one objective; solver {multi[0]!r} needs "
                                  "two or more")
        if inst.problem.n_obj > 1:
            single = [v.solver for v in variants if not _solvers.get(v.solver).multiobjective]
            if single:
                raise ConfigError(f"instance {inst.name!r} has {inst.problem.n_obj} objectives; solver "
                                  f"{single[0]!r} optimises one (use a multi-objective solver, or "
                                  "weighted-sum with it)")
    p = Plan(config, instances, variants)
    for inst in instances:
        for var in variants:
            b = p.budget_for(inst, var)
            if b is None:
                continue
            if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or b < 1:
                where = (f"the default_budget of problem {inst.problem_name!r}" if config.budget is None
                         and inst.default_budget is not None else f"the default_budget of solver {var.solver!r}")
                raise ContractError(f"{where} is {b!r}; expected a positive integer or None")
            if b > MAX_BUDGET:
                raise ConfigError(f"the budget {b:,} of {var.solver} on {inst.name} is above the "
                                  f"ceiling of {MAX_BUDGET:,} evaluations per run")
    return p


def specs_for(problem: str, solvers: Sequence[str] | str, *, params: Mapping[str, Any] | None = None,
              seeds: int = 1, master_seed: int = 0, budget: int | str | None = None,
              options: dict[str, dict[str, Any]] | None = None) -> list[RunSpec]:
    """The runs of one problem instance x solvers (a convenience for scripts and tests)."""
    names = [solvers] if isinstance(solvers, str) else list(solvers)
    cfg = BenchmarkConfig(problem_instances([problem], dict(params or {})), names,
                          options=options or {}, seeds=seeds, master_seed=master_seed, budget=budget)
    return list(plan(cfg).specs())


@dataclass(frozen=True)
class ProblemFacts:
    """What a plan keeps of a built problem (picklable: built in an isolated child for a plugin)."""

    name: str
    params: dict[str, Any]
    n_obj: int
    default_budget: int | None
    dim: int = 0


@dataclass
class ResolvedInstance:
    """An instance with its problem built (`ProblemFacts`) and every parameter resolved."""

    name: str
    problem: ProblemFacts
    params: dict[str, Any]
    best_known: BestKnown | None
    default_budget: int | None
    description: str = ""
    #: the instance's problem family (`Instance.family`, default the problem's name)
    family: str = ""

    @property
    def problem_name(self) -> str:
        return self.problem.name

    @property
    def f_best(self) -> float | None:
        return None if self.best_known is None else float(self.best_known.f)


def resolve_instance(inst: Instance) -> ResolvedInstance:
    """Build the instance's problem (validating its parameters) and its best-known data.

    Runs the plugin's code here: `plan` calls it in an isolated child for plugins that do
    not ship with pkmbench.
    """
    what = f"problem {inst.problem!r}"
    _stage(what, "construction")
    prob = get_problem(inst.problem, **dict(inst.params))
    _stage(what, "best_known()")
    try:
        bk = prob.best_known()
    except Exception as e:
        raise ContractError(f"problem {inst.problem!r}: best_known() raised {type(e).__name__}: {e}") from None
    if bk is not None and not (isinstance(bk, BestKnown) and isinstance(bk.f, (int, float))
                               and math.isfinite(bk.f)):
        raise ContractError(f"problem {inst.problem!r}: best_known() returned {bk!r}; expected None or "
                            "a BestKnown with a finite f")
    if inst.best_known is not None:
        bk = BestKnown(float(inst.best_known), None if bk is None else bk.x,
                       f"given by the instance {inst.name!r}")
    _stage(what, "pareto_reference()")
    if bk is None and prob.n_obj > 1 and prob.pareto_reference() is not None:
        # a multi-objective run's value is COCO's indicator difference to the reference set: 0 there
        bk = BestKnown(0.0, None, "the reference set (indicator difference 0)", False)
    budget = inst.default_budget if inst.default_budget is not None else prob.default_budget
    facts = ProblemFacts(prob.name, dict(prob.params), int(prob.n_obj), prob.default_budget, int(prob.dim))
    return ResolvedInstance(inst.name, facts, dict(prob.params), bk, budget, inst.description,
                            inst.family or inst.problem)


def _parse(p: Any, value: Any, where: str) -> Any:
    if isinstance(value, str) and p.type is not str:
        try:
            value = p.parse(value)
        except ValueError:
            raise ConfigError(f"{where}={value!r} is not accepted; expected {p.domain()}") from None
    return p.check(value, where)


def problem_instances(problems: Sequence[str], params: Mapping[str, Any],
                      grid: Sequence[tuple[str, Sequence[str]]] = (), *, timeout: float | None = None,
                      memory_mb: int | None = None) -> list[Instance]:
    """Instances for ``--problem A,B --param K=V --grid K=V1,V2 ...``.

    Each problem gets the cross product of the grid values; an instance is named
    ``problem`` or ``problem[k=v,...]`` after the parameters given on the command line.
    A grid value that repeats another after validation (``0.5`` and ``0.50``) is refused.
    The problems are built as in `plan` (isolated for plugins that do not ship with pkmbench).
    """
    trusted = all(builtin(_problems.get(p)) for p in problems)
    return plugin_call(_problem_instances, list(problems), dict(params), list(grid), trusted=trusted,
                       what=f"problem {problems[0]!r}" if problems else "the problems", hook="construction",
                       timeout=timeout, memory_mb=memory_mb)


def _problem_instances(problems: Sequence[str], params: Mapping[str, Any],
                       grid: Sequence[tuple[str, Sequence[str]]]) -> list[Instance]:
    keys = [k for k, _ in grid]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"--grid names {sorted(k for k in keys if keys.count(k) > 1)[0]!r} twice")
    clash = sorted(set(keys) & set(params))
    if clash:
        raise ConfigError(f"{clash[0]!r} is given both as --param and as --grid")
    out: list[Instance] = []
    for pname in problems:
        cls = _problems.get(pname)
        spec = cls.parameters
        for key, values in grid:
            if key not in spec:
                raise ConfigError(f"--grid {key}: problem {pname!r} has no parameter {key!r} "
                                  f"(accepted: {', '.join(spec) or 'none'})")
            seen: dict[str, str] = {}
            for v in values:
                parsed = _parse(spec[key], v, f"problem {pname!r}: --grid {key}")
                canon = json.dumps(parsed)
                if canon in seen:
                    raise ConfigError(f"--grid {key}: value {v!r} repeats {seen[canon]!r}")
                seen[canon] = v
        for combo in itertools.product(*[vals for _, vals in grid]):
            given = {**params, **dict(zip(keys, combo))}
            _stage(f"problem {pname!r}", "construction")
            prob = cls(**given)
            shown = {k: prob.params[k] for k in given}
            label = instance_name(pname, shown)
            out.append(Instance(label, pname, dict(shown)))
    names = [i.name for i in out]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ConfigError(f"instance {dup!r} is planned twice")
    return out


def _style_slot(solver: str) -> int | None:
    """The solver class's ``style_slot`` when it is a valid slot (see `Solver.style_slot`), else None."""
    return style_slot(getattr(_solvers.get(solver), "style_slot", None))


def plan_description(plan: Plan) -> dict[str, Any]:
    """What a manifest invocation records of a plan: enough to tell which records it covers."""
    groups = []
    for inst in plan.instances:
        for var in plan.variants:
            groups.append({"instance": inst.name, "problem": inst.problem_name, "params": inst.params,
                           "solver": var.solver, "options": var.options,
                           "budget": plan.budget_for(inst, var),
                           "family": inst.family or inst.problem_name, "dimension": inst.problem.dim})
            slot = _style_slot(var.solver)
            if slot is not None:
                groups[-1]["style_slot"] = slot
    c = plan.config
    out = {"name": c.name, "groups": groups, "seeds": c.seeds, "master_seed": c.master_seed,
           "budget": c.budget, "runs": plan.count}
    if c.precision is not None:
        out["precision"] = c.precision
    return out
