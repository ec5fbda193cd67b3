"""The README's test command (what ``.ci/run`` runs in a clean clone), two commits side by side.

Issue 19 asks that the README's test command be no slower than in the old release, measured side
by side in one harness run. This script measures it: for each repetition and for each of the two
commits (``--baseline``, default 198c786, the old release; ``--current``, default HEAD), in an order
that alternates between repetitions (A B, then B A, ...) so that neither always runs first on a
cold cache (pip's, the OS's) or last on a busy machine, it

* makes a fresh clone in a temporary directory (``git clone -q --no-hardlinks REPO DIR && git -C
  DIR checkout -q REV``; only committed states are measured, uncommitted changes are not cloned);
* runs that commit's OWN ``DIR/.ci/run`` (the two differ: 198c786's installs ``.[test,dask]`` and
  runs pytest; today's also installs optuna, nlopt and cma, compiles the bytecode and runs
  lint-imports) with the user's environment unchanged (``.ci/run`` sets what it needs), its output
  in a log file beside the clone;
* records the wall time (``time.perf_counter`` around the subprocess), the CPU time of the whole
  process tree (the change in ``resource.getrusage(RUSAGE_CHILDREN)`` user + system: the kernel
  adds a child's times, and those of its own waited-for children, when it is waited for; ``.ci/run``
  is waited for, and it, pip and pytest wait for their children, so the whole tree is counted; a
  process that outlived its parent and was reaped by init would not be), the exit status, the load
  average before and after, and the tests passed, failed and skipped, read from pytest's last
  summary line in the log ("1428 passed, 2 skipped in 99.63s (0:01:39)");
* deletes the clone (about 1 GB with its virtual environment) unless ``--keep``; the logs stay.

It prints one line per run, then per commit the median wall and CPU seconds over the runs that
succeeded (a run with a non-zero exit is printed with the tail of its log and left out of the
medians), the tests passed, the wall seconds per test passed, and the ratios current/baseline of
the median wall, the median CPU and the wall per test (the two commits run different numbers of
tests). One run takes about 2.5 minutes on the 2-core machine, so the defaults (2 repetitions x 2
commits) take about 10 minutes; on a shared machine run it under ``nice``:

    nice -n 10 python3 benchmarks/test_command.py [--baseline 198c786] [--current HEAD]
        [--repeats 2] [--repo PATH] [--keep] [--dry-run]

Standard library only: it runs with any python3, no virtual environment needed.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import resource
import shlex
import shutil
import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

DEFAULT_COMMAND = ".ci/run"
#: one "N word" of pytest's summary ("1428 passed", "2 skipped", "1 error", "3 warnings")
COUNT = re.compile(r"(\d+) (passed|failed|skipped|deselected|xfailed|xpassed|errors?|warnings?)\b")
#: pytest's summary line, without the ``=`` padding: counts, then the duration
SUMMARY = re.compile(rf"^{COUNT.pattern}(, {COUNT.pattern})* in [\d.]+s( \(\d+:\d\d:\d\d\))?$")
ANSI = re.compile(r"\x1b\[[0-9;]*m")


@dataclass
class Run:
    label: str  # "baseline" or "current"
    rep: int
    wall: float
    cpu: float
    status: int
    counts: dict[str, int] | None  # None: no pytest summary line in the log
    load_before: str
    load_after: str
    log: Path

    @property
    def ok(self) -> bool:
        return self.status == 0


def parse_summary(text: str) -> dict[str, int] | None:
    """The counts of pytest's LAST summary line in ``text`` ("passed", "failed", "skipped", ...;
    "error"/"warning" folded into the plural), or None when there is none."""
    for line in reversed(text.splitlines()):
        line = ANSI.sub("", line).strip().strip("=").strip()
        if SUMMARY.match(line):
            counts: dict[str, int] = {}
            for n, word in COUNT.findall(line):
                word = {"error": "errors", "warning": "warnings"}.get(word, word)
                counts[word] = counts.get(word, 0) + int(n)
            return counts
    return None


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


def resolve(repo: Path, rev: str) -> tuple[str, str]:
    """The full hash of ``rev`` and its one-line description."""
    try:
        sha = git(repo, "rev-parse", "--verify", f"{rev}^{{commit}}")
    except subprocess.CalledProcessError as e:
        raise SystemExit(f"{rev}: not a commit of {repo}: {e.stderr.strip()}")
    return sha, git(repo, "log", "-1", "--format=%h %ad %s", "--date=short", sha)


def clone_commands(repo: Path, sha: str, dest: Path) -> list[list[str]]:
    return [["git", "clone", "-q", "--no-hardlinks", str(repo), str(dest)],
            ["git", "-C", str(dest), "checkout", "-q", sha]]


def argv_in(clone: Path, command: str) -> list[str]:
    """``command`` split like a shell would, a relative program path taken inside ``clone``."""
    argv = shlex.split(command)
    if "/" in argv[0] and not os.path.isabs(argv[0]):
        argv[0] = str(clone / argv[0])
    return argv


def load_average() -> str:
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)  # every waited-for descendant
    return ru.ru_utime + ru.ru_stime


def usable_cores() -> int | None:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None


def order_of(rep: int) -> list[str]:
    """A B in even repetitions, B A in odd ones."""
    return ["baseline", "current"] if rep % 2 == 0 else ["current", "baseline"]


def measure(label: str, rep: int, repo: Path, sha: str, tmp: Path, command: str, keep: bool) -> Run:
    clone = tmp / f"{rep}-{label}"
    for cmd in clone_commands(repo, sha, clone):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"{shlex.join(cmd)} exited {proc.returncode}:\n{proc.stderr}")
    log = tmp / f"{rep}-{label}.log"
    try:
        with open(log, "wb") as out:
            load_before = load_average()
            c, t = children_cpu(), time.perf_counter()
            try:
                status = subprocess.run(argv_in(clone, command), cwd=clone, stdin=subprocess.DEVNULL,
                                        stdout=out, stderr=subprocess.STDOUT).returncode
            except OSError as e:  # not there, not executable: nothing measured
                raise SystemExit(f"{command} in {clone}: {e}")
            wall, cpu = time.perf_counter() - t, children_cpu() - c
            load_after = load_average()
    finally:
        if not keep:
            shutil.rmtree(clone, ignore_errors=True)
    counts = parse_summary(log.read_text(errors="replace"))
    return Run(label, rep, wall, cpu, status, counts, load_before, load_after, log)


def counts_text(counts: dict[str, int] | None) -> str:
    if counts is None:
        return "no pytest summary"
    return ", ".join(f"{counts.get(k, 0)} {k}" for k in ("passed", "failed", "skipped"))


def print_run(run: Run) -> None:
    print(f"  repetition {run.rep}: {run.label:<8} {run.wall:7.2f} s wall, {run.cpu:7.2f} s CPU, "
          f"exit {run.status}, {counts_text(run.counts)}; load {run.load_before} -> {run.load_after}",
          flush=True)
    if not run.ok:
        tail = run.log.read_text(errors="replace").splitlines()[-30:]
        print(f"    FAILED (left out of the medians); the last {len(tail)} lines of {run.log}:")
        for line in tail:
            print(f"    | {line}")


@dataclass
class Summary:
    runs: int
    wall: float | None
    cpu: float | None
    passed: list[int]

    @property
    def per_test(self) -> float | None:
        if self.wall is None or not self.passed or statistics.median(self.passed) == 0:
            return None
        return self.wall / statistics.median(self.passed)


def summarise(runs: list[Run]) -> Summary:
    ok = [r for r in runs if r.ok]
    med = (lambda xs: statistics.median(xs) if xs else None)
    return Summary(len(ok), med([r.wall for r in ok]), med([r.cpu for r in ok]),
                   [r.counts.get("passed", 0) for r in ok if r.counts is not None])


def fmt(x: float | None, spec: str) -> str:
    """``x`` formatted by ``spec``, or "n/a" as wide (right-aligned) when there is no value."""
    width = re.match(r"\d*", spec).group()
    return format("n/a", f">{width}") if x is None else format(x, spec)


def ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def print_summary(runs: list[Run], shas: dict[str, str], repeats: int) -> None:
    failed = sum(not r.ok for r in runs)
    print(f"\nmedians over the runs that exited 0 ({failed} failed run(s) left out):")
    print(f"  {'commit':<18} {'ok runs':>7} {'wall s':>8} {'CPU s':>8} {'passed':>8} {'wall s/test':>12}")
    s = {label: summarise([r for r in runs if r.label == label]) for label in shas}
    for label, sm in s.items():
        passed = "/".join(str(p) for p in sorted(set(sm.passed))) or "n/a"
        print(f"  {label + ' ' + shas[label][:9]:<18} {sm.runs:>4}/{repeats:<2} {fmt(sm.wall, '8.2f')} "
              f"{fmt(sm.cpu, '8.2f')} {passed:>8} {fmt(sm.per_test, '12.4f')}")
    b, c = s["baseline"], s["current"]
    print(f"  current/baseline: wall {fmt(ratio(c.wall, b.wall), '.3f')}, CPU {fmt(ratio(c.cpu, b.cpu), '.3f')}, "
          f"wall per test passed {fmt(ratio(c.per_test, b.per_test), '.3f')}")


def print_header(repo: Path, revs: dict[str, tuple[str, str]], command: str, repeats: int) -> None:
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    print(f"the README's test command ({command} in a fresh clone of each commit), {now}")
    print(f"machine: {platform.platform()}, {platform.machine()}, {os.cpu_count()} cores "
          f"({usable_cores()} usable by this process), Python {platform.python_version()} running this script")
    print(f"repository {repo}; {repeats} repetition(s), the order alternating (A B, B A, ...)")
    for label, (_sha, desc) in revs.items():
        print(f"  {label:<8} {desc}")
    print("CPU = user + system of the whole process tree (getrusage RUSAGE_CHILDREN, waited-for descendants)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", default="198c786", help="the old commit (default: 198c786, the old release)")
    ap.add_argument("--current", default="HEAD", help="the new commit (default: HEAD)")
    ap.add_argument("--repeats", type=int, default=2, help="runs per commit (default: 2)")
    ap.add_argument("--repo", type=Path, default=Path(__file__).resolve().parent.parent,
                    help="the repository to clone (default: the one this script lives in)")
    ap.add_argument("--keep", action="store_true", help="keep the clones (about 1 GB each)")
    ap.add_argument("--dry-run", action="store_true", help="print what would be run, run nothing")
    # hidden: a cheap stand-in for .ci/run, to check this script itself
    ap.add_argument("--command", default=DEFAULT_COMMAND, help=argparse.SUPPRESS)
    a = ap.parse_args()
    repo = Path(git(a.repo.resolve(), "rev-parse", "--show-toplevel"))
    revs = {"baseline": resolve(repo, a.baseline), "current": resolve(repo, a.current)}
    shas = {label: sha for label, (sha, _desc) in revs.items()}
    print_header(repo, revs, a.command, a.repeats)
    if a.dry_run:
        tmp = Path(tempfile.gettempdir()) / "pkmbench-test-command-XXXX"
        print("dry run: would run, in this order:")
        for rep in range(a.repeats):
            for label in order_of(rep):
                clone = tmp / f"{rep}-{label}"
                for cmd in clone_commands(repo, shas[label], clone):
                    print(f"  {shlex.join(cmd)}")
                print(f"  (cd {clone} && {shlex.join(argv_in(clone, a.command))} > {clone}.log 2>&1)")
                if not a.keep:
                    print(f"  rm -rf {clone}")
        return
    tmp = Path(tempfile.mkdtemp(prefix="pkmbench-test-command-"))
    print(f"clones and logs in {tmp}; free there: {shutil.disk_usage(tmp).free / 1e9:.0f} GB", flush=True)
    runs: list[Run] = []
    for rep in range(a.repeats):
        for label in order_of(rep):
            runs.append(measure(label, rep, repo, shas[label], tmp, a.command, a.keep))
            print_run(runs[-1])
    print_summary(runs, shas, a.repeats)
    print(f"logs: {tmp}/*.log" + ("; clones kept beside them" if a.keep else ""))


if __name__ == "__main__":
    main()
