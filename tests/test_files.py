"""Atomic writes of reports and exports (pkmbench/data/files.py)."""

import os
import stat

import pytest

from pkmbench.data.files import atomic_open, atomic_path, atomic_write


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def test_atomic_writes_get_the_permissions_a_plain_write_gets(tmp_path, umask_022):
    """A report file written atomically is as readable as one written by ``open(path, "w")``
    under the same umask (0o644 under umask 022), for each of the three entry points.
    catches: the temporary file's mkstemp mode 0o600 carried over to the destination by
    os.replace, so summary.json, report.html and the figures become unreadable to the group
    and others (a results directory shared or served from a web server)."""
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    want = stat.S_IMODE(plain.stat().st_mode)
    assert want == 0o644  # the hand-worked value: 0o666 & ~0o022
    atomic_write(tmp_path / "a.json", "{}")
    with atomic_open(tmp_path / "b.csv", "w") as fh:
        fh.write("a,b\n")
    with atomic_path(tmp_path / "c.png") as tmp:
        tmp.write_bytes(b"png")
    for name in ("a.json", "b.csv", "c.png"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == want, name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.csv", "c.png", "plain.txt"]


def test_a_failed_atomic_write_leaves_the_old_file_and_no_temporary(tmp_path):
    """catches: the destination truncated before the new content is complete, or the
    temporary file left behind when the writer raises."""
    dest = tmp_path / "summary.json"
    dest.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_open(dest, "w") as fh:
            fh.write("new, half")
            raise RuntimeError("disk full")
    assert dest.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
