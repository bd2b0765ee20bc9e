"""A family of random PWA instances for the master problem of constraint
generation (issue 23, item 2), shared by benchmarks/bench_scale.py
(``--family``) and tests/test_block_sdp_family.py, so that the benchmark
measures the instances the tests check.

Every linear instance is matched by construction to a 2-D linear
abstraction ``ct.ss(F, I, I, 0)``, but P is *not* handed to
`ApproximateSimulation`: `solve_matching` finds it.  The partitions are
strips along a random direction, a grid of boxes in a random rotated
plane, or the cells of a random hyperplane arrangement; the base A has a
condition number ``cond`` (1 to 1e3).

Feasible by construction (the 10,000-strip generator of bench_scale was
not, with one M): every mode is a small perturbation of one base mode
(A_0, B_0), with the *same* input matrix B_0 and a perturbation of A of
size ``spread``.  The default LQR gains are a continuous function of
(A_i, B_i), so the closed loops A_i + B_0 K_i are small perturbations of
one stable closed loop A_c.  For the Lyapunov matrix M_0 of
A_c' M_0 + M_0 A_c + lam M_0 = -I, every closed loop within
||A_i + B_0 K_i - A_c||_2 < 1 / (2 ||M_0||_2) has
(A_i + B_0 K_i)' M_0 + M_0 (A_i + B_0 K_i) + lam M_0 < 0, so the block
diagonal blkdiag(M_0, M_F) (M_F the same for the one abstraction mode)
satisfies every pair's (L3) with the S-procedure multipliers zero, and a
multiple of it satisfies (L1).  `common_lyapunov_margin` checks that
sufficient condition on the realised joint systems, in numpy, without the
certifier; the benchmark prints it.
"""

import numpy as np
import control as ct
import scipy.linalg as sla

#: The layouts of the family.
LAYOUTS = ("strips", "grid", "arrangement")
#: Condition numbers of the base A.
CONDS = (1.0, 30.0, 1e3)


def base_A(n, cond, rng):
    """A stable n x n matrix with eigenvalues -logspace(0, log10 cond)
    rotated by a random orthogonal matrix, plus a small non-normal part."""
    S = np.linalg.qr(rng.normal(size=(n, n)))[0]
    A = S @ np.diag(-np.logspace(0.0, np.log10(cond), n)) @ S.T
    return A + 0.2 * np.triu(rng.normal(size=(n, n)), 1) / np.sqrt(n)


def family_modes(nmodes, n, seed, cond=1.0, spread=0.02, m=2):
    """Modes A_i = A_0 + spread * noise, B_i = B_0, Q_i = Q_0 + spread *
    noise, corrected so that A_i P + B_i Q_i = P F and C_i P = I with one
    P.  Returns ``(modes, P, F)``."""
    rng = np.random.default_rng(seed)
    P = np.linalg.qr(rng.normal(size=(n, m)))[0]
    F = -0.5 * np.eye(m) + 0.3 * rng.normal(size=(m, m))
    A0 = base_A(n, cond, rng)
    B0 = rng.normal(size=(n, m))
    Q0 = rng.normal(size=(m, m))
    C0 = rng.normal(size=(m, n))
    Pp = np.linalg.pinv(P)
    modes = []
    for _ in range(nmodes):
        A = A0 + spread * rng.normal(size=(n, n)) / np.sqrt(n)
        Q = Q0 + spread * rng.normal(size=(m, m))
        A = A + (P @ F - A @ P - B0 @ Q) @ Pp
        C = C0 + 0.1 * rng.normal(size=(m, n))
        C = C + (np.eye(m) - C @ P) @ Pp
        modes.append(ct.ss(A, B0, C, 0))
    return modes, P, F


def _polys(rows_list, n):
    import ctrl_pwa as cp
    return [cp.Polyhedron(np.array([r for r, _ in rows]).reshape(-1, n),
                          np.array([f for _, f in rows]), dim=n)
            for rows in rows_list]


def strip_regions(nmodes, n, rng, width=3.0):
    """``nmodes`` strips b_k <= d.x <= b_k+1 along a random unit d."""
    d = rng.normal(size=n)
    d /= np.linalg.norm(d)
    b = np.linspace(-width, width, nmodes + 1)
    out = []
    for k in range(nmodes):
        rows = []
        if k > 0:
            rows.append((d, b[k]))
        if k < nmodes - 1:
            rows.append((-d, -b[k + 1]))
        out.append(rows)
    return _polys(out, n)


def grid_regions(nmodes, n, rng, width=3.0):
    """A g1 x g2 grid of boxes (g1 g2 = nmodes, as square as possible) in
    the plane of two random orthonormal directions."""
    U = np.linalg.qr(rng.normal(size=(n, 2)))[0]
    g1 = max(d for d in range(1, int(np.sqrt(nmodes)) + 1)
             if nmodes % d == 0)
    sizes = (g1, nmodes // g1)
    cuts = [np.linspace(-width, width, g + 1) for g in sizes]
    out = []
    for a in range(sizes[0]):
        for b in range(sizes[1]):
            rows = []
            for c, k in ((0, a), (1, b)):
                if k > 0:
                    rows.append((U[:, c], cuts[c][k]))
                if k < sizes[c] - 1:
                    rows.append((-U[:, c], -cuts[c][k + 1]))
            out.append(rows)
    return _polys(out, n)


def arrangement_regions(nmodes, n, rng, width=3.0, dim=3):
    """The first ``nmodes`` cells (in the order sampling meets them) of an
    arrangement of k random affine hyperplanes whose normals span a random
    ``dim``-dimensional subspace (k the smallest with more than 1.3
    nmodes cells).  Every cell holds its sample point, so none is empty,
    and distinct sign vectors do not overlap; the cells need not cover
    the space."""
    from math import comb
    k = dim
    while sum(comb(k, i) for i in range(dim + 1)) < 1.3 * nmodes:
        k += 1
    U = np.linalg.qr(rng.normal(size=(n, dim)))[0]
    a = rng.normal(size=(k, dim))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = rng.uniform(-0.6 * width, 0.6 * width, size=k)
    seen, order = set(), []
    for _ in range(40):
        z = rng.uniform(-width, width, size=(20000, dim))
        sg = (z @ a.T - b) >= 0
        for row in sg:
            key = row.tobytes()
            if key not in seen:
                seen.add(key)
                order.append(row.copy())
        if len(order) >= nmodes:
            break
    if len(order) < nmodes:
        raise RuntimeError(f"arrangement: only {len(order)} cells met")
    N = a @ U.T                                   # (k, n) normals in R^n
    out = []
    for sg in order[:nmodes]:
        s = np.where(sg, 1.0, -1.0)
        out.append([(s[i] * N[i], s[i] * b[i]) for i in range(k)])
    return _polys(out, n)


def family_instance(layout, nmodes, n, seed, cond=1.0, spread=0.02):
    """(concrete PWASystem, abstraction StateSpace, the constructed P) of
    one instance of the family; P is for checks only, the pipeline solves
    for it."""
    import ctrl_pwa as cp
    modes, P, F = family_modes(nmodes, n, seed, cond, spread)
    rng = np.random.default_rng(10_000 + seed)
    regs = {"strips": strip_regions, "grid": grid_regions,
            "arrangement": arrangement_regions}[layout](nmodes, n, rng)
    con = cp.PWASystem(modes, regs, disturbance_bound=0.1)
    return con, ct.ss(F, np.eye(2), np.eye(2), 0), P


def common_lyapunov_margin(joints, lam):
    """The sufficient condition of the module docstring on the realised
    joint systems: with A_c the joint A' = blkdiag(A_i + B_i K_i,
    F + G L) of the first pair and M_0 from A_c' M_0 + M_0 A_c + lam M_0 = -I, the largest
    2 ||M_0|| ||A'_i - A_c|| over the pairs (< 1: one M_0 satisfies every
    (L3) strictly), and the largest eigenvalue of
    A_i' M_0 + M_0 A_i + lam M_0 over the pairs (< 0 directly)."""
    Ac = joints[0].A_prime
    n = Ac.shape[0]
    M0 = sla.solve_continuous_lyapunov((Ac + 0.5 * lam * np.eye(n)).T,
                                       -np.eye(n))
    nM = np.linalg.norm(M0, 2)
    worst, top = 0.0, -np.inf
    for J in joints:
        A = J.A_prime
        worst = max(worst, 2 * nM * np.linalg.norm(A - Ac, 2))
        top = max(top, float(np.linalg.eigvalsh(A.T @ M0 + M0 @ A
                                                + lam * M0).max()))
    return worst, top
