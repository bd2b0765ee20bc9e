"""The paper's two cases for the matching / interface / joint tests, taken
from the one source `ctrl_pwa.cases` (Section IV), plus the answers the
tests expect (the common P, the admissible pairs of Case 2), which are
test oracles and so are stated here.

All indices are 0-based (paper mode 1 is mode 0 here).
"""

from types import SimpleNamespace

import control as ct
import numpy as np

import ctrl_pwa as cp
from ctrl_pwa import cases

I2 = np.eye(2)
Z2 = np.zeros((2, 2))

#: The admissible pairs of Case 2 under projected switching (D4, D5):
#: concrete strip i against abstraction strip j.
PAIRS2 = [(0, 0), (1, 0), (2, 1), (3, 2), (4, 2)]


def case1():
    """Case 1: triple integrator (n = 6, 3 modes) by a single integrator;
    the expected P = [I; 0; 0] and the raw matrices A, B_i, C."""
    c = cases.case1()
    conc = c.concrete
    return SimpleNamespace(concrete=conc, abstraction=c.abstraction,
                           K=list(c.K), L=c.L[0],
                           P=np.vstack([I2, Z2, Z2]), A=conc.A(0),
                           Bs=[conc.B(i) for i in range(conc.nmodes)],
                           C=conc.C(0))


def case2():
    """Case 2: n = 4, 5 modes, by a 3-mode PWA abstraction (D6); the
    expected P = [I; 0] and admissible pairs `PAIRS2`."""
    c = cases.case2()
    return SimpleNamespace(concrete=c.concrete, abstraction=c.abstraction,
                           K=list(c.K), L=list(c.L), P=np.vstack([I2, Z2]),
                           pairs=list(PAIRS2))


def case1_in_units(S, *, disturbance_bound=0.0):
    """`ApproximateSimulation` of paper Case 1 in the coordinates
    x_1 -> S x_1 (the same plant in other units), with the paper's gains
    mapped along (K -> K S^-1).

    The disturbance is off by default: the ball ||c|| <= c_bar is stated
    in the user's units, so with c_bar > 0 the two systems would differ (a
    ball is not an ellipsoid).  The one home of this set-up for the
    scaling tests and benchmarks (tests/test_scaling.py,
    tests/test_scale_auto.py, benchmarks/bench_trust.py,
    benchmarks/bench_scale_auto.py).
    """
    case = cases.case1()
    conc = case.concrete
    Si = np.linalg.inv(S)
    modes = [ct.ss(S @ conc.A(i) @ Si, S @ conc.B(i), conc.C(i) @ Si, 0)
             for i in range(conc.nmodes)]
    regions = [cp.Polyhedron(R.E @ Si, R.f) for R in conc.regions]
    scaled = cp.PWASystem(modes, regions,
                          disturbance_bound=disturbance_bound)
    return cp.ApproximateSimulation(scaled, case.abstraction,
                                    K=[K @ Si for K in case.K], L=case.L)
