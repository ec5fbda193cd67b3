"""The Solver interface and the scipy-like result it returns."""

from __future__ import annotations

import importlib.util
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from . import params as _params
from .params import Param

if TYPE_CHECKING:
    from .problem import Evaluation, Variable

__all__ = ["CountedView", "OptimizeResult", "Solver"]


@runtime_checkable
class CountedView(Protocol):
    """What a solver's hook receives: the runner's counted problem, read-only.

    The runner's `pkmbench.run.counting.CountedProblem` implements it; this protocol is the
    author's side of that contract, so the plugin surface does not depend on the runner.
    """

    @property
    def name(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def lower(self) -> np.ndarray: ...
    @property
    def upper(self) -> np.ndarray: ...
    @property
    def variables(self) -> tuple[Variable, ...]: ...
    @property
    def n_obj(self) -> int: ...
    @property
    def constraint_names(self) -> tuple[str, ...]: ...
    @property
    def has_constraints(self) -> bool: ...
    @property
    def has_pointwise(self) -> bool: ...
    @property
    def budget(self) -> int | None: ...
    @property
    def nfev(self) -> int: ...
    @property
    def remaining(self) -> float: ...
    @property
    def fun(self) -> float: ...
    @property
    def x(self) -> np.ndarray | None: ...
    @property
    def trace(self) -> list[list[float]]: ...

    def evaluate(self, X: Any, *, constraints: bool = False, pointwise: bool = False) -> Evaluation: ...


class OptimizeResult(dict):
    """A dict with attribute access, read like `scipy.optimize.OptimizeResult`.

    Fields: ``x``, ``fun``, ``nfev``, ``nit``, ``success``, ``status``, ``message``,
    plus ``history`` (the best-so-far feasible trace, ``[[nfev, f], ...]``),
    ``feasible``, ``stop_reason`` and ``violation``. As in scipy, ``success`` means the
    solver stopped by its own termination test with a feasible design; a run stopped at
    the evaluation budget is not a success (``status`` 1), a failed run has ``status``
    -1 (scipy's convention for an error), a converged one 0.
    """

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError as e:
            raise AttributeError(name) from e

    __setattr__ = dict.__setitem__  # type: ignore[assignment]
    __delattr__ = dict.__delitem__  # type: ignore[assignment]

    def __repr__(self) -> str:
        if not self:
            return f"{type(self).__name__}()"
        width = max(map(len, self)) + 1
        return "\n".join(f"{k:>{width}}: {v!r}" for k, v in self.items())

    def __dir__(self) -> list[str]:
        return list(self.keys())


class Solver:
    """Base class of an optimizer.

    Subclasses set ``name``, ``description`` (one line, saying how the solver
    treats infeasible designs), ``options`` and optionally ``default_budget``
    (the evaluation budget used when the user gives none; ``None`` means the
    solver's own termination is enough) and ``requires`` (import names of the
    backend, imported inside ``_minimize`` or ``warm``, never at module level).
    They fill one hook, ``_minimize(problem, budget, rng)``, which returns a dict
    with at least ``nit`` and ``message``.

    The problem a solver sees is the runner's counted wrapper: it counts,
    traces and enforces the budget, so the hook never has to. Every run has a
    process of its own (see `pkmbench.run.executors`): a backend may use
    process-global state (the global numpy RNG aside, which the checks refuse).
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    options: ClassVar[dict[str, Param]] = {}
    default_budget: ClassVar[int | None] = None
    requires: ClassVar[tuple[str, ...]] = ()
    #: whether the solver handles problems with several objectives (``problem.n_obj >= 2``: then
    #: ``evaluate`` returns F of shape (n, n_obj)); single-objective solvers are refused there
    multiobjective: ClassVar[bool] = False
    #: whether it handles one objective (False: a method that needs several, e.g. a decomposition)
    singleobjective: ClassVar[bool] = True
    #: the solver's preferred style in pkmbench's figures, so it keeps its colour in every report:
    #: a slot of the Okabe-Ito palette (colour index 0-7, plus 8 x the line-style index 0-3); the
    #: plan stores it in the results directory's manifest. ``None``: a colour chosen by a hash of
    #: the name. Two solvers of one report that want the same slot: the one sorted later moves.
    style_slot: ClassVar[int | None] = None

    def __init__(self, **options: Any) -> None:
        self.options = _params.resolve(type(self).options, options, f"solver {self.name!r}")

    @classmethod
    def available(cls) -> bool:
        """Whether the backend libraries of this solver can be imported."""
        return not cls.missing_backends()

    @classmethod
    def missing_backends(cls) -> list[str]:
        """The names of ``requires`` that cannot be imported here, in their order."""
        def found(mod: str) -> bool:
            try:
                return importlib.util.find_spec(mod) is not None
            except (ImportError, ValueError):  # a dotted name whose parent package is missing
                return False

        return [mod for mod in cls.requires if not found(mod)]

    def _minimize(
        self, problem: CountedView, budget: int | None, rng: np.random.Generator
    ) -> dict[str, Any]:
        """The hook: minimize ``problem`` through its ``evaluate``; return ``{"nit": ..., "message": ...}``.

        Parameters
        ----------
        problem : CountedView
            The runner's counted problem (read-only): ``evaluate(X, constraints=False,
            pointwise=False)`` takes an ``(n, d)`` population or one ``(d,)`` design and returns
            an `Evaluation` (``f``, ``violation``, ``feasible``; ``G`` and ``values`` when asked
            for and ``has_constraints`` / ``has_pointwise``); ``lower``, ``upper``, ``dim``,
            ``variables``, ``constraint_names``; and what it has counted: ``budget``, ``nfev``,
            ``remaining``, ``fun``, ``x`` and ``trace`` (copies). Designs outside the box are
            evaluated (infeasible) and paid for.
        budget : int or None
            The run's evaluation budget, also ``problem.budget``. ``None`` when neither the user,
            the problem's nor the solver's ``default_budget`` gives one (``pkmbench.minimize(p,
            s)`` with no defaults): then ``problem.remaining`` is ``inf`` and the solver's own
            termination must end the run.
        rng : numpy.random.Generator
            The run's only source of randomness (seed a backend from it; never ``np.random``).

        Returns
        -------
        dict
            ``nit`` (a finite integer >= 0: iterations as the method counts them) and ``message``.
            The record's ``x``, ``fun``, ``nfev`` and trace come from the counted problem, never
            from this dict; a ``fun`` better than any design evaluated, or an ``nfev`` other than
            the count, fails the run.

        Raises
        ------
        BudgetExhausted
            Raised by ``problem.evaluate`` when the budget is used up: let it propagate (it is a
            `BaseException`, so ``except Exception`` does not catch it). The run then ends with
            stop reason ``budget``.
        """
        raise NotImplementedError

    def warm(self) -> None:
        """Pay one-time costs (compiling a kernel, importing the backend) before any run is timed.

        The default does nothing. The executors call it once per process and variant before
        forking runs, as `Problem.warm`, so that no run's timing includes a compilation. It runs
        outside a run's isolation: keep it to imports and compilations, and let it raise nothing
        (``check_solver_warm``).
        """

    def minimize(
        self, problem: CountedView, budget: int | None, rng: np.random.Generator
    ) -> dict[str, Any]:
        """Minimize ``problem`` with at most ``budget`` evaluations, drawing only from ``rng``."""
        return self._minimize(problem, budget, rng)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.options.items())
        return f"{type(self).__name__}({args})"
