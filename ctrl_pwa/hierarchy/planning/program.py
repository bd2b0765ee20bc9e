"""The convex program of a planning task and the numpy checks of its plan
(an extension beyond the paper; docs page "Planning with a guarantee"):
each closed-loop abstraction mode discretised exactly with its
inter-sample constants, the program over one corridor (cvxpy, an SOCP),
the rollout of a plan, the plan's own trajectory bound (D9 along the
planned run) and the re-check of the program's constraints in numpy.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ...geometry.rows import unit_rows
from .sets import Disc

__all__ = []

#: Objective weights of the convex program (not tolerances): a tiny input
#: energy term that makes the optimum unique, and, for "corrected", the
#: weight of the bound's plan terms next to the margin being minimised.
_EFFORT_WEIGHT = 1e-6
_TIE_BREAK = 1e-3


# ---------------------------------------------------------------------------
# Abstraction data
# ---------------------------------------------------------------------------
def _E_int(a, h):
    """int_0^h e^{a t} dt (expm1 keeps it accurate for small a h)."""
    if a == 0.0:
        return h
    return math.expm1(a * h) / a


class Mode:
    """Closed-loop abstraction mode j: x' = A x + G u, y = H x, with
    A = F_j + G_j L_j; its exact discretisation for step h and the
    inter-sample constants."""

    def __init__(self, A, G, H, region, h, nsub):
        self.A, self.G, self.H = A, G, H
        m, q = G.shape
        self.m, self.q = m, q
        Z = np.zeros((m + q, m + q))
        Z[:m, :m], Z[:m, m:] = A, G
        Phi = expm(Z * h)
        self.Ad, self.Bd = Phi[:m, :m], Phi[:m, m:]
        # chord deviation: A = a0 I + D, ||x(t) - chord|| <= eps ||v_k||
        a0 = float(np.trace(A)) / m
        b = float(np.linalg.norm(A - a0 * np.eye(m), 2))
        eps = 0.0 if b == 0.0 else 2.0 * (_E_int(a0 + b, h) - _E_int(a0, h))
        self.eps_x = eps
        self.eps_y = eps * float(np.linalg.norm(H, 2))
        # Psi(s) = int_0^s e^{A t} dt on the sub-grid (x(s) = x_k + Psi v_k)
        W = np.zeros((2 * m, 2 * m))
        W[:m, :m], W[:m, m:] = A, np.eye(m)
        hs = h / nsub
        step = expm(W * hs)
        Psi, cur = [np.zeros((m, m))], np.eye(2 * m)
        for _ in range(nsub):
            cur = cur @ step
            Psi.append(cur[:m, m:].copy())
        self.Psi = np.array(Psi)                     # (nsub+1, m, m)
        mu = float(np.linalg.eigvalsh(0.5 * (A + A.T)).max())
        self.psi_sub = _E_int(mu, hs)                # >= ||Psi(s)||, s<=hs
        if region is None:
            self.Ex, self.fx = np.zeros((0, m)), np.zeros(0)
        else:
            self.Ex, self.fx = unit_rows(region.E, region.f)


# ---------------------------------------------------------------------------
# The convex program
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Corrected:
    """What the program of ``kind="corrected"`` needs of the corrected
    bound (D9): the gains (g1, g2c, g3) of every pair, sqrt(m), the
    certificate's lambda, S(0) and the relative reserve ``rtol`` that lets
    the numpy re-check of the guarantee pass despite the solver's
    accuracy."""

    gains: list
    sqrt_m: float
    lam: float
    S0: float
    rtol: float


@dataclass(frozen=True, eq=False)
class ProgramData:
    """The inputs of one `Program` (issue 20 item 7), built once per
    corridor and interval assignment by the corridor loop: the
    abstraction `Mode` s, the free cells, the corridor ``path`` of nodes
    (j, c), the node of every interval (``assign``), the start x_2(0),
    the target, the candidate pairs' plan-term data per interval
    (``pairs_k``: pair -> (F1, F2, interval indices)) and the objective
    ``weights``, the bound ``kind``, its `Corrected` data, the step h, the
    weight of the largest plan term and the error boxes ``hyp`` (or
    None)."""

    modes: list
    cells: list
    path: list
    assign: np.ndarray
    x0: np.ndarray
    target: object
    pairs_k: dict
    weights: np.ndarray
    kind: str
    corr: Corrected
    h: float
    peak_weight: float = 0.0
    hyp: object = None


class Program:
    """One SOCP for a fixed assignment of intervals to corridor nodes
    (its `ProgramData`); the margins are cvxpy Parameters so the
    iteration re-solves fast.  ``elastic``: every box row of ``hyp`` may
    exceed its limit, at a cost (for naming the row an infeasible program
    cannot meet)."""

    def __init__(self, data, *, elastic=False):
        import cvxpy as cvx
        modes, cells, path, assign = (data.modes, data.cells, data.path,
                                      data.assign)
        x0, target, kind, corr, h = (data.x0, data.target, data.kind,
                                     data.corr, data.h)
        hyp = data.hyp
        N = assign.size
        m, q = modes[0].m, modes[0].q
        self.cvx = cvx
        X = cvx.Variable((m, N + 1))
        U = cvx.Variable((q, N))
        self.X, self.U = X, U
        self.dk = cvx.Parameter(N, nonneg=True)
        self.dT = cvx.Parameter(nonneg=True)
        cons = [X[:, 0] == x0]
        jk = np.array([path[a][0] for a in assign])
        ck = np.array([path[a][1] for a in assign])
        nv = {}
        self.corrected = kind == "corrected"
        if self.corrected:
            self.delta = cvx.Variable(nonneg=True)
            self.Ubar = cvx.Variable(nonneg=True)
            self.Xbar = cvx.Variable(nonneg=True)
            # a relative reserve so that the numpy re-check of the
            # guarantee (no tolerance) passes despite the solver's accuracy
            dk_all = self.delta * (1.0 + corr.rtol) + corr.rtol
            dT = dk_all
        else:
            dT = self.dT
        for j in np.unique(jk):
            idx = np.flatnonzero(jk == j)
            md = modes[j]
            Xa, Xb, Ua = X[:, idx], X[:, idx + 1], U[:, idx]
            cons.append(Xb == md.Ad @ Xa + md.Bd @ Ua)
            if md.eps_x > 0:
                nv[j] = cvx.norm(md.A @ Xa + md.G @ Ua, axis=0)
            if md.Ex.shape[0]:
                for Z in (Xa, Xb):
                    lhs = md.Ex @ Z - md.fx[:, None]
                    if md.eps_x > 0:
                        lhs = lhs - md.eps_x * cvx.reshape(
                            nv[j], (1, idx.size), order="C")
                    cons.append(lhs >= 0)
            if self.corrected:
                for Z in (Xa, Xb):
                    lhs = cvx.norm(Z, axis=0)
                    if md.eps_x > 0:
                        lhs = lhs + md.eps_x * nv[j]
                    cons.append(lhs <= self.Xbar)
        for a in np.unique(assign):
            idx = np.flatnonzero(assign == a)
            j, c = path[a]
            md = modes[j]
            Eo, fo, Eb, fb, _ = cells[c]
            for Z in (X[:, idx], X[:, idx + 1]):
                Y = md.H @ Z
                if Eb.shape[0]:
                    cons.append(Eb @ Y >= fb[:, None])
                if Eo.shape[0]:
                    if self.corrected:
                        marg = dk_all
                    else:
                        marg = cvx.reshape(self.dk[idx], (1, idx.size),
                                           order="C")
                    lhs = Eo @ Y - fo[:, None] - marg
                    if md.eps_y > 0:
                        sel = np.searchsorted(np.flatnonzero(jk == j), idx)
                        lhs = lhs - md.eps_y * cvx.reshape(
                            nv[j][sel], (1, idx.size), order="C")
                    cons.append(lhs >= 0)
        jN = jk[-1]
        yN = modes[jN].H @ X[:, N]
        if isinstance(target, Disc):
            cons.append(cvx.norm(yN - target.center) <= target.radius - dT)
        else:
            E, f = unit_rows(target.E, target.f)
            cons.append(E @ yN >= f + dT)
        # objective: the plan terms of the trajectory bound (D9),
        # t_k >= ||Mbar^½ (B1 x_k + B2 u_k)|| for every candidate pair
        t = cvx.Variable(N)
        for key, (F1, F2, idx) in data.pairs_k.items():
            cons.append(cvx.norm(F1 @ X[:, idx] + F2 @ U[:, idx], axis=0)
                        <= t[idx])
        obj = data.weights @ t + _EFFORT_WEIGHT * h * cvx.sum_squares(U)
        if data.peak_weight:
            # the obstacle margins follow the peak of the bound: keep the
            # largest plan term small too (beta ~ d / (lam/2))
            obj = obj + data.peak_weight * cvx.max(t)
        if self.corrected:
            cons.append(cvx.norm(U, axis=0) <= self.Ubar)
            cons.append(cvx.norm(X[:, N]) <= self.Xbar)
            for g1, g2c, g3 in corr.gains:
                cons.append(self.delta >= corr.sqrt_m + 2.0 / corr.lam
                            * (g1 * self.Ubar + g2c + g3 * self.Xbar))
            cons.append(self.delta >= corr.S0)
            obj = self.delta + _TIE_BREAK * obj
        if hyp is not None:
            # the error boxes of a model from pwa_from_nonlinear (issue 21)
            cons += hyp.constraints(
                self, cvx, X, U, modes, jk,
                corrected_margin=dk_all if self.corrected else None,
                elastic=elastic)
            if elastic and self.box_excess is not None:
                # which box row cannot be met: the least total excess
                obj = cvx.sum(self.box_excess) + _TIE_BREAK * obj
        self.problem = cvx.Problem(cvx.Minimize(obj), cons)
        self.jk, self.ck = jk, ck

    def solve(self, dk, dT, solver):
        if not self.corrected:
            self.dk.value = np.asarray(dk, dtype=float)
            self.dT.value = float(dT)
        try:
            self.problem.solve(solver=solver)
        except self.cvx.error.SolverError as err:
            return None, f"the solver failed ({err})"
        status = self.problem.status
        if status not in ("optimal", "optimal_inaccurate") or \
                self.U.value is None:
            return None, f"the convex program is {status}"
        return np.asarray(self.U.value, dtype=float).T.copy(), None


# ---------------------------------------------------------------------------
# The plan's own bound (D9 along the planned run), and the numpy checks
# ---------------------------------------------------------------------------
def rollout(modes, jk, x0, u):
    N = jk.size
    x = np.empty((N + 1, x0.size))
    x[0] = x0
    for k in range(N):
        md = modes[jk[k]]
        x[k + 1] = md.Ad @ x[k] + md.Bd @ u[k]
    return x


def fine_grid(modes, jk, x, u, h, nsub):
    """The exact abstraction run on the sub-grid: times (N*nsub+1,),
    x2 (m, N*nsub+1), and per sample the velocity v and interval index."""
    N = jk.size
    ts, xs, vs, ks = [], [], [], []
    for k in range(N):
        md = modes[jk[k]]
        v = md.A @ x[k] + md.G @ u[k]
        pts = x[k][None, :] + md.Psi[:-1] @ v          # (nsub, m)
        ts.append(k * h + np.arange(nsub) * h / nsub)
        xs.append(pts)
        vs.append((md.A @ pts.T).T + (md.G @ u[k])[None, :])
        ks.append(np.full(nsub, k))
    ts.append([N * h])
    xs.append(x[N][None, :])
    md = modes[jk[-1]]
    vs.append((md.A @ x[N] + md.G @ u[-1])[None, :])
    ks.append([N - 1])
    return (np.concatenate(ts), np.vstack(xs).T, np.vstack(vs).T,
            np.concatenate(ks).astype(int))


def plan_bound(data, modes, jk, x, u, h, nsub, S0, proj=None, cells=None):
    """Rigorous upper bound of the comparison bound beta of D9 along the
    planned run (module docs and theory page): on each sub-interval the
    plan term is bounded by its value at the left end plus
    ||Mbar^½ B1|| times the motion bound, then the linear ODE is solved
    exactly.  Returns (times, x2, beta, beta_max per interval, counts),
    counts (steps, 2): per interval the most pairs the mode rule allows on
    a sub-interval and the most the bound used.

    ``proj = (rho, growth)`` (PWA abstraction, projected switching): the
    abstraction mode j of the closed loop is the region of
    pinv(P) x_1 = x_2 + pinv(P) x~, and ||pinv(P) x~|| <= rho S; so on a
    sub-interval where beta <= B only the pairs whose region j lies within
    rho B (+ the motion) of x_2 can be active.

    ``cells = (TubeCells, growth)`` (`ctrl_pwa.hierarchy.planning.cells`):
    on a sub-interval where S <= B only the pairs whose concrete cell
    meets the tube {S <= B} around the planned x_2 can be active.

    With either, B is guessed, checked (beta cannot reach B on the
    sub-interval) and enlarged if needed; a first-exit argument makes this
    sound (theory page, section "Only the cells the tube meets")."""
    t, xf, vf, kf = fine_grid(modes, jk, x, u, h, nsub)
    a, sqrt_m, pair_data, cand = data
    hs = h / nsub
    e = math.exp(-a * hs)
    phi = -math.expm1(-a * hs) / a
    M = t.size
    uf = u[kf]                                           # (M, q)
    psi = np.array([modes[jk[k]].psi_sub for k in kf])
    vn = np.linalg.norm(vf, axis=0)
    reach = psi * vn
    keys = list(pair_data)
    D = np.full((len(keys), M), -np.inf)
    ok = np.zeros((len(keys), M), bool)
    for r, key in enumerate(keys):
        F1, F2, c, n1 = pair_data[key]
        ok[r] = cand[key][kf]
        val = np.linalg.norm(F1 @ xf + F2 @ uf.T, axis=0) + c + n1 * reach
        D[r] = np.where(ok[r], val, -np.inf)
    dall = np.maximum(D.max(axis=0), 0.0)
    n_mode = ok.sum(axis=0)
    n_used = n_mode.copy()
    beta = np.empty(M)
    beta[0] = S0
    th = None
    if cells is not None:
        th = cells[0].thresholds(keys, xf, reach)
        growth = cells[1]
        if not np.any(th > 0):
            th = None                    # no cell can be excluded
    if proj is None and th is None:
        for i in range(M - 1):
            beta[i + 1] = e * beta[i] + phi * (a * sqrt_m + dall[i])
    else:
        # the smallest B at which each pair can be active on sub-interval i
        TH = np.zeros((len(keys), M)) if th is None else th
        if proj is not None:
            rho, growth = proj
            # necessary distance from x_2 to each abstraction region j:
            # region j of pair r is near iff gap <= rho B + reach
            gap = np.array([np.max(md.fx[:, None] - md.Ex @ xf, axis=0)
                            if md.Ex.shape[0] else np.full(M, -np.inf)
                            for md in modes])             # (J, M)
            g = gap[[key[1] for key in keys]] - reach[None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                tp = np.where(g <= 0, 0.0,
                              g / rho if rho > 0 else np.inf)
            TH = np.maximum(TH, np.nan_to_num(tp, nan=0.0))
        TH = np.where(ok, np.nan_to_num(TH, nan=0.0), np.inf)
        # per sub-interval, the pairs sorted by that B with the running
        # largest plan term: the bound's d for any B is one look-up
        order = np.argsort(TH, axis=0, kind="stable")
        THs = np.take_along_axis(TH, order, axis=0).T.copy()   # (M, R)
        Ds = np.maximum.accumulate(np.take_along_axis(D, order, axis=0),
                                   axis=0).T.copy()
        tiny = np.finfo(float).tiny
        for i in range(M - 1):
            B = max(beta[i] * (1.0 + growth), tiny)
            d, used = dall[i], n_mode[i]
            col = THs[i]
            for _ in range(8):
                nb = int(np.searchsorted(col, B, side="right"))
                # no pair meets the tube: the hypotheses exclude this,
                # keep the mode rule's pairs (sound either way)
                di = dall[i] if nb == 0 else max(float(Ds[i, nb - 1]), 0.0)
                if th is None:
                    # the bound's equilibrium (the rule before issue 21)
                    top = max(beta[i], sqrt_m + di / a)
                else:
                    # beta is monotone on the sub-interval: its largest
                    # value is at one of the two ends
                    top = max(beta[i], e * beta[i] + phi * (a * sqrt_m + di))
                if top < B:
                    d, used = di, (nb if nb else n_mode[i])
                    break
                B = top * (1.0 + growth)
            beta[i + 1] = e * beta[i] + phi * (a * sqrt_m + d)
            n_used[i] = used
    bk = np.maximum(beta[:-1], beta[1:]).reshape(-1, nsub).max(axis=1)
    counts = np.column_stack([n_mode[:-1].reshape(-1, nsub).max(axis=1),
                              n_used[:-1].reshape(-1, nsub).max(axis=1)])
    return t, xf, beta, bk, counts


def check_program(modes, cells, path, assign, jk, x, vel, target, dk, dT,
                   bound_k, bound_T, rtol):
    """Numpy check of the recomputed plan: every linear constraint holds to
    ``rtol``; and the guarantee itself (with the certified bound, no
    tolerance).  Returns (ok_program, ok_guarantee, message)."""
    N = jk.size
    worst_prog, worst_guar, where = 0.0, np.inf, ""
    for k in range(N):
        j, c = path[assign[k]]
        md = modes[j]
        Eo, fo, Eb, fb, _ = cells[c]
        for z in (x[k], x[k + 1]):
            y = md.H @ z
            scale = max(1.0, float(np.linalg.norm(z)))
            if md.Ex.shape[0]:
                s = md.Ex @ z - md.fx - md.eps_x * vel[k]
                worst_prog = min(worst_prog, float(s.min()) / scale)
            if Eb.shape[0]:
                s = Eb @ y - fb
                worst_prog = min(worst_prog, float(s.min()) / scale)
            if Eo.shape[0]:
                s = Eo @ y - fo - md.eps_y * vel[k]
                worst_prog = min(worst_prog, float((s - dk[k]).min()) / scale)
                g = float((s - bound_k[k]).min())
                if g < worst_guar:
                    worst_guar, where = g, f"interval {k} (cell {c})"
    yN = modes[jk[-1]].H @ x[N]
    if isinstance(target, Disc):
        dist = float(np.linalg.norm(yN - target.center))
        sT = target.radius - dist
    else:
        E, f = unit_rows(target.E, target.f)
        sT = float((E @ yN - f).min())
    worst_prog = min(worst_prog, (sT - dT) / max(1.0, float(np.linalg.norm(yN))))
    gT = sT - bound_T
    ok_prog = worst_prog >= -rtol
    return ok_prog, min(worst_guar, gT) >= 0, gT, worst_guar, where


