"""Tests of ctrl_pwa.certification.bounds: the simulation function (paper eqs. (12),
(13)) and the three bounds of D9, checked against simulations of a
single (non-switching) joint system under bounded disturbances, including
adversarial ones.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import sqrtm

from ctrl_pwa.certification.bounds import (KINDS, TrajectoryBound,
                             corrected_bound, paper_b, paper_bound,
                             precision, simulation_function, storage,
                             trajectory_bound_samples, trajectory_rate)
from ctrl_pwa.certification.certificate import Certificate
from ctrl_pwa.certification.solve import certify
from ctrl_pwa.errors import CertificateError, DimensionError, ModelError
from ctrl_pwa import cases
from joint_builders import make_joint, paper_joints

I2 = np.eye(2)
Z2 = np.zeros((2, 2))
RTOL_ODE = 1e-10
ATOL_ODE = 1e-12


# ---------------------------------------------------------------------------
# local builders (independent of joint.joint_system)
# ---------------------------------------------------------------------------
def case1_joint(cell="universe", i=0):
    """A pair of Case 1 (`ctrl_pwa.cases.case1`; n = 6, m = 2,
    x_2' = -x_2 + u~_2) on its cone, or on the whole space."""
    cells = ({(i, 0): (np.zeros((0, 6)), np.zeros(0))}
             if cell == "universe" else None)
    return paper_joints(cases.case1(), np.vstack([I2, Z2, Z2]), [(i, 0)],
                        cells)[0]


def affine_joint(half_width=100.0):
    """Case 2's mode 3 by abstraction mode 2 (`ctrl_pwa.cases.case2`;
    n = 4, m = 2, x_2' = -2 x_2 + u~_2) on a wide affine strip
    |x1_0| <= half_width (no abstraction rows)."""
    E = np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0]])
    return paper_joints(cases.case2(), np.vstack([I2, Z2]), [(2, 1)],
                        {(2, 1): (E, [-half_width, -half_width])},
                        abstraction_rows=False)[0]


U_AMP = 1.5       # ||u~_2(t)|| = U_AMP


def ubar(t):
    return U_AMP * np.array([np.cos(0.7 * t), np.sin(0.7 * t)])


@pytest.fixture(scope="module")
def cone_cert():
    J = case1_joint()
    x2_sup = 2.0
    return J, certify([J], lam=1.0, ubar_sup=U_AMP, x2_sup=x2_sup), x2_sup


@pytest.fixture(scope="module")
def affine_cert():
    J = affine_joint()
    # the lifted statement (m > 0, Mbar of size N + 1) is the monolithic
    # path's; constraint generation states this cell in the cone form
    return J, certify([J], lam=1.0, ubar_sup=U_AMP, x2_sup=2.0,
                      method="monolithic"), 2.0


@pytest.fixture(scope="module")
def case1_cert():
    joints = [case1_joint("cone", i) for i in range(3)]
    return joints, certify(joints, lam=1.0)


# ---------------------------------------------------------------------------
# simulation function
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["cone_cert", "affine_cert", "case1_cert"])
def test_S_dominates_error(which, request):
    data = request.getfixturevalue(which)
    joints, cert = ((data[0], data[1]) if isinstance(data[0], list)
                    else ([data[0]], data[1]))
    rng = np.random.default_rng(3)
    for J in joints:
        W = rng.normal(size=(J.N, 500)) * rng.uniform(0.01, 100, size=500)
        S = storage(cert, J.pair, W)
        e = np.linalg.norm(J.C_prime @ W, axis=0)
        assert np.all(e <= S * (1 + 1e-9) + 1e-12)
        # vectorised == per column, kappa
        assert np.isclose(storage(cert, J.pair, W[:, 7]), S[7], rtol=1e-12)
        assert np.allclose(simulation_function(cert, J.pair, W, kappa=8),
                           S / 8)
        # by hand with Mbar and omega_bar
        Mb = cert.Mbar(J.pair)
        wb = W[:, 3] if Mb.shape[0] == J.N else np.append(W[:, 3], 1.0)
        assert np.isclose(S[3], np.sqrt(wb @ Mb @ wb), rtol=1e-12)


def test_S_at_zero_is_sqrt_m(affine_cert, cone_cert):
    J, cert, _ = affine_cert
    assert cert.m[J.pair] > 0
    # S is rounded up (issue 19): sqrt(m) to the float just above
    S0, r = storage(cert, J.pair, np.zeros(J.N)), np.sqrt(cert.m[J.pair])
    assert r <= S0 <= np.nextafter(r, np.inf)
    J, cert, _ = cone_cert
    assert storage(cert, J.pair, np.zeros(J.N)) == 0.0


@pytest.mark.parametrize("which", ["cone_cert", "affine_cert"])
def test_gains_against_direct_computation(which, request):
    J, cert, _ = request.getfixturevalue(which)
    Mb = cert.Mbar(J.pair)
    D = Mb.shape[0]
    R = np.real(sqrtm(Mb))
    B2, Cc, B1 = J.B2bar[:D], J.C_c_bar[:D], J.B1bar[:D]
    g = cert.gains(J.pair)
    direct = [np.linalg.norm(R @ X, 2) for X in (B2, Cc, B1)]
    assert np.allclose(g, direct, rtol=1e-6)
    via_eig = [np.sqrt(np.linalg.eigvalsh(X.T @ Mb @ X).max())
               for X in (B2, Cc, B1)]
    assert np.allclose(g, via_eig, rtol=1e-6)
    # paper's b: 2 d / lam (+ sqrt m on affine cells)
    d = g[0] * 1.0 + g[1] * J.c_bound + g[2] * 2.0
    b = 2 * d / cert.lam + (np.sqrt(cert.m[J.pair]) if D > J.N else 0.0)
    assert np.isclose(paper_b(cert, J.pair, 1.0, 2.0), b, rtol=1e-12)


# ---------------------------------------------------------------------------
# the comparison lemma, numerically
# ---------------------------------------------------------------------------
def _simulate(J, cert, disturbance, omega0, T=20.0, pieces=None):
    """Integrate z = [omega; beta]: omega' = A' w + B1 x2 + B2 u + C_c c,
    beta' = TrajectoryBound.rate.  ``pieces``: switching times of a
    piecewise-constant disturbance (integrated piece by piece)."""
    tb = TrajectoryBound(cert)
    n, N = J.n, J.N
    Cc = J.C_c

    def rhs(t, z):
        w, beta = z[:N], z[N]
        x2, u = w[n:], ubar(t)
        c = disturbance(t, w)
        dz = np.empty(N + 1)
        dz[:N] = J.A_prime @ w + J.B1 @ x2 + J.B2 @ u + Cc @ c
        dz[N] = tb.rate(J.pair, beta, x2, u)
        return dz

    edges = [0.0] + list(pieces if pieces is not None else []) + [T]
    z = np.append(omega0, tb.beta0(storage(cert, J.pair, omega0)))
    ts, zs = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        te = np.linspace(a, b, max(3, int(60 * (b - a))))
        sol = solve_ivp(rhs, (a, b), z, t_eval=te, rtol=RTOL_ODE,
                        atol=ATOL_ODE, method="DOP853")
        assert sol.success
        ts.append(sol.t)
        zs.append(sol.y)
        z = sol.y[:, -1]
    return np.concatenate(ts), np.hstack(zs)


def _worst(J, cert):
    """c = c_bar * C_c' Mbar w_bar / ||.||: the direction that increases S
    fastest."""
    Mb = cert.Mbar(J.pair)
    lifted = Mb.shape[0] > J.N

    def c(t, w):
        wb = np.append(w, 1.0) if lifted else w
        g = (Mb @ wb)[:J.n]
        nrm = np.linalg.norm(g)
        return J.c_bound * g / nrm if nrm > 0 else np.zeros(J.n)

    return c


def _paperlike(J, cert):
    return lambda t, w: (-0.1 + 0.05 * np.sin(t)) * np.ones(J.n) \
        * (J.c_bound / (0.15 * np.sqrt(J.n)))


SWITCH_TIMES = np.arange(0.5, 20.0, 0.5)


def _sign_switching(J, cert):
    rng = np.random.default_rng(11)
    signs = rng.choice([-1.0, 1.0], size=(SWITCH_TIMES.size + 1, J.n))

    def c(t, w):
        k = int(np.searchsorted(SWITCH_TIMES, t, side="right"))
        # inside piece k the value is constant; at an edge use the piece
        # being integrated (the solver never evaluates beyond its span)
        return J.c_bound * signs[min(k, signs.shape[0] - 1)] / np.sqrt(J.n)

    return c


DISTURBANCES = {"paper": _paperlike, "worst": _worst,
                "sign": _sign_switching}


@pytest.mark.parametrize("which", ["cone_cert", "affine_cert"])
@pytest.mark.parametrize("dist", sorted(DISTURBANCES))
def test_comparison_lemma(which, dist, request):
    J, cert, x2_sup = request.getfixturevalue(which)
    n, N = J.n, J.N
    omega0 = np.zeros(N)
    omega0[:2] = [0.4, -0.3]                # x~(0): initial tracking error
    omega0[n:] = [1.2, -0.8]                # x_2(0), ||.|| <= x2_sup
    decay = -np.max(np.linalg.eigvals(J.A_prime[n:, n:]).real)
    # a-priori sup ||x_2|| for x_2' = -decay x_2 + u~_2
    assert max(np.linalg.norm(omega0[n:]), U_AMP / decay) <= x2_sup
    c = DISTURBANCES[dist](J, cert)
    pieces = SWITCH_TIMES if dist == "sign" else None
    t, z = _simulate(J, cert, c, omega0, pieces=pieces)
    W, beta = z[:N], z[N]
    cn = np.array([np.linalg.norm(c(tk, W[:, k])) for k, tk in enumerate(t)])
    assert np.all(cn <= J.c_bound * (1 + 1e-12))
    assert np.all(np.linalg.norm(W[n:], axis=0) <= x2_sup)
    if J.Ebar.shape[0]:                      # stayed in the affine cell
        assert np.all(J.Ebar @ np.vstack([W, np.ones_like(t)]) >= 0)
    e = np.linalg.norm(J.C_prime @ W, axis=0)
    S = storage(cert, J.pair, W)
    S0 = S[0]
    corrected = precision(cert, S0, U_AMP, x2_sup)
    assert np.all(e <= S * (1 + 1e-9) + 1e-12)
    assert np.all(S <= beta * (1 + 1e-7) + 1e-9)
    assert np.all(beta <= corrected * (1 + 1e-9))
    assert np.max(e) > 0.01 * corrected       # not a vacuous comparison
    # the time-series kinds
    cb = corrected_bound(cert, S, U_AMP, x2_sup)
    assert cb.shape == t.shape and np.all(cb == corrected)
    pb = paper_bound(cert, S, [J.pair] * t.size, U_AMP, x2_sup, kappa=8)
    assert np.all(e <= pb)
    assert np.all(pb >= S)
    assert precision(cert, S0, U_AMP, x2_sup, kind="paper", kappa=8) \
        >= corrected
    # offline comparison bound on the samples ~ the one integrated inline
    x2, u = W[n:], np.array([ubar(tk) for tk in t]).T
    off = trajectory_bound_samples(cert, t, [J.pair] * t.size, x2, u, S0)
    assert np.allclose(off, beta, rtol=2e-3, atol=1e-6)
    # the trajectory bound is the tightest of the three here
    assert np.max(beta) <= corrected


def test_worst_direction_reaches_bound_within_factor(cone_cert):
    """Under the worst-direction disturbance with zero plan the bound is
    reached within about a factor 2 at steady state (S ~ 0.45 beta)."""
    J, cert, _ = cone_cert
    c = _worst(J, cert)
    N = J.N
    omega0 = np.zeros(N)
    omega0[0] = 1e-3
    tb = TrajectoryBound(cert)

    def rhs(t, z):
        w, beta = z[:N], z[N]
        dz = np.empty(N + 1)
        dz[:N] = J.A_prime @ w + J.C_c @ c(t, w)
        dz[N] = tb.rate(J.pair, beta, w[J.n:], np.zeros(2))
        return dz

    z0 = np.append(omega0, storage(cert, J.pair, omega0))
    sol = solve_ivp(rhs, (0, 30), z0, rtol=RTOL_ODE, atol=ATOL_ODE,
                    method="DOP853")
    S_end = storage(cert, J.pair, sol.y[:N, -1])
    beta_end = sol.y[N, -1]
    assert S_end <= beta_end * (1 + 1e-7)
    assert S_end >= 0.3 * beta_end            # within a factor ~2 (0.45)


# ---------------------------------------------------------------------------
# switching certificates: lifting and refusal of per-pair M
# ---------------------------------------------------------------------------
def _mixed():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    K = -np.array([[4.0, 4.0]])
    C = np.array([[1.0, 0.0]])
    P = np.array([[1.0], [0.0]])
    F, G, L = np.zeros((1, 1)), np.eye(1), -np.eye(1)
    cone = make_joint((0, 0), A, B, K, C, F, G, L, P, [[1.0, 0.0]], [0.0],
                      0.1)
    aff = make_joint((1, 0), A, B, K, C, F, G, L, P,
                     [[-1.0, 0.0], [1.0, 0.0]], [-1.0, -3.0], 0.1)
    return [cone, aff]


def test_mixed_common_certificate_S_is_continuous():
    joints = _mixed()
    cert = certify(joints, lam=0.5)
    W = np.random.default_rng(5).normal(size=(3, 50))
    assert np.allclose(storage(cert, (0, 0), W), storage(cert, (1, 0), W))
    tb = TrajectoryBound(cert)
    assert tb.sqrt_m == pytest.approx(np.sqrt(cert.m[(0, 0)]))
    delta = precision(cert, 0.0, 1.0, 1.0)
    assert delta == pytest.approx(cert.bound)


def test_per_pair_certificate_is_refused():
    joints = _mixed()
    cert = certify(joints, lam=0.5, structure="per_pair")
    with pytest.raises(CertificateError):
        TrajectoryBound(cert)
    with pytest.raises(CertificateError):
        precision(cert, 0.0, 1.0, 1.0)
    with pytest.raises(CertificateError):
        corrected_bound(cert, [0.0, 1.0], 1.0, 1.0)
    # the paper's own formula works with per-pair M_ij
    p = precision(cert, 0.0, 1.0, 1.0, kind="paper", kappa=2.0)
    assert p == pytest.approx(2.0 * max(paper_b(cert, q, 1.0, 1.0)
                                        for q in cert.pairs))
    # a single-pair per_pair certificate is fine
    single = certify(joints[:1], lam=0.5, structure="per_pair")
    assert TrajectoryBound(single).beta0(0.25) == 0.25


def test_trajectory_bound_checks_certificate(cone_cert):
    J, cert, _ = cone_cert
    bad = Certificate(cert.lam, list(cert.pairs),
                      {p: 0.1 * M for p, M in cert.M.items()}, dict(cert.m),
                      dict(cert.U), dict(cert.W), dict(cert.lifted),
                      cert.structure, cert.solver, cert.status, 0.0,
                      dict(cert.joints))
    with pytest.raises(CertificateError):
        TrajectoryBound(bad)
    # issue 19: check=False skips only the float verify; the bound still
    # needs a proof, and the error names the pair and the LMI
    with pytest.raises(CertificateError, match=r"pair \(0, 0\), L1") as err:
        TrajectoryBound(bad, check=False)
    assert err.value.pair == (0, 0)
    assert TrajectoryBound(cert, check=False).half_lam == 0.5


# ---------------------------------------------------------------------------
# rate formula and offline integration
# ---------------------------------------------------------------------------
def test_rate_formula(affine_cert):
    J, cert, _ = affine_cert
    rng = np.random.default_rng(9)
    tb = TrajectoryBound(cert)
    R = np.real(sqrtm(cert.Mbar(J.pair)))
    g2 = cert.gains(J.pair)[1]
    for _ in range(20):
        x2, u = rng.normal(size=2), rng.normal(size=2)
        beta = rng.uniform(0, 5)
        d = np.linalg.norm(R @ (J.B1bar @ x2 + J.B2bar @ u))
        expected = (-0.5 * cert.lam * beta
                    + 0.5 * cert.lam * np.sqrt(cert.m[J.pair])
                    + d + g2 * J.c_bound)
        assert tb.rate(J.pair, beta, x2, u) == pytest.approx(expected,
                                                             rel=1e-6)
        assert trajectory_rate(cert, J.pair, beta, x2, u) == \
            pytest.approx(tb.rate(J.pair, beta, x2, u), rel=1e-12)
        assert tb.d(J.pair, x2, u) == pytest.approx(d + g2 * J.c_bound,
                                                    rel=1e-6)


def test_offline_integration_against_solve_ivp(cone_cert):
    J, cert, _ = cone_cert
    tb = TrajectoryBound(cert)
    t = np.linspace(0.0, 10.0, 41)
    t = np.sort(np.append(t, [5.0]))            # a repeated time
    x2 = np.vstack([np.sin(t), np.cos(2 * t)])
    u = np.vstack([np.cos(t), 0.5 * t / 10])
    beta = trajectory_bound_samples(cert, t, [J.pair] * t.size, x2, u, 0.7)
    assert beta[0] == 0.7

    def dlin(s):                                 # d on the interpolants
        k = min(np.searchsorted(t, s, side="right") - 1, t.size - 2)
        while t[k + 1] == t[k]:
            k += 1
        th = (s - t[k]) / (t[k + 1] - t[k])
        d0 = tb.d(J.pair, x2[:, k], u[:, k])
        d1 = tb.d(J.pair, x2[:, k + 1], u[:, k + 1])
        return (1 - th) * d0 + th * d1

    sol = solve_ivp(lambda s, b: [-tb.half_lam * b[0] + dlin(s)], (0, 10),
                    [0.7], t_eval=np.unique(t), rtol=1e-11, atol=1e-13,
                    max_step=0.05)
    first = np.unique(t, return_index=True)[1]
    assert np.allclose(beta[first], sol.y[0], rtol=1e-7)
    k = int(np.flatnonzero(t == 5.0)[0])
    assert beta[k] == beta[k + 1]               # nothing happens at dt = 0


# ---------------------------------------------------------------------------
# argument checking
# ---------------------------------------------------------------------------
def test_bad_arguments(cone_cert):
    J, cert, _ = cone_cert
    with pytest.raises(ModelError):
        precision(cert, 0.0, 1.0, 1.0, kind="trajectory")
    with pytest.raises(ModelError):
        precision(cert, -1.0, 1.0, 1.0)
    with pytest.raises(ModelError):
        simulation_function(cert, J.pair, np.zeros(J.N), kappa=0)
    with pytest.raises(DimensionError):
        storage(cert, J.pair, np.zeros(J.N + 1))
    with pytest.raises(CertificateError):
        storage(cert, (7, 7), np.zeros(J.N))
    with pytest.raises(DimensionError):
        paper_bound(cert, [1.0, 2.0], [J.pair], 1.0, 1.0, 1.0)
    with pytest.raises(ModelError):
        storage("not a certificate", J.pair, np.zeros(J.N))
    with pytest.raises(ModelError):
        trajectory_bound_samples(cert, [1.0, 0.0], [J.pair] * 2,
                                 np.zeros((2, 2)), np.zeros((2, 2)), 0.0)
    assert KINDS == ("trajectory", "corrected", "paper")
