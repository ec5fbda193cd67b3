"""The solver checks: runs on the toy problems, directly (a probe) and through the runner."""

from __future__ import annotations

import dataclasses
import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BudgetExhausted
from ..plugin.backends import quiet_imports
from ..plugin.globalrng import canary_breach, preserved_global_rng, set_canary
from ..plugin.problem import Problem
from ..plugin.solver import Solver
from ._core import (RUNAWAY_CALLS, SMALL_BUDGET, _MASTER_SEED, _defaults_breach, _fresh_import_breach,
                    _is_budget, _raised, _Subject)
from .toys import BiNarrowToy, BiSphereToy, NarrowToy, SphereToy, CountingToy

# -- solver runs ---------------------------------------------------------------------
class _Runaway(BaseException):
    """Stops a solver that keeps calling evaluate after the budget stop (not an Exception,
    so a solver's ``except Exception`` cannot swallow it)."""


class _Watched:
    """The counted problem as a probed solver sees it, watching for calls after the budget stop."""

    def __init__(self, counted: Any) -> None:
        self._counted = counted
        self.stopped = False
        self.late = 0

    def evaluate(self, X: Any, **kwargs: Any) -> Any:
        if self.stopped:
            self.late += 1
            if self.late > RUNAWAY_CALLS:
                raise _Runaway
        try:
            return self._counted.evaluate(X, **kwargs)
        except BudgetExhausted:
            self.stopped = True
            raise

    def __getattr__(self, name: str) -> Any:
        return getattr(self._counted, name)


@dataclass
class _Probe:
    """What one direct run of a solver on a toy problem showed."""

    out: Any
    error: BaseException | None
    nfev: int
    seen: int
    late: int
    global_rng: str | None
    drew: bool


def _counted(problem: Problem, budget: int | None) -> Any:
    from ..run.counting import CountedProblem

    return CountedProblem(problem, budget)


def _sphere(s: _Subject) -> type[CountingToy]:
    """The sphere toy for a single-objective solver, its bi-objective twin for a multi-objective one."""
    return BiSphereToy if getattr(s.cls, "multiobjective", False) else SphereToy


def _narrow(s: _Subject) -> type[CountingToy]:
    return BiNarrowToy if getattr(s.cls, "multiobjective", False) else NarrowToy


def _probe(s: _Subject, toy: type[CountingToy] | None = None, seed: int = 0) -> _Probe:
    """Run the solver once through a watched counted problem, outside the runner.

    Shows what a run record cannot: evaluations that bypassed the counter, calls after
    the budget stop, the raw ``nit``, global random state, whether the Generator was used.
    Cached per subject (several checks read the same run).
    """
    toy = toy if toy is not None else _sphere(s)
    key = (toy.__name__, s.budget, seed)
    if key in s.probes:
        return s.probes[key]
    _import_backends(s.cls)
    solver = s.make()
    problem = toy()
    counted = _counted(problem, s.budget)
    watched = _Watched(counted)
    rng = np.random.default_rng(seed)
    rng_before = repr(rng.bit_generator.state)
    before = set_canary()
    out, error = None, None
    try:
        out = solver.minimize(watched, s.budget, rng)
    except (BudgetExhausted, _Runaway):
        pass
    except Exception as e:
        if not watched.stopped:  # a library re-raising the budget stop as its own error is fine
            error = e
    finally:
        global_rng = canary_breach(before)
    probe = _Probe(out, error, counted.nfev, problem.seen, watched.late, global_rng,
                   repr(rng.bit_generator.state) != rng_before)
    s.probes[key] = probe
    return probe


def _import_backends(cls: type) -> None:
    """Import a solver's ``requires`` first, leaving the global random states, the working
    directory's files and the logging set-up as they were (`pkmbench.plugin.quiet_imports`).

    Some backends draw from ``np.random`` when imported (nevergrad does), once per
    process; the checks judge a run, which must not depend on whether it was the first.
    Some write into the working directory or configure logging when imported (pyswarms writes
    ``report.log`` and sends every INFO record of the process there).
    """
    with preserved_global_rng(), quiet_imports():
        for mod in getattr(cls, "requires", ()):
            try:
                importlib.import_module(mod)
            except Exception:  # reported by check_solver_available
                pass


def _spec(problem: Problem, solver: Solver, budget: int, run_index: int) -> Any:
    """The runner's RunSpec for one toy run (adapts to the field naming the run's index)."""
    from ..run.plan import RunSpec

    names = {f.name for f in dataclasses.fields(RunSpec)}
    kw = {"problem": problem.name, "params": dict(problem.params), "solver": solver.name,
          "options": dict(solver.options), "budget": budget, "master_seed": _MASTER_SEED,
          "run_index": run_index, "seed": run_index, "instance": problem.name}
    return RunSpec(**{k: v for k, v in kw.items() if k in names})


def _execute(s: _Subject, toy: type[CountingToy], budget: int, run_index: int = 0,
             solver: Solver | None = None) -> dict[str, Any]:
    """One run record of the solver on a toy problem, through ``pkmbench.run.execute``."""
    from ..run.runner import execute

    solver = solver if solver is not None else s.make()
    problem = toy()
    rec = s.call(f"running it on {toy.label}", execute, _spec(problem, solver, budget, run_index),
                 problem=problem, solver=solver)
    if rec.get("status") != "ok":
        raise s.error(f"it failed on {toy.label} with a budget of {budget} "
                      f"({rec.get('message') or 'no message'})")
    if not 0 <= int(rec.get("nfev") or 0) <= budget:
        raise s.error(f"it used {rec.get('nfev')} evaluations on {toy.label} with a budget of {budget}")
    return rec


_RUN_FIELDS = ("nfev", "fun", "x", "trace")


def _run_difference(a: dict[str, Any], b: dict[str, Any]) -> str | None:
    for key in _RUN_FIELDS:
        if a.get(key) != b.get(key):
            return key
    return None


# -- solver checks -------------------------------------------------------------------
def check_solver_attributes(s: _Subject) -> None:
    """``name``, ``description`` non-empty strings; ``requires`` a tuple of import names."""
    cls = s.cls
    if not isinstance(getattr(cls, "name", None), str) or not cls.name.strip():
        raise s.error("its class attribute name must be a non-empty string")
    if not isinstance(getattr(cls, "description", None), str) or not cls.description.strip():
        raise s.error("its class attribute description must be a non-empty line "
                      "(say how it treats infeasible designs)")
    req = getattr(cls, "requires", ())
    if not isinstance(req, (tuple, list)) or not all(isinstance(r, str) for r in req):
        raise s.error(f"requires must be a tuple of import names, not {req!r}")


def check_solver_default_budget(s: _Subject) -> None:
    """``default_budget`` is a positive int or None."""
    b = getattr(s.cls, "default_budget", None)
    if not _is_budget(b):
        raise s.error(f"default_budget is {b!r}; it must be a positive int or None")


def check_solver_option_defaults(s: _Subject) -> None:
    """Every option's default passes its own validation, and the solver builds from them."""
    breach = _defaults_breach(getattr(s.cls, "options", None), "options", s.label)
    if breach:
        raise s.error(breach)
    s.make()


def check_solver_available(s: _Subject) -> None:
    """The backend named by ``requires`` can be imported."""
    if not s.call("available()", s.cls.available):
        raise s.error(f"its backend ({', '.join(s.cls.requires)}) is not installed")


def check_solver_warm(s: _Subject) -> None:
    """``warm()`` raises nothing (the executors call it before the runs, outside their isolation)."""
    _import_backends(s.cls)
    s.call("warm()", s.make().warm)


def check_solver_stops_at_budget(s: _Subject) -> None:
    """The solver stops when the counted problem raises BudgetExhausted (it never swallows it)."""
    pr = _probe(s)
    if pr.late:
        more = "more than " if pr.late > RUNAWAY_CALLS else ""
        raise s.error(f"it kept calling evaluate {more}{min(pr.late, RUNAWAY_CALLS)} times after the "
                      f"budget stop on {_sphere(s).label}; let BudgetExhausted propagate (never catch "
                      "it) and stop at problem.remaining == 0")
    if pr.error is not None:
        raise s.error(_raised(f"running it on {_sphere(s).label}", pr.error))
    if pr.nfev > s.budget:
        raise s.error(f"it used {pr.nfev} evaluations with a budget of {s.budget}")


def check_solver_uses_counted_problem(s: _Subject) -> None:
    """Every design the model evaluates goes through the counted problem given to the solver."""
    pr = _probe(s)
    if pr.seen != pr.nfev:
        raise s.error(f"the model evaluated {pr.seen} designs of {_sphere(s).label} but the counted "
                      f"problem saw {pr.nfev}; evaluate only through the problem passed to _minimize")
    if pr.nfev == 0:
        raise s.error(f"it evaluated nothing on {_sphere(s).label} with a budget of {s.budget}")


def check_solver_no_global_rng(s: _Subject) -> None:
    """A run leaves ``np.random``'s and ``random``'s global states unchanged (backend imported first)."""
    pr = _probe(s)
    if pr.global_rng:
        raise s.error(f"a run changes {pr.global_rng}; draw every random number from the Generator "
                      "passed to _minimize")


def check_solver_nit(s: _Subject) -> None:
    """``_minimize`` returns a dict whose ``nit`` is a finite integer >= 0 (or absent)."""
    pr = _probe(s)
    if pr.out is None:
        return
    if not isinstance(pr.out, dict):
        raise s.error(f"_minimize returns {type(pr.out).__name__}, not a dict with nit and message")
    nit = pr.out.get("nit")
    if nit is None:
        return
    ok = (isinstance(nit, (int, float, np.integer, np.floating)) and not isinstance(nit, bool)
          and math.isfinite(float(nit)) and float(nit) >= 0 and float(nit).is_integer())
    if not ok:
        raise s.error(f"_minimize returns nit = {nit!r}; it must be a finite integer >= 0")


def check_solver_small_budget(s: _Subject) -> None:
    """A budget of 7 evaluations is honoured, and the run still finishes as ok."""
    rec = _execute(s, _sphere(s), SMALL_BUDGET)
    if not 1 <= rec["nfev"] <= SMALL_BUDGET:
        raise s.error(f"with a budget of {SMALL_BUDGET} it used {rec['nfev']} evaluations")


def check_solver_reproducible(s: _Subject) -> None:
    """The same seed gives identical x, fun, nfev and trace (fresh instances, and one reused)."""
    solver = s.make()
    a = _execute(s, _sphere(s), s.budget, 0, solver)
    b = _execute(s, _sphere(s), s.budget, 0)
    key = _run_difference(a, b)
    if key:
        raise s.error(f"it is not reproducible: two runs from the same seed on {_sphere(s).label} gave "
                      f"different {key} ({a[key]!r:.60} vs {b[key]!r:.60}); draw every random number "
                      "from the Generator passed to _minimize")
    c = _execute(s, _sphere(s), s.budget, 0, solver)
    key = _run_difference(a, c)
    if key:
        raise s.error(f"running the same instance twice from the same seed gave different {key}; "
                      "keep no state between runs")


def check_solver_seeds_differ(s: _Subject) -> None:
    """A solver that draws from its Generator gives different runs for different seeds."""
    a = _execute(s, _sphere(s), s.budget, 0)
    b = _execute(s, _sphere(s), s.budget, 1)
    if _run_difference(a, b) is None and _probe(s).drew:
        raise s.error("it draws from its Generator, yet runs with different seeds are identical; "
                      "seed the backend from the Generator passed to _minimize")


def check_solver_infeasible_start(s: _Subject) -> None:
    """It survives a problem that is infeasible on almost all of its box."""
    rec = _execute(s, _narrow(s), s.budget)
    if rec["nfev"] < 1:
        raise s.error(f"it evaluated nothing on {_narrow(s).label}")


def check_solver_improves(s: _Subject) -> None:
    """On the sphere it finishes with a best value below its first evaluation's."""
    rec = _execute(s, _sphere(s), s.budget)
    trace = rec.get("trace") or []
    if not trace or rec.get("fun") is None:
        raise s.error(f"it found no feasible design of {_sphere(s).label}, which is feasible everywhere")
    if not trace[-1][1] < trace[0][1]:
        raise s.error(f"in {rec['nfev']} evaluations of {_sphere(s).label} it never improved on its "
                      f"first evaluation (f = {trace[0][1]!r})")


def check_solver_cheap_import(s: _Subject) -> None:
    """Importing the solver's module in a fresh process imports none of `HEAVY_MODULES`."""
    breach = _fresh_import_breach(s)
    if breach:
        raise s.error(breach)


SOLVER_CHECKS: tuple[Callable[[_Subject], None], ...] = (
    check_solver_attributes, check_solver_default_budget, check_solver_option_defaults,
    check_solver_available, check_solver_warm, check_solver_stops_at_budget,
    check_solver_uses_counted_problem, check_solver_no_global_rng, check_solver_nit, check_solver_small_budget,
    check_solver_reproducible, check_solver_seeds_differ, check_solver_infeasible_start,
    check_solver_improves, check_solver_cheap_import,
)


