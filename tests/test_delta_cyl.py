"""delta-cyl: the spec's check values and oracles, the three code paths, best known, study."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pkmbench
from pkmbench.testing import check_problem
from pkmbench_problems.delta_cyl import DeltaCyl
from pkmbench_problems.delta_cyl import problem as problem_module
from pkmbench_problems.delta_cyl.model import TERMS, point_arrays, sample_offsets
from pkmbench_problems.delta_cyl.reference import (forward_kinematics, leg_frames, reference_evaluate,
                                                   sample_points, solve_point)
from pkmbench_problems.delta_cyl.studies import STUDIES, kappa_maps

from conftest import invoke

X0 = (1.2, 1.8, 0.6, 1.2)
C30, S30 = math.cos(math.radians(30)), math.sin(math.radians(30))
# j, p, (theta_1, theta_2, theta_3) in degrees, kappa, det[beta / b]
POINT_CHECKS = [
    (0, (0, 0, -1.2), (26.565051177,) * 3, 1.7837068976, -0.8274221603),
    (8, (1, 0, -1.2), (-22.212375612, 66.685765527, 66.685765527), 1.8869151443, -0.8338926671),
    (11, (C30, S30, -1.2), (-13.261616311, 44.658334293, 77.345265758), 1.8817048722, -0.8594963529),
    (14, (S30, C30, -1.2), (12.719441774, 12.719441774, 80.409715090), 1.8638585794, -0.8846800031),
    (60, (0, 0, -1.7), (39.020561422,) * 3, 1.1471937615, -0.9879102118),
    (68, (1, 0, -1.7), (4.110701782, 71.779979643, 71.779979643), 1.8940003573, -0.8246678051),
    (74, (S30, C30, -1.7), (30.280223957, 30.280223957, 83.915569129), 1.7132339483, -0.8742380999),
]
J11 = [(-0.6115782552, 0.3390221390, -1.0003033169), (1.0408090059, -0.4958515558, -0.2329824268),
       (0.6385304190, 0.6138323625, -0.0143459690)]
# x, f (None: inf), violation, the non-zero terms, f_raw (None: not printed by the spec)
DESIGN_CHECKS = [
    (X0, 1.8940003573, 0.0, {}, None),
    ((1.21, 1.77, 0.57, 1.19), 1.9269198164, 0.0, {}, None),
    ((1.15, 1.82, 0.65, 1.26), 1.9449734993, 0.0, {}, None),
    ((1.08, 1.85, 0.6, 1.25), 1.9918306846, 0.0, {}, None),
    ((1.16, 1.77, 0.7, 1.13), 2.2740673962, 0.0, {}, None),
    ((1.2, 1.9, 0.6, 1.2), None, 0.1, {"budget": 0.1}, 1.8074897367),
    ((1.15, 1.85, 0.6, 1.15), None, 0.0493178186, {"arm_angle": 0.0493178186}, None),
    ((1.0, 1.9, 0.5, 1.2), None, 0.8018311763, {"arm_angle": 0.8018311763}, 2.0759014055),
    ((1.5, 1.5, 0.2, 1.0), None, 0.2569042081, {"cone": 0.2569042081}, None),
    ((1.2, 1.8, 0.6, 0.3), None, 23.8918276187,
     {"reach": 12.3257754231, "arm_angle": 11.2660521956, "cap": 0.3}, None),
    ((0.3, 2.5, 0.9, 2.5), None, 144.5188957142,
     {"reach": 143.2677610619, "arm_angle": 0.5311346523, "cap": 0.72}, None),
    ((1.0, 1.0, 0.0, 0.5), None, 19.7083650028,
     {"reach": 1.0115939643, "arm_angle": 3.2715765128, "cone": 13.8726377121, "assembly": 1.3913811704,
      "cap": 0.1611756432}, None),
]
FEASIBLE_CHECKS = np.array([c[0] for c in DESIGN_CHECKS[:5]])


@pytest.fixture(scope="module")
def prob() -> DeltaCyl:
    p = DeltaCyl()
    p.warm()
    return p


def _at(prob, x, points):
    """point_arrays of design x at explicit base-frame points (P, 3), each with z < 0."""
    x = np.asarray(x, float)
    pts = np.asarray(points, float)
    return point_arrays(x[None], prob.settings, (pts[:, 0], pts[:, 1], -x[3] - pts[:, 2]))


def _random(prob, n, seed):
    rng = np.random.default_rng(seed)
    return prob.lower + rng.random((n, 4)) * (prob.upper - prob.lower)


def _near_feasible(prob, n, seed, scale=0.03):
    """Perturbations of the feasible check designs and of the best-known design."""
    rng = np.random.default_rng(seed)
    base = np.vstack([FEASIBLE_CHECKS, prob.best_known().x])
    X = base[rng.integers(0, len(base), n)] + rng.normal(0.0, scale, (n, 4))
    return np.clip(X, prob.lower, prob.upper)


# -- check values -------------------------------------------------------------------
def test_sample_points_follow_the_spec_order(prob):
    pts = prob.points(1.2)
    ref = np.array(sample_points(1.2, 0.5))
    assert pts.shape == (75, 3)
    assert np.abs(pts - ref).max() <= 1e-15
    for j, p, *_ in POINT_CHECKS:
        assert pts[j] == pytest.approx(p, abs=1e-15)


@pytest.mark.parametrize("j, p, theta, kappa, det", POINT_CHECKS)
def test_check_values_per_point(prob, j, p, theta, kappa, det):
    pa = point_arrays(np.array([X0]), prob.settings)
    assert np.degrees(pa.theta[0, j]) == pytest.approx(theta, abs=1e-9)
    assert pa.kappa[0, j] == pytest.approx(kappa, abs=1e-10)
    assert pa.det_unit[0, j] == pytest.approx(det, abs=1e-10)
    st = solve_point(*X0[:3], np.array(p))
    assert np.degrees(st.theta) == pytest.approx(theta, abs=1e-9)
    assert st.kappa() == pytest.approx(kappa, abs=1e-10)
    assert st.det_unit_forearms(X0[1]) == pytest.approx(det, abs=1e-10)
    from pkmbench_problems.delta_cyl import kernel  # the kernel's max over one point is its kappa

    one = kernel.evaluate_terms(np.array([X0]), prob.settings,
                                (np.array([p[0]], float), np.array([p[1]], float), np.array([-p[2] - X0[3]])))
    assert one.f_raw[0] == pytest.approx(kappa, abs=1e-10)


def test_check_value_jacobian_rows(prob):
    J = point_arrays(np.array([X0]), prob.settings).jacobian()[0, 11]
    assert J == pytest.approx(np.array(J11), abs=1e-10)
    assert solve_point(*X0[:3], np.array([C30, S30, -1.2])).jacobian() == pytest.approx(np.array(J11), abs=1e-10)


@pytest.mark.parametrize("x, f, viol, nonzero, f_raw", DESIGN_CHECKS)
@pytest.mark.slow
def test_check_values_per_design(prob, x, f, viol, nonzero, f_raw):
    ev = prob.evaluate(x)
    for fv, vv in ((ev.f, ev.violation), prob._evaluate_numpy(np.array([x])), reference_evaluate(prob, [x])):
        assert vv[0] == pytest.approx(viol, abs=1e-10)
        assert (vv[0] == 0.0) == (viol == 0.0)
        assert fv[0] == (np.inf if f is None else pytest.approx(f, abs=1e-10))
    d = prob.diagnostics(x)
    for term in TERMS:
        assert d[term] == pytest.approx(nonzero.get(term, 0.0), abs=1e-10)
        assert (d[term] > 0.0) == (term in nonzero)
    if f_raw is not None:
        assert d["f_raw"] == pytest.approx(f_raw, abs=1e-10)


def test_diagnostics_name_the_worst_point(prob, capsys):
    d = prob.diagnostics(X0)
    assert d["worst_index"] == 68 and d["worst_point"] == pytest.approx([1.0, 0.0, -1.7])
    assert d["good_points"] == 75
    assert d["theta_deg"] == pytest.approx(83.915569129, abs=1e-9)   # point 74, leg 3 (check table)
    code, out, _ = invoke(capsys, "eval", "--problem", "delta-cyl", "1.2", "1.8", "0.6", "1.2")
    assert code == 0 and "worst_index = 68" in out and "feasible = True" in out
    code, out, _ = invoke(capsys, "eval", "--problem", "delta-cyl", "1.2", "1.9", "0.6", "1.2")
    assert code == 0 and "budget = 0.0999999" in out and "arm_angle = 0.0" in out


# -- analytic oracles -----------------------------------------------------------------
def _isotropic_roots(a, b, e):
    """(theta, z_iso) of the spec's closed form that the elbow-out IK returns."""
    c = (b * math.sqrt(2.0 / 3.0) - e) / a
    out = []
    if abs(c) <= 1.0:
        for th in (math.acos(c), -math.acos(c)):
            z = -b / math.sqrt(3.0) - a * math.sin(th)
            st = solve_point(a, b, e, np.array([0.0, 0.0, z]))
            if z < 0 and all(leg.reaches for leg in st.legs) and abs(st.theta[0] - th) < 1e-9:
                out.append((th, z))
    return out


def test_isotropy_on_the_axis_examples(prob):
    [(th, z)] = _isotropic_roots(1.2, 1.8, 0.6)
    assert math.degrees(th) == pytest.approx(43.552371722, abs=1e-9)
    assert z == pytest.approx(-1.866051272139, abs=1e-12)
    roots = _isotropic_roots(*prob.best_known().x[:3])
    assert [round(math.degrees(t), 6) for t, _ in roots] == [38.898933]
    assert roots[0][1] == pytest.approx(-1.789643950, abs=1e-9)


@pytest.mark.slow
def test_isotropy_on_the_axis_random(prob):
    found = 0
    for a, b, e, _ in _random(prob, 300, 3):
        for th, z in _isotropic_roots(a, b, e):
            found += 1
            x = np.array([a, b, e, -z])   # h = -z puts the axis point of level 0 at z_iso
            pa = point_arrays(x[None], prob.settings)
            assert pa.kappa[0, 0] == pytest.approx(1.0, abs=1e-12)
            st = solve_point(a, b, e, np.array([0.0, 0.0, z]))
            U = np.array([leg.beta / b for leg in st.legs])
            assert np.abs(U @ U.T - np.eye(3)).max() <= 1e-12
            assert np.linalg.det(U) == pytest.approx(-1.0, abs=1e-12)
    assert found > 100


@pytest.mark.slow
def test_axis_formula_matches_svd(prob):
    X = _random(prob, 300, 4)
    pa = point_arrays(X, prob.settings)
    checked = 0
    for i, x in enumerate(X):
        for j in range(0, 75, 15):
            if not pa.good[i, j]:
                continue
            st = solve_point(*x[:3], prob.points(x[3])[j])
            beta = st.legs[0].beta
            s, k = -beta[0] / x[1], -beta[2] / x[1]  # beta_1 = b(-s u_1 - k z_hat), u_1 = x axis
            r = math.sqrt(2.0) * abs(k) / abs(s)
            axis = max(r, 1.0 / r)
            assert st.kappa() == pytest.approx(axis, rel=1e-12)
            assert pa.kappa[i, j] == pytest.approx(axis, rel=1e-12)
            checked += 1
    assert checked > 100


def test_d3_symmetry(prob):
    rng = np.random.default_rng(5)
    rot = np.array([[-0.5, -math.sqrt(3) / 2, 0], [math.sqrt(3) / 2, -0.5, 0], [0, 0, 1]])
    mirror = np.diag([1.0, -1.0, 1.0])
    X = _near_feasible(prob, 60, 5)
    done = 0
    for x in X:
        p = np.array([*rng.uniform(-1, 1, 2) * 0.7, -x[3] - rng.uniform(0, 0.5)])
        pts = np.array([p, rot @ p, mirror @ p])
        pa = _at(prob, x, pts)
        if not pa.good[0].all():
            continue
        done += 1
        th = pa.theta[0]
        assert th[1] == pytest.approx(th[0][[2, 0, 1]], rel=1e-13, abs=1e-14)
        assert th[2] == pytest.approx(th[0][[0, 2, 1]], rel=1e-13, abs=1e-14)
        assert pa.kappa[0, 1:] == pytest.approx([pa.kappa[0, 0]] * 2, rel=1e-12)
    assert done > 30


def test_jacobian_against_central_differences_of_the_ik(prob):
    rng = np.random.default_rng(6)
    worst = 0.0
    for x in _near_feasible(prob, 40, 6):
        p = np.array([*rng.uniform(-0.7, 0.7, 2), -x[3] - rng.uniform(0, 0.5)])
        st = solve_point(*x[:3], p)
        if not st.good:
            continue
        h = 1e-6
        fd = np.empty((3, 3))
        for c in range(3):
            dp = np.zeros(3)
            dp[c] = h
            hi, lo = solve_point(*x[:3], p + dp), solve_point(*x[:3], p - dp)
            fd[:, c] = (np.array(hi.theta) - np.array(lo.theta)) / (2 * h)
        J = st.jacobian()
        worst = max(worst, np.abs(fd - J).max() / np.abs(J).max())
        Jm = _at(prob, x, [p]).jacobian()[0, 0]
        assert Jm == pytest.approx(J, rel=1e-12, abs=1e-13)
    assert 0.0 < worst <= 1e-7


def test_forward_kinematics_inverts_the_ik(prob):
    rng = np.random.default_rng(7)
    done = 0
    for x in _near_feasible(prob, 40, 7):
        p = np.array([*rng.uniform(-0.7, 0.7, 2), -x[3] - rng.uniform(0, 0.5)])
        st = solve_point(*x[:3], p)
        if st.good and st.det_unit_forearms(x[1]) < 0:
            q = forward_kinematics(*x[:3], st.theta)
            assert np.abs(q - p).max() <= 1e-12
            done += 1
    assert done > 20


def test_platform_radius_drops_out(prob):
    rng = np.random.default_rng(8)
    for x in _near_feasible(prob, 20, 8):
        p = np.array([*rng.uniform(-0.7, 0.7, 2), -x[3]])
        s0, s4 = solve_point(*x[:3], p), solve_point(*x[:3], p, r=0.4)
        assert s4.theta == pytest.approx(s0.theta, rel=1e-14, abs=1e-15)
        if s0.good:
            assert s4.kappa() == pytest.approx(s0.kappa(), rel=1e-13)


def test_leg_frames_are_ccw_from_above():
    (u1, c1), (u2, _), _ = leg_frames()
    assert np.cross(u1, c1) == pytest.approx([0, 0, 1])
    assert np.degrees(math.atan2(u2[1], u2[0])) == pytest.approx(120.0)


# -- code paths -----------------------------------------------------------------------
@pytest.mark.slow
def test_kernel_and_numpy_against_the_reference(prob):
    X = np.vstack([_random(prob, 100, 9), _near_feasible(prob, 120, 10)])
    fr, vr = reference_evaluate(prob, X)
    for fv, vv in (prob._evaluate(X), prob._evaluate_numpy(X)):
        assert np.array_equal(vv == 0.0, vr == 0.0)
        ok = vr == 0.0
        assert np.all(np.isinf(fv[~ok]))
        assert fv[ok] == pytest.approx(fr[ok], rel=1e-10)
        assert vv == pytest.approx(vr, rel=1e-10, abs=1e-300)
    assert 15 < (vr == 0.0).sum() < 200


@pytest.mark.slow
def test_kernel_matches_numpy_on_thousands(prob):
    if problem_module.kernel_module() is None:
        pytest.skip("numba missing or PKMBENCH_NO_NUMBA=1: no kernel to compare")
    X = np.vstack([_random(prob, 2000, 11), _near_feasible(prob, 2000, 12)])
    k = prob.terms(X)
    n = prob.terms(X, backend="numpy")
    assert prob.backend == "numba"
    assert np.array_equal(k.violation == 0.0, n.violation == 0.0)
    assert k.terms == pytest.approx(n.terms, rel=1e-10, abs=1e-13)
    both = np.isfinite(n.f_raw)
    assert np.array_equal(np.isfinite(k.f_raw), both)
    assert k.f_raw[both] == pytest.approx(n.f_raw[both], rel=1e-12)
    assert (n.violation == 0.0).sum() > 500
    # the evaluation mode skips only what cannot matter: the same terms, the same f
    quick = prob.terms(X, full=False)
    assert np.array_equal(quick.terms, k.terms)
    feas = k.violation == 0.0
    assert np.array_equal(quick.f_raw[feas], k.f_raw[feas])
    assert np.isinf(quick.f_raw[~feas]).all()


def test_numpy_path_is_quiet_everywhere_in_the_box(prob):
    corners = np.array(np.meshgrid(*zip(prob.lower, prob.upper))).reshape(4, -1).T
    X = np.vstack([corners, _random(prob, 500, 13), _near_feasible(prob, 100, 14)])
    with np.errstate(all="raise"):
        t = prob.terms(X, backend="numpy")
    assert np.all(np.isfinite(t.terms)) and not np.isnan(t.f_raw).any()
    assert prob.terms(X).terms == pytest.approx(t.terms, rel=1e-10, abs=1e-13)


def test_batch_equals_single(prob):
    X = np.vstack([_near_feasible(prob, 30, 15), _random(prob, 10, 16)])
    for ev in (prob.evaluate, lambda Y: pkmbench.Evaluation(*prob._evaluate_numpy(np.atleast_2d(Y)))):
        batch = ev(X)
        for i, x in enumerate(X):
            one = ev(x)
            assert one.violation[0] == pytest.approx(batch.violation[i], rel=1e-12, abs=0.0)
            assert one.f[0] == pytest.approx(batch.f[i], rel=1e-12)


def test_numpy_fallback_by_environment(prob, monkeypatch):
    monkeypatch.setenv("PKMBENCH_NO_NUMBA", "1")
    assert prob.backend == "numpy"
    ev = prob.evaluate(X0)
    assert ev.f[0] == pytest.approx(1.8940003573, abs=1e-10)


def test_parameters_are_validated():
    with pytest.raises(pkmbench.ConfigError, match="theta_min_deg"):
        DeltaCyl(theta_min_deg=90.0)
    with pytest.raises(pkmbench.ConfigError, match="gamma_max_deg"):
        DeltaCyl(gamma_max_deg=0.0)
    with pytest.raises(pkmbench.ConfigError, match="kappa_max"):
        DeltaCyl(kappa_max=0.5)
    loose = DeltaCyl(s_max=3.1)   # a larger budget frees the best-known design's active constraint
    assert loose.best_known() is None
    assert loose.evaluate((1.2, 1.9, 0.6, 1.2)).f[0] == pytest.approx(1.8074897367, abs=1e-10)


@pytest.mark.slow
def test_conformance():
    check_problem(DeltaCyl)


# -- best known -----------------------------------------------------------------------
def test_best_known_witness_is_feasible_in_every_path(prob):
    bk = prob.best_known()
    x = np.array([bk.x])
    values = [prob._evaluate(x), prob._evaluate_numpy(x), reference_evaluate(prob, x)]
    for f, v in values:
        assert v[0] == 0.0
        assert 0.0 <= f[0] - bk.f <= 1e-8 * bk.f
    # on the boundary: the budget and the arm-angle limit of leg 1 at point 8 are active
    d = prob.diagnostics(bk.x)
    assert bk.x[0] + bk.x[1] == pytest.approx(3.0, abs=1e-9)
    assert d["theta_lowest_deg"] == pytest.approx(-30.0, abs=1e-8)
    kap = point_arrays(x, prob.settings).kappa[0]
    assert kap[[11, 14, 68]] == pytest.approx([bk.f] * 3, rel=1e-9)
    # one step further out along the budget is infeasible
    assert not prob.evaluate(x[0] + np.array([1e-9, 1e-9, 0, 0])).feasible[0]


# -- study ----------------------------------------------------------------------------
def test_kappa_maps_hold_the_sample_points(prob):
    x = np.array(prob.best_known().x)
    m = kappa_maps(prob, x, levels=5, radii=21, step_deg=2.0)
    px, py, dz = sample_offsets(0.5)
    r = np.hypot(px, py)
    ang = np.degrees(np.arctan2(py, px))
    ir = np.rint(r * 20).astype(int)
    it = np.rint(ang / 2.0).astype(int)
    il = np.rint(dz / 0.125).astype(int)
    at_samples = m["kappa"][il, ir, it]
    assert at_samples == pytest.approx(point_arrays(x[None], prob.settings).kappa[0], rel=1e-12)
    assert at_samples.max() == pytest.approx(prob.evaluate(x).f[0], rel=1e-9)
    # the continuum holds slightly worse points than the sample (docs/delta-cyl.md), not much worse
    assert prob.evaluate(x).f[0] * (1 - 1e-12) <= np.nanmax(m["kappa"]) <= prob.evaluate(x).f[0] * (1 + 2e-6)
    # D3: the map repeats every 120 degrees and is mirror-symmetric
    k = m["kappa"]
    assert k[:, :, 60:121] == pytest.approx(k[:, :, 0:61], rel=1e-11)
    assert k[:, :, 1:30] == pytest.approx(k[:, :, 180 - np.arange(1, 30)], rel=1e-11)


@pytest.mark.slow
def test_kappa_maps_study_writes_its_files(prob, tmp_path):
    text = STUDIES["kappa-maps"].run(prob, tmp_path, design="1.2,1.8,0.6,1.2", levels=2, radii=5,
                                     step_deg=10.0)
    for name in ("kappa-maps.png", "kappa-maps.pdf", "kappa-maps.csv"):
        assert (tmp_path / name).stat().st_size > 0
    rows = np.genfromtxt(tmp_path / "kappa-maps.csv", delimiter=",", names=True)
    assert len(rows) == 2 * 5 * 37
    assert rows["kappa"].max() == pytest.approx(1.8940003573, abs=1e-10)   # point 68 is on the grid
    assert "worst sample point j = 68" in text
    with pytest.raises(pkmbench.ConfigError, match="design"):
        STUDIES["kappa-maps"].run(prob, tmp_path, design="1,2", levels=2, radii=5, step_deg=10.0)
