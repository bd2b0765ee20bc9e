"""Gain co-design: interface gains K_i chosen together with a common M to
make the error bound small, under a limit on the gains.

An extension beyond the paper (it fixes K_i by hand); the derivation is on
the docs page "Tightness of the bounds" (``theory/tightness``).  The
synthesis only *proposes* gains: `ctrl_pwa.certify` then certifies them as
usual (full M, S-procedure, lambda search, numpy re-verification), and only
that certificate is trusted.

Route ``"convex"`` (default).  Restrict M to blkdiag(M_1, M_2) on
omega = [x~; x_2] and drop the S-procedure multipliers.  The joint matrix
A' = blkdiag(A_i + B_i K_i, F_j + G_j L_j) is block diagonal, so with
X = M_1^-1 and Y_i = K_i X the decay LMI (L3) of every pair splits into::

    A_i X + B_i Y_i + (A_i X + B_i Y_i)' + lam X  <= -eps I      (x~ block)
    (F_j + G_j L_j)' M_2 + M_2 (F_j + G_j L_j) + lam M_2 <= -eps I

and (L1) M_1 >= C_i' C_i is [[X, X C_i'], [C_i X, I]] >= 0.  The terms of
the corrected bound (D9), w_k^2 B_k' M B_k <= t_pk I, become
[[t_pk I - w_k^2 B_k2' M_2 B_k2, w_k B_k1'], [w_k B_k1, X]] >= 0 (Schur),
with B_k = [B_k1; B_k2] in {B'_2, C_c, B'_1}; they do not depend on K.  All
of it is an SDP in (X, Y_i, M_2, t) at fixed lambda, with the objective of
`ctrl_pwa.certify` (tau >= sum_k t_pk for every pair).  The gain limit
||K_i|| <= g_i is K_i' K_i <= g_i^2 I, i.e. Y_i' Y_i <= g_i^2 X X.  X X is
not concave, but X X >= X X0 + X0 X - X0^2 for any X0, so
[[g_i^2 (X X0 + X0 X - X0^2), Y_i'], [Y_i, I]] >= 0 is a convex inner
approximation, exact at X = X0; starting from the conservative
||Y_i|| <= g_i mu, X >= mu I, a few such iterations (``refine``) tighten
it (each iterate stays feasible for the true limit).  lambda is searched
on a grid refined by golden section, for the smallest bound computed in
numpy from the synthesised M.

Route ``"alternating"``.  Start from gains within the limit (the largest
LQR gains, or ``K0``), certify them (`ctrl_pwa.certify`, full M with the
S-procedure), then alternate: with Mbar fixed, (L3) is an LMI in
(K_i, W_p, lambda) jointly (lambda Mbar is linear in lambda), so the
largest lambda the gains can reach under ``||K_i|| <= g_i`` is one SDP;
since the bound is sqrt(m) + 2 dbar(M) / lambda and dbar does not depend
on K, this K-step lowers the bound at fixed M; the M-step re-certifies at
that lambda.  Keeps the S-procedure, so it also works where the convex
route's block-diagonal, multiplier-free M is too restrictive.

Route ``"lqr"``.  The LQR family K_i = -lqr(A_i, B_i, q I, I) with the
largest q whose gains respect the limit (bisection on log q); the
comparison baseline.
"""

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import control as ct

from ..config import get_default
from ..errors import CertificateError, DimensionError, GainError, ModelError
from ..relation.interface import Interface
from ..relation.joint import joint_system
from ..certification.lam_search import golden_section
from ..certification.solve import certify
from ..relation.modes import mode_data

__all__ = ["CodesignResult", "synthesize_gains", "CODESIGN_ROUTES",
           "GAIN_FACTORS", "smallest_feasible_factor"]

#: Synthesis routes of `synthesize_gains`.
CODESIGN_ROUTES = ("convex", "alternating", "lqr")



@dataclass
class CodesignResult:
    """Gains proposed by `synthesize_gains` (not a certificate: certify
    them with `ctrl_pwa.certify`).

    Attributes
    ----------
    K : list of ndarray
        One gain per concrete mode.
    lam : float
        The decay rate the synthesis used (None for the LQR route).
    bound : float
        The corrected bound 2 dbar / lam of D9 evaluated in numpy on the
        synthesised (block-diagonal) M at (ubar_sup, x2_sup); the usual
        certificate of the same gains is at most this when the synthesis
        LMIs hold (it optimises over more M).
    gain_bound : list of float
        The limit per mode.
    route : str
    log : list of tuple
        ``(lam or q, bound or None)`` of the search.
    M : ndarray or None
        The synthesised M = blkdiag(M_1, M_2) (convex route).
    chosen : str
        Which candidate was kept ("synthesized", "iterate k" or
        "start k").
    certified : dict
        Certified bound at ``lam`` of each candidate (``select="certify"``).
    """

    K: list
    lam: object
    bound: float
    gain_bound: list
    route: str
    log: list = field(default_factory=list)
    M: object = None
    chosen: str = "synthesized"
    certified: dict = field(default_factory=dict)


@dataclass(frozen=True)
class _Problem:
    """What every route of `synthesize_gains` shares, built once there:
    the interface data of paper eqs. (10), (21) but the gains K_i (the
    unknowns), and the options that travel with them (the weights of the
    D9 bound, the abstraction switching of the joint systems, the cvxpy
    solver, the LMI margin), resolved to their defaults."""

    concrete: object
    abstraction: object
    P: np.ndarray
    Q: dict
    R: dict
    L: list
    pairs: tuple
    ubar_sup: float
    x2_sup: float
    switching: str
    solver: str
    margin: float

    def joints_for(self, Ks):
        """The joint systems of every pair under the gains ``Ks``."""
        itf = Interface(P=self.P, Q=self.Q, R=self.R, K=list(Ks),
                        L=list(self.L), pairs=list(self.pairs))
        return [joint_system(self.concrete, self.abstraction, itf, pr,
                             switching=self.switching) for pr in self.pairs]

    def certified_bound(self, Ks, lam):
        """The bound of the usual certificate of the gains ``Ks`` at
        ``lam`` (inf if infeasible)."""
        try:
            return float(certify(self.joints_for(Ks), lam=lam,
                                 ubar_sup=self.ubar_sup,
                                 x2_sup=self.x2_sup).bound)
        except CertificateError:
            return math.inf


def _gain_limits(gain_bound, s):
    if gain_bound is None:
        raise GainError("K='lmi' needs gain_bound=: a limit on ||K_i|| "
                        "(spectral norm), one number or one per mode.")
    g = np.atleast_1d(np.asarray(gain_bound, dtype=float)).reshape(-1)
    if g.size == 1:
        g = np.full(s, float(g[0]))
    if g.size != s:
        raise DimensionError(f"gain_bound has {g.size} entries; give one "
                             f"number or {s} (one per concrete mode).")
    if not np.all(np.isfinite(g)) or np.any(g <= 0):
        raise GainError(f"gain_bound must be finite and > 0, got "
                        f"{g.tolist()}.")
    return [float(v) for v in g]


def _pair_terms(con, abs_, prob):
    """Per pair: list of (B_k1, B_k2, w_k) of the D9 gain terms."""
    n, m = con.nstates, abs_.nstates
    P, Q, R, L = prob.P, prob.Q, prob.R, prob.L
    ubar_sup, x2_sup = prob.ubar_sup, prob.x2_sup
    out = {}
    for (i, j) in prob.pairs:
        A, B = con.As[i], con.Bs[i]
        F, G = abs_.As[j], abs_.Bs[j]
        D = B @ R[(i, j)] - P @ G
        Delta = A @ P + B @ Q[(i, j)] - P @ F
        off = np.asarray(con.offsets[i], dtype=float)
        Dm = None if con.dmatrix is None else np.asarray(con.dmatrix[i])
        if Dm is not None and Dm.shape == (n, n) and \
                np.array_equal(Dm, np.eye(n)):
            Dm = None
        if Dm is None:
            cb = float(np.linalg.norm(off) + con.dbound[i])
            dist = [(np.eye(n), np.zeros((m, n)), cb)]
        else:
            # structured disturbance (docs/theory/structured.md): the
            # channels [D_i; 0] and the remainder [I; 0]
            a = Dm.T @ off
            dist = [(Dm, np.zeros((m, Dm.shape[1])),
                     float(np.linalg.norm(a) + con.dbound[i])),
                    (np.eye(n), np.zeros((m, n)),
                     float(np.linalg.norm(off - Dm @ a) + con.cperp[i]))]
        terms = [(D, G, float(ubar_sup)), *dist,
                 (D @ L[j] + Delta, np.zeros((m, m)), float(x2_sup))]
        out[(i, j)] = [(B1, B2, w) for B1, B2, w in terms
                       if w > 0 and (np.abs(B1).max() > 0
                                     or np.abs(B2).max() > 0)]
    return out


def _bound(M, lam, terms, n):
    """2/lam max_p sum_k w_k ||M^1/2 B_k|| (corrected bound of D9, S0 = 0,
    m = 0), in numpy."""
    ev, V = np.linalg.eigh(0.5 * (M + M.T))
    R = (V * np.sqrt(np.clip(ev, 0.0, None))) @ V.T
    worst = 0.0
    for tl in terms.values():
        s = sum(w * np.linalg.norm(R @ np.vstack([B1, B2]), 2)
                for B1, B2, w in tl)
        worst = max(worst, s)
    return 2.0 * worst / lam


class _ConvexSDP:
    """The convex route's SDPs, stated once per kind with cvxpy parameters
    (lambda, the fixed gains K0, the linearisation point X0) so that the
    lambda search and the iterations only re-solve (DPP).

    kinds: ``"fixed"``: Y_i = K0_i X (only M is optimised); ``"lin"``: the
    gain limit linearised around X0; ``"mu"``: the conservative limit
    ||Y_i|| <= g_i mu, X >= mu I."""

    def __init__(self, con, abs_, Fcl, terms, glim, prob):
        self.args = (con, abs_, Fcl, terms, glim, prob.margin)
        self.solver = prob.solver
        self.probs = {}

    def _build(self, kind):
        import cvxpy as cpy
        con, abs_, Fcl, terms, glim, eps = self.args
        n, m, p = con.nstates, abs_.nstates, con.ninputs
        modes = sorted({i for (i, _) in terms})
        lam = cpy.Parameter(nonneg=True)
        X = cpy.Variable((n, n), symmetric=True)
        M2 = cpy.Variable((m, m), symmetric=True)
        par = {"lam": lam}
        if kind == "fixed":
            K0 = {i: cpy.Parameter((p, n)) for i in modes}
            par["K0"] = K0
            Ys = {i: K0[i] @ X for i in modes}
        else:
            Ys = {i: cpy.Variable((p, n)) for i in modes}
        tau = cpy.Variable()
        In, Im, Ip = np.eye(n), np.eye(m), np.eye(p)
        cons = [M2 >> eps * Im]
        if kind == "mu":
            mu = cpy.Variable()
            cons += [X >> mu * In, mu >= eps]
        else:
            cons += [X >> eps * In]
        if kind == "lin":
            X0 = cpy.Parameter((n, n), symmetric=True)
            X0sq = cpy.Parameter((n, n), symmetric=True)
            par["X0"], par["X0sq"] = X0, X0sq
        for i in modes:
            A, B, C = con.As[i], con.Bs[i], con.Cs[i]
            k = C.shape[0]
            AX = A @ X + B @ Ys[i]
            cons.append(AX + AX.T + lam * X << -eps * In)
            cons.append(cpy.bmat([[X, X @ C.T], [C @ X, np.eye(k)]]) >> 0)
            g = glim[i]
            if kind == "mu":
                cons.append(cpy.bmat([[g * mu * Ip, Ys[i]],
                                      [Ys[i].T, g * mu * In]]) >> 0)
            elif kind == "lin":
                lin = X @ X0 + X0 @ X - X0sq
                lin = 0.5 * (lin + lin.T)
                cons.append(cpy.bmat([[g * g * lin, Ys[i].T],
                                      [Ys[i], Ip]]) >> 0)
        for F in {id(F): F for F in Fcl}.values():
            cons.append(F.T @ M2 + M2 @ F + lam * M2 << -eps * Im)
        for pr, tl in terms.items():
            ts = []
            for B1, B2, w in tl:
                q = B1.shape[1]
                t = cpy.Variable()
                ts.append(t)
                top = t * np.eye(q) - (w * w) * (B2.T @ M2 @ B2)
                cons.append(cpy.bmat([[top, w * B1.T], [w * B1, X]]) >> 0)
            cons.append(tau >= sum(ts))
        scale = max(1.0, max(w * w * (np.linalg.norm(B1, 2) ** 2
                                      + np.linalg.norm(B2, 2) ** 2)
                             for tl in terms.values() for B1, B2, w in tl))
        prob = cpy.Problem(cpy.Minimize(tau / scale), cons)
        self.probs[kind] = (prob, par, X, M2, Ys, modes)
        return self.probs[kind]

    def solve(self, kind, lam, K0=None, X0=None):
        """Solve one SDP; returns (K list, M, X) or None."""
        import cvxpy as cpy
        con, abs_ = self.args[0], self.args[1]
        n, m, s = con.nstates, abs_.nstates, con.nmodes
        prob, par, X, M2, Ys, modes = self.probs.get(kind) or \
            self._build(kind)
        par["lam"].value = float(lam)
        if kind == "fixed":
            for i in modes:
                par["K0"][i].value = np.asarray(K0[i], float)
        if kind == "lin":
            X0 = 0.5 * (X0 + X0.T)
            par["X0"].value = X0
            sq = X0 @ X0
            par["X0sq"].value = 0.5 * (sq + sq.T)
        try:
            with warnings.catch_warnings():
                # "optimal_inaccurate" is accepted: the gains are only a
                # proposal, `certify` decides
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver=self.solver)
        except cpy.error.SolverError:
            return None
        if prob.status not in ("optimal", "optimal_inaccurate") \
                or X.value is None:
            return None
        Xv = 0.5 * (X.value + X.value.T)
        if np.linalg.eigvalsh(Xv).min() <= 0:
            return None
        Xi = np.linalg.inv(Xv)
        if kind == "fixed":
            K = [np.asarray(k, float).copy() for k in K0]
        else:
            K = [np.asarray(Ys[i].value, float) @ Xi if i in Ys
                 else np.zeros((con.ninputs, n)) for i in range(s)]
        M = np.zeros((n + m, n + m))
        M[:n, :n] = 0.5 * (Xi + Xi.T)
        M[n:, n:] = 0.5 * (M2.value + M2.value.T)
        return K, M, Xv


def _convex_at(sdp, terms, lam, refine, starts):
    """Convex-concave iterations at one lambda: start from the best feasible
    fixed-gain solution among ``starts`` (gains within the limit), else from
    the conservative limit; each linearised step keeps the previous point
    feasible, so the surrogate objective does not increase.  Returns the
    iterate with the smallest bound (computed in numpy)."""
    best, bbest = None, math.inf
    feasible = []
    for k, K0 in enumerate(starts):
        sol = sdp.solve("fixed", lam, K0=K0)
        if sol is not None:
            feasible.append(k)
            b = _bound(sol[1], lam, terms, 0)
            if b < bbest:
                best, bbest = sol, b
    if best is None:
        best = sdp.solve("mu", lam)
        if best is None:
            return None
        bbest = _bound(best[1], lam, terms, 0)
    cur = best
    iterates = []
    for _ in range(int(refine)):
        nxt = sdp.solve("lin", lam, X0=cur[2])
        if nxt is None:
            break
        cur = nxt
        iterates.append(cur[0])
        b = _bound(cur[1], lam, terms, 0)
        if b < bbest:
            best, bbest = cur, b
    return best + (iterates, feasible)


def _decay(A):
    return -float(np.max(np.linalg.eigvals(A).real))


def synthesize_gains(concrete, abstraction, P, Q, R, L, pairs, *, gain_bound,
                     route="convex", lam=None, ubar_sup=1.0, x2_sup=1.0,
                     refine=2, n_lam=6, n_golden=3, solver=None,
                     margin=None, K0=None, switching="projected",
                     select="certify"):
    """Synthesise interface gains K_i that make the D9 bound small under
    ``||K_i|| <= gain_bound_i`` (an extension beyond the paper: it chooses
    the K_i of paper eqs. (10), (21) by an SDP instead of by hand; docs page
    "Tightness of the bounds").

    Parameters
    ----------
    concrete, abstraction
        As in `design_interface` (normalised by it).
    P : ndarray (n, m)
    Q, R : dict
        Per pair, from the matching and D1.
    L : list
        Per abstraction mode.
    pairs : list of tuple
    gain_bound : float or sequence
        Spectral-norm limit on each K_i (one for all modes or one per mode).
    route : {"convex", "lqr"}
        See the module docstring.
    lam : float, optional
        Fix lambda; None searches it in (0, 2 min_j decay(F_j + G_j L_j)).
    ubar_sup, x2_sup : float
        Weights of the bound, as in `ctrl_pwa.certify`.
    refine : int
        Iterations of the gain-limit linearisation (convex route) or of
        the K <-> M alternation (alternating route).
    n_lam : int
        Grid points of the lambda search before the golden-section steps.
    n_golden : int
        Golden-section steps after the grid (each one SDP sequence).
    solver : str, optional
        cvxpy solver (default Clarabel).
    margin : float, optional
        Strictness margin; default ``defaults["certificate.lmi_margin"]``
        (`~ctrl_pwa.tolerances.LMI_MARGIN`), read at call time.
    switching : {"projected", "own"}
        Abstraction switching of the joint systems (alternating route).
    select : {"certify", "proxy"}
        "certify" (default): certify the synthesised gains, every iterate
        and the starting gains at the synthesis lambda (`ctrl_pwa.certify`)
        and keep the ones with the smallest certified bound; "proxy": keep
        the gains with the smallest synthesis bound.
    K0 : list, optional
        Starting gains (within the limit), e.g. the hand-designed ones;
        the largest LQR gains within the limit are always tried too.

    Returns
    -------
    CodesignResult

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> case = cp.cases.case2()
    >>> asim = cp.ApproximateSimulation(
    ...     case.concrete, case.abstraction, K="lmi", L=case.L,
    ...     gain_bound=100.0, codesign=dict(lam=1.0, refine=1,
    ...                                     select="proxy"))
    >>> bool(max(np.linalg.norm(K, 2) for K in asim.K) <= 100.0)
    True
    >>> asim.interface.meta["codesign"].route
    'convex'
    """
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    if route not in CODESIGN_ROUTES:
        raise ModelError(f"route must be one of {CODESIGN_ROUTES}, got "
                         f"{route!r}.")
    glim = _gain_limits(gain_bound, con.nmodes)
    margin = float(get_default("certificate.lmi_margin", margin))
    if solver is None:
        import cvxpy as cpy
        solver = "CLARABEL" if "CLARABEL" in cpy.installed_solvers() else "SCS"
    pairs = [tuple(p) for p in pairs]
    for (i, j) in pairs:
        res = con.Cs[i] @ P - abs_.Cs[j]
        if np.abs(res).max() > 1e-9 * max(1.0, np.abs(abs_.Cs[j]).max()):
            raise GainError(
                f"K='lmi' needs the output matching H_j = C_i P, which fails "
                f"for pair {(i, j)} (residual {np.abs(res).max():.3g}); "
                "design K by hand for this abstraction.")
    prob = _Problem(concrete=concrete, abstraction=abstraction, P=P, Q=Q,
                    R=R, L=L, pairs=tuple(pairs), ubar_sup=ubar_sup,
                    x2_sup=x2_sup, switching=switching, solver=solver,
                    margin=margin)
    terms = _pair_terms(con, abs_, prob)
    Fcl = [abs_.As[j] + abs_.Bs[j] @ L[j] for j in range(abs_.nmodes)]
    used_j = sorted({j for _, j in pairs})
    Fcl_used = [Fcl[j] for j in used_j]
    try:
        lqr = _lqr_route(con, glim)
    except GainError:
        if route != "convex":
            raise
        # the LQR gains are only a start of the convex route: a gain of
        # norm <= gain_bound may stabilise where no LQR gain that small
        # exists (an unstable mode a needs ||K|| > a, weak LQR gives 2a)
        lqr = None
    if route == "lqr":
        return lqr
    starts = [] if lqr is None else [lqr.K]
    if K0 is not None:
        K0 = [np.asarray(k, float) for k in K0]
        if all(np.linalg.norm(k, 2) <= g * (1 + 1e-9)
               for k, g in zip(K0, glim)):
            starts.insert(0, K0)
    if route == "alternating":
        return _alternating(prob, glim, starts[0], refine)
    lam_cap = 2.0 * min(_decay(F) for F in Fcl_used)
    if lam_cap <= 0:
        raise GainError("an abstraction closed loop F_j + G_j L_j is not "
                        "Hurwitz; choose L first.")
    log = []
    cache = {}
    sdp = _ConvexSDP(con, abs_, Fcl_used, terms, glim, prob)

    def evaluate(lm):
        if lm in cache:
            return cache[lm]
        sol = _convex_at(sdp, terms, lm, refine, starts)
        val = None if sol is None else _bound(sol[1], lm, terms,
                                              con.nstates)
        cache[lm] = (val, sol)
        log.append((lm, val))
        return cache[lm]

    if lam is not None:
        lams = [float(lam)]
    else:
        lams = list(lam_cap * np.linspace(0.1, 0.97, int(n_lam)))
    for lm in lams:
        evaluate(lm)
    feas = [(v, lm) for lm, (v, _) in cache.items() if v is not None]
    if not feas:
        # a gain bound that is too tight: name the smallest larger bound
        # for which the same SDP is feasible (a few feasibility SDPs at the
        # smallest lambda, one per factor of GAIN_FACTORS), never search
        # lambda -> 0
        fac = smallest_feasible_factor(
            lambda g: _ConvexSDP(con, abs_, Fcl_used, terms, g, prob),
            glim, min(lams))
        hint = (f"the smallest bound found feasible is {fac:g} x "
                f"gain_bound = {[round(fac * g, 6) for g in glim]}"
                if fac is not None else
                f"no bound up to {GAIN_FACTORS[-1]:g} x gain_bound was "
                "feasible: check that every mode "
                "(A_i, B_i) is stabilisable")
        raise GainError(
            f"gain_bound={[round(g, 6) for g in glim]} is too tight: the "
            "co-design SDP (common M, ||K_i|| <= gain_bound_i) is infeasible"
            f" at every lambda tried "
            f"({[round(float(v), 4) for v in lams]}); "
            f"{hint}.  Raise gain_bound.", factor=fac)
    if lam is None and len(lams) > 2:
        _, lbest = min(feas)
        k = lams.index(lbest)
        a = lams[max(k - 1, 0)]
        b = lams[min(k + 1, len(lams) - 1)]

        def f(x):
            v = evaluate(x)[0]
            return math.inf if v is None else v

            golden_section(f, a, b, steps=int(n_golden))
        feas = [(v, lm) for lm, (v, _) in cache.items() if v is not None]
    val, lbest = min(feas)
    K, M, _, iterates, feasible = cache[lbest][1]
    K = _clip_gains(K, glim)
    chosen, certified = "synthesized", {}
    if select == "certify":
        # the proxy (block-diagonal M, no S-procedure) can rank gains
        # differently from the certificate: certify the synthesised gains,
        # every iterate and the starting gains at the same lambda and keep
        # the best
        # (starts whose fixed-gain SDP was infeasible at this lambda are
        # skipped, and so are repeated candidates)
        cands = [("synthesized", K)] + [
            (f"iterate {k + 1}", _clip_gains(Ks, glim))
            for k, Ks in enumerate(iterates)] + [
            (f"start {k}", starts[k]) for k in feasible]
        best, seen = None, []
        for name, Ks in cands:
            if any(all(np.array_equal(a, b) for a, b in zip(Ks, S))
                   for S in seen):
                continue
            seen.append(Ks)
            b = prob.certified_bound(Ks, lbest)
            certified[name] = b
            if best is None or b < best[0]:
                best = (b, name, Ks)
        if best[0] < math.inf:
            chosen, K = best[1], [np.asarray(k, float) for k in best[2]]
    return CodesignResult(K=K, lam=lbest, bound=val, gain_bound=glim,
                          route="convex", log=sorted(log), M=M,
                          chosen=chosen, certified=certified)


#: The multiples of a too tight gain bound that `smallest_feasible_factor`
#: tries, smallest first.
GAIN_FACTORS = (1.25, 1.5, 2.0, 3.0, 5.0, 10.0, 30.0, 100.0)


def smallest_feasible_factor(make_sdp, glim, lam, *, max_solves=None):
    """The smallest f of `GAIN_FACTORS` for which the co-design SDP with
    gain limits f * ``glim`` is feasible at ``lam`` (its "mu" problem: a
    common M and gains within the limits satisfying (L1)-(L3) with a
    block-diagonal M and no S-procedure, a sufficient condition for the
    certificate's LMIs of paper eqs. (14), (15)); None when
    none of the first ``max_solves`` factors is.  Used to name the bound
    to ask for when ``gain_bound`` is too tight (an extension beyond the
    paper).  The work is a count of SDPs, not a time budget, so the answer
    does not depend on the machine's speed or load.

    Parameters
    ----------
    make_sdp : callable
        ``make_sdp(limits)`` returns the co-design SDP for those limits.
    glim : sequence of float
        The gain limits that were too tight.
    lam : float
        The decay rate at which feasibility is tested.
    max_solves : int, optional
        At most this many SDPs are solved (the factors are tried smallest
        first); default: every factor of `GAIN_FACTORS` (8 SDPs).

    Returns
    -------
    float or None

    Examples
    --------
    >>> from ctrl_pwa.synthesis.codesign import smallest_feasible_factor
    >>> class SDP:                       # a stand-in: feasible for g >= 3
    ...     def __init__(self, g):
    ...         self.g = g
    ...     def solve(self, kind, lam):
    ...         return () if self.g[0] >= 3.0 else None
    >>> smallest_feasible_factor(SDP, [1.0], 1.0)
    3.0
    >>> smallest_feasible_factor(SDP, [1.0], 1.0, max_solves=2) is None
    True
    """
    n = len(GAIN_FACTORS) if max_solves is None else int(max_solves)
    if n < 1:
        raise GainError(f"max_solves={max_solves!r}: give a positive number "
                        "of SDPs to try (or None for every factor)")
    for f in GAIN_FACTORS[:n]:
        if make_sdp([f * g for g in glim]).solve("mu", lam) is not None:
            return f
    return None


def _clip_gains(K, glim):
    """Rescale a gain that exceeds its limit by solver round-off (the SDP
    holds the limit to its tolerance)."""
    out = []
    for Ki, g in zip(K, glim):
        nk = np.linalg.norm(Ki, 2)
        out.append(Ki * (g / nk) if nk > g else Ki)
    return out


def _lqr_route(con, glim):
    """Largest q with ||K_i(q)|| <= g_i for K_i(q) = -lqr(A_i, B_i, q I, I);
    per mode, bisection on log q."""
    K, log, done = [], [], {}
    for i in range(con.nmodes):
        A, B = con.As[i], con.Bs[i]
        n, p = B.shape
        key = (A.tobytes(), B.tobytes(), glim[i])
        if key in done:                 # identical modes: same gain
            K.append(done[key][0].copy())
            log.append((done[key][1], None))
            continue

        def gain(q):
            return -np.asarray(ct.lqr(A, B, q * np.eye(n), np.eye(p))[0])

        lo, hi = -6.0, 10.0
        if np.linalg.norm(gain(10 ** lo), 2) > glim[i]:
            raise GainError(f"mode {i}: even a weak LQR gain exceeds "
                            f"gain_bound {glim[i]:g}.")
        for _ in range(14):             # log10 q to 1e-3 decades
            mid = 0.5 * (lo + hi)
            if np.linalg.norm(gain(10 ** mid), 2) <= glim[i]:
                lo = mid
            else:
                hi = mid
        done[key] = (gain(10 ** lo), 10 ** lo)
        K.append(done[key][0].copy())
        log.append((10 ** lo, None))
    return CodesignResult(K=K, lam=None, bound=float("nan"), gain_bound=glim,
                          route="lqr", log=log)


def _k_step(cert, K, glim, n, Bs, solver, margin):
    """With Mbar of ``cert`` fixed, the largest lambda reachable by gains
    with ||K_i|| <= g_i in (L3) of every pair (an SDP in K, W, lambda)."""
    import cvxpy as cpy
    modes = sorted({i for i, _ in cert.pairs})
    Kv = {i: cpy.Variable(K[i].shape) for i in modes}
    lam = cpy.Variable()
    cons = []
    for i in modes:
        p_, n_ = K[i].shape
        cons.append(cpy.bmat([[glim[i] * np.eye(p_), Kv[i]],
                              [Kv[i].T, glim[i] * np.eye(n_)]]) >> 0)
    for pr in cert.pairs:
        i = pr[0]
        mats = cert.matrices(pr)
        D = mats.A.shape[0]
        Mb = cert.Mbar(pr)
        Sn = np.zeros((n, D))
        Sn[:, :n] = np.eye(n)
        B = Bs[i]
        A = mats.A + Sn.T @ B @ (Kv[i] - K[i]) @ Sn
        blk = np.eye(D)
        if mats.lifted:
            blk[-1, -1] = 0.0
        b = mats.E.shape[0]
        expr = A.T @ Mb + Mb @ A + lam * (blk @ Mb)
        if b:
            W = cpy.Variable((b, b), symmetric=True)
            cons.append(W >= 0)
            expr = expr + mats.E.T @ W @ mats.E
        scale = max(1.0, np.linalg.norm(mats.A, 2),
                    np.linalg.norm(mats.C, 2) ** 2)
        cons.append(0.5 * (expr + expr.T) << -margin * scale * blk)
    prob = cpy.Problem(cpy.Maximize(lam), cons)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=solver)
    except cpy.error.SolverError:
        return None, None
    if prob.status not in ("optimal", "optimal_inaccurate") or lam.value is None:
        return None, None
    Knew = [np.asarray(Kv[i].value, float) if i in Kv else K[i]
            for i in range(len(K))]
    return _clip_gains(Knew, glim), float(lam.value)


def _alternating(prob, glim, K, iters):
    con = mode_data(prob.concrete, "concrete")
    n = con.nstates
    joints_for = prob.joints_for

    kw = dict(ubar_sup=prob.ubar_sup, x2_sup=prob.x2_sup, backend="cvxpy",
              solver=prob.solver)
    try:
        cert = certify(joints_for(K), **kw)
    except CertificateError as exc:
        raise GainError(
            "route='alternating' could not certify its starting gains "
            f"(the largest LQR gains within gain_bound, or K0): {exc}") from exc
    log = [(cert.lam, cert.bound)]
    for _ in range(int(iters)):
        Knew, lam_new = _k_step(cert, K, glim, n, con.Bs, prob.solver,
                                prob.margin)
        if Knew is None or lam_new <= cert.lam * (1 + 1e-3):
            break
        try:
            c2 = certify(joints_for(Knew), lam=0.98 * lam_new, **kw)
        except CertificateError:
            break
        log.append((c2.lam, c2.bound))
        if not c2.bound < cert.bound:
            break
        K, cert = Knew, c2
    return CodesignResult(K=[np.asarray(k, float) for k in K], lam=cert.lam,
                          bound=float(cert.bound), gain_bound=glim,
                          route="alternating", log=log, M=cert.Mbar(
                              cert.pairs[0]))
