"""delta-cyl and orthoglide-cube: the constraint vector (issue 22) against the violation and the reference.

For both problems and both code paths (compiled kernel, numpy fallback):

- ``_violation_of(_constraints(X))`` is the violation of ``_evaluate`` bit for bit, and
  feasibility read from G (every g <= 0) is feasibility of the violation (violation == 0);
- the values of G (and of delta-cyl's kappa per point) agree with the separately written
  per-point references (``reference.py``, SVD and explicit vectors), placeholders included;
- G is the signed quantity, smooth where the model is: central differences of G agree with
  central differences of the reference (relative 1e-6). A column is skipped at a design where
  the reference's forward and backward differences differ by more than 1e-3 (relative, floor
  1): a kink (abs, the order of singular values, an arm or cone limit crossed by the
  reference's own abs) or a jump to a placeholder lies within the step there.
"""

from __future__ import annotations

import numpy as np
import pytest
from pkmbench_problems.delta_cyl import DeltaCyl
from pkmbench_problems.delta_cyl import problem as delta_problem
from pkmbench_problems.delta_cyl.reference import reference_constraints as delta_reference
from pkmbench_problems.orthoglide_cube import OrthoglideCube
from pkmbench_problems.orthoglide_cube import problem as ortho_problem
from pkmbench_problems.orthoglide_cube.model import C_STAR, L_STAR
from pkmbench_problems.orthoglide_cube.reference import reference_constraints as ortho_reference

DELTA_BACKENDS = ["numba", "numpy"] if delta_problem.kernel_module() is not None else ["numpy"]
ORTHO_BACKENDS = ["numba", "numpy"] if ortho_problem.kernel_module() is not None else ["numpy"]
# the spec's check designs
DELTA_CHECKS = [(1.2, 1.8, 0.6, 1.2), (1.21, 1.77, 0.57, 1.19), (1.15, 1.82, 0.65, 1.26), (1.08, 1.85, 0.6, 1.25),
                (1.16, 1.77, 0.7, 1.13), (1.2, 1.9, 0.6, 1.2), (1.15, 1.85, 0.6, 1.15), (1.0, 1.9, 0.5, 1.2),
                (1.5, 1.5, 0.2, 1.0), (1.2, 1.8, 0.6, 0.3), (0.3, 2.5, 0.9, 2.5), (1.0, 1.0, 0.0, 0.5)]
XS = (L_STAR, C_STAR, C_STAR, C_STAR)
ORTHO_CHECKS = [(L_STAR * (1 + 1e-9),) + XS[1:], (L_STAR * (1 - 1e-6),) + XS[1:], (2.0, 0, 0, 0),
                (2.0, 0.13, 0.13, 0.13), (1.8, 0.1, 0.2, 0.15), (2.5, -0.3, 0.2, 0.1), (1.6, 0.134, 0.134, 0.134),
                (1.5, 0.134, 0.134, 0.134), (1.0, 0, 0, 0), (2.0, 0.5, 0.5, 0.5), (1.2, -0.8, 0.9, 0)]


def _designs(prob, center, n_uniform, n_near, seed):
    """Uniform designs, designs about ``center`` (where the feasible ones are), the box's corners
    and designs on its faces (each coordinate at a bound with probability 1/2)."""
    rng = np.random.default_rng(seed)
    lo, hi = prob.lower, prob.upper
    uni = lo + rng.random((n_uniform, 4)) * (hi - lo)
    near = np.clip(np.asarray(center) + rng.normal(0.0, 0.02, (n_near, 4)) * (hi - lo), lo, hi)
    corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(4, -1).T
    faces = lo + rng.random((200, 4)) * (hi - lo)
    snap = rng.random((200, 4)) < 0.5
    faces = np.where(snap, np.where(rng.random((200, 4)) < 0.5, lo, hi), faces)
    return np.vstack([uni, near, corners, faces])


def _check_bits(prob, G, v_from_G, v, n_feasible_min):
    assert G.shape == (len(v), len(prob.constraint_names))
    assert len(set(prob.constraint_names)) == G.shape[1]
    assert np.isfinite(G).all()
    assert v_from_G.tobytes() == v.tobytes()                     # bit for bit, signed zeros included
    assert np.array_equal((G <= 0.0).all(axis=1), v == 0.0)
    assert (v == 0.0).sum() >= n_feasible_min
    # the override is needed: numpy's pairwise sum of the positive parts is not the spec's sum
    assert (np.maximum(G[:2000], 0.0).sum(axis=1) != v[:2000]).any()


def _fd_check(paths, X, h, refs_of):
    """Central differences of each path's columns against the reference's, per design.

    ``paths``: {backend: (values at X + h u, values at X - h u)}, each a function of (design
    index, names) giving the values of those columns; ``refs_of(i)``: the reference's
    {name: value} at X[i], X[i] + h u, X[i] - h u. A column is skipped where the reference's
    forward and backward differences differ by more than 1e-3 (relative, floor 1). Asserts
    agreement to 1e-6 (relative, floor 1), few skips, and mostly non-zero derivatives.
    """
    n_cmp = n_skip = 0
    derivs = []
    worst = dict.fromkeys(paths, 0.0)
    for i in range(len(X)):
        refs = refs_of(i)
        names = list(refs[0])
        rc, rp, rm = (np.array([ref[n] for n in names]) for ref in refs)
        fwd, bwd, cd_r = (rp - rc) / h, (rc - rm) / h, (rp - rm) / (2.0 * h)
        smooth = np.abs(fwd - bwd) <= 1e-3 * np.maximum(1.0, np.abs(cd_r))
        n_cmp += int(smooth.sum())
        n_skip += int((~smooth).sum())
        derivs.append(cd_r[smooth])
        for backend, (plus, minus) in paths.items():
            cd_v = (plus(i, names) - minus(i, names)) / (2.0 * h)
            err = np.abs(cd_v - cd_r) / np.maximum(1.0, np.abs(cd_r))
            worst[backend] = max(worst[backend], float(err[smooth].max(initial=0.0)))
    assert max(worst.values()) <= 1e-6, worst
    assert n_skip <= 0.02 * n_cmp, (n_skip, n_cmp)
    # not vacuous: most compared derivatives are far from 0 (the exceptions: placeholders, and
    # columns that depend on one variable only, such as the budget or a cone column along u)
    assert (np.abs(np.concatenate(derivs)) > 1e-3).mean() > 0.5


def _directions(prob, X, seed):
    u = np.random.default_rng(seed).normal(size=X.shape)
    return u * (prob.upper - prob.lower) / np.linalg.norm(u, axis=1, keepdims=True)


# ---------------------------------------------------------------------------------------------
# delta-cyl


@pytest.fixture(scope="module")
def delta():
    p = DeltaCyl()
    p.warm()
    return p


@pytest.mark.parametrize("backend", DELTA_BACKENDS)
@pytest.mark.parametrize("params", [{}, {"kappa_max": 2.5, "theta_min_deg": -25.0, "gamma_max_deg": 35.0,
                                         "H": 0.6}])
@pytest.mark.slow
def test_delta_violation_from_constraints_is_bit_for_bit(backend, params):
    """catches: a summation order other than the path's (pairwise vs sequential), an arm term
    counted at a leg that does not reach, the assembly placeholder leaking into the violation,
    G clipped at 0 or built with other arithmetic than _evaluate, a non-finite G at a bad point,
    a parameter (H, kappa_max, angle limits) not passed to G."""
    delta = DeltaCyl(**params)
    n = (10_000 if backend == "numba" else 1_000) if not params else 500
    X = np.vstack([DELTA_CHECKS, _designs(delta, DeltaCyl().best_known().x, n, n // 5 if not params else n, 1)])
    if backend == delta.backend:             # the hooks themselves
        G, v = delta._constraints(X), delta._evaluate(X)[1]
        v_from_G = delta._violation_of(G)
    else:
        G, v = delta.constraints(X, backend=backend)[0], delta._evaluate_numpy(X)[1]
        v_from_G = delta.violation_of(G, backend=backend)
    _check_bits(delta, G, v_from_G, v, n // 50)
    if params:
        return
    # the check designs' spec violations
    assert v[:12] == pytest.approx([0, 0, 0, 0, 0, 0.1, 0.0493178186, 0.8018311763, 0.2569042081,
                                    23.8918276187, 144.5188957142, 19.7083650028], abs=1e-10)


@pytest.mark.parametrize("backend", DELTA_BACKENDS)
@pytest.mark.slow
def test_delta_pointwise_max_is_f(delta, backend):
    """catches: V from other eigenvalues than f (not bit for bit), a point dropped or out of order,
    inf/NaN at a point that is not good, a placeholder other than kappa_max."""
    X = _designs(delta, delta.best_known().x, 100, 500, 2)
    if backend == delta.backend:
        f, V = delta._evaluate(X)[0], delta._pointwise(X)
        G = delta._constraints(X)
    else:
        f = delta._evaluate_numpy(X)[0]
        G, V = delta.constraints(X, backend=backend)
    feas = np.isfinite(f)
    assert feas.sum() > 100
    assert np.isfinite(V).all() and V.shape == (len(X), 75)
    assert np.array_equal(V[feas].max(axis=1), f[feas])
    # points that are not good (cap column == 1 / kappa_max exactly): kappa_max
    cap = G[:, 1 + 13 * 75:]
    assert np.all(V[cap == 0.01] == 100.0)
    assert (cap == 0.01).sum() > 1000


def _delta_value(G, V, cols, i, name):
    return V[i, int(name[6:-1])] if name.startswith("kappa") else G[i, cols[name]]


def _assert_close(got, ref, names, rel=1e-9, abs_=1e-12):
    bad = np.abs(got - ref) > rel * np.abs(ref) + abs_
    assert not bad.any(), [(names[k], got[k], ref[k]) for k in np.nonzero(bad)[0][:5]]


@pytest.mark.slow
def test_delta_constraints_match_the_reference(delta):
    """catches: a wrong sign or scaling of a term (radians, sine units, det of beta / b), legs or
    points in another column order, a wrong placeholder, kappa per point of another point."""
    cols = {name: i for i, name in enumerate(delta.constraint_names)}
    rng = np.random.default_rng(3)
    X = np.vstack([DELTA_CHECKS, _designs(delta, delta.best_known().x, 60, 60, 4)[:120]])
    rows, names, ref = [], [], []
    for i, x in enumerate(X):
        pts = range(75) if i < len(DELTA_CHECKS) else rng.choice(75, 3, replace=False)
        r = delta_reference(x, delta.params, pts)
        rows += [i] * len(r)
        names += list(r)
        ref += list(r.values())
    rows, ref = np.array(rows), np.array(ref)
    is_kappa = np.array([n.startswith("kappa") for n in names])
    col = np.array([0 if k else cols[n] for n, k in zip(names, is_kappa)])
    point = np.array([int(n[6:-1]) if k else 0 for n, k in zip(names, is_kappa)])
    is_cap = np.array([n.startswith("cap") for n in names])
    placeholder = (ref == 2.0) | (is_cap & (ref == 0.01)) | (is_kappa & (ref == 100.0))
    huge = is_kappa & (ref > 1e6) & ~placeholder          # near-singular J: kappa * eps > 1e-10
    plain = ~placeholder & ~huge
    for b in DELTA_BACKENDS:
        G, V = delta.constraints(X, backend=b)
        got = np.where(is_kappa, V[rows, point], G[rows, col])
        assert np.array_equal(got[placeholder], ref[placeholder])
        assert np.all(got[huge] > 1e5)
        _assert_close(got[plain], ref[plain], [n for n, k in zip(names, plain) if k])
    assert len(names) > 12 * 1051 and placeholder.sum() > 1000


@pytest.mark.slow
def test_delta_constraints_are_smooth_like_the_reference(delta):
    """catches: max(0, g) instead of g (derivative 0 where the reference's is not), a quantity
    computed at another point or leg, a clipped or frozen quantity (theta, det, lambda, kappa)."""
    cols = {name: i for i, name in enumerate(delta.constraint_names)}
    rng = np.random.default_rng(5)
    X = _designs(delta, delta.best_known().x, 150, 150, 6)[:300]
    h = 1e-5
    u = _directions(delta, X, 7)
    Xp, Xm = X + h * u, X - h * u        # at most 1e-5 of the span outside the box: the model is defined
    pts = [rng.choice(75, 3, replace=False) for _ in X]

    def getter(G, V):
        return lambda i, names: np.array([_delta_value(G, V, cols, i, n) for n in names])

    paths = {}
    for b in DELTA_BACKENDS:
        paths[b] = (getter(*delta.constraints(Xp, backend=b)), getter(*delta.constraints(Xm, backend=b)))
    _fd_check(paths, X, h, lambda i: [delta_reference(x, delta.params, pts[i]) for x in (X[i], Xp[i], Xm[i])])


# ---------------------------------------------------------------------------------------------
# orthoglide-cube


@pytest.fixture(scope="module")
def ortho():
    p = OrthoglideCube()
    p.warm()
    return p


@pytest.mark.parametrize("backend", ORTHO_BACKENDS)
@pytest.mark.parametrize("params", [{}, {"n_grid": 3, "psi_lo": 0.6, "psi_hi": 1.8}])
@pytest.mark.slow
def test_ortho_violation_from_constraints_is_bit_for_bit(backend, params):
    """catches: design_terms' order not followed (the kernel adds the undefined points' 1s first),
    the assembly placeholder counted at an unreachable point, a closed-form value left above 0
    where the kernel's shortcut reports 0, G clipped at 0, a non-finite G at a singular point."""
    prob = OrthoglideCube(**params)
    n = 10_000 if backend == "numba" and not params else 1_000
    # and designs within 3e-9 of x*, where the bounds are reached: there the kernel's shortcut
    # reports terms of 0 where the closed form is above 0 by rounding (in about 1 design in 160)
    rng = np.random.default_rng(13)
    m = n // 4
    edge = np.column_stack([L_STAR * (1.0 + rng.uniform(-3e-9, 3e-9, m)), C_STAR + rng.uniform(-1e-9, 1e-9, (m, 3))])
    X = np.vstack([ORTHO_CHECKS, _designs(prob, XS, n, n // 5, 7), edge])
    if backend == prob.backend:              # the hooks themselves
        G, v = prob._constraints(X), prob._evaluate(X)[1]
        v_from_G = prob._violation_of(G)
    else:
        t = prob.terms(X, backend=backend)
        G, v = prob.constraints(X, backend=backend), t[:, 0] + t[:, 1] + t[:, 2] + t[:, 3]
        v_from_G = prob.violation_of(G, backend=backend)
    _check_bits(prob, G, v_from_G, v, n // 20)
    if not params:
        assert v[:11] == pytest.approx([0, 0.0000033750, 0.0690449676, 0, 0, 0, 0, 0.1208101212, 10.3029699485,
                                        4.0795936571, 229.3621545901], abs=1e-10)


@pytest.mark.slow
def test_ortho_constraints_match_the_reference(ortho):
    """catches: psi from J^-1 instead of J (1 - psi_min / psi_lo with the wrong psi), legs in
    another order, -det N with the wrong sign, a wrong placeholder at unreachable points, a
    kernel cap at 0 beyond rounding."""
    cols = {name: i for i, name in enumerate(ortho.constraint_names)}
    rng = np.random.default_rng(8)
    X = np.vstack([ORTHO_CHECKS, _designs(ortho, XS, 60, 60, 9)[:120]])
    rows, names, ref = [], [], []
    for i, x in enumerate(X):
        pts = None if i < len(ORTHO_CHECKS) else rng.choice(125, 4, replace=False)
        r = ortho_reference(x, points=pts)
        rows += [i] * len(r)
        names += list(r)
        ref += list(r.values())
    rows, ref = np.array(rows), np.array(ref)
    col = np.array([cols[n] for n in names])
    placeholder = ref == 1.0                 # undefined psi or N: exactly
    for b in ORTHO_BACKENDS:
        got = ortho.constraints(X, backend=b)[rows, col]
        assert np.array_equal(got[placeholder], ref[placeholder])
        _assert_close(got[~placeholder], ref[~placeholder], [n for n, k in zip(names, ~placeholder) if k])
    assert len(names) > 11 * 750 and placeholder.sum() > 100


@pytest.mark.slow
def test_ortho_constraints_are_smooth_like_the_reference(ortho):
    """catches: max(0, g) instead of g, psi_min and psi_max swapped, a quantity of another point,
    the kernel's cap at 0 applied beyond rounding (it would freeze g where the reference moves)."""
    cols = {name: i for i, name in enumerate(ortho.constraint_names)}
    rng = np.random.default_rng(10)
    X = _designs(ortho, XS, 150, 150, 11)[:300]
    h = 1e-5
    u = _directions(ortho, X, 12)
    Xp, Xm = X + h * u, X - h * u
    pts = [rng.choice(125, 3, replace=False) for _ in X]

    def getter(G):
        return lambda i, names: G[i, [cols[n] for n in names]]

    paths = {b: (getter(ortho.constraints(Xp, backend=b)), getter(ortho.constraints(Xm, backend=b)))
             for b in ORTHO_BACKENDS}
    _fd_check(paths, X, h, lambda i: [ortho_reference(x, points=pts[i]) for x in (X[i], Xp[i], Xm[i])])
