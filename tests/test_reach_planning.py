"""Planning with the reach bound (``plan(..., margin="reach")``,
`ctrl_pwa.hierarchy.reach.reach_margins`) and seeding the falsification
from a reach bound (``falsify(..., seed_from=rb)``).

Every check is independent of the planner's own bound: the closed loop is
simulated under the worst disturbances for the plan (the adjoint one that
pushes y_1(T) out of the target, and the falsifier's), and the distance of
y_1(T) to the target centre is measured directly.  Short horizons and a
coarse reach grid keep the file under a few seconds.
"""

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.falsification import (GridDisturbance,
                                              adjoint_disturbance)
from ctrl_pwa.hierarchy.reach import reach_margins

T = 5.0
RADIUS = 0.5


@pytest.fixture(scope="module")
def reach_plan():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.9)
    c = np.asarray(case.target[0], float)
    x2_0 = c + np.array([-1.0, 0.3])
    p = asim.plan(x2_0, (c, RADIUS), T, steps=10, margin="reach",
                  reach_options=dict(dt=0.02))
    return asim, c, x2_0, p


def test_reach_plan_is_certified_and_sound(reach_plan):
    asim, c, x2_0, p = reach_plan
    assert p.kind == "reach" and p.feasible and p.certified
    rb = p.reach
    assert rb.sound_everywhere and rb.windows == []
    # the margin covers the bound at T, and the plan's y_2(T) is inside the
    # target shrunk by it
    assert rb.node_bound[-1] == p.bound[-1] <= p.margin < RADIUS
    yT = p.response.outputs[:, -1]
    assert np.linalg.norm(yT - c) <= RADIUS - p.margin + 1e-6
    assert "reach bound" in p.guarantee and "sound everywhere" in \
        p.guarantee


def test_reach_plan_ends_in_target_under_the_worst_disturbances(reach_plan):
    asim, c, x2_0, p = reach_plan
    rb = p.reach
    grid = rb.time
    # the worst disturbance at T for the bound's worst direction (the
    # adjoint along the nominal pairs, Proposition F1): it attains the
    # bound at T up to its margins, so a margin 2 % too small would fail
    z = rb.worst_direction(T)
    sched = (rb.nominal.time, rb.nominal.active_pairs[:, 0])
    W, _ = adjoint_disturbance(asim, sched, z, T, grid)
    r = asim.simulate(grid, p.x1_0, x2_0, p.ubar, disturbance=GridDisturbance(
        grid, W, kind="linear").as_signal(W.shape[1]))
    assert r.disturbance_ok
    assert z @ r.error[:, -1] >= 0.98 * rb.node_bound[-1]
    assert np.linalg.norm(r.y1[:, -1] - c) <= RADIUS
    # and more than the margin pushes it out: the target is not loose
    assert np.linalg.norm(r.y1[:, -1] - c) >= RADIUS - 0.05
    # the falsifier's worst disturbance (largest max ||e||) for the plan
    res = asim.falsify(T, p.x1_0, x2_0, p.ubar, n_starts=1, max_iter=2,
                       seed=0)
    y1T = res.response.y1[:, -1]
    assert np.linalg.norm(y1T - c) <= RADIUS
    assert np.all(res.response.error_norm <= rb.at(res.response.time))


def test_reach_margins_refine_the_plan_grid(reach_plan):
    asim, c, x2_0, p = reach_plan
    m = reach_margins(asim, T, p.x1_0, x2_0, p.ubar, 10, [0.0, 2.5, T],
                      dt=0.1)
    rb = m.reach
    assert rb.step_bound.size == 10 * 5       # h = 0.5 refined 5 times
    assert np.allclose(m.per_interval,
                       rb.step_bound.reshape(10, 5).max(axis=1))
    assert m.at_T == rb.node_bound[-1] <= m.per_interval[-1]
    assert np.allclose(m.at_times[:2], rb.at([0.0, 2.5]))
    assert m.at_times[2] == m.at_T
    with pytest.raises(cp.ReachError, match="steps"):
        reach_margins(asim, T, p.x1_0, x2_0, p.ubar, 0)
    with pytest.raises(cp.ModelError, match="reach_options"):
        asim.plan(x2_0, (c, RADIUS), T, steps=10, margin="reach",
                  reach_options=0.02)


def test_falsify_seeded_from_the_reach_bound(reach_plan):
    asim, c, x2_0, p = reach_plan
    rb = p.reach
    starts = cp.reach_starts(rb, 2)
    k = int(np.argmax(rb.node_bound))
    assert starts[0][0] == rb.time[k]
    seeded = asim.falsify(T, p.x1_0, x2_0, p.ubar, n_starts=1, max_iter=2,
                          seed_from=rb)
    plain = asim.falsify(T, p.x1_0, x2_0, p.ubar, n_starts=1, max_iter=2,
                         seed=0)
    # the seeded search starts at the bound's peak with its worst
    # direction: its run comes within 0.5 % of the bound's largest node
    # value (an upper bound computed without simulation)
    assert seeded.max_error >= 0.995 * float(np.max(rb.node_bound))
    assert seeded.max_error >= plain.max_error - 1e-6
    assert np.all(seeded.response.error_norm
                  <= rb.at(seeded.response.time))
    with pytest.raises(cp.FalsificationError, match="seed_from"):
        asim.falsify(T, p.x1_0, x2_0, p.ubar, method="random",
                     seed_from=rb)
    with pytest.raises(cp.FalsificationError, match="seed_from"):
        asim.falsify(T, p.x1_0, x2_0, p.ubar, seed_from=object())
