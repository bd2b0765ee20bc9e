"""A proven infeasibility verdict for the block SDPs of
`ctrl_pwa.certification.block_sdp` (an extension beyond the paper; see
``docs/scale.md``, "The master problem").

When the master of constraint generation is infeasible, the
interior-point method's dual iterate X grows along a Farkas ray instead
of converging.  `prove_infeasible` turns such an X into a certificate and
checks it in floating point with rigorous rounding bounds, never trusting
the iterate:

Let ``S_j(y) = A_j(y) - G_j`` be the blocks, y = (svec M, z).  Given
multipliers X_j >= 0 on some blocks (the others 0),
``sum_j <S_j(y), X_j> = <M, R> + sum_i z_i r_i - b`` with
``R = sum_j A_j,M^*(X_j)`` (the M part of the adjoint), ``r_i = sum_j
<F_ji, X_j>`` and ``b = sum_j <G_j, X_j>``.  If

1. every X_j is proven positive semidefinite (Rump's test, `prove_psd`);
2. M >= 0 on the feasible set: a block s = +1, L = [I_N, 0], whose local
   coefficients vanish on its leading N x N block and whose G has a
   proven positive semidefinite leading N x N block (the (L1) of the
   master: Mbar - C'C - mg I >= 0);
3. -R' >= 0 is proven for every R' within the rounding bound of the
   computed R;
4. every r_i is 0 (no multiplied block holds z_i), or r_i <= 0 with its
   rounding bound and z_i >= 0 is a row of the problem (z_i - g >= 0,
   g >= 0: the W_p >= 0 rows of the master);
5. b > 0 with its rounding bound;

then a feasible y would give ``0 <= sum_j <S_j, X_j> <= -b < 0``: no y
exists.  The verdict is a proof or it is not reported; a failed check
returns ``ok = False`` and the caller falls back to another solver (a
solver failure is not infeasibility).

What it proves and what it cannot: check 3 needs R <= 0 with a margin
above rounding in every direction that R does not cancel exactly, since
M is unbounded above on the feasible set.  A ray whose R is negative
definite (every direction of M violates some (L3), e.g. a closed loop
whose every mode decays slower than lam/2) is proven.  The infeasible
masters measured on the benchmarks have rays of rank one in M instead
(R = -X_1 for the rank-one (L1) multiplier X_1 of the margin: PVTOL with
6 cells at its infeasible lambdas, R's other 13 eigenvalues within 1e-9
of 0 and of both signs; the skewed 200x12 instances likewise), where the
interior iterate's R is slightly positive along the ray's null space:
they are not proven, and fall back to Clarabel as before
(benchmarks/bench_block_sdp_stall.py measures the check at 0.01-0.07 s
per master).

Examples
--------
The master's shape in one dimension: (L1) M - 1 >= 0 and (L3)
-2M - 0.5 >= 0 have no common solution; X = 1 on the second block gives
R = -2 <= 0 and b = 0.5 > 0:

>>> import numpy as np
>>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
>>> from ctrl_pwa.certification.block_sdp_farkas import prove_infeasible
>>> sdp = CongruenceSDP(N=1, nloc=0)
>>> sdp.add_cong([[[1.0]]], [1.0], [[[1.0]]])          # M - 1 >= 0
>>> sdp.add_lyap([[[-1.0]]], [[[1.0]]], [[[0.5]]])     # -2M - 0.5 >= 0
>>> v = prove_infeasible(sdp, [np.zeros((1, 1, 1)), np.ones((1, 1, 1))])
>>> v.ok, v.b
(True, 0.5)
"""

import numpy as np

from .proof_psd import prove_psd
from .proof_rounding import gamma_bound, up_float

# Internal to the block_sdp master (reached by module path, as sdp_linalg):
# the names without an underscore are used by constraint_generation.masters.
__all__ = []


class FarkasVerdict:
    """The outcome of `prove_infeasible` (an extension beyond the paper).

    Parameters
    ----------
    ok : bool
        Whether infeasibility is proven.
    reason : str
        What failed (empty when proven).
    b : float
        The computed ``sum_j <G_j, X_j>`` (> 0 when proven).

    Examples
    --------
    >>> from ctrl_pwa.certification.block_sdp_farkas import FarkasVerdict
    >>> FarkasVerdict(False, "R not negative semidefinite", 0.0).ok
    False
    """

    def __init__(self, ok, reason, b):
        self.ok, self.reason, self.b = bool(ok), str(reason), float(b)

    def __repr__(self):
        return (f"FarkasVerdict(ok={self.ok}, reason={self.reason!r}, "
                f"b={self.b:.3e})")


def _up(x):
    """x rounded up (array): one ulp up, then one eta (covers the
    rounding of the last operation)."""
    return np.nextafter(np.asarray(x, float) * (1.0 + 2.0 ** -52), np.inf) \
        + 2.0 ** -1074


def _symmetric(X):
    """The exactly symmetric matrices of a stack (upper triangle
    mirrored)."""
    U = np.triu(X)
    return U + np.swapaxes(np.triu(X, 1), -1, -2)


def _m_nonnegative(sdp):
    """Whether a block of ``sdp`` proves M >= 0 on its feasible set
    (premise 2 of the module docstring)."""
    N = sdp.N
    for g in sdp.groups:
        if g.kind != "cong" or g.d < N:
            continue
        E = np.eye(N, g.d)
        for j in range(g.k):
            if g.sgn[j] != 1.0 or not np.array_equal(g.L[j], E):
                continue
            if g.idx.shape[1] and np.any(g.F[j][:, :N, :N] != 0):
                continue
            G = _symmetric(g.G[j][:N, :N])
            R = np.abs(G - g.G[j][:N, :N])
            if prove_psd(G, R)[0]:
                return True
    return False


def _nonnegative_locals(sdp):
    """Indices (into y) of the variables with a row z_i - g >= 0, g >= 0
    (premise 4)."""
    out = set()
    for A, g in zip(sdp._rows, sdp._g):
        A = np.atleast_2d(A)
        for r in range(A.shape[0]):
            nz = np.flatnonzero(A[r])
            if len(nz) == 1 and A[r, nz[0]] > 0 and g[r] >= 0:
                out.add(int(nz[0]))
    return out


def farkas_candidate(sdp, Xs):
    """Multipliers for `prove_infeasible` from the dual iterate ``Xs`` of
    a run that did not converge: on the "lyap" blocks (the (L3) of the
    master) X normalised and projected onto the semidefinite cone, zero
    elsewhere (the objective's blocks are not needed for a ray, and the
    (L1) multiplier would cancel R exactly, which rounding cannot prove).

    Parameters
    ----------
    sdp : CongruenceSDP
    Xs : list of ndarray
        One (k, d, d) stack per group (``last_iterate[2]``).

    Returns
    -------
    list of ndarray

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
    >>> from ctrl_pwa.certification.block_sdp_farkas import farkas_candidate
    >>> sdp = CongruenceSDP(N=1, nloc=0)
    >>> sdp.add_cong([[[1.0]]], [1.0], [[[1.0]]])
    >>> sdp.add_lyap([[[-1.0]]], [[[1.0]]], [[[0.5]]])
    >>> [X.ravel().tolist() for X in farkas_candidate(
    ...     sdp, [np.full((1, 1, 1), 3.0), np.full((1, 1, 1), 4.0)])]
    [[0.0], [1.0]]
    """
    scale = max([float(np.abs(X).max()) for X, g in zip(Xs, sdp.groups)
                 if g.kind == "lyap" and X.size] + [0.0])
    out = []
    for g, X in zip(sdp.groups, Xs):
        if g.kind != "lyap" or scale == 0.0 or not np.all(np.isfinite(X)):
            out.append(np.zeros(g.G.shape))
            continue
        w, V = np.linalg.eigh(0.5 * (X + np.swapaxes(X, 1, 2)) / scale)
        P = (V * np.maximum(w, 0.0)[:, None, :]) @ np.swapaxes(V, 1, 2)
        out.append(_symmetric(P))
    return out


def prove_infeasible(sdp, Xs):
    """Prove that the blocks and rows of ``sdp`` have no common solution,
    with the multipliers ``Xs`` (checks 1-5 of the module docstring, in
    floating point with rigorous rounding bounds; an extension beyond the
    paper).

    Parameters
    ----------
    sdp : CongruenceSDP
        The problem (its blocks and rows).
    Xs : list of ndarray
        One (k, d, d) stack of exactly symmetric multipliers per group.

    Returns
    -------
    FarkasVerdict

    Examples
    --------
    A feasible problem (M >= 1 and 2M >= 0.5) is never proven infeasible:

    >>> import numpy as np
    >>> from ctrl_pwa.certification.block_sdp import CongruenceSDP
    >>> from ctrl_pwa.certification.block_sdp_farkas import prove_infeasible
    >>> sdp = CongruenceSDP(N=1, nloc=0)
    >>> sdp.add_cong([[[1.0]]], [1.0], [[[1.0]]])
    >>> sdp.add_lyap([[[1.0]]], [[[1.0]]], [[[0.5]]])
    >>> prove_infeasible(sdp, [np.zeros((1, 1, 1)), np.ones((1, 1, 1))]).ok
    False
    """
    N, nM = sdp.N, sdp.nM
    if len(Xs) != len(sdp.groups):
        return FarkasVerdict(False, "one multiplier stack per group needed",
                             0.0)
    # 1. X_j >= 0
    for g, X in zip(sdp.groups, Xs):
        X = np.asarray(X, float)
        if X.shape != g.G.shape or not np.all(np.isfinite(X)) or \
                not np.array_equal(X, np.swapaxes(X, 1, 2)):
            return FarkasVerdict(False, "a multiplier is not a finite "
                                 "symmetric stack of the block's shape", 0.0)
        for Xj in X:
            if np.any(Xj) and not prove_psd(Xj)[0]:
                return FarkasVerdict(False, "a multiplier is not proven "
                                     "semidefinite", 0.0)
    # 2. M >= 0 on the feasible set
    if not _m_nonnegative(sdp):
        return FarkasVerdict(False, "no block proves M >= 0", 0.0)
    # 3. R = sum_j A_j,M^*(X_j) <= 0 with its rounding bound.  A product
    # of k-term inner products, summed over blocks: the error of each
    # entry is at most gamma_K times the same sum of absolute values
    # (K = inner dimensions + additions), computed rounded up and doubled.
    R = np.zeros((N, N))
    U = np.zeros((N, N))
    P = np.zeros((N, N))            # structural nonzeros of R (0/1, exact)
    b = 0.0
    Ub = 0.0
    nblk = 0
    dmax = 1
    r = {}
    ur = {}
    for g, X in zip(sdp.groups, Xs):
        X = np.asarray(X, float)
        if not np.any(X):
            continue
        nblk += g.k
        dmax = max(dmax, g.d)
        aX = np.abs(X)
        if g.kind == "lyap":
            T = g.L @ X @ g.Rt
            R += (T + np.swapaxes(T, 1, 2)).sum(0)
            aT = np.abs(g.L) @ aX @ np.abs(g.Rt)
            U += (aT + np.swapaxes(aT, 1, 2)).sum(0)
            pT = (g.L != 0) @ (X != 0).astype(float) @ (g.Rt != 0)
            P += (pT + np.swapaxes(pT, 1, 2)).sum(0)
        else:
            R += (g.sgn[:, None, None] * (g.L @ X @ g.Lt)).sum(0)
            U += (np.abs(g.L) @ aX @ np.abs(g.Lt)).sum(0)
            P += ((g.L != 0) @ (X != 0).astype(float) @ (g.Lt != 0)).sum(0)
        b += float(np.einsum("kij,kij->", g.G, X))
        Ub += float(np.einsum("kij,kij->", np.abs(g.G), aX))
        if g.idx.shape[1]:
            v = np.einsum("klij,kij->kl", g.F, X)
            av = np.einsum("klij,kij->kl", np.abs(g.F), aX)
            # structural nonzeros (0/1 counts, exact): a local with none
            # has r_i = 0 exactly, whatever underflows
            pv = np.einsum("klij,kij->kl", (g.F != 0).astype(float),
                           (X != 0).astype(float))
            for i, vi, ai, pi in zip(g.idx.ravel(), v.ravel(), av.ravel(),
                                     pv.ravel()):
                if pi == 0:
                    continue
                r[int(i)] = r.get(int(i), 0.0) + float(vi)
                ur[int(i)] = ur.get(int(i), 0.0) + float(ai)
    if nblk == 0:
        return FarkasVerdict(False, "no multiplier", 0.0)
    # (the inner products of L X R' have 2 d terms; T + T', the k blocks
    # of a group and the groups add nblk + ngroups + 2 more)
    K = 2 * dmax + 2 * nblk + 2 * len(sdp.groups) + 4
    gam = 2.0 * gamma_bound(K)
    Rs = _symmetric(R)
    E = _up(gam * _up(U) + np.abs(Rs - R)) + 2.0 ** -1074 * K
    # an entry with no nonzero term is exactly zero (no rounding, no
    # underflow): its bound is 0
    E[(P == 0) & (P.T == 0)] = 0.0
    if not prove_psd(-Rs, E)[0]:
        return FarkasVerdict(False, "-R is not proven semidefinite", b)
    # 4. the local variables
    nonneg = _nonnegative_locals(sdp)
    gl = 2.0 * gamma_bound(dmax * dmax + nblk + 2)
    for i, vi in r.items():
        err = up_float(gl * up_float(ur[i]) + 2.0 ** -1074 * K)
        if i < nM or i not in nonneg or not vi + err <= 0.0:
            return FarkasVerdict(False, f"variable {i} is not proven "
                                 "sign-compatible", b)
    # 5. b > 0
    gb = 2.0 * gamma_bound(dmax * dmax + nblk + 2)
    if not b - up_float(gb * up_float(Ub) + 2.0 ** -1074 * K) > 0.0:
        return FarkasVerdict(False, "b is not proven positive", b)
    return FarkasVerdict(True, "", b)
