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
#: Every TEMPLATE_STRIDE-th output direction (and its derivative row) of
#: the tube enters the polytope's template.
TEMPLATE_STRIDE = 4
#: Relative margin for the rounding of the dual certificates.
_ROUND = 1e-12


class PolytopeSet:
    """{x : G x <= g} with candidate vertices V (n, nv) and a proven radius
    rho >= sup ||x|| over the set; `support` gives proven upper bounds."""

    def __init__(self, G, g, rho, V=None):
        self.G = np.asarray(G, float)
        self.g = np.asarray(g, float)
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
    sel = np.concatenate([np.arange(dirs.shape[1])[sl["out"]][::TEMPLATE_STRIDE]]
                         + [np.arange(dirs.shape[1])[sl[key]][::TEMPLATE_STRIDE]
                            for key in sl if isinstance(key, tuple)
                            and key[0] == "der"]
                         + [np.arange(dirs.shape[1])[sl[key]]
                            for key in sl if key in ("e+", "e-", "fac")
                            or (isinstance(key, tuple)
                                and key[0] in ("facA", "facA-"))])
    D, keep = _template(dirs[:, sel])
    keep = sel[keep]
    H = (H0 / column_norms(dirs))[keep]
    D0 = D
    hb = np.concatenate([H0[sl["e+"]], H0[sl["e-"]]])
    Zc = nom.C.T @ run.Z.T
    nC = float(np.linalg.norm(nom.C, 2))
    box_r = np.maximum(hb[:n], hb[n:])
    rho = float(np.linalg.norm(np.maximum(box_r, 0.0)))
    Pset = PolytopeSet(np.vstack([D.T, Bx.T]), np.concatenate([H, hb]), rho)
    B_prev = _node_bound(run, kw, Pset, Zc)
    calm = 0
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
        R = _reachable(run, k, Pset, S_all, xd, x2d)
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
            eps = 0.0
        else:
            vals = np.full(Dall.shape[1], -np.inf)
            done_c = False
            for q in R:
                F = flow(q)
                if run.cls[q] == c and smooth:
                    # the nominal class: the whole set (a superset of its
                    # pieces), once
                    if done_c:
                        continue
                    done_c = True
                    piece = Pset
                else:
                    piece = _piece(run, k, Pset, q, S, xd, x2d)
                v = (piece.support(F.E.T @ Dall) + (F.M @ g0[q]) @ Dall
                     + F.kappa * h * Gh[q] + cb * F.w_support(Dall))
                vals = np.maximum(vals, v)
            Ghm = max(Gh[q] for q in R)
            eps = h * h * L * S + 2.0 * h * Ghm
        vals = vals + eps
        if not np.all(np.isfinite(vals)):
            print("DBG", k, R, single, np.flatnonzero(~np.isfinite(vals))[:5], rho, Pset.V.shape)
            return k, None
        Dn_cnt = Dn.shape[1]
        import os
        if os.environ.get("ZDBG") and k - kw < 12:
            print("DBG", k, R, single, "eps", eps, "rho", rho, "V", Pset.V.shape,
                  "S", S, "maxH", float(np.max(vals)), "g0", [float(np.linalg.norm(g0[q])) for q in R], [Gh[q] for q in R])
        H, hb = vals[:Dn_cnt], vals[Dn_cnt:]
        D = Dn
        box_r = np.maximum(np.maximum(hb[:n], hb[n:]), 0.0)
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


def _cell_rows(run, k, q, S, xd, x2d):
    """Rows (a, b) with a' delta_0 >= b for every delta_0 from which a run
    can be in pair q's cell during step k (the cell widened by the step's
    motion), and whether a row without x_1 part already separates it."""
    P = run.pairs[q]
    h = run.h
    rows = []
    for e1, e2, f in zip(P.E1, P.E2, P.f):
        b = (f - e1 @ run.x1[:, k] - e2 @ run.x2[:, k]
             - np.linalg.norm(e1) * h * (S + xd)
             - np.linalg.norm(e2) * h * x2d)
        if not np.any(e1):
            if b > 0:
                return None
            continue
        rows.append((e1, b))
    return rows


def _reachable(run, k, Pset, S, xd, x2d):
    """Pairs whose widened cell no single row separates from the set."""
    R = []
    for q in range(len(run.pairs)):
        rows = _cell_rows(run, k, q, S, xd, x2d)
        if rows is None:
            continue
        if rows:
            A = np.array([a for a, _ in rows]).T
            hb = Pset.support(A)
            if np.any(hb < np.array([b for _, b in rows])):
                continue
        R.append(q)
    return R


def _piece(run, k, Pset, q, S, xd, x2d):
    """The set cut by pair q's widened cell (a PolytopeSet, same radius)."""
    rows = _cell_rows(run, k, q, S, xd, x2d)
    if not rows:
        return Pset
    A = np.array([a for a, _ in rows])
    b = np.array([bb for _, bb in rows])
    hb = Pset.support(-A.T)
    if np.all(hb <= -b):
        return Pset                      # the whole set is in the cell
    G = np.vstack([Pset.G, -A])
    g = np.concatenate([Pset.g, -b])
    return PolytopeSet(G, g, Pset.rho)
