"""block_sdp on the masters that used to make constraint generation fall
back to Clarabel (issue 23, item 2): the grid instance of the benchmark
family whose master stalled (the Schur complement lost definiteness to
rounding), the shifted factorisation of the Schur complement, and the
proven infeasibility verdict (a Farkas certificate checked with rigorous
rounding bounds, never the iterate's word)."""

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.certification import block_sdp_factor
from ctrl_pwa.certification.block_sdp import CongruenceSDP
from ctrl_pwa.certification.block_sdp_factor import regularised_factor
from ctrl_pwa.certification.block_sdp_farkas import (farkas_candidate,
                                                     prove_infeasible)
from ctrl_pwa.certification.constraint_generation import \
    certify_constraint_generation
from family_modes import common_lyapunov_margin, family_instance

LAM = 0.1


def test_grid_master_that_stalled_certifies_without_fallback():
    # bench_scale --family, grid c1, seed 17 at 200x12: before the shifted
    # factorisation its first master stalled at 25 iterations (relative gap
    # 1.9e-5, just above accept) and all 4 rounds ran on Clarabel
    # (info["fallbacks"] == 4).  No smaller instance of the family that
    # stalls was found (grid 60x8, cond 1 seeds 0-14 and cond 30 seeds 0-9:
    # no fallback), so this is the smallest kept.
    con, absys, _ = family_instance("grid", 200, 12, 17, 1.0)
    asim = cp.ApproximateSimulation(con, absys)
    joints = [asim.joint(*p) for p in asim.pairs]
    # feasible by construction (the generator's sufficient condition, in
    # numpy, without the certifier)
    assert common_lyapunov_margin(joints, LAM)[1] < 0
    cert, info = certify_constraint_generation(joints, LAM,
                                               return_info=True)
    assert info["fallbacks"] == 0 and "block_sdp" in cert.status
    assert cert.prove().ok


def test_shifted_factor_solves_the_unshifted_system_after_refinement():
    # a Schur complement made indefinite by rounding: the direction of a
    # small eigenvalue is lost below eps; the shifted Cholesky factor plus
    # one refinement step against the true H recovers H x = b to the
    # accuracy of a backward-stable solve
    rng = np.random.default_rng(0)
    Q = np.linalg.qr(rng.normal(size=(30, 30)))[0]
    w = np.logspace(0, -12, 30)
    w[-1] = -1e-13
    H = (Q * w) @ Q.T
    H = 0.5 * (H + H.T)
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(H)
    f = regularised_factor(H, (np.arange(30), []))
    assert f.kind == "cho" and 0 < f.shift <= max(block_sdp_factor._SHIFTS)
    x = Q[:, 0] + Q[:, 1]             # in the well-conditioned part
    b = H @ x
    z = f.solve(b)
    z = z + f.solve(b - H @ z)
    assert np.linalg.norm(H @ z - b) < 1e-10 * np.linalg.norm(b)


def _unstable_master(eps=0.0):
    """(L1) M - I >= 0 and (L3) -(A'M + MA + lam M) - mg I >= 0 for
    A = diag(1, -1), which has no solution: e1'(A'M + MA)e1 = 2 M_11 > 0.
    Returns the problem and the multipliers of the ray e1 e1' (plus eps
    e2 e2')."""
    A = np.diag([1.0, -1.0])
    sdp = CongruenceSDP(N=2, nloc=0)
    sdp.add_cong(np.eye(2)[None], [1.0], np.eye(2)[None])
    sdp.add_lyap(-np.eye(2)[None], (A + 0.5 * LAM * np.eye(2))[None],
                 (1e-3 * np.eye(2))[None])
    X = np.diag([1.0, eps])[None]
    return sdp, [np.zeros((1, 2, 2)), X]


def test_farkas_certificate_of_an_infeasible_master_is_proven():
    sdp, Xs = _unstable_master()
    v = prove_infeasible(sdp, Xs)
    # b = <G, X> = mg, computed independently
    assert v.ok and v.b == pytest.approx(1e-3)


def test_farkas_verdict_from_the_iterate_of_a_diverging_solve():
    # A = diag(1, 0.5) + a coupling: every direction of M violates (L3),
    # the ray has R < 0 strictly, and the normalised dual iterate of the
    # diverging solve is proven.  (With a ray of lower rank, as
    # A = diag(1, -1) above, the interior iterate's R is slightly positive
    # along the ray's null space and nothing is proven: the case of the
    # benchmark's infeasible masters, which fall back to Clarabel.)
    A = np.array([[1.0, 0.3], [0.0, 0.5]])
    sdp = CongruenceSDP(N=2, nloc=0)
    sdp.add_cong(np.eye(2)[None], [1.0], np.eye(2)[None])
    sdp.add_lyap(-np.eye(2)[None], (A + 0.5 * LAM * np.eye(2))[None],
                 (1e-3 * np.eye(2))[None])
    res = sdp.solve(sdp.trace_objective())
    assert res.status not in ("solved", "inaccurate")
    v = prove_infeasible(sdp, farkas_candidate(sdp, sdp.last_iterate[2]))
    assert v.ok, v
    # independently: for a real eigenvector v of A (A v = a v, a > 0),
    # v'(A'M + MA + lam M)v = (2a + lam) v'Mv >= 0 for every M >= 0, so
    # (L3) <= -mg I cannot hold: the eigenvalues, in numpy
    ev = np.linalg.eigvals(A)
    assert np.all(np.isreal(ev)) and ev.real.min() > 0


def test_farkas_refuses_a_ray_with_a_positive_residual():
    # X = diag(1, 1e-14): R = diag(-(2 + lam), (2 - lam) 1e-14) has a
    # positive eigenvalue; M -> infinity along e2 would make <M, R>
    # unbounded, so nothing is proven however small it is
    sdp, Xs = _unstable_master(eps=1e-14)
    v = prove_infeasible(sdp, Xs)
    assert not v.ok and "-R" in v.reason


def test_farkas_never_proves_a_feasible_problem():
    # A stable: M = I satisfies both blocks; every multiplier is refused
    A = np.diag([-1.0, -2.0])
    sdp = CongruenceSDP(N=2, nloc=0)
    sdp.add_cong(np.eye(2)[None], [1.0], np.eye(2)[None])
    sdp.add_lyap(-np.eye(2)[None], (A + 0.5 * LAM * np.eye(2))[None],
                 (1e-3 * np.eye(2))[None])
    rng = np.random.default_rng(1)
    for _ in range(20):
        Z = rng.normal(size=(2, 2))
        Xs = [np.zeros((1, 2, 2)), (Z @ Z.T)[None]]
        Xs[1] = np.triu(Xs[1]) + np.triu(Xs[1], 1).swapaxes(1, 2)
        assert not prove_infeasible(sdp, Xs).ok
    res = sdp.solve(sdp.trace_objective())
    assert res.status == "solved"


def test_farkas_needs_the_premise_m_nonnegative():
    # without the (L1) block nothing bounds M below: no proof
    A = np.diag([1.0, -1.0])
    sdp = CongruenceSDP(N=2, nloc=0)
    sdp.add_lyap(-np.eye(2)[None], (A + 0.5 * LAM * np.eye(2))[None],
                 (1e-3 * np.eye(2))[None])
    v = prove_infeasible(sdp, [np.diag([1.0, 0.0])[None]])
    assert not v.ok and "M >= 0" in v.reason
