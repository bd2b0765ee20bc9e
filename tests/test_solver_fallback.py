"""A solver failure is not infeasibility (trust issue, item 6).

The reproducer: Case 1 with the gains that ``K="lmi"`` synthesised at
``gain_bound`` = 0.5x the paper's gain norms under OpenBLAS's Haswell
kernel.  Their cross-coupling entries are 1e-11 SDP noise; picos/cvxopt
returned status 'empty' at every lambda on them, the lambda search bisected
down to 1.85e-6 and CI's docs build failed.  The same data certify at
lambda = 1.9 through constraint generation.
"""

import math

import numpy as np
import pytest

import ctrl_pwa as cp
import ctrl_pwa.certification.solve as ls
from checks import independent_check

#: The synthesised gains, as the Haswell run returned them.
NOISY_K = [
    [[-9.309136055037232, 3.8505504409653463e-11, -11.478843700942118,
      3.1414358599223756e-11, -2.91000463083349, 6.633400818379926e-12],
     [-1.7339704226823744e-11, -9.309144850410773, -6.089907823320256e-12,
      -11.478852823009596, -1.2698852026182598e-11, -2.910004556635336]],
    [[-4.654568047599177, 4.277707979450561e-12, -5.73942186632747,
      3.560980878267542e-12, -1.4550023240700012, -2.9442390106769216e-12],
     [1.3654972293235138e-11, -4.65456952917238, 1.5060684943376142e-11,
      -5.7394240636241864, 2.983667759839441e-12, -1.4550010675668807]],
    [[-18.618272091812038, 2.0639289192723754e-10, -22.957687389800956,
      1.6775355555575213e-10, -5.820009252290094, 6.735858000558343e-11],
     [-1.2875515470335466e-10, -18.618300790525154, -8.848024023983949e-11,
      -22.9577145912075, -6.473019871592873e-11, -5.820013770171955]],
]


def _asim(K):
    case = cp.cases.case1()
    return cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=[np.array(k) for k in K], L=case.L)


def test_noisy_codesign_gains_certify_at_lam_1_9():
    """On every BLAS kernel the noisy gains certify at lam = 1.9, with the
    bound of the same gains without the noise solved the same way (to 1e-6
    relative).  The noisy data are solved as stated: balancing them would
    widen the spread of their entries (the 1e-11 noise included), which
    `Certificate.verify` refuses, so `balance_scales` does not use it.  The
    clean gains are balanced by default, the more accurate solve, so their
    default bound is never above (measured 4.8e-6 below)."""
    noisy = _asim(NOISY_K).certify(lam=1.9, ubar_sup=1.0, x2_sup=1.0)
    clean_K = [np.where(np.abs(k) > 1e-9, k, 0.0) for k in map(np.array,
                                                                NOISY_K)]
    clean = _asim(clean_K).certify(lam=1.9, ubar_sup=1.0, x2_sup=1.0)
    cp.set_defaults("certificate", balance_min_spread=math.inf)
    try:
        stated = _asim(clean_K).certify(lam=1.9, ubar_sup=1.0, x2_sup=1.0)
    finally:
        cp.reset_defaults()
    independent_check(noisy, noisy.joints)
    assert noisy.balance is None and stated.balance is None
    assert clean.balance is not None
    assert noisy.bound == pytest.approx(stated.bound, rel=1e-6)
    assert clean.bound <= noisy.bound * (1 + 1e-9)


def test_a_failed_solve_is_re_solved_not_called_infeasible(monkeypatch):
    """Whatever the kernel: when the monolithic solve fails (no primal
    point, status not 'infeasible'), certify re-solves by constraint
    generation and returns its verified certificate."""
    asim = _asim(cp.cases.case1().K)
    calls = []

    def failing(*args, **kw):
        calls.append(args[2])
        return None, {"status": "unknown", "report": None}

    monkeypatch.setattr(ls, "attempt_lmis", failing)
    cert = asim.certify(lam=1.0, method="monolithic")
    assert calls == [1.0]
    assert cert.verify().ok
    independent_check(cert, cert.joints)


def test_a_claimed_infeasibility_is_not_re_solved(monkeypatch):
    asim = _asim(cp.cases.case1().K)
    monkeypatch.setattr(ls, "attempt_lmis", lambda *a, **k: (
        None, {"status": "infeasible", "report": None}))
    with pytest.raises(cp.CertificateError, match="infeasible"):
        asim.certify(lam=1.0, method="monolithic")


def test_a_named_solver_is_not_replaced(monkeypatch):
    """cross_check compares named solvers: no fallback for them."""
    asim = _asim(cp.cases.case1().K)
    monkeypatch.setattr(ls, "attempt_lmis", lambda *a, **k: (
        None, {"status": "unknown", "report": None}))
    with pytest.raises(cp.CertificateError):
        asim.certify(lam=1.0, solver="cvxopt")

