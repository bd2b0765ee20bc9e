"""Known offsets compensated by the interface: u_1 += -pinv(B_i) offset_i,
so only (I - B_i pinv(B_i)) offset_i + w enters c_bound (docs: theory
page, "Known offsets compensated")."""

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp

KINDS = ("trajectory", "corrected", "paper")
DIST = 0.05
GRAV = [-0.8, 0.5]           # offsets in range(B_i): [0, g_i]
BS = [1.0, 0.5]


def plant(extra=0.0):
    """x = (p, v): p' = v + extra * [mode 1], v' = -d_i v + b_i u + g_i."""
    modes, offs = [], []
    for d, b, g in zip([0.5, 0.2], BS, GRAV):
        modes.append(ct.ss([[0.0, 1.0], [0.0, -d]], [[0.0], [b]],
                           [[1.0, 0.0]], 0))
        offs.append([0.0, g])
    offs[1][0] = extra
    regions = [([[-1.0, 0.0]], [0.0]), ([[1.0, 0.0]], [0.0])]
    return cp.PWASystem(modes, regions, offsets=offs,
                        disturbance_bound=DIST, name="slope")


ABS = ct.ss([[0.0]], [[1.0]], [[1.0]], 0)
K = [[[-4.0, -3.0]], [[-8.0, -6.0]]]


def asim_of(sys, compensate=True):
    return cp.ApproximateSimulation(sys, ABS, K=K, L=[[-1.0]],
                                    compensate_offsets=compensate)


def test_offsets_in_range_of_B_leave_only_the_disturbance():
    on, off = asim_of(plant()), asim_of(plant(), compensate=False)
    for i in range(2):
        J_on, J_off = on.joint(i, 0), off.joint(i, 0)
        assert J_on.c_bound == pytest.approx(DIST, abs=1e-15)
        assert J_off.c_bound == pytest.approx(abs(GRAV[i]) + DIST)
        # the joint matrices do not change (only the affine input)
        for a in ("A_prime", "B1", "B2", "C_prime", "Ebar"):
            np.testing.assert_array_equal(getattr(J_on, a), getattr(J_off, a))
        # u_c,i = -g_i / b_i, computed by hand
        np.testing.assert_allclose(on.u_offset[i], [-GRAV[i] / BS[i]])
        np.testing.assert_array_equal(off.u_offset[i], [0.0])


def test_offset_outside_range_of_B_keeps_its_unreachable_part():
    asim = asim_of(plant(extra=0.3))
    # (I - B B^+) [0.3, 0.5] = [0.3, 0]
    assert asim.joint(1, 0).c_bound == pytest.approx(0.3 + DIST)
    assert asim.joint(0, 0).c_bound == pytest.approx(DIST)


X1_0, X2_0, UBAR, T = np.array([-1.0, 0.0]), np.array([-1.0]), 1.0, 8.0


def x2_exact(t):
    """x_2' = -x_2 + 1, x_2(0) = -1."""
    return UBAR + (X2_0 - UBAR) * np.exp(-t)


def worst_direction(asim):
    """w(t, x_1) along C_c' Mbar omega_bar: it increases S fastest."""
    Mbar = asim.certificate.Mbar((0, 0))

    def w(t, x1):
        x2 = x2_exact(t)
        omega = np.concatenate([x1 - asim.P @ x2, x2])
        if Mbar.shape[0] > omega.size:
            omega = np.append(omega, 1.0)
        g = (Mbar @ omega)[:2]
        nrm = np.linalg.norm(g)
        return DIST * g / nrm if nrm > 0 else np.zeros(2)

    return w


def sign_switching():
    times = np.arange(0.0, T, 0.35)
    rng = np.random.default_rng(3)
    vals = rng.choice([-1.0, 1.0], size=(times.size, 2)) * DIST / np.sqrt(2)
    return times, vals


@pytest.fixture(scope="module")
def certified():
    out = {}
    for comp in (True, False):
        asim = asim_of(plant(), compensate=comp)
        asim.certify(lam=1.0, ubar_sup=1.0, x2_sup=1.0)
        out[comp] = asim
    return out


@pytest.mark.parametrize("adversary", ["none", "push+", "push-", "sign",
                                       "worst"])
def test_bounds_hold_under_adversarial_disturbances(certified, adversary):
    asim = certified[True]
    w = {"none": None, "push+": [0.0, DIST], "push-": [0.0, -DIST],
         "sign": sign_switching(),
         "worst": worst_direction(asim) if adversary == "worst" else None}[
        adversary]
    resp = asim.simulate(T, X1_0, X2_0, UBAR, disturbance=w, max_step=0.05)
    assert resp.status == "completed" and resp.disturbance_ok
    assert set(resp.active_pairs[:, 0].tolist()) == {0, 1}   # crosses p = 0
    if w is not None:
        assert resp.disturbance_norm.max() == pytest.approx(DIST, rel=1e-9)
    for kind in KINDS:
        assert np.all(resp.error_norm <= resp.bound(kind, kappa=1.0)), kind
    # u_1 includes the compensation: the interface input by hand
    k = resp.time.size // 2
    i = resp.active_pairs[k, 0]
    x1, x2 = resp.x1[:, k], resp.x2[:, k]
    Ki = np.asarray(K[i])
    u_hand = Ki @ (x1 - asim.P @ x2) + asim.Q[(i, 0)] @ x2 + \
        asim.R[(i, 0)] @ (-x2 + UBAR) - GRAV[i] / BS[i]
    np.testing.assert_allclose(resp.u1[:, k], u_hand, atol=1e-12)


def test_compensation_tightens_the_bounds_and_the_error(certified):
    on, off = certified[True], certified[False]
    w = [0.0, DIST]
    r_on = on.simulate(T, X1_0, X2_0, UBAR, disturbance=w)
    r_off = off.simulate(T, X1_0, X2_0, UBAR, disturbance=w)
    for r in (r_on, r_off):
        assert r.disturbance_ok
        for kind in KINDS:
            assert np.all(r.error_norm <= r.bound(kind, kappa=1.0))
    for kind in KINDS:
        assert r_on.bound(kind, kappa=1.0).max() < \
            r_off.bound(kind, kappa=1.0).max(), kind
    # in steady state the uncompensated offset leaves an error of size
    # about |g| / (b k_p); compensation removes it
    assert r_on.error_norm[-1] < 0.2 * r_off.error_norm[-1]


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_paper_cases_unchanged(case):
    c = getattr(cp.cases, case)()
    on = cp.ApproximateSimulation(c.concrete, c.abstraction, K=c.K, L=c.L)
    off = cp.ApproximateSimulation(c.concrete, c.abstraction, K=c.K, L=c.L,
                                   compensate_offsets=False)
    assert on.compensate_offsets and not off.compensate_offsets
    for p in on.pairs:
        assert on.joint(*p).c_bound == off.joint(*p).c_bound
        assert np.all(on.u_offset[p[0]] == 0)
    cert = on.certify(lam=1.0)
    # off accepts on's certificate only if every joint system is identical
    off._check_certificate(cert)
    r_on = on.simulate(2.0, c.x1_0, c.x2_0, c.ubar,
                       disturbance=c.disturbance)
    r_off = off.simulate(2.0, c.x1_0, c.x2_0, c.ubar,
                         disturbance=c.disturbance, certificate=cert)
    np.testing.assert_array_equal(r_on.error_norm, r_off.error_norm)
    for kind in KINDS:
        np.testing.assert_array_equal(r_on.bound(kind, kappa=c.kappa),
                                      r_off.bound(kind, kappa=c.kappa))
