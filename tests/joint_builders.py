"""JointSystem builders for the certificate and bound tests.

They build the joint matrices of D2/D4/D5 from raw matrices, independently
of ctrl_pwa.joint.joint_system, so that the tests do not check the library
against itself.
"""

import numpy as np

from ctrl_pwa.joint import JointSystem


def make_joint(pair, A, B, K, C, F, G, L, P, E, f, c_bound=0.0, *,
               Ea=None, fa=None):
    """JointSystem of D2/D4/D5 from raw matrices, with R = pinv(B) P G
    (D1), Q = 0, E_cj = E_aj pinv(P)."""
    n, m = P.shape
    R = np.linalg.pinv(B) @ P @ G
    Delta = A @ P - P @ F
    BRPG = B @ R - P @ G
    Ap = np.block([[A + B @ K, np.zeros((n, m))],
                   [np.zeros((m, n)), F + G @ L]])
    B1 = np.vstack([BRPG @ L + Delta, np.zeros((m, m))])
    B2 = np.vstack([BRPG, G])
    Cp = np.hstack([C, np.zeros((C.shape[0], m))])
    E = np.atleast_2d(np.asarray(E, float))
    rows = [np.hstack([E, E @ P, -np.asarray(f, float).reshape(-1, 1)])]
    if Ea is not None:
        Ec = np.atleast_2d(np.asarray(Ea, float)) @ np.linalg.pinv(P)
        rows.append(np.hstack([Ec, Ec @ P,
                               -np.asarray(fa, float).reshape(-1, 1)]))
    Ebar = np.vstack(rows)
    return JointSystem(tuple(pair), n, m, Ap, B1, B2, Cp, Ebar, Delta,
                       float(c_bound))
