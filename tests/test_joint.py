"""Tests of the joint-system builders in ctrl_pwa.relation.joint: paper eqs.
(22), (20); D2, D4, D5."""

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp
from ctrl_pwa import (DimensionError, JointSystem, PWASystem, PairReport,
                      abstraction_cells, admissible_pairs, design_interface,
                      joint_system, match_and_pair, pair_region,
                      solve_matching)

from paper_cases import I2, PAIRS2, case1, case2

P_SMALL = np.array([[1.0], [0.0]])


@pytest.fixture(scope="module")
def small():
    """n = 2, m = 1, two concrete and two abstraction modes."""
    m0 = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    m1 = ct.ss([[0, 1], [0, -1]], [[0], [2]], [[1, 0]], 0)
    conc = PWASystem([m0, m1], [([[-1, 0]], [-1]),      # x_0 <= 1
                                ([[1, 0]], [1])],        # x_0 >= 1
                     offsets=[[0.1, -0.2], [0.0, 0.0]],
                     disturbance_bound=[0.3, 0.0])
    a0 = ct.ss([[0]], [[1]], [[1]], 0)
    a1 = ct.ss([[-1]], [[1]], [[1]], 0)
    absys = PWASystem([a0, a1], [([[-1]], [-2]),         # x_2 <= 2
                                 ([[1]], [2])])          # x_2 >= 2
    sol = solve_matching(conc, absys, P=P_SMALL,
                         pairs=[(0, 0), (1, 0), (0, 1)], exact=False)
    itf = design_interface(conc, absys, sol,
                           K=[[[-2, -3]], [[-1, -1.5]]],
                           L=[[[-1]], [[-2]]],
                           R={(0, 0): [[0.5]], (0, 1): [[0.5]]})
    return conc, absys, sol, itf


def test_small_example_matching(small):
    conc, absys, sol, itf = small
    assert sol.residuals[(0, 0)] == 0 and sol.residuals[(1, 0)] == 0
    assert sol.residuals[(0, 1)] > 0.1
    np.testing.assert_allclose(itf.R[(1, 0)], [[0.0]])   # pinv(B) P G = 0


def test_joint_matrices_by_hand_pair_00(small):
    conc, absys, sol, itf = small
    J = joint_system(conc, absys, itf, (0, 0))
    assert isinstance(J, JointSystem) and J.pair == (0, 0)
    assert (J.n, J.m, J.N) == (2, 1, 3)
    # A' = blkdiag(A + B K, F + G L) = blkdiag([[0, 1], [-2, -3]], -1)
    np.testing.assert_allclose(J.A_prime, [[0, 1, 0], [-2, -3, 0],
                                           [0, 0, -1]])
    # B R - P G = [0; 0.5] - [1; 0] = [-1; 0.5]; L = -1; Delta = 0
    np.testing.assert_allclose(J.B1, [[1.0], [-0.5], [0.0]])
    np.testing.assert_allclose(J.B2, [[-1.0], [0.5], [1.0]])
    np.testing.assert_allclose(J.C_prime, [[1, 0, 0]])
    np.testing.assert_allclose(J.Delta, [[0.0], [0.0]])
    # rows [E_i, E_i P, -f_i] = [-1, 0, -1, 1]; E_c = E_a pinv(P) = [-1, 0]
    np.testing.assert_allclose(J.Ebar, [[-1, 0, -1, 1], [-1, 0, -1, 2]])
    assert J.c_bound == pytest.approx(np.sqrt(0.05) + 0.3)
    assert not J.is_cone
    assert J.meta["switching"] == "projected"
    np.testing.assert_allclose(J.meta["E_c"], [[-1, 0]])
    np.testing.assert_allclose(J.meta["f_c"], [-2])


def test_joint_matrices_by_hand_mismatched_pair_01(small):
    conc, absys, sol, itf = small
    J = joint_system(conc, absys, itf, (0, 1))
    np.testing.assert_allclose(J.A_prime, [[0, 1, 0], [-2, -3, 0],
                                           [0, 0, -3]])
    # Q = lstsq([0; 1], P F - A P = [-1; 0]) = 0, Delta = -P F = [1; 0]
    np.testing.assert_allclose(sol.Q[(0, 1)], [[0.0]], atol=1e-15)
    np.testing.assert_allclose(J.Delta, [[1.0], [0.0]])
    # B1 = [(B R - P G) L + Delta; 0] = [[-1]*(-2) + 1, 0.5*(-2) + 0, 0]
    np.testing.assert_allclose(J.B1, [[3.0], [-1.0], [0.0]])
    np.testing.assert_allclose(J.B2, [[-1.0], [0.5], [1.0]])
    np.testing.assert_allclose(J.Ebar, [[-1, 0, -1, 1], [1, 0, 1, -2]])
    Jo = joint_system(conc, absys, itf, (0, 1), switching="own")
    np.testing.assert_allclose(Jo.Ebar, [[-1, 0, -1, 1], [0, 0, 1, -2]])
    assert Jo.meta["E_c"].shape == (0, 2)


def test_joint_own_switching_by_hand(small):
    conc, absys, sol, itf = small
    J = joint_system(conc, absys, itf, (0, 0), switching="own")
    np.testing.assert_allclose(J.Ebar, [[-1, 0, -1, 1], [0, 0, -1, 2]])
    np.testing.assert_allclose(J.A_prime, joint_system(
        conc, absys, itf, (0, 0)).A_prime)


def _check_closed_loop(conc, absys, itf, pair, rng, switching="projected"):
    """The joint dynamics reproduce the closed loop x1', x2' directly."""
    J = joint_system(conc, absys, itf, pair, switching=switching)
    i, j = pair
    A, B = conc.As[i], conc.Bs[i]
    if isinstance(absys, ct.StateSpace):
        F, G = absys.A, absys.B
    else:
        F, G = absys.As[j], absys.Bs[j]
    P = itf.P
    n, m, q = A.shape[0], F.shape[0], G.shape[1]
    for _ in range(5):
        x1, x2 = rng.standard_normal(n), rng.standard_normal(m)
        ub, c = rng.standard_normal(q), rng.standard_normal(n)
        xt = x1 - P @ x2
        uv = itf.u(pair, xt, x2, ub)
        x1dot = A @ x1 + B @ uv + c
        x2dot = (F + G @ itf.L[j]) @ x2 + G @ ub
        lhs = np.concatenate([x1dot - P @ x2dot, x2dot])
        om = np.concatenate([xt, x2])
        rhs = J.A_prime @ om + J.B1 @ x2 + J.B2 @ ub + J.C_c @ c
        np.testing.assert_allclose(lhs, rhs, atol=1e-10 * max(
            1.0, np.abs(lhs).max()))
        # error output e = y1 - y2
        H = absys.C if isinstance(absys, ct.StateSpace) else absys.Cs[j]
        np.testing.assert_allclose(J.C_prime @ om,
                                   conc.Cs[i] @ x1 - H @ x2, atol=1e-12)
        # the cell in omega space is the pair's region in z = [x1; x2]
        Z = pair_region(conc, absys, P, pair, switching=switching)
        np.testing.assert_allclose(
            J.Ebar @ np.concatenate([om, [1.0]]),
            Z.slack(np.concatenate([x1, x2])), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_joint_reproduces_closed_loop_small(small, seed):
    conc, absys, sol, itf = small
    rng = np.random.default_rng(seed)
    for pair in [(0, 0), (1, 0), (0, 1)]:
        for sw in ("projected", "own"):
            _check_closed_loop(conc, absys, itf, pair, rng, sw)


@pytest.mark.parametrize("seed", [0, 1])
def test_joint_reproduces_closed_loop_paper_cases(seed):
    rng = np.random.default_rng(10 + seed)
    c1 = case1()
    s1 = solve_matching(c1.concrete, c1.abstraction)
    itf1 = design_interface(c1.concrete, c1.abstraction, s1, K=c1.K, L=c1.L)
    for pr in s1.pairs:
        _check_closed_loop(c1.concrete, c1.abstraction, itf1, pr, rng)
    # Case 2 with a P that is not the paper's: every pair is mismatched
    # (Delta != 0), random R, all 15 pairs (exact=False).
    c2 = case2()
    P = c2.P + 0.2 * rng.standard_normal((4, 2))
    s2 = solve_matching(c2.concrete, c2.abstraction, P=P, exact=False)
    R = {pr: rng.standard_normal((2, 2)) for pr in s2.pairs}
    itf2 = design_interface(c2.concrete, c2.abstraction, s2, K=c2.K,
                            L=c2.L, R=R)
    for pr in s2.pairs:
        sw = "own" if (pr[0] + pr[1]) % 2 else "projected"
        _check_closed_loop(c2.concrete, c2.abstraction, itf2, pr, rng, sw)
    assert np.abs(joint_system(c2.concrete, c2.abstraction, itf2,
                               (0, 0)).Delta).max() > 1e-3


def test_case1_joint_cones():
    c = case1()
    sol = solve_matching(c.concrete, c.abstraction)
    itf = design_interface(c.concrete, c.abstraction, sol, K=c.K, L=c.L)
    for i in range(3):
        J = joint_system(c.concrete, c.abstraction, itf, (i, 0))
        assert J.is_cone
        # linear abstraction: only the concrete rows [E_i, E_i P, -f_i]
        E = c.concrete.regions[i].E
        assert J.Ebar.shape == (E.shape[0], 6 + 2 + 1)
        np.testing.assert_allclose(J.Ebar[:, :6], E)
        np.testing.assert_allclose(J.Ebar[:, 6:8], E[:, :2])
        np.testing.assert_allclose(J.Ebar[:, 8], 0)
        np.testing.assert_allclose(J.Delta, 0, atol=1e-12)
        # D1: B R - P G = -P G, so B1 = -P G L = P and B2 = [-P; I]
        np.testing.assert_allclose(J.B1[:6], c.P, atol=1e-12)
        np.testing.assert_allclose(J.B2, np.vstack([-c.P, I2]), atol=1e-12)
        assert J.c_bound == pytest.approx(0.15 * np.sqrt(6))
    rep = admissible_pairs(c.concrete, c.abstraction, sol.P)
    assert rep.pairs == [(0, 0), (1, 0), (2, 0)] and rep.pruned == []


def test_case2_admissible_pairs_and_reasons():
    c = case2()
    rep = admissible_pairs(c.concrete, c.abstraction, c.P)
    assert isinstance(rep, PairReport)
    assert rep.pairs == PAIRS2
    reasons = dict(rep.pruned)
    assert set(reasons) == {(i, j) for i in range(5) for j in range(3)
                            } - set(PAIRS2)
    for touching in [(1, 1), (2, 0), (2, 2), (3, 1)]:   # share p1 = +-0.5
        assert "lower-dimensional" in reasons[touching]
        assert "only touch" in reasons[touching]
    for far in [(0, 1), (0, 2), (1, 2), (3, 0), (4, 0), (4, 1)]:
        assert reasons[far] == "cell is empty"
    assert len(rep.cells) == 15
    # a pair that does not exist: a library error that is also a KeyError
    with pytest.raises(cp.PWAError, match=r"pair \(5, 0\) does not exist"):
        rep.cells[5, 0]
    assert isinstance(cp.PairKeyError("x"), KeyError)
    assert rep.cells.get((0, 3)) is None and (0, 3) not in rep.cells
    assert (4, 2) in rep.cells
    text = str(rep)
    assert "5 admissible" in text and "pruned (1, 1) [paper (2, 2)]" in text


def test_case2_joint_not_cone():
    c = case2()
    sol = solve_matching(c.concrete, c.abstraction, pairs=PAIRS2)
    itf = design_interface(c.concrete, c.abstraction, sol, K=c.K, L=c.L)
    for pr in PAIRS2:
        J = joint_system(c.concrete, c.abstraction, itf, pr)
        assert not J.is_cone
        np.testing.assert_allclose(J.Delta, 0, atol=1e-12)
        np.testing.assert_allclose(J.A_prime[4:, 4:], -2 * I2)
        # E_cj P = E_aj (D5)
        Ea = c.abstraction.regions[pr[1]].E
        nrow = Ea.shape[0]
        np.testing.assert_allclose(J.Ebar[-nrow:, 4:6], Ea, atol=1e-12)
        # the cell's interior is non-empty (admissible)
        assert J.cell.has_interior()


def test_own_switching_gives_different_cells():
    c = case2()
    proj = admissible_pairs(c.concrete, c.abstraction, c.P)
    own = admissible_pairs(c.concrete, c.abstraction, c.P, switching="own")
    assert own.switching == "own" and own.pruned == []
    assert len(own.pairs) == 15          # regions of x1 and x2 independent
    assert not np.array_equal(proj.cells[0, 0].E, own.cells[0, 0].E)
    # x1 in concrete region 0 with p1 = -2, x2 = 0 (abstraction mode 1):
    # projected pair (0, 0) holds (pinv(P) x1 has p1 = -2), own does not.
    x1 = np.array([-2.0, 0.0, 0.0, 0.0])
    x2 = np.zeros(2)
    om = np.concatenate([x1 - c.P @ x2, x2])
    assert proj.cells[0, 0].contains(om)
    assert not own.cells[0, 0].contains(om)
    assert own.cells[0, 1].contains(om)
    Zp = pair_region(c.concrete, c.abstraction, c.P, (0, 0))
    Zo = pair_region(c.concrete, c.abstraction, c.P, (0, 0), switching="own")
    z = np.concatenate([x1, x2])
    assert Zp.contains(z) and not Zo.contains(z)
    assert Zp.dim == Zo.dim == 6


def test_abstraction_cells_projection():
    c = case2()
    cells = abstraction_cells(c.abstraction, c.P)
    assert len(cells) == 3 and all(X.dim == 4 for X in cells)
    # pinv(P) x1 = position: mode of x1 = [0.7, 5, 1, 1] is 2 (p1 >= 0.5)
    x1 = np.array([0.7, 5.0, 1.0, 1.0])
    assert [bool(X.contains(x1)) for X in cells] == [False, False, True]


def test_match_and_pair_case2():
    c = case2()
    sol, rep = match_and_pair(c.concrete, c.abstraction)
    assert rep.pairs == PAIRS2 and sol.pairs == PAIRS2
    np.testing.assert_allclose(sol.P, c.P, atol=1e-10)
    sol2, rep2 = match_and_pair(c.concrete, c.abstraction, P=c.P)
    assert sol2.pairs == PAIRS2
    solo, repo = match_and_pair(c.concrete, c.abstraction, switching="own")
    assert len(solo.pairs) == 15 and not solo.exact
    assert solo.meta["exact_pairs"] == PAIRS2
    assert max(solo.residuals[p] for p in PAIRS2) < 1e-12
    assert solo.residuals[(0, 1)] > 0.1


def test_joint_errors(small):
    conc, absys, sol, itf = small
    with pytest.raises(DimensionError, match="no interface"):
        joint_system(conc, absys, itf, (1, 1))
    with pytest.raises(ValueError, match="switching"):
        joint_system(conc, absys, itf, (0, 0), switching="x1")
    with pytest.raises(DimensionError):
        pair_region(conc, absys, np.ones((3, 1)), (0, 0))
    with pytest.raises(DimensionError):
        admissible_pairs(conc, absys, np.ones((2, 2)))
