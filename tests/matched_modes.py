"""Random PWA modes matched by construction to one linear abstraction,
shared by tests/test_constraint_generation.py and
benchmarks/bench_scale.py (so the benchmark measures the instances the
tests check)."""

import numpy as np
import control as ct


def matched_modes(nmodes, n, seed=0, spread=0.1, m=2, qspread=None):
    """Modes A_i = A_0 + noise, B_i = B_0 scaled, corrected so that
    A_i P + B_i Q_i = P F and C_i P = I with one P (decision D3).

    The Q_i of the correction are independent N(0, 1) (default), or,
    with ``qspread``, Q_i = Q_0 + qspread N(0, 1) around one Q_0 (the
    correction B_i Q_i pinv(P) then differs little between modes; the
    default's differences are rank-2 terms of size ~|B_0|, too large for
    10,000 modes to share one quadratic Lyapunov function, see
    benchmarks/bench_scale.py --huge).  The default draws the numbers it
    always drew.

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
    Q0 = None if qspread is None else rng.normal(size=(m, m))
    modes = []
    for _ in range(nmodes):
        A = A0 + spread * rng.normal(size=(n, n)) / np.sqrt(n)
        B = B0 * (1 + 0.2 * rng.uniform(-1, 1))
        Q = rng.normal(size=(m, m))
        if Q0 is not None:
            Q = Q0 + qspread * Q
        A = A + (P @ F - A @ P - B @ Q) @ Pp
        C = C0 + 0.1 * rng.normal(size=(m, n))
        C = C + (np.eye(m) - C @ P) @ Pp
        modes.append(ct.ss(A, B, C, 0))
    return modes, P, F
