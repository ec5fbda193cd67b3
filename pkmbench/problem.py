"""The Problem interface: a population of designs in, objective values and violations out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from . import params as _params
from .errors import ConfigError
from .params import Param

__all__ = ["Variable", "Evaluation", "Problem"]


@dataclass(frozen=True)
class Variable:
    """One design variable: its name, unit and box bounds."""

    name: str
    lower: float
    upper: float
    unit: str = ""


@dataclass(frozen=True)
class Evaluation:
    """What `Problem.evaluate` returns for a population of ``n`` designs.

    Attributes
    ----------
    f : ndarray, shape (n,)
        Objective values; ``+inf`` exactly where the design is infeasible.
    violation : ndarray, shape (n,)
        Constraint violation, ``>= 0``, equal to 0 exactly when the design is feasible.
    """

    f: np.ndarray
    violation: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        return self.violation == 0.0

    def __len__(self) -> int:
        return len(self.f)


class Problem:
    """Base class of a minimization problem over a box.

    Subclasses set the class attributes ``name``, ``description`` and ``parameters``
    and fill two hooks: ``_variables()`` (the design variables, may depend on
    ``self.params``) and ``_evaluate(X)`` (returns ``(f, violation)`` for an ``(n, d)``
    array). ``_diagnostics(X)`` and ``reference_results()`` are optional.
    ``evaluate`` does the bookkeeping: shape promotion and checks, and it
    enforces ``f = inf`` wherever the violation is positive.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    parameters: ClassVar[dict[str, Param]] = {}
    #: best value known for the default parameters, if any (``None``: unknown)
    best_known: ClassVar[float | None] = None
    #: diagnostics keys worth a column in sweep tables
    report_keys: ClassVar[tuple[str, ...]] = ()

    def __init__(self, **params: Any) -> None:
        self.params = _params.resolve(type(self).parameters, params, f"problem {self.name!r}")
        self.variables: tuple[Variable, ...] = tuple(self._variables())
        self.lower = np.array([v.lower for v in self.variables], dtype=float)
        self.upper = np.array([v.upper for v in self.variables], dtype=float)

    # -- hooks -------------------------------------------------------------
    def _variables(self) -> list[Variable]:
        raise NotImplementedError

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _diagnostics(self, X: np.ndarray) -> dict[str, np.ndarray]:
        return {}

    def reference_results(self) -> dict[str, Any] | None:
        """Published results for these parameters, to show beside measured ones."""
        return None

    # -- public API --------------------------------------------------------
    @property
    def dim(self) -> int:
        return len(self.variables)

    def as_population(self, X: Any) -> np.ndarray:
        """Return ``X`` as a float ``(n, d)`` array, promoting a single ``(d,)`` design."""
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.dim:
            names = ", ".join(v.name for v in self.variables)
            got = X.shape[-1] if X.ndim >= 1 else 0
            raise ConfigError(
                f"problem {self.name!r}: a design has {self.dim} values ({names}), got {got}"
            )
        return X

    def evaluate(self, X: Any) -> Evaluation:
        """Evaluate a population.

        Parameters
        ----------
        X : array_like, shape (n, d) or (d,)

        Returns
        -------
        Evaluation
            ``f`` and ``violation``, each of shape ``(n,)``.
        """
        X = self.as_population(X)
        if len(X) == 0:
            return Evaluation(np.empty(0), np.empty(0))
        f, v = self._evaluate(X)
        f = np.asarray(f, dtype=float).reshape(len(X))
        v = np.asarray(v, dtype=float).reshape(len(X))
        v = np.where(np.isnan(v) | np.isnan(f), np.maximum(np.nan_to_num(v, nan=1.0), 1.0), v)
        f = np.where(v > 0.0, np.inf, f)
        return Evaluation(f, v)

    def diagnostics(self, x: Any) -> dict[str, Any]:
        """Objective, feasibility and the problem's own diagnostics for one design."""
        X = self.as_population(x)[:1]
        ev = self.evaluate(X)
        out: dict[str, Any] = {
            "x": X[0].tolist(),
            "fun": float(ev.f[0]),
            "feasible": bool(ev.feasible[0]),
            "violation": float(ev.violation[0]),
        }
        for key, val in self._diagnostics(X).items():
            arr = np.asarray(val)[0]
            out[key] = arr.tolist() if arr.ndim else float(arr)
        return out

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "params": dict(self.params),
            "variables": [
                {"name": v.name, "lower": v.lower, "upper": v.upper, "unit": v.unit}
                for v in self.variables
            ],
        }

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"
