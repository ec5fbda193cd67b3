"""The results directory: a manifest and one JSON line per finished run."""

from __future__ import annotations

import json
import os
import platform
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

from .errors import ConfigError

__all__ = ["ResultsStore", "machine_info"]

RUNS_FILE = "runs.jsonl"
MANIFEST_FILE = "manifest.json"
_PACKAGES = ("pkmbench", "numpy", "scipy", "pymoo", "pyswarms", "nevergrad", "matplotlib",
             "click", "dask", "distributed")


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


class ResultsStore:
    """A results directory.

    ``runs.jsonl`` gets one line per finished run, flushed and fsynced as it is
    written, so a killed benchmark loses only the runs in flight; a torn last line
    is ignored on reading. ``manifest.json`` records the machine and each invocation.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)

    @property
    def runs_path(self) -> Path:
        return self.path / RUNS_FILE

    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST_FILE

    def exists(self) -> bool:
        return self.runs_path.exists() or self.manifest_path.exists()

    def prepare(self, invocation: dict[str, Any]) -> None:
        """Create the directory (checking it is writable) and record this invocation."""
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            probe = self.path / ".pkmbench-write-test"
            probe.write_text("")
            probe.unlink()
        except OSError as e:
            raise ConfigError(f"--out {str(self.path)!r} is not writable: {e.strerror or e}") from None
        manifest = self.manifest()
        if not manifest:
            manifest = {"format": "pkmbench-results/1", **machine_info(), "invocations": []}
        manifest["invocations"].append(
            {"start_time": datetime.now(timezone.utc).isoformat(timespec="seconds"), **invocation}
        )
        tmp = self.manifest_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(manifest, indent=2) + "\n")
        os.replace(tmp, self.manifest_path)

    def manifest(self) -> dict[str, Any]:
        try:
            return json.loads(self.manifest_path.read_text())
        except (OSError, ValueError):
            return {}

    def append(self, record: dict[str, Any]) -> None:
        line = json.dumps(record, allow_nan=False, separators=(",", ":"))
        with open(self.runs_path, "a", encoding="utf-8") as fh:
            fh.write(line + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def records(self) -> list[dict[str, Any]]:
        """All stored records, the latest record of each run id winning."""
        if not self.runs_path.exists():
            return []
        by_id: dict[str, dict[str, Any]] = {}
        with open(self.runs_path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue  # a line torn by a kill
                if isinstance(rec, dict) and "run_id" in rec:
                    by_id[rec["run_id"]] = rec
        return list(by_id.values())
