"""Certificates for many pairs by constraint generation (an extension
beyond the paper; see ``docs/scale.md``).

The LMIs of paper eqs. (14) and (15) (Theorem 1) or paper eqs. (25)
and (26) (Theorem 2) with one common M (``structure="common"``)
are, for every pair p,

    (L1)  Mbar - Cbar' Cbar                          >= 0
    (L2)  Mbar - Ebar' U_p Ebar                      >  0
    (L3)  Abar' Mbar + Mbar Abar + Ebar' W_p Ebar + lambar Mbar <= 0

plus the objective's per-pair terms tau >= sum_k w_k^2 ||M^½ B_pk||^2 +
(lam/2)^2 m (see `ctrl_pwa.certify`).  With M and m fixed each pair's
(L2) and (L3) are LMIs in that pair's multipliers (U_p, W_p) alone.  So:

1. solve the problem on a *working set* of pairs (the master problem:
   (L3) of the working set, (L1) of an (L1) working set, the objective
   terms of every pair; (L2) is implied by (L1) with U_p = 0);
2. take every other pair with M, m fixed: (L1) and the objective term are
   numbers; (L3) is first tried with W_p = 0 (eigenvalues only), else by
   the pair's own small SDP in W_p;
3. the pairs that fail join the working set, worst first; repeat.

Whatever the loop does, the certificate returned holds one M for all
pairs and passes `Certificate.verify` on every pair, or it is not returned
(sound by construction).  At the end no pair outside the working set has
an objective term above the master's tau (up to
``defaults['constraint_generation.objective_rtol']``), so the objective
equals the optimum over all pairs to that tolerance: the master is a
relaxation of the full problem and its solution is feasible for it.

Pairs with identical LMI data (matrices, rows, weights) are stated once.

The degenerate lifted form
--------------------------
On a cell whose affine rows all have right-hand sides of one sign (an end
strip with one facet, or a cell containing the origin), the last diagonal
entry of (L3), -f' W f, is <= 0 with no margin, which forces the
multipliers of those rows to vanish: the lifted problem then has no
strictly feasible point and solvers return numbers that fail the
verification by about 1e-8.  When any pair is degenerate the problem is
stated in the reduced form: m = 0, the LMIs in omega only, and
multipliers only on the homogeneous rows (f_k = 0) of each cell.  This is
sound: the homogeneous rows define a cone that contains the cell, so the
S-procedure on that cone holds on the cell; an affine row's multipliers
are zero.
"""

import dataclasses
import hashlib
import logging
import math
import time
import warnings

import numpy as np

from .block_sdp import CongruenceSDP
from .certificate import Certificate, norm2
from ..cluster import (as_client, chunks_for, map_calls, map_chunks,
                       scatter_chunks)
from ..config import get_default
from ..errors import CertificateError, ModelError
from ..progress import bar as progress_bar
from .lam_search import check_positive, prove_or_repair, search_lambda
from .lmi import OBJECTIVE_TRACE_WEIGHT, SOLVER_MAX_ITERATIONS

__all__ = ["certify_constraint_generation", "ConstraintGenerationInfo",
           "AUTO_MIN_PAIRS", "CERTIFY_METHODS", "MASTERS"]

#: Allowed values of ``certify(method=...)`` (``cp.CERTIFY_METHODS``;
#: `falsify`'s are `~ctrl_pwa.hierarchy.falsification.FALSIFY_METHODS`).
CERTIFY_METHODS = ("auto", "monolithic", "constraint_generation")

#: How the master problem can be solved (``master=`` of
#: `certify_constraint_generation`).
MASTERS = ("ipm", "clarabel", "cvxpy")

logger = logging.getLogger(__name__)

#: ``certify(method="auto")`` uses constraint generation from this many
#: pairs on (a count, measured with benchmarks/bench_scale.py: below it one
#: problem with every pair is solved faster than the rounds of the loop,
#: 0.3-0.8x at 10-50 pairs).  Below it `certify` keeps its monolithic path,
#: which also handles per-pair M, per-pair rates and badly scaled data
#: (docs/solvers.md).
AUTO_MIN_PAIRS = 40

# The weight of the trace regulariser and the iteration cap of one
# interior-point solve are the monolithic problem's (lmi.py:
# OBJECTIVE_TRACE_WEIGHT, SOLVER_MAX_ITERATIONS): the two objectives are
# the same function.

#: Outside pairs are accepted when their (L1), (L3) eigenvalue margins are
#: at least -this fraction of the verification tolerance (so that the final
#: `Certificate.verify` passes with room to spare; a ratio).
_ACCEPT_FRACTION = 0.1


class ConstraintGenerationInfo(dict):
    """What the loop did, a dict with the keys below.  Returned by the
    constraint-generation `certify` of the LMIs of Theorems 1 and 2 (an
    extension beyond the paper; see ``docs/scale.md``, "Certificates by
    constraint generation").

    Parameters
    ----------
    rounds : int
        Master problems solved.
    working_set : sequence of tuple
        The pairs whose LMIs the last master problem stated.
    history : sequence of dict
        One dict per round: working-set size, violators, worst violation,
        master seconds.
    form : {"lifted", "reduced", "cone"}, optional
        The form of the LMIs.
    groups : int
        Number of distinct LMI data (identical pairs are stated once).
    multiplier_sdps : int
        Per-pair multiplier SDPs solved.
    fallbacks : int
        Rounds whose interior-point master (`ctrl_pwa.certification.block_sdp`) did not
        converge or gave numbers that failed the verification, and that
        Clarabel solved instead.
    seconds : float, optional
        Wall time of the loop.

    Examples
    --------
    >>> from ctrl_pwa.certification.constraint_generation import ConstraintGenerationInfo
    >>> info = ConstraintGenerationInfo(rounds=2)
    >>> info["rounds"], info["working_set"]
    (2, [])
    """

    def __init__(self, rounds=0, working_set=(), history=(), form=None,
                 groups=0, multiplier_sdps=0, fallbacks=0, seconds=None):
        super().__init__(rounds=rounds, working_set=list(working_set),
                         history=list(history), form=form, groups=groups,
                         multiplier_sdps=multiplier_sdps,
                         fallbacks=fallbacks, seconds=seconds)


# ---------------------------------------------------------------------------
# per-pair data
# ---------------------------------------------------------------------------
class _Pair:
    """Numpy data of one pair's LMIs in the chosen form.

    (L1), (L2) live in dimension ``D`` (N + 1 when lifted, else N) with
    rows ``E2``; (L3) lives in dimension ``D3`` with ``A3``, ``Lam3``,
    ``E3``, ``blk3``.  ``D3 == D`` except for a degenerate cell in the
    lifted form, whose (L3) is stated in omega only (``D3 = N``): its
    multipliers live on the homogeneous rows, so the lifted (L3) is the
    reduced one bordered by a zero row and column, and stating the reduced
    one keeps the problem strictly feasible.
    """

    __slots__ = ("pair", "J", "D", "D3", "CtC", "E2", "A3", "Lam3", "E3",
                 "blk3", "rows", "mg", "terms", "b", "key", "decay",
                 "weight", "degenerate", "cbound", "n", "ckey")

    def __init__(self, J, lam, form, margin, ubar_sup, x2_sup):
        N = J.N
        self.pair = tuple(int(k) for k in J.pair)
        self.J = J
        Ebar = np.asarray(J.Ebar, dtype=float)
        self.b = Ebar.shape[0]
        g = Ebar[:, -1]
        Ap = np.asarray(J.A_prime, dtype=float)
        Cp = np.asarray(J.C_prime, dtype=float)
        self.degenerate = bool(np.any(g != 0)
                               and not (np.any(g > 0) and np.any(g < 0)))
        homog = np.flatnonzero(g == 0)
        if form == "lifted":
            self.D = N + 1
            C = np.hstack([Cp, np.zeros((Cp.shape[0], 1))])
            if self.degenerate:
                self.rows = homog
                self.E2 = Ebar[homog]
                self.D3 = N
                self.A3, self.E3 = Ap, Ebar[homog, :N]
                self.Lam3, self.blk3 = lam * np.eye(N), np.eye(N)
            else:
                self.rows = np.arange(self.b)
                self.E2 = Ebar
                self.D3 = N + 1
                A = np.zeros((N + 1, N + 1))
                A[:N, :N] = Ap
                self.A3, self.E3 = A, Ebar
                self.Lam3 = np.diag([lam] * N + [0.0])
                self.blk3 = np.diag([1.0] * N + [0.0])
        else:
            # cone form: all rows are homogeneous; reduced form (m = 0):
            # multipliers only on the homogeneous rows (f_k = 0)
            self.D = self.D3 = N
            C = Cp
            self.rows = homog
            self.E2 = self.E3 = Ebar[homog, :N]
            self.A3, self.Lam3, self.blk3 = Ap, lam * np.eye(N), np.eye(N)
        self.CtC = C.T @ C
        self.mg = margin * max(1.0, norm2(Ap), norm2(Cp) ** 2)
        # the three D9 gain terms (B, w); C_c = [I_n; 0] is the same for
        # every pair, so its term c_bound^2 lambda_max(M_11) shares one
        # epigraph variable in the master (``cbound``, not in ``terms``)
        # A structured disturbance (C_c = [D_i; 0], maybe a remainder
        # channel) is not the shared [I_n; 0]: its channels become
        # ordinary terms and the shared variable is not used for the pair.
        structured = getattr(J, "D", None) is not None or \
            float(getattr(J, "c_perp", 0.0)) > 0
        dist = J.disturbance_channels if structured else []
        self.terms = []
        for B, w in ((np.asarray(J.B2, float), ubar_sup), *dist,
                     (np.asarray(J.B1, float), x2_sup)):
            w = float(w)
            if w > 0 and B.size and float(np.max(np.abs(B))) > 0:
                self.terms.append((np.asarray(B, float), w))
        self.cbound = 0.0 if structured else float(J.c_bound)
        self.n = J.n
        self.decay = -float(np.max(np.linalg.eigvals(Ap).real))
        self.weight = sum(w ** 2 * norm2(B) ** 2 for B, w in self.terms) \
            + self.cbound ** 2
        h = hashlib.sha1()
        for X in (self.A3, self.CtC, self.E2, self.E3,
                  np.array([self.mg, lam])):
            h.update(np.ascontiguousarray(X).tobytes())
            h.update(str(X.shape).encode())
        for B, w in self.terms:
            h.update(np.ascontiguousarray(B).tobytes())
            h.update(str((B.shape, w)).encode())
        h.update(str(self.cbound).encode())
        self.key = h.hexdigest()
        # (L1) depends on C' only: pairs with equal C'C share it
        hc = hashlib.sha1(np.ascontiguousarray(self.CtC).tobytes())
        hc.update(str((self.CtC.shape, self.mg)).encode())
        self.ckey = hc.hexdigest()

    def mb3(self, Mb, M):
        """The Mbar of (L3): Mbar itself, or M on a degenerate lifted
        cell."""
        return Mb if self.D3 == self.D else M


def _form(joints):
    """"cone" (every cell a cone), "lifted" (some affine cell has affine
    rows with right-hand sides of both signs, so the S-procedure can use
    them) or "reduced" (every affine cell is degenerate: the lifted form
    would only add m > 0 to the bound, so m = 0)."""
    affine = [np.asarray(J.Ebar, dtype=float)[:, -1] for J in joints.values()
              if np.any(np.asarray(J.Ebar)[:, -1] != 0)]
    if not affine:
        return "cone"
    if any(np.any(g > 0) and np.any(g < 0) for g in affine):
        return "lifted"
    return "reduced"


# ---------------------------------------------------------------------------
# the master problem (cvxpy)
# ---------------------------------------------------------------------------
def _solve_cvxpy(prob, solver):
    t0 = time.perf_counter()
    status = "failed"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            caps = {"CLARABEL": {"max_iter": SOLVER_MAX_ITERATIONS},
                    "SCS": {"max_iters": 100 * SOLVER_MAX_ITERATIONS}}
            prob.solve(solver=solver, **caps.get(str(solver).upper(), {}))
        status = str(prob.status)
    except Exception as exc:  # noqa: BLE001 - any solver failure
        status = f"error: {type(exc).__name__}: {exc}"
    return status, time.perf_counter() - t0


def _master(reps, N, lifted, lam, wscale, solver, relax=False, cap=None):
    """Solve (L1)-(L3) and the objective on the representatives ``reps``.
    Returns (M, m, {key: (U, W)}, status, seconds) with numpy values, or
    M None on failure.  ``relax`` minimises a common violation s instead
    (the diagnosis of an infeasible master)."""
    import cvxpy as cvx

    M = cvx.Variable((N, N), symmetric=True, name="M")
    m = cvx.Variable(name="m") if lifted else None
    s = cvx.Variable(len(reps), nonneg=True, name="s") if relax else None
    tau = cvx.Variable(name="tau")
    cons = []
    if lifted:
        Mb = cvx.bmat([[M, np.zeros((N, 1))],
                       [np.zeros((1, N)), cvx.reshape(m, (1, 1), order="F")]])
    else:
        Mb = M
    # (L2) is implied by (L1): Mbar >= C'C + mg I >= mg I, so U_p = 0
    # satisfies it strictly and it is not stated (verify still checks it).
    UW = {}
    seen_l1 = set()
    n = reps[0].n if reps else N
    tc = None
    if not relax and any(pd.cbound > 0 for pd in reps):
        tc = cvx.Variable(name="t_c")
        cons.append(tc * np.eye(n) - M[:n, :n] >> 0)
    for a, pd in enumerate(reps):
        bu = len(pd.rows)
        Mb3 = pd.mb3(Mb, M)
        if bu:
            W = cvx.Variable((bu, bu), symmetric=True)
            cons.append(W >= 0)
            EWE = pd.E3.T @ W @ pd.E3
        else:
            W = None
            EWE = np.zeros((pd.D3, pd.D3))
        UW[pd.key] = (None, W)
        L3 = pd.A3.T @ Mb3 + Mb3 @ pd.A3 + EWE + pd.Lam3 @ Mb3
        if pd.ckey not in seen_l1:
            seen_l1.add(pd.ckey)
            cons.append(Mb - pd.CtC >> pd.mg * np.eye(pd.D))
        if relax:
            cons.append(-L3 + s[a] * pd.blk3 >> pd.mg * pd.blk3)
            continue
        cons.append(-L3 >> pd.mg * pd.blk3)
        ts = []
        for B, w in pd.terms:
            t = cvx.Variable()
            cons.append(t * np.eye(B.shape[1]) - (w ** 2) * (B.T @ M @ B)
                        >> 0)
            ts.append(t)
        if tc is not None and pd.cbound > 0:
            ts.append(pd.cbound ** 2 * tc)
        rhs = cvx.sum(cvx.hstack(ts)) if ts else 0.0
        if lifted:
            rhs = rhs + (lam / 2.0) ** 2 * m
        cons.append(tau >= rhs)
    if relax:
        cons.append(cvx.trace(M) <= cap)
        # one slack per pair, least total violation: it concentrates on
        # the pairs that cannot be satisfied (an l1 penalty)
        obj = cvx.Minimize(cvx.sum(s))
    else:
        obj = cvx.Minimize(
            (tau + OBJECTIVE_TRACE_WEIGHT * wscale * cvx.trace(M) / N)
            / wscale)
    prob = cvx.Problem(obj, cons)
    status, sec = _solve_cvxpy(prob, solver)
    if M.value is None or (lifted and m.value is None):
        return None, None, {}, status, sec
    if relax and s.value is not None:
        UW["_slack"] = s
    Mv = np.array(M.value, dtype=float)
    Mv = 0.5 * (Mv + Mv.T)
    mv = float(m.value) if lifted else 0.0
    vals = {}
    if "_slack" in UW:
        vals["_slack"] = np.array(UW.pop("_slack").value, dtype=float)
    for key, (_, W) in UW.items():
        if W is None:
            vals[key] = (None, None)
            continue
        if W.value is None:
            return None, None, {}, status, sec
        vals[key] = (None, np.clip(0.5 * (W.value + W.value.T), 0.0, None))
    return Mv, mv, vals, status, sec


# ---------------------------------------------------------------------------
# the master problem, stated directly for Clarabel (numpy-built data)
# ---------------------------------------------------------------------------
_R2 = math.sqrt(2.0)

#: Extra Clarabel settings of the master problem (see bench_scale.py).
_CLARABEL_SETTINGS = {}


def _clarabel_settings():
    """Clarabel's settings for the master and the multiplier SDPs: quiet,
    the iteration cap of `certify`, and `_CLARABEL_SETTINGS`."""
    import clarabel

    st = clarabel.DefaultSettings()
    st.verbose = False
    st.max_iter = SOLVER_MAX_ITERATIONS
    for key, val in _CLARABEL_SETTINGS.items():
        setattr(st, key, val)
    return st


def _svec_ij(D):
    """Row/column indices (i <= j) of Clarabel's svec order: the upper
    triangle column by column, off-diagonals scaled by sqrt(2)."""
    J, I = np.triu_indices(D)[::-1]
    order = np.lexsort((I, J))
    return I[order], J[order]


class _Svec:
    """Index helpers of dimension D: svec(Y) from vec(Y) (column-major)
    and vec(M) from the coordinates x of M (svec(M) = x)."""

    _cache = {}

    def __new__(cls, D):
        if D not in cls._cache:
            obj = super().__new__(cls)
            I, J = _svec_ij(D)
            obj.D, obj.I, obj.J = D, I, J
            obj.n = len(I)
            obj.diag = I == J
            obj.scale = np.where(obj.diag, 1.0, _R2)
            obj.vij = I + D * J         # vec index of (i, j)
            obj.vji = J + D * I         # vec index of (j, i)
            cls._cache[D] = obj
        return cls._cache[D]

    def rows(self, K):
        """Rows of svec(G(M)) from the rows of vec(G(M)) (G symmetric)."""
        return np.where(self.diag[:, None], K[self.vij],
                        (K[self.vij] + K[self.vji]) / _R2)

    def cols(self, K):
        """Columns acting on x (svec coordinates of M) from columns acting
        on vec(M)."""
        return np.where(self.diag[None, :], K[:, self.vij],
                        (K[:, self.vij] + K[:, self.vji]) / _R2)

    def of(self, Y):
        """svec(Y) of a symmetric matrix."""
        return Y[self.I, self.J] * self.scale

    def unvec(self, x):
        """The symmetric matrix with svec ``x``."""
        Y = np.zeros((self.D, self.D))
        Y[self.I, self.J] = x / self.scale
        Y[self.J, self.I] = x / self.scale
        return Y


def _lmi_map(Kvec, D_out, N):
    """svec_{D_out} rows (only the leading N x N block) of the map on x
    whose vec-form is ``Kvec`` (vec(G(M)) = Kvec vec(M), G(M) N x N)."""
    sN = _Svec(N)
    T = sN.rows(sN.cols(Kvec))          # (nN, nM)
    if D_out == N:
        return T
    out = np.zeros((_Svec(D_out).n, T.shape[1]))
    out[:sN.n] = T                      # svec order puts the N block first
    return out


def _layout(work, objp, lifted, start):
    """Where the master's variables after M live, from index ``start``:
    m (lifted only), tau, t_c (when a pair has c_bound > 0), one t per
    objective term of ``objp``, the W_p entries of ``work``.  Returns
    (im, itau, itc, {key: t columns}, {key: W columns}, end)."""
    col = start
    im = itc = None
    if lifted:
        im, col = col, col + 1
    itau, col = col, col + 1
    if any(pd.cbound > 0 for pd in objp):
        itc, col = col, col + 1
    tcols, wcols = {}, {}
    for pd in objp:
        tcols[pd.key] = list(range(col, col + len(pd.terms)))
        col += len(pd.terms)
    for pd in work:
        nw = len(pd.rows) * (len(pd.rows) + 1) // 2
        wcols[pd.key] = np.arange(col, col + nw)
        col += nw
    return im, itau, itc, tcols, wcols, col


def _unpack_W(work, x, wcols):
    """{key: (None, W_p)} from the upper-triangle entries of each W_p in
    ``x`` (columns ``wcols``), projected onto W >= 0 (the verification
    then decides on exactly these numbers)."""
    vals = {}
    for pd in work:
        bu = len(pd.rows)
        if not bu:
            vals[pd.key] = (None, None)
            continue
        Wm = np.zeros((bu, bu))
        kk, ll = np.triu_indices(bu)
        Wm[kk, ll] = x[wcols[pd.key]]
        Wm[ll, kk] = x[wcols[pd.key]]
        vals[pd.key] = (None, np.clip(Wm, 0.0, None))
    return vals


def _master_clarabel(work, allp, N, lifted, lam, wscale, work1=None):
    """The master problem: (L3) on the working set ``work``, (L1) on
    ``work1`` (default ``work``), the objective terms of every pair in
    ``allp`` (they involve M only and are 2 x 2 blocks), stated as
    numpy-built sparse data for Clarabel.
    Returns (M, m, {key: (None, W)}, status, seconds)."""
    import clarabel
    import scipy.sparse as sps

    sN = _Svec(N)
    nM = sN.n
    n = allp[0].n
    im, itau, itc, tcols, wcols, nx = _layout(work, allp, lifted, nM)
    any_c = itc is not None
    blocks, rhs, cones = [], [], []

    def psd(TM, extra, b0, D):
        """Constraint svec(G(x)) - b0 in PSD_D with svec(G(x)) = TM x_M +
        sum of ``extra`` columns {index: column}."""
        rows, cols, data = [], [], []
        if TM is not None:
            r, c = np.nonzero(TM)
            rows.append(r), cols.append(c), data.append(TM[r, c])
        for j, v in extra.items():
            r = np.flatnonzero(v)
            rows.append(r), cols.append(np.full(len(r), j))
            data.append(v[r])
        blocks.append(sps.csr_matrix(
            (-np.concatenate(data), (np.concatenate(rows),
                                     np.concatenate(cols))),
            shape=(len(b0), nx)))
        rhs.append(-b0)
        cones.append(clarabel.PSDTriangleConeT(D))

    # (L1): Mbar - C'C - mg I >= 0, per distinct C'C
    seen = set()
    for pd in (work if work1 is None else work1):
        if pd.ckey in seen:
            continue
        seen.add(pd.ckey)
        sD = _Svec(pd.D)
        TM = np.zeros((sD.n, nM))
        TM[np.arange(nM), np.arange(nM)] = 1.0       # svec(M) = x
        extra = {}
        if lifted:
            e = np.zeros(sD.n)
            e[sD.n - 1] = 1.0                        # the (N, N) entry m
            extra[im] = e
        psd(TM, extra, sD.of(pd.CtC + pd.mg * np.eye(pd.D)), pd.D)
    # (L3): -(A'M + MA + lam M + E'WE) - mg blk >= 0
    IN = np.eye(N)
    for pd in work:
        A = pd.A3[:N, :N]
        K = np.kron(IN, A.T) + np.kron(A.T, IN) + lam * np.eye(N * N)
        sD = _Svec(pd.D3)
        TM = -_lmi_map(K, pd.D3, N)
        extra = {}
        bu = len(pd.rows)
        if bu:
            E = pd.E3
            kk, ll = np.triu_indices(bu)
            for c, (k, l) in zip(wcols[pd.key], zip(kk, ll)):
                G = np.outer(E[k], E[l])
                if k != l:
                    G = G + G.T
                extra[c] = -sD.of(G)
        psd(TM, extra, sD.of(pd.mg * pd.blk3), pd.D3)
    # objective terms: t I - w^2 B'MB >= 0 (all pairs), t_c I - M_11 >= 0
    for pd in allp:
        for c, (B, w) in zip(tcols[pd.key], pd.terms):
            q = B.shape[1]
            sq = _Svec(q)
            TM = -(w ** 2) * sq.rows(sN.cols(np.kron(B.T, B.T)))
            psd(TM, {c: sq.of(np.eye(q))}, np.zeros(sq.n), q)
    if any_c:
        sn = _Svec(n)
        TM = np.zeros((sn.n, nM))
        TM[np.arange(sn.n), np.arange(sn.n)] = -1.0
        psd(TM, {itc: sn.of(np.eye(n))}, np.zeros(sn.n), n)
    # linear rows: tau >= sum t + c^2 t_c + (lam/2)^2 m ; W >= 0
    lin_rows = []
    for pd in allp:
        r = np.zeros(nx)
        r[itau] = 1.0
        for c in tcols[pd.key]:
            r[c] = -1.0
        if any_c:
            r[itc] = -pd.cbound ** 2
        if lifted:
            r[im] = -(lam / 2.0) ** 2
        lin_rows.append(r)
    nw = sum(len(v) for v in wcols.values())
    Lin = sps.vstack([sps.csr_matrix(np.array(lin_rows))]
                     + ([sps.csr_matrix(
                         (np.ones(nw), (np.arange(nw),
                                        np.concatenate(list(wcols.values())))),
                         shape=(nw, nx))] if nw else []))
    # order: nonnegative rows first, then the PSD blocks
    A_all = sps.vstack([-Lin] + blocks).tocsc()
    b_all = np.concatenate([np.zeros(Lin.shape[0])] + rhs)
    cones = [clarabel.NonnegativeConeT(Lin.shape[0])] + cones
    qv = np.zeros(nx)
    qv[itau] = 1.0 / wscale
    qv[np.flatnonzero(sN.diag)] = OBJECTIVE_TRACE_WEIGHT / N
    st = _clarabel_settings()
    t0 = time.perf_counter()
    try:
        sol = clarabel.DefaultSolver(sps.csc_matrix((nx, nx)), qv, A_all,
                                     b_all, cones, st).solve()
        status = f"{sol.status} ({sol.iterations} iterations)"
        x = np.array(sol.x, dtype=float)
    except Exception as exc:  # noqa: BLE001 - any solver failure
        return None, None, {}, f"error: {type(exc).__name__}: {exc}", \
            time.perf_counter() - t0
    sec = time.perf_counter() - t0
    if "Solved" not in status or not np.all(np.isfinite(x)):
        return None, None, {}, status, sec
    M = sN.unvec(x[:nM])
    m = float(x[im]) if lifted else 0.0
    return M, m, _unpack_W(work, x, wcols), status, sec


def _master_ipm(work, objp, N, lifted, lam, wscale, work1):
    """The master problem solved by the interior-point method of
    `ctrl_pwa.certification.block_sdp` (Schur complement from Kronecker products): (L3)
    on ``work``, (L1) on ``work1``, the objective terms of ``objp``.
    Returns (M, m, {key: (None, W)}, status, seconds), M None when the
    method did not converge."""

    n = objp[0].n
    im, itau, itc, tcols, wcols, nl = _layout(work, objp, lifted, 0)
    any_c = itc is not None
    sdp = CongruenceSDP(N, nl)
    nM = sdp.nM
    # m, tau and t_c couple every pair; the t's and W's are eliminated
    # pair by pair from the Schur complement
    sdp.set_global([i for i in (im, itau, itc) if i is not None])

    def grouped(items):
        out = {}
        for key, item in items:
            out.setdefault(key, []).append(item)
        return out.values()

    # (L1): Mbar - C'C - mg I >= 0, per distinct C'C
    seen, l1 = set(), []
    for pd in work1:
        if pd.ckey not in seen:
            seen.add(pd.ckey)
            l1.append(pd)
    for grp in grouped((pd.D, pd) for pd in l1):
        D = grp[0].D
        E = np.eye(N, D)
        G = np.array([pd.CtC + pd.mg * np.eye(D) for pd in grp])
        if lifted:
            F = np.zeros((len(grp), 1, D, D))
            F[:, 0, D - 1, D - 1] = 1.0
            sdp.add_cong(np.repeat(E[None], len(grp), 0), np.ones(len(grp)),
                         G, idx=np.full((len(grp), 1), im), F=F)
        else:
            sdp.add_cong(np.repeat(E[None], len(grp), 0), np.ones(len(grp)),
                         G)
    # (L3): -(A'M + MA + lam M) - E'WE - mg blk >= 0, i.e. L = -E,
    # R = (A + lam/2 I) E
    for grp in grouped(((pd.D3, len(pd.rows)), pd) for pd in work):
        D3, bu = grp[0].D3, len(grp[0].rows)
        E = np.eye(N, D3)
        Ls = np.repeat(-E[None], len(grp), 0)
        Rs = np.array([(pd.A3[:N, :N] + 0.5 * lam * np.eye(N)) @ E
                       for pd in grp])
        G = np.array([pd.mg * pd.blk3 for pd in grp])
        kk, ll = np.triu_indices(bu)
        if bu:
            F = np.empty((len(grp), len(kk), D3, D3))
            for a, pd in enumerate(grp):
                for c, (k, l) in enumerate(zip(kk, ll)):
                    Gk = np.outer(pd.E3[k], pd.E3[l])
                    F[a, c] = -(Gk + Gk.T) if k != l else -Gk
            idx = np.array([wcols[pd.key] for pd in grp])
            sdp.add_lyap(Ls, Rs, G, idx=idx, F=F)
        else:
            sdp.add_lyap(Ls, Rs, G)
    # objective terms: t I - w^2 B'MB >= 0, t_c I - M_11 >= 0
    terms = [(B.shape[1], (w * B, tcols[pd.key][c]))
             for pd in objp for c, (B, w) in enumerate(pd.terms)]
    for grp in grouped(terms):
        q = grp[0][0].shape[1]
        Ls = np.array([L for L, _ in grp])
        F = np.repeat(np.eye(q)[None, None], len(grp), 0)
        sdp.add_cong(Ls, -np.ones(len(grp)), np.zeros((len(grp), q, q)),
                     idx=np.array([[c] for _, c in grp]), F=F)
    if any_c:
        sdp.add_cong(np.eye(N, n)[None], [-1.0], np.zeros((1, n, n)),
                     idx=[[itc]], F=np.eye(n)[None, None])
    # linear rows: tau >= sum t + c^2 t_c + (lam/2)^2 m ; W >= 0
    rows = []
    for pd in objp:
        r = np.zeros(sdp.nvar)
        r[nM + itau] = 1.0
        r[[nM + c for c in tcols[pd.key]]] = -1.0
        if any_c:
            r[nM + itc] = -pd.cbound ** 2
        if lifted:
            r[nM + im] = -(lam / 2.0) ** 2
        rows.append(r)
    wall = np.concatenate([wcols[pd.key] for pd in work] + [np.zeros(0, int)])
    if len(wall):
        Wr = np.zeros((len(wall), sdp.nvar))
        Wr[np.arange(len(wall)), nM + wall] = 1.0
        rows.append(Wr)
    sdp.add_rows(np.vstack(rows), np.zeros(sum(np.atleast_2d(r).shape[0]
                                               for r in rows)))
    c = sdp.trace_objective(OBJECTIVE_TRACE_WEIGHT / N)
    c[nM + itau] = 1.0 / wscale
    res = sdp.solve(c)
    status = (f"{res.status} (block_sdp: {res.iterations} iterations, gap "
              f"{res.gap:.1e})")
    if res.status not in ("solved", "inaccurate"):
        return None, None, {}, status, res.seconds
    z = res.y[nM:]
    M = 0.5 * (res.M + res.M.T)
    m = float(z[im]) if lifted else 0.0
    return M, m, _unpack_W(work, z, wcols), status, res.seconds


def _multiplier_sdp(pd, Mb, solver):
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
    _solve_cvxpy(prob, solver)
    if W.value is None:
        return None
    return np.clip(0.5 * (W.value + W.value.T), 0.0, None)


def _multiplier_sdp_clarabel(pd, Mb):
    """`_multiplier_sdp` on numpy-built data for Clarabel."""
    import clarabel
    import scipy.sparse as sps

    bu = len(pd.rows)
    L3c = pd.A3.T @ Mb + Mb @ pd.A3 + pd.Lam3 @ Mb
    L3c = 0.5 * (L3c + L3c.T)
    cap = 1e3 * max(1.0, norm2(L3c))
    sD = _Svec(pd.D3)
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
    st = _clarabel_settings()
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


# ---------------------------------------------------------------------------
# checks with M fixed (numpy, batched)
# ---------------------------------------------------------------------------
def _multipliers(pds, Mb, M, m, lam, lifted, rtol, solver):
    """`_multiplier_sdp` of each pair of ``pds`` with M fixed, and the
    pair's (L3) margin with the multipliers found: a list of (W or None,
    margin or None), in the order of ``pds`` (one chunk of the work that
    `certify_constraint_generation` hands to a Dask client)."""
    out = []
    for pd in pds:
        Wp = _multiplier_sdp(pd, pd.mb3(Mb, M), solver)
        if Wp is None:
            out.append((None, None))
            continue
        _, l3w, _ = _check([pd], Mb, M, m, lam, lifted, rtol, W=[Wp])
        out.append((Wp, float(l3w[0])))
    return out


def _multipliers_of(chunk, idx, *args):
    """`_multipliers` of the pairs ``idx`` (local indices) of a chunk."""
    return _multipliers([chunk[a] for a in idx], *args)


def _mbar(M, m, lifted):
    if not lifted:
        return M
    N = M.shape[0]
    out = np.zeros((N + 1, N + 1))
    out[:N, :N] = M
    out[N, N] = m
    return out


def _embed(X, rows, b):
    out = np.zeros((b, b))
    if X is not None and len(rows):
        out[np.ix_(rows, rows)] = X
    return out


def _check(pds, Mb, M, m, lam, lifted, rtol, W=None):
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
            sub = _check([pds[a] for a in idx], Mb, M, m, lam, lifted, rtol,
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
    lmax11 = float(np.linalg.eigvalsh(M[:pds[0].n, :pds[0].n])[-1]) if k \
        else 0.0
    for a, pd in enumerate(pds):
        X1[a] = Mb - pd.CtC
        sc1[a] = max(1.0, nMb, norm2(pd.CtC))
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
        sc3[a] = max(1.0, norm2(AM), nE, norm2(LM))
        tp = pd.cbound ** 2 * lmax11
        for B, w in pd.terms:
            tp += w ** 2 * float(np.linalg.eigvalsh(B.T @ M @ B)[-1])
        if lifted:
            tp += (lam / 2.0) ** 2 * m
        term[a] = tp
    l1 = np.linalg.eigvalsh(X1)[:, 0] / sc1
    l3 = -np.linalg.eigvalsh(X3)[:, -1] / sc3
    return l1, l3, term


# ---------------------------------------------------------------------------
def _as_joints(joints):
    if isinstance(joints, dict):
        joints = list(joints.values())
    joints = list(joints)
    if not joints:
        raise ModelError("certify: no joint systems given (no admissible "
                         "pairs?); check the cells of the pairs.")
    out = {}
    for J in joints:
        p = tuple(int(k) for k in J.pair)
        if p in out:
            raise ModelError(f"certify: pair {p} appears twice in joints.")
        out[p] = J
    if len({J.N for J in out.values()}) > 1:
        raise ModelError("certify: the pairs have different joint "
                         "dimensions N = n + m.")
    return out


def certify_constraint_generation(joints, lam, solver=None, ubar_sup=1.0,
                                  x2_sup=1.0, margin=None, initial=None,
                                  batch=None, max_rounds=None,
                                  verify_rtol=None, objective_rtol=None,
                                  return_info=False, progress=None,
                                  diagnose=True, master="ipm", client=None):
    """Certify a common simulation function for many pairs by constraint
    generation (paper eqs. (14), (15) / (25),
    (26) with one M; an extension beyond the paper, see
    ``docs/scale.md`` and the module docs).

    Usually called through ``certify(..., method="constraint_generation")``
    (or ``method="auto"`` with many pairs), which validates the joint
    systems first.

    Parameters
    ----------
    joints : list or dict of JointSystem
    lam : float
        Decay parameter lambda > 0 (the lambda search lives in `certify`).
    solver : str, optional
        cvxpy solver of the master and multiplier problems (default
        "CLARABEL").
    ubar_sup, x2_sup : float
        The objective's weights, as in `certify`.
    margin : float, optional
        Strictness margin (default ``defaults['certificate.lmi_margin']``).
    initial : list of pairs, optional
        First working set (default: the slowest-decaying pairs and those
        with the largest objective weights).
    batch : int, optional
        Most pairs added per round (default max(4, 5% of the groups)).
    max_rounds : int, optional
        Round cap (default: enough to add every pair).
    verify_rtol : float, optional
        `Certificate.verify` tolerance (default
        ``defaults['certificate.verify_rtol']``).
    objective_rtol : float, optional
        An outside pair's objective term may exceed the master's tau by
        this relative amount (default
        ``defaults['constraint_generation.objective_rtol']``).
    return_info : bool
        Also return a `ConstraintGenerationInfo`.
    progress : bool or None
        Show a tqdm progress bar of the working set, one tick per pair
        added in a round (True or False); default (None) as
        `ctrl_pwa.set_progress`: only when standard error is a terminal.
        Log lines go to the ``ctrl_pwa.certification.constraint_generation``
        logger either way.
    master : {"ipm", "clarabel", "cvxpy"}
        How the master problem is solved: by the interior-point method of
        `ctrl_pwa.certification.block_sdp`, whose Schur complement is built from
        Kronecker products, with the objective terms of a working set of
        their own (default, fastest; a round where it does not converge
        is solved by Clarabel instead); as numpy-built sparse data passed
        to Clarabel directly, with the objective terms of every pair; or
        through cvxpy (``solver``) with the objective terms of the
        working set only.
    diagnose : bool
        When the master is infeasible, solve a relaxed problem to name the
        worst pair (default); False names the slowest-decaying pair of the
        working set without that extra solve (used inside the lambda
        search).
    client : dask.distributed.Client, optional
        Run the per-pair work on its workers (an extension beyond the
        paper, docs/scale.md): the pairs' data are sent once, in
        contiguous chunks (`ctrl_pwa.cluster.chunk_bounds`); each round
        sends M, m and gets back the chunks' (L1), (L3) margins and
        objective terms, combined in pair order; the multiplier SDPs of
        the failing outside pairs are solved there too.  The master
        problem stays here.  The certificate is bit for bit the one
        without a client.  None (default): everything in this process.

    Returns
    -------
    Certificate or (Certificate, ConstraintGenerationInfo)
        Verified on every pair (`Certificate.verify`), structure "common",
        backend "cvxpy".

    Raises
    ------
    CertificateError
        The LMIs are infeasible at ``lam`` (names the worst pair), or the
        solver's numbers fail the verification.

    Examples
    --------
    Twelve copies of a stable pair with slightly different dynamics,
    certified from a working set of two pairs:

    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.constraint_generation import \\
    ...     certify_constraint_generation
    >>> joints = [JointSystem((i, 0), 1, 1, np.diag([-2.0 - 0.1 * i, -1.0]),
    ...                       [[1.0], [0.0]], [[-1.0], [1.0]], [[1.0, 0.0]],
    ...                       np.zeros((0, 3)), np.zeros((1, 1)), 0.1)
    ...           for i in range(12)]
    >>> cert, info = certify_constraint_generation(
    ...     joints, lam=1.0, initial=[(11, 0), (10, 0)], return_info=True)
    >>> cert.verify().ok, len(cert.pairs), info["rounds"] >= 1
    (True, 12, True)
    """
    t_start = time.perf_counter()
    joints = _as_joints(joints)
    client = as_client(client, "certify")
    lam = check_positive("lam", lam, allow_zero=False)
    margin = check_positive("margin", get_default("certificate.lmi_margin",
                                                   margin), allow_zero=False)
    verify_rtol = get_default("certificate.verify_rtol", verify_rtol)
    objective_rtol = get_default("constraint_generation.objective_rtol",
                                 objective_rtol)
    solver = "CLARABEL" if solver is None else str(solver).upper()
    if master not in MASTERS:
        raise ModelError(f"certify: master must be one of {MASTERS}, "
                         f"got {master!r}.")
    form = _form(joints)
    lifted = form == "lifted"
    N = next(iter(joints.values())).N
    pds = {p: _Pair(J, lam, form, margin, ubar_sup, x2_sup)
           for p, J in joints.items()}
    # identical LMI data: one representative per group
    groups = {}
    for p, pd in pds.items():
        groups.setdefault(pd.key, []).append(p)
    reps = {key: pds[ps[0]] for key, ps in groups.items()}
    keys = list(reps)
    wscale = max([w ** 2 * norm2(B) ** 2 for pd in reps.values()
                  for B, w in pd.terms]
                 + [pd.cbound ** 2 for pd in reps.values()] + [0.0]) or 1.0
    info = ConstraintGenerationInfo(form=form, groups=len(keys), rounds=0,
                                    history=[], multiplier_sdps=0)

    # a pair without usable multipliers needs A' + lam/2 I Hurwitz (L3)
    for key in keys:
        pd = reps[key]
        if len(pd.rows) == 0 and pd.decay <= lam / 2.0:
            p = groups[key][0]
            raise CertificateError(
                f"certify: (L3) cannot hold for pair {p} at lam={lam:.4g}: "
                f"its closed loop decays at rate {pd.decay:.4g} < lam/2 and "
                f"its cell gives the S-procedure no homogeneous rows "
                f"({form} form). Try lam < {2 * pd.decay:.4g}, or faster "
                "gains K.", pair=p, margin=pd.decay - lam / 2.0)

    nk = len(keys)
    if batch is None:
        batch = max(4, int(math.ceil(0.05 * nk)))
    if initial is None:
        k0 = min(nk, max(4, int(math.ceil(2 * math.sqrt(nk)))))
        by_decay = sorted(keys, key=lambda k: reps[k].decay)
        by_weight = sorted(keys, key=lambda k: -reps[k].weight)
        work = []
        for a, b in zip(by_decay, by_weight):
            for k in (a, b):
                if k not in work and len(work) < k0:
                    work.append(k)
    else:
        want = {tuple(int(v) for v in p) for p in initial}
        work = [k for k in keys if any(p in want for p in groups[k])]
        if not work:
            work = keys[:1]
    # (L1) has a working set of its own (it involves M only): the pairs
    # with the largest C'C first
    # the objective terms have a working set of their own with the ipm
    # master (the largest weights first); Clarabel states all of them, the
    # cvxpy master those of the working set
    workT = list(work)
    if master == "ipm":
        for k in sorted(keys, key=lambda k: -reps[k].weight):
            if len(workT) >= 2 * len(work):
                break
            if k not in workT:
                workT.append(k)
    elif master == "clarabel":
        workT = list(keys)
    if master == "cvxpy" or len(work) == nk:
        # (every pair given as the first working set is the monolithic
        # problem: all of (L1) too)
        work1 = list(work)
    else:
        by_c = sorted(keys, key=lambda k: -norm2(reps[k].CtC))
        work1 = []
        for k in work + by_c:
            if len(work1) >= max(2, len(work) // 4):
                break
            if k not in work1:
                work1.append(k)
    if max_rounds is None:
        max_rounds = 2 + 2 * int(math.ceil(nk / max(1, batch)))
    shared = None
    if client is not None:
        # every pair's data travel once; each round only M, m
        allpd = [reps[k] for k in keys]
        cuts = chunks_for(client, nk)
        shared = scatter_chunks(client, [allpd[i:j] for i, j in cuts])
    bar = progress_bar(nk, "working set", unit="pair", enabled=progress)
    bar.update(len(work))
    outside_W = {}
    cert = None
    status = ""
    active = master             # the master's solver this round
    try:
        for rnd in range(1, max_rounds + 1):
            in_work = set(work)
            sec = 0.0
            if active == "ipm":
                M, m, vals, status, sec = _master_ipm(
                    [reps[k] for k in work], [reps[k] for k in workT], N,
                    lifted, lam, wscale, [reps[k] for k in work1])
                if M is None:
                    # not converged: this round and the next are solved by
                    # Clarabel (which states every objective term)
                    logger.info("constraint generation round %d: %s, "
                                "solved by Clarabel instead", rnd, status)
                    info["fallbacks"] += 1
                    workT = list(keys)
                    active = "clarabel"
            if active == "clarabel":
                M, m, vals, status, sec2 = _master_clarabel(
                    [reps[k] for k in work], [reps[k] for k in keys], N,
                    lifted, lam, wscale, [reps[k] for k in work1])
                sec += sec2
            elif active == "cvxpy":
                M, m, vals, status, sec = _master(
                    [reps[k] for k in work], N, lifted, lam, wscale, solver)
            if M is None:
                if not diagnose:
                    a = int(np.argmin([reps[k].decay for k in work]))
                    raise CertificateError(
                        f"certify (constraint generation): infeasible at "
                        f"lam={lam:.4g} (status {status!r}); slowest pair of "
                        f"the working set {groups[work[a]][0]}.",
                        pair=groups[work[a]][0])
                _diagnose(reps, groups, work, N, lifted, lam, wscale, solver,
                          status)
            Mb = _mbar(M, m, lifted)
            # every pair with M, m fixed: (L1), (L3) without multipliers,
            # the objective term (batched eigenvalues)
            allpd = [reps[k] for k in keys]
            if client is None:
                l1, l3, term = _check(allpd, Mb, M, m, lam, lifted,
                                      verify_rtol)
            else:
                # the same per-pair numbers, chunk by chunk on the workers
                parts = map_chunks(client, _check, shared, Mb, M, m, lam,
                                   lifted, verify_rtol)
                l1, l3, term = (np.concatenate([q[j] for q in parts])
                                for j in range(3))
            in_workT = set(workT)
            widx = [a for a, k in enumerate(keys) if k in in_workT]
            # objective level of the master, recomputed in numpy
            tau = float(term[widx].max())
            in_work1 = set(work1)
            outside_W = {}
            viol, viol1, violT = [], [], []
            nsdp = 0
            kinds = {"L1": 0, "L3": 0, "objective": 0}
            acc = -_ACCEPT_FRACTION * verify_rtol
            tlim = tau * (1.0 + objective_rtol) + 1e-300
            bad3 = [a for a, k in enumerate(keys)
                    if k not in in_work and l3[a] < acc]
            # the pair's own multiplier SDP, if few enough fail
            if bad3 and len(bad3) <= 2 * batch:
                args = (Mb, M, m, lam, lifted, verify_rtol, solver)
                if client is None:
                    found = _multipliers([allpd[a] for a in bad3], *args)
                else:
                    # on the workers that hold the pairs' data: only the
                    # indices travel, and the multipliers back
                    calls = []
                    for fut, (i, j) in zip(shared, cuts):
                        loc = [a - i for a in bad3 if i <= a < j]
                        if loc:
                            calls.append((fut, loc) + args)
                    found = [r for part in map_calls(
                        client, _multipliers_of, calls) for r in part]
                nsdp += len(bad3)
                for a, (Wp, l3w) in zip(bad3, found):
                    if Wp is not None and l3w >= acc:
                        outside_W[keys[a]] = Wp
                        l3[a] = l3w
            for a, k in enumerate(keys):
                if k not in in_work1 and l1[a] < acc:
                    viol1.append((-l1[a], k))
                    kinds["L1"] += 1
                if k not in in_workT and term[a] > tlim:
                    violT.append(((term[a] - tau) / max(tau, 1e-300), k))
                    kinds["objective"] += 1
                if k not in in_work and l3[a] < acc:
                    viol.append((-l3[a], k))
                    kinds["L3"] += 1
            if master == "cvxpy":
                # its objective terms are those of the working set
                viol = sorted(viol + [v for v in violT
                                      if v[1] not in {k for _, k in viol}],
                              key=lambda t: -t[0])
                violT = []
            viol1.sort(key=lambda t: -t[0])
            viol.sort(key=lambda t: -t[0])
            violT.sort(key=lambda t: -t[0])
            worst = max([v for v, _ in viol[:1] + viol1[:1] + violT[:1]]
                        + [0.0])
            info["history"].append(dict(round=rnd, working_set=len(work),
                                        working_set_L1=len(work1),
                                        working_set_objective=len(workT),
                                        violators=len(viol) + len(viol1)
                                        + len(violT),
                                        worst=worst,
                                        kinds=kinds,
                                        master_seconds=sec,
                                        multiplier_sdps=nsdp))
            info["multiplier_sdps"] += nsdp
            logger.info("constraint generation round %d: working set %d "
                        "(L1: %d) of %d, violators: L1 %d, L3 %d, objective "
                        "%d, worst violation %.3e, master %.2f s (%s)", rnd,
                        len(work), len(work1), nk, kinds["L1"], kinds["L3"],
                        kinds["objective"], worst, sec, status)
            info["rounds"] = rnd
            if not viol and not viol1 and not violT:
                cert = _assemble(joints, pds, groups, reps, work, vals,
                                 outside_W, M, m, lam, lifted, form, status,
                                 solver, ubar_sup, x2_sup, margin,
                                 time.perf_counter() - t_start, rnd)
                rep = cert.verify(rtol=verify_rtol, raise_on_failure=False)
                if rep.ok:
                    break
                # a pair failed the final verification: add it, or give up
                # if the master's own numbers fail
                bad = {pr.pair for pr in rep.failures if pr.pair is not None}
                add = [pds[p].key for p in bad if pds[p].key not in in_work
                       or pds[p].key not in in_work1]
                if not add and active == "ipm":
                    # the interior-point numbers fail on the working set:
                    # solve the rounds from here on with Clarabel
                    logger.info("constraint generation round %d: block_sdp "
                                "numbers fail the verification, Clarabel "
                                "instead", rnd)
                    info["fallbacks"] += 1
                    active = "clarabel"
                    workT = list(keys)
                    cert = None
                    continue
                if not add:
                    p, lmi, mg = rep.worst
                    raise CertificateError(
                        f"certify (constraint generation): the solver "
                        f"{solver} (status {status!r}) returned numbers that "
                        f"fail the numpy re-verification at lam={lam:.4g}: "
                        f"pair {p}, check {lmi}, margin {mg:.3e}. Try a "
                        "smaller lam or a larger margin.", pair=p, margin=mg)
                cert = None
                viol = [(0.0, k) for k in add if k not in in_work]
                viol1 = [(0.0, k) for k in add if k not in in_work1]
            new = [k for _, k in viol[:batch]]
            work = work + new
            if master == "cvxpy":
                work1 = list(work)      # the cvxpy master states (L1) there
                workT = list(work)
            else:
                work1 = work1 + [k for _, k in viol1[:batch]]
                workT = workT + [k for _, k in violT[:batch]
                                 if k not in in_workT]
            bar.update(len(new))
        else:
            raise CertificateError(
                f"certify (constraint generation): no certificate after "
                f"{max_rounds} rounds (working set {len(work)} of {nk}); "
                "raise max_rounds.", pair=groups[work[-1]][0])
    finally:
        bar.close()
        if shared is not None:
            client.cancel(shared)
    info["working_set"] = [groups[k][0] for k in work]
    info["seconds"] = time.perf_counter() - t_start
    est = cert.precision_estimate(0.0, ubar_sup, x2_sup)
    cert = dataclasses.replace(cert, bound=est, search=[(lam, est)])
    return (cert, info) if return_info else cert


def _assemble(joints, pds, groups, reps, work, vals, outside_W, M, m, lam,
              lifted, form, status, solver, ubar_sup, x2_sup, margin,
              elapsed, rounds):
    pairs = list(joints)
    U, W = {}, {}
    for key, ps in groups.items():
        pd = reps[key]
        Uk, Wk = vals.get(key, (None, None))
        if key in outside_W:
            Uk, Wk = None, outside_W[key]
        for p in ps:
            U[p] = _embed(Uk, pd.rows, pd.b)
            W[p] = _embed(Wk, pd.rows, pd.b)
    return Certificate(
        lam=float(lam), pairs=pairs, M={p: M for p in pairs},
        m={p: (float(m) if lifted else 0.0) for p in pairs}, U=U, W=W,
        lifted={p: lifted for p in pairs}, structure="common",
        solver=solver,
        status=(f"{status} (constraint generation: {rounds} rounds, working "
                f"set {len(work)} of {len(groups)} distinct pairs, {form} "
                "form)"),
        solve_time=float(elapsed), joints=dict(joints),
        ubar_sup=float(ubar_sup), x2_sup=float(x2_sup), margin=float(margin),
        backend="cvxpy")


def _diagnose(reps, groups, work, N, lifted, lam, wscale, solver, status):
    """The master failed: find the most violated pair of the working set
    with the relaxed problem (smallest common violation s) and raise."""
    wl = [reps[k] for k in work]
    cap = 1e3 * N * max([1.0] + [norm2(pd.CtC) for pd in wl])
    M, m, vals, rstatus, _ = _master(wl, N, lifted, lam, wscale, solver,
                                     relax=True, cap=cap)
    worst_key, worst = work[0], None
    if M is not None and "_slack" in vals:
        Mb = _mbar(M, m, lifted)
        Ws = [vals.get(pd.key, (None, None))[1] for pd in wl]
        _, l3, _ = _check(wl, Mb, M, m, lam, lifted, 0.0, W=Ws)
        sl = vals["_slack"]
        a = int(np.argmax(sl))
        worst_key, worst = work[a], float(l3[a])
        where = (f"worst pair {groups[worst_key][0]}: it carries the largest "
                 f"share of the least total (L3) violation (slack "
                 f"{sl[a]:.3e}; relative (L3) margin {worst:.3e})")
    else:
        a = int(np.argmin([pd.decay for pd in wl]))
        worst_key = work[a]
        where = (f"worst pair {groups[worst_key][0]} (slowest decay rate "
                 f"{wl[a].decay:.4g}; the relaxed problem also failed: "
                 f"{rstatus})")
    p = groups[worst_key][0]
    raise CertificateError(
        f"certify (constraint generation): the LMIs (LMI_M), (LMI_stable) "
        f"are infeasible at lam={lam:.4g} on a working set of {len(work)} "
        f"pairs (status {status!r}); {where}. Try a smaller lam, faster "
        "gains K (place poles further left), or check the cells.",
        pair=p, margin=worst)


# ---------------------------------------------------------------------------
# the hook of `certify` and the lambda search
# ---------------------------------------------------------------------------
def use_constraint_generation(method, joints, structure):
    """Whether `ctrl_pwa.certify` hands the problem to constraint
    generation: ``method="constraint_generation"``, or ``"auto"`` with the
    common structure and at least `AUTO_MIN_PAIRS` pairs.

    Examples
    --------
    >>> from ctrl_pwa.certification.constraint_generation import use_constraint_generation
    >>> use_constraint_generation("auto", {(0, 0): None}, "common")
    False
    """
    if method not in CERTIFY_METHODS:
        raise ModelError(f"certify: method must be one of "
                         f"{CERTIFY_METHODS}, got {method!r}.")
    if method == "monolithic":
        return False
    if method == "constraint_generation":
        if structure != "common":
            raise ModelError(
                "certify: method='constraint_generation' needs "
                "structure='common' (with per-pair M the pairs are already "
                "independent problems); use method='monolithic'.")
        return True
    return structure == "common" and len(joints) >= AUTO_MIN_PAIRS


def certify_search(joints, lam, solver, ubar_sup, x2_sup, margin, lam_range,
                   lam_rtol, verbose, client=None):
    """`certify` by constraint generation, with the lambda search of the
    monolithic path (bisection for the feasibility limit, then golden
    section on the corrected bound; paper Theorems 1 and 2) when ``lam``
    is None.  Every lambda starts from the union of the working sets found
    so far, which do not depend on lambda much.  A Dask ``client`` runs
    the per-pair work and the proofs on its workers (bit for bit the same
    certificate; `certify_constraint_generation`).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.joint import JointSystem
    >>> from ctrl_pwa.certification.constraint_generation import certify_search
    >>> J = JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]), [[1.0], [0.0]],
    ...                 [[-1.0], [1.0]], [[1.0, 0.0]], np.zeros((0, 3)),
    ...                 np.zeros((1, 1)), 0.1)
    >>> cert = certify_search({(0, 0): J}, None, None, 1.0, 1.0, 1e-7,
    ...                       None, 0.05, False)
    >>> cert.verify().ok, bool(0 < cert.lam < 2.0), len(cert.search) > 3
    (True, True, True)
    """
    lam_rtol = get_default("certificate.lam_search_rtol", lam_rtol)
    work = []
    opts = dict(solver=solver, ubar_sup=ubar_sup, x2_sup=x2_sup,
                margin=margin, return_info=True, client=client)
    if lam is not None:
        cert, info = certify_constraint_generation(joints, lam, **opts)
        # no proof: not a certificate
        return prove_or_repair(cert, client)

    def attempt(lv):
        try:
            cert, info = certify_constraint_generation(
                joints, lv, initial=work or None, diagnose=False, **opts)
            cert = prove_or_repair(cert, client)  # no proof: no certificate
        except CertificateError:
            logger.info("certify: lam=%.6g -> infeasible", lv)
            return None
        for p in info["working_set"]:
            if p not in work:
                work.append(p)
        logger.info("certify: lam=%.6g -> %s (%d rounds, working set %d)", lv,
                  cert.bound, info["rounds"], len(info["working_set"]))
        return cert

    def infeasible(lv):
        # name the worst pair properly at the last lambda tried
        certify_constraint_generation(joints, lv, **opts)

    return search_lambda(attempt, joints, lam_range, lam_rtol, infeasible)
