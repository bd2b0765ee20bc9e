"""The master problem of constraint generation: (L1)-(L3) and the
objective on the representatives of the working set, stated for cvxpy
(`master_cvxpy`), directly for Clarabel (`master_clarabel`) or for the
interior-point `~ctrl_pwa.certification.block_sdp.CongruenceSDP`
(`master_ipm`); see `ctrl_pwa.certification.constraint_generation.loop`."""

import math
import time
import warnings

import numpy as np

from ..block_sdp import CongruenceSDP
from ..block_sdp_farkas import farkas_candidate, prove_infeasible
from ..lmi import OBJECTIVE_TRACE_WEIGHT, SOLVER_MAX_ITERATIONS
from .packing import shared_channel

__all__ = ["MASTERS"]

#: How the master problem can be solved (``master=`` of
#: `certify_constraint_generation`).
MASTERS = ("ipm", "clarabel", "cvxpy")

# The weight of the trace regulariser and the iteration cap of one
# interior-point solve are the monolithic problem's (lmi.py:
# OBJECTIVE_TRACE_WEIGHT, SOLVER_MAX_ITERATIONS): the two objectives are
# the same function.


# ---------------------------------------------------------------------------
# the master problem (cvxpy)
# ---------------------------------------------------------------------------
def solve_cvxpy(prob, solver):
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


def master_cvxpy(reps, N, lifted, lam, wscale, solver, relax=False, cap=None):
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
    tc = None
    d = shared_channel(reps)
    if not relax and d is not None:
        # t_c >= lambda_max(diag(d) M_11 diag(d)), d = T^-1 on x~
        tc = cvx.Variable(name="t_c")
        Lc = np.eye(N, len(d)) * d[None, :]
        cons.append(tc * np.eye(len(d)) - Lc.T @ M @ Lc >> 0)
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
    status, sec = solve_cvxpy(prob, solver)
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


def clarabel_settings():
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


class Svec:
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
    sN = Svec(N)
    T = sN.rows(sN.cols(Kvec))          # (nN, nM)
    if D_out == N:
        return T
    out = np.zeros((Svec(D_out).n, T.shape[1]))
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


def master_clarabel(work, allp, N, lifted, lam, wscale, work1=None):
    """The master problem: (L3) on the working set ``work``, (L1) on
    ``work1`` (default ``work``), the objective terms of every pair in
    ``allp`` (they involve M only and are 2 x 2 blocks), stated as
    numpy-built sparse data for Clarabel.
    Returns (M, m, {key: (None, W)}, status, seconds)."""
    import clarabel
    import scipy.sparse as sps

    sN = Svec(N)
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
        sD = Svec(pd.D)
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
        sD = Svec(pd.D3)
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
            sq = Svec(q)
            TM = -(w ** 2) * sq.rows(sN.cols(np.kron(B.T, B.T)))
            psd(TM, {c: sq.of(np.eye(q))}, np.zeros(sq.n), q)
    if any_c:
        # t_c I - diag(d) M_11 diag(d): the svec of M_11 leads svec(M)
        d = shared_channel(allp)
        sn = Svec(n)
        TM = np.zeros((sn.n, nM))
        TM[np.arange(sn.n), np.arange(sn.n)] = -(d[sn.I] * d[sn.J])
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
    st = clarabel_settings()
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


#: `master_ipm` uses its ``warm`` store (issue 21 item 6).  False: cold
#: starts always (the baseline of benchmarks/bench_small_models.py).
WARM_START = True


#: Objective terms equal to this many significant digits (a count) are
#: one term of the master: the balanced channels of equal B's differ by
#: rounding (4e-16 measured on the family), which is far below the
#: master's tolerance and never reaches the certificate (every pair's term
#: is evaluated on the returned M by the verification).
_TERM_DIGITS = 12


def _rounded(X):
    """X to _TERM_DIGITS significant digits of its largest entry, as
    bytes (a dictionary key)."""
    X = np.asarray(X, float)
    s = float(np.max(np.abs(X), initial=0.0))
    if s == 0.0:
        return X.shape, b""
    e = math.floor(math.log10(s))
    return X.shape, np.round(X * 10.0 ** (-e), _TERM_DIGITS).tobytes(), e


def distinct_terms(objp):
    """The pairs of ``objp`` whose objective terms differ: one per set of
    (B, w) terms and c_bound equal to `_TERM_DIGITS` digits (an extension
    beyond the paper).  The epigraph rows tau >= sum t + c^2 t_c +
    (lam/2)^2 m of two such pairs are one constraint, so the master
    states it once: on the benchmark family the modes share one B, and
    the 116 2 x 2 objective blocks of the 200x12 grid master (seed 17)
    were 2 distinct ones.  (Not the cause of that master's stall, see
    `ctrl_pwa.certification.block_sdp_factor`: it stalled without the
    copies too; a smaller master, and copies of a constraint make its
    dual multipliers non-unique.)"""
    seen, out = set(), []
    for pd in objp:
        key = (tuple((B.shape, _rounded(w * B)) for B, w in pd.terms),
               _rounded(np.array([pd.cbound])))
        if key not in seen:
            seen.add(key)
            out.append(pd)
    return out


def master_ipm(work, objp, N, lifted, lam, wscale, work1, warm=None):
    """The master problem solved by the interior-point method of
    `ctrl_pwa.certification.block_sdp` (Schur complement from Kronecker products): (L3)
    on ``work``, (L1) on ``work1``, the objective terms of ``objp``.
    ``warm`` (a dict, optional) keeps the last converged iterate per
    problem shape: a master of the same shape (the next lambda of a
    search) starts from it (`CongruenceSDP.solve`'s ``start``).
    Returns (M, m, {key: (None, W)}, status, seconds), M None when the
    method did not converge."""

    n = objp[0].n
    objp = distinct_terms(objp)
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
        # t_c I - L' M L with L = T^-1 [I_n; 0] = [diag(d); 0]
        d = shared_channel(objp)
        sdp.add_cong((np.eye(N, n) * d[None, :])[None], [-1.0],
                     np.zeros((1, n, n)), idx=[[itc]],
                     F=np.eye(n)[None, None])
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
    shape = (sdp.nvar, tuple(g.G.shape for g in sdp.groups))
    warm = warm if WARM_START else None
    res = sdp.solve(c, start=None if warm is None else warm.get(shape))
    if warm is not None and res.status == "solved":
        warm[shape] = sdp.last_iterate
    status = (f"{res.status} (block_sdp: {res.iterations} iterations, gap "
              f"{res.gap:.1e})")
    if res.status not in ("solved", "inaccurate"):
        # the dual iterate of a run that did not converge, as a Farkas
        # certificate: reported infeasible only when proven
        # (`block_sdp_farkas.prove_infeasible`), else the caller falls
        # back to Clarabel (a solver failure is not infeasibility)
        t0 = time.perf_counter()
        verdict = prove_infeasible(sdp, farkas_candidate(
            sdp, sdp.last_iterate[2]))
        sec = res.seconds + time.perf_counter() - t0
        if verdict.ok:
            status = (f"infeasible (block_sdp: proven Farkas certificate, "
                      f"{res.iterations} iterations, b {verdict.b:.2e})")
        else:
            status += f"; no infeasibility proof: {verdict.reason}"
        return None, None, {}, status, sec
    z = res.y[nM:]
    M = 0.5 * (res.M + res.M.T)
    m = float(z[im]) if lifted else 0.0
    return M, m, _unpack_W(work, z, wcols), status, res.seconds
