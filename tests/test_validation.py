"""Typed errors with accurate messages for bad arguments (issue 19, items
3, 4, 5, 10 and 11): every reproducer of those items as a test.

The load reproducers (item 3 and the malformed files of item 10) are in
tests/test_load_tampering.py.
"""

import dataclasses
import inspect
import math
import re

import control as ct
import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa import config


@pytest.fixture(autouse=True)
def _restore():
    yield
    cp.reset_defaults()


@pytest.fixture(scope="module")
def case1():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.9)
    return case, asim


# ---------------------------------------------------------------------------
# item 4: set_defaults validates every key against one table
# ---------------------------------------------------------------------------
def test_the_table_covers_every_key_and_the_factory_values_pass():
    assert set(config._RULES) == set(cp.defaults)
    for key, value in config._factory.items():
        assert config._check_value(key, value) == value
        assert cp.default_range(key)


@pytest.mark.parametrize("module, kw", [
    ("certificate", {"verify_rtol": math.inf}),      # let M/1e6 verify
    ("block_sdp", {"max_iter": 2.5}),
    ("planning", {"check_rtol": 1e9}),
    ("certificate", {"verify_rtol": 1.0}),
    ("certificate", {"lmi_margin": 0.0}),
    ("block_sdp", {"max_iter": 0}),
    ("block_sdp", {"max_iter": 80.0}),
    ("block_sdp", {"max_iter": True}),
    ("pair_decay", {"fraction": 1.5}),
    ("certificate", {"scaling_spread": 0.5}),
    ("certificate", {"balance_min_spread": math.nan}),
    ("certificate", {"balance_min_spread": -math.inf}),
    ("hybrid", {"atol": math.nan}),
    ("hybrid", {"event_tol": "1e-9"}),
    # inf is not "the check off" here: the stop rule would end the search
    # after its first bracket, so a finite fraction >= 0 is asked for
    ("certificate", {"lam_search_stop_rtol": math.inf}),
    ("certificate", {"lam_search_stop_rtol": -1e-3}),
])
def test_out_of_range_values_are_refused(module, kw):
    before = dict(cp.defaults)
    with pytest.raises(cp.DefaultsError) as err:
        cp.set_defaults(module, **kw)
    (name, value), = kw.items()
    msg = str(err.value)
    assert f"{module}.{name}" in msg and repr(value) in msg
    assert cp.default_range(f"{module}.{name}").split(" (")[0] in msg
    assert cp.defaults == before


def test_verify_rtol_inf_no_longer_lets_a_scaled_M_verify(case1):
    """The reproducer: with verify_rtol = inf, M/1e6 verified (precision
    1000x too small)."""
    _, asim = case1
    cert = asim.certificate
    small = dataclasses.replace(
        cert, M={p: M / 1e6 for p, M in cert.M.items()})
    assert not small.verify(raise_on_failure=False).ok
    with pytest.raises(cp.DefaultsError):
        cp.set_defaults("certificate", verify_rtol=math.inf)
    assert not small.verify(raise_on_failure=False).ok


def test_stop_rule_range_names_no_inf():
    text = cp.default_range("certificate.lam_search_stop_rtol")
    assert text.startswith("a finite real number >= 0") and "inf" not in text


def test_a_spread_ratio_may_be_inf_to_turn_the_check_off():
    cp.set_defaults("certificate", balance_min_spread=math.inf)
    assert cp.defaults["certificate.balance_min_spread"] == math.inf


def test_item_assignment_is_checked_too():
    with pytest.raises(cp.DefaultsError, match="block_sdp.max_iter"):
        cp.defaults["block_sdp.max_iter"] = 2.5
    with pytest.raises(cp.DefaultsError, match="unknown default"):
        cp.defaults["block_sdp.nope"] = 1
    with pytest.raises(cp.DefaultsError):
        del cp.defaults["block_sdp.tol"]
    cp.defaults["block_sdp.max_iter"] = 50
    assert cp.defaults["block_sdp.max_iter"] == 50
    cp.reset_defaults()
    assert cp.defaults["block_sdp.max_iter"] == 80


@pytest.mark.parametrize("module", [None, 3, ("polyhedron",)])
def test_module_must_be_a_string(module):
    with pytest.raises(cp.DefaultsError, match="module must be a module name"):
        cp.set_defaults(module, contains_rtol=1e-9)


def test_unknown_key_names_the_known_ones():
    with pytest.raises(cp.DefaultsError, match="known keys of 'block_sdp'"):
        cp.set_defaults("block_sdp", max_iters=10)


# ---------------------------------------------------------------------------
# items 2/5: margin <= 0 refused; lam must be a number
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("margin", [0.0, -1e-7, 0, math.nan, "1e-7"])
@pytest.mark.parametrize("method", ["monolithic", "constraint_generation"])
def test_certify_refuses_margin_zero_and_below(case1, margin, method):
    """Certificates certified with margin=0 were false at 50 digits (8 of 8
    tried)."""
    _, asim = case1
    with pytest.raises(cp.ModelError, match="margin"):
        asim.certify(lam=1.0, margin=margin, method=method)


@pytest.mark.parametrize("lam", ["1", True, b"1", [1.0]])
def test_certify_refuses_a_lam_that_is_not_a_number(case1, lam):
    _, asim = case1
    with pytest.raises(cp.ModelError, match="lam must be a real number"):
        asim.certify(lam=lam)


def test_certify_constraint_generation_refuses_a_string_lam(case1):
    _, asim = case1
    joints = [asim.joint(*p) for p in asim.pairs]
    with pytest.raises(cp.ModelError, match="lam must be a real number"):
        cp.certify_constraint_generation(joints, "1")


@pytest.mark.parametrize("lam", [math.nan, math.inf, -1.0, "x"])
def test_verify_with_a_bad_lam_is_typed(case1, lam):
    """verify with lam = NaN raised a raw LinAlgError."""
    _, asim = case1
    bad = dataclasses.replace(asim.certificate, lam=lam)
    rep = bad.verify(raise_on_failure=False)
    assert not rep.ok and rep.worst[1] == "lam"
    with pytest.raises(cp.CertificateError, match="lam must be a finite"):
        bad.verify()


# ---------------------------------------------------------------------------
# item 10: plan and falsify
# ---------------------------------------------------------------------------
TARGET = ([3.0, 0.5], 1.0)


@pytest.mark.parametrize("kw, match", [
    (dict(target=cp.Polyhedron([[1.0, 0.0], [-1.0, 0.0]], [1.0, 0.0])),
     "target Polyhedron is empty"),
    (dict(steps=math.nan), "steps must be an integer >= 1, got nan"),
    (dict(steps=2.5), "steps must be an integer"),
    (dict(nsub=math.nan), "nsub must be an integer >= 1, got nan"),
    (dict(obstacles=None), "obstacles must be a sequence"),
    (dict(max_iter=0), "max_iter must be an integer"),
    (dict(settle="0.3"), "settle must be a real number"),
    (dict(margin=None), "numeric margin"),
])
def test_plan_bad_arguments(case1, kw, match):
    case, asim = case1
    target = kw.pop("target", TARGET)
    with pytest.raises(cp.ModelError, match=match):
        asim.plan(case.x2_0, target, 20.0, **dict(dict(steps=40), **kw))


@pytest.mark.parametrize("kw, match", [
    (dict(n_starts=math.nan), "n_starts must be an integer >= 1, got nan"),
    (dict(n_grid=0), "n_grid must be an integer >= 2, got 0"),
    (dict(n_grid=-5), "n_grid must be an integer >= 2, got -5"),
    (dict(n_pieces=0, method="random"), "n_pieces must be an integer"),
    (dict(seed="x"), "seed must be None, an integer"),
    (dict(budget=0.5, method="random"), "budget must be an integer"),
])
def test_falsify_bad_arguments(case1, kw, match):
    case, asim = case1
    with pytest.raises(cp.PWAError, match=match):
        asim.falsify(3.0, case.x1_0, case.x2_0, case.ubar, **kw)


# ---------------------------------------------------------------------------
# item 11: messages that send the user the right way
# ---------------------------------------------------------------------------
def _pvtol_x_channel():
    """The x-channel of python-control's PVTOL linearised at hover (states
    x, theta, xdot, thetadot; damping -c/m on xdot; F1 drives both xddot
    and thetaddot), outputs (x, theta), against two undamped double
    integrators."""
    m, J, r, g, c = 4.0, 0.0475, 0.25, 9.8, 0.05
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 1], A[2, 2] = -g, -c / m
    B = np.array([[0.0], [0.0], [1 / m], [r / J]])
    plant = ct.ss(A, B, np.eye(2, 4), 0)
    F = np.zeros((4, 4))
    F[0, 2] = F[1, 3] = 1.0
    abst = ct.ss(F, np.eye(4)[:, 2:], np.eye(2, 4), 0)
    return cp.PWASystem([plant], [cp.Polyhedron.universe(4)]), abst


def _matching_error(abstraction):
    conc, _ = _pvtol_x_channel()
    with pytest.raises(cp.MatchingError) as err:
        cp.ApproximateSimulation(conc, abstraction)
    return err.value


def test_matching_error_for_a_linear_abstraction():
    _, abst = _pvtol_x_channel()
    err = _matching_error(abst)
    msg = str(err)
    assert "exact=False" not in msg
    assert "linear abstraction" in msg and "PWA abstraction" not in msg
    assert len(msg) < 1200, len(msg)          # was 1721 characters
    # the largest entries, with the term they belong to
    assert err.entries and len(err.entries) <= 3
    term, pair, row, col, value = err.entries[0]
    assert term in ("A", "C") and pair == (0, 0)
    assert f"{term}-equation [row {row}, col {col}] = {value:.3g}" in msg
    assert "A-equation [row 2, col 1]" in msg     # -g theta in the xdot row
    assert "P F_j = A_i P + B_i Q_ij" in msg and "H_j = C_i P" in msg
    values = [abs(e[4]) for e in err.entries]
    assert values == sorted(values, reverse=True)


def test_matching_error_for_a_pwa_abstraction_says_pwa():
    _, abst = _pvtol_x_channel()
    err = _matching_error(cp.PWASystem([abst], [cp.Polyhedron.universe(4)]))
    msg = str(err)
    assert "PWA abstraction" in msg and "exact=False" not in msg
    assert err.entries


def test_solve_matching_names_the_entries():
    conc, abst = _pvtol_x_channel()
    with pytest.raises(cp.MatchingError) as err:
        cp.solve_matching(conc, abst)
    assert "linear abstraction" in str(err.value)
    assert "Largest residual entries" in str(err.value)


def test_linearization_error_does_not_advise_hessian_bound_zero():
    """With a numerical Jacobian on an unbounded coordinate the advice was
    hessian_bound=0; it names what makes the box finite, and the advice
    works."""
    def f(x, u):
        return np.array([x[1], -np.sin(x[0]) + u[0]])

    grid = dict(coords=[0], nstates=2, ninputs=1, u_range=([-1.0], [1.0]))
    edges = [np.linspace(-1, 1, 3)]
    for kw in ({}, {"hessian_bound": 1.0}):
        # x[1] is not gridded: bounded=True would not help
        with pytest.raises(cp.LinearizationError) as err:
            cp.pwa_from_nonlinear(f, edges, bounded=True, **grid, **kw)
        msg = str(err.value)
        assert "hessian_bound=0" not in msg
        assert "state coordinate 1" in msg and "x_range" in msg
        assert "bounded=True does not bound it" in msg
        # x[0] is gridded: bounded=True is advised
        with pytest.raises(cp.LinearizationError) as err:
            cp.pwa_from_nonlinear(f, edges, x_range=([-np.inf, -2.0],
                                                     [np.inf, 2.0]),
                                  **grid, **kw)
        msg = str(err.value)
        assert "hessian_bound=0" not in msg
        assert "state coordinate 0" in msg and "bounded=True" in msg
        # and it works
        cp.pwa_from_nonlinear(f, edges, x_range=([-np.inf, -2.0],
                                                 [np.inf, 2.0]),
                              bounded=True, **grid, **kw)


# ---------------------------------------------------------------------------
# meta-test: no message advises a keyword its entry point does not take
# ---------------------------------------------------------------------------
_KEYWORD = re.compile(r"(?<![\w.\['\"])([A-Za-z_]\w*)=(?!=)")


def _accepted(*funcs):
    out = set()
    for f in funcs:
        out |= set(inspect.signature(f).parameters)
    return out


def _reproducers(case, asim):
    conc, abst = _pvtol_x_channel()
    pwa_abst = cp.PWASystem([abst], [cp.Polyhedron.universe(4)])
    asim_kw = _accepted(cp.ApproximateSimulation)
    plan_kw = _accepted(cp.plan)
    fals_kw = _accepted(cp.falsify)
    cert_kw = _accepted(cp.certify, asim.certify)
    nl_kw = _accepted(cp.pwa_from_nonlinear)
    empty = cp.Polyhedron([[1.0, 0.0], [-1.0, 0.0]], [1.0, 0.0])

    def f(x, u):
        return np.array([x[1], -np.sin(x[0]) + u[0]])

    yield asim_kw, lambda: cp.ApproximateSimulation(conc, abst)
    yield asim_kw, lambda: cp.ApproximateSimulation(conc, pwa_abst)
    yield (_accepted(cp.solve_matching),
           lambda: cp.solve_matching(conc, abst))
    yield nl_kw, lambda: cp.pwa_from_nonlinear(
        f, [np.linspace(-1, 1, 3)], coords=[0], nstates=2, ninputs=1,
        u_range=([-1.0], [1.0]))
    for kw in (dict(target=empty), dict(steps=math.nan),
               dict(nsub=math.nan), dict(obstacles=None)):
        target = kw.pop("target", TARGET)
        yield plan_kw, lambda kw=kw, t=target: asim.plan(
            case.x2_0, t, 20.0, **kw)
    for kw in (dict(n_starts=math.nan), dict(n_grid=0), dict(n_grid=-5),
               dict(n_pieces=0, method="random"), dict(seed="x")):
        yield fals_kw, lambda kw=kw: asim.falsify(
            3.0, case.x1_0, case.x2_0, case.ubar, **kw)
    for kw in (dict(lam=1.0, margin=0.0), dict(lam="1")):
        yield cert_kw, lambda kw=kw: asim.certify(**kw)
    yield (set(), lambda: dataclasses.replace(
        asim.certificate, lam=math.nan).verify())
    yield set(), lambda: cp.set_defaults(None, x=1)
    yield set(), lambda: cp.set_defaults("certificate", verify_rtol=math.inf)


def test_no_message_advises_a_keyword_the_entry_point_does_not_take(case1):
    case, asim = case1
    seen = 0
    for accepted, call in _reproducers(case, asim):
        with pytest.raises(cp.PWAError) as err:
            call()
        msg = str(err.value)
        named = set(_KEYWORD.findall(msg))
        assert named <= accepted, (msg, named - accepted)
        seen += 1
    assert seen == 18


def test_the_keyword_pattern_finds_advice():
    assert _KEYWORD.findall("or use exact=False to keep") == ["exact"]
    assert _KEYWORD.findall("pass P= to check it") == ["P"]
    assert _KEYWORD.findall("(budget max_pairings=10)") == ["max_pairings"]
    assert _KEYWORD.findall("rtol = 1e-08, defaults['a.b']=1") == []
