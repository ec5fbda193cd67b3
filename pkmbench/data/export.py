"""Export stored runs: IOHprofiler format (for IOHanalyzer and iohinspector) and a flat trace CSV."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from .frame import records_of
from .schema import failed, normalize, slug, solver_labels, unique_slugs as _unique_slugs
from .files import atomic_open, atomic_write

__all__ = ["export_iohprofiler", "export_csv", "read_iohprofiler", "slug"]


def _records(data: Any) -> list[dict[str, Any]]:
    """Normalized records from a list of records or a `pkmbench.load` frame."""
    if hasattr(data, "to_dict") and hasattr(data, "columns"):
        data = records_of(data)
    return [normalize(r) for r in data]


def _num(v: float) -> str:
    return "inf" if math.isinf(v) else f"{v:.17g}"


def _block(rec: dict[str, Any]) -> tuple[list[str], dict[str, Any]]:
    """The data rows of one run and its ``best`` entry, in the ioh Analyzer logger's convention.

    ioh writes the first evaluation, each improvement and a last row at the run's final
    evaluation. A record's trace holds the best *feasible* value so far at each improvement,
    so: row ``1`` carries the trace's value if the first evaluation was feasible, else
    ``inf`` (nothing feasible yet: the minimization value of an infeasible design); then
    every trace point; then ``nfev`` with the final best so far, unless the last trace
    point already is at ``nfev``. (ioh's last row holds the raw y of the last evaluation;
    only the best so far is stored here, which gives the same running minimum, the curve
    every IOHprofiler view reads.) A run with no feasible evaluation has rows ``1 inf`` and
    ``nfev inf``; a run that evaluated nothing still gets ``1 inf``, as every block must
    start at evaluation 1 for the readers to split the runs.

    A failed run (status not ``ok``: an error, a breach, a timeout) is written as a run that
    found nothing: ``1 inf`` and ``nfev inf``, its ``best`` y ``null``, whatever its trace held
    before it failed. IOHprofiler has no notion of a failed run, so this is how its readers
    count it as pkmbench does: a run that reached no target (its final value ``+inf``) after
    spending its ``nfev`` evaluations (docs/results-format.md, "IOHprofiler export").
    """
    trace = [] if failed(rec) else [(int(e), float(f)) for e, f in rec["trace"]]
    nfev = int(rec.get("nfev") or 0)
    rows = []
    if not trace or trace[0][0] > 1:
        rows.append((1, math.inf))
    rows += trace
    if nfev > rows[-1][0]:
        rows.append((nfev, trace[-1][1] if trace else math.inf))
    if trace:
        e_best, y_best = min(trace, key=lambda p: (p[1], p[0]))
        best = {"evals": e_best, "y": y_best, "x": rec.get("x")}
    else:  # JSON has no inf: null says "no feasible value" in every reader
        best = {"evals": max(nfev, 1), "y": None, "x": rec.get("x")}
    return [f"{e} {_num(f)}" for e, f in rows], best


def export_iohprofiler(records: Any, dest: Path) -> Path:
    """Write the ``ioh`` Analyzer logger's layout, which IOHanalyzer and iohinspector read.

    * One *function* per instance (sorted instance names get ids 1, 2, ...), named by the
      instance; its ``instance`` field is the instance's number among the instances of the
      same problem (1, 2, ... in name order), not a run index.
    * One *algorithm* folder per solver label (:func:`pkmbench.data.schema.solver_labels`),
      named by :func:`slug`, with ``IOHprofiler_f<id>_<name>.json`` and
      ``data_f<id>_<name>/IOHprofiler_f<id>_DIM<d>.dat`` per function.
    * One block per run, failed runs and runs without a feasible point included, in the
      order of the JSON's ``runs`` list (rows as in :func:`_block`): a failed run is marked,
      not omitted, as a run with no value (``inf`` rows, ``best`` y ``null``), so success rates
      and ERT read from the export count it as pkmbench does. Each run entry also carries
      ``run_index``, ``run_id``, ``status`` and ``failed``; the readers ignore extra keys.

    Accepts records of format 1 or 2, or a :func:`pkmbench.frame.load` frame.
    """
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    recs = _records(records)
    labels = solver_labels(recs)
    inst_names = sorted({r["instance"] for r in recs})
    fid = {n: i for i, n in enumerate(inst_names, start=1)}
    problem_of = {r["instance"]: r["problem"] for r in recs}
    inst_no = {}
    for p in sorted(set(problem_of.values())):
        for k, n in enumerate(sorted(n for n in inst_names if problem_of[n] == p), start=1):
            inst_no[n] = k
    dims = {}
    for r in recs:
        if r.get("x"):
            dims.setdefault(r["instance"], len(r["x"]))
    algo_dir = _unique_slugs(sorted(set(labels)))
    fname = _unique_slugs(inst_names)
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r, lab in zip(recs, labels):
        groups.setdefault((lab, r["instance"]), []).append(r)
    for (lab, inst), runs in sorted(groups.items()):
        runs.sort(key=lambda r: (r["run_index"] is None, r["run_index"] or 0, r["run_id"]))
        f_id, name, dim = fid[inst], fname[inst], dims.get(inst, 0)
        folder = dest / algo_dir[lab]
        data_rel = f"data_f{f_id}_{name}/IOHprofiler_f{f_id}_DIM{dim}.dat"
        (folder / data_rel).parent.mkdir(parents=True, exist_ok=True)
        lines, meta = [], []
        for r in runs:
            rows, best = _block(r)
            lines += ["evaluations raw_y", *rows]
            meta.append({"instance": inst_no[inst], "evals": int(r.get("nfev") or 0), "best": best,
                         "run_index": r["run_index"], "run_id": r["run_id"], "status": r["status"],
                         "failed": failed(r)})
        atomic_write(folder / data_rel, "\n".join(lines) + "\n")
        first = runs[0]
        index = {
            "version": __version__, "suite": "pkmbench", "function_id": f_id,
            "function_name": inst, "maximization": False,
            "algorithm": {"name": lab, "info": json.dumps(
                {"solver": first["solver"], "options": first["options"], "problem": first["problem"],
                 "params": first["params"], "budget": first.get("budget")}, sort_keys=True)},
            "attributes": ["evaluations", "raw_y"],
            "scenarios": [{"dimension": dim, "path": data_rel, "runs": meta}],
        }
        atomic_write(folder / f"IOHprofiler_f{f_id}_{name}.json",
                     json.dumps(index, indent=1, allow_nan=False))
    return dest


def read_iohprofiler(dest: Path) -> list[dict[str, Any]]:
    """Parse an exported directory back: one dict per run with its index entry and its rows.

    Blocks are split as the IOHprofiler readers split them (a row at evaluation 1 starts a
    run). Each dict has ``algorithm``, ``function``, ``function_id``, ``dimension``, the
    run entry's keys and ``trace`` (the ``(evaluations, raw_y)`` rows).
    """
    out = []
    for index_path in sorted(Path(dest).glob("*/IOHprofiler_f*.json")):
        index = json.loads(index_path.read_text())
        for sc in index["scenarios"]:
            blocks: list[list[tuple[int, float]]] = []
            for line in (index_path.parent / sc["path"]).read_text().splitlines():
                if not line.strip() or line.startswith("evaluations"):
                    continue
                e, y = line.split()
                if int(e) == 1:
                    blocks.append([])
                blocks[-1].append((int(e), float(y)))
            for meta, rows in zip(sc["runs"], blocks):
                out.append({"algorithm": index["algorithm"]["name"], "function": index["function_name"],
                            "function_id": index["function_id"], "dimension": sc["dimension"],
                            **meta, "trace": rows})
    return out


def export_csv(records: Any, dest: Path) -> Path:
    """One row per trace point: run id, instance, problem, params, solver, label, run index,
    evaluations and best feasible f so far (full precision)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    recs = _records(records)
    with atomic_open(dest, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run_id", "instance", "problem", "params", "solver", "label", "run_index",
                    "evaluations", "best_f"])
        for r, lab in zip(recs, solver_labels(recs)):
            for nfev, f in r["trace"]:
                w.writerow([r["run_id"], r["instance"], r["problem"], json.dumps(r["params"], sort_keys=True),
                            r["solver"], lab, r["run_index"], int(nfev), repr(float(f))])
    return dest
