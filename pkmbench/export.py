"""Export stored runs: IOHprofiler format (for IOHanalyzer) and a flat trace CSV."""

from __future__ import annotations

import csv
import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__, stats

__all__ = ["export_iohprofiler", "export_csv", "read_iohprofiler"]


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s).strip("_")


def export_iohprofiler(records: Sequence[dict[str, Any]], dest: Path) -> Path:
    """Write the ``ioh`` Analyzer logger's layout: per algorithm a ``.json`` index and ``.dat`` data.

    One "function" per (problem, params) group, one "algorithm" per solver label; each
    run's best-so-far feasible trace becomes the ``evaluations raw_y`` rows of its
    block: the improvements and a last row at the run's final evaluation, as the
    Analyzer logger's default triggers write them.
    """
    dest.mkdir(parents=True, exist_ok=True)
    groups = stats.group_records(records)
    functions: dict[str, int] = {}
    for g in groups:
        fkey = g["problem"] + json.dumps(g["params"], sort_keys=True)
        functions.setdefault(fkey, len(functions) + 1)
    for g in groups:
        fid = functions[g["problem"] + json.dumps(g["params"], sort_keys=True)]
        fname = _slug(g["problem"])
        runs = [r for r in g["runs"] if r["status"] == "ok"]
        dim = max((len(r["x"]) for r in runs if r["x"]), default=0)
        algo_dir = dest / _slug(g["label"])
        data_rel = f"data_f{fid}_{fname}/IOHprofiler_f{fid}_DIM{dim}.dat"
        (algo_dir / data_rel).parent.mkdir(parents=True, exist_ok=True)
        lines, meta_runs = [], []
        for k, r in enumerate(runs, start=1):
            lines.append("evaluations raw_y")
            for nfev, f in r["trace"]:
                lines.append(f"{int(nfev)} {f:.17g}")
            if r["trace"] and r["nfev"] > r["trace"][-1][0]:  # as ioh: a last row at the run's end
                lines.append(f"{int(r['nfev'])} {r['trace'][-1][1]:.17g}")
            best = ({"evals": int(r["trace"][-1][0]), "y": r["trace"][-1][1], "x": r["x"]}
                    if r["trace"] else {"evals": r["nfev"], "y": None, "x": r["x"]})
            meta_runs.append({"instance": k, "seed": r["seed"], "evals": int(r["nfev"]), "best": best})
        (algo_dir / data_rel).write_text("\n".join(lines) + "\n")
        index = {
            "version": __version__, "suite": "pkmbench", "function_id": fid,
            "function_name": fname, "maximization": False,
            "algorithm": {"name": g["label"], "info": json.dumps(
                {"options": g["options"], "params": g["params"], "budget": g["budget"]}, sort_keys=True)},
            "attributes": ["evaluations", "raw_y"],
            "scenarios": [{"dimension": dim, "path": data_rel, "runs": meta_runs}],
        }
        (algo_dir / f"IOHprofiler_f{fid}_{fname}.json").write_text(json.dumps(index, indent=1))
    return dest


def read_iohprofiler(dest: Path) -> list[dict[str, Any]]:
    """Parse an exported directory back: one dict per run with its index entry and trace."""
    out = []
    for index_path in sorted(dest.glob("*/IOHprofiler_f*.json")):
        index = json.loads(index_path.read_text())
        for sc in index["scenarios"]:
            blocks: list[list[tuple[int, float]]] = []
            for line in (index_path.parent / sc["path"]).read_text().splitlines():
                if line.startswith("evaluations"):
                    blocks.append([])
                elif line.strip():
                    e, y = line.split()
                    blocks[-1].append((int(e), float(y)))
            for meta, rows in zip(sc["runs"], blocks):
                out.append({"algorithm": index["algorithm"]["name"], "function": index["function_name"],
                            "dimension": sc["dimension"], **meta, "trace": rows})
    return out


def export_csv(records: Sequence[dict[str, Any]], dest: Path) -> Path:
    """One row per trace point: solver, params, seed, evaluations, best feasible f."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    with open(dest, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run_id", "problem", "params", "solver", "label", "seed", "evaluations", "best_f"])
        for g in stats.group_records(records):
            for r in g["runs"]:
                for nfev, f in r["trace"]:
                    w.writerow([r["run_id"], r["problem"], json.dumps(r["params"], sort_keys=True),
                                r["solver"], g["label"], r["seed"], int(nfev), repr(float(f))])
    return dest
