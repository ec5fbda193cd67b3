"""A Dask worker's run launcher: a single-threaded process that warms plugins and forks the runs.

Forking a Dask worker is unsafe (it has threads), and a run spawned fresh would import
and compile its plugins inside its own timed run. So each worker thread that executes
pkmbench runs has a launcher: a new interpreter (``subprocess``, so a daemonic worker
may start it too) with no threads, which warms the benchmark's problems and solvers
once (`warm_plugins`) and then forks each run from itself with `run_isolated`, so that
every run starts warm and isolated, with the limits, timeout and process-group kill of
the local executor. A plugin the launcher has not warmed yet (a long-lived cluster
given another benchmark) is warmed when its first run arrives, in the same launcher.

A launcher that dies (killed, or crashed by a plugin's ``warm``) is noticed when its
channel reaches end-of-file: the next run starts a new one, warmed again (a run it had
acknowledged with ``("started",)`` is a failed record, never run twice); one whose
warm-up crashes or outlasts the run's timeout is replaced by a launcher that warms
nothing. A launcher dies with the worker thread that started it (``PR_SET_PDEATHSIG``)
and, when idle, as soon as its channel closes; its runs die with it.

The channel is a socket pair carrying length-prefixed pickles; only public interfaces
of ``socket``, ``subprocess``, ``pickle`` and ``multiprocessing`` are used.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import signal
import socket
import struct
import subprocess
import sys
import threading
from multiprocessing.connection import wait
from typing import Any

from ..plan import RunSpec
from ..runner import ONE_THREAD_ENV, failed_record
from .isolation import Task, die_with_parent, run_isolated
from .local import by_name, spec_plugins, warm_plugins

__all__ = ["Launcher", "LauncherLost", "RunLauncherDied", "run_on_worker"]

_HEADER = struct.Struct("!Q")


class LauncherLost(Exception):
    """The launcher process ended (or stopped answering) before it replied."""


class RunLauncherDied(LauncherLost):
    """The launcher ended after it had started a run (which is then a failed record, not rerun)."""


class _Channel:
    """Length-prefixed pickles over a stream socket."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock

    def fileno(self) -> int:
        return self.sock.fileno()

    def send(self, obj: Any) -> None:
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        self.sock.sendall(_HEADER.pack(len(data)) + data)

    def recv(self) -> Any:
        (n,) = _HEADER.unpack(self._exactly(_HEADER.size))
        return pickle.loads(self._exactly(n))

    def _exactly(self, n: int) -> bytes:
        buf = bytearray()
        while len(buf) < n:
            chunk = self.sock.recv(min(n - len(buf), 1 << 20))
            if not chunk:
                raise EOFError("the other end closed the channel")
            buf += chunk
        return bytes(buf)

    def close(self) -> None:
        self.sock.close()


# -- the launcher process --------------------------------------------------------

def main(fd: int, parent_pid: int) -> None:
    """The launcher's loop (in its own interpreter): warm, or run one spec, per message."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the worker decides
    sock = socket.socket(fileno=fd)
    # a run forked from here must not hold the channel open: the worker notices this
    # launcher's death by the channel's end-of-file
    os.register_at_fork(after_in_child=sock.close)
    ch = _Channel(sock)
    ctx = mp.get_context("fork")  # safe: this process has no other thread
    warmed: set[str] = set()
    while True:
        try:
            msg = ch.recv()
        except (EOFError, OSError):
            break
        op = msg[0]
        if op == "path":  # the worker's import path, so plugins resolve as they do there
            sys.path[:] = msg[1]
            ch.send(("ok", os.getpid()))
        elif op == "warm":
            warm_plugins(msg[1], warmed, builtin_only=False)  # this process is the disposable one
            ch.send(("ok", os.getpid()))
        elif op == "run":
            _, task, spec, timeout, memory_mb = msg
            ch.send(("started",))  # from now on the run may have evaluated: never attempted again
            ch.send(("record", run_isolated(task, spec, timeout, memory_mb, context=ctx)))
    os._exit(0)  # nothing of the plugins' to tear down or join


_START = "import sys; from pkmbench.run.executors.launcher import main; main(int(sys.argv[1]), int(sys.argv[2]))"


# -- the worker's side -------------------------------------------------------------

class Launcher:
    """A launcher process and its channel, as seen from the worker thread that started it.

    Parameters
    ----------
    cold : bool
        Never warm anything (a previous launcher's warm-up crashed or hung).
    """

    def __init__(self, cold: bool = False) -> None:
        self.cold = cold
        self.warmed: set[str] = set()  # the `by_name` keys warmed in the launcher
        mine, theirs = socket.socketpair()
        try:
            # BLAS/OpenMP pools of one thread in every library the launcher and its runs load
            env = {**os.environ, **{k: "1" for k in ONE_THREAD_ENV}}
            self.proc = subprocess.Popen([sys.executable, "-c", _START, str(theirs.fileno()), str(os.getpid())],
                                         pass_fds=[theirs.fileno()], stdin=subprocess.DEVNULL, env=env)
        except BaseException:
            mine.close()
            raise
        finally:
            theirs.close()
        self.ch = _Channel(mine)
        try:
            self.call(("path", list(sys.path)))
        except LauncherLost:
            self.close()
            raise

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def call(self, msg: tuple[Any, ...], timeout: float | None = None) -> Any:
        """Send ``msg`` and return the reply; `LauncherLost` if the launcher ends or exceeds ``timeout``."""
        try:
            self.ch.send(msg)
        except (EOFError, OSError) as e:
            raise LauncherLost(f"{type(e).__name__}: {e}") from None
        return self.reply(timeout)

    def reply(self, timeout: float | None = None) -> Any:
        """The launcher's next message; `LauncherLost` if it ends first or exceeds ``timeout``."""
        try:
            if not wait([self.ch], timeout):
                raise LauncherLost(f"no answer within {timeout:g} s")
            return self.ch.recv()
        except (EOFError, OSError) as e:
            raise LauncherLost(f"{type(e).__name__}: {e}") from None

    def warm(self, plugins: dict[str, list[Any]], timeout: float | None = None) -> None:
        """Warm the plugins (`by_name` entries) the launcher has not warmed yet."""
        missing = {k: p for k, p in plugins.items() if k not in self.warmed}
        if missing and not self.cold:
            self.call(("warm", list(missing.values())), timeout)
        self.warmed.update(missing)

    def run(self, task: Task, spec: RunSpec, timeout: float | None, memory_mb: int | None) -> dict[str, Any]:
        """One isolated run, forked from the launcher; its record.

        `LauncherLost` if the launcher ends before it replied ``("started",)`` (the run never
        began: it may be attempted again), `RunLauncherDied` if it ends after (the run may have
        evaluated, or killed the launcher itself: never attempted again).
        """
        started = self.call(("run", task, spec, timeout, memory_mb))
        if started != ("started",):
            raise LauncherLost(f"the launcher replied {started!r} to a run, not ('started',)")
        try:
            return self.reply()[1]
        except LauncherLost as e:
            raise RunLauncherDied(str(e)) from None

    def close(self) -> None:
        """End the launcher (and so the runs it started) and reap it."""
        self.ch.close()
        if self.alive():
            self.proc.kill()
        self.proc.wait()


_mine = threading.local()  # this worker thread's launcher


def _discard() -> None:
    old = getattr(_mine, "launcher", None)
    _mine.launcher = None
    if old is not None:
        old.close()


def _launcher(cold: bool = False) -> Launcher:
    """This thread's launcher, started when it has none or its launcher has died."""
    old = getattr(_mine, "launcher", None)
    if old is not None and old.alive() and not cold:
        return old
    _discard()
    _mine.launcher = Launcher(cold=cold)
    return _mine.launcher


def run_on_worker(task: Task, spec: RunSpec, timeout: float | None, memory_mb: int | None,
                  plugins: Any = ()) -> dict[str, Any]:
    """The Dask task: one isolated run forked from this worker thread's launcher.

    ``plugins`` (the benchmark's problems and solvers, sent with every task) and the
    spec's own are warmed in the launcher first, each plugin name once, so that no run
    times an import or a compilation. The launcher replies ``("started",)`` when it receives
    the run: a launcher lost before that reply (it died between runs) is replaced and the run
    sent once more; one lost after it is the run's failed record, never a second attempt
    (a run that kills its launcher runs once). Such a record has ``nfev`` 0: the run's
    evaluation count lives in the launcher, which is gone (a run that dies under a living
    launcher keeps its count, as under the local executor).
    """
    wanted = {**by_name(plugins), **by_name(spec_plugins(spec))}
    for attempt in (1, 2):
        try:
            la = _launcher()
        except LauncherLost as e:
            return failed_record(spec, f"the run launcher on the Dask worker could not be started: {e}")
        try:
            la.warm(wanted, timeout)
        except LauncherLost:  # a warm() crashed or hung it: runs go on from one that warms nothing
            _discard()
            try:
                la = _launcher(cold=True)
            except LauncherLost as e:
                return failed_record(spec, f"the run launcher on the Dask worker could not be started: {e}")
        try:
            return la.run(task, spec, timeout, memory_mb)
        except RunLauncherDied as e:  # the run had started: it is not made again
            _discard()
            return failed_record(spec, f"the run launcher on the Dask worker died during the run ({e}); "
                                       "not retried")
        except LauncherLost as e:  # before the run started: once more, from a new launcher
            _discard()
            if attempt == 2:
                return failed_record(spec, f"the run launcher on the Dask worker was lost twice before "
                                           f"the run started ({e})")
    raise AssertionError("unreachable")
