"""Random refined partitions matched by construction (issue 15).

An abstraction on R^m is cut into 2-4 parallel strips along a direction
d; the concrete partition of R^n takes the same strips seen from x_1
(D5: the strip of pinv(P) x_1) and splits each one into one or two
concrete strips.  Every concrete mode i lying in abstraction strip j is
built so that the matching equations (paper eq. (9))

    C_i P = H_j,        A_i P + B_i Q_i = P F_j

hold exactly for ONE common P with orthonormal columns (pinv(P) = P^T).
The construction uses plain numpy, independently of ctrl_pwa.relation.matching.
"""

import numpy as np
import control as ct

import ctrl_pwa as cp


def refined_partition(seed=None, *, rng=None, n=None, m=None, nstrips=None,
                      splits=None, disturbance_bound=0.1):
    """Build one instance.

    Parameters
    ----------
    seed : int, optional
        Seed of ``numpy.random.default_rng`` (ignored when ``rng`` given).
    n, m, nstrips : int, optional
        Drawn from 2..5, 1..min(2, n) and 2..4 when not given.
    splits : list of int, optional
        Number of concrete strips (1 or 2) per abstraction strip.

    Returns
    -------
    dict
        ``concrete``, ``abstraction`` (PWASystems), ``P`` (n, m),
        ``Q`` (list, one per concrete mode), ``pairs`` (the true pairs,
        0-based, one abstraction mode per concrete mode), ``n``, ``m``.
    """
    rng = np.random.default_rng(seed) if rng is None else rng
    n = int(rng.integers(2, 6)) if n is None else n
    m = int(rng.integers(1, min(2, n) + 1)) if m is None else m
    s = int(rng.integers(2, 5)) if nstrips is None else nstrips
    if splits is None:
        splits = [int(rng.integers(1, 3)) for _ in range(s)]
    p = k = m
    P = np.linalg.qr(rng.standard_normal((n, m)))[0]
    d = rng.standard_normal(m)
    d /= np.linalg.norm(d)
    # strip j of the abstraction: b[j] <= d^T x_2 <= b[j+1] (b[0] = -inf,
    # b[s] = +inf); concrete cuts inside each strip
    b = np.sort(rng.uniform(-1.0, 1.0, s - 1))
    F = [rng.standard_normal((m, m)) - 1.0 * np.eye(m) for _ in range(s)]
    H = [np.eye(m) for _ in range(s)]
    lo = np.concatenate([[-np.inf], b])
    hi = np.concatenate([b, [np.inf]])

    def strip(a, c, row):
        E, f = [], []
        if np.isfinite(a):
            E.append(row)
            f.append(a)
        if np.isfinite(c):
            E.append(-row)
            f.append(-c)
        return np.array(E), np.array(f)

    abs_modes, abs_regions = [], []
    for j in range(s):
        abs_modes.append(ct.ss(F[j], np.eye(m), H[j], 0))
        abs_regions.append(cp.Polyhedron(*strip(lo[j], hi[j], d)))

    row1 = d @ P.T           # d^T pinv(P) x_1 with pinv(P) = P^T
    modes, regions, pairs, Qs = [], [], [], []
    for j in range(s):
        cuts = [lo[j], hi[j]]
        if splits[j] == 2:
            a = lo[j] if np.isfinite(lo[j]) else hi[j] - 1.0
            c = hi[j] if np.isfinite(hi[j]) else lo[j] + 1.0
            if not (np.isfinite(a) and np.isfinite(c)):
                a, c = -0.5, 0.5
            cuts = [lo[j], float(rng.uniform(a + 0.2 * (c - a),
                                             c - 0.2 * (c - a))), hi[j]]
        for q in range(len(cuts) - 1):
            B = rng.standard_normal((n, p))
            Q = rng.standard_normal((p, m))
            A0 = rng.standard_normal((n, n)) - 1.5 * np.eye(n)
            A = A0 + (P @ F[j] - B @ Q - A0 @ P) @ P.T
            C0 = rng.standard_normal((k, n))
            C = C0 + (H[j] - C0 @ P) @ P.T
            modes.append(ct.ss(A, B, C, 0))
            regions.append(cp.Polyhedron(*strip(cuts[q], cuts[q + 1], row1)))
            pairs.append((len(modes) - 1, j))
            Qs.append(Q)
    concrete = cp.PWASystem(modes, regions,
                            disturbance_bound=disturbance_bound)
    abstraction = cp.PWASystem(abs_modes, abs_regions)
    return dict(concrete=concrete, abstraction=abstraction, P=P, Q=Qs,
                pairs=pairs, n=n, m=m)


def matching_residuals(concrete, abstraction, P, pairs):
    """Independent residuals of the matching equations for each pair.

    Returns ``{(i, j): (out, dyn)}`` with ``out = ||C_i P - H_j||_F`` and
    ``dyn = min_Q ||A_i P + B_i Q - P F_j||_F`` (Q by numpy lstsq), both
    divided by ``max(1, ||A_i|| ||P||, ||P|| ||F_j||, ||H_j||)``.
    """
    out = {}
    for i, j in pairs:
        A, B, C = (np.asarray(M, float) for M in (
            concrete.modes[i].A, concrete.modes[i].B, concrete.modes[i].C))
        F = np.asarray(abstraction.modes[j].A, float)
        H = np.asarray(abstraction.modes[j].C, float)
        rhs = P @ F - A @ P
        Q = np.linalg.lstsq(B, rhs, rcond=None)[0]
        scale = max(1.0, np.linalg.norm(A, 2) * np.linalg.norm(P),
                    np.linalg.norm(P) * np.linalg.norm(F, 2),
                    np.linalg.norm(H))
        out[(i, j)] = (np.linalg.norm(C @ P - H) / scale,
                       np.linalg.norm(A @ P + B @ Q - P @ F) / scale)
    return out
