"""python-control's conventions: keywords, input interpolation, gain sign,
the deprecated names."""

import warnings

import control as ct
import numpy as np
import pytest

import ctrl_pwa as cp

TIGHT = dict(rtol=1e-11, atol=1e-13)


def io_response(sys, t, u, x0):
    """python-control's own run, with tight integrator tolerances."""
    return ct.input_output_response(sys, t, u, x0, solve_ivp_kwargs=TIGHT)


def oscillator():
    return ct.ss([[0.0, 1.0], [-2.0, -0.5]], [[0.0], [1.0]], [[1.0, 0.0]],
                 [[0.0]])


def test_issue_ramp_ends_where_python_control_ends():
    # the issue's example: x' = u, u = t sampled, x(0) = -1
    one = cp.PWASystem([ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])],
                       [cp.Polyhedron.universe(1)])
    t = np.linspace(0.0, 2.0, 5)
    io = io_response(one, t, t, [-1.0])
    r = one.simulate(timepts=t, inputs=t, initial_state=[-1.0])
    assert io.states[0, -1] == pytest.approx(1.0, abs=1e-9)
    assert r.states[0, -1] == pytest.approx(1.0, abs=1e-9)
    # held piecewise constant: -1 + sum of u_k dt = 0.5 (tight tolerances:
    # the last Runge-Kutta stage sees the jump of u at the final time)
    z = one.simulate(t, [-1.0], inputs=(t, t), input_hold="zoh", **TIGHT)
    assert z.states[0, -1] == pytest.approx(0.5, abs=1e-9)


def test_ramp_one_mode_same_trajectory_as_input_output_response():
    sys = cp.PWASystem([oscillator()], [cp.Polyhedron.universe(2)])
    t = np.linspace(0.0, 6.0, 13)
    u = np.r_[np.linspace(0.0, 3.0, 7), np.linspace(2.0, -1.0, 6)]  # kinks
    x0 = [0.5, -0.2]
    io = io_response(sys, t, u, x0)
    r = sys.simulate(timepts=t, U=u, X0=x0, **TIGHT)
    np.testing.assert_array_equal(r.time, t)
    np.testing.assert_allclose(r.states, io.states, rtol=0, atol=1e-8)
    np.testing.assert_allclose(r.inputs, io.inputs, rtol=0, atol=1e-14)
    # every sample time ends a segment (the slope of u jumps there)
    assert r.stats["segments"] == t.size - 1
    # held piecewise constant, the same samples give another trajectory
    z = sys.simulate(timepts=t, U=u, X0=x0, input_hold="zoh", **TIGHT)
    assert np.max(np.abs(z.states - io.states)) > 1e-2


def continuous_two_modes():
    """p' = v; v' = -p - v/2 + u for p <= 1 and -0.2 (p - 1) - 1 - v/2 + u
    for p >= 1: the field is continuous across p = 1, so python-control's
    integrator (which picks the mode at every evaluation) is accurate."""
    m0 = ct.ss([[0.0, 1.0], [-1.0, -0.5]], [[0.0], [1.0]], [[1.0, 0.0]],
               [[0.0]])
    m1 = ct.ss([[0.0, 1.0], [-0.2, -0.5]], [[0.0], [1.0]], [[1.0, 0.0]],
               [[0.0]])
    return cp.PWASystem([m0, m1], [([[-1.0, 0.0]], [-1.0]),
                                   ([[1.0, 0.0]], [1.0])],
                        offsets=[[0.0, 0.0], [0.0, -0.8]])


def test_ramp_multi_mode_breakpoints_inside_modes():
    sys = continuous_two_modes()
    t = np.linspace(0.0, 8.0, 9)
    u = np.array([0.0, 1.0, 2.0, 2.5, 1.0, 0.0, -1.0, -1.0, 0.0])
    x0 = [0.0, 0.0]
    io = io_response(sys, t, u, x0)
    r = sys.simulate(timepts=t, inputs=u, initial_state=x0, **TIGHT)
    assert len(r.switches) >= 2                # it crosses p = 1 and back
    sw = np.array([s.time for s in r.switches])
    # the input's breakpoints fall inside modes, not at switching times
    assert np.min(np.abs(sw[:, None] - t[None, 1:-1])) > 0.05
    keep = np.r_[True, np.diff(r.time) > 0]      # drop the switch doubles
    req = np.isin(r.time, t) & keep
    np.testing.assert_allclose(r.time[req], t)
    np.testing.assert_allclose(r.states[:, req], io.states, rtol=0,
                               atol=1e-8)


def test_keyword_aliases_and_errors():
    sys = cp.PWASystem([oscillator()], [cp.Polyhedron.universe(2)])
    t = np.linspace(0.0, 1.0, 5)
    a = sys.simulate(t, [1.0, 0.0], inputs=1.0)
    for kw in (dict(timepts=t, initial_state=[1.0, 0.0], inputs=1.0),
               dict(T=t, X0=[1.0, 0.0], U=1.0),
               dict(timepts=t, X0=[1.0, 0.0], U=1.0, params={})):
        b = sys.simulate(**kw)
        np.testing.assert_array_equal(a.states, b.states)
    zero = sys.simulate(t)                      # initial state 0 by default
    np.testing.assert_array_equal(zero.states, 0.0)
    with pytest.raises(cp.SimulationError, match="T and timepts"):
        sys.simulate(1.0, timepts=t)
    with pytest.raises(cp.SimulationError, match="x0 and X0"):
        sys.simulate(t, [0.0, 0.0], X0=[0.0, 0.0])
    with pytest.raises(cp.SimulationError, match="inputs and U"):
        sys.simulate(t, inputs=1.0, U=1.0)
    with pytest.raises(cp.SimulationError, match="needs the time"):
        sys.simulate(x0=[0.0, 0.0])
    with pytest.raises(cp.SimulationError, match=r"params \['k'\]"):
        sys.simulate(t, params={"k": 1.0})
    with pytest.raises(cp.SimulationError, match="input_hold"):
        sys.simulate(t, input_hold="foh")


def lqr_gains(case):
    Ks = [ct.lqr(case.concrete.A(i), case.concrete.B(i), np.eye(6),
                 np.eye(2))[0] for i in range(case.concrete.nmodes)]
    ab = case.abstraction
    L = ct.lqr(ab.A, ab.B, np.eye(ab.nstates), np.eye(ab.ninputs))[0]
    return Ks, L


def test_lqr_gain_with_python_control_convention_equals_paper_negated():
    case = cp.cases.case1()
    Ks, L = lqr_gains(case)
    pc = cp.ApproximateSimulation(case.concrete, case.abstraction, K=Ks,
                                  L=L, gain_convention="python-control")
    paper = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                     K=[-K for K in Ks], L=-L)
    assert pc.pairs == paper.pairs
    for a, b in zip(pc.K + pc.L, paper.K + paper.L):
        assert np.array_equal(a, b)
    for p in paper.pairs:
        assert np.array_equal(pc.R[p], paper.R[p])
        assert np.array_equal(pc.Q[p], paper.Q[p])
        for f in ("A_prime", "B1", "B2", "C_prime"):
            assert np.array_equal(getattr(pc.joint(*p), f),
                                  getattr(paper.joint(*p), f))
    # the stored gains stabilise in the paper's sign
    for i, K in enumerate(pc.K):
        assert cp.is_hurwitz(case.concrete.A(i) + case.concrete.B(i) @ K)


def test_sign_flipped_gain_error_says_what_to_do():
    case = cp.cases.case1()
    Ks, L = lqr_gains(case)
    with pytest.raises(cp.GainError,
                       match="gain_convention='python-control'") as err:
        cp.ApproximateSimulation(case.concrete, case.abstraction, K=Ks,
                                 L=-L)
    assert "pass -K" in str(err.value) and "(paper mode 1)" in str(err.value)
    with pytest.raises(cp.GainError, match="L has the opposite sign"):
        cp.ApproximateSimulation(case.concrete, case.abstraction,
                                 K=[-K for K in Ks], L=L)
    with pytest.raises(cp.GainError, match="Pass -K, or use"):
        cp.ApproximateSimulation(case.concrete, case.abstraction,
                                 K=[-K for K in Ks], L=L,
                                 gain_convention="python-control")
    with pytest.raises(cp.GainError, match="gain_convention must be"):
        cp.ApproximateSimulation(case.concrete, case.abstraction,
                                 gain_convention="matlab")


def test_corrected_bound_names():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.0)
    with pytest.warns(DeprecationWarning, match="Certificate.precision"):
        old = cert.corrected_bound(0.2, 1.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = cert.precision(0.2, 1.0, 1.0)
        series = cp.corrected_bound(cert, [0.2, 0.1, 0.0], 1.0, 1.0)
        scalar = cp.precision(cert, 0.2, 1.0, 1.0)
    # independent: sqrt(m) + 2 dbar / lambda from the certificate's gains
    dbar = max(g1 * 1.0 + g2 * cert.joints[p].c_bound + g3 * 1.0
               for p in cert.pairs for g1, g2, g3 in [cert.gains(p)])
    expect = max(0.2, np.sqrt(cert.m_max) + 2 * dbar / cert.lam)
    assert old == new == scalar == pytest.approx(expect, rel=1e-12)
    np.testing.assert_array_equal(series, np.full(3, new))


def test_approx_simulate_interpolates_sampled_plan_linearly():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    tp = np.linspace(0.0, 1.0, 6)
    vals = np.array([case.ubar(t) for t in tp])        # (6, 2)

    def interp(t):                                     # independent: numpy
        return np.array([np.interp(t, tp, vals[:, k]) for k in range(2)])

    t = np.linspace(0.0, 1.0, 11)
    lin = asim.simulate(t, case.x1_0, case.x2_0, (tp, vals), **TIGHT)
    ref = asim.simulate(t, case.x1_0, case.x2_0, interp, **TIGHT)
    zoh = asim.simulate(t, case.x1_0, case.x2_0, (tp, vals),
                        input_hold="zoh", **TIGHT)
    np.testing.assert_allclose(lin.states, ref.states, rtol=0, atol=1e-8)
    assert np.max(np.abs(zoh.states - ref.states)) > 1e-3
