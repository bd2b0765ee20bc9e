"""Issue 19, items 1 and 3: a certificate cannot change once made, and
every bound computed from it rests on its proof.

* attributes refuse assignment, mappings refuse item assignment, arrays
  are read-only and cannot be made writeable again (also after pickling
  and copying); the joint systems' arrays too;
* a certificate built by hand is proven on first use; one that fails
  raises `CertificateError` naming the pair and the LMI, from every
  bound: `precision`, `gains`, `d_bar`, the paper and trajectory bounds;
* the proven precision is an upper bound of the float formula and within
  1e-9 of it, and the proven gains of a diagonal M are checked against
  their exact values.
"""

import copy
import dataclasses
import pickle

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa import CertificateError
from ctrl_pwa.certification.certificate import Certificate
from ctrl_pwa.relation.joint import JointSystem


def _joint():
    return JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
                       [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
                       np.zeros((1, 1)), 0.1)


@pytest.fixture(scope="module")
def cert():
    return cp.certify([_joint()], lam=1.0)


def _by_hand(M, C=((1.0, 0.0),)):
    """A one-pair certificate with no cell rows: M given, A = -I, lam = 1:
    (L3) is -M <= 0 and (L1) is M - C'C >= 0."""
    J = JointSystem((0, 0), 1, 1, -np.eye(2), [[1.0], [0.0]],
                    [[0.0], [2.0]], [list(C[0])], np.zeros((0, 3)),
                    np.zeros((1, 1)), 0.25)
    none = {(0, 0): np.zeros((0, 0))}
    return Certificate(1.0, [(0, 0)], {(0, 0): np.asarray(M, float)},
                       {(0, 0): 0.0}, none, none, {(0, 0): False}, "common",
                       "by hand", "", 0.0, {(0, 0): J})


@pytest.mark.parametrize("name", ["lam", "M", "bound", "pairs", "balance",
                                  "new_attribute"])
def test_setting_an_attribute_raises(cert, name):
    with pytest.raises(CertificateError, match=f"Certificate.{name} cannot"):
        setattr(cert, name, 1.0)
    with pytest.raises(CertificateError):
        delattr(cert, "lam")
    assert cert.lam == 1.0


def test_writing_into_the_arrays_raises(cert):
    p = cert.pairs[0]
    M = cert.M[p]
    before = M.copy()
    for X in (M, cert.U[p], cert.W[p]):
        with pytest.raises(ValueError, match="read-only"):
            X[...] = 0.0
        with pytest.raises(ValueError):
            X.setflags(write=True)          # not even this way
    with pytest.raises(ValueError):
        M.view().setflags(write=True)
    # the mappings refuse changes, and so do the joint system's arrays
    for d in (cert.M, cert.m, cert.U, cert.W, cert.joints, cert.lifted):
        with pytest.raises(CertificateError):
            d[p] = None
        with pytest.raises(CertificateError):
            d.update({})
        with pytest.raises(CertificateError):
            d.pop(p)
    with pytest.raises(ValueError):
        cert.joints[p].A_prime[0, 0] = 5.0
    assert isinstance(cert.pairs, tuple)
    assert np.array_equal(cert.M[p], before)


def test_construction_copies_so_the_callers_array_cannot_reach_in():
    M = np.diag([4.0, 1.0])
    c = _by_hand(M)
    M[0, 0] = 0.5                            # would make (L1) false
    assert c.M[(0, 0)][0, 0] == 4.0 and c.prove().ok


def test_a_proven_certificate_stays_proven_through_copies(cert):
    p = cert.pairs[0]
    assert cert.prove().ok and cert.proof_cache is not None
    for other in (copy.copy(cert), copy.deepcopy(cert),
                  pickle.loads(pickle.dumps(cert))):
        with pytest.raises(ValueError):
            other.M[p][0, 0] = 0.0
        with pytest.raises(CertificateError):
            other.lam = 2.0
        assert other.proof_cache is None      # proven again on first use
        assert other.precision() == cert.precision()
    # what may change without a new proof: informative fields only
    new = cert.annotated(status="audited")
    assert new.proof_cache is cert.proof_cache and new.status == "audited"
    with pytest.raises(CertificateError, match="enter the LMIs"):
        cert.annotated(lam=2.0)


def test_tampering_builds_a_new_certificate_that_is_refused(cert):
    p = cert.pairs[0]
    bad = dataclasses.replace(cert, M={p: 0.5 * cert.M[p]})
    assert bad.proof_cache is None                # the proof is not copied
    for use in (bad.precision, lambda: bad.gains(p),
                lambda: bad.d_bar(1.0, 1.0),
                lambda: cp.paper_b(bad, p, 1.0, 1.0),
                lambda: cp.TrajectoryBound(bad, check=False),
                lambda: cp.precision(bad, 0.0, 1.0, 1.0)):
        with pytest.raises(CertificateError, match=r"pair \(0, 0\), L1") \
                as err:
            use()
        assert err.value.pair == p
    assert cert.precision() > 0                   # the original is intact


def test_hand_built_certificate_is_proven_on_first_use():
    c = _by_hand(np.diag([4.0, 1.0]))
    assert c.proof_cache is None
    g1, g2, g3 = c.gains((0, 0))
    assert c.proof_cache is not None and c.proof_cache.ok
    # exact: ||diag(2, 1) [0; 2]|| = 2, ||diag(2, 1) [1; 0]|| = 2 (C_c, B1)
    for g in (g1, g2, g3):
        assert 2.0 <= g <= 2.0 * (1 + 1e-9)
    # the precision sqrt(0) + 2 (2 u + 2 * 0.25 + 2 x) / 1, rounded up
    exact = 2.0 * (2.0 * 1.0 + 2.0 * 0.25 + 2.0 * 3.0)
    assert exact <= c.precision(0.0, 1.0, 3.0) <= exact * (1 + 1e-9)
    # singular (L1) (M = C'C on the first coordinate) is not provable
    with pytest.raises(CertificateError, match="L1"):
        _by_hand(np.eye(2)).precision()


def test_proven_precision_bounds_the_float_formula(cert):
    est = cert.precision_estimate()
    pr = cert.precision()
    assert est <= pr <= est * (1 + 1e-9)
    assert pr == cert.bound                      # certify stores it
    assert cp.precision(cert, 0.0, 1.0, 1.0) == pr
    # the proof module's own evaluation agrees to the last bits
    assert cert.proven_precision() == pytest.approx(pr, rel=1e-14)


def test_a_joint_systems_meta_is_read_only():
    """The meta of a joint system (the gains L the u2_sup bound reads, the
    offsets and residuals) refuses changes, as the certificate's own
    mappings do; the arrays in it are read-only copies of the builder's."""
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    c = asim.certify(lam=1.0)
    p = c.pairs[0]
    J = c.joints[p]
    gains = c.plan_gains(p)
    for key in ("L", "u_offset"):
        with pytest.raises(CertificateError, match="meta"):
            J.meta[key] = np.zeros_like(J.meta[key])
        with pytest.raises(ValueError, match="read-only"):
            J.meta[key][...] = 0.0
    with pytest.raises(CertificateError):
        J.meta.update({"L": None})
    with pytest.raises(CertificateError):
        del J.meta["L"]
    # a caller's dict cannot reach in either
    L = np.array([[-2.0]])
    meta = {"L": L}
    K = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
                    [[-1.0], [1.0]], [[1.0, 0.0]], np.array([[1.0, 1, 0]]),
                    np.zeros((1, 1)), 0.1, meta=meta)
    L[0, 0] = 7.0
    meta["L"] = None
    assert K.meta["L"][0, 0] == -2.0
    # a new joint system is the way to change it, and the bound is the same
    J2 = dataclasses.replace(J, meta={**J.meta})
    assert J2.meta is not J.meta and c.plan_gains(p) == gains
