"""``certify(scale=...)`` (issue 21, item 5): the LMIs solved in
x_1 = diag(t) x_1', the certificate mapped back to the user's
coordinates by the congruence and proven there; ``scale="auto"`` a small
search whose merit is the proven bound in the user's units.
"""

import dataclasses
import math

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.approx import scaling
from checks import independent_check
from paper_cases import case1_in_units


def _paper(name):
    case = getattr(cp.cases, name)()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    return case, asim


def _lmi_eigs(cert, J):
    """min eig (L1), min eig (L2), max eig (L3) of ``cert`` for the user's
    joint system ``J``, formed here from A', C', Ebar and M, m, U, W
    (paper eqs. (14), (15); the lifted form on omega_bar = [omega; 1])."""
    p, N = J.pair, J.N
    M = np.asarray(cert.M[p], dtype=float)
    lam = cert.lam if cert.pair_lam is None else cert.pair_lam[p]
    U, W = np.asarray(cert.U[p], float), np.asarray(cert.W[p], float)
    E = np.asarray(J.Ebar, float)
    if cert.lifted[p]:
        Mb = np.zeros((N + 1, N + 1))
        Mb[:N, :N], Mb[N, N] = M, cert.m[p]
        A = np.zeros((N + 1, N + 1))
        A[:N, :N] = J.A_prime
        C = np.hstack([J.C_prime, np.zeros((J.C_prime.shape[0], 1))])
        lamb = np.diag([lam] * N + [0.0])
    else:
        Mb, A, C, E = M, np.asarray(J.A_prime), np.asarray(J.C_prime), \
            E[:, :N]
        lamb = lam * np.eye(N)
    L1 = Mb - C.T @ C
    L2 = Mb - E.T @ U @ E
    L3 = A.T @ Mb + Mb @ A + E.T @ W @ E + lamb @ Mb
    L3 = L3[:N, :N] if cert.lifted[p] else L3
    return (np.linalg.eigvalsh(L1).min(), np.linalg.eigvalsh(L2).min(),
            np.linalg.eigvalsh(0.5 * (L3 + L3.T)).max())


def _assert_lmis_hold(cert, joints):
    for p in cert.pairs:
        l1, l2, l3 = _lmi_eigs(cert, joints[p])
        assert l1 > 0 and l2 > 0 and l3 < 0, (p, l1, l2, l3)


# ---------------------------------------------------------------------------
# scale=None: today's certificate, bit for bit
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name, lam", [("case1", None), ("case2", 1.0)])
def test_scale_none_is_todays_certificate_bit_for_bit(name, lam):
    case, asim = _paper(name)
    joints = [asim.joint(*p) for p in asim.pairs]
    ref = cp.certify(joints, lam=lam)          # the certification layer
    got = asim.certify(lam=lam, scale=None)
    assert got.lam == ref.lam and got.bound == ref.bound
    assert got.search == ref.search and asim.scale_search is None
    for p in ref.pairs:
        assert np.array_equal(got.M[p], ref.M[p])
        assert got.m[p] == ref.m[p]
        assert np.array_equal(got.U[p], ref.U[p])
        assert np.array_equal(got.W[p], ref.W[p])


# ---------------------------------------------------------------------------
# a given diagonal scale
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def case1_scaled():
    case, asim = _paper("case1")
    t = np.array([1.0, 1.0, 3.0, 3.0, 0.3, 0.3])      # not powers of two
    cert = asim.certify(lam=1.0, scale=t)
    return case, asim, t, cert


def test_given_scale_certificate_is_in_user_coordinates_and_proves(
        case1_scaled):
    case, asim, t, cert = case1_scaled
    assert asim.certificate is cert
    for p in cert.pairs:
        assert cert.joints[p] is asim.joint(*p)     # the user's systems
    assert cert.verify().ok and cert.prove().ok
    rec = asim.scale_search
    assert rec.calls == 1 and np.array_equal(rec.best, t)
    assert rec.candidates[0]["status"] == "proven"
    assert rec.candidates[0]["merit"] == cert.bound


def test_given_scale_mapped_back_lmis_hold_independently(case1_scaled):
    _, asim, _, cert = case1_scaled
    joints = {p: asim.joint(*p) for p in cert.pairs}
    _assert_lmis_hold(cert, joints)
    independent_check(cert, joints)


def test_given_scale_is_not_the_same_m_but_the_same_lmis(case1_scaled):
    """The map is M = S^-1 M_s S^-1: certifying the scaled joints at the
    same lambda and mapping by hand gives the certificate's M (up to the
    proof's repair, which scales M by 1 + eps)."""
    case, asim, t, cert = case1_scaled
    Js = [scaling.scaled_joint(asim.joint(*p), t) for p in asim.pairs]
    with scaling.as_stated():       # a scaled candidate is not balanced
        cs = cp.certify(Js, lam=1.0)
    s = np.concatenate([t, np.ones(Js[0].m)])
    p = cert.pairs[0]
    back = np.asarray(cs.M[p]) / np.outer(s, s)
    eps = cert.repair.eps
    assert np.allclose(cert.M[p], back * (1.0 + eps), rtol=1e-12,
                       atol=1e-14 * np.abs(back).max())
    M0 = asim.certify(lam=1.0).M[p]                # T = I differs
    assert not np.allclose(M0, cert.M[p], rtol=1e-6)


def test_given_scale_bound_holds_under_a_bang_bang_disturbance(
        case1_scaled):
    case, asim, t, cert = case1_scaled
    cbar = float(np.max(case.concrete.disturbance_bound))
    assert cbar > 0
    rng = np.random.default_rng(21)
    times = np.arange(0.0, case.T, 0.25)
    n = case.concrete.nstates
    w = rng.choice([-1.0, 1.0], size=(times.size, n)) * cbar / np.sqrt(n)
    resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                         disturbance=(times, w), certificate=cert,
                         input_hold="zoh")
    assert bool(np.all(resp.disturbance_ok))
    e = resp.error_norm
    assert e.max() > 0.05                       # the run does something
    for kind in ("trajectory", "corrected"):
        assert np.all(e <= resp.bound(kind, kappa=1.0)), kind


def test_scale_on_badly_scaled_units_undoes_them():
    """Case 1 in units diag(1, 1, 1e2, 1e2, 1e4, 1e4) (issue 19 item 8):
    the scale that undoes the units (x_user = S x', so t = diag(S))
    certifies and proves in the user's (badly scaled) coordinates with the
    bound of the well-scaled system solved as stated (the same problem:
    equal to 1e-12; measured: bit for bit), and within 1e-4 of its balanced
    default (measured 3.8e-5).  The other direction (t = 1 / diag(S))
    makes the units worse, and as stated they fail: a typed error."""
    S = np.diag([1.0, 1.0, 1e2, 1e2, 1e4, 1e4])
    well, bad = case1_in_units(np.eye(6)), case1_in_units(S)
    c0 = well.certify(lam=1.0)
    with scaling.as_stated():
        stated = case1_in_units(np.eye(6)).certify(lam=1.0)
    c1 = bad.certify(lam=1.0, scale=np.diag(S))
    assert c1.prove().ok
    joints = {p: bad.joint(*p) for p in c1.pairs}
    _assert_lmis_hold(c1, joints)
    assert c1.bound == pytest.approx(stated.bound, rel=1e-12)
    assert c1.bound == pytest.approx(c0.bound, rel=1e-4)
    with pytest.raises(cp.CertificateError):
        bad.certify(lam=1.0, scale=1.0 / np.diag(S))


# ---------------------------------------------------------------------------
# scale="auto"
# ---------------------------------------------------------------------------
def _check_auto(asim, cert_none, cert_auto, budget):
    rec = asim.scale_search
    assert rec.calls <= budget
    first = rec.candidates[0]
    assert np.array_equal(first["scale"], np.ones(asim.concrete.nstates))
    assert first["merit"] == cert_none.bound
    assert cert_auto.bound <= cert_none.bound
    assert cert_auto.bound == min(r["merit"] for r in rec.candidates
                                  if r["merit"] is not None)
    assert cert_auto.prove().ok
    for p in cert_auto.pairs:
        assert cert_auto.joints[p] is asim.joint(*p)
    _assert_lmis_hold(cert_auto, {p: asim.joint(*p)
                                  for p in cert_auto.pairs})
    assert rec.solves >= rec.calls


def test_auto_never_worse_than_none_case1():
    _, asim = _paper("case1")
    c0 = asim.certify(lam=1.0)
    ca = asim.certify(lam=1.0, scale="auto", scale_budget=7)
    _check_auto(asim, c0, ca, 7)
    # the default rule: positions (read by C) fixed, one group each else
    assert asim.scale_search.groups == [(2,), (3,), (4,), (5,)]


@pytest.mark.parametrize("structured", [False, True])
def test_auto_never_worse_than_none_on_the_arm(structured):
    arm = cp.cases.two_link_arm(cells=3, structured=structured)
    asim = cp.ApproximateSimulation(arm.concrete, arm.abstraction, P=arm.P,
                                    K=arm.K, L=arm.L)
    kw = dict(lam=arm.lam, ubar_sup=arm.ubar_sup, x2_sup=arm.x2_sup,
              s_procedure=False)
    c0 = asim.certify(**kw)
    ca = asim.certify(scale="auto", scale_budget=6, **kw)
    _check_auto(asim, c0, ca, 6)
    assert asim.scale_search.groups == ([(2, 3)] if structured
                                        else [(2,), (3,)])


def test_auto_on_badly_scaled_units():
    bad = case1_in_units(np.diag([1.0, 1.0, 1e2, 1e2, 1e4, 1e4]))
    c0 = bad.certify(lam=1.0)
    ca = bad.certify(lam=1.0, scale="auto", scale_groups=[(2, 3), (4, 5)],
                     scale_budget=6)
    _check_auto(bad, c0, ca, 6)


def test_auto_with_a_merit_of_the_users_choice():
    case, asim = _paper("case1")
    c0 = asim.certify(lam=1.0)

    def prec(c):
        return asim.precision(case.x1_0, case.x2_0, 3.5, 3.1, certificate=c)

    ca = asim.certify(lam=1.0, scale="auto", scale_merit=prec,
                      scale_groups=[(2, 3, 4, 5)], scale_budget=4)
    rec = asim.scale_search
    assert rec.merit_name == "prec" and rec.calls <= 4
    assert prec(ca) <= prec(c0)
    assert prec(ca) == min(r["merit"] for r in rec.candidates
                           if r["merit"] is not None)


def test_a_failing_candidate_is_recorded_and_never_chosen():
    """A solver failure at some T is not infeasibility (the search goes on),
    and a candidate whose certificate does not prove in the user's
    coordinates is never returned."""
    _, asim = _paper("case1")
    joints = {p: asim.joint(*p) for p in asim.pairs}
    calls = []

    def solve(js, lam):
        t = getattr(js[0], "scale", None)
        calls.append(None if t is None else tuple(t))
        if t is not None and t[2] == 8.0:
            raise cp.CertificateError("simulated failure",
                                      reason="solver_failure")
        cert = cp.certify(js, lam=lam)
        if t is not None and t[2] == 0.125:
            # a certificate whose M is too small for (L1): must not prove
            cert = dataclasses.replace(
                cert, M={p: 1e-3 * np.asarray(cert.M[p]) for p in cert.pairs})
        return cert

    cert, rec = scaling.scaled_certify(solve, joints, "auto", 1.0,
                                       groups=[(2,)], budget=7)
    status = {r["scale"][2]: r["status"] for r in rec.candidates}
    assert status[8.0].startswith("solver_failure")
    assert not status[0.125].startswith("proven")
    assert rec.calls == len(calls) == 7          # went on after both
    assert rec.best[2] not in (8.0, 0.125)
    assert cert.prove().ok
    _assert_lmis_hold(cert, joints)


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small():
    _, asim = _paper("case1")
    return asim


@pytest.mark.parametrize("scale, err, match", [
    ([1.0, 1.0, 1.0], cp.DimensionError, r"scale has shape \(3,\), "
     r"expected \(6,\)"),
    (np.ones((6, 6)), cp.DimensionError, "one factor per concrete state"),
    ([1, 1, 0, 1, 1, 1], cp.ModelError, r"scale\[2\] = 0.0"),
    ([1, 1, -2, 1, 1, 1], cp.ModelError, r"scale\[2\] = -2.0.*> 0"),
    ([1, 1, 1, np.nan, 1, 1], cp.ModelError, r"scale\[3\] = nan"),
    ([1, 1, 1, 1, np.inf, 1], cp.ModelError, r"scale\[4\] = inf"),
    ("Auto", cp.ModelError, r"None, 'auto' or 6 positive factors"),
    ([True] * 6, cp.ModelError, "positive real factors"),
    (["a"] * 6, cp.ModelError, "positive real factors"),
])
def test_bad_scale_is_refused(small, scale, err, match):
    with pytest.raises(err, match=match):
        small.certify(lam=1.0, scale=scale)


@pytest.mark.parametrize("kw, match", [
    ({"scale": "auto", "scale_groups": [(2, 3), (3, 4)]}, "two scale_groups"),
    ({"scale": "auto", "scale_groups": [(2, 9)]}, "coordinate 9"),
    ({"scale": "auto", "scale_groups": [()]}, "empty group"),
    ({"scale": "auto", "scale_groups": 3}, "list of sequences"),
    ({"scale": "auto", "scale_budget": 0}, "scale_budget must be an int"),
    ({"scale": "auto", "scale_merit": "trajectory"}, "scale_merit must be"),
    ({"scale_groups": [(2,)]}, "need scale='auto'"),
    ({"scale": [1.0] * 6, "scale_budget": 3}, "belong to scale='auto'"),
])
def test_bad_scale_options_are_refused(small, kw, match):
    with pytest.raises(cp.ModelError, match=match):
        small.certify(lam=1.0, **kw)


@pytest.mark.parametrize("name, t, kw", [
    ("case1", [1.0, 1.0, 2.0, 2.0, 0.5, 0.5],
     {"method": "constraint_generation"}),
    ("case1", [1.0, 1.0, 2.0, 2.0, 0.5, 0.5], {"structure": "per_pair"}),
    ("case1", [1.0, 1.0, 2.0, 2.0, 0.5, 0.5], {"backend": "cvxpy"}),
    ("case2", [1.0, 1.0, 3.0, 0.3], {}),
])
def test_given_scale_on_every_path_proves_in_user_coordinates(name, t, kw):
    _, asim = _paper(name)
    cert = asim.certify(lam=1.0, scale=t, **kw)
    joints = {p: asim.joint(*p) for p in cert.pairs}
    assert all(cert.joints[p] is joints[p] for p in cert.pairs)
    assert cert.prove().ok
    _assert_lmis_hold(cert, joints)
    ref = asim.certify(lam=1.0, **kw)
    # the same problem in other units: the bound moves only by what the
    # margins, the regulariser and the solver make of the units
    assert cert.bound == pytest.approx(ref.bound, rel=0.05)


def test_given_scale_on_the_arm_with_the_s_procedure():
    """Lifted cells (affine rows, U_p and W_p in use) of a model built by
    pwa_from_nonlinear: the map keeps m, U and W and proves."""
    arm = cp.cases.two_link_arm(cells=3, structured=True)
    asim = cp.ApproximateSimulation(arm.concrete, arm.abstraction, P=arm.P,
                                    K=arm.K, L=arm.L)
    cert = asim.certify(lam=arm.lam, ubar_sup=arm.ubar_sup,
                        x2_sup=arm.x2_sup, scale=[1.0, 1.0, 8.0, 8.0])
    joints = {p: asim.joint(*p) for p in cert.pairs}
    assert any(cert.lifted.values())
    assert any(np.abs(np.asarray(cert.W[p])).max() > 0 for p in cert.pairs)
    assert cert.prove().ok
    _assert_lmis_hold(cert, joints)


def test_auto_goes_on_when_the_identity_fails():
    """T = I failing (here a simulated solver failure) is not the end of
    the search: the other T are tried at the user's lambda."""
    _, asim = _paper("case1")
    joints = {p: asim.joint(*p) for p in asim.pairs}

    def solve(js, lam):
        if getattr(js[0], "scale", None) is None:
            raise cp.CertificateError("simulated failure at T = I",
                                      reason="solver_failure")
        return cp.certify(js, lam=lam)

    cert, rec = scaling.scaled_certify(solve, joints, "auto", 1.0,
                                       groups=[(2, 3)], budget=3)
    assert rec.candidates[0]["reason"] == "solver_failure"
    assert rec.calls == 3 and rec.best[2] != 1.0
    assert cert.prove().ok
    _assert_lmis_hold(cert, joints)

    def never(js, lam):
        raise cp.CertificateError("simulated failure", reason="solver_failure")

    with pytest.raises(cp.CertificateError, match="no candidate certified") \
            as err:
        scaling.scaled_certify(never, joints, "auto", 1.0, groups=[(2, 3)],
                               budget=3)
    assert err.value.reason == "solver_failure"


def test_a_scaled_candidate_leaves_the_users_balancing_setting_alone():
    """Scaled candidates are solved without the balancing (it would map
    every power-of-two T back to one balanced problem); the user's value
    of certificate.balance_min_spread is restored, also after an error."""
    cp.set_defaults("certificate", balance_min_spread=64.0)
    try:
        with pytest.raises(RuntimeError):
            with scaling.as_stated():
                assert cp.defaults["certificate.balance_min_spread"] == \
                    math.inf
                raise RuntimeError("inside")
        assert cp.defaults["certificate.balance_min_spread"] == 64.0
    finally:
        cp.reset_defaults()
