"""The results store: no valid record is ever lost, bad lines are skipped and counted, one writer."""

from __future__ import annotations

import errno
import json
import multiprocessing as mp
import os

import pytest

from pkmbench.errors import ConfigError, PkmbenchError
from pkmbench.data.store import ResultsStore, StoreError, record_problem


def _rec(i, **over):
    """A minimal well-typed format-2 record."""
    rec = {"run_id": f"r{i:03d}", "instance": "toy", "problem": "toy", "params": {}, "solver": "s",
           "options": {}, "run_index": i, "master_seed": 0, "budget": 10, "x": [0.5, -1.0],
           "fun": 1.0 + i, "feasible": True, "violation": 0.0, "nfev": 10, "nit": 2, "status": "ok",
           "stop_reason": "budget", "message": "", "traceback": "", "trace": [[1, 3.0], [4, 1.0 + i]],
           "diagnostics": {}}
    rec.update(over)
    return rec


def _line(rec):
    return (json.dumps(rec) + "\n").encode()


def _ids(store):
    return sorted(r["run_id"] for r in store.records())


def _side_files(path):
    return sorted(p for p in path.iterdir() if p.name.startswith("runs.jsonl.torn-"))


def test_append_after_a_torn_line_keeps_every_record_and_the_torn_bytes(tmp_path):
    store = ResultsStore(tmp_path)
    torn = _line(_rec(2))[:37]  # a kill in the middle of writing run 2
    store.runs_path.write_bytes(_line(_rec(0)) + _line(_rec(1)) + torn)
    store.append(_rec(3))
    assert _ids(store) == ["r000", "r001", "r003"]
    data = store.runs_path.read_bytes()
    assert data.endswith(b"\n") and all(json.loads(line) for line in data.splitlines())
    (side,) = _side_files(tmp_path)
    assert side.read_bytes() == torn


def test_a_valid_last_line_without_newline_gets_one_and_both_records_are_kept(tmp_path):
    store = ResultsStore(tmp_path)
    store.runs_path.write_bytes(_line(_rec(0)) + _line(_rec(1))[:-1])
    store.append(_rec(2))
    assert _ids(store) == ["r000", "r001", "r002"]
    assert len(store.runs_path.read_bytes().splitlines()) == 3
    assert _side_files(tmp_path) == []


def test_a_record_glued_to_a_torn_line_by_an_older_version_is_recovered(tmp_path):
    store = ResultsStore(tmp_path)
    glued = _line(_rec(1))[:30] + _line(_rec(2))  # what the old append wrote after a torn line
    store.runs_path.write_bytes(_line(_rec(0)) + glued + _line(_rec(3)))
    assert _ids(store) == ["r000", "r002", "r003"]
    assert store.skipped == {"undecodable": 1, "ill-typed": 0}
    # the same at the end of the file: append keeps the glued record, sets the torn bytes aside
    store.runs_path.write_bytes(_line(_rec(0)) + glued[:-1])
    store.append(_rec(4))
    assert _ids(store) == ["r000", "r002", "r004"]
    assert _side_files(tmp_path)[0].read_bytes() == glued[:-1]


def test_garbage_and_non_utf8_lines_are_skipped_and_counted(tmp_path):
    store = ResultsStore(tmp_path)
    latin1 = json.dumps(_rec(9, message="caf\u00e9"), ensure_ascii=False).encode("latin-1") + b"\n"  # 0xe9
    store.runs_path.write_bytes(_line(_rec(0)) + b"!!garbage\n" + latin1 + b"\n" + _line(_rec(1)))
    records, notes = store.read()
    assert sorted(r["run_id"] for r in records) == ["r000", "r001"]
    assert store.skipped == {"undecodable": 2, "ill-typed": 0}
    assert notes == ["line 2: undecodable (JSONDecodeError)", "line 3: undecodable (UnicodeDecodeError)"]
    assert store.skipped_summary() == f"2 lines of {store.runs_path} skipped (2 undecodable)"


BAD = {
    "run_id": 7, "solver": None, "params": [], "options": "a=1", "status": 0, "nfev": "10",
    "trace": [[1, "x"]], "fun": "1.0", "x": "0.5", "run_index": 1.5,
}


@pytest.mark.parametrize("key", sorted(BAD))
def test_an_ill_typed_record_is_skipped_and_named(tmp_path, key):
    store = ResultsStore(tmp_path)
    store.runs_path.write_bytes(_line(_rec(0)) + _line(_rec(1, **{key: BAD[key]})))
    records, notes = store.read()
    assert [r["run_id"] for r in records] == ["r000"]
    assert store.skipped == {"undecodable": 0, "ill-typed": 1}
    assert notes[0].startswith("line 2: ill-typed record (" + key)


def test_boolean_counts_are_ill_typed_but_format1_records_with_seed_are_read():
    assert record_problem(_rec(0, nfev=True)) == "nfev is not an integer"
    old = _rec(0)
    old["seed"] = old.pop("run_index")
    assert record_problem(old) is None
    assert record_problem(_rec(0, fun=None, x=None, trace=[])) is None
    assert record_problem([1, 2]) == "not a JSON object but list"


def test_the_latest_record_of_a_run_wins(tmp_path):
    store = ResultsStore(tmp_path)
    store.append(_rec(0, status="failed"))
    store.append(_rec(0, status="ok"))
    assert [r["status"] for r in store.records()] == ["ok"]


def test_every_record_appended_is_storable_strict_json(tmp_path):
    import numpy as np

    store = ResultsStore(tmp_path)
    store.append(_rec(0, fun=float("nan"), x=np.array([np.inf, 2.0]), nfev=np.int64(10)))
    store.append(_rec(1, diagnostics={"handle": object()}))
    store.append({"run_id": "r002", "problem": "toy", "solver": "s", "loop": None, "x": {1, 2}})
    lines = store.runs_path.read_text().splitlines()
    assert [json.loads(line)["run_id"] for line in lines] == ["r000", "r001", "r002"]
    first = json.loads(lines[0])
    assert first["fun"] is None and first["x"] == [None, 2.0] and first["nfev"] == 10
    for line in lines[1:]:
        rec = json.loads(line)
        assert rec["status"] == "failed" and rec["stop_reason"] == "failed"
        assert rec["message"].startswith("the run's record could not be stored as JSON (TypeError")
    assert json.loads(lines[1])["params"] == {}  # the identity keys that serialize are kept
    assert ResultsStore(tmp_path).records()[1]["run_id"] == "r001"


def _failing_write(monkeypatch, err, after_bytes=20):
    """Make os.write write ``after_bytes`` of a large write, then fail with ``err``."""
    real = os.write

    def write(fd, data):
        if len(data) > after_bytes:
            real(fd, bytes(data[:after_bytes]))
            raise OSError(err, os.strerror(err))
        return real(fd, data)

    monkeypatch.setattr(os, "write", write)


@pytest.mark.parametrize("err, words", [(errno.ENOSPC, "the disk is full"),
                                        (errno.EROFS, "the file system is read-only"),
                                        (errno.EIO, os.strerror(errno.EIO))])
def test_a_disk_error_is_one_line_saying_what_was_kept_and_loses_nothing(tmp_path, monkeypatch, err, words):
    store = ResultsStore(tmp_path)
    store.append(_rec(0))
    store.append(_rec(1))
    before = store.runs_path.read_bytes()
    with monkeypatch.context() as m:
        _failing_write(m, err)
        with pytest.raises(StoreError) as info:
            store.append(_rec(2))
    assert str(info.value) == (f"could not store a run in {store.runs_path}: {words}; "
                               f"2 runs are stored in {tmp_path}")
    assert isinstance(info.value, PkmbenchError)
    assert store.runs_path.read_bytes() == before  # the partial line was cut off again
    store.append(_rec(3))  # disk freed: go on
    assert _ids(store) == ["r000", "r001", "r003"]


def test_a_failing_fsync_is_a_store_error_too(tmp_path, monkeypatch):
    store = ResultsStore(tmp_path)
    store.append(_rec(0))

    def fsync(fd):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(StoreError, match="Input/output error; 1 runs are stored in"):
        store.append(_rec(1))


def _prepare_many(path, worker, n):
    store = ResultsStore(path)
    for i in range(n):
        store.prepare({"command": f"worker {worker} call {i}"})


@pytest.mark.slow
def test_concurrent_prepares_keep_every_invocation(tmp_path):
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_prepare_many, args=(tmp_path, w, 5)) for w in range(12)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert [p.exitcode for p in procs] == [0] * 12
    manifest = ResultsStore(tmp_path).manifest()
    got = sorted(inv["command"] for inv in manifest["invocations"])
    assert got == sorted(f"worker {w} call {i}" for w in range(12) for i in range(5))
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp") or "probe" in p.name]
    assert leftovers == []


@pytest.mark.parametrize("content, why", [
    (b'{"format": "pkmbench-results/1", "invocations": [', "not valid JSON"),
    (b'{"format": "pkmbench-results/1"}', "its invocations list is missing or not a list"),
    (b'{"invocations": {"a": 1}}', "its invocations list is missing or not a list"),
    (b'[1, 2]', "not a JSON object"),
    (b'{"invocations": ["caf\xe9"]}', "not UTF-8"),
])
def test_a_corrupt_manifest_is_kept_aside_and_reported(tmp_path, content, why):
    store = ResultsStore(tmp_path)
    store.manifest_path.write_bytes(content)
    notice = store.prepare({"command": "pkmbench run"})
    (aside,) = [p for p in tmp_path.iterdir() if p.name.startswith("manifest.corrupt-")]
    assert aside.read_bytes() == content
    assert notice.startswith(f"{store.manifest_path} was corrupt ({why}")
    assert notice.endswith(f"kept as {aside.name}, a new one was started")
    assert [inv["command"] for inv in store.manifest()["invocations"]] == ["pkmbench run"]
    assert store.prepare({"command": "again"}) is None
    assert len(store.manifest()["invocations"]) == 2


def _hold_lock(path, ready, release, done_marker):
    store = ResultsStore(path)
    with store.lock():
        ready.set()
        release.wait(30)
        done_marker.write_text("released")


def test_a_second_holder_of_the_lock_is_refused_or_waits(tmp_path):
    ctx = mp.get_context("fork")
    ready, release = ctx.Event(), ctx.Event()
    marker = tmp_path / "first-done"
    holder = ctx.Process(target=_hold_lock, args=(tmp_path, ready, release, marker))
    holder.start()
    try:
        assert ready.wait(30)
        store = ResultsStore(tmp_path)
        with pytest.raises(ConfigError) as info:
            with store.lock(wait=False):
                pass
        assert str(info.value) == (f"{tmp_path} is in use by another pkmbench run (pid {holder.pid}); "
                                   "use --wait to wait")
        messages = []

        def on_wait(msg):
            messages.append(msg)
            release.set()  # let the first run finish only once we are waiting

        with store.lock(wait=True, on_wait=on_wait):
            assert marker.read_text() == "released"  # we got the lock after the first run ended
            assert (tmp_path / ".lock").read_text().strip() == str(os.getpid())
        assert messages == [f"waiting for the pkmbench run (pid {holder.pid}) that uses {tmp_path} to finish"]
    finally:
        release.set()
        holder.join(30)


def test_prepare_and_append_work_while_this_process_holds_the_lock(tmp_path):
    store = ResultsStore(tmp_path / "new")
    with store.lock():
        assert store.prepare({"command": "x"}) is None
        store.append(_rec(0))
    with store.lock():  # released at the end of the block
        pass
    assert _ids(store) == ["r000"]


def test_an_unwritable_directory_is_one_config_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ConfigError, match="is not writable"):
        ResultsStore(blocker / "sub").prepare({})
    with pytest.raises(ConfigError, match="is not writable"):
        with ResultsStore(blocker / "sub").lock():
            pass


# -- issue 20, points 8 and 9: the file itself, foreign numbers, duplicate ids, long messages ----

def test_a_symlinked_runs_file_is_refused_and_its_target_untouched(tmp_path):
    """A runs.jsonl that is a symlink is neither appended to nor read, in one line.

    catches: the store opening runs.jsonl with a plain open (0.2 appended the record to the
    link's target outside --out and cut off the target's unterminated last line)."""
    outside = tmp_path / "elsewhere.txt"
    outside.write_bytes(b"someone else's file\nno newline at the end")
    out = tmp_path / "res"
    out.mkdir()
    (out / "runs.jsonl").symlink_to(outside)
    store = ResultsStore(out)
    with pytest.raises(StoreError, match="symbolic link") as e:
        store.append(_rec(0))
    assert "\n" not in str(e.value)
    with pytest.raises(StoreError, match="symbolic link"):
        store.read()
    assert outside.read_bytes() == b"someone else's file\nno newline at the end"


@pytest.mark.parametrize("kind", ["directory", "FIFO"])
def test_a_runs_file_that_is_not_a_regular_file_is_one_line(tmp_path, kind):
    """A directory or a FIFO in runs.jsonl's place: `StoreError` naming what it is (exit 3).

    catches: read_bytes on a directory (0.2: IsADirectoryError traceback) and a FIFO opened
    for reading without O_NONBLOCK (the benchmark would hang until a writer appears)."""
    store = ResultsStore(tmp_path)
    if kind == "directory":
        store.runs_path.mkdir()
    else:
        os.mkfifo(store.runs_path)
    for call in (store.read, lambda: store.append(_rec(0))):
        with pytest.raises(StoreError, match=f"is a {kind}, not a regular file"):
            call()


def test_the_cli_exits_3_in_one_line_for_a_directory_runs_file(tmp_path, capsys):
    """catches: a report of a directory whose runs.jsonl is a directory giving a traceback or exit 2."""
    from conftest import invoke

    (tmp_path / "runs.jsonl").mkdir()
    code, _, err = invoke(capsys, "report", str(tmp_path), "--no-plots")
    assert code == 3 and err.count("\n") == 1 and "is a directory" in err


@pytest.mark.parametrize("over, why", [
    ({"fun": float("nan")}, "fun is nan"),
    ({"fun": float("-inf")}, "fun is -inf"),
    ({"nfev": 10 ** 400}, "nfev is not a count"),
    ({"nfev": -1}, "nfev is not a count"),
    ({"trace": [[1, float("nan")]]}, "trace holds a non-finite"),
    ({"trace": [[10 ** 400, 1.0]]}, "trace holds a non-finite"),
    ({"x": [float("nan"), 0.0]}, "x holds a non-finite"),
    ({"violation": float("inf")}, "violation is not a finite"),
    ({"best_known": 10 ** 400}, "best_known is not a finite"),
])
def test_a_foreign_record_with_unusable_numbers_is_set_aside(tmp_path, over, why):
    """Hand-edited numbers (json.dumps writes NaN/Infinity, Python ints of any size) are set
    aside with a note like other ill-typed lines, and the good records stay.

    catches: 0.2 accepting fun = NaN (a whole summary row became nan) and nfev = 10**400
    (float(nfev) crashed the report)."""
    store = ResultsStore(tmp_path)
    store.runs_path.write_bytes(_line(_rec(0)) + _line(_rec(1, **over)) + _line(_rec(2)))
    recs, notes = store.read()
    assert sorted(r["run_id"] for r in recs) == ["r000", "r002"]
    assert store.skipped == {"undecodable": 0, "ill-typed": 1}
    assert len(notes) == 1 and notes[0].startswith("line 2: ill-typed") and why in notes[0]


def test_an_infinite_fun_of_an_infeasible_record_is_kept(tmp_path):
    """catches: the finiteness rule rejecting what it need not (a record saying feasible: false
    with fun = Infinity counts as +inf anyway)."""
    store = ResultsStore(tmp_path)
    store.runs_path.write_bytes(_line(_rec(0, fun=float("inf"), feasible=False)))
    assert _ids(store) == ["r000"] and store.skipped == {"undecodable": 0, "ill-typed": 0}


def _real_id(rec):
    from pkmbench.run.plan import RunSpec

    return RunSpec(rec["instance"], rec["problem"], rec["params"], rec["solver"], rec["options"],
                   rec["run_index"], rec["master_seed"], rec["budget"]).run_id


def test_duplicate_run_ids_of_different_runs_keep_the_genuine_one_in_either_order(tmp_path):
    """Two records share a run id but not an identity (a copied, hand-edited line): the one
    whose id is its identity's hash wins wherever it is, the other is set aside with a note.

    catches: 0.2's silent "last line wins" (the wrong run was reused for the planned id and its
    own run counted twice), and a rule that depends on the lines' order."""
    genuine = _rec(0)
    genuine["run_id"] = _real_id(genuine)
    copy = _rec(1, run_id=genuine["run_id"])  # run 1's numbers under run 0's id
    assert _real_id(copy) != genuine["run_id"]
    for lines in ([genuine, copy], [copy, genuine]):
        store = ResultsStore(tmp_path)
        store.runs_path.write_bytes(b"".join(_line(r) for r in lines))
        recs, notes = store.read()
        assert [(r["run_index"], r["fun"]) for r in recs] == [(0, 1.0)]
        assert store.conflicts == 1 and len(notes) == 1 and "set aside" in notes[0]
        assert "1 conflicting duplicate run ids" in store.skipped_summary()


def test_duplicate_run_ids_of_one_run_keep_the_last_line_silently(tmp_path):
    """A rerun appends a new record of the same run: the last line wins, without a note.

    catches: the conflict rule firing on ordinary reruns (a note per rerun) or keeping the first."""
    store = ResultsStore(tmp_path)
    store.runs_path.write_bytes(_line(_rec(0, status="failed")) + _line(_rec(0, fun=0.25)))
    recs, notes = store.read()
    assert [(r["status"], r["fun"]) for r in recs] == [("ok", 0.25)] and notes == []
    assert store.conflicts == 0 and store.skipped_summary() is None


def test_stored_and_read_messages_are_capped(tmp_path):
    """A solver's huge message is stored cut to MAX_MESSAGE characters, saying so; a foreign
    line holding one is cut when read.

    catches: 0.2 storing a 50 MB solver message whole (the runner caps only exception texts)."""
    from pkmbench.data.schema import MAX_MESSAGE

    store = ResultsStore(tmp_path)
    store.append(_rec(0, message="m" * (3 * MAX_MESSAGE), traceback="t" * (MAX_MESSAGE + 1)))
    [stored] = [json.loads(l) for l in store.runs_path.read_text().splitlines()]
    assert stored["message"] == "m" * MAX_MESSAGE + f" ... [{2 * MAX_MESSAGE} more characters cut]"
    assert stored["traceback"] == "t" * MAX_MESSAGE + " ... [1 more characters cut]"
    with open(store.runs_path, "ab") as fh:
        fh.write(_line(_rec(1, message="z" * (MAX_MESSAGE + 5))))
    [rec] = [r for r in store.records() if r["run_id"] == "r001"]
    assert rec["message"] == "z" * MAX_MESSAGE + " ... [5 more characters cut]"


def test_the_manifest_has_the_mode_a_plain_open_gives(tmp_path):
    """The new user's finding: manifest.json was -rw------- (tempfile.mkstemp) while every other file
    of a results directory was -rw-r--r--, so a colleague sharing the folder could not read it.
    catches: the manifest written through mkstemp's 0o600."""
    import stat

    store = ResultsStore(tmp_path / "res")
    store.prepare({"command": "pkmbench run (test)"})
    umask = os.umask(0)
    os.umask(umask)
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert stat.S_IMODE(plain.stat().st_mode) == 0o666 & ~umask
    assert stat.S_IMODE(store.manifest_path.stat().st_mode) == 0o666 & ~umask
