"""Atomic file writes: a reader (or a full disk, or a kill) never sees a partial file.

Every file a report or an export writes goes through `atomic_write` (text or bytes),
`atomic_open` (a file object, e.g. for ``csv``) or `atomic_path` (a temporary path to hand
to a library that writes by name, e.g. ``fig.savefig``). Each writes to a temporary name
in the destination's directory, flushes and fsyncs it, then renames it over the
destination with `os.replace`; on any error the temporary file is removed and the
destination is left as it was (absent, or its previous content).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_write", "atomic_open", "atomic_path"]


def _unlink_quietly(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def _fsync_file(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _create_beside(dest: Path) -> tuple[int, str]:
    """A new temporary file beside ``dest``: its descriptor and path. Mode 0o666 less the umask, as ``open(dest, "w")`` would give
    the destination (``tempfile.mkstemp``'s 0o600 would become the report's mode)."""
    for _ in range(100):
        tmp = str(dest.parent / f".{dest.name[:40]}.{secrets.token_hex(4)}.tmp{dest.suffix}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
        except FileExistsError:
            continue
        return fd, tmp
    raise FileExistsError(f"no free temporary name beside {dest}")


@contextmanager
def atomic_path(dest: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside ``dest`` (same suffix) that becomes ``dest`` when the block ends.

    The suffix is kept so that a writer choosing its format by the name (matplotlib) picks
    the same format. Nothing is renamed when the block raises.
    """
    dest = Path(dest)
    fd, tmp = _create_beside(dest)
    os.close(fd)
    try:
        yield Path(tmp)
        _fsync_file(tmp)
        os.replace(tmp, dest)
    except BaseException:
        _unlink_quietly(tmp)
        raise


@contextmanager
def atomic_open(dest: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """``open(dest, mode, **kwargs)`` writing to a temporary name, renamed over ``dest`` at the end."""
    if not mode.startswith("w"):
        raise ValueError(f"atomic_open writes a whole file; mode {mode!r} is not 'w' or 'wb'")
    with atomic_path(dest) as tmp:
        with open(tmp, mode, **kwargs) as fh:
            yield fh


def atomic_write(dest: str | os.PathLike[str], data: str | bytes, encoding: str = "utf-8") -> None:
    """Write ``data`` (text in ``encoding``, or bytes) to ``dest`` atomically."""
    raw = data.encode(encoding) if isinstance(data, str) else bytes(data)
    with atomic_open(dest, "wb") as fh:
        fh.write(raw)
