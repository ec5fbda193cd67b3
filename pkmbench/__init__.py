"""pkmbench: benchmarking optimizers on parallel-kinematic-machine design problems.

Importing pkmbench is cheap: it imports numpy and nothing of the plugins or their
backends (pymoo, nevergrad, pyswarms, matplotlib) until they are asked for.
"""

from __future__ import annotations

from typing import Any

from .errors import BudgetExhausted, ConfigError, PkmbenchError, UnknownNameError
from .params import Param
from .problem import Evaluation, Problem, Variable
from .solver import OptimizeResult, Solver

__version__ = "0.1.0"

__all__ = [
    "__version__", "get_problem", "get_solver", "problems", "solvers", "minimize",
    "Problem", "Variable", "Evaluation", "Solver", "OptimizeResult", "Param",
    "PkmbenchError", "ConfigError", "UnknownNameError", "BudgetExhausted",
]

from .registry import problems, solvers  # noqa: E402


def get_problem(name: str, **params: Any) -> Problem:
    """Instantiate the problem registered as ``name`` with validated ``params``."""
    return problems.get(name)(**params)


def get_solver(name: str, **options: Any) -> Solver:
    """Instantiate the solver registered as ``name`` with validated ``options``."""
    return solvers.get(name)(**options)


def minimize(problem: Problem | str, solver: Solver | str, budget: int | None = None,
             seed: int = 0) -> OptimizeResult:
    """Run one solver on one problem through the runner's counted wrapper.

    A convenience for scripts and notebooks; ``pkmbench run`` is the same thing at scale.
    Returns an `OptimizeResult` with ``x``, ``fun``, ``nfev``, ``nit``, ``success``,
    ``status``, ``message`` and ``history``.
    """
    from .runner import RunSpec, execute

    p = get_problem(problem) if isinstance(problem, str) else problem
    s = get_solver(solver) if isinstance(solver, str) else solver
    if budget is None:
        budget = type(s).default_budget
    spec = RunSpec(p.name, dict(p.params), s.name, dict(s.options), 0, seed, budget)
    rec = execute(spec, problem=p, solver=s)
    import numpy as np

    return OptimizeResult(
        x=None if rec["x"] is None else np.array(rec["x"]),
        fun=np.inf if rec["fun"] is None else rec["fun"],
        nfev=rec["nfev"], nit=rec["nit"], success=rec["status"] == "ok" and rec["feasible"],
        status=0 if rec["status"] == "ok" else 1, message=rec["message"],
        feasible=rec["feasible"], history=rec["trace"],
    )
