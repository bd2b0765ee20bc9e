"""Local builders of the paper's two cases (SPEC section 6), used by the
matching / interface / joint tests until ``ctrl_pwa.cases`` exists.

All indices are 0-based (paper mode 1 is mode 0 here).
"""

from types import SimpleNamespace

import numpy as np
import control as ct

from ctrl_pwa import PWASystem, Polyhedron

I2 = np.eye(2)
Z2 = np.zeros((2, 2))


def _pos_region(E2, f, n):
    """Region {E2 p >= f} on the position p = x[:2] of an n-state system."""
    E2 = np.asarray(E2, dtype=float)
    return Polyhedron(np.hstack([E2, np.zeros((E2.shape[0], n - 2))]), f)


def case1():
    """Case 1: triple integrator (n = 6, 3 modes) by a single integrator."""
    A = np.block([[Z2, I2, Z2], [Z2, Z2, I2], [Z2, Z2, Z2]])
    B1 = np.vstack([Z2, Z2, I2])
    Bs = [B1, 2 * B1, 0.5 * B1]          # B_1 = 0.5 B_2 = 2 B_3
    C = np.hstack([I2, Z2, Z2])
    modes = [ct.ss(A, B, C, np.zeros((2, 2))) for B in Bs]
    E1 = np.array([[-1.0, 1.0], [-1.0, -1.0]])     # p1 <= -|p2|
    E2 = np.array([[-1.0, 1.0], [1.0, 1.0]])       # p2 >= |p1|
    E3 = -E1                                       # p1 >= |p2|
    regions = [_pos_region(E, [0.0, 0.0], 6) for E in (E1, E2, E3)]
    conc = PWASystem(modes, regions, disturbance_bound=0.15 * np.sqrt(6),
                     name="case1")
    absys = ct.ss(Z2, I2, I2, Z2)
    K1 = -np.hstack([52 * I2, 52.3 * I2, 13 * I2])
    return SimpleNamespace(concrete=conc, abstraction=absys,
                           K=[K1, K1 / 2, 2 * K1], L=-I2,
                           P=np.vstack([I2, Z2, Z2]), A=A, Bs=Bs, C=C)


ETA1 = [1.0, 1.0, 2.0, 0.5, 0.5]
ETA2 = [1.0, 1.0, 2.0, 0.5, 0.5]
ETA_ABS = [1.0, 2.0, 0.5]
K_ABS = [3.0, 4.0, 2.5]
PAIRS2 = [(0, 0), (1, 0), (2, 1), (3, 2), (4, 2)]

# (E rows on p1, f) of the five strips, D6: E x >= f
STRIPS = [([[-1.0]], [1.5]),                    # p1 <= -1.5
          ([[1.0], [-1.0]], [-1.5, 0.5]),       # -1.5 <= p1 <= -0.5
          ([[1.0], [-1.0]], [-0.5, -0.5]),      # -0.5 <= p1 <= 0.5
          ([[1.0], [-1.0]], [0.5, -1.5]),       # 0.5 <= p1 <= 1.5
          ([[1.0]], [1.5])]                     # p1 >= 1.5
ABS_STRIPS = [([[-1.0]], [0.5]),                # p1 <= -0.5
              ([[1.0], [-1.0]], [-0.5, -0.5]),  # -0.5 <= p1 <= 0.5
              ([[1.0]], [0.5])]                 # p1 >= 0.5


def _strip(rows, f, n):
    E = np.zeros((len(rows), n))
    E[:, 0] = np.asarray(rows, dtype=float)[:, 0]
    return Polyhedron(E, f)


def case2():
    """Case 2: n = 4, 5 modes, by a 3-mode PWA abstraction (D6)."""
    J = np.block([[I2, I2], [Z2, I2]])
    B0 = np.vstack([Z2, I2])
    C = np.hstack([I2, Z2])
    modes = [ct.ss(e1 * J, e2 * B0, C, np.zeros((2, 2)))
             for e1, e2 in zip(ETA1, ETA2)]
    regions = [_strip(r, f, 4) for r, f in STRIPS]
    conc = PWASystem(modes, regions, disturbance_bound=0.15 * 2,
                     name="case2")
    amodes = [ct.ss(e * I2, I2, I2, Z2) for e in ETA_ABS]
    aregions = [_strip(r, f, 2) for r, f in ABS_STRIPS]
    absys = PWASystem(amodes, aregions, name="case2_abs")
    K1 = -np.hstack([50 * I2, 10 * I2])
    K = [K1, K1, K1 / 2, 2 * K1, 2 * K1]   # K1 = K2 = 2K3 = .5K4 = .5K5
    L = [-k * I2 for k in K_ABS]
    return SimpleNamespace(concrete=conc, abstraction=absys, K=K, L=L,
                           P=np.vstack([I2, Z2]), pairs=list(PAIRS2))
