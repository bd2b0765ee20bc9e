"""The polytope cover of `reach_bound`'s windows: a template-polytope
enclosure of the concrete deviation set, propagated through the window with
guard splitting (Lemma R9 of the docs page "Reachable tubes"; an extension
beyond the paper, in the style of Le Guernic and Girard's support functions
with the guard intersection of CORA).

The enclosure of delta = x_1 - x_1,nominal at a node is the H-polytope
``{x : D' x <= H}``.  On each step it is cut by every reachable pair's cell
(widened by the step's motion), each piece is mapped by that pair's exact
flow, and the union is re-enclosed by its supports in the next template
directions (the convex hull in those directions).  Supports of a piece are
upper bounds proven by weak LP duality: the vertices from Qhull only choose
the multipliers, so a wrong or missing vertex costs tightness, never
soundness.
"""

import math

import numpy as np
from scipy.linalg import expm
from scipy.optimize import linprog
from scipy.spatial import HalfspaceIntersection

from .reach_tube import column_norms, same_matrices

# Internal to reach_bound: the names without an underscore are used by
# ctrl_pwa.hierarchy.reach; none is public API.
__all__ = []

#: Steps with only the nominal pair's dynamics reachable after which the
#: polytope cover hands back to the exact tube (fewer re-entries).
EXIT_STEPS = 20
#: Template reset period in steps: the moving directions Phi^-T D are
#: replaced by the entry's directions (a re-wrap) this often.
RESET_STEPS = 40
#: The cover gives up once the enclosure's radius has grown this much
#: since the window's entry (measured on Case 2: it then only grows).
GROWTH = 10.0
#: Every TEMPLATE_STRIDE-th output direction (and its derivative row) of
#: the tube enters the polytope's template.
TEMPLATE_STRIDE = 4
#: Relative margin for the rounding of the dual certificates.
_ROUND = 1e-12


class PolytopeSet:
    """{x : G x <= g} with candidate vertices V (n, nv) and a proven radius
    rho >= sup ||x|| over the set; `support` gives proven upper bounds."""

    def __init__(self, G, g, rho, V=None):
        G = np.asarray(G, float)
        g = np.asarray(g, float)
        # one row per normal (the smallest bound): repeated rows would make
        # the dual systems of `certified_support` singular
        nr = np.linalg.norm(G, axis=1)
        Gu = G / nr[:, None]
        _, inv = np.unique(np.round(Gu, 10), axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        first = np.unique(inv, return_index=True)[1]
        # a row within rounding of its group's first row a_0 keeps its set
        # inside {a_0' x <= g_i + ||a_i - a_0|| rho}
        gu = g / nr + np.linalg.norm(Gu - Gu[first][inv], axis=1) * rho
        best = np.full(inv.max() + 1, np.inf)
        np.minimum.at(best, inv, gu)
        self.G = Gu[first]
        self.g = best
        self.rho = float(rho)
        self.kind = "polytope"
        self.V = vertices(self.G, self.g) if V is None else V

    def support(self, b):
        """Upper bounds on max b_j' x over the set (columns b_j)."""
        return certified_support(self.G, self.g, self.V, b, self.rho)


def certified_support(G, g, V, b, rho):
    """Proven upper bounds on max_{G x <= g} b_j' x for the columns of b.

    For each b_j the candidate vertex (the best column of V) names the n
    rows of smallest slack; y solves G_A' y = b_j, y+ = max(y, 0) and
    r = b_j - G_A' y+.  Every x of the set (||x|| <= rho) gives
    b_j' x = y+' G_A x + r' x <= y+' g_A + rho ||r|| (weak duality), plus a
    rounding margin.  Lemma R9 (d)."""
    b = np.asarray(b, float)
    n, N = b.shape
    if V is None or V.size == 0:
        return rho * column_norms(b) * (1 + _ROUND)
    jstar = np.argmax(b.T @ V, axis=1)                       # (N,)
    X = V[:, jstar]                                          # (n, N)
    slack = g[:, None] - G @ X                               # (rows, N)
    m = min(n, G.shape[0])
    idx = np.argpartition(slack, m - 1, axis=0)[:m].T        # (N, m)
    GA = G[idx]                                              # (N, m, n)
    y = np.einsum("jmn,jn->jm", np.linalg.pinv(np.transpose(GA, (0, 2, 1))),
                  b.T)
    y = np.maximum(y, 0.0)
    r = b.T - np.einsum("jmn,jm->jn", GA, y)
    gA = g[idx]
    val = np.einsum("jm,jm->j", y, gA) + rho * np.linalg.norm(r, axis=1)
    scale = (np.einsum("jm,jm->j", y, np.abs(gA))
             + rho * np.linalg.norm(b.T, axis=1))
    return val + _ROUND * scale + 1e-300


def interior_point(G, g):
    """A point with G x < g (Chebyshev centre by LP; the LP only proposes,
    the point is checked) or None."""
    nr = np.linalg.norm(G, axis=1)
    n = G.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0
    res = linprog(c, A_ub=np.hstack([G, nr[:, None]]), b_ub=g,
                  bounds=[(None, None)] * n + [(0, None)], method="highs")
    if res.x is None:
        return None
    x = res.x[:n]
    if np.all(G @ x < g - 1e-9 * np.maximum(1.0, np.abs(g))):
        return x
    return None


def vertices(G, g, x0=None):
    """Candidate vertices (n, nv) of {G x <= g} by Qhull, or an empty
    array when it fails (then `certified_support` falls back to rho)."""
    n = G.shape[1]
    if x0 is None or not np.all(G @ x0 < g - 1e-9 * np.maximum(1.0,
                                                               np.abs(g))):
        x0 = interior_point(G, g)
    if x0 is None:
        return np.zeros((n, 0))
    try:
        hs = HalfspaceIntersection(np.hstack([G, -g[:, None]]), x0)
    except Exception:                    # QhullError: degenerate set
        return np.zeros((n, 0))
    V = hs.intersections.T
    return V[:, np.all(np.isfinite(V), axis=0)]


class _Flow:
    """exp(A h), int_0^h exp(A s) ds and the norms of one pair's A."""

    def __init__(self, A, h):
        n = A.shape[0]
        Z = np.zeros((2 * n, 2 * n))
        Z[:n, :n], Z[:n, n:] = A, np.eye(n)
        E = expm(Z * h)
        self.E, self.M = E[:n, :n], E[:n, n:]
        self.A2 = A @ A
        self.nA = float(np.linalg.norm(A, 2))
        mu = float(np.max(np.linalg.eigvalsh(0.5 * (A + A.T))))
        self.kappa = math.exp(max(mu, 0.0) * h)
        self.h = h

    def w_support(self, d):
        """cbar-free support of {int_0^h e^{A(h-s)} w ds : ||w|| <= 1}:
        the trapezoid of ||e^{A' s} d|| plus its error (Lemma R1)."""
        h = self.h
        return (0.5 * h * (column_norms(d) + column_norms(self.E.T @ d))
                + h ** 3 / 12.0 * self.kappa * column_norms(self.A2.T @ d))


def _template(dirs):
    """Unit columns of dirs without zero or repeated ones, and their
    indices in dirs."""
    nb = column_norms(dirs)
    nz = np.flatnonzero(nb > 1e-12)
    D = dirs[:, nz] / nb[nz]
    _, keep = np.unique(np.round(D, 12), axis=1, return_index=True)
    keep = nz[np.sort(keep)]
    return dirs[:, keep] / nb[keep], keep


def polytope_window(run, kw, dirs, sl, H0, out, max_steps):
    """The polytope cover from node kw (the tube's exact supports H0 in the
    columns of dirs there).  Writes ``out["polytope"]`` (fmin with what is
    there) and the node bounds; returns (exit node, entry set there) or
    (node where it stopped, None).  Lemma R9."""
    n, h = run.n, run.h
    I = np.eye(n)
    Bx = np.hstack([I, -I])
    nom = run.pairs[run.pnode[kw]]
    x2key, outkey = nom.x2_key()[:2], nom.x2_key()[2:]
    ok_pairs = [q for q, P in enumerate(run.pairs)
                if same_matrices(P.x2_key()[:2], x2key)
                and same_matrices(P.x2_key()[2:], outkey)]
    flows = {}

    def flow(q):
        F = flows.get(q)
        if F is None:
            F = _Flow(run.pairs[q].A11, h)
            flows[q] = F
        return F

    # the entry set: the tube's supports in its directions, and the box
    idx = np.arange(dirs.shape[1])
    st = TEMPLATE_STRIDE
    sel = np.concatenate(
        [idx[sl["out"]][::st]]
        + [idx[sl[key]][::st] for key in sl
           if isinstance(key, tuple) and key[0] == "der"]
        + [idx[sl[key]] for key in sl
           if key in ("e+", "e-", "fac")
           or (isinstance(key, tuple) and key[0] in ("facA", "facA-"))])
    D, keep = _template(dirs[:, sel])
    keep = sel[keep]
    H = (H0 / column_norms(dirs))[keep]
    D0 = D
    # fixed rows: the box (the radius rho of (d)) and every output row
    # C' zeta (the node bound reads them without wrapping)
    no = column_norms(dirs[:, sl["out"]])
    Bx = np.hstack([Bx, dirs[:, sl["out"]] / no])
    hb = np.concatenate([H0[sl["e+"]], H0[sl["e-"]], H0[sl["out"]] / no])
    Zc = nom.C.T @ run.Z.T
    nC = float(np.linalg.norm(nom.C, 2))
    box_r = np.maximum(hb[:n], hb[n:2 * n])
    rho = float(np.linalg.norm(np.maximum(box_r, 0.0)))
    Pset = PolytopeSet(np.vstack([D.T, Bx.T]), np.concatenate([H, hb]), rho)
    B_prev = _node_bound(run, kw, Pset, Zc)
    rho0 = rho
    calm = 0
    anchor = None
    k = kw
    since = 0
    while k < run.K and k - kw < max_steps:
        if run.sliding[k]:
            return k, None
        subs = [q for _, q in run.sub.get(k, [])]
        noms = {int(run.pnode[k]), int(run.pnode[k + 1])} | set(subs)
        if any(q not in ok_pairs for q in noms):
            return k, None
        c = int(run.cnode[k])
        smooth = k not in run.sub
        # motion over the step, first over every candidate pair
        xd = (max(np.linalg.norm(run.dx1[:, k]), np.linalg.norm(
            run.dx1[:, k + 1])) + np.linalg.norm(run.dx1[:, k + 1]
                                                 - run.dx1[:, k]))
        x2d = (max(np.linalg.norm(run.dx2[:, k]), np.linalg.norm(
            run.dx2[:, k + 1])) + np.linalg.norm(run.dx2[:, k + 1]
                                                 - run.dx2[:, k]))
        du = np.linalg.norm(run.u[:, k + 1] - run.u[:, k])
        ddx = np.linalg.norm(run.dx1[:, k + 1] - run.dx1[:, k])
        g0, Gh = {}, {}
        for q in range(len(run.pairs)):
            P = run.pairs[q]
            if run.cls[q] == c and smooth:
                g0[q], Gh[q] = np.zeros(n), 0.0
                continue
            f0 = (P.A11 @ run.x1[:, k] + P.A12 @ run.x2[:, k]
                  + P.B1u @ run.u[:, k] + P.off)
            g0[q] = f0 - run.dx1[:, k]
            Gh[q] = (h * (np.linalg.norm(P.A11, 2) * xd
                          + np.linalg.norm(P.A12, 2) * x2d)
                     + np.linalg.norm(P.B1u, 2) * du + ddx)
        cb = max(run.pairs[q].cbar for q in ok_pairs)

        def motion(qs):
            # ||A_q delta|| over the set through its box in the rows of
            # A_q (proven supports), then the self-dependence of the step:
            # S = max_q (a_q + ||g_q|| + G_q + cbar) + L h S
            L = max(flow(q).nA for q in qs)
            a = max(_speed(run, Pset, q, cache) + np.linalg.norm(g0[q])
                    + Gh[q] for q in qs)
            return L, a + cb, (a + cb) / (1.0 - L * h)

        cache = {}
        L_all = max(flow(q).nA for q in ok_pairs)
        if L_all * h >= 0.5:
            return k, None
        _, _, S_all = motion(ok_pairs)
        R = _reachable(run, k, Pset, _mover(run, Pset, ok_pairs, g0, Gh,
                                            cb, S_all), xd, x2d)
        if any(q not in ok_pairs for q in R):
            return k, None
        L, _, S = motion(R)
        keep = np.zeros(len(run.pairs), bool)
        keep[R] = True
        out["reach"][k] &= keep
        classes = {run.cls[q] for q in R}
        single = classes == {c} and smooth
        # next template: the moving directions, or a reset
        since += 1
        E_c = flow(next(q for q in R if run.cls[q] == c)).E if \
            any(run.cls[q] == c for q in R) else flow(int(run.pnode[k])).E
        if since >= RESET_STEPS:
            Dn, since = D0, 0
        else:
            Dn = np.linalg.solve(E_c.T, D)
            Dn = Dn / column_norms(Dn)
        Dall = np.hstack([Dn, Bx])
        if single:
            F = flow(next(q for q in R if run.cls[q] == c))
            vals = Pset.support(F.E.T @ Dall)
            if since != 0:
                # Phi' Dn = D / ||Phi^-T D||: the supports are H scaled
                sc = column_norms(np.linalg.solve(E_c.T, D))
                vals[:Dn.shape[1]] = np.minimum(vals[:Dn.shape[1]], H / sc)
            vals = vals + cb * F.w_support(Dall)
            # the fixed rows lazily from the anchor (the set where the
            # nominal-class stretch began): h_anchor(Phi'^m f) + the
            # disturbance's sum, as the tube's sweep (no wrapping)
            if anchor is None or anchor[0] != c:
                anchor = [c, Pset, Bx.copy(), np.zeros(Bx.shape[1])]
            anchor[3] = anchor[3] + cb * F.w_support(anchor[2])
            anchor[2] = F.E.T @ anchor[2]
            nd = Dn.shape[1]
            vals[nd:] = np.minimum(vals[nd:], anchor[1].support(anchor[2])
                                   + anchor[3])
            eps = 0.0
        else:
            anchor = None
            Ghm = max(Gh[q] for q in R)
            eps = h * h * L * S + 2.0 * h * Ghm
            vals = np.full(Dall.shape[1], -np.inf)
            move = _mover(run, Pset, R, g0, Gh, cb, S)
            for X, (q,), mixed in _pieces(run, k, Pset, R, move, xd, x2d, c,
                                          smooth):
                F = flow(q)
                v = (X.support(F.E.T @ Dall) + (F.M @ g0[q]) @ Dall
                     + F.kappa * h * Gh[q] + cb * F.w_support(Dall)
                     + (eps if mixed else 0.0))
                vals = np.maximum(vals, v)
            eps = 0.0
        vals = vals + eps
        if not np.all(np.isfinite(vals)):
            return k, None
        Dn_cnt = Dn.shape[1]
        H, hb = vals[:Dn_cnt], vals[Dn_cnt:]
        D = Dn
        box_r = np.maximum(np.maximum(hb[:n], hb[n:2 * n]), 0.0)
        rho_new = float(np.linalg.norm(box_r))
        G_new = np.vstack([D.T, Bx.T])
        g_new = np.concatenate([H, hb])
        x0 = None
        if Pset.V.size:
            x0 = E_c @ np.mean(Pset.V, axis=1)
        Pset = PolytopeSet(G_new, g_new, rho_new,
                           V=vertices(G_new, g_new, x0))
        rho = rho_new
        B1 = _node_bound(run, k + 1, Pset, Zc)
        if rho > GROWTH * max(rho0, cb * h * (k + 1 - kw)):
            # the enclosure has blown up: it would only cost from here
            return k, None
        de = np.linalg.norm(run.de[:, k:k + 2], axis=0)
        Ge = (max(de) + float(np.linalg.norm(run.de[:, k + 1]
                                             - run.de[:, k])) + nC * S)
        val = 0.5 * (B_prev[0] + B1[0] + h * Ge)
        out["polytope"][k] = np.fmin(out["polytope"][k], val)
        _set_node(out, k + 1, B1)
        if k == kw:
            _set_node(out, k, B_prev)
        B_prev = B1
        k += 1
        calm = calm + 1 if single and all(run.cls[q] == int(run.cnode[k])
                                          for q in R) else 0
        if calm >= EXIT_STEPS:
            return k, Pset
    return k, None


def _speed(run, Pset, q, cache):
    """A proven bound on ||A_q delta|| over the set (its box in A_q's
    rows)."""
    v = cache.get(q)
    if v is None:
        A = run.pairs[q].A11
        hs = Pset.support(np.hstack([A.T, -A.T]))
        n = A.shape[0]
        v = float(np.linalg.norm(np.maximum(np.maximum(hs[:n], hs[n:]),
                                            0.0)))
        cache[q] = v
    return v


def _set_node(out, k, B):
    val, worst = B
    if out["support"][k]:
        if val < out["node"][k]:
            out["node"][k], out["worst"][k] = val, worst
    else:
        out["node"][k], out["worst"][k] = val, worst
        out["support"][k] = True


def _node_bound(run, k, Pset, Zc):
    """(max_l (zeta_l' e_0 + h(C' zeta_l)) / c, worst l) at node k."""
    s = run.Z @ run.e0[:, k] + Pset.support(Zc)
    w = int(np.argmax(s))
    return max(float(s[w]), 0.0) / run.cos, w


def _mover(run, Pset, qs, g0, Gh, cb, S):
    """A function a -> a bound on |a'(delta(s) - delta_k)| over the step
    for every run in the pairs qs: h max_q (|a' A_q delta_k| over the set
    (proven supports) + ||A_q' a|| h S + |a' g_q| + ||a|| (G_q + cbar));
    Lemma R9 (b)."""
    h = run.h

    def move(a):
        best = 0.0
        for q in qs:
            Aa = run.pairs[q].A11.T @ a
            hs = Pset.support(np.column_stack([Aa, -Aa]))
            na = float(np.linalg.norm(a))
            v = (max(float(hs[0]), float(hs[1]), 0.0)
                 + float(np.linalg.norm(Aa)) * h * S
                 + abs(float(a @ g0[q])) + na * (Gh[q] + cb))
            best = max(best, v)
        return h * best
    return move


def _cell_rows(run, k, q, move, xd, x2d):
    """Pair q's cell on step k in delta_0: rows (a, b, w) with
    a' delta_0 >= b for every delta_0 from which a run can be in the cell
    during the step (the cell widened by the motion w), and whether every
    row without x_1 part holds strictly over the whole step; None when such
    a row excludes the cell (Lemma R9 (b))."""
    P = run.pairs[q]
    h = run.h
    rows, sure = [], True
    for e1, e2, f in zip(P.E1, P.E2, P.f):
        w = ((move(e1) if np.any(e1) else 0.0)
             + np.linalg.norm(e1) * h * xd + np.linalg.norm(e2) * h * x2d)
        b = f - e1 @ run.x1[:, k] - e2 @ run.x2[:, k] - w
        if not np.any(e1):
            if b > 0:
                return None
            sure &= bool(b + 2.0 * w < -1e-9 * max(1.0, abs(f)))
            continue
        rows.append((e1, b, w))
    return rows, sure


def _reachable(run, k, Pset, move, xd, x2d):
    """Pairs whose widened cell no single row separates from the set."""
    R = []
    for q in range(len(run.pairs)):
        cr = _cell_rows(run, k, q, move, xd, x2d)
        if cr is None:
            continue
        if cr[0] and not _meets(Pset, cr[0]):
            continue
        R.append(q)
    return R


def _meets(Pset, rows):
    """False when one row a' x >= b is proven to miss the set."""
    A = np.array([r[0] for r in rows]).T
    return not np.any(Pset.support(A) < np.array([r[1] for r in rows]))


def _cut(Pset, rows):
    """The set cut by rows a' x >= b (a PolytopeSet of the same radius;
    the set itself when it is proven inside them), or None when a row is
    proven to miss it."""
    if not rows:
        return Pset
    if not _meets(Pset, rows):
        return None
    A = np.array([r[0] for r in rows])
    b = np.array([r[1] for r in rows])
    if np.all(Pset.support(-A.T) <= -b):
        return Pset
    G = np.vstack([Pset.G, -A])
    g = np.concatenate([Pset.g, -b])
    return PolytopeSet(G, g, Pset.rho)


def _pieces(run, k, Pset, R, move, xd, x2d, c, smooth):
    """The pieces of Lemma R9 (c): [(set, pairs, eps?)]: the whole set
    under the nominal class (exact for the runs that stay in it), each
    other pair's shrunk cell under its flow (exact), and each band along a
    row under every pair whose widened cell meets it (with the mixing
    margin)."""
    out = []
    cells = {q: _cell_rows(run, k, q, move, xd, x2d) for q in R}
    if smooth:
        qc = [q for q in R if run.cls[q] == c]
        if qc:
            out.append((Pset, [qc[0]], False))
    for q in R:
        rows, sure = cells[q]
        interior = sure and not (smooth and run.cls[q] == c)
        if interior:
            shr = [(a, b + 2.0 * w + 1e-9 * max(1.0, abs(b)), w)
                   for a, b, w in rows]
            X = _cut(Pset, shr)
            if X is not None:
                out.append((X, [q], False))
        bands = ([[(-a, -(b + 2.0 * w), w)] for a, b, w in rows] if sure
                 else [[]])
        for extra in bands:
            B = _cut(Pset, rows + extra)
            if B is None:
                continue
            ps = []
            for p in R:
                Bp = _cut(B, cells[p][0])
                if Bp is not None:
                    ps.append((Bp, p))
            for Bp, p in ps:
                out.append((Bp, [p], True))
    return out
