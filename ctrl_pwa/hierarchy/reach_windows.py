"""Covers of the windows of `reach_bound` where the tube reaches pairs
with other dynamics: the mismatch cover (Lemma R6) and the comparison
bound of D9 restarted from the tube (Lemma R7); an extension beyond the
paper, docs page "Reachable tubes".
"""

import math

import numpy as np

from ..certification import bounds as _bounds
from .reach_tube import (EntrySet, column_norms, node_values, reach_matrix,
                         same_matrices)

# Internal to reach_bound: the names without an underscore are used by
# ctrl_pwa.hierarchy.reach; none is public API.
__all__ = []

#: The mismatch cover is abandoned once it exceeds the trajectory cover by
#: this factor (it then only costs: measured, it diverges or stays above).
GIVE_UP = 1.0


def cube_vertices(n):
    """The 2^n vertices of [-1, 1]^n as columns (None for n > 12)."""
    if n <= 12:
        g = np.array(np.meshgrid(*([[-1.0, 1.0]] * n), indexing="ij"))
        return g.reshape(n, -1)
    return None



def clip_box(P, centre, r, margin):
    """The box centre + [-r, r] clipped by the cell's rows that bound one
    coordinate (E1 row = alpha e_i, no x_2 part), widened by margin; None
    when empty."""
    lo, hi = centre - r, centre + r
    for e1, e2, f in zip(P.E1, P.E2, P.f):
        nz = np.flatnonzero(e1)
        if nz.size != 1 or np.any(e2):
            continue
        i = int(nz[0])
        a = float(e1[i])
        if a > 0:
            lo[i] = max(lo[i], f / a - margin)
        else:
            hi[i] = min(hi[i], f / a + margin)
    if np.any(lo > hi):
        return None
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def _hv(entries, b, nb):
    """Support of {0} and the sets {dA x + dc : x in box} + ball(eps) in
    the directions b (columns); Lemma R6."""
    h = np.zeros(b.shape[1])
    for dA, wc, rr, eps in entries:
        h = np.maximum(h, wc @ b + rr @ np.abs(dA.T @ b) + eps * nb)
    return h


def cover_window(run, kw, entry, out, use_mismatch, tb, cert, max_steps):
    """Cover the window that starts at node kw; returns (exit node or K,
    entry box at the exit)."""
    n = run.n
    cls_all = sorted(set(run.cls))
    c0 = int(run.cnode[kw])
    dirs = run.directions([c0] + [c for c in cls_all if c != c0])
    sl = dict(run.sl)
    V = cube_vertices(n)
    subs = []                     # per step: [(Dyn, )], radius
    H = entry.support(dirs)
    vals = node_values(run, kw, H, c0, sl)
    out["node"][kw], out["worst"][kw] = vals[0], vals[1]
    out["support"][kw] = True
    # trajectory cover: S at the entry, sup over the box (x_2 nominal)
    beta = None
    if tb is not None:
        beta = entry_storage(run, cert, kw, vals[4], vals[5])
        sqm = float(tb.sqrt_m)
    mismatch_ok, reason = use_mismatch, ""
    k = kw
    reach_union = set()
    while k < run.K:
        Bk, wk, Xk, rk, bc, br = vals
        ref = [(run.grid[k], int(run.cnode[k]))]
        for ts, q in run.sub.get(k, []):
            ref.append((ts, run.cls[q]))
        ends = [t for t, _ in ref[1:]] + [run.grid[k + 1]]
        pieces = [(run.dyn_of(c, te - ts), c) for (ts, c), te in
                  zip(ref, ends)]
        D0 = run.dyn_of(pieces[0][1])
        # enclosure of the step: box at node k, widened by eta + nu
        nu = run.h * (float(np.max(np.linalg.norm(run.dx1[:, k:k + 2],
                                                  axis=0)))
                      + float(np.linalg.norm(run.dx1[:, k + 1]
                                             - run.dx1[:, k])))
        cmax = max(P.cbar for P in run.pairs)
        eta0 = (D0.grow - 1.0) * rk + run.h * D0.grow * cmax
        mu, R = 0.0, list(range(len(run.pairs)))
        if (use_mismatch and not mismatch_ok) or (not use_mismatch
                                                  and beta is not None):
            # only the trajectory cover is left, to the end (the tube along
            # the nominal pairs would be no bound here)
            reach_union |= _beta_tail(run, tb, cert, k, beta, out)
            k = run.K
            break
        for _ in range(len(run.pairs) + 1):
            eta = eta0 + run.h * D0.grow * mu
            marg = eta + nu
            F = run.facets
            sup = F @ (run.x1[:, k] + bc) + np.abs(F) @ br \
                + np.linalg.norm(F, axis=1) * marg
            R_new = list(np.flatnonzero(
                reach_matrix(run, sup[None, :], [k])[0]))
            if not mismatch_ok:
                break
            mu_new, Lmax = 0.0, 0.0
            vd = [[] for _ in pieces]
            for q in R_new:
                P = run.pairs[q]
                for pi, (_, c) in enumerate(pieces):
                    if run.cls[q] == c:
                        continue
                    Rp = run.reps[c]
                    dA = P.A11 - Rp.A11
                    Lq = float(np.linalg.norm(dA, 2))
                    Lmax = max(Lmax, Lq)
                    for e in (k, k + 1):
                        cl = clip_box(P, run.x1[:, e] + bc, br.copy(), marg)
                        if cl is None:
                            continue
                        dc = ((P.A12 - Rp.A12) @ run.x2[:, e]
                              + (P.B1u - Rp.B1u) @ run.u[:, e]
                              + (P.off - Rp.off))
                        ctr, rr = cl
                        X = (ctr[:, None] + rr[:, None] * V
                             if V is not None else ctr[:, None])
                        M = float(np.max(np.linalg.norm(dA @ X + dc[:, None],
                                                        axis=0)))
                        if V is None:
                            M += float(np.sum(np.linalg.norm(dA, axis=0)
                                              * rr))
                        mu_new = max(mu_new, M + Lq * (eta0 + nu))
                        vd[pi].append((dA, dA @ ctr + dc, rr, Lq))
            den = 1.0 - Lmax * run.h * D0.grow
            if den <= 0:
                mismatch_ok, reason = False, "step too long for the mismatch"
                break
            mu_new = mu_new / den
            stable = set(R_new) <= set(R) and mu_new <= mu * (1 + 1e-12)
            R, mu = R_new, max(mu, mu_new)
            if stable:
                break
        else:
            if mismatch_ok:
                mismatch_ok, reason = False, "no fixed point of the mismatch"
        R = R_new
        pr = [run.pairs[q] for q in R]
        if mismatch_ok:
            if run.sliding[k]:
                mismatch_ok, reason = False, "the nominal run slides"
            elif any(not same_matrices(P.x2_key(), pr[0].x2_key()) for P in pr):
                mismatch_ok, reason = (False, "x_2 or the output maps differ "
                                       "between the reachable pairs")
            elif k - kw >= max_steps:
                mismatch_ok, reason = False, "max_window reached"
        if use_mismatch and not mismatch_ok and beta is None:
            # nothing sound remains: continue the tube along the nominal
            # pairs, unsound
            use_mismatch, mismatch_ok = False, True
        if not mismatch_ok:
            R = list(range(len(run.pairs)))
            pr = run.pairs
        elif use_mismatch:
            # the mismatch cover's fixed point is a sound set of pairs
            keep = np.zeros(len(run.pairs), bool)
            keep[R] = True
            out["reach"][k] &= keep
        reach_union |= {run.pairs[q].pair for q in R}
        cbar_s = max(P.cbar for P in pr)
        radius = cbar_s + (mu if use_mismatch else 0.0)
        if use_mismatch and mismatch_ok:
            # the mismatch as a structured input: v in the image of the
            # box under each pair's (Delta A, Delta c), plus a ball
            marg = eta0 + run.h * D0.grow * mu + nu
            vds = [[(dA, wc, rr, Lq * marg) for dA, wc, rr, Lq in ent]
                   for ent in vd]
            subs.append((pieces, cbar_s, vds, mu))
        else:
            subs.append((pieces, radius, [[] for _ in pieces], 0.0))
        if use_mismatch and not mismatch_ok:
            reach_union |= _beta_tail(run, tb, cert, k, beta, out)
            k = run.K
            break
        # supports at node k+1: one backward sweep over the window
        b = dirs.copy()
        acc = np.zeros(dirs.shape[1])
        for pieces_s, rad, vds, mu_s in reversed(subs):
            for pi in range(len(pieces_s) - 1, -1, -1):
                Dp = pieces_s[pi][0]
                b1 = Dp.E.T @ b
                nb, nb1 = column_norms(b), column_norms(b1)
                na2 = column_norms(Dp.A2.T @ b)
                acc += rad * Dp.r(nb, nb1, na2)
                if vds[pi]:
                    acc += (0.5 * Dp.h * (_hv(vds[pi], b, nb)
                                          + _hv(vds[pi], b1, nb1))
                            + Dp.h ** 3 / 12.0 * Dp.kappa * mu_s * na2)
                b = b1
        H1 = acc + entry.support(b)
        c1 = int(run.cnode[k + 1])
        vals1 = node_values(run, k + 1, H1, c1, sl)
        out["node"][k + 1], out["worst"][k + 1] = vals1[0], vals1[1]
        # a sound support at the node only while the mismatch cover holds
        out["support"][k + 1] = bool(use_mismatch and mismatch_ok)
        # the cover's step bound (Lemma R3 with the mismatch as input)
        C = pr[0].C
        nC = float(np.linalg.norm(C, 2))
        nCA = max(float(np.linalg.norm(C @ run.reps[c].A11, 2))
                  for _, c in pieces)
        Xs = max(max(float(np.max(H[sl[("der", c)]])), 0.0) / run.cos
                 for _, c in pieces)
        de = np.linalg.norm(run.de[:, k:k + 2], axis=0)
        G = (max(de) + float(np.linalg.norm(run.de[:, k + 1] - run.de[:, k]))
             + Xs + nCA * (eta0 + run.h * D0.grow * mu) + nC * radius)
        val = 0.5 * (Bk + vals1[0] + run.h * G)
        key = "mismatch" if use_mismatch else "tube"
        if use_mismatch and not mismatch_ok:
            key = None
        if key == "tube" and beta is not None:
            # the tube along the nominal pairs is no bound in a window: with
            # a sound cover at hand it must not enter the minimum
            key = None
        if key is not None:
            out[key][k] = val
        out["sound"][k] = bool(use_mismatch and mismatch_ok)
        out["inwin"][k] = True
        if beta is not None:
            # first over every pair of pr (sound), then over the pairs the
            # enclosure {S <= max of that pass on the step} meets
            b1 = beta_step(run, tb, pr, k, beta, sqm)
            prb = beta_pairs(run, cert, k, beta, b1, pr)
            keep = np.zeros(len(run.pairs), bool)
            keep[[run.index[P.pair] for P in prb]] = True
            out["reach"][k] &= keep
            beta = beta_step(run, tb, prb, k, beta, sqm, out)
            out["sound"][k] = True
            if use_mismatch and mismatch_ok and val > GIVE_UP * max(
                    out["trajectory"][k], 0.0):
                # the mismatch cover grows past the comparison bound: it
                # only costs from here on (measured: it diverges on Case 2)
                mismatch_ok = False
                reason = "the mismatch cover exceeded the trajectory cover"
        # exit: only the nominal class reachable, no nominal switch inside
        k += 1
        H, vals = H1, vals1
        if (mismatch_ok and use_mismatch or not use_mismatch) and \
                all(run.cls[q] == c1 for q in R) and (k - 1) not in run.sub:
            break
    win = dict(t0=run.grid[kw], t1=run.grid[k], pairs=sorted(reach_union),
               reason=reason)
    _, _, _, _, bc, br = vals
    return k, EntrySet("box", c=bc, r=br), win


def x2_fixed_until(run, reach):
    """The first step on which a pair some run can be in (``reach``, bool
    (K, npairs)) or the nominal run itself has another x_2 field
    (F_j + G_j L_j, G_j) than the nominal pair at the step's start (K if
    none): up to there every run's x_2 is the nominal one, which the
    comparison covers need (Lemmas R7, R8)."""
    keys = [(P.A22, P.G) for P in run.pairs]
    for k in range(run.K):
        ref = keys[run.pnode[k]]
        qs = set(np.flatnonzero(reach[k]).tolist()) | {int(run.pnode[k + 1])}
        qs |= {q for _, q in run.sub.get(k, [])}
        if any(not same_matrices(keys[q], ref) for q in qs):
            return k
    return run.K


def _beta_mask(run, cert, ks, b):
    """Which pairs' cells meet the enclosure {S <= b_l} (x_2 nominal) on
    the steps ks (bool (len(ks), npairs)); Lemma R6."""
    data = run.__dict__.get("_ell")
    if data is None:
        p0 = cert.pairs[0]
        M = np.asarray(cert.M[p0], float)
        n, N = run.n, run.n + run.m
        Ai = np.linalg.inv(M[:n, :n])
        Bm, Cm = M[:n, n:N], M[n:N, n:N]
        ml = float(cert.m[p0]) if cert.lifted[p0] else 0.0
        F = run.facets
        sF = np.sqrt(np.einsum("ij,jk,ik->i", F, Ai, F))
        kP = float(np.linalg.norm(run.asim.P, 2) + np.linalg.norm(Ai @ Bm, 2))
        data = (Ai, Bm, Cm, ml, sF, kP)
        run._ell = data
    Ai, Bm, Cm, ml, sF, kP = data
    ks = np.asarray(ks, dtype=int)
    b = np.asarray(b, dtype=float)
    F = run.facets
    sup = np.full((ks.size, F.shape[0]), -np.inf)
    for e in (ks, ks + 1):
        x2 = run.x2[:, e]
        g = Bm @ x2
        xc = run.asim.P @ x2 - Ai @ g
        r2 = (b * b - ml - np.einsum("it,ij,jt->t", x2, Cm, x2)
              + np.einsum("it,ij,jt->t", g, Ai, g))
        sup = np.maximum(sup, (F @ xc).T + np.sqrt(np.clip(r2, 0.0, None))[
            :, None] * sF[None, :])
    nu = run.h * 2.0 * np.maximum(np.linalg.norm(run.dx2[:, ks], axis=0),
                                  np.linalg.norm(run.dx2[:, ks + 1], axis=0))
    sup = sup + (nu * kP)[:, None] * np.linalg.norm(F, axis=1)[None, :]
    return reach_matrix(run, sup, ks)


def beta_pairs(run, cert, k, beta, beta_other, pairs=None):
    """The pairs (among ``pairs``, default all) whose cells meet the
    enclosure {S <= max(beta, beta_other)} on step k."""
    pairs = run.pairs if pairs is None else pairs
    R = _beta_mask(run, cert, [k], [max(beta, beta_other)])[0]
    return [P for P in pairs if R[run.index[P.pair]]]


def _rates(run, tb):
    """Per pair, (lambda_p / 2, d_p at every node) of the comparison
    bound (`TrajectoryBound.rate` at beta = sqrt(m) and sqrt(m) + 1)."""
    cache = run.__dict__.get("_rates")
    if cache is not None and cache[0] is tb:
        return cache[1]
    sqm = float(tb.sqrt_m)
    res = {}
    for P in run.pairs:
        d = np.array([tb.rate(P.pair, sqm, run.x2[:, k], run.u[:, k])
                      for k in range(run.K + 1)])
        a = d[0] - tb.rate(P.pair, sqm + 1.0, run.x2[:, 0], run.u[:, 0])
        res[P.pair] = (float(a), d)
    run._rates = (tb, res)
    return res


def comparison_run(run, tb, cert, k0, beta0, mask0=None, passes=3):
    """The comparison bound from node k0 to the end, over the pairs the
    enclosure {S <= beta} can meet (and ``mask0``, a sound set of pairs
    per step, default all); each pass re-selects the pairs with the
    previous (sound) beta, so every pass is sound (Lemmas R6, R8).
    Returns (step bounds on the steps k0.., the pairs' mask used)."""
    rates = _rates(run, tb)
    ks = np.arange(k0, run.K)
    mask = (np.ones((ks.size, len(run.pairs)), bool) if mask0 is None
            else np.array(mask0, bool))
    h = run.h
    for _ in range(passes):
        a = np.full(ks.size, np.inf)
        d = np.zeros(ks.size)
        for q, P in enumerate(run.pairs):
            ap, dp = rates[P.pair]
            d0, d1 = dp[ks], dp[ks + 1]
            dq = np.maximum(d0, d1) + np.abs(d1 - d0)
            a = np.where(mask[:, q], np.minimum(a, ap), a)
            d = np.where(mask[:, q], np.maximum(d, dq), d)
        beta = np.empty(ks.size + 1)
        beta[0] = beta0
        ex = np.exp(-a * h)
        g = d * (-np.expm1(-a * h)) / a
        sqm = float(tb.sqrt_m)
        for j in range(ks.size):
            beta[j + 1] = sqm + (beta[j] - sqm) * ex[j] + g[j]
        bstep = np.maximum(beta[:-1], beta[1:])
        new = _beta_mask(run, cert, ks, bstep) & mask
        if np.array_equal(new, mask):
            break
        mask = new
    return bstep, mask


def _beta_tail(run, tb, cert, k0, beta0, out):
    """The restarted comparison bound from node k0 to the end
    (`comparison_run`), written into ``out``; returns the pairs it
    covered."""
    bstep, mask = comparison_run(run, tb, cert, k0, beta0,
                                 out["reach"][k0:])
    out["trajectory"][k0:] = bstep
    out["reach"][k0:] &= mask
    out["sound"][k0:] = True
    out["inwin"][k0:] = True
    return {run.pairs[q].pair for q in np.flatnonzero(np.any(mask, axis=0))}


def entry_storage(run, cert, k, bc, br):
    """sup S over the box x_1 in x1_nominal(t_k) + bc + [-br, br], x_2
    nominal: the maximum over the box's vertices (S is convex), or for
    n > 12 S at the centre plus the columns' norms times br (Lemma R7)."""
    n = run.n
    V = cube_vertices(n)
    x1c = run.x1[:, k] + bc
    om = np.concatenate([x1c - run.asim.P @ run.x2[:, k], run.x2[:, k]])
    if V is not None:
        X = om[:, None] + np.vstack([br[:, None] * V,
                                     np.zeros((run.m, V.shape[1]))])
        return float(np.max(_bounds.storage(cert, cert.pairs[0], X)))
    Rf = cert.factor(cert.pairs[0])
    return float(_bounds.storage(cert, cert.pairs[0], om)
                 + np.sum(np.linalg.norm(Rf[:, :n], axis=0) * br))


def beta_step(run, tb, pr, k, beta, sqm, out=None):
    """One step of the restarted comparison bound (Lemma R6): the
    smallest rate and the largest d_p over the reachable pairs, d_p taken
    at both ends plus its change (the known signals at the grid's
    resolution)."""
    a, d = math.inf, 0.0
    for P in pr:
        dd = []
        for e in (k, k + 1):
            d_e = tb.rate(P.pair, sqm, run.x2[:, e], run.u[:, e])
            a = min(a, d_e - tb.rate(P.pair, sqm + 1.0, run.x2[:, e],
                                     run.u[:, e]))
            dd.append(d_e)
        d = max(d, max(dd) + abs(dd[1] - dd[0]))
    beta1 = (sqm + (beta - sqm) * math.exp(-a * run.h)
             + d * (-math.expm1(-a * run.h)) / a)
    if out is not None:
        out["trajectory"][k] = max(beta, beta1)
    return beta1
