"""Reports of a results directory, computed from its stored records only."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any


from . import stats
from .errors import ConfigError
from .store import ResultsStore
from .tables import Table

__all__ = ["table_v", "runs_tables", "sweep_table", "statistics", "reference_comparison",
           "write_report"]


def _context(records: Sequence[dict[str, Any]], manifest: dict[str, Any]) -> str:
    problems = sorted({r["problem"] for r in records})
    params = {k: v for r in records for k, v in r["params"].items()}
    varying = set(stats._varying(records, "params"))
    fixed = ", ".join(f"{k}={v}" for k, v in params.items() if k not in varying)
    seeds = len({r["seed"] for r in records})
    machine = manifest.get("cpu", "unknown CPU")
    return (f"Problem {', '.join(problems)} ({fixed}); {seeds} seeds per solver; "
            f"machine: {machine}, Python {manifest.get('python', '?')}.")


def table_v(rows: Sequence[dict[str, Any]], context: str = "") -> Table:
    """The paper's Table V, one row per solver (group), with evaluations and feasibility."""
    t = Table(
        title="Table V: final values of independent runs, per solver",
        columns=["solver", "budget", "runs", "feasible", "failed", "nfev/run", "time (s)",
                 "best", "worst", "mean", "median", "std"],
        rows=[[r["label"], "own" if r["budget"] is None else r["budget"], r["runs"], r["feasible_runs"],
               r["failed_runs"], r["nfev"], r["total_time_s"], r["best"], r["worst"], r["mean"],
               r["median"], r["std"]]
              for r in rows],
        digits=[0, 0, 0, 0, 0, 0, 2, 6, 6, 6, 6, 6],
        caption=("Final objective value f of each run (minimized); statistics over the runs "
                 "that finished with a feasible design; std with ddof = 1; time is the sum of "
                 "the runs' wall times; budget = evaluations allowed per run (own: the solver's own "
                 "termination). " + context),
        note=("f to 6 decimals; time in seconds; nfev/run = mean evaluations per run; budget = "
              "evaluations allowed per run (own: the solver's own termination only)."),
    )
    return t.bold_min([7, 8, 9, 10, 11])


def runs_tables(records: Sequence[dict[str, Any]], variables: Sequence[str] | None = None) -> list[Table]:
    """The paper's Tables II to IV: one row per run with the design variables and f."""
    out = []
    for g in stats.group_records(records):
        d = max((len(r["x"]) for r in g["runs"] if r["x"]), default=0)
        names = list(variables or [])[:d] or [f"x{i}" for i in range(d)]
        rows = []
        for r in g["runs"]:
            x = r["x"] or [None] * d
            rows.append([r["seed"], *x, r["fun"], r["nfev"], r["status"] if r["status"] != "ok"
                         else ("ok" if r["feasible"] else "infeasible")])
        t = Table(title=f"Results of {len(rows)} independent runs: {g['label']}",
                  columns=["seed", *names, "f", "nfev", "status"], rows=rows,
                  digits=[0] + [4] * d + [6, 0, 0],
                  caption=f"Best feasible design of each run of {g['label']} (variables to 4 "
                          f"decimals, f to 6; the CSV file and runs.jsonl hold full precision, which "
                          f"matters for a design on a constraint boundary).")
        out.append(t.bold_min([d + 1]))
    return out


def sweep_table(records: Sequence[dict[str, Any]], variables: Sequence[str] | None = None,
                report_keys: Sequence[str] = ()) -> Table | None:
    """Table VI: the best design per value of the one swept parameter, per solver."""
    varying = stats._varying(records, "params")
    if len(varying) != 1:
        return None
    key = varying[0]
    rows = []
    groups = stats.group_records(records)
    for g in groups:
        ok = [r for r in g["runs"] if r["status"] == "ok" and r["feasible"]]
        if not ok:
            continue
        best = min(ok, key=lambda r: r["fun"])
        diag = best.get("diagnostics") or {}
        rows.append([g["solver"], g["params"][key], *best["x"], best["fun"],
                     *[diag.get(k) for k in report_keys]])
    if not rows:
        return None
    d = len(rows[0]) - 3 - len(report_keys)
    names = list(variables or [])[:d] or [f"x{i}" for i in range(d)]
    return Table(title=f"Table VI: best design for each {key}",
                 columns=["solver", key, *names, "f", *[f"max {k}" for k in report_keys]],
                 rows=rows, digits=[0, 2] + [4] * d + [6] + [4] * len(report_keys),
                 caption=f"Best of the runs for each value of {key}; "
                         f"{', '.join(report_keys) or 'no'} diagnostics at that design (rounded; "
                         f"full precision in the CSV file).")


def statistics(records: Sequence[dict[str, Any]], target: float | None = None,
               alpha: float = 0.05) -> dict[str, Any]:
    """Mann-Whitney U (two-sided, Holm-corrected) and mean ranks, success rate and ERT.

    Solvers are compared only within one parameter set (runs of a sweep optimize
    different objectives); ``comparisons`` has one entry per parameter set that has
    two or more solvers. ``ert`` (with a target) covers every group.
    """
    groups = stats.group_records(records)
    by_params: dict[str, list[dict[str, Any]]] = {}
    for g in groups:
        by_params.setdefault(json.dumps([g["problem"], g["params"]], sort_keys=True), []).append(g)
    comparisons = []
    for gs in by_params.values():
        if len(gs) < 2:
            continue
        samples = {g["label"]: stats.finals(g["runs"]) for g in gs}
        pairs = stats.pairwise_mannwhitney(samples)
        ranks = stats.mean_ranks(samples)
        best = min(ranks, key=ranks.get) if ranks else None
        tied = []
        for label in ranks:
            pair = next((p for p in pairs if {p["a"], p["b"]} == {label, best}), None)
            if label != best and pair is not None and pair["p_holm"] >= alpha:
                tied.append(label)
        comparisons.append({"problem": gs[0]["problem"], "params": gs[0]["params"], "pairs": pairs,
                            "mean_ranks": ranks, "best": best, "not_significantly_worse": tied})
    out: dict[str, Any] = {"alpha": alpha, "comparisons": comparisons}
    if target is not None:
        out["target"] = target
        out["ert"] = {g["label"]: stats.ert([r for r in g["runs"] if r["status"] == "ok"], target)
                      for g in groups}
    return out


def problem_of(records: Sequence[dict[str, Any]]) -> Any:
    """The problem instance of the records if they share one problem and parameter set, else None."""
    from . import get_problem

    keys = {(r["problem"], json.dumps(r["params"], sort_keys=True)) for r in records}
    if len(keys) != 1:
        return None
    try:
        return get_problem(records[0]["problem"], **records[0]["params"])
    except Exception:  # a plugin not installed here: report without its extras
        return None


def _reference(problem: Any) -> dict[str, Any]:
    try:
        return (problem.reference_results() or {}) if problem is not None else {}
    except Exception:
        return {}


def reference_comparison(problem: Any, rows: Sequence[dict[str, Any]]) -> Table | None:
    """Published results (shipped by the problem plugin) beside the measured ones."""
    ref = _reference(problem)
    if not ref.get("table_v"):
        return None
    by_solver = {r["solver"]: r for r in rows}
    out_rows, notes = [], []
    for solver, pub in ref["table_v"].items():
        meas = by_solver.get(solver)
        for stat in ("best", "worst", "mean", "std"):
            if stat not in pub:
                continue
            m = None if meas is None else meas[stat]
            diff = None if m is None else m - pub[stat]
            out_rows.append([solver, stat, pub[stat], m, diff])
        if meas is not None and meas["best"] is not None:
            d = meas["best"] - pub["best"]
            verdict = ("agrees to the printed precision" if abs(d) < 0.5 * 10 ** -ref.get("digits", 4)
                       else f"differs by {d:+.4f}")
            notes.append(f"{solver}: measured best {meas['best']:.6f}, published {pub['best']}: {verdict}.")
    if not out_rows:
        return None
    return Table(title=f"Published results beside the measured ones ({ref.get('source', '')})",
                 columns=["solver", "statistic", "published", "measured", "measured - published"],
                 rows=out_rows, digits=[0, 0, 4, 6, 6],
                 caption=ref.get("caption", "Published values as printed; measured values from "
                                            "this results directory."),
                 note=" ".join(notes + ([ref["remark"]] if ref.get("remark") else [])))


def published_designs(problem: Any) -> Table | None:
    """The published designs (``reference_results()["designs"]``) re-evaluated exactly."""
    ref = _reference(problem)
    designs = ref.get("designs")
    if not designs:
        return None
    f = problem.evaluate([d["x"] for d in designs]).f
    rows = [[d["label"], *d["x"], d["f"], float(fx), float(fx) - d["f"]] for d, fx in zip(designs, f)]
    names = [v.name for v in problem.variables]
    diffs = [r[-1] for r in rows]
    return Table(title=f"Published designs re-evaluated ({ref.get('source', '')})",
                 columns=["design", *names, "f published", "f exact", "exact - published"], rows=rows,
                 digits=[0] + [4] * len(names) + [4, 6, 6],
                 caption="Each published design, as printed, evaluated by this problem plugin.",
                 note=f"The published f values differ from the exact ones by {min(diffs):+.6f} to "
                      f"{max(diffs):+.6f}.")


def _variables(records: Sequence[dict[str, Any]]) -> tuple[list[str] | None, tuple[str, ...]]:
    from . import get_problem

    try:
        p = get_problem(records[0]["problem"], **records[0]["params"])
        return [v.name for v in p.variables], tuple(p.report_keys)
    except Exception:
        return None, ()


def write_report(path: str | Path, target: float | None = None, html: bool = False,
                 plots: bool = True) -> str:
    """Write every table (Markdown, CSV, LaTeX), ``summary.json`` and plots; return the terminal text."""
    store = ResultsStore(path)
    records = store.records()
    if not records:
        raise ConfigError(f"{str(path)!r} holds no run records ({store.runs_path.name} missing or empty)")
    manifest = store.manifest()
    rows = stats.summarize(records)
    context = _context(records, manifest)
    variables, report_keys = _variables(records)
    out = Path(path)
    tv = table_v(rows, context)
    tables = {"table5": tv}
    for i, t in enumerate(runs_tables(records, variables)):
        tables[f"runs-{i + 1}"] = t
    sw = sweep_table(records, variables, report_keys)
    if sw is not None:
        tables["table6"] = sw
    single = problem_of(records)
    ref = reference_comparison(single, rows)
    if ref is not None:
        tables["published"] = ref
    pub_designs = published_designs(single)
    if pub_designs is not None:
        tables["published-designs"] = pub_designs
    st = statistics(records, target)
    stats_table = _stats_table(st)
    if stats_table is not None:
        tables["stats"] = stats_table
    md, tex = [], []
    for name, t in tables.items():
        (out / f"{name}.csv").write_text(t.to_csv())
        md.append(t.to_markdown())
        tex.append(t.to_latex(label=f"tab:{name}"))
    (out / "report.md").write_text("\n".join(md))
    (out / "report.tex").write_text("\n".join(tex))
    (out / "table5.md").write_text(tv.to_markdown())
    (out / "table5.tex").write_text(tv.to_latex(label="tab:table5"))
    summary = {"problem": sorted({r["problem"] for r in records}), "context": context,
               "rows": rows, "solvers": {r["label"]: r for r in rows}, "statistics": st}
    from .runner import json_safe

    (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2) + "\n")
    images: list[Path] = []
    if plots:
        from . import plots as _plots

        images = _plots.make_all(records, out, target)
    if html:
        from .html import write_html

        write_html(out / "report.html", tables, images, manifest)
    text = [tv.to_text()]
    if ref is not None:
        text += ["", ref.to_text()]
    if pub_designs is not None:
        text += ["", pub_designs.to_text()]
    if sw is not None:
        text += ["", sw.to_text()]
    if stats_table is not None:
        text += ["", stats_table.to_text()]
    return "\n".join(text)


def _stats_table(st: dict[str, Any]) -> Table | None:
    ert = st.get("ert", {})
    rows = []
    for comp in st["comparisons"]:
        for label, rank in sorted(comp["mean_ranks"].items(), key=lambda kv: kv[1]):
            mark = ("best" if label == comp["best"]
                    else ("≈ best" if label in comp["not_significantly_worse"] else ""))
            rows.append([label, rank, mark] + ([ert[label]["success_rate"], ert[label]["ert"]] if ert else []))
    compared = {r[0] for r in rows}
    for label, e in ert.items():  # groups without a competitor still get their ERT
        if label not in compared:
            rows.append([label, None, "", e["success_rate"], e["ert"]])
    if not rows:
        return None
    cols, digits = ["solver", "mean rank", "vs best"], [0, 2, 0]
    if ert:
        cols += ["success rate", "ERT (evals)"]
        digits += [2, 0]
    note = (f"Pairwise two-sided Mann-Whitney U on final values, Holm-corrected at alpha = "
            f"{st['alpha']}, between solvers on the same problem parameters; '≈ best' = not "
            f"significantly worse than the best mean rank.")
    if ert:
        note += (f" Target f <= {st['target']}; ERT = evaluations of all runs until success or their "
                 f"end, divided by the successes.")
    return Table(title="Ranking and statistical comparison", columns=cols, rows=rows, digits=digits,
                 note=note)
