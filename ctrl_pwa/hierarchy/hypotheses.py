"""The hypotheses a plan's guarantee rests on, checked and enforced (an
extension beyond the paper, issue 21; the argument is on the docs page
"Planning with a guarantee", section "Hypotheses").

A concrete model built by `~ctrl_pwa.pwa_from_nonlinear` has a
disturbance bound (its linearisation error) that holds only in each cell's
*error box*: the state within ``x_range`` (and the cell) and the input
within the cell's ``u_range``.  The certified error bound of D9 assumes
that bound, so it holds only while the closed loop stays in those boxes.
This module

* bounds, along a planned run, every (x_1, u_1) the closed loop can reach:
  x_1 = P x_2 + x~ and u_1 = K_i x~ + R_ij u~_2 + (Q_ij + R_ij L_j) x_2 +
  u_c,i with |a' x~| <= sqrt(a' M^-1 a) S and S <= beta (the certified
  bound), and only for the cells i the tube around the run can enter;
* turns what fails into linear constraints of the planning program (with
  the bound as margin), which `plan` adds and re-solves;
* checks the box in a run of the true plant (`error_box_check`) and warns
  with a `HypothesisWarning` naming the time, the cell and the coordinate;
* writes the hypotheses into the guarantee sentence.

The functions here are internal to the hierarchy (used by `plan` and
`ApproximateSimulation.simulate`).
"""

import math
import warnings

import numpy as np

from ..config import get_default
from ..errors import HypothesisWarning
from ..geometry.rows import unit_rows

__all__ = []


# ---------------------------------------------------------------------------
# a run of the true plant
# ---------------------------------------------------------------------------
def error_box_check(boxes, x1, u1, cells, rtol=None):
    """Whether (x_1, u_1) lies in the active cell's error box at every
    sample (an extension beyond the paper, issue 21).

    Parameters
    ----------
    boxes : tuple of (ndarray, ndarray)
        `PWASystem.error_box`.
    x1 : ndarray (n, N)
    u1 : ndarray (p, N)
    cells : ndarray (N,)
        The active concrete mode at each sample.
    rtol : float, optional
        Relative membership tolerance (``polyhedron.contains_rtol``).

    Returns
    -------
    inside : ndarray of bool (N,)
    first : dict or None
        The first violation: ``sample``, ``cell``, ``index`` (coordinate
        of z = (x, u)), ``value``, ``lower``, ``upper``.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.hypotheses import error_box_check
    >>> box = ((np.array([0.0, -1.0]), np.array([1.0, 1.0])),)
    >>> ok, first = error_box_check(box, np.array([[0.5, 0.5]]),
    ...                             np.array([[0.0, 2.0]]), np.array([0, 0]))
    >>> ok.tolist(), first["sample"], first["index"]
    ([True, False], 1, 1)
    """
    rtol = get_default("polyhedron.contains_rtol", rtol)
    z = np.vstack([np.asarray(x1, float), np.asarray(u1, float)])
    cells = np.asarray(cells, dtype=int)
    lo = np.array([boxes[i][0] for i in cells]).T
    hi = np.array([boxes[i][1] for i in cells]).T
    tol = rtol * np.maximum(1.0, np.abs(z))
    bad = (z < lo - tol) | (z > hi + tol)
    inside = ~bad.any(axis=0)
    first = None
    if not inside.all():
        k = int(np.argmax(~inside))
        c = int(np.argmax(bad[:, k]))
        first = dict(sample=k, cell=int(cells[k]), index=c,
                     value=float(z[c, k]), lower=float(lo[c, k]),
                     upper=float(hi[c, k]))
    return inside, first


def coordinate_name(index, n):
    """``"x[c]"`` or ``"u[c]"`` for coordinate ``index`` of z = (x, u)
    (an extension beyond the paper, issue 21).

    Examples
    --------
    >>> from ctrl_pwa.hierarchy.hypotheses import coordinate_name
    >>> coordinate_name(1, 2), coordinate_name(2, 2)
    ('x[1]', 'u[0]')
    """
    return f"x[{index}]" if index < n else f"u[{index - n}]"


def warn_error_box(first, t, n):
    """Warn (`HypothesisWarning`) about the first sample of a plant run
    outside the active cell's error box, as found by `error_box_check` (an
    extension beyond the paper, issue 21)."""
    name = coordinate_name(first["index"], n)
    tk = float(t[first["sample"]])
    what = "state" if first["index"] < n else "interface's input"
    warnings.warn(HypothesisWarning(
        f"the {what} left the error box of cell {first['cell']} at t = "
        f"{tk:.4g}: {name} = {first['value']:.4g} is outside "
        f"[{first['lower']:.4g}, {first['upper']:.4g}], where the cell's "
        "linearisation bound holds; the error bounds of this run are not "
        "guaranteed from then on. Plan with asim.plan (it keeps the box), "
        "slow the plan down, or widen u_range/x_range when building the "
        "model.", hypothesis="error_box", time=tk, cell=first["cell"],
        field=name, value=first["value"],
        limit=(first["lower"], first["upper"])), stacklevel=4)


# ---------------------------------------------------------------------------
# the box along a planned run
# ---------------------------------------------------------------------------
def _quad_root(M, a):
    """sqrt(a' M^-1 a): the largest |a' w| over w' M w <= 1."""
    v = np.linalg.solve(M, a)
    return math.sqrt(max(float(a @ v), 0.0))


class BoxHypothesis:
    """The error boxes of a concrete model, as the planner enforces them
    (an extension beyond the paper, issue 21; docs page "Planning with a
    guarantee", section "Hypotheses").  Built by `box_hypothesis`.

    With S the simulation function (S^2 >= omega' M omega, omega =
    (x~, x_2)), |a' omega| <= sqrt(a' M^-1 a) S for every vector a, so on
    an interval where S <= B:

    * x_1 = P x_2 + x~:  x_1[c] is within rX[c] B of (P x_2)[c];
    * u_1 = K_i x~ + nominal_ij(x_2, u~_2):  u_1[c] is within rK_i[c] B
      of nominal_ij[c];
    * ||x~|| <= rho B, so only cells within rho B of P x_2 can be active.

    A row is one coordinate, one side, one interval (and for the input,
    one pair); `plan` adds the rows that fail to its program.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.hypotheses import box_hypothesis
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> box_hypothesis(asim, asim.certify(lam=1.9)) is None   # no box
    True
    """

    def __init__(self, asim, cert):
        conc = asim.concrete
        n, p = conc.nstates, conc.ninputs
        self.n, self.p = n, p
        boxes = conc.error_box
        self.boxes = boxes
        lo = np.array([b[0] for b in boxes])
        hi = np.array([b[1] for b in boxes])
        # the state box: the hull of the cells' state boxes (x_1 is in the
        # active cell, whose box is the cell clipped by x_range)
        self.xlo, self.xhi = lo[:, :n].min(axis=0), hi[:, :n].max(axis=0)
        self.ulo, self.uhi = lo[:, n:], hi[:, n:]
        self.P = np.asarray(asim.P, dtype=float)
        self.Pn = float(np.linalg.norm(self.P, 2))
        m = self.P.shape[1]
        self.m = m
        self.regions = [unit_rows(R.E, R.f) for R in conc.regions]
        self.pairs = list(cert.pairs)
        self.own = (not asim.is_linear) and \
            asim.abstraction_switching == "own"
        rX = np.zeros(n)
        rho = 0.0
        self.rK, self.nominal = {}, {}
        for pr in self.pairs:
            M = np.asarray(cert.M[pr], dtype=float)
            M = 0.5 * (M + M.T)
            for c in range(n):
                a = np.zeros(n + m)
                a[c] = 1.0
                rX[c] = max(rX[c], _quad_root(M, a))
            Z = np.linalg.solve(M, np.vstack([np.eye(n),
                                              np.zeros((m, n))]))[:n]
            rho = max(rho, math.sqrt(max(float(
                np.linalg.eigvalsh(0.5 * (Z + Z.T)).max()), 0.0)))
            K, L, R, Q = asim.interface.gains(pr)
            K, L = np.asarray(K, float), np.asarray(L, float)
            R, Q = np.asarray(R, float), np.asarray(Q, float)
            rk = np.empty(p)
            for c in range(p):
                a = np.concatenate([K[c], np.zeros(m)])
                rk[c] = _quad_root(M, a)
            self.rK[pr] = rk
            i = pr[0]
            self.nominal[pr] = (Q + R @ L, R,
                                np.asarray(asim.u_offset[i], dtype=float))
        self.rX, self.rho = rX, rho
        # rows added to the program: key -> margin (the bound it uses)
        self.rows = {}
        self.worst = None

    # -- which cells, which rows ---------------------------------------
    def near_cells(self, y0, y1, rad):
        """Cells whose region can contain a point within ``rad`` of the
        segment [y0, y1] (a necessary test, row by row)."""
        out = []
        for i, (E, f) in enumerate(self.regions):
            gap = np.minimum(f - E @ y0, f - E @ y1)
            if gap.size == 0 or np.all(gap <= rad):
                out.append(i)
        return out

    def row_data(self, key):
        """(a, b, d, r, bound) of a row: a' x_2 + b' u~_2 + d + r B <=
        bound."""
        k, kind, pr, c, side = key
        s = 1.0 if side == "upper" else -1.0
        if kind == "x":
            a, b, d = self.P[c], np.zeros(0), 0.0
            r = self.rX[c]
            bound = self.xhi[c] if side == "upper" else self.xlo[c]
        else:
            G, R, uc = self.nominal[pr]
            a, b, d = G[c], R[c], float(uc[c])
            r = self.rK[pr][c]
            i = pr[0]
            bound = self.uhi[i, c] if side == "upper" else self.ulo[i, c]
        return s * a, s * b, s * d, r, s * bound

    def check(self, modes, jk, x, u, vel, bk):
        """Every row along the planned run, with the bound ``bk[k]`` on S
        on interval k; returns [(slack, key)] of the rows whose slack is
        not > 0 (the hypothesis fails or is only just met), and records the
        smallest slack in ``self.worst``."""
        N = jk.size
        bad, worst = [], None
        for k in range(N):
            md = modes[jk[k]]
            chord = md.eps_x * float(vel[k])
            B = float(bk[k])
            rad = self.rho * B + self.Pn * chord
            y0, y1 = self.P @ x[k], self.P @ x[k + 1]
            keys = []
            for c in range(self.n):
                for side in ("upper", "lower"):
                    keys.append((k, "x", None, c, side))
            for i in self.near_cells(y0, y1, rad):
                for pr in self.pairs:
                    if pr[0] != i or (self.own and pr[1] != jk[k]):
                        continue
                    for c in range(self.p):
                        for side in ("upper", "lower"):
                            keys.append((k, "u", pr, c, side))
            for key in keys:
                a, b, d, r, bound = self.row_data(key)
                if not np.isfinite(bound):
                    continue
                val = max(float(a @ x[k]), float(a @ x[k + 1])) + d
                if b.size:
                    val += float(b @ u[k])
                slack = (bound - val - float(np.linalg.norm(a)) * chord
                         - r * B)
                if worst is None or slack < worst[0]:
                    worst = (slack, key)
                if not slack > 0:
                    bad.append((slack, key))
        self.worst = worst
        return bad

    def add(self, bad, bk, growth):
        """Add the failing rows (or raise their margins) with the bound
        ``bk`` grown by ``growth``; returns whether a new row came in."""
        new = False
        for _, key in bad:
            marg = float(bk[key[0]]) * (1.0 + growth)
            if key not in self.rows:
                new = True
                self.rows[key] = marg
            else:
                self.rows[key] = max(self.rows[key], marg)
        return new

    def signature(self):
        """The rows in the program (part of the program's cache key)."""
        return tuple(sorted(self.rows, key=repr))

    # -- the program's constraints -----------------------------------------
    #: build the rows one cvxpy expression per row (the original form,
    #: kept for ``benchmarks/bench_plan.py``); the default builds them as a
    #: few stacked expressions with the same rows and cones, which cvxpy
    #: compiles much faster (the program is rebuilt when rows are added).
    rowwise = False

    def constraints(self, prog, cvx, X, U, modes, jk, *,
                    corrected_margin=None, elastic=False):
        """cvxpy constraints of the rows, at both ends of their interval
        with the chord term (Lemma P2); the margins are one Parameter
        (``prog.box_margin``, set by `prime`) or, for "corrected", the
        program's own margin variable ``corrected_margin``.  ``elastic``:
        each row may exceed its limit by ``prog.box_excess[q]`` (>= 0, in
        units of the row's margin coefficient ``prog.box_scale[q]``), for
        naming the row an infeasible program cannot meet."""
        keys = list(self.signature())
        prog.box_keys = keys
        prog.box_excess = None
        if not keys:
            prog.box_margin = None
            return []
        par = cvx.Parameter(len(keys), nonneg=True)
        prog.box_margin = par
        if self.rowwise and not elastic:
            return self.constraints_rowwise(
                par, cvx, X, U, modes, jk, keys,
                corrected_margin=corrected_margin)
        nq, m = len(keys), X.shape[0]
        q_in = U.shape[0]
        Amat, Bmat = np.zeros((nq, m)), np.zeros((nq, q_in))
        dv, rv, bv, cv = (np.zeros(nq) for _ in range(4))
        kq = np.empty(nq, dtype=int)
        for q, key in enumerate(keys):
            k = key[0]
            a, b, d, r, bound = self.row_data(key)
            kq[q] = k
            Amat[q], dv[q], rv[q], bv[q] = a, d, r, bound
            if b.size:
                Bmat[q] = b
            cv[q] = float(np.linalg.norm(a)) * modes[jk[k]].eps_x
        marg = (rv * corrected_margin if corrected_margin is not None
                else cvx.multiply(rv, par))
        rest = dv + marg + cvx.sum(cvx.multiply(Bmat.T, U[:, kq]), axis=0)
        ch = np.flatnonzero(cv > 0)
        if ch.size:
            # the chord term: one norm (cone) per interval, shared by its
            # rows (as cvxpy makes of the equal expressions of the row form)
            first = {}
            for q in ch:
                first.setdefault(int(kq[q]), len(first))
            ku = np.array(list(first))
            Ak = np.array([modes[jk[k]].A for k in ku])      # (nu, m, m)
            Gk = np.array([modes[jk[k]].G for k in ku])      # (nu, m, q)
            Xs, Us = X[:, ku], U[:, ku]
            rows = [cvx.sum(cvx.multiply(Ak[:, c, :].T, Xs), axis=0)
                    + cvx.sum(cvx.multiply(Gk[:, c, :].T, Us), axis=0)
                    for c in range(m)]
            V = cvx.vstack(rows)                              # (m, nu)
            S = np.zeros((nq, ku.size))
            S[ch, [first[int(kq[q])] for q in ch]] = cv[ch]
            rest = rest + S @ cvx.norm(V, axis=0)
        limit = bv
        if elastic:
            prog.box_scale = np.where(rv > 0, rv, 1.0)
            prog.box_excess = cvx.Variable(nq, nonneg=True)
            limit = bv + cvx.multiply(prog.box_scale, prog.box_excess)
        cons = []
        for off in (0, 1):
            lhs = cvx.sum(cvx.multiply(Amat.T, X[:, kq + off]), axis=0)
            cons.append(lhs + rest <= limit)
        return cons

    def constraints_rowwise(self, par, cvx, X, U, modes, jk, keys, *,
                            corrected_margin):
        """The rows of `constraints`, one cvxpy expression per row."""
        cons = []
        for q, key in enumerate(keys):
            k = key[0]
            a, b, d, r, bound = self.row_data(key)
            md = modes[jk[k]]
            marg = (r * corrected_margin if corrected_margin is not None
                    else r * par[q])
            rest = d + marg
            if b.size:
                rest = rest + b @ U[:, k]
            if md.eps_x > 0:
                rest = rest + float(np.linalg.norm(a)) * md.eps_x * \
                    cvx.norm(md.A @ X[:, k] + md.G @ U[:, k])
            for col in (k, k + 1):
                cons.append(a @ X[:, col] + rest <= bound)
        return cons

    def prime(self, prog):
        """Set the program's margin Parameter from the current margins."""
        par = getattr(prog, "box_margin", None)
        if par is not None:
            par.value = np.array([self.rows[key] for key in prog.box_keys])

    def describe(self, key):
        """The row in words, for messages."""
        k, kind, pr, c, side = key
        if kind == "x":
            lim = self.xhi[c] if side == "upper" else self.xlo[c]
            return (f"interval {k}: the concrete state x[{c}] against its "
                    f"{side} limit {lim:.4g} (x_range)")
        i = pr[0]
        lim = self.uhi[i, c] if side == "upper" else self.ulo[i, c]
        return (f"interval {k}: the interface's input u[{c}] of cell {i} "
                f"(pair {pr}) against its {side} limit {lim:.4g} "
                "(u_range)")


def box_hypothesis(asim, cert):
    """The `BoxHypothesis` of ``asim``'s concrete model, or None when it
    has no error boxes (a PWA model given as such: the paper's cases).
    An extension beyond the paper (issue 21)."""
    if asim.concrete.error_box is None:
        return None
    return BoxHypothesis(asim, cert)


# ---------------------------------------------------------------------------
# the guarantee sentence
# ---------------------------------------------------------------------------
def method_text(method):
    """How the guarantee names the linearisation bound's status (an
    extension beyond the paper, issue 21).

    Examples
    --------
    >>> from ctrl_pwa.hierarchy.hypotheses import method_text
    >>> "not a proof" in method_text("sampled"), "proven" in method_text(
    ...     "rigorous")
    (True, True)
    """
    if method == "rigorous":
        return ("the disturbance bound includes a rigorous (proven) "
                "linearisation bound")
    if method == "sampled":
        return ("the disturbance bound includes a SAMPLED linearisation "
                "bound (an estimate from samples, not a proof: the "
                "guarantee is only as good as that estimate)")
    return ("the disturbance bound is given with the PWA model (no "
            "linearisation bound)")


def hypotheses_text(asim, hyp):
    """The sentence of `Plan.guarantee` that names the state and input box
    and the status of the linearisation bound (an extension beyond the
    paper, issue 21)."""
    method = asim.concrete.linearization_method
    if hyp is None:
        box = ("there is no state or input box (the model holds for every "
               "state and input)")
    else:
        lo = ", ".join(f"{v:.4g}" for v in hyp.xlo)
        hi = ", ".join(f"{v:.4g}" for v in hyp.xhi)
        slack = "" if hyp.worst is None else \
            f", smallest slack {hyp.worst[0]:.3g}"
        box = ("the concrete state stays in the state box "
               f"[{lo}] <= x_1 <= [{hi}] and the interface's input "
               "u_1 = K_i x~ + R_ij u~_2 + (Q_ij + R_ij L_j) x_2 + u_c,i in "
               "the input box (u_range) of every cell the error tube can "
               "enter, which the plan keeps with the certified bound as "
               f"margin{slack}")
    return f" Hypotheses: {method_text(method)}; {box}."
