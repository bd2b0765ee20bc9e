"""The exact tube of `reach_bound` along the nominal pairs: output
directions, pair fields, entry sets, the nominal run on the grid and the
Toeplitz sweep of a stretch of constant dynamics (an extension beyond the
paper; docs page "Reachable tubes", Lemmas R1-R5).

All supports are vectorised over the directions; within a stretch of
constant dynamics on a uniform grid the supports of every node come from
one backward sweep (a Toeplitz sum).
"""

import math

import numpy as np
from scipy.linalg import expm

from ..errors import ReachError
from ..relation.pairs import pair_region

# The helpers below without an underscore are used by the other reach_*
# modules; only covering_directions is public API.
__all__ = ["covering_directions"]

#: Relative tolerance under which two pairs' matrices count as equal (the
#: pairs of the paper cases agree to the last bit; documented on the page).
_SAME_RTOL = 1e-12
#: Strictness of the separation tests (relative to the row's scale).
STRICT = 1e-9


# ---------------------------------------------------------------------------
# directions
# ---------------------------------------------------------------------------
def covering_directions(k, n_dirs=64):
    """Unit directions of R^k and a factor ``c`` such that every compact
    set K satisfies ``max_{x in K} ||x|| <= max_l h_K(zeta_l) / c`` (an
    extension beyond the paper; docs page "Reachable tubes", Lemma R2).

    k = 1: ``{+1, -1}``, c = 1.  k = 2: ``n_dirs`` equally spaced angles,
    c = cos(pi / n_dirs).  k >= 3: the points of a g-grid on the faces of
    the cube [-1, 1]^k, normalised, with c = sqrt(1 - (k - 1) / g^2) and g
    the largest grid with at most ``n_dirs`` points (at least
    ``floor(sqrt(k - 1)) + 1``).

    Parameters
    ----------
    k : int
        Dimension (the number of outputs).
    n_dirs : int
        Number of directions wanted (k = 2) or an upper limit (k >= 3).

    Returns
    -------
    Z : ndarray (D, k)
        Unit rows.
    c : float
        The covering factor, 0 < c <= 1.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.reach import covering_directions
    >>> Z, c = covering_directions(2, 64)
    >>> Z.shape, round(c, 6)
    ((64, 2), 0.998795)
    >>> Z3, c3 = covering_directions(3, 200)
    >>> bool(np.allclose(np.linalg.norm(Z3, axis=1), 1)), 0 < c3 < 1
    (True, True)
    """
    k = int(k)
    n_dirs = int(n_dirs)
    if k < 1:
        raise ReachError(f"covering_directions: k must be >= 1, got {k}.")
    if k == 1:
        return np.array([[1.0], [-1.0]]), 1.0
    if k == 2:
        if n_dirs < 3:
            raise ReachError(f"n_dirs must be >= 3 for 2 outputs, got "
                             f"{n_dirs}.")
        a = 2.0 * np.pi * np.arange(n_dirs) / n_dirs
        return np.column_stack([np.cos(a), np.sin(a)]), math.cos(
            math.pi / n_dirs)
    gmin = int(math.floor(math.sqrt(k - 1))) + 1
    g = gmin
    while 2 * k * (g + 2) ** (k - 1) <= n_dirs:
        g += 1
    ticks = np.linspace(-1.0, 1.0, g + 1)
    rows = []
    grids = np.meshgrid(*([ticks] * (k - 1)), indexing="ij")
    free = np.column_stack([G.reshape(-1) for G in grids])
    for i in range(k):
        for s in (1.0, -1.0):
            pts = np.insert(free, i, s, axis=1)
            rows.append(pts)
    Z = np.unique(np.vstack(rows), axis=0)
    Z = Z / np.linalg.norm(Z, axis=1, keepdims=True)
    return Z, math.sqrt(1.0 - (k - 1) / g ** 2)




# ---------------------------------------------------------------------------
# pair data
# ---------------------------------------------------------------------------
class _Pair:
    """Affine closed-loop field of one pair in z = [x_1; x_2] (the same
    matrices as the closed loop of `ApproximateSimulation.simulate`)."""

    def __init__(self, asim, p):
        i, j = p
        con = asim.concrete
        K, L, R, Q = asim.interface.gains(p)
        A, B = np.asarray(con.As[i], float), np.asarray(con.Bs[i], float)
        F = np.asarray(asim.abstraction_modes.As[j], float)
        G = np.asarray(asim.abstraction_modes.Bs[j], float)
        self.pair = p
        self.A11 = A + B @ K
        self.A12 = B @ (Q + R @ L - K @ asim.P)
        self.B1u = B @ R
        self.off = np.asarray(asim.residual_offsets[i], float)
        self.A22 = F + G @ L
        self.G = G
        self.C = np.asarray(con.Cs[i], float)
        self.H = np.asarray(asim.abstraction_modes.Cs[j], float)
        J = asim.joint(i, j)
        # ||offset + w|| <= c_bound, and w = 0 in the nominal run: the
        # deviation input w lies in a ball of radius c_bound + ||offset||
        self.cbar = float(J.c_bound) + float(np.linalg.norm(self.off))
        reg = pair_region(asim.concrete_modes, asim.abstraction_modes, asim.P, p,
                          switching=asim.abstraction_switching)
        n = self.A11.shape[0]
        self.E1 = np.asarray(reg.E, float)[:, :n]
        self.E2 = np.asarray(reg.E, float)[:, n:]
        self.f = np.asarray(reg.f, float)

    def key(self):
        return (self.A11, self.A12, self.B1u, self.off, self.A22, self.G,
                self.C, self.H, np.array([self.cbar]))

    def x2_key(self):
        return (self.A22, self.G, self.C, self.H)


def same_matrices(xs, ys):
    return all(X.shape == Y.shape and np.max(np.abs(X - Y), initial=0.0)
               <= _SAME_RTOL * max(1.0, np.max(np.abs(Y), initial=0.0))
               for X, Y in zip(xs, ys))


def _classes(pairs):
    """Class id of each pair: pairs with equal (A'_p, B1_p, B2_p, offset,
    C, H, cbar) share one."""
    reps, cls = [], []
    for P in pairs:
        for c, R in enumerate(reps):
            if same_matrices(P.key(), R.key()):
                cls.append(c)
                break
        else:
            reps.append(P)
            cls.append(len(reps) - 1)
    return cls, reps


class _Dyn:
    """exp(A h), A^2 and the norms the quadrature needs, for one A and h."""

    def __init__(self, A, h):
        self.A = A
        self.h = float(h)
        self.E = expm(A * h)
        self.A2 = A @ A
        nA = float(np.linalg.norm(A, 2))
        mu = float(np.max(np.linalg.eigvalsh(0.5 * (A + A.T))))
        self.kappa = math.exp(max(mu, 0.0) * h)         # sup ||e^{A s}||
        self.grow = math.exp(nA * h)                   # e^{||A|| h}
        self.nA = nA

    def r(self, nb0, nb1, na2):
        """cbar-free step support: int_0^h ||e^{A' s} b|| ds <= this
        (trapezoid of the norms plus the interpolation error, Lemma R1)."""
        h = self.h
        return h * 0.5 * (nb0 + nb1) + h ** 3 / 12.0 * self.kappa * na2


def column_norms(b):
    return np.sqrt(np.einsum("ij,ij->j", b, b))


# ---------------------------------------------------------------------------
# the entry sets
# ---------------------------------------------------------------------------
class EntrySet:
    """A set of deviations delta = x_1 - x_1,nominal: a point, an
    ellipsoid {Q^½ u : ||u|| <= 1}, or a box c + [-r, r]."""

    def __init__(self, kind, Q=None, c=None, r=None):
        self.kind, self.Q, self.c, self.r = kind, Q, c, r

    def support(self, b):
        if self.kind == "point":
            return np.zeros(b.shape[1])
        if self.kind == "ellipsoid":
            return np.sqrt(np.clip(np.einsum("ij,ik,kj->j", b, self.Q, b),
                                   0.0, None))
        return self.c @ b + self.r @ np.abs(b)


def initial_entry(initial_set, n):
    if initial_set is None:
        return EntrySet("point")
    try:
        kind, data = initial_set
    except (TypeError, ValueError):
        raise ReachError(
            "initial_set must be None, ('box', radii) or ('ellipsoid', Q) "
            f"(Q the shape matrix of {{x1_0 + Q^½ u : ||u|| <= 1}}), got "
            f"{initial_set!r}.") from None
    data = np.asarray(data, dtype=float)
    if kind == "box":
        r = data.reshape(-1)
        if r.shape != (n,) or np.any(r < 0) or not np.all(np.isfinite(r)):
            raise ReachError(f"initial_set: box radii must be {n} finite "
                             f"numbers >= 0, got {data!r}.")
        return EntrySet("box", c=np.zeros(n), r=r)
    if kind == "ellipsoid":
        Q = data
        if Q.shape != (n, n) or not np.all(np.isfinite(Q)) or \
                not np.allclose(Q, Q.T) or \
                np.min(np.linalg.eigvalsh(0.5 * (Q + Q.T))) < 0:
            raise ReachError(f"initial_set: the ellipsoid's Q must be a "
                             f"symmetric PSD ({n}, {n}) matrix.")
        return EntrySet("ellipsoid", Q=0.5 * (Q + Q.T))
    raise ReachError(f"initial_set kind must be 'box' or 'ellipsoid', got "
                     f"{kind!r}.")


def box_from(hp, hm):
    """Box {-h(-e_i) <= delta_i <= h(e_i)} from coordinate supports."""
    return 0.5 * (hp - hm), np.maximum(0.5 * (hp + hm), 0.0)


# ---------------------------------------------------------------------------
# the engine
# ---------------------------------------------------------------------------
class ReachRun:
    """Nominal run on the grid and everything the sweeps share."""

    def __init__(self, asim, resp, grid, n_dirs):
        self.asim = asim
        self.resp = resp
        self.grid = grid
        self.K = grid.size - 1
        self.h = (grid[-1] - grid[0]) / self.K
        n, m = asim.concrete.nstates, asim.P.shape[1]
        self.n, self.m = n, m
        self.pairs = [_Pair(asim, p) for p in asim.pairs]
        self.index = {p: k for k, p in enumerate(asim.pairs)}
        self.cls, self.reps = _classes(self.pairs)
        t = np.asarray(resp.time, float)
        idx = np.searchsorted(t, grid, side="right") - 1
        idx = np.clip(idx, 0, t.size - 1)
        self.x1 = resp.x1[:, idx]
        self.x2 = resp.x2[:, idx]
        self.u = np.asarray(resp.inputs, float).reshape(-1, t.size)[:, idx]
        self.e0 = resp.error[:, idx]
        self.pnode = np.array([self.index[tuple(p)]
                               for p in resp.active_pairs[idx]])
        self.cnode = np.array([self.cls[p] for p in self.pnode])
        # derivatives of the nominal state and error at the nodes
        dx1 = np.empty_like(self.x1)
        dx2 = np.empty_like(self.x2)
        de = np.empty_like(self.e0)
        for k in range(self.K + 1):
            P = self.pairs[self.pnode[k]]
            dx1[:, k] = (P.A11 @ self.x1[:, k] + P.A12 @ self.x2[:, k]
                         + P.B1u @ self.u[:, k] + P.off)
            dx2[:, k] = P.A22 @ self.x2[:, k] + P.G @ self.u[:, k]
            de[:, k] = P.C @ dx1[:, k] - P.H @ dx2[:, k]
        self.dx1, self.dx2, self.de = dx1, dx2, de
        # nominal switches inside the steps: (step, time, pair after)
        self.sub = {}
        for sw in resp.switches:
            ts = float(sw.time)
            k = int(np.floor((ts - grid[0]) / self.h))
            if 0 <= k < self.K and grid[k] < ts < grid[k + 1]:
                self.sub.setdefault(k, []).append(
                    (ts, self.index[tuple(resp.pairs[sw.to_mode])]))
        self.sliding = np.zeros(self.K, bool)
        for iv in resp.sliding_intervals:
            a, b = float(iv[0]), float(iv[1])
            ka = max(int(np.floor((a - grid[0]) / self.h)), 0)
            kb = min(int(np.ceil((b - grid[0]) / self.h)), self.K)
            self.sliding[ka:kb] = True
        # directions
        k_out = self.e0.shape[0]
        self.Z, self.cos = covering_directions(k_out, n_dirs)
        rows = []
        for P in self.pairs:
            for r in P.E1:
                if np.any(r != 0) and not any(np.array_equal(r, q)
                                              for q in rows):
                    rows.append(r)
        self.facets = np.array(rows).reshape(-1, n)
        for P in self.pairs:
            P.rows = []
            for e1, e2, f in zip(P.E1, P.E2, P.f):
                j = -1
                if np.any(e1 != 0):
                    j = int(np.flatnonzero(np.all(self.facets == e1,
                                                  axis=1))[0])
                P.rows.append((j, e2, float(f)))
        self.cls_arr = np.array(self.cls)
        self.dyn = {}

    def dyn_of(self, c, h=None):
        h = self.h if h is None else float(h)
        key = (c, round(h / self.h, 12))
        D = self.dyn.get(key)
        if D is None:
            D = _Dyn(self.reps[c].A11, h)
            self.dyn[key] = D
        return D

    # -- the direction set of one reference class -------------------------
    def directions(self, classes):
        """Columns: outputs C' zeta, derivatives A_c' C' zeta per class c,
        +e_i, -e_i, facet rows, +-A_c' facet rows per class c."""
        n = self.n
        C = self.reps[classes[0]].C
        out = C.T @ self.Z.T
        blocks = [out]
        self.sl = {"out": slice(0, out.shape[1])}
        pos = out.shape[1]
        for c in classes:
            A = self.reps[c].A11
            blocks.append(A.T @ out)
            self.sl[("der", c)] = slice(pos, pos + out.shape[1])
            pos += out.shape[1]
        I = np.eye(n)
        blocks += [I, -I]
        self.sl["e+"] = slice(pos, pos + n)
        self.sl["e-"] = slice(pos + n, pos + 2 * n)
        pos += 2 * n
        F = self.facets.T
        blocks.append(F)
        self.sl["fac"] = slice(pos, pos + F.shape[1])
        pos += F.shape[1]
        for c in classes:
            AF = self.reps[c].A11.T @ F
            blocks += [AF, -AF]
            self.sl[("facA", c)] = slice(pos, pos + F.shape[1])
            self.sl[("facA-", c)] = slice(pos + F.shape[1],
                                          pos + 2 * F.shape[1])
            pos += 2 * F.shape[1]
        return np.hstack(blocks)


def node_values(run, k, H, c, sl):
    """Bound at node k from its supports H (D,) for reference class c:
    (B, worst, X, rho, box c, box r, facet values)."""
    s = run.Z @ run.e0[:, k] + H[sl["out"]]
    w = int(np.argmax(s))
    B = max(float(s[w]), 0.0) / run.cos
    X = max(float(np.max(H[sl[("der", c)]])), 0.0) / run.cos
    hp, hm = H[sl["e+"]], H[sl["e-"]]
    rho = float(np.linalg.norm(np.maximum(np.maximum(hp, hm), 0.0)))
    bc, br = box_from(hp, hm)
    return B, w, X, rho, bc, br


def reach_matrix(run, sup, ks):
    """Which pairs no facet row separates from the tube on the steps ks:
    ``sup[l, r]`` bounds E1_r x_1 on step ks[l] (without the x_2 part);
    returns bool (len(ks), npairs) (Lemma R4)."""
    ks = np.asarray(ks, dtype=int)
    x2a, x2b = run.x2[:, ks], run.x2[:, ks + 1]
    v2 = run.h * 2.0 * np.maximum(np.linalg.norm(run.dx2[:, ks], axis=0),
                                  np.linalg.norm(run.dx2[:, ks + 1], axis=0))
    out = np.ones((ks.size, len(run.pairs)), bool)
    for q, P in enumerate(run.pairs):
        sep = np.zeros(ks.size, bool)
        for j, e2, f in P.rows:
            x2p = np.maximum(e2 @ x2a, e2 @ x2b) + np.linalg.norm(e2) * v2
            val = (sup[:, j] if j >= 0 else 0.0) + x2p
            sep |= val < f - STRICT * max(1.0, abs(f))
        out[:, q] = ~sep
    return out


def exact_stretch(run, k0, entry, out):
    """Exact tube from node k0 with class c = class(nominal at k0) and the
    entry set; fills ``out`` up to the first step where another class is
    reachable and returns that step (K if none)."""
    c = int(run.cnode[k0])
    cls = [c]
    dirs = run.directions(cls)
    sl = dict(run.sl)
    D = run.dyn_of(c)
    cbar = run.reps[c].cbar
    L = run.K - k0
    Hs = np.empty((L + 1, dirs.shape[1]))
    b = dirs.copy()
    nb = column_norms(b)
    acc = np.zeros(dirs.shape[1])
    ET, A2T = D.E.T, D.A2.T
    Hs[0] = entry.support(b)
    for j in range(L):
        b1 = ET @ b
        nb1 = column_norms(b1)
        acc += cbar * D.r(nb, nb1, column_norms(A2T @ b))
        Hs[j + 1] = acc + entry.support(b1)
        b, nb = b1, nb1
    C = run.reps[c].C
    nC = float(np.linalg.norm(C, 2))
    nCA = float(np.linalg.norm(C @ run.reps[c].A11, 2))
    ks = np.arange(k0, k0 + L + 1)
    S = Hs[:, sl["out"]] + (run.Z @ run.e0[:, ks]).T
    worst = np.argmax(S, axis=1)
    B = np.maximum(S[np.arange(S.shape[0]), worst], 0.0) / run.cos
    X = np.maximum(np.max(Hs[:, sl[("der", c)]], axis=1), 0.0) / run.cos
    hp, hm = Hs[:, sl["e+"]], Hs[:, sl["e-"]]
    rho = np.linalg.norm(np.maximum(np.maximum(hp, hm), 0.0), axis=1)
    # facet rows over each step (Lemma R4)
    F = run.facets
    vals = (F @ run.x1[:, ks]).T + Hs[:, sl["fac"]]
    dF = (F @ run.dx1[:, ks]).T
    nom = np.maximum(np.abs(dF[:-1]), np.abs(dF[1:])) + np.abs(dF[1:] - dF[:-1])
    hA = np.maximum(np.maximum(Hs[:-1, sl[("facA", c)]],
                               Hs[:-1, sl[("facA-", c)]]), 0.0)
    var = (D.grow - 1.0) * rho[:-1] + cbar * D.h * D.grow
    nF = np.linalg.norm(F, axis=1)
    nAF = np.linalg.norm(F @ run.reps[c].A11, axis=1)
    G = nom + hA + var[:, None] * nAF[None, :] + cbar * nF[None, :]
    sup = 0.5 * (vals[:-1] + vals[1:] + D.h * G)
    R = reach_matrix(run, sup, ks[:-1])
    other = R & (run.cls_arr[None, :] != c)
    bad = np.flatnonzero(np.any(other, axis=1))
    nst = int(bad[0]) if bad.size else L
    kend = k0 + nst
    de = np.linalg.norm(run.de[:, ks], axis=0)
    dde = np.linalg.norm(np.diff(run.de[:, ks], axis=1), axis=0)
    Gs = (np.maximum(de[:-1], de[1:]) + dde + X[:-1] + nCA * var + nC * cbar)
    step = 0.5 * (B[:-1] + B[1:] + D.h * Gs)
    out["tube"][k0:kend] = step[:nst]
    out["node"][k0:kend + 1] = B[:nst + 1]
    out["worst"][k0:kend + 1] = worst[:nst + 1]
    out["support"][k0:kend + 1] = True
    out["sound"][k0:kend] = True
    # the pairs a run can be in on each step (Lemma R4; R5 makes it
    # sound): the trajectory covers use them
    out["reach"][k0:kend] &= R[:nst]
    bc, br = box_from(hp[nst], hm[nst])
    return kend, EntrySet("box", c=bc, r=br), Hs[nst], sl
