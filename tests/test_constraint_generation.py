"""Constraint generation (ctrl_pwa.certification.constraint_generation) against the
monolithic problem, on random matched strip systems and the paper cases.

Every certificate is re-checked here with an independent eigenvalue test
of (L1)-(L3) on every pair, not only by Certificate.verify.
"""

import logging
import math
from dataclasses import replace

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp
from ctrl_pwa.certification.constraint_generation import certify_constraint_generation
from matched_modes import matched_modes
from checks import certify_objective as objective
from checks import independent_check as independent_check_of

#: Agreement of the constraint-generation objective (and of the paper
#: cases' bounds) with the monolithic optimum, relative.  Constraint
#: generation stops within CG_OBJECTIVE_RTOL = 1e-5 of its master's
#: optimum; both are the same convex SDP solved to ~1e-8.  Measured
#: differences: objective 3.6e-9 (10 x 4 strips), 1.0e-7 / 3.5e-9 (paper
#: cases 1 / 2, lam = 1); bounds 3.2e-7 / 8.4e-8 (paper cases).
OBJECTIVE_RTOL = 1e-5
#: Independent eigenvalue checks: lambda_min(X) >= -tol * max(1, ||X||).
INDEPENDENT_RTOL = 1e-8


def strips_system(nmodes, n, seed, spread=0.1, width=3.0):
    """Random matched PWA system on strips of x_0, linear abstraction of
    dimension 2, LQR gains (the setting of benchmarks/bench_scale.py)."""
    m = 2
    modes, P, F = matched_modes(nmodes, n, seed, spread, m)
    t = np.linspace(-width, width, nmodes + 1)[1:-1]
    regs = []
    for k in range(nmodes):
        E, f = [], []
        if k > 0:
            E.append(np.eye(n)[0]), f.append(t[k - 1])
        if k < nmodes - 1:
            E.append(-np.eye(n)[0]), f.append(-t[k])
        regs.append(cp.Polyhedron(np.array(E), np.array(f), dim=n))
    con = cp.PWASystem(modes, regs, disturbance_bound=0.1)
    asim = cp.ApproximateSimulation(con, ct.ss(F, np.eye(m), np.eye(m), 0),
                                    P=P)
    return asim, [asim.joint(*p) for p in asim.pairs]


def independent_check(cert):
    M0 = cert.M[cert.pairs[0]]
    for p in cert.pairs:
        J = cert.joints[p]
        assert np.array_equal(cert.M[p], M0)
        lifted = cert.lifted[p]
        N = J.N
        Mb = cert.Mbar(p)
        if lifted:
            A = np.zeros((N + 1, N + 1))
            A[:N, :N] = J.A_prime
            C = np.hstack([J.C_prime, np.zeros((J.C_prime.shape[0], 1))])
            E = J.Ebar
            Lam = np.diag([cert.lam] * N + [0.0])
        else:
            A, C, E = J.A_prime, J.C_prime, J.Ebar[:, :N]
            Lam = cert.lam * np.eye(N)
            # reduced form on an affine cell: only homogeneous rows may
            # carry multipliers (sound: they bound a cone containing it)
            aff = J.Ebar[:, -1] != 0
            assert np.all(cert.U[p][aff] == 0) and np.all(cert.W[p][aff] == 0)
        U, W = cert.U[p], cert.W[p]
        assert U.min() >= 0 and W.min() >= 0
        sc = max(1.0, np.abs(Mb).max())
        assert np.linalg.eigvalsh(Mb - C.T @ C).min() >= -INDEPENDENT_RTOL * sc
        assert np.linalg.eigvalsh(Mb - E.T @ U @ E).min() > 0
        L3 = A.T @ Mb + Mb @ A + E.T @ W @ E + Lam @ Mb
        assert np.linalg.eigvalsh(0.5 * (L3 + L3.T)).max() <= \
            INDEPENDENT_RTOL * max(sc, np.abs(L3).max())


def test_needs_several_rounds_and_matches_monolithic(caplog):
    asim, joints = strips_system(10, 4, seed=3)
    with caplog.at_level(logging.INFO, logger="ctrl_pwa.certification.constraint_generation"):
        cert, info = certify_constraint_generation(
            joints, lam=0.1, initial=[joints[0].pair], batch=2,
            return_info=True)
    assert info["rounds"] >= 2
    assert len(info["working_set"]) < len(joints)
    assert sum("constraint generation round" in r.message
               for r in caplog.records) == info["rounds"]
    assert list(cert.pairs) == asim.pairs and cert.structure == "common"
    assert cert.verify().ok
    independent_check(cert)
    mono = cp.certify(joints, lam=0.1, backend="cvxpy", method="monolithic")
    independent_check(mono)
    a, b = objective(cert), objective(mono)
    assert abs(a - b) <= OBJECTIVE_RTOL * b
    # the bound is computed from the verified numbers over every pair
    assert cert.bound == pytest.approx(cert.precision(), rel=1e-12)


def test_certify_hook_and_identical_pairs_stated_once():
    asim, joints = strips_system(6, 3, seed=1)
    # duplicate the pairs' data under new pair names: identical LMI data
    twins = [cp.JointSystem((J.pair[0] + 6, 0), J.n, J.m, J.A_prime, J.B1,
                            J.B2, J.C_prime, J.Ebar, J.Delta, J.c_bound)
             for J in joints]
    cert, info = certify_constraint_generation(joints + twins, lam=0.1,
                                               return_info=True)
    assert info["groups"] == len(joints)
    assert len(cert.pairs) == 2 * len(joints) and cert.verify().ok
    independent_check(cert)
    via = cp.certify(joints + twins, lam=0.1,
                     method="constraint_generation")
    assert via.backend == "cvxpy" and via.verify().ok
    assert "constraint generation" in via.status
    assert "block_sdp" in via.status        # the default master
    with pytest.raises(cp.ModelError, match="method must be one of"):
        cp.certify(joints, lam=0.1, method="fast")
    with pytest.raises(cp.ModelError, match="structure='common'"):
        cp.certify(joints, lam=0.1, method="constraint_generation",
                   structure="per_pair")


def test_lambda_search_reuses_working_set():
    asim, joints = strips_system(8, 3, seed=2)
    cert = cp.certify(joints, method="constraint_generation",
                      lam_rtol=0.1)
    assert cert.verify().ok and cert.lam_max is not None
    feasible = [b for _, b in cert.search if b is not None]
    assert cert.bound == min(feasible) and len(cert.search) >= 4


def _break_pair(J, rate=0.1):
    """A copy of J whose closed loop has the eigenvalue +rate along
    x~_1 = e_1, a direction every row of its strip cell ignores, so (L3)
    fails for every M > 0 and every multiplier."""
    A = np.array(J.A_prime, dtype=float)
    A[1, :] = 0.0
    A[:, 1] = 0.0
    A[1, 1] = rate
    return cp.JointSystem(J.pair, J.n, J.m, A, J.B1, J.B2, J.C_prime, J.Ebar,
                          J.Delta, J.c_bound)


@pytest.mark.parametrize("in_initial", [True, False])
def test_infeasible_large_instance_names_worst_pair(in_initial):
    asim, joints = strips_system(60, 3, seed=4, spread=0.05)
    bad = 37
    # a middle strip: it has affine rows of both signs, so the lifted form
    # keeps its multipliers and only the master can decide
    joints[bad] = _break_pair(joints[bad])
    assert np.any(joints[bad].Ebar[:, -1] > 0) and \
        np.any(joints[bad].Ebar[:, -1] < 0)
    init = None if in_initial else [joints[0].pair, joints[1].pair]
    with pytest.raises(cp.CertificateError) as err:
        certify_constraint_generation(joints, lam=0.1, initial=init, batch=8)
    assert err.value.pair == joints[bad].pair
    assert f"worst pair {joints[bad].pair}" in str(err.value)


def test_pair_without_multipliers_is_refused_before_any_solve():
    asim, joints = strips_system(60, 3, seed=4, spread=0.05)
    # an end strip (one facet, degenerate: no multipliers) that decays too
    # slowly for lam = 0.1
    J = joints[0]
    A = np.array(J.A_prime, dtype=float)
    A[1, :] = 0.0
    A[:, 1] = 0.0
    A[1, 1] = -0.02
    joints[0] = cp.JointSystem(J.pair, J.n, J.m, A, J.B1, J.B2, J.C_prime,
                               J.Ebar, J.Delta, J.c_bound)
    with pytest.raises(cp.CertificateError, match=r"pair \(0, 0\)") as err:
        cp.certify(joints, lam=0.1)             # auto: 60 pairs
    assert err.value.pair == (0, 0)
    assert "rate 0.02" in str(err.value)


@pytest.mark.parametrize("which", ["case1", "case2"])
def test_paper_cases_same_pairs_and_bounds(which):
    case = getattr(cp.cases, which)()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    expected = {"case1": [(0, 0), (1, 0), (2, 0)],
                "case2": [(0, 0), (1, 0), (2, 1), (3, 2), (4, 2)]}[which]
    assert asim.pairs == expected
    joints = [asim.joint(*p) for p in asim.pairs]
    # few pairs: "auto" is constraint generation (issue 21 item 6), and a
    # named backend keeps the monolithic problem of that backend
    auto = cp.certify(joints, lam=1.0)
    mono = cp.certify(joints, lam=1.0, method="monolithic")
    named = cp.certify(joints, lam=1.0, backend="picos")
    assert named.bound == mono.bound and named.backend == "picos"
    cg = cp.certify(joints, lam=1.0, method="constraint_generation")
    assert auto.bound == cg.bound and auto.backend == "cvxpy"
    assert "constraint generation" in auto.status
    assert cg.verify().ok
    independent_check(cg)
    # both paths balance the joint state the same way (Case 1: factors up
    # to 32, Case 2: up to 8) and solve the same problem there: the same
    # objective and bound (measured: objective 8.6e-9 / 8.5e-10, bound
    # 1.0e-7 / 1.7e-6 apart; before constraint generation balanced,
    # objective 7.9e-5 / 3.6e-5 and bound 4.2e-5 / 9.4e-5 above)
    assert mono.balance is not None
    assert np.array_equal(cg.balance, mono.balance)
    assert abs(objective(cg) - objective(mono)) <= \
        OBJECTIVE_RTOL * objective(mono)
    assert cg.bound == pytest.approx(mono.bound, rel=OBJECTIVE_RTOL)
    # the problem as stated (unbalanced) is the less accurate solve: the
    # balanced ones are never worse in objective
    cp.set_defaults("certificate", balance_min_spread=math.inf)
    try:
        stated = cp.certify(joints, lam=1.0, method="monolithic")
    finally:
        cp.reset_defaults()
    assert stated.balance is None
    assert objective(mono) <= objective(stated) * (1 + 1e-9)
    assert objective(cg) <= objective(stated) * (1 + 1e-9)


def test_a_direct_call_returns_a_proven_certificate():
    """`certify_constraint_generation` called directly (it is public)
    proves before it returns, as `certify` does (issue 19: no proof, no
    certificate); its bound is the proven precision, not the float
    estimate.  Before, only the calls through `certify` were proven."""
    _, joints = strips_system(10, 4, seed=3)
    cert = certify_constraint_generation(joints, lam=0.1)
    assert cert.proof_cache is not None and cert.proof_cache.ok
    assert cert.repair is not None
    assert cert.bound == cert.precision(0.0, cert.ubar_sup, cert.x2_sup)
    est = cert.precision_estimate(0.0, cert.ubar_sup, cert.x2_sup)
    assert est <= cert.bound <= est * (1 + 1e-8)
    assert list(cert.search) == [(0.1, cert.bound)]
    independent_check(cert)


def _in_units(J, s1):
    """J in the units x~ -> diag(s1) x~ (the joint state omega = [x~; x_2]
    rescaled by S = blkdiag(diag(s1), I)): S A' S^-1, S B1, S B2,
    C' S^-1, Ebar blkdiag(S^-1, 1); without a disturbance (c_bound = 0),
    whose ball is stated in the user's units, the same problem."""
    s = np.concatenate([s1, np.ones(J.m)])
    return replace(J, A_prime=J.A_prime * s[:, None] / s[None, :],
                   B1=J.B1 * s[:, None], B2=J.B2 * s[:, None],
                   C_prime=J.C_prime / s[None, :],
                   Ebar=J.Ebar / np.append(s, 1.0)[None, :], c_bound=0.0)


def test_badly_scaled_many_pairs_balance_and_prove():
    """Issue 23, item 5: 60 pairs (certify's "auto" takes constraint
    generation) with x~ in units spread by 1e6 certify with the bound of
    the well-scaled units (measured: 3.7e-6 apart), the balancing
    recorded, and a proof on the given joint systems.  Before, the rounds
    ran on the data as stated: bound 4e5 times too large."""
    _, joints = strips_system(60, 4, seed=4, spread=0.05)
    base = [_in_units(J, np.ones(J.n)) for J in joints]
    ref = cp.certify(base, lam=0.1)
    scaled = [_in_units(J, np.array([1.0, 1e3, 1e6, 1.0])) for J in joints]
    cert, info = certify_constraint_generation(scaled, lam=0.1,
                                               return_info=True)
    via = cp.certify(scaled, lam=0.1)                  # auto: 60 pairs
    assert "constraint generation" in via.status
    assert via.bound == cert.bound
    assert cert.balance is not None and info["fallbacks"] == 0
    assert np.ptp(np.log2(cert.balance)) >= 19         # it balanced 1e6
    assert cert.prove().ok
    assert cert.bound == pytest.approx(ref.bound, rel=OBJECTIVE_RTOL)
    independent_check_of(cert, scaled)
