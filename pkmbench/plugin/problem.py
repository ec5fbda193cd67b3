"""The Problem interface: a population of designs in, objective values and violations out.

`Problem.evaluate` is the contract's boundary: the box is part of feasibility there
(a design outside ``[lower, upper]`` never reaches the plugin's model), and whatever the
plugin returns is checked before anyone sees it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from . import params as _params
from ..errors import ConfigError, ContractError
from .params import Param

__all__ = ["Variable", "Objective", "ParetoReference", "Evaluation", "Problem", "BestKnown", "PublishedDesign", "Reference",
           "box_violation"]

#: cap of one coordinate's normalized distance outside the box (keeps the violation finite)
BOX_CAP = 1e6


@dataclass(frozen=True)
class Variable:
    """One design variable: its name, unit, box bounds and LaTeX form for table headers."""

    name: str
    lower: float
    upper: float
    unit: str = ""
    tex: str = ""


@dataclass(frozen=True)
class Objective:
    """One objective of a multi-objective problem: its name, unit and LaTeX form (all minimised)."""

    name: str
    unit: str = ""
    tex: str = ""


@dataclass(frozen=True)
class ParetoReference:
    """What is known of a multi-objective instance's Pareto front, as COCO's bbob-biobj uses it.

    Attributes
    ----------
    ideal, nadir : tuple of float
        The ideal and nadir points: each objective is normalised to ``(F - ideal) / (nadir - ideal)``,
        and the region of interest is the box between them.
    points : tuple of tuples
        The reference set (non-dominated objective vectors, e.g. the union of long runs of several
        solvers polished by an epsilon-constraint method); its archive indicator is the reference
        value, so a run's indicator difference is 0 when it matches the reference set.
    how : str
        One line saying how the reference set was built.
    """

    ideal: tuple[float, ...]
    nadir: tuple[float, ...]
    points: tuple[tuple[float, ...], ...] = ()
    how: str = ""


@dataclass(frozen=True)
class BestKnown:
    """The best value known for a problem's parameters, and a feasible design that shows it.

    Attributes
    ----------
    f : float
        The best-known value: a closed-form optimum or a numerically certified one.
    x : tuple of float or None
        A feasible witness design at full precision: ``evaluate(x)`` is feasible and
        within ``1e-8 * max(1, |f|)`` of ``f`` (an optimum on the boundary of the feasible
        set may only be approached from inside, so ``f(x)`` may sit just above ``f``).
    how : str
        One line saying how it is known.
    exact : bool
        Whether ``f`` is a proven or closed-form optimum rather than the best found.
    """

    f: float
    x: tuple[float, ...] | None = None
    how: str = ""
    exact: bool = False


@dataclass(frozen=True)
class PublishedDesign:
    """A design as a source printed it, with the value the source printed."""

    label: str
    x: tuple[float, ...]
    f: float


@dataclass(frozen=True)
class Reference:
    """A source's published results, printed beside the measured ones by the reports.

    Attributes
    ----------
    source : str
        Who published them, e.g. ``"Author and Author (year)"``.
    digits : int
        Decimals the source prints (agreement is judged at that precision).
    summary : mapping
        Solver name (as registered here) -> statistic -> value; statistics among
        ``best``, ``worst``, ``mean``, ``median``, ``std``, ``total_time_min``.
    designs : tuple of PublishedDesign
        Designs the source printed; the report re-evaluates them exactly.
    titles : mapping
        The source's name of each core table: keys ``summary``, ``runs``, ``grid``,
        ``designs``; e.g. ``{"summary": "Table 5"}``.
    caption, remark : str
        A caption for the comparison table and a remark printed under it.
    """

    source: str
    digits: int = 4
    summary: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    designs: tuple[PublishedDesign, ...] = ()
    titles: Mapping[str, str] = field(default_factory=dict)
    caption: str = ""
    remark: str = ""


@dataclass(frozen=True)
class Evaluation:
    """What `Problem.evaluate` returns for a population of ``n`` designs.

    Attributes
    ----------
    f : ndarray, shape (n,), or (n, n_obj) for a multi-objective problem
        Objective values; ``+inf`` exactly where the design is infeasible (the whole row).
    violation : ndarray, shape (n,)
        Constraint violation, finite and ``>= 0``, equal to 0 exactly when the design is
        feasible. For a design outside the box it includes the box distance.
    """

    f: np.ndarray
    violation: np.ndarray
    #: the signed constraints ``g <= 0``, shape (n, k), when asked for (``evaluate(X, constraints=True)``)
    G: np.ndarray | None = None
    #: the per-point objective values of a minimax problem, shape (n, m), when asked for
    values: np.ndarray | None = None

    @property
    def feasible(self) -> np.ndarray:
        return self.violation == 0.0

    def __len__(self) -> int:
        return len(self.f)


_FLOAT = np.dtype(float)
_min, _max, _cnz, _isfinite_a = np.minimum.reduce, np.maximum.reduce, np.count_nonzero, np.isfinite
_new = object.__new__
#: largest population (designs x variables) whose box check uses bounds tiled to its shape
_TILE_MAX = 1 << 12  # 4,096 cells: at most 64 KiB of tiled bounds kept with the problem


def _fast_valid(out: Any, n: int) -> bool:
    """Whether ``_evaluate``'s ``out`` for ``n`` designs meets the contract as it is, in a few
    reductions: the one fast path of `Problem.evaluate` and `Problem._checked_output`.

    True only for a tuple of two float64 arrays of shape ``(n,)`` with the violation finite and
    ``>= 0``, f never -inf or NaN, and f = +inf exactly where the violation is > 0. False sends
    ``out`` through the full checks, which coerce it (lists, a column (n, 1)), credit NaN as
    infeasible, or raise the breach; so any True here must equal what they would accept as is.
    """
    if type(out) is not tuple or len(out) != 2:
        return False
    f, v = out
    if not (type(f) is np.ndarray and type(v) is np.ndarray and f.dtype is _FLOAT and v.dtype is _FLOAT
            and f.shape == (n,) and v.shape == (n,)):
        return False
    if not _cnz(v):  # every design feasible (NaN is nonzero): is every f finite?
        return _cnz(_isfinite_a(f)) == n
    # violation >= 0 (NaN fails min >= 0) and finite, f neither -inf nor NaN (a NaN minimum fails),
    # and f = +inf exactly where infeasible
    return bool(_min(v) >= 0.0 and _max(v) < np.inf and _min(f) > -np.inf
                and not _cnz((f == np.inf) != (v > 0.0)))


def _evaluation(f: np.ndarray, v: np.ndarray) -> Evaluation:
    """``Evaluation(f, v)`` without the frozen dataclass's per-field ``object.__setattr__`` (the
    hot path builds one per call; ``G`` and ``values`` keep their class defaults, None)."""
    ev = _new(Evaluation)
    d = ev.__dict__
    d["f"] = f
    d["violation"] = v
    return ev


def box_violation(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Normalized distance of each design outside the box, summed over coordinates.

    A coordinate's term is its distance outside ``[lower, upper]`` divided by the
    width of the box in that coordinate, capped at `BOX_CAP`; a NaN coordinate counts
    1. Zero exactly for the designs inside the box (bounds included).
    """
    width = np.where(upper > lower, upper - lower, 1.0)
    with np.errstate(invalid="ignore"):
        out = np.maximum(lower - X, 0.0) + np.maximum(X - upper, 0.0)
    out = np.where(np.isnan(X), width, out)
    return np.minimum(out / width, BOX_CAP).sum(axis=1)


class Problem:
    """Base class of a minimization problem over a box.

    Subclasses set the class attributes ``name``, ``description`` and ``parameters``
    and fill two hooks: ``_variables()`` (the design variables, may depend on
    ``self.params``) and ``_evaluate(X)`` (returns ``(f, violation)`` for an ``(n, d)``
    array of finite designs inside the box). Optional hooks: ``_diagnostics(X)``,
    ``best_known()``, ``reference()``, and the class attributes ``default_budget``,
    ``report_keys`` and ``studies``.

    ``evaluate`` does the bookkeeping. A design outside the box (or with a NaN) never
    reaches ``_evaluate``: its projection onto the box does, and the design gets
    ``f = inf`` and that projection's violation plus its normalized box distance. What
    ``_evaluate`` returns is checked (shapes, violation finite and ``>= 0``, ``f``
    finite where feasible; NaN counts as infeasible) and a breach raises `ContractError`
    naming the plugin; so does a finite ``f`` where the violation is positive (it must be ``+inf``).
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    parameters: ClassVar[dict[str, Param]] = {}
    #: evaluations per run when solvers are compared at equal budgets (None: not declared); a
    #: problem whose dimension depends on its parameters may set it per instance in ``__init__``
    default_budget: int | None = None
    #: the number of objectives; with 2 or more, `_evaluate` returns F of shape (n, n_obj) and
    #: ``objectives`` names them (and `pareto_reference` says what is known of the front)
    n_obj: int = 1
    objectives: tuple[Objective, ...] = ()
    #: names of the signed inequality constraints of `_constraints` (``g <= 0`` satisfied); empty
    #: when the problem gives only the summed violation (may be set per instance in ``__init__``)
    constraint_names: tuple[str, ...] = ()
    #: diagnostics keys worth a column in grid tables
    report_keys: ClassVar[tuple[str, ...]] = ()
    #: the problem's own analyses, run by ``pkmbench study`` (name -> `pkmbench.study.Study`)
    studies: ClassVar[dict[str, Any]] = {}
    # (private) the box tiled to the last population's shape, see _tile_box
    _tiled_box = None

    def __init__(self, **params: Any) -> None:
        self.params = _params.resolve(type(self).parameters, params, f"problem {self.name!r}")
        self.variables: tuple[Variable, ...] = tuple(self._variables())
        self.lower = np.array([v.lower for v in self.variables], dtype=float)
        self.upper = np.array([v.upper for v in self.variables], dtype=float)
        if not self.variables or not (np.isfinite(self.lower).all() and np.isfinite(self.upper).all()
                                      and (self.lower < self.upper).all()):
            raise self._breach("its variables need finite bounds with lower < upper (a fixed quantity "
                               "is a parameter), got "
                               + ", ".join(f"{v.name} in [{v.lower}, {v.upper}]" for v in self.variables))
        if isinstance(self.n_obj, bool) or not isinstance(self.n_obj, int) or self.n_obj < 1 or (
                self.objectives and len(self.objectives) != self.n_obj):
            raise self._breach(f"n_obj must be a positive integer and objectives name each of them, got "
                               f"n_obj={self.n_obj!r} with {len(self.objectives)} objectives")
        #: designs that reached this problem's evaluate (the runner checks it against its count)
        self.evaluated = 0
        self.lower.flags.writeable = False
        self.upper.flags.writeable = False

    # -- hooks -------------------------------------------------------------
    def _variables(self) -> list[Variable]:
        raise NotImplementedError

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _diagnostics(self, X: np.ndarray) -> dict[str, np.ndarray]:
        return {}

    def _constraints(self, X: np.ndarray) -> np.ndarray:
        """Optional: the signed constraints ``G`` (n, k) of designs inside the box, ``g <= 0`` satisfied.

        Smooth where the model is, finite everywhere in the box, named by ``constraint_names``;
        `_violation_of` of it equals the violation `_evaluate` returns, bit for bit.
        """
        raise NotImplementedError

    def _violation_of(self, G: np.ndarray) -> np.ndarray:
        """The violation the problem's spec builds from ``G``: by default the sum of its positive parts."""
        return np.maximum(G, 0.0).sum(axis=1)

    def _pointwise(self, X: np.ndarray) -> np.ndarray:
        """Optional, for an objective that is a maximum over points: the values (n, m) whose row
        maximum is ``f`` wherever the design is feasible (the epigraph form's constraints)."""
        raise NotImplementedError

    @property
    def has_constraints(self) -> bool:
        """Whether the problem gives its constraint vector (`_constraints`)."""
        return type(self)._constraints is not Problem._constraints

    @property
    def has_pointwise(self) -> bool:
        """Whether the problem gives per-point objective values (`_pointwise`)."""
        return type(self)._pointwise is not Problem._pointwise

    def best_known(self) -> BestKnown | None:
        """The best value known for these parameters (``None``: unknown)."""
        return None

    def pareto_reference(self) -> ParetoReference | None:
        """For a multi-objective problem: its ideal and nadir points and reference set (``None``: unknown)."""
        return None

    def reference(self) -> Reference | None:
        """A source's published results for these parameters, to print beside measured ones."""
        return None

    def warm(self) -> None:
        """Pay one-time costs (compiling a kernel, filling caches) before any run is timed.

        The runner calls it once per process before forking runs, so that no run's
        timing includes a compilation. The default evaluates the box's centre once.
        """
        self.evaluate(0.5 * (self.lower + self.upper))

    # -- public API --------------------------------------------------------
    @property
    def dim(self) -> int:
        return len(self.variables)

    def as_population(self, X: Any) -> np.ndarray:
        """Return ``X`` as a float ``(n, d)`` array, promoting a single ``(d,)`` design."""
        try:
            X = np.asarray(X, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"problem {self.name!r}: a design must be numbers, "
                              f"got {type(X).__name__}") from None
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.dim:
            names = ", ".join(v.name for v in self.variables)
            got = X.shape[-1] if X.ndim >= 1 else 0
            raise ConfigError(
                f"problem {self.name!r}: a design has {self.dim} values ({names}), got {got}"
            )
        return X

    def evaluate(self, X: Any, *, constraints: bool = False, pointwise: bool = False) -> Evaluation:
        """Evaluate a population.

        Parameters
        ----------
        X : array_like, shape (n, d) or (d,)
        constraints, pointwise : bool
            Also return the constraint vector ``G`` (n, k) and the per-point values (n, m) of
            the problems that give them (`has_constraints`, `has_pointwise`); for a design
            outside the box, those of its projection onto the box.

        Returns
        -------
        Evaluation
            ``f`` and ``violation``, each of shape ``(n,)``; ``G`` and ``values`` when asked for.

        Raises
        ------
        ContractError
            When the plugin's ``_evaluate`` returns something that breaks the contract.
        """
        lower = self.lower
        if not (type(X) is np.ndarray and X.dtype is _FLOAT and X.ndim == 2 and X.shape[1] == len(lower)):
            X = self.as_population(X)  # converts a design or a list, or raises naming the variables
        n = len(X)
        if n == 0:
            return Evaluation(np.empty((0, self.n_obj)) if self.n_obj > 1 else np.empty(0), np.empty(0))
        self.evaluated += n
        # the box check, vectorised once: comparisons against bounds tiled to the population's
        # shape (numpy's broadcasting loop costs twice the same-shape one at 30 designs)
        tiled = self._tiled_box
        if tiled is None or tiled[0] != n or tiled[1] is not lower or tiled[2] is not self.upper:
            tiled = self._tile_box(n)
        if _cnz(X >= tiled[3]) + _cnz(X <= tiled[4]) == 2 * X.size:  # inside the box (NaN is not)
            inner = X.copy()  # a copy: the plugin may not alter the caller's array
            if self.n_obj == 1 and not (constraints or pointwise):
                out = self._evaluate(inner)
                if _fast_valid(out, n):  # the arrays are the caller's from here on (the contract)
                    return _evaluation(out[0], out[1])
                f, v = self._checked_output(out, n, fast=False)
                return _evaluation(f, v)
            f, v = self._checked(inner)
            if not (constraints or pointwise):
                return _evaluation(f, v)
            return Evaluation(f, v, *self._extras(inner, constraints, pointwise))
        box = box_violation(X, lower, self.upper)
        outside = box > 0.0
        inner = np.clip(np.where(np.isnan(X), 0.5 * (lower + self.upper), X), lower, self.upper)
        f, v = self._checked(inner)
        extras = self._extras(inner, constraints, pointwise) if (constraints or pointwise) else (None, None)
        outside_f = outside[:, None] if f.ndim == 2 else outside
        return Evaluation(np.where(outside_f, np.inf, f), v + box, *extras)

    def _tile_box(self, n: int) -> tuple[Any, ...]:
        """The bounds tiled to ``(n, d)``, cached for the population size last seen (a large
        population compares against the bounds themselves: broadcasting costs nothing there)."""
        lower, upper = self.lower, self.upper
        if n * len(lower) <= _TILE_MAX:
            lo, hi = np.tile(lower, (n, 1)), np.tile(upper, (n, 1))
            lo.flags.writeable = hi.flags.writeable = False
        else:
            lo, hi = lower, upper
        tiled = (n, lower, upper, lo, hi)
        self._tiled_box = tiled
        return tiled

    def _extras(self, X: np.ndarray, constraints: bool, pointwise: bool
                ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``G`` and the per-point values of in-box designs, checked (shape, finite)."""
        G = V = None
        if constraints:
            if not self.has_constraints:
                raise ConfigError(f"problem {self.name!r} gives no constraint vector (only the summed "
                                  "violation); solvers must use Evaluation.violation")
            G = self._matrix(self._constraints(X.copy()), len(X), "_constraints",
                             len(self.constraint_names) or None)
        if pointwise:
            if not self.has_pointwise:
                raise ConfigError(f"problem {self.name!r} gives no per-point values")
            V = self._matrix(self._pointwise(X.copy()), len(X), "_pointwise", None)
        return G, V

    def _matrix(self, a: Any, n: int, hook: str, k: int | None) -> np.ndarray:
        try:
            a = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            raise self._breach(f"{hook} is not an array of numbers") from None
        if a.ndim != 2 or a.shape[0] != n or (k is not None and a.shape[1] != k):
            want = f"({n}, {k})" if k is not None else f"({n}, m)"
            raise self._breach(f"{hook} has shape {a.shape} for {n} designs, expected {want}")
        if not np.isfinite(a).all():
            raise self._breach(f"{hook} is not finite everywhere in the box")
        return a

    def _checked(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Call ``_evaluate`` and check its output (see the class docstring)."""
        return self._checked_output(self._evaluate(X), len(X))

    def _checked_output(self, out: Any, n: int, fast: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Check what ``_evaluate`` returned for ``n`` designs (see the class docstring);
        ``fast=False``: the caller has already tried `_fast_valid` on it."""
        if self.n_obj > 1:
            return self._checked_multi(out, n)
        if fast and _fast_valid(out, n):  # the arrays are the caller's from here on (the contract)
            return out[0], out[1]
        if not (isinstance(out, tuple) and len(out) == 2):
            raise self._breach(f"_evaluate must return a tuple (f, violation), got "
                               f"{type(out).__name__}")
        arrays = []
        for what, a in zip(("f", "violation"), out):
            try:
                a = np.asarray(a, dtype=float)
            except (TypeError, ValueError):
                raise self._breach(f"{what} is not an array of numbers") from None
            if a.shape not in ((n,), (n, 1)):
                raise self._breach(f"{what} has shape {a.shape} for {n} designs, expected ({n},)")
            arrays.append(a.reshape(n))
        f, v = arrays
        if np.any(v < 0.0):
            i = int(np.flatnonzero(v < 0.0)[0])
            raise self._breach(f"violation {float(v[i])!r} < 0 (design {i}); it must be >= 0")
        if np.any(np.isinf(v)):
            raise self._breach("violation is infinite; it must be finite")
        if np.any(f == -np.inf):
            raise self._breach("f is -inf; a feasible design needs a finite f")
        nan = np.isnan(f) | np.isnan(v)
        if nan.any():  # NaN is never credited: the design counts as infeasible
            v = np.where(np.isnan(v) | (v == 0.0), np.where(nan, 1.0, v), v)
            f = np.where(nan, np.inf, f)
        feasible = v == 0.0
        if np.any(feasible & np.isinf(f)):
            raise self._breach("f is +inf at a design with violation 0; an infeasible design "
                               "needs a positive violation")
        finite = ~feasible & np.isfinite(f)
        if finite.any():
            i = int(np.flatnonzero(finite)[0])
            raise self._breach(f"f = {float(f[i])!r} is finite at design {i}, whose violation is "
                               f"{float(v[i])!r}; an infeasible design needs f = inf")
        return f, v

    def _checked_multi(self, out: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The checks of `_checked` for ``(F, violation)`` with F of shape (n, n_obj)."""
        m = self.n_obj
        if not (isinstance(out, tuple) and len(out) == 2):
            raise self._breach(f"_evaluate must return a tuple (F, violation), got {type(out).__name__}")
        try:
            F, v = np.asarray(out[0], dtype=float), np.asarray(out[1], dtype=float)
        except (TypeError, ValueError):
            raise self._breach("F or violation is not an array of numbers") from None
        if F.shape != (n, m):
            raise self._breach(f"F has shape {F.shape} for {n} designs, expected ({n}, {m})")
        if v.shape not in ((n,), (n, 1)):
            raise self._breach(f"violation has shape {v.shape} for {n} designs, expected ({n},)")
        v = v.reshape(n)
        if np.any(v < 0.0) or np.any(np.isinf(v)):
            raise self._breach("violation must be finite and >= 0")
        if np.any(F == -np.inf):
            raise self._breach("F is -inf; a feasible design needs finite objectives")
        nan = np.isnan(F).any(axis=1) | np.isnan(v)
        if nan.any():  # NaN is never credited: the design counts as infeasible
            v = np.where(nan & ~(v > 0.0), 1.0, v)
        feasible = v == 0.0
        if np.any(feasible & ~np.isfinite(F).all(axis=1)):
            raise self._breach("F is not finite at a design with violation 0; an infeasible design "
                               "needs a positive violation")
        return np.where(feasible[:, None], F, np.inf), v

    def _breach(self, what: str) -> ContractError:
        return ContractError(f"problem {self.name!r} ({type(self).__module__}.{type(self).__name__}) "
                             f"broke the Problem contract: {what}")

    def box_report(self, x: np.ndarray) -> list[str]:
        """Which bounds a design violates, one phrase per coordinate (empty inside the box)."""
        out = []
        for v, xi in zip(self.variables, x):
            if np.isnan(xi):
                out.append(f"{v.name} is NaN")
            elif xi < v.lower:
                out.append(f"{v.name} = {xi:g} < lower bound {v.lower:g}")
            elif xi > v.upper:
                out.append(f"{v.name} = {xi:g} > upper bound {v.upper:g}")
        return out

    def diagnostics(self, x: Any) -> dict[str, Any]:
        """Objective, feasibility and the problem's own diagnostics for one design.

        Outside the box, ``box`` lists the violated bounds and the problem's
        diagnostics are those of the design's projection onto the box.
        """
        X = self.as_population(x)[:1]
        ev = self.evaluate(X)
        out: dict[str, Any] = {
            "x": X[0].tolist(),
            "fun": float(ev.f[0]) if ev.f.ndim == 1 else [float(v) for v in ev.f[0]],
            "feasible": bool(ev.feasible[0]),
            "violation": float(ev.violation[0]),
        }
        box = self.box_report(X[0])
        if box:
            out["box"] = box
            out["box_violation"] = float(box_violation(X, self.lower, self.upper)[0])
        inner = np.clip(np.nan_to_num(X, nan=0.0), self.lower, self.upper)
        for key, val in self._diagnostics(inner).items():
            arr = np.asarray(val)[0]
            out[key] = arr.tolist() if arr.ndim else (arr.item() if arr.dtype.kind in "iub" else float(arr))
        return out

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "params": dict(self.params),
            "variables": [
                {"name": v.name, "lower": v.lower, "upper": v.upper, "unit": v.unit, "tex": v.tex}
                for v in self.variables
            ],
        }

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"
