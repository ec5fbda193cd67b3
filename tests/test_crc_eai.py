"""crc-eai: the spec's check values, model properties, diagnostics and the paper's studies."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pkmbench
from pkmbench_problems.crc_eai.model import evaluate_points
from pkmbench_problems.crc_eai.reference import f_reference, limb_geometry, singular_values
from pkmbench_problems.crc_eai.workspace import full_points, paper_points

from conftest import invoke

CASE = (np.pi / 4, 0.5, 0.3, 0.5)  # metres
CHECK_POINTS = [
    ((0, 0, -0.458258), (0.925442, 0.925442, 0.713994), (0, 0, 0), (0, 0, 0)),
    ((0.05, 0, -0.558258), (0.998824, 0.861472, 0.671531), (0.092570, 0.112860, 0.112860),
     (0, 0.043301, -0.043301)),
    ((0, 0.05, -0.358258), (0.981986, 0.872431, 0.771124), (-0.092569, -0.115128, -0.067982),
     (-0.05, 0.025, 0.025)),
]
F_CHECKS = [
    ((0.8770, 5.0, 2.9674, 2.7805), (1.109986, 1.028026, 0.973386)),
    ((np.pi / 4, 2.5, 1.5, 2.5), (1.622283, 1.309228, 1.100525)),
    ((1.0, 3.0, 2.0, 3.0), (1.557738, 1.256331, 1.055393)),
    ((0.5, 4.0, 3.0, 2.0), (1.447567, 1.178899, 0.999787)),
    ((1.2, 2.0, 1.5, 1.2), (1.569417, 1.290062, 1.103825)),
]
F_FULL = [((0.8770, 5.0, 2.9674, 2.7805), (1.202067, 1.119592, 1.064608)),
          ((0.5, 4.0, 3.0, 2.0), (1.447567, 1.178899, 0.999787))]
INFEASIBLE = (0.3, 1.6, 4.5, 2.0)


def _one(x, p, s_max=10.0):
    col = lambda v: np.array([[float(v)]])  # noqa: E731
    return evaluate_points(*(col(v) for v in x), col(p[0]), col(p[1]), col(p[2]), col(s_max))


@pytest.mark.parametrize("p, sigma, d, s", CHECK_POINTS)
def test_check_values_singular_values_and_ik(p, sigma, d, s):
    res = _one(CASE, p)
    assert res.sigma().ravel() == pytest.approx(sigma, abs=1e-6)
    assert res.d.ravel() == pytest.approx(d, abs=1e-6)
    assert res.s.ravel() == pytest.approx(s, abs=1e-6)
    ref = singular_values(*CASE, np.array(p))
    assert ref == pytest.approx(sigma, abs=1e-6)


@pytest.mark.parametrize("x, values", F_CHECKS)
def test_check_values_f_paper(x, values):
    for w1, expected in zip((0.0, 0.6, 1.0), values):
        assert pkmbench.get_problem("crc-eai", w1=w1).evaluate(x).f[0] == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("x, values", F_FULL)
def test_check_values_f_full(x, values):
    for w1, expected in zip((0.0, 0.6, 1.0), values):
        p = pkmbench.get_problem("crc-eai", w1=w1, workspace="full")
        assert p.offsets.shape == (135, 3)
        assert p.evaluate(x).f[0] == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("w1", [0.0, 0.6, 1.0])
def test_check_value_infeasible(w1):
    ev = pkmbench.get_problem("crc-eai", w1=w1).evaluate(INFEASIBLE)
    assert ev.f[0] == np.inf and ev.violation[0] > 0 and not ev.feasible[0]
    assert f_reference(INFEASIBLE, w1) == np.inf


def _random_designs(n, seed=0, feasible=True):
    p = pkmbench.get_problem("crc-eai")
    rng = np.random.default_rng(seed)
    X = p.lower + rng.random((n, 4)) * (p.upper - p.lower)
    if feasible:
        X = X[p.evaluate(X).feasible]
    return X


@pytest.mark.slow
def test_vectorized_equals_per_point_reference():
    X = _random_designs(400, seed=1)[:40]
    assert len(X) >= 20
    f = pkmbench.get_problem("crc-eai").evaluate(X).f
    ref = np.array([f_reference(x) for x in X])
    np.testing.assert_allclose(f, ref, rtol=1e-10)


@pytest.mark.slow
def test_feasibility_agrees_with_reference_on_random_designs():
    X = _random_designs(300, seed=2, feasible=False)
    f = pkmbench.get_problem("crc-eai").evaluate(X).f
    ref = np.array([f_reference(x) for x in X])
    assert (np.isinf(f) == np.isinf(ref)).all()
    assert np.isinf(f).any() and np.isfinite(f).any()


@pytest.mark.parametrize("workspace", ["paper", "full"])
def test_no_nan_and_no_floating_point_warnings_anywhere(workspace, monkeypatch):
    """The RAW outputs of both backends (`_evaluate` on the kernel, `_evaluate_numpy`), before the
    core's NaN repair: no NaN, violation >= 0, f = inf exactly where violation > 0; the numpy
    path raises no floating-point warning; 5 edge designs and 3,000 random ones (600 full).

    catches: the kernel's ``math.sqrt(disc if disc > 0.0 else 0.0)`` in `_limb` without its
    clamp (NaN d at every unreachable point, NaN violation and f); the numpy path's
    ``np.maximum(disc, 0.0)`` or ``p_safe`` removed (invalid/divide warnings). `Problem.evaluate`
    turns NaN into an infeasible design, so asserting on its output caught neither.
    """
    monkeypatch.delenv("PKMBENCH_NO_NUMBA", raising=False)
    p = pkmbench.get_problem("crc-eai", workspace=workspace)
    assert p.backend == "numba"
    rng = np.random.default_rng(3)
    X = p.lower + rng.random((3000, 4)) * (p.upper - p.lower)
    edges = np.array([[0, 1.5, 1.5, 1.0], [np.pi / 2, 5, 5, 5], [0, 5, 1.2, 1.0],
                      [np.pi / 2, 1.5, 5, 3.5], [0.5, 3.0, 3.0, 1.0]])
    X = np.vstack([edges, X])
    if workspace == "full":
        X = X[:605]  # the numpy path of 135 points costs 0.5 ms per design
    raw = {"numba": p._evaluate(X)}
    with np.errstate(all="raise"):
        raw["numpy"] = p._evaluate_numpy(X)
    for name, (f, v) in raw.items():
        assert not np.isnan(f).any() and not np.isnan(v).any(), name
        assert (v >= 0).all() and np.isfinite(v).all(), name
        assert ((v == 0) == np.isfinite(f)).all() and (f[v > 0] == np.inf).all(), name
        assert 0.2 < np.mean(v == 0) < 0.8, name
    assert np.array_equal(raw["numba"][1] == 0, raw["numpy"][1] == 0)


def test_violation_grows_with_distance_from_feasible():
    p = pkmbench.get_problem("crc-eai")
    v = p.evaluate([[0.8, 4.0, 1.5, l] for l in (2.4, 2.0, 1.6, 1.2)]).violation  # no home below 2.5
    assert (v > 0).all() and (np.diff(v) > 0).all()
    v_home = p.evaluate([[0.8, 4.0, 1.5, 2.5]]).violation[0]   # exactly l = |a - b|: infeasible
    assert v_home > 0


def test_rotational_symmetry_of_eai_field():
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(-0.4, 0.4, 50), rng.uniform(-0.4, 0.4, 50), np.full(50, -2.1)])
    x = (0.9, 4.5, 2.9, 2.8)
    col = lambda v: np.array([[v]])  # noqa: E731
    base = evaluate_points(*(col(v) for v in x), pts[None, :, 0], pts[None, :, 1], pts[None, :, 2], col(5.0))
    for ang in (2 * np.pi / 3, 4 * np.pi / 3):
        c, s = np.cos(ang), np.sin(ang)
        r = evaluate_points(*(col(v) for v in x), (c * pts[:, 0] - s * pts[:, 1])[None],
                            (s * pts[:, 0] + c * pts[:, 1])[None], pts[None, :, 2], col(5.0))
        np.testing.assert_allclose(r.eta1, base.eta1, rtol=1e-11)
        np.testing.assert_allclose(r.eta2, base.eta2, rtol=1e-11)


def test_invariance_to_S_scaling():
    X = _random_designs(200, seed=5)
    a = pkmbench.get_problem("crc-eai").evaluate(X).f
    b = pkmbench.get_problem("crc-eai", S=0.2).evaluate(X).f
    assert np.array_equal(a, b)
    # scaling every length of the model by k leaves the singular values unchanged
    x, p = np.array(CASE), np.array(CHECK_POINTS[1][0])
    k = 7.3
    s1 = singular_values(x[0], *(x[1:] * k), p * k)
    assert s1 == pytest.approx(CHECK_POINTS[1][1], abs=1e-6)


def test_invariance_to_sign_of_rail_direction():
    for x, values in F_CHECKS[:3]:
        flipped = f_reference(x, 0.6, t_sign=-1.0)
        assert flipped == pytest.approx(f_reference(x, 0.6, t_sign=1.0), rel=1e-12)
        assert flipped == pytest.approx(values[1], abs=1e-6)
    geom_p = limb_geometry(*CASE, np.array(CHECK_POINTS[1][0]), t_sign=1.0)
    geom_m = limb_geometry(*CASE, np.array(CHECK_POINTS[1][0]), t_sign=-1.0)
    assert [g[0] for g in geom_p] == pytest.approx([-g[0] for g in geom_m])


def test_batch_order_and_batch_vs_single():
    p = pkmbench.get_problem("crc-eai", workspace="full")
    X = _random_designs(300, seed=6)
    f = p.evaluate(X).f
    perm = np.random.default_rng(0).permutation(len(X))
    assert np.array_equal(p.evaluate(X[perm]).f, f[perm])
    single = np.array([p.evaluate(x).f[0] for x in X[:25]])
    np.testing.assert_allclose(single, f[:25], rtol=1e-12, atol=0)


def test_parameters_and_defaults():
    p = pkmbench.get_problem("crc-eai")
    assert p.params["w1"] == 0.6 and p.params["workspace"] == "paper"
    assert [v.name for v in p.variables] == ["alpha", "a/S", "b/S", "l/S"]
    assert p.variables[0].unit == "rad" and p.upper[0] == pytest.approx(np.pi / 2)
    assert len(paper_points()) == 13 and len(full_points()) == 135
    assert len(pkmbench.get_problem("crc-eai", arc_step_deg=5).offsets) == 25
    # the case study's C-joint stroke (0.1 m with S = 0.2 m) shrinks the feasible set
    x = (0.8770, 5.0, 2.9674, 2.7805)
    assert pkmbench.get_problem("crc-eai", S=0.2, s_max=0.1).evaluate(x).feasible[0]
    assert not pkmbench.get_problem("crc-eai", S=0.2, s_max=0.05).evaluate(x).feasible[0]
    with pytest.raises(pkmbench.ConfigError, match="at least one of"):
        pkmbench.get_problem("crc-eai", dl_max=0, da_max=0, dd_max=0, db_max=0, ds_max=0)


def test_errors_scale_singular_values():
    x = (0.8770, 5.0, 2.9674, 2.7805)
    base = pkmbench.get_problem("crc-eai", w1=1.0).evaluate(x).f[0]
    doubled = pkmbench.get_problem("crc-eai", w1=1.0, dq_max=0.4, dl_max=1, da_max=1, dd_max=1,
                                   db_max=1, ds_max=1).evaluate(x).f[0]
    assert doubled == pytest.approx(2 * base, rel=1e-12)


def test_diagnostics():
    d = pkmbench.get_problem("crc-eai").diagnostics([0.8770, 5.0, 2.9674, 2.7805])
    w = 0.6
    assert d["fun"] == pytest.approx(1.028026, abs=1e-6)
    assert d["eta1"] == pytest.approx(0.973386, abs=1e-6)   # w1 = 1 check value
    assert d["eta2"] == pytest.approx(1.109986, abs=1e-6)   # w1 = 0 check value
    assert d["fun"] <= w * d["eta1"] + (1 - w) * d["eta2"] + 1e-12
    z0 = -np.sqrt(2.7805 ** 2 - (5 - 2.9674) ** 2)
    assert d["z0"] == pytest.approx(z0)
    assert d["worst_point"][2] == pytest.approx(z0 - 1 / 3)
    assert np.hypot(*d["worst_point"][:2]) == pytest.approx(0.5)
    assert -1 <= d["d_range"][0] <= d["d_range"][1] <= 1
    assert d["s_range"] == pytest.approx([-0.5, 0.5])  # s = -c.p on the radius-1/2 arc


def test_eval_cli_acceptance(capsys):
    code, out, _ = invoke(capsys, "eval", "--problem", "crc-eai", "--json", "0.8770", "5.0", "2.9674", "2.7805")
    d = json.loads(out)
    assert code == 0 and round(d["fun"], 5) == 1.02803 and {"eta1", "eta2"} <= set(d)
    code, out, _ = invoke(capsys, "eval", "--problem", "crc-eai", "--param", "workspace=full", "--json",
                          "0.8770", "5.0", "2.9674", "2.7805")
    assert round(json.loads(out)["fun"], 5) == 1.11959


def test_monte_carlo_check_values_within_2_percent():
    from pkmbench_problems.crc_eai.montecarlo import simulate

    checks = [((0.8770, 5.0, 2.9674, 2.7805), 0.372, 0.1345), ((0.5, 4.0, 3.0, 2.0), 0.296, 0.119)]
    for x, dp, dth in checks:
        r = simulate(x, paper_points(), S=100.0, n=10_000, rng=np.random.default_rng(12))
        assert r["mean_max_dp_mm"] == pytest.approx(dp, rel=0.02)
        assert r["mean_max_dtheta_rad"] == pytest.approx(dth, rel=0.02)
    again = simulate(checks[0][0], paper_points(), n=500, rng=np.random.default_rng(1))
    assert again["mean_max_dp_mm"] == simulate(checks[0][0], paper_points(), n=500,
                                               rng=np.random.default_rng(1))["mean_max_dp_mm"]


def test_published_reference_only_for_paper_settings():
    ref = pkmbench.get_problem("crc-eai").reference_results()
    assert ref["table_v"]["paper-pso"]["best"] == 1.0277
    assert pkmbench.get_problem("crc-eai", w1=0.5).reference_results() is None
    # every Table IV design as printed evaluates within 5e-4 above the printed 1.0277
    f = pkmbench.get_problem("crc-eai").evaluate([row[:4] for row in ref["table_iv"]]).f
    assert ((f - 1.0277 > 0) & (f - 1.0277 < 5e-4)).all()


# -- studies -----------------------------------------------------------------

@pytest.mark.slow
def test_study_eai_maps(tmp_path, capsys):
    code, out, err = invoke(capsys, "study", "crc-eai", "eai-maps", "--arg", "grid=41", "--out", str(tmp_path))
    assert code == 0, err
    import csv

    rows = list(csv.DictReader(open(tmp_path / "eai-maps.csv")))
    assert len(rows) == 12
    by = {(float(r["w1"]), float(r["z"])): float(r["max_usable"]) for r in rows}
    for w in (0, 0.3, 0.6, 1):
        # the paper: the worst EAI lies on the lowest plane
        assert by[(w, -0.558)] > by[(w, -0.458)] > by[(w, -0.358)]
    for z in (-0.358, -0.458, -0.558):
        # and the EAI falls as w1 grows
        assert by[(0, z)] > by[(0.3, z)] > by[(0.6, z)] > by[(1, z)]
    home = [float(r["min"]) for r in rows if float(r["z"]) == -0.458 and float(r["w1"]) == 1]
    assert home[0] == pytest.approx(0.925442, abs=1e-5)  # eta1 at home: the spec's check value
    _assert_png(tmp_path / "eai-maps.png")


@pytest.mark.slow
def test_study_workspace(tmp_path, capsys):
    code, out, _ = invoke(capsys, "study", "crc-eai", "workspace", "--arg", "grid=41", "--out", str(tmp_path))
    assert code == 0
    big = json.loads((tmp_path / "workspace.json").read_text())
    assert big["usable_inside"] and big["z0"] == pytest.approx(-0.458258, abs=1e-6)
    code, out, _ = invoke(capsys, "study", "crc-eai", "workspace", "--arg", "grid=41", "--arg", "s_max=0.05",
                          "--out", str(tmp_path))
    small = json.loads((tmp_path / "workspace.json").read_text())
    assert 0 < small["volume"] < big["volume"]  # Fig. 6: the workspace shrinks with s_max
    _assert_png(tmp_path / "workspace.png")


@pytest.mark.slow
def test_study_monte_carlo(tmp_path, capsys):
    code, out, _ = invoke(capsys, "study", "crc-eai", "monte-carlo", "--arg", "n=2000", "--out", str(tmp_path))
    assert code == 0
    import csv

    rows = list(csv.DictReader(open(tmp_path / "montecarlo.csv")))
    assert float(rows[0]["mean_max_dp_mm"]) == pytest.approx(0.372, rel=0.04)
    assert float(rows[1]["mean_max_dtheta_rad"]) == pytest.approx(0.119, rel=0.04)
    code, _, err = invoke(capsys, "study", "crc-eai", "monte-carlo", "--arg", "designs=0.3,1.6,4.5,2.0",
                          "--out", str(tmp_path))
    assert code == 2 and "is infeasible" in err


def test_study_bad_args(tmp_path, capsys):
    code, _, err = invoke(capsys, "study", "crc-eai", "eai-map", "--out", str(tmp_path))
    assert code == 2 and "did you mean eai-maps" in err
    code, _, err = invoke(capsys, "study", "crc-eai", "eai-maps", "--arg", "w1=0,2", "--out", str(tmp_path))
    assert code == 2 and "every weight must be in [0, 1]" in err


def _assert_png(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 200
    assert img[..., :3].std() > 0.05  # not blank


# -- compiled kernel, numpy fallback and the per-point reference ---------------

def _both_backends(p, X, monkeypatch):
    """(f, violation) from the kernel and from the numpy path of the same instance."""
    monkeypatch.delenv("PKMBENCH_NO_NUMBA", raising=False)
    assert p.backend == "numba"
    fk, vk = p.evaluate(X).f, p.evaluate(X).violation
    monkeypatch.setenv("PKMBENCH_NO_NUMBA", "1")
    assert p.backend == "numpy"
    ev = p.evaluate(X)
    monkeypatch.delenv("PKMBENCH_NO_NUMBA")
    return fk, vk, ev.f, ev.violation


@pytest.mark.parametrize("workspace, w1, n", [("paper", 0.6, 4000), ("paper", 0.0, 1000), ("full", 1.0, 1500)])
@pytest.mark.slow
def test_kernel_equals_numpy_path_on_random_designs(workspace, w1, n, monkeypatch):
    p = pkmbench.get_problem("crc-eai", workspace=workspace, w1=w1)
    X = p.lower + np.random.default_rng(20).random((n, 4)) * (p.upper - p.lower)
    fk, vk, fn, vn = _both_backends(p, X, monkeypatch)
    assert np.array_equal(vk == 0, vn == 0)  # identical feasibility
    assert 0.3 < np.mean(vk == 0) < 0.7
    ok = vk == 0
    np.testing.assert_allclose(fk[ok], fn[ok], rtol=1e-12, atol=0)
    np.testing.assert_allclose(vk, vn, rtol=1e-12, atol=0)  # the same violation, summed in another order


@pytest.mark.slow
def test_kernel_equals_per_point_reference(monkeypatch):
    from pkmbench_problems.crc_eai.reference import reference_evaluate

    p = pkmbench.get_problem("crc-eai")
    X = p.lower + np.random.default_rng(21).random((500, 4)) * (p.upper - p.lower)
    f, v = reference_evaluate(p, X)
    ev = p.evaluate(X)
    assert np.array_equal(ev.feasible, v == 0) and np.array_equal(np.isfinite(f), ev.feasible)
    # the Gram-matrix eigenvalues lose eps * eta2^2 relative; every design below f = 10 agrees to 1e-12
    good = ev.feasible & (f < 10)
    assert good.sum() > 150
    np.testing.assert_allclose(ev.f[good], f[good], rtol=1e-12, atol=0)
    assert (ev.violation[~ev.feasible] > 0).all() and (v[~ev.feasible] > 0).all()


def _knife_edge(p, x, k=3):
    """Adjacent floats of coordinate k around the boundary of feasibility (bisection to 1 ulp)."""
    x = np.array(x, float)
    lo, hi = x.copy(), x.copy()
    hi[k] = p.upper[k]
    assert p.evaluate(lo).feasible[0] and not p.evaluate(hi).feasible[0]
    while np.nextafter(lo[k], hi[k]) != hi[k]:
        mid = lo.copy()
        mid[k] = 0.5 * (lo[k] + hi[k])
        if p.evaluate(mid).feasible[0]:
            lo = mid
        else:
            hi = mid
    return lo, hi


def test_kernel_and_numpy_agree_on_boundary_cases(monkeypatch):
    from pkmbench_problems.crc_eai.reference import reference_evaluate

    p = pkmbench.get_problem("crc-eai")
    # the actuator stroke |d| = S, approached along l from the best-known design (one ulp apart)
    lo, hi = _knife_edge(p, p.best_known().x, k=3)
    edges = np.array([[0, 1.5, 1.5, 1.0], [np.pi / 2, 5, 5, 5], [0, 5, 1.2, 1.0], [np.pi / 2, 1.5, 5, 3.5],
                      [0.5, 3.0, 3.0, 1.0], [0.8, 4.0, 1.5, 2.5], [0.8, 4.0, 1.5, np.nextafter(2.5, 3)],
                      list(INFEASIBLE), lo, hi])
    fk, vk, fn, vn = _both_backends(p, edges, monkeypatch)
    assert np.array_equal(vk == 0, vn == 0)
    assert vk[-2] == 0 and vk[-1] > 0 and vk[5] > 0  # l = |a - b| exactly has no home position
    ok = vk == 0
    np.testing.assert_allclose(fk[ok], fn[ok], rtol=1e-12)
    # a hair (1e-9) inside and outside the stroke boundary, the reference agrees too
    near = np.array([lo - [0, 0, 0, 1e-9], hi + [0, 0, 0, 1e-9]])
    f_ref, v_ref = reference_evaluate(p, near)
    ev = p.evaluate(near)
    assert list(ev.feasible) == [True, False] and list(v_ref == 0) == [True, False]
    assert ev.f[0] == pytest.approx(f_ref[0], rel=1e-12)


def test_near_double_eigenvalues_on_the_axis_match_the_svd():
    # on the z axis two singular values coincide; the trigonometric formula alone loses half the digits
    p = pkmbench.get_problem("crc-eai")
    X = p.lower + np.random.default_rng(22).random((600, 4)) * (p.upper - p.lower)
    X = X[p.evaluate(X).feasible][:60]
    col = lambda v: np.array([[float(v)]])  # noqa: E731
    worst = 0.0
    for x in X:
        z0 = -np.sqrt(x[3] ** 2 - (x[1] - x[2]) ** 2)
        for px in (0.0, 1e-6):
            res = evaluate_points(*(col(v) for v in x), col(px), col(0), col(z0), col(np.sqrt(3) * x[2]))
            if res.feasible[0, 0]:
                sv = singular_values(*x, np.array([px, 0, z0]))
                worst = max(worst, np.max(np.abs(res.sigma().ravel() - sv) / sv))
    assert worst < 1e-12


def test_numba_switch_and_warm(monkeypatch):
    from pkmbench_problems.crc_eai import kernel, model

    p = pkmbench.get_problem("crc-eai")
    p.warm()
    monkeypatch.setenv("PKMBENCH_NO_NUMBA", "1")
    assert p.backend == "numpy"
    assert p.evaluate(F_CHECKS[0][0]).f[0] == pytest.approx(1.028026, abs=1e-6)
    assert (kernel.TAU, kernel.SINGULAR_RATIO, kernel.NEAR_DOUBLE) == (model.TAU, model.SINGULAR_RATIO,
                                                                       model.NEAR_DOUBLE)


def test_reference_evaluate_shapes_and_violation():
    from pkmbench_problems.crc_eai.reference import reference_evaluate

    p = pkmbench.get_problem("crc-eai", workspace="full", w1=0.0)
    f, v = reference_evaluate(p, [F_FULL[0][0], INFEASIBLE])
    assert f.shape == v.shape == (2,)
    assert f[0] == pytest.approx(F_FULL[0][1][0], abs=1e-6) and v[0] == 0
    assert f[1] == np.inf and v[1] > 0


# -- plugin hooks ----------------------------------------------------------------

@pytest.mark.parametrize("workspace", ["paper", "full"])
@pytest.mark.parametrize("w1", [0.0, 0.6, 1.0])
@pytest.mark.slow
def test_best_known_witness_is_feasible_and_attains_f(workspace, w1, monkeypatch):
    from pkmbench_problems.crc_eai.reference import reference_evaluate

    p = pkmbench.get_problem("crc-eai", workspace=workspace, w1=w1)
    bk = p.best_known()
    assert isinstance(bk, pkmbench.BestKnown) and not bk.exact and len(bk.x) == 4
    fk, vk, fn, vn = _both_backends(p, np.array([bk.x]), monkeypatch)
    f_ref, v_ref = reference_evaluate(p, [bk.x])
    assert vk[0] == 0.0 and vn[0] == 0.0 and v_ref[0] == 0.0
    for f in (fk[0], fn[0], f_ref[0]):
        assert abs(f - bk.f) <= 1e-8 * max(1.0, abs(bk.f))
    # no design of a 2,000-point neighbourhood (nor a published one) beats it
    rng = np.random.default_rng(23)
    Y = np.clip(np.array(bk.x) + rng.normal(0, 1e-3, (2000, 4)) * (p.upper - p.lower), p.lower, p.upper)
    assert p.evaluate(Y).f.min() >= bk.f * (1 - 1e-9)
    assert bk.f < p.evaluate(F_CHECKS[0][0]).f[0]


def test_best_known_values_against_the_readme_and_params():
    f = {(ws, w): pkmbench.get_problem("crc-eai", workspace=ws, w1=w).best_known().f
         for ws in ("paper", "full") for w in (0.0, 0.6, 1.0)}
    assert f[("paper", 0.6)] == pytest.approx(0.985070, abs=1e-6)    # README: paper-pso and scipy-de
    assert f[("full", 0.6)] == pytest.approx(1.035202, abs=1e-6)
    assert f[("paper", 0.0)] > f[("paper", 0.6)] > f[("paper", 1.0)]  # eta2 >= eta1 at these designs
    assert pkmbench.get_problem("crc-eai", S=0.2).best_known().f == f[("paper", 0.6)]
    for params in ({"w1": 0.5}, {"arc_step_deg": 5.0}, {"dq_max": 0.3}, {"s_max": 0.5}):
        assert pkmbench.get_problem("crc-eai", **params).best_known() is None


def test_reference_hook_is_typed_and_paper_only():
    ref = pkmbench.get_problem("crc-eai").reference()
    assert isinstance(ref, pkmbench.Reference) and ref.source == "Xu and Li (2016)"
    assert ref.summary["paper-pso"]["best"] == 1.0277 and ref.summary["paper-nms"]["std"] == 0.0151
    assert ref.titles == {"summary": "Table V", "runs": "Tables II to IV", "grid": "Table VI",
                          "designs": "Table IV"}
    assert len(ref.designs) == 10 and ref.designs[4].x == (0.8770, 5.0, 2.9674, 2.7805)
    assert pkmbench.get_problem("crc-eai", workspace="full").reference() is None


def test_variables_tex_and_default_budget():
    p = pkmbench.get_problem("crc-eai")
    assert [v.tex for v in p.variables] == [r"\alpha", "a/S", "b/S", "l/S"]
    assert isinstance(type(p).default_budget, int) and 1000 <= type(p).default_budget <= 60_000


@pytest.mark.slow
def test_study_monte_carlo_standard_errors_and_labels(tmp_path, capsys):
    import csv

    code, out, _ = invoke(capsys, "study", "crc-eai", "monte-carlo", "--arg", "n=400", "--out", str(tmp_path))
    assert code == 0
    rows = list(csv.DictReader(open(tmp_path / "montecarlo.csv")))
    samples = list(csv.DictReader(open(tmp_path / "montecarlo-samples.csv")))
    assert rows[0]["label"] == "(alpha, a/S, b/S, l/S) = (0.877, 5, 2.967, 2.781)"
    for k, row in enumerate(rows):
        dp = np.array([float(s["dp_mm"]) for s in samples if int(s["design"]) == k])
        dth = np.array([float(s["dtheta_rad"]) for s in samples if int(s["design"]) == k])
        assert len(dp) == 400
        n = len(dp)
        se_dp = np.sqrt(((dp - dp.sum() / n) ** 2).sum() / (n - 1) / n)
        se_dth = np.sqrt(((dth - dth.sum() / n) ** 2).sum() / (n - 1) / n)
        assert float(row["mean_max_dp_mm"]) == pytest.approx(dp.sum() / n, rel=1e-12)
        assert float(row["se_dp_mm"]) == pytest.approx(se_dp, rel=1e-9)
        assert float(row["se_dtheta_rad"]) == pytest.approx(se_dth, rel=1e-9)
        assert f"{float(row['mean_max_dp_mm']):.4f} +- {se_dp:.4f}" in out


@pytest.mark.slow
def test_study_fig8_builds_each_run_from_its_own_params(tmp_path, capsys):
    """fig8 simulates each w1's best run with that run's own instance (its workspace), not the CLI's.

    catches: a study that reuses the instance it was given (``problem.offsets``: the paper arc)
    for runs stored with ``workspace=full``, or one that picks a run other than the best per w1.
    """
    import csv

    from pkmbench_problems.crc_eai.montecarlo import simulate

    x_best, x_worse = [0.8770, 5.0, 2.9674, 2.7805], [0.5, 4.0, 3.0, 2.0]
    runs = []
    for k, (w1, x, fun) in enumerate([(0.0, x_best, 1.2), (0.0, x_worse, 1.5), (1.0, x_best, 1.06)]):
        runs.append({"run_id": f"r{k}", "problem": "crc-eai", "solver": "s", "status": "ok", "feasible": True,
                     "params": {"w1": w1, "workspace": "full"}, "options": {}, "run_index": k, "nfev": 1,
                     "trace": [], "fun": fun, "x": x})
    (tmp_path / "res").mkdir()
    (tmp_path / "res" / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in runs))
    code, out, err = invoke(capsys, "study", "crc-eai", "fig8", "--arg", f"results={tmp_path / 'res'}",
                            "--arg", "n=300", "--out", str(tmp_path))
    assert code == 0, err
    rows = list(csv.DictReader(open(tmp_path / "fig8-pose-errors.csv")))
    assert [float(r["w1"]) for r in rows] == [0.0, 1.0]
    for k, row in enumerate(rows):
        assert float(row["alpha"]) == x_best[0]
        sim = simulate(x_best, full_points(), S=100.0, n=300,
                       rng=np.random.default_rng(np.random.SeedSequence(0, spawn_key=(k,))))
        assert float(row["mean_max_dp_mm"]) == pytest.approx(sim["mean_max_dp_mm"], rel=1e-12)
    assert simulate(x_best, paper_points(), S=100.0, n=300, rng=np.random.default_rng(
        np.random.SeedSequence(0, spawn_key=(0,))))["mean_max_dp_mm"] != float(rows[0]["mean_max_dp_mm"])


def test_problem_and_studies_modules_have_no_import_cycle():
    """studies.py never imports problem.py (it uses the instance it is given); problem.py imports studies at the top.

    catches: the old cycle (problem imports STUDIES, studies imports CrcEai) or a function-level
    import that dodges it.
    """
    import ast
    from pathlib import Path

    import pkmbench_problems.crc_eai as pkg

    here = Path(pkg.__file__).parent
    studies = ast.parse((here / "studies.py").read_text())
    mods = {n.module for n in ast.walk(studies) if isinstance(n, ast.ImportFrom)}
    assert not any(m and m.split(".")[-1] == "problem" for m in mods) and "problem" not in mods
    problem = ast.parse((here / "problem.py").read_text())
    top = {n.module for n in problem.body if isinstance(n, ast.ImportFrom)}
    nested = {n.module for f in ast.walk(problem) if isinstance(f, ast.FunctionDef)
              for n in ast.walk(f) if isinstance(n, ast.ImportFrom)}
    assert "studies" in top and "studies" not in nested
    assert pkmbench.get_problem("crc-eai").studies is __import__(
        "pkmbench_problems.crc_eai.studies", fromlist=["STUDIES"]).STUDIES


# sha256 (first 16 hex digits) of f and violation of the raw kernel on `_digest_designs`, computed
# with the kernel of commit 84dc846 (the kernel before the constraint hooks) on x86-64 / glibc
KERNEL_DIGESTS = {("paper", 0.6): "92fdfe8fe134feed", ("paper", 0.0): "296a7bd483dd9f42",
                  ("full", 0.6): "4b06885ec0084777", ("full", 0.0): "dd87c07d73d39155"}


def _digest_designs(p, n, seed=77):
    """n designs rounded to 1e-6 plus box corners and home-boundary designs; cos/sin rounded to
    1e-12 so that the inputs do not depend on numpy's SIMD cos/sin of the machine."""
    X = np.round(p.lower + np.random.default_rng(seed).random((n, 4)) * (p.upper - p.lower), 6)
    corners = np.array([[(p.lower if (k >> i) & 1 == 0 else p.upper)[i] for i in range(4)] for k in range(16)])
    edges = np.array([[0.8, 4.0, 1.5, 2.5], [0.8, 4.0, 1.5, np.nextafter(2.5, 3)], [0.5, 3.0, 3.0, 1.0],
                      [0.0, 5.0, 1.2, 1.0], [np.pi / 2, 1.5, 5.0, 3.5], [0.3, 1.6, 4.5, 2.0]])
    X = np.vstack([X, corners, edges])
    return X, np.round(np.cos(X[:, 0]), 12), np.round(np.sin(X[:, 0]), 12)


@pytest.mark.parametrize("workspace, w1", sorted(KERNEL_DIGESTS))
@pytest.mark.slow
def test_kernel_bits_unchanged_against_stored_digest(workspace, w1, monkeypatch):
    """The raw kernel's f and violation on 12,022 designs hash to the digest of the earlier kernel.

    catches: any change of a single bit of f or violation by a rework of the kernel (another
    summation order, a fused multiply-add, a reordered product, fastmath, a different bound
    that changes which points get an exact arccos when it is not exact).
    """
    import hashlib

    from pkmbench_problems.crc_eai import kernel

    p = pkmbench.get_problem("crc-eai", workspace=workspace, w1=w1)
    X, ca, sa = _digest_designs(p, 12_000)
    f, v = np.empty(len(X)), np.empty(len(X))
    kernel.eai_max(X, ca, sa, p._pts, p._s_max_fixed, w1, p.errors.dq ** 2, p.errors.E2, f, v)
    assert 0.4 < np.mean(v == 0) < 0.6
    assert hashlib.sha256(f.tobytes() + v.tobytes()).hexdigest()[:16] == KERNEL_DIGESTS[(workspace, w1)]
