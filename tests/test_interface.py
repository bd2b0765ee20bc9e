"""Tests of ctrl_pwa.relation.interface: paper eqs. (10), (21); D1."""

import numpy as np
import pytest
import control as ct
import ctrl_pwa as cp

from ctrl_pwa import (DimensionError, GainError, Interface, design_interface,
                      is_hurwitz, solve_matching)

from paper_cases import I2, Z2, PAIRS2, case1, case2


@pytest.fixture(scope="module")
def c1():
    c = case1()
    c.sol = solve_matching(c.concrete, c.abstraction)
    return c


@pytest.fixture(scope="module")
def c2():
    c = case2()
    c.sol = solve_matching(c.concrete, c.abstraction, pairs=PAIRS2)
    return c


def test_default_lqr_gains(c1):
    itf = design_interface(c1.concrete, c1.abstraction, c1.sol)
    assert isinstance(itf, Interface)
    for i in range(3):
        A, B = c1.concrete.As[i], c1.concrete.Bs[i]
        np.testing.assert_allclose(
            itf.K[i], -ct.lqr(A, B, np.eye(6), np.eye(2))[0], atol=1e-12)
        assert np.linalg.eigvals(A + B @ itf.K[i]).real.max() < 0
    np.testing.assert_allclose(
        itf.L[0], -ct.lqr(Z2, I2, I2, I2)[0], atol=1e-12)
    np.testing.assert_allclose(itf.L[0], -I2, atol=1e-10)


def test_lqr_weights_are_used(c1):
    Qw, Rw = 10 * np.eye(6), 0.1 * np.eye(2)
    itf = design_interface(c1.concrete, c1.abstraction, c1.sol,
                           lqr_weights=(Qw, Rw))
    A, B = c1.concrete.As[1], c1.concrete.Bs[1]
    np.testing.assert_allclose(itf.K[1], -ct.lqr(A, B, Qw, Rw)[0],
                               atol=1e-12)


def test_pwa_abstraction_default_L(c2):
    itf = design_interface(c2.concrete, c2.abstraction, c2.sol)
    for j, eta in enumerate([1.0, 2.0, 0.5]):
        np.testing.assert_allclose(
            itf.L[j], -ct.lqr(eta * I2, I2, I2, I2)[0], atol=1e-12)
        assert is_hurwitz(eta * I2 + itf.L[j])


def test_place_puts_poles(c1):
    poles = [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0]
    itf = design_interface(c1.concrete, c1.abstraction, c1.sol, K="place",
                           poles=poles)
    for i in range(3):
        A, B = c1.concrete.As[i], c1.concrete.Bs[i]
        ev = np.sort(np.linalg.eigvals(A + B @ itf.K[i]).real)
        np.testing.assert_allclose(ev, np.sort(poles), atol=1e-6)
    # one list of poles per mode
    per = [poles, [-2.0] * 2 + [-3.0] * 2 + [-4.0] * 2, poles]
    itf = design_interface(c1.concrete, c1.abstraction, c1.sol, K="place",
                           poles=per)
    A, B = c1.concrete.As[1], c1.concrete.Bs[1]
    ev = np.sort(np.linalg.eigvals(A + B @ itf.K[1]).real)
    np.testing.assert_allclose(ev, np.sort(per[1]), atol=1e-5)


def test_place_without_poles_or_bad_poles(c1):
    with pytest.raises(GainError, match="poles"):
        design_interface(c1.concrete, c1.abstraction, c1.sol, K="place")
    with pytest.raises(DimensionError, match="poles"):
        design_interface(c1.concrete, c1.abstraction, c1.sol, K="place",
                         poles=[-1.0, -2.0])
    # multiplicity 3 > rank(B) = 2: control.place refuses
    with pytest.raises(GainError, match="control.place failed"):
        design_interface(c1.concrete, c1.abstraction, c1.sol, K="place",
                         poles=[-1.0] * 3 + [-2.0] * 3)


def test_paper_gains_case1(c1):
    itf = design_interface(c1.concrete, c1.abstraction, c1.sol, K=c1.K,
                           L=c1.L)
    K1 = -np.hstack([52 * I2, 52.3 * I2, 13 * I2])
    np.testing.assert_array_equal(itf.K[0], K1)
    np.testing.assert_array_equal(itf.K[1], K1 / 2)
    np.testing.assert_array_equal(itf.K[2], 2 * K1)
    np.testing.assert_array_equal(itf.L[0], -I2)
    # D1: R = pinv(B_i) P G = 0 in Case 1, so B R - P G = -P G
    for pr in itf.pairs:
        np.testing.assert_allclose(itf.R[pr], Z2, atol=1e-14)
        i, _ = pr
        B = c1.concrete.Bs[i]
        np.testing.assert_allclose(B @ itf.R[pr] - itf.P @ I2,
                                   -np.vstack([I2, Z2, Z2]), atol=1e-14)
    assert itf.pairs == [(0, 0), (1, 0), (2, 0)]


def test_paper_gains_case2(c2):
    itf = design_interface(c2.concrete, c2.abstraction, c2.sol, K=c2.K,
                           L=c2.L)
    for j in range(3):
        np.testing.assert_allclose(
            c2.abstraction.As[j] + c2.abstraction.Bs[j] @ itf.L[j], -2 * I2)
    for pr in PAIRS2:
        np.testing.assert_allclose(itf.R[pr], Z2, atol=1e-14)
        K, L, R, Q = itf.gains(pr)
        assert K is itf.K[pr[0]] and L is itf.L[pr[1]]


def test_single_matrix_K_for_all_modes(c2):
    K = -np.hstack([20 * I2, 10 * I2])
    itf = design_interface(c2.concrete, c2.abstraction, c2.sol, K=K,
                           L=-3 * I2 * 1.0)
    assert len(itf.K) == 5 and all(np.array_equal(k, K) for k in itf.K)
    assert len(itf.L) == 3


def test_non_hurwitz_K_names_mode(c1):
    K = list(c1.K)
    K[1] = np.zeros((2, 6))
    with pytest.raises(GainError) as info:
        design_interface(c1.concrete, c1.abstraction, c1.sol, K=K, L=c1.L)
    msg = str(info.value)
    assert "i = 1" in msg and "paper mode 2" in msg
    assert "eigenvalue 0" in msg and "place" in msg


def test_non_hurwitz_L(c2):
    L = list(c2.L)
    L[2] = -0.25 * I2               # F_2 + L_2 = 0.25 I: unstable
    with pytest.raises(GainError) as info:
        design_interface(c2.concrete, c2.abstraction, c2.sol, K=c2.K, L=L)
    msg = str(info.value)
    assert "j = 2" in msg and "paper mode 3" in msg and "0.25" in msg


def test_gain_shapes_checked(c1):
    with pytest.raises(DimensionError, match="mode 2"):
        design_interface(c1.concrete, c1.abstraction, c1.sol,
                         K=[c1.K[0], c1.K[1], np.zeros((2, 5))])
    with pytest.raises(DimensionError, match="L"):
        design_interface(c1.concrete, c1.abstraction, c1.sol, K=c1.K,
                         L=np.zeros((3, 2)))
    with pytest.raises(DimensionError):
        design_interface(c1.concrete, c1.abstraction, c1.sol,
                         K=c1.K[:2])


def test_lqr_failure_is_gain_error():
    # (A, B) is not stabilisable: x_2' = x_2 is unreachable and unstable
    conc = ct.ss(np.eye(2), [[1.0], [0.0]], [[1.0, 0.0]], 0)
    absys = ct.ss(-1.0, 1.0, 1.0, 0)
    sol = solve_matching(conc, absys)
    with pytest.raises(GainError, match="control.lqr failed"):
        design_interface(conc, absys, sol)


def test_R_default_pinv_and_explicit():
    rng = np.random.default_rng(7)
    conc = ct.ss(np.zeros((2, 2)), rng.standard_normal((2, 2)),
                 np.eye(2), 0)
    absys = ct.ss(-np.eye(2), rng.standard_normal((2, 2)), np.eye(2), 0)
    sol = solve_matching(conc, absys)
    itf = design_interface(conc, absys, sol, K=-np.eye(2) @ np.linalg.inv(
        conc.B), L=np.zeros((2, 2)))
    expect = np.linalg.pinv(conc.B) @ sol.P @ absys.B
    np.testing.assert_allclose(itf.R[0, 0], expect, atol=1e-12)
    assert np.abs(itf.R[0, 0]).max() > 0.1
    itf2 = design_interface(conc, absys, sol, K=itf.K, L=itf.L,
                            R=np.ones((2, 2)))
    np.testing.assert_array_equal(itf2.R[0, 0], np.ones((2, 2)))
    itf3 = design_interface(conc, absys, sol, K=itf.K, L=itf.L,
                            R={(0, 0): 2 * np.eye(2)})
    np.testing.assert_array_equal(itf3.R[0, 0], 2 * np.eye(2))
    with pytest.raises(DimensionError):
        design_interface(conc, absys, sol, K=itf.K, L=itf.L,
                         R={(0, 1): np.eye(2)})


def test_u_formula_numerically(c2):
    rng = np.random.default_rng(11)
    R = {pr: rng.standard_normal((2, 2)) for pr in PAIRS2}
    P = np.vstack([I2, 0.3 * I2])          # not the paper's P: Q != 0
    sol = solve_matching(c2.concrete, c2.abstraction, P=P,
                         pairs=[(0, 1)] + PAIRS2, exact=False)
    itf = design_interface(c2.concrete, c2.abstraction, sol, K=c2.K,
                           L=c2.L, R=R)
    for pr in [(0, 1), (2, 1), (4, 2)]:
        xt, x2, ub = (rng.standard_normal(k) for k in (4, 2, 2))
        i, j = pr
        Rm = itf.R[pr]
        Q = sol.Q[pr]
        expect = Rm @ ub + (Q + Rm @ c2.L[j]) @ x2 + c2.K[i] @ xt
        np.testing.assert_allclose(itf.u(pr, xt, x2, ub), expect,
                                   atol=1e-12)
    # pair (0, 1): P F - A P = [0.7 I; 0.3 I], B = [0; I] -> Q = 0.3 I
    np.testing.assert_allclose(sol.Q[(0, 1)], 0.3 * I2, atol=1e-12)
    with pytest.raises(DimensionError, match="no interface"):
        itf.gains((1, 1))


def test_is_hurwitz_margin():
    assert is_hurwitz([[-1e-3]])
    assert not is_hurwitz([[-1e-12]])
    assert not is_hurwitz([[0.0, 1.0], [-1.0, 0.0]])


def _case1_closed_loop_in_units(k, coords):
    """Case 1 in the units x -> S x, S = diag(2^k on ``coords``, 1
    elsewhere): powers of two, so S A S^-1 is exact and has exactly the
    eigenvalues of A.  Returns (case, S, S^-1, the scaled system)."""
    case = cp.cases.case1()
    conc = case.concrete
    s = np.ones(conc.nstates)
    s[list(coords)] = 2.0 ** k
    S, Si = np.diag(s), np.diag(1.0 / s)
    modes = [ct.ss(S @ conc.A(i) @ Si, S @ conc.B(i), conc.C(i) @ Si, 0)
             for i in range(conc.nmodes)]
    regions = [cp.Polyhedron(R.E @ Si, R.f) for R in conc.regions]
    return case, S, Si, cp.PWASystem(modes, regions, disturbance_bound=0.0)


@pytest.mark.parametrize("k, coords", [(30, (4, 5)), (34, (2, 3)),
                                       (40, (4, 5))])
def test_is_hurwitz_does_not_depend_on_the_state_units(k, coords):
    """A diagonal change of units multiplies ||A_i + B_i K_i|| by up to
    2^k but leaves the eigenvalues alone; the margin is measured against
    the balanced matrix the eigensolver reduces, so the closed loops of
    case 1 stay Hurwitz, and its gains accepted, in those units (before:
    GainError "eigenvalue -1.47166 ... not Hurwitz" from 2^30 on).  The
    independent check: the well-scaled matrix, exactly similar."""
    case, S, Si, scaled = _case1_closed_loop_in_units(k, coords)
    conc = case.concrete
    for i in range(conc.nmodes):
        A0 = conc.A(i) + conc.B(i) @ case.K[i]
        A = scaled.A(i) + scaled.B(i) @ (case.K[i] @ Si)
        assert np.array_equal(Si @ A @ S, A0)            # exactly similar
        assert np.linalg.norm(A, 2) > 1e8 * np.linalg.norm(A0, 2)
        worst = np.linalg.eigvals(A0).real.max()
        assert worst < -1.0                              # well inside
        assert is_hurwitz(A0) and is_hurwitz(A)
        # the margin still bites in these units: not Hurwitz stays so,
        # and an eigenvalue on the axis (to rounding) is refused
        assert not is_hurwitz(A + 2.0 * np.eye(6))
        assert not is_hurwitz(A - worst * np.eye(6))
        assert not is_hurwitz(A0 - worst * np.eye(6))
    asim = cp.ApproximateSimulation(scaled, case.abstraction,
                                    K=[K @ Si for K in case.K], L=case.L)
    for i, K in enumerate(asim.interface.K):
        np.testing.assert_array_equal(K, case.K[i] @ Si)
