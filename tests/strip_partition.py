"""Parallel strips b_k <= x0 <= b_k+1 of R^2 with x' = A x + c_k, the
partition of benchmarks/bench_many_modes.py (hundreds of crossings),
shared with tests/test_segment_fast_path.py, which checks the engine on
it against the closed-form solution."""

import numpy as np
import control as ct

import ctrl_pwa as cp

#: The diagonal of A (x0' > 0 everywhere on the runs used).
A_DIAG = np.array([-0.1, -1.0])
#: Width of a strip.
WIDTH = 0.01


def strips(nmodes, width=WIDTH):
    """``nmodes`` strips b_k <= x0 <= b_k+1 (the outer ones half-planes),
    x' = A x + c_k, A = diag(A_DIAG), c_k = (2 + 0.5 sin k, cos k).
    Returns (PWASystem, [c_k], b)."""
    b = width * np.arange(nmodes + 1)
    b[0], b[-1] = -np.inf, np.inf
    A = np.diag(A_DIAG)
    cs = [np.array([2.0 + 0.5 * np.sin(k), np.cos(k)])
          for k in range(nmodes)]
    modes = [ct.ss(A, np.zeros((2, 1)), np.eye(2), 0)
             for _ in range(nmodes)]
    regions = []
    for k in range(nmodes):
        E, f = [], []
        if np.isfinite(b[k]):
            E.append([1.0, 0.0])
            f.append(b[k])
        if np.isfinite(b[k + 1]):
            E.append([-1.0, 0.0])
            f.append(-b[k + 1])
        regions.append(cp.Polyhedron(E, f))
    return cp.PWASystem(modes, regions, offsets=cs), cs, b
