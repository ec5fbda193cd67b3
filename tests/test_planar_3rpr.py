"""planar-3rpr: the spec's check values, the closed-form optimum, the code paths, G / pointwise, best known."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pkmbench
from pkmbench_problems.planar_3rpr import Planar3RPR
from pkmbench_problems.planar_3rpr import kernel as kernel_mod
from pkmbench_problems.planar_3rpr.model import KAPPA_UNDEFINED, pose_arrays, pose_list
from pkmbench_problems.planar_3rpr.problem import budget_rule, isotropic_design
from pkmbench_problems.planar_3rpr.reference import design_terms, jacobian, reference_evaluate, workspace_poses
from pkmbench_problems.planar_3rpr.studies import STUDIES

INSTANCES = [(lay, ps) for lay in ("sym", "free") for ps in ("home", "workspace")]
XS = (3.0, 1.4, 1.3)
# spec, "Check values": j, pose, leg lengths, kappa, det J of design XS in sym-workspace
POSE_CHECKS = [
    (0, (0.0, 0.0, 0.0), (2.9966977062,) * 3, 1.0732093302, 1.9716114346),
    (1, (0.25, 0.0, 0.0), (2.9240335630, 3.2426069372, 2.8396512816), 1.1404247139, 1.9569300914),
    (10, (0.0, 0.5, 0.0), (2.5298545977, 3.1291834511, 3.3909641802), 1.2341548120, 1.9214917608),
    (19, (0.0, 0.0, math.pi / 6), (3.4746473215,) * 3, 1.1345564132, 1.6192383963),
    (26, (0.5, 0.0, math.pi / 6), (3.3741318790, 3.9610214780, 3.1456422143), 1.2798331285, 1.5822570163),
    (45, (0.5, 0.0, -math.pi / 6), (2.3752967604, 2.9729757310, 2.1796347146), 1.3068127599, 1.7691707537),
    (52, (-0.4330127019, -0.25, -math.pi / 6), (2.8733264051, 2.0125596531, 2.6315443942), 1.2785187649,
     1.7894446979),
]
J26 = [(-0.1299321092, -0.9915228928, 0.6811982877), (0.9761414225, 0.2171357253, 0.6088531605),
       (-0.6129460813, 0.7901247379, 0.5679406112)]
EMB = (0.0, 3.0146917694194078, -2.610799656897066, -1.5073458847097043, 2.6107996568970657,
       -1.5073458847097052, 3.002639368674446, -1.1861508361119455, 0.9082442662812493, 1.2938426544484032)
# layout, poses, x, f (None: inf), violation, non-zero terms
DESIGN_CHECKS = [
    ("sym", "workspace", (3.0, 1.45, 1.3), 1.3160280949, 0.0, {}),
    ("sym", "workspace", (3.1, 1.3, 1.4), 1.3834854990, 0.0, {}),
    ("sym", "workspace", XS, None, 0.0132396873, {"rho_min": 0.0132396873}),
    ("sym", "workspace", (3.0, 1.6, 1.2), None, 0.6777193359, {"rho_max": 0.6777193359}),
    ("sym", "workspace", (3.0, -1.4, 1.3), None, 101.2978300058, {"rho_min": 0.0132396873, "mode": 101.2845903185}),
    ("sym", "workspace", (3.0, 0.05, 1.0), None, 41.7533385894, {"rho_min": 11.6578865595, "mode": 30.0954520299}),
    ("sym", "home", (3.0, math.pi / 2, 1.0), 1.3416407865, 0.0, {}),
    ("sym", "home", (1.5, 2.0, 0.8), 1.1368187848, 0.0, {}),
    ("free", "workspace", EMB, 1.2987473002, 0.0, {}),
    ("free", "workspace", (1, 2, -2, -1, 2, -1, 0.5, 2.5, -1.5, 0.7), None, 192.8026169321,
     {"rho_min": 47.9820183823, "mode": 144.8205985498}),
]


@pytest.fixture(scope="module")
def probs() -> dict[tuple[str, str], Planar3RPR]:
    out = {k: Planar3RPR(layout=k[0], poses=k[1]) for k in INSTANCES}
    out[INSTANCES[0]].warm()
    return out


def _designs(p: Planar3RPR, n: int, seed: int) -> np.ndarray:
    """Half uniform in the box, half near the instance's witness (so that a fair share is feasible)."""
    rng = np.random.default_rng(seed)
    U = p.lower + rng.random((n - n // 2, p.dim)) * (p.upper - p.lower)
    w = np.array(p.best_known().x)
    N = np.clip(w + rng.normal(0.0, 1e-4, (n // 2, p.dim)) * (p.upper - p.lower), p.lower, p.upper)
    N[0] = w
    return np.vstack([U, N])


# -- the spec's check values ----------------------------------------------------------------
def test_pose_list_follows_the_spec_order():
    """catches: a wrong pose order or ring radius (the check values index poses by j)."""
    P = pose_list("workspace", 0.5, 30.0)
    assert P.shape == (57, 3)
    assert np.allclose(P[[0, 1, 7, 10, 19, 26, 45]], [(0, 0, 0), (0.25, 0, 0), (0.5, 0, 0), (0, 0.5, 0),
                                                       (0, 0, math.pi / 6), (0.5, 0, math.pi / 6),
                                                       (0.5, 0, -math.pi / 6)], atol=1e-15)
    assert np.allclose(P, workspace_poses("workspace", 0.5, 30.0), atol=1e-15)


@pytest.mark.parametrize("backend", ["numpy", "kernel"])
def test_check_values_per_pose(probs, backend):
    """catches: errors in the inverse kinematics, the moment term, det J or kappa, in either code path."""
    p = probs["sym", "workspace"]
    x = np.array([XS])
    pa = pose_arrays(x, p.settings)
    V = p.arrays(x, backend="numpy" if backend == "numpy" else None)[1][0]
    for j, pose, rho, kap, det in POSE_CHECKS:
        assert p.poses[j] == pytest.approx(pose, abs=1e-10)
        assert pa.rho[0, j] == pytest.approx(rho, abs=1e-10)
        assert V[j] == pytest.approx(kap, abs=1e-10)
        assert pa.det[0, j] == pytest.approx(det, abs=1e-10)
    assert pa.J[0, 26] == pytest.approx(np.array(J26), abs=1e-10)


@pytest.mark.parametrize("layout,poses,x,f,viol,nonzero", DESIGN_CHECKS)
def test_check_values_per_design(probs, layout, poses, x, f, viol, nonzero):
    """catches: a wrong violation term, a term summed over the wrong items, f not inf when infeasible."""
    p = probs[layout, poses]
    ev = p.evaluate(x)
    assert ev.violation[0] == pytest.approx(viol, abs=1e-10)
    assert (ev.f[0] == np.inf) if f is None else ev.f[0] == pytest.approx(f, abs=1e-10)
    d = p.diagnostics(x)
    for term in ("rho_min", "rho_max", "mode", "cap"):
        assert d[term] == pytest.approx(nonzero.get(term, 0.0), abs=1e-10)


# -- the closed-form optimum of the home instances -----------------------------------------
def test_isotropic_families_have_kappa_one():
    """catches: a wrong isotropy condition (L = sqrt 2 times the inradius, the triangle of leg lines).

    Random members of both families (sym: any R, beta with L = sqrt 2 R sin(beta) / rho; free:
    any inradius, orientation, leg lengths and choice of the platform joint on each line).
    """
    rng = np.random.default_rng(3)
    sym = Planar3RPR(layout="sym", poses="home", rho_min=0.01, rho_max=100.0)
    free = Planar3RPR(layout="free", poses="home", rho_min=0.01, rho_max=100.0)
    R, beta = rng.uniform(1.0, 5.0, 300), rng.uniform(0.05, math.pi - 0.05, 300)
    rho = np.sqrt(R * R + 1.0 - 2.0 * R * np.cos(beta))
    XS_ = np.stack([R, beta, math.sqrt(2.0) * R * np.sin(beta) / rho], axis=1)
    XS_ = XS_[XS_[:, 2] >= 0.1]                 # L inside the box
    XF = np.array([isotropic_design("free", c=rng.uniform(0.1, 1.0), rho=tuple(rng.uniform(1.0, 4.0, 3)),
                                    psi0=rng.uniform(-math.pi, math.pi),
                                    flip=tuple(rng.choice([-1, 1], 3))) for _ in range(300)])
    XF = XF[(XF[:, 9] >= 0.1) & (np.abs(XF[:, :6]) <= 5.0).all(axis=1)]
    for p, X in ((sym, XS_), (free, XF)):
        for f in (p.evaluate(X).f, p._evaluate_numpy(X)[0]):
            assert np.abs(f - 1.0).max() <= 1e-12
        for x in X[:20]:   # the SVD reference, and G = 1.5 I
            J, _ = jacobian(x, p.params["layout"], (0.0, 0.0, 0.0))
            assert np.abs(J.T @ J - 1.5 * np.eye(3)).max() <= 1e-12


def test_l_star_is_the_best_characteristic_length():
    """catches: a homogenisation that divides by L twice or multiplies by it (optimum off L*)."""
    p = Planar3RPR(layout="sym", poses="home")
    R, beta, L = isotropic_design("sym")
    f = p.evaluate([[R, beta, L * s] for s in (0.9, 0.99, 1.0, 1.01, 1.1)]).f
    assert f[2] == 1.0
    # kappa(L) = max(L*/L, L/L*) at an isotropic design: the rotational column alone scales
    assert f == pytest.approx([1 / 0.9, 1 / 0.99, 1.0, 1.01, 1.1], rel=1e-12)


# -- Jacobian, code paths ---------------------------------------------------------------------
def test_jacobian_against_central_differences(probs):
    """catches: a wrong sign or factor in the moment column (Q b x u), or rows not d rho / d pose."""
    rng = np.random.default_rng(5)
    p = probs["free", "workspace"]
    X = p.lower + rng.random((60, p.dim)) * (p.upper - p.lower)
    poses = np.column_stack([rng.uniform(-0.5, 0.5, 60), rng.uniform(-0.5, 0.5, 60), rng.uniform(-0.6, 0.6, 60)])
    h, worst = 1e-6, 0.0
    for x, q in zip(X, poses):
        pa = pose_arrays(x[None], p.settings, q[None])
        Jraw = pa.J[0, 0] * np.array([1.0, 1.0, x[9]])
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            up = pose_arrays(x[None], p.settings, (q + e)[None]).rho[0, 0]
            dn = pose_arrays(x[None], p.settings, (q - e)[None]).rho[0, 0]
            worst = max(worst, np.abs((up - dn) / (2 * h) - Jraw[:, k]).max())
    assert worst < 1e-8


@pytest.mark.slow
def test_kernel_and_numpy_against_the_reference_per_pose():
    """catches: the kernel or numpy path drifting from the separately written reference.

    2,000 designs (500 per instance, half near the witness), each at one random pose of its
    instance's pose set (the full 57-pose reference costs ~15 ms a design): leg lengths, det J,
    kappa and the G entries of that pose.
    """
    total = 0
    for k, (lay, ps) in enumerate(INSTANCES):
        p = Planar3RPR(layout=lay, poses=ps)
        X = _designs(p, 500, 10 + k)
        j = np.random.default_rng(20 + k).integers(0, p.settings.m, len(X))
        P = p.poses[j]
        rows = np.arange(len(X))
        pa = pose_arrays(X, p.settings)                       # numpy, every pose; pick pose j_i of design i
        G, V = kernel_mod.constraints_and_kappa(X, p.settings)
        m = p.settings.m
        paths = {"numpy": (pa.rho[rows, j], pa.det[rows, j], pa.kappa[rows, j]),
                 "kernel": (G[rows[:, None], 3 * m + 3 * j[:, None] + np.arange(3)] + p.settings.rho_max,
                            -G[rows, 6 * m + j], V[rows, j])}
        ref = [jacobian(x, lay, tuple(q)) for x, q in zip(X, P)]
        r_rho = np.array([r[1] for r in ref])
        r_det = np.array([np.linalg.det(r[0]) for r in ref])
        sv = np.array([np.linalg.svd(r[0], compute_uv=False) for r in ref])
        r_kap = np.where(sv[:, 2] > 0, sv[:, 0] / np.where(sv[:, 2] > 0, sv[:, 2], 1.0), np.inf)
        ok = r_kap < 1e6      # far from singular: kappa to 1e-9 is meaningful
        for rho, det, kap in paths.values():
            assert rho == pytest.approx(r_rho, rel=1e-13)
            assert det == pytest.approx(r_det, rel=1e-10, abs=1e-13)
            assert kap[ok] == pytest.approx(r_kap[ok], rel=1e-9)
        total += len(X)
    assert total == 2000


@pytest.mark.slow
def test_whole_designs_against_the_reference(probs):
    """catches: a wrong aggregation over poses (sum of terms, max of kappa, f = inf rule)."""
    for k, key in enumerate(INSTANCES):
        p = probs[key]
        X = _designs(p, 30 if key[1] == "workspace" else 200, 30 + k)
        rf, rv = reference_evaluate(p, X)
        for f, v in (p._evaluate(X), p._evaluate_numpy(X)):
            assert np.array_equal(v == 0.0, rv == 0.0)
            assert v == pytest.approx(rv, rel=1e-11, abs=1e-13)
            assert f[rv == 0.0] == pytest.approx(rf[rv == 0.0], rel=1e-11)
        assert (rv == 0).sum() >= 2


def test_sym_designs_embed_in_free(probs):
    """catches: the free layout's joint order or angle convention differing from sym's."""
    p_s, p_f = probs["sym", "workspace"], probs["free", "workspace"]
    X = _designs(p_s, 100, 40)
    th = np.radians([90.0, 210.0, 330.0])
    A = np.stack([X[:, :1] * np.cos(th), X[:, :1] * np.sin(th)], axis=-1).reshape(-1, 6)
    gam = (th + X[:, 1:2] + math.pi) % (2 * math.pi) - math.pi
    E = np.hstack([A, gam, X[:, 2:3]])
    a, b = p_s.evaluate(X), p_f.evaluate(E)
    assert np.array_equal(a.violation == 0, b.violation == 0)
    assert b.violation == pytest.approx(a.violation, rel=1e-12, abs=1e-13)
    assert b.f[a.feasible] == pytest.approx(a.f[a.feasible], rel=1e-12)


# -- constraint vectors (issue 22) ---------------------------------------------------------
@pytest.mark.parametrize("numba", [True, False])
def test_g_and_pointwise_bit_rules(probs, monkeypatch, numba):
    """catches: a violation summed differently from G, a pointwise max that is not f, non-finite G or V.

    Both backends; random designs in the box including its corners (singular poses, far strokes).
    """
    if not numba:
        monkeypatch.setenv("PKMBENCH_NO_NUMBA", "1")
    for k, key in enumerate(INSTANCES):
        p = probs[key]
        corners = np.array(np.meshgrid(*zip(p.lower, p.upper))).reshape(p.dim, -1).T[:64]
        X = np.vstack([_designs(p, 300, 50 + k), corners])
        f, v = p._evaluate(X)
        G, V = p._constraints(X), p._pointwise(X)
        assert G.shape == (len(X), len(p.constraint_names)) == (len(X), 8 * p.settings.m)
        assert np.isfinite(G).all() and np.isfinite(V).all()
        assert np.array_equal(p._violation_of(G), v)
        assert np.array_equal(v == 0.0, (G <= 0.0).all(axis=1))
        feas = v == 0.0
        assert feas.any() and (~feas).any()
        assert np.array_equal(V.max(axis=1)[feas], f[feas])
    # a singular pose gets the documented finite value (R = 1, beta = 0: every leg has length 0)
    sing = probs["sym", "home"]._pointwise(np.array([[1.0, 0.0, 1.0]]))
    assert sing[0, 0] == KAPPA_UNDEFINED


# -- best known, budget, parameters, study ----------------------------------------------------
def test_best_known_witnesses_are_feasible_in_every_path(probs):
    """catches: a witness that is infeasible in one code path, or off its recorded value."""
    for key in INSTANCES:
        p = probs[key]
        bk = p.best_known()
        x = np.array([bk.x])
        assert bk.exact == (key[1] == "home")
        for f, v in (p._evaluate(x), p._evaluate_numpy(x), reference_evaluate(p, x)):
            assert v[0] == 0.0
            assert 0.0 <= f[0] - bk.f <= 1e-8 * bk.f
        if key[1] == "home":
            assert bk.f == 1.0 and p.evaluate(x).f[0] == pytest.approx(1.0, abs=1e-12)
    assert Planar3RPR(rho_max=4.5).best_known() is None     # other parameters: not certified


def test_default_budget_is_an_instance_attribute_from_the_rule(probs):
    """catches: one class-wide budget for instances of different dimension."""
    for key, p in probs.items():
        assert p.default_budget == budget_rule(p.dim) == 100 * p.dim ** 3
    assert probs["sym", "home"].dim == 3 and probs["free", "home"].dim == 10


def test_parameters_are_validated():
    """catches: accepting a stroke range that is empty or an unknown layout."""
    with pytest.raises(pkmbench.ConfigError, match="rho_min"):
        Planar3RPR(rho_min=4.0, rho_max=3.0)
    with pytest.raises(pkmbench.ConfigError, match="layout"):
        Planar3RPR(layout="tern")


def test_kappa_maps_hold_the_sample_poses(probs):
    """catches: a map whose grid or orientation does not match the poses (the study's figure would lie)."""
    from pkmbench_problems.planar_3rpr.studies import kappa_maps

    p = probs["sym", "workspace"]
    x = np.array(p.best_known().x)
    m = kappa_maps(p, x, grid=41, extent=1.0)      # step 0.05: holds (+-0.5, 0), (0, +-0.5), (+-0.25, 0), ...
    V = p._pointwise(x[None])[0]
    g = m["g"]
    for j in (0, 1, 4, 7, 10, 13, 16):             # on-grid positions, at all three orientations
        for k in range(3):
            px, py, _ = p.poses[19 * k + j]
            ix, iy = int(np.argmin(np.abs(g - px))), int(np.argmin(np.abs(g - py)))
            assert abs(g[ix] - px) < 1e-12 and abs(g[iy] - py) < 1e-12
            assert m["kappa"][k][iy, ix] == pytest.approx(V[19 * k + j], rel=1e-12)
    assert list(STUDIES) == ["kappa-maps"]
