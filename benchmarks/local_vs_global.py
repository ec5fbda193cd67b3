"""Local versus global on the `pkm` suite: the numbers and sentences of docs/local-vs-global.md.

    python benchmarks/local_vs_global.py --extract LOCAL_DIR [LOCAL_DIR ...] GLOBAL_DIR [--meta KEY=VALUE ...]
    python benchmarks/local_vs_global.py --write
    python benchmarks/local_vs_global.py --check

* ``--extract``: reads the stored runs of results directories (``LOCAL_DIR``s: the constrained
  multistart solvers and CMA-ES with its constraint handling; ``GLOBAL_DIR``: scipy-de, paper-pso,
  nevergrad-cma), keeps the instances on which every solver of ``SOLVERS`` has all its runs at the
  same budget and master seed (the others are listed as left out), and writes
  ``docs/data/local-vs-global/summary.json``: pkmbench's own runtime ECDF and ranking
  (`pkmbench.analysis.runtime_ecdf`, `rank_solvers`, both family-weighted as the report's), a few
  numbers per instance, and the two figures (`pkmbench.report.suiteplots`) beside it.
* ``--write``: rewrites the generated blocks (``<!-- lvg: NAME -->`` ... ``<!-- end lvg -->``; not
  docs_claims.py's markers) of docs/local-vs-global.md from the summary.
* ``--check``: exits 1 when a generated block differs from what the summary gives.

--write and --check need only the standard library. Significance: Holm-adjusted p < ALPHA.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "docs" / "data" / "local-vs-global"
SUMMARY = DATA / "summary.json"
DOC = ROOT / "docs" / "local-vs-global.md"
ALPHA = 0.05
#: the compared solvers: local (multistart, constrained) and global
LOCAL = ("scipy-slsqp",)
GLOBAL = ("scipy-de", "paper-pso", "nevergrad-cma", "pycma-al")
SOLVERS = LOCAL + GLOBAL
#: run indices 0 .. SEEDS-1 of master seed 0 (the same seeds for every solver)
SEEDS = 3
#: budget fractions at which the ECDF is read out in the text
FRACTIONS = (0.01, 0.1, 1.0)
BLOCK = re.compile(r"(<!-- lvg: (\w[\w-]*) -->\n)(.*?)(<!-- end lvg -->)", re.S)


# --------------------------------------------------------------------------- extraction

def _round(x: Any, digits: int = 6) -> Any:
    if isinstance(x, float):
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        if math.isnan(x):
            return None
        return float(f"{x:.{digits}g}")
    if isinstance(x, dict):
        return {k: _round(v, digits) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v, digits) for v in x]
    return x


def _load(d: Path) -> list[dict[str, Any]]:
    f = d / "runs.jsonl"
    if not f.exists():  # a run that stored nothing yet
        return []
    return [json.loads(line) for line in f.read_text().splitlines() if line.strip()]


def extract(local_dirs: list[Path], global_dir: Path, meta: dict[str, str]) -> dict[str, Any]:
    import numpy as np

    from pkmbench.analysis import rank_solvers, runtime_ecdf
    from pkmbench.report.suiteplots import cd_diagram, runtime_ecdf_plot

    # one record per (instance, solver, run index): a later directory's replaces an earlier one's
    one: dict[tuple[str, str, int], dict[str, Any]] = {}
    for d in [*local_dirs, global_dir]:
        for r in _load(d):
            if r["solver"] in SOLVERS and r["run_index"] < SEEDS:
                one[(r["instance"], r["solver"], r["run_index"])] = r
    recs = list(one.values())
    by: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for r in recs:
        by.setdefault(r["instance"], {}).setdefault(r["solver"], []).append(r)
    seeds = SEEDS
    kept, left = [], {}
    for inst, s in by.items():
        missing = [n for n in SOLVERS if len(s.get(n, [])) < seeds]
        budgets = {r["budget"] for v in s.values() for r in v}
        masters = {r["master_seed"] for v in s.values() for r in v}
        if missing:
            left[inst] = "not run yet: " + ", ".join(missing)
        elif len(budgets) != 1 or len(masters) != 1:
            left[inst] = f"budgets {sorted(budgets)} or master seeds {sorted(masters)} differ"
        else:
            kept.append(inst)
    use = [r for r in recs if r["instance"] in kept]
    ecdf = runtime_ecdf(use)
    rank = rank_solvers(use)
    top = ecdf["max_budget"]
    grid = np.asarray(ecdf["budgets"], dtype=float)
    at = {}
    for fr in FRACTIONS:
        i = int(np.searchsorted(grid, fr * top, side="right") - 1)
        at[str(fr)] = {s: float(v["ecdf"][max(i, 0)]) for s, v in ecdf["solvers"].items()}
    per_inst = {}
    for inst in kept:
        rows = {}
        for s in SOLVERS:
            runs = by[inst][s]
            fins = [math.inf if r["fun"] is None or r["status"] != "ok" else float(r["fun"]) for r in runs]
            rows[s] = {"median": float(np.median(fins)), "best": min(fins),
                       "failed": sum(r["status"] != "ok" for r in runs),
                       "wall_s": float(np.median([r["wall_s"] for r in runs]))}
        per_inst[inst] = {"budget": by[inst][SOLVERS[0]][0]["budget"], "solvers": rows,
                          "f_star": ecdf["targets"][inst].get("f_star")}
    DATA.mkdir(parents=True, exist_ok=True)
    runtime_ecdf_plot(ecdf, DATA / "ecdf.png", title="pkm, local vs global")
    cd_diagram(rank, DATA / "cd.png", title="pkm, local vs global")
    for pdf in DATA.glob("*.pdf"):
        pdf.unlink()  # the PNGs are what the page shows
    summary = {
        "solvers": {"local": list(LOCAL), "global": list(GLOBAL)},
        "sources": {"local": [str(d) for d in local_dirs], "global": str(global_dir)}, "measured": meta,
        "seeds": seeds, "instances": kept, "left_out": left, "families": ecdf["families"],
        "max_budget": top, "auc": {s: v["auc"] for s, v in ecdf["solvers"].items()},
        "ecdf_at": at, "weighting_note": ecdf["weighting_note"],
        "ranking": {"mean_ranks": rank["mean_ranks"], "test": rank["test"], "alpha": rank["alpha"],
                    "pairs": [{k: p[k] for k in ("a", "b", "p_holm", "significant")} for p in rank["pairs"]],
                    "blocks": len(rank["blocks"]), "note": rank.get("note")},
        "per_instance": per_inst,
    }
    summary = _round(json.loads(json.dumps(summary, default=float)))
    SUMMARY.write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    return summary


# --------------------------------------------------------------------------- rendering (stdlib only)

def _num(x: Any) -> float:
    return math.inf if x == "inf" else float(x)


def _fmt(x: Any) -> str:
    x = _num(x)
    return "no feasible design" if math.isinf(x) else f"{x:.6g}"


def _names(xs: list[str]) -> str:
    xs = [f"`{x}`" for x in xs]
    return xs[0] if len(xs) == 1 else ", ".join(xs[:-1]) + " and " + xs[-1]


def _best(d: dict[str, float]) -> list[str]:
    top = max(d.values())
    return sorted(s for s, v in d.items() if v == top)


#: the analysis's finest target precision (`pkmbench.analysis.core.FINEST_PRECISION`): medians
#: closer than this times |f*| tie, as in the ranking (stdlib only here, so the value is repeated;
#: tests/test_constrained_solvers.py checks that it equals the analysis's)
TIE_PRECISION = 1e-6


def _at_least_tied(row: dict[str, Any], local: list[str], glob: list[str]) -> bool:
    """Whether the best local median is the best or within the tie distance of the best global one
    (``TIE_PRECISION * |f*|``, or ``TIE_PRECISION`` with f* 0 or unknown: the ranking's rule)."""
    best_local = min(_num(row["solvers"][n]["median"]) for n in local)
    best_global = min(_num(row["solvers"][n]["median"]) for n in glob)
    f = row.get("f_star")
    tol = TIE_PRECISION * (abs(_num(f)) if f not in (None, "inf") and _num(f) != 0 else 1.0)
    return best_local <= best_global + tol


def render(s: dict[str, Any]) -> dict[str, str]:
    out: dict[str, str] = {}
    inst, fams = s["instances"], sorted({s["families"][i] for i in s["instances"]})
    left = s["left_out"]
    lines = [f"Compared on {len(inst)} of the suite's {len(inst) + len(left)} instances "
             f"({len(fams)} {'family' if len(fams) == 1 else 'families'}: {', '.join(fams)}), {s['seeds']} runs each, every solver at the "
             f"instance's default budget (the same for all), master seed 0."]
    if left:
        lines.append("Left out (each compared solver needs its stored runs there): "
                     + "; ".join(f"{i} ({why})" for i, why in sorted(left.items())) + ".")
    lines.append(s["weighting_note"])
    out["scope"] = "\n\n".join(lines) + "\n"

    rows = ["| instance | budget | f* | " + " | ".join(f"`{n}`" for n in s["solvers"]["local"] + s["solvers"]["global"])
            + " |", "|---|---|---|" + "---|" * (len(s["solvers"]["local"]) + len(s["solvers"]["global"]))]
    for i in inst:
        p = s["per_instance"][i]
        cells = []
        for n in s["solvers"]["local"] + s["solvers"]["global"]:
            c = p["solvers"][n]
            cells.append(_fmt(c["median"]) + (f" ({c['failed']} failed)" if c["failed"] else ""))
        rows.append(f"| {i} | {p['budget']} | {_fmt(p['f_star'])} | " + " | ".join(cells) + " |")
    out["table"] = "Median final value of the runs (smaller is better):\n\n" + "\n".join(rows) + "\n"

    auc = s["auc"]
    order = sorted(auc, key=lambda n: (-auc[n], n))
    lines = ["| solver | kind | ECDF AUC | " + " | ".join(f"ECDF at {float(f):g} B" for f in s["ecdf_at"]) + " |",
             "|---|---|---|" + "---|" * len(s["ecdf_at"])]
    for n in order:
        kind = "local (multistart)" if n in s["solvers"]["local"] else "global"
        lines.append(f"| `{n}` | {kind} | {auc[n]:.3f} | "
                     + " | ".join(f"{s['ecdf_at'][f][n]:.3f}" for f in s["ecdf_at"]) + " |")
    out["ecdf"] = (f"B = {round(_num(s['max_budget']))} evaluations, the largest budget of the compared instances; "
                   "targets f* + Δ|f*|, Δ = 1e-1 … 1e-6 (the report's).\n\n" + "\n".join(lines) + "\n")

    r = s["ranking"]
    mr = r["mean_ranks"]
    ranked = sorted(mr, key=lambda n: (mr[n], n))
    lines = ["| solver | mean rank |", "|---|---|"] + [f"| `{n}` | {mr[n]:.2f} |" for n in ranked]
    sig = [p for p in r["pairs"] if p["p_holm"] is not None and _num(p["p_holm"]) < r["alpha"]]
    t = r["test"]
    test = (f"{t['name']}: p = {_num(t['p']):.3g}" if t else "no test (fewer than two blocks)")
    lines.append("")
    if not r["pairs"]:
        post = "No post-hoc comparison ran (it needs two blocks or more)."
    elif sig:
        post = ("Pairs with Holm-adjusted p < 0.05: "
                + "; ".join(f"`{p['a']}` vs `{p['b']}` (p = {_num(p['p_holm']):.3g})" for p in sig) + ".")
    else:
        post = (f"No pair of solvers has a Holm-adjusted p below {r['alpha']} "
                f"(the smallest is {min(_num(p['p_holm']) for p in r['pairs']):.3g}).")
    lines.append(f"{r['blocks']} {'block' if r['blocks'] == 1 else 'blocks'} (families); {test}. {post}")
    out["ranking"] = "\n".join(lines) + "\n"

    loc = s["solvers"]["local"]
    first = _best(auc)
    early, full = s["ecdf_at"][str(min(_num(f) for f in s["ecdf_at"]))], s["ecdf_at"]["1.0"]
    best_early, best_full = _best(early), _best(full)
    lines = [f"* Try first: {_names(first)} (the largest area under the runtime ECDF, "
             f"{auc[first[0]]:.3f}; next {_names([n for n in order if n not in first][:1])}, "
             f"{auc[[n for n in order if n not in first][0]]:.3f}).",
             f"* At a small budget ({min(_num(f) for f in s['ecdf_at']):g} B = "
             f"{round(min(_num(f) for f in s['ecdf_at']) * s['max_budget'])} evaluations) the most "
             f"(instance, target, run) triples are hit by {_names(best_early)} ({early[best_early[0]]:.3f}); "
             f"at the full budget by {_names(best_full)} ({full[best_full[0]]:.3f}).",
             f"* Best mean rank of the final values: {_names([ranked[0]])} ({mr[ranked[0]]:.2f}); "
             + ("its Holm-adjusted p is below 0.05 against "
                + _names(sorted({p['a'] if p['b'] == ranked[0] else p['b'] for p in sig if ranked[0] in (p['a'], p['b'])}))
                + "." if any(ranked[0] in (p["a"], p["b"]) for p in sig)
                else "no other solver has a Holm-adjusted p below 0.05 against it on these few blocks, "
                     "so the order is a tendency, not a finding.")]
    wins = [i for i in inst if _at_least_tied(s["per_instance"][i], loc, s["solvers"]["global"])]
    lines.append(f"* The local multistart solver's median is the best (or tied best) on {len(wins)} of "
                 f"{len(inst)} compared instances" + (f" ({', '.join(wins)})." if wins else "."))
    out["reading"] = "\n".join(lines) + "\n"
    return out


def write() -> None:
    s = json.loads(SUMMARY.read_text())
    blocks = render(s)
    text = DOC.read_text()
    DOC.write_text(BLOCK.sub(lambda m: m.group(1) + blocks[m.group(2)] + m.group(4), text))


def check() -> list[str]:
    """The names of the doc's generated blocks that differ from the summary's (empty: all agree)."""
    s = json.loads(SUMMARY.read_text())
    blocks = render(s)
    found = {m.group(2): m.group(3) for m in BLOCK.finditer(DOC.read_text())}
    bad = [n for n, txt in found.items() if blocks.get(n) != txt]
    bad += [f"{n} (missing)" for n in blocks if n not in found]
    return bad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--extract", nargs="+", metavar="DIR", help="LOCAL_DIR [LOCAL_DIR ...] GLOBAL_DIR")
    ap.add_argument("--meta", action="append", default=[], help="KEY=VALUE: how the data were measured")
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()
    if a.extract:
        s = extract([Path(d) for d in a.extract[:-1]], Path(a.extract[-1]), dict(m.split("=", 1) for m in a.meta))
        print(f"{len(s['instances'])} instances kept, left out: {s['left_out']}")
    if a.write:
        write()
    if a.check:
        bad = check()
        for b in bad:
            print(f"docs/local-vs-global.md: generated block {b} differs from {SUMMARY.relative_to(ROOT)}")
        sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
