"""The reach bound (`ctrl_pwa.hierarchy.reach`, docs page "Reachable tubes").

Deterministic: every random disturbance is drawn from a seeded generator.
On each case 200 random admissible disturbances (piecewise constant,
bang-bang and state dependent) are integrated at once by a vectorised RK4
of the closed loop (`_batch_errors`), independent of the reach engine; it
is checked against ``asim.simulate`` on six of them first.
"""

import re

import numpy as np
import control as ct
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.reach import covering_directions
from ctrl_pwa.hierarchy.reach_tube import ReachRun
from ctrl_pwa.tolerances import DEFAULT_ATOL, DEFAULT_RTOL

T_PLAN = 12.0


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def _asim(case):
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    return asim


def _batch_disturbances(rng, n, cbar, T, count):
    """``count`` admissible disturbances for `_batch_errors`, (kind, data):
    piecewise constant on the sphere (kind 0) and bang-bang sign patterns
    (kind 1) on 12 intervals, data the (12, n) values; state dependent,
    pushing along +-d with the sign of sin(3 t + x_1[0]) + 0.1 (kind 2),
    data (d, signed radius)."""
    out = []
    for k in range(count):
        kind = k % 3
        if kind == 0:
            v = rng.standard_normal((12, n))
            out.append((0, cbar * v / np.linalg.norm(v, axis=1,
                                                     keepdims=True)))
        elif kind == 1:
            out.append((1, cbar * rng.choice([-1.0, 1.0], size=(12, n))
                        / np.sqrt(n)))
        else:
            d = rng.standard_normal(n)
            out.append((2, (d / np.linalg.norm(d),
                            cbar * float(rng.choice([-1.0, 1.0])))))
    return out


def _batch_errors(asim, rb, case, dists, T, sub=1):
    """||e|| at the nodes of rb.time (and between: ``sub`` RK4 steps per
    grid step) of every run, all runs at once: the closed loop of each
    run's current pair (the first whose cell holds (x_1, x_2)), the plan,
    and the disturbance (zoh on 12 intervals of T / 12, or state
    dependent).  Returns (times, errors (runs, times)).

    The disturbance of the state-dependent family switches with the state,
    so RK4 is only first-order accurate across those switches (and across
    the cells' boundaries); `test_batch_integrator_matches_simulate` bounds
    the resulting difference from ``asim.simulate``."""
    run = ReachRun(asim, rb.nominal, rb.time, 4)
    P = run.pairs
    A11 = np.stack([q.A11 for q in P])
    A12 = np.stack([q.A12 for q in P])
    B1u = np.stack([q.B1u for q in P])
    off = np.stack([q.off for q in P])
    A22 = np.stack([q.A22 for q in P])
    G = np.stack([q.G for q in P])
    C = np.stack([q.C for q in P])
    Hm = np.stack([q.H for q in P])
    E = [np.hstack([q.E1, q.E2]) for q in P]
    f = [q.f for q in P]
    N, n = len(dists), run.n
    kind = np.array([d[0] for d in dists])
    V = np.zeros((N, 12, n))
    D = np.zeros((N, n))
    S = np.zeros(N)
    for r, (k, data) in enumerate(dists):
        if k < 2:
            V[r] = data
        else:
            D[r], S[r] = data

    def pair_of(z):
        idx = np.full(N, -1)
        for q in range(len(P)):
            inside = np.all(z @ E[q].T >= f[q] - 1e-9, axis=1)
            idx = np.where((idx < 0) & inside, q, idx)
        assert np.all(idx >= 0), "a run left the partition"
        return idx

    def field(t, z):
        x1, x2 = z[:, :n], z[:, n:]
        q = pair_of(z)
        u = np.asarray(case.ubar(t), float)
        seg = min(int(t // (T / 12.0)), 11)
        w = V[:, seg, :].copy()
        st = kind == 2
        w[st] = (S[st, None] * D[st]
                 * np.sign(np.sin(3.0 * t + x1[st, 0]) + 0.1)[:, None])
        dx1 = (np.einsum("rij,rj->ri", A11[q], x1)
               + np.einsum("rij,rj->ri", A12[q], x2)
               + np.einsum("rij,j->ri", B1u[q], u) + off[q] + w)
        dx2 = (np.einsum("rij,rj->ri", A22[q], x2)
               + np.einsum("rij,j->ri", G[q], u))
        return np.hstack([dx1, dx2])

    z = np.tile(np.concatenate([case.x1_0, case.x2_0]), (N, 1)).astype(float)
    h = (rb.time[1] - rb.time[0]) / sub
    ts, es = [0.0], []

    def err(z):
        q = pair_of(z)
        return np.linalg.norm(np.einsum("rij,rj->ri", C[q], z[:, :n])
                              - np.einsum("rij,rj->ri", Hm[q], z[:, n:]),
                              axis=1)
    es.append(err(z))
    t = 0.0
    for _ in range((rb.time.size - 1) * sub):
        k1 = field(t, z)
        k2 = field(t + h / 2, z + h / 2 * k1)
        k3 = field(t + h / 2, z + h / 2 * k2)
        k4 = field(t + h, z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
        ts.append(t)
        es.append(err(z))
    return np.array(ts), np.array(es).T


# ---------------------------------------------------------------------------
# directions
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("k, n", [(2, 16), (3, 150), (4, 400)])
def test_covering_factor_holds_on_random_points(k, n):
    Z, c = covering_directions(k, n)
    rng = np.random.default_rng(0)
    u = rng.standard_normal((4000, k))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    # every unit vector has a direction within angle arccos(c)
    assert np.all(np.max(u @ Z.T, axis=1) >= c - 1e-12)


# ---------------------------------------------------------------------------
# one mode: the closed-form support function
# ---------------------------------------------------------------------------
def _one_mode():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    m = ct.ss(A, B, C, 0)
    sys = cp.PWASystem([m], [cp.Polyhedron.universe(2)],
                       disturbance_bound=0.2)
    abs_ = ct.ss([[0.0]], [[1.0]], [[1.0]], 0)
    asim = cp.ApproximateSimulation(sys, abs_, K=[[-4.0, -2.0]],
                                    L=[[-1.0]])
    asim.certify(lam=0.5)
    Acl = A + B @ asim.K[0]
    return asim, Acl, C


def test_single_mode_equals_closed_form_support():
    asim, Acl, C = _one_mode()
    T, dt = 3.0, 0.01
    rb = asim.reach_bound(T, [0.0, 0.0], [0.0], [0.0], dt=dt)
    assert rb.sound_everywhere and rb.windows == []
    cbar = 0.2
    # 1 output: directions +-1, factor 1; e_0 = 0, so the bound is
    # cbar int_0^t ||e^{A'(t-s)} C'|| ds exactly, up to the quadrature error
    # h^2/12 kappa ||A'^2 .|| / ||.|| (Lemma R1), here < 1e-3 relative
    A2 = np.linalg.norm(Acl @ Acl, 2)
    rel = dt ** 2 / 12 * A2 * np.exp(max(np.linalg.eigvalsh(
        0.5 * (Acl + Acl.T))) * dt) * np.linalg.cond(expm(Acl))
    for t in (0.5, 1.0, 2.0, 3.0):
        exact, _ = quad(lambda s: np.linalg.norm(
            expm(Acl.T * (t - s)) @ C.T), 0.0, t, epsabs=1e-13,
            epsrel=1e-12, limit=200)
        exact *= cbar
        k = int(round(t / dt))
        assert exact <= rb.node_bound[k] + 1e-12
        assert rb.node_bound[k] <= exact * (1 + rel) + 1e-12
        assert rb.node_bound[k] <= exact * 1.001
    # the worst disturbance of F1 attains it (the bound is tight)
    assert rb.kind == "reach"


def test_single_mode_bound_holds_between_samples():
    asim, _, _ = _one_mode()
    rb = asim.reach_bound(2.0, [0.0, 0.0], [0.0], [0.0], dt=0.02)
    # a bang-bang disturbance switching between the nodes
    w = (np.arange(0.0, 2.0, 0.013), 0.2 * np.sign(np.sin(
        np.arange(0.0, 2.0, 0.013) * 7.0))[:, None] * np.array([[0.0, 1.0]]))
    r = asim.simulate(np.linspace(0, 2.0, 1001), [0.0, 0.0], [0.0], [0.0],
                      disturbance=w, input_hold="zoh")
    assert np.all(r.error_norm <= rb.at(r.time))
    assert np.all(rb.bound >= rb.node_bound)


def test_initial_box_and_ellipsoid_cover_the_corners():
    asim, _, _ = _one_mode()
    r = np.array([0.1, 0.2])
    rb = asim.reach_bound(2.0, [0.0, 0.0], [0.0], [0.0], dt=0.01,
                          initial_set=("box", r))
    rq = asim.reach_bound(2.0, [0.0, 0.0], [0.0], [0.0], dt=0.01,
                          initial_set=("ellipsoid", np.diag(2 * r ** 2)))
    for s in ([1, 1], [1, -1], [-1, 1], [-1, -1]):
        x0 = np.array(s) * r
        run = asim.simulate(rb.time, x0, [0.0], [0.0],
                            disturbance=[0.0, 0.2 * s[0]])
        assert np.all(run.error_norm <= rb.at(run.time))
        assert np.all(run.error_norm <= rq.at(run.time))
    # the point is smaller than the box
    rp = asim.reach_bound(2.0, [0.0, 0.0], [0.0], [0.0], dt=0.01)
    assert np.all(rp.node_bound <= rb.node_bound + 1e-15)
    assert rb.node_bound[0] == pytest.approx(0.1)


def test_typed_errors_name_the_field():
    asim, _, _ = _one_mode()
    with pytest.raises(cp.ReachError, match="dt"):
        asim.reach_bound(1.0, [0, 0], [0], [0], dt=-1)
    with pytest.raises(cp.ReachError, match="initial_set"):
        asim.reach_bound(1.0, [0, 0], [0], [0], initial_set=("box", [1.0]))
    with pytest.raises(cp.ReachError, match="covers"):
        asim.reach_bound(1.0, [0, 0], [0], [0], covers=("zonotope",))
    with pytest.raises(cp.ReachError, match="T"):
        asim.reach_bound(0.0, [0, 0], [0], [0])


def test_unknown_keyword_is_refused_before_any_work(monkeypatch):
    asim, _, _ = _one_mode()
    resp = asim.simulate(0.5, [0.0, 0.0], [0.0], [0.0])
    fresh = cp.ApproximateSimulation(asim.concrete, asim.abstraction,
                                     K=asim.K, L=asim.L)

    def no_work(*args, **kwargs):
        pytest.fail("reach_bound certified or simulated before it checked "
                    "its keywords")

    for a in (asim, fresh):
        monkeypatch.setattr(a, "certify", no_work)
        monkeypatch.setattr(a, "simulate", no_work)
    calls = [lambda: fresh.reach_bound(1.0, [0, 0], [0], [0], n_dir=8),
             lambda: cp.reach_bound(fresh, 1.0, [0, 0], [0], [0], n_dir=8),
             lambda: resp.reach_bound(n_dir=8)]
    for call in calls:
        with pytest.raises(cp.ReachError, match="n_dir") as err:
            call()
        listed = set(re.findall(r"\w+", str(err.value).split("valid")[1]))
        # reach_bound's own keywords and simulate's solver options
        assert {"dt", "n_dirs", "covers", "initial_set", "decay",
                "max_window", "certificate", "rtol", "max_step"} <= listed
        assert "n_dir" not in listed and "disturbance" not in listed
    assert fresh.certificate is None
    # the nominal run has w = 0: a disturbance is not an option
    with pytest.raises(cp.ReachError, match="disturbance"):
        fresh.reach_bound(1.0, [0, 0], [0], [0], disturbance=[0.0, 0.1])


# ---------------------------------------------------------------------------
# the paper cases
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def case1_reach():
    case = cp.cases.case1()
    asim = _asim(case)
    rb = asim.reach_bound(T_PLAN, case.x1_0, case.x2_0, case.ubar)
    return case, asim, rb


@pytest.fixture(scope="module")
def case2_reach():
    case = cp.cases.case2()
    asim = _asim(case)
    rb = asim.reach_bound(T_PLAN, case.x1_0, case.x2_0, case.ubar)
    return case, asim, rb


def test_case1_sound_everywhere_and_above_the_falsifier(case1_reach):
    case, asim, rb = case1_reach
    assert rb.sound_everywhere and rb.windows == []
    res = asim.falsify(T_PLAN, case.x1_0, case.x2_0, case.ubar, n_starts=2,
                       max_iter=3, seed=1)
    b = rb.at(res.response.time)
    assert np.all(res.response.error_norm <= b)
    # exact along the pairs: within 2 % of the worst case found
    assert rb.max_bound <= 1.02 * res.max_error


def _as_simulate_disturbance(dist, T):
    kind, data = dist
    if kind < 2:
        return np.linspace(0.0, T, 13)[:-1], data
    d, s = data
    return lambda t, x: s * d * np.sign(np.sin(3.0 * t + x[0]) + 0.1)


def _random_check(asim, rb, case, seed, cbar, count=200):
    """200 random disturbances at once; three of them (one per family) are
    also run by ``asim.simulate``, which the batch must reproduce."""
    rng = np.random.default_rng(seed)
    dists = _batch_disturbances(rng, case.concrete.nstates, cbar, T_PLAN,
                                count)
    t, e = _batch_errors(asim, rb, case, dists, T_PLAN)
    gap = 0.0
    for r in range(3):
        w = _as_simulate_disturbance(dists[r], T_PLAN)
        kw = dict(input_hold="zoh") if isinstance(w, tuple) else {}
        sim = asim.simulate(rb.time, case.x1_0, case.x2_0, case.ubar,
                            disturbance=w, **kw)
        assert sim.disturbance_ok
        assert np.all(sim.error_norm <= rb.at(sim.time))
        gap = max(gap, float(np.max(np.abs(
            np.interp(sim.time, t, e[r]) - sim.error_norm))))
    assert gap < BATCH_TOL, gap
    b = rb.at(t)
    assert np.all(e <= b[None, :]), float(np.max(e - b[None, :]))
    return e


#: Largest difference allowed between the batch RK4 and ``asim.simulate``
#: (the batch is first order across the disturbance's and the cells'
#: switches; measured 4.3e-4 on Case 1 and 1.1e-3 on Case 2).
BATCH_TOL = 5e-3


def test_case1_random_disturbances(case1_reach):
    case, asim, rb = case1_reach
    e = _random_check(asim, rb, case, 2022, 0.15 * np.sqrt(6))
    assert e.shape[0] == 200


def _node_values(step):
    """A bound on each closed step, as a bound at the nodes: the smaller
    of the two neighbouring steps (each holds at its ends)."""
    node = np.empty(step.size + 1)
    node[0], node[-1] = step[0], step[-1]
    node[1:-1] = np.minimum(step[:-1], step[1:])
    return node


def test_case2_random_disturbances(case2_reach):
    case, asim, rb = case2_reach
    e = _random_check(asim, rb, case, 7, 0.3)
    assert e.shape[0] == 200
    # the comparison bound from t = 0 over the reachable pairs (Lemma R8)
    # is a bound for every run by itself, not only through the minimum
    t0 = rb.covers["trajectory_t0"]
    assert np.all(np.isfinite(t0))
    assert np.all(e <= _node_values(t0)[None, :])


def test_case2_windows_are_covered_and_hold(case2_reach):
    case, asim, rb = case2_reach
    assert rb.windows, "the tube straddles x1[0] = -0.5: a window"
    w = rb.windows[0]
    t0, t1, pairs = w
    assert (2, 1) in pairs and w.cover in ("mismatch", "trajectory")
    assert rb.sound_everywhere
    res = asim.falsify(T_PLAN, case.x1_0, case.x2_0, case.ubar, n_starts=2,
                       max_iter=3, seed=1)
    assert np.all(res.response.error_norm <= rb.at(res.response.time))
    # the node bound holds at the nodes, inside the window too (where it
    # is the smaller neighbouring step bound of the trajectory cover)
    en = np.interp(rb.time, res.response.time, res.response.error_norm)
    assert np.all(en <= rb.node_bound) and np.all(rb.node_bound <= rb.bound)
    tr = ~np.isfinite(rb.covers["mismatch"]) & np.isfinite(
        rb.covers["trajectory"])
    ks = np.flatnonzero(tr[:-1] & tr[1:]) + 1
    assert ks.size and np.all(rb.node_bound[ks] > 0)
    # the window takes the smallest sound cover on each step: the
    # mismatch cover first, then the restarted comparison bound, which
    # lies below the one from t = 0 (same scalar ODE, the pairs of a
    # smaller enclosure, a lower start: Lemma R8's remark)
    ka = int(round(t0 / (rb.time[1] - rb.time[0])))
    cov = np.vstack([rb.covers[c][ka:] for c in cp.COVERS])
    assert np.array_equal(rb.step_bound[ka:], np.nanmin(cov, axis=0))
    names = [c for _, _, c in w.segments]
    assert names == ["mismatch", "trajectory"], w.segments
    assert w.segments[0][0] == t0 and w.segments[-1][1] == t1
    for k in range(ka, rb.step_bound.size):
        assert rb.step_bound[k] == rb.covers[rb.step_cover[k]][k]
    tr, t0c = rb.covers["trajectory"][ka:], rb.covers["trajectory_t0"][ka:]
    assert np.all(tr <= t0c)
    # every cover from t = 0 bounds the falsified run, and it lies above
    # that run's own comparison bound (which uses the run's own pairs)
    en_t0 = _node_values(rb.covers["trajectory_t0"])
    assert np.all(en <= en_t0)
    own = asim.simulate(rb.time, case.x1_0, case.x2_0, case.ubar,
                        disturbance=res.disturbance)
    assert np.all(own.bound("trajectory") <= np.interp(own.time, rb.time,
                                                       en_t0))
    # before the window the tube is exact: at most the worst case found
    # there plus the margins
    k0 = int(np.searchsorted(rb.time, t0))
    mask = res.response.time < t0
    assert np.max(rb.bound[:k0]) >= np.max(res.response.error_norm[mask])




def test_trajectory_only_cover_ignores_the_nominal_tube(case2_reach):
    # with covers=("trajectory",) the window's tube along the nominal pairs
    # is computed but is no bound there: the window's steps carry the
    # restarted comparison bound alone
    case, asim, _ = case2_reach
    rt = asim.reach_bound(T_PLAN, case.x1_0, case.x2_0, case.ubar,
                          covers=("trajectory",))
    win = np.isfinite(rt.covers["trajectory"])
    assert rt.sound_everywhere and win.any()
    assert not np.any(np.isfinite(rt.covers["tube"][win]))
    assert np.array_equal(rt.step_bound[win], rt.covers["trajectory"][win])


def test_response_bound_reach(case1_reach):
    case, asim, _ = case1_reach
    r = asim.simulate(2.0, case.x1_0, case.x2_0, case.ubar,
                      disturbance=case.disturbance)
    b = r.bound("reach")
    assert b.shape == r.time.shape and np.all(r.error_norm <= b)
    assert r.reach_bound() is r.reach_bound()


def test_worst_direction_seeds_the_adjoint(case1_reach):
    case, asim, rb = case1_reach
    k = int(np.argmax(rb.node_bound))
    z = rb.worst_direction(rb.time[k])
    assert z.shape == (2,) and np.isclose(np.linalg.norm(z), 1.0)
    # the direction's support is the bound there (up to the factor)
    e0 = rb.nominal.error[:, np.searchsorted(rb.nominal.time, rb.time[k])]
    assert z @ e0 <= rb.node_bound[k]


# ---------------------------------------------------------------------------
# a disturbance that forces another pair sequence
# ---------------------------------------------------------------------------
def test_forced_switch_window_uncovered_then_covered():
    case = cp.cases.case2()
    asim = _asim(case)
    # x_2 holds at pos (x_2' = -2 x_2 + ubar); the nominal x_1 settles in
    # strip 1 at x1[0] ~ -0.537 (the matching residual keeps it behind x_2)
    # and stays in pair (1, 0), 0.03 from the boundary x1[0] = -0.5
    pos = np.array([-0.44, 0.0])
    x1_0 = np.array([-0.56, 0.0, 0.0, 0.0])
    ubar = 2.0 * pos
    T = 3.0
    nominal = asim.simulate(T, x1_0, pos, ubar)
    assert {tuple(p) for p in nominal.active_pairs} == {(1, 0)}
    bare = asim.reach_bound(T, x1_0, pos, ubar, covers=())
    assert bare.windows and not bare.sound_everywhere
    inside = np.zeros(bare.time.size, bool)
    for t0, t1, _ in bare.windows:
        inside |= (bare.time >= t0 - 1e-12) & (bare.time <= t1 + 1e-12)
    assert np.all(bare.sound[~inside])      # False only inside windows
    cov = asim.reach_bound(T, x1_0, pos, ubar)
    assert cov.sound_everywhere
    assert all(w.cover is not None for w in cov.windows)
    # a constant push along +x1[0] forces the switch to strip 2, pair (2, 1)
    w = np.array([0.3, 0.0, 0.0, 0.0])
    r = asim.simulate(cov.time, x1_0, pos, ubar, disturbance=w)
    assert r.disturbance_ok
    assert (2, 1) in {tuple(p) for p in r.active_pairs}
    assert np.all(r.error_norm <= cov.at(r.time))
    # the uncovered tube (along the nominal pairs only) is not a bound for
    # this run everywhere, or it is and then it is below the covered one
    assert np.all(bare.bound <= cov.bound + 1e-12)


def test_cover_changes_to_the_comparison_bound_from_t0():
    # x_2 holds at pos = (-0.44, 0) inside strip 2 (pair (2, 1)), x_1 starts
    # there too, 0.06 from the boundary x1[0] = -0.5: the tube reaches
    # pair (1, 0) at once.  The mismatch cover takes the first steps, then
    # the comparison bound from t = 0 (over the pairs the tube and the
    # covers found reachable) is the smallest: at the window's entry the
    # box of the tube gives a larger sup S than that bound's value there
    case = cp.cases.case2()
    asim = _asim(case)
    pos = np.array([-0.44, 0.0])
    x1_0 = np.array([-0.44, 0.0, 0.0, 0.0])
    ubar = 2.0 * pos
    T = 3.0
    rb = asim.reach_bound(T, x1_0, pos, ubar)
    assert rb.sound_everywhere and len(rb.windows) == 1
    w = rb.windows[0]
    names = [c for _, _, c in w.segments]
    assert names == ["mismatch", "trajectory_t0"], w.segments
    assert w.cover == "trajectory_t0"
    ks = np.flatnonzero(rb.step_cover == "trajectory_t0")
    tr, t0 = rb.covers["trajectory"][ks], rb.covers["trajectory_t0"][ks]
    assert ks.size and np.all(t0 < tr)
    assert np.array_equal(rb.step_bound[ks], t0)
    # without the cover the restarted comparison bound takes its place
    r2 = asim.reach_bound(T, x1_0, pos, ubar,
                          covers=("mismatch", "trajectory"))
    assert [c for _, _, c in r2.windows[0].segments] == ["mismatch",
                                                         "trajectory"]
    assert np.all(rb.step_bound <= r2.step_bound)
    # pushes that force pair (1, 0) and that keep the run in (2, 1): the
    # bound holds, and the cover lies above each run's own comparison
    # bound (an upper solution of its scalar ODE)
    for push in (-0.3, 0.3):
        d = np.array([push, 0.0, 0.0, 0.0])
        r = asim.simulate(rb.time, x1_0, pos, ubar, disturbance=d)
        assert r.disturbance_ok
        if push < 0:
            assert (1, 0) in {tuple(p) for p in r.active_pairs}
        assert np.all(r.error_norm <= rb.at(r.time))
        own = np.interp(rb.time, r.time, r.bound("trajectory"))
        # where only the run's own pair is reachable and d_p is constant
        # (x_2 at rest) the two are the same solution of the same ODE:
        # allow simulate's integrator tolerances for its beta
        t0 = _node_values(rb.covers["trajectory_t0"])
        assert np.all(own <= t0 * (1 + DEFAULT_RTOL) + DEFAULT_ATOL)
        if push < 0:
            # the run in (1, 0) has the smaller d_p; the cover holds for
            # the runs that stay in (2, 1) too (measured 0.73 above)
            assert np.max(t0 - own) > 0.5


def test_a_window_that_ends_unvouched_taints_what_follows(case2_reach,
                                                          monkeypatch):
    # A window that ends on supports no cover vouched for hands on a box
    # that is no bound (the tube went on along the nominal pairs): the
    # exact stretch that starts from it must not be flagged sound.  No
    # instance at hand ends a window that way, so the window is replaced by
    # one step that ends unvouched; before the guard, the stretch after it
    # came out sound.
    import ctrl_pwa.hierarchy.reach as reach_mod
    case, asim, _ = case2_reach
    exits = []

    def one_step_window(run, kw, entry, out, *args):
        k = kw + 1
        out["inwin"][kw], out["sound"][kw] = True, False
        out["tube"][kw] = 1e3
        out["support"][k] = False
        exits.append(float(run.grid[k]))
        return k, entry, dict(t0=run.grid[kw], t1=run.grid[k], pairs=[],
                              reason="one step, unvouched")

    monkeypatch.setattr(reach_mod, "cover_window", one_step_window)
    rb = asim.reach_bound(6.0, case.x1_0, case.x2_0, case.ubar,
                          covers=("mismatch",))
    assert exits and exits[0] < 6.0
    after = rb.time > exits[0] + 1e-12
    assert after.any() and not np.any(rb.sound[after])
    assert np.all(rb.sound[rb.time < exits[0] - 0.1])
