"""Multi-objective run bookkeeping and quality indicators, in COCO's bbob-biobj terms.

A self-contained module (numpy + moocore; from pkmbench only :mod:`pkmbench.errors`).

What is here
------------
:class:`ParetoArchive`
    The anytime archive of a run as COCO's bbob-biobj logger keeps it: every non-dominated
    *feasible* objective vector seen so far, with its design and the evaluation number at which
    it arrived. Updated per batch of evaluations, with the result COCO's per-evaluation update
    would give (the points of a batch are taken in row order).
:class:`CocoIndicator`, :func:`coco_trace`, :func:`coco_archive_indicator`
    COCO's archive quality indicator: hypervolume of the normalised archive, or minus its
    distance to the region of interest while no point dominates the nadir, and the quantity COCO
    analyses, the *indicator difference* ``reference - indicator``, recorded after every archive
    improvement as a trace ``[[nfev, difference], ...]``.
:data:`COCO_BIOBJ_TARGETS`
    The target grid of COCO's bbob-biobj runtime ECDFs (58 indicator-difference targets).
:func:`hypervolume`, :func:`igd_plus`, :func:`epsilon_additive`
    Indicators of a set against a reference point / reference set (moocore).
:func:`attainment_surfaces`, :func:`eaf_differences`, :func:`staircase`
    Empirical attainment function of several runs (moocore): best, median and worst attainment
    surfaces and EAF differences, as plottable arrays.

Sources (numbbo/coco, read at the commits the file names in brackets)
--------------------------------------------------------------------
[logger]   ``code-experiments/src/logger_biobj.c`` (commit c6db5336): ``logger_biobj_node_create``
           (normalise, within-ROI flag, feasibility = sum of positive constraint values is 0),
           ``logger_biobj_tree_update`` (archive update: infeasible points are never archived; a
           point enters iff it is not weakly dominated -- dominated or equal -- by an archived one;
           the archived points it dominates leave; hypervolume contributions
           ``(prev_y0 - y0) * (1 - y1)`` in the normalised square, the nadir (1, 1) as reference),
           ``logger_biobj_output`` (``overall_value = best_value - current_value +
           additional_penalty``, the penalty the smallest distance to the ROI of a point that
           updated the archive while ``|current_value| < mo_precision``, else 0; the indicator is
           recomputed only when the archive changed).
[mo]       ``code-experiments/src/mo_utilities.c`` (commit 3e5826fa): ``mo_precision = 1e-13``,
           ``mo_discretization = 5 * 1e-13``, ``mo_normalize`` (``(y - ideal) / (nadir - ideal)``
           rounded to the nearest multiple of ``mo_discretization`` by ``floor(v / d + 0.5) * d``,
           negative values set to 0, and for two objectives: where one normalised objective is
           within ``mo_precision`` of 0 and the other is below 1, the other is set to 1),
           ``mo_get_dominance`` (coordinates closer than ``mo_precision`` count as equal),
           ``mo_is_within_ROI`` (every coordinate within ``mo_precision`` of 0 or 1 or in (0, 1)),
           ``mo_get_distance_to_ROI`` (0 inside; the Euclidean distance to (1, 1) when both
           coordinates exceed 1; else the one excess).
[utils]    ``code-experiments/src/coco_utilities.c``: ``coco_double_almost_equal(a, b, p) =
           fabs(a - b) < p``, ``coco_double_round(x) = floor(x + 0.5)``.
[cocopp]   ``code-postprocessing/cocopp/testbedsettings.py``, ``GECCOBiObjBBOBTestbed.settings``:
           ``pprldmany_target_values = np.append(np.append(10 ** np.arange(0, -5.1, -0.1), [0]),
           -10 ** np.arange(-5, -3.9, 0.2))``.
[papers]   D. Brockhoff, A. Auger, N. Hansen, T. Tusar, "Using well-understood single-objective
           functions in multiobjective black-box optimization test suites", Evolutionary
           Computation 30(2):165-193, 2022, doi:10.1162/evco_a_00298 (first as T. Tusar et al.,
           "COCO: the bi-objective black-box optimization benchmarking (bbob-biobj) test suite",
           2016: objective-space normalisation by ideal and nadir); D. Brockhoff, T. Tusar,
           D. Tusar, T. Wagner, N. Hansen, A. Auger, "Biobjective performance assessment with the
           COCO platform", arXiv:1605.01746, 2016 (the archive indicator, the penalty outside the
           region of interest, the indicator difference to the reference set, the ECDF targets).

Where this module differs from COCO's C code (and why)
-----------------------------------------------------
* COCO accumulates the hypervolume by adding and subtracting per-point contributions over a
  whole run; here the hypervolume after every improvement is recomputed from the archive (a
  vectorised sweep), so it equals ``moocore.hypervolume`` of the archive to rounding and carries
  no accumulated round-off. The definition is the same.
* COCO's logger handles two objectives only. :class:`ParetoArchive` takes any number; the COCO
  indicator with more than two objectives uses the same normalisation without the two-objective
  extreme-point adjustment (which COCO defines for two only), the distance to the ROI as the
  Euclidean norm of the coordinates' excess over 1 (which is COCO's formula for two), and
  ``moocore.hypervolume`` per improvement (slower).
* COCO logs ``INFINITY_FOR_LOGGING`` when the very first evaluation is infeasible; a trace here
  simply has no entry before the first feasible point.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = [
    "MO_PRECISION", "MO_DISCRETIZATION", "COCO_BIOBJ_TARGETS",
    "coco_normalize", "within_roi", "distance_to_roi",
    "ParetoArchive", "Entered",
    "CocoIndicator", "coco_archive_indicator", "coco_trace", "reference_fingerprint",
    "hypervolume", "igd_plus", "epsilon_additive",
    "attainment_surfaces", "eaf_differences", "staircase",
]

#: [mo] ``mo_precision``: normalised values closer than this count as equal.
MO_PRECISION: float = 1e-13
#: [mo] ``mo_discretization``: normalised values are rounded to multiples of this.
MO_DISCRETIZATION: float = 5 * 1e-13

#: [cocopp] The 58 indicator-difference targets of COCO's bbob-biobj runtime ECDFs, in COCO's
#: order: 10**0, 10**-0.1, ..., 10**-5 (51 values), then 0, then -10**-5, -10**-4.8, ..., -10**-4
#: (6 values; a negative difference means the archive beats the reference set).
COCO_BIOBJ_TARGETS: np.ndarray = np.append(np.append(10 ** np.arange(0, -5.1, -0.1), [0]),
                                           -10 ** np.arange(-5, -3.9, 0.2))
COCO_BIOBJ_TARGETS.setflags(write=False)

# Largest number of float64 cells a vectorised step may allocate at once (8 MiB).
_CHUNK = 1 << 20

_all = np.logical_and.reduce
_NO_ROWS = np.empty((0, 2))
_NO_ROWS.setflags(write=False)


def _any0(a: np.ndarray) -> np.ndarray:
    return np.logical_or.reduce(a, axis=0)


# --------------------------------------------------------------------------- normalisation

def _as_2d(F, name: str = "F", n_obj: int | None = None) -> np.ndarray:
    F = np.asarray(F, dtype=float)
    if F.ndim == 1 and n_obj is not None and F.size == n_obj:
        F = F.reshape(1, -1)
    if F.ndim != 2 or (n_obj is not None and F.shape[1] != n_obj):
        want = f"(n, {n_obj})" if n_obj is not None else "(n, m)"
        raise ConfigError(f"{name} must be an array of shape {want}, got shape {F.shape}")
    return F


def _bounds(ideal, nadir, n_obj: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    ideal = np.asarray(ideal, dtype=float).ravel()
    nadir = np.asarray(nadir, dtype=float).ravel()
    if ideal.shape != nadir.shape or ideal.size < 2 or (n_obj is not None and ideal.size != n_obj):
        raise ConfigError(f"ideal and nadir must be two vectors of the objectives' length, "
                          f"got {ideal.shape} and {nadir.shape}")
    if not (np.isfinite(ideal).all() and np.isfinite(nadir).all()):
        raise ConfigError("ideal and nadir must be finite")
    if not ((nadir - ideal) > MO_DISCRETIZATION).all():  # [mo] assert in mo_normalize
        raise ConfigError("every nadir coordinate must exceed the ideal one by more than 5e-13")
    return ideal, nadir


def coco_normalize(F, ideal, nadir) -> np.ndarray:
    """COCO's rounded normalised objective vectors [mo] ``mo_normalize``, row by row.

    ``(F - ideal) / (nadir - ideal)``, rounded to the nearest multiple of 5e-13 with COCO's
    ``floor(v / d + 0.5) * d``, negative values set to 0; with two objectives, where one
    normalised coordinate is within 1e-13 of 0 and the other is below 1, the other becomes 1
    (first for coordinate 0, then for coordinate 1, as COCO's loop does: a point at the ideal
    point becomes (0, 1)). The ideal point maps to the origin, the nadir point to (1, ..., 1).
    """
    F = _as_2d(F)
    ideal, nadir = _bounds(ideal, nadir, F.shape[1])
    return _normalize(F, ideal, nadir - ideal)


def _normalize(F: np.ndarray, ideal: np.ndarray, span: np.ndarray) -> np.ndarray:
    """`coco_normalize` of a checked (n, m) float array, ``span = nadir - ideal`` (the archive's
    hot path: the bounds were checked once, when the archive was made)."""
    with np.errstate(invalid="ignore", over="ignore"):
        N = (F - ideal) / span
        N = np.floor(N / MO_DISCRETIZATION + 0.5) * MO_DISCRETIZATION
    N[N < 0] = 0.0
    if N.shape[1] == 2:
        c0, c1 = N[:, 0], N[:, 1]
        hit = (np.abs(c0) < MO_PRECISION) & (c1 < 1)
        c1[hit] = 1.0
        hit = (np.abs(c1) < MO_PRECISION) & (c0 < 1)
        c0[hit] = 1.0
    return N


def within_roi(N) -> np.ndarray:
    """[mo] ``mo_is_within_ROI`` of normalised rows: each coordinate ~0, ~1 or in (0, 1)."""
    return _within_roi(_as_2d(N))


def _within_roi(N: np.ndarray) -> np.ndarray:
    ok = (np.abs(N) < MO_PRECISION) | (np.abs(N - 1) < MO_PRECISION) | ((N > 0) & (N < 1))
    return np.logical_and.reduce(ok, axis=1)


def distance_to_roi(N) -> np.ndarray:
    """[mo] ``mo_get_distance_to_ROI`` of normalised rows (>= 0 each), vectorised.

    0 within the ROI; for two objectives, ``sqrt(d0**2 + d1**2)`` when both excesses
    ``d = y - 1`` are positive, else the positive one (COCO's branches, literally); for more
    objectives the Euclidean norm of the positive excesses (the same formula).
    """
    return _distance_to_roi(_as_2d(N))


def _distance_to_roi(N: np.ndarray) -> np.ndarray:
    D = N - 1.0
    if N.shape[1] == 2:
        d0, d1 = D[:, 0], D[:, 1]
        p0 = d0 > 0
        out = np.where(p0 & (d1 > 0), np.sqrt(d0 ** 2 + d1 ** 2), np.where(p0, d0, d1))
    else:
        out = np.sqrt((np.maximum(D, 0.0) ** 2).sum(axis=1))
    out[_within_roi(N)] = 0.0
    return out


# --------------------------------------------------------------------------- archive

def _weakly_dominated_by(A: np.ndarray, C: np.ndarray) -> np.ndarray:
    """For each row of C: is it weakly dominated (<= in every objective) by some row of A."""
    out = np.zeros(len(C), dtype=bool)
    if len(A) == 0 or len(C) == 0:
        return out
    if A.shape[1] == 2:
        # A non-dominated and sorted by objective 0 ascending, so objective 1 strictly descending:
        # among the rows with a0 <= c0 the last one has the smallest a1.
        j = np.searchsorted(A[:, 0], C[:, 0], side="right") - 1
        ok = j >= 0
        out[ok] = A[j[ok], 1] <= C[ok, 1]
        return out
    step = max(1, _CHUNK // (len(A) * A.shape[1]))
    for s in range(0, len(C), step):
        out[s:s + step] = (A[None, :, :] <= C[s:s + step, None, :]).all(axis=2).any(axis=1)
    return out


def _dominated_by_any(E: np.ndarray, S: np.ndarray) -> np.ndarray:
    """For each row of S: is it weakly dominated by some row of E (E in any order)."""
    out = np.zeros(len(S), dtype=bool)
    if len(E) == 0 or len(S) == 0:
        return out
    if E.shape[1] == 2:
        o = np.lexsort((E[:, 1], E[:, 0]))
        e0, e1 = E[o, 0], np.minimum.accumulate(E[o, 1])
        j = np.searchsorted(e0, S[:, 0], side="right") - 1
        ok = j >= 0
        out[ok] = e1[j[ok]] <= S[ok, 1]
        return out
    return _weakly_dominated_by(E, S)


@dataclass(frozen=True)
class Entered:
    """The points that entered the archive in one :meth:`ParetoArchive.update`, in arrival order.

    ``keys`` are the vectors dominance was decided on (COCO's normalised ones when the archive
    was given ideal and nadir, else ``F`` itself); some may have left again within the batch.
    """

    nfev: np.ndarray   # (k,) int64 evaluation numbers
    F: np.ndarray      # (k, m) objective vectors as given
    keys: np.ndarray   # (k, m)


class ParetoArchive:
    """The non-dominated feasible objective vectors of a run so far (COCO's bbob-biobj archive).

    Parameters
    ----------
    n_obj:
        Number of objectives (>= 2).
    ideal, nadir:
        Optional. When given, dominance is decided on COCO's rounded normalised vectors
        (:func:`coco_normalize`) exactly as [logger] ``logger_biobj_tree_update`` does; without
        them on the raw vectors, exactly (no tolerance).

    A point enters iff it is feasible and not weakly dominated (dominated or equal) by an
    archived point; archived points it dominates leave. :meth:`update` takes a batch of
    evaluations in row order and leaves the archive COCO's one-evaluation-at-a-time update
    would leave, and :attr:`last_entered` tells which points entered, in order, and at which
    evaluation. With two objectives the archive is kept sorted by the first objective (so the
    second is strictly decreasing) and a batch costs O((A + B) log A) plus O(C^2) for the C batch
    points that survive the archive filter; with more objectives dominance is tested pairwise
    (O(A B m)), vectorised in chunks.
    """

    def __init__(self, n_obj: int, *, ideal=None, nadir=None) -> None:
        n_obj = int(n_obj)
        if n_obj < 2:
            raise ConfigError(f"a Pareto archive needs at least 2 objectives, got {n_obj}")
        self.n_obj = n_obj
        if (ideal is None) != (nadir is None):
            raise ConfigError("give both ideal and nadir, or neither")
        self.ideal, self.nadir = (None, None) if ideal is None else _bounds(ideal, nadir, n_obj)
        self._span = None if ideal is None else self.nadir - self.ideal
        self._keys = np.empty((0, n_obj))
        self._F = np.empty((0, n_obj))
        self._X: np.ndarray | None = None
        self._nfev = np.empty(0, dtype=np.int64)
        self.nfev_seen = 0
        self._no_entry = Entered(np.empty(0, dtype=np.int64), np.empty((0, n_obj)),
                                 np.empty((0, n_obj)))
        self.last_entered = self._no_entry

    # read-only views of the current archive
    def _ro(self, a):
        if a is None:
            return None
        v = a.view()
        v.setflags(write=False)
        return v

    @property
    def F(self) -> np.ndarray:
        """(A, m) archived objective vectors (sorted by objective 0 when m == 2)."""
        return self._ro(self._F)

    @property
    def keys(self) -> np.ndarray:
        """(A, m) the vectors dominance is decided on (normalised ones with ideal/nadir)."""
        return self._ro(self._keys)

    @property
    def X(self) -> np.ndarray | None:
        """(A, d) the archived designs, or None if no design was ever given."""
        return self._ro(self._X)

    @property
    def nfev(self) -> np.ndarray:
        """(A,) evaluation number at which each archived point arrived (the first is 1)."""
        return self._ro(self._nfev)

    def __len__(self) -> int:
        return len(self._F)

    def update(self, F, X=None, nfev_start: int | None = None, violation=None) -> bool:
        """Offer a batch of evaluated points; return whether the archive changed.

        Row ``i`` is evaluation number ``nfev_start + i + 1`` (``nfev_start`` = evaluations
        done before this batch; default: those offered so far). A row is feasible iff its
        ``violation`` is 0 (when given) and all its objectives are finite (pkmbench writes
        ``+inf`` for infeasible designs); only feasible rows can enter. NaN in a feasible
        row is an error.
        """
        F = np.asarray(F, dtype=float)
        if F.ndim != 2 or F.shape[1] != self.n_obj:
            F = _as_2d(F, "F", self.n_obj)
        n = len(F)
        if nfev_start is None:
            nfev_start = self.nfev_seen
        nfev_start = int(nfev_start)
        if nfev_start < self.nfev_seen:
            raise ConfigError(f"nfev_start {nfev_start} is before evaluation {self.nfev_seen}, "
                              "already offered")
        if X is not None:
            X = np.asarray(X, dtype=float)
            if X.ndim == 1:
                X = X.reshape(n, -1) if n == 1 else X.reshape(-1, 1)
            if X.ndim != 2 or len(X) != n:
                raise ConfigError(f"X must have one row per row of F ({n}), got shape {X.shape}")
            if self._X is None:
                if len(self._F):
                    raise ConfigError("X given now but not for the points already archived")
                self._X = np.empty((0, X.shape[1]))
            elif X.shape[1] != self._X.shape[1]:
                raise ConfigError(f"X has {X.shape[1]} columns, the archive's designs {self._X.shape[1]}")
        elif self._X is not None:
            raise ConfigError("this archive stores designs: X is required")
        feasible = _feasible_rows(F, violation)
        self.nfev_seen = nfev_start + n
        self.last_entered = self._no_entry

        rows = feasible.nonzero()[0]
        if len(rows) == 0:
            return False
        if self.ideal is not None:
            keys = _normalize(F[rows], self.ideal, self._span)
        else:
            keys = F[rows]
        # 1. drop batch points weakly dominated by the archive as it was
        keep = ~_weakly_dominated_by(self._keys, keys)
        if not keep.any():
            return False
        rows, keys = rows[keep], keys[keep]
        # 2. a survivor enters iff no EARLIER survivor weakly dominates it: a point that would
        #    have removed the earlier one from the archive dominates this one too
        c = len(rows)
        entered = np.ones(c, dtype=bool)
        later_dom = np.zeros(c, dtype=bool)       # entered, then dominated by a later entered one
        if c > 1:
            if self.n_obj == 2:                   # W[i, j]: keys[i] <= keys[j] everywhere
                k0, k1 = keys[:, 0], keys[:, 1]
                W = (k0[:, None] <= k0[None, :]) & (k1[:, None] <= k1[None, :])
            else:
                W = np.empty((c, c), dtype=bool)
                step = max(1, _CHUNK // (c * self.n_obj))
                for s in range(0, c, step):
                    W[s:s + step] = (keys[s:s + step, None, :] <= keys[None, :, :]).all(axis=2)
            idx = np.arange(c)
            before = idx[:, None] < idx[None, :]  # i < j (np.triu's mask, without its overhead)
            entered = ~_any0(W & before)  # no i < j with W[i, j]
            if not _all(entered):
                rows, keys, W = rows[entered], keys[entered], W[np.ix_(entered, entered)]
                idx = np.arange(len(rows))
                before = idx[:, None] < idx[None, :]
            later_dom = _any0(W & before.T)  # some i > j with W[i, j]
        e_nfev = nfev_start + 1 + rows.astype(np.int64)
        self.last_entered = Entered(e_nfev, F[rows], keys)
        # 3. the archive's points dominated by an entered one leave; entered points dominated by a
        #    later entered one have left again
        last = ~later_dom
        new_rows, new_keys, new_nfev = rows[last], keys[last], e_nfev[last]
        if self.n_obj == 2:
            self._insert_2d(new_keys, F[new_rows], new_nfev, None if X is None else X[new_rows])
            return True
        stay = ~_dominated_by_any(keys, self._keys)
        self._keys = np.concatenate([self._keys[stay], new_keys])
        self._F = np.concatenate([self._F[stay], F[new_rows]])
        self._nfev = np.concatenate([self._nfev[stay], new_nfev])
        if self._X is not None:
            self._X = np.concatenate([self._X[stay], X[new_rows]])
        return True

    def _insert_2d(self, K, F, nfev, X) -> None:
        """Insert mutually non-dominated new points (none weakly dominated by the archive).

        The archive is sorted by objective 0 ascending (objective 1 descending), so the points a
        new point p dominates are the index range [first k0 >= p0, first k1 < p1): marked with a
        difference array, then the new points are merged in by position (no re-sort).
        """
        A = self._keys
        o = np.argsort(K[:, 0], kind="stable")
        K, F, nfev = K[o], F[o], nfev[o]
        if len(A):
            lo = np.searchsorted(A[:, 0], K[:, 0], side="left")
            hi = np.searchsorted(-A[:, 1], -K[:, 1], side="right")   # A[:hi, 1] >= p1
            mark = np.zeros(len(A) + 1, dtype=np.int64)
            good = hi > lo
            np.add.at(mark, lo[good], 1)
            np.add.at(mark, hi[good], -1)
            stay = np.cumsum(mark[:-1]) == 0
            if not stay.all():
                self._keys, self._F, self._nfev = A[stay], self._F[stay], self._nfev[stay]
                if self._X is not None:
                    self._X = self._X[stay]
        pos = np.searchsorted(self._keys[:, 0], K[:, 0], side="left")
        old_i, new_i = _merge_index(len(self._keys), pos)
        self._keys = _merged(self._keys, K, old_i, new_i)
        self._F = _merged(self._F, F, old_i, new_i)
        self._nfev = _merged(self._nfev, nfev, old_i, new_i)
        if self._X is not None:
            self._X = _merged(self._X, X[o], old_i, new_i)


def _merge_index(n: int, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where n old rows and len(pos) new rows go when new row j is put before old row pos[j]
    (pos non-decreasing): what ``np.insert`` does, as two index arrays (cheaper to reuse)."""
    new_i = pos + np.arange(len(pos))
    old_i = np.arange(n)
    old_i += np.searchsorted(pos, old_i, side="right")
    return old_i, new_i


def _merged(old: np.ndarray, new: np.ndarray, old_i: np.ndarray, new_i: np.ndarray) -> np.ndarray:
    out = np.empty((len(old) + len(new),) + old.shape[1:], dtype=old.dtype)
    out[old_i] = old
    out[new_i] = new
    return out


# --------------------------------------------------------------------------- reference identity

def reference_fingerprint(ideal, nadir, points=()) -> str:
    """The identity of a reference set: 16 hex digits of a SHA-256 over its exact arrays.

    Hashed, in this order: ideal, nadir and the points (an (r, m) array; r = 0 when the instance
    declares no reference set), each as float64 in little-endian byte order after its shape
    (int64 little-endian). Two references have one fingerprint exactly when they normalise alike
    and have the same points bit for bit, so a run's indicator trace (whose every entry depends on
    ideal, nadir and the reference value) is comparable with another's exactly when their
    fingerprints agree. The runner stores it in each multi-objective record (``pareto_reference``,
    docs/results-format.md); the analysis compares it with the installed reference's.
    """
    ideal = np.asarray(ideal, dtype="<f8").ravel()
    nadir = np.asarray(nadir, dtype="<f8").ravel()
    pts = np.asarray(points, dtype="<f8").reshape(-1, ideal.size)
    h = hashlib.sha256()
    for a in (ideal, nadir, pts):
        h.update(np.asarray(a.shape, dtype="<i8").tobytes())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


# --------------------------------------------------------------------------- COCO indicator

def _hv2d_sequence(S: np.ndarray, E: np.ndarray) -> np.ndarray:
    """Hypervolumes w.r.t. (1, 1) of ``S ∪ E[:t]`` for t = 1..len(E) (2 objectives, normalised).

    ``S``: a non-dominated set sorted by objective 0 (the archive before the batch); ``E``: the
    points that entered, in order (none weakly dominated by S or by an earlier one). A sweep
    along objective 0: with the points inside the unit square sorted by objective 0
    (x_0 <= x_1 <= ...), the hypervolume is ``sum_i (x_{i+1} - x_i) * (1 - min_{j <= i} y_j)``
    (x_n = 1); a point of E counts from its step on. The columns left of the leftmost point of E
    are the same at every step; the rest is vectorised over the steps, in row chunks.
    """
    k = len(E)
    S = S[(S[:, 0] < 1) & (S[:, 1] < 1)]          # a contiguous slice of the sorted archive
    t = ((E[:, 0] < 1) & (E[:, 1] < 1)).nonzero()[0]
    out = np.empty(k)
    if len(t) == 0:
        out[:] = 0.0 if len(S) == 0 else float(np.dot(np.diff(np.append(S[:, 0], 1.0)), 1.0 - S[:, 1]))
        return out
    Ein = E[t]
    o = np.lexsort((Ein[:, 1], Ein[:, 0]))
    Ein, t = Ein[o], t[o] + 1
    pos = np.searchsorted(S[:, 0], Ein[:, 0], side="left")
    old_i, new_i = _merge_index(len(S), pos)
    U = _merged(S, Ein, old_i, new_i)
    x, y = U[:, 0], U[:, 1]
    tt = np.zeros(len(U), dtype=np.int64)
    tt[new_i] = t
    w = np.empty(len(x))                          # np.diff(np.append(x, 1.0)), without its wrappers
    np.subtract(x[1:], x[:-1], out=w[:-1])
    w[-1] = 1.0 - x[-1]
    first = int(pos[0])                           # union index of the leftmost point of E
    # S alone is non-dominated and sorted: its running minimum of y is y itself
    left = float(np.dot(w[:first], 1.0 - y[:first]))
    seed = y[first - 1] if first else 1.0
    wr, yr, tr = w[first:], y[first:], tt[first:]
    step = max(1, _CHUNK // len(yr))
    for s in range(0, k, step):
        steps = np.arange(s + 1, min(k, s + step) + 1)
        M = np.where(tr[None, :] <= steps[:, None], yr[None, :], 1.0)
        np.minimum(M[:, 0], seed, out=M[:, 0])
        np.minimum.accumulate(M, axis=1, out=M)
        out[s:s + len(steps)] = left + (1.0 - M) @ wr
    return out


def _hv_normalised(N: np.ndarray) -> float:
    if len(N) == 0:
        return 0.0
    inside = (N < 1).all(axis=1)
    if not inside.any():
        return 0.0
    if N.shape[1] == 2:
        P = N[inside]
        P = P[np.lexsort((P[:, 1], P[:, 0]))]
        g = np.minimum.accumulate(P[:, 1])
        return float(np.dot(np.diff(np.append(P[:, 0], 1.0)), 1.0 - g))
    import moocore
    return float(moocore.hypervolume(N[inside], ref=np.ones(N.shape[1])))


def coco_archive_indicator(F, ideal, nadir, violation=None) -> float:
    """COCO's indicator of a set of objective vectors (the archive a run would build from them).

    ``HV - penalty``: HV the hypervolume of the normalised non-dominated feasible points w.r.t.
    the nadir (1, ..., 1), penalty their smallest distance to the ROI while ``HV < 1e-13``
    (COCO's ``|current_value| < mo_precision``), else 0. So the indicator difference COCO logs is
    ``reference - coco_archive_indicator(...)``. ``-inf`` for a set without a feasible point.
    """
    F = _as_2d(F)
    if F.shape[1] == 2:
        keys = _final_keys_2d(F, ideal, nadir, violation)
    else:
        arch = ParetoArchive(F.shape[1], ideal=ideal, nadir=nadir)
        arch.update(F, violation=violation)
        keys = arch.keys
    if len(keys) == 0:
        return -np.inf
    hv = _hv_normalised(keys)
    if abs(hv) < MO_PRECISION:
        return hv - float(distance_to_roi(keys).min())
    return hv


def _feasible_rows(F: np.ndarray, violation: object) -> np.ndarray:
    """The rows of ``F`` (n, m) with every objective finite and, when ``violation`` is given, a
    violation of 0; a NaN objective in such a row (or anywhere, with no ``violation``) is refused."""
    feasible = np.isfinite(F).all(axis=1)
    if violation is None:
        if np.isnan(F).any():
            raise ConfigError("NaN objective value in a feasible row (give violation > 0 "
                              "to mark infeasible rows)")
        return feasible
    violation = np.asarray(violation, dtype=float).reshape(-1)
    if violation.shape != (len(F),):
        raise ConfigError(f"violation must have shape ({len(F)},), got {violation.shape}")
    good = violation == 0
    if (np.isnan(F).any(axis=1) & good).any():
        raise ConfigError("NaN objective value in a feasible row (give violation > 0 "
                          "to mark infeasible rows)")
    return feasible & good


def _final_keys_2d(F: np.ndarray, ideal, nadir, violation) -> np.ndarray:
    """The keys `ParetoArchive` would hold after taking the rows of F (2 objectives), sorted by
    objective 0, in O(n log n): the distinct normalised keys of the feasible rows that no other
    key weakly dominates. (The archive's final set is exactly that: a minimal key's first copy
    enters and never leaves, a later copy is refused, and every dominated key is refused or
    evicted by a minimal one, whichever arrives first.) `ParetoArchive.update` of a whole set
    at once compares every pair of its survivors, O(n^2) memory and time: 4 s for the 8,405
    points of a reference set, paid at every multi-objective run's start."""
    ideal, nadir = _bounds(ideal, nadir, 2)
    K = _normalize(F[_feasible_rows(F, violation)], ideal, nadir - ideal)
    if not len(K):
        return K
    K = K[np.lexsort((K[:, 1], K[:, 0]))]
    prev = np.minimum.accumulate(K[:, 1])
    keep = np.empty(len(K), dtype=bool)
    keep[0] = True
    keep[1:] = K[1:, 1] < prev[:-1]   # strictly below every key with a smaller or equal objective 0
    return K[keep]


class CocoIndicator:
    """COCO's bbob-biobj indicator difference of a run, recorded after every archive change.

    Parameters
    ----------
    ideal, nadir:
        The instance's ideal and nadir points (COCO's ``best_value`` and ``nadir_value``).
    reference:
        The reference indicator value (COCO's ``best_value`` of the indicator, the hypervolume
        of the reference set), or a reference set ((r, m) objective vectors) whose
        :func:`coco_archive_indicator` is used. COCO uses 1.0 when a suite knows no reference.

    After :meth:`update`, :attr:`trace` is the (k, 2) array ``[[nfev, difference], ...]`` with one
    row per point that entered the archive, in evaluation order; ``difference =
    reference - HV + penalty`` as [logger] ``logger_biobj_output`` computes ``overall_value``
    (penalty: smallest normalised distance of the archive to the ROI while HV < 1e-13, else 0).
    """

    def __init__(self, ideal, nadir, reference=1.0, *, n_obj: int | None = None) -> None:
        ideal, nadir = _bounds(ideal, nadir, n_obj)
        self.ideal, self.nadir = ideal, nadir
        m = ideal.size
        if np.ndim(reference) == 0:
            self.reference = float(reference)
            pts = np.empty((0, m))
        else:
            pts = _as_2d(reference, "reference", m)
            self.reference = coco_archive_indicator(pts, ideal, nadir)
        #: what the trace was measured against, as a run record stores it (``pareto_reference``):
        #: the `reference_fingerprint`, ideal, nadir, reference value and number of points
        self.reference_record = {"fingerprint": reference_fingerprint(ideal, nadir, pts),
                                 "ideal": ideal.tolist(), "nadir": nadir.tolist(),
                                 "value": self.reference, "points": int(len(pts))}
        if not np.isfinite(self.reference):
            raise ConfigError("the reference indicator must be finite (a reference set needs a "
                              "feasible point)")
        self.archive = ParetoArchive(m, ideal=ideal, nadir=nadir)
        self.hv = 0.0
        self.penalty = np.inf     # COCO's additional_penalty starts at DBL_MAX
        self._rows: list[np.ndarray] = []
        self._last = np.empty((0, 2))

    @property
    def value(self) -> float:
        """The current indicator difference (``inf`` before the first feasible point)."""
        if not len(self.archive):
            return np.inf
        return self.reference - self.hv + (self.penalty if abs(self.hv) < MO_PRECISION else 0.0)

    @property
    def last_trace(self) -> np.ndarray:
        """The trace rows the last :meth:`update` added ((0, 2) when the archive did not change)."""
        return self._last

    @property
    def trace(self) -> np.ndarray:
        """(k, 2) float array ``[[nfev, difference], ...]``, one row per archive improvement."""
        if not self._rows:
            return np.empty((0, 2))
        return np.concatenate(self._rows)

    def update(self, F, X=None, nfev_start: int | None = None, violation=None) -> bool:
        """Offer a batch (see :meth:`ParetoArchive.update`); return whether the archive changed."""
        before = self.archive._keys     # replaced, never written in place, by update
        self._last = _NO_ROWS
        if not self.archive.update(F, X, nfev_start, violation):
            return False
        ent = self.archive.last_entered
        E = ent.keys
        if E.shape[1] == 2:
            hv = _hv2d_sequence(before, E)
        else:
            import moocore
            ref = np.ones(E.shape[1])
            hv = np.empty(len(E))
            for i in range(len(E)):
                U = np.concatenate([before, E[:i + 1]])
                U = U[(U < 1).all(axis=1)]
                hv[i] = moocore.hypervolume(U, ref=ref) if len(U) else 0.0
        dist = np.minimum.accumulate(np.minimum(_distance_to_roi(E), self.penalty))
        diff = self.reference - hv + np.where(np.abs(hv) < MO_PRECISION, dist, 0.0)
        self.hv, self.penalty = float(hv[-1]), float(dist[-1])
        last = np.empty((len(diff), 2))
        last[:, 0] = ent.nfev
        last[:, 1] = diff
        self._last = last
        self._rows.append(self._last)
        return True


def coco_trace(F, ideal, nadir, reference=1.0, violation=None, batch_size: int | None = None,
               X=None) -> np.ndarray:
    """The trace ``[[nfev, difference], ...]`` of a whole run's evaluations (rows in order).

    ``batch_size`` only changes how the stream is fed (the result does not depend on it).
    """
    F = _as_2d(F)
    ind = CocoIndicator(ideal, nadir, reference, n_obj=F.shape[1])
    n = len(F)
    b = n if not batch_size else int(batch_size)
    for s in range(0, n, max(b, 1)):
        ind.update(F[s:s + b], None if X is None else np.asarray(X)[s:s + b], s,
                   None if violation is None else np.asarray(violation)[s:s + b])
    return ind.trace


# --------------------------------------------------------------------------- set indicators

def _pts_ref(F, ref_set):
    F = _as_2d(F)
    R = _as_2d(ref_set, "ref_set", F.shape[1])
    if len(R) == 0:
        raise ConfigError("the reference set is empty")
    return F, R


def hypervolume(F, ref) -> float:
    """Hypervolume (minimisation) of the points w.r.t. the reference point ``ref`` (moocore).

    Points that do not strictly dominate ``ref`` add nothing; an empty set has 0.
    """
    F = _as_2d(F)
    ref = np.asarray(ref, dtype=float).ravel()
    if ref.size != F.shape[1]:
        raise ConfigError(f"ref has {ref.size} coordinates, the points {F.shape[1]}")
    F = F[(F < ref).all(axis=1)]
    if len(F) == 0:
        return 0.0
    import moocore
    return float(moocore.hypervolume(F, ref=ref))


def igd_plus(F, ref_set) -> float:
    """IGD+ of the points against a reference set (Ishibuchi et al. 2015; moocore).

    ``mean over r in R of min over a in F of ||max(a - r, 0)||_2``; ``inf`` for an empty set.
    """
    F, R = _pts_ref(F, ref_set)
    if len(F) == 0:
        return np.inf
    import moocore
    return float(moocore.igd_plus(F, ref=R))


def epsilon_additive(F, ref_set) -> float:
    """Additive epsilon indicator (Zitzler et al. 2003; moocore).

    ``max over r in R of min over a in F of max_k (a_k - r_k)``: the smallest shift that makes
    the set weakly dominate every reference point; ``inf`` for an empty set.
    """
    F, R = _pts_ref(F, ref_set)
    if len(F) == 0:
        return np.inf
    import moocore
    return float(moocore.epsilon_additive(F, ref=R))


# --------------------------------------------------------------------------- attainment

def _stack_runs(runs: Sequence) -> tuple[np.ndarray, np.ndarray, int]:
    runs = [_as_2d(r, "run") for r in runs]
    if not runs:
        raise ConfigError("no runs given")
    m = runs[0].shape[1]
    if any(r.shape[1] != m for r in runs):
        raise ConfigError("all runs must have the same number of objectives")
    if any(len(r) == 0 for r in runs):
        raise ConfigError("every run needs at least one point (an empty run attains nothing)")
    pts = np.concatenate(runs)
    sets = np.concatenate([np.full(len(r), i + 1) for i, r in enumerate(runs)])
    return pts, sets, len(runs)


def attainment_surfaces(runs: Sequence, levels: Sequence[int | str] = ("best", "median", "worst")
                        ) -> dict:
    """Attainment surfaces of several runs' final sets (moocore.eaf, 2 or 3 objectives).

    ``runs``: a list of (n_i, m) point sets (one per run). The k-th attainment surface bounds the
    region attained (weakly dominated) by at least k of the n runs: ``"best"`` is k = 1,
    ``"median"`` k = ceil(n / 2), ``"worst"`` k = n; an int in ``levels`` is k itself. Returns
    ``{level: (p, m) array}`` of the surface's minimal points, sorted by the first objective (for
    2 objectives: the corners of the staircase; see :func:`staircase`).
    """
    pts, sets, n = _stack_runs(runs)
    import moocore
    full = moocore.eaf(pts, sets)                 # every level, percentile k * 100 / n
    lev = np.rint(full[:, -1] * n / 100.0).astype(int)
    out = {}
    for L in levels:
        k = {"best": 1, "median": -(-n // 2), "worst": n}.get(L, L) if isinstance(L, str) else int(L)
        if isinstance(k, str) or not 1 <= k <= n:
            raise ConfigError(f"attainment level {L!r} is not best/median/worst or 1..{n}")
        S = full[lev == k, :-1]
        out[L] = S[np.lexsort(S.T[::-1])]
    return out


def eaf_differences(runs_a: Sequence, runs_b: Sequence, intervals: int | None = None) -> np.ndarray:
    """EAF differences of two groups of runs, 2 objectives (moocore.eafdiff, rectangles).

    Rows ``[x_lo, y_lo, x_hi, y_hi, d]``: in that rectangle, the number of runs of ``runs_a``
    that attain (weakly dominate) a point minus the number of runs of ``runs_b`` that do is ``d``
    (moocore's output; ``intervals`` coarsens the scale, moocore's default is half the total
    number of runs). Regions with no rectangle have difference 0; ``inf`` bounds are open.
    """
    pa, sa, na = _stack_runs(runs_a)
    pb, sb, nb = _stack_runs(runs_b)
    if pa.shape[1] != 2 or pb.shape[1] != 2:
        raise ConfigError("EAF differences are for 2 objectives")
    import moocore
    return moocore.eafdiff(np.column_stack([pa, sa]), np.column_stack([pb, sb]),
                           intervals=intervals, rectangles=True)


def staircase(points, upper) -> tuple[np.ndarray, np.ndarray]:
    """The (x, y) polyline of a 2-objective attainment surface or front, for ``plt.plot``.

    Starts at ``(x_min, upper[1])``, steps through the non-dominated points sorted by objective 0,
    and ends at ``(upper[0], y_min)``: the boundary of the region the points dominate, cut at
    ``upper``.
    """
    P = _as_2d(points, "points", 2)
    upper = np.asarray(upper, dtype=float).ravel()
    if len(P) == 0:
        return np.empty(0), np.empty(0)
    P = P[np.lexsort((P[:, 1], P[:, 0]))]
    P = P[np.concatenate([[True], P[1:, 1] < np.minimum.accumulate(P[:-1, 1])])]
    x = np.empty(2 * len(P) + 1)
    y = np.empty(2 * len(P) + 1)
    x[0], y[0] = P[0, 0], upper[1]
    x[1::2], y[1::2] = P[:, 0], P[:, 1]
    x[2:-1:2], y[2:-1:2] = P[1:, 0], P[:-1, 1]
    x[-1], y[-1] = upper[0], P[-1, 1]
    return x, y
