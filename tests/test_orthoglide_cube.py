"""orthoglide-cube: the spec's check values and oracles, both code paths against the per-point reference."""

from __future__ import annotations

import csv
import importlib.util
import itertools
import math

import numpy as np
import pytest

import pkmbench
from pkmbench_problems.orthoglide_cube import OrthoglideCube
from pkmbench_problems.orthoglide_cube.model import (C_STAR, L_STAR, diagonal_psi, lattice, lattice_points,
                                                     point_terms)
from pkmbench_problems.orthoglide_cube.problem import kernel_module
from pkmbench_problems.orthoglide_cube.reference import (evaluate_point, forward_kinematics,
                                                         reference_design, reference_evaluate)
from pkmbench_problems.orthoglide_cube.studies import transmission_data

from conftest import invoke

BACKENDS = ["numpy"] + (["numba"] if kernel_module() is not None else [])
L_CLOSED = 1.552914270615124                      # the spec's L* = (3/2)(sqrt 6 - sqrt 2)
WITNESS = (L_STAR * (1 + 1e-9), C_STAR, C_STAR, C_STAR)

# spec, "Check values": per point at L = 1.8 (p, rho, psi ascending)
POINTS = [
    ((0, 0, 0), (-1.8, -1.8, -1.8), (1, 1, 1)),
    ((0.3, 0.3, 0.3), ("-1.4492855685",) * 3, ("0.7446032070", "1.2069985423", "1.2069985423")),
    ((0.6, 0.7, 0.65), ("-0.9256146302", "-0.8676415407", "-0.8959624834"),
     ("0.5428746737", "1.6799748631", "1.7714757725")),
    ((-0.4, -0.3, -0.35), ("-2.1399712641", "-2.0197383522", "-2.0791616466"),
     ("0.8203997839", "0.8425432508", "1.6786691389")),
    ((0.6, -0.3, 0.15), ("-1.1684739184", "-1.9904141504", "-1.5203293088"),
     ("0.7839341039", "0.9482547288", "1.2999029613")),
]
# per design: x, f, violation, psi range (or None), the non-zero terms (the others are exactly 0)
DESIGNS = [
    (WITNESS, "1.552914272168", "0", ("0.5000000004", "1.9999999978"), {}),
    ((L_STAR * (1 - 1e-6), C_STAR, C_STAR, C_STAR), "inf", "0.0000033750", ("0.4999996250", "2.0000030000"),
     {"lower": "7.5e-7", "upper": "2.625e-6"}),
    ((2.0, 0, 0, 0), "inf", "0.0690449676", ("0.6516685226", "2.1483314774"), {"upper": "0.0690449676"}),
    ((2.0, 0.13, 0.13, 0.13), "2", "0", ("0.5869646700", "1.6216728123"), {}),
    ((1.8, 0.1, 0.2, 0.15), "1.8", "0", ("0.5428746737", "1.7714757725"), {}),
    ((2.5, -0.3, 0.2, 0.1), "2.5", "0", ("0.6972846234", "1.7079044882"), {}),
    ((1.6, 0.134, 0.134, 0.134), "1.6", "0", ("0.5110240751", "1.9361040774"), {}),
    ((1.5, 0.134, 0.134, 0.134), "inf", "0.1208101212", ("0.4867506359", "2.1151488034"),
     {"lower": "0.0264987282", "upper": "0.0943113930"}),
    ((1.0, 0, 0, 0), "inf", "10.3029699485", None,
     {"lower": "0.3776735252", "upper": "9.4297302301", "assembly": "0.4955661932"}),
    ((2.0, 0.5, 0.5, 0.5), "inf", "4.0795936571", None, {"lower": "0.7373566281", "upper": "3.3422370290"}),
    ((1.2, -0.8, 0.9, 0), "inf", "229.3621545901", None,
     {"reach": "61.6840277778", "lower": "84.0545404240", "upper": "83.4975824582",
      "assembly": "0.1260039301"}),
]
TERMS = ("reach", "lower", "upper", "assembly")


def approx(text):
    """The printed value to 1e-9 relative, or to half a unit of its last printed digit if coarser."""
    text = str(text)
    if text == "inf":
        return math.inf
    v = float(text)
    mant = text.lower().split("e")[0]
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    exp = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    return pytest.approx(v, rel=1e-9, abs=0.5 * 10.0 ** (exp - decimals))


def _terms_of(problem, x, backend):
    t = problem.terms(np.atleast_2d(x), backend)[0]
    return dict(zip(TERMS, t))


def _one(L, p):
    return point_terms(np.array([[float(L)]]), *(np.array([[float(v)]]) for v in p), 0.5, 2.0)


def _random(n, seed, problem=None):
    p = problem or OrthoglideCube()
    return p.lower + np.random.default_rng(seed).random((n, 4)) * (p.upper - p.lower)


# -- check values ----------------------------------------------------------------------------------

@pytest.mark.parametrize("p, rho, psi", POINTS)
def test_check_values_per_point(p, rho, psi):
    t = _one(1.8, p)
    ref = evaluate_point(1.8, p)
    for got in (t.rho[:, 0, 0], ref.rho):
        assert list(got) == [pytest.approx(float(r), abs=1e-10) for r in rho]
    for got in (t.psi[:, 0, 0], ref.psi):
        assert list(got) == [approx(v) for v in psi]


@pytest.mark.parametrize("x, f, violation, psi_range, nonzero", DESIGNS)
def test_check_values_per_design(x, f, violation, psi_range, nonzero):
    p = OrthoglideCube()
    ev = p.evaluate(x)
    assert ev.f[0] == approx(f)
    assert ev.violation[0] == approx(violation)
    ref = reference_design(x)
    assert ref["f"] == approx(f) and ref["violation"] == approx(violation)
    for backend in BACKENDS:
        terms = _terms_of(p, x, backend)
        for name in TERMS:
            want = nonzero.get(name, "0")
            assert terms[name] == approx(want), (backend, name)
            assert ref[name] == approx(want), ("reference", name)
            if want == "0":
                assert terms[name] == 0.0 and ref[name] == 0.0
    d = p.diagnostics(x)
    for name in TERMS:
        assert d[name] == approx(nonzero.get(name, "0"))
    if psi_range is not None:
        assert (d["psi_min"], d["psi_max"]) == (approx(psi_range[0]), approx(psi_range[1]))
        assert tuple(ref["psi_range"]) == (approx(psi_range[0]), approx(psi_range[1]))


def test_eval_cli_names_the_violated_constraint(capsys):
    code, out, _ = invoke(capsys, "eval", "--problem", "orthoglide-cube", "2.0", "0", "0", "0")
    assert code == 0
    lines = {k.strip(): v.strip() for k, v in (ln.split(" = ", 1) for ln in out.splitlines() if " = " in ln)}
    assert lines["feasible"] == "False"
    assert float(lines["upper"]) == approx("0.0690449676")
    assert float(lines["lower"]) == 0.0 and float(lines["reach"]) == 0.0 and float(lines["assembly"]) == 0.0
    # psi_max = 2.148 > 2 at the corner towards -(1, 1, 1), the only violating point
    assert float(lines["psi_max"]) == approx("2.1483314774")
    assert lines["worst_point"] == "[-0.5, -0.5, -0.5]"
    assert int(lines["points_violating"]) == 1


# -- analytic oracles ------------------------------------------------------------------------------

def test_isotropy_at_O():
    for L in (1.0, 1.8, 3.0):
        t = _one(L, (0, 0, 0))
        assert t.det_n[0, 0] == 1.0 and (t.rho[:, 0, 0] == -L).all()
        assert np.abs(t.psi[:, 0, 0] - 1.0).max() <= 4.5e-16   # J^-1 = I exactly; its sigma to an ulp
        ref = evaluate_point(L, (0, 0, 0))
        assert (ref.j_inv == np.eye(3)).all()


@pytest.mark.parametrize("L", [1.8, L_STAR])
def test_diagonal_closed_form_against_svd(L):
    t = np.linspace(-L / np.sqrt(6), L / np.sqrt(3), 41)[1:-1]   # 39 values, inside the valid range
    closed = diagonal_psi(t, L)
    model = point_terms(np.array([[L]]), t[None], t[None], t[None], 0.5, 2.0).psi[:, 0]
    svd = np.array([evaluate_point(L, (ti, ti, ti)).psi for ti in t]).T
    np.testing.assert_allclose(model, closed, rtol=1e-12)
    np.testing.assert_allclose(svd, closed, rtol=1e-12)


def test_bounds_reached_at_q1_and_q2_of_the_optimum():
    q1, q2 = C_STAR + 0.5, C_STAR - 0.5
    assert q1 == pytest.approx(L_STAR / np.sqrt(6), abs=1e-15)
    assert q2 == pytest.approx(-L_STAR / (3 * np.sqrt(2)), abs=1e-15)
    a, b = _one(L_STAR, (q1,) * 3).psi[:, 0, 0], _one(L_STAR, (q2,) * 3).psi[:, 0, 0]
    assert abs(a[0] - 0.5) < 1e-14 and abs(a[2] - 2) < 1e-14 and abs(a[1] - 2) < 1e-14
    assert abs(b[2] - 2) < 1e-14 and abs(b[0] - 0.8) < 1e-14
    assert L_STAR == pytest.approx(L_CLOSED, rel=1e-15)
    assert L_STAR == pytest.approx(6 / (np.sqrt(6) + np.sqrt(2)), rel=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
def test_optimum_is_the_boundary_of_the_feasible_set(backend):
    p = OrthoglideCube()
    X = np.array([[L_STAR * s, C_STAR, C_STAR, C_STAR] for s in (1 + 1e-9, 1 - 1e-9, 1 + 1e-7, 1 - 1e-7)])
    v = p.terms(X, backend).sum(axis=1)
    assert list(v == 0.0) == [True, False, True, False]
    _, vr = reference_evaluate(p, X)
    assert list(vr == 0.0) == [True, False, True, False]


@pytest.mark.slow
def test_optimum_on_a_41_cubed_lattice():
    p = OrthoglideCube(n_grid=41)
    x = (L_STAR * (1 + 1e-12), C_STAR, C_STAR, C_STAR)
    for backend in BACKENDS:
        assert p.terms(np.array([x]), backend).sum() == 0.0
    d = p.diagnostics(x)
    assert d["feasible"] and d["n_points"] == 41 ** 3
    assert 0.5 < d["psi_min"] < 0.5 + 1e-11 and 2 - 1e-10 < d["psi_max"] < 2
    assert d["det_n_min"] >= 0.272


def test_joint_range_against_closed_form():
    d = OrthoglideCube().diagnostics((L_STAR, C_STAR, C_STAR, C_STAR))   # x*, not the witness
    assert d["rho_range"] == [approx("-1.9102465483"), approx("-0.6339745962")]
    # over the cube: the upper end at Q1, the lower end at (c* - 1/2, 0, 0) and its permutations
    low, high = C_STAR - 0.5 - L_STAR, -(C_STAR + 0.5)
    assert high - low == pytest.approx(L_STAR * (1 - 1 / np.sqrt(6) + 1 / (3 * np.sqrt(2))), rel=1e-14)
    assert high - low == approx("1.284965078184")
    for i in range(3):
        p = np.zeros(3)
        p[i] = C_STAR - 0.5
        assert abs(_one(L_STAR, p).rho[i, 0, 0] - low) < 1e-15
    assert abs(_one(L_STAR, (C_STAR + 0.5,) * 3).rho[:, 0, 0] - high).max() < 1e-15
    L, px, py, pz = lattice_points(np.array([[L_STAR, C_STAR, C_STAR, C_STAR]]), lattice(41))
    rho = point_terms(L, px, py, pz, 0.5, 2.0).rho
    assert low <= rho.min() < low + 1e-3 and rho.max() == pytest.approx(high, abs=1e-15)


@pytest.mark.slow
def test_inverse_jacobian_against_central_differences_of_the_ik():
    rng = np.random.default_rng(5)
    L = 1.2 + 1.6 * rng.random(300)
    p = rng.uniform(-0.55, 0.55, (300, 3)) * L[:, None]
    h = 1e-6

    def rho(q):
        return point_terms(L[None], q[None, :, 0], q[None, :, 1], q[None, :, 2], 0.5, 2.0).rho[:, 0]

    fd = np.empty((300, 3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd[:, :, j] = ((rho(p + e) - rho(p - e)) / (2 * h)).T
    worst = 0.0
    for n in range(300):
        ref = evaluate_point(L[n], p[n])
        assert ref.j_inv is not None
        worst = max(worst, np.abs(fd[n] - ref.j_inv).max() / np.abs(ref.j_inv).max())
        # and the model's psi are the singular values of the finite-difference J^-1, inverted
        sv = np.linalg.svd(fd[n], compute_uv=False)
        np.testing.assert_allclose(_one(L[n], p[n]).psi[:, 0, 0], 1 / sv, rtol=1e-7)
    assert worst < 1e-8


def test_forward_kinematics_inverts_the_ik():
    rng = np.random.default_rng(6)
    L = 1.2 + 1.6 * rng.random(300)
    p = rng.uniform(-0.55, 0.55, (300, 3)) * L[:, None]
    t = point_terms(L[None], p[None, :, 0], p[None, :, 1], p[None, :, 2], 0.5, 2.0)
    checked = 0
    for n in np.flatnonzero(t.reachable[0] & (t.det_n[0] > 0.05)):
        q = forward_kinematics(L[n], t.rho[:, 0, n])
        assert q is not None and np.abs(q - p[n]).max() < 1e-12
        checked += 1
    assert checked > 250


def test_permutation_symmetry():
    rng = np.random.default_rng(7)
    p = rng.uniform(-0.6, 0.6, (200, 3))
    L = np.full((1, 1), 1.7)
    base = point_terms(L, p[None, :, 0], p[None, :, 1], p[None, :, 2], 0.5, 2.0)
    for perm in itertools.permutations(range(3)):
        q = p[:, perm]
        t = point_terms(L, q[None, :, 0], q[None, :, 1], q[None, :, 2], 0.5, 2.0)
        np.testing.assert_allclose(t.rho, base.rho[list(perm)], rtol=0, atol=1e-15)
        np.testing.assert_allclose(t.psi, base.psi, rtol=1e-13)
    prob = OrthoglideCube()
    X = _random(50, 8)
    v = prob.evaluate(X).violation
    for perm in itertools.permutations(range(3)):
        vp = prob.evaluate(np.column_stack([X[:, 0], X[:, 1:][:, perm]])).violation
        np.testing.assert_allclose(vp, v, rtol=1e-13)
        assert ((vp == 0) == (v == 0)).all()


# -- the code paths --------------------------------------------------------------------------------

def test_lattice_order_and_parameters():
    g = lattice(5)
    for i, j, k in ((0, 0, 0), (1, 2, 3), (4, 0, 2), (4, 4, 4)):
        assert tuple(g[25 * i + 5 * j + k]) == (i / 4 - 0.5, j / 4 - 0.5, k / 4 - 0.5)
    assert lattice(2).shape == (8, 3) and OrthoglideCube(n_grid=3).offsets.shape == (27, 3)
    for bad in ({"n_grid": 1}, {"n_grid": 2.5}, {"psi_lo": 0.0}, {"psi_lo": 1.0, "psi_hi": 1.0},
                {"psi_hi": 0.9}):
        with pytest.raises(pkmbench.ConfigError):
            OrthoglideCube(**bad)
    assert [v.tex for v in OrthoglideCube().variables] == ["L/L_W", "c_x/L_W", "c_y/L_W", "c_z/L_W"]


@pytest.mark.slow
def test_no_nan_or_warning_anywhere_in_the_box_and_at_singular_points():
    p = OrthoglideCube()
    corners = np.array(list(itertools.product((1.0, 3.0), (-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0))))
    # (1, 0, 0.5, 0) has the lattice point (0, 1, 0): n_11 = n_33 = 0 exactly and det N = 0
    singular = np.array([[1.0, 0.0, 0.5, 0.0], [1.0, 0.5, 0.5, 0.5], [1.0, 0.0, 0.0, 0.0]])
    X = np.vstack([_random(1000, 9), corners, singular])
    with np.errstate(all="raise"):
        t = p.terms(X, "numpy")
        diag = p._diagnostics(X)
    assert np.isfinite(t).all() and (t >= 0).all()
    assert all(not np.isnan(np.asarray(v, float)).any() for k, v in diag.items()
               if k not in ("psi_min", "psi_max", "psi_min_at", "psi_max_at", "worst_point", "det_n_min",
                            "det_n_min_at", "rho_range"))
    for backend in BACKENDS:
        np.testing.assert_allclose(p.terms(X, backend), t, rtol=1e-12, atol=1e-15)
    pt = _one(1.0, (0.0, 1.0, 0.0))
    assert pt.reachable[0, 0] and not pt.defined[0, 0]
    assert (pt.lower[0, 0], pt.upper[0, 0], pt.assembly[0, 0]) == (1.0, 1.0, 0.0)
    ref = evaluate_point(1.0, (0.0, 1.0, 0.0))
    assert ref.singular and (ref.lower, ref.upper, ref.assembly) == (1.0, 1.0, 0.0)
    # next to a parallel singularity (det N ~ 1e-31 at p = (1, 1, 1), L = sqrt 3): psi_max huge, term 1
    near = _one(np.sqrt(3.0), (1.0, 1.0, 1.0))
    assert near.defined[0, 0] and near.upper[0, 0] == pytest.approx(1.0, abs=1e-12)
    assert evaluate_point(np.sqrt(3.0), (1.0, 1.0, 1.0)).upper == pytest.approx(1.0, abs=1e-12)


def test_population_equals_single_designs():
    p = OrthoglideCube()
    X = np.vstack([_random(40, 10), [WITNESS]])
    for backend in BACKENDS:
        t = p.terms(X, backend)
        single = np.vstack([p.terms(X[i:i + 1], backend) for i in range(len(X))])
        np.testing.assert_allclose(t, single, rtol=1e-12, atol=0)
    ev = p.evaluate(X)
    for i in (0, 7, 40):
        e1 = p.evaluate(X[i])
        assert e1.f[0] == ev.f[i] and e1.violation[0] == pytest.approx(ev.violation[i], rel=1e-12, abs=0)


def _boundary_designs(n, seed):
    """Designs L_min(c) (1 -+ 1e-9) for random centres c (bisection: feasibility is monotone in L)."""
    p = OrthoglideCube()
    rng = np.random.default_rng(seed)
    c = np.vstack([C_STAR + rng.uniform(-0.05, 0.05, (n // 2, 3)), rng.uniform(-0.4, 0.4, (n - n // 2, 3))])
    lo, hi = np.ones(len(c)), np.full(len(c), 3.0)
    feasible = lambda L: p.evaluate(np.column_stack([L, c])).feasible  # noqa: E731
    keep = ~feasible(lo) & feasible(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        ok = feasible(mid)
        lo, hi = np.where(ok, lo, mid), np.where(ok, mid, hi)
    c, hi = c[keep], hi[keep]
    return np.vstack([np.column_stack([hi * (1 - 1e-9), c]), np.column_stack([hi * (1 + 1e-9), c])]), len(c)


@pytest.mark.slow
def test_paths_against_reference_near_the_boundary():
    p = OrthoglideCube()
    X, n = _boundary_designs(40, 11)
    assert n >= 30
    _, vr = reference_evaluate(p, X)
    assert (vr[:n] > 0).all() and (vr[n:] == 0).all()
    for backend in BACKENDS:
        v = p.terms(X, backend).sum(axis=1)
        assert ((v == 0) == (vr == 0)).all()
        # the violation is ~1e-9 here: the rounding of 1 - psi / bound (1e-16) needs an absolute floor
        np.testing.assert_allclose(v, vr, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("n_grid, n", [(2, 1500), pytest.param(5, 150, marks=pytest.mark.slow)])
def test_paths_against_reference_on_random_designs(n_grid, n):
    p = OrthoglideCube(n_grid=n_grid)
    X = _random(n, 12 + n_grid, p)
    f_ref, v_ref = reference_evaluate(p, X)
    assert 0.05 < (v_ref == 0).mean() < 0.95
    for backend in BACKENDS:
        v = p.terms(X, backend).sum(axis=1)
        assert ((v == 0) == (v_ref == 0)).all()
        np.testing.assert_allclose(v, v_ref, rtol=1e-10, atol=1e-14)
    ev = p.evaluate(X)
    np.testing.assert_array_equal(ev.f, f_ref)


@pytest.mark.slow
def test_kernel_against_numpy_path():
    if "numba" not in BACKENDS:
        pytest.skip("the kernel is off (numba missing or PKMBENCH_NO_NUMBA=1)")
    p = OrthoglideCube()
    X = np.vstack([_random(4000, 20), _boundary_designs(20, 21)[0]])
    tk, tn = p.terms(X, "numba"), p.terms(X, "numpy")
    assert ((tk.sum(axis=1) == 0) == (tn.sum(axis=1) == 0)).all()
    np.testing.assert_allclose(tk, tn, rtol=1e-12, atol=1e-15)


def test_backend_follows_environment(monkeypatch):
    monkeypatch.setenv("PKMBENCH_NO_NUMBA", "1")
    p = OrthoglideCube()
    assert p.backend == "numpy"
    assert p.evaluate(WITNESS).feasible[0]
    with pytest.raises(pkmbench.ConfigError):
        p.terms(np.array([WITNESS]), "numba")
    monkeypatch.delenv("PKMBENCH_NO_NUMBA")
    assert p.backend == ("numba" if importlib.util.find_spec("numba") is not None else "numpy")


# -- best known, budget and study ------------------------------------------------------------------

def test_best_known_contract():
    p = pkmbench.get_problem("orthoglide-cube")
    bk = p.best_known()
    assert bk.exact and bk.f == pytest.approx(L_CLOSED, rel=1e-15)
    assert bk.x == WITNESS and bk.x[1] == 1 - math.sqrt(3) / 2
    ev = p.evaluate(bk.x)
    assert ev.feasible[0] and abs(ev.f[0] - bk.f) <= 1e-8 * max(1, abs(bk.f))
    assert ev.f[0] == approx("1.552914272168")
    assert OrthoglideCube(n_grid=3).best_known() is None and OrthoglideCube(psi_hi=3).best_known() is None
    assert OrthoglideCube.default_budget == 10_000


@pytest.mark.slow
def test_study_diagonal_against_closed_form(tmp_path, monkeypatch):
    p = OrthoglideCube()
    data = transmission_data(p, WITNESS, n_diag=21, n_face=5)
    t = C_STAR + data["u"]
    np.testing.assert_allclose(data["diagonal"]["psi"], diagonal_psi(t, WITNESS[0]), rtol=1e-12)
    # the faces: psi_min = 1/2 at the corner Q1 of the faces x+, y+, z+; psi_max = 2 at Q2
    for axis in range(3):
        assert np.nanmin(data["faces"][(axis, 1)]["psi"][0]) == pytest.approx(0.5, abs=1e-9)
        assert np.nanmax(data["faces"][(axis, -1)]["psi"][2]) == pytest.approx(2.0, abs=1e-8)
    # rendering PNG and PDF costs 3 s: the figure is built, but pkmbench.report.plots.save (the core's) is not run
    import pkmbench.report.plots

    saved = []

    def fake_save(fig, out, stem, formats=("png",)):
        saved.append((len(fig.axes), stem, tuple(formats)))
        import matplotlib.pyplot as plt

        plt.close(fig)
        return [out / f"{stem}.{formats[0]}"]

    monkeypatch.setattr(pkmbench.report.plots, "save", fake_save)
    text = p.studies["transmission"].run(p, tmp_path, design=",".join(repr(float(v)) for v in WITNESS),
                                         n_diag=11, n_face=5)
    # 13 axes and 2 colorbars
    assert "feasible" in text and saved == [(15, "orthoglide-transmission", ("png", "pdf"))]
    with open(tmp_path / "orthoglide-transmission.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["where"] == "diagonal"]
    assert len(rows) == 11
    t = np.array([float(r["x"]) for r in rows])
    psi = np.array([[float(r[f"psi_{k}"]) for r in rows] for k in (1, 2, 3)])
    np.testing.assert_allclose(psi, diagonal_psi(t, WITNESS[0]), rtol=1e-12)
    with pytest.raises(pkmbench.ConfigError):
        p.studies["transmission"].run(p, tmp_path, design="0.5,0,0,0", n_diag=11, n_face=5)
