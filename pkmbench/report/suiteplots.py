"""Cross-instance figures (PNG, and PDF unless a report is PNG only): runtime ECDF, data profiles, critical-difference diagram.

Each function takes the result of the matching :mod:`pkmbench.analysis` function, so a
figure shows exactly the numbers a table prints. Colours, markers and line styles come
from :func:`pkmbench.plots.solver_styles`, so a solver looks the same in every figure; pass the
report's ``styles`` (built with the solvers' declared slots) to match its other figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import core as analysis
from ..data.files import atomic_path
from .plots import remove_other_formats

__all__ = ["runtime_ecdf_plot", "data_profile_plot", "cd_diagram", "cd_title", "scaling_plot", "ecdf_groups_plot",
           "make_suite_plots"]

#: the formats of a cross-instance figure (``plots.figure_formats(png_only, vector=("pdf",))``)
SUITE_FORMATS: tuple[str, ...] = ("png", "pdf")

_FALLBACK = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")


def _styles(labels: Sequence[str]) -> dict[str, dict[str, Any]]:
    try:
        from .plots import solver_styles
    except ImportError:  # an older pkmbench.plots: a plain palette
        return {lab: {"color": _FALLBACK[i % len(_FALLBACK)], "marker": "o", "linestyle": "-"}
                for i, lab in enumerate(sorted(set(labels)))}
    return solver_styles(labels)


def _rc() -> dict[str, Any]:
    try:
        from .plots import style
    except ImportError:
        return {}
    return style()


def _size(width: str = "column", aspect: float = 0.75) -> tuple[float, float]:
    try:
        from .plots import figure_size
    except ImportError:
        return (3.5 if width == "column" else 7.0, (3.5 if width == "column" else 7.0) * aspect)
    return figure_size(width, aspect)


def _save(fig: Any, path: Path, formats: Sequence[str] = SUITE_FORMATS, remove_stale: bool = False) -> list[Path]:
    path = Path(path).with_suffix("")
    path.parent.mkdir(parents=True, exist_ok=True)
    if remove_stale:  # a report's: an older file of another format would show an older figure
        remove_other_formats(path, formats)
    out = []
    for ext in formats:
        p = path.with_suffix(f".{ext}")
        with atomic_path(p) as tmp:
            fig.savefig(tmp, dpi=200, bbox_inches="tight")
        out.append(p)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return out


def _what(title: str | None, instances: Sequence[str]) -> str:
    if title:
        return title
    shown = ", ".join(instances[:3]) + (f" and {len(instances) - 3} more" if len(instances) > 3 else "")
    return f"{len(instances)} instance{'s' if len(instances) != 1 else ''}: {shown}"


def _marks(x: np.ndarray) -> list[int]:
    return list(np.unique(np.linspace(0, len(x) - 1, min(len(x), 8)).round().astype(int)))


def runtime_ecdf_plot(ecdf: Mapping[str, Any], path: Path, title: str | None = None,
                      labels: Sequence[str] | None = None,
                      styles: Mapping[str, Mapping[str, Any]] | None = None,
                      formats: Sequence[str] = SUITE_FORMATS, remove_stale: bool = False) -> list[Path]:
    """Runtime ECDF (from :func:`pkmbench.analysis.runtime_ecdf`): one line per solver.

    x: evaluations on a log axis; y: fraction of (instance, target, run) triples hit.
    The legend gives each solver's area under the curve. ``labels`` (all labels of a
    report) keep the styles the same across figures. Returns the PNG and PDF paths.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    solvers = ecdf["solvers"]
    styles = dict(styles) if styles else _styles(labels or list(solvers))
    deltas = next((t["deltas"] for t in ecdf["targets"].values() if t["targets"]), [])
    with matplotlib.rc_context(_rc()):
        fig, ax = plt.subplots(figsize=_size("column", 0.8))
        x = np.asarray(ecdf["budgets"], dtype=float)
        for lab in sorted(solvers, key=lambda s: -solvers[s]["auc"]):
            st = styles[lab]
            ax.step(x, solvers[lab]["ecdf"], where="post", color=st["color"], linestyle=st["linestyle"],
                    marker=st["marker"], markevery=_marks(x), markersize=3,
                    label=f"{lab} (AUC {solvers[lab]['auc']:.3f})")
        ax.set_xscale("log")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("function evaluations (log scale)")
        ax.set_ylabel("fraction of (instance, target, run) hit")
        insts = [i for i, t in ecdf["targets"].items() if t["targets"]]
        ax.set_title(f"Runtime ECDF, {_what(title, insts)}")
        if deltas:
            ax.text(0.01, 0.99, f"targets f* + Δ|f*|, Δ = {min(deltas):g} … {max(deltas):g}",
                    transform=ax.transAxes, va="top", ha="left", fontsize="small")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)
        return _save(fig, path, formats, remove_stale)


def data_profile_plot(profiles: Mapping[str, Any], path: Path, title: str | None = None,
                      labels: Sequence[str] | None = None,
                      styles: Mapping[str, Mapping[str, Any]] | None = None,
                      formats: Sequence[str] = SUITE_FORMATS, remove_stale: bool = False) -> list[Path]:
    """Data profiles (from :func:`pkmbench.analysis.data_profiles`): one panel per tolerance tau.

    x: budget in simplex gradients, evaluations / (d + 1), log axis; y: fraction of
    (instance, run) pairs solved. Returns the PNG and PDF paths.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    taus = list(profiles["taus"])
    names = sorted({lab for by in profiles["profiles"].values() for lab in by})
    styles = dict(styles) if styles else _styles(labels or names)
    x = np.asarray(profiles["alphas"], dtype=float)
    with matplotlib.rc_context(_rc()):
        w, h = _size("page", 0.35)
        fig, axes = plt.subplots(1, len(taus), figsize=(w, h), sharey=True, squeeze=False)
        for ax, tau in zip(axes[0], taus):
            for lab in names:
                st = styles[lab]
                ax.step(x, profiles["profiles"][tau][lab], where="post", color=st["color"],
                        linestyle=st["linestyle"], marker=st["marker"], markevery=_marks(x),
                        markersize=3, label=lab)
            ax.set_xscale("log")
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(f"τ = {tau:g}")
            ax.set_xlabel("budget (simplex gradients, evaluations / (d + 1))")
            ax.grid(True, which="major", alpha=0.3)
        axes[0][0].set_ylabel("fraction of (instance, run) solved")
        axes[0][-1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)
        fig.suptitle(f"Data profiles (Moré and Wild 2009), {_what(title, list(profiles['f0']))}", y=1.06)
        return _save(fig, path, formats, remove_stale)


def cd_diagram(ranking: Mapping[str, Any], path: Path, title: str | None = None,
               labels: Sequence[str] | None = None,
               styles: Mapping[str, Mapping[str, Any]] | None = None,
               formats: Sequence[str] = SUITE_FORMATS, remove_stale: bool = False) -> list[Path]:
    """Critical-difference diagram (Demšar 2006) of :func:`pkmbench.analysis.rank_solvers`.

    Drawn by ``scikit_posthocs.critical_difference_diagram`` from the mean ranks and the
    Holm-adjusted pairwise p-values: solvers joined by a bar are not significantly
    different at the ranking's alpha. Nemenyi's CD is given in the title. Returns the
    PNG and PDF paths (none when fewer than 2 solvers were ranked or no post-hoc ran).
    """
    if len(ranking["mean_ranks"]) < 2 or not ranking["pairs"]:
        return []
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import pandas as pd
    import scikit_posthocs as sp

    names = list(ranking["mean_ranks"])
    test = ranking.get("test") or {}
    two = len(names) == 2 and test.get("name", "").startswith("Wilcoxon")
    sig = pd.DataFrame(np.ones((len(names), len(names))), index=names, columns=names)
    if two:  # what was tested: the Wilcoxon signed-rank p, not a post-hoc z-test
        sig.loc[names[0], names[1]] = sig.loc[names[1], names[0]] = float(test.get("p", 1.0))
    else:
        for pr in ranking["pairs"]:
            sig.loc[pr["a"], pr["b"]] = sig.loc[pr["b"], pr["a"]] = pr["p_holm"]
    styles = dict(styles) if styles else _styles(labels or names)
    with matplotlib.rc_context(_rc()):
        fig, ax = plt.subplots(figsize=_size("column", 0.45))
        sp.critical_difference_diagram(pd.Series(ranking["mean_ranks"]), sig, ax=ax,
                                       alpha=ranking["alpha"],
                                       color_palette={n: styles[n]["color"] for n in names})
        ax.set_title(cd_title(ranking, title), fontsize="small")
        return _save(fig, path, formats, remove_stale)


def cd_title(ranking: Mapping[str, Any], title: str | None = None) -> str:
    """The CD diagram's title: what was ranked, how it was weighted, and the test that was run
    (with two solvers the Wilcoxon signed-rank test, with more the Holm post-hoc and Nemenyi CD)."""
    n = len(ranking["instances"])
    fams = len(set((ranking.get("families") or {}).values())) or n
    weighting = ranking.get("weighting", "instance")
    what = (f"{n} instance{'s' if n != 1 else ''}" + (f" in {fams} families, each family weighted equally"
                                                   if weighting == "family" else ", each weighted equally"))
    test = ranking.get("test") or {}
    head = f"Mean rank (1 = best) over {what}" + (f": {title}" if title else "")
    if len(ranking["mean_ranks"]) == 2 and test.get("name", "").startswith("Wilcoxon"):
        return (head + f"\nWilcoxon signed-rank p = {float(test.get('p', 1.0)):.3g}; bar: not significant "
                f"at alpha = {ranking['alpha']:g}")
    return (head + f"\nbars: not significantly different (Holm, alpha = {ranking['alpha']:g}); "
            f"Nemenyi CD = {ranking['cd']:.3f}")


def scaling_plot(rows: Sequence[Mapping[str, Any]], path: Path, labels: Sequence[str] | None = None,
                 note: str = "",
                 styles: Mapping[str, Mapping[str, Any]] | None = None,
                 formats: Sequence[str] = SUITE_FORMATS, remove_stale: bool = False) -> list[Path]:
    """COCO's scaling graphs: per family one panel, ERT / d (log) against the dimension d, a line
    per solver; a dimension where a solver never reached the target is a cross at the top.

    ``rows``: dicts with ``family``, ``dimension``, ``solver``, ``ert``, ``success``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fams = list(dict.fromkeys(r["family"] for r in rows))
    names = sorted({r["solver"] for r in rows})
    styles = dict(styles) if styles else _styles(labels or names)
    with matplotlib.rc_context(_rc()):
        w, h = _size("page", 0.3)
        fig, axes = plt.subplots(1, len(fams), figsize=(w, h), squeeze=False)
        finite = [r["ert"] / r["dimension"] for r in rows if np.isfinite(r["ert"]) and r["dimension"]]
        top = max(finite, default=10.0) * 3
        for ax, fam in zip(axes[0], fams):
            for lab in names:
                pts = sorted((r["dimension"], r["ert"]) for r in rows if r["family"] == fam and r["solver"] == lab)
                if not pts:
                    continue
                st = styles[lab]
                xs = [d for d, e in pts if np.isfinite(e)]
                ys = [e / d for d, e in pts if np.isfinite(e)]
                ax.plot(xs, ys, color=st["color"], linestyle=st["linestyle"], marker=st["marker"],
                        markersize=3, label=lab)
                miss = [d for d, e in pts if not np.isfinite(e)]
                ax.plot(miss, [top] * len(miss), linestyle="none", marker="x", color=st["color"])
            ax.set_yscale("log")
            ax.set_title(fam, fontsize="small")
            ax.set_xlabel("dimension d")
            ax.grid(True, which="major", alpha=0.3)
        axes[0][0].set_ylabel("ERT / d (x: never reached)")
        axes[0][-1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)
        fig.suptitle("ERT to the target against dimension, per family" + (f" ({note})" if note else ""),
                     y=1.08, fontsize="small")
        return _save(fig, path, formats, remove_stale)


def ecdf_groups_plot(ecdfs: Mapping[str, Mapping[str, Any]], path: Path,
                     labels: Sequence[str] | None = None,
                     styles: Mapping[str, Mapping[str, Any]] | None = None,
                     formats: Sequence[str] = SUITE_FORMATS, remove_stale: bool = False) -> list[Path]:
    """Runtime ECDFs side by side, one panel per group of instances (``ecdfs``: group name ->
    :func:`pkmbench.analysis.runtime_ecdf` result), e.g. per dimension group and over all."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = sorted({lab for e in ecdfs.values() for lab in e["solvers"]})
    styles = dict(styles) if styles else _styles(labels or names)
    with matplotlib.rc_context(_rc()):
        w, h = _size("page", 0.3)
        fig, axes = plt.subplots(1, len(ecdfs), figsize=(w, h), sharey=True, squeeze=False)
        for ax, (group, e) in zip(axes[0], ecdfs.items()):
            x = np.asarray(e["budgets"], dtype=float)
            for lab in names:
                if lab not in e["solvers"]:
                    continue
                st = styles[lab]
                ax.step(x, e["solvers"][lab]["ecdf"], where="post", color=st["color"],
                        linestyle=st["linestyle"], marker=st["marker"], markevery=_marks(x), markersize=3,
                        label=lab)
            n = len([i for i, t in e["targets"].items() if t["targets"]])
            ax.set_xscale("log")
            ax.set_ylim(-0.02, 1.02)
            ax.set_title(f"{group} ({n} instance{'s' if n != 1 else ''})", fontsize="small")
            ax.set_xlabel("evaluations")
            ax.grid(True, which="major", alpha=0.3)
        axes[0][0].set_ylabel("fraction of (instance, target, run) hit")
        axes[0][-1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)
        return _save(fig, path, formats, remove_stale)


def make_suite_plots(records: Any, out: Path, title: str | None = None,
                     deltas: Sequence[float] = analysis.DEFAULT_DELTAS,
                     taus: Sequence[float] = (1e-1, 1e-3)) -> list[Path]:
    """``ecdf``, ``data-profiles`` and ``cd-diagram`` figures of the records into ``out``."""
    recs = analysis.as_records(records)
    labels = sorted(set(analysis.solver_labels(recs)))
    out = Path(out)
    paths = runtime_ecdf_plot(analysis.runtime_ecdf(recs, deltas), out / "ecdf", title, labels)
    paths += data_profile_plot(analysis.data_profiles(recs, taus), out / "data-profiles", title, labels)
    paths += cd_diagram(analysis.rank_solvers(recs), out / "cd-diagram", title, labels)
    return paths
