"""The bi-objective PKM problems: values at hand-checked designs, the single-objective violation kept,
and the stored reference sets (feasible, mutually non-dominated, epsilon-constraint points on them)."""

from __future__ import annotations

import numpy as np
import pytest

from pkmbench_problems.crc_eai import CrcEai
from pkmbench_problems.crc_eai.biobj import CrcEaiBiobj
from pkmbench_problems.delta_cyl import DeltaCyl
from pkmbench_problems.delta_cyl.biobj import DeltaCylBiobj
from pkmbench_problems.orthoglide_cube import OrthoglideCube
from pkmbench_problems.orthoglide_cube.biobj import OrthoglideCubeBiobj, front_closed_form

L_STAR = 1.552914270615124          # the orthoglide spec's closed form
C_STAR = 1.0 - np.sqrt(3.0) / 2.0


def test_crc_eai_objectives_are_the_specs_w1_1_and_w1_0_values():
    """The spec's check values: f at w1 = 1 is max eta1, at w1 = 0 max eta2 (paper arc and full cylinder).
    catches: the objectives swapped, max(w1 eta1 + ...) at another w1, eta2 taken as 1/eta1, or the full
    instance evaluated on the arc."""
    x = [0.8770, 5.0, 2.9674, 2.7805]
    F = CrcEaiBiobj().evaluate(x).f[0]
    assert F == pytest.approx([0.973386, 1.109986], abs=1e-6)
    assert CrcEaiBiobj(workspace="full").evaluate(x).f[0] == pytest.approx([1.064608, 1.202067], abs=1e-6)
    assert CrcEaiBiobj().evaluate([0.5, 4.0, 3.0, 2.0]).f[0] == pytest.approx([0.999787, 1.447567], abs=1e-6)
    ev = CrcEaiBiobj().evaluate([0.3, 1.6, 4.5, 2.0])  # the spec's infeasible design
    assert np.isinf(ev.f).all() and ev.violation[0] > 0


def test_delta_cyl_objectives_and_the_budget_kept_as_the_admissible_bound():
    """Spec check values: (1.2, 1.8, 0.6, 1.2) has worst kappa 1.8940003573 and size 3.0; (1.2, 1.9, 0.6, 1.2)
    is infeasible by exactly the budget term 0.1.
    catches: kappa replaced by its inverse, the size objective not a + b, or the budget dropped."""
    ev = DeltaCylBiobj().evaluate([[1.2, 1.8, 0.6, 1.2], [1.21, 1.77, 0.57, 1.19], [1.2, 1.9, 0.6, 1.2]])
    assert ev.f[0] == pytest.approx([1.8940003573, 3.0], abs=1e-10)
    assert ev.f[1] == pytest.approx([1.9269198164, 2.98], abs=1e-10)
    assert np.isinf(ev.f[2]).all() and ev.violation[2] == pytest.approx(0.1, abs=1e-12)


def test_orthoglide_deviation_from_the_specs_psi_ranges_and_the_bounds_no_longer_constraints():
    """D = max(psi_max, 1/psi_min) from the spec's printed psi ranges; (2, 0, 0, 0), infeasible for
    psi in [1/2, 2], is feasible here with D = 2.1483314774; L* of the spec is the point at D = 2.
    catches: D = psi_max alone (misses 1/psi_min), the transmission bounds still enforced, L not the first
    objective, a closed form off the spec's L*."""
    ev = OrthoglideCubeBiobj().evaluate([[2.0, 0.13, 0.13, 0.13], [1.8, 0.1, 0.2, 0.15], [2.0, 0.0, 0.0, 0.0]])
    assert ev.feasible.all()
    assert ev.f[0] == pytest.approx([2.0, 1 / 0.5869646700], rel=1e-9)
    assert ev.f[1] == pytest.approx([1.8, 1 / 0.5428746737], rel=1e-9)
    assert ev.f[2] == pytest.approx([2.0, 2.1483314774], rel=1e-9)
    L, c = front_closed_form(np.array([2.0]))
    assert L[0] == pytest.approx(L_STAR, rel=1e-14) and c[0] == pytest.approx(C_STAR, rel=1e-13)
    w = OrthoglideCubeBiobj().evaluate([L_STAR * (1 + 1e-9), C_STAR, C_STAR, C_STAR]).f[0]
    assert w[1] == pytest.approx(2.0, abs=1e-8) and w[1] <= 2.0


@pytest.mark.parametrize("make, single", [
    (lambda: CrcEaiBiobj(), lambda: CrcEai()),                       # default w1 = 0.6: w1 does not matter
    (lambda: CrcEaiBiobj(workspace="full"), lambda: CrcEai(workspace="full", w1=0.3)),
    (lambda: DeltaCylBiobj(), lambda: DeltaCyl()),
    (lambda: OrthoglideCubeBiobj(), lambda: OrthoglideCube(psi_lo=0.25, psi_hi=4.0)),
])
def test_violation_is_the_single_objective_problems_bit_for_bit(make, single):
    """Over random designs of the box and near the feasible optimum: the same violation, bit for bit, and F
    finite exactly where it is 0; the constraint vector reproduces it.
    catches: a violation rebuilt in another summation order, a dropped or extra term, F finite where
    infeasible."""
    p, s = make(), single()
    rng = np.random.default_rng(5)
    X = p.lower + rng.random((300, p.dim)) * (p.upper - p.lower)
    ev, es = p.evaluate(X, constraints=True), s.evaluate(X)
    assert np.array_equal(ev.violation, es.violation)
    assert 0 < ev.feasible.sum() or p.name == "delta-cyl-biobj"
    assert np.array_equal(np.isfinite(ev.f).all(axis=1), ev.violation == 0.0)
    assert np.array_equal(p._violation_of(ev.G), ev.violation)


def _mutually_nondominated(F):
    """Two objectives: a set is mutually non-dominated with no duplicates iff, sorted by f1, f1 strictly
    increases and f2 strictly decreases (a pair violating either is one dominating or equal to the other)."""
    S = F[np.lexsort((F[:, 1], F[:, 0]))]
    return bool((np.diff(S[:, 0]) > 0).all() and (np.diff(S[:, 1]) < 0).all())


@pytest.mark.parametrize("make", [lambda: CrcEaiBiobj(), lambda: CrcEaiBiobj(workspace="full"),
                                  lambda: DeltaCylBiobj(), lambda: OrthoglideCubeBiobj()])
def test_stored_reference_set_feasible_nondominated_and_its_indicator(make):
    """Each stored reference point: its design evaluates feasible to the stored F; no point weakly dominates
    another; ideal and nadir are the set's extremes; the hypervolume is moocore's of the normalised set; the
    epsilon-constraint points (>= 50 levels) are feasible members admissible at their level and each is the
    set's best there (so, members of a mutually non-dominated set, each non-dominated); the stored HV is
    COCO's indicator of exactly the stored points and the recorded thinning loss is <= 1e-6.
    catches: a stale set after a model change, a dominated or duplicate point kept, an infeasible point,
    a wrong normalisation, an epsilon point that is not the level's minimum, a stored HV not
    reproducible from the stored points (lost precision, points changed after the HV was computed), a
    set thinned more coarsely than 1e-6 of HV."""
    import moocore

    from pkmbench.data.biobj import coco_archive_indicator
    from pkmbench_problems._biobj_data import load_reference_sets

    p = make()
    ref = p.pareto_reference()
    rec = load_reference_sets(type(p).__module__.rpartition(".")[0])[p.instance_key()]
    F, X = np.array(ref.points), np.array(rec["designs"])
    ev = p.evaluate(X)
    assert ev.feasible.all() and np.array_equal(ev.f, F)
    assert _mutually_nondominated(F)
    assert ref.ideal == (F[:, 0].min(), F[:, 1].min())
    assert ref.nadir == (F[np.argmin(F[:, 1]), 0], F[np.argmin(F[:, 0]), 1])
    N = (F - np.array(ref.ideal)) / (np.array(ref.nadir) - np.array(ref.ideal))
    assert rec["hypervolume"] == pytest.approx(moocore.hypervolume(N, ref=[1.0, 1.0]), rel=1e-9)
    # the stored HV is reproducible bit for bit from the stored points (COCO's rounded normalisation)
    assert rec["hypervolume"] == coco_archive_indicator(F, ref.ideal, ref.nadir)
    # thinning lost at most 1e-6 of the normalised HV (COCO's finest target is 1e-5)
    assert rec["thinning_hv_loss"] == rec["hypervolume_unthinned"] - rec["hypervolume"]
    assert 0.0 <= rec["thinning_hv_loss"] <= 1e-6
    eps = rec["epsilon_constraint"]
    levels, idx = np.array(eps["levels"]), np.array(eps["points"])
    assert len(levels) >= 50 and len(idx) == len(levels)
    assert (F[idx, 1] <= levels).all()
    best = np.array([F[F[:, 1] <= e, 0].min() for e in levels])
    assert np.array_equal(F[idx, 0], best)


def test_the_suite_lists_the_four_instances_with_their_budgets():
    """catches: an instance missing from pkm-biobj or resolving to another problem."""
    from pkmbench_problems.biobj_suite import PkmBiobjSuite

    inst = PkmBiobjSuite().instances()
    assert [(i.problem, i.params) for i in inst] == [
        ("crc-eai-biobj", {"workspace": "paper"}), ("crc-eai-biobj", {"workspace": "full"}),
        ("delta-cyl-biobj", {}), ("orthoglide-cube-biobj", {})]


def _build_script():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "build_reference_sets.py"
    spec = importlib.util.spec_from_file_location("build_reference_sets", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_thinning_keeps_the_hypervolume_within_its_tolerance_and_the_kept_points():
    """thin_hv on a hand-worked front and on a dense random front, checked with moocore's hypervolume.

    Hand-worked: ideal (0, 0), nadir (1, 1), front (0, 1), (0.1, 0.5), (0.5, 0.45), (0.55, 0.1), (1, 0):
    exclusive contributions 0.4 * 0.5 = 0.2, 0.05 * 0.05 = 0.0025, 0.45 * 0.35 = 0.1575; tolerance
    0.006 (half of it, 0.003, may be spent) drops only (0.5, 0.45); with (0.5, 0.45) kept nothing drops.
    Random: 3,000 points on a convex front, tolerance 1e-6: the loss is <= 1e-6, the kept rows and the
    extremes stay, and many points are dropped.
    catches: a contribution computed with the wrong neighbours (stale after a removal), the tolerance
    exceeded, a kept (epsilon) point or an extreme dropped, thinning that drops nothing."""
    import moocore

    thin_hv = _build_script().thin_hv
    F = np.array([[0, 1], [0.1, 0.5], [0.5, 0.45], [0.55, 0.1], [1, 0]], float)
    assert thin_hv(F, [], (0, 0), (1, 1), 0.006).tolist() == [0, 1, 3, 4]
    assert thin_hv(F, [2], (0, 0), (1, 1), 0.006).tolist() == [0, 1, 2, 3, 4]

    rng = np.random.default_rng(3)
    x = np.sort(rng.random(3000))
    G = np.column_stack([x, (1 - np.sqrt(x)) ** 2])
    keep = [17, 1500, 2999]
    sel = thin_hv(G, keep, (0, 0), (1, 1), 1e-6)
    loss = moocore.hypervolume(G, ref=[1, 1]) - moocore.hypervolume(G[sel], ref=[1, 1])
    assert 0 <= loss <= 1e-6
    assert set(keep + [0]) <= set(sel.tolist()) and len(sel) < len(G) - 100
