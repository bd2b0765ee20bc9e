"""The checks of constraint generation with M fixed: every pair's
(L1), (L3) margins and objective term (`check_margins`, numpy, batched)
and the per-pair multiplier SDPs in W_p (`multiplier_sdp`,
`pair_multipliers`); see
`ctrl_pwa.certification.constraint_generation.loop`."""

import numpy as np

from ..certificate_lmis import norm2
from .masters import Svec, clarabel_settings, solve_cvxpy
from .packing import shared_channel

__all__ = []


# ---------------------------------------------------------------------------
# checks with M fixed (numpy, batched)
# ---------------------------------------------------------------------------
def check_margins(pds, Mb, M, m, lam, lifted, rtol, W=None):
    """Margins of (L1), (L3) (with W if given, else zero multipliers) and
    the objective term of each pair, as `Certificate.verify` computes them.
    Returns arrays (l1, l3, term) of relative margins / term values."""
    k = len(pds)
    D = Mb.shape[0]
    D3 = pds[0].D3 if k else D
    if any(pd.D3 != D3 for pd in pds):
        # mixed dimensions (degenerate cells in the lifted form): split
        out = [np.empty(k), np.empty(k), np.empty(k)]
        for dim in {pd.D3 for pd in pds}:
            idx = [a for a, pd in enumerate(pds) if pd.D3 == dim]
            sub = check_margins([pds[a] for a in idx], Mb, M, m, lam, lifted, rtol,
                         None if W is None else [W[a] for a in idx])
            for o, v in zip(out, sub):
                o[idx] = v
        return tuple(out)
    X1 = np.empty((k, D, D))
    X3 = np.empty((k, D3, D3))
    sc1 = np.empty(k)
    sc3 = np.empty(k)
    nMb = norm2(Mb)
    term = np.zeros(k)
    d = shared_channel(pds)
    lmax11 = 0.0 if d is None else float(np.linalg.eigvalsh(
        M[:len(d), :len(d)] * d[:, None] * d[None, :])[-1])
    for a, pd in enumerate(pds):
        X1[a] = Mb - pd.CtC
        sc1[a] = max(pd.unit, nMb, norm2(pd.CtC))
        Mb3 = pd.mb3(Mb, M)
        AM = pd.A3.T @ Mb3 + Mb3 @ pd.A3
        LM = pd.Lam3 @ Mb3
        X = AM + LM
        nE = 0.0
        if W is not None and W[a] is not None:
            EWE = pd.E3.T @ W[a] @ pd.E3
            X = X + EWE
            nE = norm2(EWE)
        X3[a] = 0.5 * (X + X.T)
        sc3[a] = max(pd.unit, norm2(AM), nE, norm2(LM))
        tp = pd.cbound ** 2 * lmax11
        for B, w in pd.terms:
            tp += w ** 2 * float(np.linalg.eigvalsh(B.T @ M @ B)[-1])
        if lifted:
            tp += (lam / 2.0) ** 2 * m
        term[a] = tp
    l1 = np.linalg.eigvalsh(X1)[:, 0] / sc1
    l3 = -np.linalg.eigvalsh(X3)[:, -1] / sc3
    return l1, l3, term


def multiplier_sdp(pd, Mb, solver):
    """With M fixed (``Mb``: the Mbar of the pair's (L3)), look for
    W_p >= 0 making (L3) hold (the pair's own small SDP): maximise t with
    -(L3(M) + E'WE) >= t blk, t <= mg, W >= 0, sum W <= cap.  Stated for
    Clarabel directly (a few ms; through cvxpy its compilation took about
    60 ms per pair), or through cvxpy with another ``solver``.  Returns W
    (bu x bu) or None."""
    bu = len(pd.rows)
    if not bu:
        return None
    if solver == "CLARABEL":
        return _multiplier_sdp_clarabel(pd, Mb)
    import cvxpy as cvx

    W = cvx.Variable((bu, bu), symmetric=True)
    t = cvx.Variable()
    L3c = pd.A3.T @ Mb + Mb @ pd.A3 + pd.Lam3 @ Mb
    X = -(L3c + pd.E3.T @ W @ pd.E3)
    cap = 1e3 * max(1.0, norm2(L3c))
    cons = [W >= 0, cvx.sum(W) <= cap, t <= pd.mg,
            X - t * pd.blk3 >> 0]
    prob = cvx.Problem(cvx.Maximize(t), cons)
    solve_cvxpy(prob, solver)
    if W.value is None:
        return None
    return np.clip(0.5 * (W.value + W.value.T), 0.0, None)


def _multiplier_sdp_clarabel(pd, Mb):
    """`multiplier_sdp` on numpy-built data for Clarabel."""
    import clarabel
    import scipy.sparse as sps

    bu = len(pd.rows)
    L3c = pd.A3.T @ Mb + Mb @ pd.A3 + pd.Lam3 @ Mb
    L3c = 0.5 * (L3c + L3c.T)
    cap = 1e3 * max(1.0, norm2(L3c))
    sD = Svec(pd.D3)
    kk, ll = np.triu_indices(bu)
    nw = len(kk)
    # x = (w, t); PSD row: svec(-L3c) - sum_c w_c svec(G_c) - t svec(blk)
    cols = []
    for k, l in zip(kk, ll):
        G = np.outer(pd.E3[k], pd.E3[l])
        cols.append(sD.of(G + G.T if k != l else G))
    cols.append(sD.of(pd.blk3))
    A_psd = np.array(cols).T                           # (nsvec, nw + 1)
    A_lin = np.zeros((nw + 2, nw + 1))
    A_lin[:nw, :nw] = -np.eye(nw)                       # w >= 0
    A_lin[nw, :nw] = 1.0                                # sum w <= cap
    A_lin[nw + 1, nw] = 1.0                             # t <= mg
    b = np.concatenate([np.zeros(nw), [cap, pd.mg], sD.of(-L3c)])
    A = sps.csc_matrix(np.vstack([A_lin, A_psd]))
    q = np.zeros(nw + 1)
    q[nw] = -1.0
    st = clarabel_settings()
    try:
        sol = clarabel.DefaultSolver(
            sps.csc_matrix((nw + 1, nw + 1)), q, A, b,
            [clarabel.NonnegativeConeT(nw + 2),
             clarabel.PSDTriangleConeT(pd.D3)], st).solve()
    except Exception:  # noqa: BLE001 - any solver failure: no multipliers
        return None
    x = np.array(sol.x, dtype=float)
    if not np.all(np.isfinite(x)) or x.size != nw + 1:
        return None
    W = np.zeros((bu, bu))
    W[kk, ll] = x[:nw]
    W[ll, kk] = x[:nw]
    return np.clip(W, 0.0, None)


def pair_multipliers(pds, Mb, M, m, lam, lifted, rtol, solver):
    """`multiplier_sdp` of each pair of ``pds`` with M fixed, and the
    pair's (L3) margin with the multipliers found: a list of (W or None,
    margin or None), in the order of ``pds`` (one chunk of the work that
    `certify_constraint_generation` hands to a Dask client)."""
    out = []
    for pd in pds:
        Wp = multiplier_sdp(pd, pd.mb3(Mb, M), solver)
        if Wp is None:
            out.append((None, None))
            continue
        _, l3w, _ = check_margins([pd], Mb, M, m, lam, lifted, rtol, W=[Wp])
        out.append((Wp, float(l3w[0])))
    return out


def pair_multipliers_of(chunk, idx, *args):
    """`pair_multipliers` of the pairs ``idx`` (local indices) of a chunk."""
    return pair_multipliers([chunk[a] for a in idx], *args)
