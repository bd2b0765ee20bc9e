"""End-to-end tests of ApproximateSimulation on the paper's two cases.

The bounds are tested against simulations, including adversarial
disturbances that stay inside the stated bound: a sign-switching one and a
worst-direction one that pushes w along the gradient of the simulation
function.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import ctrl_pwa as cp
from checks import independent_check

KINDS = ("trajectory", "corrected", "paper")


@pytest.fixture(scope="module")
def case1():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0, ubar_sup=3.3, x2_sup=3.3)
    return case, asim


@pytest.fixture(scope="module")
def case2():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0, ubar_sup=5.1, x2_sup=2.6)
    return case, asim


def _sign_switching(n, bound, period, T):
    """Piecewise-constant w with ||w|| = bound, flipping sign each half
    period and rotating through the coordinate signs."""
    times = np.arange(0.0, T, period / 2)
    rng = np.random.default_rng(7)
    values = rng.choice([-1.0, 1.0], size=(times.size, n)) * bound / np.sqrt(n)
    return times, values


def _abstraction_state(case, asim, T):
    """x_2(t) of the abstraction alone (its closed loop F_j + G_j L_j is
    the same in every mode of both paper cases, so x_2 does not depend on
    x_1), as a dense interpolant."""
    A22 = asim.joint(*asim.pairs[0]).A_prime[case.concrete.nstates:,
                                             case.concrete.nstates:]
    G = (np.asarray(case.abstraction.B) if asim.is_linear
         else case.abstraction.Bs[0])
    for p in asim.pairs:
        J = asim.joint(*p)
        assert np.allclose(J.A_prime[case.concrete.nstates:,
                                     case.concrete.nstates:], A22)
    ubar = cp.as_signal(case.ubar, G.shape[1], "ubar")
    bps = list(ubar.breakpoints[ubar.breakpoints < T])
    edges = [0.0] + bps + [T]
    pieces, x = [], np.asarray(case.x2_0, float)
    for a, b in zip(edges[:-1], edges[1:]):
        sol = solve_ivp(lambda t, x: A22 @ x + G @ ubar(t), (a, b), x,
                        rtol=1e-10, atol=1e-12, dense_output=True)
        pieces.append((a, b, sol.sol))
        x = sol.y[:, -1]

    def x2(t):
        for a, b, s in pieces:
            if t <= b:
                return s(t)
        return pieces[-1][2](t)

    return x2


def _worst_direction(case, asim, T):
    """w(t, x_1) = c_bar * C_c' M_bar w_bar / ||.||: the direction that
    increases S = sqrt(w_bar' M_bar w_bar) fastest."""
    cert = asim.certificate
    n = case.concrete.nstates
    x2 = _abstraction_state(case, asim, T)
    pair = asim.pairs[0]
    Mbar = cert.Mbar(pair)
    bound = case.disturbance_bound

    def w(t, x1):
        xt = x1 - asim.P @ x2(t)
        omega = np.concatenate([xt, x2(t)])
        if Mbar.shape[0] > omega.size:
            omega = np.append(omega, 1.0)
        g = (Mbar @ omega)[:n]
        norm = np.linalg.norm(g)
        return bound * g / norm if norm > 0 else np.zeros(n)

    return w


def _check_bounds(resp, kappa):
    assert resp.status == "completed"
    assert resp.disturbance_ok
    assert np.all(resp.error_norm <= resp.S * (1 + 1e-9) + 1e-12)
    for kind in KINDS:
        b = resp.bound(kind, kappa=kappa)
        assert b.shape == resp.time.shape
        assert np.all(resp.error_norm <= b), kind


# -- Case 1 --------------------------------------------------------------
def test_case1_matching_and_pairs(case1):
    case, asim = case1
    P = np.zeros((6, 2))
    P[:2] = np.eye(2)
    assert np.allclose(asim.P, P, atol=1e-10)
    for p in asim.pairs:
        assert np.allclose(asim.Q[p], 0, atol=1e-10)
        assert np.allclose(asim.R[p], 0, atol=1e-12)     # D1
    assert asim.pairs == [(0, 0), (1, 0), (2, 0)]
    assert all(asim.joint(*p).is_cone for p in asim.pairs)


def test_case1_certificate_verified_independently(case1):
    _, asim = case1
    cert = asim.certificate
    assert cert.verify().ok
    independent_check(cert, [asim.joint(*p) for p in asim.pairs], tol=1e-9,
                      scale="none")


def test_case1_paper_disturbance(case1):
    case, asim = case1
    resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                         disturbance=case.disturbance)
    _check_bounds(resp, case.kappa)
    visited = set(resp.active_pairs[:, 0].tolist())
    assert visited == {0, 1, 2}                         # crosses every region
    assert resp.active_pairs[0, 0] == 0 and resp.active_pairs[-1, 0] == 2
    centre, radius = case.target
    assert np.linalg.norm(resp.y2[:, -1] - centre) <= radius
    # the paper's bound is the most conservative, ours the tightest
    b = {k: resp.bound(k, kappa=case.kappa).max() for k in KINDS}
    assert b["trajectory"] <= b["corrected"] <= b["paper"]


@pytest.mark.parametrize("adversary", ["sign", "worst"])
def test_case1_adversarial_disturbances(case1, adversary):
    case, asim = case1
    n = case.concrete.nstates
    if adversary == "sign":
        w = _sign_switching(n, case.disturbance_bound, 0.7, case.T)
    else:
        w = _worst_direction(case, asim, case.T)
    resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                         disturbance=w)
    assert np.allclose(resp.disturbance_norm.max(), case.disturbance_bound,
                       rtol=1e-6)
    _check_bounds(resp, case.kappa)


def test_case1_precision_a_priori(case1):
    case, asim = case1
    resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                         disturbance=case.disturbance)
    delta = asim.precision(case.x1_0, case.x2_0, resp.ubar_sup, resp.x2_sup)
    assert delta == pytest.approx(resp.bound("corrected")[0])
    paper = asim.precision(case.x1_0, case.x2_0, resp.ubar_sup, resp.x2_sup,
                           kind="paper", kappa=case.kappa)
    assert paper >= delta
    V = asim.simulation_function(case.x1_0, case.x2_0, kappa=case.kappa)
    assert V == pytest.approx(resp.S[0] / case.kappa)


def test_case1_disturbance_above_bound_is_flagged(case1):
    case, asim = case1
    big = 2 * case.disturbance_bound / np.sqrt(6) * np.ones(6)
    with pytest.warns(cp.PWAWarning, match="exceeded the bound"):
        resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
                             disturbance=big)
    assert not resp.disturbance_ok


# -- Case 2 --------------------------------------------------------------
def test_case2_pairs(case2):
    case, asim = case2
    assert asim.pairs == [(0, 0), (1, 0), (2, 1), (3, 2), (4, 2)]
    pruned = {p for p, _ in asim.pair_report.pruned}
    assert (1, 1) in pruned and (2, 0) in pruned
    assert not any(asim.joint(*p).is_cone for p in asim.pairs)
    cert = asim.certificate
    assert all(cert.m[p] > 0 for p in asim.pairs)       # D7
    assert cert.verify().ok


def test_case2_paper_disturbance(case2):
    case, asim = case2
    resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                         disturbance=case.disturbance)
    _check_bounds(resp, case.kappa)
    assert set(resp.active_pairs[:, 0].tolist()) == {0, 1, 2, 3, 4}
    assert set(map(tuple, resp.active_pairs.tolist())) <= set(asim.pairs)


@pytest.mark.parametrize("adversary", ["sign", "worst"])
def test_case2_adversarial_disturbances(case2, adversary):
    case, asim = case2
    n = case.concrete.nstates
    if adversary == "sign":
        w = _sign_switching(n, case.disturbance_bound, 0.9, case.T)
    else:
        w = _worst_direction(case, asim, case.T)
    resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                         disturbance=w)
    _check_bounds(resp, case.kappa)


def test_case2_mismatched_abstraction_raises():
    case = cp.cases.case2()
    import control as ct
    # Abstraction modes whose F_j cannot match the concrete modes they
    # cover (eta = 3 matches no concrete mode).
    bad = cp.PWASystem([ct.ss(3.0 * np.eye(2), np.eye(2), np.eye(2), 0)] * 3,
                       case.abstraction.regions)
    with pytest.raises(cp.MatchingError) as info:
        cp.ApproximateSimulation(case.concrete, bad, K=case.K)
    assert info.value.pair is not None
    assert str(info.value.pair[0]) in str(info.value) or "pair" in str(info.value)


def test_case2_own_switching_is_sound():
    """With the abstraction switching on its own state, mismatched pairs
    carry their residual Delta in B1, so the bound still holds."""
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L,
                                    abstraction_switching="own")
    assert len(asim.pairs) == 15
    mismatched = [p for p in asim.pairs
                  if np.linalg.norm(asim.joint(*p).Delta) > 1e-9]
    assert (0, 1) in mismatched and (2, 1) not in mismatched
    asim.certify(lam=1.0, ubar_sup=5.1, x2_sup=2.6)
    assert asim.certificate.verify().ok
    n = case.concrete.nstates
    for w in (case.disturbance,
              _sign_switching(n, case.disturbance_bound, 0.9, case.T)):
        resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                             disturbance=w)
        visited = set(map(tuple, resp.active_pairs.tolist()))
        assert visited & set(mismatched)      # it does use mismatched pairs
        _check_bounds(resp, case.kappa)


# -- bad input -----------------------------------------------------------
def test_unstable_abstraction_loop_raises():
    case = cp.cases.case1()
    with pytest.raises(cp.GainError, match="F"):
        cp.ApproximateSimulation(case.concrete, case.abstraction, K=case.K,
                                 L=[np.eye(2)])


def test_unstable_concrete_loop_raises():
    case = cp.cases.case1()
    with pytest.raises(cp.GainError, match="mode"):
        cp.ApproximateSimulation(case.concrete, case.abstraction,
                                 K=[-k for k in case.K], L=case.L)


def test_infeasible_lmis_raise(case1):
    _, asim = case1
    with pytest.raises(cp.CertificateError) as info:
        asim.certify(lam=10.0)
    assert info.value.pair in asim.pairs
    assert "lam" in str(info.value)


def test_initial_state_outside_every_region(case1):
    case, asim = case1
    x1 = np.zeros(6)
    x1[:2] = [0.0, -2.0]               # the sector no case-1 cone covers
    with pytest.raises(cp.OutsideDomainError):
        asim.simulate(1.0, x1, case.x2_0, case.ubar)


def test_wrong_sizes_raise(case1):
    case, asim = case1
    with pytest.raises(cp.DimensionError, match="x1_0"):
        asim.simulate(1.0, case.x1_0[:4], case.x2_0, case.ubar)
    with pytest.raises(cp.SignalError, match="ubar"):
        asim.simulate(1.0, case.x1_0, case.x2_0, np.ones(3))
    with pytest.raises(cp.ModelError):
        cp.ApproximateSimulation(case.concrete, "not a system")


def test_case2_slides_on_strip_boundary(case2):
    """Parking the plan on p_1 = 0.5 under the constant part of the paper's
    disturbance makes the closed loop slide along the boundary of strips 3
    and 4 (paper numbering): there strip 3's field pushes p_1 up and strip
    4's pushes it down, so the run must follow Filippov's solution."""
    case, asim = case2
    c = -0.1 * np.ones(4)                 # ||c|| = 0.2 <= 0.3
    resp = asim.simulate(4.0, [0.2, 0, 0, 0], [0.2, 0], [1.0, 0.0],
                         disturbance=c)
    assert resp.status == "completed"
    assert len(resp.sliding_intervals) >= 1
    t0, t1, a, b = resp.sliding_intervals[0]
    assert {asim.pairs[a], asim.pairs[b]} == {(2, 1), (3, 2)}
    assert t1 - t0 > 0.05
    on = resp.sliding & (resp.time > t0) & (resp.time < t1)
    assert on.sum() >= 3
    p1, v1 = resp.x1[0, on], resp.x1[2, on]
    assert np.allclose(p1, 0.5, atol=1e-7)
    # p_1' = eta_i1 (p_1 + v_1) + c_1 on each side of the facet:
    assert np.all(2.0 * (p1 + v1) + c[0] > 0)       # strip 3 pushes up
    assert np.all(0.5 * (p1 + v1) + c[0] < 0)       # strip 4 pushes down
    _check_bounds(resp, case.kappa)


def test_leaving_the_partition_mid_run(case1):
    """A plan into the uncovered sector of Case 1 raises with the time and
    the concrete state, or stops there with outside='stop'."""
    case, asim = case1
    down = np.array([0.0, -3.0])
    with pytest.raises(cp.OutsideDomainError, match="outside='stop'") as info:
        asim.simulate(10.0, case.x1_0, case.x2_0, down)
    t_out = info.value.time
    assert 0 < t_out < 10 and info.value.state.shape == (6,)
    p = info.value.state[:2]
    assert abs(p[1] + abs(p[0])) < 1e-6          # on the sector's boundary
    resp = asim.simulate(10.0, case.x1_0, case.x2_0, down, outside="stop")
    assert resp.status == "outside"
    assert resp.time[-1] == pytest.approx(t_out, abs=1e-9)
    assert np.all(resp.error_norm <= resp.bound("trajectory"))


def test_non_injective_P_is_refused():
    case = cp.cases.case1()
    P = np.zeros((6, 2))
    P[0, :] = 1.0                                  # rank 1, not injective
    with pytest.raises(cp.MatchingError, match="injective"):
        cp.ApproximateSimulation(case.concrete, case.abstraction, P=P,
                                 K=case.K, L=case.L)


def test_nan_in_gain_is_refused():
    case = cp.cases.case1()
    K = [k.copy() for k in case.K]
    K[1][0, 0] = np.nan
    with pytest.raises(cp.ModelError, match="K of mode 1.*NaN"):
        cp.ApproximateSimulation(case.concrete, case.abstraction, K=K,
                                 L=case.L)


def test_foreign_certificate_is_refused(case1):
    """A certificate made for other gains says nothing about this loop."""
    case, asim = case1
    slow = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=[0.5 * k for k in case.K], L=case.L)
    with pytest.raises(cp.CertificateError, match="another joint system"):
        slow.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
                      certificate=asim.certificate)
    with pytest.raises(cp.CertificateError):
        slow.precision(case.x1_0, case.x2_0, 1.0, 1.0,
                       certificate=asim.certificate)
    # its own certificate, passed explicitly, is accepted
    resp = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
                         certificate=asim.certificate)
    assert resp.status == "completed"


def test_abstraction_with_offsets_is_refused():
    case = cp.cases.case2()
    ab = case.abstraction
    shifted = cp.PWASystem(ab.modes, ab.regions,
                           offsets=[[0.0, 0.0], [5.0, 0.0], [0.0, 0.0]])
    with pytest.raises(cp.ModelError, match="offsets in modes \\[1\\]"):
        cp.ApproximateSimulation(case.concrete, shifted, K=case.K, L=case.L)
    noisy = cp.PWASystem(ab.modes, ab.regions, disturbance_bound=0.1)
    with pytest.raises(cp.ModelError, match="disturbance_bound"):
        cp.ApproximateSimulation(case.concrete, noisy, K=case.K, L=case.L)


def test_paper_precision_needs_kappa_at_least_one(case1):
    case, asim = case1
    with pytest.raises(cp.ModelError, match="kappa >= 1"):
        asim.precision(case.x1_0, case.x2_0, 3.5, 3.1, kind="paper",
                       kappa=0.05)
    assert asim.precision(case.x1_0, case.x2_0, 3.5, 3.1, kind="paper",
                          kappa=1.0) >= asim.precision(
        case.x1_0, case.x2_0, 3.5, 3.1)
