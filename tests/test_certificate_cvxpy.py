"""Tests of the cvxpy backend of ctrl_pwa.certification.certificate and of cross_check:
the same LMIs (L1)-(L3) of docs/theory.md (paper eqs. (14),
(15), (25), (26)) stated in a second modelling
layer and solved by a second solver (Clarabel), then re-verified in numpy.

Every certificate is re-checked with eigenvalues computed in the test
(`independent_check` of tests/checks.py), and compared with the
picos/cvxopt certificate of the same problem.
"""

import numpy as np
import pytest

from ctrl_pwa.certification.backend_check import CrossCheckReport, cross_check
from ctrl_pwa.certification.certificate import Certificate
from ctrl_pwa.certification.solve import certify
from ctrl_pwa.certification.lmi import BACKENDS
from ctrl_pwa.tolerances import CROSS_CHECK_RTOL, LAM_SEARCH_RTOL
from ctrl_pwa.errors import CertificateError, ModelError
from joint_builders import make_joint
from checks import independent_check
from test_certificate import (bound_by_hand, case1_joints,
                              case2_joints, mixed_joints)

#: Agreement of the corrected bound between picos/cvxopt and
#: cvxpy/Clarabel on Cases 1 and 2 with the common M, relative to the bound.
#: The bound is a nonconvex function of the optimal M, which the two
#: solvers return only up to their stopping tolerances (relative gaps
#: about 1e-8).  Measured: 3e-8 on Case 1 and 4e-6 on Case 2 at lam = 1, so
#: 1e-4 leaves a 25-fold margin and still catches a wrongly stated LMI,
#: which moves the bound by percent.
BOUND_RTOL = 1e-4

#: The same after a lambda search.  The searches evaluate the same lambdas,
#: so the returned lambda is the same whenever every feasibility decision
#: is the same.  A decision that differs only right at the feasibility
#: limit moves lam_max by at most one bisection step (LAM_SEARCH_RTOL of
#: lam_max).  The bound is flat at its minimum, so 1e-3 is loose enough.
SEARCH_BOUND_RTOL = 1e-3

C2_WEIGHTS = dict(ubar_sup=2.0, x2_sup=2.0)


@pytest.fixture(scope="module")
def c1():
    joints = case1_joints()
    return (joints, certify(joints, lam=1.0, backend="picos"),
            certify(joints, lam=1.0, backend="cvxpy"))


@pytest.fixture(scope="module")
def c2():
    joints = case2_joints()
    return (joints, certify(joints, lam=1.0, backend="picos", **C2_WEIGHTS),
            certify(joints, lam=1.0, backend="cvxpy", **C2_WEIGHTS))


def _rdiff(a, b):
    return abs(a - b) / max(abs(a), abs(b))


# ---------------------------------------------------------------------------
# Case 1 (cones) and Case 2 (affine strips) with backend="cvxpy"
# ---------------------------------------------------------------------------
def test_case1_cvxpy_verifies(c1):
    joints, ref, cert = c1
    assert isinstance(cert, Certificate)
    assert cert.backend == "cvxpy" and cert.solver == "CLARABEL"
    assert ref.backend == "picos" and ref.solver == "cvxopt"
    assert cert.lam == 1.0 and list(cert.pairs) == [(0, 0), (1, 0), (2, 0)]
    rep = cert.verify()
    assert rep.ok and rep.worst[2] > 0
    independent_check(cert, joints)
    assert all(cert.m[p] == 0.0 and not cert.lifted[p] for p in cert.pairs)
    assert cert.M[(0, 0)] is cert.M[(2, 0)]
    assert list(cert.search) == [(1.0, cert.bound)]
    assert np.isclose(cert.bound, bound_by_hand(cert, joints, 1.0, 1.0),
                      rtol=1e-8)
    assert "backend='cvxpy'" in repr(cert)


def test_case1_bound_agrees_with_picos(c1):
    joints, ref, cert = c1
    assert _rdiff(cert.bound, ref.bound) <= BOUND_RTOL
    # the two solvers return different numbers (a real second solve) ...
    assert not np.array_equal(cert.M[(0, 0)], ref.M[(0, 0)])
    # ... for the same M up to the solvers' accuracy
    M0 = ref.M[(0, 0)]
    assert np.linalg.norm(cert.M[(0, 0)] - M0) <= 1e-3 * np.linalg.norm(M0)


def test_case2_cvxpy_verifies_and_agrees(c2):
    joints, ref, cert = c2
    assert all(not J.is_cone for J in joints)
    cert.verify()
    independent_check(cert, joints)
    assert all(cert.lifted[p] and cert.m[p] > 0 for p in cert.pairs)
    assert all(cert.Mbar(p).shape == (7, 7) for p in cert.pairs)
    assert np.isclose(cert.bound, bound_by_hand(cert, joints, 2.0, 2.0),
                      rtol=1e-8)
    assert _rdiff(cert.bound, ref.bound) <= BOUND_RTOL


def test_mixed_cells_cvxpy_lift_every_pair():
    joints = mixed_joints()
    cert = certify(joints, lam=0.5, backend="cvxpy")
    independent_check(cert, joints)
    assert cert.lifted[(0, 0)] and cert.lifted[(1, 0)]
    assert cert.m[(0, 0)] == cert.m[(1, 0)] > 0
    per = certify(joints, lam=0.5, structure="per_pair", backend="cvxpy")
    independent_check(per, joints)
    assert per.m[(0, 0)] == 0.0 and per.m[(1, 0)] > 0


def test_universe_cell_cvxpy():
    """A pair without cell rows (no U, W) in cvxpy."""
    joints = case1_joints(universe=True)
    cert = certify({J.pair: J for J in joints}, lam=1.0, backend="cvxpy")
    independent_check(cert, joints)
    assert cert.U[(0, 0)].shape == (0, 0)
    ref = certify(joints, lam=1.0)
    assert _rdiff(cert.bound, ref.bound) <= BOUND_RTOL


# ---------------------------------------------------------------------------
# infeasibility, search
# ---------------------------------------------------------------------------
def test_case1_infeasible_lam_raises_cvxpy():
    joints = case1_joints()
    with pytest.raises(CertificateError) as info:
        certify(joints, lam=2.5, backend="cvxpy")  # > 2 * rate of x_2 (1)
    err = info.value
    assert err.pair in [(0, 0), (1, 0), (2, 0)]
    msg = str(err)
    assert "smaller lam" in msg and "2.5" in msg and "cvxpy" in msg
    assert err.margin is None or err.margin < 0


def test_case2_infeasible_lam_raises_cvxpy():
    joints = case2_joints(pairs=[(0, 0), (2, 1)])
    with pytest.raises(CertificateError) as info:
        certify(joints, lam=4.5, backend="cvxpy")   # x_2 decays at rate 2
    assert info.value.pair in [(0, 0), (2, 1)]


def test_non_hurwitz_pair_named_cvxpy():
    """An unstable abstraction block (F + G L = 0.5 I) on pair (1, 0)."""
    A = np.block([[np.zeros((2, 4)), np.eye(2)], [np.zeros((4, 6))]])
    B = np.vstack([np.zeros((4, 2)), np.eye(2)])
    K = -np.hstack([52 * np.eye(2), 52.3 * np.eye(2), 13 * np.eye(2)])
    C = np.hstack([np.eye(2), np.zeros((2, 4))])
    P = np.vstack([np.eye(2), np.zeros((4, 2))])
    bad = make_joint((1, 0), A, B, K, C, np.zeros((2, 2)), np.eye(2),
                     0.5 * np.eye(2), P, np.zeros((0, 6)), np.zeros(0))
    assert np.max(np.linalg.eigvals(bad.A_prime).real) > 0
    with pytest.raises(CertificateError) as info:
        certify([bad], lam=0.5, backend="cvxpy")
    assert info.value.pair == (1, 0) and "cvxpy" in str(info.value)
    # with a common M the least-violating point of the relaxed problem
    # spreads the violation over the pairs, so only membership is asserted
    with pytest.raises(CertificateError) as info:
        certify([case1_joints()[0], bad], lam=0.5, backend="cvxpy")
    assert info.value.pair in [(0, 0), (1, 0)]


def test_case1_lam_search_cvxpy():
    joints = case1_joints()
    cert = certify(joints, lam=None, backend="cvxpy")
    ref = certify(joints, lam=None)
    independent_check(cert, joints)
    assert cert.backend == "cvxpy"
    assert 1.9 < cert.lam_max <= 2.0 + 1e-12     # x_2 decays at rate 1
    # the bracket 2 is not certified: infeasible (None) or, as the
    # solvers report there, failed (inf)
    assert any(b is None or b == np.inf for _, b in cert.search)
    assert cert.bound == min(b for _, b in cert.search if b is not None)
    assert abs(cert.lam_max - ref.lam_max) <= \
        LAM_SEARCH_RTOL * ref.lam_max + 1e-12
    assert _rdiff(cert.bound, ref.bound) <= SEARCH_BOUND_RTOL
    # the search beats fixed lambdas of the same backend
    for lam in (0.5, 1.5):
        assert cert.bound <= certify(joints, lam=lam,
                                     backend="cvxpy").bound * (1 + 1e-3)


# ---------------------------------------------------------------------------
# cross_check
# ---------------------------------------------------------------------------
def test_cross_check_case1_agrees(c1):
    joints, ref, _ = c1
    rep = cross_check(ref)
    assert isinstance(rep, CrossCheckReport)
    assert rep.lam == ref.lam == 1.0
    assert rep.backends == ("picos", "cvxpy")
    assert rep.solvers == ("cvxopt", "CLARABEL")
    assert rep.verified == (True, True) and rep.error is None
    assert rep.agree and bool(rep)
    assert rep.certificates[0] is ref
    other = rep.certificates[1]
    independent_check(other, joints)
    assert other.lam == ref.lam and other.structure == ref.structure
    assert rep.objective_rdiff <= CROSS_CHECK_RTOL == rep.rtol
    assert rep.bound_rdiff <= BOUND_RTOL
    assert rep.bounds == (ref.bound, other.bound)
    assert all(r.ok for r in rep.reports)
    text = str(rep)
    assert "agree" in text and "CLARABEL" in text and "cvxopt" in text


def test_cross_check_objective_is_the_sdp_value(c1):
    """The objective the report compares is the certify objective at the
    returned numbers: recomputed here from M with the D9 terms."""
    joints, ref, _ = c1
    rep = cross_check(ref)
    wscale, tau = 0.0, 0.0
    M = ref.M[(0, 0)]
    for J in joints:
        tp = 0.0
        for B, w in ((J.B2, 1.0), (J.C_c, J.c_bound), (J.B1, 1.0)):
            B = np.asarray(B, float)
            if np.abs(B).max() > 0:
                tp += w ** 2 * np.linalg.eigvalsh(B.T @ M @ B).max()
                wscale = max(wscale, w ** 2 * np.linalg.norm(B, 2) ** 2)
        tau = max(tau, tp)
    obj = (tau + 1e-6 * wscale * np.trace(M) / 8) / wscale
    assert np.isclose(rep.objectives[0], obj, rtol=1e-12)


def test_cross_check_from_joints_and_reverse_direction():
    joints = case2_joints(pairs=[(0, 0), (2, 1)])
    rep = cross_check(joints, lam=1.5, structure="per_pair")
    assert rep.backends == ("picos", "cvxpy") and rep.agree
    assert rep.certificates[0].structure == "per_pair"
    for c in rep.certificates:
        independent_check(c, joints)
    # reference with cvxpy, checked by picos
    back = cross_check(joints, lam=1.5, backend="picos")
    assert back.backends == ("cvxpy", "picos") and back.agree
    again = cross_check(back.certificates[0])
    assert again.backends == ("cvxpy", "picos") and again.agree


def test_cross_check_case2_per_pair_judges_the_objective():
    """With per-pair M the bound is not determined by the optimum (pairs
    off the max are held only by the trace term), so agreement is judged
    on the objective; both bounds are valid certificates."""
    joints = case2_joints()
    rep = cross_check(joints, lam=1.0, structure="per_pair")
    assert rep.agree and rep.objective_rdiff <= CROSS_CHECK_RTOL
    assert np.isfinite(rep.bound_rdiff)
    for c in rep.certificates:
        independent_check(c, joints)
        assert np.isclose(c.bound, bound_by_hand(c, joints, 1.0, 1.0),
                          rtol=1e-8)


def test_cross_check_reports_tampered_reference(c1):
    joints, ref, _ = c1
    bad = Certificate(ref.lam, list(ref.pairs),
                      {p: 0.5 * ref.M[p] for p in ref.pairs}, dict(ref.m),
                      dict(ref.U), dict(ref.W), dict(ref.lifted),
                      ref.structure, ref.solver, ref.status, ref.solve_time,
                      dict(ref.joints), bound=ref.bound)
    rep = cross_check(bad)
    assert rep.verified == (False, True)
    assert not rep.agree and not rep
    assert "L1" in {r.lmi for r in rep.reports[0].failures}
    assert "verified NO" in str(rep)


def test_cross_check_reports_a_failing_solver(c1):
    """A solver that cannot take semidefinite constraints fails inside
    certify; the report carries the error instead of raising."""
    _, ref, _ = c1
    rep = cross_check(ref, solver="OSQP")
    assert rep.certificates[1] is None and rep.reports[1] is None
    assert rep.verified == (True, False) and not rep.agree
    assert "OSQP" in rep.error and np.isnan(rep.bound_rdiff)
    assert "no certificate" in str(rep)


# ---------------------------------------------------------------------------
# arguments
# ---------------------------------------------------------------------------
def test_backend_and_solver_arguments(c1):
    joints, ref, _ = c1
    assert BACKENDS == ("picos", "cvxpy")
    with pytest.raises(ModelError):
        certify(joints, lam=1.0, backend="mosek")
    with pytest.raises(CertificateError) as info:
        certify(joints, lam=1.0, backend="cvxpy", solver="no-such-solver")
    assert "CLARABEL" in str(info.value)       # lists the available ones
    low = certify(joints[:1], lam=1.0, backend="cvxpy", solver="clarabel")
    assert low.solver == "CLARABEL"
    with pytest.raises(ModelError):
        cross_check(ref, backend="gurobi")
    with pytest.raises(ModelError):
        cross_check(ref, lam=0.5)
    with pytest.raises(ModelError):
        cross_check(ref, structure="per_pair")
    assert cross_check(ref, lam=1.0).agree       # the certificate's lam
