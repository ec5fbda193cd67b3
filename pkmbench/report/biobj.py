"""The multi-objective report of a results directory, in COCO's bbob-biobj terms.

Written by :func:`write_biobj_report` for the records with ``n_obj >= 2`` (`pkmbench.report.build`
dispatches them here): per instance a table of the final indicators (COCO's hypervolume-indicator
difference to the reference set, IGD+ and additive epsilon), ERT per target, the fixed-budget
indicator, the front in design terms, and the figures: each solver's best and median attainment
surfaces over the reference front (moocore's EAF), the indicator's convergence (median and
quartiles), the non-dominated union of the runs coloured by the design variable that changes most
along it; across instances the runtime ECDF over COCO's 58 targets, ERT per target and the
Friedman / Holm / CD ranking of the final indicator difference. Tables as for one objective
(Markdown, CSV, LaTeX); HTML and LaTeX documents through `pkmbench.report.html` and
`pkmbench.report.latexdoc`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import biobj as an
from ..analysis import core
from ..data import biobj as mo
from ..data.schema import json_safe, slug
from .pages import remove_unasked_pages
from .suiteplots import SUITE_FORMATS
from .tables import Table

__all__ = ["write_biobj_report", "indicator_tables", "ert_table", "fixed_budget_table",
           "ranking_table", "design_table", "FLOOR"]

#: the formats of a multi-objective figure: those of the cross-instance figures (PNG and PDF)
MO_FORMATS: tuple[str, ...] = SUITE_FORMATS
#: convergence plots draw indicator differences below this (the ones that beat the reference set
#: too) at this value: a log axis cannot show 0 or less
FLOOR = 1e-6


def _label(key: str) -> str:
    return "tab:" + re.sub(r"[^A-Za-z0-9:-]+", "-", key.replace("/", "-")).strip("-")


def _write(d: Path, name: str, t: Table, key: str) -> None:
    (d / f"{name}.csv").write_text(t.to_csv())
    (d / f"{name}.md").write_text(t.to_markdown())
    (d / f"{name}.tex").write_text(t.to_latex(label=_label(key)))


def _e(x: float) -> str:
    return "inf" if x == float("inf") else f"{x:.3g}"


# ------------------------------------------------------------------------------- tables

def indicator_tables(inst: str, by: Mapping[str, Any], ref: an.Reference, budget: Any) -> Table:
    """Median [q1, q3] and best of the final HV-indicator difference, median IGD+ and epsilon."""
    rows, labels = [], sorted(by, key=lambda s: (by[s]["stats"]["hv_diff"]["median"], s))
    for lab in labels:
        e, s = by[lab], by[lab]["stats"]
        rows.append([lab, e["runs"], e["failed"], s["hv_diff"]["median"], s["hv_diff"]["q1"],
                     s["hv_diff"]["q3"], s["hv_diff"]["best"], s["igd_plus"]["median"],
                     s["eps_add"]["median"], s["size"]["median"]])
    t = Table(f"Final indicators on {inst}",
              ["solver", "runs", "failed", "ΔHV median", "ΔHV q1", "ΔHV q3", "ΔHV best",
               "IGD+ median", "eps+ median", "archive size"], rows,
              digits=[0, 0, 0, 6, 6, 6, 6, 5, 5, 1],
              tex_columns=[None, None, None, r"$\Delta$HV med.", r"$\Delta$HV $q_1$", r"$\Delta$HV $q_3$",
                           r"$\Delta$HV best", "IGD+ med.", r"$\varepsilon_+$ med.", "size"],
              caption=(f"ΔHV: COCO's indicator difference of the final archive to the reference set "
                       f"(reference value {ref.value:.6f} minus the archive's hypervolume in the "
                       f"normalised objective space, or plus its distance to the region of interest "
                       f"while it dominates nothing there; 0 = the reference set, < 0 beats it). "
                       f"IGD+ and additive epsilon of the final archive against the {len(ref.points)} "
                       f"reference points, in the objective space normalised by ideal and nadir. "
                       f"Budget {budget} evaluations; a failed run or an empty archive counts as inf."))
    return t.bold_min([3, 6, 7, 8])


def ert_table(title: str, ert: Mapping[str, Mapping[str, Sequence[Mapping[str, Any]]]],
              targets: Sequence[float]) -> Table:
    """ERT (successes / runs) per solver and target; one row per (instance, solver)."""
    rows = []
    multi = len(ert) > 1
    for inst, by in ert.items():
        for lab in sorted(by):
            cells = [inst] if multi else []
            cells.append(lab)
            for e in by[lab]:
                cells.append(f"{_e(e['ert'])} ({e['successes']}/{e['runs']})")
            rows.append(cells)
    cols = (["instance"] if multi else []) + ["solver"] + [f"ΔHV ≤ {t:g}" for t in targets]
    tex = ([None] if multi else []) + [None] + [rf"$\le 10^{{{int(round(np.log10(t)))}}}$" for t in targets]
    return Table(title, cols, rows, tex_columns=tex, index_columns=2 if multi else 1,
                 caption=("Expected running time (evaluations of all runs until success or their end, "
                          "divided by the successes) to reach an indicator difference at most the "
                          "target, with (successful runs / runs); inf: no run reached it."))


def fixed_budget_table(inst: str, fb: Mapping[str, Sequence[Mapping[str, Any]]]) -> Table:
    """Median [q1, q3] of the indicator difference at fractions of the budget."""
    labs = sorted(fb)
    fr = fb[labs[0]] if labs else []
    rows = [[lab] + [f"{_e(c['median'])} [{_e(c['q1'])}, {_e(c['q3'])}]" for c in fb[lab]] for lab in labs]
    return Table(f"Indicator difference at fixed budgets on {inst}",
                 ["solver"] + [f"{c['evaluations']} evals" for c in fr], rows,
                 caption="Median [q1, q3] over runs of COCO's indicator difference of the archive after "
                         "that many evaluations (inf: no feasible point yet).")


def ranking_table(rk: Mapping[str, Any], ecdf: Mapping[str, Any]) -> Table:
    labs = sorted(rk["mean_ranks"], key=lambda s: (rk["mean_ranks"][s], s))
    vs = {v["solver"]: v for v in rk.get("vs_control") or []}
    rows = []
    for lab in labs:
        v = vs.get(lab)
        rows.append([lab, rk["mean_ranks"][lab], ecdf["solvers"].get(lab, {}).get("auc"),
                     "control" if lab == rk.get("control") else (None if v is None else v["p_holm"])])
    test = rk.get("test") or {}
    tline = (f"{test.get('name')} test: statistic {test['statistic']:.3g}, p = {test['p']:.3g}. "
             if test.get("statistic") is not None else
             ("No test (needs 2 solvers and 2 blocks). " if not test else f"{test.get('name')}: p = {test.get('p'):.3g}. "))
    sig = [p for p in rk.get("pairs") or [] if p["significant"]]
    pairs = ("Significant pairs (Holm p < 0.05): " + ", ".join(f"{p['a']} vs {p['b']} ({p['p_holm']:.3g})"
                                                              for p in sig) + ". ") if sig else \
        "No pair differs significantly (every Holm-adjusted p >= 0.05). " if rk.get("pairs") else ""
    t = Table("Ranking on the final indicator difference", ["solver", "mean rank", "ECDF area",
                                                            "Holm p vs best"], rows,
              digits=[0, 2, 3, 3],
              caption=(f"Mean rank (1 = best) of each solver's median final ΔHV per instance over "
                       f"{len(rk['instances'])} instances; ties below {an.TIE_PRECISION:g} (the finest "
                       f"positive target). " + tline + pairs + "ECDF area: area under the runtime ECDF "
                       "over COCO's 58 bbob-biobj targets, on log10 evaluations. " + rk.get("weighting_note", "")))
    return t.bold_min([1])


def design_table(inst: str, F: np.ndarray, X: np.ndarray | None, ref: an.Reference,
                 variables: Sequence[str], n: int = 7) -> Table | None:
    """Designs at ``n`` points spread along the runs' non-dominated union (inside the ROI)."""
    if X is None or not len(F):
        return None
    inside = ((F <= ref.nadir) & (F >= ref.ideal - 1e-12 * np.abs(ref.ideal))).all(axis=1)
    if inside.sum() >= 2:
        F, X = F[inside], X[inside]
    idx = np.unique(np.linspace(0, len(F) - 1, min(n, len(F))).round().astype(int))
    names = list(variables) if len(variables) == X.shape[1] else [f"x{i}" for i in range(X.shape[1])]
    # units in parentheses: a wrapped LaTeX header "\\[unit]" reads as the spacing argument of \\
    objs = [f"{o}" + (f" ({u})" if u else "") for o, u in zip(ref.objectives, ref.units)]
    rows = [[int(k + 1), *map(float, F[i]), *map(float, X[i])] for k, i in enumerate(idx)]
    return Table(f"The front in design terms on {inst}", ["point", *objs, *names], rows,
                 digits=[0] + [4] * len(objs) + [4] * len(names),
                 caption=(f"{len(idx)} points spread along the non-dominated union of every run's final "
                          f"archive (sorted by {ref.objectives[0]}), inside the region of interest, with "
                          f"their designs: which geometry each part of the front is."))


# ------------------------------------------------------------------------------- figures

def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return matplotlib, plt


def _limits(ref: an.Reference) -> tuple[np.ndarray, np.ndarray]:
    span = ref.nadir - ref.ideal
    return ref.ideal - 0.05 * span, ref.nadir + 0.1 * span


def attainment_figure(inst: str, by: Mapping[str, Sequence[Mapping[str, Any]]], ref: an.Reference,
                      out: Path, styles: Mapping[str, Mapping[str, Any]],
                      formats: Sequence[str] = MO_FORMATS) -> Path | None:
    """One panel per solver: its best and median attainment surfaces and the reference front."""
    from .plots import figure_size, save, style

    matplotlib, plt = _plt()
    labs = sorted(by)
    if not labs or len(ref.ideal) != 2:
        return None
    ncol = min(4, len(labs))
    nrow = -(-len(labs) // ncol)
    lo, hi = _limits(ref)
    rx, ry = mo.staircase(ref.points, hi)
    with matplotlib.rc_context(style()):
        w, _ = figure_size("page")
        fig, axes = plt.subplots(nrow, ncol, figsize=(w, 1.9 * nrow + 0.4), sharex=True, sharey=True,
                                 squeeze=False, layout="constrained")
        for ax, lab in zip(axes.flat, labs):
            runs = [an.final_front(r) for r in by[lab]]
            n = len(runs)
            nonempty = [F for F in runs if len(F)]
            ax.plot(rx, ry, color="0.6", lw=2.2, label="reference front")
            col = styles.get(lab, {}).get("color", "C0")
            if nonempty:
                k_med = -(-n // 2)
                levels = [1] + ([k_med] if k_med <= len(nonempty) else [])
                surf = mo.attainment_surfaces(nonempty, levels)
                bx, by_ = mo.staircase(surf[1], hi)
                ax.plot(bx, by_, color=col, lw=1.0, ls="--", label="best (1 run)")
                if k_med in surf and len(surf[k_med]):
                    mx, my = mo.staircase(surf[k_med], hi)
                    ax.plot(mx, my, color=col, lw=1.4, label=f"median ({k_med} of {n})")
            ax.set_title(lab, fontsize="small")
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.grid(True, alpha=0.3)
        for k, ax in enumerate(list(axes.flat)[len(labs):], start=len(labs)):
            ax.set_visible(False)
            above = axes.flat[k - ncol]          # the panel over an empty slot ends its column
            above.xaxis.set_tick_params(labelbottom=True)
            above.set_xlabel(_axis(ref, 0))
        for ax in axes[-1]:
            ax.set_xlabel(_axis(ref, 0))
        for ax in axes[:, 0]:
            ax.set_ylabel(_axis(ref, 1))
        h, lb = axes.flat[0].get_legend_handles_labels()
        fig.legend(h[:1] + [plt.Line2D([], [], color="k", ls="--", lw=1.0), plt.Line2D([], [], color="k", lw=1.4)],
                   ["reference front", "best attainment surface", "median attainment surface"],
                   loc="outside lower center", ncol=3, frameon=False, fontsize="small")
        fig.suptitle(f"Attainment surfaces of the final archives on {inst}")
        return save(fig, out, "attainment", formats=formats, remove_stale=True)[0]


def _axis(ref: an.Reference, i: int) -> str:
    u = ref.units[i]
    return ref.objectives[i] + (f" [{u}]" if u else "")


def convergence_figure(inst: str, by: Mapping[str, Sequence[Mapping[str, Any]]], out: Path,
                       styles: Mapping[str, Mapping[str, Any]],
                       formats: Sequence[str] = MO_FORMATS) -> Path | None:
    """Median (line) and quartiles (band) of the indicator difference against evaluations."""
    from .plots import figure_size, save, style

    matplotlib, plt = _plt()
    recs = [r for rs in by.values() for r in rs]
    top = core.max_budget(recs)
    grid = np.unique(np.round(np.geomspace(1, top, 80)))
    conv = {lab: an.convergence(by[lab], grid) for lab in sorted(by)}
    if not any(np.isfinite(c["median"]).any() for c in conv.values()):
        return None  # every run failed or never had a feasible point: nothing to draw on a log scale
    with matplotlib.rc_context(style()):
        fig, ax = plt.subplots(figsize=figure_size("page", 0.42), layout="constrained")
        for lab, c in conv.items():
            st = styles.get(lab, {})
            med = np.where(np.isfinite(c["median"]), np.maximum(c["median"], FLOOR), np.nan)
            q1 = np.where(np.isfinite(c["q1"]), np.maximum(c["q1"], FLOOR), np.nan)
            q3 = np.where(np.isfinite(c["q3"]), np.maximum(c["q3"], FLOOR), np.nan)
            ax.plot(grid, med, color=st.get("color"), ls=st.get("linestyle", "-"), label=lab)
            ax.fill_between(grid, q1, q3, color=st.get("color"), alpha=0.15, lw=0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("function evaluations (log scale)")
        ax.set_ylabel("indicator difference ΔHV")
        ax.set_title(f"Convergence of COCO's indicator difference on {inst}\n(median and quartile band; "
                     f"values <= {FLOOR:g} drawn at {FLOOR:g})", fontsize="small")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)
        return save(fig, out, "convergence", formats=formats, remove_stale=True)[0]


def ecdf_figure(ecdf: Mapping[str, Any], out: Path, styles: Mapping[str, Mapping[str, Any]], what: str,
                formats: Sequence[str] = MO_FORMATS) -> Path:
    from .plots import figure_size, save, style

    matplotlib, plt = _plt()
    with matplotlib.rc_context(style()):
        fig, ax = plt.subplots(figsize=figure_size("page", 0.42), layout="constrained")
        x = np.asarray(ecdf["budgets"], dtype=float)
        sol = ecdf["solvers"]
        for lab in sorted(sol, key=lambda s: (-sol[s]["auc"], s)):
            st = styles.get(lab, {})
            ax.step(x, sol[lab]["ecdf"], where="post", color=st.get("color"), ls=st.get("linestyle", "-"),
                    label=f"{lab} (area {sol[lab]['auc']:.3f})")
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("function evaluations (log scale)")
        ax.set_ylabel("fraction of (instance, target, run)")
        ax.set_title(f"Runtime ECDF, {what}\nCOCO's bbob-biobj targets ΔHV ≤ 10^0 … 10^-5, 0, "
                     f"-10^-5 … -10^-4", fontsize="small")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # no run with a trace: no curve, no legend (no warning)
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)
        return save(fig, out, "biobj-ecdf", formats=formats, remove_stale=True)[0]


def design_figure(inst: str, F: np.ndarray, X: np.ndarray | None, ref: an.Reference,
                  variables: Sequence[str], lower: Any, upper: Any, out: Path,
                  formats: Sequence[str] = MO_FORMATS) -> Path | None:
    """The runs' non-dominated union, coloured by the two design variables that change most along it."""
    from .plots import figure_size, save, style

    if X is None or len(F) < 2 or len(ref.ideal) != 2:
        return None
    matplotlib, plt = _plt()
    lo, hi = _limits(ref)
    inside = ((F >= lo) & (F <= hi)).all(axis=1)
    if inside.sum() >= 2:
        F, X = F[inside], X[inside]
    names = list(variables) if len(variables) == X.shape[1] else [f"x{i}" for i in range(X.shape[1])]
    span = (np.asarray(upper, float) - np.asarray(lower, float)) if lower is not None else np.ptp(X, axis=0)
    spread = np.ptp(X, axis=0) / np.where(span > 0, span, 1.0)
    pick = list(np.argsort(-spread, kind="stable")[:2])
    with matplotlib.rc_context(style()):
        w, _ = figure_size("page")
        fig, axes = plt.subplots(1, len(pick), figsize=(w, 2.8), squeeze=False, layout="constrained")
        for ax, j in zip(axes[0], pick):
            ax.plot(ref.points[:, 0], ref.points[:, 1], color="0.7", lw=2.5, zorder=1, label="reference set")
            sc = ax.scatter(F[:, 0], F[:, 1], c=X[:, j], s=9, cmap="viridis", zorder=2)
            fig.colorbar(sc, ax=ax, label=names[j])
            ax.set_xlabel(_axis(ref, 0))
            ax.set_ylabel(_axis(ref, 1))
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_title(f"coloured by {names[j]}", fontsize="small")
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"The front in design terms on {inst}: non-dominated union of all final archives")
        return save(fig, out, "front-designs", formats=formats, remove_stale=True)[0]


def cd_figure(rk: Mapping[str, Any], out: Path, labels: Sequence[str],
              formats: Sequence[str] = MO_FORMATS) -> Path | None:
    from .suiteplots import cd_diagram

    paths = cd_diagram(rk, out / "biobj-cd.png", title="final indicator difference", labels=labels,
                       formats=formats, remove_stale=True)
    return paths[0] if paths else None


# ------------------------------------------------------------------------------- the report

def write_biobj_report(out: str | Path, records: Sequence[Mapping[str, Any]], *,
                       manifest: Mapping[str, Any] | None = None, context: str = "",
                       plots: bool = True, html: bool = False, latex_doc: bool = False,
                       families: Mapping[str, str] | None = None, weighting: str = "family",
                       title: str = "", png_only: bool = False) -> str:
    """Write the multi-objective report of ``records`` into ``out``; return its terminal text.

    Files: per instance (in ``out/<instance>/`` when there are several) ``indicators``,
    ``ert``, ``fixed-budget`` and ``front-designs`` tables (``.md``, ``.csv``, ``.tex``) and
    the ``attainment``, ``convergence`` and ``front-designs`` figures; at the top
    ``biobj-ranking`` and ``biobj-ert-targets`` tables, the ``biobj-ecdf`` and ``biobj-cd``
    figures, ``biobj-summary.json``, ``report.md`` and, when asked, ``report.html`` and
    ``report-doc.tex``. Figures are PNG and PDF, or PNG only with ``png_only``.
    """
    from ..data.manifest import style_slots
    from .plots import figure_formats, solver_styles

    formats = figure_formats(png_only, vector=MO_FORMATS[1:])

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    recs = an.mo_records(records)
    if recs and not all("label" in r for r in recs):
        from ..analysis.summary import label_records

        recs = label_records(recs)
    groups = an.mo_groups(recs)
    facts = {inst: _mo_facts(inst, rs) for inst, rs in ((i, [r for b in by.values() for r in b])
                                                         for i, by in groups.items())}
    refs = {inst: f["reference"] for inst, f in facts.items() if f and f["reference"] is not None}
    labels = sorted({r["label"] for r in recs})
    styles = solver_styles(labels, preferred=style_slots(manifest))
    insts = list(groups)
    multi = len(insts) > 1
    fam = {i: (families or {}).get(i) or next(r["problem"] for r in recs if r["instance"] == i) for i in insts}
    table = an.indicator_table(recs, refs)
    # traces measured against another reference set are not mixed with the installed one's
    traces = an.comparable_traces(recs, refs)
    tgroups = an.mo_groups(traces["records"])
    ert = an.ert_table(traces["records"])
    fb = an.fixed_budget(traces["records"])
    sections: list[tuple[str, list[Any]]] = []
    details: list[tuple[str, list[Any]]] = []
    all_tables: dict[str, Table] = {}
    text: list[str] = []
    summary: dict[str, Any] = {"format": 1, "kind": "biobj", "targets": list(an.ECDF_TARGETS),
                               "ert_targets": list(an.ERT_TARGETS), "instances": {}}
    warnings = [f"WARNING: {i} has no reference set here (its plugin is missing or declares none): "
                "no indicator is computed for it." for i in insts if i not in refs] + traces["warnings"]
    roi = {i: an.degenerate_roi(i, refs[i]) for i in insts if i in refs}
    warnings += [w for w in roi.values() if w]
    for inst in insts:
        d = out / slug(inst) if multi else out
        d.mkdir(parents=True, exist_ok=True)
        by = groups[inst]
        items: list[Any] = []
        ref = refs.get(inst)
        budget = next((r.get("budget") for rs in by.values() for r in rs if r.get("budget")), None)
        tabs: dict[str, Table] = {}
        if ref is not None:
            tabs["indicators"] = indicator_tables(inst, table[inst], ref, budget)
        if inst in ert:
            tabs["ert"] = ert_table(f"ERT per target on {inst}", {inst: ert[inst]}, an.ERT_TARGETS)
            tabs["fixed-budget"] = fixed_budget_table(inst, fb[inst])
        F, X = an.union_front([r for rs in by.values() for r in rs])
        pf = facts[inst] or {}
        variables = list(pf.get("variables") or [])
        dt = design_table(inst, F, X, ref, variables) if ref is not None else None
        if dt is not None:
            tabs["front-designs"] = dt
        for name, t in tabs.items():
            _write(d, name, t, f"{inst}-{name}")
            all_tables[f"{inst}/{name}"] = t
        images: list[tuple[Path, str]] = []
        if plots and ref is not None:
            p = attainment_figure(inst, by, ref, d, styles, formats)
            if p:
                images.append((p, f"Best and median attainment surfaces of each solver's final archives "
                                  f"against the reference front on {inst}"))
        if plots and inst in tgroups:
            p = convergence_figure(inst, tgroups[inst], d, styles, formats)
            if p:
                images.append((p, f"Indicator difference against evaluations on {inst}: median and "
                                  f"interquartile band"))
        if plots and ref is not None:
            p = design_figure(inst, F, X, ref, variables, pf.get("lower"), pf.get("upper"), d, formats)
            if p:
                images.append((p, f"The front in design terms on {inst}: every run's final non-dominated "
                                  f"points together, coloured by the design variables that change most"))
        head = inst if inst == fam[inst] else f"{inst} ({fam[inst]})"
        sections.append((head, [t for k, t in tabs.items() if k != "fixed-budget"][:1] + images[:1] +
                         [tabs[k] for k in ("ert", "fixed-budget") if k in tabs] + images[1:] +
                         ([tabs["front-designs"]] if "front-designs" in tabs else [])))
        if "indicators" in tabs:
            text += [tabs["indicators"].to_text(), ""]
        summary["instances"][inst] = {
            "family": fam[inst], "budget": budget,
            "reference": None if ref is None else {"value": ref.value, "points": len(ref.points),
                                                   "ideal": ref.ideal.tolist(), "nadir": ref.nadir.tolist(),
                                                   "how": ref.how, "fingerprint": ref.fingerprint},
            "degenerate_roi": bool(roi.get(inst)),
            "traces_left_out": traces["left_out"].get(inst, 0),
            "traces_shifted": traces["shifted"].get(inst, 0),
            "solvers": {lab: {**{k: table[inst][lab][k] for k in ("runs", "failed", "run_index", "hv_diff",
                                                                  "igd_plus", "eps_add", "size")},
                              "stats": table[inst][lab]["stats"],
                              "ert": ert.get(inst, {}).get(lab), "fixed_budget": fb.get(inst, {}).get(lab)}
                        for lab in by} if inst in table else {},
        }
    ecdf = an.runtime_ecdf(traces["records"], families=fam, weighting=weighting)
    rk = an.rank({i: table[i] for i in insts if i in table}, fam, weighting=weighting)
    summary["ecdf"] = {"auc": {lab: s["auc"] for lab, s in ecdf["solvers"].items()},
                       "weighting_note": ecdf["weighting_note"]}
    summary["ranking"] = {k: rk.get(k) for k in ("solvers", "instances", "mean_ranks", "test", "pairs",
                                                 "vs_control", "control", "cd", "alpha", "note", "weighting")}
    suite_items: list[Any] = []
    if rk["mean_ranks"]:
        rt = ranking_table(rk, ecdf)
        _write(out, "biobj-ranking", rt, "biobj-ranking")
        all_tables["biobj-ranking"] = rt
        suite_items.append(rt)
        text += [rt.to_text(), ""]
    if plots:
        what = (f"{len(insts)} instances" + (", each family weighted equally" if weighting == "family"
                                               else "")) if multi else insts[0]
        suite_items.append((ecdf_figure(ecdf, out, styles, what, formats),
                            "Runtime ECDF over COCO's bbob-biobj indicator-difference targets. "
                            + ecdf["weighting_note"]))
        if multi:
            p = cd_figure(rk, out, labels, formats)
            if p:
                suite_items.append((p, "Critical-difference diagram of the final indicator difference"))
    ertall = ert_table("ERT per instance and target", ert, an.ERT_TARGETS)
    _write(out, "biobj-ert-targets", ertall, "biobj-ert-targets")
    all_tables["biobj-ert-targets"] = ertall
    sections.insert(0, ("Multi-objective: across instances" if multi else "Multi-objective summary",
                        suite_items))
    details.append(("Runs (multi-objective): final indicators per run", [_runs_table(table)]))
    line = _verdict(rk, ecdf, {i: table[i] for i in insts if i in table})
    summary["verdict"], summary["warnings"] = line, warnings
    (out / "biobj-summary.json").write_text(json.dumps(json_safe(summary), indent=2) + "\n")
    md = [f"# {title or 'pkmbench multi-objective report'}", "", f"**{line}**", "",
          *[f"**{w}**\n" for w in warnings], context, ""]
    for head, items in sections + details:
        md += [f"## {head}", ""]
        md += [t.to_markdown() if isinstance(t, Table) else f"![{t[1]}]({Path(t[0]).relative_to(out)})\n"
               for t in items]
    (out / "report.md").write_text("\n".join(md))
    (out / "report.tex").write_text("\n".join(t.to_latex(label=_label(k)) for k, t in all_tables.items()))
    doc_title = title or "pkmbench multi-objective report"
    if html:
        from .html import write_html

        write_html(out / "report.html", sections=sections, details=details, manifest=manifest or {},
                   title=doc_title, subtitle=context, verdict=line, warnings=warnings)
    if latex_doc:
        from .latexdoc import write_document

        write_document(out / "report-doc.tex", doc_title, sections + details,
                       intro=" ".join([line, *warnings]))
    return "\n".join([line, *warnings, "", *text, *remove_unasked_pages(out, html, latex_doc)]).rstrip()


def _facts_here(problem: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """What the MO report needs from a problem plugin, as plain data: its reference set (an
    `pkmbench.analysis.biobj.Reference`, or None), variable names and box."""
    from ..plugin.registry import get_problem

    prob = get_problem(problem, **params)
    try:
        ref = an.reference_of(prob)
    except Exception:  # a broken pareto_reference(): no indicators for the instance
        ref = None
    return {"reference": ref, "variables": [v.name for v in prob.variables],
            "lower": np.array(prob.lower, dtype=float), "upper": np.array(prob.upper, dtype=float)}


def _mo_facts(inst: str, runs: Sequence[Mapping[str, Any]]) -> dict[str, Any] | None:
    """`_facts_here` of the instance's problem, through `pkmbench.run.plan.plugin_call` (as the
    single-objective report's `pkmbench.report.build._resolve`): here for a built-in plugin, else
    in an isolated child; None (with one WARNING line on stderr) when it fails or is not installed."""
    import sys

    from ..plugin.registry import problems as _problems
    from ..run.plan import builtin, plugin_call

    r = runs[0]
    try:
        cls = _problems.get(r["problem"])
    except Exception:  # the plugin is not installed here: no reference, no design names
        return None
    try:
        return plugin_call(_facts_here, r["problem"], dict(r["params"]), trusted=builtin(cls),
                           what=f"problem {r['problem']!r}", hook="construction or pareto_reference()",
                           timeout=60.0)
    except KeyboardInterrupt:
        raise
    except Exception as e:
        text = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"WARNING: {inst}: {text}; reported without the plugin's extras", file=sys.stderr)
        return None


def _runs_table(table: Mapping[str, Mapping[str, Any]]) -> Table:
    rows = []
    for inst, by in table.items():
        for lab in sorted(by):
            e = by[lab]
            for k, ri in enumerate(e["run_index"]):
                rows.append([inst, lab, ri, e["hv_diff"][k], e["igd_plus"][k], e["eps_add"][k], e["size"][k]])
    return Table("Final indicators per run", ["instance", "solver", "run", "ΔHV", "IGD+", "eps+", "size"],
                 rows, digits=[0, 0, 0, 6, 5, 5, 0], index_columns=3,
                 tex_columns=[None, None, None, r"$\Delta$HV", "IGD+", r"$\varepsilon_+$", None])


def _verdict(rk: Mapping[str, Any], ecdf: Mapping[str, Any], table: Mapping[str, Mapping[str, Any]],
             alpha: float = 0.05) -> str:
    """The single-objective report's verdict rule (`pkmbench.report.build.verdict`, shared, not
    copied) on the final indicator difference: per instance the Holm-adjusted Mann-Whitney
    comparison with the best (`pkmbench.analysis.biobj.compare_per_instance`); across instances
    the ranking's test (with two solvers the Wilcoxon signed-rank p, with more Friedman and Holm
    post-hoc); then the largest runtime-ECDF area."""
    # the report package's public names (pkmbench.report re-exports build's): report/build.py
    # dispatches MO records here lazily, so importing build itself would make the two modules a
    # cycle; the clean home of the rule is a module of its own below both (for build.py's owner)
    from . import InstanceReport, verdict

    if not table:
        return "Verdict: no instance with a reference set on which every solver ran: no ranking."
    reps = [InstanceReport(name=i, problem_name=i, params={}, records=[]) for i in table]
    line = verdict(reps, an.compare_per_instance(table, alpha),
                   rk if len(reps) > 1 and rk.get("mean_ranks") else None, alpha)
    if line.startswith("Verdict"):
        line = "Verdict (multi-objective, final indicator difference ΔHV)" + line[len("Verdict"):]
    auc = {s: round(float(d["auc"]), 3) for s, d in ecdf["solvers"].items()}
    if not auc:
        return line.rstrip(".") + "."
    top = max(auc.values())
    tops = sorted(s for s, v in auc.items() if v == top)
    if top == 0:
        tail = "; no solver reached a runtime-ECDF target (every area 0.000)"
    elif len(tops) > 1:
        tail = f"; largest runtime-ECDF area {top:.3f}, shared by {', '.join(tops)}"
    else:
        tail = f"; largest runtime-ECDF area: {tops[0]} ({top:.3f})"
    return line.rstrip(".") + tail + "."
