"""The interior-point master (ctrl_pwa.certification.block_sdp) against independent
computations: its Schur complement against the definition entry by entry,
its optima against cvxpy + Clarabel, and the constraint-generation loop
with it against the loop with the Clarabel master."""


import numpy as np
import pytest
import scipy.sparse as sps

import ctrl_pwa as cp
from ctrl_pwa.certification.block_sdp import CongruenceSDP
from ctrl_pwa.certification.constraint_generation import certify_constraint_generation
from ctrl_pwa.certification.constraint_generation.multipliers import (
    check_margins, multiplier_sdp)
from ctrl_pwa.certification.constraint_generation.packing import (
    PairData, lmi_form, mbar)
from checks import certify_objective as objective
from test_constraint_generation import (strips_system, independent_check,
                                        OBJECTIVE_RTOL)

#: Agreement of two interior-point optima of the same SDP, relative: both
#: stop at a relative gap of about 1e-7 (block_sdp.tol) / 1e-8 (Clarabel).
SDP_RTOL = 1e-5


def _sym(A):
    return 0.5 * (A + np.swapaxes(A, -1, -2))


def _pd(rng, k, d):
    A = rng.normal(size=(k, d, d))
    return A @ np.swapaxes(A, 1, 2) + np.eye(d)


def _random_sdp(rng, N=4, nloc=5):
    sdp = CongruenceSDP(N, nloc)
    k, d = 3, 5
    sdp.add_lyap(rng.normal(size=(k, N, d)), rng.normal(size=(k, N, d)),
                 _sym(rng.normal(size=(k, d, d))),
                 idx=rng.integers(0, nloc, (k, 2)),
                 F=_sym(rng.normal(size=(k, 2, d, d))))
    sdp.add_cong(rng.normal(size=(2, N, 3)), [1.0, -1.0],
                 _sym(rng.normal(size=(2, 3, 3))), idx=[[0], [4]],
                 F=_sym(rng.normal(size=(2, 1, 3, 3))))
    sdp.add_rows(rng.normal(size=(3, sdp.nvar)), rng.normal(size=3))
    return sdp


def test_schur_complement_equals_its_definition():
    """H_ik = sum_j tr(F_ji X_j F_jk S_j^-1) + sum_l a_li a_lk x_l / s_l,
    with F_ji = A_j(e_i) - A_j(0) computed from the operator itself."""
    rng = np.random.default_rng(0)
    sdp = _random_sdp(rng)
    sdp._A = sps.csr_matrix(np.vstack(sdp._rows))
    Xs = [_pd(rng, g.k, g.d) for g in sdp.groups]
    Ss = [_pd(rng, g.k, g.d) for g in sdp.groups]
    xs, ss = rng.random(3) + 0.5, rng.random(3) + 0.5
    Sis = [np.linalg.inv(S) for S in Ss]
    H = sdp._schur(Xs, Sis, xs, ss)
    zero = sdp._apply(np.zeros(sdp.nvar))
    Fs = []
    for i in range(sdp.nvar):
        e = np.zeros(sdp.nvar)
        e[i] = 1.0
        Fs.append([a - b for a, b in zip(sdp._apply(e), zero)])
    Hb = np.zeros_like(H)
    for i in range(sdp.nvar):
        for k in range(sdp.nvar):
            Hb[i, k] = sum(np.einsum("kab,kbc,kcd,kda->", Fs[i][j], Xs[j],
                                     Fs[k][j], Sis[j])
                           for j in range(len(sdp.groups)))
    A = np.vstack(sdp._rows)
    Hb += (A.T * (xs / ss)) @ A
    assert np.allclose(H, Hb, rtol=1e-10, atol=1e-10 * np.abs(Hb).max())
    # the adjoint: <A(y), Y> = y . A*(Y) for every y
    Ys = [rng.normal(size=(g.k, g.d, g.d)) for g in sdp.groups]
    adj = sdp._adjoint(Ys)
    ref = [sum(np.einsum("kij,kij->", Fs[i][j], Ys[j])
               for j in range(len(Ys))) for i in range(sdp.nvar)]
    assert np.allclose(adj, ref, rtol=1e-12, atol=1e-12)


def test_block_elimination_solves_the_schur_system():
    """The local variables eliminated block by block (`ArrowFactor`) give the
    solution of the dense system, on a random positive definite H with
    the coupling pattern the components declare."""
    from ctrl_pwa.certification.sdp_linalg import ArrowFactor
    rng = np.random.default_rng(7)
    ng, comps = 6, [np.arange(6, 12).reshape(3, 2),
                    np.arange(12, 24).reshape(4, 3)]
    n = 24
    # the pattern: globals couple with everything, a component with itself
    mask = np.zeros((n, n), bool)
    mask[:ng, :] = mask[:, :ng] = True
    for C in comps:
        for c in C:
            mask[np.ix_(c, c)] = True
    B = rng.normal(size=(n, n))
    H = np.where(mask, B + B.T, 0.0)
    H += np.diag(np.abs(H).sum(1) + 1.0)      # diagonally dominant: PD
    b = rng.normal(size=n)
    x = ArrowFactor(H, np.arange(ng), comps).solve(b)
    assert np.allclose(x, np.linalg.solve(H, b), rtol=1e-10, atol=1e-12)


def test_components_of_the_master_problem():
    """The eliminable locals group by block and linear row; the declared
    global ones (coupling every block) stay out."""
    sdp = CongruenceSDP(2, nloc=5)
    # two blocks with locals {1, 2} and {3}; a row couples 3 and 4, and
    # local 0 (declared global) with everything
    sdp.add_cong(np.repeat(np.eye(2)[None], 2, 0), [1.0, 1.0],
                 np.zeros((2, 2, 2)), idx=[[1, 2], [3, 0]],
                 F=np.zeros((2, 2, 2, 2)))
    A = np.zeros((1, sdp.nvar))
    A[0, sdp.nM + np.array([0, 3, 4])] = 1.0
    sdp.add_rows(A, [0.0])
    sdp.set_global([0])
    sdp._A = sps.csr_matrix(np.vstack(sdp._rows))
    glob, comps = sdp._components()
    assert glob.tolist() == [0, 1, 2, 3]
    got = sorted(sorted(int(v) - sdp.nM for v in c) for C in comps
                 for c in C)
    assert got == [[1, 2], [3, 4]]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_lyapunov_sdp_matches_cvxpy(seed):
    """min t + 1e-3 tr(M) s.t. M >= I, A_j'M + MA_j + M <= 0 (j = 1..4)
    and t I >= B'MB, against cvxpy + Clarabel."""
    import cvxpy as cvx
    rng = np.random.default_rng(seed)
    N, q = 4, 2
    As = [rng.normal(size=(N, N)) - 3.0 * np.eye(N) for _ in range(4)]
    B = rng.normal(size=(N, q))
    sdp = CongruenceSDP(N, nloc=1)
    sdp.add_cong(np.eye(N)[None], [1.0], np.eye(N)[None])
    L = np.repeat(-np.eye(N)[None], 4, 0)
    R = np.array([A + 0.5 * np.eye(N) for A in As])
    sdp.add_lyap(L, R, np.zeros((4, N, N)))
    sdp.add_cong(B[None], [-1.0], np.zeros((1, q, q)), idx=[[0]],
                 F=np.eye(q)[None, None])
    c = sdp.trace_objective(1e-3)
    c[sdp.nM] = 1.0
    res = sdp.solve(c)
    assert res.status == "solved"
    M = cvx.Variable((N, N), symmetric=True)
    t = cvx.Variable()
    cons = [M >> np.eye(N), t * np.eye(q) - B.T @ M @ B >> 0]
    cons += [-(A.T @ M + M @ A + M) >> 0 for A in As]
    prob = cvx.Problem(cvx.Minimize(t + 1e-3 * cvx.trace(M)), cons)
    prob.solve(solver="CLARABEL")
    assert float(c @ res.y) == pytest.approx(prob.value, rel=SDP_RTOL)
    # feasible in its own right (not only up to the solver's residuals)
    Mv = res.M
    assert np.linalg.eigvalsh(Mv - np.eye(N)).min() > -1e-7
    for A in As:
        assert np.linalg.eigvalsh(A.T @ Mv + Mv @ A + Mv).max() < 1e-7


def test_infeasible_sdp_is_not_reported_solved():
    """M >= I and -M >= 0 cannot both hold: the method stops within its
    iteration cap without claiming a solution."""
    sdp = CongruenceSDP(2, nloc=0)
    sdp.add_cong(np.eye(2)[None], [1.0], np.eye(2)[None])
    sdp.add_cong(np.eye(2)[None], [-1.0], np.zeros((1, 2, 2)))
    res = sdp.solve(sdp.trace_objective(), max_iter=40)
    assert res.status in ("max_iter", "stalled", "diverged")
    assert res.iterations <= 40 and res.pinf > 1e-3


def test_bad_input_raises_model_error():
    sdp = CongruenceSDP(2, nloc=1)
    with pytest.raises(cp.ModelError, match="columns"):
        sdp.add_rows([[1.0, 0.0]], [0.0])
    with pytest.raises(cp.ModelError, match="out of range"):
        sdp.add_cong(np.eye(2)[None], [1.0], np.eye(2)[None], idx=[[3]],
                     F=np.eye(2)[None, None])
    with pytest.raises(cp.ModelError, match="entries"):
        sdp.solve(np.zeros(2))


def test_loop_with_ipm_master_equals_loop_with_clarabel_master():
    asim, joints = strips_system(40, 4, seed=5)
    a, ia = certify_constraint_generation(joints, lam=0.1, return_info=True)
    b, ib = certify_constraint_generation(joints, lam=0.1, master="clarabel",
                                          return_info=True)
    assert ia["fallbacks"] == 0 and "block_sdp" in a.status
    assert ia["rounds"] >= 2
    for cert in (a, b):
        assert cert.verify().ok
        independent_check(cert)
    assert objective(a) == pytest.approx(objective(b), rel=OBJECTIVE_RTOL)
    # the objective terms had a working set of their own, smaller than
    # the pairs, and no outside pair's term is above the master's level
    hist = ia["history"][-1]
    assert hist["working_set_objective"] < len(joints)
    assert hist["kinds"]["objective"] == 0


def test_round_that_does_not_converge_falls_back_to_clarabel(monkeypatch):
    from ctrl_pwa.certification.constraint_generation import loop
    asim, joints = strips_system(12, 3, seed=6)
    ref = certify_constraint_generation(joints, lam=0.1, master="clarabel")
    calls = []
    real = loop.master_clarabel

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(loop, "master_clarabel", counted)
    cp.set_defaults("block_sdp", max_iter=2)
    try:
        cert, info = certify_constraint_generation(joints, lam=0.1,
                                                   return_info=True)
    finally:
        cp.reset_defaults()
    # every master Clarabel solved instead counts, not only the switch
    assert info["fallbacks"] == len(calls) >= 1
    assert info["fallbacks"] == info["rounds"]
    assert "block_sdp" not in cert.status
    assert cert.verify().ok
    independent_check(cert)
    assert objective(cert) == pytest.approx(objective(ref),
                                            rel=OBJECTIVE_RTOL)


def test_multiplier_sdp_on_clarabel_data_matches_cvxpy():
    """With M fixed, the pair's own multiplier SDP stated for Clarabel
    directly finds multipliers as good as the cvxpy one (with cvxopt):
    Case 2, whose affine cells' (L3) has no margin without W_p (its
    last diagonal entry is -f'Wf)."""
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    joints = {p: asim.joint(*p) for p in asim.pairs}
    cert = cp.certify(list(joints.values()), lam=1.0)
    lifted = lmi_form(joints) == "lifted"
    assert lifted
    tried = 0
    # in the balanced coordinates the certificate was solved in, as
    # constraint generation states the pairs: M_s = T M T
    T = cert.balance
    assert T is not None
    for p, J in joints.items():
        pd = PairData(J, 1.0, "lifted", cert.margin, 1.0, 1.0, T)
        if not len(pd.rows):
            continue
        Ms = cert.M[p] * T[:, None] * T[None, :]
        Mb = mbar(Ms, cert.m[p], True)
        margins = []
        for solver in ("CLARABEL", "CVXOPT"):
            W = multiplier_sdp(pd, pd.mb3(Mb, Ms), solver)
            assert W is not None and W.min() >= 0
            _, l3, _ = check_margins([pd], Mb, Ms, cert.m[p], 1.0,
                                 True, 0.0, W=[W])
            margins.append(float(l3[0]))
        # both maximise the same margin, capped at mg (~1e-7 relative)
        assert min(margins) >= 0
        assert abs(margins[0] - margins[1]) <= 0.1 * max(margins) + 1e-9
        tried += 1
    assert tried >= 2
