"""Statistics computed from stored run records only (never from live objects)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..data.schema import INF, STOP_REASONS, final_value, normalize, solver_labels

__all__ = ["group_records", "label_records", "summarize", "finals"]


def _key(rec: dict[str, Any]) -> tuple[str, str, str, str, str]:
    dump = lambda o: json.dumps(o, sort_keys=True)  # noqa: E731
    return (rec["instance"], dump(rec["params"]), rec["solver"], dump(rec["options"]),
            dump(rec.get("budget")))


def _run_index(rec: dict[str, Any]) -> int:
    return rec.get("run_index", rec.get("seed", 0))


def label_records(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Normalized copies of ``records`` carrying ``label`` (`pkmbench.analysis.solver_labels`).

    Label a whole report's records once, so that a solver variant has one name (and one
    style) in every table and figure of it.
    """
    recs = [normalize(r) for r in records]
    return [{**r, "label": lab} for r, lab in zip(recs, solver_labels(recs))]


def group_records(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Group records by (instance, solver, options, budget), sorted by instance and label.

    Each group's ``label`` is the records' ``label`` when they carry one (`label_records`),
    else `pkmbench.analysis.solver_labels` of these records: the solver name, extended by
    the options that distinguish its variants and by the budget when one solver ran at
    several on one instance. The order does not depend on the order of the records.
    """
    if not records or not all("label" in r for r in records):
        records = label_records(records)
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for rec in records:
        groups.setdefault(_key(rec), []).append(rec)
    out = []
    for runs in groups.values():
        runs.sort(key=_run_index)
        r0 = runs[0]
        out.append({"instance": r0["instance"], "problem": r0["problem"], "params": r0["params"],
                    "solver": r0["solver"], "options": r0["options"], "budget": r0.get("budget"),
                    "label": r0["label"], "runs": runs})
    out.sort(key=lambda g: (g["instance"], g["label"]))
    return out


def finals(runs: Sequence[dict[str, Any]]) -> np.ndarray:
    """Final values of every run (`pkmbench.data.schema.final_value`): ``inf`` for a run that
    failed or found nothing feasible (worst, as in the rankings), so a solver cannot gain by failing."""
    return np.array([final_value(r) for r in runs], dtype=float)


def summarize(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Final-value statistics per group, with evaluations and feasibility counts.

    ``best``/``worst``/``mean``/``median``/``std`` are over the final values of the
    runs that finished (status ok) with a feasible design; ``std`` is the sample
    standard deviation (ddof = 1, as MATLAB's ``std``; None for a single run). ``total_time_s`` is the sum
    of the runs' wall times; ``nfev`` the mean evaluations per run.
    """
    rows = []
    for g in group_records(records):
        runs = g["runs"]
        ok = [r for r in runs if r["status"] == "ok"]
        vals = np.array([v for v in map(final_value, ok) if v < INF])
        best_run = min((r for r in ok if final_value(r) < INF), key=final_value, default=None)
        stat = lambda fn: float(fn(vals)) if len(vals) else None  # noqa: E731
        rows.append({
            "label": g["label"], "instance": g["instance"], "problem": g["problem"], "params": g["params"],
            "solver": g["solver"], "options": g["options"], "budget": g["budget"],
            "runs": len(runs), "ok_runs": len(ok), "failed_runs": len(runs) - len(ok),
            "feasible_runs": len(vals),
            "best": stat(np.min), "worst": stat(np.max), "mean": stat(np.mean),
            "median": stat(np.median),
            "std": float(np.std(vals, ddof=1)) if len(vals) > 1 else None,  # ddof = 1: none for one run
            "total_time_s": float(sum(r["wall_s"] for r in runs)),
            "objective_s": float(sum(r["objective_s"] for r in runs)),
            "nfev": float(np.mean([r["nfev"] for r in runs])) if runs else 0.0,
            "nfev_total": int(sum(r["nfev"] for r in runs)),
            "best_x": None if best_run is None else best_run["x"],
            "best_run_index": None if best_run is None else _run_index(best_run),
            "stop_reasons": {k: sum(1 for r in runs if r.get("stop_reason") == k)
                             for k in STOP_REASONS},
        })
    return rows
