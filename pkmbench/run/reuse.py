"""Reuse of stored runs: which planned runs are stored already, stale, failed, or still to run."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..data.manifest import PlanIndex
from ..data.store import identity_matches
from .plan import Plan, RunSpec, plan_description
from .versions import current_versions

__all__ = ["Reuse", "reuse_plan"]


@dataclass
class Reuse:
    """How the stored runs of a plan are used: reused, stale (other versions), to run."""

    reused: int = 0
    stale: int = 0
    stale_kept: int = 0
    failed_before: int = 0
    todo: int = 0
    stale_examples: list[str] = field(default_factory=list)

    def describe(self, total: int, out: Path) -> str:
        bits = []
        if self.reused:
            bits.append(f"{self.reused} of {total} runs already stored are reused")
        if self.stale:
            bits.append(f"{self.stale} stored runs are stale (made by other versions: "
                        f"{'; '.join(self.stale_examples[:2])}) and run again; --reuse-stale keeps them")
        if self.stale_kept:
            bits.append(f"{self.stale_kept} stale runs from other versions are kept (--reuse-stale)")
        if self.failed_before:
            bits.append(f"{self.failed_before} stored failed runs are run again")
        if not bits:
            return ""
        return f"in {out}: " + "; ".join(bits) + f"; {self.todo} to run"


def _version_diff(old: dict[str, Any], new: dict[str, Any]) -> str:
    diffs = []
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            if isinstance(new.get(key), dict) and isinstance(old.get(key), dict):
                for k in sorted(set(old[key]) | set(new[key])):
                    if old[key].get(k) != new[key].get(k):
                        diffs.append(f"{k} {old[key].get(k)} -> {new[key].get(k)}")
            else:
                diffs.append(f"{key} {old.get(key)} -> {new.get(key)}")
    return ", ".join(diffs) or "unknown versions"


def _decision(rec: dict[str, Any] | None, rerun: bool, reuse_stale: bool) -> str:
    """What to do with a planned run given its stored record: ``reuse``, ``run`` (new),
    ``failed`` (stored failed), ``stale`` (stored by other versions, run again) or ``stale-kept``."""
    if rerun or rec is None:
        return "run"
    if rec.get("status") != "ok":
        return "failed"
    if rec.get("versions") != current_versions(rec["problem"], rec["solver"]):
        return "stale-kept" if reuse_stale else "stale"
    return "reuse"


def reuse_plan(plan: Plan, stored: dict[str, dict[str, Any]], rerun: bool = False,
               reuse_stale: bool = False) -> tuple[Reuse, Callable[[], Iterator[RunSpec]]]:
    """Count what is reused and return a generator factory of the runs still to do.

    A stored run is reused when it finished (status ok) and was made by the same versions
    (`current_versions`); ``rerun`` ignores the store, ``reuse_stale`` keeps ok runs of
    other versions. Counting looks at the stored records only, so it costs nothing for a
    huge plan; the runs are generated lazily. A stored record counts only when its run id
    is its own identity's hash (`identity_matches`), the id under which `todo` looks it up:
    a hand-edited record under another run's id is neither counted nor reused.
    """
    info = Reuse()
    index = PlanIndex(plan_description(plan))
    for rid in index.covered(stored.values()):
        rec = stored[rid]
        if not identity_matches(rec):  # a foreign id: `todo` looks runs up by their own id
            continue
        d = _decision(rec, rerun, reuse_stale)
        if d == "reuse":
            info.reused += 1
        elif d == "stale-kept":
            info.stale_kept += 1
        elif d == "failed":
            info.failed_before += 1
        elif d == "stale":
            info.stale += 1
            if len(info.stale_examples) < 2:
                now = current_versions(rec["problem"], rec["solver"])
                info.stale_examples.append(_version_diff(rec.get("versions") or {}, now))
    info.todo = plan.count - info.reused - info.stale_kept

    def todo() -> Iterator[RunSpec]:
        return (spec for spec in plan.specs()
                if _decision(stored.get(spec.run_id), rerun, reuse_stale) in ("run", "failed", "stale"))

    return info, todo
