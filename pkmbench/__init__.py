"""pkmbench: benchmarking optimizers on parallel-kinematic-machine design problems.

Importing pkmbench is cheap: it imports nothing heavy (not even numpy) until a name is used;
then the plugin surface, never the plugins or their backends, matplotlib or pandas until they
are asked for.

The package is laid out along the data path; each folder has a small public surface:

``pkmbench.plugin``    what a plugin author writes against (Problem, Solver, Suite, ...)
``pkmbench.testing``   conformance checks of plugins, and the plugin scaffold
``pkmbench.run``       planning, counting, execution and reuse of runs
``pkmbench.data``      the record schema, the results store, the frame, export
``pkmbench.analysis``  statistics of stored records (COCO / IOHprofiler terms)
``pkmbench.report``    tables, figures, HTML and LaTeX
``pkmbench.cli``       the ``pkmbench`` command
``pkmbench.api``       `minimize`, `benchmark`, `load`
"""

from __future__ import annotations

import os as _os
import sys as _sys
from typing import TYPE_CHECKING

if not hasattr(_os, "fork") or _sys.platform == "win32":  # pragma: no cover
    raise ImportError("pkmbench runs on POSIX systems only (Linux, macOS): it isolates runs in "
                      f"forked processes and locks results with fcntl; this is {_sys.platform}")

from ._version import __version__
from .errors import BudgetExhausted, ConfigError, ContractError, PkmbenchError, StoreError, UnknownNameError

__all__ = [
    "__version__", "get_problem", "get_solver", "get_suite", "problems", "solvers", "suites",
    "minimize", "benchmark", "load",
    "Problem", "Variable", "Objective", "ParetoReference", "Evaluation", "BestKnown", "Reference", "PublishedDesign",
    "Solver", "OptimizeResult", "Param", "Instance", "Suite", "Study",
    "PkmbenchError", "ConfigError", "UnknownNameError", "BudgetExhausted", "ContractError",
    "StoreError",
]

#: name -> the submodule that defines it; imported at first use (PEP 562), so that ``import
#: pkmbench`` imports no numpy: the console script sizes the BLAS pools before numpy loads
_LAZY = {
    **{n: ".plugin" for n in ("BestKnown", "Evaluation", "Instance", "Objective", "OptimizeResult", "Param",
                              "ParetoReference", "Problem", "PublishedDesign", "Reference", "Solver", "Study",
                              "Suite", "Variable")},
    **{n: ".plugin.registry" for n in ("get_problem", "get_solver", "problems", "solvers")},
    **{n: ".plugin.suite" for n in ("get_suite", "suites")},
    **{n: ".api" for n in ("minimize", "benchmark", "load", "FunctionProblem")},
}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from .api import FunctionProblem, benchmark, load, minimize
    from .plugin import (BestKnown, Evaluation, Instance, Objective, OptimizeResult, Param, ParetoReference,
                         Problem, PublishedDesign, Reference, Solver, Study, Suite, Variable)
    from .plugin.registry import get_problem, get_solver, problems, solvers
    from .plugin.suite import get_suite, suites


def __getattr__(name: str):  # PEP 562
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module 'pkmbench' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(where, __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
