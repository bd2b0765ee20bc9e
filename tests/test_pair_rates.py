"""Per-pair decay rates chosen together with the common M
(``certify(joints, lam={pair: lambda_p})``, `ctrl_pwa.optimise_pair_rates`):
the certificate passes an independent eigenvalue check at each pair's own
rate, a tampered rate fails `Certificate.verify`, every bound holds with the
jointly chosen rates (under the falsified disturbance and on a sliding run),
and the search never returns a worse bound than its start."""

import dataclasses

import numpy as np
import pytest

import ctrl_pwa as cp
from checks import independent_check

KINDS = ("trajectory", "corrected", "paper")


@pytest.fixture(scope="module")
def case2():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    start = asim.certify(lam=1.0, ubar_sup=5.1, x2_sup=2.6)
    run = (4.0, case.x1_0, case.x2_0, case.ubar)
    res = cp.optimise_pair_rates(asim, run, cert=start, kappa=case.kappa,
                                 max_iter=2)
    return case, asim, start, res


def _joints(asim):
    return [asim.joint(*p) for p in asim.pairs]


def test_per_pair_certificate_passes_independent_check(case2):
    case, asim, start, res = case2
    dec = cp.pair_decay_rates(start)
    lam = {p: 1.0 + 0.5 * (dec.lam[p] - 1.0) for p in asim.pairs}
    cert = cp.certify(_joints(asim), lam=lam, ubar_sup=5.1, x2_sup=2.6)
    assert cert.pair_lam == pytest.approx(lam, rel=0, abs=0)
    assert cert.lam == min(lam.values())
    # some pair really is certified faster than the common lambda
    assert max(lam.values()) > 1.2 * cert.lam
    independent_check(cert, _joints(asim))
    # the same numbers at one lambda = max lambda_p fail the check: the
    # per-pair rates are what makes them a certificate
    one = dataclasses.replace(cert, pair_lam=None, lam=max(lam.values()))
    assert not one.verify(raise_on_failure=False).ok
    # the search's certificate too
    independent_check(res.cert, _joints(asim))


def test_tampered_pair_rate_fails_verify(case2):
    case, asim, start, res = case2
    cert = res.cert
    assert cert.pair_lam is not None and cert.verify().ok
    fast = max(cert.pair_lam, key=cert.pair_lam.get)
    bad = dataclasses.replace(cert, pair_lam={
        **cert.pair_lam, fast: 3.0 * cert.pair_lam[fast]})
    rep = bad.verify(raise_on_failure=False)
    assert not rep.ok and rep.worst[:2] == (fast, "L3")
    with pytest.raises(cp.CertificateError, match="L3"):
        bad.verify()
    # lam above a pair's rate: the constant bound would use a rate no pair
    # was certified at
    bad = dataclasses.replace(cert, lam=1.01 * max(cert.pair_lam.values()))
    assert bad.verify(raise_on_failure=False).worst[1] == "pair lam"
    # a missing pair, a non-positive rate
    bad = dataclasses.replace(
        cert, pair_lam=dict(list(cert.pair_lam.items())[1:]))
    assert not bad.verify(raise_on_failure=False).ok
    bad = dataclasses.replace(cert, pair_lam={**cert.pair_lam, fast: -1.0})
    assert not bad.verify(raise_on_failure=False).ok


def test_search_never_worse_than_start(case2):
    case, asim, start, res = case2
    assert res.start is start
    assert res.score <= res.start_score
    # the start's score recomputed independently: the common-lambda
    # trajectory bound along the same run
    resp = asim.simulate(4.0, case.x1_0, case.x2_0, case.ubar,
                         certificate=start)
    assert res.start_score == pytest.approx(
        float(resp.bound("trajectory", kappa=case.kappa).max()), rel=1e-9)
    assert res.score < 0.9 * res.start_score
    assert res.history and res.history[0][4]
    # without a run the corrected bound is the score; still never worse
    res2 = cp.optimise_pair_rates(asim, cert=start, max_iter=1)
    assert res2.score <= res2.start_score == start.bound
    assert res2.cert.verify().ok


def test_bounds_hold_with_joint_rates_falsified_and_sliding(case2):
    case, asim, start, res = case2
    cert = res.cert
    fal = asim.falsify(4.0, case.x1_0, case.x2_0, case.ubar, n_starts=1,
                       max_iter=1, seed=0, kappa=case.kappa,
                       certificate=cert)
    assert all(fal.holds.values())
    r = fal.response
    for kind in KINDS:
        assert np.all(r.error_norm <= r.bound(kind, kappa=case.kappa)), kind
    # the per-pair trajectory bound is the default for such a certificate
    common = asim.simulate(fal.grid, case.x1_0, case.x2_0, case.ubar,
                           disturbance=fal.disturbance, certificate=start)
    assert fal.max_bound["trajectory"] < common.beta.max()
    # a run parked on a strip boundary slides
    c = -0.1 * np.ones(4)
    args = (np.linspace(0.0, 4.0, 401), [0.2, 0, 0, 0], [0.2, 0], [1.0, 0.0])
    per = asim.simulate(*args, disturbance=c, certificate=cert)
    assert len(per.sliding_intervals) >= 1
    for kind in KINDS:
        assert np.all(per.error_norm <= per.bound(kind, kappa=case.kappa))
    assert np.all(per.error_norm <= per.beta)


def test_bad_arguments(case2):
    case, asim, start, res = case2
    joints = _joints(asim)
    lam = {p: 1.0 for p in asim.pairs}
    with pytest.raises(cp.ModelError, match="missing"):
        cp.certify(joints, lam=dict(list(lam.items())[1:]))
    with pytest.raises(cp.ModelError, match="structure"):
        cp.certify(joints, lam=lam, structure="per_pair")
    with pytest.raises(cp.PWAError):
        cp.certify(joints, lam=dict(lam, **{}) | {asim.pairs[0]: -1.0})
    with pytest.raises(cp.ModelError, match="fraction"):
        cp.optimise_pair_rates(asim, cert=start, fraction=1.5)
    with pytest.raises(cp.CertificateError, match="one lambda"):
        cp.PairTrajectoryBound(start)
    with pytest.raises(cp.CertificateError, match="another certificate"):
        asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar,
                      certificate=start, decay=res.cert)


def test_save_load_keeps_pair_rates(case2, tmp_path):
    case, asim, start, res = case2
    back = cp.load(cp.save(res.cert, tmp_path / "cert.json"))
    assert back.pair_lam == res.cert.pair_lam
    assert back.lam == res.cert.lam and back.verify().ok


def test_cross_check_resolves_at_the_pair_rates(case2):
    case, asim, start, res = case2
    rep = cp.cross_check(res.cert)
    assert rep.certificates[1].pair_lam == res.cert.pair_lam
    assert rep.reports[1].ok
