"""The results directory: a manifest and one JSON line per finished run.

Guarantees, whatever a kill, a full disk or a second pkmbench process does:

* `ResultsStore.append` never loses a stored record. Before it writes, it repairs the
  file's tail: a valid last line without its newline gets one, undecodable trailing
  bytes (a line torn by a kill or a full disk) are moved to ``runs.jsonl.torn-<time>``
  and cut off. Every record it is given becomes a storable line (a record that cannot
  be serialized becomes a minimal failed record saying so).
* Readers skip undecodable and ill-typed lines and count them (`ResultsStore.skipped`).
* `ResultsStore.lock` is an advisory ``flock`` on ``DIR/.lock`` held for a whole run, so
  one writer at a time uses a directory.
* The manifest is replaced atomically under its own lock, so concurrent starts keep
  every invocation; a corrupt manifest is kept aside, never silently replaced.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import math
import platform
import stat
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

from ..errors import ConfigError, StoreError
from .files import atomic_write
from .schema import MAX_MESSAGE, RUN_IDENTITY, canonical, json_safe, run_id, short_text

__all__ = ["ResultsStore", "StoreError", "machine_info", "record_problem"]

RUNS_FILE = "runs.jsonl"
MANIFEST_FILE = "manifest.json"
LOCK_FILE = ".lock"
MANIFEST_LOCK_FILE = ".manifest.lock"
MANIFEST_FORMAT = "pkmbench-results/1"
_PACKAGES = ("pkmbench", "numpy", "scipy", "pymoo", "pyswarms", "nevergrad", "matplotlib",
             "click", "dask", "distributed")
# the keys a failed-for-storage record keeps from the original, when they serialize
_IDENTITY_KEYS = ("run_id", "instance", "problem", "params", "solver", "options", "run_index", "seed",
                  "master_seed", "budget")


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict[str, Any]:
    """Versions and machine facts recorded in every manifest."""
    versions = {}
    for pkg in _PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu": _cpu_name(),
        "cpu_count": os.cpu_count(),
        "packages": versions,
    }


def _stamp() -> str:
    """A file-name-safe UTC time stamp, unique per process and microsecond."""
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ") + f"-{os.getpid()}"


# -- record validation -------------------------------------------------------

def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


#: the largest count (nfev, nit, budget, a trace's evaluation number) a record may hold: every
#: count up to it is a float exactly, so no reader's ``float(nfev)`` overflows or rounds
MAX_COUNT = 2 ** 53


def _is_count(v: Any) -> bool:
    return _is_int(v) and 0 <= v <= MAX_COUNT


def _is_finite(v: Any) -> bool:
    """A number whose float is finite (NaN, infinities and ints beyond float range are not)."""
    if not _is_number(v):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def record_problem(rec: Any) -> str | None:
    """Why ``rec`` cannot be used by the reports, or None when its keys are well typed.

    Checks the keys that tables, statistics and resume read: ``run_id``, ``problem``,
    ``solver`` and ``status`` strings; ``params`` and ``options`` dicts; ``nfev`` an
    integer; ``trace`` a list of ``[number, number]``; ``fun`` a number or null; ``x`` a
    list of numbers (or nulls) or null; ``run_index`` (format 2) or ``seed`` (format 1)
    an integer.

    And the numbers must be usable: ``nfev`` (and ``nit``, ``budget`` when given) a count in
    [0, `MAX_COUNT`]; every number of ``trace``, ``x``, ``violation``, ``best_known`` and the
    times finite; ``fun`` finite, except that a record saying ``feasible: false`` may carry an
    infinite one (it counts as +inf all the same). pkmbench itself writes non-finite values
    as null, so such a number comes from a foreign or hand-edited line.
    """
    if not isinstance(rec, dict):
        return f"not a JSON object but {type(rec).__name__}"
    for key in ("run_id", "problem", "solver", "status"):
        if not isinstance(rec.get(key), str):
            return f"{key} is not a string"
    for key in ("params", "options"):
        if not isinstance(rec.get(key), dict):
            return f"{key} is not an object"
    index = rec.get("run_index", rec.get("seed"))
    if not _is_int(index):
        return "run_index (or seed) is not an integer"
    if abs(index) > MAX_COUNT:
        return "run_index (or seed) is not an integer in float range"
    if not _is_int(rec.get("nfev")):
        return "nfev is not an integer"
    if not _is_count(rec["nfev"]):
        return f"nfev is not a count in [0, 2**53] (a {len(str(rec['nfev']))}-digit number)"
    for key in ("nit", "budget"):
        v = rec.get(key)
        if v is not None and _is_int(v) and not _is_count(v):
            return f"{key} is not a count in [0, 2**53]"
    trace = rec.get("trace")
    if not isinstance(trace, list) or not all(
        isinstance(p, list) and len(p) == 2 and _is_number(p[0]) and _is_number(p[1]) for p in trace
    ):
        return "trace is not a list of [nfev, f] pairs"
    if not all(_is_finite(p[0]) and 0 <= p[0] <= MAX_COUNT and _is_finite(p[1]) for p in trace):
        return "trace holds a non-finite value or an evaluation count beyond 2**53"
    fun = rec.get("fun")
    if fun is not None and not _is_number(fun):
        return "fun is neither a number nor null"
    if fun is not None and not _is_finite(fun) and not (
            rec.get("feasible") is False and isinstance(fun, float) and math.isinf(fun)):
        return f"fun is {fun!r:.20}, not a finite number, in a record not saying feasible: false"
    x = rec.get("x")
    if x is not None and not (isinstance(x, list) and all(v is None or _is_number(v) for v in x)):
        return "x is neither a list of numbers nor null"
    if x is not None and not all(v is None or _is_finite(v) for v in x):
        return "x holds a non-finite number"
    for key in ("violation", "best_known", "wall_s", "cpu_s", "objective_s"):
        v = rec.get(key)
        if v is not None and _is_number(v) and not _is_finite(v):
            return f"{key} is not a finite number"
    return None


def _identity(rec: dict[str, Any]) -> str:
    """What a record says it is a run of (its run id aside), as canonical JSON."""
    d = {k: rec.get(k) for k in RUN_IDENTITY}
    d["run_index"] = rec.get("run_index", rec.get("seed"))
    try:
        return canonical(json_safe(d))
    except (TypeError, ValueError):
        return repr(sorted(d.items(), key=str))


def identity_matches(rec: dict[str, Any]) -> bool:
    """Whether ``rec``'s run id is the hash of its identity, as `RunSpec.run_id` computes it."""
    d = dict(rec, run_index=rec.get("run_index", rec.get("seed")))
    try:
        return run_id(d) == rec.get("run_id")
    except (TypeError, ValueError):
        return False


def _capped(rec: dict[str, Any]) -> dict[str, Any]:
    """``rec`` with its ``message`` and ``traceback`` cut to `MAX_MESSAGE` characters (`short_text`)."""
    long = [k for k in ("message", "traceback") if isinstance(rec.get(k), str) and len(rec[k]) > MAX_MESSAGE]
    if not long:
        return rec
    rec = dict(rec)
    for k in long:
        rec[k] = short_text(rec[k])
    return rec




def _serialize(record: dict[str, Any]) -> bytes:
    """One line of strict JSON; a record that cannot be serialized becomes a failed record saying so."""
    record = _capped(record)  # a solver's 50 MB message is stored cut, saying so
    try:
        return (json.dumps(json_safe(record, strict=True), allow_nan=False, separators=(",", ":")) + "\n").encode()
    except (TypeError, ValueError, RecursionError) as e:
        why = f"{type(e).__name__}: {e}"
    minimal: dict[str, Any] = {}
    for key in _IDENTITY_KEYS:
        if key in record:
            try:
                json.dumps(json_safe(record[key], strict=True), allow_nan=False)
            except (TypeError, ValueError, RecursionError):
                continue
            minimal[key] = json_safe(record[key], strict=True)
    minimal.update(x=None, fun=None, feasible=False, violation=None, nfev=0, nit=None, wall_s=0.0,
                   cpu_s=0.0, objective_s=0.0, status="failed", stop_reason="failed",
                   message=f"the run's record could not be stored as JSON ({why[:300]})",
                   traceback="", trace=[], diagnostics={})
    minimal.setdefault("run_id", "unknown")
    return (json.dumps(minimal, allow_nan=False, separators=(",", ":")) + "\n").encode()


_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def _open_regular(path: Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` of a regular file that is not a symbolic link; `StoreError` in one line otherwise.

    ``O_NOFOLLOW`` refuses a symlink in ``path``'s last part (records would go to its target,
    outside the results directory); ``O_NONBLOCK`` lets a FIFO open without waiting, and the
    ``fstat`` then refuses anything but a regular file. `FileNotFoundError` passes through.
    """
    try:
        fd = os.open(path, flags | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, mode)
    except FileNotFoundError:
        raise
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise StoreError(f"{path} is a symbolic link; pkmbench does not follow it (records would "
                             "be written outside the results directory): replace it by a regular "
                             "file") from None
        if e.errno == errno.EISDIR:
            raise StoreError(f"{path} is a directory, not a regular file; move it away") from None
        raise
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        kind = next((k for test, k in _KINDS if test(st.st_mode)), "not a regular file")
        raise StoreError(f"{path} is {kind}, not a regular file; move it away")
    os.set_blocking(fd, True)
    return fd


def _read_regular(path: Path) -> bytes:
    """The bytes of the regular file ``path``, never following a symlink (see `_open_regular`)."""
    fd = _open_regular(path, os.O_RDONLY)
    try:
        chunks = []
        while True:
            b = os.read(fd, 1 << 20)
            if not b:
                return b"".join(chunks)
            chunks.append(b)
    finally:
        os.close(fd)


def _salvage(raw: bytes) -> bytes | None:
    """The whole record at the end of an undecodable line, if one follows the torn bytes.

    Older pkmbench versions appended straight after a torn line, gluing the next
    record onto it; that record is still recoverable.
    """
    pos = raw.rfind(b'{"run_id"')
    if pos > 0 and _valid_line(raw[pos:]):
        return raw[pos:]
    return None


def _valid_line(raw: bytes) -> bool:
    try:
        return isinstance(json.loads(raw.decode("utf-8")), dict)
    except (UnicodeDecodeError, ValueError):
        return False


class ResultsStore:
    """A results directory.

    ``runs.jsonl`` gets one line per finished run, flushed and fsynced as it is
    written, so a killed benchmark loses only the runs in flight. ``manifest.json``
    records the machine and each invocation.

    Attributes
    ----------
    skipped : dict of str to int
        After a read: how many lines were ``"undecodable"`` (torn, garbage, not UTF-8)
        and how many ``"ill-typed"`` (valid JSON whose keys the reports cannot use).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.skipped: dict[str, int] = {"undecodable": 0, "ill-typed": 0}
        #: after a read: how many records lost to another record of their run id (see `read`)
        self.conflicts = 0

    @property
    def runs_path(self) -> Path:
        return self.path / RUNS_FILE

    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST_FILE

    def exists(self) -> bool:
        return self.runs_path.exists() or self.manifest_path.exists()

    # -- locking -------------------------------------------------------------
    @contextmanager
    def lock(self, wait: bool = False,
             on_wait: Callable[[str], None] | None = None) -> Iterator[None]:
        """Hold the directory's run lock (``flock`` on ``DIR/.lock``) for the ``with`` block.

        Parameters
        ----------
        wait : bool
            When another process holds the lock: False refuses with a `ConfigError`
            naming its pid; True waits until it is released.
        on_wait : callable, optional
            Called once with a one-line message before waiting (default: print to stderr).

        The lock is released when the block ends or the process dies; the file stays.
        """
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as e:
            raise ConfigError(f"--out {str(self.path)!r} is not writable: {e.strerror or e}") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
                if not wait:
                    raise ConfigError(f"{self.path} is in use by another pkmbench run (pid {holder}); "
                                      "use --wait to wait") from None
                msg = f"waiting for the pkmbench run (pid {holder}) that uses {self.path} to finish"
                (on_wait or (lambda m: print(m, file=sys.stderr, flush=True)))(msg)
                fcntl.flock(fd, fcntl.LOCK_EX)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            yield
        finally:
            os.close(fd)  # releases the flock

    @contextmanager
    def _manifest_lock(self) -> Iterator[None]:
        # a separate file: flock on DIR/.lock from a second descriptor of the same process
        # (a run holding its lock, then preparing) would deadlock
        fd = os.open(self.path / MANIFEST_LOCK_FILE, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)

    # -- manifest ------------------------------------------------------------
    def prepare(self, invocation: dict[str, Any]) -> str | None:
        """Create the directory (checking it is writable) and record this invocation.

        Returns
        -------
        str or None
            A one-line notice when an existing manifest was corrupt and has been moved
            aside (to ``manifest.corrupt-<time>.json``); None otherwise.
        """
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".pkmbench-probe-", dir=self.path)
            os.close(fd)
            os.unlink(probe)
            with self._manifest_lock():
                manifest, notice = self._load_or_set_aside()
                manifest["invocations"].append(
                    {"start_time": datetime.now(timezone.utc).isoformat(timespec="seconds"), **invocation}
                )
                self._write_atomic(self.manifest_path, json.dumps(manifest, indent=2) + "\n")
        except OSError as e:
            raise ConfigError(f"--out {str(self.path)!r} is not writable: {e.strerror or e}") from None
        return notice

    def _load_or_set_aside(self) -> tuple[dict[str, Any], str | None]:
        def fresh() -> dict[str, Any]:
            return {"format": MANIFEST_FORMAT, **machine_info(), "invocations": []}

        try:
            text = _read_regular(self.manifest_path).decode("utf-8")
        except FileNotFoundError:
            return fresh(), None
        except StoreError as e:  # a symlink, a directory, a FIFO: set aside like a corrupt one
            why = str(e).split(";")[0].replace(str(self.manifest_path) + " ", "")
        except UnicodeDecodeError:
            why = "not UTF-8"
        else:
            try:
                manifest = json.loads(text)
                why = None
            except ValueError as e:
                why = f"not valid JSON ({e})"
            if why is None:
                if not isinstance(manifest, dict):
                    why = "not a JSON object"
                elif not isinstance(manifest.get("invocations"), list):
                    why = "its invocations list is missing or not a list"
                else:
                    return manifest, None
        aside = self.path / f"manifest.corrupt-{_stamp()}.json"
        os.replace(self.manifest_path, aside)
        return fresh(), (f"{self.manifest_path} was corrupt ({why}); kept as {aside.name}, "
                         "a new one was started")

    def _write_atomic(self, dest: Path, text: str) -> None:
        # files.atomic_write: the mode a plain open() gives (tempfile.mkstemp's 0o600 made
        # manifest.json readable by its owner alone, unlike every other file of the directory)
        atomic_write(dest, text)
        self._fsync_dir()

    def _fsync_dir(self) -> None:
        try:
            dfd = os.open(self.path, os.O_RDONLY)
        except OSError:
            return
        try:
            os.fsync(dfd)
        except OSError:
            pass
        finally:
            os.close(dfd)

    def manifest(self) -> dict[str, Any]:
        """The manifest, or ``{}`` when it is missing or unreadable (readers never fail on it)."""
        try:
            m = json.loads(_read_regular(self.manifest_path).decode("utf-8"))
        except (OSError, ValueError, StoreError):
            return {}
        return m if isinstance(m, dict) else {}

    # -- runs ----------------------------------------------------------------
    def append(self, record: dict[str, Any]) -> None:
        """Store one run record durably (written, flushed and fsynced before returning).

        Raises
        ------
        StoreError
            When the disk refuses the write (full, read-only, I/O error); the message
            says how many runs are stored. The file is left as it was before the call.
        """
        line = _serialize(record)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = _open_regular(self.runs_path, os.O_RDWR | os.O_CREAT | os.O_APPEND)
        except OSError as e:
            raise self._store_error(e) from None
        try:
            size = self._repair_tail(fd)
            try:
                _write_all(fd, line)
                os.fsync(fd)
            except OSError as e:
                try:  # leave no partial line behind
                    os.ftruncate(fd, size)
                except OSError:
                    pass
                raise self._store_error(e) from None
        except OSError as e:  # from the repair
            raise self._store_error(e) from None
        finally:
            os.close(fd)

    def _repair_tail(self, fd: int) -> int:
        """Make the file end in a newline without losing a valid line; return its new size."""
        size = os.fstat(fd).st_size
        if size == 0 or os.pread(fd, 1, size - 1) == b"\n":
            return size
        start = size
        chunk = 1 << 16
        while start > 0:  # find the last newline, reading backwards
            lo = max(0, start - chunk)
            pos = os.pread(fd, start - lo, lo).rfind(b"\n")
            if pos >= 0:
                start = lo + pos + 1
                break
            start = lo
        tail = os.pread(fd, size - start, start)
        if _valid_line(tail):
            _write_all(fd, b"\n")
            os.fsync(fd)
            return size + 1
        side = self.path / f"{RUNS_FILE}.torn-{_stamp()}"
        sfd = os.open(side, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        try:  # the whole tail, before anything is cut
            _write_all(sfd, tail)
            os.fsync(sfd)
        finally:
            os.close(sfd)
        os.ftruncate(fd, start)
        kept = _salvage(tail)
        if kept is not None:  # a whole record glued after the torn bytes
            _write_all(fd, kept + b"\n")
        os.fsync(fd)
        return os.fstat(fd).st_size

    def _store_error(self, e: OSError) -> StoreError:
        try:
            n = len(self.records())
        except (OSError, StoreError):
            n = None
        kept = f"{n} runs are stored in {self.path}" if n is not None else f"see {self.path}"
        what = e.strerror or str(e)
        if e.errno == errno.ENOSPC:
            what = "the disk is full"
        elif e.errno == errno.EROFS:
            what = "the file system is read-only"
        return StoreError(f"could not store a run in {self.runs_path}: {what}; {kept}")

    def _read_bytes(self) -> bytes:
        return _read_regular(self.runs_path)

    def read(self) -> tuple[list[dict[str, Any]], list[str]]:
        """All usable records (one per run id) and one note per skipped line.

        Never raises for the file's content: undecodable lines (torn, garbage, not
        UTF-8) and ill-typed records are skipped and described (``"line 7: ..."``).
        Raises `StoreError` (one line) when ``runs.jsonl`` is a symbolic link, a directory,
        a FIFO or anything but a regular file.

        Several records of one run id: when they say they are runs of the same thing
        (problem, parameters, solver, options, run index, master seed, budget), the last line
        wins (a rerun appends its record). When they disagree, the record is foreign or
        hand-edited: the one whose run id is the hash of its own identity wins (the last such
        line when several are), or the last line when none is; every other is set aside with
        a note and counted in `conflicts`. Messages and tracebacks longer than `MAX_MESSAGE`
        are cut (`short_text`).
        """
        self.skipped = {"undecodable": 0, "ill-typed": 0}
        self.conflicts = 0
        try:
            data = self._read_bytes()
        except FileNotFoundError:
            return [], []
        except OSError as e:
            raise StoreError(f"could not read {self.runs_path}: {e.strerror or e}") from None
        by_id: dict[str, dict[str, Any]] = {}
        line_of: dict[str, int] = {}
        notes: list[str] = []
        for i, raw in enumerate(data.split(b"\n"), 1):
            if not raw.strip():
                continue
            try:
                rec = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, ValueError) as e:
                self.skipped["undecodable"] += 1
                notes.append(f"line {i}: undecodable ({type(e).__name__})")
                kept = _salvage(raw)
                if kept is None:
                    continue
                notes[-1] += "; the whole record glued after the torn bytes is kept"
                rec = json.loads(kept.decode("utf-8"))
            why = record_problem(rec)
            if why is not None:
                self.skipped["ill-typed"] += 1
                notes.append(f"line {i}: ill-typed record ({why})")
                continue
            rid = rec["run_id"]
            old = by_id.get(rid)
            if old is not None and _identity(old) != _identity(rec):
                keep_old = identity_matches(old) and not identity_matches(rec)
                self.conflicts += 1
                lost, won = (i, line_of[rid]) if keep_old else (line_of[rid], i)
                notes.append(f"line {lost}: run id {rid} is also on line {won} for another run "
                             f"(problem, parameters, solver, options, run index, seed or budget "
                             f"differ); line {won} is kept, line {lost} set aside")
                if keep_old:
                    continue
            by_id.pop(rid, None)  # a later record of the same run replaces it
            by_id[rid] = _capped(rec)
            line_of[rid] = i
        return list(by_id.values()), notes

    def records(self) -> list[dict[str, Any]]:
        """All usable stored records, the latest record of each run id winning (see `read`)."""
        return self.read()[0]

    def skipped_summary(self) -> str | None:
        """One line on the lines the last read skipped, or None when none were."""
        counts = {**self.skipped, "conflicting duplicate run ids": self.conflicts}
        n = sum(counts.values())
        if not n:
            return None
        parts = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        return f"{n} line{'s' if n != 1 else ''} of {self.runs_path} skipped ({parts})"


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]
