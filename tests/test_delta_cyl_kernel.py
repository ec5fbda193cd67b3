"""delta-cyl kernel: its eigenvalue shortcut changes no output, bit for bit.

The kernel skips the eigenvalues of points whose kappa provably stays below the largest and
whose cap term is provably 0. The oracle here has no such shortcut: the kernel evaluated at
one point at a time (a single point is always solved), from which the largest kappa, its
first point and the cap sum follow in point order, as the kernel adds them.
"""

from __future__ import annotations

import numpy as np
import pytest
from pkmbench_problems.delta_cyl import DeltaCyl
from pkmbench_problems.delta_cyl import problem as problem_module
from pkmbench_problems.delta_cyl.model import point_arrays, sample_offsets

pytestmark = pytest.mark.skipif(problem_module.kernel_module() is None,
                                reason="numba missing or PKMBENCH_NO_NUMBA=1: no kernel")


def _near_optimum(prob, seed):
    """Designs about the best-known one (where kappa ties at 3 points) at several scales."""
    rng = np.random.default_rng(seed)
    bk = np.array(DeltaCyl().best_known().x)
    span = prob.upper - prob.lower
    X = [bk[None], (1.2, 1.8, 0.6, 1.2)]
    for scale, n in ((3e-2, 300), (1e-2, 300), (1e-3, 200), (1e-5, 200)):
        X.append(np.clip(bk + rng.normal(0.0, scale, (n, 4)) * span, prob.lower, prob.upper))
    return np.vstack(X)


def _point_by_point(kern, X, s, offsets):
    """Per design, from one-point evaluations: (largest kappa, its first point, the cap sum, all good)."""
    px, py, dz = offsets
    n, P = len(X), len(px)
    kap = np.empty((n, P))
    good = np.empty((n, P), dtype=bool)
    for j in range(P):
        one = kern.evaluate_terms(X, s, (px[j:j + 1], py[j:j + 1], dz[j:j + 1]), full=True)
        kap[:, j] = one.f_raw           # inf where not good or singular
        good[:, j] = one.worst == 0
    masked = np.where(good, kap, -np.inf)
    worst = np.where(good.any(axis=1), np.argmax(masked, axis=1), -1)   # argmax: the first point
    fmax = np.where(good.any(axis=1), masked.max(axis=1), -1.0)
    # the cap terms added in point order, as the kernel adds them (accumulate is sequential)
    cap = np.add.accumulate(np.where(good, np.maximum(0.0, s.cap - 1.0 / kap), s.cap), axis=1)[:, -1]
    return fmax, worst, cap, good.all(axis=1)


@pytest.mark.parametrize("params", [{}, {"kappa_max": 2.0}, {"kappa_max": 1.9}])
@pytest.mark.slow
def test_shortcut_changes_no_output(params):
    prob = DeltaCyl(**params)
    kern = problem_module.kernel_module()
    s = prob.settings
    X = _near_optimum(prob, 1)
    offsets = sample_offsets(s.H)
    fmax, worst, cap, all_good = _point_by_point(kern, X, s, offsets)
    full = kern.evaluate_terms(X, s, full=True)
    assert np.array_equal(full.terms[:, 5], cap)
    assert np.array_equal(full.f_raw, np.where(all_good, fmax, np.inf))
    assert np.array_equal(full.worst, worst)
    # the evaluation mode: the same terms; the same f_raw and worst point, or (inf, -1) where
    # it skipped the rest of an infeasible design
    quick = kern.evaluate_terms(X, s, full=False)
    assert np.array_equal(quick.terms, full.terms)
    feas = full.violation == 0.0
    same = (quick.f_raw == full.f_raw) & (quick.worst == full.worst)
    cut = np.isinf(quick.f_raw) & (quick.worst == -1) & ~feas
    assert np.all(same | cut)
    assert same[feas].all()
    assert feas.sum() > (200 if not params else 10)
    # and the numpy path agrees to its tolerance
    ref = prob.terms(X, backend="numpy")
    assert np.array_equal(ref.violation == 0.0, feas)
    assert full.terms == pytest.approx(ref.terms, rel=1e-10, abs=1e-13)
    both = np.isfinite(ref.f_raw)
    assert np.array_equal(np.isfinite(full.f_raw), both)
    assert full.f_raw[both] == pytest.approx(ref.f_raw[both], rel=1e-12)
    ev = prob.evaluate(X)
    assert np.array_equal(ev.f, np.where(feas, full.f_raw, np.inf))


def test_ties_go_to_the_first_point():
    prob = DeltaCyl()
    kern = problem_module.kernel_module()
    s = prob.settings
    px, py, dz = sample_offsets(s.H)
    # repeated points have bit-identical kappa: the worst is the first copy of the largest
    idx = np.array([5, 68, 3, 11, 68, 14, 0, 68, 11, 14, 60, 8, 8])
    offsets = (px[idx], py[idx], dz[idx])
    X = _near_optimum(prob, 2)
    fmax, worst, cap, _ = _point_by_point(kern, X, s, offsets)
    for full in (True, False):
        t = kern.evaluate_terms(X, s, offsets, full=full)
        feas = t.violation == 0.0
        assert np.array_equal(t.terms[:, 5], cap)
        assert np.array_equal(t.f_raw[feas], fmax[feas])
        assert np.array_equal(t.worst[feas], worst[feas])
    assert not set(worst[feas]) & {4, 7, 8, 9, 12}         # never a later copy
    assert np.isin(worst[feas], [1, 3, 5, 11]).sum() > 200  # the largest kappa is a repeated point


@pytest.mark.slow
def test_the_bound_is_above_kappa_and_lets_most_points_go():
    """`_kappa2_bound` holds kappa^2 from above, and is below the design's largest kappa^2 at
    most points near the optimum (where the shortcut skips their eigenvalues)."""
    prob = DeltaCyl()
    kern = problem_module.kernel_module()
    X = _near_optimum(prob, 3)
    pa = point_arrays(X, prob.settings)
    ok = pa.good.all(axis=1)
    J = pa.jacobian()[ok]
    G = np.einsum("...ik,...jk->...ij", J, J).reshape(-1, 3, 3)
    g = [np.ascontiguousarray(G[:, r, c]) for r, c in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
    kb = np.empty(len(G))
    kern._kappa2_bounds(len(G), *g, kb)
    kap2 = (pa.kappa[ok] ** 2).ravel()
    assert np.all(np.isfinite(kb))
    assert np.all(kap2 * (1.0 + 1e-9) <= kb)          # an upper bound, with most of its margin
    fmax2 = np.repeat(pa.kappa[ok].max(axis=1) ** 2, pa.kappa.shape[1])
    assert np.mean(kb < fmax2) > 0.8
