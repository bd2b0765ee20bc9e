"""The linear algebra of the interior-point iterations of
`ctrl_pwa.certification.block_sdp` (an extension beyond the paper; see
``docs/scale.md``, "The master problem"): factorisations of the Schur
complement (dense, or by eliminating the local variables block by block),
step lengths to the boundary of the cones, and the neighbourhood of the
central path.

Examples
--------
A 2 x 2 system through the unit-diagonal scaled Cholesky factor:

>>> import numpy as np
>>> from ctrl_pwa.certification.sdp_linalg import dense_factor
>>> H = np.array([[4.0, 1.0], [1.0, 3.0]])
>>> x = dense_factor(H).solve(np.array([1.0, 2.0]))
>>> bool(np.allclose(H @ x, [1.0, 2.0]))
True
"""

import logging
import warnings

import numpy as np
import scipy.linalg as sla

# internal to the master problem: nothing of it is exported
__all__ = []

#: The neighbourhood of the central path: eigenvalues of X S at least
#: _CENTRAL times their mean (a ratio); steps are shortened by
#: _BACKTRACK_FACTOR at most _BACKTRACK times to stay in it.  A safeguard:
#: on the benchmark masters the iterates stayed at 0.19-0.4 of the mean,
#: and it never shortened a step.
_CENTRAL = 1e-3
_BACKTRACK = 6
_BACKTRACK_FACTOR = 0.7

#: The Schur complement is factored by eliminating the local variables
#: block by block when there are at least this many of them (a count;
#: below it one dense factorisation is cheaper).
ARROW_MIN_LOCALS = 64

logger = logging.getLogger(__name__)


def step_to(Ss, Xs, ss, xs, dS, dX, dsl, dxl, ap, ad, dims):
    """The next iterate along (dS, dX, dsl, dxl) with step lengths
    (ap, ad), kept in a neighbourhood of the central path (every
    eigenvalue of X S at least _CENTRAL * mu), with shorter steps
    otherwise; a safeguard (see _CENTRAL).  Returns (ap, Ss, Xs, ss, xs,
    cholX): the primal step length taken, the iterate and X's Cholesky
    factors from the centrality check (None when it did not run)."""
    cholX = None
    for t in range(max(1, _BACKTRACK)):
        Sn = [S + ap * d for S, d in zip(Ss, dS)]
        Xn = [X + ad * d for X, d in zip(Xs, dX)]
        Sn = [0.5 * (S + np.swapaxes(S, 1, 2)) for S in Sn]
        Xn = [0.5 * (X + np.swapaxes(X, 1, 2)) for X in Xn]
        ssn = ss + ap * dsl
        xsn = xs + ad * dxl
        if not _BACKTRACK:
            break
        ok, cholX = central(Xn, Sn, xsn, ssn, dims)
        if ok or t == _BACKTRACK - 1:
            break           # the last try is taken as it is
        ap, ad = _BACKTRACK_FACTOR * ap, _BACKTRACK_FACTOR * ad
    return ap, Sn, Xn, ssn, xsn, cholX


def central(Xs, Ss, xs, ss, dims):
    """Whether every eigenvalue of X S (block by block) and every x_l s_l
    is at least _CENTRAL times their mean mu, and the Cholesky factors of
    the X (None when one is not positive definite)."""
    try:
        Ls = [np.linalg.cholesky(X) for X in Xs]
    except np.linalg.LinAlgError:
        return False, None
    mu = (sum(np.einsum("kij,kji->", X, S) for X, S in zip(Xs, Ss))
          + xs @ ss) / dims
    lo = min([float(np.linalg.eigvalsh(np.swapaxes(L, 1, 2) @ S @ L).min())
              for L, S in zip(Ls, Ss)] + [float((xs * ss).min())
                                          if len(xs) else np.inf])
    logger.debug("block_sdp: centrality %.2e", lo / mu)
    return lo >= _CENTRAL * mu, Ls


def blockdiag(B):
    """The block-diagonal matrix of the stack B (k, n, n)."""
    k, n, _ = B.shape
    out = np.zeros((k, n, k, n))
    out[np.arange(k), :, np.arange(k), :] = B
    return out.reshape(k * n, k * n)


def unit_scale(H):
    """d with D^-1 H D^-1 of unit diagonal, D = diag(d) (diagonal entries
    floored at eps times the largest); LinAlgError for a non-finite H."""
    if not np.all(np.isfinite(H)):
        raise np.linalg.LinAlgError("Schur complement not finite")
    dg = np.diag(H)
    return np.sqrt(np.maximum(dg, np.finfo(float).eps
                              * max(1e-300, dg.max())))


def factor_schur(H, structure):
    """Factor the Schur complement by eliminating the local variables
    block by block (`ArrowFactor`), or densely (`dense_factor`) when
    there are few of them or a block is not positive definite."""
    glob, comps = structure
    nloc = sum(c.size for c in comps)
    if nloc < ARROW_MIN_LOCALS:
        return dense_factor(H)
    try:
        return ArrowFactor(H, glob, comps)
    except np.linalg.LinAlgError:
        logger.debug("block_sdp: block elimination failed, dense factor")
        return dense_factor(H)


class ArrowFactor:
    """H x = b by eliminating the local components: with the unit-diagonal
    scaling Hs = D^-1 H D^-1, S = Hs_gg - sum_c Hs_gc Hs_cc^-1 Hs_cg (the
    size of the global variables), then x_c = Hs_cc^-1 (b_c - Hs_cg x_g).
    Components of equal size are stacked, so every step is one batched
    numpy call."""

    def __init__(self, H, glob, comps):
        d = unit_scale(H)
        self.d, self.glob, self.comps = d, glob, comps
        dgl = d[glob]
        Sg = H[np.ix_(glob, glob)] / dgl[:, None] / dgl[None, :]
        self.Lcc, self.Hgc = [], []
        for C in comps:                               # C (k, s)
            dc = d[C]
            Hcc = H[C[:, :, None], C[:, None, :]] / dc[:, :, None] \
                / dc[:, None, :]                      # (k, s, s)
            Hgc = H[glob[None, :, None], C[:, None, :]] \
                / dgl[None, :, None] / dc[:, None, :]    # (k, ng, s)
            Lc = np.linalg.cholesky(Hcc)
            # Z = Hcc^-1 Hcg via the factor: W = L^-1 Hcg, S -= W' W
            Wc = np.linalg.solve(Lc, np.swapaxes(Hgc, 1, 2))  # (k, s, ng)
            Wf = Wc.reshape(-1, Wc.shape[2])
            Sg -= Wf.T @ Wf
            self.Lcc.append(Lc)
            self.Hgc.append(Hgc)
        self.S = sla.cho_factor(Sg, check_finite=False)

    def solve(self, b):
        bs = b / self.d
        bg = bs[self.glob].copy()
        for C, Lc, Hgc in zip(self.comps, self.Lcc, self.Hgc):
            # Hcc^-1 b_c with Hcc = L L'
            z = np.linalg.solve(Lc, bs[C][:, :, None])
            z = np.linalg.solve(np.swapaxes(Lc, 1, 2), z)[:, :, 0]
            bg -= np.einsum("kgs,ks->g", Hgc, z)
        xg = sla.cho_solve(self.S, bg, check_finite=False)
        x = np.empty_like(bs)
        x[self.glob] = xg
        for C, Lc, Hgc in zip(self.comps, self.Lcc, self.Hgc):
            r = bs[C] - np.einsum("kgs,g->ks", Hgc, xg)
            z = np.linalg.solve(Lc, r[:, :, None])
            x[C] = np.linalg.solve(np.swapaxes(Lc, 1, 2), z)[:, :, 0]
        return x / self.d


def dense_factor(H):
    """A factorisation of the Schur complement that solves H x = b.  H is
    positive definite in exact arithmetic; near the optimum rounding can
    make it slightly indefinite, and an LU factorisation (with the
    refinement steps of the caller) is used instead of regularising it,
    which was observed to spoil the direction."""
    d = unit_scale(H)
    Hs = H / d[:, None] / d[None, :]          # unit diagonal
    try:
        return ScaledFactor(sla.cho_factor(Hs, check_finite=False), d, "cho")
    except np.linalg.LinAlgError:
        logger.debug("block_sdp: Schur complement not positive definite, "
                     "LU instead")

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            return ScaledFactor(sla.lu_factor(Hs, check_finite=False), d, "lu")


class ScaledFactor:
    """A factorisation of D^-1 H D^-1 that solves H x = b."""

    def __init__(self, f, d, kind):
        self.f, self.d, self.kind = f, d, kind

    def solve(self, b):
        solve = sla.cho_solve if self.kind == "cho" else sla.lu_solve
        return solve(self.f, b / self.d, check_finite=False) / self.d


def inv_chol(M):
    """L^-1 for the Cholesky factors M = L L' of a stack of blocks."""
    return np.linalg.inv(np.linalg.cholesky(M))


def step_length(Lis, dMs, v, dv, cap=True):
    """Largest alpha with M + alpha dM >= 0 for every block (given the
    inverse Cholesky factors ``Lis`` of the M) and v + alpha dv >= 0
    (capped at 1 when ``cap``)."""
    amax = np.inf
    for Li, dM in zip(Lis, dMs):
        ev = np.linalg.eigvalsh(Li @ dM @ np.swapaxes(Li, 1, 2))[:, 0]
        neg = ev < 0
        if np.any(neg):
            amax = min(amax, float(np.min(-1.0 / ev[neg])))
    if len(v):
        neg = dv < 0
        if np.any(neg):
            amax = min(amax, float(np.min(-v[neg] / dv[neg])))
    return min(1.0, amax) if cap else amax
