"""Per-pair decay rates with one common M (`ctrl_pwa.pair_decay_rates`):
each lambda_p passes an independent eigenvalue check of (L3), and every
bound holds with them, under the falsified disturbance and on a run that
slides."""

import dataclasses

import numpy as np
import pytest

import ctrl_pwa as cp

KINDS = ("trajectory", "corrected", "paper")
RTOL = 1e-8


@pytest.fixture(scope="module")
def case2():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.0, ubar_sup=5.1, x2_sup=2.6)
    return case, asim, cert, cp.pair_decay_rates(cert)


def test_pair_rates_are_proven(case2):
    """Issue 19, item 6 / issue 20, item 9: the rates are kept only where
    the floating-point proof of (L3) at lambda_p passes (on d9dfeab the
    rates of pairs (0, 0) and (4, 2) verified in floats but did not
    prove), and some pair still decays faster than the certificate."""
    case, asim, cert, dec = case2
    rated = dataclasses.replace(cert, pair_lam=dict(dec.lam),
                                W={**cert.W, **dec.W})
    assert rated.prove(raise_on_failure=False).ok
    assert max(dec.lam.values()) > 2.0 * cert.lam
    # a hand-made PairDecay with a rate that does not prove is refused
    fast = max(dec.lam, key=dec.lam.get)
    bad = cp.PairDecay(cert=cert, lam={**dec.lam, fast: 3 * dec.lam[fast]},
                       W=dict(dec.W))
    with pytest.raises(cp.CertificateError, match="L3"):
        cp.PairTrajectoryBound(bad)


def test_pair_rates_pass_independent_check(case2):
    case, asim, cert, dec = case2
    for p in asim.pairs:
        J = asim.joint(*p)
        M = cert.Mbar(p)
        cone = M.shape[0] == J.N
        Ab = J.A_prime if cone else J.Abar
        Eb = J.Ebar[:, :-1] if cone else J.Ebar
        lam = np.diag([dec.lam[p]] * J.N + [0.0] * (M.shape[0] - J.N))
        L3 = Ab.T @ M + M @ Ab + Eb.T @ dec.W[p] @ Eb + lam @ M
        assert np.linalg.eigvalsh(L3).max() <= RTOL * max(1.0, np.abs(L3).max())
        assert dec.W[p].min() >= 0
        assert dec.lam[p] >= cert.lam
    # some pair decays faster than the common lambda
    assert max(dec.lam.values()) > 1.2 * cert.lam


def _holds(resp, kappa):
    for kind in KINDS:
        assert np.all(resp.error_norm <= resp.bound(kind, kappa=kappa)), kind


def test_per_pair_bound_on_a_sliding_run(case2):
    case, asim, cert, dec = case2
    c = -0.1 * np.ones(4)
    args = (np.linspace(0.0, 4.0, 401), [0.2, 0, 0, 0], [0.2, 0], [1.0, 0.0])
    common = asim.simulate(*args, disturbance=c)
    per = asim.simulate(*args, disturbance=c, decay=dec)
    assert len(per.sliding_intervals) >= 1
    _holds(per, case.kappa)
    # same output grid; beta with lambda_p never exceeds the common one
    # (compared where both runs report the same time)
    same = np.isin(per.time, common.time)
    ic = np.searchsorted(common.time, per.time[same])
    assert same.sum() >= 401
    assert np.all(per.beta[same] <= common.beta[ic] * (1 + 1e-7))
    assert np.all(per.error_norm <= per.beta)


def test_per_pair_bound_under_falsified_disturbance(case2):
    case, asim, cert, dec = case2
    res = asim.falsify(4.0, case.x1_0, case.x2_0, case.ubar, n_starts=1,
                       max_iter=2, seed=0, kappa=case.kappa, decay=dec)
    assert all(res.holds.values())
    common = asim.simulate(res.grid, case.x1_0, case.x2_0, case.ubar,
                           disturbance=res.disturbance)
    assert res.max_bound["trajectory"] < common.beta.max()
    # the plan parked at the strip boundary of the sliding test (the worst
    # disturbance found pushes the run off the boundary, so sliding itself
    # is covered by test_per_pair_bound_on_a_sliding_run)
    res2 = asim.falsify(3.0, [0.2, 0, 0, 0], [0.2, 0], [1.0, 0.0],
                        n_starts=1, max_iter=2, seed=0, kappa=case.kappa,
                        decay=dec)
    assert all(res2.holds.values())
    with pytest.raises(cp.CertificateError, match="another certificate"):
        other = cp.certify([asim.joint(*p) for p in asim.pairs], lam=0.5,
                           ubar_sup=5.1, x2_sup=2.6)
        asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar, decay=dec,
                      certificate=other)
