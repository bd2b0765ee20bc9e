"""The floating-point proof of the LMIs (ctrl_pwa.certification.proof, issue 19).

Every claim of `Certificate.prove` is re-checked by an independent exact
computation built here from the certificate's stored floats and joint
data (not from ctrl_pwa.certification.proof's forming code):

* exact rationals (`fractions.Fraction`, exact LDL' / Sylvester) for the
  paper cases;
* python-flint (`flint.fmpq_mat`, exact leading principal minors) for a
  200-pair constraint-generation certificate.

Each oracle is also shown to reject a false claim, and `prove` is shown to
reject certificates that are false by a known, exactly computed amount.
"""

import dataclasses
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import ctrl_pwa as cp
from checks import forged_M
from ctrl_pwa.errors import CertificateError
from ctrl_pwa.certification.proof_bounds import proven_gains
from ctrl_pwa.certification.proof_psd import prove_psd
from ctrl_pwa.certification.proof_repair import repair_certificate
from ctrl_pwa.certification.proof_report import ProofReport

flint = pytest.importorskip("flint")


# ---------------------------------------------------------------------------
# certificates (module scope: each certify runs once)
# ---------------------------------------------------------------------------
def _asim(which):
    c = getattr(cp.cases, which)()
    return cp.ApproximateSimulation(c.concrete, c.abstraction, K=c.K, L=c.L)


@pytest.fixture(scope="module")
def genuine():
    """Default-settings certificates of the paper cases (the issue's list)."""
    out = {}
    for name, which, lam in (("case1 lam=1.9", "case1", 1.9),
                             ("case1 search", "case1", None),
                             ("case2 lam=1", "case2", 1.0),
                             ("case2 lam=2.08", "case2", 2.08)):
        out[name] = _asim(which).certify(lam=lam)
    return out


@pytest.fixture(scope="module")
def cg200():
    """A 200-pair constraint-generation certificate (12 states, strips;
    the instance of tests/test_constraint_generation.py)."""
    from test_constraint_generation import strips_system
    from ctrl_pwa.certification.constraint_generation import certify_constraint_generation
    _, joints = strips_system(200, 12, seed=0)
    return certify_constraint_generation(joints, 0.1)


# ---------------------------------------------------------------------------
# independent exact oracles
# ---------------------------------------------------------------------------
def _F(X):
    """Exact rationals of a float array (every float is a rational)."""
    return [[Fraction(float(v)) for v in row] for row in np.atleast_2d(X)]


def _fmul(A, B):
    return [[sum((A[i][k] * B[k][j] for k in range(len(B))), Fraction(0))
             for j in range(len(B[0]))] for i in range(len(A))]


def _ft(A):
    return [list(r) for r in zip(*A)]


def _fadd(A, B, s=1):
    return [[a + s * b for a, b in zip(ra, rb)] for ra, rb in zip(A, B)]


def _lmi_exact(cert, p):
    """The exact (L1), (L2), (L3) matrices of pair p (L3 as -(...)), in
    rationals, from the stored floats; built from the joint system's own
    Abar / Cbar / Ebar (or their reduced parts)."""
    J = cert.joints[p]
    N = J.N
    if cert.lifted[p]:
        A, C, E = J.Abar, J.Cbar, np.asarray(J.Ebar, float)
        D = N + 1
    else:
        A, C, E = J.A_prime, J.C_prime, np.asarray(J.Ebar, float)[:, :N]
        D = N
    Mb = _F(cert.Mbar(p))
    lam = Fraction(float(cert.lam_of(p)))
    Lam = [[lam if (i == j and i < N) else Fraction(0) for j in range(D)]
           for i in range(D)]
    A, C, E = _F(A), _F(C), _F(E)
    U, W = _F(cert.U[p]), _F(cert.W[p])
    L1 = _fadd(Mb, _fmul(_ft(C), C), -1)
    L2 = _fadd(Mb, _fmul(_fmul(_ft(E), U), E), -1) if cert.U[p].size \
        else Mb
    EWE = _fmul(_fmul(_ft(E), W), E) if cert.W[p].size \
        else [[Fraction(0)] * D for _ in range(D)]
    Y = _fadd(_fadd(_fadd(_fmul(_ft(A), Mb), _fmul(Mb, A)), EWE),
              _fmul(Lam, Mb))
    L3 = [[-v for v in r] for r in Y]
    return {"L1": L1, "L2": L2, "L3": L3}


def _drop_zero(X):
    keep = [i for i in range(len(X)) if any(v != 0 for v in X[i])]
    return [[X[i][j] for j in keep] for i in keep]


def _exact_pd(X, c):
    """True iff X - c I is positive definite, by an exact LDL' (Sylvester:
    all pivots positive)."""
    n = len(X)
    A = [[X[i][j] - (c if i == j else 0) for j in range(n)] for i in range(n)]
    for k in range(n):
        if A[k][k] <= 0:
            return False
        for i in range(k + 1, n):
            f = A[i][k] / A[k][k]
            for j in range(k, n):
                A[i][j] -= f * A[k][j]
    return True


def _flint_pd(X, c):
    """True iff X - c I is positive definite: every leading principal
    minor of the exact fmpq matrix is positive (python-flint)."""
    n = len(X)
    M = flint.fmpq_mat(n, n, [flint.fmpq(v.numerator, v.denominator)
                              - (flint.fmpq(c.numerator, c.denominator)
                                 if i == j else 0)
                              for i, r in enumerate(X)
                              for j, v in enumerate(r)])
    for k in range(1, n + 1):
        sub = flint.fmpq_mat(k, k, [M[i, j] for i in range(k)
                                    for j in range(k)])
        if sub.det() <= 0:
            return False
    return True


def _oracle_check(cert, pairs, oracle):
    """Every proven lower bound of every LMI is true: X - lower I > 0
    exactly, on the kept rows (exactly-zero rows dropped, L1/L3)."""
    rep = cert.prove()
    n = 0
    for p in pairs:
        exact = _lmi_exact(cert, p)
        for r in rep.rows:
            if r.pair != p or r.lmi not in exact:
                continue
            X = exact[r.lmi] if r.lmi == "L2" else _drop_zero(exact[r.lmi])
            assert len(X) == len(exact[r.lmi]) - r.removed
            assert oracle(X, Fraction(r.lower)), (p, r.lmi, r.lower)
            n += 1
    return n


def _false_claim(X):
    """A c with X - c I NOT positive definite (just above a float
    estimate of lambda_min), for showing that an oracle can fail."""
    lam = np.linalg.eigvalsh(np.array([[float(v) for v in r] for r in X]))[0]
    return Fraction(lam + 1e-6 * max(1.0, abs(lam)))


# ---------------------------------------------------------------------------
# prove_psd
# ---------------------------------------------------------------------------
def test_prove_psd_small_cases():
    assert prove_psd(np.eye(3))[0]
    assert prove_psd(np.diag([1e-300, 1.0, 1e300]))[0]     # van der Sluis
    # exactly singular 2x2 and one ulp below singular: not provable
    assert not prove_psd(np.array([[1.0, 1.0], [1.0, 1.0]]))[0]
    assert not prove_psd(np.array([[1.0, 1.0],
                                   [1.0, 1.0 - 2.0 ** -52]]))[0]
    # a negative diagonal, a zero row (kept only when strict)
    assert not prove_psd(np.diag([1.0, -1e-300]))[0]
    assert prove_psd(np.diag([1.0, 0.0]))[0]
    assert not prove_psd(np.diag([1.0, 0.0]), strict=True)[0]
    # the error bound counts: a margin of 1e-10 does not survive R = 1e-9
    X = np.diag([1.0, 1e-10])
    assert prove_psd(X)[0]
    assert not prove_psd(X, R=np.full((2, 2), 1e-9))[0]
    with pytest.raises(CertificateError):
        prove_psd(np.array([[1.0, 2.0], [0.0, 1.0]]))          # asymmetric


@settings(max_examples=40, derandomize=True, deadline=None)
@given(st.integers(2, 6), st.integers(0, 10 ** 6),
       st.floats(-1e-10, 1e-6))
def test_prove_psd_is_sound(n, seed, shift):
    """Whenever prove_psd says yes, the exact matrix is positive definite
    (exact LDL' in rationals); near-singular matrices on both sides of 0."""
    rng = np.random.default_rng(seed)
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    ev = rng.uniform(0.1, 2.0, n)
    ev[0] = shift
    X = (Q * ev) @ Q.T
    X = np.triu(X) + np.triu(X, 1).T                          # exact symmetry
    ok, _ = prove_psd(X, strict=True)
    if ok:
        assert _exact_pd(_F(X), Fraction(0))


# ---------------------------------------------------------------------------
# the forged certificate of issue 19, item 2, and known-false certificates
# ---------------------------------------------------------------------------
def _forged(cert):
    p0 = cert.pairs[0]
    M = forged_M(np.asarray(cert.M[p0]), cert.joints[p0].n)
    return dataclasses.replace(cert, M={p: M for p in cert.pairs},
                               U={p: np.zeros_like(cert.U[p])
                                  for p in cert.pairs})


def test_forged_certificate_is_rejected(genuine):
    forged = _forged(genuine["case1 lam=1.9"])
    # the gap this issue fixes in phase B: float verify accepts it today
    assert forged.verify(raise_on_failure=False).ok
    rep = forged.prove(raise_on_failure=False)
    assert not rep.ok
    assert ("L1" in {r.lmi for r in rep.failures})
    with pytest.raises(CertificateError, match=r"pair \(0, 0\), L1"):
        forged.prove()
    # and it is false: lambda_min(M - C'C) = -1 (exactly checked sign)
    X = _lmi_exact(forged, forged.pairs[0])["L1"]
    assert not _exact_pd(X, Fraction(0))
    with pytest.raises(CertificateError, match="L1"):
        repair_certificate(forged)


def _exact_quad(X, v):
    vf = [Fraction(float(a)) for a in v]
    return sum(vf[i] * X[i][j] * vf[j] for i in range(len(vf))
               for j in range(len(vf))), sum(a * a for a in vf)


def _negative_by(cert, lmi, rel=1e-12, mode="direction"):
    """A certificate made false by a known amount: lambda_min of ``lmi``
    of the first pair is <= -rel * scale, shown exactly by a vector v with
    v'Xv / v'v in [-2 rel, -rel/2] * scale (rationals)."""
    p = cert.pairs[0]
    X = _lmi_exact(cert, p)[lmi]
    Xf = np.array([[float(a) for a in r] for r in X])
    w, V = np.linalg.eigh(Xf)
    v = V[:, 0]
    scale = float(np.max(np.abs(cert.Mbar(p))))
    q, vv = _exact_quad(X, v)
    target = -Fraction(rel) * Fraction(scale) * vv
    if mode == "scale":
        # M' = (1 - e) M lowers v'(L1)v by e v'Mv
        assert not cert.lifted[p] and lmi == "L1"
        vm, _ = _exact_quad(_F(cert.M[p]), v)
        e = float((q - target) / vm)
        bad = dataclasses.replace(
            cert, M={r: cert.M[p] * (1.0 - e) for r in cert.pairs})
    elif lmi == "L1":
        # M' = M - beta v v' lowers v'Xv by beta (v'v)^2 (reduced pair)
        assert not cert.lifted[p]
        beta = float((q - target) / (vv * vv))
        M = cert.M[p] - beta * np.outer(v, v)
        M = np.triu(M) + np.triu(M, 1).T
        bad = dataclasses.replace(cert, M={r: M for r in cert.pairs})
    else:
        # lam' = lam + delta lowers v'(L3)v by delta v'Mbar_N v
        Mb = _F(cert.Mbar(p))
        N = cert.joints[p].N
        vm, _ = _exact_quad([r[:N] for r in Mb[:N]], v[:N])
        delta = float((q - target) / vm)
        bad = dataclasses.replace(cert, lam=float(cert.lam) + delta)
    X2 = _lmi_exact(bad, p)[lmi]
    q2, vv2 = _exact_quad(X2, v)
    ratio = q2 / (vv2 * Fraction(scale))
    assert -2 * Fraction(rel) <= ratio <= -Fraction(rel) / 2, float(ratio)
    return bad, p


@pytest.mark.parametrize("lmi", ["L1", "L3"])
def test_false_by_1e12_relative_is_rejected(genuine, lmi):
    bad, p = _negative_by(genuine["case1 lam=1.9"], lmi)
    rep = bad.prove(raise_on_failure=False)
    assert not rep.ok
    assert (p, lmi) in {(r.pair, r.lmi) for r in rep.failures}


def test_tampering_exact_checks(genuine):
    cert = genuine["case2 lam=1"]
    p = cert.pairs[1]
    M = cert.M[p].copy()
    M[0, 1] = np.nextafter(M[0, 1], np.inf)               # one ulp
    bad = dataclasses.replace(cert, M={q: M for q in cert.pairs})
    assert {r.lmi for r in bad.prove(raise_on_failure=False).failures} \
        >= {"M sym"}
    W = cert.W[p].copy()
    W[0, 1] = W[1, 0] = -1e-300
    bad = dataclasses.replace(cert, W={**cert.W, p: W})
    assert [r.lmi for r in bad.prove(raise_on_failure=False).failures] \
        == ["W>=0"]
    M2 = cert.M[p] * (1 + 2.0 ** -50)
    bad = dataclasses.replace(cert, M={**cert.M, p: M2})
    assert "common" in {r.lmi for r in
                        bad.prove(raise_on_failure=False).failures}
    bad = dataclasses.replace(cert, pairs=[])
    assert not bad.prove(raise_on_failure=False).ok
    bad = dataclasses.replace(cert, balance=np.full(cert.joints[p].N, 3.0))
    assert "balance" in {r.lmi for r in
                         bad.prove(raise_on_failure=False).failures}


# ---------------------------------------------------------------------------
# prove against the exact oracles
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["case1 lam=1.9", "case2 lam=2.08"])
def test_prove_matches_exact_rationals(genuine, name):
    cert = genuine[name]
    assert _oracle_check(cert, cert.pairs, _exact_pd) == 3 * len(cert.pairs)


def test_exact_oracles_can_fail(genuine):
    cert = genuine["case2 lam=1"]
    X = _drop_zero(_lmi_exact(cert, cert.pairs[0])["L3"])
    c = _false_claim(X)
    assert not _exact_pd(X, c)
    assert not _flint_pd(X, c)
    assert _exact_pd(X, Fraction(0)) and _flint_pd(X, Fraction(0))


def test_prove_matches_flint_on_200_pairs(cg200):
    cert = cg200
    assert len(cert.pairs) == 200
    rep = cert.prove()
    assert rep.ok
    # every pair's three LMIs, exactly (python-flint), at the proven bound
    assert _oracle_check(cert, cert.pairs, _flint_pd) == 600
    # the flint oracle is able to fail on this certificate too
    X = _drop_zero(_lmi_exact(cert, cert.pairs[0])["L1"])
    assert not _flint_pd(X, _false_claim(X))


# ---------------------------------------------------------------------------
# genuine certificates, repair, precision
# ---------------------------------------------------------------------------
def test_genuine_certificates_prove(genuine):
    raw = 0
    for name, cert in genuine.items():
        assert cert.verify().ok
        rep = cert.prove(raise_on_failure=False)
        if rep.ok:
            raw += 1
            assert isinstance(rep, ProofReport) and "proven" in str(rep)
            assert set(rep.to_pandas()["check"]) >= {"L1", "L2", "L3"}
        else:
            new, info = repair_certificate(cert, return_info=True)
            assert new.prove().ok and info.eps > 0
    # measured: all four prove raw (issue 19 deliverable: count them)
    assert raw == len(genuine)


def test_repair_makes_a_slightly_false_certificate_provable(genuine):
    cert = genuine["case2 lam=1"]
    # an off-diagonal multiplier that is exactly 0 in the genuine
    # certificate becomes -1e-16: false by that much, clipped by the repair
    # (an entry that is not 0 would be a change of its whole size)
    p = next(q for q in cert.pairs
             if cert.W[q].shape[0] > 1 and cert.W[q][0, 1] == 0.0)
    W = cert.W[p].copy()
    W[0, 1] = W[1, 0] = -1e-16            # clipped by the repair
    bad = dataclasses.replace(cert, W={**cert.W, p: W})
    assert not bad.prove(raise_on_failure=False).ok
    new, info = repair_certificate(bad, return_info=True)
    assert new is not bad and new.prove().ok
    assert info.eps == 1e-12 and info.eta == 1e-12 and info.tried == 1
    assert info.precision_after <= info.precision_before * info.growth_limit \
        * (1 + 1e-12)
    # a certificate whose (L1) is false by 1e-12 relative (M scaled down
    # by a known factor) is repaired by scaling M back up
    bad, _ = _negative_by(genuine["case1 lam=1.9"], "L1", mode="scale")
    assert not bad.prove(raise_on_failure=False).ok
    new, info = repair_certificate(bad, return_info=True)
    assert new.prove().ok and info.eps >= 1e-12
    # the raw certificate is returned unchanged when it proves
    same, info = repair_certificate(cert, return_info=True)
    assert same is cert and info.eps == 0.0


def test_proven_precision_is_an_upper_bound(genuine, cg200):
    for cert in list(genuine.values()) + [cg200]:
        p, pp = cert.precision(), cert.proven_precision()
        assert p <= pp <= p * (1 + 1e-9)
    cert = genuine["case1 lam=1.9"]
    g = proven_gains(cert)
    for q in cert.pairs:
        assert all(a <= b for a, b in zip(cert.gains(q), g[q]))
    with pytest.raises(CertificateError):
        _forged(cert).proven_precision()
    with pytest.raises(CertificateError):
        cert.proven_precision(ubar_sup=float("nan"))


def test_balanced_certificate_proves_and_matches_exact_rationals():
    """A certificate solved in balanced coordinates (a stored T of powers
    of two, badly scaled units; tests/test_scaling.py) proves, and its
    proven lower bounds, stated after the congruence by T, hold exactly."""
    from paper_cases import case1_in_units
    from test_scaling import SCALE
    cert = case1_in_units(SCALE).certify(lam=1.0)
    assert cert.balance is not None
    rep = cert.prove()
    T = np.asarray(cert.balance, float)
    for p in cert.pairs:
        tb = [Fraction(float(t)) for t in
              (np.append(T, 1.0) if cert.lifted[p] else T)]
        ex = _lmi_exact(cert, p)
        for r in rep.rows:
            if r.pair == p and r.lmi in ex:
                X = [[tb[i] * v * tb[j] for j, v in enumerate(row)]
                     for i, row in enumerate(ex[r.lmi])]
                X = X if r.lmi == "L2" else _drop_zero(X)
                assert _exact_pd(X, Fraction(r.lower)), (p, r.lmi)
    # a balance that is not a power of two is refused
    bad = dataclasses.replace(cert, balance=T * 1.5)
    assert "balance" in {r.lmi for r in
                         bad.prove(raise_on_failure=False).failures}


def test_proven_precision_covers_a_structured_remainder_channel():
    """A structured disturbance with a remainder (issue 21) adds
    ||Mbar^1/2 [I; 0]|| c_perp to the disturbance term; the proven
    precision must cover it (it is not in the three gains of D9)."""
    from ctrl_pwa.relation.joint import JointSystem
    J = JointSystem((0, 0), 2, 1, -np.eye(3), np.zeros((3, 1)),
                    np.zeros((3, 1)), [[1.0, 0, 0]], np.zeros((0, 4)),
                    np.zeros((2, 1)), 0.5, D=np.array([[0.0], [1.0]]),
                    c_perp=0.1)
    c = cp.Certificate(1.0, [(0, 0)], {(0, 0): np.diag([4.0, 1.0, 1.0])},
                       {(0, 0): 0.0}, {(0, 0): np.zeros((0, 0))},
                       {(0, 0): np.zeros((0, 0))}, {(0, 0): False}, "common",
                       "cvxopt", "optimal", 0.0, {(0, 0): J})
    assert c.prove().ok
    # by hand: g2 c_bound = 1 * 0.5, remainder ||diag(2, 1)|| * 0.1 = 0.2,
    # no plan terms: precision = 2 * 0.7 / lam
    assert c.disturbance_term((0, 0)) == pytest.approx(0.7, rel=1e-12)
    pp = c.proven_precision(0.0, 0.0, 0.0)
    assert 1.4 <= pp <= 1.4 * (1 + 1e-9)


@pytest.mark.parametrize("seed, cond", [(0, 1.0), (1, 1e6), (2, 1e12)])
def test_storage_is_an_exact_upper_bound(seed, cond):
    """S(omega) = sqrt(omega' M omega + m), where every bound starts, is
    rounded up: checked in exact rationals (S_float^2 >= the exact value)
    for PSD M of several conditionings and states of mixed magnitudes,
    one state and a batch, and it stays within 1e-12 of the exact value."""
    from ctrl_pwa.certification.proof_bounds import upper_storage
    rng = np.random.default_rng(seed)
    N, T = 7, 5
    Q = np.linalg.qr(rng.normal(size=(N, N)))[0]
    M = Q @ np.diag(np.geomspace(1.0, 1.0 / cond, N)) @ Q.T
    M = 0.5 * (M + M.T)
    W = rng.normal(size=(N, T)) * np.geomspace(1e-3, 1e3, N)[:, None]
    m = float(rng.uniform(0.0, 2.0))
    Mf = _F(M)
    S1 = upper_storage(M, W[:, 0], m)
    Sb = upper_storage(M, W, m)
    assert isinstance(S1, float) and Sb.shape == (T,)
    for t in range(T):
        w = [Fraction(float(v)) for v in W[:, t]]
        exact = sum(w[i] * Mf[i][j] * w[j] for i in range(N)
                    for j in range(N)) + Fraction(m)
        assert exact >= 0
        for S in ([S1] if t == 0 else []) + [float(Sb[t])]:
            assert Fraction(S) ** 2 >= exact
            assert float(Fraction(S) ** 2 - exact) <= 1e-12 * float(
                exact) + 1e-300
