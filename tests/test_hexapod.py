"""hexapod: the spec's check values and oracles, the three code paths, G / pointwise rules, best known."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import pkmbench
from pkmbench_problems.hexapod import Hexapod, model
from pkmbench_problems.hexapod import problem as problem_module
from pkmbench_problems.hexapod.problem import INSTANCES, embed, srh_optimal, tern_isotropic
from pkmbench_problems.hexapod.reference import design_terms, pose_state, leg_data, reference_evaluate

XT = np.array(tern_isotropic())
XS = np.array(srh_optimal())
T10, T15 = math.radians(10.0), math.radians(15.0)
# j: (lengths l_1..l_6, kappa, min leg distance) of x_t* (spec, check values per pose)
POSE_CHECKS = {
    0: ((1.2124355653,) * 6, 1.0, 0.7071067812),
    1: ((1.3612231867, 1.0803108053, 1.2288205727, 1.3612231867, 1.0803108053, 1.2288205727), 1.3238649224,
        0.6264451669),
    3: ((1.1454300944, 1.1454300944, 1.3805722717, 1.1454300944, 1.1454300944, 1.3805722717), 1.3107494720,
        0.6598705524),
    5: ((1.3379088160,) * 6, 1.2857142857, 0.7588342269),
    6: ((1.1090536506,) * 6, 1.4, 0.6343808197),
    7: ((1.2124355653, 1.3100955063, 1.2950970310, 1.2124355653, 1.1265995320, 1.1438096088), 1.4944412537,
        0.6487735703),
    9: ((1.1096070332, 1.1700713815, 1.2645749673, 1.3302410383, 1.2594146296, 1.1644923354), 1.3916008179,
        0.6344842725),
    11: ((1.1061218412, 1.3611727177, 1.1061218412, 1.3611727177, 1.1061218412, 1.3611727177), 1.6025948585,
         0.7001223635),
    12: ((1.3175511727, 1.1577372768, 1.3175511727, 1.1577372768, 1.3175511727, 1.1577372768), 2.4653067156,
         0.6322151241),
    13: ((1.0793800696, 1.3604846426, 0.9560440380, 1.0793800696, 1.3604846426, 0.9560440380), 1.7838771967,
         0.5067493259),
    20: ((1.4194853523, 1.1528579866, 1.5053171750, 1.4194853523, 1.1528579866, 1.5053171750), 1.5664185100,
         0.6587089661),
    21: ((1.4118849013, 1.1393256577, 1.1973809961, 1.0688570538, 1.3362697718, 1.3245178915), 3.2852313541,
         0.5640643348),
    27: ((1.2049567592, 1.1775638226, 1.4365977290, 1.2976723718, 1.3026984690, 1.0603093227), 3.6675097175,
         0.5762443927),
    28: ((1.0039815455, 1.4072406989, 1.2568817349, 1.4587307607, 1.0504063369, 1.2681944642), 2.1131889314,
         0.5963542283),
}
POSE_ROWS = {1: (0.2, 0, 0, 0, 0, 0), 3: (0, 0.2, 0, 0, 0, 0), 6: (0, 0, -0.2, 0, 0, 0), 7: (0, 0, 0, T10, 0, 0),
             12: (0, 0, 0, 0, 0, -T15), 13: (-0.2, -0.2, -0.2, 0, 0, 0), 27: (0, 0, 0, T10, T10, -T15)}
J7 = [(0.7071067812, -0.4082482905, 0.5773502692, 0.0, -0.8164965809, -0.5773502692),
      (-0.6543961153, -0.3878584548, 0.6491005649, 0.8653927024, -0.5981569184, 0.5150348384),
      (0.0, 0.7542235048, 0.6566177768, 0.6315675438, 0.4642988826, -0.5333165548),
      (0.7071067812, -0.4082482905, 0.5773502692, 0.0, 0.8164965809, 0.5773502692),
      (-0.7609815073, -0.4276744853, 0.4878541587, -0.6793751079, 0.5068065090, -0.6154373709),
      (0.0, 0.8769871819, 0.4805137696, -0.3930530357, -0.3397745449, 0.6201235833)]
XT_LC1 = XT.copy()
XT_LC1[7] = 1.0
XT_BB = XT.copy()
XT_BB[3], XT_BB[4] = 0.0, XT[4] - XT[3]
XS_LC = XS.copy()
XS_LC[4] = 0.9
XS_20 = np.array(srh_optimal(phi_p=math.radians(20.0)))
XR = np.array(embed(XT, "free-r"))
XR[3:24:4] = 0.8
XR[-1] = 0.8 / math.sqrt(2.0)
GOOD_TERN = np.array([-0.7, -2.07, 1.78, 1.52, 2.3, 2.0, 1.64, 0.96])
# instance, x, f (None: inf), violation, non-zero terms, f_raw
DESIGN_CHECKS = [
    ("srh-home", XS, math.sqrt(2), 0.0, {}, 1.4142135624),
    ("srh-home", XS_LC, 1.5713484026, 0.0, {}, 1.5713484026),
    ("srh-home", (0.3, 1.2, 1.5, 1.2, 1.1), None, 3.0, {"interference": 3.0}, 1.5720540920),
    ("srh-home", XS_20, None, 3.0, {"interference": 3.0}, 1.4142135624),
    ("srh-home", (0, 0.8, 1.5, 1, 1), None, 3.0, {"interference": 3.0}, 1.5308199554),
    ("srh-workspace", XS, None, 0.4510910064, {"stroke": 0.4510910064}, 1.8605021447),
    ("srh-workspace", (1, 0.03, 1.8, 1.5, 1), None, 4.9067474500, {"interference": 4.9067474500}, 1.6795503673),
    ("tern-home", XT, 1.0, 0.0, {}, 1.0),
    ("tern-home", XT_LC1, 1.4142135624, 0.0, {}, 1.4142135624),
    ("tern-home", XT_BB, None, 3.0, {"interference": 3.0}, 1.0),
    ("tern-home", (0.2, 1, 1.2, 2, 2.9, 1.7, 1, 0.8), 12.1398822268, 0.0, {}, 12.1398822268),
    ("tern-workspace", XT, None, 1.0487715212, {"stroke": 0.7153676971, "cone_platform": 0.3334038241},
     3.6675097175),
    ("tern-workspace", GOOD_TERN, 1.6229881266, 0.0, {}, 1.6229881266),
    ("free-home", embed(XT, "free"), 1.0, 0.0, {}, 1.0),
    ("free-workspace", embed(GOOD_TERN, "free"), 1.6229881266, 0.0, {}, 1.6229881266),
    ("free-r-home", embed(XT, "free-r"), 1.0, 0.0, {}, 1.0),
    ("free-r-home", XR, 1.2600292250, 0.0, {}, 1.2600292250),
]


@pytest.fixture(scope="module")
def probs() -> dict[str, Hexapod]:
    out = {inst: Hexapod.from_instance(inst) for inst in INSTANCES}
    out["tern-home"].warm()
    return out


def _random(p, n, seed):
    rng = np.random.default_rng(seed)
    return p.lower + rng.random((n, p.dim)) * (p.upper - p.lower)


def _near(p, n, seed, scale=0.02):
    """Designs near the instance's best-known witness (so that a fair share is feasible), in the box."""
    rng = np.random.default_rng(seed)
    x = np.array(p.best_known().x)
    return np.clip(x + scale * (p.upper - p.lower) * rng.normal(size=(n, p.dim)), p.lower, p.upper)


def test_pose_check_values():
    """Leg lengths, kappa and minimum leg distance of x_t* at the spec's 14 poses, and the pose rows.

    catches: a wrong pose order or sign (corner order, +-theta), Rodrigues with the transposed
    rotation, a wrong leg numbering of the terns, a segment distance that is really a line distance.
    """
    s = Hexapod(layout="tern", poses="workspace").settings
    for j, row in POSE_ROWS.items():
        np.testing.assert_allclose(s.poses[j], row, atol=1e-10)
    pa = model.pose_arrays(XT[None], s)
    for j, (lens, kap, dmin) in POSE_CHECKS.items():
        np.testing.assert_allclose(pa.ell[0, j], lens, atol=1e-10)
        assert abs(pa.kappa[0, j] - kap) < 1e-9
        assert abs(pa.dist[0, j].min() - dmin) < 1e-10
    np.testing.assert_allclose(pa.J[0, 7], J7, atol=1e-10)


@pytest.mark.parametrize("backend", ["kernel", "numpy"])
def test_design_check_values(probs, backend):
    """Every per-design check value of the spec: f, violation, the non-zero terms and f_raw (to 1e-10).

    catches: a term summed over the wrong items (stroke per pose instead of per leg, cones without
    the platform-frame rotation), f finite at an infeasible design, a wrong embedding of tern in free/free-r.
    """
    for inst, x, f, v, terms, f_raw in DESIGN_CHECKS:
        p = probs[inst]
        X = np.asarray(x, float)[None]
        fe, ve = p._evaluate(X) if backend == "kernel" else p._evaluate_numpy(X)
        assert abs(ve[0] - v) < 1e-10, (inst, x)
        if f is None:
            assert fe[0] == np.inf and ve[0] > 0.0
        else:
            assert ve[0] == 0.0 and abs(fe[0] - f) < 1e-10, (inst, x, fe[0])
        diag = p._diagnostics(X)
        for name in model.TERMS:
            assert abs(diag[name][0] - terms.get(name, 0.0)) < 1e-10, (inst, name)
        assert abs(diag["f_raw"][0] - f_raw) < 1e-10


def test_isotropy_and_srh_families():
    """kappa = 1 to 1e-12 and J^T J = 2 I on the isotropic tern family; sqrt 2 and spectrum (1.5 x4, 3 x2) on srh.

    catches: L_c applied to the wrong columns (or squared), the moment b x s instead of (Q b) x s, a
    closed form that is not isotropic, an eigenvalue routine that loses accuracy where eigenvalues coincide.
    """
    rng = np.random.default_rng(1)
    p = Hexapod(layout="tern", poses="home")
    X = np.array([tern_isotropic(h, b, db, e) for h, b, db, e in
                  zip(rng.uniform(0.6, 2.0, 100), rng.uniform(-3, 3, 100), rng.uniform(-3, 3, 100),
                      rng.choice([-1.0, 1.0], 100))])
    pa = model.pose_arrays(X, p.settings)
    G = np.einsum("nki,nkj->nij", pa.J[:, 0], pa.J[:, 0])
    assert np.abs(G - 2.0 * np.eye(6)).max() < 1e-13
    assert np.abs(pa.kappa[:, 0] - 1.0).max() < 1e-12
    assert np.abs(p._pointwise(X)[:, 0] - 1.0).max() < 1e-12     # the kernel's eigenvalues
    assert abs(p._evaluate(XT[None])[0][0] - 1.0) < 1e-12
    ps = Hexapod(layout="srh", poses="home")
    Xs = np.array([srh_optimal(h, ph, sg) for h, ph, sg in
                   zip(rng.uniform(0.6, 2.0, 100), rng.uniform(0, 1, 100), rng.choice([-1.0, 1.0], 100))])
    pa = model.pose_arrays(Xs, ps.settings)
    w = np.linalg.eigvalsh(np.einsum("nki,nkj->nij", pa.J[:, 0], pa.J[:, 0]))
    np.testing.assert_allclose(w, np.tile([1.5, 1.5, 1.5, 1.5, 3.0, 3.0], (100, 1)), atol=1e-13)
    assert np.abs(ps._pointwise(Xs)[:, 0] - math.sqrt(2.0)).max() < 1e-12


def test_srh_bound_sampled():
    """No random srh design has kappa below sqrt 2 at home (spec item 4), in the kernel's pointwise values.

    catches: an srh expansion that is not D3 (e.g. the mirrored legs with +phi), or a kappa that is too small.
    """
    p = Hexapod(layout="srh", poses="home")
    V = p._pointwise(_random(p, 20_000, 2))
    assert V.min() >= math.sqrt(2.0) - 1e-12


def test_jacobian_against_finite_differences():
    """J_raw against central differences (step 1e-6) of the per-pose reference's leg lengths, 4 layouts.

    catches: a sign or transpose error in the moment rows, omega taken in the platform frame, a wrong C.
    """
    rng = np.random.default_rng(3)
    worst = 0.0
    for lay in model.LAYOUTS:
        p = Hexapod(layout=lay, poses="home")
        X = _random(p, 8, 4)
        for x in X:
            q = np.concatenate([rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.3, 0.3, 3)])
            Q = model.rotations(q[None])[0]
            s = dataclasses.replace(p.settings, poses=q[None], Q=Q[None])
            J = model.pose_arrays(x[None], s).J[0, 0].copy()
            J[:, 3:] *= x[-1]        # undo L_c
            legs, h = leg_data(x, lay), x[-2]
            e = 1e-6
            fd = np.empty((6, 6))
            for k in range(3):
                dq = np.zeros(6)
                dq[k] = e
                lp = _lengths(legs, h, q + dq, Q)
                lm = _lengths(legs, h, q - dq, Q)
                fd[:, k] = (lp - lm) / (2 * e)
                R = model.rotations(np.eye(6)[3 + k:4 + k] * e)[0]
                fd[:, 3 + k] = (_lengths(legs, h, q, R @ Q) - _lengths(legs, h, q, R.T @ Q)) / (2 * e)
            worst = max(worst, np.abs(fd - J).max() / np.abs(J).max())
    assert worst < 1e-8


def _lengths(legs, h, q, Q):
    C = np.array([q[0], q[1], h + q[2]])
    out = []
    for beta, alpha, R, rho in legs:
        a = np.array([R * math.cos(alpha), R * math.sin(alpha), 0.0])
        out.append(np.linalg.norm(C + Q @ np.array([rho * math.cos(beta), rho * math.sin(beta), 0.0]) - a))
    return np.array(out)


@pytest.mark.slow
def test_fast_paths_against_per_pose_reference(probs):
    """Kernel and numpy path against the per-pose reference on 1,988 designs (uniform and near the witnesses).

    1,976 home designs (494 per layout: half uniform in the box, half near the witness) and 12
    workspace designs (per layout one uniform, one near the witness, and the first design near
    the witness that the kernel calls feasible; the reference takes about 26 ms per workspace
    design, 0.45 s per 494 home designs); then kernel against numpy on 800 workspace designs.
    The picked designs compare f at a feasible workspace design of every layout (the earlier 24
    workspace designs had 2 feasible ones, both tern); violations are compared at every design.
    The witness itself is not used: it sits on active constraints, where the reference's
    rounding gives a violation of 1e-15 and the fast paths 0.
    catches: any formula that differs between the vectorised code and the pose-by-pose one (Ericson's
    segment distance against endpoint projections, eigvalsh/QL against SVD, per-leg stroke, cone frames
    at rotated poses, which only the workspace poses exercise); a kernel that calls an infeasible
    workspace design feasible.
    """
    checked = feasible = 0
    for inst in INSTANCES:
        p = probs[inst]
        if inst.endswith("home"):
            X = np.vstack([_random(p, 247, 5), _near(p, 247, 6, 0.02)])
        else:
            cand = _near(p, 60, 7, 0.002)
            ok = np.flatnonzero(p._evaluate(cand)[1] == 0.0)
            assert len(ok), inst
            X = np.vstack([_random(p, 1, 5), _near(p, 1, 6, 0.004), cand[ok[:1]]])
        fr, vr = reference_evaluate(p, X)
        for f, v in (p._evaluate(X), p._evaluate_numpy(X)):
            assert np.array_equal(v == 0.0, vr == 0.0), inst
            np.testing.assert_allclose(v, vr, rtol=1e-11, atol=1e-12)
            ok = vr == 0.0
            np.testing.assert_allclose(f[ok], fr[ok], rtol=1e-11)
            assert np.all(np.isinf(f[~ok]))
        checked += len(X)
        feasible += int((vr == 0.0).sum())
    assert checked == 1988 and 300 < feasible < 1700
    for lay in model.LAYOUTS:
        p = probs[f"{lay}-workspace"]
        X = np.vstack([_random(p, 100, 7), _near(p, 100, 8, 0.004)])
        fk, vk = p._evaluate(X)
        fn, vn = p._evaluate_numpy(X)
        assert np.array_equal(vk == 0.0, vn == 0.0)
        assert (vk == 0.0).sum() >= 5
        np.testing.assert_allclose(vk, vn, rtol=1e-10, atol=1e-11)
        ok = vk == 0.0
        np.testing.assert_allclose(fk[ok], fn[ok], rtol=1e-11)


@pytest.mark.parametrize("backend", ["kernel", "numpy"])
@pytest.mark.slow
def test_constraint_vector_rules(probs, backend, monkeypatch):
    """G and the pointwise values, both backends: violation_of(G) == _evaluate's violation bit for bit,
    violation 0 exactly when every g <= 0, V.max == f bit for bit where feasible, all finite, names match.

    catches: an evaluation mode that adds the positive items in another order than G's columns, a cap
    shortcut that drops a positive cap item, a pointwise kappa from another eigenvalue routine than f's.
    """
    if backend == "numpy":
        monkeypatch.setattr(problem_module, "kernel_module", lambda: None)
    for inst in ("srh-home", "tern-home", "free-r-home", "srh-workspace", "tern-workspace", "free-workspace"):
        p = probs[inst]
        m = 150 if backend == "kernel" or inst.endswith("home") else 40
        X = np.vstack([_random(p, m, 9), _near(p, m, 10, 0.004)])
        f, v = p._evaluate(X)
        G = p._constraints(X)
        V = p._pointwise(X)
        assert G.shape == (2 * m, len(p.constraint_names)) and np.isfinite(G).all() and np.isfinite(V).all()
        assert np.array_equal(p._violation_of(G), v)
        assert np.array_equal(v == 0.0, (G <= 0.0).all(axis=1))
        ok = v == 0.0
        assert ok.sum() >= 5 and (~ok).sum() >= 5, inst
        assert np.array_equal(V.max(axis=1)[ok], f[ok])
        # the named columns hold what their names say: one cap column per pose, stroke per leg
        sl = model.term_slices(p.settings.n_poses)
        assert p.constraint_names[sl["cap"]][-1] == f"cap[pose {p.settings.n_poses - 1}]"
        np.testing.assert_allclose(G[:, sl["cap"]], p.settings.cap - 1.0 / V, rtol=0, atol=1e-12)


def test_best_known_witnesses(probs):
    """Every instance's witness is in the box, feasible, within 1e-8 (relative) of its f, in both paths;
    home values are the exact optima; a non-default parameter gives None.

    catches: an embedded witness with angles outside [-pi, pi], a witness rounded off an active constraint.
    """
    for inst in INSTANCES:
        p = probs[inst]
        bk = p.best_known()
        assert bk is not None and bk.x is not None, inst
        x = np.array(bk.x)
        assert ((x >= p.lower) & (x <= p.upper)).all(), inst
        for f, v in (p._evaluate(x[None]), p._evaluate_numpy(x[None])):
            assert v[0] == 0.0 and abs(f[0] - bk.f) <= 1e-8 * max(1.0, abs(bk.f)), inst
        assert bk.exact == inst.endswith("home")
    assert probs["srh-home"].best_known().f == math.sqrt(2.0)
    assert probs["free-r-home"].best_known().f == 1.0
    assert Hexapod(layout="tern", poses="workspace", d_min=0.11).best_known() is None


def test_symmetries_and_embeddings(probs):
    """90-degree rotation and mirror of all angles (workspace), leg permutation, srh -> tern (exact f_raw),
    tern -> free -> free-r embeddings.

    catches: a pose set that is not invariant (a wrong corner), mirror sign errors, an embedding mismatch.
    """
    p = probs["tern-workspace"]
    X = np.vstack([_random(p, 100, 11), _near(p, 100, 12)])
    ang = [0, 1, 3, 4]
    f0, v0 = p._evaluate(X)
    Xr = X.copy()
    Xr[:, ang] = np.mod(Xr[:, ang] + math.pi / 2 + math.pi, 2 * math.pi) - math.pi
    Xm = X.copy()
    Xm[:, ang] = -Xm[:, ang]
    for Y in (Xr, Xm):
        f1, v1 = p._evaluate(Y)
        assert np.array_equal(v0 == 0.0, v1 == 0.0)
        np.testing.assert_allclose(v1, v0, atol=1e-9)
        np.testing.assert_allclose(f1[v0 == 0], f0[v0 == 0], rtol=1e-11)
    pf = probs["free-workspace"]
    Xf = np.array([embed(x, "free") for x in X])
    ff, vf = pf._evaluate(Xf)
    np.testing.assert_allclose(vf, v0, atol=1e-11)
    np.testing.assert_allclose(ff[v0 == 0], f0[v0 == 0], rtol=1e-12)
    perm = np.random.default_rng(13).permutation(6)
    fp, vp = pf._evaluate(np.hstack([Xf[:, :18].reshape(-1, 6, 3)[:, perm].reshape(-1, 18), Xf[:, 18:]]))
    np.testing.assert_allclose(vp, vf, atol=1e-9)
    pr = probs["free-r-workspace"]
    Xr26 = np.array([embed(x, "free-r") for x in X])
    fr, vr = pr._evaluate(Xr26)
    assert np.array_equal(vr, vf) and np.array_equal(fr, ff)
    ps, pt = probs["srh-home"], probs["tern-home"]
    Xs = _random(ps, 200, 14)
    Xt = np.column_stack([Xs[:, 0], Xs[:, 1], Xs[:, 2], -Xs[:, 0], -Xs[:, 1], Xs[:, 2], Xs[:, 3], Xs[:, 4]])
    assert np.array_equal(ps._pointwise(Xs), pt._pointwise(Xt))


def test_dimensions_budget_and_registry():
    """d = 5, 8, 20, 26 by layout; default_budget = 2,000 d per instance; the entry point loads the class.

    catches: a class-level budget shared by all layouts, a missing entry point or package.
    """
    dims = {lay: Hexapod(layout=lay).dim for lay in model.LAYOUTS}
    assert dims == {"srh": 5, "tern": 8, "free": 20, "free-r": 26}
    assert [Hexapod(layout=lay).default_budget for lay in model.LAYOUTS] == [10_000, 16_000, 40_000, 52_000]
    assert type(pkmbench.get_problem("hexapod", layout="free-r", poses="workspace")) is Hexapod
    assert len(Hexapod(poses="workspace").constraint_names) == 6 + 28 * 29


def test_reference_agrees_on_a_check_value():
    """The per-pose reference by itself reproduces x_t*'s workspace terms (stroke, platform cone, f_raw).

    catches: a reference that silently shares a bug with the fast paths (it is built from its own formulas).
    """
    t = design_terms(XT, "tern", dict(Hexapod(poses="workspace").params))
    assert abs(t["stroke"] - 0.7153676971) < 1e-10 and abs(t["cone_platform"] - 0.3334038241) < 1e-10
    assert abs(t["f_raw"] - 3.6675097175) < 1e-9
    st = pose_state(leg_data(XT, "tern"), 0.7, XT[7], (0, 0, 0, T10, 0, 0))
    np.testing.assert_allclose(st["J"], J7, atol=1e-10)
