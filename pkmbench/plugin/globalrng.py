"""The one place pkmbench touches the process-global random states (numpy's and ``random``'s).

pkmbench and its built-in plugins draw only from the `numpy.random.Generator` the runner
passes in. Two things still need the global states, and both go through here:

* backends that draw from ``np.random`` with no way to pass a Generator (pyswarms; nevergrad's
  bounded parametrization and NGOpt's inner optimizers, and ``import nevergrad`` itself) run
  inside `isolated_global_rng`: seeded from the run's Generator, restored afterwards, so the run
  is reproducible and leaves the process as it found it;
* the conformance check that a plugin leaves the global states alone (`pkmbench.testing`)
  sets them to a canary (`set_canary`) and reads what the plugin did (`canary_breach`);
* each run's process seeds both from its own seed sequence (`seed_global_states`), so that even
  a plugin that draws from them gets independent, reproducible runs under every executor.
"""

from __future__ import annotations

import contextlib
import random
from collections.abc import Iterator
from typing import Any

import numpy as np

__all__ = ["isolated_global_rng", "preserved_global_rng", "seed_global_states", "set_canary", "canary_breach"]

#: the seed the canary sets the global states to
CANARY_SEED = 987_654_321


@contextlib.contextmanager
def preserved_global_rng() -> Iterator[None]:
    """Restore numpy's and ``random``'s global states when the block ends."""
    saved = (np.random.get_state(), random.getstate())
    try:
        yield
    finally:
        np.random.set_state(saved[0])
        random.setstate(saved[1])


@contextlib.contextmanager
def isolated_global_rng(seed: int) -> Iterator[None]:
    """Seed numpy's global state for one run of a backend that draws from it, restoring it after.

    Two such runs must not overlap in one process (every run has a process of its own).
    """
    with preserved_global_rng():
        np.random.seed(seed)
        yield


def seed_global_states(seq: np.random.SeedSequence) -> None:
    """Set numpy's legacy global state and ``random``'s from ``seq`` (128 bits of its state)."""
    words = seq.generate_state(4)
    np.random.set_state(np.random.RandomState(np.random.MT19937(words)).get_state())
    random.seed(int.from_bytes(words.tobytes(), "little"))


def set_canary() -> tuple[Any, Any]:
    """Save both global states and set them to the canary; give the result to `canary_breach`.

    A canary rather than the current state: a plugin that reseeds to the state it found
    (because an earlier call had reseeded too) would otherwise look clean.
    """
    saved = (np.random.get_state(), random.getstate())
    np.random.seed(CANARY_SEED)
    random.seed(CANARY_SEED)
    return saved


def _np_state_same(a: Any, b: Any) -> bool:
    return a[0] == b[0] and np.array_equal(a[1], b[1]) and tuple(a[2:]) == tuple(b[2:])


def canary_breach(saved: tuple[Any, Any]) -> str | None:
    """Which global state left its canary since `set_canary`, or None; restores ``saved``."""
    changed = []
    if not _np_state_same(np.random.RandomState(CANARY_SEED).get_state(), np.random.get_state()):
        changed.append("numpy's global random state (np.random)")
    if random.Random(CANARY_SEED).getstate() != random.getstate():
        changed.append("the random module's state")
    np.random.set_state(saved[0])
    random.setstate(saved[1])
    return " and ".join(changed) or None
