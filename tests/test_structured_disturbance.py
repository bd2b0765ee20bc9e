"""Structured disturbances (issue 21, deliverable 1) and the u2_sup form of
the precision (deliverable 4, first bullet).

Model: dx = A_i x + B_i u + a_i + D_i c + r, ||c|| <= cbar_i, ||r|| <= c_perp_i
(docs/theory/structured.md).  Every test here can fail: each compares
numbers computed along two paths, or checks a bound against a run.
"""

import dataclasses
import warnings

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.errors import DimensionError, ModelError, PWAWarning


def _with_D(sys, D, remainder=None):
    return cp.PWASystem(sys.modes, sys.regions, offsets=sys.offsets,
                        disturbance_bound=sys.disturbance_bound,
                        disturbance_matrix=D,
                        disturbance_remainder=remainder)


def _asim(case, concrete):
    return cp.ApproximateSimulation(concrete, case.abstraction, K=case.K,
                                    L=case.L)


def _case(name):
    return getattr(cp.cases, name)()


# ---------------------------------------------------------------------------
# D = I (explicit) gives today's numbers on both paper cases
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["case1", "case2"])
def paper_pair(request):
    case = _case(request.param)
    n = case.concrete.nstates
    a0 = _asim(case, case.concrete)
    aI = _asim(case, _with_D(case.concrete, np.eye(n)))
    c0 = a0.certify(lam=1.0)
    cI = aI.certify(lam=1.0)
    return case, a0, aI, c0, cI


def test_identity_D_is_bit_identical_on_paper_cases(paper_pair):
    case, a0, aI, c0, cI = paper_pair
    # same path (D = I is recognised as the unstructured model): the
    # certificate and every bound are the same floats
    assert aI.concrete.is_structured and not a0.concrete.is_structured
    for p in c0.pairs:
        np.testing.assert_array_equal(c0.M[p], cI.M[p])
        assert c0.gains(p) == cI.gains(p)
        assert c0.disturbance_term(p) == cI.disturbance_term(p)
        np.testing.assert_array_equal(a0.joint(*p).C_c, aI.joint(*p).C_c)
        assert a0.joint(*p).c_bound == aI.joint(*p).c_bound
    for args in ((3.5, 3.1), (0.0, 1.0), (1.0, 0.0)):
        assert a0.precision(case.x1_0, case.x2_0, *args) == \
            aI.precision(case.x1_0, case.x2_0, *args)
        assert a0.precision(case.x1_0, case.x2_0, *args, kind="paper",
                            kappa=8.0) == \
            aI.precision(case.x1_0, case.x2_0, *args, kind="paper",
                         kappa=8.0)
    T = np.linspace(0.0, 3.0, 61)
    r0 = a0.simulate(T, case.x1_0, case.x2_0, case.ubar)
    rI = aI.simulate(T, case.x1_0, case.x2_0, case.ubar)
    for kind in ("trajectory", "corrected", "paper"):
        np.testing.assert_array_equal(r0.bound(kind, kappa=8.0),
                                      rI.bound(kind, kappa=8.0))


def test_orthogonal_square_D_gives_the_same_gains_to_rounding(paper_pair):
    # D = Q orthogonal (not I) spans the same space: another code path
    # (the structured one), the same numbers up to rounding, because
    # ||Mbar^1/2 [Q; 0]|| = ||Mbar^1/2 [I; 0]|| for orthogonal Q
    case, a0, _, c0, _ = paper_pair
    n = case.concrete.nstates
    Q = np.linalg.qr(np.random.default_rng(3).standard_normal((n, n)))[0]
    aQ = _asim(case, _with_D(case.concrete, Q))
    cQ = dataclasses.replace(
        c0, joints={p: aQ.joint(*p) for p in c0.pairs})
    for p in c0.pairs:
        assert aQ.joint(*p).D is not None
        assert cQ.disturbance_term(p) == pytest.approx(
            c0.disturbance_term(p), rel=1e-12)
    assert cQ.precision(0.0, 3.5, 3.1) == pytest.approx(
        c0.precision(0.0, 3.5, 3.1), rel=1e-12)


# ---------------------------------------------------------------------------
# a small plant with D != I: Case 1 with the disturbance on the last block
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def case1_structured():
    case = _case("case1")
    D = np.vstack([np.zeros((4, 2)), np.eye(2)])     # acts on the last block
    a0 = _asim(case, case.concrete)
    aD = _asim(case, _with_D(case.concrete, D))
    c0 = a0.certify(lam=1.0)
    cD = aD.certify(lam=1.0)
    return case, D, a0, aD, c0, cD


def test_structured_bound_never_larger_and_holds_under_falsified(
        case1_structured):
    case, D, a0, aD, c0, cD = case1_structured
    for p in cD.pairs:
        np.testing.assert_array_equal(aD.joint(*p).C_c[:6], D)
    # the same (L1)-(L3): the unstructured certificate's M also serves the
    # structured model, and it gives a smaller disturbance term
    c0D = dataclasses.replace(
        c0, joints={p: aD.joint(*p) for p in c0.pairs})
    assert c0D.verify().ok
    for p in c0.pairs:
        assert c0D.disturbance_term(p) <= c0.disturbance_term(p)
    assert aD.precision(case.x1_0, case.x2_0, 3.5, 3.1) < \
        a0.precision(case.x1_0, case.x2_0, 3.5, 3.1)
    T = 6.0
    res = cp.falsify(aD, T, case.x1_0, case.x2_0, case.ubar, n_starts=2,
                     max_iter=2, seed=1, n_grid=241)
    W = np.array([res.disturbance(t, None) for t in np.linspace(0, T, 50)])
    # only D xi was searched, of size cbar
    np.testing.assert_allclose(W[:, :4], 0.0, atol=1e-12)
    assert np.linalg.norm(W, axis=1).max() <= \
        case.concrete.disturbance_bound[0] * (1 + 1e-12)
    assert all(res.holds.values()), res.max_bound
    r0 = aD.simulate(np.unique(res.response.time), case.x1_0, case.x2_0, case.ubar)
    assert res.max_error > r0.error_norm.max()      # a real worst case
    # the structured trajectory bound is below the unstructured one
    ru = a0.simulate(np.unique(res.response.time), case.x1_0, case.x2_0, case.ubar,
                     disturbance=res.disturbance)
    assert res.response.bound("trajectory").max() < \
        ru.bound("trajectory").max()


def test_disturbance_ok_checks_the_part_outside_range_D():
    case = _case("case1")
    D = np.vstack([np.zeros((4, 2)), np.eye(2)])
    aD = _asim(case, _with_D(case.concrete, D, remainder=0.01))
    aD.certify(lam=1.0)
    T = np.linspace(0.0, 1.0, 21)
    J = aD.joint(0, 0)
    assert J.c_perp == pytest.approx(0.01)      # compensated offsets: 0
    inside = np.array([0, 0, 0, 0, 0.1, -0.1])
    ok = aD.simulate(T, case.x1_0, case.x2_0, case.ubar, disturbance=inside)
    assert ok.disturbance_ok
    np.testing.assert_allclose(ok.disturbance_norm_perp, 0.0, atol=1e-12)
    small_out = inside + np.array([0.005, 0, 0, 0, 0, 0])
    ok2 = aD.simulate(T, case.x1_0, case.x2_0, case.ubar,
                      disturbance=small_out)
    assert ok2.disturbance_ok
    big_out = inside + np.array([0.05, 0, 0, 0, 0, 0])
    with pytest.warns(PWAWarning, match="outside range D"):
        bad = aD.simulate(T, case.x1_0, case.x2_0, case.ubar,
                          disturbance=big_out)
    assert not bad.disturbance_ok
    np.testing.assert_allclose(bad.disturbance_norm_perp, 0.05, rtol=1e-9)
    # the same push is fine for the unstructured model
    a0 = _asim(case, case.concrete)
    a0.certify(lam=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PWAWarning)
        assert a0.simulate(T, case.x1_0, case.x2_0, case.ubar,
                           disturbance=big_out).disturbance_ok


def test_remainder_channel_enters_every_bound(case1_structured):
    case, D, _, aD, _, cD = case1_structured
    aR = _asim(case, _with_D(case.concrete, D, remainder=0.05))
    cR = dataclasses.replace(
        cD, joints={p: aR.joint(*p) for p in cD.pairs})
    for p in cD.pairs:
        R = cD.factor(p)
        extra = np.linalg.norm(R @ np.vstack([np.eye(6), np.zeros((2, 6))]),
                               2) * 0.05
        assert cR.disturbance_term(p) == pytest.approx(
            cD.disturbance_term(p) + extra, rel=1e-12)
    assert cR.precision(0.0, 3.5, 3.1) > cD.precision(0.0, 3.5, 3.1)


# ---------------------------------------------------------------------------
# the two-link arm with D = [0; I]
# ---------------------------------------------------------------------------
def test_arm_structured_bound_holds_and_is_smaller():
    arm0 = cp.cases.two_link_arm(cells=4)
    armD = cp.cases.two_link_arm(cells=4, structured=True)
    out = {}
    for key, arm in (("I", arm0), ("D", armD)):
        asim = cp.ApproximateSimulation(arm.concrete, arm.abstraction,
                                        P=arm.P, K=arm.K, L=arm.L)
        asim.certify(lam=arm.lam, ubar_sup=arm.ubar_sup, x2_sup=arm.x2_sup,
                     s_procedure=False)
        out[key] = asim
    aD = out["D"]
    rem = armD.concrete.disturbance_remainder
    assert np.all(rem > 0) and np.all(rem < 1e-12)   # rounding only
    res = cp.falsify(aD, armD.T, armD.x1_0, armD.x2_0, armD.ubar,
                     n_starts=1, max_iter=2, seed=0, n_grid=281)
    W = np.array([res.disturbance(t, None)
                  for t in np.linspace(0, armD.T, 40)])
    assert np.abs(W[:, :2]).max() <= 1.01 * rem.min()   # accelerations only
    assert all(res.holds.values()), res.max_bound
    # each cell's own radius: still admissible, a larger worst case
    rp = cp.falsify(aD, armD.T, armD.x1_0, armD.x2_0, armD.ubar,
                    n_starts=1, max_iter=2, seed=0, n_grid=281,
                    radius="per_mode")
    assert rp.response.disturbance_ok and all(rp.holds.values())
    assert rp.max_error >= res.max_error
    assert rp.response.disturbance_norm_D.max() > 1.05 * res.cbar
    # the unstructured bound of the same run is larger
    ru = out["I"].simulate(np.unique(res.response.time), arm0.x1_0, arm0.x2_0,
                           arm0.ubar, disturbance=res.disturbance)
    assert res.response.bound("trajectory").max() < \
        0.5 * ru.bound("trajectory").max()
    assert aD.precision(armD.x1_0, armD.x2_0, armD.ubar_sup, armD.x2_sup) \
        < out["I"].precision(arm0.x1_0, arm0.x2_0, arm0.ubar_sup,
                             arm0.x2_sup)
    # the true plant: the deviation outside range D is within c_perp
    r = aD.simulate(armD.T, armD.x1_0, armD.x2_0, armD.ubar,
                    plant=armD.plant)
    assert r.disturbance_ok
    assert np.all(r.error_norm <= r.bound("trajectory"))


# ---------------------------------------------------------------------------
# bad D
# ---------------------------------------------------------------------------
def test_bad_disturbance_matrix_raises_typed_errors_naming_the_mode():
    sys = _case("case1").concrete
    n = sys.nstates
    D = np.vstack([np.zeros((4, 2)), np.eye(2)])
    with pytest.raises(ModelError, match=r"mode 0 .*orthonormal"):
        _with_D(sys, 2.0 * D)
    with pytest.raises(DimensionError, match=r"mode 1 has shape \(5, 2\)"):
        _with_D(sys, [D, D[:5], D])
    with pytest.raises(DimensionError, match="2 disturbance matrices for 3"):
        _with_D(sys, [D, D])
    with pytest.raises(DimensionError, match=r"1 <= q <= 6"):
        _with_D(sys, np.zeros((n, 0)))
    bad = D.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ModelError, match=r"mode 2 contains NaN"):
        _with_D(sys, [D, D, bad])
    skew = D.copy()
    skew[0, 0] = 1e-3
    with pytest.raises(ModelError, match=r"mode 1 does not have orthonormal"):
        _with_D(sys, [D, skew, D])
    with pytest.raises(ModelError, match="no disturbance_matrix"):
        _with_D(sys, None, remainder=0.1)
    with pytest.raises(ModelError, match=r"disturbance_remainder of mode 0"):
        _with_D(sys, D, remainder=-1.0)
    ok = _with_D(sys, [D, np.eye(n), D[:, :1]])       # per mode, other q
    assert [d.shape[1] for d in ok.disturbance_matrix] == [2, 6, 1]


# ---------------------------------------------------------------------------
# save / load
# ---------------------------------------------------------------------------
def test_save_load_round_trip_with_D(tmp_path, case1_structured):
    case, D, _, aD, _, cD = case1_structured
    aR = _asim(case, _with_D(case.concrete, D, remainder=0.02))
    cR = aR.certify(lam=1.0)
    path = tmp_path / "structured.pkl"
    cp.save(aR, path)
    back = cp.load(path)
    np.testing.assert_array_equal(back.concrete.disturbance_matrix[1], D)
    np.testing.assert_array_equal(back.concrete.disturbance_remainder,
                                  aR.concrete.disturbance_remainder)
    for p in cR.pairs:
        Jb = back.certificate.joints[p]
        np.testing.assert_array_equal(Jb.D, aR.joint(*p).D)
        assert Jb.c_perp == aR.joint(*p).c_perp
    assert back.precision(case.x1_0, case.x2_0, 3.5, 3.1) == \
        aR.precision(case.x1_0, case.x2_0, 3.5, 3.1)
    assert back.precision(case.x1_0, case.x2_0, 3.5, 3.1, u2_sup=1.0) == \
        aR.precision(case.x1_0, case.x2_0, 3.5, 3.1, u2_sup=1.0)
    # an unstructured file has no new fields and loads as before
    a0 = _asim(case, case.concrete)
    a0.certify(lam=1.0)
    cp.save(a0, tmp_path / "plain.pkl")
    b0 = cp.load(tmp_path / "plain.pkl")
    assert b0.concrete.disturbance_matrix is None
    assert b0.precision(case.x1_0, case.x2_0, 3.5, 3.1) == \
        a0.precision(case.x1_0, case.x2_0, 3.5, 3.1)


# ---------------------------------------------------------------------------
# precision(..., u2_sup=)
# ---------------------------------------------------------------------------
def test_u2_sup_precision_is_smaller_and_holds(paper_pair):
    case, a0, _, c0, _ = paper_pair
    T = np.linspace(0.0, case.T, 801)
    r = a0.simulate(T, case.x1_0, case.x2_0, case.ubar)
    u2 = []
    for k, (i, j) in enumerate(r.active_pairs):
        Lj = np.asarray(a0.interface.gains((int(i), int(j)))[1])
        u2.append(np.linalg.norm(Lj @ r.x2[:, k] + np.atleast_1d(
            case.ubar(r.time[k]) if callable(case.ubar) else case.ubar)))
    u2_sup = float(max(u2))
    base = a0.precision(case.x1_0, case.x2_0, r.ubar_sup, r.x2_sup)
    with_u2 = a0.precision(case.x1_0, case.x2_0, r.ubar_sup, r.x2_sup,
                           u2_sup=u2_sup)
    assert with_u2 <= base
    assert np.all(r.error_norm <= with_u2)
    # each pair's u2 form bounds the forcing it replaces, sample by sample
    for p in c0.pairs[:3]:
        hu, hx, hG = c0.plan_gains(p)
        J = c0.joints[p]
        R = c0.factor(p)
        rng = np.random.default_rng(0)
        Lj = np.asarray(J.meta["L"])
        for _ in range(20):
            x2 = rng.standard_normal(J.m)
            ub = rng.standard_normal(J.B2.shape[1])
            f = np.linalg.norm(R @ (J.B1 @ x2 + J.B2 @ ub))
            assert f <= hu * np.linalg.norm(Lj @ x2 + ub) + hx * \
                np.linalg.norm(x2) + hG * np.linalg.norm(ub) + 1e-12
    # a huge u2_sup never makes it worse than today's
    assert a0.precision(case.x1_0, case.x2_0, r.ubar_sup, r.x2_sup,
                        u2_sup=1e9) == base
