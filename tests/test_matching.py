"""Tests of ctrl_pwa.relation.matching: paper eq. (9), D3."""

import numpy as np
import pytest
import control as ct

from ctrl_pwa import (DimensionError, MatchingError, ModelError, PWASystem,
                      Polyhedron, matching_residual, solve_matching)

from paper_cases import I2, Z2, PAIRS2, case1, case2


def test_case1_recovers_paper_P_and_Q():
    c = case1()
    sol = solve_matching(c.concrete, c.abstraction)
    assert sol.pairs == [(0, 0), (1, 0), (2, 0)]
    np.testing.assert_allclose(sol.P, np.vstack([I2, Z2, Z2]), atol=1e-10)
    for pr in sol.pairs:
        np.testing.assert_allclose(sol.Q[pr], Z2, atol=1e-10)
        assert sol.residuals[pr] < 1e-12
    assert sol.exact


def test_case2_recovers_paper_P_and_Q_on_matched_pairs():
    c = case2()
    sol = solve_matching(c.concrete, c.abstraction, pairs=PAIRS2)
    assert sol.pairs == PAIRS2
    np.testing.assert_allclose(sol.P, np.vstack([I2, Z2]), atol=1e-10)
    for pr in PAIRS2:
        np.testing.assert_allclose(sol.Q[pr], Z2, atol=1e-10)
    assert sol.max_residual < 1e-12


def test_case2_fixed_paper_P_gives_zero_Q():
    c = case2()
    sol = solve_matching(c.concrete, c.abstraction, P=c.P, pairs=PAIRS2)
    np.testing.assert_array_equal(sol.P, c.P)
    for pr in PAIRS2:
        np.testing.assert_allclose(sol.Q[pr], Z2, atol=1e-12)


def test_all_pairs_of_case2_have_no_common_P():
    c = case2()
    with pytest.raises(MatchingError) as info:
        solve_matching(c.concrete, c.abstraction)      # default: all pairs
    err = info.value
    assert err.pair is not None and err.pair not in PAIRS2
    assert err.residual > 1e-3
    i, j = err.pair
    msg = str(err)
    assert f"{err.pair}" in msg and f"({i + 1}, {j + 1})" in msg
    assert "paper numbering" in msg and "pass P" in msg


def test_two_modes_needing_different_P():
    # concrete modes 0 (eta = 1) and 2 (eta = 2) against abstraction mode 0
    # (eta = 1): each pair is matchable alone (mode 2 with P2 = -I/2), but
    # not with one P.
    c = case2()
    alone = solve_matching(c.concrete, c.abstraction, pairs=[(2, 0)])
    np.testing.assert_allclose(alone.P, np.vstack([I2, -0.5 * I2]),
                               atol=1e-10)
    with pytest.raises(MatchingError) as info:
        solve_matching(c.concrete, c.abstraction, pairs=[(0, 0), (2, 0)])
    assert info.value.pair in [(0, 0), (2, 0)]
    assert info.value.residual > 1e-3
    assert "same P" in str(info.value)


def test_output_equation_impossible():
    # C P has two equal rows, so C P = I_2 is impossible.
    conc = ct.ss(np.zeros((2, 2)), np.eye(2), [[1, 0], [1, 0]], 0)
    absys = ct.ss(Z2, I2, I2, Z2)
    with pytest.raises(MatchingError) as info:
        solve_matching(conc, absys)
    assert info.value.pair == (0, 0)
    assert info.value.residual > 0.1
    assert "C_i P = H_j" in str(info.value)
    assert "(0, 0)" in str(info.value)


def test_exact_false_returns_least_squares_with_residuals():
    c = case2()
    sol = solve_matching(c.concrete, c.abstraction, P=c.P,
                         pairs=[(0, 0), (0, 1), (3, 1)], exact=False)
    assert not sol.exact
    assert sol.residuals[(0, 0)] < 1e-12
    assert sol.residuals[(0, 1)] > 0.1 and sol.residuals[(3, 1)] > 0.1
    # Delta is the residual of the returned Q; it is orthogonal to range(B)
    # (least squares in Q).
    D, Eout = matching_residual(c.concrete, c.abstraction, sol.P,
                                sol.Q[(0, 1)], (0, 1))
    B0 = c.concrete.Bs[0]
    np.testing.assert_allclose(B0.T @ D, 0, atol=1e-12)
    # mode 0 (eta 1) vs abstraction mode 1 (eta 2): A P - P F = [-I; 0]
    np.testing.assert_allclose(D, np.vstack([-I2, Z2]), atol=1e-12)
    np.testing.assert_allclose(Eout, 0, atol=1e-12)


def test_matching_residual_formula():
    rng = np.random.default_rng(3)
    c = case2()
    P = rng.standard_normal((4, 2))
    Q = rng.standard_normal((2, 2))
    D, Eout = matching_residual(c.concrete, c.abstraction, P, Q, (2, 1))
    A, B, C = c.concrete.As[2], c.concrete.Bs[2], c.concrete.Cs[2]
    F, H = 2.0 * I2, I2
    np.testing.assert_allclose(D, A @ P + B @ Q - P @ F, atol=1e-13)
    np.testing.assert_allclose(Eout, C @ P - H, atol=1e-13)


def test_non_injective_fixed_P_raises():
    c = case1()
    P = np.zeros((6, 2))
    P[0, 0] = P[1, 0] = 1.0            # rank 1
    with pytest.raises(MatchingError, match="not injective"):
        solve_matching(c.concrete, c.abstraction, P=P)
    with pytest.raises(MatchingError, match="not injective"):
        solve_matching(c.concrete, c.abstraction, P=np.zeros((6, 2)))


def test_non_injective_least_squares_P_raises():
    # H = diag(1, 0) and C = I force P = H, which has rank 1.
    conc = ct.ss(Z2, I2, I2, Z2)
    absys = ct.ss(Z2, I2, [[1, 0], [0, 0]], Z2)
    with pytest.raises(MatchingError, match="not injective"):
        solve_matching(conc, absys)


def test_wrong_shape_and_non_finite_P():
    c = case1()
    with pytest.raises(DimensionError, match=r"\(6, 2\)"):
        solve_matching(c.concrete, c.abstraction, P=np.eye(6)[:, :3])
    P = np.vstack([I2, Z2, Z2])
    P[5, 1] = np.nan
    with pytest.raises(ModelError):
        solve_matching(c.concrete, c.abstraction, P=P)


def test_bad_pairs_and_incompatible_sizes():
    c = case2()
    with pytest.raises(DimensionError, match="out of range"):
        solve_matching(c.concrete, c.abstraction, pairs=[(5, 0)])
    with pytest.raises(DimensionError, match="outputs"):
        solve_matching(c.concrete, ct.ss(0, 1, 1, 0))


def _random_matched(seed, n=5, m=2, p=2, s=3):
    """PWA system built so that A_i P + B_i Q_i = P F, C_i P = H."""
    rng = np.random.default_rng(seed)
    P = rng.standard_normal((n, m))
    F = rng.standard_normal((m, m))
    H = rng.standard_normal((m, m))
    Pp = np.linalg.pinv(P)
    Nul = np.eye(n) - P @ Pp
    modes, Qs = [], []
    for _ in range(s):
        B = rng.standard_normal((n, p))
        Q = rng.standard_normal((p, m))
        A = (P @ F - B @ Q) @ Pp + rng.standard_normal((n, n)) @ Nul
        C = H @ Pp + rng.standard_normal((m, n)) @ Nul
        modes.append(ct.ss(A, B, C, np.zeros((m, p))))
        Qs.append(Q)
    # s strips along a random direction
    d = rng.standard_normal(n)
    cuts = np.arange(1, s) - s / 2
    regions = []
    for k in range(s):
        rows, f = [], []
        if k > 0:
            rows.append(d)
            f.append(cuts[k - 1])
        if k < s - 1:
            rows.append(-d)
            f.append(-cuts[k])
        regions.append(Polyhedron(rows, f))
    conc = PWASystem(modes, regions)
    absys = ct.ss(F, rng.standard_normal((m, 1)), H, np.zeros((m, 1)))
    return conc, absys, P, Qs


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_random_matched_system_recovered(seed):
    conc, absys, P0, Qs = _random_matched(seed)
    sol = solve_matching(conc, absys)
    assert sol.max_residual < 1e-10
    F, H = absys.A, absys.C
    for i in range(conc.nmodes):
        A, B, C = conc.As[i], conc.Bs[i], conc.Cs[i]
        np.testing.assert_allclose(C @ sol.P, H, atol=1e-9)
        np.testing.assert_allclose(A @ sol.P + B @ sol.Q[(i, 0)],
                                   sol.P @ F, atol=1e-9)
    assert np.linalg.matrix_rank(sol.P) == 2
    # with the constructed P fixed, Q is unique (B has full column rank)
    fixed = solve_matching(conc, absys, P=P0)
    for i in range(conc.nmodes):
        np.testing.assert_allclose(fixed.Q[(i, 0)], Qs[i], atol=1e-9)
    assert fixed.max_residual < 1e-10
