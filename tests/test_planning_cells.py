"""The planner's trajectory bound uses only the concrete cells the
certified tube meets (`ctrl_pwa.hierarchy.planning.cells`; docs page
"Planning with a guarantee", section "Only the cells the tube meets").

The instance: the modes and cones of the paper's Case 1 with per-cell
disturbance bounds, a small one in the cone the task lies in (p_1 >= |p_2|)
and four times that in the two cones far from it.  The checks are
independent of the planner: the closed loop is simulated under
disturbances of the size each cell allows (the large one wherever the run
would enter a far cell), the tube is sampled and its points located with
the polyhedra's own rows E x >= f (and the test is checked against an
exact convex program for the ellipsoid-polyhedron intersection), and the
old rule (every pair of the mode) is the baseline of the comparison.
"""

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.planning import cells as cells_mod
from ctrl_pwa.hierarchy.planning.cells import TubeCells

FAR = 4.0
START = np.array([3.0, 0.0])
TARGET = (np.array([6.0, 0.0]), 3.0)
T = 10.0


def _plan(asim, *args, restrict=True, **kw):
    old = cells_mod.RESTRICT
    cells_mod.RESTRICT = restrict
    try:
        return asim.plan(*args, **kw)
    finally:
        cells_mod.RESTRICT = old


@pytest.fixture(scope="module")
def strip():
    case = cp.cases.case1()
    d = float(case.disturbance_bound)
    bounds = np.array([FAR * d, FAR * d, d])
    conc = cp.PWASystem(case.concrete.modes, case.concrete.regions,
                        disturbance_bound=bounds)
    asim = cp.ApproximateSimulation(conc, case.abstraction, K=case.K,
                                    L=case.L)
    asim.certify(lam=1.9)
    new = _plan(asim, START, TARGET, T, steps=40)
    old = _plan(asim, START, TARGET, T, steps=40, restrict=False)
    return asim, bounds, new, old


def test_far_cells_do_not_inflate_the_margin(strip):
    asim, bounds, new, old = strip
    assert new.certified and old.certified
    # the task lies in cell 2; the old rule charges the far cells' bound
    assert np.all(new.candidate_pairs[:, 0] == 3)
    assert np.all(old.candidate_pairs[:, 1] == 3)
    assert np.all(new.candidate_pairs[:, 1] == 1)
    assert new.margin < 0.5 * old.margin
    assert new.bound.max() < 0.5 * old.bound.max()
    # the guarantee names the per-cell bound it relies on
    assert "active concrete cell" in new.guarantee


def _cell_of(conc, x):
    """The cells whose polyhedron E x >= f holds at x (own evaluation)."""
    return [i for i, R in enumerate(conc.regions)
            if np.all(np.asarray(R.E) @ x >= np.asarray(R.f) - 1e-12)]


def _disturbances(asim, bounds, p):
    """Disturbances of the size the active cell allows: the ascent
    direction of S, a sign-switching push and a push towards the far
    cones (-p_1 on position, velocity and acceleration)."""
    conc = asim.concrete
    n = conc.nstates
    cert = asim.certificate
    M = np.asarray(cert.M[cert.pairs[0]], dtype=float)
    t_plan = np.asarray(p.response.time)
    x2_plan = np.asarray(p.response.states)

    def size(x):
        c = _cell_of(conc, np.asarray(x, float))
        return max(bounds[i] for i in c) if c else bounds.max()

    def ascent(t, x):
        x2 = np.array([np.interp(t, t_plan, r) for r in x2_plan])
        om = np.concatenate([x - asim.P @ x2, x2])
        g = (M @ om)[:n]
        nrm = np.linalg.norm(g)
        return size(x) * (g / nrm if nrm > 0 else np.ones(n) / np.sqrt(n))

    def switching(t, x):
        s = 1.0 if np.sin(3.0 * t) >= 0 else -1.0
        return size(x) * s * np.ones(n) / np.sqrt(n)

    toward = np.zeros(n)
    toward[[0, 2, 4]] = -1.0 / np.sqrt(3.0)

    def push(t, x):
        return size(x) * toward

    return {"ascent": ascent, "switching": switching, "push": push}


@pytest.mark.parametrize("which", ["ascent", "switching", "push"])
def test_run_stays_within_the_restricted_bound(strip, which):
    asim, bounds, new, old = strip
    w = _disturbances(asim, bounds, new)[which]
    resp = asim.simulate(T, new.x1_0, START, new.ubar, disturbance=w)
    assert resp.status == "completed" and resp.disturbance_ok
    # the bound between its grid points is at most the larger neighbour
    # (monotone on each sub-interval)
    tb, b = np.asarray(new.response.time), np.asarray(new.bound)
    k = np.clip(np.searchsorted(tb, resp.time, side="right") - 1, 0,
                tb.size - 2)
    cap = np.maximum(b[k], b[k + 1])
    assert np.all(resp.error_norm <= cap + 1e-12)
    assert resp.error_norm[-1] <= new.margin
    assert np.linalg.norm(resp.y1[:, -1] - TARGET[0]) <= TARGET[1]
    # the run had the larger disturbance available, but stayed in cell 2
    cells = [_cell_of(asim.concrete, x) for x in resp.x1.T]
    assert all(c == [2] for c in cells)


def _sample_tube(rng, M, n, m_lift, xi, B, k):
    """k points x_1 of the slice {(x~, xi)' M (x~, xi) <= B^2 - m} (half
    of them on its boundary), as x_1 = P xi + x~ with P = [I; 0]."""
    M11, M12, M22 = M[:n, :n], M[:n, n:], M[n:, n:]
    c = -np.linalg.solve(M11, M12 @ xi)
    R = B ** 2 - m_lift - xi @ (M22 - M12.T @ np.linalg.solve(M11, M12)) @ xi
    if R <= 0:
        return np.zeros((0, n))
    Lc = np.linalg.cholesky(np.linalg.inv(M11))
    u = rng.standard_normal((k, n))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = np.where(np.arange(k) % 2 == 0, 1.0, rng.random(k) ** (1.0 / n))
    xt = c[None, :] + np.sqrt(R) * (r[:, None] * u) @ Lc.T
    P = np.zeros((n, xi.size))
    P[:xi.size, :xi.size] = np.eye(xi.size)
    pts = xt + (P @ xi)[None, :]
    # independent check that they are in the tube
    om = np.hstack([xt, np.tile(xi, (k, 1))])
    q = np.einsum("ki,ij,kj->k", om, M, om) + m_lift
    assert np.all(q <= B ** 2 * (1 + 1e-9))
    return pts


@pytest.mark.parametrize("name", ["case1", "case2"])
def test_candidate_test_never_drops_a_cell_the_tube_meets(name):
    rng = np.random.default_rng(21)
    case = getattr(cp.cases, name)()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.9 if name == "case1" else 2.0)
    tc = TubeCells(asim, cert)
    pairs = list(cert.pairs)
    conc = asim.concrete
    n, m = conc.nstates, asim.P.shape[1]
    assert np.allclose(asim.P, np.vstack([np.eye(m), np.zeros((n - m, m))]))
    met = dropped = excluded = 0
    for _ in range(60):
        xi = rng.uniform(-4.0, 4.0, m)
        B = rng.uniform(0.05, 3.0)
        rho = rng.choice([0.0, rng.uniform(0.0, 0.5)])
        # x_2 anywhere within rho of xi (the motion on a sub-interval)
        xis = [xi] + [xi + rho * v / max(np.linalg.norm(v), 1e-300)
                      * rng.random() for v in rng.standard_normal((3, m))]
        th = tc.thresholds(pairs, xi[:, None], np.array([rho]))[:, 0]
        excluded += int(np.sum(th > B))
        for z in xis:
            for p in pairs[:1]:
                M = np.asarray(cert.M[p], dtype=float)
                lift = float(cert.m[p]) if cert.lifted[p] else 0.0
                pts = _sample_tube(rng, 0.5 * (M + M.T), n, lift, z, B, 200)
                for x in pts:
                    for i in _cell_of(conc, x):
                        for r, q in enumerate(pairs):
                            if q[0] == i:
                                met += 1
                                dropped += int(th[r] > B)
    assert met > 1000
    assert dropped == 0
    # the test is not vacuous: it excludes cells the tube misses
    assert excluded > 50


@pytest.mark.parametrize("name", ["case1", "case2"])
def test_paper_cases_unchanged_or_tighter(name):
    case = getattr(cp.cases, name)()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    if name == "case1":
        asim.certify(lam=1.9)
        args = (case.x2_0, (case.target[0], 0.8), case.T)
        kw = dict(obstacles=[(np.array([0.0, 1.5]), 0.4),
                             cp.Polyhedron([[-1.0, -1.0], [1.0, -1.0]],
                                           [0.0, 0.0])],
                  x1_0=case.x1_0, steps=80)
    else:
        asim.certify(lam=2.0)
        args = (case.x2_0, (case.target[0], 2.5), case.T)
        kw = dict(x1_0=case.x1_0, steps=80)
    new = _plan(asim, *args, **kw)
    old = _plan(asim, *args, restrict=False, **kw)
    assert new.certified and old.certified
    assert new.margin <= old.margin * (1 + 1e-12)
    assert np.all(new.obstacle_margin <= old.obstacle_margin * (1 + 1e-12))
    assert np.all(new.candidate_pairs[:, 1] <= new.candidate_pairs[:, 0])
    # the tube leaves some pairs out along the way
    assert new.candidate_pairs[:, 1].sum() < new.candidate_pairs[:, 0].sum()


@pytest.mark.parametrize("name", ["case1", "case2"])
def test_candidate_test_keeps_every_cell_the_exact_program_finds(name):
    """Exact ellipsoid-polyhedron intersection by a convex program (the
    least (x - z)' M11 (x - z) over the cell, against the slice's level):
    every cell it finds clearly meeting the tube at some x_2 within rho of
    xi passes the row test at (xi, rho)."""
    import cvxpy as cvx
    rng = np.random.default_rng(4)
    case = getattr(cp.cases, name)()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.9 if name == "case1" else 2.0)
    tc = TubeCells(asim, cert)
    pairs = list(cert.pairs)
    conc = asim.concrete
    n, m = conc.nstates, asim.P.shape[1]
    P = np.asarray(asim.P, dtype=float)
    x = cvx.Variable(n)
    meets = kept_wrongly = 0
    for _ in range(40):
        xi = rng.uniform(-4.0, 4.0, m)
        rho = float(rng.choice([0.0, 0.3]))
        th = tc.thresholds(pairs, xi[:, None], np.array([rho]))[:, 0]
        # B near a threshold, where a wrong test would show (the
        # thresholds do not depend on B; the check below is independent)
        pos = th[th > 0]
        B = (float(rng.choice(pos)) * rng.uniform(0.9, 1.1) if pos.size
             else rng.uniform(0.05, 3.0))
        v = rng.standard_normal(m)
        z2 = xi + rho * rng.random() * v / np.linalg.norm(v)
        for r, p in enumerate(pairs):
            M = np.asarray(cert.M[p], dtype=float)
            M = 0.5 * (M + M.T)
            M11, M12, M22 = M[:n, :n], M[:n, n:], M[n:, n:]
            lift = float(cert.m[p]) if cert.lifted[p] else 0.0
            R = B ** 2 - lift - z2 @ (M22 - M12.T @ np.linalg.solve(
                M11, M12)) @ z2
            if R <= 0:
                continue
            zc = (P - np.linalg.solve(M11, M12)) @ z2
            reg = conc.regions[p[0]]
            prob = cvx.Problem(cvx.Minimize(cvx.quad_form(x - zc, M11)),
                               [np.asarray(reg.E) @ x >= np.asarray(reg.f)])
            prob.solve(solver="CLARABEL")
            assert prob.status == "optimal"
            if prob.value <= R * (1 - 1e-6):
                meets += 1
                kept_wrongly += int(th[r] > B)
    assert meets > 20
    assert kept_wrongly == 0


def test_cbar_range_text_shows_the_digits_where_the_ends_differ():
    # The drone's pairs' bounds differ only in the 6th digit; the guarantee
    # used to print both ends as 0.3048.
    from types import SimpleNamespace as NS
    from ctrl_pwa.hierarchy.planning.assemble import _cbar_text
    joints = {0: NS(c_bound=0.30481234), 1: NS(c_bound=0.30481299)}
    cert = NS(pairs=[0, 1], joints=joints)
    text = _cbar_text(cert, 0.30481299)
    lo, hi = text.split("(")[1].rstrip(")").split(" to cbar = ")
    assert float(lo) < float(hi)
    assert float(lo) <= 0.30481234 <= 0.30481299 <= float(hi) + 5e-8
    same = NS(pairs=[0, 1], joints={0: NS(c_bound=0.5), 1: NS(c_bound=0.5)})
    assert _cbar_text(same, 0.5) == "cbar = 0.5"
