"""The hypotheses of a plan's guarantee on a model from a nonlinear plant
(issue 21, item 3): the planner keeps the concrete state in x_range and
the interface's input in the cells' u_range with the certified bound as
margin, or refuses; the guarantee names them; a plant run that leaves a
box warns with a HypothesisWarning; save/load carries the new fields.

The plant is a pendulum q'' = -sin(q) + u on 4 cells of q in [-1, 1],
|q'| <= 1.5, |u| <= 1.5, with a rigorous (per-coordinate Hessian)
linearisation bound; the abstraction is a double integrator with P = I.
Every check below is computed here from the plant run, not taken from the
planner.
"""

import json
import warnings

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp
from ctrl_pwa.errors import HypothesisWarning
from ctrl_pwa.hierarchy.hypotheses import box_hypothesis

UMAX = 1.5
START = np.array([-0.6, 0.0])
TARGET = ([0.6], 0.35)


def pendulum(x, u):
    return np.array([x[1], -np.sin(x[0]) + u[0]])


def _model(method="rigorous"):
    H = np.zeros((2, 3, 3))
    H[1, 0, 0] = 1.0                  # |d2 f_1 / dq^2| = |sin q| <= 1
    return cp.pwa_from_nonlinear(
        pendulum, [np.linspace(-1.0, 1.0, 5)], u_range=([-UMAX], [UMAX]),
        x_range=([-1.0, -1.5], [1.0, 1.5]), bounded=True,
        hessian_bound=H, C=np.array([[1.0, 0.0]]))


def _asim(sys):
    ab = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    K = [np.array([[-sys.A(i)[1, 0] - 4.0, -4.0]])
         for i in range(sys.nmodes)]
    return cp.ApproximateSimulation(sys, ab, P=np.eye(2), K=K,
                                    L=np.array([[-1.0, -2.0]]))


@pytest.fixture(scope="module")
def setup():
    sys = _model()
    asim = _asim(sys)
    cert = asim.certify(lam=1.0)
    return sys, asim, cert


@pytest.fixture(scope="module")
def accepted(setup):
    _, asim, cert = setup
    return asim.plan(START, TARGET, 6.0, steps=20, certificate=cert)


def _plant_run(asim, p, T=6.0):
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        r = asim.simulate(T, p.x1_0, START, p.ubar, plant=pendulum)
    return r, [w.message for w in got
               if isinstance(w.message, HypothesisWarning)]


def test_model_records_its_boxes_and_method(setup):
    sys, asim, _ = setup
    assert sys.linearization_method == "rigorous"
    assert asim.linearization_method == "rigorous"
    lo, hi = sys.error_box[0]
    assert lo.tolist() == [-1.0, -1.5, -UMAX]
    assert hi.tolist() == [-0.5, 1.5, UMAX]
    # the paper's cases have none
    assert cp.cases.case1().concrete.error_box is None
    assert cp.cases.case1().concrete.linearization_method is None


def test_plan_without_the_box_leaves_it_and_the_plant_run_warns(setup):
    """The same task planned on a copy of the model that does not know its
    boxes: the true plant's input leaves u_range, and simulate(plant=)
    says when and in which cell."""
    sys, asim, cert = setup
    plain = cp.PWASystem(sys.modes, sys.regions, offsets=sys.offsets,
                         disturbance_bound=sys.disturbance_bound)
    blind = _asim(plain)
    p = blind.plan(START, TARGET, 6.0, steps=20, certificate=cert)
    assert p.error_box_slack is None
    r, warned = _plant_run(asim, p)
    assert np.abs(r.u1).max() > UMAX          # it really leaves the box
    assert not r.in_error_box.all()
    assert warned and warned[0].hypothesis == "error_box"
    k = int(np.argmax(~r.in_error_box))
    assert warned[0].time == pytest.approx(float(r.time[k]))
    assert warned[0].cell == int(r.active_pairs[k, 0])
    assert warned[0].field == "u[0]"
    assert f"cell {warned[0].cell}" in str(warned[0])


def test_accepted_plan_keeps_the_plant_in_the_box(setup, accepted):
    _, asim, _ = setup
    p = accepted
    assert p.feasible and p.certified and p.error_box_slack > 0
    r, warned = _plant_run(asim, p)
    assert r.in_error_box.all() and not warned
    assert np.abs(r.u1).max() <= UMAX
    assert np.abs(r.x1[1]).max() <= 1.5
    assert r.disturbance_ok
    # and the guarantee itself holds on the plant
    assert np.linalg.norm(r.y1[:, -1] - TARGET[0]) <= TARGET[1]


def test_guarantee_names_every_hypothesis(setup, accepted):
    sys, asim, cert = setup
    g = accepted.guarantee
    assert "||c(t)|| <= cbar" in g                    # disturbance set
    assert "S(x1_0, x2_0) <=" in g                    # initial set
    assert "state box" in g and "input box" in g      # the boxes
    assert "rigorous" in g and accepted.linearization_method == "rigorous"
    # the same model, declared as a sampled estimate
    sampled = cp.PWASystem(sys.modes, sys.regions, offsets=sys.offsets,
                           disturbance_bound=sys.disturbance_bound,
                           error_box=sys.error_box,
                           linearization_method="sampled")
    p = _asim(sampled).plan(START, TARGET, 6.0, steps=20, certificate=cert)
    assert "SAMPLED" in p.guarantee and "not a proof" in p.guarantee
    assert p.linearization_method == "sampled"
    # a model given as such
    case = cp.cases.case1()
    a1 = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                  K=case.K, L=case.L)
    a1.certify(lam=1.9)
    p1 = a1.plan(case.x2_0, ([3.0, 0.5], 1.0), 20.0, steps=20)
    assert "no state or input box" in p1.guarantee
    assert "no linearisation bound" in p1.guarantee


def test_plan_that_cannot_keep_the_box_is_refused(setup):
    """A target beyond x_range: no plan keeps the state box."""
    _, asim, cert = setup
    with pytest.raises(cp.PlanningError) as err:
        asim.plan(START, ([1.5], 0.3), 6.0, steps=20, certificate=cert)
    assert err.value.reason == "outside_error_box"
    assert "u_range" in str(err.value) and "x_range" in str(err.value)
    p = asim.plan(START, ([1.5], 0.3), 6.0, steps=20, certificate=cert,
                  raise_on_failure=False)
    assert not p.feasible and p.reason == "outside_error_box"


def test_infeasible_box_program_names_the_binding_row(setup):
    """The target lies beyond the state box: 1.5 - 0.3 > 1 = the upper
    limit of x[0] (x_range), so that row is the one the program cannot
    meet, by at least (1.2 - 1) / rX[0] in units of the bound; the message
    names it (not the worst row of the last feasible plan)."""
    _, asim, cert = setup
    with pytest.raises(cp.PlanningError) as err:
        asim.plan(START, ([1.5], 0.3), 6.0, steps=20, certificate=cert)
    msg = str(err.value)
    assert "is infeasible" in msg
    assert "The row it cannot meet" in msg
    assert "x[0] against its upper limit 1 (x_range)" in msg
    short = float(msg.split("short by ")[1].split(" ")[0])
    hyp = box_hypothesis(asim, cert)
    assert short >= (1.2 - 1.0) / hyp.rX[0] * (1 - 1e-6)


def test_error_box_is_validated():
    m = ct.ss([[-1.0]], [[1.0]], [[1.0]], 0)
    region = [([[1.0]], [-5.0])]
    with pytest.raises(cp.ModelError, match="lower bound"):
        cp.PWASystem([m], region, error_box=[([1.0, 0.0], [0.0, 1.0])])
    with pytest.raises(cp.DimensionError, match="2"):
        cp.PWASystem([m], region, error_box=[([0.0], [1.0])])
    with pytest.raises(cp.ModelError, match="rigorous"):
        cp.PWASystem([m], region, linearization_method="proven")


def test_save_load_carries_the_hypotheses(setup, tmp_path):
    sys, asim, _ = setup
    back = cp.load(cp.save(sys, tmp_path / "sys.json"))
    assert back.linearization_method == "rigorous"
    for (a, b), (c, d) in zip(back.error_box, sys.error_box):
        assert np.array_equal(a, c) and np.array_equal(b, d)
    a2 = cp.load(cp.save(asim, tmp_path / "asim.json"))
    assert a2.linearization_method == "rigorous"
    assert a2.certificate is not None
    # a file without them (an older file, a model given as such) loads
    # with None
    plain = cp.cases.case1().concrete
    assert cp.load(cp.save(plain, tmp_path / "p.json")).error_box is None


def _tamper(path, edit):
    doc = json.loads(path.read_text())
    edit(doc["content"]["data"])
    doc["sha256"] = cp.io.saving._checksum(doc["content"])
    path.write_text(json.dumps(doc))


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(linearization_method="proven"),
     "linearization_method"),
    (lambda d: d.update(linearization_method=True), "linearization_method"),
    (lambda d: d["error_box"][0]["__tuple__"][0].__setitem__(0, 9.0),
     r"error_box\[0\].*lower bound"),
    (lambda d: d["error_box"][0]["__tuple__"][1].__setitem__(
        0, {"__float__": "nan"}), r"error_box\[0\]"),
    (lambda d: d["error_box"].pop(), r"error_box"),
    (lambda d: d.update(error_boxes=[]), "unknown key"),
])
def test_tampered_hypotheses_are_refused(setup, tmp_path, edit, match):
    sys, _, _ = setup
    path = tmp_path / "sys.json"
    cp.save(sys, path)
    _tamper(path, edit)
    with pytest.raises(cp.ModelError, match=match):
        cp.load(path)
