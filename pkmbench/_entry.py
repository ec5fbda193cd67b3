"""The console script's first module (``pkmbench = pkmbench._entry:script``): what has to happen
before numpy is imported (``import pkmbench`` imports no numpy; `pkmbench.cli` does).

Every run is single-threaded by contract (its numbers must not depend on a BLAS pool's size), and
OpenBLAS sizes its pool when it loads: so the BLAS/OpenMP variables (`pkmbench._env`) are set to 1
here, in the command's own process, before anything imports numpy. Nothing here imports numpy.
"""

from __future__ import annotations

import os

from ._env import ONE_THREAD_ENV


def script() -> None:
    """``pkmbench``: one-thread BLAS pools for this process and its runs, then `pkmbench.cli.main.script`."""
    for key in ONE_THREAD_ENV:
        os.environ[key] = "1"
    from .cli.main import script as _script

    _script()
