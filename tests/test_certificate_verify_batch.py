"""`Certificate.verify` computes the eigenvalues and spectral norms of
(L1)-(L3) for all pairs at once (issue 23, 10,000 modes), and
`scale_spread` from stacks: every row must be the one the pair alone
gives, bit for bit.  The reference here is an independent per-pair
computation with two-dimensional numpy calls, written from the LMIs as
the module docstring of certificate_verify states them."""

import dataclasses

import numpy as np

import ctrl_pwa as cp
from ctrl_pwa.certification.certificate_lmis import (significant_entries,
                                                     scale_spread)
from ctrl_pwa.certification.constraint_generation import \
    certify_constraint_generation
from family_modes import family_instance


def _reference_rows(cert, p):
    """(L1), (L2), (L3): (value, scale) of one pair, computed alone."""
    mats = cert.matrices(p)
    Mb = cert.Mbar(p)
    Mb = 0.5 * (Mb + Mb.T)
    unit = 1.0
    A, C, E = mats.A, mats.C, mats.E
    if cert.balance is not None:
        T = np.asarray(cert.balance, dtype=float)
        tb = np.append(T, 1.0) if mats.lifted else T
        A = A / tb[:, None] * tb[None, :]
        C, E = C * tb[None, :], E * tb[None, :]
        Mb = Mb * tb[:, None] * tb[None, :]
        unit = float(np.min(tb)) ** 2
    U = np.asarray(cert.U[p], dtype=float)
    W = np.asarray(cert.W[p], dtype=float)
    U, W = 0.5 * (U + U.T), 0.5 * (W + W.T)

    def n2(X):
        return float(np.linalg.norm(X, 2)) if X.size else 0.0
    CtC = C.T @ C
    EUE = E.T @ U @ E
    AM = A.T @ Mb + Mb @ A
    EWE = E.T @ W @ E
    LM = mats.Lam @ Mb
    X3 = AM + EWE + LM
    X3 = 0.5 * (X3 + X3.T)
    return {
        "L1": (float(np.linalg.eigvalsh(Mb - CtC).min()),
               max(unit, n2(Mb), n2(CtC))),
        "L2": (float(np.linalg.eigvalsh(Mb - EUE).min()),
               max(unit, n2(Mb), n2(EUE))),
        "L3": (-float(np.linalg.eigvalsh(X3).max()),
               max(unit, n2(AM), n2(EWE), n2(LM)))}


def _check_rows_match(cert):
    rep = cert.verify(raise_on_failure=False)
    seen = 0
    for row in rep.rows:
        if row.lmi in ("L1", "L2", "L3"):
            value, scale = _reference_rows(cert, row.pair)[row.lmi]
            assert row.value == value and row.scale == scale, (
                row.pair, row.lmi, row.value, value, row.scale, scale)
            seen += 1
    assert seen == 3 * len(cert.pairs)
    return rep


def test_batched_rows_equal_per_pair_rows_case2():
    # lifted and reduced pairs, S-procedure multipliers U, W nonzero,
    # a PWA abstraction (pairs of different cells)
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.0)
    assert any(cert.lifted.values()) and _check_rows_match(cert).ok


def test_batched_rows_equal_per_pair_rows_balanced():
    # badly scaled strips: constraint generation balances (cert.balance)
    con, absys, _ = family_instance("strips", 12, 4, 0, 30.0)
    asim = cp.ApproximateSimulation(con, absys)
    joints = [asim.joint(*p) for p in asim.pairs]
    cert = certify_constraint_generation(joints, 0.5)
    assert cert.balance is not None and not np.all(cert.balance == 1.0)
    assert _check_rows_match(cert).ok


def test_batched_verify_still_fails_the_bad_pair():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.0)
    p = cert.pairs[1]
    W = dict(cert.W)
    W[p] = -np.ones_like(np.asarray(cert.W[p]))
    bad = dataclasses.replace(cert, W=W)
    rep = bad.verify(raise_on_failure=False)
    assert not rep.ok
    failed = {(r.pair, r.lmi) for r in rep.rows if not r.ok}
    assert (p, "W>=0") in failed
    assert all(q == p for q, _ in failed)


def _scale_spread_loop(joints, T):
    """The ratio of the largest to the smallest significant |entry| of
    A'_p, C'_p, B1_p, B2_p (balanced by T), pair by pair."""
    vals = []
    for J in joints.values():
        scale = max(float(np.max(np.abs(np.asarray(X, float))))
                    for X in (J.A_prime, J.B1, J.B2, J.C_prime))
        for X, Xs in ((J.A_prime, X_AT(T)), (J.C_prime, lambda X: X * T),
                      (J.B1, lambda X: X / T[:, None]),
                      (J.B2, lambda X: X / T[:, None])):
            X = np.asarray(X, float)
            a = np.abs(Xs(X)[significant_entries(X, scale)])
            if a.size:
                vals += [a.min(), a.max()]
    return max(vals) / min(vals)


def X_AT(T):
    return lambda X: X / T[:, None] * T[None, :]


def test_scale_spread_stacked_equals_loop():
    con, absys, _ = family_instance("strips", 12, 4, 0, 30.0)
    asim = cp.ApproximateSimulation(con, absys)
    joints = {p: asim.joint(*p) for p in asim.pairs}
    N = next(iter(joints.values())).N
    rng = np.random.default_rng(3)
    for T in (np.ones(N), 2.0 ** rng.integers(-6, 6, size=N)):
        assert scale_spread(joints, T) == _scale_spread_loop(joints, T)
    assert scale_spread(joints, None) == _scale_spread_loop(joints,
                                                            np.ones(N))


def _precision_estimate_loop(cert):
    """`precision_estimate` with S0 = 0, pair by pair, written out."""
    dbar = 0.0
    for p in cert.pairs:
        J = cert.joints[p]
        R = cert.factor(p)
        dist = 0.0
        for C, b in J.disturbance_channels:
            dist += float(np.linalg.norm(R @ C, 2)) * float(b)
        dbar = max(dbar, float(np.linalg.norm(R @ J.B2, 2)) * cert.ubar_sup
                   + dist + float(np.linalg.norm(R @ J.B1, 2)) * cert.x2_sup)
    return max(0.0, np.sqrt(cert.m_max) + 2.0 * dbar / cert.lam)


def test_precision_estimate_stacked_equals_loop():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.0)
    assert cert.precision_estimate() == _precision_estimate_loop(cert)
    # a structured disturbance with a remainder: two channels per pair
    arm = cp.cases.two_link_arm(cells=3, structured=True)
    asim = cp.ApproximateSimulation(arm.concrete, arm.abstraction, P=arm.P,
                                    K=arm.K, L=arm.L)
    cert = asim.certify(lam=arm.lam, ubar_sup=arm.ubar_sup,
                        x2_sup=arm.x2_sup, s_procedure=False)
    assert len(cert.joints[cert.pairs[0]].disturbance_channels) == 2
    assert cert.precision_estimate() == _precision_estimate_loop(cert)


def _rows_by_pair(rows):
    out = {}
    for r in rows:
        if r.pair is not None and r.lmi != "common":
            out.setdefault(r.pair, []).append(
                (r.lmi, r.value, r.scale, r.margin, r.ok))
    return out


def test_stacked_side_checks_equal_pair_by_pair():
    # the side checks (symmetry, signs, m, affine rows) of all pairs at
    # once against the per-pair path (one pair per call), on a sound and
    # on a tampered certificate (asymmetric M on one pair, a negative
    # multiplier on another)
    from ctrl_pwa.certification.certificate_verify import verify_pair
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.0)
    M = dict(cert.M)
    p0, p1 = cert.pairs[0], cert.pairs[2]
    Mx = np.array(M[p0], dtype=float)
    Mx[0, 1] += 1e-3
    M[p0] = Mx
    U = dict(cert.U)
    Ux = np.array(U[p1], dtype=float)
    if Ux.size:
        Ux[0, 0] = -0.5
    U[p1] = Ux
    bad = dataclasses.replace(cert, M=M, U=U, structure="per_pair")
    for c in (cert, bad):
        rtol = 1e-9
        whole = _rows_by_pair(c.verify(rtol=rtol,
                                       raise_on_failure=False).rows)
        for p in c.pairs:
            assert whole[p] == _rows_by_pair(verify_pair(c, p, rtol))[p]
    failed = {(r.pair, r.lmi) for r in bad.verify(
        raise_on_failure=False).rows if not r.ok}
    assert (p0, "M sym") in failed


def test_stacked_side_checks_ragged_pairs():
    # strips: the two end cells have one facet row, the others two, so
    # U and W come in two shapes; each shape is its own stack
    from ctrl_pwa.certification.certificate_verify import verify_pair
    con, absys, _ = family_instance("strips", 12, 4, 0, 30.0)
    asim = cp.ApproximateSimulation(con, absys)
    joints = [asim.joint(*p) for p in asim.pairs]
    cert = certify_constraint_generation(joints, 0.5)
    shapes = {np.shape(cert.U[p]) for p in cert.pairs}
    assert len(shapes) > 1
    rtol = 1e-9
    whole = _rows_by_pair(cert.verify(rtol=rtol,
                                      raise_on_failure=False).rows)
    for p in cert.pairs:
        assert whole[p] == _rows_by_pair(verify_pair(cert, p, rtol))[p]
