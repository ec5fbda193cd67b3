"""Importing a solver's backend without what some libraries do to their importer when imported."""

from __future__ import annotations

import logging
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["quiet_imports", "scratch_cwd"]


@contextmanager
def quiet_imports() -> Iterator[None]:
    """A block whose imports leave the working directory's files and the logging set-up as they were.

    Some libraries write into the working directory or configure logging when imported (pyswarms
    writes ``report.log`` there and calls ``logging.config.dictConfig``, which drops the root
    logger's handlers, disables every existing logger and sends every INFO record of the process
    to that file). Inside the block the working directory is a new temporary one (`scratch_cwd`; ``sys.path``'s
    relative entries, ``''`` among them, are made absolute meanwhile, so that what the caller could
    import stays importable); afterwards the directory, ``sys.path``'s relative entries, the root
    logger's handlers and level, and the ``disabled`` flag of every logger are put back. The working
    directory is the process's: do not run other threads' file work in parallel with the block.
    A handler that ``dictConfig`` closed stays closed (no public API reopens it): a ``FileHandler``
    opens its file again, in append mode, at its next record, one opened with mode ``"w"`` stays
    silent; named loggers' own levels and handlers are the backend's to leave alone.
    """
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    disabled = {name: lg.disabled for name, lg in logging.Logger.manager.loggerDict.items()
                if isinstance(lg, logging.Logger)}
    before = list(sys.path)
    sys.path[:] = [os.path.abspath(p) if isinstance(p, str) and not os.path.isabs(p) else p for p in before]
    absolute = list(sys.path)
    try:
        with scratch_cwd("pkmbench-import-"):
            try:
                yield
            finally:
                for h in [h for h in root.handlers if h not in handlers]:
                    root.removeHandler(h)
                    h.close()  # before the directory goes: the backend's log file is in it
    finally:
        # the caller's entries as they were, in their places; what the block added, after them
        sys.path[:] = before + [p for p in sys.path if p not in absolute and p not in before]
        for h in handlers:  # dictConfig removed (and flushed) the caller's handlers
            if h not in root.handlers:
                root.addHandler(h)
        root.setLevel(level)
        for name, was in disabled.items():
            lg = logging.Logger.manager.loggerDict.get(name)
            if isinstance(lg, logging.Logger):
                lg.disabled = was


@contextmanager
def scratch_cwd(prefix: str = "pkmbench-") -> Iterator[str]:
    """A block run in a new temporary working directory (its path), removed afterwards, for a
    backend that writes into the working directory (pycma's loggers make ``outcmaes/``); the
    caller's directory is restored on every path. The directory is the process's: no other
    thread's file work should run in parallel with the block."""
    cwd = os.getcwd()
    tmp = tempfile.mkdtemp(prefix=prefix)
    try:
        os.chdir(tmp)
        yield tmp
    finally:
        os.chdir(cwd)
        shutil.rmtree(tmp, ignore_errors=True)
