"""Stating and solving the certificate LMIs: UNTRUSTED solver-side code.

Nothing here needs to be right for a certificate to be sound: every
solver answer is turned into a `~ctrl_pwa.certification.certificate.Certificate` and
accepted only if `~ctrl_pwa.certification.certificate.Certificate.verify` (numpy, in
`ctrl_pwa.certification.certificate`) passes.  A mistake here costs a certificate (an
infeasible problem or a failed verification), never soundness.

The problem (paper eqs. (14), (15), (25),
(26), with the margins and the D9 objective documented in
`~ctrl_pwa.certification.solve.certify`) is stated ONCE, in `_state`, through a
small backend adapter with the operations it needs: a symmetric or scalar
variable, a constant, the congruence T' X T, the Lyapunov term
A' X + X A, a PSD or elementwise constraint, the trace, and solve.
`_Picos` (default solver "cvxopt") and `_Cvxpy` (solver "CLARABEL", or
"SCS" if Clarabel is missing) implement it; the constant matrices and
margins are computed once in numpy (`_ProblemData`), so both backends
solve literally the same problem.
"""

import dataclasses
import logging
import time
import warnings

import numpy as np

from .certificate import Certificate
from .certificate_lmis import (balanced_matrices, maxabs, norm2, pair_scale,
                               scale_spread, significant_entries,
                               lmi_matrices)
from ..config import get_default
from ..errors import CertificateError, ModelError

_log = logging.getLogger(__name__)

__all__ = ["BACKENDS"]

#: Allowed values of ``backend``: the modelling layer that states the LMIs
#: (picos, default solver "cvxopt"; cvxpy, default solver "CLARABEL" if
#: installed, else "SCS").
BACKENDS = ("picos", "cvxpy")

#: Weight of the trace regulariser trace(M)/N in the objective, relative to
#: the largest weighted D9 gain term w_k^2 ||B_k||^2 (a dimensionless ratio,
#: small enough not to move the optimum of the bound; it only fixes the
#: directions of M that the bound does not see).
OBJECTIVE_TRACE_WEIGHT = 1e-6

#: Iteration cap of one interior-point solve (a count).  Interior-point
#: methods converge in tens of iterations; a problem that needs hundreds
#: is infeasible or ill-posed, and without a cap cvxopt was seen to spend
#: ~40 s on one infeasible random system before failing.
SOLVER_MAX_ITERATIONS = 300

#: The relaxed diagnosis problem (run only after a failure) bounds
#: trace(M) by this multiple of N * max(1, ||C'||^2).
_DIAGNOSIS_TRACE_CAP = 1e3


# ---------------------------------------------------------------------------
# the numbers both backends use
# ---------------------------------------------------------------------------
def margin_scale(J, T=None):
    """Problem scale of a pair for the strictness margins,
    max(1, ||A'||, ||C'||^2) (of the balanced problem, T^-1 A' T and C' T,
    when ``T`` is given); the monolithic problem and constraint
    generation both use it."""
    A = np.asarray(J.A_prime, float)
    C = np.asarray(J.C_prime, float)
    if T is not None:
        A, C = A / T[:, None] * T[None, :], C * T[None, :]
    return max(1.0, norm2(A), norm2(C) ** 2)


def balanced_channel(B, T=None):
    """An input channel of the joint state in the balanced coordinates
    omega = T omega_s: T^-1 B (``B`` itself when ``T`` is None).  The D9
    gains ||M^1/2 B|| are unchanged by it: M = T^-1 M_s T^-1."""
    B = np.asarray(B, float)
    return B if T is None else B / np.asarray(T, float)[:, None]


def lmi_terms(J, ubar_sup, x2_sup, T=None):
    """(B, weight) of the three D9 gain terms with nonzero weight (rows
    divided by ``T`` when given: B_s = T^-1 B).  The disturbance term is
    the joint system's ``disturbance_channels``: (C_c, c_bound), and the
    remainder (C_perp, c_perp) of a structured disturbance."""
    out = []
    dist = getattr(J, "disturbance_channels", None) or [(J.C_c, J.c_bound)]
    for B, w in ((np.asarray(J.B2, float), ubar_sup), *dist,
                 (np.asarray(J.B1, float), x2_sup)):
        w = float(w)
        if w > 0 and B.size and maxabs(B) > 0:
            out.append((balanced_channel(B, T), w))
    return out


# ---------------------------------------------------------------------------
# balancing (issue 8, defect 7): a diagonal similarity on the joint state
# ---------------------------------------------------------------------------
def balance_scales(joints):
    """Diagonal balancing T (N,) of the joint state, omega = T omega_s, or
    None when the problem is well scaled.

    log2 T solves, in the least-squares sense, "every nonzero entry of the
    balanced data has magnitude 1": T^-1 A'_p T (off-diagonal), C'_p T,
    T^-1 B1_p, T^-1 B2_p, and equal magnitudes along each row of
    Ebar_p blkdiag(T, 1) (a row's overall scale is absorbed by U_p, W_p).
    Entries that are rounding noise relative to the pair's data
    (`significant_entries`) give no equation.
    C_c = [I; 0] (or [D; 0]) is left out: the disturbance ball ||c|| <= c_bound is
    stated in the user's units, so it does not move with them.  If the
    states are given in other units, x_1 -> S x_1, every equation shifts
    by log2 S, so the balanced
    problem is the same (up to rounding T to powers of two).  Powers of two
    make every balanced matrix, and the certificate's M = T^-1 M_s T^-1,
    an exact rescaling.  T is used only when it spreads by more than
    ``defaults["certificate.balance_min_spread"]`` (by default 1: whenever
    it is not the identity, since the balanced solve is the more accurate
    one and makes the bound the same in any units to about 1e-7), and
    only when it leaves the data no more spread than it found them
    (`scale_spread`), which `Certificate.verify` requires.
    """
    N = next(iter(joints.values())).N
    # every equation reads log2 t_p - log2 t_q = v (q = N: no second
    # term); collected as index arrays, pair by pair, without a loop over
    # the entries (3.7 s at 1000 pairs of N = 22 with one)
    P, Q, V = [], [], []

    def eqs(p, q, v):
        P.append(np.asarray(p, dtype=np.intp))
        Q.append(np.broadcast_to(np.asarray(q, dtype=np.intp), len(P[-1])))
        V.append(np.asarray(v, dtype=float))

    none = N
    for J in joints.values():
        scale = pair_scale(J)
        A = np.asarray(J.A_prime, float)
        i, j = significant_entries(A, scale)
        off = i != j                   # (T^-1 A T)_ij = A_ij t_j / t_i
        i, j = i[off], j[off]
        eqs(j, i, -np.log2(np.abs(A[i, j])))
        C = np.asarray(J.C_prime, float)
        r, j = significant_entries(C, scale)
        eqs(j, none, -np.log2(np.abs(C[r, j])))
        for B in (np.asarray(J.B1, float), np.asarray(J.B2, float)):
            i, k = significant_entries(B, scale)
            eqs(i, none, np.log2(np.abs(B[i, k])))
        # equal magnitudes along each row of Ebar blkdiag(T, 1): the
        # consecutive significant entries of a row (each row is judged
        # against max(scale, its own largest entry), as
        # `significant_entries` of the row does)
        E = np.abs(np.asarray(J.Ebar, float)[:, :N])
        if E.size:
            ref = np.maximum(float(scale), E.max(axis=1))
            r, c = np.nonzero(E > get_default(
                "certificate.balance_zero_rtol") * ref[:, None])
            nxt = np.flatnonzero(r[:-1] == r[1:])
            a, b = c[nxt], c[nxt + 1]
            eqs(a, b, np.log2(E[r[nxt], b]) - np.log2(E[r[nxt], a]))
    P, Q, V = (np.concatenate(X) if X else np.zeros(0) for X in (P, Q, V))
    if not len(V):
        return None
    # identical rows e_p - e_q are merged (same least-squares problem: a
    # group of n rows with values v_k is the row sqrt(n) (e_p - e_q) with
    # value sum(v_k) / sqrt(n)), so lstsq sees at most N (N + 1) rows
    key, inv, cnt = np.unique(P * (N + 1) + Q, return_inverse=True,
                              return_counts=True)
    w = np.sqrt(cnt.astype(float))
    rows = np.zeros((len(key), N + 1))
    rows[np.arange(len(key)), key // (N + 1)] = w
    rows[np.arange(len(key)), key % (N + 1)] -= w
    rhs = np.bincount(inv.ravel(), weights=V, minlength=len(key)) / w
    t = np.linalg.lstsq(rows[:, :N], rhs, rcond=None)[0]
    if not np.all(np.isfinite(t)):
        return None
    T = np.exp2(np.round(t))
    if T.max() / T.min() <= get_default("certificate.balance_min_spread"):
        return None
    # the least squares above equalise the entries' logarithms, which can
    # still widen the ratio largest / smallest entry that
    # `Certificate.verify` judges a balancing by ("balance spread"); such a
    # T would be refused, so it is not used (measured: random matched
    # strip systems, 10 x 4 to 60 x 4, spread 8.8e3 -> 1.2e4 and
    # 1.4e4 -> 2.3e4)
    if scale_spread(joints, T) > scale_spread(joints, None):
        return None
    return T


class _PairLMI:
    """Backend-independent data of one pair's LMIs: every constant matrix
    and margin the modelling layer needs, computed once in numpy so that
    the picos and cvxpy problems are built from the same numbers."""

    __slots__ = ("pair", "tag", "mats", "lifted", "D", "b", "mg", "ID",
                 "blk", "CtC", "JN", "ee", "terms", "lam", "wrows", "Eh")

    def __init__(self, J, lam, lifted, margin, ubar_sup, x2_sup, tag,
                 T=None):
        N = J.N
        self.pair = J.pair
        self.tag = tag
        self.lam = float(lam)
        self.mats = lmi_matrices(J, lam, lifted)
        if T is not None:
            self.mats = balanced_matrices(self.mats, T)
        self.lifted = bool(lifted)
        self.D = self.mats.A.shape[0]
        self.b = self.mats.E.shape[0]
        if lifted:
            self.JN = np.hstack([np.eye(N), np.zeros((N, 1))])
            self.ee = np.zeros((N + 1, N + 1))
            self.ee[N, N] = 1.0
            self.blk = np.diag([1.0] * N + [0.0])
        else:
            self.JN = self.ee = None
            self.blk = np.eye(N)
        self.mg = margin * margin_scale(J, T)
        self.ID = np.eye(self.D)
        self.CtC = self.mats.C.T @ self.mats.C
        self.terms = lmi_terms(J, ubar_sup, x2_sup, T)
        # A lifted cell whose affine rows all have right-hand sides of one
        # sign (an end strip, a cell containing the origin) is degenerate:
        # (L3)'s last diagonal entry -f'Wf <= 0 forces W to vanish on the
        # affine rows, and (L3) is then the reduced one bordered by zeros
        # (docs/scale.md, "The degenerate lifted form").  Stating the
        # bordered one leaves the problem without a strictly feasible
        # point (cvxopt's Cholesky KKT solver then fails, and picos falls
        # back to a dense LDL factorisation of the whole KKT system); so
        # (L3) is stated reduced, with W on the homogeneous rows only.
        # The certificate holds the same W embedded with zeros: exact.
        self.wrows = self.Eh = None
        g = self.mats.E[:, -1] if lifted and self.b else np.zeros(0)
        if np.any(g != 0) and not (np.any(g > 0) and np.any(g < 0)):
            self.wrows = np.flatnonzero(g == 0)
            self.Eh = self.mats.E[self.wrows, :N]


class _ProblemData:
    """Everything a backend needs to state the LMIs (L1)-(L3) at one
    lambda, or at a per-pair lambda_p when ``lam`` is a dict pair ->
    lambda_p (one common M; ``self.lam`` is then min_p lambda_p, the rate
    of the constant bound in the objective): the pairs in order, which
    pairs share M and m, the per-pair constants (`_PairLMI`), the
    objective scale and, for the relaxed
    diagnosis problem, the trace cap."""

    def __init__(self, joints, lifted, lam, structure, ubar_sup, x2_sup,
                 margin, relax, T=None):
        self.pairs = list(joints)
        self.N = next(iter(joints.values())).N
        per_pair = isinstance(lam, dict)
        self.lam = min(lam.values()) if per_pair else lam
        self.structure = structure
        self.relax = relax
        self.common = structure == "common"
        self.any_lifted = any(lifted.values())
        self.data = []
        wscale = 0.0
        for p in self.pairs:
            pd = _PairLMI(joints[p], lam[p] if per_pair else lam, lifted[p],
                          margin, ubar_sup, x2_sup, f"_{p[0]}_{p[1]}", T)
            if not relax:
                for B, w in pd.terms:
                    wscale = max(wscale, w ** 2 * norm2(B) ** 2)
            self.data.append(pd)
        self.wscale = wscale if wscale > 0 else 1.0
        self.nM = 1 if self.common else len(self.pairs)
        self.cap = _DIAGNOSIS_TRACE_CAP * self.N * max(
            [1.0] + [norm2(pd.mats.C) ** 2 for pd in self.data]) * self.nM


# ---------------------------------------------------------------------------
# the backend adapters: the only code that differs between picos and cvxpy
# ---------------------------------------------------------------------------
class _Picos:
    """picos: ``*`` is the matrix product, constants are wrapped."""

    def __init__(self):
        import picos

        self.pc = picos
        self.prob = picos.Problem()

    def symmetric(self, name, n):
        return self.pc.SymmetricVariable(name, n)

    def scalar(self, name):
        return self.pc.RealVariable(name)

    def const(self, X):
        return self.pc.Constant(X)

    def congruence(self, T, X):
        """T' X T for a constant T."""
        T = self.pc.Constant(T)
        return T.T * X * T

    def lyapunov(self, A, X):
        """A' X + X A for a constant A."""
        A = self.pc.Constant(A)
        return A.T * X + X * A

    def psd(self, lhs, rhs):
        self.prob.add_constraint(lhs >> rhs)

    def nonneg(self, X):
        self.prob.add_constraint(X >= 0)

    def less(self, a, b):
        self.prob.add_constraint(a <= b)

    def trace(self, X):
        return self.pc.trace(X)

    def solve(self, objective, solver, verbose):
        self.prob.set_objective("min", objective)
        sol = self.prob.solve(solver=solver, verbosity=1 if verbose else 0,
                              primals=None, duals=False,
                              max_iterations=SOLVER_MAX_ITERATIONS)
        return str(sol.claimedStatus)


class _Cvxpy:
    """cvxpy: ``@`` is the matrix product, constants stay numpy.  A cvxpy
    PSD constraint ``X >> Y`` constrains the symmetric part of X - Y;
    every matrix `_state` builds is symmetric by construction, so this is
    the picos constraint."""

    def __init__(self):
        import cvxpy

        self.cp = cvxpy
        self.cons = []

    def symmetric(self, name, n):
        return self.cp.Variable((n, n), symmetric=True, name=name)

    def scalar(self, name):
        return self.cp.Variable(name=name)

    def const(self, X):
        return np.asarray(X, dtype=float)

    def congruence(self, T, X):
        return T.T @ X @ T

    def lyapunov(self, A, X):
        return A.T @ X + X @ A

    def psd(self, lhs, rhs):
        self.cons.append(lhs >> rhs)

    def nonneg(self, X):
        self.cons.append(X >= 0)

    def less(self, a, b):
        self.cons.append(a <= b)

    def trace(self, X):
        return self.cp.trace(X)

    def solve(self, objective, solver, verbose):
        prob = self.cp.Problem(self.cp.Minimize(objective), self.cons)
        with warnings.catch_warnings():
            # "solution may be inaccurate": the numpy verification decides
            warnings.simplefilter("ignore", UserWarning)
            caps = {"CLARABEL": {"max_iter": SOLVER_MAX_ITERATIONS},
                    "SCS": {"max_iters": 100 * SOLVER_MAX_ITERATIONS}}
            prob.solve(solver=solver, verbose=bool(verbose),
                       **caps.get(str(solver).upper(), {}))
        return str(prob.status)


_ADAPTERS = {"picos": _Picos, "cvxpy": _Cvxpy}


# ---------------------------------------------------------------------------
# the problem, stated once
# ---------------------------------------------------------------------------
def _multiplier(be, name, E):
    """An elementwise nonnegative symmetric multiplier X on the rows of E
    and E' X E (the S-procedure term of paper eqs. (14), (15));
    (None, zeros) when E has no rows."""
    b, D = E.shape
    if not b:
        return None, be.const(np.zeros((D, D)))
    X = be.symmetric(name, b)
    be.nonneg(X)
    return X, be.congruence(E, X)


def _state(d, be):
    """State the LMIs (L1)-(L3) of `d` (paper eqs. (14)/(25),
    (15)/(26)) and the objective in backend ``be``.
    Returns ((Mvars, mvars, UW, s), objective)."""
    pairs, N, lam = d.pairs, d.N, d.lam
    Mvars, mvars = {}, {}
    if d.common:
        Mc = be.symmetric("M", N)
        mc = be.scalar("m") if d.any_lifted else None
        for p in pairs:
            Mvars[p], mvars[p] = Mc, mc
    else:
        for pd in d.data:
            Mvars[pd.pair] = be.symmetric(f"M{pd.tag}", N)
            mvars[pd.pair] = be.scalar(f"m{pd.tag}") if pd.lifted else None
    s = be.scalar("s") if d.relax else None
    tau = None if d.relax else be.scalar("tau")
    UW = {}
    for pd in d.data:
        p, mats = pd.pair, pd.mats
        M, m = Mvars[p], mvars[p]
        if pd.lifted:
            JMJ = be.congruence(pd.JN, M)
            Mb = JMJ + m * be.const(pd.ee)
            lamM = pd.lam * JMJ
        else:
            Mb = M
            lamM = pd.lam * M
        mg, ID = pd.mg, pd.ID
        U, EUE = _multiplier(be, f"U{pd.tag}", mats.E)
        if pd.wrows is not None:
            # degenerate lifted cell: (L3) reduced (see _PairLMI)
            N_ = pd.D - 1
            W, EWE = _multiplier(be, f"W{pd.tag}", pd.Eh)
            L3 = be.lyapunov(mats.A[:N_, :N_], M) + pd.lam * M + EWE
            blk3 = np.eye(N_)
        else:
            W, EWE = _multiplier(be, f"W{pd.tag}", mats.E)
            L3 = be.lyapunov(mats.A, Mb) + EWE + lamM
            blk3 = pd.blk
        UW[p] = (U, W)
        # (L1), paper eqs. (14)/(25), with a margin
        be.psd(Mb - be.const(pd.CtC), mg * ID)
        if d.relax:
            be.psd(Mb - EUE + s * be.const(ID), mg * ID)
            be.psd(-L3 + s * be.const(blk3), mg * blk3)
            continue
        # (L2) strict via the margin; (L3) margin on the omega block
        be.psd(Mb - EUE, mg * ID)
        be.psd(-L3, mg * blk3)
        # D9 objective terms: w^2 B' M B <= t I (Mbar^1/2 Bbar = [M^1/2 B; 0]),
        # weighted (lam / lam_p)^2 so that each pair's term is its own level
        # sqrt(m) + 2 d_p / lam_p in units of lam = min_p lam_p (weight 1
        # with one lambda)
        wp = (lam / pd.lam) ** 2
        rhs = 0
        for k, (B, w) in enumerate(pd.terms):
            t = be.scalar(f"t{pd.tag}_{k}")
            be.psd(t * be.const(np.eye(B.shape[1]))
                   - (w ** 2) * be.congruence(B, M), 0)
            rhs = rhs + (t if wp == 1.0 else wp * t)
        if m is not None:
            rhs = rhs + (lam / 2.0) ** 2 * m
        be.less(rhs, tau)
    Mlist = [Mvars[pairs[0]]] if d.common else [Mvars[p] for p in pairs]
    trM = sum(be.trace(Mv) for Mv in Mlist)
    if d.relax:
        be.less(trM, d.cap)
        objective = s
    else:
        objective = ((tau + OBJECTIVE_TRACE_WEIGHT * d.wscale * trM / N)
                     * (1.0 / d.wscale))
    return (Mvars, mvars, UW, s), objective


#: Prefix of the status of a solve that raised; the solver's own message
#: is not passed on (it names the solver's internals, not the problem).
SOLVER_ERROR = "solver error"


def solve_lmis(joints, lifted, lam, structure, ubar_sup, x2_sup, margin,
               solver, verbose, relax=False, backend="picos", balance=None):
    """Build and solve the LMIs once with ``backend`` (in the balanced
    coordinates omega = T omega_s when ``balance`` is T).  Returns
    (values, status, seconds) with values = dict(M=, m=, U=, W=) of numpy
    numbers in the ORIGINAL coordinates, M = T^-1 M_s T^-1 (or None when
    the solver returned no primal point)."""
    d = _ProblemData(joints, lifted, lam, structure, ubar_sup, x2_sup,
                     margin, relax, balance)
    be = _ADAPTERS[backend]()
    (Mvars, mvars, UW, s), objective = _state(d, be)
    t0 = time.perf_counter()
    try:
        status = be.solve(objective, solver, verbose)
    except Exception as exc:  # noqa: BLE001 - any solver failure
        status = SOLVER_ERROR
        _log.info("certify: %s/%s raised %r", backend, solver, exc)
    elapsed = time.perf_counter() - t0
    N = d.N

    def val(x, shape):
        v = getattr(x, "value", None) if x is not None else None
        if v is None:
            return None
        return np.array(v, dtype=float).reshape(shape)

    values = {"M": {}, "m": {}, "U": {}, "W": {}}
    for p, pd in zip(d.pairs, d.data):
        Mv = val(Mvars[p], (N, N))
        if Mv is None:
            return None, status, elapsed
        values["M"][p] = 0.5 * (Mv + Mv.T)
        if balance is not None:        # undo omega = T omega_s (exact)
            values["M"][p] = values["M"][p] / balance[:, None] \
                / balance[None, :]
        if mvars[p] is not None:
            mv = val(mvars[p], ())
            if mv is None:
                return None, status, elapsed
            values["m"][p] = float(mv)
        else:
            values["m"][p] = 0.0
        b = np.asarray(joints[p].Ebar).shape[0]
        rows = pd.wrows
        for key, X in zip("UW", UW[p]):
            r = np.arange(b) if key == "U" or rows is None else rows
            if X is None:
                values[key][p] = np.zeros((b, b)) if key == "W" and \
                    rows is not None else np.zeros((0, 0))
                continue
            Xv = val(X, (len(r), len(r)))
            if Xv is None:
                return None, status, elapsed
            # symmetrise and project onto the nonnegative orthant; the
            # verification then decides on exactly these numbers
            Xv = np.clip(0.5 * (Xv + Xv.T), 0.0, None)
            if len(r) < b:          # W of a degenerate cell, embedded
                full = np.zeros((b, b))
                full[np.ix_(r, r)] = Xv
                Xv = full
            values[key][p] = Xv
    if relax:
        sv = val(s, ())
        if sv is None:
            return None, status, elapsed
        values["s"] = float(sv)
    return values, status, elapsed


def make_certificate(joints, lifted, lam, structure, values, status,
                     elapsed, solver, ubar_sup, x2_sup, margin,
                     backend="picos", balance=None):
    """Wrap solver numbers in an (unverified) `Certificate`."""
    pairs = list(joints)
    if structure == "common":
        M0 = values["M"][pairs[0]]
        Ms = {p: M0 for p in pairs}
    else:
        Ms = dict(values["M"])
    per_pair = isinstance(lam, dict)
    return Certificate(
        lam=float(min(lam.values()) if per_pair else lam), pairs=pairs,
        pair_lam=({p: float(lam[p]) for p in pairs} if per_pair
                  else None), M=Ms,
        m={p: (values["m"][p] if lifted[p] else 0.0) for p in pairs},
        U=dict(values["U"]), W=dict(values["W"]), lifted=dict(lifted),
        structure=structure, solver=solver, status=status,
        solve_time=elapsed, joints=dict(joints), ubar_sup=float(ubar_sup),
        x2_sup=float(x2_sup), margin=float(margin), backend=backend,
        balance=None if balance is None else np.array(balance, dtype=float))


def attempt_lmis(joints, lifted, lam, structure, ubar_sup, x2_sup, margin,
                 solver, verbose, backend="picos", balance=None):
    """Solve at one lambda with ``backend`` and verify.  Returns (cert or
    None, info) where info is the status / verification report of a
    failure.  The same verification decides for every backend."""
    values, status, elapsed = solve_lmis(joints, lifted, lam, structure,
                                         ubar_sup, x2_sup, margin, solver,
                                         verbose, backend=backend,
                                         balance=balance)
    if values is None:
        return None, {"status": status, "report": None}
    cert = make_certificate(joints, lifted, lam, structure, values, status,
                            elapsed, solver, ubar_sup, x2_sup, margin,
                            backend, balance)
    report = cert.verify(raise_on_failure=False)
    if not report.ok:
        return None, {"status": status, "report": report}
    # the float estimate ranks candidates; prove_or_repair replaces it by
    # the proven precision once the candidate is proven
    cert = dataclasses.replace(
        cert, bound=cert.precision_estimate(0.0, ubar_sup, x2_sup))
    return cert, {"status": status, "report": report}


# ---------------------------------------------------------------------------
# backend and solver names
# ---------------------------------------------------------------------------
def _cvxpy_default_solver():
    import cvxpy

    return "CLARABEL" if "CLARABEL" in cvxpy.installed_solvers() else "SCS"


def backend_solver(backend, solver):
    """Check ``backend`` and ``solver``; return them with the backend's
    default solver filled in."""
    if backend not in BACKENDS:
        raise ModelError(f"certify: backend must be one of {BACKENDS}, got "
                         f"{backend!r}.")
    if backend == "picos":
        import picos

        solver = "cvxopt" if solver is None else str(solver)
        avail = picos.available_solvers()
    else:
        import cvxpy

        solver = _cvxpy_default_solver() if solver is None \
            else str(solver).upper()
        avail = cvxpy.installed_solvers()
    if solver not in avail:
        raise CertificateError(f"certify: solver {solver!r} is not available"
                               f" to {backend}; available: {avail}.")
    return backend, solver
