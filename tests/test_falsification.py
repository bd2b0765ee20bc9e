"""Falsification (`ctrl_pwa.falsify`): the adjoint worst case against an
independent closed form, the bounds against the worst case found, and the
parallel backends against the serial search."""

import math

import numpy as np
import pytest
import control as ct
from scipy.integrate import quad
from scipy.linalg import expm
from scipy.optimize import minimize_scalar

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.falsification import GridDisturbance, adjoint_disturbance

KINDS = ("trajectory", "corrected", "paper")
CBAR = 0.3


def one_mode_case():
    """One mode, no switching: a 2-axis double integrator (n = 4) with an
    anisotropic gain, tracked by x_2' = -x_2 + u~_2 (m = 2)."""
    Z, I = np.zeros((2, 2)), np.eye(2)
    A = np.block([[Z, I], [Z, Z]])
    B = np.vstack([Z, I])
    C = np.hstack([I, Z])
    region = cp.Polyhedron(np.zeros((1, 4)), [-1.0])     # 0 >= -1: all of R^4
    conc = cp.PWASystem([ct.ss(A, B, C, 0)], [region],
                        disturbance_bound=CBAR)
    absys = ct.ss(Z, I, I, Z)
    K = -np.hstack([[[2.0, 0.5], [0.0, 1.0]], [[3.0, 0.0], [0.3, 2.0]]])
    asim = cp.ApproximateSimulation(conc, absys, K=K, L=-I)
    asim.certify(lam=0.5)
    return asim, A + B @ K, C


def closed_form_support(Acl, C, z, t_star, x1_0):
    """max over ||w|| <= CBAR of z' e(t*) for x_2 = 0 = u~_2, by quadrature:
    z' C e^{Acl t*} x_0 + CBAR int_0^t* ||e^{Acl'(t*-s)} C' z|| ds."""
    z = np.asarray(z, float)
    free = z @ C @ expm(Acl * t_star) @ x1_0
    val, _ = quad(lambda s: np.linalg.norm(expm(Acl.T * (t_star - s))
                                           @ C.T @ z),
                  0.0, t_star, epsabs=1e-13, epsrel=1e-12, limit=200)
    return free + CBAR * val


def test_adjoint_equals_closed_form_support_function():
    asim, Acl, C = one_mode_case()
    x1_0 = np.array([0.1, -0.2, 0.0, 0.0])
    x2_0, ubar = np.zeros(2), np.zeros(2)
    t_star = 3.0
    grid = np.linspace(0.0, t_star, 3001)
    for ang in (0.3, 2.0):
        z = np.array([math.cos(ang), math.sin(ang)])
        W, _ = adjoint_disturbance(asim, ([0.0], [0]), z, t_star, grid)
        assert np.allclose(np.linalg.norm(W, axis=1), CBAR)
        w = GridDisturbance(grid, W).as_signal(4)
        resp = asim.simulate([0.0, t_star], x1_0, x2_0, ubar, disturbance=w,
                             rtol=1e-11, atol=1e-13)
        got = float(z @ resp.error[:, -1])
        want = closed_form_support(Acl, C, z, t_star, x1_0)
        assert abs(got - want) <= 1e-6 * abs(want), (ang, got, want)


def test_falsify_reaches_farthest_point_of_reachable_set():
    # From x~ = 0 with u~_2 = 0 the reachable sets of e grow with t, so the
    # worst max ||e|| on [0, T] is max_z h(z, T) (support function).
    asim, Acl, C = one_mode_case()
    T = 3.0
    res = asim.falsify(T, np.zeros(4), np.zeros(2), np.zeros(2),
                       n_starts=1, max_iter=14, seed=1, n_grid=2001,
                       rtol=1e-11, atol=1e-13)

    def h(ang):
        return closed_form_support(Acl, C, [math.cos(ang), math.sin(ang)],
                                   T, np.zeros(4))
    angs = np.linspace(0.0, math.pi, 91)
    k = int(np.argmax([h(a) for a in angs]))
    opt = minimize_scalar(lambda a: -h(a), bounds=(angs[max(k - 1, 0)],
                                                   angs[min(k + 1, 90)]),
                          method="bounded", options={"xatol": 1e-10})
    best = -opt.fun
    assert res.max_error <= best * (1 + 1e-6)
    assert res.max_error >= best * (1 - 1e-6), (res.max_error, best)
    assert all(res.holds.values())


@pytest.mark.parametrize("make", [cp.cases.case1, cp.cases.case2])
def test_falsified_worst_case_within_every_bound_on_paper_cases(make):
    case = make()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    T = 6.0
    res = asim.falsify(T, case.x1_0, case.x2_0, case.ubar, n_starts=2,
                       max_iter=2, seed=0, kappa=case.kappa)
    resp = res.response
    assert resp.disturbance_ok
    # the worst found is at least as bad as the paper's disturbance and as
    # the undisturbed run (an independent simulation)
    ref = asim.simulate(res.grid, case.x1_0, case.x2_0, case.ubar,
                        disturbance=case.disturbance)
    assert res.max_error >= ref.error_norm.max()
    for kind in KINDS:
        b = resp.bound(kind, kappa=case.kappa)
        assert np.all(resp.error_norm <= b), kind
        assert res.max_bound[kind] == pytest.approx(b.max())
    assert res.tightness == pytest.approx(
        resp.beta.max() / resp.error_norm.max())
    # the returned disturbance reproduces the run
    again = asim.simulate(res.grid, case.x1_0, case.x2_0, case.ubar,
                          disturbance=res.disturbance)
    assert again.error_norm.max() == pytest.approx(res.max_error, rel=1e-6)
    assert np.all(np.diff(res.history) >= 0)


def test_falsified_worst_case_within_bounds_on_random_systems():
    from test_random_systems import random_matched_system
    checked = 0
    for seed in range(4):
        concrete, abstraction, L, P, bound, rng = random_matched_system(
            seed, affine=bool(seed % 2))
        try:
            asim = cp.ApproximateSimulation(concrete, abstraction, L=L)
            asim.certify(lam=0.3)
        except (cp.GainError, cp.CertificateError):
            continue
        x2_0 = np.array([rng.uniform(-1, 1)])
        x1_0 = P @ x2_0 + 0.1 * rng.normal(size=3)
        res = asim.falsify(4.0, x1_0, x2_0,
                           lambda t: np.array([3.0 * np.sin(t)]),
                           n_starts=2, max_iter=2, seed=seed,
                           max_switches=400)
        assert res.response.disturbance_ok
        for kind in KINDS:
            assert np.all(res.response.error_norm
                          <= res.response.bound(kind)), (seed, kind)
        checked += 1
    assert checked >= 2


def _small_search(asim, case, **kw):
    return asim.falsify(2.0, case.x1_0, case.x2_0, case.ubar, n_starts=3,
                        max_iter=1, seed=7, n_grid=201, **kw)


def test_parallel_backends_match_serial():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    serial = _small_search(asim, case)
    par = _small_search(asim, case, n_jobs=2)
    assert par.max_error == serial.max_error
    assert np.array_equal(par.history, serial.history)
    rnd = asim.falsify(2.0, case.x1_0, case.x2_0, case.ubar, method="random",
                       budget=3, seed=7, n_grid=201)
    rnd2 = asim.falsify(2.0, case.x1_0, case.x2_0, case.ubar,
                        method="random", budget=3, seed=7, n_grid=201,
                        n_jobs=2)
    assert np.array_equal(rnd.history, rnd2.history)


@pytest.mark.parallel
def test_dask_local_cluster_matches_serial():
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed is not installed (optional "
        "extra 'parallel')")
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    serial = _small_search(asim, case)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2,
                                  processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, \
            distributed.Client(cluster) as client:
        viadask = _small_search(asim, case, backend="dask", client=client)
        viaclient = _small_search(asim, case, backend=client)
    assert viadask.max_error == serial.max_error
    assert np.array_equal(viadask.history, serial.history)
    assert np.array_equal(viaclient.history, serial.history)


def test_random_baseline_and_errors():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    rnd = asim.falsify(2.0, case.x1_0, case.x2_0, case.ubar, method="random",
                       budget=4, seed=3, n_grid=201)
    assert rnd.n_simulations == 4 and rnd.error_norms.shape == (4, 201)
    assert rnd.response.disturbance_ok
    assert rnd.max_error == pytest.approx(rnd.error_norms.max(), rel=1e-6)
    with pytest.raises(cp.PWAError, match="method"):
        asim.falsify(1.0, case.x1_0, case.x2_0, case.ubar, method="nope")
    with pytest.raises(cp.PWAError, match="backend"):
        asim.falsify(1.0, case.x1_0, case.x2_0, case.ubar, n_starts=2,
                     max_iter=1, backend="spark")


@pytest.mark.parametrize("kind", ["hold", "linear"])
def test_grid_disturbance_signal_is_the_grid_disturbance(kind):
    # the Signal handed to simulate takes the values of the grid signal
    # itself between the nodes (a "hold" grid is piecewise constant: by
    # hand, values[k] on [times[k], times[k+1]))
    times = np.array([0.0, 1.0, 2.5, 4.0])
    values = np.array([[1.0, 0.0], [0.0, -1.0], [-0.6, 0.8], [0.0, 1.0]])
    w = GridDisturbance(times, values, kind=kind)
    s = w.as_signal(2)
    for t in np.linspace(-0.5, 4.5, 41):
        np.testing.assert_allclose(s(t), w(t), rtol=0, atol=1e-15)
        if kind == "hold":
            k = min(max(int(np.searchsorted(times, t, "right")) - 1, 0), 3)
            np.testing.assert_array_equal(s(t), values[k])
    if kind == "hold":
        np.testing.assert_array_equal(s.breakpoints, times[1:])


# ---------------------------------------------------------------------------
# issue 21, item 7: a run that stopped early is not a search result
# ---------------------------------------------------------------------------
def _pendulum_on_its_edge():
    """A pendulum q'' = -sin q + u gridded on q in [-1, 1] (bounded), and
    a plan that starts at rest on the grid's edge q = -1 and only then
    accelerates inwards: a disturbance pushing outwards at t = 0 leaves
    the partition at once (status "outside")."""
    def pend(x, u):
        return np.array([x[1], -np.sin(x[0]) + u[0]])

    H = np.zeros((2, 3, 3))
    H[1, 0, 0] = 1.0
    sys = cp.pwa_from_nonlinear(
        pend, [np.linspace(-1.0, 1.0, 5)], u_range=([-1.5], [1.5]),
        x_range=([-1.0, -1.5], [1.0, 1.5]), bounded=True, hessian_bound=H,
        C=np.array([[1.0, 0.0]]))
    ab = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    K = [np.array([[-sys.A(i)[1, 0] - 4.0, -4.0]])
         for i in range(sys.nmodes)]
    asim = cp.ApproximateSimulation(sys, ab, P=np.eye(2), K=K,
                                    L=np.array([[-1.0, -2.0]]))
    asim.certify(lam=1.0)
    return asim


def test_falsify_from_a_cell_edge_returns_a_real_worst_case():
    asim = _pendulum_on_its_edge()
    x0 = np.array([-1.0, 0.0])               # on the cell's (outer) edge

    def ubar(t):
        return np.array([-1.0 + t])

    r0 = asim.simulate(3.0, x0, x0, ubar, outside="stop")
    assert r0.status == "completed"
    res = asim.falsify(3.0, x0, x0, ubar, n_starts=2, max_iter=2, seed=0,
                       n_grid=301, outside="stop")
    # the search result ran to T and is a real worst case
    assert res.complete and res.response.status == "completed"
    assert res.response.time[-1] == pytest.approx(3.0)
    assert res.max_error > 100 * r0.error_norm.max() + 1e-3
    assert res.holds["trajectory"]
    # the history says which runs stopped and how they were restarted
    assert len(res.history_status) == res.history.size == res.n_simulations
    restarted = [s for s in res.history_status if s.startswith("restarted")]
    assert restarted and all("outside at t =" in s and "nudged" in s
                             for s in restarted)
    assert not np.array_equal(res.x1_0, x0)      # nudged off the edge
    assert res.response.x1[:, 0] == pytest.approx(res.x1_0)


def test_nudge_direction_is_the_unit_inward_normal_sum():
    # the first quadrant {x0 >= 0, x1 >= 0} written with rows of norms 5
    # and 0.2, and the rest of the plane as three other cells: the nudge
    # from a point of a facet is that facet's unit inward normal, from the
    # corner the normalised sum of both, whatever the rows' scales
    from ctrl_pwa.hierarchy.falsification.starts import nudge_direction
    m = ct.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2)))
    regions = [([[5.0, 0.0], [0.0, 0.2]], [0.0, 0.0]),
               ([[-1.0, 0.0], [0.0, 1.0]], [0.0, 0.0]),
               ([[-1.0, 0.0], [0.0, -1.0]], [0.0, 0.0]),
               ([[1.0, 0.0], [0.0, -1.0]], [0.0, 0.0])]
    sys = cp.PWASystem([m] * 4, regions, disturbance_bound=0.1)
    asim = cp.ApproximateSimulation(
        sys, ct.ss(-np.eye(2), np.eye(2), np.eye(2), np.zeros((2, 2))))
    assert nudge_direction(asim, [0.5, 0.5], [0.0, 0.0]) is None
    # which cell a facet point is assigned to is the partition's choice;
    # the nudge must point into that cell, along its facet's unit normal
    for x, expected in [([0.5, 0.0], {(0.0, 1.0), (0.0, -1.0)}),
                        ([0.0, 0.5], {(1.0, 0.0), (-1.0, 0.0)})]:
        d = nudge_direction(asim, x, [0.0, 0.0])
        assert tuple(np.round(d, 12) + 0.0) in expected
        i = asim.active_pair(x, [0.0, 0.0])[0]
        assert sys.regions[i].contains(np.asarray(x) + 1e-3 * d)
    # the corner is in the scaled cell 0: without the normalisation the
    # sum of its rows would point along (5, 0.2)
    assert asim.active_pair([0.0, 0.0], [0.0, 0.0])[0] == 0
    d = nudge_direction(asim, [0.0, 0.0], [0.0, 0.0])
    assert np.allclose(d, [math.sqrt(0.5)] * 2, rtol=0, atol=1e-12)
