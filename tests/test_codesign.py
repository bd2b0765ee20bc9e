"""Gain co-design (`K="lmi"`, `ctrl_pwa.synthesis.codesign`): the gains respect the
limit, the usual certificate of them passes an independent eigenvalue
check, and the bound is no larger than with LQR gains of the same size."""


import control as ct
import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.synthesis import codesign as codesign_mod
from checks import independent_check
from test_falsification import one_mode_case


def test_codesign_beats_lqr_gains_of_the_same_norm():
    case = cp.cases.case2()
    lqr = cp.ApproximateSimulation(case.concrete, case.abstraction, L=case.L)
    c_lqr = lqr.certify(lam=1.0)
    independent_check(c_lqr, [lqr.joint(*p) for p in lqr.pairs])
    limit = [np.linalg.norm(K, 2) for K in lqr.K]
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K="lmi", L=case.L, gain_bound=limit,
                                    codesign=dict(lam=1.0, refine=1))
    for K, g in zip(asim.K, limit):
        assert np.linalg.norm(K, 2) <= g * (1 + 1e-9)
        # an independent stability check of every closed loop
    for i, K in enumerate(asim.K):
        A, B = case.concrete.As[i], case.concrete.Bs[i]
        assert np.linalg.eigvals(A + B @ K).real.max() < 0
    cert = asim.certify(lam=1.0)
    independent_check(cert, [asim.joint(*p) for p in asim.pairs])
    assert cert.bound <= c_lqr.bound
    design = asim.interface.meta["codesign"]
    assert design.route == "convex" and design.lam == 1.0


def test_codesign_routes_and_errors():
    asim0, _, _ = one_mode_case()
    conc, absys = asim0.concrete, asim0.abstraction
    I = np.eye(2)
    for route in ("lqr", "alternating"):
        asim = cp.ApproximateSimulation(conc, absys, K="lmi", L=-I,
                                        gain_bound=5.0,
                                        codesign=dict(route=route, lam=0.5))
        assert max(np.linalg.norm(K, 2) for K in asim.K) <= 5.0 * (1 + 1e-9)
        cert = asim.certify(lam=0.5)
        independent_check(cert, [asim.joint(*p) for p in asim.pairs])
    with pytest.raises(cp.GainError, match="gain_bound"):
        cp.ApproximateSimulation(conc, absys, K="lmi", L=-I)
    with pytest.raises(cp.PWAError, match="route"):
        cp.ApproximateSimulation(conc, absys, K="lmi", L=-I, gain_bound=5.0,
                                 codesign=dict(route="magic"))


# ---------------------------------------------------------------------------
# issue 19, item 7: a gain bound that is too tight
# ---------------------------------------------------------------------------
def _unstable_plant():
    """x' = a_i x + u with a = 1 (x <= 0) and a = 2 (x >= 0), tracking an
    integrator.  Mode 1 is stabilised only by |K| > 2 (A + BK = 2 + K),
    so ||K_i|| <= 1.5 is infeasible for ANY design, certificate or not."""
    modes = [ct.ss([[1.0]], [[1.0]], [[1.0]], 0),
             ct.ss([[2.0]], [[1.0]], [[1.0]], 0)]
    regions = [cp.Polyhedron([[-1.0]], [0.0]), cp.Polyhedron([[1.0]], [0.0])]
    return (cp.PWASystem(modes, regions, disturbance_bound=0.1),
            ct.ss([[0.0]], [[1.0]], [[1.0]], 0))


def test_too_tight_gain_bound_raises_gain_error_naming_a_feasible_one(
        monkeypatch):
    conc, abst = _unstable_plant()
    opts = dict(n_lam=2, n_golden=0, refine=0, select="proxy")
    tried = []                     # every lambda the co-design solves at
    convex_at = codesign_mod._convex_at

    def recording(sdp, terms, lam, *args):
        tried.append(lam)
        return convex_at(sdp, terms, lam, *args)

    monkeypatch.setattr(codesign_mod, "_convex_at", recording)
    with pytest.raises(cp.GainError, match="too tight") as err:
        cp.ApproximateSimulation(conc, abst, K="lmi", L=[[-1.0]],
                                 gain_bound=1.5, codesign=opts)
    # no lambda -> 0 search: only the n_lam = 2 grid points were solved
    assert len(tried) == 2 and min(tried) > 0
    monkeypatch.undo()
    fac = err.value.factor
    assert fac is not None
    # independent: a bound below 2 cannot stabilise mode 1 at all, so the
    # named bound must exceed 2; and the named bound is enough to design
    # stabilising gains within it
    assert 1.5 * fac > 2.0
    assert f"{1.5 * fac:g}" in str(err.value)
    asim = cp.ApproximateSimulation(conc, abst, K="lmi", L=[[-1.0]],
                                    gain_bound=1.5 * fac, codesign=opts)
    for i, K in enumerate(asim.K):
        assert np.linalg.norm(K, 2) <= 1.5 * fac * (1 + 1e-9)
        a = float(conc.As[i][0, 0])
        assert a + float(np.asarray(K)[0, 0]) < 0
