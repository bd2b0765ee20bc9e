"""Random PWA modes matched by construction to one linear abstraction,
shared by tests/test_constraint_generation.py and
benchmarks/bench_scale.py (so the benchmark measures the instances the
tests check)."""

import numpy as np
import control as ct


def matched_modes(nmodes, n, seed=0, spread=0.1, m=2):
    """Modes A_i = A_0 + noise, B_i = B_0 scaled, corrected so that
    A_i P + B_i Q_i = P F and C_i P = I with one P (decision D3).

    Returns ``(modes, P, F)``: the StateSpace modes, the common P and the
    abstraction matrix F (abstraction ``ct.ss(F, I, I, 0)``).
    """
    rng = np.random.default_rng(seed)
    P = np.linalg.qr(rng.normal(size=(n, m)))[0]
    F = -0.5 * np.eye(m) + 0.3 * rng.normal(size=(m, m))
    A0 = rng.normal(size=(n, n)) / np.sqrt(n) - 1.5 * np.eye(n)
    B0 = rng.normal(size=(n, m))
    C0 = rng.normal(size=(m, n))
    Pp = np.linalg.pinv(P)
    modes = []
    for _ in range(nmodes):
        A = A0 + spread * rng.normal(size=(n, n)) / np.sqrt(n)
        B = B0 * (1 + 0.2 * rng.uniform(-1, 1))
        Q = rng.normal(size=(m, m))
        A = A + (P @ F - A @ P - B @ Q) @ Pp
        C = C0 + 0.1 * rng.normal(size=(m, n))
        C = C + (np.eye(m) - C @ P) @ Pp
        modes.append(ct.ss(A, B, C, 0))
    return modes, P, F
