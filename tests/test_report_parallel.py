"""The report's figure renderer (pkmbench/report/render.py) and how a report collects its figures.

Whether a report drawn with ``jobs=2`` has the same files as one drawn with ``jobs=1`` is
checked by ``benchmarks/compare_reports.py`` (drawing a whole report takes seconds).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pkmbench.report.build import _expanded, _Figures
from pkmbench.report.render import RemoteTraceback, Renderer

PARENT = os.getpid()


def square_and_pid(i: int) -> tuple[int, int]:
    return i * i, os.getpid()


def fail(i: int) -> None:
    raise ValueError(f"figure {i} cannot be drawn")


def die_unless_parent() -> str:
    if os.getpid() != PARENT:
        os._exit(3)  # a worker killed (out of memory, a crash in native code)
    return "drawn here"


def test_calls_results_errors_and_a_dead_worker():
    """One helper for all three checks (starting one takes about a second on a busy machine).

    catches: answers matched to the wrong call (ids mixed up) or dropped; a renderer that
    silently draws everything in the parent although jobs=2 was asked for; an exception in a
    worker swallowed (a report missing a figure without a word), re-raised as another type or
    without the traceback of where it happened; a figure lost, or the report hanging, when the
    worker drawing it dies (it is drawn in this process instead)."""
    with Renderer(2, preload=False) as r:
        assert r.parallel
        calls = [r.submit(square_and_pid, i) for i in range(7)]
        bad = r.submit(fail, 5)
        got = [c.result() for c in calls]
        with pytest.raises(ValueError, match="figure 5 cannot be drawn") as info:
            bad.result()
        dying = r.submit(die_unless_parent)  # last: a dead worker breaks the helper's pool
        assert dying.result() == "drawn here"
    assert [v for v, _ in got] == [i * i for i in range(7)]
    assert all(pid != os.getpid() for _, pid in got)
    assert isinstance(info.value.__cause__, RemoteTraceback)
    assert "in fail" in str(info.value.__cause__)


def test_one_job_draws_here_at_once():
    """catches: worker processes started although the user gave the command one core."""
    r = Renderer(1)
    assert not r.parallel
    assert r.submit(os.getpid).result() == os.getpid()
    r.close()


def test_sections_show_figures_in_order_with_their_captions():
    """catches: figures reordered (the first figure belongs before the statistics table), a
    PDF shown where the page needs the PNG, or captions attached to the wrong figure."""
    r = Renderer(1)
    first = _Figures([r.submit(lambda: [Path("a.png")]), r.submit(lambda: [Path("b.png")])],
                     lambda p: f"cap {p.stem}")
    suite = _Figures([r.submit(lambda: [Path("e.png"), Path("e.pdf")])], lambda p: "suite", pngs_of_each=True)
    out = _expanded([("inst", ["T1", first.part(0, 1), "T2", first.part(1)]), ("all", ["R", suite])])
    assert out == [("inst", ["T1", (Path("a.png"), "cap a"), "T2", (Path("b.png"), "cap b")]),
                   ("all", ["R", (Path("e.png"), "suite")])]


def sleep_then(i: int) -> int:
    import time

    time.sleep(1.0)
    return i


def test_an_interrupted_report_ends_its_figure_helper_promptly():
    """``close(cancel=True)`` (an interrupted run) while a figure is being drawn and more wait:
    the helper finishes the figure in hand, cancels the rest and is gone within a few seconds,
    even when another process (a forked run) still holds a copy of the parent's pipe end.
    catches: the helper keeping the parent's end of the pipe open (or relying on end of file
    only), so the parent's close is never seen and close() waits out its 10 s join (the
    reviewer's B1: 10.0 s measured), leaving the pool's workers behind."""
    import time

    r = Renderer(2)
    assert r._proc is not None
    holder = os.fork()  # like a run forked from this process: inherits the parent's pipe end
    if holder == 0:
        time.sleep(8)
        os._exit(0)
    try:
        calls = [r.submit(sleep_then, i) for i in range(6)]
        assert calls
        time.sleep(0.5)  # the first two are being drawn
        t0 = time.monotonic()
        r.close(cancel=True)
        took = time.monotonic() - t0
    finally:
        os.kill(holder, 9)
        os.waitpid(holder, 0)
    assert took < 5.0, took
