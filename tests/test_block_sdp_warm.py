"""Warm starts of the interior-point master across lambdas (issue 21 item
6): the warm-started SDP against the cold-started one and against cvxpy
+ Clarabel; the constraint-generation loop with a shared warm store
against the loop without, each certificate checked independently
(`independent_check`: the LMIs and the bound recomputed in numpy) and
proven."""

import numpy as np
import pytest

from ctrl_pwa.certification.block_sdp import CongruenceSDP
from ctrl_pwa.certification.constraint_generation import (
    certify_constraint_generation)
from checks import certify_objective as objective
from test_constraint_generation import (strips_system, independent_check,
                                        OBJECTIVE_RTOL)

#: Agreement of two interior-point optima of the same SDP, relative (both
#: stop at a relative gap of about 1e-7, block_sdp.tol).
SDP_RTOL = 1e-5


def _lyapunov_sdp(As, B, lam):
    """min t + 1e-3 tr(M) s.t. M >= I, A_j'M + MA_j + lam M <= 0 and
    t I >= B'MB."""
    N, q = B.shape
    sdp = CongruenceSDP(N, nloc=1)
    sdp.add_cong(np.eye(N)[None], [1.0], np.eye(N)[None])
    L = np.repeat(-np.eye(N)[None], len(As), 0)
    R = np.array([A + 0.5 * lam * np.eye(N) for A in As])
    sdp.add_lyap(L, R, np.zeros((len(As), N, N)))
    sdp.add_cong(B[None], [-1.0], np.zeros((1, q, q)), idx=[[0]],
                 F=np.eye(q)[None, None])
    c = sdp.trace_objective(1e-3)
    c[sdp.nM] = 1.0
    return sdp, c


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_warm_start_finds_the_cold_optimum(seed):
    import cvxpy as cvx
    rng = np.random.default_rng(seed)
    N, q = 4, 2
    As = [rng.normal(size=(N, N)) - 3.0 * np.eye(N) for _ in range(4)]
    B = rng.normal(size=(N, q))
    sdp0, c0 = _lyapunov_sdp(As, B, 1.0)
    assert sdp0.solve(c0).status == "solved"
    start = sdp0.last_iterate
    for lam in (0.9, 1.1):
        cold_sdp, c = _lyapunov_sdp(As, B, lam)
        cold = cold_sdp.solve(c)
        warm_sdp, _ = _lyapunov_sdp(As, B, lam)
        warm = warm_sdp.solve(c, start=start)
        assert cold.status == warm.status == "solved"
        assert warm.iterations < cold.iterations
        assert float(c @ warm.y) == pytest.approx(float(c @ cold.y),
                                                  rel=SDP_RTOL)
        # and the optimum itself, by cvxpy + Clarabel
        M = cvx.Variable((N, N), symmetric=True)
        t = cvx.Variable()
        cons = [M >> np.eye(N), t * np.eye(q) - B.T @ M @ B >> 0]
        cons += [-(A.T @ M + M @ A + lam * M) >> 0 for A in As]
        prob = cvx.Problem(cvx.Minimize(t + 1e-3 * cvx.trace(M)), cons)
        prob.solve(solver="CLARABEL")
        assert float(c @ warm.y) == pytest.approx(prob.value, rel=SDP_RTOL)
        Mv = warm.M
        assert np.linalg.eigvalsh(Mv - np.eye(N)).min() > -1e-7
        for A in As:
            assert np.linalg.eigvalsh(A.T @ Mv + Mv @ A + lam * Mv).max() \
                < 1e-7


def test_a_start_of_another_shape_is_ignored():
    rng = np.random.default_rng(4)
    N, q = 3, 1
    As = [rng.normal(size=(N, N)) - 3.0 * np.eye(N) for _ in range(2)]
    B = rng.normal(size=(N, q))
    small, c = _lyapunov_sdp(As[:1], B, 1.0)
    small.solve(c)
    big, c = _lyapunov_sdp(As, B, 1.0)
    ref, _ = _lyapunov_sdp(As, B, 1.0)
    a, b = big.solve(c, start=small.last_iterate), ref.solve(c)
    assert a.iterations == b.iterations and np.array_equal(a.y, b.y)


def test_loop_with_warm_store_equals_loop_without():
    asim, joints = strips_system(12, 4, seed=5)
    store = {}
    for lam in (0.1, 0.11, 0.09):
        a = certify_constraint_generation(joints, lam=lam, warm_start=store)
        b = certify_constraint_generation(joints, lam=lam)
        for cert in (a, b):
            assert cert.verify().ok and cert.prove().ok
            independent_check(cert)
        assert objective(a) == pytest.approx(objective(b),
                                             rel=OBJECTIVE_RTOL)
    assert store            # the masters' iterates were kept
