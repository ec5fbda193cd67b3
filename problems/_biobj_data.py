"""Loading the reference sets stored beside the bi-objective problems.

Per package two files: ``biobj_reference.json`` (per instance key: ideal, nadir, hypervolume, how it
was built, the epsilon-constraint levels, the thinning loss, the update log) and
``biobj_reference.npz`` (per key the float64 arrays ``<key>.points`` and ``<key>.designs``, exact bits,
so the stored hypervolume is reproducible from the stored points). Written by
``benchmarks/build_reference_sets.py``; a record still holding its points in the JSON (the older
layout) is read as it is.
"""

from __future__ import annotations

import io
import json
from functools import lru_cache
from importlib import resources
from typing import Any

__all__ = ["load_reference_sets", "pareto_reference_of"]


@lru_cache(maxsize=None)
def load_reference_sets(package: str) -> dict[str, Any]:
    """``package``'s stored reference sets as a dict (instance key -> record with ``points`` and
    ``designs`` as lists of float rows); {} when absent."""
    try:
        root = resources.files(package)
        text = root.joinpath("biobj_reference.json").read_text(encoding="utf-8")
    except (FileNotFoundError, ModuleNotFoundError):
        return {}
    data = json.loads(text)
    npz = root.joinpath("biobj_reference.npz")
    if npz.is_file():
        import numpy as np

        with np.load(io.BytesIO(npz.read_bytes())) as z:
            for key, rec in data.items():
                if f"{key}.points" in z:
                    rec["points"] = z[f"{key}.points"].tolist()
                    rec["designs"] = z[f"{key}.designs"].tolist()
    return data


def pareto_reference_of(package: str, key: str) -> Any:
    """The stored `pkmbench.ParetoReference` of instance ``key`` of ``package``, or None."""
    from pkmbench import ParetoReference

    rec = load_reference_sets(package).get(key)
    if rec is None:
        return None
    return ParetoReference(tuple(rec["ideal"]), tuple(rec["nadir"]), tuple(tuple(p) for p in rec["points"]),
                           rec["how"])
