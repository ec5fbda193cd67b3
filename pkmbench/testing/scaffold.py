"""``pkmbench new-plugin``: write a complete, installable plugin package that already runs.

The package registers its problem (and optionally a solver) through the entry points
``pkmbench.problems`` / ``pkmbench.solvers``, exactly as pkmbench registers its
built-ins, and ships a conformance test calling `pkmbench.testing`.
"""

from __future__ import annotations

import importlib.util
import keyword
import re
from dataclasses import dataclass
from pathlib import Path
from string import Template

from ..errors import ConfigError
from ..plugin.registry import problems, shipped_packages, solvers

__all__ = ["new_plugin", "check_plugin_name", "PluginLayout"]

_NAME = re.compile(r"[a-z][a-z0-9]*(?:-[a-z0-9]+)*\Z")
_PACKAGE = re.compile(r"[a-z_][a-z0-9_]*\Z")
# import names the generated package must never shadow
_RESERVED = {"tests", "test", "src"}  # and pkmbench's own packages (`shipped_packages`)


@dataclass(frozen=True)
class PluginLayout:
    """The names of one plugin package to be written."""

    root: Path
    distribution: str
    package: str
    problem: str
    problem_class: str
    solver: str | None
    solver_class: str | None

    def files(self) -> dict[str, str]:
        """Relative path -> text of every file of the package."""
        subs = {"dist": self.distribution, "package": self.package, "problem": self.problem,
                "problem_cls": self.problem_class, "solver": self.solver or "",
                "solver_cls": self.solver_class or "",
                "solver_line": (f"- `src/{self.package}/solver.py`: the solver's `_minimize`.\n"
                                if self.solver else ""),
                "plugins": (f"{self.problem_class}, {self.solver_class}" if self.solver
                            else self.problem_class),
                "solver_import": (f"from {self.package}.solver import {self.solver_class}\n"
                                  if self.solver else "")}
        solver = self.solver is not None
        out = {
            "pyproject.toml": _fill(_PYPROJECT + (_PYPROJECT_SOLVER if solver else "")
                                    + _PYPROJECT_TAIL, subs),
            f"src/{self.package}/__init__.py": _fill(_INIT_SOLVER if solver else _INIT, subs),
            f"src/{self.package}/problem.py": _fill(_PROBLEM, subs),
            "tests/test_conformance.py": _fill(_TESTS + (_TESTS_SOLVER if solver else ""), subs),
            "README.md": _fill(_README + (_README_SOLVER if solver else "") + _README_TAIL, subs),
        }
        if solver:
            out[f"src/{self.package}/solver.py"] = _fill(_SOLVER, subs)
        return out


def _fill(template: str, subs: dict[str, str]) -> str:
    return Template(template).substitute(subs)


def _class_name(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("-"))


def check_plugin_name(name: str, kind: str) -> str:
    """Return ``name`` if it can name a new ``kind`` ("problem" or "solver"), else raise.

    A name is lowercase letters and digits in hyphen-separated words, starting with a
    letter (``my-pkm``), and not already registered by an installed plugin.
    """

    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError(f"--{kind} {name!r} is not accepted; expected lowercase letters and digits "
                          "in hyphen-separated words, starting with a letter (e.g. my-pkm)")
    registry = problems if kind == "problem" else solvers
    if name in registry.names() or name in registry.failures:
        raise ConfigError(f"--{kind} {name!r} is already registered by an installed plugin; "
                          "choose another name")
    return name


def _layout(path: str | Path, problem: str, solver: str | None, package: str | None) -> PluginLayout:
    root = Path(path)
    check_plugin_name(problem, "problem")
    if solver is not None:
        check_plugin_name(solver, "solver")
    if root.exists() and not root.is_dir():
        raise ConfigError(f"PATH {str(root)!r} is a file; expected a new or empty directory")
    if root.is_dir() and any(root.iterdir()):
        raise ConfigError(f"PATH {str(root)!r} is not empty; expected a new or empty directory")
    base = root.resolve().name
    if package is None:
        package = re.sub(r"[-. ]+", "_", base.lower())
        what = f"the package name {package!r} derived from PATH {base!r}"
    else:
        what = f"--package {package!r}"
    if not _PACKAGE.match(package) or keyword.iskeyword(package) or package in _RESERVED | shipped_packages():
        raise ConfigError(f"{what} is not accepted; expected a Python import name of lowercase "
                          "letters, digits and underscores (pass --package NAME)")
    if importlib.util.find_spec(package) is not None:
        raise ConfigError(f"{what} is already importable in this environment; pass --package NAME")
    return PluginLayout(root, package.replace("_", "-"), package, problem, _class_name(problem),
                        solver, None if solver is None else _class_name(solver))


def new_plugin(path: str | Path, problem: str, solver: str | None = None,
               package: str | None = None) -> PluginLayout:
    """Write a plugin package at ``path`` (a new or empty directory).

    Parameters
    ----------
    path : str or Path
        Where to write; its last part names the package unless ``package`` is given
        (``my-plugin`` -> distribution ``my-plugin``, import name ``my_plugin``).
    problem : str
        The registered name of the problem, e.g. ``"my-pkm"``.
    solver : str, optional
        The registered name of a solver skeleton to add.
    package : str, optional
        The import name of the package.

    Returns
    -------
    PluginLayout
        The names used; ``layout.files()`` lists what was written.

    Raises
    ------
    ConfigError
        For a bad or taken name, or a ``path`` that is a file or a non-empty directory.
    """
    layout = _layout(path, problem, solver, package)
    for rel, text in layout.files().items():
        dest = layout.root / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(text, encoding="utf-8")
    return layout


# -- templates ($name is substituted; $$ is a literal dollar) ---------------------------------
_PYPROJECT = '''\
[build-system]
requires = ["setuptools>=64"]
build-backend = "setuptools.build_meta"

[project]
name = "$dist"
version = "0.1.0"
description = "pkmbench plugin: the $problem problem"
readme = "README.md"
requires-python = ">=3.10"
dependencies = ["pkmbench>=0.2", "numpy>=1.24"]

[project.optional-dependencies]
test = ["pytest>=7.4"]

# pkmbench finds plugins through these entry points: NAME = "module:Class"
[project.entry-points."pkmbench.problems"]
$problem = "$package.problem:$problem_cls"
'''

_PYPROJECT_SOLVER = '''
[project.entry-points."pkmbench.solvers"]
$solver = "$package.solver:$solver_cls"
'''

_PYPROJECT_TAIL = '''
[tool.setuptools.packages.find]
where = ["src"]

[tool.pytest.ini_options]
testpaths = ["tests"]
'''

_INIT = '''\
"""pkmbench plugin: the $problem problem (registered in pyproject.toml)."""

from .problem import $problem_cls

__all__ = ["$problem_cls"]
'''

_INIT_SOLVER = '''\
"""pkmbench plugin: the $problem problem and the $solver solver (registered in pyproject.toml)."""

from .problem import $problem_cls
from .solver import $solver_cls

__all__ = ["$problem_cls", "$solver_cls"]
'''

_PROBLEM = '''\
"""The $problem problem.

TODO: what is designed, what is minimized, what makes a design infeasible, and the source.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from pkmbench import Param, Problem, Variable

__all__ = ["$problem_cls"]


class $problem_cls(Problem):
    """TODO: the model in one paragraph.

    The skeleton (replace it): minimize ``load (a^2 + b^2)`` subject to ``a b >= 1`` over
    ``[0.5, 3]^2``. Its optimum is ``2 load`` at ``a = b = 1``. An infeasible design has
    ``f = inf`` and the violation ``1 - a b > 0``.
    """

    name: ClassVar[str] = "$problem"
    description: ClassVar[str] = "TODO one line; 2 variables; infeasible: f=inf, violation>0"
    parameters: ClassVar[dict[str, Param]] = {
        "load": Param(1.0, float, 0.0, open_low=True, doc="scales the objective"),
    }
    #: evaluations per run when solvers are compared at equal budgets
    default_budget: ClassVar[int | None] = 2000
    #: diagnostics worth a column in grid tables
    report_keys: ClassVar[tuple[str, ...]] = ("margin",)

    def _variables(self) -> list[Variable]:
        return [Variable("a", 0.5, 3.0), Variable("b", 0.5, 3.0)]

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # X is (n, 2), finite and inside the box; compute on whole columns, no loop over designs
        a, b = X[:, 0], X[:, 1]
        violation = np.maximum(1.0 - a * b, 0.0)  # >= 0, and 0 exactly when feasible
        f = np.where(violation > 0.0, np.inf, self.params["load"] * (a ** 2 + b ** 2))
        return f, violation

    def _diagnostics(self, X: np.ndarray) -> dict[str, np.ndarray]:
        return {"margin": X[:, 0] * X[:, 1] - 1.0}  # arrays of shape (n,) or (n, k)

    def best_known(self):
        # Unknown here. When it is known, return pkmbench.BestKnown(f=..., x=(...), how="...",
        # exact=...), with x a feasible design that evaluates to f within 1e-8 max(1, |f|);
        # for the skeleton: BestKnown(2 * self.params["load"], (1.0, 1.0), "closed form", True).
        return None
'''

_SOLVER = '''\
"""The $solver solver."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from pkmbench import Param, Solver
from pkmbench.plugin import uniform

__all__ = ["$solver_cls"]


class $solver_cls(Solver):
    """TODO: the method in one paragraph. The skeleton: uniform random search in batches."""

    name: ClassVar[str] = "$solver"
    description: ClassVar[str] = "TODO one line; infeasible: never best (only feasible designs count)"
    options: ClassVar[dict[str, Param]] = {
        "batch": Param(50, int, 1, doc="designs evaluated as one population"),
    }
    default_budget: ClassVar[int | None] = 1000
    #: import names of the backend library, imported inside _minimize (none here)
    requires: ClassVar[tuple[str, ...]] = ()

    def _minimize(self, problem: Any, budget: int | None, rng: np.random.Generator) -> dict[str, Any]:
        # problem is the runner's counted problem: it counts, traces the best feasible design
        # and raises BudgetExhausted at the budget (let it propagate). Draw only from rng.
        limit = budget if budget is not None else type(self).default_budget
        nit = 0
        while problem.nfev < limit:
            n = int(min(self.options["batch"], limit - problem.nfev))
            problem.evaluate(uniform(problem, rng, n))
            nit += 1
        return {"nit": nit, "message": f"{problem.nfev} designs drawn"}
'''

_TESTS = '''\
"""The plugin against pkmbench's contracts (pkmbench.testing), and its own values."""

from __future__ import annotations

import numpy as np

import pkmbench
from pkmbench.testing import parametrize_with_checks

from $package.problem import $problem_cls
$solver_import

# one test case per conformance check (the same checks as `pkmbench check`); a check your plugin
# cannot pass yet can be marked as an expected failure: xfail={"check_name": "the reason"}
@parametrize_with_checks([$plugins], budget=100)  # budget: evaluations per solver run (keep it small)
def test_conformance(check):
    check()


def test_problem_is_registered():
    assert isinstance(pkmbench.get_problem("$problem"), $problem_cls)


def test_problem_values():
    # hand-worked (replace with values of your model): with load 3, f(1, 1) = 3 (1 + 1) = 6;
    # (0.5, 0.5) misses a b >= 1 by 1 - 0.25 = 0.75
    ev = $problem_cls(load=3.0).evaluate([[1.0, 1.0], [0.5, 0.5]])
    assert ev.f[0] == 6.0 and ev.violation[0] == 0.0
    assert ev.f[1] == np.inf and ev.violation[1] == 0.75
'''

_TESTS_SOLVER = '''

def test_solver_is_registered():
    assert isinstance(pkmbench.get_solver("$solver"), $solver_cls)


def test_solver_on_the_problem():
    res = pkmbench.minimize($problem_cls(), $solver_cls(), 500)
    assert res.nfev == 500 and res.feasible
    # the optimum is 2; a uniform draw has f < 3 with probability 0.048, so 500 all miss
    # with probability 2e-11
    assert 2.0 <= res.fun < 3.0
'''

_README = '''\
# $dist

A [pkmbench](https://pypi.org/project/pkmbench/) plugin: the problem `$problem`'''

_README_SOLVER = ''' and the solver `$solver`'''

_README_TAIL = '''.

TODO: what the problem models, where it comes from, how infeasible designs are scored.

## Install and use

```
pip install -e ".[test]"
pkmbench list
pkmbench check $problem
pkmbench run --problem $problem --solvers all --seeds 10
python -m pytest
```

`pip install -e ".[test]"` installs the package with its test extra (pytest), `pkmbench list`
shows the plugin, `pkmbench check` runs the conformance checks of `pkmbench.testing` (one
line each), `pkmbench run` benchmarks solvers on the problem, and `python -m pytest` runs
this package's tests. The plugin's whole interface is described on one page, pkmbench's
`docs/plugins.md`.

## Layout

- `pyproject.toml`: the entry points `pkmbench.problems` (and `pkmbench.solvers`) that register the plugin.
- `src/$package/problem.py`: the problem: `_variables`, `_evaluate` (vectorized), `_diagnostics`,
  `best_known`, `default_budget`, `report_keys`.
$solver_line- `tests/test_conformance.py`: `pkmbench.testing.parametrize_with_checks` (one case per
  check), and hand-worked values of the model.
'''
