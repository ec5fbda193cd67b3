"""Cross-run and cross-instance analysis of stored run records, in COCO's and IOHprofiler's terms.

Every function here is a pure function of a list of run records (dicts in record format 2;
format-1 records, which say ``seed`` for ``run_index`` and carry no ``instance``, are read
too) or of a :func:`pkmbench.frame.load` frame. Nothing is computed from live objects.

Vocabulary
----------
hitting time
    The evaluation count at which a run's best feasible value so far first reached
    ``f <= target`` (read from its ``trace``); a run that never did, or that failed, has none.
ERT
    Expected running time (COCO's aRT): the evaluations of *all* runs until their success
    or their end, divided by the number of successes (``inf`` without one).
targets
    Per instance ``f* + delta * |f*|`` for ``delta`` on a log grid, ``f*`` the instance's
    best-known value (or the best value seen in the records, said so).
runtime ECDF
    Per solver, the fraction of (instance, target, run) triples hit within a budget.
data profile
    Moré and Wild (2009): the fraction of (instance, run) pairs solved to a tolerance
    within a budget counted in simplex gradients, evaluations / (d + 1).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..data.schema import (INF, failed as _failed, final_value as _final, instance_name, normalize,
                           reference_value, solver_labels, value_text)
from ..data.frame import records_of
from ..errors import ConfigError

__all__ = [
    "DEFAULT_DELTAS", "normalize", "as_records", "instance_name", "solver_labels",
    "hit_evaluations", "ert", "ert_interval", "fixed_budget", "fixed_budget_table",
    "a12", "a12_magnitude", "holm", "mannwhitney_p", "smallest_holm_p", "compare_to_best",
    "compare_per_instance", "compare_finals",
    "instance_targets", "runtime_ecdf", "data_profiles", "rank_solvers",
    "FINEST_PRECISION", "WEIGHTINGS", "instance_families", "instance_weights", "weighting_note",
    "family_warning", "tie_tolerance", "snap_ties", "dimension_groups",
    # building blocks the multi-objective analysis (pkmbench.analysis.biobj) shares
    "grouped", "quantile", "check_weighting", "best_at", "max_budget", "weighted_ecdf", "log_auc",
]

#: Default precisions delta of the targets f* + delta * |f*| (a log grid, as COCO's).
DEFAULT_DELTAS: tuple[float, ...] = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6)

#: The finest target precision: final values within ``FINEST_PRECISION * |f*|`` (absolute when
#: f* = 0) of each other are ties in every ranking and test (the finest target f* + 1e-6 |f*|
#: cannot tell them apart, so no statistic should).
FINEST_PRECISION = 1e-6

#: How cross-instance statistics weigh instances: each family equally (its instances share
#: its weight; the default) or each instance equally.
WEIGHTINGS: tuple[str, ...] = ("family", "instance")



# --------------------------------------------------------------------------- records


def as_records(data: Any) -> list[dict[str, Any]]:
    """Normalized records from a list of records or from a :func:`pkmbench.frame.load` frame."""
    if hasattr(data, "to_dict") and hasattr(data, "columns"):
        data = records_of(data)
    return [normalize(r) for r in data]


def grouped(records: Sequence[Mapping[str, Any]], label: Callable[[dict[str, Any]], str] | None
            ) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """instance -> solver label -> runs (sorted by run index), in first-seen order."""
    recs = as_records(records)
    labels = [label(r) for r in recs] if label is not None else solver_labels(recs)
    out: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for r, lab in zip(recs, labels):
        out.setdefault(r["instance"], {}).setdefault(lab, []).append(r)
    for by_label in out.values():
        for runs in by_label.values():
            runs.sort(key=lambda r: (r["run_index"] is None, r["run_index"] or 0))
    return out


def quantile(values: Sequence[float], q: float) -> float:
    """Linear-interpolation quantile (numpy's default) that lets ``+inf`` values through.

    numpy gives ``nan`` where it interpolates between two infinities; here a quantile
    that touches an infinite value is ``inf``.
    """
    v = np.sort(np.asarray(values, dtype=float))
    if not len(v):
        return float("nan")
    pos = q * (len(v) - 1)
    lo, hi = int(math.floor(pos)), int(math.ceil(pos))
    if lo == hi or v[hi] == v[lo]:
        return float(v[lo])
    if math.isinf(v[hi]):
        return INF
    return float(v[lo] + (pos - lo) * (v[hi] - v[lo]))


# --------------------------------------------------------------------------- families, ties

def instance_families(records: Any, families: Mapping[str, str] | None = None) -> dict[str, str]:
    """Instance -> family: ``families[instance]`` when given, else the instance's problem name
    (the default family of `pkmbench.plugin.Instance`)."""
    families = families or {}
    out: dict[str, str] = {}
    for r in as_records(records):
        out.setdefault(r["instance"], families.get(r["instance"]) or r["problem"])
    return out


def check_weighting(weighting: str) -> str:
    """``weighting`` when it is one of `WEIGHTINGS`, else a `ConfigError` naming them."""
    if weighting not in WEIGHTINGS:
        raise ConfigError(f"weighting {weighting!r} is not accepted; use one of {', '.join(WEIGHTINGS)}")
    return weighting




def instance_weights(instances: Sequence[str], family_of: Mapping[str, str],
                     weighting: str = "family") -> dict[str, float]:
    """The weight of each instance in a cross-instance statistic (they sum to 1).

    ``"family"``: each family among ``instances`` weighs 1/F, split evenly over its instances;
    ``"instance"``: each instance weighs 1/N.
    """
    check_weighting(weighting)
    insts = list(dict.fromkeys(instances))
    if not insts:
        return {}
    if weighting == "instance":
        return {i: 1.0 / len(insts) for i in insts}
    count: dict[str, int] = {}
    for i in insts:
        count[family_of.get(i, i)] = count.get(family_of.get(i, i), 0) + 1
    return {i: 1.0 / (len(count) * count[family_of.get(i, i)]) for i in insts}


def weighting_note(weighting: str, family_of: Mapping[str, str], instances: Sequence[str] | None = None) -> str:
    """The sentence every caption of a cross-instance statistic carries: how instances weigh."""
    insts = list(dict.fromkeys(instances if instances is not None else family_of))
    fams = sorted({family_of.get(i, i) for i in insts})
    if check_weighting(weighting) == "family":
        count = {f: sum(family_of.get(i, i) == f for i in insts) for f in fams}
        who = "the one family" if len(fams) == 1 else f"each of the {len(fams)} families"
        return (f"Weighting: {who} weighs the same ("
                + ", ".join(f"{f}: {count[f]} instance{'' if count[f] == 1 else 's'}" for f in fams)
                + "); a family's instances share its weight evenly.")
    who = "the one instance" if len(insts) == 1 else f"each of the {len(insts)} instances"
    return (f"Weighting: {who} weighs the same "
            f"({len(fams)} famil{'y' if len(fams) == 1 else 'ies'}; per-instance weighting).")


def family_warning(family_of: Mapping[str, str]) -> str | None:
    """A warning when one family holds more than half of the instances, else None."""
    from ..plugin.suite import dominant_family

    return dominant_family(family_of)


def tie_tolerance(f_star: float | None, precision: float = FINEST_PRECISION) -> float:
    """The distance below which two final values tie: ``precision * |f*|`` (``precision``
    itself when f* is 0, unknown or not finite), the width of the finest target."""
    if f_star is None or not math.isfinite(f_star) or f_star == 0.0:
        return float(precision)
    return float(precision) * abs(float(f_star))


def snap_ties(values: Sequence[float], tol: float) -> np.ndarray:
    """``values`` with every group of near-equal values replaced by the group's smallest value.

    Sorted ascending, a value joins the current group when it is within ``tol`` of the
    group's first (smallest) value, else it starts a new group; so two values that tie are
    never more than ``tol`` apart, and values further apart than ``tol`` never tie. Infinite
    values tie with each other only. Ranks and rank tests of the result treat each group as a
    tie.
    """
    v = np.asarray(values, dtype=float)
    out = v.copy()
    if v.size == 0 or tol <= 0:
        return out
    order = np.argsort(v, kind="stable")
    start = None
    for j in order:
        x = v[j]
        if not math.isfinite(x):
            continue
        if start is None or x - start > tol:
            start = x
        out[j] = start
    return out


def dimension_groups(dims: Mapping[str, int]) -> dict[str, list[str]]:
    """Instances grouped by dimension for the per-dimension views: each dimension its own
    group when there are at most 4 distinct ones, else COCO-like bands d <= 5, 6-10, 11-20, > 20.
    Group name -> instances, in increasing dimension."""
    distinct = sorted(set(dims.values()))
    out: dict[str, list[str]] = {}
    if len(distinct) <= 4:
        for d in distinct:
            out[f"d = {d}"] = [i for i, di in dims.items() if di == d]
        return out
    for name, lo, hi in (("d <= 5", 0, 5), ("d = 6-10", 6, 10), ("d = 11-20", 11, 20), ("d > 20", 21, 10 ** 9)):
        members = [i for i, di in dims.items() if lo <= di <= hi]
        if members:
            out[name] = members
    return out


# --------------------------------------------------------------------------- hitting times, ERT

def hit_evaluations(trace: Sequence[Sequence[float]], target: float) -> float | None:
    """Evaluations at which a best-so-far trace first reached ``f <= target`` (None: never).

    Parameters
    ----------
    trace : sequence of (nfev, f) pairs
        A record's ``trace``: the evaluation count and the best feasible value so far at
        each improvement, in increasing nfev.
    target : float
        The value to reach (minimization).
    """
    for nfev, f in trace:
        if f <= target:
            return float(nfev)
    return None


def _run_length(r: Mapping[str, Any], target: float) -> tuple[float, bool]:
    """(evaluations until success or the run's end, success) of one run."""
    if not _failed(r):
        hit = hit_evaluations(r["trace"], target)
        if hit is not None:
            return hit, True
    return float(r.get("nfev") or 0), False


def ert(runs: Sequence[Mapping[str, Any]], target: float) -> dict[str, Any]:
    """Success rate and expected running time (ERT, in evaluations) to reach ``target``.

    Every run is in the denominator of the success rate: a failed run (status not
    ``ok``) is unsuccessful and contributes the evaluations it used (its ``nfev``), even if
    its trace touched the target before it failed. ERT = (sum over runs of the evaluations
    until success or the run's end) / successes; ``inf`` without a success.

    Returns
    -------
    dict
        ``target``, ``runs``, ``successes``, ``success_rate``, ``ert``, ``evaluations``
        (the numerator).
    """
    spent, successes = 0.0, 0
    for r in runs:
        length, ok = _run_length(r, target)
        spent += length
        successes += ok
    n = len(runs)
    return {"target": target, "runs": n, "successes": successes,
            "success_rate": successes / n if n else 0.0, "evaluations": spent,
            "ert": spent / successes if successes else INF}


def ert_interval(runs: Sequence[Mapping[str, Any]], target: float, rng: np.random.Generator,
                 samples: int = 1000, percentiles: tuple[float, float] = (10.0, 90.0),
                 method: str = "restarts") -> dict[str, Any]:
    """A bootstrap interval for the ERT to ``target``.

    ``method="restarts"`` is COCO's (``cocopp.toolsstats.drawSP``): a simulated run of a
    restarted solver draws runs uniformly with replacement until it draws a successful
    one, summing the evaluations of the unsuccessful draws and the hitting time of the
    successful one. The interval is the given percentiles (default 10 % and 90 %, the
    dispersion COCO prints beside its aRT) of ``samples`` such simulated run lengths,
    whose mean is the ERT. It describes the spread of a restarted solver's running time.

    ``method="runs"`` is the plain percentile bootstrap of the ERT estimate itself:
    resample the runs with replacement, compute the ERT of each resample (``inf`` if it has
    no success), take the percentiles.

    Failed runs count as unsuccessful with their ``nfev``, as in :func:`ert`. Without any
    success the interval is ``(inf, inf)``. Deterministic for a given ``rng`` state.

    Returns
    -------
    dict
        ``ert``, ``low``, ``high``, ``percentiles``, ``method``, ``samples``.
    """
    if method not in ("restarts", "runs"):
        raise ConfigError(f"ert_interval method {method!r} is not accepted; use 'restarts' or 'runs'")
    lo_p, hi_p = percentiles
    if not 0 <= lo_p <= hi_p <= 100:
        raise ConfigError(f"percentiles {percentiles!r} are not 0 <= low <= high <= 100")
    lengths = np.array([_run_length(r, target) for r in runs], dtype=float).reshape(-1, 2)
    e = ert(runs, target)
    out = {"ert": e["ert"], "percentiles": (lo_p, hi_p), "method": method, "samples": samples}
    succ = lengths[lengths[:, 1] == 1, 0]
    fail = lengths[lengths[:, 1] == 0, 0]
    if not len(succ):
        return {**out, "low": INF, "high": INF}
    n = len(lengths)
    if method == "restarts":
        # failures before the first success: geometric with success probability p
        k = rng.geometric(len(succ) / n, size=samples) - 1
        total = succ[rng.integers(len(succ), size=samples)]
        if len(fail) and k.sum():
            draws = fail[rng.integers(len(fail), size=int(k.sum()))]
            owner = np.repeat(np.arange(samples), k)
            total = total + np.bincount(owner, weights=draws, minlength=samples)
        values = total
    else:
        idx = rng.integers(n, size=(samples, n))
        spent = lengths[idx, 0].sum(axis=1)
        hits = lengths[idx, 1].sum(axis=1)
        with np.errstate(divide="ignore"):
            values = np.where(hits > 0, spent / np.maximum(hits, 1), INF)
    low = quantile(values, lo_p / 100)
    high = quantile(values, hi_p / 100)
    return {**out, "low": low, "high": high}


# --------------------------------------------------------------------------- fixed budget

def best_at(trace: Sequence[Sequence[float]], evaluations: float) -> float:
    """The trace's value after ``evaluations`` evaluations: the last entry at or before them
    (``+inf`` before the first one)."""
    best = INF
    for nfev, f in trace:
        if nfev > evaluations:
            break
        best = f
    return float(best)


def fixed_budget(runs: Sequence[Mapping[str, Any]], fractions: Sequence[float] = (0.01, 0.1, 1.0),
                 budget: float | None = None) -> list[dict[str, Any]]:
    """Median and interquartile range of the best-so-far value at fractions of the budget.

    The budget is ``budget`` if given, else the largest ``budget`` of the runs' records,
    else (runs at their own termination) the largest ``nfev`` among them. At a fraction
    ``q`` each run contributes its best feasible value after ``max(1, round(q * budget))``
    evaluations, read from its trace: ``+inf`` while it has no feasible value yet, and
    ``+inf`` throughout for a failed run (a failed run counts as worst, as in the rankings).
    Quantiles interpolate linearly; one that touches ``+inf`` is ``inf``.

    Returns
    -------
    list of dict
        Per fraction: ``fraction``, ``evaluations``, ``median``, ``q1``, ``q3``, ``runs``,
        ``feasible`` (runs with a feasible value by then).
    """
    runs = [normalize(r) for r in runs]
    if budget is None:
        budgets = [r["budget"] for r in runs if r.get("budget") is not None]
        budget = max(budgets) if budgets else max((r.get("nfev") or 0 for r in runs), default=0)
    out = []
    for q in fractions:
        if not 0 < q <= 1:
            raise ConfigError(f"budget fraction {q!r} is not in (0, 1]")
        at = max(1, int(round(q * budget)))
        vals = [INF if _failed(r) else best_at(r["trace"], at) for r in runs]
        out.append({"fraction": q, "evaluations": at, "runs": len(vals),
                    "feasible": int(sum(math.isfinite(v) for v in vals)),
                    "median": quantile(vals, 0.5), "q1": quantile(vals, 0.25),
                    "q3": quantile(vals, 0.75)})
    return out


def fixed_budget_table(records: Any, fractions: Sequence[float] = (0.01, 0.1, 1.0),
                       label: Callable[[dict[str, Any]], str] | None = None) -> list[dict[str, Any]]:
    """:func:`fixed_budget` for every (instance, solver label): one row per group and fraction."""
    rows = []
    for inst, by_label in grouped(records, label).items():
        for lab, runs in by_label.items():
            for row in fixed_budget(runs, fractions):
                rows.append({"instance": inst, "solver": lab, **row})
    return rows


# --------------------------------------------------------------------------- pairwise statistics

def a12(x: Sequence[float], y: Sequence[float]) -> float:
    """Vargha and Delaney's A12: P(X > Y) + P(X = Y) / 2, estimated over all pairs.

    With minimized values, ``a12(other, best)`` is the probability that a run of
    ``other`` ends worse than a run of ``best`` (0.5: no difference). ``inf`` values
    compare as numbers (two infinities tie).
    """
    xa = np.asarray(x, dtype=float)[:, None]
    ya = np.asarray(y, dtype=float)[None, :]
    if not xa.size or not ya.size:
        raise ConfigError("a12 needs two non-empty samples")
    return float(((xa > ya).sum() + 0.5 * (xa == ya).sum()) / (xa.size * ya.size))


def a12_magnitude(a: float) -> str:
    """Vargha and Delaney's (2000) reading of A12: negligible, small, medium or large.

    Thresholds on ``|A - 0.5|``: below 0.06 negligible, below 0.14 small, below 0.21
    medium, else large (A = 0.56, 0.64, 0.71).
    """
    d = abs(a - 0.5)
    return "negligible" if d < 0.06 else "small" if d < 0.14 else "medium" if d < 0.21 else "large"


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values: sorted ascending, the i-th (0-based) times (m - i),
    made non-decreasing, capped at 1."""
    p = np.asarray(pvalues, dtype=float)
    order = np.argsort(p, kind="stable")
    adj = np.empty(len(p))
    running = 0.0
    for i, j in enumerate(order):
        running = max(running, (len(p) - i) * p[j])
        adj[j] = min(1.0, running)
    return adj


def mannwhitney_p(x: Sequence[float], y: Sequence[float]) -> float:
    """Two-sided Mann-Whitney U p-value (``scipy.stats.mannwhitneyu``).

    The test depends on ranks only, so ``inf`` values (runs that found nothing) take part
    as the worst values. Identical constant samples give 1. Tied samples that are small
    (at most 10,000 rank arrangements) get the exact permutation p-value instead of the
    normal approximation, which understates p for tiny samples.
    """
    from scipy.stats import PermutationMethod, mannwhitneyu, rankdata

    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    pooled = rankdata(np.concatenate([xa, ya]))  # ranks: finite, same test
    if np.all(pooled == pooled[0]):
        return 1.0
    rx, ry = pooled[: len(xa)], pooled[len(xa):]
    ties = len(np.unique(pooled)) < len(pooled)
    if ties and math.comb(len(xa) + len(ya), len(xa)) <= 10_000:
        method: Any = PermutationMethod(n_resamples=np.inf)
    else:
        method = "auto"
    return float(mannwhitneyu(rx, ry, alternative="two-sided", method=method).pvalue)


def smallest_holm_p(sizes: Sequence[tuple[int, int]]) -> float:
    """The smallest Holm-adjusted p any outcome can give for these comparisons.

    The exact two-sided Mann-Whitney test of samples of sizes n1 and n2 cannot give less
    than ``2 / C(n1 + n2, n1)``; Holm multiplies the smallest p of m comparisons by m and
    every other adjusted p is at least that, so the bound is ``m * min(2 / C(n1 + n2, n1))``
    (capped at 1).
    """
    if not sizes:
        return 1.0
    pmin = min(min(1.0, 2.0 / math.comb(a + b, a)) for a, b in sizes)
    return min(1.0, len(sizes) * pmin)


def compare_to_best(samples: Mapping[str, Sequence[float]], alpha: float = 0.05,
                    tolerance: float | None = None) -> dict[str, Any]:
    """Each solver against the best one: Holm-adjusted Mann-Whitney p and A12.

    With ``tolerance`` (see :func:`tie_tolerance`), the pooled values are first made ties
    where they lie within it of each other (:func:`snap_ties`): ranks, tests and A12 then
    see no difference below the finest target. Medians are of the values as given.

    The best solver is the one with the lowest mean rank of its final values among all
    values pooled (ties: lower median, then name). Each other solver with at least 2 runs
    is compared with it (the best needs 2 runs too): two-sided Mann-Whitney U
    (:func:`mannwhitney_p`), Holm-adjusted over those m comparisons, and
    ``a12 = a12(other, best)`` (probability that the other ends worse). A solver with one
    run gets no test and no verdict.

    Returns
    -------
    dict
        ``best``, ``alpha``, ``m``, ``smallest_p`` (:func:`smallest_holm_p`),
        ``can_reject`` (False when no outcome could reach ``alpha``), ``note`` (a sentence
        for a table), ``rows``: per solver ``solver``, ``runs``, ``median``, ``mean_rank``,
        ``p``, ``p_holm``, ``a12``, ``magnitude``, ``verdict`` ("best", "worse",
        "not significantly different", "no test (fewer than 2 runs)").
    """
    from scipy.stats import rankdata

    names = [n for n in samples if len(samples[n])]
    if not names:
        return {"best": None, "alpha": alpha, "m": 0, "smallest_p": 1.0, "can_reject": False,
                "note": "No runs to compare.", "rows": []}
    raw_samples = samples
    if tolerance is not None:
        sizes = [len(samples[n]) for n in names]
        snapped = snap_ties(np.concatenate([np.asarray(samples[n], dtype=float) for n in names]), tolerance)
        cuts = np.cumsum([0, *sizes])
        samples = {n: snapped[cuts[i]:cuts[i + 1]] for i, n in enumerate(names)}
    pooled = np.concatenate([np.asarray(samples[n], dtype=float) for n in names])
    ranks = rankdata(pooled)
    mean_rank, medians, i = {}, {}, 0
    for n in names:
        k = len(samples[n])
        mean_rank[n] = float(ranks[i:i + k].mean())
        medians[n] = quantile(raw_samples[n], 0.5)
        i += k
    best = min(names, key=lambda n: (mean_rank[n], medians[n], n))
    nb = len(samples[best])
    tested = [n for n in names if n != best and len(samples[n]) >= 2 and nb >= 2]
    raw = {n: mannwhitney_p(samples[n], samples[best]) for n in tested}
    adj = dict(zip(tested, holm([raw[n] for n in tested]))) if tested else {}
    smallest = smallest_holm_p([(len(samples[n]), nb) for n in tested])
    can_reject = bool(tested) and smallest < alpha
    rows = []
    for n in sorted(names, key=lambda n: (mean_rank[n], n)):
        row: dict[str, Any] = {"solver": n, "runs": len(samples[n]), "median": medians[n],
                               "mean_rank": mean_rank[n], "p": None, "p_holm": None,
                               "a12": None, "magnitude": None}
        if n == best:
            row["verdict"] = "best"
        else:
            row["a12"] = a12(samples[n], samples[best])
            row["magnitude"] = a12_magnitude(row["a12"])
            if n in raw:
                row["p"], row["p_holm"] = raw[n], float(adj[n])
                row["verdict"] = "worse" if adj[n] < alpha else "not significantly different"
            else:
                row["verdict"] = "no test (fewer than 2 runs)"
        rows.append(row)
    if not tested:
        note = ("No test: only one solver ran." if len(samples) < 2 else
                "No test: a comparison needs at least 2 runs of each solver.")
    elif not can_reject:
        note = (f"With these sample sizes and {len(tested)} comparison(s), the smallest "
                f"Holm-adjusted Mann-Whitney p-value any outcome can give is {smallest:.3g}, "
                f"not below alpha = {alpha:g}: no test can reject; read A12 only.")
    else:
        note = (f"Two-sided Mann-Whitney U against {best}, Holm-adjusted over {len(tested)} "
                f"comparison(s) at alpha = {alpha:g}; A12 = probability that a run of the solver "
                f"ends worse than a run of {best}.")
    if tolerance is not None:
        note += f" Final values within {tolerance:.3g} of each other are ties (the finest target)."
    return {"best": best, "alpha": alpha, "m": len(tested), "smallest_p": smallest,
            "can_reject": can_reject, "note": note, "rows": rows}


def compare_finals(samples: Mapping[str, Sequence[float]], f_star: float | None, alpha: float = 0.05,
                   precision: float | None = FINEST_PRECISION) -> dict[str, Any]:
    """The one tie rule of per-instance comparisons: :func:`compare_to_best` on final values
    quantised at the finest target.

    Values within :func:`tie_tolerance` ``(f_star, precision)`` of each other (the finest
    target f* + precision |f*|; ``f_star`` the instance's `reference_value`) are made ties by
    :func:`snap_ties` before ranks, the Mann-Whitney tests and A12, so two solvers whose runs
    differ only below the finest target get equal mean ranks and p = 1. ``precision=None``
    compares exactly. Both the analysis (:func:`compare_per_instance`) and the report's
    per-instance statistics call this function; the cross-instance ranking
    (:func:`rank_solvers`) applies the same :func:`tie_tolerance` to its per-instance scores.
    """
    tol = None if precision is None else tie_tolerance(f_star, precision)
    return compare_to_best(samples, alpha, tolerance=tol)


def compare_per_instance(records: Any, alpha: float = 0.05,
                         label: Callable[[dict[str, Any]], str] | None = None,
                         best_known: Mapping[str, float] | None = None,
                         precision: float | None = FINEST_PRECISION) -> dict[str, dict[str, Any]]:
    """:func:`compare_to_best` on each instance's final values (failed or infeasible: ``+inf``).

    Solvers are compared only within an instance (different instances are different
    objectives). Values within ``precision * |f*|`` of each other tie (f* the instance's
    `reference_value`; ``precision=None``: exact comparison). Returns instance -> the
    :func:`compare_to_best` result.
    """
    best_known = best_known or {}
    out = {}
    for inst, by_label in grouped(records, label).items():
        ref = reference_value([r for rs in by_label.values() for r in rs], best_known.get(inst))
        out[inst] = compare_finals({lab: [_final(r) for r in runs] for lab, runs in by_label.items()},
                                   ref.f, alpha, precision)
    return out


# --------------------------------------------------------------------------- targets


def _check_deltas(deltas: Sequence[float], what: str = "target precisions") -> list[float]:
    try:
        out = [float(d) for d in deltas]
    except (TypeError, ValueError):
        out = []
    if not out or any(not (math.isfinite(d) and d > 0) for d in out):
        raise ConfigError(f"{what} {list(deltas)!r} are not accepted; "
                          f"give positive finite numbers, e.g. 1e-1,1e-3")
    return out


def instance_targets(records: Any, deltas: Sequence[float] = DEFAULT_DELTAS,
                     best_known: Mapping[str, float] | None = None) -> dict[str, dict[str, Any]]:
    """Per instance the targets ``f* + delta * |f*|``, with where ``f*`` comes from.

    ``f*`` is `pkmbench.data.schema.reference_value` of the instance's records, with
    ``best_known[instance]`` as the known value when the caller gives it: the best-known
    value, unless a run beat it (then the better value, ``beaten`` True) or none is known
    (then the best value seen, source ``"best seen"``). When ``f* == 0`` the targets
    are the absolute ``delta`` (``absolute`` True). An instance where nothing feasible was
    found and no ``f*`` is known gets no targets (source ``"none"``).

    Returns
    -------
    dict
        instance -> ``f_star``, ``source`` ("best known", "best seen", "none"),
        ``absolute``, ``deltas``, ``targets`` (same order as ``deltas``), ``beaten``
        (True when a run beat the best-known value by more than ``BEATEN_RTOL``), ``note``.
    """
    ds = _check_deltas(deltas)
    best_known = best_known or {}
    by_inst: dict[str, list[dict[str, Any]]] = {}
    for r in as_records(records):
        by_inst.setdefault(r["instance"], []).append(r)
    out = {}
    for inst, runs in by_inst.items():
        ref = reference_value(runs, best_known.get(inst))
        f = ref.f
        absolute = f == 0.0
        if f is None:
            targets: list[float] = []
            note = "no feasible value seen and none known: no targets"
        else:
            targets = [f + d for d in ds] if absolute else [f + d * abs(f) for d in ds]
            note = ref.note + ("; f* = 0, so the targets are absolute" if absolute else "")
        out[inst] = {"f_star": f, "source": ref.source, "absolute": absolute, "deltas": ds,
                     "targets": targets, "beaten": ref.beaten, "note": note}
    return out


# --------------------------------------------------------------------------- runtime ECDF

def max_budget(recs: Sequence[Mapping[str, Any]]) -> float:
    """The largest ``budget`` or ``nfev`` of the records (at least 1): the right end of every
    runtime axis."""
    b = [r["budget"] for r in recs if r.get("budget") is not None]
    b += [r.get("nfev") or 0 for r in recs]
    return float(max(b, default=1) or 1)


def _hit_or_inf(r: Mapping[str, Any], target: float) -> float:
    if _failed(r):
        return INF
    hit = hit_evaluations(r["trace"], target)
    return INF if hit is None else hit


def weighted_ecdf(times: list[tuple[float, float]], grid: np.ndarray) -> np.ndarray:
    """The weighted ECDF of (hitting time, weight) pairs at each budget of ``grid``: the summed
    weight of the times at most that budget."""
    if not times:
        return np.zeros(len(grid))
    t = np.array([a for a, _ in times])
    w = np.array([b for _, b in times])
    return np.array([w[t <= b].sum() for b in grid])


def log_auc(times: list[tuple[float, float]], top: float) -> float:
    """Area under a weighted ECDF over log10 evaluations from 1 to ``top``, divided by log10(top)."""
    if top <= 1:
        return float(sum(w for t, w in times if t <= 1))
    lt = math.log10(top)
    return float(sum(w * (1 - math.log10(max(t, 1.0)) / lt) for t, w in times if t <= top))


def runtime_ecdf(records: Any, deltas: Sequence[float] = DEFAULT_DELTAS,
                 best_known: Mapping[str, float] | None = None, budgets: Sequence[float] | None = None,
                 points: int = 61, label: Callable[[dict[str, Any]], str] | None = None,
                 families: Mapping[str, str] | None = None, weighting: str = "family",
                 instances: Sequence[str] | None = None) -> dict[str, Any]:
    """Runtime ECDF per solver over all (instance, target) pairs, as COCO and IOHanalyzer draw it.

    For solver s, ``ecdf(b)`` is the weighted fraction of (instance, target, run) triples whose
    hitting time is at most b evaluations. With ``weighting="family"`` (the default) each
    family the solver ran on weighs the same, split evenly over its instances (``families``:
    instance -> family, default the problem name; see :func:`instance_families`); with
    ``"instance"`` each instance weighs the same. An instance's weight is split evenly over
    its targets and the solver's runs on it, so an instance with more runs does not count
    more. ``instances`` restricts the ECDF to those instances (a dimension group). Failed runs and runs that never
    reach a target count as never. Targets come from :func:`instance_targets`; instances
    without targets are left out (listed in ``skipped``).

    ``auc`` is the area under the ECDF over log10(b) from b = 1 to the largest budget B of
    all records (the same B for every solver), divided by log10(B): computed exactly from
    the hitting times as the weighted mean of ``1 - log10(t) / log10(B)`` over the triples
    hit by B (0 for the others). 1 means every target hit at the first evaluation.

    Returns
    -------
    dict
        ``budgets`` (the grid, log-spaced from 1 to B unless given), ``max_budget``,
        ``targets`` (of :func:`instance_targets`), ``skipped``, ``solvers``: label ->
        ``ecdf`` (array over ``budgets``), ``auc``, ``instances``, ``triples``.
    """
    check_weighting(weighting)
    recs = as_records(records)
    fam = instance_families(recs, families)
    if instances is not None:
        keep = set(instances)
        recs = [r for r in recs if r["instance"] in keep]
    tg = instance_targets(recs, deltas, best_known)
    top = max_budget(recs)
    grid = (np.asarray(budgets, dtype=float) if budgets is not None
            else np.unique(np.round(np.geomspace(1, top, points), 6)))
    groups = grouped(recs, label)
    per_solver: dict[str, list[tuple[float, float]]] = {}
    ran: dict[str, list[str]] = {}
    skipped = [i for i in groups if not tg[i]["targets"]]
    for inst, by_label in groups.items():
        if not tg[inst]["targets"]:
            continue
        for lab in by_label:
            ran.setdefault(lab, []).append(inst)
    weights = {lab: instance_weights(ins, fam, weighting) for lab, ins in ran.items()}
    for inst, by_label in groups.items():
        targets = tg[inst]["targets"]
        if not targets:
            continue
        for lab, runs in by_label.items():
            w = weights[lab][inst] / (len(targets) * len(runs))
            per_solver.setdefault(lab, []).extend(
                (_hit_or_inf(r, t), w) for t in targets for r in runs)
    solvers = {lab: {"ecdf": weighted_ecdf(times, grid), "auc": log_auc(times, top),
                     "instances": len(ran[lab]), "families": len({fam[i] for i in ran[lab]}),
                     "triples": len(times)}
               for lab, times in per_solver.items()}
    used = [i for i in groups if tg[i]["targets"]]
    return {"budgets": grid, "max_budget": top, "targets": tg, "skipped": skipped, "solvers": solvers,
            "weighting": weighting, "families": {i: fam[i] for i in groups},
            "weighting_note": weighting_note(weighting, fam, used)}


# --------------------------------------------------------------------------- data profiles

def _dimension(runs: Sequence[Mapping[str, Any]]) -> int | None:
    return next((len(r["x"]) for r in runs if r.get("x")), None)


def data_profiles(records: Any, taus: Sequence[float] = (1e-1, 1e-3),
                  best_known: Mapping[str, float] | None = None, alphas: Sequence[float] | None = None,
                  points: int = 61, label: Callable[[dict[str, Any]], str] | None = None,
                  weight: str = "family", families: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Data profiles of Moré and Wild (2009) over the instances of the records.

    For tolerance tau, an (instance, run) pair is solved within alpha simplex gradients when
    its best-so-far value reaches ``f <= f_L + tau * (f_0 - f_L)`` within
    ``alpha * (d + 1)`` evaluations, d the instance's dimension (``len(x)`` of its records).
    ``f_L`` is the instance's best-known value (or best seen; see :func:`instance_targets`).

    Moré and Wild start every solver from one common x0, so ``f_0 = f(x0)``. Runs here
    start from their own random designs, so ``f_0`` is chosen per instance as the
    **median, over all runs of all solvers on the instance, of the value of each run's
    first feasible evaluation** (its first trace point); runs with no feasible evaluation
    do not enter it. If ``f_0 <= f_L`` the test is ``f <= f_L``.

    The profile of a solver is the weighted fraction of its (instance, run) pairs solved:
    ``weight="family"`` (the default) weighs each family it ran on equally (``families``:
    instance -> family, default the problem name), split evenly over the family's instances
    and their runs, as :func:`runtime_ecdf` does; ``weight="instance"`` weighs each instance
    equally (its runs share the instance's weight); ``weight="pair"`` is Moré and Wild's
    fraction of (instance, run) pairs, every run a problem. The last two agree when every
    instance has the same number of runs, all three when every family has one instance. Failed runs and runs that never reach the level count as
    unsolved. Instances without ``f_L``, without any feasible evaluation or without a
    known dimension are left out (``skipped``).

    Returns
    -------
    dict
        ``alphas`` (log-spaced from 1 / (d_max + 1) to the largest budget / (d_min + 1)
        unless given), ``taus``, ``f0`` and ``fL`` (instance -> value), ``source``
        (instance -> "best known"/"best seen"), ``dimension``, ``skipped``, ``profiles``:
        tau -> label -> array over ``alphas``, ``alpha_hits``: tau -> label -> list of
        (alpha at which solved or inf, weight).
    """
    taus = _check_deltas(taus, "data-profile tolerances")
    if weight not in ("family", "instance", "pair"):
        raise ConfigError(f"data profile weight {weight!r} is not accepted; use 'family', 'instance' "
                          "or 'pair'")
    best_known = best_known or {}
    recs = as_records(records)
    fam = instance_families(recs, families)
    groups = grouped(recs, label)
    f0: dict[str, float] = {}
    fl: dict[str, float] = {}
    src: dict[str, str] = {}
    dims: dict[str, int] = {}
    skipped = []
    for inst, by_label in groups.items():
        runs = [r for rs in by_label.values() for r in rs]
        ref = reference_value(runs, best_known.get(inst))
        f, source = ref.f, ref.source
        firsts = [r["trace"][0][1] for r in runs if r["trace"]]
        d = _dimension(runs)
        if f is None or not firsts or d is None:
            skipped.append(inst)
            continue
        f0[inst], fl[inst], src[inst], dims[inst] = quantile(firsts, 0.5), f, source, d
    ran: dict[str, list[str]] = {}
    pairs: dict[str, int] = {}
    for inst in f0:
        for lab, runs in groups[inst].items():
            ran.setdefault(lab, []).append(inst)
            pairs[lab] = pairs.get(lab, 0) + len(runs)
    iw = {lab: instance_weights(ins, fam, "instance" if weight == "pair" else weight)
          for lab, ins in ran.items()}
    hits: dict[float, dict[str, list[tuple[float, float]]]] = {t: {} for t in taus}
    for tau in taus:
        for inst in f0:
            level = fl[inst] + tau * max(0.0, f0[inst] - fl[inst])
            for lab, runs in groups[inst].items():
                w = 1.0 / pairs[lab] if weight == "pair" else iw[lab][inst] / len(runs)
                hits[tau].setdefault(lab, []).extend(
                    (_hit_or_inf(r, level) / (dims[inst] + 1), w) for r in runs)
    if alphas is None:
        if dims:
            lo = 1.0 / (max(dims.values()) + 1)
            hi = max(max_budget([r for rs in groups[i].values() for r in rs]) / (dims[i] + 1)
                     for i in dims)
            grid = np.geomspace(lo, max(hi, lo), points)
        else:
            grid = np.array([1.0])
    else:
        grid = np.asarray(alphas, dtype=float)
    profiles = {tau: {lab: weighted_ecdf(h, grid) for lab, h in by.items()} for tau, by in hits.items()}
    note = (weighting_note(weight, fam, list(f0)) if weight != "pair" else
            f"Weighting: every (instance, run) pair weighs the same ({len(f0)} instances).")
    return {"alphas": grid, "taus": taus, "f0": f0, "fL": fl, "source": src, "dimension": dims,
            "weight": weight, "skipped": skipped, "profiles": profiles, "alpha_hits": hits,
            "weighting_note": note}


# --------------------------------------------------------------------------- ranking across instances

def rank_solvers(records: Any = None, alpha: float = 0.05,
                 label: Callable[[dict[str, Any]], str] | None = None,
                 scores: Mapping[str, Mapping[str, float]] | None = None,
                 control: str | None = None, *, families: Mapping[str, str] | None = None,
                 weighting: str = "family", best_known: Mapping[str, float] | None = None,
                 precision: float | Mapping[str, float | None] | None = FINEST_PRECISION) -> dict[str, Any]:
    """Rank solvers across instances: mean rank, Friedman test, Holm post-hoc, CD (Demšar 2006).

    Per instance, each solver's score is the median of its runs' final values, a failed
    run or one without a feasible design counting as ``+inf`` (worst). Only instances on
    which every solver ran enter (the others are listed in ``dropped``). ``scores``
    (instance -> solver -> score, smaller better) may be given instead of records.

    Ties: scores within ``precision * |f*|`` of each other (:func:`tie_tolerance`, the
    finest target) are made equal by :func:`snap_ties` before ranking, so differences no
    target can see decide no rank and no test. f* is the instance's `reference_value` (the
    one f* rule): of its records with ``best_known``, or, when only ``scores`` are given, of
    ``best_known`` alone (no f* known: the tie distance is ``precision`` itself, never a
    score of the row). ``precision`` is one number or instance -> precision (each instance's
    own; missing or None: FINEST_PRECISION); ``precision=None`` compares exactly.

    Scores are ranked per instance (1 = smallest, ties averaged). The **blocks** of the tests
    are the families (``weighting="family"``, the default; ``families``: instance -> family,
    default the problem name), each family's ranks being the mean of its instances' ranks,
    or the instances (``weighting="instance"``). The mean ranks are the means over the
    blocks, so a family weighs the same however many instances it has, and a suite whose
    instances of one family are duplicated gives the same ranks and tests.

    With k >= 3 solvers: Friedman's test in its general form for tied or averaged block
    ranks (Conover 1999), T = (k - 1) sum_j (S_j - N(k+1)/2)^2 / (sum r^2 - N k (k+1)^2 / 4),
    S_j the rank sums over the N blocks, chi-square with k - 1 degrees of freedom (with
    integer ranks this is ``scipy.stats.friedmanchisquare`` with its tie correction), the
    uncorrected statistic of Demšar's eq. (``chi2_demsar``, 12N/(k(k+1)) [sum R_j^2 -
    k(k+1)^2/4]) and Iman and Davenport's F. With k = 2: the Wilcoxon signed-rank test on
    the paired block scores (per instance: the scores; per family: the mean ranks).
    The post-hoc compares every pair with z = (R_i - R_j) / sqrt(k(k+1)/(6N)), two-sided
    normal p, Holm-adjusted over the k(k-1)/2 pairs; ``vs_control`` compares each solver with
    ``control`` (default: the best mean rank), Holm over k - 1. ``cd`` is Nemenyi's critical
    difference q_alpha sqrt(k(k+1)/(6N)), q_alpha the studentized range quantile / sqrt(2).

    Returns
    -------
    dict
        ``solvers``, ``instances``, ``dropped``, ``scores``, ``ranks`` (instance -> solver ->
        rank), ``mean_ranks``, ``weighting``, ``families`` (instance -> family), ``blocks``
        (block -> solver -> rank), ``tolerance`` (instance -> tie distance), ``test`` (name,
        statistic, p, and for Friedman ``chi2_demsar``, ``iman_davenport_F``,
        ``iman_davenport_p``; None when N < 2 or k < 2), ``pairs`` (a, b, z, p, p_holm,
        significant), ``vs_control``, ``control``, ``cd``, ``alpha``, ``note``,
        ``weighting_note``.
    """
    from scipy import stats as ss

    check_weighting(weighting)
    if scores is None and records is None:
        raise ConfigError("rank_solvers needs records or scores")
    best_known = best_known or {}
    fstar: dict[str, float | None] = {}
    fam: dict[str, str] = dict(families or {})
    if scores is None:
        scores = {}
        for inst, by_label in grouped(records, label).items():
            scores[inst] = {lab: quantile([_final(r) for r in runs], 0.5)
                            for lab, runs in by_label.items()}
            fstar[inst] = reference_value([r for rs in by_label.values() for r in rs],
                                          best_known.get(inst)).f
        fam = instance_families(records, families)
    solvers = sorted({s for sc in scores.values() for s in sc})
    instances = [i for i, sc in scores.items() if all(s in sc for s in solvers)]
    dropped = [i for i in scores if i not in instances]
    fam = {i: fam.get(i) or i for i in scores}
    k, n = len(solvers), len(instances)
    out: dict[str, Any] = {"solvers": solvers, "instances": instances, "dropped": dropped,
                           "scores": {i: dict(scores[i]) for i in instances}, "alpha": alpha,
                           "ranks": {}, "mean_ranks": {}, "test": None, "pairs": [],
                           "vs_control": [], "control": None, "cd": None, "weighting": weighting,
                           "families": {i: fam[i] for i in instances}, "blocks": {}, "tolerance": {},
                           "weighting_note": weighting_note(weighting, fam, instances)}
    if k == 0 or n == 0:
        out["note"] = "No instance on which every solver ran: no ranking."
        return out
    mat = np.array([[scores[i][s] for s in solvers] for i in instances], dtype=float)
    if precision is not None:
        for row, inst in enumerate(instances):
            # the one f* rule: from the records, or (scores only) the caller's f* through the
            # same rule with no runs; no f* means the tie distance is the precision itself
            f = fstar[inst] if inst in fstar else reference_value([], best_known.get(inst)).f
            p = precision.get(inst) if isinstance(precision, Mapping) else precision
            tol = tie_tolerance(f, FINEST_PRECISION if p is None else p)
            out["tolerance"][inst] = tol
            mat[row] = snap_ties(mat[row], tol)
    ranks = ss.rankdata(mat, axis=1)
    out["ranks"] = {i: dict(zip(solvers, map(float, row))) for i, row in zip(instances, ranks)}
    if weighting == "family":
        block_names = list(dict.fromkeys(fam[i] for i in instances))
        blocks = np.array([ranks[[j for j, i in enumerate(instances) if fam[i] == b]].mean(axis=0)
                           for b in block_names])
    else:
        block_names, blocks = list(instances), ranks
    nb = len(block_names)
    mean = blocks.mean(axis=0)
    out["blocks"] = {b: dict(zip(solvers, map(float, row))) for b, row in zip(block_names, blocks)}
    out["mean_ranks"] = dict(zip(solvers, map(float, mean)))
    what = "families" if weighting == "family" else "instances"
    if k < 2 or nb < 2:
        out["note"] = (f"{k} solver(s) on {nb} {what}: no test (needs 2 solvers and 2 {what}). "
                       + out["weighting_note"])
        return out
    if k == 2:
        paired = mat if weighting == "instance" else blocks
        d = paired[:, 0] - paired[:, 1]
        if weighting == "instance":
            d = ranks[:, 0] - ranks[:, 1]
        if np.all(d == 0):
            out["test"] = {"name": "Wilcoxon signed-rank", "statistic": None, "p": 1.0}
        else:
            # an infinite score (nothing feasible) becomes a value beyond every finite one,
            # so its difference is the largest in magnitude; two infinities tie (dropped)
            big = float(np.abs(paired[np.isfinite(paired)]).max(initial=0.0)) * 10 + 1
            finite = np.where(np.isfinite(paired), paired, big)
            w = ss.wilcoxon(finite[:, 0], finite[:, 1])
            out["test"] = {"name": "Wilcoxon signed-rank", "statistic": float(w.statistic),
                           "p": float(w.pvalue)}
        out["note"] = (f"Two solvers: Wilcoxon signed-rank on the paired {'scores' if weighting == 'instance' else 'family mean ranks'} "
                       f"over {nb} {what} (Friedman not applicable). " + out["weighting_note"])
    else:
        sums = blocks.sum(axis=0)
        denom = float((blocks ** 2).sum()) - nb * k * (k + 1) ** 2 / 4
        if denom <= 1e-12:  # every block a k-way tie: no evidence at all
            fr_stat, fr_p = 0.0, 1.0
        else:
            fr_stat = float((k - 1) * ((sums - nb * (k + 1) / 2) ** 2).sum() / denom)
            fr_p = float(ss.chi2.sf(fr_stat, k - 1))
        chi2 = 12 * nb / (k * (k + 1)) * (float((mean ** 2).sum()) - k * (k + 1) ** 2 / 4)
        den = nb * (k - 1) - chi2
        ff = (nb - 1) * chi2 / den if den > 0 else INF
        out["test"] = {"name": "Friedman", "statistic": fr_stat, "p": fr_p,
                       "chi2_demsar": chi2, "iman_davenport_F": ff,
                       "iman_davenport_p": float(ss.f.sf(ff, k - 1, (k - 1) * (nb - 1)))
                       if math.isfinite(ff) else 0.0}
        out["note"] = (f"Friedman test over {nb} {what} ({n} instances) and {k} solvers; post-hoc "
                       f"z-tests on mean ranks, Holm-adjusted, alpha = {alpha:g} (Demšar 2006). "
                       + out["weighting_note"])
    if precision is not None:
        if isinstance(precision, Mapping):
            ps = {FINEST_PRECISION if precision.get(i) is None else precision[i] for i in instances}
            within = f"{ps.pop():g}" if len(ps) == 1 else "each instance's own precision times"
        else:
            within = f"{precision:g}"
        out["note"] += f" Scores within {within} |f*| of each other (the finest target) are ties."
    se = math.sqrt(k * (k + 1) / (6 * nb))
    pairs = []
    for a in range(k):
        for b in range(a + 1, k):
            z = (mean[a] - mean[b]) / se
            pairs.append({"a": solvers[a], "b": solvers[b], "z": float(z),
                          "p": float(2 * ss.norm.sf(abs(z)))})
    for pr, adj in zip(pairs, holm([p["p"] for p in pairs])):
        pr["p_holm"] = float(adj)
        pr["significant"] = bool(adj < alpha)
    out["pairs"] = pairs
    ctrl = control if control is not None else solvers[int(np.argmin(mean))]
    if ctrl not in solvers:
        raise ConfigError(f"control {ctrl!r} is not one of the ranked solvers {solvers}")
    c = solvers.index(ctrl)
    vs = [{"solver": s, "z": float((mean[c] - mean[j]) / se),  # Demšar's sign: > 0 is better
           "p": float(2 * ss.norm.sf(abs((mean[c] - mean[j]) / se)))}
          for j, s in enumerate(solvers) if j != c]
    for row, adj in zip(vs, holm([v["p"] for v in vs])):
        row["p_holm"] = float(adj)
        row["significant"] = bool(adj < alpha)
    out["vs_control"], out["control"] = vs, ctrl
    q = float(ss.studentized_range.ppf(1 - alpha, k, np.inf)) / math.sqrt(2)
    out["cd"] = q * se
    return out
