"""An interior-point solver for block-diagonal SDPs whose one common matrix
variable M enters every block by congruences (an extension beyond the
paper; see ``docs/scale.md``, "The master problem").

The master problem of constraint generation (`ctrl_pwa.certification.constraint_generation`)
states, for each pair of its working set, the LMIs (L1)-(L3) of paper
eqs. (14), (15) with one common M.  In every block M appears
only through maps of the form

    lyap:  M -> L' M R + R' M L          (e.g. -(A'M + MA + lam M))
    cong:  M -> s L' M L,  s = +-1       (e.g. Mbar, B'MB)

with L, R of size N x d, plus a few variables of the block's own (the
S-procedure multipliers W_p, an epigraph variable t).  A general-purpose
conic solver (Clarabel, cvxopt) sees each block as a dense d(d+1)/2 x
N(N+1)/2 slab of its constraint matrix and spends O(d^2 N^2 ...) per block
and iteration on it.  Here the Schur complement of the primal-dual
(HKM) interior-point method is assembled from Kronecker products instead:
for a congruence term, tr(dM P dM Q) with P = L X L', Q = L S^-1 L' (N x
N), so every block adds a few rank-one terms vec(Q) vec(P)' to one N^2 x
N^2 matrix, and all blocks of the problem together are one matrix product.

The method is Mehrotra's predictor-corrector on the dual form

    minimise c'y   subject to   S_j = A_j(y) - G_j >= 0  (each block j),
                                s_l = a_l'y - g_l >= 0   (each linear row),

with the HKM search direction, separate step lengths for (y, S) and X, and
an infeasible start.  It is an accelerator: the constraint-generation loop
falls back to Clarabel when it does not converge, and whatever it returns
is re-verified in numpy by `Certificate.verify` before it is used.

Examples
--------
Minimise the trace of M subject to M >= I + C'C (one "cong" block) for a
2 x 2 M; the optimum is M = I + C'C:

>>> import numpy as np
>>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
>>> C = np.array([[1.0, 2.0]])
>>> sdp = CongruenceSDP(N=2, nloc=0)
>>> sdp.add_cong(np.eye(2)[None], [1.0], (np.eye(2) + C.T @ C)[None])
>>> res = sdp.solve(sdp.trace_objective())
>>> res.status
'solved'
>>> np.allclose(res.M, np.eye(2) + C.T @ C, atol=1e-6)
True
"""

import logging
import math
import time

import numpy as np
import scipy.sparse as sps

from ..config import get_default
from ..errors import ModelError
from .block_sdp_factor import regularised_factor
from .sdp_linalg import blockdiag, inv_chol, step_length, step_to

__all__ = ["CongruenceSDP", "SDPResult"]

_R2 = math.sqrt(2.0)

#: Fraction of the distance to the cone boundary that a step may go (a
#: ratio).  Measured on the masters of bench_scale (200 x 12): 0.9 needs
#: 27-30 iterations, 0.95 28-38, 0.98 32-43 and 0.995 up to 78 (the
#: iterates lose centrality when they go closer to the boundary).
_STEP_FRACTION = 0.9

#: The start X = S = this * sqrt(size of the data) * I (a ratio; 1, 10
#: and 100 were measured within 15% of each other).
_INIT_SCALE = 10.0


#: Iterates larger than this multiple of the data (a ratio) mean that the
#: problem is infeasible or unbounded: the method stops ("diverged").
_DIVERGE = 1e12

#: The method stops as stalled when, below ``accept``, its best residual
#: has not fallen below this fraction of its value _STALL_ITERS iterations
#: before (a ratio and a count), or when both step lengths are below
#: _MIN_STEP (a fraction of the full step).
_STALL_GAIN = 0.5
_STALL_ITERS = 3
_MIN_STEP = 1e-3

#: Iterative-refinement steps of each Schur-complement solve (a count).
_REFINE = 1

logger = logging.getLogger(__name__)


#: The warm start of `CongruenceSDP.solve` adds this multiple of the cold
#: start's xi I to the given X's and S's (a ratio).
_WARM_SHIFT = 1e-2


def _same_shapes(start, y, Ss, Xs, xs, ss):
    """Whether a warm-start iterate (y, Ss, Xs, xs, ss) fits."""
    try:
        return (np.shape(start[0]) == y.shape and np.shape(start[3]) ==
                xs.shape and np.shape(start[4]) == ss.shape and
                [np.shape(S) for S in start[1]] == [S.shape for S in Ss] and
                [np.shape(X) for X in start[2]] == [X.shape for X in Xs])
    except (TypeError, IndexError):
        return False


class _SvecIndex:
    """svec coordinates of a symmetric N x N matrix: the upper triangle,
    off-diagonals scaled by sqrt(2) (an isometry: <A, B> = svec(A) .
    svec(B))."""

    _cache = {}

    def __new__(cls, N):
        if N not in cls._cache:
            obj = super().__new__(cls)
            I, J = np.triu_indices(N)
            obj.N, obj.I, obj.J = N, I, J
            obj.n = len(I)
            obj.diag = I == J
            obj.scale = np.where(obj.diag, 1.0, _R2)
            obj.p1 = I * N + J          # row-major flat index of (i, j)
            obj.p2 = J * N + I          # ... of (j, i)
            obj.w = np.where(obj.diag, 0.5, 1.0 / _R2)
            cls._cache[N] = obj
        return cls._cache[N]

    def __getnewargs__(self):       # pickling goes through the cache
        return (self.N,)

    def of(self, Y):
        """svec of the symmetric part of Y (..., N, N) -> (..., n)."""
        Ys = 0.5 * (Y + np.swapaxes(Y, -1, -2))
        return Ys[..., self.I, self.J] * self.scale

    def mat(self, x):
        """The symmetric matrix with svec x."""
        Y = np.zeros((self.N, self.N))
        v = x / self.scale
        Y[self.I, self.J] = v
        Y[self.J, self.I] = v
        return Y

    def reduce(self, T):
        """D' T D for the N^2 x N^2 matrix T of a bilinear form on vec(M)
        (row-major), D the map svec -> vec."""
        C = self.w[None, :] * (T[:, self.p1] + T[:, self.p2])
        return self.w[:, None] * (C[self.p1, :] + C[self.p2, :])


class SDPResult:
    """What `CongruenceSDP.solve` found (an extension beyond the paper; the
    master problem of ``docs/scale.md``).

    Parameters
    ----------
    y : ndarray
        All variables: svec(M) first, then the local variables.
    M : ndarray
        The common matrix variable.
    status : {"solved", "inaccurate", "max_iter", "stalled", "diverged"}
        "solved" when the relative residuals and gap are below ``tol``;
        "inaccurate" when the method stalled (rounding near the optimum)
        with its best iterate below ``accept``.
    iterations : int
        Interior-point iterations.
    gap, pinf, dinf : float
        Final relative duality gap and primal / dual infeasibility.
    seconds : float
        Wall time of the solve.

    Examples
    --------
    >>> from ctrl_pwa.certification.block_sdp import SDPResult
    >>> import numpy as np
    >>> SDPResult(np.zeros(1), np.zeros((1, 1)), "solved", 3, 0, 0, 0,
    ...           0.1).status
    'solved'
    """

    def __init__(self, y, M, status, iterations, gap, pinf, dinf, seconds):
        self.y, self.M, self.status = y, M, status
        self.iterations, self.gap = int(iterations), float(gap)
        self.pinf, self.dinf, self.seconds = float(pinf), float(dinf), \
            float(seconds)

    def __repr__(self):
        return (f"SDPResult(status={self.status!r}, iterations="
                f"{self.iterations}, gap={self.gap:.1e}, pinf={self.pinf:.1e},"
                f" dinf={self.dinf:.1e})")


class _Group:
    """k blocks of one dimension d and one kind ("lyap" or "cong"), with nl
    local variables each."""

    def __init__(self, kind, L, R, sgn, G, idx, F):
        self.kind = kind
        self.L = np.asarray(L, float)                   # (k, N, d)
        self.R = None if R is None else np.asarray(R, float)
        self.sgn = None if sgn is None else np.asarray(sgn, float)
        self.G = np.asarray(G, float)                   # (k, d, d)
        self.k, self.N, self.d = self.L.shape
        self.idx = np.asarray(idx, dtype=int).reshape(self.k, -1)
        self.F = np.asarray(F, float).reshape(self.k, self.idx.shape[1],
                                              self.d, self.d)
        self.Lt = np.swapaxes(self.L, 1, 2)
        # no local variable appears twice in the group (the Schur
        # complement can then be assembled by plain indexing)
        self.unique = np.unique(self.idx).size == self.idx.size
        self.Rt = None if R is None else np.swapaxes(self.R, 1, 2)

    # -- the operator and its adjoint ----------------------------------------
    def apply(self, M, yloc):
        """A_j(y) for every block: (k, d, d)."""
        if self.kind == "lyap":
            T = self.Lt @ M @ self.R
            out = T + np.swapaxes(T, 1, 2)
        else:
            out = self.sgn[:, None, None] * (self.Lt @ M @ self.L)
        if self.idx.shape[1]:
            out = out + np.einsum("kl,klij->kij", yloc[self.idx], self.F)
        return out

    def adjoint_M(self, Y):
        """sum over blocks of the M-gradient of <A_j(M), Y_j> (N x N,
        not symmetrised); Y (k, d, d) or (k, nl, d, d) -> per (k, nl)."""
        if self.kind == "lyap":
            if Y.ndim == 4:
                return (self.L[:, None] @ Y @ self.Rt[:, None]
                        + self.R[:, None] @ Y @ self.Lt[:, None])
            return (self.L @ Y @ self.Rt + self.R @ Y @ self.Lt).sum(0)
        if Y.ndim == 4:
            return self.sgn[:, None, None, None] * (
                self.L[:, None] @ Y @ self.Lt[:, None])
        return (self.sgn[:, None, None] * (self.L @ Y @ self.Lt)).sum(0)

    def adjoint_loc(self, Y, out):
        """Scatter <F_ji, Y_j> into ``out`` (the local variables)."""
        if self.idx.shape[1]:
            np.add.at(out, self.idx, np.einsum("klij,kij->kl", self.F, Y))

    # -- the Schur complement -------------------------------------------------
    def schur_terms(self, X, Si):
        """P, Q stacks with tr(A_M(dM) X A_M(dM) S^-1) = sum tr(dM P dM Q)."""
        L, Lt = self.L, self.Lt
        if self.kind == "cong":
            return [L @ X @ Lt], [L @ Si @ Lt]
        R, Rt = self.R, self.Rt
        return ([R @ X @ Lt, R @ X @ Rt, L @ X @ Lt, L @ X @ Rt],
                [R @ Si @ Lt, L @ Si @ Lt, R @ Si @ Rt, L @ Si @ Rt])


class CongruenceSDP:
    """A block-diagonal SDP in a common symmetric N x N matrix M and
    ``nloc`` local variables, solved by a primal-dual interior-point method
    whose Schur complement is built from Kronecker products (an extension
    beyond the paper; the master problem of ``docs/scale.md``).

    Variables are y = (svec(M), z): svec(M) (N(N+1)/2 entries, the upper
    triangle with off-diagonals scaled by sqrt(2)) and the local
    variables z.  Blocks are added in groups of equal size with
    `add_lyap` and `add_cong`, linear rows with `add_rows`; `solve`
    minimises c'y.

    Parameters
    ----------
    N : int
        Size of M.
    nloc : int
        Number of local variables.

    Examples
    --------
    Minimise t subject to t I - B'MB >= 0 and M >= I (the optimum is
    t = ||B||^2):

    >>> import numpy as np
    >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
    >>> B = np.array([[1.0], [1.0]])
    >>> sdp = CongruenceSDP(N=2, nloc=1)
    >>> sdp.add_cong(np.eye(2)[None], [1.0], np.eye(2)[None])
    >>> sdp.add_cong(B[None], [-1.0], np.zeros((1, 1, 1)), idx=[[0]],
    ...              F=np.ones((1, 1, 1, 1)))
    >>> c = np.zeros(sdp.nvar)
    >>> c[sdp.nM] = 1.0
    >>> res = sdp.solve(c)
    >>> round(float(res.y[sdp.nM]), 6)
    2.0
    """

    def __init__(self, N, nloc):
        self.N = int(N)
        self.sv = _SvecIndex(self.N)
        self.nM = self.sv.n
        self.nloc = int(nloc)
        self.nvar = self.nM + self.nloc
        self.groups = []
        self._rows = []
        self._global = np.zeros(0, int)
        self._g = []

    # -- building --------------------------------------------------------------
    def _check_locals(self, k, d, idx, F):
        if idx is None:
            return np.zeros((k, 0), int), np.zeros((k, 0, d, d))
        idx = np.asarray(idx, dtype=int).reshape(k, -1)
        if idx.size and (idx.min() < 0 or idx.max() >= self.nloc):
            raise ModelError("CongruenceSDP: a local variable index is out "
                             f"of range 0..{self.nloc - 1}.")
        F = np.asarray(F, float).reshape(k, idx.shape[1], d, d)
        return idx + self.nM, F

    def set_global(self, idx):
        """Declare local variables that couple many blocks (an epigraph
        variable shared by every pair, the lifted m; an extension beyond
        the paper).  The other local variables are eliminated block by
        block from the Schur complement, which leaves a system of the size
        of svec(M) plus these.

        Parameters
        ----------
        idx : sequence of int
            Local-variable indices (0 .. nloc-1).

        Examples
        --------
        >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
        >>> sdp = CongruenceSDP(N=2, nloc=3)
        >>> sdp.set_global([0])
        >>> sdp._global.tolist()                 # svec(M) has 3 entries
        [3]
        """
        idx = np.asarray(idx, dtype=int).ravel()
        if idx.size and (idx.min() < 0 or idx.max() >= self.nloc):
            raise ModelError("CongruenceSDP.set_global: a local variable "
                             f"index is out of range 0..{self.nloc - 1}.")
        self._global = idx + self.nM

    def _components(self):
        """The eliminable local variables in groups that couple only with
        each other and the global ones: connected components of 'appear
        in one block or one linear row' (union-find)."""
        par = np.arange(self.nvar)

        def find(a):
            while par[a] != a:
                par[a] = par[par[a]]
                a = par[a]
            return a

        glob = np.zeros(self.nvar, bool)
        glob[:self.nM] = True
        glob[self._global] = True
        links = []
        for g in self.groups:
            for row in g.idx:
                links.append(row)
        if self._A is not None:
            A = self._A.tocsr()
            for r in range(A.shape[0]):
                links.append(A.indices[A.indptr[r]:A.indptr[r + 1]])
        for row in links:
            row = [int(v) for v in row if not glob[v]]
            for a, b in zip(row[:-1], row[1:]):
                ra, rb = find(a), find(b)
                if ra != rb:
                    par[ra] = rb
        loc = np.flatnonzero(~glob)
        roots = np.array([find(int(v)) for v in loc], dtype=int)
        comps = {}
        for v, r in zip(loc, roots):
            comps.setdefault(int(r), []).append(int(v))
        by_size = {}
        for c in comps.values():
            by_size.setdefault(len(c), []).append(c)
        return np.flatnonzero(glob), [np.array(v, dtype=int)
                                      for v in by_size.values()]

    def add_lyap(self, L, R, G, idx=None, F=None):
        """Add k blocks L_j' M R_j + R_j' M L_j + sum_i z_idx[j,i] F_ji -
        G_j >= 0 (paper eq. (15): -(A'M + MA + lam M) is L = -E,
        R = (A + lam/2 I) E).

        Parameters
        ----------
        L, R : array_like, shape (k, N, d)
            The congruence factors.
        G : array_like, shape (k, d, d)
            Constant terms.
        idx : array_like of int, shape (k, nl), optional
            Local variables of each block.
        F : array_like, shape (k, nl, d, d), optional
            Their (symmetric) coefficient matrices.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
        >>> sdp = CongruenceSDP(N=1, nloc=0)
        >>> sdp.add_lyap([[[-1.0]]], [[[-1.0]]], [[[0.5]]])  # 2M >= 0.5
        >>> len(sdp.groups)
        1
        """
        L = np.asarray(L, float)
        k, _, d = L.shape
        idx, F = self._check_locals(k, d, idx, F)
        self.groups.append(_Group("lyap", L, R, None, G, idx, F))

    def add_cong(self, L, sgn, G, idx=None, F=None):
        """Add k blocks s_j L_j' M L_j + sum_i z_idx[j,i] F_ji - G_j >= 0
        (paper eq. (14): Mbar - C'C is L = E, s = 1).

        Parameters
        ----------
        L : array_like, shape (k, N, d)
            The congruence factors.
        sgn : array_like, shape (k,)
            Signs s_j (+1 or -1).
        G : array_like, shape (k, d, d)
            Constant terms.
        idx, F : optional
            Local variables, as in `add_lyap`.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
        >>> sdp = CongruenceSDP(N=2, nloc=0)
        >>> sdp.add_cong(np.eye(2)[None], [1.0], np.eye(2)[None])
        >>> sdp.groups[0].d
        2
        """
        L = np.asarray(L, float)
        k, _, d = L.shape
        idx, F = self._check_locals(k, d, idx, F)
        self.groups.append(_Group("cong", L, None, sgn, G, idx, F))

    def add_rows(self, A, g):
        """Add linear rows A y - g >= 0 (A over all variables y; the
        epigraph rows of the master's objective, an extension beyond the
        paper).

        Parameters
        ----------
        A : array_like, shape (r, nvar)
            Row coefficients.
        g : array_like, shape (r,)
            Right-hand sides.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
        >>> sdp = CongruenceSDP(N=1, nloc=1)
        >>> sdp.add_rows([[0.0, 1.0]], [2.0])          # z >= 2
        >>> sdp.nrows
        1
        """
        A = np.atleast_2d(np.asarray(A, float))
        if A.shape[1] != self.nvar:
            raise ModelError(f"CongruenceSDP.add_rows: rows have "
                             f"{A.shape[1]} columns, expected {self.nvar}.")
        self._rows.append(A)
        self._g.append(np.asarray(g, float).ravel())

    @property
    def nrows(self):
        """Number of linear rows."""
        return int(sum(len(g) for g in self._g))

    def trace_objective(self, weight=1.0):
        """c with c'y = weight * trace(M) (the regulariser of the master's
        objective, an extension beyond the paper).

        Parameters
        ----------
        weight : float
            Multiplier of the trace.

        Returns
        -------
        ndarray

        Examples
        --------
        >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
        >>> CongruenceSDP(N=2, nloc=1).trace_objective().tolist()
        [1.0, 0.0, 1.0, 0.0]
        """
        c = np.zeros(self.nvar)
        c[:self.nM][self.sv.diag] = weight
        return c

    # -- the operator ------------------------------------------------------------
    def _apply(self, y):
        M = self.sv.mat(y[:self.nM])
        return [g.apply(M, y) for g in self.groups]

    def _adjoint(self, Ys, ylp=None):
        out = np.zeros(self.nvar)
        GM = np.zeros((self.N, self.N))
        for g, Y in zip(self.groups, Ys):
            GM += g.adjoint_M(Y)
            g.adjoint_loc(Y, out)
        out[:self.nM] += self.sv.of(GM)
        if ylp is not None and self._A is not None:
            out += self._A.T @ ylp
        return out

    def _schur(self, Xs, Sis, xs, ss):
        N, nM = self.N, self.nM
        H = np.zeros((self.nvar, self.nvar))
        Ps, Qs = [], []
        for g, X, Si in zip(self.groups, Xs, Sis):
            P, Q = g.schur_terms(X, Si)
            Ps.extend(P)
            Qs.extend(Q)
            nl = g.idx.shape[1]
            if not nl:
                continue
            # M-local: gradient of tr(A_M(dM) X F_i S^-1)
            Y = X[:, None] @ g.F @ Si[:, None]               # (k, nl, d, d)
            GM = g.adjoint_M(Y)                               # (k, nl, N, N)
            cross = self.sv.of(GM)                            # (k, nl, nM)
            # local-local: tr(F_i X F_l S^-1)
            LL = np.einsum("kaij,kbji->kab", Y, g.F)
            if g.unique:
                # every local appears once in the group: plain indexing
                cols = g.idx.ravel()
                H[:nM, cols] += cross.reshape(-1, nM).T
                H[cols[:, None], cols[None, :]] += blockdiag(LL)
                continue
            for a in range(nl):
                np.add.at(H, (slice(0, nM), g.idx[:, a]), cross[:, a].T)
            ii = np.repeat(g.idx[:, :, None], nl, axis=2)
            jj = np.repeat(g.idx[:, None, :], nl, axis=1)
            np.add.at(H, (ii.ravel(), jj.ravel()), LL.ravel())
        if Ps:
            P = np.concatenate(Ps).reshape(-1, N * N)
            Q = np.concatenate(Qs).reshape(-1, N * N)
            # sum_k tr(dM P_k dM Q_k) = sum dM_ab P_bc dM_cd Q_da:
            # T[(a, b), (c, d)] = sum_k Q_k[d, a] P_k[b, c]
            R = (Q.T @ P).reshape(N, N, N, N)               # [d, a, b, c]
            T = R.transpose(1, 2, 3, 0).reshape(N * N, N * N)
            T = 0.5 * (T + T.T)
            H[:nM, :nM] += self.sv.reduce(T)
        H[nM:, :nM] = H[:nM, nM:].T
        if self._A is not None:
            # the linear rows are sparse (a few entries each)
            K = (self._A.T @ sps.diags(xs / ss) @ self._A).tocoo()
            np.add.at(H, (K.row, K.col), K.data)
        return H

    # -- the method --------------------------------------------------------------
    def solve(self, c, *, tol=None, max_iter=None, accept=None, start=None,
              shift=None):
        """Minimise c'y over the blocks and rows added so far (Mehrotra's
        predictor-corrector, HKM direction; the master problem of
        ``docs/scale.md``, an extension beyond the paper).

        Parameters
        ----------
        c : array_like, shape (nvar,)
            Objective.
        tol : float, optional
            Relative gap and infeasibility at which to stop (default
            ``defaults['block_sdp.tol']``).
        max_iter : int, optional
            Iteration cap (default ``defaults['block_sdp.max_iter']``).
        accept : float, optional
            A run that stalls before ``tol`` (rounding in the Schur
            complement near the optimum) returns its best iterate as
            "inaccurate" when its relative gap and infeasibilities are
            below this (default ``defaults['block_sdp.accept']``).
        start : tuple, optional
            A warm start: ``last_iterate`` (y, S's, X's, s, x) of a solve
            of a problem of the same shape (e.g. the master at the
            previous lambda of a search); the S's and X's are shifted by
            ``shift`` times the cold start's scale times I (default
            `_WARM_SHIFT`).  Ignored when the shapes differ.  After every
            solve ``self.last_iterate`` holds the final iterate.
        shift : float, optional
            See ``start``.

        Returns
        -------
        SDPResult

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
        >>> sdp = CongruenceSDP(N=1, nloc=0)
        >>> sdp.add_lyap([[[-1.0]]], [[[-1.0]]], [[[0.5]]])  # 2M >= 0.5
        >>> float(np.round(sdp.solve([1.0]).M[0, 0], 6))
        0.25
        """
        t0 = time.perf_counter()
        tol = float(get_default("block_sdp.tol", tol))
        max_iter = int(get_default("block_sdp.max_iter", max_iter))
        accept = float(get_default("block_sdp.accept", accept))
        c = np.asarray(c, float).ravel()
        if c.shape != (self.nvar,):
            raise ModelError(f"CongruenceSDP.solve: c has {c.size} entries, "
                             f"expected {self.nvar}.")
        self._A = sps.csr_matrix(np.vstack(self._rows)) if self._rows \
            else None
        structure = self._components()
        glp = np.concatenate(self._g) if self._g else np.zeros(0)
        nlp = len(glp)
        Gs = [g.G for g in self.groups]
        dims = sum(g.k * g.d for g in self.groups) + nlp
        nG = max([1.0] + [float(np.abs(G).max()) for G in Gs if G.size]
                 + [float(np.abs(glp).max()) if nlp else 0.0])
        nc = max(1.0, float(np.abs(c).max()))
        # infeasible start: X = xi I, S = eta I, y = 0
        xi = eta = _INIT_SCALE * math.sqrt(max(nG, nc))
        y = np.zeros(self.nvar)
        Ss = [eta * np.broadcast_to(np.eye(g.d), g.G.shape).copy()
              for g in self.groups]
        Xs = [xi * np.broadcast_to(np.eye(g.d), g.G.shape).copy()
              for g in self.groups]
        xs = np.full(nlp, xi)
        ss = np.full(nlp, eta)
        if start is not None and _same_shapes(start, y, Ss, Xs, xs, ss):
            # warm start: the iterate of a neighbouring problem, pushed
            # into the interior by shift * xi I
            d = (_WARM_SHIFT if shift is None else float(shift)) * xi
            y = np.array(start[0], float)
            Ss = [S + d * np.eye(S.shape[-1]) for S in start[1]]
            Xs = [X + d * np.eye(X.shape[-1]) for X in start[2]]
            xs, ss = start[3] + d, start[4] + d
        with np.errstate(all="ignore"):
            y, status, it, gap, pinf, dinf, best = self._iterate(
                c, y, Ss, Xs, xs, ss, Gs, glp, nG, nc, dims, tol, max_iter,
                accept, structure)
        if status != "solved" and best is not None:
            _, y, gap, pinf, dinf = best
            if max(gap, pinf, dinf) < accept:
                status = "inaccurate"
        return SDPResult(y, self.sv.mat(y[:self.nM]), status, it, gap, pinf,
                         dinf, time.perf_counter() - t0)

    def _iterate(self, c, y, Ss, Xs, xs, ss, Gs, glp, nG, nc, dims, tol,
                 max_iter, accept, structure):
        nlp = len(glp)
        status, it = "max_iter", 0
        gap = pinf = dinf = np.inf
        best = None
        scores = []
        limit = _DIVERGE * max(nG, nc)
        cholX = None
        for it in range(1, max_iter + 1):
            if not (np.all(np.isfinite(y)) and np.abs(y).max(initial=0.0)
                    < limit and all(np.abs(X).max() < limit for X in Xs)):
                status = "diverged"
                break
            AY = self._apply(y)
            Rp = [a - G - S for a, G, S in zip(AY, Gs, Ss)]
            rp = (self._A @ y - glp - ss) if nlp else np.zeros(0)
            Rd = c - self._adjoint(Xs, xs if nlp else None)
            pobj = float(c @ y)
            dobj = float(sum(np.einsum("kij,kij->", G, X)
                             for G, X in zip(Gs, Xs)) + glp @ xs)
            mu = (sum(np.einsum("kij,kji->", X, S) for X, S in zip(Xs, Ss))
                  + xs @ ss) / dims
            pinf = max([float(np.abs(r).max()) for r in Rp if r.size]
                       + [float(np.abs(rp).max()) if nlp else 0.0]) / (1 + nG)
            dinf = float(np.abs(Rd).max()) / (1 + nc)
            gap = abs(pobj - dobj) / (1 + abs(pobj) + abs(dobj))
            logger.debug("block_sdp %3d: p %.9e d %.9e gap %.1e pinf %.1e "
                         "dinf %.1e mu %.1e", it, pobj, dobj, gap, pinf,
                         dinf, mu)
            score = max(gap, pinf, dinf)
            if best is None or score < best[0]:
                best = (score, y.copy(), gap, pinf, dinf)
            scores.append(best[0])
            if gap < tol and pinf < tol and dinf < tol:
                status = "solved"
                break
            if (len(scores) > _STALL_ITERS
                    and best[0] < accept
                    and best[0] > _STALL_GAIN * scores[-1 - _STALL_ITERS]):
                # near the optimum and no longer improving (rounding in the
                # Schur complement limits the dual residual)
                status = "stalled"
                break
            try:
                # inverse Cholesky factors for the step lengths (X's from
                # the centrality check of the last step when it ran).
                # S^-1 from inv(S), not LiS' LiS: measured, the latter
                # took 51/48 instead of 38/37 iterations on the 200x12
                # masters at tol 1e-8.
                LiS = [inv_chol(S) for S in Ss]
                LiX = [inv_chol(X) for X in Xs] if cholX is None else \
                    [np.linalg.inv(L) for L in cholX]
                Sis = [np.linalg.inv(S) for S in Ss]
                H = self._schur(Xs, Sis, xs, ss)
                cf = regularised_factor(H, structure)

                lin = (Xs, Sis, xs, ss, Rp, rp, Rd, cf)
                sigma, dX, dS, dxl, dsl = self._predictor(lin, LiS, LiX, Ss,
                                                          mu, dims)
                dy, dS, dX, dsl, dxl = self._corrector(lin, sigma, mu, dX,
                                                       dS, dxl, dsl)
                ap = min(1.0, _STEP_FRACTION * step_length(
                    LiS, dS, ss, dsl, cap=False))
                ad = min(1.0, _STEP_FRACTION * step_length(
                    LiX, dX, xs, dxl, cap=False))
                logger.debug("block_sdp: sigma %.2e, steps %.3f %.3f", sigma,
                             ap, ad)
                if max(ap, ad) < _MIN_STEP:
                    status = "stalled"
                    break
                ap, Ss, Xs, ss, xs, cholX = step_to(Ss, Xs, ss, xs, dS, dX,
                                                     dsl, dxl, ap, ad, dims)
                y = y + ap * dy
            except (np.linalg.LinAlgError, ValueError):
                # lost definiteness to rounding near the optimum
                status = "stalled"
                break
        self.last_iterate = (y, Ss, Xs, xs, ss)
        return y, status, it, gap, pinf, dinf, best

    def _direction(self, lin, Ts, rc, refine=_REFINE):
        """The Newton direction (dy, dS, dX, dsl, dxl) of one iteration
        for the complementarity right-hand sides ``Ts`` (times S^-1, Rc
        S^-1, formed without the product X S, which loses the small
        eigenvalues near the optimum) and ``rc`` of the rows; ``lin`` is
        the iteration's (Xs, Sis, xs, ss, Rp, rp, Rd, factored H)."""
        Xs, Sis, xs, ss, Rp, rp, Rd, cf = lin
        nlp = len(xs)
        rhs = self._adjoint([T - X @ R @ Si for T, X, R, Si in
                             zip(Ts, Xs, Rp, Sis)],
                            ((rc - xs * rp) / ss) if nlp else None)
        dy = cf.solve(rhs - Rd)
        for _ in range(refine):
            # iterative refinement through the operator itself
            # (H is ill-conditioned near the optimum)
            dA = self._apply(dy)
            Hdy = self._adjoint(
                [X @ a @ Si for X, a, Si in zip(Xs, dA, Sis)],
                (xs / ss) * (self._A @ dy) if nlp else None)
            dy = dy + cf.solve(rhs - Rd - Hdy)
        dA = self._apply(dy)
        dS = [a + r for a, r in zip(dA, Rp)]
        dX = [T - X @ d @ Si for T, X, d, Si in
              zip(Ts, Xs, dS, Sis)]
        dX = [0.5 * (D + np.swapaxes(D, 1, 2)) for D in dX]
        if nlp:
            dsl = self._A @ dy + rp
            dxl = (rc - xs * dsl) / ss
        else:
            dsl = dxl = np.zeros(0)
        return dy, dS, dX, dsl, dxl

    def _predictor(self, lin, LiS, LiX, Ss, mu, dims):
        """The affine-scaling step (sigma = 0) and the centring parameter
        sigma it gives (Mehrotra): (sigma, dX, dS, dxl, dsl)."""
        Xs, _, xs, ss = lin[:4]
        T0 = [-X for X in Xs]                  # (-X S) S^-1
        dy, dS, dX, dsl, dxl = self._direction(lin, T0, -xs * ss)
        ap = step_length(LiS, dS, ss, dsl)
        ad = step_length(LiX, dX, xs, dxl)
        mu_aff = (sum(np.einsum("kij,kji->", X + ad * a, S + ap * b)
                      for X, a, S, b in zip(Xs, dX, Ss, dS))
                  + (xs + ad * dxl) @ (ss + ap * dsl)) / dims
        sigma = min(1.0, max(0.0, mu_aff / mu)) ** 3
        return sigma, dX, dS, dxl, dsl

    def _corrector(self, lin, sigma, mu, dX, dS, dxl, dsl):
        """The centred direction with Mehrotra's second-order term of the
        predictor's (dX, dS, dxl, dsl): (dy, dS, dX, dsl, dxl)."""
        Xs, Sis, xs, ss = lin[:4]
        Ts = [sigma * mu * Si - X - a @ b @ Si
              for X, Si, a, b in zip(Xs, Sis, dX, dS)]
        rc = sigma * mu - xs * ss - dxl * dsl
        return self._direction(lin, Ts, rc)
