"""The plugin author's surface: what a problem, solver or suite plugin is written against.

Everything here is public and documented in docs/plugins.md. It imports numpy and nothing else heavy.
"""

from __future__ import annotations

from .backends import quiet_imports, scratch_cwd
from .compiled import load_kernel, numba_disabled
from .constraints import PENALTY, feasible_start, initial_simplex, lex_better, lex_order, penalty, uniform
from .globalrng import isolated_global_rng
from .params import Param
from .problem import (BestKnown, Evaluation, Objective, ParetoReference, Problem, PublishedDesign, Reference, Variable,
                      box_violation)
from .solver import CountedView, OptimizeResult, Solver
from .study import Study
from .suite import Instance, Suite

__all__ = [
    "Problem", "Variable", "Objective", "ParetoReference", "Evaluation", "BestKnown", "PublishedDesign", "Reference", "box_violation",
    "Solver", "OptimizeResult", "CountedView", "Param", "Suite", "Instance", "Study",
    "load_kernel", "numba_disabled", "isolated_global_rng", "quiet_imports", "scratch_cwd",
    "PENALTY", "penalty", "lex_order", "lex_better", "feasible_start", "uniform", "initial_simplex",
]
