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


#: The smallest Chebyshev radius of a cell of `arrangement_regions`
#: (in the units of ``width`` = 3, where the offsets b_i are within
#: +-1.8): thinner cells (slivers near a vertex of three nearly
#: concurrent planes) are left out.
ARRANGEMENT_MIN_RADIUS = 0.03


def arrangement_cells(a, b):
    """Every cell of the arrangement of the hyperplanes a_i . z = b_i of
    R^dim (``a`` (k, dim) with rank dim, the hyperplanes in general
    position), exactly and without an LP, as a (cells, k) boolean array
    of sign vectors (a_i . z >= b_i), in the order met.

    The normals span R^dim, so every cell is a pointed polyhedron and has
    a vertex; in general position a vertex is the meeting point of dim
    hyperplanes and touches exactly the 2^dim cells whose signs agree
    with the vertex's off those dim hyperplanes.  Going over the
    C(k, dim) vertices therefore meets every cell, and only cells.  In
    general position there are sum_{i <= dim} C(k, i) of them."""
    import itertools
    k, dim = a.shape
    flips = np.array(list(itertools.product((False, True), repeat=dim)))
    seen, out = set(), []
    for idx in itertools.combinations(range(k), dim):
        idx = list(idx)
        v = np.linalg.solve(a[idx], b[idx])
        s = (a @ v - b) >= 0
        for f in flips:
            s2 = s.copy()
            s2[idx] = f
            key = s2.tobytes()
            if key not in seen:
                seen.add(key)
                out.append(s2)
    return np.array(out)


def chebyshev_radii(a, b, cells, cap):
    """The radius of the largest ball in each cell (sign vectors
    ``cells``) of the arrangement, rows of ``a`` of unit norm, capped at
    ``cap`` (an unbounded cell has no largest ball): the LPs
    max t_j s.t. s_ji (a_i . z_j - b_i) >= t_j, t_j <= cap, solved as
    one block-diagonal LP (they share nothing)."""
    import scipy.sparse as sp
    from scipy.optimize import linprog
    k, dim = a.shape
    S = np.where(cells, 1.0, -1.0)                    # (cells, k)
    c = len(S)
    # block j: rows j k .. j k + k - 1, columns j (dim + 1) .. + dim
    vals = np.concatenate([-S[:, :, None] * a[None], np.ones((c, k, 1))],
                          axis=2)
    rows = np.broadcast_to(np.arange(c * k).reshape(c, k, 1), vals.shape)
    cols = (np.arange(c)[:, None, None] * (dim + 1)
            + np.arange(dim + 1)[None, None, :])
    cols = np.broadcast_to(cols, vals.shape)
    A = sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())),
                      shape=(c * k, c * (dim + 1)))
    res = linprog(np.tile(np.r_[np.zeros(dim), -1.0], len(S)),
                  A_ub=A,
                  b_ub=(-S * b).ravel(),
                  bounds=([(None, None)] * dim + [(None, cap)]) * len(S),
                  method="highs")
    if res.status != 0:
        raise RuntimeError(f"arrangement: Chebyshev LP status "
                           f"{res.status} ({res.message})")
    return res.x.reshape(len(S), dim + 1)[:, -1]


def arrangement_regions(nmodes, n, rng, width=3.0, dim=3, info=None):
    """``nmodes`` cells of an arrangement of k random affine hyperplanes
    a_i . z = b_i (unit normals, offsets in +-0.6 ``width``) whose
    normals span a random ``dim``-dimensional subspace of R^n (k the
    smallest with more than 1.3 nmodes cells in general position).

    The cells are enumerated exactly (`arrangement_cells`; the count is
    checked against sum_{i <= dim} C(k, i)).  They are taken in
    breadth-first order over the cells' adjacency (two cells are
    neighbours iff their sign vectors differ in one hyperplane: both then
    hold a point of that hyperplane's facet), from the cell holding the
    origin, with the hyperplanes in index order; a cell whose Chebyshev
    radius is below `ARRANGEMENT_MIN_RADIUS` is left out and not gone
    through, so the cells taken are connected by facets they share.
    Every region keeps all k rows (an arrangement repeats every
    hyperplane in every cell; the S-procedure's row reduction removes the
    implied ones), so any two regions have a hyperplane between them.
    The regions need not cover the space.  With ``info`` (a dict), it
    receives k, the number of cells, of slivers met and left out, and the
    radii of the cells taken (capped at 10 ``width``)."""
    from collections import deque
    from math import comb
    k = dim
    while sum(comb(k, i) for i in range(dim + 1)) < 1.3 * nmodes:
        k += 1
    U = np.linalg.qr(rng.normal(size=(n, dim)))[0]
    a = rng.normal(size=(k, dim))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = rng.uniform(-0.6 * width, 0.6 * width, size=k)
    cells = arrangement_cells(a, b)
    expect = sum(comb(k, i) for i in range(dim + 1))
    if len(cells) != expect:
        raise RuntimeError(f"arrangement: {len(cells)} cells, not "
                           f"{expect}: the hyperplanes are not in general "
                           "position; draw another seed")
    index = {s.tobytes(): j for j, s in enumerate(cells)}
    start = index[((a @ np.zeros(dim) - b) >= 0).tobytes()]
    rad = chebyshev_radii(a, b, cells, cap=10.0 * width)
    seen, queue, order, radii, slivers = {start}, deque([start]), [], [], 0
    while queue and len(order) < nmodes:
        j = queue.popleft()
        r = rad[j]
        if r < ARRANGEMENT_MIN_RADIUS:
            slivers += 1
            continue
        order.append(j)
        radii.append(r)
        for i in range(k):
            s = cells[j].copy()
            s[i] = ~s[i]
            nb = index.get(s.tobytes())
            if nb is not None and nb not in seen:
                seen.add(nb)
                queue.append(nb)
    if len(order) < nmodes:
        raise RuntimeError(
            f"arrangement: only {len(order)} cells of radius >= "
            f"{ARRANGEMENT_MIN_RADIUS} reached from the origin's cell "
            f"({len(cells)} cells, {slivers} slivers); lower "
            "ARRANGEMENT_MIN_RADIUS or take fewer modes")
    if info is not None:
        info.update(k=k, cells=len(cells), slivers=slivers,
                    radii=np.array(radii))
    N = a @ U.T                                   # (k, n) normals in R^n
    out = []
    for j in order:
        s = np.where(cells[j], 1.0, -1.0)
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
