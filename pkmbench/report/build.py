"""Reports of a results directory, computed from its stored records only.

Every instance is reported from its own records: its problem, variables, best-known
value and published reference are resolved from the records' problem name and
parameters. Paper-specific titles come only from a problem's `Reference`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import summary as stats
from ..data.manifest import instance_facts, planned_ids, style_slots
from ..data.schema import BEATEN_RTOL, ReferenceValue, final_value, json_safe, normalize as normalize_record, reference_value, slug, value_text
from ..data.files import atomic_write
from ..errors import ConfigError
from ..plugin.registry import get_problem
from .render import Renderer
from .pages import remove_unasked_pages
from .tables import Table

__all__ = ["InstanceReport", "instance_reports", "summary_table", "runs_tables", "grid_tables",
           "stats_table", "fixed_budget_table", "reference_comparison", "published_designs",
           "write_report", "select_records", "verdict"]

#: fractions of the budget at which the fixed-budget view reads the best-so-far value
BUDGET_FRACTIONS = (0.01, 0.1, 1.0)
#: default precision of the per-instance ERT target: f* + PRECISION |f*|
PRECISION = 1e-3


@dataclass
class InstanceReport:
    """One instance's records with what its plugin says about it."""

    name: str
    problem_name: str
    params: dict[str, Any]
    records: list[dict[str, Any]]
    problem: Any = None            # the Problem, or None when the plugin is not installed here
    variables: list[str] = field(default_factory=list)
    tex: list[str] = field(default_factory=list)
    report_keys: tuple[str, ...] = ()
    reference: Any = None
    published: Any = None          # the published designs' f as evaluated by the plugin, or why not
    plugin_warning: str | None = None  # one line when the plugin failed while asked for its facts
    f_star: float | None = None
    f_star_source: str = "best seen"
    reference_value: ReferenceValue | None = None
    dim: int = 0

    @property
    def titles(self) -> Mapping[str, str]:
        return getattr(self.reference, "titles", {}) or {}

    def title(self, table: str, text: str) -> str:
        """``text``, with the source's own name of the table when its reference gives one."""
        src = self.titles.get(table)
        return f"{text} (cf. {src} of {self.reference.source})" if src else text


def _plugin_facts(problem: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """What the report needs from a problem plugin, as plain data: its variables, report keys,
    reference (with its published designs evaluated by the plugin) and best-known f. Each hook's
    failure costs only its own part; construction failing raises (the caller reports it)."""
    prob = get_problem(problem, **params)
    out: dict[str, Any] = {"variables": [v.name for v in prob.variables],
                           "tex": [f"${v.tex}$" if getattr(v, "tex", "") else "" for v in prob.variables],
                           "report_keys": tuple(prob.report_keys), "reference": None, "known": None,
                           "published": None}
    try:
        out["reference"] = prob.reference()
    except Exception:
        out["reference"] = None
    try:
        bk = prob.best_known()
        out["known"] = float(bk.f) if bk is not None else None
    except Exception:  # a broken plugin hook never costs the report
        out["known"] = None
    designs = getattr(out["reference"], "designs", ()) if out["reference"] is not None else ()
    if designs:
        try:
            out["published"] = [float(v) for v in prob.evaluate([list(d.x) for d in designs]).f]
        except Exception as e:  # a broken reference never costs the report
            out["published"] = f"{type(e).__name__}: {e}"
    return out


def _resolve(name: str, records: list[dict[str, Any]]) -> InstanceReport:
    """The instance's report data; the plugin's code (construction, ``reference``, ``best_known``,
    the published designs' evaluation) runs through `pkmbench.run.plan.plugin_call`: here for a
    built-in plugin, else in an isolated child, so a third-party plugin that crashes, hangs or
    raises there costs its extras (one line on stderr), never the report."""
    import sys

    from ..run.plan import builtin, plugin_call
    from ..plugin.registry import problems as _problems

    r0 = records[0]
    rep = InstanceReport(name, r0["problem"], dict(r0["params"]), records)
    known = None
    try:
        cls = _problems.get(r0["problem"])
    except Exception:  # the plugin is not installed here: report without its extras
        cls = None
    facts = None
    if cls is not None:
        try:
            facts = plugin_call(_plugin_facts, r0["problem"], dict(r0["params"]), trusted=builtin(cls),
                                what=f"problem {r0['problem']!r}", hook="construction, reference() or best_known()", timeout=60.0)
        except KeyboardInterrupt:
            raise
        except Exception as e:
            line = f"WARNING: {name}: {str(e).splitlines()[0] if str(e) else type(e).__name__}; reported without the plugin's extras"
            print(line, file=sys.stderr)
            rep.plugin_warning = line
            facts = None
    rep.problem = None
    if facts is not None:
        rep.variables, rep.tex = list(facts["variables"]), list(facts["tex"])
        rep.report_keys = tuple(facts["report_keys"])
        rep.reference = facts["reference"]
        rep.published = facts["published"]
        known = facts["known"]
    rep.reference_value = reference_value(records, known)
    rep.f_star, rep.f_star_source = rep.reference_value.f, rep.reference_value.source
    d = max((len(r["x"]) for r in records if r.get("x")), default=0)
    rep.dim = d or len(rep.variables)
    if not rep.variables:
        rep.variables = [f"x{i}" for i in range(rep.dim)]
        rep.tex = [""] * rep.dim
    return rep


def instance_reports(records: Sequence[dict[str, Any]]) -> list[InstanceReport]:
    """The records split by instance, each resolved from its own records, in `_instance_order`."""
    by: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        by.setdefault(r["instance"], []).append(r)
    reps = [_resolve(name, recs) for name, recs in by.items()]
    return sorted(reps, key=_instance_order)


def _instance_order(rep: InstanceReport) -> tuple[Any, ...]:
    """Problem by problem, each problem's instances by their parameter values (numbers as numbers)."""
    values = tuple((k, (0, v, "") if isinstance(v, (int, float)) and not isinstance(v, bool) else (1, 0, str(v)))
                   for k, v in sorted(rep.params.items()))
    return (rep.problem_name, values, rep.name)


def _canonical_names(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One instance name per (problem, parameters): records made by different commands may
    have named one instance differently (the smallest name is kept, deterministically)."""
    key = lambda r: (r["problem"], json.dumps(r["params"], sort_keys=True))  # noqa: E731
    names: dict[tuple[str, str], str] = {}
    for r in records:
        k = key(r)
        names[k] = min(names.get(k, r["instance"]), r["instance"])
    return [{**r, "instance": names[key(r)]} for r in records]


def select_records(store: Any, run_ids: Any = None) -> tuple[list[dict[str, Any]], str]:
    """The stored records a report covers, and a sentence saying which.

    ``run_ids``: a mapping run id -> instance name (what a run command planned; records are
    reported under the plan's instance names), a set of run ids, ``"all"`` or ``None`` (the
    runs the last run command recorded in the manifest planned; all if none did).
    """

    records = [normalize_record(r) for r in store.records()]
    if run_ids == "all":
        return _canonical_names(records), f"all {len(records)} stored runs"
    what = "the runs of this command"
    if run_ids is None:
        invs = [i for i in store.manifest().get("invocations", []) if isinstance(i, dict) and i.get("plan")]
        if not invs:
            return _canonical_names(records), f"all {len(records)} stored runs"
        run_ids = planned_ids(invs[-1]["plan"], records)
        what = (f"the runs planned by the last run command ({invs[-1].get('command', '?')}); "
                f"--all reports all {len(records)}")
    chosen = [r for r in records if r["run_id"] in run_ids]
    if isinstance(run_ids, Mapping):
        chosen = [{**r, "instance": run_ids[r["run_id"]]} for r in chosen]
    return chosen, f"{len(chosen)} runs: {what}"


# -- per-instance tables -------------------------------------------------------------------

def _budget_text(b: Any) -> str:
    return "own" if b is None else str(int(b))


def summary_table(rep: InstanceReport, rows: Sequence[dict[str, Any]], context: str = "") -> Table:
    """Final values per solver: budget, runs, failures, evaluations, time, best ... std."""
    budgets = {r["budget"] for r in rows}
    warn = ""
    used = [r["nfev"] for r in rows if r["nfev"]]
    if len(budgets) > 1:
        shown = ", ".join(f"{r['label']} {_budget_text(r['budget'])}" for r in rows)
        warn = (f" WARNING: the budgets differ between solvers ({shown}); final values are not "
                "compared at equal cost.")
    elif used and max(used) > 2 * min(used) and None in budgets:
        warn = (f" WARNING: at their own termination the solvers used {min(used):,.0f} to "
                f"{max(used):,.0f} evaluations per run ({max(used) / min(used):.0f}x); final values are "
                "not compared at equal cost.")
    t = Table(
        title=rep.title("summary", f"Final values on {rep.name}"),
        columns=["solver", "budget", "runs", "failed", "feasible", "nfev/run", "time (s)",
                 "best", "worst", "mean", "median", "std"],
        rows=[[r["label"], _budget_text(r["budget"]), r["runs"], r["failed_runs"], r["feasible_runs"],
               r["nfev"], r["total_time_s"], r["best"], r["worst"], r["mean"], r["median"], r["std"]]
              for r in rows],
        digits=[0, 0, 0, 0, 0, 0, 1, 6, 6, 6, 6, 6],
        caption=(f"Best feasible f per run (minimized), statistics over the runs with a feasible "
                 f"design.{warn}"),
        note=("budget: evaluations allowed per run (own: the solver's own termination); nfev/run: "
              "mean evaluations used; time: sum of the runs' wall times; std with ddof = 1 (none for "
              "a single feasible run); the lowest best, worst, mean and median in bold. " + context),
    )
    return t.bold_min([7, 8, 9, 10])


def _fmt_med(med: float | None, q1: float | None, q3: float | None) -> str:
    if med is None or not np.isfinite(med):
        return "inf"
    iqr = (q3 - q1) if (q1 is not None and q3 is not None and np.isfinite(q1) and np.isfinite(q3)) else None
    return f"{med:.6f}" + (f" ({iqr:.2g})" if iqr is not None else " (inf)")


def fixed_budget_table(rep: InstanceReport, fb: Mapping[str, Any]) -> Table:
    """Median (IQR) of the best-so-far value at fixed fractions of each solver's budget."""
    cols = ["solver", "budget"] + [f"f at {int(f * 100)} %" for f in BUDGET_FRACTIONS]
    rows = []
    for label, d in fb.items():
        rows.append([label, d["budget_text"]] + [_fmt_med(*d["at"][i]) for i in range(len(BUDGET_FRACTIONS))])
    return Table(title=f"Fixed-budget view on {rep.name}", columns=cols, rows=rows,
                 caption="Median over runs of the best feasible f found within the first 1 %, 10 % "
                         "and 100 % of the budget (IQR in parentheses; inf: no feasible design yet).",
                 note="For a solver with its own termination (budget own) the fractions are of the "
                      "largest evaluation count of its runs; failed runs count as inf.")


def stats_table(rep: InstanceReport, st: Mapping[str, Any]) -> Table:
    """Ranking, tests against the best solver, and ERT to the target."""
    rows = []
    for label, d in st["solvers"].items():
        verdict = {"not significantly different": "n.s.", "no test (fewer than 2 runs)": "no test"}.get(
            d.get("verdict", ""), d.get("verdict", ""))
        rows.append([label, d.get("mean_rank"), d.get("p_holm"), d.get("a12"), verdict,
                     d["success_rate"], d["ert"], d["ert_lo"], d["ert_hi"]])
    t = Table(title=f"Statistics on {rep.name}",
              columns=["solver", "mean rank", "p (Holm)", "A12", "vs best", "success", "ERT",
                       "ERT lo", "ERT hi"],
              rows=rows, digits=[0, 2, 3, 2, 0, 2, 0, 0, 0],
              caption=(f"Ranks of final values; two-sided Mann-Whitney U against the best mean rank, "
                       f"Holm-adjusted over {st['m']} comparison(s) at alpha = {st['alpha']}; "
                       f"ERT to f <= {st['target']:.6g} ({st['target_source']})."),
              note=st["note"])
    return t


def runs_tables(rep: InstanceReport, groups: Sequence[dict[str, Any]]) -> dict[str, Table]:
    """One row per run with the design variables, f, evaluations and stop reason; per solver."""
    d = rep.dim
    out = {}
    for g in groups:
        rows = []
        for r in g["runs"]:
            x = list(r["x"] or [None] * d)[:d] + [None] * (d - len(r["x"] or [None] * d))
            state = r["status"] if r["status"] != "ok" else ("ok" if r["feasible"] else "infeasible")
            rows.append([r["run_index"], *x, r["fun"], r["nfev"], r.get("stop_reason") or "", state])
        t = Table(title=rep.title("runs", f"Runs of {g['label']} on {rep.name}"),
                  columns=["run", *rep.variables, "f", "nfev", "stop", "status"], rows=rows,
                  digits=[0] + [4] * d + [6, 0, 0, 0],
                  tex_columns=[None, *rep.tex, "$f$", None, None, None],
                  caption="Best feasible design of each run (variables to 4 decimals, f to 6).",
                  note="Full precision is in the CSV file; it matters for designs on a constraint "
                       "boundary.")
        out[g["label"]] = t.bold_min([d + 1])
    return out


def grid_tables(reps: Sequence[InstanceReport]) -> dict[str, Table]:
    """Per problem with several instances that differ in parameters: the best design per
    instance and solver (``grid``, or ``grid-<problem>`` when several problems have one)."""

    # one table per problem and design space: instances of one problem may differ in their variables
    # (a layout parameter may change their number), and a table's columns are one instance's variables
    by_problem: dict[tuple[str, tuple[str, ...]], list[InstanceReport]] = {}
    for rep in reps:
        by_problem.setdefault((rep.problem_name, tuple(rep.variables)), []).append(rep)
    fams = {k: rs for k, rs in by_problem.items() if len(rs) > 1}
    spaces: dict[str, int] = {}
    for pname, _ in fams:
        spaces[pname] = spaces.get(pname, 0) + 1
    out = {}
    for (pname, _), rs in fams.items():
        keys = [k for k in rs[0].params if len({json.dumps(r.params.get(k)) for r in rs}) > 1]
        if not keys:
            continue
        report_keys, d = rs[0].report_keys, rs[0].dim
        rows = []
        for rep in rs:
            for g in stats.group_records(rep.records):
                best = min(g["runs"], key=final_value)  # the schema's rule: failed/infeasible = inf
                if final_value(best) == np.inf:
                    continue
                diag = best.get("diagnostics") or {}
                rows.append([g["label"], *[value_text(rep.params[k]) for k in keys], *best["x"][:d],
                             best["fun"], *[diag.get(k) for k in report_keys]])
        if not rows:
            continue
        name = "grid" if len(fams) == 1 else f"grid-{slug(pname)}"
        if spaces[pname] > 1:
            name += f"-d{rs[0].dim}"
        out[name] = Table(
            title=rs[0].title("grid", f"Best design per {', '.join(keys)} on {pname}"),
            columns=["solver", *keys, *rs[0].variables, "f", *report_keys],
            tex_columns=[None] * (1 + len(keys)) + rs[0].tex + ["$f$"] + [None] * len(report_keys),
            rows=rows, digits=[0] * (1 + len(keys)) + [4] * d + [6] + [4] * len(report_keys),
            caption=f"Best run per solver for each value of {', '.join(keys)} on {pname}.",
            note=(f"{', '.join(report_keys)}: the problem's diagnostics at that design. " if report_keys
                  else "") + "Full precision in the CSV file.")
    return out


def reference_comparison(rep: InstanceReport, rows: Sequence[dict[str, Any]]) -> Table | None:
    """A source's published summary (from the problem's `Reference`) beside the measured one.

    A source's numbers come from its solvers' own termination, so only groups run with
    ``--budget own`` and default options are judged against them ("agrees" / "differs");
    others are shown with their budget and no verdict.
    """
    ref = rep.reference
    if ref is None or not getattr(ref, "summary", None):
        return None
    by_solver: dict[str, dict[str, Any]] = {}
    for r in rows:  # prefer the solver's own-termination group with default options
        key = (r["budget"] is not None, r["label"] != r["solver"])
        old = by_solver.get(r["solver"])
        if old is None or key < (old["budget"] is not None, old["label"] != old["solver"]):
            by_solver[r["solver"]] = r
    out_rows, notes = [], []
    for solver, pub in ref.summary.items():
        meas = by_solver.get(solver)
        for stat in ("best", "worst", "mean", "median", "std"):
            v = pub.get(stat)
            if not isinstance(v, (int, float)):
                continue
            m = None if meas is None else meas.get(stat)
            out_rows.append([solver, stat, v, m, None if m is None else m - v])
        if meas is None or meas.get("best") is None or not isinstance(pub.get("best"), (int, float)):
            continue
        d = meas["best"] - pub["best"]
        if meas["budget"] is not None:
            notes.append(f"{solver}: measured at a budget of {meas['budget']} evaluations, the source at "
                         "its own termination: not comparable (run with --budget own to compare).")
            continue
        verdict = ("agrees to the printed precision" if abs(d) < 0.5 * 10 ** -ref.digits
                   else f"differs by {d:+.{ref.digits}f}")
        notes.append(f"{solver}: measured best {meas['best']:.6f}, published {pub['best']}: {verdict}.")
    if not out_rows:
        return None
    src = rep.titles.get("summary", "the published summary")
    return Table(title=f"{src} of {ref.source} beside the measured values on {rep.name}",
                 columns=["solver", "statistic", "published", "measured", "measured - published"],
                 rows=out_rows, digits=[0, 0, ref.digits, 6, 6],
                 caption=ref.caption or "Published values as printed; measured values from these records.",
                 note=" ".join(notes + ([ref.remark] if ref.remark else [])))


def published_designs(rep: InstanceReport) -> Table | None:
    """The source's published designs re-evaluated exactly by the problem plugin."""
    ref, ev = rep.reference, rep.published  # evaluated by the plugin in `_plugin_facts`
    designs = getattr(ref, "designs", ()) if ref is not None else ()
    if not designs or ev is None:
        return None
    if isinstance(ev, str):
        return Table(title=f"Published designs of {ref.source}", columns=["note"],
                     rows=[[f"could not be evaluated: {ev}"]])
    rows = [[d.label, *d.x, d.f, float(fx), float(fx) - d.f] for d, fx in zip(designs, ev)]
    diffs = [r[-1] for r in rows if np.isfinite(r[-1])]
    note = (f"The published f values differ from the exact ones by {min(diffs):+.6f} to {max(diffs):+.6f}."
            if diffs else "No published design is feasible as printed.")
    return Table(title=f"{rep.titles.get('designs', 'Published designs')} of {ref.source} re-evaluated",
                 columns=["design", *rep.variables, "f published", "f exact", "exact - published"],
                 tex_columns=[None, *rep.tex, None, None, None], rows=rows,
                 digits=[0] + [4] * len(rep.variables) + [ref.digits, 6, 6],
                 caption="Each published design, as printed, evaluated by this problem plugin.", note=note)


# -- statistics -----------------------------------------------------------------------------

def _target(rep: InstanceReport, target: float | None) -> tuple[float | None, str]:
    if target is not None:
        return float(target), "given"
    if rep.f_star is None:
        return None, "no feasible value"
    if rep.f_star == 0.0:
        return PRECISION, f"f* + {PRECISION:g} (absolute: f* = 0, {rep.f_star_source})"
    return rep.f_star + PRECISION * abs(rep.f_star), f"f* + {PRECISION:g} |f*|, f* = {rep.f_star:.6g} ({rep.f_star_source})"


def instance_statistics(rep: InstanceReport, groups: Sequence[dict[str, Any]], target: float | None,
                        alpha: float = 0.05, precision: float | None = None) -> dict[str, Any]:
    """Ranks, Holm-adjusted Mann-Whitney p and A12 against the best, ERT with a bootstrap interval.

    Final values within the finest target of each other are ties (`analysis.compare_finals`,
    ``precision`` default its FINEST_PRECISION, the same rule as the analysis)."""
    from ..analysis import core as analysis

    tgt, source = _target(rep, target)
    samples = {g["label"]: stats.finals(g["runs"]) for g in groups}
    comp = analysis.compare_finals(samples, rep.f_star, alpha,
                                   analysis.FINEST_PRECISION if precision is None else precision)
    rows = {r["solver"]: r for r in comp["rows"]}
    best = comp["best"]
    if best is not None and not (len(samples[best]) >= 2 and np.isfinite(samples[best]).any()):
        best = None  # a verdict needs two runs and a feasible one
    out: dict[str, Any] = {"alpha": alpha, "target": tgt if tgt is not None else float("nan"),
                           "target_source": source, "best": best, "m": comp["m"],
                           "can_reject": comp["can_reject"], "smallest_p": comp["smallest_p"],
                           "solvers": {}}
    for g in groups:
        label = g["label"]
        if tgt is not None:
            e = analysis.ert(g["runs"], tgt)
            ci = analysis.ert_interval(g["runs"], tgt, _bootstrap_rng(rep.name, label, tgt))
            lo, hi = ci["low"], ci["high"]
        else:
            e = {"ert": float("inf"), "success_rate": 0.0, "successes": 0, "runs": len(g["runs"])}
            lo = hi = None
        c = rows.get(label, {})
        verdict = c.get("verdict", "no feasible run")
        if verdict == "best" and best is None:
            verdict = "no test"
        out["solvers"][label] = {
            "mean_rank": c.get("mean_rank"), "p_holm": c.get("p_holm"), "a12": c.get("a12"),
            "verdict": verdict,
            "success_rate": e["success_rate"], "successes": e["successes"], "runs": e["runs"],
            "ert": e["ert"], "ert_lo": lo, "ert_hi": hi,
        }
    out["note"] = comp["note"] + (
        " ERT: evaluations of all runs (failed ones with the evaluations they used) "
        "until the target or their end, divided by the successes; lo/hi: 10-90 % of simulated "
        "restarts (COCO's bootstrap).")
    return out


def _bootstrap_rng(instance: str, label: str, target: float) -> np.random.Generator:
    """The bootstrap's generator, seeded by what it describes: a report does not depend on
    the order of the stored records or on what else they hold."""
    import hashlib

    digest = hashlib.sha1(f"{instance}|{label}|{target!r}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def fixed_budget(groups: Sequence[dict[str, Any]]) -> dict[str, Any]:
    from ..analysis import core as analysis

    out = {}
    for g in groups:
        rows = analysis.fixed_budget(g["runs"], BUDGET_FRACTIONS, budget=g["budget"])
        out[g["label"]] = {"budget": rows[-1]["evaluations"], "budget_text": _budget_text(g["budget"]),
                           "at": [(r["median"], r["q1"], r["q3"]) for r in rows]}
    return out


# -- the report -----------------------------------------------------------------------------

def _context(reps: Sequence[InstanceReport], manifest: Mapping[str, Any], which: str) -> str:
    machine = manifest.get("cpu", "unknown CPU")
    seeds = sorted({len(g["runs"]) for rep in reps for g in stats.group_records(rep.records)})
    return (f"Runs per solver: {', '.join(map(str, seeds))}; machine: {machine}, Python "
            f"{manifest.get('python', '?')}; records: {which}.")


def _params_text(rep: InstanceReport) -> str:
    return ", ".join(f"{k}={v}" for k, v in rep.params.items() if v is not None)


def preload(plots: bool = True, problems: Sequence[tuple[str, Mapping[str, Any]]] = ()) -> None:
    """Import and warm what `write_report` will need, so that its own time is the report's work.

    The report's libraries (scipy.stats; matplotlib with ``plots``) and, for each
    ``(problem, params)``, the problem's compiled kernel (the report evaluates the
    published designs). `pkmbench run` calls it in the child that later writes the
    report (`pkmbench.preload.Preloaded`), so that all this overlaps the runs.
    """
    import scipy.stats  # noqa: F401 - mannwhitney_p, rank_solvers

    from ..analysis import core as analysis
    from . import html
    from . import latexdoc
    from ..data import store  # noqa: F401
    from ..run.executors import warm_plugins

    if plots:
        from . import plots as plots_module
        from . import suiteplots  # noqa: F401

        plots_module.load_pyplot()
    warm_plugins((("problem", name, dict(params)) for name, params in problems), set())


def write_report(path: str | Path, target: float | None = None, html: bool = False,
                 plots: bool = True, latex_doc: bool = False, run_ids: Any = None, *,
                 families: Mapping[str, str] | None = None, weighting: str = "family",
                 jobs: int = 1, renderer: Renderer | None = None, png_only: bool = False) -> str:
    """Write every table (Markdown, CSV, LaTeX), ``summary.json`` and plots; return the terminal text.

    ``run_ids`` selects the records (see `select_records`). With one instance every file
    is at the top of ``path``; with several, each instance's tables and plots go into
    ``path/<instance>/`` and the cross-instance analysis (runtime ECDF, data profiles,
    ranking, per-family scaling and per-dimension ECDFs) stays at the top.

    ``families`` (instance -> family; default each instance's problem) and ``weighting``
    (``"family"``, the default, or ``"instance"``) decide how the cross-instance statistics
    weigh the instances; every caption says which. The Markdown and HTML reports and the
    returned text start with a one-line verdict (`verdict`) and with a warning for every
    instance where a run beat the declared best-known value, and for a family holding more
    than half of the instances.

    Files of a kind not asked for this time (``report.html`` without ``html``,
    ``report-doc.tex`` without ``latex_doc``) are removed: they would describe older records.

    Each figure is a PNG (which the Markdown report shows), a PDF (which ``report-doc.tex``
    includes) and, per instance, an SVG (which ``report.html`` embeds); ``png_only`` writes the
    PNGs alone, which the HTML page and the LaTeX document then show instead, and removes
    older PDF and SVG files of those figures.

    ``jobs`` > 1 draws the figures in that many worker processes while the tables are
    written (`pkmbench.report.render.Renderer`); the files are the same as with ``jobs=1``.
    ``renderer``: one made earlier (``pkmbench run`` makes it before the runs, so that its
    imports overlap them); it is not closed here.
    """
    from ..analysis import core as _an

    _an.check_weighting(weighting)
    from ..data.store import ResultsStore

    store = ResultsStore(path)
    records, which = select_records(store, run_ids)
    if not records:
        raise ConfigError(f"{str(path)!r} holds no run records for this report "
                          f"({store.runs_path.name} missing or empty; --all reports every stored run)")
    records = stats.label_records(records)
    records.sort(key=lambda r: (r["instance"], r["label"], r["run_index"]))
    if any(int(r.get("n_obj") or 1) > 1 for r in records):  # multi-objective runs: report/biobj.py
        from .biobj import write_biobj_report

        so = {r["run_id"]: r["instance"] for r in records if int(r.get("n_obj") or 1) == 1}
        mo_text = write_biobj_report(Path(path) / "biobj" if so else Path(path),
                                     [r for r in records if int(r.get("n_obj") or 1) > 1],
                                     manifest=store.manifest(), context=which, plots=plots, html=html,
                                     latex_doc=latex_doc, families=families, weighting=weighting,
                                     title="pkmbench report: multi-objective runs", png_only=png_only)
        if not so:
            return mo_text
        return write_report(path, target, html, plots, latex_doc, so, families=families,
                            weighting=weighting, jobs=jobs, renderer=renderer, png_only=png_only) + "\n\nMulti-objective runs (biobj/report.md):\n" + mo_text
    skipped = store.skipped_summary() if hasattr(store, "skipped_summary") else None
    manifest = store.manifest()
    reps = instance_reports(records)
    out = Path(path)
    multi = len(reps) > 1
    context = _context(reps, manifest, which)
    labels = sorted({g["label"] for rep in reps for g in stats.group_records(rep.records)})
    styles = None
    if plots:
        from .plots import solver_styles

        styles = solver_styles(labels, preferred=style_slots(manifest))
    sections: list[tuple[str, list[Any]]] = []   # (heading, [Table | image Path])
    details: list[tuple[str, list[Any]]] = []
    text: list[str] = []
    summary: dict[str, Any] = {"format": 2, "records": which, "skipped_lines": skipped, "instances": {}}
    all_tables: dict[str, Table] = {}
    by_pair: dict[tuple[str, str], set[str]] = {}
    for r in records:  # a solver's runs on one problem made by more than one set of versions
        by_pair.setdefault((r["problem"], r["solver"]), set()).add(json.dumps(r.get("versions"), sort_keys=True))
    mixed = sorted(f"{s} on {p}" for (p, s), v in by_pair.items() if len(v) > 1)
    warnings: list[str] = [rep.plugin_warning for rep in reps if rep.plugin_warning]
    for rep in reps:
        ref = rep.reference_value
        if ref is not None and ref.beaten:
            warnings.append(f"WARNING: on {rep.name} a run beat the declared best-known value by more "
                            f"than {BEATEN_RTOL:g} relative: {ref.note}.")
    facts = instance_facts(manifest)  # family, dimension, precision as stored: no plugin needed
    for rep in reps:
        rep.dim = rep.dim or facts.get(rep.name, {}).get("dimension", 0)
    family_of = {rep.name: (families or {}).get(rep.name) or facts.get(rep.name, {}).get("family")
                 or rep.problem_name for rep in reps}
    # each instance's tie precision as stored (None: the default), for its table and the ranking
    precision = {rep.name: facts.get(rep.name, {}).get("precision") for rep in reps}
    if multi:
        fw = _an.family_warning(family_of)
        if fw:
            warnings.append(fw + "; the cross-instance statistics weigh " +
                            ("each family equally." if weighting == "family" else "each instance equally."))
    own = renderer is None
    if own and plots and jobs > 1:
        import scipy.stats  # noqa: F401 - needed here anyway (statistics); the figures' helper inherits it
    renderer = Renderer(jobs if plots else 1) if renderer is None else renderer
    try:
        inst_stats: dict[str, dict[str, Any]] = {}
        for rep in reps:
            idir = out / slug(rep.name) if multi else out
            idir.mkdir(parents=True, exist_ok=True)
            groups = stats.group_records(rep.records)
            rows = stats.summarize(rep.records)
            ctx = f"Instance {rep.name}: {rep.problem_name}({_params_text(rep)}). " + context
            tables: dict[str, Table] = {"summary": summary_table(rep, rows, ctx)}
            fb = fixed_budget(groups)
            tables["fixed-budget"] = fixed_budget_table(rep, fb)
            st = instance_statistics(rep, groups, target, precision=facts.get(rep.name, {}).get("precision"))
            tables["statistics"] = stats_table(rep, st)
            ref = reference_comparison(rep, rows)
            if ref is not None:
                tables["published"] = ref
            pub = published_designs(rep)
            if pub is not None:
                tables["published-designs"] = pub
            runs = runs_tables(rep, groups)
            inst_stats[rep.name] = st
            if rep.reference_value is not None and rep.reference_value.beaten:
                for t in [*tables.values(), *runs.values()]:
                    t.caption = (t.caption + " " if t.caption else "") + rep.reference_value.note + "."
            for name, t in tables.items():
                _write_table(idir, name, t, rep)
            for label, t in runs.items():
                _write_table(idir, f"runs-{slug(label)}", t, rep)
            images = _Figures([], None)
            if plots:
                from . import plots as _plots

                tmap = {rep.name: st["target"]} if np.isfinite(st["target"]) else None
                images = _Figures([renderer.submit(fn, *a, **kw) for fn, a, kw in _plots.figure_calls(
                    rep.records, idir, target=st["target"] if tmap else None, styles=styles,
                    fbest=rep.f_star, title=f"{rep.name}", formats=_plots.figure_formats(png_only), remove_stale=True)],
                    lambda im, rep=rep: _caption(im, rep.name) + _beaten_text(rep))
            head = rep.name if rep.name == rep.problem_name else f"{rep.name} ({rep.problem_name})"
            sections.append((head, [tables["summary"], images.part(0, 1), tables["statistics"],
                                    tables["fixed-budget"], images.part(1)] +
                             [tables[k] for k in ("published", "published-designs") if k in tables]))
            details.append((f"Runs on {rep.name}", list(runs.values())))
            all_tables.update({f"{rep.name}/{k}": t for k, t in tables.items()})
            all_tables.update({f"{rep.name}/runs-{k}": t for k, t in runs.items()})
            text += [tables["summary"].to_text(), "", tables["statistics"].to_text(), ""]
            if ref is not None:
                text += [ref.to_text(), ""]
            summary["instances"][rep.name] = {
                "problem": rep.problem_name, "params": rep.params, "f_star": rep.f_star,
                "f_star_source": rep.f_star_source, "rows": rows,
                "solvers": {r["label"]: r for r in rows}, "statistics": st,
                "fixed_budget": {k: {"budget": v["budget"], "fractions": list(BUDGET_FRACTIONS),
                                     "median_q1_q3": v["at"]} for k, v in fb.items()},
            }
        for gname, grid in grid_tables(reps).items():
            _write_table(out, gname, grid, None)
            sections.append((grid.title, [grid]))
            all_tables[gname] = grid
            text += [grid.to_text(), ""]
        suite_part: dict[str, Any] | None = None
        if multi:
            suite_part = _suite_analysis(reps, out, styles if plots else None, plots, target,
                                         family_of=family_of, weighting=weighting, inst_stats=inst_stats,
                                         precision=precision, renderer=renderer, png_only=png_only)
            summary["suite"] = suite_part["summary"]
            for name, t in suite_part["tables"].items():
                _write_table(out, name, t, None)
                all_tables[name] = t
            ranking = suite_part["tables"].get("ranking")
            sections.insert(0, ("Across instances", [*([ranking] if ranking else []), *suite_part["images"]]))
            views = [suite_part["tables"][k] for k in ("families", "scaling", "ecdf-dimensions")
                     if k in suite_part["tables"]]
            if views:
                sections.insert(1, ("Per family and per dimension", views + suite_part["view_images"]))
            if "ert-targets" in suite_part["tables"]:
                details.insert(0, ("ERT per instance and target", [suite_part["tables"]["ert-targets"]]))
            if "ranking" in suite_part["tables"]:
                text += [suite_part["tables"]["ranking"].to_text(), ""]
        if mixed:
            text.append("Note: runs of " + ", ".join(mixed) + " were made by different pkmbench, plugin "
                        "or backend versions (--reuse-stale); see each record's versions.")
            summary["mixed_versions"] = mixed
        if skipped:
            text.append(f"Note: {skipped}")
        line = verdict(reps, inst_stats, suite_part["rank"] if suite_part else None)
        summary["verdict"], summary["warnings"] = line, warnings
        text = [line, *warnings, ""] + text
        # every figure drawn (here, or by the renderer's workers meanwhile): their paths and captions
        sections, details = _expanded(sections), _expanded(details)
        md = [f"# pkmbench report: {', '.join(r.name for r in reps)}", "", f"**{line}**", "",
              *[f"**{w}**\n" for w in warnings], context, ""]
        for head, items in sections + details:
            md += [f"## {head}", ""]
            md += [t.to_markdown() if isinstance(t, Table) else f"![{t[1]}]({Path(t[0]).relative_to(out)})\n"
                   for t in items]
        atomic_write(out / "report.md", "\n".join(md))
        atomic_write(out / "report.tex", "\n".join(t.to_latex(label=_label(k)) for k, t in all_tables.items()))

        atomic_write(out / "summary.json", json.dumps(json_safe(summary), indent=2) + "\n")
        names = [r.name for r in reps]
        plans = [i.get("plan") for i in manifest.get("invocations", []) if isinstance(i, dict) and i.get("plan")]
        called = plans[-1].get("name") if plans and run_ids != "all" else ""
        title = "pkmbench report: " + (f"{called}, " if called and len(names) > 1 else "") + (
            ", ".join(names) if len(names) <= 4 else f"{len(names)} instances")
        if html:
            from .html import write_html

            write_html(out / "report.html", sections=sections, details=details, manifest=manifest,
                       title=title, subtitle=context, verdict=line, warnings=warnings)
        if latex_doc:
            from .latexdoc import write_document

            write_document(out / "report-doc.tex", title, sections + details, intro=" ".join([line, *warnings]))
        return "\n".join([*text, *remove_unasked_pages(out, html, latex_doc)]).rstrip()
    except BaseException:
        if own:  # an interruption: the figures not started are cancelled
            renderer.close(cancel=True)
        raise
    finally:
        if own:
            renderer.close()


def _beaten_text(rep: InstanceReport) -> str:
    ref = rep.reference_value
    return f" ({ref.note})" if ref is not None and ref.beaten else ""


def verdict(reps: Sequence[InstanceReport], inst_stats: Mapping[str, Mapping[str, Any]],
            rank: Mapping[str, Any] | None = None, alpha: float = 0.05) -> str:
    """The report's one-line answer: which solver is best where, and whether any difference
    is significant (Holm-adjusted p < ``alpha``; with two solvers across instances, the
    Wilcoxon signed-rank p, the one test run)."""
    best_at: dict[str, list[str]] = {}
    tied = 0
    for rep in reps:
        st = inst_stats.get(rep.name, {})
        b = st.get("best")
        if b is None:
            continue
        ranks = {k: d.get("mean_rank") for k, d in (st.get("solvers") or {}).items()}
        if sum(1 for r in ranks.values() if r is not None and r == ranks.get(b)) > 1:
            tied += 1  # equal mean ranks (the tie rule made their runs equal): nobody's win
            continue
        best_at.setdefault(b, []).append(rep.name)
    if rank is None or not rank.get("mean_ranks"):
        if len(reps) != 1:
            return "Verdict: no ranking across instances (no instance on which every solver ran)."
        rep = reps[0]
        st = inst_stats.get(rep.name, {})
        best = st.get("best")
        if best is None:
            return f"Verdict on {rep.name}: no solver can be called best (fewer than 2 runs or nothing feasible)."
        worse = [k for k, d in st["solvers"].items() if d.get("verdict") == "worse"]
        same = [k for k, d in st["solvers"].items() if d.get("verdict") == "not significantly different"]
        out = f"Verdict on {rep.name}: {best} is best (lowest mean rank of the final values)"
        if worse:
            out += f"; significantly worse (Holm p < {alpha:g}): {', '.join(worse)}"
        if same:
            out += f"; not significantly different (Holm p >= {alpha:g}): {', '.join(same)}"
            if st.get("can_reject") is False:
                out += " (with these run counts no test can reach that p: more runs are needed)"
        if not worse and not same:
            out += "; no other solver was tested"
        return out + "."
    mr = rank["mean_ranks"]
    best = min(mr, key=lambda k: (mr[k], k))
    n, fams = len(rank["instances"]), len(set(rank.get("families", {}).values()))
    how = "each family weighted equally" if rank.get("weighting") == "family" else "each instance weighted equally"
    if len(mr) > 1 and len(set(mr.values())) == 1:  # e.g. every run failed: a name would be the alphabet's pick
        return (f"Verdict: all {len(mr)} solvers tie (mean rank {mr[best]:.2f} each over {n} instances in "
                f"{fams} families, {how}): none can be called best.")
    out = (f"Verdict: {best} has the best mean rank ({mr[best]:.2f}) over {n} instances in {fams} "
           f"families ({how}); ")
    test = rank.get("test") or {}
    if len(mr) == 2 and test.get("name", "").startswith("Wilcoxon"):
        p = float(test.get("p", 1.0))
        out += (f"the difference is {'' if p < alpha else 'not '}significant (Wilcoxon signed-rank "
                f"p = {p:.3g}{' < ' if p < alpha else ' >= '}{alpha:g})")
    elif test:
        sig = [pr for pr in rank.get("pairs", []) if pr["significant"]]
        if sig:
            out += (f"significant differences (Holm p < {alpha:g}): "
                    + ", ".join(f"{pr['a']} vs {pr['b']}" for pr in sig))
        else:
            out += (f"no difference between solvers is significant (Friedman p = {float(test['p']):.3g}; "
                    f"every Holm-adjusted post-hoc p >= {alpha:g})")
    elif len(mr) < 2:
        out += "one solver: nothing to compare"
    else:
        out += "too few blocks for a test"
    if best_at or tied:
        out += "; best per instance (lowest mean rank of its runs' final values): " + ", ".join(
            [f"{k} on {len(v)}" for k, v in sorted(best_at.items(), key=lambda kv: (-len(kv[1]), kv[0]))]
            + ([f"a tie on {tied}"] if tied else []))
    return out + "."


_CAPTIONS = {
    "convergence": "Convergence on {}: median and interquartile range over runs of the best feasible f, "
                   "and f - f* on a log scale",
    "distribution": "Final values on {}, every run a dot",
    "fixed-target": "Fraction of runs at the target on {}",
    "ecdf": "Runtime ECDF over (instance, target) pairs, {}",
    "data-profiles": "Data profiles (Moré and Wild 2009), {}",
    "cd-diagram": "Critical-difference diagram of the mean ranks (Demšar 2006), {}",
}


def _caption(path: Path, where: str) -> str:
    stem = Path(path).stem
    return _CAPTIONS.get(stem, stem.replace("-", " ") + " on {}").format(where)


def _label(key: str) -> str:
    return "tab:" + re.sub(r"[^A-Za-z0-9:-]+", "-", key.replace("/", "-")).strip("-")


class _Figures:
    """Figures being drawn (``calls``: `Renderer.submit` results, each a list of paths): in a
    section, their ``(path, caption)`` items once `items` is asked for (`_expanded`)."""

    def __init__(self, calls: Sequence[Any], caption: Any, pngs_of_each: bool = False) -> None:
        # pngs_of_each: a call returns every format's path (the suite figures); show the PNG of each
        self._calls, self._caption, self._pngs_of_each = list(calls), caption, pngs_of_each
        self._items: list[tuple[Path, str]] | None = None

    def items(self) -> list[tuple[Path, str]]:
        if self._items is None:
            paths = [p for c in self._calls for p in c.result()]
            if self._pngs_of_each:
                paths = [p for p in paths if str(p).endswith(".png")]
            self._items = [(p, self._caption(p)) for p in paths]
        return self._items

    def part(self, start: int, stop: int | None = None) -> _Part:
        return _Part(self, start, stop)


@dataclass
class _Part:
    """Some of a `_Figures`' items (a section shows the first figure before the statistics)."""

    figures: _Figures
    start: int
    stop: int | None = None

    def items(self) -> list[tuple[Path, str]]:
        return self.figures.items()[self.start:self.stop]


def _expanded(sections: Sequence[tuple[str, list[Any]]]) -> list[tuple[str, list[Any]]]:
    """``sections`` with every `_Figures`/`_Part` replaced by its drawn figures' items."""
    out = []
    for head, items in sections:
        flat: list[Any] = []
        for it in items:
            flat.extend(it.items() if isinstance(it, (_Figures, _Part)) else [it])
        out.append((head, flat))
    return out


def _write_table(d: Path, name: str, t: Table, rep: InstanceReport | None) -> None:
    atomic_write(d / f"{name}.csv", t.to_csv())
    atomic_write(d / f"{name}.md", t.to_markdown())
    key = f"{rep.name}-{name}" if rep is not None else name
    atomic_write(d / f"{name}.tex", t.to_latex(label=_label(key)))


def _suite_analysis(reps: Sequence[InstanceReport], out: Path, styles: Any, plots: bool,
                    target: float | None, *, family_of: Mapping[str, str] | None = None,
                    weighting: str = "family",
                    inst_stats: Mapping[str, Mapping[str, Any]] | None = None,
                    precision: Mapping[str, float | None] | float | None = None,
                    renderer: Renderer | None = None, png_only: bool = False) -> dict[str, Any]:
    """Runtime ECDF, data profiles, ERT per target and the ranking across instances; per family
    ERT and success against the dimension; the ECDF per dimension group.

    Its ``images`` and ``view_images`` are `_Figures` (drawn by ``renderer``, default here and now)."""
    from ..analysis import core as analysis

    records = [r for rep in reps for r in rep.records]
    fstar = {rep.name: rep.f_star for rep in reps if rep.f_star is not None}
    family_of = dict(family_of or {rep.name: rep.problem_name for rep in reps})
    ecdf = analysis.runtime_ecdf(records, best_known=fstar, families=family_of, weighting=weighting)
    prof = analysis.data_profiles(records, best_known=fstar, families=family_of, weight=weighting)
    rank = analysis.rank_solvers(records, families=family_of, weighting=weighting, best_known=fstar,
                                 precision=analysis.FINEST_PRECISION if precision is None else precision)
    wnote = rank.get("weighting_note") or analysis.weighting_note(weighting, family_of)
    beaten = [rep.reference_value.note for rep in reps
              if rep.reference_value is not None and rep.reference_value.beaten]
    bnote = (" WARNING: on " + "; ".join(f"{rep.name}: {rep.reference_value.note}" for rep in reps
                                         if rep.reference_value is not None and rep.reference_value.beaten)
             + ".") if beaten else ""
    tables: dict[str, Table] = {}
    labels = sorted(ecdf["solvers"], key=lambda k: rank["mean_ranks"].get(k, float("inf")))
    rows = []
    for lab in labels:
        row = [lab, rank["mean_ranks"].get(lab), ecdf["solvers"][lab]["auc"]]
        for tau in prof["taus"]:
            curve = prof["profiles"].get(tau, {}).get(lab)
            row.append(None if curve is None else float(np.asarray(curve)[-1]))
        rows.append(row)
    test = rank.get("test") or {}
    n_inst = len(rank.get("instances", []))
    note = (f"Mean rank of the median final value per instance over {n_inst} "
            f"instance{'' if n_inst == 1 else 's'} (1 = best). ")  # rank["note"] ends it with the weighting
    if test and test.get("statistic") is not None and test.get("p") is not None:
        note += f"{test.get('name', 'test')}: statistic {test['statistic']:.3g}, p = {test['p']:.3g}. "
    note += (f"ECDF area: runtime ECDF over (instance, target) pairs, targets f* + delta |f*| for "
             f"delta = {', '.join(f'{d:g}' for d in analysis.DEFAULT_DELTAS)}, on log10 evaluations "
             f"up to {ecdf['max_budget']:.0f}. Solved: fraction of (instance, run) pairs solved to "
             f"tolerance tau (Moré and Wild data profile) by the largest budget. " + rank.get("note", ""))
    tables["ranking"] = Table(
        title="Ranking across instances",
        columns=["solver", "mean rank", "ECDF area", *[f"solved tau={t:g}" for t in prof["taus"]]],
        rows=rows, digits=[0, 2, 3] + [2] * len(prof["taus"]),
        caption=f"Solvers ranked over the instances; ECDF area and data profiles from the traces.{bnote}",
        note=note).bold_min([1])  # the weighting sentence is in the note (once)
    ert_rows = []
    tg = ecdf["targets"]
    for rep in reps:
        t = tg.get(rep.name, {})
        for delta, target_f in zip(t.get("deltas", []), t.get("targets", [])):
            for g in stats.group_records(rep.records):
                e = analysis.ert(g["runs"], target_f)
                ci = analysis.ert_interval(g["runs"], target_f, _bootstrap_rng(rep.name, g["label"], target_f))
                ert_rows.append([rep.name, g["label"], delta, target_f, e["success_rate"], e["ert"],
                                 ci["low"], ci["high"]])
    tables["ert-targets"] = Table(
        title="ERT per instance and target",
        columns=["instance", "solver", "delta", "target", "success", "ERT", "ERT lo", "ERT hi"],
        rows=ert_rows, digits=[0, 0, 6, 6, 2, 0, 0, 0], index_columns=2,
        caption="Expected running time (evaluations) to f <= f* + delta |f*|, every run in the "
                "denominator; lo/hi: 10-90 % bootstrap of simulated restarts." + bnote,
        note="f* per instance: " + "; ".join(f"{k} {v.get('f_star')} ({v.get('source')})"
                                             for k, v in tg.items()))
    # -- per family: ranks; ERT and success against the dimension (COCO's scaling graphs)
    dims = {rep.name: rep.dim for rep in reps}
    fam_rows = []
    for fam in dict.fromkeys(family_of[rep.name] for rep in reps):
        members = [rep.name for rep in reps if family_of[rep.name] == fam]
        block = rank.get("blocks", {}).get(fam, {}) if weighting == "family" else {}
        fam_rows.append([fam, len(members), ", ".join(str(d) for d in sorted({dims[m] for m in members})),
                         *[block.get(lab) for lab in labels]])
    tables["families"] = Table(
        title="Families: instances, dimensions and mean rank within each family",
        columns=["family", "instances", "dimensions", *labels], rows=fam_rows,
        digits=[0, 0, 0] + [2] * len(labels),
        caption=("Mean rank of each solver over the family's instances (the block the rank tests use). "
                 + wnote + bnote),
        note="A family's instances are one problem at different parameters: not independent problems.")
    scaling_rows, plot_rows = [], []
    for rep in sorted(reps, key=lambda r: (family_of[r.name], r.dim, r.name)):
        st = (inst_stats or {}).get(rep.name)
        if not st:
            continue
        for lab, d in st["solvers"].items():
            scaling_rows.append([family_of[rep.name], rep.name, rep.dim, lab, d["success_rate"], d["ert"],
                                 d["ert"] / rep.dim if rep.dim and np.isfinite(d["ert"]) else None])
            plot_rows.append({"family": family_of[rep.name], "dimension": rep.dim, "solver": lab,
                              "ert": d["ert"], "success": d["success_rate"]})
    tables["scaling"] = Table(
        title="ERT and success against dimension, per family",
        columns=["family", "instance", "d", "solver", "success", "ERT", "ERT / d"], rows=scaling_rows,
        digits=[0, 0, 0, 0, 2, 0, 1], index_columns=2,
        caption=("ERT (evaluations, every run in the denominator) to each instance's report target "
                 f"(f* + {PRECISION:g} |f*| unless --target is given) and success rate, by family and "
                 "dimension (COCO's scaling graphs)." + bnote))
    groups = analysis.dimension_groups(dims)
    by_group: dict[str, Any] = {}
    if len(groups) > 1:
        for gname, members in groups.items():
            by_group[gname] = analysis.runtime_ecdf(records, best_known=fstar, families=family_of,
                                                    weighting=weighting, instances=members)
    by_group["all"] = ecdf
    tables["ecdf-dimensions"] = Table(
        title="Runtime ECDF area per dimension group",
        columns=["solver", *[f"{g} ({len(groups.get(g, reps))})" for g in by_group]],
        rows=[[lab, *[e["solvers"].get(lab, {}).get("auc") for e in by_group.values()]] for lab in labels],
        digits=[0] + [3] * len(by_group),
        caption=("Area under the runtime ECDF over log10 evaluations (1 = every target at the first "
                 "evaluation), per group of instances by dimension (instances in parentheses) and over all. "
                 + wnote + bnote)).bold_min([])
    images: list[_Figures] = []
    view_images: list[_Figures] = []
    if plots:
        from . import suiteplots
        from .plots import figure_formats

        draw = (renderer or Renderer(1)).submit
        kw = {"styles": styles, "formats": figure_formats(png_only, vector=suiteplots.SUITE_FORMATS[1:]),
              "remove_stale": True}
        calls = [draw(suiteplots.runtime_ecdf_plot, ecdf, out / "ecdf", None, labels, **kw),
                 draw(suiteplots.data_profile_plot, prof, out / "data-profiles", None, labels, **kw)]
        if rank.get("mean_ranks") and len(rank["mean_ranks"]) >= 2:
            calls.append(draw(suiteplots.cd_diagram, rank, out / "cd-diagram", None, labels, **kw))
        images.append(_Figures(calls, lambda p: _caption(p, "all instances") + f". {wnote}{bnote}", pngs_of_each=True))
        if any(len({r["dimension"] for r in plot_rows if r["family"] == f}) > 1 for f in family_of.values()):
            view_images.append(_Figures(
                [draw(suiteplots.scaling_plot, plot_rows, out / "scaling", labels, **kw)],
                lambda p: "ERT / d against dimension d per family (COCO scaling graphs); x: target never reached"
                + bnote, pngs_of_each=True))
        if len(by_group) > 1:
            view_images.append(_Figures(
                [draw(suiteplots.ecdf_groups_plot, by_group, out / "ecdf-dimensions", labels, **kw)],
                lambda p: f"Runtime ECDF per dimension group and over all. {wnote}{bnote}", pngs_of_each=True))
    summary = {"ecdf": {lab: {"auc": d["auc"], "instances": d["instances"]} for lab, d in ecdf["solvers"].items()},
               "ranking": {k: rank.get(k) for k in ("mean_ranks", "test", "pairs", "cd", "note", "dropped",
                                                     "weighting", "families", "blocks")},
               "weighting": weighting, "families": family_of,
               "ecdf_dimensions": {g: {lab: d["auc"] for lab, d in e["solvers"].items()} for g, e in by_group.items()},
               "targets": tg}
    return {"tables": tables, "images": images, "view_images": view_images, "summary": summary, "rank": rank}
