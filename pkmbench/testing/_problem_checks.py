"""The problem checks: one function of a `_Subject` each, raising `ConformanceError` on a breach."""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np

from ..plugin.globalrng import canary_breach, set_canary
from ..plugin.problem import Problem
from ._core import (BATCH_RTOL, BEST_KNOWN_RTOL, _SAMPLE_SEED, _defaults_breach, _fresh_import_breach,
                    _is_budget, _num, _one_line, _Subject)

def _variables_breach(p: Any) -> str | None:
    """What is wrong with a problem's variables and bounds, or None."""
    variables = list(getattr(p, "variables", ()))
    if not variables:
        return "it declares no design variables (_variables() returned nothing)"
    names = [getattr(v, "name", None) for v in variables]
    for i, nm in enumerate(names):
        if not isinstance(nm, str) or not nm.strip():
            return f"variable {i} has no name ({nm!r}); every variable needs a non-empty name"
    dup = sorted({nm for nm in names if names.count(nm) > 1})
    if dup:
        return f"variable names must be unique, but {dup[0]!r} is used twice"
    lo, hi = np.asarray(p.lower, dtype=float), np.asarray(p.upper, dtype=float)
    for v, a, b in zip(variables, lo, hi):
        if not (np.isfinite(a) and np.isfinite(b)):
            return f"variable {v.name!r} has a non-finite bound ([{a}, {b}]); bounds must be finite"
        if not a < b:
            return (f"variable {v.name!r} has lower bound {_num(a)} not below its upper bound {_num(b)}; "
                    "a fixed quantity is a parameter (pkmbench.Param), not a design variable")
    return None


def _designs(s: _Subject, p: Any, n: int = 20) -> np.ndarray:
    """``n`` fixed uniform designs inside the box, then its two corners and its centre."""
    breach = _variables_breach(p)
    if breach:
        raise s.error(breach)
    rng = np.random.default_rng(_SAMPLE_SEED)
    lo, hi = p.lower, p.upper
    return np.vstack([lo + rng.random((n, len(lo))) * (hi - lo), lo, hi, 0.5 * (lo + hi)])


def _raw(s: _Subject, p: Any, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The plugin's own ``_evaluate`` output as float arrays of shape (n,), or a breach."""
    if type(p)._evaluate is Problem._evaluate:
        raise s.error("it does not implement _evaluate(X)")
    n = len(X)
    out = s.call("_evaluate", p._evaluate, X.copy())
    if not (isinstance(out, tuple) and len(out) == 2):
        raise s.error(f"_evaluate returns {type(out).__name__}, not a tuple (f, violation)")
    m = int(getattr(p, "n_obj", 1))
    arrays = []
    for what, a in zip(("f", "violation"), out):
        try:
            a = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            raise s.error(f"_evaluate returns a {what} that is not an array of numbers") from None
        want = (n, m) if what == "f" and m > 1 else (n,)
        if a.shape == (n, 1) and want == (n,):  # a column, as Problem.evaluate accepts it
            a = a.reshape(n)
        if a.shape != want:
            raise s.error(f"_evaluate returns {what} of shape {a.shape} for {n} designs; "
                          f"it must be {want}, " + ("one row of objectives per design" if m > 1
                                                    else "one value per design"))
        arrays.append(a)
    if m > 1:  # the checks below read one value per design: a row's worst objective (inf if any is)
        arrays[0] = arrays[0].max(axis=1)
    return arrays[0], arrays[1]


def _evaluate(s: _Subject, p: Any, X: Any) -> Any:
    return s.call("evaluate", p.evaluate, X)


def _first_difference(a: Any, b: Any) -> int | None:
    """Index of the first design whose (f, violation) differ between two evaluations."""
    fa, va, fb, vb = (np.asarray(x, dtype=float) for x in (a.f, a.violation, b.f, b.violation))
    if fa.shape != fb.shape or va.shape != vb.shape:
        return 0
    same_f = (fa == fb) | (np.isnan(fa) & np.isnan(fb))
    if same_f.ndim == 2:  # a multi-objective row is the same when every objective is
        same_f = same_f.all(axis=1)
    same = same_f & ((va == vb) | (np.isnan(va) & np.isnan(vb)))
    bad = np.flatnonzero(~same)
    return int(bad[0]) if len(bad) else None


# -- problem checks ------------------------------------------------------------------
def check_problem_attributes(s: _Subject) -> None:
    """``name`` and ``description`` are non-empty strings; ``report_keys`` a tuple of strings."""
    cls = s.cls
    if not isinstance(getattr(cls, "name", None), str) or not cls.name.strip():
        raise s.error("its class attribute name must be a non-empty string")
    if not isinstance(getattr(cls, "description", None), str) or not cls.description.strip():
        raise s.error("its class attribute description must be a non-empty line "
                      "(say how infeasible designs are scored)")
    keys = getattr(cls, "report_keys", ())
    if not isinstance(keys, (tuple, list)) or not all(isinstance(k, str) for k in keys):
        raise s.error(f"report_keys must be a tuple of diagnostics keys, not {keys!r}")


def check_problem_default_budget(s: _Subject) -> None:
    """``default_budget`` is a positive int or None."""
    b = getattr(s.cls, "default_budget", None)
    if not _is_budget(b):
        raise s.error(f"default_budget is {b!r}; it must be a positive int or None")


def check_problem_parameter_defaults(s: _Subject) -> None:
    """Every parameter's default passes its own validation, and the problem builds from them."""
    breach = _defaults_breach(getattr(s.cls, "parameters", None), "parameters", s.label)
    if breach:
        raise s.error(breach)
    s.make()


def check_problem_variables(s: _Subject) -> None:
    """Bounds finite with lower < upper; variable names unique and non-empty."""
    breach = _variables_breach(s.make())
    if breach:
        raise s.error(breach)


def check_problem_shapes(s: _Subject) -> None:
    """``_evaluate`` maps ``(n, d)`` to ``(f, violation)`` of shape ``(n,)`` each (n = 23 and 1)."""
    p = s.make()
    X = _designs(s, p)
    _raw(s, p, X)
    _raw(s, p, X[:1])


def check_problem_promotes_design(s: _Subject) -> None:
    """``evaluate`` returns ``(n,)`` arrays for a population and ``(1,)`` for one ``(d,)`` design."""
    p = s.make()
    X = _designs(s, p)
    for what, Y, n in (("a population of designs", X, len(X)), ("one (d,) design", X[0], 1)):
        ev = _evaluate(s, p, Y)
        m = int(getattr(p, "n_obj", 1))
        for attr in ("f", "violation"):
            shape = np.shape(getattr(ev, attr))
            want = (n, m) if attr == "f" and m > 1 else (n,)
            if shape != want:
                raise s.error(f"evaluate of {what} returns {attr} of shape {shape}, not {want}")


def check_problem_violation(s: _Subject) -> None:
    """The violation is ``>= 0`` and never infinite (NaN: a design the model could not compute)."""
    p = s.make()
    _, v = _raw(s, p, _designs(s, p))
    bad = np.flatnonzero(v == np.inf)
    if len(bad):
        i = int(bad[0])
        raise s.error(f"_evaluate returns an infinite violation at design {i}; it must be finite "
                      "and >= 0 (use a large finite value where a quantity is undefined)")
    bad = np.flatnonzero(v < 0.0)
    if len(bad):
        i = int(bad[0])
        raise s.error(f"_evaluate returns a negative violation ({_num(v[i])} at design {i}); "
                      "it must be >= 0, and 0 exactly when the design is feasible")


def check_problem_infeasible_is_inf(s: _Subject) -> None:
    """``f = +inf`` exactly where the violation is positive, finite where it is 0; never ``-inf``.

    NaN (in ``f`` or the violation) is not a breach: it marks a design the model could not
    compute, which pkmbench counts as infeasible (see docs/plugins.md).
    """
    p = s.make()
    f, v = _raw(s, p, _designs(s, p))
    bad = np.flatnonzero(f == -np.inf)
    if len(bad):
        i = int(bad[0])
        raise s.error(f"_evaluate returns f = -inf at design {i}; f is +inf where infeasible and "
                      "finite elsewhere")
    bad = np.flatnonzero((v > 0.0) & np.isfinite(f))
    if len(bad):
        i = int(bad[0])
        raise s.error(f"_evaluate returns a finite f ({_num(f[i])}) at design {i}, whose violation is "
                      f"{_num(v[i])}; an infeasible design must have f = inf")
    bad = np.flatnonzero((v == 0.0) & (f == np.inf))
    if len(bad):
        i = int(bad[0])
        raise s.error(f"_evaluate returns f = inf at design {i}, whose violation is 0; a feasible "
                      "design needs a finite f, and an infeasible one a positive violation")


def check_problem_no_global_rng(s: _Subject) -> None:
    """Building and evaluating leave ``np.random``'s and ``random``'s global states unchanged."""
    before = set_canary()
    try:
        p = s.make()
        X = _designs(s, p)
        _evaluate(s, p, X)
        s.call("_diagnostics", p._diagnostics, X.copy())
    finally:
        changed = canary_breach(before)
    if changed:
        raise s.error(f"building or evaluating it changes {changed}; draw from a numpy Generator "
                      "with a fixed seed instead")


def check_problem_deterministic(s: _Subject) -> None:
    """The same designs give the same output twice, and from a fresh instance."""
    p = s.make()
    X = _designs(s, p)
    a, b = _evaluate(s, p, X), _evaluate(s, p, X)
    i = _first_difference(a, b)
    if i is not None:
        raise s.error(f"it is not deterministic: evaluating the same designs twice gave design {i} "
                      f"f = {_num(a.f[i])} then {_num(b.f[i])}")
    c = _evaluate(s, s.make(), X)
    i = _first_difference(a, c)
    if i is not None:
        raise s.error(f"a fresh instance with the same parameters evaluates design {i} to "
                      f"f = {_num(c.f[i])}, not {_num(a.f[i])}")


def check_problem_batch_matches_single(s: _Subject) -> None:
    """Each design evaluated alone matches the same design in a population (to 1e-12)."""
    p = s.make()
    X = _designs(s, p)
    batch = _evaluate(s, p, X)
    for i, x in enumerate(X):
        one = _evaluate(s, p, x)
        for attr in ("f", "violation"):
            a = np.atleast_1d(np.asarray(getattr(batch, attr)[i], dtype=float))  # a row when n_obj > 1
            b = np.atleast_1d(np.asarray(getattr(one, attr)[0], dtype=float))
            with np.errstate(invalid="ignore"):  # inf - inf where both are inf (equal anyway)
                same = (a == b) | (np.abs(a - b) <= BATCH_RTOL * np.maximum(1.0, np.abs(a)))
            if not same.all():
                shown = (lambda z: float(z[0]) if len(z) == 1 else z.tolist())
                raise s.error(f"design {i} evaluated alone gives {attr} = {shown(b)!r} but {shown(a)!r} in a "
                              f"population of {len(X)}; a design's value must not depend on its batch")


def check_problem_diagnostics(s: _Subject) -> None:
    """``_diagnostics`` gives arrays of shape (n,) or (n, k), including every ``report_keys`` entry."""
    p = s.make()
    X = _designs(s, p)
    d = s.call("_diagnostics", p._diagnostics, X.copy())
    if not isinstance(d, dict):
        raise s.error(f"_diagnostics returns {type(d).__name__}, not a dict of arrays")
    for key, val in d.items():
        shape = np.shape(val)
        if not isinstance(key, str) or len(shape) not in (1, 2) or shape[0] != len(X):
            raise s.error(f"_diagnostics returns {key!r} of shape {shape} for {len(X)} designs; "
                          f"it must be ({len(X)},) or ({len(X)}, k)")
    missing = [k for k in getattr(s.cls, "report_keys", ()) if k not in d]
    if missing:
        raise s.error(f"report_keys names {missing[0]!r}, which _diagnostics does not return")
    s.call("diagnostics of one design", p.diagnostics, X[0])


def check_problem_best_known(s: _Subject) -> None:
    """``best_known()``, if any, is feasible and evaluates to its value within 1e-8 max(1, |f|)."""
    p = s.make()
    hook = getattr(p, "best_known", None)
    if hook is None:
        return
    if not callable(hook):
        raise s.error(f"best_known is a {type(hook).__name__} attribute; it must be a method "
                      "returning pkmbench BestKnown or None")
    bk = s.call("best_known()", hook)
    if bk is None:
        return
    if not hasattr(bk, "f"):
        raise s.error(f"best_known() returns {type(bk).__name__}, not a BestKnown or None")
    try:
        f = float(bk.f)
    except (TypeError, ValueError):
        raise s.error(f"best_known().f is {bk.f!r}, not a number") from None
    if not math.isfinite(f):
        raise s.error(f"best_known().f is {f!r}; it must be finite")
    if getattr(bk, "x", None) is None:
        return
    x = np.asarray(bk.x, dtype=float)
    if x.shape != (p.dim,):
        raise s.error(f"best_known().x has shape {x.shape}; it must hold {p.dim} values")
    ev = _evaluate(s, p, x)
    if not ev.violation[0] == 0.0:
        raise s.error(f"its best-known design {tuple(x.tolist())} is infeasible "
                      f"(violation {_num(ev.violation[0])})")
    fx = float(ev.f[0])
    if abs(fx - f) > BEST_KNOWN_RTOL * max(1.0, abs(f)):
        raise s.error(f"its best-known design evaluates to {fx!r}, not to the best-known value {f!r} "
                      "(tolerance 1e-8 max(1, |f|))")


def check_problem_reference(s: _Subject) -> None:
    """``reference()``, if any, returns None or a Reference whose published designs have d values."""
    p = s.make()
    hook = getattr(p, "reference", None)
    if hook is None:
        return
    ref = s.call("reference()", hook)
    if ref is None:
        return
    if not isinstance(getattr(ref, "source", None), str):
        raise s.error(f"reference() returns {type(ref).__name__}, not a pkmbench Reference or None")
    for d in getattr(ref, "designs", ()):
        if len(getattr(d, "x", ())) != p.dim:
            raise s.error(f"reference() lists the design {getattr(d, 'label', '?')!r} with "
                          f"{len(getattr(d, 'x', ()))} values; the problem has {p.dim}")


def check_problem_studies(s: _Subject) -> None:
    """``studies`` maps names to studies with a description, a function and valid argument defaults."""
    studies = getattr(s.cls, "studies", {})
    if not isinstance(studies, dict):
        raise s.error(f"studies must be a dict of name -> pkmbench.study.Study, not {type(studies).__name__}")
    for name, st in studies.items():
        if not (isinstance(getattr(st, "description", None), str) and callable(getattr(st, "func", None))):
            raise s.error(f"study {name!r} needs a description and a function (use pkmbench.study.Study)")
        breach = _defaults_breach(getattr(st, "args", {}), "arguments", f"study {name!r}")
        if breach:
            raise s.error(f"study {name!r}: {breach}")


def check_problem_picklable(s: _Subject) -> None:
    """A pickle round trip evaluates identically (worker processes and Dask pickle problems)."""
    p = s.make()
    X = _designs(s, p)
    try:
        q = pickle.loads(pickle.dumps(p))
    except Exception as e:
        raise s.error(f"it cannot be pickled ({_one_line(e)}); worker processes and Dask "
                      "need a picklable problem") from e
    a, b = _evaluate(s, p, X), _evaluate(s, q, X)
    i = _first_difference(a, b)
    if i is not None:
        raise s.error(f"after a pickle round trip it evaluates design {i} to f = {_num(b.f[i])}, "
                      f"not {_num(a.f[i])}")


def check_problem_warm(s: _Subject) -> None:
    """``warm()`` raises nothing (the executors call it before the runs, outside their isolation)."""
    p = s.make()
    s.call("warm()", p.warm)


def check_problem_cheap_import(s: _Subject) -> None:
    """Importing the plugin's module in a fresh process imports none of `HEAVY_MODULES`."""
    breach = _fresh_import_breach(s)
    if breach:
        raise s.error(breach)


PROBLEM_CHECKS: tuple[Callable[[_Subject], None], ...] = (
    check_problem_attributes, check_problem_default_budget, check_problem_parameter_defaults,
    check_problem_variables, check_problem_shapes, check_problem_violation,
    check_problem_infeasible_is_inf, check_problem_promotes_design, check_problem_no_global_rng,
    check_problem_deterministic, check_problem_batch_matches_single, check_problem_diagnostics,
    check_problem_best_known, check_problem_reference, check_problem_studies, check_problem_picklable,
    check_problem_warm, check_problem_cheap_import,
)


#: checks whose failure makes the evaluate-based checks below meaningless (`run_checks` skips them)
_GATES = ("check_problem_parameter_defaults", "check_problem_variables", "check_problem_shapes",
          "check_problem_violation", "check_problem_infeasible_is_inf")
_GATED = ("check_problem_promotes_design", "check_problem_no_global_rng", "check_problem_deterministic",
          "check_problem_batch_matches_single", "check_problem_diagnostics", "check_problem_best_known",
          "check_problem_picklable", "check_problem_warm")


