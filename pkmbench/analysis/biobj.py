"""Analysis of multi-objective run records in COCO's bbob-biobj terms.

Pure functions of stored records (``n_obj >= 2``: their ``trace`` is COCO's indicator difference
after every archive improvement, their ``archive`` the final non-dominated feasible set) and of
each instance's reference set (its plugin's `pkmbench.plugin.ParetoReference`; resolved by
:func:`references`, or given as a mapping).

Per run (:func:`run_indicators`)
    ``hv_diff``: COCO's final indicator difference, the reference set's archive indicator minus
    the run's archive indicator (`pkmbench.data.biobj.coco_archive_indicator`: hypervolume of the
    normalised archive w.r.t. the nadir, or minus its distance to the region of interest), so 0 is
    the reference set and a negative value beats it; ``igd_plus`` and ``eps_add``: IGD+ and the
    additive epsilon indicator of the final archive against the reference set (moocore through
    `pkmbench.data.biobj`), both in the normalised objective space ``(F - ideal) / (nadir -
    ideal)`` so that the objectives weigh alike. A failed run and one with an empty archive have
    ``inf`` for all three (worst, as in the single-objective analysis).
Runtime ECDF (:func:`runtime_ecdf`) and ERT (:func:`ert_table`)
    Over COCO's bbob-biobj indicator-difference targets (`pkmbench.data.biobj.COCO_BIOBJ_TARGETS`:
    ``10**0, 10**-0.1, ..., 10**-5``, then 0 and ``-10**-5 ... -10**-4``, as cocopp's
    ``GECCOBiObjBBOBTestbed.pprldmany_target_values`` in ``code-postprocessing/cocopp/
    testbedsettings.py``). A run hits a target at the first trace entry with ``difference <=
    target``; ERT is the single-objective :func:`pkmbench.analysis.core.ert` on that trace.
Fixed budget (:func:`fixed_budget`)
    :func:`pkmbench.analysis.core.fixed_budget` of the indicator-difference trace.
Which traces are compared (:func:`comparable_traces`)
    A record's trace was measured against the reference set installed when it ran, which its
    ``pareto_reference`` names (`pkmbench.data.biobj.reference_fingerprint` of ideal, nadir and
    points). Traces measured against another set are never mixed with the installed one's: a
    record of the same ideal and nadir but other points is re-expressed exactly (its trace shifted
    by the change of the reference value, see :func:`trace_match`); one of another ideal or nadir,
    or one that names no reference (written before records named it), is left out of every
    trace-based view (ECDF, ERT, fixed budget, convergence), with a warning. Its final archive
    still counts in the final indicators, which are recomputed against the installed set.
Ranking (:func:`rank`)
    :func:`pkmbench.analysis.core.rank_solvers` (Friedman, Holm post-hoc, Nemenyi CD, family
    blocks) on the median final ``hv_diff`` per instance and solver; differences below the finest
    positive target (1e-5) are ties.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..data import biobj as mo
from ..data.schema import INF, failed, normalize
from ..errors import ConfigError
from . import core

__all__ = ["ECDF_TARGETS", "ERT_TARGETS", "TIE_PRECISION", "DEGENERATE_SPAN", "COCO_MIN_ROI_NORM",
           "mo_records", "is_mo", "references", "reference_of", "Reference", "degenerate_roi", "mo_groups",
           "SAME", "SHIFTED", "OTHER", "UNKNOWN", "trace_match", "comparable_traces", "run_indicators",
           "indicator_table", "runtime_ecdf", "ert_table", "fixed_budget", "convergence", "rank",
           "compare_per_instance", "final_front", "union_front"]

#: the runtime-ECDF targets: COCO's bbob-biobj grid (58 values, see the module docstring)
ECDF_TARGETS: tuple[float, ...] = tuple(float(t) for t in mo.COCO_BIOBJ_TARGETS)
#: the targets of the ERT tables (cocopp's bbob-biobj ``rldValsOfInterest`` and 10**0)
ERT_TARGETS: tuple[float, ...] = (1.0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
#: final indicator differences closer than this tie in the ranking (the finest positive target)
TIE_PRECISION = 1e-5
#: a region of interest is degenerate when some objective's span ``nadir - ideal`` is below this
#: fraction of ``|ideal|`` (absolute when the ideal is 0): the two ends of the front then lie
#: within the single-objective report's ERT target (f* + 1e-3 |f*|) of each other, the
#: objectives hardly conflict, and ΔHV, normalised by the span, magnifies differences of that
#: size into units (:func:`degenerate_roi`; docs/multiobjective.md)
DEGENERATE_SPAN = 1e-3
#: COCO's bbob-biobj rejects an instance whose ``||nadir - ideal||_2`` (raw objective values) is
#: below this (``suite_biobj_check_inst_consistency`` in numbbo/coco's
#: code-experiments/src/suite_biobj_utilities.c: "ideal and nadir points ... too close")
COCO_MIN_ROI_NORM = 1e-1


def is_mo(rec: Mapping[str, Any]) -> bool:
    """Whether a record is of a multi-objective run (``n_obj >= 2``)."""
    return int(rec.get("n_obj") or 1) >= 2


def mo_records(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The multi-objective records of ``records`` (normalised, in order)."""
    return [r for r in core.as_records(records) if is_mo(r)]


class Reference:
    """An instance's ideal, nadir and reference set, with the reference indicator value."""

    def __init__(self, ideal: Sequence[float], nadir: Sequence[float], points: Any,
                 how: str = "", objectives: Sequence[str] = (), units: Sequence[str] = ()) -> None:
        self.ideal = np.asarray(ideal, dtype=float)
        self.nadir = np.asarray(nadir, dtype=float)
        self.points = np.asarray(points, dtype=float).reshape(-1, len(self.ideal))
        if not len(self.points):
            raise ConfigError("a reference set needs at least one point")
        self.how = how
        self.objectives = tuple(objectives) or tuple(f"f{i + 1}" for i in range(len(self.ideal)))
        self.units = tuple(units) or ("",) * len(self.ideal)
        self.value = mo.coco_archive_indicator(self.points, self.ideal, self.nadir)
        #: `pkmbench.data.biobj.reference_fingerprint` of the arrays as given: what the runner
        #: records in each run's ``pareto_reference`` when this set is installed
        self.fingerprint = mo.reference_fingerprint(self.ideal, self.nadir, self.points)

    def normalised(self, F: Any) -> np.ndarray:
        """``(F - ideal) / (nadir - ideal)`` (no rounding)."""
        return (np.asarray(F, dtype=float) - self.ideal) / (self.nadir - self.ideal)


def references(records: Sequence[Mapping[str, Any]]) -> dict[str, Reference]:
    """Instance -> its plugin's reference set, for every instance of the MO records whose plugin
    is installed here and declares one (the others are left out: no indicator without it)."""
    from ..plugin.registry import get_problem

    out: dict[str, Reference] = {}
    for r in mo_records(records):
        if r["instance"] in out:
            continue
        try:
            ref = reference_of(get_problem(r["problem"], **r["params"]))
        except Exception:  # the plugin is not installed here
            continue
        if ref is not None:
            out[r["instance"]] = ref
    return out


def reference_of(prob: Any) -> Reference | None:
    """A problem's `Reference` (from its ``pareto_reference()``, with its objectives' names and
    units), or None when it declares no reference set or an empty one. Calls the plugin: the
    report calls it in an isolated child for a third-party plugin."""
    ref = prob.pareto_reference()
    if ref is None or not len(ref.points):
        return None
    objs = getattr(prob, "objectives", ()) or ()
    return Reference(ref.ideal, ref.nadir, ref.points, ref.how,
                     [getattr(o, "name", str(o)) for o in objs],
                     [getattr(o, "unit", "") or "" for o in objs])


def final_front(rec: Mapping[str, Any]) -> np.ndarray:
    """A run's final archive (A, m) of objective vectors ((0, m) for a failed or empty run)."""
    m = int(rec.get("n_obj") or 2)
    arch = rec.get("archive") or {}
    if failed(rec) or not arch.get("F"):
        return np.empty((0, m))
    return np.asarray(arch["F"], dtype=float).reshape(-1, m)


def degenerate_roi(inst: str, ref: Reference) -> str | None:
    """A WARNING line when ``ref``'s region of interest is degenerate (:data:`DEGENERATE_SPAN`),
    else None. It gives each objective's span, absolute and relative, and COCO's instance check
    (:data:`COCO_MIN_ROI_NORM`)."""
    span = ref.nadir - ref.ideal
    scale = np.where(ref.ideal != 0.0, np.abs(ref.ideal), 1.0)
    rel = span / scale
    if not (rel < DEGENERATE_SPAN).any():
        return None
    norm = float(np.linalg.norm(span))
    spans = ", ".join(f"{o} by {d:.2g} ({r:.2g} of the ideal)" for o, d, r in zip(ref.objectives, span, rel))
    coco = ("below" if norm < COCO_MIN_ROI_NORM else "above")
    return (f"WARNING: {inst}: degenerate region of interest: nadir and ideal differ in {spans}, less than "
            f"{DEGENERATE_SPAN:g} of the ideal in some objective. The objectives hardly conflict there (the "
            f"front is nearly one design), and ΔHV, normalised by these spans, turns differences of that "
            f"size into whole units: read the final objective values too. The norm of nadir - ideal, {norm:.2g}, is "
            f"{coco} the {COCO_MIN_ROI_NORM:g} under which COCO's bbob-biobj rejects an instance.")


#: :func:`trace_match` outcomes
SAME, SHIFTED, OTHER, UNKNOWN = "same", "shifted", "other", "unknown"


def trace_match(rec: Mapping[str, Any], ref: Reference) -> str:
    """How a record's indicator trace relates to the installed reference ``ref``.

    ``"same"``: the record's ``pareto_reference`` has ``ref``'s fingerprint. ``"shifted"``:
    another reference set with the same ideal and nadir (bit for bit). Every trace entry is
    ``value - I(archive)``, and the archive, its hypervolume and its distance to the region of
    interest depend on ideal and nadir only, so the trace against ``ref`` is the recorded one plus
    ``ref.value - recorded value`` (exact but for one rounding). ``"other"``: another ideal or
    nadir; the archive's indicator itself changes, and a record keeps the final archive only, not
    the history each entry was computed from, so the trace cannot be recomputed. ``"unknown"``:
    the record names no reference (`pkmbench.data.schema.normalize`: a record written before the
    key existed). A record with an empty trace (a failed run, or one that never had a feasible
    point) measured nothing against any set: ``"same"``.
    """
    r = normalize(rec)
    if not r["trace"]:
        return SAME
    pr = r.get("pareto_reference")
    if pr is None:
        return UNKNOWN
    if pr["fingerprint"] == ref.fingerprint:
        return SAME
    same_box = (np.array_equal(np.asarray(pr["ideal"], dtype=float), ref.ideal)
                and np.array_equal(np.asarray(pr["nadir"], dtype=float), ref.nadir))
    return SHIFTED if same_box else OTHER


def comparable_traces(records: Any, refs: Mapping[str, Reference]) -> dict[str, Any]:
    """The multi-objective records whose traces are comparable, per instance (see module).

    With an installed reference (``refs[instance]``): records that match it (:func:`trace_match`
    ``"same"``) are kept as they are, ``"shifted"`` ones kept as copies with ``trace`` and
    ``fun`` re-expressed against it, ``"other"`` and ``"unknown"`` ones left out. Without one:
    the instance's records are kept when they all name one and the same reference, else all are
    left out (traces against different or unrecorded sets cannot be compared with each other).

    Returns ``records`` (kept, in order), ``left_out`` and ``shifted`` (instance -> count, only
    where non-zero), ``warnings`` (one line per instance with runs left out or shifted).
    """
    recs = mo_records(records)
    by_inst: dict[str, list[dict[str, Any]]] = {}
    for r in recs:
        by_inst.setdefault(r["instance"], []).append(r)
    drop: set[int] = set()
    swap: dict[int, dict[str, Any]] = {}
    left: dict[str, int] = {}
    shifted: dict[str, int] = {}
    warnings: list[str] = []
    for inst, rs in by_inst.items():
        ref = refs.get(inst)
        if ref is None:
            fps = {None if r["pareto_reference"] is None else r["pareto_reference"]["fingerprint"]
                   for r in rs if r["trace"]}  # an empty trace measured nothing (`trace_match`)
            if None in fps or len(fps) > 1:
                drop.update(id(r) for r in rs)
                left[inst] = len(rs)
                warnings.append(
                    f"WARNING: {inst}: the indicator traces of its {len(rs)} runs were measured against "
                    f"{len(fps - {None})} recorded reference set(s)"
                    + (" and an unrecorded one" if None in fps else "")
                    + " and no reference set is installed here to compare them with: they are left out "
                    "of the ECDF, ERT, fixed-budget and convergence views.")
            continue
        how = {id(r): trace_match(r, ref) for r in rs}
        out = [r for r in rs if how[id(r)] in (OTHER, UNKNOWN)]
        moved = [r for r in rs if how[id(r)] == SHIFTED]
        for r in moved:
            delta = ref.value - float(r["pareto_reference"]["value"])
            swap[id(r)] = {**r, "trace": [[e, d + delta] for e, d in r["trace"]],
                           "fun": None if r.get("fun") is None else float(r["fun"]) + delta,
                           "pareto_reference": {**r["pareto_reference"], "fingerprint": ref.fingerprint,
                                                "value": ref.value, "points": len(ref.points)}}
        if moved:
            shifted[inst] = len(moved)
            warnings.append(
                f"WARNING: {inst}: {len(moved)} of {len(rs)} runs were measured against another reference "
                f"set with the same ideal and nadir; their indicator traces are re-expressed against the "
                f"installed one ({ref.fingerprint}) by the change of the reference value.")
        if out:
            drop.update(id(r) for r in out)
            left[inst] = len(out)
            n_unknown = sum(how[id(r)] == UNKNOWN for r in out)
            why = ", ".join(bit for bit in (
                f"{len(out) - n_unknown} against another ideal or nadir" if len(out) > n_unknown else "",
                f"{n_unknown} against an unrecorded one (written before records named their reference)"
                if n_unknown else "") if bit)
            warnings.append(
                f"WARNING: {inst}: {len(out)} of {len(rs)} runs were measured against another reference set "
                f"than the installed one ({ref.fingerprint}; {why}): their indicator traces cannot be "
                f"recomputed from the record and are left out of the ECDF, ERT, fixed-budget and "
                f"convergence views (their final archives still count in the final indicators). Rerun "
                f"them (pkmbench run ... --rerun) to compare them.")
    kept = [swap.get(id(r), r) for r in recs if id(r) not in drop]
    return {"records": kept, "left_out": left, "shifted": shifted, "warnings": warnings}


def run_indicators(rec: Mapping[str, Any], ref: Reference) -> dict[str, float]:
    """``hv_diff``, ``igd_plus``, ``eps_add`` and ``size`` of a run's final archive (see module)."""
    F = final_front(rec)
    if not len(F):
        return {"hv_diff": INF, "igd_plus": INF, "eps_add": INF, "size": 0}
    ind = mo.coco_archive_indicator(F, ref.ideal, ref.nadir)
    N, R = ref.normalised(F), ref.normalised(ref.points)
    return {"hv_diff": float(ref.value - ind), "igd_plus": mo.igd_plus(N, R),
            "eps_add": mo.epsilon_additive(N, R), "size": int(len(F))}


def mo_groups(records: Any) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """instance -> label -> runs (core's grouping: labels from the records when they carry one)."""
    recs = mo_records(records)
    label = (lambda r: r["label"]) if recs and all("label" in r for r in recs) else None
    return core.grouped(recs, label)


def _q(values: Sequence[float]) -> dict[str, float]:
    return {"median": core.quantile(values, 0.5), "q1": core.quantile(values, 0.25),
            "q3": core.quantile(values, 0.75),
            "best": float(min(values)) if len(values) else math.nan}


def indicator_table(records: Any, refs: Mapping[str, Reference]) -> dict[str, dict[str, Any]]:
    """Instance -> label -> per-run indicators (lists in run order) and their quantiles.

    Each solver entry: ``runs``, ``failed``, ``hv_diff``/``igd_plus``/``eps_add``/``size`` (lists)
    and ``stats`` (indicator -> median, q1, q3, best). Instances without a reference are left out.
    """
    out: dict[str, dict[str, Any]] = {}
    for inst, by_label in mo_groups(records).items():
        ref = refs.get(inst)
        if ref is None:
            continue
        out[inst] = {}
        for lab, runs in by_label.items():
            rows = [run_indicators(r, ref) for r in runs]
            e: dict[str, Any] = {"runs": len(runs), "failed": sum(failed(r) for r in runs),
                                 "run_index": [r["run_index"] for r in runs]}
            for k in ("hv_diff", "igd_plus", "eps_add", "size"):
                e[k] = [row[k] for row in rows]
            e["stats"] = {k: _q(e[k]) for k in ("hv_diff", "igd_plus", "eps_add", "size")}
            out[inst][lab] = e
    return out


def _hit(r: Mapping[str, Any], target: float) -> float:
    if failed(r):
        return INF
    h = core.hit_evaluations(r["trace"], target)
    return INF if h is None else h


def runtime_ecdf(records: Any, targets: Sequence[float] = ECDF_TARGETS, budgets: Any = None,
                 points: int = 61, families: Mapping[str, str] | None = None,
                 weighting: str = "family", instances: Sequence[str] | None = None,
                 refs: Mapping[str, Reference] | None = None) -> dict[str, Any]:
    """Runtime ECDF per solver over (instance, target, run) triples, COCO's bbob-biobj targets.

    With ``refs`` (instance -> installed `Reference`) only the :func:`comparable_traces` enter.

    Weighted as :func:`pkmbench.analysis.core.runtime_ecdf`: each family the solver ran on
    weighs the same (``weighting="family"``) or each instance (``"instance"``), an instance's
    weight split evenly over the targets and the solver's runs. ``auc`` is the area under the
    ECDF over log10 evaluations from 1 to the largest budget, divided by log10 of it (core's).
    """
    core.check_weighting(weighting)
    targets = [float(t) for t in targets]
    if not targets:
        raise ConfigError("no targets")
    recs = mo_records(records) if refs is None else comparable_traces(records, refs)["records"]
    if instances is not None:
        keep = set(instances)
        recs = [r for r in recs if r["instance"] in keep]
    fam = core.instance_families(recs, families)
    top = core.max_budget(recs)
    grid = (np.asarray(budgets, dtype=float) if budgets is not None
            else np.unique(np.round(np.geomspace(1, top, points), 6)))
    groups = mo_groups(recs)
    ran: dict[str, list[str]] = {}
    for inst, by_label in groups.items():
        for lab in by_label:
            ran.setdefault(lab, []).append(inst)
    weights = {lab: core.instance_weights(ins, fam, weighting) for lab, ins in ran.items()}
    times: dict[str, list[tuple[float, float]]] = {}
    for inst, by_label in groups.items():
        for lab, runs in by_label.items():
            w = weights[lab][inst] / (len(targets) * len(runs))
            times.setdefault(lab, []).extend((_hit(r, t), w) for t in targets for r in runs)
    solvers = {lab: {"ecdf": core.weighted_ecdf(ts, grid), "auc": core.log_auc(ts, top),
                     "instances": len(ran[lab]), "triples": len(ts)} for lab, ts in times.items()}
    return {"budgets": grid, "max_budget": top, "targets": targets, "solvers": solvers,
            "weighting": weighting, "families": {i: fam[i] for i in groups},
            "weighting_note": core.weighting_note(weighting, fam, list(groups))}


def ert_table(records: Any, targets: Sequence[float] = ERT_TARGETS,
              refs: Mapping[str, Reference] | None = None) -> dict[str, dict[str, list[dict]]]:
    """Instance -> label -> :func:`pkmbench.analysis.core.ert` at each target (a list); with
    ``refs``, of the :func:`comparable_traces` only."""
    if refs is not None:
        records = comparable_traces(records, refs)["records"]
    return {inst: {lab: [core.ert(runs, t) for t in targets] for lab, runs in by_label.items()}
            for inst, by_label in mo_groups(records).items()}


def fixed_budget(records: Any, fractions: Sequence[float] = (0.01, 0.1, 1.0),
                 refs: Mapping[str, Reference] | None = None) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """Instance -> label -> :func:`pkmbench.analysis.core.fixed_budget` of the indicator difference;
    with ``refs``, of the :func:`comparable_traces` only."""
    if refs is not None:
        records = comparable_traces(records, refs)["records"]
    return {inst: {lab: core.fixed_budget(runs, fractions) for lab, runs in by_label.items()}
            for inst, by_label in mo_groups(records).items()}


def convergence(runs: Sequence[Mapping[str, Any]], grid: Any) -> dict[str, np.ndarray]:
    """Median and quartiles over runs of the indicator difference after ``grid`` evaluations
    (``inf`` while a run has no feasible point, and for a failed run)."""
    grid = np.asarray(grid, dtype=float)
    vals = np.array([[INF if failed(r) else core.best_at(r["trace"], g) for g in grid] for r in runs])
    if not len(vals):
        vals = np.full((1, len(grid)), INF)
    return {k: np.array([core.quantile(vals[:, j], q) for j in range(len(grid))])
            for k, q in (("median", 0.5), ("q1", 0.25), ("q3", 0.75))}


def rank(table: Mapping[str, Mapping[str, Any]], families: Mapping[str, str],
         weighting: str = "family", alpha: float = 0.05) -> dict[str, Any]:
    """:func:`pkmbench.analysis.core.rank_solvers` on the median final ``hv_diff`` per instance
    (``table`` of :func:`indicator_table`), ties below :data:`TIE_PRECISION` (absolute)."""
    scores = {inst: {lab: e["stats"]["hv_diff"]["median"] for lab, e in by.items()}
              for inst, by in table.items()}
    return core.rank_solvers(scores=scores, families={i: families.get(i, i) for i in scores},
                             weighting=weighting, alpha=alpha, best_known={i: 0.0 for i in scores},
                             precision=TIE_PRECISION)


def compare_per_instance(table: Mapping[str, Mapping[str, Any]], alpha: float = 0.05
                         ) -> dict[str, dict[str, Any]]:
    """Per instance, :func:`pkmbench.analysis.core.compare_finals` on the runs' final ``hv_diff``
    (``table`` of :func:`indicator_table`; f* = 0, the reference set, so values closer than
    :data:`TIE_PRECISION` tie, as in :func:`rank`), in the form the report's verdict reads
    (`pkmbench.report.build.verdict`): ``best`` (None unless it has 2 runs and a finite value, as
    for one objective), ``can_reject`` (whether these run counts allow a p below ``alpha``),
    ``solvers``: label -> ``mean_rank``, ``p_holm``, ``a12``, ``verdict``."""
    out: dict[str, dict[str, Any]] = {}
    for inst, by in table.items():
        samples = {lab: e["hv_diff"] for lab, e in by.items()}
        comp = core.compare_finals(samples, 0.0, alpha, TIE_PRECISION)
        best = comp["best"]
        if best is not None and not (len(samples[best]) >= 2 and np.isfinite(samples[best]).any()):
            best = None
        rows = {r["solver"]: r for r in comp["rows"]}
        out[inst] = {"best": best, "alpha": alpha, "note": comp["note"], "can_reject": comp["can_reject"], "solvers": {
            lab: {"mean_rank": rows.get(lab, {}).get("mean_rank"), "p_holm": rows.get(lab, {}).get("p_holm"),
                  "a12": rows.get(lab, {}).get("a12"),
                  "verdict": ("no test" if rows.get(lab, {}).get("verdict") == "best" and best is None
                              else rows.get(lab, {}).get("verdict", "no feasible run"))}
            for lab in by}}
    return out


def union_front(runs: Sequence[Mapping[str, Any]]) -> tuple[np.ndarray, np.ndarray | None]:
    """The non-dominated union of the runs' final archives: (F, X), sorted by objective 0 (X None
    when some run stored no designs)."""
    Fs = [final_front(r) for r in runs]
    Xs = [np.asarray((r.get("archive") or {}).get("X") or [], dtype=float) for r in runs]
    keep = [i for i, F in enumerate(Fs) if len(F)]
    if not keep:
        return np.empty((0, 2)), None
    F = np.concatenate([Fs[i] for i in keep])
    has_x = all(len(Xs[i]) == len(Fs[i]) for i in keep)
    X = np.concatenate([Xs[i] for i in keep]) if has_x else None
    arch = mo.ParetoArchive(F.shape[1])
    arch.update(F, X)
    return np.array(arch.F), (None if arch.X is None else np.array(arch.X))
