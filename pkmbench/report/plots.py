"""Plots of a results directory (PNG, PDF and SVG), from stored records only.

Every figure is drawn at a paper's size (:func:`figure_size`: 3.5 in for one column, 7 in
for the page width) with :data:`FONT_SIZE` pt text, so it is included at 100 % with
``\\includegraphics[width=\\columnwidth]`` (or ``\\textwidth``). A solver keeps one colour and
marker in every figure when the same ``styles`` (from :func:`solver_styles`) are passed to
each plot function; :func:`make_all` does so. Each ``*_figure`` function returns the
matplotlib Figure; the function of the same name without the suffix saves it.
"""

from __future__ import annotations

import functools
import textwrap
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import summary as stats
from ..data.schema import reference_value
from ..data.files import atomic_path

__all__ = ["FONT_SIZE", "FORMATS", "best_so_far", "convergence", "convergence_figure", "distribution",
           "distribution_figure", "figure_calls", "figure_size", "fixed_target", "fixed_target_figure", "instance_of",
           "figure_formats", "make_all", "mpl_text", "remove_other_formats", "save", "solver_styles", "style"]

#: every format a figure can be written in (PNG, PDF for LaTeX, SVG for HTML), in that order
FORMATS: tuple[str, ...] = ("png", "pdf", "svg")

#: Font size (pt) of every text in pkmbench's figures; at the sizes of :func:`figure_size`
#: the figures are included at 100 % (``width=\columnwidth`` or ``\textwidth``) and the text
#: then matches a paper's 8 pt caption/footnote size.
FONT_SIZE = 8

# Okabe and Ito (2008), "Color Universal Design": distinguishable under the common colour-vision
# deficiencies. Ordered so that the first colours are the most distinct on white; yellow last.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">", "h", "p")
LINESTYLES = ("-", "--", "-.", ":")

_WIDTHS = {"column": 3.5, "page": 7.0}


def _hashed_slot(label: str) -> int:
    """A solid colour chosen by a hash of the label (stable across runs and machines)."""
    import hashlib

    return int.from_bytes(hashlib.sha1(label.encode()).digest()[:4], "little") % len(PALETTE)


def solver_styles(labels: Sequence[str],
                  preferred: Mapping[str, int] | None = None) -> dict[str, dict[str, Any]]:
    """One matplotlib style (``color``, ``marker``, ``linestyle``) per solver label, stable by name.

    Each label has a preferred slot (colour + 8 x line style): the one its solver declares
    (`pkmbench.Solver.style_slot`, stored in a results directory's manifest; pass them as
    ``preferred``), else a solid colour picked by a hash of its name, so a solver keeps its
    colour in every report whatever other solvers it is shown with. Only when two labels of one
    report want the same slot does one move: the declared ones are placed first, then the
    others, each group in sorted order, each label in its preferred slot if free, else in the
    first free solid colour, else the first free slot (a dashed line, ...). Colours come from
    the colour-blind-safe Okabe-Ito palette; the marker follows the slot (distinct up to 12).

    Parameters
    ----------
    labels : sequence of str
        Solver (group) labels; duplicates are ignored.
    preferred : mapping, optional
        Label or solver name -> declared slot (0-31), e.g.
        ``pkmbench.data.manifest.style_slots(store.manifest())``. A label ``solver[options]``
        uses its solver's slot.

    Returns
    -------
    dict
        Label -> ``{"color": hex string, "marker": str, "linestyle": str}``.
    """
    from ..data.manifest import style_slot

    names = sorted(set(labels))
    nslots = len(PALETTE) * len(LINESTYLES)
    declared: dict[str, int] = {}
    for lab in names:
        slot = style_slot((preferred or {}).get(lab, (preferred or {}).get(lab.split("[", 1)[0])))
        if slot is not None:
            declared[lab] = slot
    order = [n for n in names if n in declared] + [n for n in names if n not in declared]
    taken: dict[int, str] = {}
    for lab in order:
        want = declared.get(lab, _hashed_slot(lab))
        if want in taken:
            free_solid = [c for c in range(len(PALETTE)) if c not in taken]
            want = free_solid[0] if free_solid else next(
                (k for k in range(nslots) if k not in taken), len(taken))
        taken[want] = lab
    out = {}
    for slot, lab in taken.items():
        out[lab] = {"color": PALETTE[slot % len(PALETTE)], "marker": MARKERS[slot % len(MARKERS)],
                    "linestyle": LINESTYLES[(slot // len(PALETTE)) % len(LINESTYLES)]}
    return {lab: out[lab] for lab in names}


def figure_size(width: str = "column", aspect: float = 0.75) -> tuple[float, float]:
    """A figure size in inches for one column (3.5 in) or a full page width (7 in).

    Parameters
    ----------
    width : {"column", "page"}
        ``"column"`` for a one-column figure of a two-column paper, ``"page"`` for a figure
        spanning the text width (``figure*``).
    aspect : float
        Height divided by width.
    """
    if width not in _WIDTHS:
        from ..errors import ConfigError

        raise ConfigError(f"figure width {width!r} is not one of {sorted(_WIDTHS)}")
    w = _WIDTHS[width]
    return (w, round(w * aspect, 3))


def style() -> dict[str, Any]:
    """The matplotlib rc settings of pkmbench's figures (use with ``matplotlib.rc_context``).

    Every text is :data:`FONT_SIZE` pt, lines are thin enough for a 3.5 in figure and
    PDF/SVG keep text as text (TrueType fonts embedded in PDF, no Type 3).
    """
    from cycler import cycler  # a matplotlib dependency

    return {"font.size": FONT_SIZE, "axes.titlesize": FONT_SIZE, "axes.labelsize": FONT_SIZE,
            "xtick.labelsize": FONT_SIZE - 1, "ytick.labelsize": FONT_SIZE - 1,
            "legend.fontsize": FONT_SIZE - 1, "figure.titlesize": FONT_SIZE,
            "lines.linewidth": 1.2, "lines.markersize": 4, "axes.linewidth": 0.6,
            "grid.linewidth": 0.4, "pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none",
            "savefig.dpi": 200, "axes.prop_cycle": cycler(color=list(PALETTE))}


def _styled(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Build a figure under :func:`style` (rc settings are read when artists are made)."""
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with _rc():
            return fn(*args, **kwargs)
    return wrapper


def load_pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def mpl_text(s: str) -> str:
    """``s`` safe for matplotlib text: a ``$`` is shown as a dollar sign, never starts mathtext."""
    return str(s).replace("$", r"\$")


def instance_of(record: Mapping[str, Any]) -> str:
    """The instance a record belongs to: its ``instance`` field, else problem and parameters."""
    inst = record.get("instance")
    if inst:
        return str(inst)
    params = record.get("params") or {}
    shown = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                      for k, v in sorted(params.items()) if v is not None)
    return f"{record['problem']} ({shown})" if shown else str(record["problem"])


def best_so_far(trace: Sequence[Sequence[float]], grid: np.ndarray) -> np.ndarray:
    """A trace's best-so-far value at each evaluation count of ``grid`` (nan before the first)."""
    if not trace:
        return np.full(len(grid), np.nan)
    t = np.asarray(trace, dtype=float)
    idx = np.searchsorted(t[:, 0], grid, side="right") - 1
    out = np.where(idx >= 0, t[np.maximum(idx, 0), 1], np.nan)
    return out


def _grid(top: float) -> np.ndarray:
    """Log-spaced evaluation counts from 1 to ``top``, ``top`` included (where curves end)."""
    top = max(float(top), 2.0)
    return np.unique(np.append(np.geomspace(1, top, 200).round(), top))


def _ok(g: Mapping[str, Any]) -> list[dict[str, Any]]:
    return [r for r in g["runs"] if r["status"] == "ok"]


def _groups(records: Sequence[dict[str, Any]], ok_only: bool = True) -> list[dict[str, Any]]:
    """The records' groups, each with a ``key`` unique in the figure and its instance's index.

    ``key`` is the group label, extended by the instance when one label occurs on several
    instances of the figure.
    """
    gs = [g for g in stats.group_records(records) if _ok(g) or not ok_only]
    insts = list(dict.fromkeys(instance_of(g["runs"][0]) for g in gs))
    labels = [(g["label"], instance_of(g["runs"][0])) for g in gs]
    repeated = len({lab for lab, _ in labels}) < len(set(labels))
    for g, (lab, inst) in zip(gs, labels):
        g["instance_key"] = inst
        g["instance_index"] = insts.index(inst)
        g["key"] = f"{lab} [{inst}]" if repeated else lab
        g["repeated"] = repeated
    return gs


def _styles_for(groups: Sequence[Mapping[str, Any]],
                styles: Mapping[str, Mapping[str, Any]] | None) -> dict[str, dict[str, Any]]:
    """Each group's style (by ``key``): the style of its label, else of its solver name, else
    one from the plotted labels; the line style marks the instance when labels repeat."""
    own = solver_styles([g["label"] for g in groups])
    out = {}
    for g in groups:
        st = None if styles is None else (styles.get(g["key"]) or styles.get(g["label"])
                                          or styles.get(g["solver"]))
        out[g["key"]] = dict(st if st is not None else own[g["label"]])
        if g["repeated"]:
            out[g["key"]]["linestyle"] = LINESTYLES[g["instance_index"] % len(LINESTYLES)]
    return out


def _per_group(groups: Sequence[Mapping[str, Any]], value: Any) -> dict[str, Any]:
    """``value`` (one number, or a mapping by key, label or instance) for each group key."""
    out = {}
    for g in groups:
        if isinstance(value, Mapping):
            v = next((value[k] for k in (g["key"], g["label"], g["instance_key"]) if k in value), None)
        else:
            v = value
        out[g["key"]] = None if v is None else float(v)
    return out


def _title(records: Sequence[Mapping[str, Any]], what: str, title: str | None, width: float) -> str:
    if title is None:
        insts = sorted({instance_of(r) for r in records})
        where = insts[0] if len(insts) == 1 else (
            f"{', '.join(sorted({r['problem'] for r in records}))}, {len(insts)} instances")
        title = f"{what}: {where}"
    return "\n".join(textwrap.wrap(mpl_text(title), width=int(width * 13))) if title else ""


def _figure(width: str, aspect: float, nrows: int = 1, ncols: int = 1,
            legend: Sequence[str] = ()) -> tuple[Any, Any]:
    """A figure of ``width``; ``aspect`` for the axes, plus room for a legend of ``legend`` below."""
    plt = load_pyplot()
    w, h = figure_size(width, aspect)
    if legend:
        rows = -(-len(legend) // _legend_columns(legend, width))
        h += rows * 1.45 * (FONT_SIZE - 1) / 72 + 0.1
    return plt.subplots(nrows, ncols, figsize=(w, round(h, 3)), layout="constrained", squeeze=False)


def _fbest_of(groups: Sequence[Mapping[str, Any]],
              fbest: float | Mapping[str, float] | None) -> dict[str, float | None]:
    """The reference value f* of each group (by key) for the regret panel: the one rule,
    `pkmbench.data.schema.reference_value`, over the runs of the group's instance."""
    by_inst: dict[str, list[dict[str, Any]]] = {}
    for g in groups:
        by_inst.setdefault(g["instance_key"], []).extend(g["runs"])
    given = _per_group(groups, fbest) if fbest is not None else {}
    return {g["key"]: reference_value(by_inst[g["instance_key"]], given.get(g["key"])).f for g in groups}


def _evaluations_axis(ax: Any) -> None:
    """A log axis of evaluation counts labelled 1, 10, 100, 1,000 (plain numbers, no mathtext)."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}" if v >= 1 else f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("evaluations")


def _legend_columns(labels: Sequence[str], width: str) -> int:
    """As many legend columns as the longest label allows at the figure's width."""
    per_char = 0.6 * (FONT_SIZE - 1)  # pt, a generous average glyph width
    longest = max((len(s) for s in labels), default=1) * per_char + 30  # + handle and gap
    fit = int(figure_size(width)[0] * 72 // longest)
    return max(1, min(fit, 4, len(labels)))


def _markevery(k: int) -> tuple[float, float]:
    # markers spaced along the line, offset per solver so that they do not sit on each other
    return (0.03 + 0.017 * (k % 8), 0.16)


@_styled
def convergence_figure(records: Sequence[dict[str, Any]], *,
                       styles: Mapping[str, Mapping[str, Any]] | None = None,
                       title: str | None = None,
                       fbest: float | Mapping[str, float] | None = None,
                       width: str = "page") -> Any:
    """The convergence figure (see :func:`convergence`); returns the matplotlib Figure.

    Each group's lines carry ``gid = "solver:<label>"`` (in SVG output an element id); the
    regret axis is ``fig.axes[1]``, its lines are labelled ``"_<key>"`` and
    ``fig.pkmbench_fstar`` maps each curve's key to the f* it is measured against.
    """
    groups = _groups(records)
    st = _styles_for(groups, styles)
    ref = _fbest_of(groups, fbest)
    curves = []
    for g in groups:
        ok = _ok(g)
        last = max(r["nfev"] for r in ok)
        grid = _grid(last)
        c = np.array([best_so_far(r.get("trace") or [], grid) for r in ok])
        if np.all(np.isnan(c)):
            continue
        with np.errstate(all="ignore"):
            filled = np.where(np.isnan(c), np.inf, c)  # nothing feasible yet: worst
            q1, med, q3 = np.percentile(filled, [25, 50, 75], axis=0)
        curves.append((g, len(ok), grid, q1, med, q3))
    keys = [f"{c[0]['key']} (n={c[1]})" for c in curves]
    fig, axes = _figure(width, 0.5 if width == "page" else 1.1, *((1, 2) if width == "page" else (2, 1)),
                        legend=keys)
    ax_f, ax_r = axes.flat
    regrets = [a - ref[g["key"]] for g, _, _, *qs in curves if ref[g["key"]] is not None
               for a in qs]
    pos = [v[(v > 0) & np.isfinite(v)] for v in regrets]
    pos = np.concatenate(pos) if pos else np.array([])
    floor = float(pos.min()) / 2 if len(pos) else 1e-12
    fin = lambda a: np.where(np.isfinite(a), a, np.nan)  # noqa: E731
    for k, (g, n, grid, q1, med, q3) in enumerate(curves):
        s = st[g["key"]]
        label = mpl_text(f"{g['key']} (n={n})")
        fs = ref[g["key"]]
        panels = [(ax_f, 0.0, False)] + ([(ax_r, fs, True)] if fs is not None else [])
        for ax, shift, is_regret in panels:
            tr = (lambda a: np.maximum(fin(a) - shift, floor)) if is_regret else fin  # noqa: E731
            y = tr(med)
            # a fractional markevery fails while drawing an all-NaN curve (quartiles never feasible)
            line, = ax.step(grid, y, where="post", label=label if ax is ax_f else f"_{g['key']}",
                            color=s["color"], linestyle=s["linestyle"], marker=s["marker"],
                            markevery=_markevery(k) if np.isfinite(y).any() else None, markersize=3.5,
                            gid=f"solver:{g['label']}")
            ax.fill_between(grid, tr(q1), tr(q3), step="post", alpha=0.15, color=s["color"],
                            linewidth=0)
            ax.plot(grid[-1:], y[-1:], marker="|", markersize=6, color=s["color"])
    for ax in (ax_f, ax_r):
        _evaluations_axis(ax)
        ax.grid(True, which="both", alpha=0.3)
    ax_f.set_ylabel("best feasible f so far")
    ax_r.set_yscale("log")
    ax_r.set_ylim(bottom=floor)
    # no group with a feasible quartile (e.g. one of two runs never feasible): the log axes have no
    # data to scale on (matplotlib raises while drawing)
    if not any(np.isfinite(np.asarray(ln.get_ydata(), dtype=float)).any() for ln in ax_f.lines):
        last = max((float(c[2][-1]) for c in curves), default=10.0)
        for ax in (ax_f, ax_r):
            ax.set_xlim(1, max(last, 10.0))
            ax.text(0.5, 0.5, "no quartile feasible yet", transform=ax.transAxes, ha="center",
                    va="center", fontsize="small")
        ax_r.set_ylim(floor, 1.0)
    ax_r.set_ylabel("f - f* (f* per instance)")
    sup = _title(records, "Convergence", title, figure_size(width)[0])
    if sup:
        fig.suptitle(sup)
    if curves:
        fig.legend(loc="outside lower center", ncols=_legend_columns(keys, width), frameon=False)
    ax_f.ticklabel_format(axis="y", useOffset=False)
    fig.pkmbench_fstar = ref
    return fig


def convergence(records: Sequence[dict[str, Any]], out: Path, *,
                styles: Mapping[str, Mapping[str, Any]] | None = None, title: str | None = None,
                fbest: float | Mapping[str, float] | None = None, width: str = "page",
                stem: str = "convergence", formats: Sequence[str] = FORMATS, remove_stale: bool = False) -> list[Path]:
    """Best-so-far feasible f against evaluations: median (line) and interquartile band per group.

    Left (top at column width): f itself. Right: f - f* on a log scale, where f* is the
    reference value of the group's own instance: its best-known value (records'
    ``best_known``), or the best value any run of that instance found when that is lower or
    unknown, so runs of a sweep are never measured against another objective's optimum.
    Differences at or below 0 are drawn at the axis floor (half the smallest positive
    difference). Each curve stops at its group's last evaluation (a ``|`` marks the end);
    before a run's first feasible design it counts as worst.

    Parameters
    ----------
    records : sequence of dict
        Run records (format 1 or 2).
    out : Path
        Directory to write ``<stem>.png`` (and the other ``formats``) into.
    styles : mapping, optional
        Label (or solver name) -> style, from :func:`solver_styles` over the whole report.
    title : str, optional
        Figure title; default names the problem and instance; ``""`` for none.
    fbest : float or mapping, optional
        f* for every group (a float) or per group label or instance (:func:`instance_of`).
    width : {"page", "column"}
        Figure width (:func:`figure_size`).

    Returns
    -------
    list of Path
        The PNG file (the other formats are written beside it).
    """
    fig = convergence_figure(records, styles=styles, title=title, fbest=fbest, width=width)
    return save(fig, out, stem, formats, remove_stale)


@_styled
def distribution_figure(records: Sequence[dict[str, Any]], *,
                        styles: Mapping[str, Mapping[str, Any]] | None = None,
                        title: str | None = None, width: str | None = None) -> Any | None:
    """The distribution figure (see :func:`distribution`); None when no run has a final value."""
    groups = [(g, stats.finals(g["runs"])) for g in _groups(records, ok_only=False)]
    groups = [(g, v[np.isfinite(v)]) for g, v in groups]
    groups = [(g, v) for g, v in groups if len(v)]
    if not groups:
        return None
    st = _styles_for([g for g, _ in groups], styles)
    width = width or ("column" if len(groups) <= 8 else "page")
    w = figure_size(width)[0]
    fig, axes = _figure(width, max(1.6, 0.9 + 0.22 * len(groups)) / w)
    ax = axes[0, 0]
    pos = np.arange(len(groups), 0, -1)  # first group on top
    ax.boxplot([v for _, v in groups], positions=pos, orientation="horizontal", showfliers=False,
               widths=0.6, medianprops={"color": "black", "linewidth": 1.6},
               boxprops={"color": "0.35"}, whiskerprops={"color": "0.35"}, capprops={"color": "0.35"})
    rng = np.random.default_rng(0)  # jitter only: the values plotted are exact
    for p, (g, v) in zip(pos, groups):
        s = st[g["key"]]
        ax.scatter(v, p + rng.uniform(-0.18, 0.18, len(v)), s=9, alpha=0.75, zorder=3,
                   color=s["color"], marker=s["marker"], linewidths=0, gid=f"solver:{g['label']}")
    ax.set_yticks(pos, [mpl_text(g["key"]) for g, _ in groups])
    ax.set_xlabel("final f (feasible runs)")
    ax.ticklabel_format(axis="x", useOffset=False)
    sup = _title(records, "Final values", title, w)
    if sup:
        ax.set_title(sup)
    ax.grid(True, axis="x", alpha=0.3)
    return fig


def distribution(records: Sequence[dict[str, Any]], out: Path, *,
                 styles: Mapping[str, Mapping[str, Any]] | None = None, title: str | None = None,
                 width: str | None = None, stem: str = "distribution",
                 formats: Sequence[str] = FORMATS, remove_stale: bool = False) -> list[Path]:
    """Final values per group: box plot (black median, quartile box, whiskers to 1.5 IQR) with
    every feasible run as a dot in the solver's colour and marker.

    Groups are rows (long names stay readable); the width is one column for up to 8 groups,
    the page width beyond unless ``width`` says otherwise. Other arguments as :func:`convergence`.
    Returns ``[]`` when no run has a feasible final value.
    """
    fig = distribution_figure(records, styles=styles, title=title, width=width)
    return [] if fig is None else save(fig, out, stem, formats, remove_stale)


@_styled
def fixed_target_figure(records: Sequence[dict[str, Any]], target: float | Mapping[str, float], *,
                        styles: Mapping[str, Mapping[str, Any]] | None = None,
                        title: str | None = None, width: str = "column") -> Any:
    """The fixed-target figure (see :func:`fixed_target`); returns the matplotlib Figure."""
    groups = _groups(records)
    st = _styles_for(groups, styles)
    tg = _per_group(groups, target)
    keys = [g["key"] for g in groups if tg[g["key"]] is not None]
    fig, axes = _figure(width, 0.7 if width == "column" else 0.4, legend=keys)
    ax = axes[0, 0]
    n = 0
    for k, g in enumerate(groups):
        if tg[g["key"]] is None:
            continue
        from ..analysis.core import hit_evaluations

        runs = g["runs"]  # every run in the denominator: a failed one never reaches the target
        grid = _grid(max(max(r["nfev"] for r in runs), 1))
        hits = np.array([np.inf if r["status"] != "ok" else
                         (hit_evaluations(r.get("trace") or [], tg[g["key"]]) or np.inf) for r in runs])
        frac = (hits[None, :] <= grid[:, None]).mean(axis=1)
        s = st[g["key"]]
        ax.step(grid, frac, where="post", label=mpl_text(g["key"]), color=s["color"],
                linestyle=s["linestyle"], marker=s["marker"], markevery=_markevery(k),
                markersize=3.5, gid=f"solver:{g['label']}")
        ax.plot(grid[-1:], frac[-1:], marker="|", markersize=6, color=s["color"])
        n += 1
    values = sorted({v for v in tg.values() if v is not None})
    what = f"f <= {values[0]:g}" if len(values) == 1 else "f <= target of each instance"
    _evaluations_axis(ax)
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel("fraction of runs at target")
    sup = _title(records, f"Fixed target {what}", title, figure_size(width)[0])
    if sup:
        ax.set_title(sup)
    ax.grid(True, which="both", alpha=0.3)
    if n:
        fig.legend(loc="outside lower center", ncols=_legend_columns(keys, width), frameon=False)
    return fig


def fixed_target(records: Sequence[dict[str, Any]], out: Path, target: float | Mapping[str, float], *,
                 styles: Mapping[str, Mapping[str, Any]] | None = None, title: str | None = None,
                 width: str = "column", stem: str = "fixed-target",
                 formats: Sequence[str] = FORMATS, remove_stale: bool = False) -> list[Path]:
    """Fraction of a group's runs that reached ``f <= target`` against evaluations.

    ``target`` is one value or a mapping from group label or instance (:func:`instance_of`)
    to that instance's target; each curve stops at its group's last evaluation. Other
    arguments as :func:`convergence`.
    """
    fig = fixed_target_figure(records, target, styles=styles, title=title, width=width)
    return save(fig, out, stem, formats, remove_stale)


def figure_formats(png_only: bool = False, vector: Sequence[str] = ("pdf", "svg")) -> tuple[str, ...]:
    """The formats a report writes its figures in: PNG (the Markdown and, without SVG, the HTML
    and LaTeX reports show it) and, unless ``png_only``, the ``vector`` ones (PDF for LaTeX, SVG
    for HTML)."""
    return ("png",) if png_only else ("png", *vector)


def save(fig: Any, out: Path, stem: str, formats: Sequence[str] = FORMATS, remove_stale: bool = False) -> list[Path]:
    """Write ``fig`` as ``out/<stem>.<format>`` at its own size (no cropping) and close it.

    Returns the first file (``png`` by default); the others are written beside it. With
    ``remove_stale`` (as a report does), a file of that stem in another of `FORMATS` is removed
    (`remove_other_formats`): it would show an older figure.
    """
    out = Path(out)
    paths = [out / f"{stem}.{ext}" for ext in formats]
    if remove_stale:
        remove_other_formats(out / stem, formats)
    plt = load_pyplot()
    with _rc():
        for k, p in enumerate(paths):
            with atomic_path(p) as tmp:
                fig.savefig(tmp, dpi=200, metadata=_metadata(p.suffix))
            if k == 0:
                fig.set_layout_engine("none")  # keep the first layout; the others just redraw
    plt.close(fig)
    return paths[:1]


def remove_other_formats(stem: Path, formats: Sequence[str]) -> None:
    """Remove ``<stem>.<ext>`` for each of `FORMATS` not in ``formats``: an older report's
    figure, left beside the new one, would show other records."""
    for ext in FORMATS:
        if ext not in formats:
            Path(f"{stem}.{ext}").unlink(missing_ok=True)


def _metadata(suffix: str) -> dict[str, Any] | None:
    # no creation date: the same records give the same vector files
    return {"CreationDate": None} if suffix == ".pdf" else ({"Date": None} if suffix == ".svg" else None)


def _rc() -> Any:
    import matplotlib

    return matplotlib.rc_context(style())


def make_all(records: Sequence[dict[str, Any]], out: Path,
             target: float | Mapping[str, float] | None = None, *,
             styles: Mapping[str, Mapping[str, Any]] | None = None, title: str | None = None,
             fbest: float | Mapping[str, float] | None = None, prefix: str = "",
             formats: Sequence[str] = FORMATS, remove_stale: bool = False) -> list[Path]:
    """Every plot that the records support, with one style per solver across all of them.

    Writes ``<prefix>convergence``, ``<prefix>distribution`` and (with a ``target``)
    ``<prefix>fixed-target`` in each of ``formats`` (PNG, PDF and SVG); returns the first
    format's paths. ``styles``
    defaults to :func:`solver_styles` of the records' group labels; pass the styles of a
    whole report when calling this once per instance.
    """
    paths: list[Path] = []
    for fn, args, kwargs in figure_calls(records, out, target, styles=styles, title=title, fbest=fbest,
                                         prefix=prefix, formats=formats, remove_stale=remove_stale):
        paths += fn(*args, **kwargs)
    return paths


def figure_calls(records: Sequence[dict[str, Any]], out: Path,
                 target: float | Mapping[str, float] | None = None, *,
                 styles: Mapping[str, Mapping[str, Any]] | None = None, title: str | None = None,
                 fbest: float | Mapping[str, float] | None = None, prefix: str = "",
                 formats: Sequence[str] = FORMATS, remove_stale: bool = False
                 ) -> list[tuple[Callable[..., list[Path]], tuple[Any, ...], dict[str, Any]]]:
    """The calls :func:`make_all` makes, as ``(function, args, kwargs)`` in its order: each
    draws and saves one figure independently of the others (a report draws them on several
    cores, `pkmbench.report.render`); the concatenation of their results is `make_all`'s."""
    if styles is None:
        styles = solver_styles([g["label"] for g in stats.group_records(records)])
    kw: dict[str, Any] = {"styles": styles, "title": title, "formats": formats, "remove_stale": remove_stale}
    calls: list[tuple[Callable[..., list[Path]], tuple[Any, ...], dict[str, Any]]] = [
        (convergence, (records, out), {"fbest": fbest, "stem": f"{prefix}convergence", **kw}),
        (distribution, (records, out), {"stem": f"{prefix}distribution", **kw})]
    if target is not None:
        calls.append((fixed_target, (records, out, target), {"stem": f"{prefix}fixed-target", **kw}))
    return calls
