"""`cp.explain`: the terms of the a-priori precision and of a run's
trajectory bound add up to the bound, checked against an independent
recomputation (Cholesky factors instead of the certificate's symmetric
root, the bounds module's own closed form for the run)."""

import math

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp
from ctrl_pwa.certification.certificate import Certificate
from ctrl_pwa.certification.bounds import trajectory_bound_samples
from ctrl_pwa.relation.joint import JointSystem

RUN_KEYS = ("S0", "sqrt_m", "known", "disturbance")


def two_pair_certificate():
    """A hand-made certificate (no solver): two pairs with the same M and
    different c_bound and B1, so that the second pair sets the bound."""
    A = -np.eye(2)
    # B1 = [D L + Delta; 0] with D = 0.3 (so the u2_sup form exists)
    Jp = [JointSystem((0, 0), 1, 1, A, [[-0.5], [0.0]], [[0.3], [1.0]],
                      [[1.0, 0.0]], np.zeros((0, 3)), np.array([[0.1]]), 0.2,
                      meta={"L": np.array([[-2.0]])}),
          JointSystem((1, 0), 1, 1, A, [[-1.5], [0.0]], [[0.3], [1.0]],
                      [[1.0, 0.0]], np.zeros((0, 3)), np.array([[0.0]]), 0.4,
                      meta={"L": np.array([[-5.0]])})]
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    pairs = [J.pair for J in Jp]
    return Certificate(0.8, pairs, {p: M for p in pairs},
                       {p: 0.0 for p in pairs},
                       {p: np.zeros((0, 0)) for p in pairs},
                       {p: np.zeros((0, 0)) for p in pairs},
                       {p: False for p in pairs}, "common", "cvxopt",
                       "optimal", 0.0, {J.pair: J for J in Jp})


def independent_bracket(cert, p, u, x):
    """g1 u + g2 c + g3 x from a Cholesky factor: ||L' v|| = sqrt(v'Mv)."""
    J = cert.joints[p]
    Lt = np.linalg.cholesky(np.asarray(cert.M[p])).T
    g1 = np.linalg.norm(Lt @ np.asarray(J.B2), 2)
    g2 = np.linalg.norm(Lt @ np.asarray(J.C_c), 2)
    g3 = np.linalg.norm(Lt @ np.asarray(J.B1), 2)
    return g1 * u, g2 * J.c_bound, g3 * x


def test_precision_terms_compose_the_bound():
    cert = two_pair_certificate()
    u, x = 1.3, 0.7
    ex = cp.explain(cert, S0=0.1, ubar_sup=u, x2_sup=x)
    want = {p: independent_bracket(cert, p, u, x) for p in cert.pairs}
    worst = max(want, key=lambda p: sum(want[p]))
    assert worst == (1, 0) == ex.pair
    delta = max(0.1, 2.0 * sum(want[worst]) / cert.lam)
    assert ex.bound == pytest.approx(delta, rel=1e-12)
    assert ex.bound == pytest.approx(cert.precision(0.1, u, x), rel=1e-15)
    assert ex.total() == pytest.approx(ex.bound, rel=1e-14)
    terms = {t.key: t for t in ex.terms}
    for key, v in zip(("plan", "disturbance", "state"), want[worst]):
        assert terms[key].value == pytest.approx(2 * v / cert.lam, rel=1e-12)
        assert terms[key].binding and terms[key].pair == worst
    assert not terms["S0"].binding
    assert sum(t.share for t in ex.terms if t.binding) == pytest.approx(1.0)
    # per pair: every pair's bracket, only the worst one binding
    for t in ex.per_pair:
        k = ("plan", "disturbance", "state").index(t.key)
        assert t.value == pytest.approx(2 * want[t.pair][k] / cert.lam,
                                        rel=1e-12)
        assert t.binding == (t.pair == worst)
    k = int(np.argmax(want[worst]))
    assert ex.dominant.key == ("plan", "disturbance", "state")[k]


def test_commanded_input_form():
    cert = two_pair_certificate()
    u, x, u2 = 1.3, 0.7, 0.05
    ex = cp.explain(cert, ubar_sup=u, x2_sup=x, u2_sup=u2)
    assert ex.bound == pytest.approx(cert.precision(0.0, u, x, u2_sup=u2),
                                     rel=1e-15)
    assert ex.total() == pytest.approx(ex.bound, rel=1e-14)
    p = ex.pair
    Lt = np.linalg.cholesky(np.asarray(cert.M[p])).T
    J = cert.joints[p]
    hG = np.linalg.norm(Lt @ [0.0, 1.0])
    hx = np.linalg.norm(Lt @ [float(J.Delta[0, 0]), 0.0])
    hu = np.linalg.norm(Lt @ [0.3, 0.0])
    terms = {t.key: t.value for t in ex.terms}
    assert set(terms) == {"S0", "sqrt_m", "plan_G", "disturbance",
                          "state_Delta", "commanded"}
    for key, v in (("plan_G", hG * u), ("state_Delta", hx * x),
                   ("commanded", hu * u2)):
        assert terms[key] == pytest.approx(2 * v / cert.lam, rel=1e-12)
    assert ex.bound < cp.explain(cert, ubar_sup=u, x2_sup=x).bound


def test_start_binds_when_it_is_largest():
    cert = two_pair_certificate()
    ex = cp.explain(cert, S0=50.0, ubar_sup=1.0, x2_sup=1.0)
    assert ex.bound == 50.0 == ex.total()
    assert [t.key for t in ex.terms if t.binding] == ["S0"]
    assert ex.dominant.share == 1.0


def test_table_and_text():
    pytest.importorskip("pandas")
    ex = cp.explain(two_pair_certificate(), ubar_sup=1.0, x2_sup=1.0)
    df = cp.to_pandas(ex)
    assert df.columns.tolist() == ["key", "term", "formula", "value",
                                   "share", "binding", "knob", "pair"]
    assert df["key"].tolist() == ["S0", "sqrt_m", "plan", "disturbance",
                                  "state"]
    assert df.loc[df.binding, "value"].sum() == pytest.approx(ex.bound)
    assert all(df["knob"].str.len() > 10)
    assert len(ex.to_pandas(per_pair=True)) == 6
    text = str(ex)
    assert text.splitlines()[0].startswith("corrected a-priori precision")
    assert "lambda" in text and "knob:" in text


@pytest.fixture(scope="module")
def tiny():
    """Two scalar modes split at x = 0, tracked by an integrator with
    u_2 = -x_2 + ubar; the run crosses the switch once."""
    m0 = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    m1 = ct.ss([[1.0]], [[2.0]], [[1.0]], [[0.0]])
    sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])],
                       disturbance_bound=0.1)
    asim = cp.ApproximateSimulation(
        sys, ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]]), L=[[-1.0]])
    asim.certify(lam=1.0)
    resp = asim.simulate(np.linspace(0.0, 4.0, 81), [-1.2], [-1.0], 0.8,
                         disturbance=lambda t: [0.1 * np.sin(3 * t)])
    assert len(resp.switches) == 1
    return asim, resp


def test_setup_explain_matches_precision(tiny):
    asim, _ = tiny
    ex = asim.explain([-1.2], [-1.0], 0.8, 1.0)
    assert ex.bound == pytest.approx(
        asim.precision([-1.2], [-1.0], 0.8, 1.0), rel=1e-15)
    assert ex.inputs["S0"] > 0
    with pytest.raises(cp.ModelError, match="x1_0 and x2_0"):
        asim.explain([-1.2])


def test_run_terms_compose_the_trajectory_bound(tiny):
    asim, resp = tiny
    cert = asim.certificate
    pairs_t = [tuple(p) for p in resp.active_pairs]
    ex = resp.explain()
    sampled = trajectory_bound_samples(cert, resp.time, pairs_t, resp.x2,
                                       np.full((1, resp.time.size), 0.8),
                                       resp.S[0])
    total = sum(ex.series[k] for k in RUN_KEYS)
    np.testing.assert_allclose(total, sampled, rtol=1e-12)
    K = int(np.argmax(sampled))
    assert ex.time == resp.time[K]
    assert ex.bound == pytest.approx(sampled[K], rel=1e-12)
    assert ex.total() == pytest.approx(ex.bound, rel=1e-14)
    # the bound integrated with the run agrees to the sampling
    assert ex.reference == resp.bound("trajectory")[K]
    assert abs(ex.bound - ex.reference) <= 1e-3 * ex.reference
    # closed forms of the two terms with constant forcing
    t = resp.time
    lam = cert.lam
    np.testing.assert_allclose(ex.series["S0"],
                               resp.S[0] * np.exp(-lam * t / 2), rtol=1e-12)
    assert np.all(ex.series["sqrt_m"] == 0.0)       # all-cone: m = 0
    # per pair: the forcing that entered in each pair adds up to the term
    terms = {t.key: t.value for t in ex.terms}
    for key in ("known", "disturbance"):
        parts = [t.value for t in ex.per_pair if t.key == key]
        assert len(parts) == 2
        assert math.fsum(parts) == pytest.approx(terms[key], rel=1e-10)
    assert ex.dominant.key == "disturbance"
    # another time, and the run's a-priori precision
    mid = resp.explain(at=1.0)
    assert mid.time == pytest.approx(1.0)
    assert mid.bound == pytest.approx(
        sampled[int(np.argmin(abs(resp.time - 1.0)))], rel=1e-12)
    cor = resp.explain(kind="corrected")
    assert cor.bound == pytest.approx(resp.bound("corrected")[0], rel=1e-14)


def test_refusals(tiny):
    asim, resp = tiny
    with pytest.raises(cp.PWATypeError, match="explain"):
        cp.explain(object())
    with pytest.raises(cp.ModelError, match="kind"):
        cp.explain(resp, kind="paper")
    with pytest.raises(cp.ModelError, match="resp.explain"):
        cp.explain(asim.certificate, kind="trajectory")
    with pytest.raises(cp.ModelError, match="at do"):
        cp.explain(asim.certificate, at=1.0)
    with pytest.raises(cp.ModelError, match="ubar_sup do"):
        cp.explain(resp, ubar_sup=1.0)
    with pytest.raises(cp.ModelError, match="ubar_sup"):
        cp.explain(asim.certificate, ubar_sup=-1.0)
    per_pair = Certificate(1.0, [(0, 0), (1, 0)], {}, {}, {}, {}, {},
                           "per_pair", "cvxopt", "optimal", 0.0, {})
    with pytest.raises(cp.CertificateError, match="structure='common'"):
        cp.explain(per_pair)
