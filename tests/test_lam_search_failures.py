"""The lambda search tells "infeasible" from "failed" (issue 19, item 6).

One pair whose joint matrix is diag(-2, -1) and whose cell gives the
S-procedure no rows: (L3) holds iff A' + lam/2 I is Hurwitz, so the LMIs
are feasible exactly for lam < 2 (less the margin).  That is the
independent fact the searches are checked against.  Every solve takes
milliseconds.
"""

import math

import numpy as np
import pytest

import ctrl_pwa as cp
import ctrl_pwa.certification.constraint_generation.loop as cg
import ctrl_pwa.certification.solve as ls
from ctrl_pwa.certification.lam_search import MAX_FAILED_SOLVES
from ctrl_pwa.config import get_default
from ctrl_pwa.relation.joint import JointSystem

#: The feasibility limit of `_joint` (twice the slowest decay rate).
LAM_STAR = 2.0


def _joint():
    return JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
                       [[-1.0], [1.0]], [[1.0, 0.0]], np.zeros((0, 3)),
                       np.zeros((1, 1)), 0.1)


def _fail_at(monkeypatch, bad, status="solver error"):
    """Make every solver path return ``status`` at the lambdas ``bad``
    (all lambdas when None): the monolithic LMIs of both backends
    (`attempt_lmis`) and the constraint-generation re-solve.  Returns the
    list of (path, lam) calls."""
    calls = []
    real_lmis, real_cg = ls.attempt_lmis, cg.certify_constraint_generation

    def lmis(joints, lifted, lam, *a, **kw):
        calls.append(("lmis", lam))
        if bad is None or lam in bad:
            return None, {"status": status, "report": None}
        return real_lmis(joints, lifted, lam, *a, **kw)

    def cgen(joints, lam, *a, **kw):
        calls.append(("cg", lam))
        if bad is None or lam in bad:
            raise cp.CertificateError(f"master failed at lam={lam}")
        return real_cg(joints, lam, *a, **kw)

    monkeypatch.setattr(ls, "attempt_lmis", lmis)
    monkeypatch.setattr(cg, "certify_constraint_generation", cgen)
    return calls


def test_a_failed_lambda_is_not_an_upper_end(monkeypatch):
    """Every path fails at lam = 1.5, a feasible lambda the bisection
    visits (2 -> 1 -> 1.5): the search must not bracket on it, and must
    end where the search without the failure ends."""
    clean = cp.certify([_joint()], method="monolithic")
    assert 1.5 in [lv for lv, _ in clean.search]
    calls = _fail_at(monkeypatch, {1.5})
    cert = cp.certify([_joint()], method="monolithic")
    assert cert.lam_max > 1.5 and cert.lam > 1.5
    # the failure was re-solved by every path before it counted
    assert [c for c in calls if c[1] == 1.5] == [("lmis", 1.5), ("cg", 1.5),
                                                 ("lmis", 1.5)]
    assert LAM_STAR * (1 - 2 * get_default("certificate.lam_search_rtol")) \
        <= cert.lam_max < LAM_STAR
    assert cert.lam == clean.lam and cert.bound == clean.bound
    assert cert.prove().ok
    # recorded: bound inf (none known) in the search, and said in the status
    rec = dict(cert.search)
    assert rec[1.5] == math.inf
    assert "failed at lam=1.5" in cert.status
    assert "not counted as infeasible" in cert.status


def test_a_claimed_infeasibility_still_brackets(monkeypatch):
    """A solver that reports 'infeasible' at lam = 1.5 is believed (it is
    not re-solved), and lambda is searched below it."""
    calls = _fail_at(monkeypatch, {1.5}, status="infeasible")
    cert = cp.certify([_joint()], method="monolithic")
    assert [c for c in calls if c[1] == 1.5] == [("lmis", 1.5)]
    assert 1.0 <= cert.lam_max < 1.5
    assert dict(cert.search)[1.5] is None
    assert "failed" not in cert.status
    assert cert.prove().ok


def test_failing_everywhere_is_a_solver_failure_not_infeasibility(
        monkeypatch):
    """Every path fails at every lambda: a typed error that says so after
    at most MAX_FAILED_SOLVES lambdas, not a bisection down to the floor
    (which takes about 20 lambdas)."""
    calls = _fail_at(monkeypatch, None)
    with pytest.raises(cp.CertificateError) as err:
        cp.certify([_joint()], method="monolithic")
    assert err.value.reason == "solver_failure"
    assert "not shown to be infeasibility" in str(err.value)
    tried = sorted({lam for _, lam in calls})
    assert len(tried) == MAX_FAILED_SOLVES
    assert min(tried) >= LAM_STAR / 8        # 2, 1, 0.5, 0.25: then it stops
    assert err.value.pair == (0, 0)


def test_infeasible_everywhere_stops_at_the_floor(monkeypatch):
    calls = _fail_at(monkeypatch, None, status="infeasible")
    with pytest.raises(cp.CertificateError) as err:
        cp.certify([_joint()], method="monolithic")
    assert err.value.reason == "infeasible"
    tried = sorted({lam for _, lam in calls})
    floor = get_default("certificate.lam_search_floor") * LAM_STAR
    assert floor / 2 < tried[0] <= floor         # halved down to the floor
    assert all(path == "lmis" for path, _ in calls)   # claims are believed


def test_a_fixed_lambda_failure_says_solver_failure(monkeypatch):
    calls = _fail_at(monkeypatch, {1.0})
    with pytest.raises(cp.CertificateError) as err:
        cp.certify([_joint()], lam=1.0)
    assert err.value.reason == "solver_failure"
    assert "not infeasibility" in str(err.value)
    # the default path (constraint generation) was re-solved by the
    # monolithic LMIs of both backends before the failure was raised
    assert calls == [("cg", 1.0), ("lmis", 1.0), ("lmis", 1.0)]


def test_constraint_generation_search_re_solves_a_failure(monkeypatch):
    """The constraint-generation search: a lambda at which the loop fails
    is re-solved by the monolithic LMIs of both backends (few pairs);
    when they fail too it is a failure, not an upper end."""
    calls = _fail_at(monkeypatch, {1.5})
    cert = cp.certify([_joint()], method="constraint_generation")
    assert cert.prove().ok
    assert cert.lam_max > 1.9 and dict(cert.search)[1.5] == math.inf
    assert [c for c in calls if c[1] == 1.5] == [("cg", 1.5), ("lmis", 1.5),
                                                 ("lmis", 1.5)]
    assert "failed at lam=1.5" in cert.status


def test_constraint_generation_search_believes_a_claim(monkeypatch):
    real = cg.certify_constraint_generation

    def cgen(joints, lam, *a, **kw):
        if lam == 1.5:
            raise cp.CertificateError("the master says infeasible",
                                      reason="infeasible")
        return real(joints, lam, *a, **kw)

    monkeypatch.setattr(cg, "certify_constraint_generation", cgen)
    cert = cp.certify([_joint()], method="constraint_generation")
    assert cert.prove().ok
    assert 1.0 <= cert.lam_max < 1.5 and dict(cert.search)[1.5] is None


# ---------------------------------------------------------------------------
# fewer solves (issue 21 item 6): the golden section reuses the bisection
# ---------------------------------------------------------------------------
def test_a_seeded_golden_section_needs_one_call_fewer():
    from ctrl_pwa.certification.lam_search import golden_section

    def counted(seed):
        cache = {} if seed is None else {seed: (seed - 0.3) ** 2}

        def f(x):
            if x not in cache:
                cache[x] = (x - 0.3) ** 2
            return cache[x]
        a, b = golden_section(f, 0.0, 1.0, 1e-3, seed=seed)
        return len(cache) - (seed is not None), a, b

    n0, a0, b0 = counted(None)
    n1, a1, b1 = counted(1.0 - (math.sqrt(5.0) - 1.0) / 2.0)  # 0.382
    assert n1 == n0 - 1
    for a, b in ((a0, b0), (a1, b1)):
        assert a <= 0.3 <= b and b - a <= 1e-3


def test_the_seeded_bracket_contains_the_samples_bracket():
    from ctrl_pwa.certification.lam_search import (_golden_calls,
                                                   _seeded_bracket)
    for a, x, b in ((0.0, 0.62, 1.0), (0.0, 0.3, 1.0), (2.0, 2.0625, 2.078)):
        lo, hi, seed = _seeded_bracket(a, x, b, 1e-3)
        assert lo <= a < x < b <= hi
        if seed is not None:
            assert seed == x and _golden_calls(hi - lo, 1e-3, True) < \
                _golden_calls(b - a, 1e-3, False)
        # never above the feasibility limit b
        lo, hi, seed = _seeded_bracket(a, x, b, 1e-3, a, b)
        assert (lo, hi) == (a, b) and seed is None


def test_reusing_samples_is_never_worse(monkeypatch):
    """The search with the reuse (default) against the search as before,
    on the pair with a known limit: never a larger bound, never more
    solves."""
    import ctrl_pwa.certification.lam_search as lsr

    new = cp.certify([_joint()])
    monkeypatch.setattr(lsr, "REUSE_SAMPLES", False)
    old = cp.certify([_joint()])
    assert new.bound <= old.bound and len(new.search) <= len(old.search)
    assert new.lam_max == old.lam_max
    assert {lv for lv, _ in new.search} <= {lv for lv, _ in old.search} | \
        {new.lam}
