"""Figures: one style per solver in every figure, curves ending at the last evaluation,
regret against each instance's own best, paper sizes, safe labels."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from pkmbench.report import plots
from pkmbench.report.tables import Table, md_escape


def rec(solver, k, trace, nfev, *, scale=1.0, best_known=None, status="ok"):
    """A format-2 run record on toy-sphere (``scale`` makes the instance); ``seed`` kept for old readers."""
    fun = trace[-1][1] if trace else None
    instance = f"toy-sphere[scale={scale:g}]"
    return {"run_id": f"{instance}-{solver}-{k}", "instance": instance, "problem": "toy-sphere",
            "params": {"scale": scale, "fail_above": None}, "solver": solver, "options": {},
            "run_index": k, "seed": k, "master_seed": 0, "budget": 1000,
            "x": [1.0, -2.0, 0.5, 3.0], "fun": fun, "feasible": fun is not None, "violation": 0.0,
            "nfev": nfev, "nit": 1, "wall_s": 0.1, "cpu_s": 0.1, "objective_s": 0.01,
            "status": status, "stop_reason": "budget", "message": "", "traceback": "",
            "trace": trace, "diagnostics": {}, "best_known": best_known, "versions": {}}


def three_solvers(scale=1.0, solvers=("alpha", "beta", "gamma"), best_known=None):
    """Three runs per solver; solver i ends at 100 * (i + 1) evaluations."""
    out = []
    for i, s in enumerate(solvers):
        for k in range(3):
            f0 = scale * (3.0 + i + k)
            out.append(rec(s, k, [[1, f0 + 5], [10 * (k + 1), f0]], 100 * (i + 1), scale=scale,
                           best_known=best_known))
    return out


def svg_colours(path: Path) -> dict[str, set[str]]:
    """Solver label -> the stroke/fill colours of its artists (``gid="solver:<label>"``) in an SVG."""
    out: dict[str, set[str]] = {}
    for el in ET.parse(path).getroot().iter():
        gid = el.get("id") or ""
        if not gid.startswith("solver:"):
            continue
        label = gid[len("solver:"):]
        for sub in el.iter():
            for prop, val in re.findall(r"(stroke|fill)\s*:\s*(#[0-9a-fA-F]{6})", sub.get("style") or ""):
                out.setdefault(label, set()).add(val.lower())
    return out


def test_solver_styles_distinct_deterministic_and_colour_blind_safe():
    labels = [f"solver-{i:02d}" for i in range(12)]
    st = plots.solver_styles(labels[::-1])
    assert st == plots.solver_styles(labels)  # the order given does not matter
    combos = {(s["color"], s["marker"], s["linestyle"]) for s in st.values()}
    assert len(combos) == 12 and len({s["marker"] for s in st.values()}) == 12
    # the Okabe-Ito colours (Okabe and Ito 2008), not matplotlib's tab10/tab20
    okabe_ito = {"#000000", "#e69f00", "#56b4e9", "#009e73", "#f0e442", "#0072b2", "#d55e00", "#cc79a7"}
    assert {s["color"].lower() for s in st.values()} == okabe_ito
    first8 = [st[lab] for lab in labels[:8]]
    assert len({s["color"] for s in first8}) == 8 and {s["linestyle"] for s in first8} == {"-"}
    assert st[labels[8]]["linestyle"] != "-"  # beyond 8 colours the line style changes
    assert plots.figure_size("column", 0.5) == (3.5, 1.75) and plots.figure_size("page")[0] == 7.0
    with pytest.raises(ValueError, match="'half'"):
        plots.figure_size("half")


def test_a_solver_keeps_its_colour_across_reports_with_other_solver_sets():
    """catches: styles assigned by position in the sorted label set (issue 23: scipy-de is the
    second colour beside paper-pso and the first beside nevergrad-cma alone), for solvers with a
    declared slot and for names without one; and a declared slot ignored for a ``solver[options]``
    label."""
    slots = {"scipy-de": 0, "nevergrad-cma": 1, "paper-pso": 2, "pymoo-ga": 3, "pyswarms-pso": 4}
    a = plots.solver_styles(["paper-pso", "scipy-de", "nevergrad-cma", "pymoo-ga"], slots)
    b = plots.solver_styles(["scipy-de", "nevergrad-cma"], slots)
    c = plots.solver_styles(["aaa-new", "scipy-de", "pyswarms-pso", "my-solver"], slots)
    assert a["scipy-de"] == b["scipy-de"] == c["scipy-de"]
    assert a["nevergrad-cma"] == b["nevergrad-cma"] == {"color": plots.PALETTE[1], "marker": "s", "linestyle": "-"}
    assert len({s["color"] for s in a.values()}) == 4  # still distinct within a report
    assert plots.solver_styles(["paper-pso[w=0.5]"], slots)["paper-pso[w=0.5]"]["color"] == plots.PALETTE[2]
    # an unknown name: the same colour with any companions that do not claim its slot
    alone = plots.solver_styles(["my-solver"])["my-solver"]
    assert plots.solver_styles(["my-solver", "zzz", "scipy-de"], slots)["my-solver"] == alone
    assert c["my-solver"]["color"] != c["scipy-de"]["color"]


def test_declared_style_slots_travel_from_the_solver_class_through_the_manifest():
    """The core names no solver: a built-in keeps its colour because its class declares
    ``style_slot``, the plan stores it in the manifest and the report reads it back.
    catches: a plan that drops the slot (the report's colours then depend on a hash and on the
    other solvers), a reader that ignores later invocations, and a subclass (pymoo-ga-g) that
    silently inherits its parent's colour."""
    from pkmbench.data.manifest import style_slots
    from pkmbench.plugin.suite import Instance
    from pkmbench.run import BenchmarkConfig, plan
    from pkmbench.run.plan import plan_description

    desc = plan_description(plan(BenchmarkConfig([Instance("d", "delta-cyl")],
                                                 ["paper-pso", "scipy-de", "pymoo-ga-g"], seeds=1, budget=5)))
    slots = style_slots({"invocations": [{"plan": {"groups": [{"solver": "paper-pso", "style_slot": 7}]}},
                                         {"plan": desc}]})
    assert slots == {"paper-pso": 2, "scipy-de": 0}
    st = plots.solver_styles(["pymoo-ga-g", "paper-pso", "scipy-de"], slots)
    assert st["paper-pso"]["color"] == plots.PALETTE[2] and st["scipy-de"]["color"] == plots.PALETTE[0]
    # the one validity rule knows as many slots as the figures have styles
    from pkmbench.data.manifest import STYLE_SLOTS, style_slot

    assert STYLE_SLOTS == len(plots.PALETTE) * len(plots.LINESTYLES)
    assert [style_slot(v) for v in (0, 31, 32, -1, True, 2.0, "3")] == [0, 31, None, None, None, None, None]


@pytest.mark.slow
def test_same_colour_for_a_solver_in_every_figure(tmp_path):
    # instance 2 lacks "alpha": styles from its own labels would give "beta" alpha's colour
    records = three_solvers(1.0) + three_solvers(5.0, solvers=("beta", "gamma"))
    styles = plots.solver_styles(["alpha", "beta", "gamma"])
    inst1 = [r for r in records if r["params"]["scale"] == 1.0]
    inst2 = [r for r in records if r["params"]["scale"] == 5.0]
    plots.make_all(inst1, tmp_path, target=4.0, styles=styles, prefix="i1-", formats=("svg",))
    plots.make_all(inst2, tmp_path, target=20.0, styles=styles, prefix="i2-", formats=("svg",))
    figures = sorted(tmp_path.glob("*.svg"))
    assert len(figures) == 6
    seen: dict[str, set[str]] = {}
    for f in figures:
        for label, colours in svg_colours(f).items():
            seen.setdefault(label, set()).update(colours)
    assert set(seen) == {"alpha", "beta", "gamma"}
    for label, colours in seen.items():
        assert colours == {styles[label]["color"].lower()}, (label, colours)
    assert len({next(iter(c)) for c in seen.values()}) == 3


def test_curves_stop_at_each_groups_last_evaluation():
    records = three_solvers()
    records.append(rec("gamma", 3, [[2, 9.0], [40, 4.0]], 450))  # gamma's longest run: 450
    fig = plots.convergence_figure(records)
    ends = {}
    for ax in fig.axes[:2]:
        for line in ax.lines:
            if (line.get_gid() or "").startswith("solver:"):
                x = np.asarray(line.get_xdata(), dtype=float)
                y = np.asarray(line.get_ydata(), dtype=float)
                ends.setdefault(line.get_gid(), set()).add(float(x[np.isfinite(y)].max()))
                assert x.max() == x[np.isfinite(y)].max()  # nothing drawn beyond
    assert ends == {"solver:alpha": {100.0}, "solver:beta": {200.0}, "solver:gamma": {450.0}}
    fixed = plots.fixed_target_figure(records, 5.0)
    fx = {ln.get_gid(): max(ln.get_xdata()) for ln in fixed.axes[0].lines if ln.get_gid()}
    assert fx == {"solver:alpha": 100.0, "solver:beta": 200.0, "solver:gamma": 450.0}


def _final_regret(fig, key):
    [line] = [ln for ln in fig.axes[1].lines if ln.get_label() == f"_{key}"]
    return float(np.asarray(line.get_ydata(), dtype=float)[-1])


def test_regret_panel_uses_each_instances_own_best():
    # instance scale=1: alpha finals 3, 4, 5 (median 4), best of all its runs 3
    # instance scale=5: alpha finals 15, 20, 25 (median 20), best 15; a global best would be 3
    records = three_solvers(1.0, solvers=("alpha",)) + three_solvers(5.0, solvers=("alpha",))
    fig = plots.convergence_figure(records)
    keys = list(fig.pkmbench_fstar)  # one curve per instance, named after it
    assert keys == ["alpha [toy-sphere[scale=1]]", "alpha [toy-sphere[scale=5]]"]
    l1, l5 = keys
    assert _final_regret(fig, l1) == pytest.approx(4.0 - 3.0)
    assert _final_regret(fig, l5) == pytest.approx(20.0 - 15.0)
    # a best-known f* per instance replaces the best run
    known = three_solvers(1.0, solvers=("alpha",), best_known=2.5) + three_solvers(
        5.0, solvers=("alpha",), best_known=12.0)
    fig = plots.convergence_figure(known)
    assert _final_regret(fig, l1) == pytest.approx(1.5) and _final_regret(fig, l5) == pytest.approx(8.0)
    # or given explicitly, per instance name
    fig = plots.convergence_figure(records, fbest={"toy-sphere[scale=1]": 1.0, "toy-sphere[scale=5]": 10.0})
    assert _final_regret(fig, l1) == pytest.approx(3.0) and _final_regret(fig, l5) == pytest.approx(10.0)
    assert "f*" in fig.axes[1].get_ylabel() and fig.axes[0].get_xlabel() == "evaluations"


def test_a_solver_whose_quartiles_are_never_feasible_gets_an_empty_regret_panel(tmp_path):
    """The reviewer's finding (also at e9be184): ``pkmbench run --problem delta-cyl --solvers scipy-nm
    --seeds 2 --budget 200`` exited 70, "Data cannot be log-scaled": of two runs one never found a
    feasible design, so every quartile curve is infinite and the log panel had no data. The figure
    is drawn, with no regret curve and a note on the panel.
    catches: the log axis autoscaled on nothing (the ValueError), a curve drawn from the one feasible run."""
    records = [rec("alpha", 0, [[5, 2.0], [50, 1.0]], 100), rec("alpha", 1, [], 100)]
    fig = plots.convergence_figure(records)
    regret = [ln for ln in fig.axes[1].lines if ln.get_label().startswith("_alpha")]
    assert regret and all(not np.isfinite(np.asarray(ln.get_ydata(), dtype=float)).any() for ln in regret)
    assert [[t.get_text() for t in ax.texts] for ax in fig.axes] == [["no quartile feasible yet"]] * 2
    [png] = plots.save(fig, tmp_path, "convergence", formats=("png",))  # the draw that raised
    assert png.stat().st_size > 0
    # beside a solver with feasible quartiles: its curves are drawn, the other's still fail nothing
    beta = [rec("beta", 0, [[5, 3.0], [60, 1.5]], 100), rec("beta", 1, [[5, 3.0], [60, 1.2]], 100)]
    fig = plots.convergence_figure(records + beta)
    assert len(fig.axes[1].texts) == 0 and np.isfinite(_final_regret(fig, "beta"))
    plots.save(fig, tmp_path, "both", formats=("png", "pdf", "svg"))


def test_save_removes_other_formats_only_when_asked(tmp_path):
    """``plots.save`` is public: a user's own ``convergence.pdf`` beside a PNG-only call stays; a report
    (``remove_stale=True``) removes it, since it would show an older figure.
    catches: the public function deleting files by default (the reviewer's finding), or a report not."""
    records = three_solvers()
    plots.convergence(records, tmp_path, formats=("png", "pdf"))
    plots.convergence(records, tmp_path, formats=("png",))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["convergence.pdf", "convergence.png"]
    plots.convergence(records, tmp_path, formats=("png",), remove_stale=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["convergence.png"]


def test_distribution_median_is_a_black_line_at_the_median():
    records = three_solvers()  # alpha finals 3, 4, 5; beta 4, 5, 6; gamma 5, 6, 7
    fig = plots.distribution_figure(records)
    ax = fig.axes[0]
    black = [ln for ln in ax.lines if ln.get_color() in ("black", "k", "#000000")]
    xs = sorted(float(np.mean(ln.get_xdata())) for ln in black)
    assert xs == pytest.approx([4.0, 5.0, 6.0])
    assert all(ln.get_linewidth() > 1.0 for ln in black)
    assert ax.get_xlabel().startswith("final f")
    ticks = {t.get_text(): t.get_position()[1] for t in ax.get_yticklabels()}
    assert ticks["alpha"] > ticks["beta"] > ticks["gamma"]  # first group on top


@pytest.mark.slow
def test_paper_sizes_titles_and_vector_output(tmp_path):
    records = three_solvers()
    assert plots.convergence(records, tmp_path, formats=("pdf", "svg"))[0].name == "convergence.pdf"
    plots.fixed_target(records, tmp_path, 4.0, formats=("pdf",))
    pdf = (tmp_path / "convergence.pdf").read_bytes()
    box = re.search(rb"/MediaBox\s*\[\s*0 0 ([\d.]+) ([\d.]+)", pdf)
    assert float(box.group(1)) == pytest.approx(7.0 * 72)  # not cropped: exactly the page width
    box = re.search(rb"/MediaBox\s*\[\s*0 0 ([\d.]+)", (tmp_path / "fixed-target.pdf").read_bytes())
    assert float(box.group(1)) == pytest.approx(3.5 * 72)
    svg = (tmp_path / "convergence.svg").read_text()
    assert "Convergence: toy-sphere[scale=1]" in svg  # title names the problem and instance
    fig = plots.convergence_figure(records, width="column", title="")
    assert tuple(fig.get_size_inches())[0] == 3.5 and fig._suptitle is None
    for t in fig.findobj(lambda a: hasattr(a, "get_fontsize")):
        assert t.get_fontsize() <= plots.FONT_SIZE


@pytest.mark.slow
def test_dollar_in_a_label_is_text_not_mathtext(tmp_path):
    """catches: a label with $ parsed as mathtext (raises, or drops the dollars), a PNG that is
    blank, saved at another size or dpi, or missing a solver's curves; Markdown cells not escaped."""
    import matplotlib.image as mpimg
    from matplotlib import cbook

    records = [dict(r, solver=r["solver"].replace("alpha", "p$_1$ cost|x")) for r in three_solvers()]
    [png] = plots.convergence(records, tmp_path, formats=("png",))  # mathtext would raise here
    fig = plots.convergence_figure(records)
    # the file is the figure at its own size (7 in = the page width, at 200 dpi), every solver's
    # curves drawn in its colour, and no colour of a solver that is not there
    img = mpimg.imread(png)[..., :3]
    assert img.shape[:2] == (round(200 * fig.get_size_inches()[1]), 1400)
    styles = plots.solver_styles(sorted({r["solver"] for r in records}))

    def pixels(colour):
        rgb = np.array([int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
        return int((np.abs(img - rgb).max(axis=2) < 0.03).sum())

    assert all(pixels(st["color"]) > 1000 for st in styles.values()), styles
    unused = {"#E69F00", "#56B4E9", "#F0E442", "#CC79A7"} - {st["color"].upper() for st in styles.values()}
    assert unused and all(pixels(c) == 0 for c in unused)
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("p" in t and "cost" in t for t in texts)
    assert not any(cbook.is_math_text(t) for t in texts)
    t = Table("a|b", ["solver", "f"], [["p|q *x*", 1.0]])
    md = t.to_markdown()
    assert md_escape("a|b_c") == r"a\|b\_c"
    row = md.splitlines()[-1]
    assert row == r"| p\|q \*x\* | 1.000000 |"
    assert row.replace(r"\|", "").count("|") == 3  # still two cells
