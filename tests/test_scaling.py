"""Badly scaled coordinates (issue 8, defect 7): the same system in other
units certifies with the same bound.

`certify` balances the joint state by a diagonal similarity of powers of
two (``ctrl_pwa.certification.lmi.balance_scales``), solves there, and stores M in the
original coordinates; `Certificate.verify` checks the original LMIs
through the congruence by the balancing (Sylvester's law of inertia).
"""

from dataclasses import replace

import numpy as np
import pytest

import ctrl_pwa as cp
from checks import independent_check
from paper_cases import case1_in_units

#: x_1 -> S x_1: positions in m, velocities in mm/s, accelerations in
#: um/s^2 (the reproducer of issue 8, defect 7).
SCALE = np.diag([1.0, 1.0, 1e3, 1e3, 1e6, 1e6])

#: The bound in both units agrees to this relative tolerance (issue 19,
#: item 6).  Both problems are balanced (by powers of two) to nearly the
#: same coordinates, so they differ only by the rounding of the balancing
#: to powers of two, the strictness margins (1e-7) and the trace
#: regulariser (1e-6), which are relative to the balanced data, and the
#: solvers' stopping tolerances; measured: 2.0e-8 for SCALE and 1.5e-7 for
#: ISSUE_SCALE on Case 1 at lam = 1.  (When a well-scaled problem was
#: solved unbalanced, it was 3.8e-5 and 1.4e-3.)
SAME_BOUND_RTOL = 1e-6

#: The units of issue 19, item 8: balancing factors that spread by 512
#: only, which the old threshold (1024) left unbalanced.
ISSUE_SCALE = np.diag([1.0, 1.0, 1e2, 1e2, 1e4, 1e4])


@pytest.fixture(scope="module")
def both():
    orig = case1_in_units(np.eye(6))
    scaled = case1_in_units(SCALE)
    return orig, orig.certify(lam=1.0), scaled, scaled.certify(lam=1.0)


def test_other_units_certify_with_the_same_bound(both):
    orig, c0, scaled, c1 = both
    # both are balanced; the factors differ by about the change of units
    # (powers of two nearest to it), on the x_1 block
    assert c0.balance is not None and c1.balance is not None
    ratio = np.log2(c1.balance[:6] / c0.balance[:6])
    assert np.all(np.abs(ratio - np.log2(np.diag(SCALE))) <= 1.0)
    assert c1.verify().ok
    assert c1.bound == pytest.approx(c0.bound, rel=SAME_BOUND_RTOL)
    # the certificate holds M in the user's coordinates: M_user = S^-T M S^-1
    # on the x_1 block, up to the solvers' differences
    n = 6
    Mu = c1.M[c1.pairs[0]][:n, :n]
    Mo = c0.M[c0.pairs[0]][:n, :n]
    back = SCALE.T @ Mu @ SCALE                  # to the original units
    assert np.linalg.norm(back - Mo) <= 1e-2 * np.linalg.norm(Mo)
    assert np.abs(Mu).max() / np.abs(Mu[Mu != 0]).min() > 1e10


def test_issue_units_certify_with_the_same_bound(both):
    """Issue 19, item 6: Case 1 in the units T = diag(1, 1, 1e2, 1e2, 1e4,
    1e4) (without a disturbance, so that the two problems are the same
    quantity) certifies at lam = 1 with the bound in metres to 1e-6."""
    _, c0, _, _ = both
    scaled = case1_in_units(ISSUE_SCALE)
    c1 = scaled.certify(lam=1.0)
    assert c1.balance is not None
    assert c1.prove().ok
    assert c1.bound == pytest.approx(c0.bound, rel=SAME_BOUND_RTOL)


def test_balanced_certificate_passes_an_independent_check(both):
    _, _, scaled, c1 = both
    joints = {p: scaled.joint(*p) for p in c1.pairs}
    independent_check(c1, joints)


def test_simulation_function_is_the_same_in_both_units(both):
    """S = sqrt(omega' M omega) at corresponding states agrees (the
    certificates are two solutions of the same problem)."""
    orig, c0, scaled, c1 = both
    rng = np.random.default_rng(0)
    for _ in range(5):
        x1 = rng.normal(size=6)
        x2 = rng.normal(size=2)
        x1[:2] = np.abs(x1[:2]) + 0.1            # in region 2 or 3
        s0 = orig.simulation_function(x1, x2, certificate=c0)
        s1 = scaled.simulation_function(SCALE @ x1, x2, certificate=c1)
        assert s1 == pytest.approx(s0, rel=1e-2)


def test_tampered_balance_is_refused(both):
    _, _, _, c1 = both
    saved = c1.balance
    rep = replace(c1, balance=-saved).verify(raise_on_failure=False)
    assert not rep.ok and rep.worst[1] == "balance"
    assert not replace(c1, balance=saved[:-1]).verify(
        raise_on_failure=False).ok
    assert c1.verify().ok


def test_without_balancing_the_hint_names_the_units():
    """With the balancing switched off the solver fails numerically; the
    error says the data are badly scaled, does not suggest a smaller lam,
    and does not pass on the solver's own message."""
    scaled = case1_in_units(SCALE)
    cp.set_defaults("certificate", balance_min_spread=float("inf"))
    try:
        with pytest.raises(cp.CertificateError) as err:
            scaled.certify(lam=1.0)
    finally:
        cp.reset_defaults()
    msg = str(err.value)
    assert "badly scaled" in msg and "units" in msg
    assert "smaller lam" not in msg
    assert "domain error" not in msg and "ValueError" not in msg
    assert err.value.pair in scaled.pairs


def test_rounding_noise_matrix_does_not_steer_the_balancing():
    """A B1 made only of rounding noise (B R - P G ~ 1e-15 when the
    abstraction's input matches exactly, as in the two-link arm) is zero
    to the balancing: the balancing and the scaling diagnosis are those of
    the same pair with B1 = 0 exactly (before, the noise set the scale
    and T spread by ~1e13)."""
    from ctrl_pwa.certification.certificate_lmis import scale_spread as _spread
    from ctrl_pwa.certification.lmi import balance_scales as _balance
    for asim in (case1_in_units(np.eye(6)), case1_in_units(SCALE)):
        rng = np.random.default_rng(1)
        p = asim.pairs[0]
        J = asim.joint(*p)
        zero = replace(J, B1=np.zeros_like(J.B1))
        noisy = replace(J, B1=1e-15 * rng.standard_normal(J.B1.shape))
        T0, T1 = _balance({p: zero}), _balance({p: noisy})
        assert (T0 is None) == (T1 is None)
        if T0 is not None:
            np.testing.assert_array_equal(T0, T1)
        assert _spread({p: noisy}, T1) == _spread({p: zero}, T0)


def test_shared_lmi_certificate_in_other_units():
    """certify(s_procedure=False) (one LMI per group of identical pairs,
    issue 12) balances like certify: in badly scaled units it keeps the
    balance it was solved with, verifies every pair, passes the
    independent check and gives the bound of the well-scaled units."""
    orig, scaled = case1_in_units(np.eye(6)), case1_in_units(SCALE)
    c0 = orig.certify(lam=1.0, s_procedure=False)
    c1 = scaled.certify(lam=1.0, s_procedure=False)
    assert c0.balance is not None and c1.balance is not None   # both balanced
    assert c1.verify().ok and list(c1.pairs) == scaled.pairs
    independent_check(c1, {p: scaled.joint(*p) for p in c1.pairs})
    assert c1.bound == pytest.approx(c0.bound, rel=SAME_BOUND_RTOL)


@pytest.mark.parametrize("shrink", ["uniform", "positions"])
def test_a_balance_cannot_hide_a_wrong_certificate(shrink):
    """The balance stored in a certificate is not trusted.  A tampered
    certificate (M halved: (L1) fails) must still fail verify when a
    balance is set that shrinks coordinates: uniformly by 2^-20 (which
    made the unit floor of the checks dominate) or on the positions only
    (which made the relative checks blind there).  verify refuses a
    balance that leaves the data more spread than it found them."""
    asim = case1_in_units(np.eye(6))
    cert = asim.certify(lam=1.0)
    N = cert.M[cert.pairs[0]].shape[0]
    cert = replace(cert, M={p: 0.5 * cert.M[p] for p in cert.pairs})
    assert not cert.verify(raise_on_failure=False).ok
    T = np.full(N, 2.0 ** -20) if shrink == "uniform" else np.ones(N)
    if shrink == "positions":
        T[:2] = 2.0 ** -20
    cert = replace(cert, balance=T)
    rep = cert.verify(raise_on_failure=False)
    assert not rep.ok
    with pytest.raises(cp.CertificateError):
        cert.verify()


@pytest.mark.parametrize("status, units", [
    ("infeasible", False), ("PrimalInfeasible", False),
    ("infeasible_inaccurate", True), ("AlmostPrimalInfeasible", True),
    ("DualInfeasible", True), ("unknown", True)])
def test_only_a_claimed_infeasibility_gets_the_lambda_hint(status, units):
    """The hint after a failed solve of badly scaled, unbalanced data: a
    solver's claim of infeasibility (`claims_infeasible`) gets the lambda /
    gains hint, every weak claim or failure the units hint (before, any
    status containing "infeasible" got the lambda hint)."""
    from ctrl_pwa.certification.solve import _hint
    scaled = case1_in_units(SCALE)
    joints = {p: scaled.joint(*p) for p in scaled.pairs}
    text = _hint(joints, status, None)
    assert ("badly scaled" in text and "units" in text) is units
    assert ("smaller lam" in text) is (not units)


def test_constraint_generation_balances_too(both):
    """Issue 23, item 5: constraint generation balances the joint state as
    the monolithic path does, so Case 1 in the units SCALE certified with
    method="constraint_generation" gives the bound in metres (measured:
    3.4e-7 from the monolithic one) and records the balancing it solved
    in.  Before, it solved the problem as stated and failed (Clarabel:
    NumericalError, reported as infeasible)."""
    _, c0, scaled, _ = both
    cg = scaled.certify(lam=1.0, method="constraint_generation")
    assert "constraint generation" in cg.status
    assert cg.balance is not None
    assert cg.prove().ok
    assert cg.bound == pytest.approx(c0.bound, rel=SAME_BOUND_RTOL)
    independent_check(cg, {p: scaled.joint(*p) for p in cg.pairs})


def test_a_balancing_that_widens_the_spread_is_not_used():
    """`Certificate.verify` refuses a balancing that leaves the data more
    spread than it found them ("balance spread"), so `balance_scales`
    does not return one: on a random matched strip system (10 x 4) the
    least-squares balancing (factors 1/8 to 1/2) widens the spread
    (measured: 8.8e3 -> 1.2e4), and the monolithic problem is solved as
    stated.  Before, the balanced numbers failed that check and certify
    fell back on constraint generation without saying so."""
    from ctrl_pwa.certification.lmi import balance_scales as _balance
    from test_constraint_generation import strips_system
    _, joints = strips_system(10, 4, seed=3)
    assert _balance({J.pair: J for J in joints}) is None
    cert = cp.certify(joints, lam=0.1, method="monolithic")
    assert cert.balance is None
    assert "constraint generation" not in cert.status
    assert cert.prove().ok
