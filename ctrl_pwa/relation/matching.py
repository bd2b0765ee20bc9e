"""Matching equations between the concrete PWA system and its abstraction.

For every pair ``(i, j)`` of a concrete mode i and an abstraction mode j
the paper asks for matrices P and Q with (paper eqs.
(6) and (9))

    H_j = C_i P,        P F_j = A_i P + B_i Q_ij.

Design decision D3: the error state x~ = x_1 - P x_2 must not jump when
the mode changes, so ONE injective P is used for all pairs, while Q is kept
per pair.  All equations are solved jointly by (minimum-norm) least
squares, and the relative residual of each pair is checked afterwards.
The joint least squares eliminates the Q_ij pair by pair and solves a
system in vec(P) alone (Kronecker form, ``vec(A X B) = (B^T kron A)
vec(X)``, projected onto the complement of range(B_i); `_lstsq_joint`):
the same minimum-norm solution as the dense stack of all unknowns, in
O(N n^3 m^3) instead of O(N^3 n p^2 m^3) flops.  The elimination is an
implementation detail beyond the paper, which solves one pair at a time.

An abstraction is either a `control.StateSpace` (paper Theorem 1; it is
treated as ONE abstraction mode j = 0 whose region is all of R^m) or a
`~ctrl_pwa.PWASystem` (Theorem 2).
"""

from dataclasses import dataclass, field

import numpy as np

from ..config import get_default
from ..errors import DimensionError, MatchingError, ModelError
from .modes import check_compatible, check_pairs, mode_data

__all__ = ["MatchingSolution", "solve_matching", "matching_residual"]


def _default_pairs(con, abs_):
    return [(i, j) for i in range(con.nmodes) for j in range(abs_.nmodes)]


def _pair_residual(con, abs_, P, Q, pair, norms=None):
    i, j = pair
    A, B, C = con.As[i], con.Bs[i], con.Cs[i]
    F, H = abs_.As[j], abs_.Cs[j]
    Delta = A @ P + B @ Q - P @ F
    Eout = C @ P - H
    res = np.sqrt(np.linalg.norm(Delta) ** 2 + np.linalg.norm(Eout) ** 2)
    nA, nB, nF = (norms if norms is not None else
                  (np.linalg.norm(A, 2), np.linalg.norm(B, 2),
                   np.linalg.norm(F, 2)))
    scale = max(1.0, np.linalg.norm(H),
                nA * np.linalg.norm(P),
                nB * np.linalg.norm(Q),
                np.linalg.norm(P) * nF)
    return Delta, Eout, float(res / scale)


def _spectral_norms(con, abs_, pairs):
    """``pair -> (||A_i||_2, ||B_i||_2, ||F_j||_2)`` by one batched SVD per
    kind (the same values, bit for bit, as `numpy.linalg.norm(X, 2)` matrix
    by matrix, which cost 3 SVD calls per pair); None when a matrix is
    empty."""
    if not (con.nstates and con.ninputs and abs_.nstates):
        return {pr: None for pr in pairs}
    used = sorted({i for i, _ in pairs})
    usedj = sorted({j for _, j in pairs})
    nA = np.linalg.norm(np.stack([con.As[i] for i in used]), 2, axis=(1, 2))
    nB = np.linalg.norm(np.stack([con.Bs[i] for i in used]), 2, axis=(1, 2))
    nF = np.linalg.norm(np.stack([abs_.As[j] for j in usedj]), 2,
                        axis=(1, 2))
    ia = {i: k for k, i in enumerate(used)}
    ja = {j: k for k, j in enumerate(usedj)}
    return {(i, j): (nA[ia[i]], nB[ia[i]], nF[ja[j]]) for i, j in pairs}


def _check_injective(P, rtol, origin):
    m = P.shape[1]
    s = np.linalg.svd(P, compute_uv=False)
    if s.size < m or s[-1] <= rtol * max(s[0], np.finfo(float).tiny):
        smin = s[-1] if s.size else 0.0
        raise MatchingError(
            f"{origin} P is not injective (sigma_min = {smin:.3g}, "
            f"sigma_max = {s[0] if s.size else 0.0:.3g}, rank < m = {m}); "
            "x_2 would not be determined by x_1 = P x_2.  Choose an "
            "abstraction whose output map H_j has full column rank, or pass "
            "an injective P (rank m).", residual=float(smin))


#: Rows of the stacked reduced system per QR update of `_lstsq_joint`: the
#: R factor is updated chunk by chunk, so memory stays O(chunk * n m)
#: whatever the number of pairs.
_QR_CHUNK_ROWS = 8192
#: Safety factor of the rank decisions of `_lstsq_joint` (see there).
_RANK_MARGIN = 1e3


def _lstsq_joint_dense(con, abs_, pairs, info=None):
    """Stack every pair's equations in Kronecker form and solve them.

    The dense minimum-norm least squares of all unknowns (vec P, vec Q_ij
    for every pair) at once: a matrix of sum_ij (k + n) m rows and
    n m + N p m columns.  Kept as the fallback of `_lstsq_joint` for the
    near rank-deficient cases where the structured solve cannot decide
    the rank as this one does (and as the reference of the tests and of
    benchmarks/bench_matching.py).
    """
    n, m, p = con.nstates, abs_.nstates, con.ninputs
    nP, nQ = n * m, p * m
    nunk = nP + nQ * len(pairs)
    rows, rhs = [], []
    Im = np.eye(m)
    for k, (i, j) in enumerate(pairs):
        A, B, C = con.As[i], con.Bs[i], con.Cs[i]
        F, H = abs_.As[j], abs_.Cs[j]
        kk = C.shape[0]
        # C_i P = H_j   ->  (I_m kron C_i) vec(P) = vec(H_j)
        blk = np.zeros((kk * m, nunk))
        blk[:, :nP] = np.kron(Im, C)
        rows.append(blk)
        rhs.append(H.reshape(-1, order="F"))
        # A_i P - P F_j + B_i Q_ij = 0
        blk = np.zeros((n * m, nunk))
        blk[:, :nP] = np.kron(Im, A) - np.kron(F.T, np.eye(n))
        blk[:, nP + k * nQ: nP + (k + 1) * nQ] = np.kron(Im, B)
        rows.append(blk)
        rhs.append(np.zeros(n * m))
    M = np.vstack(rows)
    b = np.concatenate(rhs)
    sol = np.linalg.lstsq(M, b, rcond=None)[0]
    P = sol[:nP].reshape((n, m), order="F")
    Q = {pr: sol[nP + k * nQ: nP + (k + 1) * nQ].reshape((p, m), order="F")
         for k, pr in enumerate(pairs)}
    if info is not None:
        info["solver"] = "dense"
    return P, Q


def _kron_blocks(X, Y, F):
    """``I_m kron X_k - F_k^T kron Y_k`` for a batch k, shape
    (K, m r, m s) for X_k, Y_k of shape (r, s) and F_k of shape (m, m);
    with ``F = 0`` it is ``I_m kron X_k``.  vec is column-major, so the
    block maps vec(P) to vec(X_k P - Y_k P F_k)."""
    K, r, s = X.shape
    m = F.shape[1]
    eye = np.eye(m)
    T = (eye[None, :, None, :, None] * X[:, None, :, None, :]
         - F.transpose(0, 2, 1)[:, :, None, :, None] * Y[:, None, :, None, :])
    return T.reshape(K, m * r, m * s)


def _r_factor(blocks, ncols):
    """R factor of the vertical stack of ``blocks`` (an iterable of 2-D
    arrays with ``ncols`` columns), updated chunk by chunk by Householder
    QR (``R <- qr([R; chunk])``): the same R, up to the signs of its rows,
    as one QR of the whole stack, in O(chunk) memory."""
    R = np.zeros((0, ncols))
    buf, nbuf = [], 0
    for blk in blocks:
        buf.append(blk)
        nbuf += blk.shape[0]
        if nbuf >= _QR_CHUNK_ROWS:
            R = np.linalg.qr(np.vstack([R] + buf), mode="r")
            buf, nbuf = [], 0
    if buf:
        R = np.linalg.qr(np.vstack([R] + buf), mode="r")
    return R


def _lstsq_joint(con, abs_, pairs, info=None):
    """Minimum-norm least squares of all pairs' matching equations for
    (P, Q_ij), by eliminating the Q_ij (an extension beyond the paper, an
    implementation detail of D3).

    Solves the same problem as `_lstsq_joint_dense`, the minimum-norm
    solution of

        min_{P, Q}  sum_(i,j) ||C_i P - H_j||_F^2
                              + ||A_i P - P F_j + B_i Q_ij||_F^2

    (paper eqs. (6), (9) in
    least squares), without the dense Kronecker matrix of
    sum (k + n) m rows and n m + N p m columns.

    Parameters
    ----------
    con, abs_ : ModeData
        Concrete modes (A_i, B_i, C_i) and abstraction modes (F_j, H_j).
    pairs : list of (i, j)
        Checked, distinct, 0-based pairs.
    info : dict, optional
        Filled with ``"solver"`` (``"structured"`` or ``"dense"``),
        ``"null_dim"`` (dimension of the set of least-squares P) and, for
        the dense fallback, ``"reason"``.

    Returns
    -------
    P : ndarray (n, m)
    Q : dict
        ``(i, j) -> ndarray (p, m)``.

    Notes
    -----
    Let ``B_i = U_i S_i V_i^T`` (SVD, rank r_i), ``B_i^+`` its
    pseudo-inverse, ``W_i`` the last n - r_i rows of ``U_i^T`` (an
    orthonormal basis of range(B_i)^perp) and ``G_ij(P) = B_i^+ (A_i P -
    P F_j)``.  For a fixed P the pair's term is smallest exactly for
    ``Q_ij = -G_ij(P) + Z`` with the columns of Z in null(B_i), and its
    minimum is ``||W_i (A_i P - P F_j)||_F^2``.  Hence the least-squares
    solutions are

    1. P in argmin  sum ||C_i P - H_j||^2 + ||W_i A_i P - W_i P F_j||^2,
       a system in vec(P) alone, n m columns, sum (k + n - r_i) m rows
       (the stacked ``I kron C_i`` and ``I kron W_i A_i - F_j^T kron
       W_i``); it is reduced to its R factor by chunked QR and solved by
       the SVD of R (size n m);
    2. Q_ij = -G_ij(P) + Z_ij.

    The norm ||P||^2 + sum ||Q_ij||^2 = ||P||^2 + sum ||G_ij(P)||^2 +
    ||Z_ij||^2 (G_ij(P) lies in range(B_i^T), orthogonal to Z_ij), so the
    minimum-norm solution has Z_ij = 0 and, when step 1 leaves P free
    (P = P_0 + N y, N an orthonormal basis of the null space), y
    minimising ||P||^2 + sum ||G_ij(P)||^2: a least-squares problem in y
    with full column rank (its matrix [I; G_ij] N has singular values
    >= 1).  The cost is O(N n^3 m^3) flops for the R factor and
    O(N n^2 (m + p)) for the rest (m, the abstraction's dimension, is
    small).

    Rank decisions.  ``numpy.linalg.lstsq`` on the dense matrix M drops
    the singular values below ``tau = eps max(M.shape) sigma_max(M)``.
    Here a singular value of a B_i or of the reduced system counts as zero
    at or below ``tau_lo = eps max(M.shape) max(||M_P||, max ||B_i||)``
    (M_P: the columns of M that act on vec(P); tau_lo <= tau), and as
    nonzero above ``tau_hi = _RANK_MARGIN eps max(M.shape)
    sqrt(||M_P||^2 + max ||B_i||^2)`` (tau_hi >= 1000 tau).  One in
    between is a rank the dense solve decides by rounding: then the dense
    solve itself is used (``info["solver"] == "dense"``, ``info["reason"]``
    says why), so the answer is the old one.  Exact zeros (B_i = 0, a
    rank-deficient B_i, p > n, a P left free) are decided alike by both.
    The dense solve's singular values are not exactly those of the B_i and
    of the reduced system (the coupling through A_i P - P F_j can make
    them smaller), so the rule is not a proof that the two truncate alike;
    on the random families of tests/test_matching_scale.py (P of condition
    up to 1e4, B_i scaled by 1e-3..1e3 and of condition 1e3) the two agree
    to 2 eps cond(M) and the fallback was never needed.
    """
    n, m, p = con.nstates, abs_.nstates, con.ninputs
    kk = con.noutputs
    K = len(pairs)
    nP = n * m
    eps = np.finfo(float).eps
    maxdim = max(K * (kk + n) * m, nP + K * p * m)
    ii = np.array([i for i, _ in pairs], dtype=int)
    jj = np.array([j for _, j in pairs], dtype=int)
    used = np.unique(ii)
    pos = np.full(con.nmodes, -1, dtype=int)
    pos[used] = np.arange(used.size)
    ki = pos[ii]                               # pair -> row of the stacks
    As = np.stack([con.As[i] for i in used])
    Bs = np.stack([con.Bs[i] for i in used])
    Cs = np.stack([con.Cs[i] for i in used])
    Fs = np.stack(abs_.As)
    Hs = np.stack(abs_.Cs)
    per = (kk + n) * m                     # rows of a pair in M
    step = max(1, _QR_CHUNK_ROWS // max(1, per))
    zeros_mm = np.zeros((step, m, m))
    eyes = np.broadcast_to(np.eye(n), (step, n, n))

    # per concrete mode: SVD of B_i, the complement W_i of range(B_i) (as
    # rows of U_i^T with the range rows zeroed: one shape for every rank)
    if p and n:
        U, s, Vt = np.linalg.svd(Bs, full_matrices=True)
    else:
        U = np.broadcast_to(np.eye(n), (used.size, n, n)).copy()
        s = np.zeros((used.size, 0))
        Vt = np.broadcast_to(np.eye(p), (used.size, p, p)).copy()

    # ||M_P||: M_P^T M_P = sum_k (I kron C_i)^T (I kron C_i) + D_k^T D_k,
    # D_k = I kron A_i - F_j^T kron I (its largest eigenvalue is accurate
    # to eps relative, which is all the rank thresholds need)
    gram = np.zeros((nP, nP))
    for c0 in range(0, K, step):
        kis, jjs = ki[c0:c0 + step], jj[c0:c0 + step]
        nk = kis.size
        D = _kron_blocks(As[kis], eyes[:nk], Fs[jjs])
        Co = _kron_blocks(Cs[kis], Cs[kis], zeros_mm[:nk])
        D, Co = D.reshape(-1, nP), Co.reshape(-1, nP)
        gram += D.T @ D + Co.T @ Co
    normMP = float(np.sqrt(max(np.linalg.eigvalsh(gram)[-1], 0.0))) \
        if nP else 0.0
    normB = float(s.max()) if s.size else 0.0
    tau_lo = eps * maxdim * max(normMP, normB)
    tau_unit = eps * maxdim * np.hypot(normMP, normB)

    keep_B = s > tau_lo                                  # (modes, min(n,p))
    rank = keep_B.sum(axis=1)
    sinv = np.where(keep_B, 1.0 / np.where(keep_B, s, 1.0), 0.0)
    r0 = s.shape[1]
    # B_i^+ = V_i S_i^+ U_i^T (only the first min(n, p) rows/cols matter)
    Bp = np.einsum("kba,kb,kcb->kac", Vt[:, :r0, :], sinv, U[:, :, :r0])
    mask = (np.arange(n)[None, :] >= rank[:, None]).astype(float)
    W = mask[:, :, None] * U.transpose(0, 2, 1)          # (modes, n, n)
    WA = W @ As
    BpA = Bp @ As

    tau_hi = _RANK_MARGIN * tau_unit
    gray = keep_B & (s < tau_hi)
    if gray.any():
        mode = int(used[np.argwhere(gray)[0, 0]])
        return _dense_fallback(
            con, abs_, pairs, info,
            f"a singular value of B_i (mode {mode}) is too close to the "
            "rank threshold of the dense solve")

    # step 1: the reduced system in vec(P), [L | b], by chunked QR

    def blocks():
        for c0 in range(0, K, step):
            kis, jjs = ki[c0:c0 + step], jj[c0:c0 + step]
            nk = kis.size
            Lout = _kron_blocks(Cs[kis], Cs[kis], zeros_mm[:nk])
            hout = Hs[jjs].transpose(0, 2, 1).reshape(nk, kk * m, 1)
            Ldyn = _kron_blocks(WA[kis], W[kis], Fs[jjs])
            blk = np.concatenate(
                [np.concatenate([Lout, hout], axis=2),
                 np.concatenate([Ldyn, np.zeros((nk, n * m, 1))], axis=2)],
                axis=1)
            yield blk.reshape(nk * per, nP + 1)

    Raug = _r_factor(blocks(), nP + 1)
    R, c = Raug[:, :nP], Raug[:, nP]
    Ur, sig, Vrt = np.linalg.svd(R, full_matrices=True)
    sig = np.concatenate([sig, np.zeros(nP - sig.size)])
    keep = sig > tau_lo
    if np.any(keep & (sig < tau_hi)):
        return _dense_fallback(
            con, abs_, pairs, info,
            "a singular value of the system in P is too close to the rank "
            "threshold of the dense solve")
    nk = int(keep.sum())
    p0 = Vrt[:nk].T @ ((Ur[:, :nk].T @ c) / sig[:nk])
    Nul = Vrt[nk:].T                                     # (nP, d)
    if Nul.shape[1]:
        # P = p0 + N y with y minimising ||p||^2 + sum ||G_ij p||^2,
        # G_ij = I kron (B_i^+ A_i) - F_j^T kron B_i^+
        d = Nul.shape[1]
        stepg = max(1, _QR_CHUNK_ROWS // max(1, p * m))
        base = np.concatenate([Nul, p0[:, None]], axis=1)

        def gblocks():
            yield base
            for c0 in range(0, K, stepg):
                kis, jjs = ki[c0:c0 + stepg], jj[c0:c0 + stepg]
                G = _kron_blocks(BpA[kis], Bp[kis], Fs[jjs])
                yield (G @ base).reshape(-1, d + 1)

        Rg = _r_factor(gblocks(), d + 1)
        y = np.linalg.solve(Rg[:d, :d], -Rg[:d, d])
        vecP = p0 + Nul @ y
    else:
        vecP = p0
    P = vecP.reshape((n, m), order="F")
    # step 2: Q_ij = B_i^+ (P F_j - A_i P)
    Qs = Bp[ki] @ (P[None] @ Fs[jj] - As[ki] @ P[None])
    Q = {pr: Qs[k] for k, pr in enumerate(pairs)}
    if info is not None:
        info["solver"] = "structured"
        info["null_dim"] = int(nP - nk)
    return P, Q


def _dense_fallback(con, abs_, pairs, info, reason):
    if info is not None:
        info["reason"] = reason
    return _lstsq_joint_dense(con, abs_, pairs, info)


def _solve_Q(con, abs_, P, pair):
    i, j = pair
    A, B = con.As[i], con.Bs[i]
    F = abs_.As[j]
    return np.linalg.lstsq(B, P @ F - A @ P, rcond=None)[0]


@dataclass(frozen=True, eq=False)
class MatchingSolution:
    """Solution of the matching equations (paper eq.
    (9)) with one common P (D3).

    Attributes
    ----------
    P : ndarray, shape (n, m)
        Common injective map, x_1 ~ P x_2.
    Q : dict
        ``(i, j) -> ndarray (p, m)``, one Q_ij per pair.
    residuals : dict
        ``(i, j) -> float``, relative residual of the pair (see
        `solve_matching`).
    pairs : list of tuple
        The pairs that were solved, 0-based.
    exact : bool
        Whether every residual was checked against ``rtol``.
    meta : dict
        Extra information (free-form).  `solve_matching` with P not given
        sets ``"solver"`` (``"structured"``, or ``"dense"`` when a rank
        was too close to its threshold, with ``"reason"``) and
        ``"null_dim"`` (dimension of the set of least-squares P).

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from ctrl_pwa import solve_matching
    >>> conc = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    >>> sol = solve_matching(conc, ct.ss(0, 1, 1, 0))
    >>> sol.pairs, (np.round(sol.P.ravel(), 12) + 0.0).tolist()
    ([(0, 0)], [1.0, 0.0])
    """

    P: np.ndarray
    Q: dict
    residuals: dict
    pairs: list
    exact: bool = True
    meta: dict = field(default_factory=dict)

    @property
    def max_residual(self):
        """Largest relative residual over the pairs."""
        return max(self.residuals.values())


def solve_matching(concrete, abstraction, P=None, pairs=None, *,
                   rtol=None, exact=True, injective_rtol=None):
    """Solve the matching equations with one common P (paper eqs.
    (6), (9); D3).

    For each pair ``(i, j)``: ``H_j = C_i P`` and
    ``P F_j = A_i P + B_i Q_ij``.  With ``P=None`` all equations are solved
    jointly for vec(P) and every vec(Q_ij) by minimum-norm least squares
    (Kronecker form ``vec(A X B) = (B^T kron A) vec(X)``).  The Q_ij are
    eliminated pair by pair (projection onto the complement of range(B_i),
    an extension beyond the paper; see `_lstsq_joint`), which leaves a
    system of n m unknowns: O(N n^3 m^3) flops for N pairs, the same
    solution as the dense stack of all N p m + n m unknowns, which is
    still used when a rank is too close to its threshold to decide
    (``meta["solver"]`` says which).  With a given P only the Q_ij are
    solved, pair by pair.

    The relative residual of a pair is
    ``||[C_i P - H_j, A_i P + B_i Q_ij - P F_j]||_F / max(1, ||data||)``
    where ``||data||`` is the largest of ``||H_j||_F``,
    ``||A_i|| ||P||_F``, ``||B_i|| ||Q_ij||_F`` and ``||P||_F ||F_j||``.

    Parameters
    ----------
    concrete : PWASystem or control.StateSpace
        Concrete system, modes (A_i, B_i, C_i).
    abstraction : control.StateSpace or PWASystem
        Abstraction, modes (F_j, G_j, H_j).  A StateSpace is the single
        mode j = 0.
    P : array_like (n, m), optional
        Fix the common map; it must be finite and injective.
    pairs : list of (i, j), optional
        Pairs to match (0-based).  Default: every ``(i, j)`` (for a linear
        abstraction every ``(i, 0)``).  For a PWA abstraction pass the
        admissible pairs.
    rtol : float, optional
        Largest accepted relative residual; default
        ``defaults["matching.rtol"]`` (`~ctrl_pwa.tolerances.MATCHING_RTOL`),
        read at call time.
    exact : bool, keyword-only
        With ``exact=False`` the least-squares solution is returned without
        checking the residuals (used with ``switching="own"``, where
        mismatched pairs keep their residual Delta_ij in the joint B1).
        P must still be injective.
    injective_rtol : float, keyword-only, optional
        P is injective when sigma_min > injective_rtol * sigma_max; default
        ``defaults["matching.injective_rtol"]``
        (`~ctrl_pwa.tolerances.INJECTIVE_RTOL`).

    Returns
    -------
    MatchingSolution

    Raises
    ------
    MatchingError
        A pair's residual exceeds ``rtol`` (the worst pair is named, with
        ``.pair`` and ``.residual``), or P is not injective.
    DimensionError
        P has the wrong shape, or the systems do not fit together.

    Examples
    --------
    Paper Case 1 in one dimension: a triple integrator tracked by a single
    integrator gives P = [1, 0, 0]^T and Q = 0.

    >>> import numpy as np, control as ct
    >>> from ctrl_pwa import solve_matching
    >>> A = np.diag([1.0, 1.0], k=1)
    >>> conc = ct.ss(A, [[0], [0], [1]], [[1, 0, 0]], 0)
    >>> sol = solve_matching(conc, ct.ss(0, 1, 1, 0))
    >>> (np.round(sol.P.ravel(), 10) + 0.0).tolist()
    [1.0, 0.0, 0.0]
    >>> round(float(abs(sol.Q[0, 0]).max()), 10)
    0.0
    """
    rtol = get_default("matching.rtol", rtol)
    injective_rtol = get_default("matching.injective_rtol", injective_rtol)
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    check_compatible(con, abs_)
    n, m = con.nstates, abs_.nstates
    pairs = _default_pairs(con, abs_) if pairs is None else pairs
    pairs = check_pairs(pairs, con, abs_)

    meta = {}
    if P is None:
        Pm, Q = _lstsq_joint(con, abs_, pairs, meta)
    else:
        Pm = np.array(P, dtype=float)
        if Pm.ndim == 1 and m == 1:
            Pm = Pm.reshape(-1, 1)
        if Pm.shape != (n, m):
            raise DimensionError(
                f"P has shape {Pm.shape}, expected (n, m) = ({n}, {m}) "
                "(concrete states x abstraction states).")
        if not np.all(np.isfinite(Pm)):
            raise ModelError("P contains NaN or inf; give a finite matrix.")
        _check_injective(Pm, injective_rtol, "the given")
        Q = {pr: _solve_Q(con, abs_, Pm, pr) for pr in pairs}

    norms = _spectral_norms(con, abs_, pairs)
    residuals = {pr: _pair_residual(con, abs_, Pm, Q[pr], pr, norms[pr])[2]
                 for pr in pairs}
    if exact:
        worst = max(pairs, key=lambda pr: residuals[pr])
        r = residuals[worst]
        if not r <= rtol:
            raise MatchingError(
                _failure_message(con, abs_, Pm, worst, r, rtol, P is None,
                                 pairs, Q[worst]),
                pair=worst, residual=r,
                entries=_largest_entries(con, abs_, Pm, Q[worst], worst))
    if P is None:
        _check_injective(Pm, injective_rtol, "the least-squares")
    return MatchingSolution(P=Pm, Q=Q, residuals=residuals, pairs=pairs,
                            exact=bool(exact), meta=meta)


#: How many residual entries a MatchingError names.
_N_ENTRIES = 3

_TERMS = {"A": "A-equation P F_j = A_i P + B_i Q_ij (row: concrete state, "
               "column: abstraction state)",
          "C": "C-equation H_j = C_i P (row: output, column: abstraction "
               "state)"}


def _largest_entries(con, abs_, P, Q, pair):
    """The largest entries of the two matching residuals of ``pair``:
    a list of ``(term, pair, row, column, value)`` with term "A" for
    A_i P + B_i Q_ij - P F_j and "C" for C_i P - H_j, largest first."""
    Delta, Eout, _ = _pair_residual(con, abs_, P, Q, pair)
    rows = [("A", pair, r, c, float(Delta[r, c]))
            for r, c in zip(*np.nonzero(Delta))]
    rows += [("C", pair, r, c, float(Eout[r, c]))
             for r, c in zip(*np.nonzero(Eout))]
    # largest first; magnitudes equal to 6 digits (the message shows 3)
    # in the order of the equations, so that rounding noise of the solve
    # cannot reorder entries that are equal in exact arithmetic
    rows.sort(key=lambda e: (-float(f"{abs(e[4]):.6g}"), e[0], e[2], e[3]))
    return [(t, p, int(r), int(c), v) for t, p, r, c, v in
            rows[:_N_ENTRIES]]


def _failure_message(con, abs_, P, pair, r, rtol, joint, pairs, Q):
    """What failed, where (the largest residual entries and the equation
    they belong to) and what to change.  The advice names only what every
    entry point that reaches here accepts (``P=``; the model's F_j, H_j):
    `solve_matching`, `match_and_pair` and `ApproximateSimulation` all
    take ``P``; only `solve_matching` takes ``exact``, so it is not
    advised."""
    i, j = pair
    kind = "linear" if abs_.linear else "PWA"
    entries = _largest_entries(con, abs_, P, Q, pair)
    where = "; ".join(f"{t}-equation [row {rr}, col {cc}] = {v:.3g}"
                      for t, _, rr, cc, v in entries)
    terms = sorted({t for t, *_ in entries})
    msg = (f"no exact matching of the {kind} abstraction for pair (i, j) = "
           f"{pair} (paper numbering ({i + 1}, {j + 1})): relative residual "
           f"{r:.3g} > rtol = {rtol:.3g}. Largest residual entries (concrete "
           f"mode {i}, abstraction mode {j}): {where}; in the "
           + " and the ".join(_TERMS[t] for t in terms) + ".")
    if joint and len(pairs) > 1:
        try:
            Ps, Qs = _lstsq_joint(con, abs_, [pair])
            alone = _pair_residual(con, abs_, Ps, Qs[pair], pair)[2]
        except Exception:  # pragma: no cover - defensive
            alone = np.inf
        if alone <= rtol:
            msg += (" This pair can be matched on its own, but not with the "
                    "same P as the other pairs (D3 needs one common P): "
                    "remove pairs that are not admissible, choose F_j "
                    "similar to A_i restricted to range(P) for every pair "
                    "sharing P, or pass P explicitly.")
            return msg
    if "C" in terms:
        msg += (" For the C-equation: choose H_j in the row space of C_i, "
                "or pass a P with C_i P = H_j.")
    if "A" in terms:
        msg += (" For the A-equation: P F_j - A_i P must lie in range(B_i); "
                "choose F_j similar to A_i restricted to an A_i-invariant "
                "subspace modulo range(B_i) (e.g. keep A_i's damping terms "
                "in F_j), or pass P explicitly.")
    return msg


def matching_residual(concrete, abstraction, P, Q, pair):
    """Residuals of the matching equations (paper eq.
    (9)) for one pair.

    Parameters
    ----------
    concrete, abstraction : PWASystem or control.StateSpace
    P : array_like (n, m)
    Q : array_like (p, m)
    pair : tuple (i, j)
        0-based concrete and abstraction modes.

    Returns
    -------
    Delta : ndarray (n, m)
        ``A_i P + B_i Q - P F_j`` (it enters the joint B1, see
        `~ctrl_pwa.joint_system`).
    output_residual : ndarray (k, m)
        ``C_i P - H_j``.

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from ctrl_pwa import matching_residual
    >>> conc = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    >>> D, E = matching_residual(conc, ct.ss(-1, 1, 1, 0), [[1], [0]],
    ...                          [[0]], (0, 0))
    >>> D.ravel().tolist(), E.ravel().tolist()
    ([1.0, 0.0], [0.0])
    """
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    (i, j), = check_pairs([pair], con, abs_)
    P = np.array(P, dtype=float).reshape(con.nstates, abs_.nstates)
    Q = np.array(Q, dtype=float).reshape(con.ninputs, abs_.nstates)
    Delta, Eout, _ = _pair_residual(con, abs_, P, Q, (i, j))
    return Delta, Eout
