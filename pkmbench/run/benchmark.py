"""One benchmark from a validated plan to stored records and a report (used by the CLI and Python)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..data.manifest import PlanIndex
from ..data.schema import normalize as normalize_record
from ..data.store import ResultsStore
from .executors import warm_plugins
from .executors.isolation import check_interrupt, clear_interrupt, honour_signals, signal_session
from .executors.dask import DaskExecutor
from .executors.local import check_warm
from .plan import Plan, plan_description
from .reuse import reuse_plan
from .runner import run_benchmark
from .versions import current_versions

__all__ = ["default_out", "execute_plan", "interrupted_line"]

#: what the last `execute_plan` of this process knows, for `interrupted_line`
_last: dict[str, Any] = {}


def interrupted_line() -> str:
    """The line to print when the process is interrupted (SIGINT/SIGTERM) in any phase.

    ``interrupted: N of M runs are stored in OUT; ...`` once a benchmark's plan is known
    (N counted from the store), otherwise a line saying that no run had started.
    """
    out, planned = _last.get("out"), _last.get("planned")
    if out is None or _last.get("session") != signal_session():  # not this command's benchmark
        return "interrupted before any run started; nothing was stored"
    stored = _last.get("stored")
    if stored is None:
        try:
            ids = PlanIndex(_last["description"]).covered(ResultsStore(out).records())
            stored = len(ids)
        except Exception:  # noqa: BLE001 - the count is a courtesy
            stored = "?"
    return (f"interrupted: {stored} of {planned} runs are stored in {out}; "
            "run the same command again to resume")


def default_out(suite: str | None, problems: Sequence[str]) -> Path:
    """The stable default results directory of a suite or a list of problems."""
    name = suite if suite else "+".join(problems)
    return Path("pkmbench-results") / name


def execute_plan(plan: Plan, out: Path, executor: Any, *, command: str, wait: bool = False,
                 rerun: bool = False, reuse_stale: bool = False,
                 echo: Callable[[str], None] = print, progress: Any = None) -> dict[str, Any]:
    """Lock ``out``, record the invocation, run what is not reusable, return counts.

    Returns a dict with ``reused``, ``ran``, ``failed`` (planned runs whose stored record
    failed), ``ids`` (the planned run ids) and ``interrupted``.

    SIGINT and SIGTERM are honoured in every phase (`honour_signals`): during the runs they
    end them (``interrupted`` is True, the stored records stay); before, the interruption
    propagates (`KeyboardInterrupt`; `interrupted_line` says what is stored). A plugin that
    does not ship with pkmbench has its ``warm()`` checked in an isolated child first
    (`check_warm`, with the executor's timeout and memory limit): a failure there is one
    `ContractError` line naming the plugin and the hook, before any run.
    """
    _last.clear()
    with honour_signals():
        _last.update(out=out, planned=plan.count, description=plan_description(plan),
                     session=signal_session())
        return _execute_plan(plan, out, executor, command=command, wait=wait, rerun=rerun,
                             reuse_stale=reuse_stale, echo=echo, progress=progress)


def _execute_plan(plan: Plan, out: Path, executor: Any, *, command: str, wait: bool, rerun: bool,
                  reuse_stale: bool, echo: Callable[[str], None], progress: Any) -> dict[str, Any]:
    check_interrupt()  # a signal during start-up
    store = ResultsStore(out)
    with store.lock(wait=wait, on_wait=echo):
        note = store.prepare({"command": command, "master_seed": plan.config.master_seed,
                              "executor": getattr(executor, "name", "?"),
                              "plan": plan_description(plan)})
        if note:
            echo(note)
        stored = {r["run_id"]: normalize_record(r) for r in store.records()}
        info, todo = reuse_plan(plan, stored, rerun=rerun, reuse_stale=reuse_stale)
        text = info.describe(plan.count, out)
        if text:
            echo(text)
        if info.todo:
            for var in plan.variants:  # versions are read once here, not in every child
                for inst in plan.instances:
                    current_versions(inst.problem_name, var.solver)
            # a plugin that does not ship with pkmbench: its warm() in an isolated child (a
            # Dask worker warms in its run launcher, a disposable child of its own)
            if not isinstance(executor, DaskExecutor):
                check_warm(plan.plugins(), getattr(executor, "timeout", None),
                           getattr(executor, "memory_mb", None))
            # kernels compiled and libraries imported once, where the runs will start
            # from (here before forking, built-in plugins only; on Dask, in each worker's launcher)
            warm = getattr(executor, "warm", None)
            if callable(warm):
                warm(plan.plugins())
            else:  # an executor of the user's own: warm here
                warm_plugins(plan.plugins(), set())
        if progress is not None:
            progress.start(plan.count, plan.count - info.todo)
        interrupted = False
        try:
            check_interrupt()
            run_benchmark(todo(), store, executor, on_record=progress)
            check_interrupt()  # a signal during the last record's storing
        except KeyboardInterrupt:
            interrupted = True
            clear_interrupt()
        finally:
            if progress is not None:
                progress.close()
        stored_now = store.records()
        ids = PlanIndex(plan_description(plan)).covered(stored_now)
        recs = [normalize_record(r) for r in stored_now if r["run_id"] in ids]
    failed = [r for r in recs if r.get("status") != "ok"]
    _last["stored"] = len(recs)
    return {"reused": info.reused, "todo": info.todo, "stored": len(recs), "failed": failed,
            "ids": ids, "interrupted": interrupted, "planned": plan.count}


