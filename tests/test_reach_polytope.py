"""The polytope window cover of `reach_bound` (Lemma R9 of the docs page
"Reachable tubes", `ctrl_pwa.hierarchy.reach_sets`).

Deterministic: every random set and disturbance comes from a seeded
generator.  The supports are checked against scipy's LP (an independent
computation), the one-mode propagation against the closed-form support
function (``scipy.integrate.quad``), and the cover on a constructed case
where a disturbance forces a switch against simulated runs.
"""

import types

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm
from scipy.optimize import linprog

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.reach_sets import (PolytopeSet, certified_support,
                                           polytope_window, vertices)
from ctrl_pwa.hierarchy.reach_tube import ReachRun

from test_reach import (_as_simulate_disturbance, _asim, _batch_disturbances,
                        _batch_errors, _one_mode, BATCH_TOL)


def _random_polytope(rng, n=4, m=30):
    G = rng.standard_normal((m, n))
    G = np.vstack([G, np.eye(n), -np.eye(n)])
    g = rng.uniform(0.5, 1.5, G.shape[0])
    return G, g


def _lp_support(G, g, b):
    out = []
    for v in b.T:
        res = linprog(-v, A_ub=G, b_ub=g, bounds=[(None, None)] * G.shape[1],
                      method="highs")
        assert res.status == 0
        out.append(-res.fun)
    return np.array(out)


def test_certified_support_against_lp():
    rng = np.random.default_rng(3)
    for _ in range(3):
        G, g = _random_polytope(rng)
        n = G.shape[1]
        rho = float(np.linalg.norm(g[-2 * n:-n]))  # the box's corner
        V = vertices(G, g)
        b = rng.standard_normal((n, 40))
        lp = _lp_support(G, g, b)
        cert = certified_support(G, g, V, b, rho)
        # an upper bound, and tight when the candidates are the vertices
        assert np.all(cert >= lp - 1e-9)
        assert np.all(cert <= lp + 1e-8 * (1 + np.abs(lp)))
        # soundness does not rest on the candidates: three of them only
        bad = certified_support(G, g, V[:, :3], b, rho)
        assert np.all(bad >= lp - 1e-9)
        assert np.any(bad > lp + 1e-3)
        # the set's own rows (normalised, one per normal) give the same set
        P = PolytopeSet(np.vstack([G, G[:2]]), np.concatenate([g, g[:2] + 1]),
                        rho, V=V)
        assert np.allclose(P.support(b), cert, rtol=1e-9, atol=1e-12)


def test_one_mode_propagation_equals_closed_form():
    # one mode, no guard: the cover is exact up to the quadrature error of
    # Lemma R1 and the wrapping of the output rows into the moving template
    asim, Acl, C = _one_mode()
    T, dt = 0.5, 0.01
    resp = asim.simulate(np.linspace(0.0, T, 51), [0.0, 0.0], [0.0], [0.0])
    run = ReachRun(asim, resp, np.linspace(0.0, T, 51), 4)
    c = int(run.cnode[0])
    dirs = run.directions([c])
    sl = dict(run.sl)
    K = run.K
    out = dict(polytope=np.full(K, np.nan), node=np.zeros(K + 1),
               worst=np.zeros(K + 1, int), support=np.zeros(K + 1, bool),
               reach=np.ones((K, len(run.pairs)), bool))
    k_exit, entry = polytope_window(run, 0, dirs, sl, np.zeros(dirs.shape[1]),
                                    out, K)
    assert entry is not None and k_exit == 20        # EXIT_STEPS calm steps
    cbar = 0.2
    rel = dt ** 2 / 12 * np.linalg.norm(Acl @ Acl, 2) * np.exp(max(
        np.linalg.eigvalsh(0.5 * (Acl + Acl.T))) * dt) * np.linalg.cond(
            expm(Acl))
    for k in (1, 5, 10, 20):
        t = k * dt
        exact, _ = quad(lambda s: np.linalg.norm(
            expm(Acl.T * (t - s)) @ C.T), 0.0, t, epsabs=1e-13,
            epsrel=1e-12, limit=200)
        exact *= cbar
        assert exact <= out["node"][k] + 1e-12
        assert out["node"][k] <= exact * (1 + rel) + 1e-9
    # the entry handed to the tube is a sound enclosure (its support in
    # +-C' is the node bound there)
    h = entry.support(np.hstack([C.T, -C.T]))
    assert np.all(h <= out["node"][k_exit] + 1e-12)


def _forced_case():
    case = cp.cases.case2()
    asim = _asim(case)
    pos = np.array([-0.44, 0.0])
    x1_0 = np.array([-0.56, 0.0, 0.0, 0.0])
    ubar = 2.0 * pos
    return case, asim, pos, x1_0, ubar


@pytest.fixture(scope="module")
def forced():
    case, asim, pos, x1_0, ubar = _forced_case()
    T = 1.0
    # max_window keeps the test's CPU small: the cover follows 12 steps
    rb = asim.reach_bound(T, x1_0, pos, ubar, dt=0.005, covers=("polytope",),
                          max_window=0.06)
    return case, asim, pos, x1_0, ubar, T, rb


def test_forced_switch_polytope_cover_holds(forced):
    case, asim, pos, x1_0, ubar, T, rb = forced
    assert rb.windows, "the tube reaches pair (2, 1): a window"
    used = np.flatnonzero(rb.step_cover == "polytope")
    assert used.size and np.all(np.isfinite(rb.covers["polytope"][used]))
    # the cover is the only one asked for: where it applies the bound is
    # sound, and it is what the step bound is
    assert np.all(rb.step_bound[used] == rb.covers["polytope"][used])
    assert np.all(rb.sound[used])
    # a constant push along +x1[0] forces the switch to pair (2, 1)
    w = np.array([0.3, 0.0, 0.0, 0.0])
    r = asim.simulate(rb.time, x1_0, pos, ubar, disturbance=w)
    assert r.disturbance_ok and (2, 1) in {tuple(p) for p in r.active_pairs}
    # ... on a step the polytope cover bounds
    k_in = np.floor(r.time / 0.005).astype(int)
    in21 = np.array([tuple(p) == (2, 1) for p in r.active_pairs])
    assert np.any(in21 & np.isin(k_in, used))
    ok = np.interp(r.time, rb.time, rb.sound.astype(float)) == 1.0
    assert np.all(r.error_norm[ok] <= rb.at(r.time)[ok])


def test_forced_switch_polytope_random_disturbances(forced):
    case, asim, pos, x1_0, ubar, T, rb = forced
    cc = types.SimpleNamespace(concrete=case.concrete, x1_0=x1_0, x2_0=pos,
                               ubar=lambda t: ubar)
    rng = np.random.default_rng(11)
    dists = _batch_disturbances(rng, 4, 0.3, T, 200)
    t, e = _batch_errors(asim, rb, cc, dists, T)
    # the batch integrator against simulate on one run of each family
    for r in range(3):
        w = _as_simulate_disturbance(dists[r], T)
        kw = dict(input_hold="zoh") if isinstance(w, tuple) else {}
        sim = asim.simulate(rb.time, x1_0, pos, ubar, disturbance=w, **kw)
        assert np.max(np.abs(np.interp(sim.time, t, e[r])
                             - sim.error_norm)) < BATCH_TOL
    b = rb.at(t)
    s = rb.sound
    assert np.all(e[:, s] <= b[None, s])


def test_case2_polytope_cover_holds_for_random_and_falsified_runs():
    # Case 2 to 5 s: the window opens at 4.55 s; the polytope cover bounds
    # its first steps (then grows past the others and gives up, Lemma R9's
    # "what limits it"), the restarted comparison bound the rest
    case = cp.cases.case2()
    asim = _asim(case)
    T = 5.0
    rb = asim.reach_bound(T, case.x1_0, case.x2_0, case.ubar,
                          covers=("polytope", "trajectory"), max_window=0.05)
    assert rb.sound_everywhere
    poly = rb.covers["polytope"]
    ks = np.flatnonzero(np.isfinite(poly))
    assert ks.size and rb.time[ks[0]] == pytest.approx(4.55)
    rng = np.random.default_rng(7)
    dists = _batch_disturbances(rng, 4, 0.3, T, 200)
    t, e = _batch_errors(asim, rb, case, dists, T)
    res = asim.falsify(T, case.x1_0, case.x2_0, case.ubar, n_starts=2,
                       max_iter=3, seed=1)
    ef = np.interp(t, res.response.time, res.response.error_norm)
    e = np.vstack([e, ef[None, :]])
    assert np.all(e <= rb.at(t)[None, :])
    # the polytope cover by itself: each step's value bounds the error at
    # both ends of the step (the nodes of the grid, sub = 1)
    assert np.all(e[:, ks] <= poly[ks][None, :])
    assert np.all(e[:, ks + 1] <= poly[ks][None, :])
    # between the nodes, on the falsified run at simulate's resolution
    tr = res.response.time
    k = np.clip(np.floor(tr / (rb.time[1] - rb.time[0])).astype(int), 0,
                poly.size - 1)
    m = np.isfinite(poly[k])
    assert np.all(res.response.error_norm[m] <= poly[k][m])
    # node values are at most the bound, in the window too
    assert np.all(rb.node_bound <= rb.bound)
