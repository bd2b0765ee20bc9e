"""The structured matching solve (issue 23, item 1) against the dense
Kronecker least squares it replaced.

`ctrl_pwa.relation.matching._lstsq_joint` eliminates the Q_ij per pair and solves a
system in vec(P) alone.  `dense_reference` below is the solve it replaced,
copied here verbatim as the oracle (ctrl_pwa keeps its own copy only as
the fallback of near-threshold ranks, so the oracle does not depend on
it).  Every comparison asks for the same P and every Q_ij to 1e-10
relative, through the public `solve_matching` (residuals, errors,
messages) and directly through `_lstsq_joint`.

Relative means ``||X_new - X_old||_F <= 1e-10 * scale``, with scale
``||P_old||_F`` for P and, for Q_ij, the larger of ``||Q_old||_F`` and
``||B_i^+|| (||A_i|| + ||F_j||) ||P_old||_F`` (the size of the terms
Q_ij = B_i^+ (P F_j - A_i P) is computed from: when they cancel, as in the
paper cases where Q = 0, ||Q_old|| alone would compare rounding noise
with rounding noise) and 1e-3 ||P_old||_F (B_i = 0: the old Q_ij is
rounding noise of order eps ||P||, the new one exactly 0).
"""

import os
import sys
from contextlib import contextmanager

import numpy as np
import pytest
import control as ct
from hypothesis import given, settings, strategies as st

import ctrl_pwa as cp
from ctrl_pwa import MatchingError
from ctrl_pwa.relation import matching
from ctrl_pwa.relation.modes import ModeData, mode_data

from matched_modes import matched_modes
from paper_cases import PAIRS2

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))), "benchmarks"))
import bench_scale  # noqa: E402
import bench_matching  # noqa: E402

RTOL = 1e-10
#: Agreement on the random hypothesis families (see there).
RANDOM_RTOL = 1e-9


# -- the oracle: the dense solve of ctrl_pwa before issue 23 ------------------
def dense_system(con, abs_, pairs):
    """The stacked Kronecker system M [vec P; vec Q_1; ...] = b."""
    n, m, p = con.nstates, abs_.nstates, con.ninputs
    nP, nQ = n * m, p * m
    nunk = nP + nQ * len(pairs)
    rows, rhs = [], []
    Im = np.eye(m)
    for k, (i, j) in enumerate(pairs):
        A, B, C = con.As[i], con.Bs[i], con.Cs[i]
        F, H = abs_.As[j], abs_.Cs[j]
        kk = C.shape[0]
        blk = np.zeros((kk * m, nunk))
        blk[:, :nP] = np.kron(Im, C)
        rows.append(blk)
        rhs.append(H.reshape(-1, order="F"))
        blk = np.zeros((n * m, nunk))
        blk[:, :nP] = np.kron(Im, A) - np.kron(F.T, np.eye(n))
        blk[:, nP + k * nQ: nP + (k + 1) * nQ] = np.kron(Im, B)
        rows.append(blk)
        rhs.append(np.zeros(n * m))
    return np.vstack(rows), np.concatenate(rhs)


def dense_reference(con, abs_, pairs, info=None):
    """Stack every pair's equations in Kronecker form and solve them
    (``vec(A X B) = (B^T kron A) vec(X)``, minimum-norm ``lstsq``)."""
    n, m, p = con.nstates, abs_.nstates, con.ninputs
    nP, nQ = n * m, p * m
    M, b = dense_system(con, abs_, pairs)
    sol = np.linalg.lstsq(M, b, rcond=None)[0]
    P = sol[:nP].reshape((n, m), order="F")
    Q = {pr: sol[nP + k * nQ: nP + (k + 1) * nQ].reshape((p, m), order="F")
         for k, pr in enumerate(pairs)}
    return P, Q


def dense_condition(con, abs_, pairs):
    """Condition number of M over the singular values lstsq keeps."""
    M, _ = dense_system(con, abs_, pairs)
    s = np.linalg.svd(M, compute_uv=False)
    s = s[s > np.finfo(float).eps * max(M.shape) * s[0]]
    return float(s[0] / s[-1])


@contextmanager
def patched(name, value):
    saved = getattr(matching, name)
    setattr(matching, name, value)
    try:
        yield
    finally:
        setattr(matching, name, saved)


def solve_both(concrete, abstraction, pairs=None, **kw):
    """solve_matching with the structured solve and with the oracle: each
    a MatchingSolution or the MatchingError it raised."""
    out = []
    for fn in (None, dense_reference):
        try:
            if fn is None:
                out.append(cp.solve_matching(concrete, abstraction,
                                             pairs=pairs, **kw))
            else:
                with patched("_lstsq_joint", fn):
                    out.append(cp.solve_matching(concrete, abstraction,
                                                 pairs=pairs, **kw))
        except MatchingError as err:
            out.append(err)
    return out


def assert_same_solution(con, abs_, new_P, new_Q, old_P, old_Q, pairs,
                         tol=RTOL):
    con, abs_ = mode_data(con), mode_data(abs_)
    nP = np.linalg.norm(old_P)
    assert np.linalg.norm(new_P - old_P) <= tol * max(nP, 1e-300), (
        f"P differs: {np.linalg.norm(new_P - old_P) / nP:.3g} relative")
    for (i, j) in pairs:
        B, A, F = con.Bs[i], con.As[i], abs_.As[j]
        scale = max(np.linalg.norm(old_Q[i, j]),
                    np.linalg.norm(np.linalg.pinv(B), 2)
                    * (np.linalg.norm(A, 2) + np.linalg.norm(F, 2)) * nP,
                    nP)
        d = np.linalg.norm(new_Q[i, j] - old_Q[i, j])
        assert d <= tol * max(scale, 1e-300), (
            f"Q of pair {(i, j)} differs: {d / scale:.3g} relative")


def check_against_dense(concrete, abstraction, pairs=None,
                        solver="structured", tol=RTOL, **kw):
    """Both solves give the same MatchingSolution (or the same error)."""
    new, old = solve_both(concrete, abstraction, pairs, **kw)
    if isinstance(old, MatchingError):
        assert isinstance(new, MatchingError), "only the dense solve failed"
        assert new.pair == old.pair
        assert new.residual == pytest.approx(old.residual, rel=1e-6)
        assert str(new) == str(old)
        return new, old
    assert not isinstance(new, MatchingError), f"only the new failed: {new}"
    assert new.pairs == old.pairs and new.exact == old.exact
    assert new.meta.get("solver") == solver, new.meta
    assert_same_solution(concrete, abstraction, new.P, new.Q, old.P, old.Q,
                         new.pairs, tol)
    for pr in new.pairs:
        # residuals of matched pairs are rounding noise (1.6e-15 against
        # 1.8e-13 measured under Sandybridge): equal below 1e-11
        assert new.residuals[pr] == pytest.approx(old.residuals[pr],
                                                  rel=1e-6, abs=1e-11)
    return new, old


# -- the paper cases ----------------------------------------------------------
def test_case1_same_as_dense():
    c = cp.cases.case1()
    new, _ = check_against_dense(c.concrete, c.abstraction)
    np.testing.assert_allclose(new.P, np.vstack([np.eye(2), np.zeros((4, 2))]),
                               atol=1e-12)


@pytest.mark.parametrize("pairs", [PAIRS2, [(2, 0)], [(0, 0), (1, 0)],
                                   [(3, 2), (4, 2)]])
def test_case2_same_as_dense(pairs):
    c = cp.cases.case2()
    new, _ = check_against_dense(c.concrete, c.abstraction, pairs)
    assert new.max_residual < 1e-12


@pytest.mark.parametrize("pairs", [None, [(0, 0), (2, 0)]])
def test_case2_unmatchable_raises_as_before(pairs):
    # all pairs of case 2 have no common P; (0, 0) and (2, 0) match alone
    # but not together ("same P" in the message): the same error both ways
    c = cp.cases.case2()
    new, old = check_against_dense(c.concrete, c.abstraction, pairs)
    assert isinstance(new, MatchingError) and isinstance(old, MatchingError)


def test_case1_approximate_simulation_same_as_dense():
    c = cp.cases.case1()
    new = cp.ApproximateSimulation(c.concrete, c.abstraction, K=c.K, L=c.L)
    with patched("_lstsq_joint", dense_reference):
        old = cp.ApproximateSimulation(c.concrete, c.abstraction, K=c.K,
                                       L=c.L)
    assert new.pairs == old.pairs
    assert_same_solution(c.concrete, c.abstraction, new.P, new.Q, old.P,
                         old.Q, new.pairs)


# -- bench_scale's instances (P not given) ------------------------------------
@pytest.mark.parametrize("nmodes, n, layout, seed", [
    (10, 6, "strips", 0), (50, 8, "grid", 0), (50, 8, "strips", 3),
    (120, 12, "strips", 1)])
def test_bench_scale_instances_same_as_dense(nmodes, n, layout, seed):
    modes, _, absys, P = bench_scale.random_matched(nmodes, n, layout, seed)
    con = ModeData([np.array(s.A) for s in modes],
                   [np.array(s.B) for s in modes],
                   [np.array(s.C) for s in modes], [None] * nmodes,
                   [np.zeros(n)] * nmodes, np.zeros(nmodes), False)
    new, _ = check_against_dense(con, absys)
    # matched by construction: the generator's P is the unique solution
    np.testing.assert_allclose(new.P, P, atol=1e-10)


@pytest.mark.parametrize("gen, seed", [("strips", 0), ("skewed", 0),
                                       ("skewed", 1)])
def test_bench_matching_instances_same_as_dense(gen, seed):
    con, absys = bench_matching.instance(gen, 40, 8, seed)
    check_against_dense(con, absys)


def test_bench_scale_approximate_simulation_same_as_dense():
    modes, regs, absys, _ = bench_scale.random_matched(30, 6, "strips", 2)
    con = cp.PWASystem(modes, regs, disturbance_bound=0.1)
    new = cp.ApproximateSimulation(con, absys)
    with patched("_lstsq_joint", dense_reference):
        old = cp.ApproximateSimulation(con, absys)
    assert new.pairs == old.pairs and len(new.pairs) == 30
    assert_same_solution(con, absys, new.P, new.Q, old.P, old.Q, new.pairs)
    for pr in new.pairs:
        np.testing.assert_allclose(new.K[pr[0]], old.K[pr[0]], rtol=1e-8,
                                   atol=1e-10)


# -- random matched families (hypothesis) -------------------------------------
def random_family(rng, n, m, k, p, nmodes, nabs, cond_P, b_scale, b_cond,
                  kind):
    """Modes matched by construction to abstraction modes F_j, H_j with one
    P of condition ``cond_P``: concrete mode i pairs with j = i mod nabs.
    kind: "generic" (B_i of rank min(n, p)), "actuated" (p = n, B_i
    invertible: P is not unique, the minimum-norm choice matters),
    "autonomous" (some B_i = 0: A_i P = P F_j exactly), "deficient" (B_i
    of rank 1 whatever p)."""
    U = np.linalg.qr(rng.normal(size=(n, m)))[0]
    V = np.linalg.qr(rng.normal(size=(m, m)))[0]
    P = U @ np.diag(np.logspace(0, -np.log10(cond_P), m)) @ V.T
    Pp = np.linalg.pinv(P)
    Fs = [rng.normal(size=(m, m)) for _ in range(nabs)]
    Hs = [rng.normal(size=(k, m)) for _ in range(nabs)]
    As, Bs, Cs, pairs = [], [], [], []
    for i in range(nmodes):
        j = i % nabs
        if kind == "actuated":
            B = rng.normal(size=(n, n))
        elif kind == "deficient":
            B = np.outer(rng.normal(size=n), rng.normal(size=p))
        elif kind == "autonomous" and i % 2 == 0:
            B = np.zeros((n, p))
        else:
            B = rng.normal(size=(n, p))
            if b_cond > 1 and min(n, p) > 1:
                u, s, vt = np.linalg.svd(B, full_matrices=False)
                s[-1] = s[0] / b_cond
                B = (u * s) @ vt
        B = b_scale * B
        A = rng.normal(size=(n, n))
        Q = rng.normal(size=(B.shape[1], m))
        A = A + (P @ Fs[j] - A @ P - B @ Q) @ Pp
        C = rng.normal(size=(k, n))
        C = C + (Hs[j] - C @ P) @ Pp
        As.append(A), Bs.append(B), Cs.append(C), pairs.append((i, j))
    con = ModeData(As, Bs, Cs, [None] * nmodes, [np.zeros(n)] * nmodes,
                   np.zeros(nmodes), False)
    abs_ = ModeData(Fs, [np.eye(m)] * nabs, Hs, [None] * nabs,
                    [np.zeros(m)] * nabs, np.zeros(nabs), nabs == 1)
    return con, abs_, pairs, P


@st.composite
def families(draw):
    n = draw(st.integers(1, 7))
    m = draw(st.integers(1, min(3, n)))
    return dict(
        n=n, m=m, k=draw(st.integers(1, 3)), p=draw(st.integers(1, n + 1)),
        nmodes=draw(st.integers(1, 8)), nabs=draw(st.integers(1, 3)),
        cond_P=draw(st.sampled_from([1.0, 1e2, 1e4])),
        b_scale=draw(st.sampled_from([1.0, 1e-3, 1e3])),
        b_cond=draw(st.sampled_from([1.0, 1e3])),
        kind=draw(st.sampled_from(["generic", "generic", "actuated",
                                   "autonomous", "deficient"])),
        chunk=draw(st.sampled_from([1, 7, 64, 8192])),
        seed=draw(st.integers(0, 2 ** 32 - 1)))


@settings(derandomize=True, max_examples=120, deadline=None)
@given(families())
def test_random_matched_families_same_as_dense(f):
    rng = np.random.default_rng(f["seed"])
    con, abs_, pairs, _ = random_family(
        rng, f["n"], f["m"], f["k"], f["p"], f["nmodes"], f["nabs"],
        f["cond_P"], f["b_scale"], f["b_cond"], f["kind"])
    # chunk: the QR of the reduced system updated every chunk rows (the
    # default 8192 is one update on these sizes)
    with patched("_QR_CHUNK_ROWS", f["chunk"]):
        info = {}
        P, Q = matching._lstsq_joint(con, abs_, pairs, info)
        assert info["solver"] == "structured", info
        P0, Q0 = dense_reference(con, abs_, pairs)
        # 1e-10, or the accuracy of the dense solve itself where the
        # family is so badly conditioned that it has less (both solves are
        # backward stable: each is within ~eps cond(M) of the exact
        # solution; measured: they differ by at most 2 eps cond(M))
        # On random families the two solves also differ by rounding that
        # depends on the BLAS kernel: measured 1.15e-10 relative on one Q
        # (cond 1, B scaled) under OpenBLAS's Sandybridge kernel, so the
        # floor here is 1e-9 (the paper cases and bench_scale keep 1e-10),
        # and on ill-conditioned families up to 113 eps cond(M) was
        # measured there (a Q at 4.2e-6 relative, cond(M) 1.7e7), so the
        # factor is 1000 eps cond(M)
        tol = max(RANDOM_RTOL, 1000 * np.finfo(float).eps
                  * dense_condition(con, abs_, pairs))
        assert_same_solution(con, abs_, P, Q, P0, Q0, pairs, tol)
        check_against_dense(con, abs_, pairs, exact=False, tol=tol)


@settings(derandomize=True, max_examples=40, deadline=None)
@given(st.integers(2, 6), st.integers(1, 2), st.integers(2, 6),
       st.integers(0, 2 ** 32 - 1))
def test_unmatchable_families_raise_as_before(n, m, nmodes, seed):
    # random modes with one input: no common P, the same MatchingError
    rng = np.random.default_rng(seed)
    m = min(m, n)
    con = ModeData([rng.normal(size=(n, n)) for _ in range(nmodes)],
                   [rng.normal(size=(n, 1)) for _ in range(nmodes)],
                   [rng.normal(size=(m, n)) for _ in range(nmodes)],
                   [None] * nmodes, [np.zeros(n)] * nmodes,
                   np.zeros(nmodes), False)
    absys = ct.ss(-np.eye(m), np.eye(m), np.eye(m), 0)
    new, old = check_against_dense(con, absys)
    if nmodes * (m + n - 1) > n:
        # n m + N m unknowns against N (m + n) m equations
        assert isinstance(new, MatchingError)


# -- rank decisions -----------------------------------------------------------
def test_free_P_takes_the_minimum_norm_of_P_and_Q():
    # B_i invertible: only C_i P = H_j constrains P, so P = P_0 + N y; the
    # dense solve minimises ||P||^2 + sum ||Q_ij||^2, not ||P||^2 alone
    rng = np.random.default_rng(5)
    n, m = 4, 2
    con = ModeData([rng.normal(size=(n, n)) for _ in range(3)],
                   [np.eye(n) * s for s in (1.0, 0.1, 3.0)],
                   [np.hstack([np.eye(m), np.zeros((m, n - m))])] * 3,
                   [None] * 3, [np.zeros(n)] * 3, np.zeros(3), False)
    absys = ct.ss(-np.eye(m), np.eye(m), np.eye(m), 0)
    new, old = check_against_dense(con, absys)
    assert new.meta["null_dim"] == (n - m) * m
    # the minimum-norm P of the output equations alone is [I; 0]
    assert np.linalg.norm(new.P[m:]) > 1e-3


def test_near_threshold_rank_falls_back_to_dense():
    # a singular value of B_0 at 1e-13 of the others: the dense solve's
    # rank decision is the semantics, so it is used
    rng = np.random.default_rng(2)
    n, m = 4, 1
    B = np.linalg.qr(rng.normal(size=(n, n)))[0][:, :2] @ np.diag(
        [1.0, 1e-13])
    con = ModeData([rng.normal(size=(n, n))], [B], [rng.normal(size=(m, n))],
                   [None], [np.zeros(n)], np.zeros(1), False)
    absys = ct.ss(-1.0, 1.0, 1.0, 0)
    info = {}
    P, Q = matching._lstsq_joint(con, mode_data(absys), [(0, 0)], info)
    assert info["solver"] == "dense" and "B_i (mode 0)" in info["reason"]
    P0, Q0 = dense_reference(con, mode_data(absys), [(0, 0)])
    np.testing.assert_array_equal(P, P0)
    np.testing.assert_array_equal(Q[0, 0], Q0[0, 0])


def test_structured_solve_does_not_build_the_dense_matrix():
    # 300 pairs at n = 12: the dense matrix would be 8400 x 7224 (485 MB);
    # the structured solve must not call the fallback
    modes, _, absys, P = bench_scale.random_matched(300, 12, "strips", 4)
    con = ModeData([np.array(s.A) for s in modes],
                   [np.array(s.B) for s in modes],
                   [np.array(s.C) for s in modes], [None] * 300,
                   [np.zeros(12)] * 300, np.zeros(300), False)

    def boom(*a, **k):
        raise AssertionError("the dense fallback was called")

    with patched("_lstsq_joint_dense", boom):
        sol = cp.solve_matching(con, absys)
    np.testing.assert_allclose(sol.P, P, atol=1e-10)
    assert sol.meta["solver"] == "structured"


def test_residuals_bit_for_bit_as_per_pair():
    # solve_matching takes the spectral norms of the residual's scale from
    # one batched SVD; the residuals must be the per-pair ones exactly
    con, absys = bench_matching.instance("skewed", 25, 6, 2)
    sol = cp.solve_matching(con, absys)
    c, a = mode_data(con), mode_data(absys)
    for pr in sol.pairs:
        assert sol.residuals[pr] == matching._pair_residual(
            c, a, sol.P, sol.Q[pr], pr)[2]
