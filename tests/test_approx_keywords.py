"""python-control's keywords on ApproximateSimulation.simulate, as on
PWASystem.simulate (issue 24, item 8): same run as the positional call,
and every alias pair refused when both are given."""

import inspect

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp


@pytest.fixture(scope="module")
def asim():
    """Two scalar modes split at x = 0, tracked by an integrator."""
    m0 = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    m1 = ct.ss([[1.0]], [[2.0]], [[1.0]], [[0.0]])
    sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])],
                       disturbance_bound=0.1)
    a = cp.ApproximateSimulation(
        sys, ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]]), L=[[-1.0]])
    a.certify(lam=1.0)
    return a


T = np.linspace(0.0, 2.0, 21)
U = 0.8 + 0.1 * T                      # samples of the plan at T


def test_names_of_input_output_response_are_accepted():
    ours = set(inspect.signature(cp.ApproximateSimulation.simulate).parameters)
    theirs = set(inspect.signature(ct.input_output_response).parameters)
    shared = {"timepts", "inputs", "initial_state", "params", "squeeze",
              "solve_ivp_kwargs"}
    assert shared <= theirs and shared <= ours
    assert {"T", "U", "X0", "return_x", "return_states",
            "solve_ivp_method"} <= ours
    pwa = set(inspect.signature(cp.PWASystem.simulate).parameters)
    assert {"timepts", "initial_state", "X0", "inputs", "U",
            "params"} <= ours & pwa


def test_python_control_call_is_the_positional_run(asim):
    ref = asim.simulate(T, [-1.2], [-1.0], (T, U[:, None]))
    for kw in ({"timepts": T, "initial_state": [-1.2, -1.0], "inputs": U},
               {"timepts": T, "X0": np.array([-1.2, -1.0]),
                "U": U[None, :]}):
        r = asim.simulate(**kw)
        np.testing.assert_array_equal(r.time, ref.time)
        np.testing.assert_allclose(r.states, ref.states, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.beta, ref.beta, rtol=0, atol=1e-12)


def test_defaults_are_zero_as_in_python_control(asim):
    r = asim.simulate(timepts=T[:5], initial_state=[0.5, 0.0])
    assert np.all(r.x2 == 0.0) and np.all(np.asarray(r.inputs) == 0.0)
    r0 = asim.simulate(0.2, [0.5])             # x2_0 and ubar default 0
    assert r0.x2[0, 0] == 0.0


def test_squeeze_return_x_and_solver_keywords(asim):
    r = asim.simulate(T, [-1.2], [-1.0], 0.8, squeeze=False)
    assert np.shape(r.inputs) == (1, r.time.size)      # with the switch
    r = asim.simulate(T, [-1.2], [-1.0], 0.8, squeeze=True)
    assert np.shape(r.inputs) == (r.time.size,)
    assert len(tuple(asim.simulate(T, [-1.2], [-1.0], 0.8))) == 3
    t, y = asim.simulate(T, [-1.2], [-1.0], 0.8, return_x=False)
    assert y.shape == (2, t.size)
    a = asim.simulate(T, [-1.2], [-1.0], 0.8, rtol=1e-10, method="DOP853")
    b = asim.simulate(T, [-1.2], [-1.0], 0.8,
                      solve_ivp_kwargs={"rtol": 1e-10},
                      solve_ivp_method="DOP853")
    np.testing.assert_array_equal(a.states, b.states)
    assert asim.simulate(T, [-1.2], [-1.0], 0.8, params={}).success


@pytest.mark.parametrize("kw, match", [
    ({"T": T, "timepts": T}, "T and timepts"),
    ({"T": T, "x1_0": [-1.2], "initial_state": [-1.2, -1.0]},
     "x1_0/x2_0 and as initial_state"),
    ({"T": T, "initial_state": [-1.2, -1.0], "X0": [-1.2, -1.0]},
     "initial_state and X0"),
    ({"T": T, "ubar": 0.8, "inputs": 0.8}, "ubar and inputs"),
    ({"T": T, "inputs": 0.8, "U": 0.8}, "inputs and U"),
    ({"T": T, "params": {"k": 1.0}}, "not parameters"),
    ({"T": T, "return_x": True, "return_states": True}, "return_x and"),
    ({"T": T, "solve_ivp_kwargs": {"first_step": 0.1}}, "first_step"),
    ({"T": T, "rtol": 1e-6, "solve_ivp_kwargs": {"rtol": 1e-8}}, "once"),
    ({"T": T, "method": "RK45", "solve_ivp_method": "RK45"}, "twice"),
    ({}, "needs the time"),
])
def test_conflicting_or_unknown_keywords(asim, kw, match):
    with pytest.raises(cp.SimulationError, match=match):
        asim.simulate(**kw)


def test_wrong_joint_state_size(asim):
    with pytest.raises(cp.PWAError, match="initial_state"):
        asim.simulate(T, initial_state=[1.0, 2.0, 3.0])


def test_simulate_refuses_a_typo_before_certifying(monkeypatch):
    """An unknown option is refused before the default certificate is
    computed (a typo must not cost a lambda search), and the message lists
    simulate's options without breakpoints and mode_labels, which simulate
    sets itself."""
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)

    def no_certify(*args, **kwargs):
        raise AssertionError("simulate certified before checking options")

    monkeypatch.setattr(asim, "resolve_certificate", no_certify)
    with pytest.raises(cp.SimulationError) as err:
        asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar, rtoll=1e-6)
    msg = str(err.value)
    assert "rtoll" in msg and "rtol" in msg and "plant" in msg
    assert "mode_labels" not in msg and "breakpoints" not in msg


@pytest.mark.parametrize("kw", [{"certificate": None}, {"T": 2.0},
                                {"x1_0": [0.0], "ubar": None}])
def test_response_reach_bound_refuses_what_the_run_fixes(asim, kw):
    # these came out as a bare TypeError ("got multiple values for
    # keyword argument") from inside the facade
    r = asim.simulate(0.5, [0.2], [0.0], lambda t: 0.5)
    with pytest.raises(cp.ReachError) as err:
        r.reach_bound(**kw)
    for name in kw:
        assert repr(name) in str(err.value)
    assert "asim.reach_bound" in str(err.value)
