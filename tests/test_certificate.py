"""Tests of ctrl_pwa.certification.certificate: the LMIs (L1)-(L3) of docs/theory.md
(paper eqs. (14), (15), (25), (26)).

Joint systems are built here directly from matrices (D2, D4, D5), so the
tests do not depend on the builders in joint.py.  Every certificate the
tests obtain is re-checked with eigenvalues computed in the test itself.
"""

import numpy as np
import pytest
from scipy.linalg import sqrtm

from ctrl_pwa.certification.certificate import Certificate
from ctrl_pwa.certification.solve import certify
from ctrl_pwa.certification.backend_check import cross_check
from ctrl_pwa.errors import CertificateError, DimensionError, ModelError
from ctrl_pwa import cases
from ctrl_pwa.relation.joint import JointSystem
from checks import independent_check
from joint_builders import make_joint, paper_joints

I2 = np.eye(2)
Z2 = np.zeros((2, 2))


# ---------------------------------------------------------------------------
# local builders (independent of joint.joint_system)
# ---------------------------------------------------------------------------
def case1_joints(universe=False):
    """Case 1 (`ctrl_pwa.cases.case1`): three cone pairs, n = 6, m = 2;
    ``universe`` gives one pair on the whole space."""
    case = cases.case1()
    P = np.vstack([I2, Z2, Z2])
    if universe:
        return paper_joints(case, P, [(0, 0)],
                            cells={(0, 0): (np.zeros((0, 6)), np.zeros(0))})
    return paper_joints(case, P)


#: The admissible pairs of Case 2 (D4, D5).
PAIRS2 = [(0, 0), (1, 0), (2, 1), (3, 2), (4, 2)]


def case2_joints(pairs=PAIRS2):
    """Case 2 (`ctrl_pwa.cases.case2`, D6): strips, all cells affine,
    n = 4, m = 2."""
    return paper_joints(cases.case2(), np.vstack([I2, Z2]), pairs)


def mixed_joints():
    """A double integrator (n = 2) by a single integrator (m = 1) with a
    cone cell x1_0 >= 0 and an affine cell -3 <= x1_0 <= 1 (both written on
    x1 = x~ + P x_2)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    K = -np.array([[4.0, 4.0]])
    C = np.array([[1.0, 0.0]])
    P = np.array([[1.0], [0.0]])
    F, G, L = np.zeros((1, 1)), np.eye(1), -np.eye(1)
    cone = make_joint((0, 0), A, B, K, C, F, G, L, P, [[1.0, 0.0]], [0.0],
                      c_bound=0.1)
    aff = make_joint((1, 0), A, B, K, C, F, G, L, P,
                     [[-1.0, 0.0], [1.0, 0.0]], [-1.0, -3.0], c_bound=0.1)
    return [cone, aff]


def bound_by_hand(cert, joints, ubar_sup, x2_sup):
    """sqrt(m) + 2 dbar / lam with scipy's sqrtm of Mbar and the bar
    matrices (D9)."""
    dbar = 0.0
    for J in joints:
        Mb = cert.Mbar(J.pair)
        R = np.real(sqrtm(Mb))
        D = Mb.shape[0]
        B1, B2, Cc = J.B1bar[:D], J.B2bar[:D], J.C_c_bar[:D]
        g1 = np.linalg.norm(R @ B2, 2)
        g2 = np.linalg.norm(R @ Cc, 2)
        g3 = np.linalg.norm(R @ B1, 2)
        dbar = max(dbar, g1 * ubar_sup + g2 * J.c_bound + g3 * x2_sup)
    return np.sqrt(max(cert.m.values())) + 2 * dbar / cert.lam


# ---------------------------------------------------------------------------
# fixtures
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def c1():
    joints = case1_joints()
    return joints, certify(joints, lam=1.0)


@pytest.fixture(scope="module")
def c2():
    joints = case2_joints()
    return joints, certify(joints, lam=1.0, ubar_sup=2.0, x2_sup=2.0)


# ---------------------------------------------------------------------------
# Case 1: cones
# ---------------------------------------------------------------------------
def test_case1_lam1_verifies(c1):
    joints, cert = c1
    assert isinstance(cert, Certificate)
    assert cert.lam == 1.0 and cert.structure == "common"
    assert list(cert.pairs) == [(0, 0), (1, 0), (2, 0)]
    rep = cert.verify()
    assert rep.ok and bool(rep)
    assert rep.worst[1] in ("L1", "L2", "L3") and rep.worst[2] > 0
    independent_check(cert, joints)
    assert all(cert.Mbar(p).shape == (8, 8) for p in cert.pairs)
    assert all(cert.m[p] == 0.0 for p in cert.pairs)
    # the same array for every pair (common structure)
    assert cert.M[(0, 0)] is cert.M[(2, 0)]
    assert list(cert.search) == [(1.0, cert.bound)]


def test_case1_bound_matches_hand_computation(c1):
    joints, cert = c1
    assert np.isclose(cert.bound, bound_by_hand(cert, joints, 1.0, 1.0),
                      rtol=1e-8)
    assert np.isclose(cert.precision(), cert.bound)
    # S(0) dominates when large
    assert cert.precision(S0=1e3) == 1e3


def test_case1_report_table_and_margins(c1):
    _, cert = c1
    rep = cert.verify()
    text = str(rep)
    assert "L3" in text and "verified" in text
    for lmi in ("L1", "L2", "L3"):
        mg = rep.margins(lmi)
        assert set(mg) == set(cert.pairs)
        assert all(v > 0 for v in mg.values())
    assert "lam=1" in repr(cert)


def test_case1_objective_weights_matter():
    """The objective is the D9 bound, not trace(M): the certificate
    optimised for (ubar_sup, x2_sup) beats the one optimised for other
    weights when both are evaluated at (ubar_sup, x2_sup)."""
    joints = case1_joints()
    a = certify(joints, lam=1.0, ubar_sup=10.0, x2_sup=0.1)
    b = certify(joints, lam=1.0, ubar_sup=0.1, x2_sup=10.0)
    assert a.precision(0, 10.0, 0.1) <= \
        b.precision(0, 10.0, 0.1) * (1 + 1e-6)
    assert b.precision(0, 0.1, 10.0) <= \
        a.precision(0, 0.1, 10.0) * (1 + 1e-6)
    assert a.gains((0, 0))[0] <= b.gains((0, 0))[0] * (1 + 1e-6)
    assert np.isclose(a.bound, bound_by_hand(a, joints, 10.0, 0.1))


def test_case1_lam_search_is_best():
    joints = case1_joints()
    cert = certify(joints, lam=None)
    cert.verify()
    independent_check(cert, joints)
    assert 0 < cert.lam <= cert.lam_max <= 2.0 + 1e-12
    assert cert.lam_max > 1.9                 # x_2 decays at rate 1
    feasible = [b for _, b in cert.search if b is not None]
    # the bracket 2 is not certified: infeasible (None) or, as the
    # solvers report there, failed (inf)
    assert any(b is None or b == np.inf for _, b in cert.search)
    assert cert.bound == min(feasible)
    for lam in (0.5, 1.0, 1.5):
        other = certify(joints, lam=lam)
        assert cert.bound <= other.bound * (1 + 1e-3)
    # restricted range
    sub = certify(joints, lam=None, lam_range=(0.2, 0.6))
    assert 0.2 <= sub.lam <= 0.6 and sub.bound >= cert.bound


def test_case1_infeasible_lam_raises():
    joints = case1_joints()
    with pytest.raises(CertificateError) as info:
        certify(joints, lam=2.5)   # > 2 * decay rate of x_2 (= 1)
    err = info.value
    assert err.pair in [(0, 0), (1, 0), (2, 0)]
    assert "smaller lam" in str(err) and "2.5" in str(err)
    assert err.margin is None or err.margin < 0


def test_non_hurwitz_raises_with_pair():
    joints = case1_joints()
    J = joints[1]
    A = J.A_prime.copy()
    A[6:, 6:] = 0.5 * np.eye(2)          # unstable abstraction block
    bad = JointSystem(J.pair, J.n, J.m, A, J.B1, J.B2, J.C_prime, J.Ebar,
                      J.Delta, J.c_bound)
    with pytest.raises(CertificateError) as info:
        certify([joints[0], bad, joints[2]], lam=0.5)
    assert info.value.pair == (1, 0)
    with pytest.raises(CertificateError):
        certify([joints[0], bad], lam=None)


def test_per_pair_structure_case1(c1):
    joints, common = c1
    cert = certify(joints, lam=1.0, structure="per_pair")
    assert cert.structure == "per_pair"
    cert.verify()
    independent_check(cert, joints)
    # fewer constraints than the common structure
    assert cert.bound <= common.bound * (1 + 1e-4)


# ---------------------------------------------------------------------------
# Case 2: affine cells
# ---------------------------------------------------------------------------
def test_case2_affine_cells(c2):
    joints, cert = c2
    assert all(not J.is_cone for J in joints)
    cert.verify()
    independent_check(cert, joints)
    assert all(cert.lifted[p] for p in cert.pairs)
    assert all(cert.m[p] > 0 for p in cert.pairs)
    assert all(cert.Mbar(p).shape == (7, 7) for p in cert.pairs)
    assert np.isclose(cert.bound, bound_by_hand(cert, joints, 2.0, 2.0),
                      rtol=1e-8)
    mats = cert.matrices((2, 1))
    assert mats.lifted and mats.A.shape == (7, 7) and mats.Lam[6, 6] == 0


def test_case2_per_pair_and_large_lam():
    joints = case2_joints(pairs=[(0, 0), (2, 1)])
    cert = certify(joints, lam=1.5, structure="per_pair")
    independent_check(cert, joints)
    with pytest.raises(CertificateError):
        certify(joints, lam=4.5)         # x_2 decays at rate 2


def test_mixed_cone_and_affine_lifts_every_pair():
    joints = mixed_joints()
    assert joints[0].is_cone and not joints[1].is_cone
    # the monolithic LMIs lift every pair (constraint generation states
    # each pair in its own form)
    cert = certify(joints, lam=0.5, method="monolithic")
    independent_check(cert, joints)
    assert cert.lifted[(0, 0)] and cert.lifted[(1, 0)]
    assert cert.m[(0, 0)] == cert.m[(1, 0)] > 0
    # the reduced cone LMIs hold as well (the lift loses nothing)
    J = joints[0]
    M = cert.M[(0, 0)]
    E = J.Ebar[:, :J.N]
    X3 = (J.A_prime.T @ M + M @ J.A_prime + E.T @ cert.W[(0, 0)] @ E
          + cert.lam * M)
    assert np.linalg.eigvalsh(X3).max() <= 1e-9
    per = certify(joints, lam=0.5, structure="per_pair")
    independent_check(per, joints)
    assert per.m[(0, 0)] == 0.0 and per.m[(1, 0)] > 0
    assert per.Mbar((0, 0)).shape == (3, 3)
    assert per.Mbar((1, 0)).shape == (4, 4)


# ---------------------------------------------------------------------------
# soundness on random systems
# ---------------------------------------------------------------------------
def _random_joints(rng, npairs):
    n, m = 2, 1
    N = n + m
    out = []
    for k in range(npairs):
        X = rng.normal(size=(n, n))
        A11 = X - (np.max(np.linalg.eigvals(X).real)
                   + rng.uniform(0.5, 2.0)) * np.eye(n)
        A = np.zeros((N, N))
        A[:n, :n] = A11
        A[n:, n:] = -rng.uniform(0.5, 2.0)
        B1 = np.vstack([rng.normal(size=(n, m)), np.zeros((m, m))])
        B2 = np.vstack([rng.normal(size=(n, 1)), np.ones((m, 1))])
        C = np.hstack([rng.normal(size=(1, n)), np.zeros((1, m))])
        Ebar = rng.normal(size=(2, N + 1))
        if rng.uniform() < 0.5:
            Ebar[:, -1] = 0.0
        out.append(JointSystem((k, 0), n, m, A, B1, B2, C, Ebar,
                               np.zeros((n, m)), float(rng.uniform(0, 0.5))))
    return out


@pytest.mark.parametrize("backend", ["picos", "cvxpy"])
def test_random_systems_sound(backend):
    rng = np.random.default_rng(20240601)
    certified = failed = unproven = 0
    for trial in range(14):
        joints = _random_joints(rng, int(rng.integers(2, 4)))
        rate = min(-np.max(np.linalg.eigvals(J.A_prime).real)
                   for J in joints)
        # up to 3x the slowest rate: some fail, some pass thanks to the
        # S-procedure (cells exclude the slow direction)
        lam = float(rng.uniform(0.1, 3.0)) * rate
        structure = "common" if trial % 3 else "per_pair"
        try:
            cert = certify(joints, lam=lam, structure=structure,
                           backend=backend)
        except CertificateError as err:
            failed += 1
            assert err.pair in [J.pair for J in joints]
            continue
        certified += 1
        assert cert.verify().ok
        independent_check(cert, joints)
        assert np.isclose(cert.bound, bound_by_hand(cert, joints, 1, 1),
                          rtol=1e-7)
        assert cert.prove().ok              # certify proves what it returns
        if backend == "cvxpy":
            rep = cross_check(cert)
            assert rep.backends == ("cvxpy", "picos")
            if rep.certificates[1] is None and "not proven" in str(rep.error):
                # picos's numbers verified in floats but do not prove (and
                # no repair proves them): certify refuses them since issue
                # 19; the cvxpy certificate above does prove
                unproven += 1
                continue
            assert rep.agree, str(rep)
    assert certified >= 5 and failed >= 1
    assert certified + failed == 14
    assert unproven <= 1                    # measured: 1 of 14 on this seed


# ---------------------------------------------------------------------------
# tampering
# ---------------------------------------------------------------------------
def _copy(cert, **changes):
    """A new certificate with the same numbers and ``changes`` (a
    certificate is immutable, issue 19: tampering builds a new one)."""
    kw = dict(lam=cert.lam, pairs=list(cert.pairs), M=dict(cert.M),
              m=dict(cert.m), U=dict(cert.U), W=dict(cert.W),
              lifted=dict(cert.lifted), structure=cert.structure,
              solver=cert.solver, status=cert.status,
              solve_time=cert.solve_time, joints=dict(cert.joints))
    kw.update(changes)
    return Certificate(**kw)


def _all(cert, X, **changes):
    return _copy(cert, M={p: X for p in cert.pairs}, **changes)


def _edit(X, *entries):
    """A writeable copy of X with ``(index, value)`` entries set."""
    X = np.array(X, dtype=float)
    for idx, val in entries:
        X[idx] = val
    return X


@pytest.mark.parametrize("how, lmi", [
    ("scale", "L1"), ("flip", "L1"), ("asym", "M sym"), ("U", "U>=0"),
    ("W", "W>=0"), ("lam", "L3"), ("common", "common")])
def test_tampering_is_detected(c1, how, lmi):
    _, cert = c1
    M = cert.M[(0, 0)]
    if how == "scale":
        bad = _all(cert, 0.5 * M)
    elif how == "flip":
        bad = _all(cert, -M)
    elif how == "asym":
        bad = _all(cert, _edit(M, ((0, 1), M[0, 1] + 1e-3)))
    elif how == "U":
        bad = _copy(cert, U={**cert.U, (1, 0): _edit(
            cert.U[(1, 0)], ((0, 1), -0.5), ((1, 0), -0.5))})
    elif how == "W":
        bad = _copy(cert, W={**cert.W, (2, 0): _edit(
            cert.W[(2, 0)], ((0, 0), -1e-3))})
    elif how == "lam":
        bad = _copy(cert, lam=3.0)
    elif how == "common":
        bad = _copy(cert, M={**cert.M, (1, 0): M * (1 + 1e-3)})
    rep = bad.verify(raise_on_failure=False)
    assert not rep.ok
    assert lmi in {r.lmi for r in rep.failures}
    with pytest.raises(CertificateError) as info:
        bad.verify()
    assert info.value.pair in cert.pairs or info.value.pair is None
    # the original is untouched
    assert cert.verify().ok


def test_tampering_affine_m(c2):
    _, cert = c2
    bad = _copy(cert, m={p: -1e-3 for p in cert.pairs})
    rep = bad.verify(raise_on_failure=False)
    assert {"m", "L2"} <= {r.lmi for r in rep.failures}
    bad = _copy(cert, m={p: 0.0 for p in cert.pairs})
    assert not bad.verify(raise_on_failure=False).ok


def test_verify_catches_nonfinite_and_shape(c1):
    _, cert = c1
    bad = _all(cert, _edit(cert.M[(0, 0)], ((0, 0), np.nan)))
    assert "finite" in {r.lmi for r in bad.verify(raise_on_failure=False)
                        .failures}
    bad = _all(cert, np.eye(3))
    assert "shape" in {r.lmi for r in bad.verify(raise_on_failure=False)
                       .failures}


# ---------------------------------------------------------------------------
# arguments
# ---------------------------------------------------------------------------
def test_bad_arguments():
    joints = case1_joints()
    with pytest.raises(ModelError):
        certify(joints, lam=-1.0)
    with pytest.raises(ModelError):
        certify(joints, lam=1.0, structure="shared")
    with pytest.raises(ModelError):
        certify([], lam=1.0)
    with pytest.raises(ModelError):
        certify(joints + [joints[0]], lam=1.0)
    with pytest.raises(ModelError):
        certify(joints, lam=1.0, ubar_sup=-1)
    with pytest.raises(ModelError):
        certify(joints, lam=None, lam_range=(1.0, 0.5))
    with pytest.raises(DimensionError):
        certify([joints[0], case2_joints(pairs=[(1, 0)])[0]], lam=1.0)
    with pytest.raises(CertificateError):
        certify(joints, lam=1.0, solver="no-such-solver")
    with pytest.raises(CertificateError):
        cert = certify(joints[:1], lam=1.0)
        cert.Mbar((5, 5))


def test_dict_input_and_universe_cell():
    joints = case1_joints(universe=True)
    assert joints[0].Ebar.shape == (0, 9)
    cert = certify({J.pair: J for J in joints}, lam=1.0)
    independent_check(cert, joints)
    assert cert.U[(0, 0)].shape == (0, 0)


def test_reduced_form_on_an_affine_cell_needs_zero_multipliers(c1):
    """The reduced LMIs drop Ebar's affine column, so their S-procedure
    terms are valid on the cone {E w >= 0} only.  A certificate stated in
    the reduced form for a cell with an affine row, and with multipliers
    on that row, passes every LMI check; only the "affine rows" check
    refuses it (the cell need not lie in that cone)."""
    _, cert = c1
    p = next(q for q in cert.pairs
             if not cert.lifted[q] and np.abs(cert.W[q]).max() > 0)
    k = int(np.argmax(np.abs(cert.W[p]).max(axis=1)))   # a row in use
    J = cert.joints[p]
    Ebar = np.array(J.Ebar, dtype=float)
    assert np.all(Ebar[:, -1] == 0)                       # a cone cell
    Ebar[k, -1] = -1.0                                    # now affine
    affine = JointSystem(J.pair, J.n, J.m, J.A_prime, J.B1, J.B2,
                         J.C_prime, Ebar, J.Delta, J.c_bound)
    bad = _copy(cert, joints={**cert.joints, p: affine})
    report = bad.verify(raise_on_failure=False)
    assert [(r.pair, r.lmi) for r in report.failures] == [(p, "affine rows")]
    # the same certificate with the multipliers of that row removed is
    # only refused by the LMIs themselves, if at all: the check is on the
    # multipliers, not on the cell
    U, W = np.array(bad.U[p]), np.array(bad.W[p])
    U[k, :] = U[:, k] = 0.0
    W[k, :] = W[:, k] = 0.0
    bad = _copy(bad, U={**bad.U, p: U}, W={**bad.W, p: W})
    assert all(r.lmi != "affine rows"
               for r in bad.verify(raise_on_failure=False).failures)
