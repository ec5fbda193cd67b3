"""Plots of a results directory (PNG and PDF), from stored records only."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import stats

__all__ = ["best_so_far", "convergence", "distribution", "fixed_target", "make_all"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def best_so_far(trace: Sequence[Sequence[float]], grid: np.ndarray) -> np.ndarray:
    """A trace's best-so-far value at each evaluation count of ``grid`` (nan before the first)."""
    if not trace:
        return np.full(len(grid), np.nan)
    t = np.asarray(trace, dtype=float)
    idx = np.searchsorted(t[:, 0], grid, side="right") - 1
    out = np.where(idx >= 0, t[np.maximum(idx, 0), 1], np.nan)
    return out


def _grid(records: Sequence[dict[str, Any]]) -> np.ndarray:
    top = max([r["nfev"] for r in records] + [2])
    return np.unique(np.geomspace(1, top, 200).round())


def _save(fig: Any, out: Path, stem: str) -> list[Path]:
    paths = [out / f"{stem}.png", out / f"{stem}.pdf"]
    fig.savefig(paths[0], dpi=130, bbox_inches="tight")
    fig.savefig(paths[1], bbox_inches="tight")
    _pyplot().close(fig)
    return paths[:1]


def _styles(n: int) -> list[dict[str, Any]]:
    plt = _pyplot()
    cmap = plt.get_cmap("tab20" if n > 10 else "tab10")
    dashes = ["-", "--", "-.", ":"]
    return [{"color": cmap(i % cmap.N), "linestyle": dashes[(i // 10) % 4]} for i in range(n)]


def convergence(records: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """Best-so-far feasible f against evaluations: median and interquartile band per solver.

    Left: f itself. Right: f minus the best value of any run (log scale), where the
    differences between good solvers show. Each curve stops at its runs' last evaluation.
    """
    plt = _pyplot()
    grid = _grid(records)
    groups = stats.group_records(records)
    finite = [r["fun"] for r in records if r["status"] == "ok" and r["fun"] is not None]
    fbest = min(finite) if finite else 0.0
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    for g, style in zip(groups, _styles(len(groups))):
        ok = [r for r in g["runs"] if r["status"] == "ok"]
        curves = np.array([best_so_far(r["trace"], grid) for r in ok])
        if not len(curves) or np.all(np.isnan(curves)):
            continue
        upto = grid <= max(r["nfev"] for r in ok)
        with np.errstate(all="ignore"):
            filled = np.where(np.isnan(curves), np.inf, curves)  # nothing feasible yet: worst
            q1, med, q3 = np.percentile(filled, [25, 50, 75], axis=0)
        fin = lambda a: np.where(np.isfinite(a) & upto, a, np.nan)  # noqa: E731
        for ax, shift in ((axes[0], 0.0), (axes[1], fbest)):
            ax.step(grid, fin(med) - shift, where="post", label=f"{g['label']} (n={len(ok)})", **style)
            ax.fill_between(grid, fin(q1) - shift, fin(q3) - shift, step="post", alpha=0.15,
                            color=style["color"])
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("evaluations")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("best feasible f so far")
    axes[1].set_yscale("log")
    axes[1].set_ylabel(f"best feasible f so far - {fbest:.6f} (best of all runs)")
    fig.suptitle("Convergence: median (line) and interquartile range (band) over runs")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    fig.tight_layout()
    return _save(fig, out, "convergence")


def distribution(records: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """Final values per solver: box plot with every run as a dot."""
    plt = _pyplot()
    groups = [(g["label"], stats.finals(g["runs"])) for g in stats.group_records(records)]
    groups = [(lab, v[np.isfinite(v)]) for lab, v in groups]
    groups = [(lab, v) for lab, v in groups if len(v)]
    if not groups:
        return []
    fig, ax = plt.subplots(figsize=(max(5, 0.8 * len(groups) + 2), 4.2))
    ax.boxplot([v for _, v in groups], showfliers=False)
    rng = np.random.default_rng(0)  # jitter only: the values plotted are exact
    for i, (_, v) in enumerate(groups, start=1):
        ax.scatter(i + rng.uniform(-0.15, 0.15, len(v)), v, s=12, alpha=0.7, zorder=3)
    ax.set_xticks(range(1, len(groups) + 1), [lab for lab, _ in groups], rotation=30, ha="right")
    ax.set_ylabel("final f (feasible runs)")
    ax.set_title("Distribution of final values")
    ax.grid(True, axis="y", alpha=0.3)
    return _save(fig, out, "distribution")


def fixed_target(records: Sequence[dict[str, Any]], out: Path, target: float) -> list[Path]:
    """Fraction of runs that reached ``f <= target`` against evaluations."""
    plt = _pyplot()
    grid = _grid(records)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for g in stats.group_records(records):
        runs = [r for r in g["runs"] if r["status"] == "ok"]
        if not runs:
            continue
        hits = np.array([stats.hit_evaluations(r["trace"], target) or np.inf for r in runs])
        frac = (hits[None, :] <= grid[:, None]).mean(axis=1)
        ax.step(grid, frac, where="post", label=g["label"])
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("evaluations")
    ax.set_ylabel(f"fraction of runs with f <= {target:g}")
    ax.set_title(f"Fixed target f <= {target:g}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, out, "fixed-target")


def make_all(records: Sequence[dict[str, Any]], out: Path, target: float | None = None) -> list[Path]:
    """Every plot that the records support; returns the PNG paths."""
    paths = convergence(records, out) + distribution(records, out)
    if target is not None:
        paths += fixed_target(records, out, target)
    return paths
