"""What the console script sets up before numpy is imported (nothing heavy imported here): the
environment variables that size the BLAS and OpenMP thread pools, and a first SIGINT/SIGTERM flag."""

from __future__ import annotations

#: set to "1" for every run (its numbers must not depend on a pool's size), and by the console
#: script before numpy is imported: OpenBLAS reads them when it loads, and a pool of more than one
#: thread is re-created in every forked run, where its idle workers spin (measured: a short
#: isolated run took about 2.5 times as long)
ONE_THREAD_ENV: tuple[str, ...] = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                   "BLIS_NUM_THREADS")


# -- the console script's first signal handling (before anything heavy is imported) -----------

#: the line of a command interrupted before it started anything (`pkmbench.run.benchmark.interrupted_line`
#: prints the same when no benchmark of this command is known)
NOTHING_STARTED_LINE = "interrupted before any run started; nothing was stored"


class _EarlySignals:
    """SIGINT / SIGTERM received while only `pkmbench._entry`'s handler was installed."""

    pending: int | None = None
    installed: bool = False


_early = _EarlySignals()


def _early_handler(signum: int, frame: object) -> None:
    # only a flag: raising here could land in an import's weakref or gc callback, where Python
    # prints the exception ("Exception ignored in ...") and drops it
    import signal

    if _early.pending is None or signum == signal.SIGTERM:
        _early.pending = signum


def install_early_signals() -> None:
    """Have SIGINT and SIGTERM set a flag from now on (`take_early_signal`), as the console
    script's first step: a signal during the imports, before `pkmbench.run.executors.hooks.
    honour_signals` installs the real handler, is handed over to it, never lost. A signal this
    process was started ignoring (SIGINT in a shell's background job) stays ignored."""
    import signal

    for s in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _early_handler)
    _early.installed = True


def take_early_signal() -> int | None:
    """The signal received by the early handler and not taken yet (SIGTERM over SIGINT), or None;
    the flag is cleared. `honour_signals` takes it when it starts; the console script looks
    again at the end (a signal after the command's own handling ended)."""
    s, _early.pending = _early.pending, None
    return s


def give_early_signal(signum: int) -> None:
    """Hand a signal received by `honour_signals`' handler back to the early flag, as that handler
    is removed (it was not cleared: the console script's exit honours it). Only where the early
    handler is installed (the console script; not a test calling ``main()``)."""
    if _early.installed:
        _early_handler(signum, None)  # its rule: SIGTERM over SIGINT, else the first stays
