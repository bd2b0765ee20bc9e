"""The default LQR gains of many modes (issue 23): solved together by the
matrix sign function, they are control.lqr's gains to rounding; a mode the
batch cannot solve falls back to control.lqr, and its errors are the same."""

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp
from ctrl_pwa import GainError, design_interface, solve_matching

from matched_modes import matched_modes

#: Modes of the batch tests: above the default interface.lqr_batch_min.
NMODES = 40


def strips(modes, n, width=3.0):
    """``modes`` on parallel strips of x_0."""
    cuts = np.linspace(-width, width, len(modes) + 1)[1:-1]
    regions = []
    for k in range(len(modes)):
        E, f = [], []
        if k > 0:
            E.append(np.eye(n)[0]), f.append(cuts[k - 1])
        if k < len(modes) - 1:
            E.append(-np.eye(n)[0]), f.append(-cuts[k])
        regions.append(cp.Polyhedron(np.array(E), np.array(f)))
    return cp.PWASystem(modes, regions)


def family(nmodes=NMODES, n=6, seed=5):
    modes, P, F = matched_modes(nmodes, n, seed, spread=0.3)
    con = strips(modes, n)
    absys = ct.ss(F, np.eye(2), np.eye(2), 0)
    return con, absys, solve_matching(con, absys, P=P)


def test_batched_gains_are_control_lqr_gains_to_rounding():
    con, absys, sol = family()
    assert con.nmodes >= cp.defaults["interface.lqr_batch_min"]
    Qw, Rw = np.diag(np.arange(1.0, 7.0)), np.array([[2.0, 0.5], [0.5, 1.0]])
    itf = design_interface(con, absys, sol, lqr_weights=(Qw, Rw))
    for i in range(con.nmodes):
        ref = -ct.lqr(con.As[i], con.Bs[i], Qw, Rw)[0]   # scipy's QZ solver
        err = np.linalg.norm(itf.K[i] - ref) / np.linalg.norm(ref)
        assert err < 1e-12, (i, err)


def test_below_the_batch_size_the_gains_are_control_lqr_bit_for_bit():
    con, absys, sol = family(nmodes=8)
    assert con.nmodes < cp.defaults["interface.lqr_batch_min"]
    itf = design_interface(con, absys, sol)
    for i in range(con.nmodes):
        ref = -ct.lqr(con.As[i], con.Bs[i], np.eye(6), np.eye(2))[0]
        assert np.array_equal(itf.K[i], ref)


def test_identical_modes_share_one_solve_and_get_their_own_array():
    modes, P, F = matched_modes(NMODES // 2, 4, seed=2)
    con = strips(modes + modes, 4)                   # every mode twice
    absys = ct.ss(F, np.eye(2), np.eye(2), 0)
    itf = design_interface(con, absys, solve_matching(con, absys, P=P))
    half = NMODES // 2
    for i in range(half):
        assert np.array_equal(itf.K[i], itf.K[i + half])
        assert itf.K[i] is not itf.K[i + half]
        ref = -ct.lqr(con.As[i], con.Bs[i], np.eye(4), np.eye(2))[0]
        assert np.linalg.norm(itf.K[i] - ref) <= 1e-12 * np.linalg.norm(ref)


def test_unstabilisable_mode_in_a_batch_is_named_by_control_lqr():
    # mode 17's last state is unreachable and unstable: the sign iteration
    # cannot separate the Hamiltonian's spectrum; control.lqr then fails
    # with its own message, naming the mode
    modes, P, F = matched_modes(NMODES, 4, seed=3)
    A = np.diag([-1.0, -2.0, -3.0, 1.0])
    B = np.vstack([np.eye(2), np.ones((1, 2)), np.zeros((1, 2))])
    modes[17] = ct.ss(A, B, np.asarray(modes[17].C), 0)
    con = strips(modes, 4)
    absys = ct.ss(F, np.eye(2), np.eye(2), 0)
    sol = solve_matching(con, absys, P=P, exact=False)
    with pytest.raises(GainError, match=r"control.lqr failed for concrete "
                                        r"mode i = 17 \(paper 18\)"):
        design_interface(con, absys, sol)


def test_batch_threshold_is_a_default():
    con, absys, sol = family()
    itf = design_interface(con, absys, sol)
    cp.set_defaults("interface", lqr_batch_min=10 ** 6)
    try:
        ref = design_interface(con, absys, sol)       # control.lqr each
    finally:
        cp.reset_defaults()
    for Kb, Kr in zip(itf.K, ref.K):
        assert np.linalg.norm(Kb - Kr) <= 1e-12 * np.linalg.norm(Kr)
