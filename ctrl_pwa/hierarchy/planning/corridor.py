"""The corridor loop of a plan (the second stage of `plan`; an extension
beyond the paper, docs page "Planning with a guarantee"): the graph search
over the free cells (and the abstraction's regions) for a corridor, the
allocation of the intervals to its cells, the convex program through it,
and the margin iteration (plan -> the plan's own certified bound ->
re-plan with the larger margins) until the bound fits.
"""

import heapq
import math
from dataclasses import dataclass

import numpy as np

from ...errors import PlanningError
from ...geometry.polyhedron import Polyhedron
from ...geometry.rows import unit_rows
from ..reach import reach_margins
from .program import (Corrected, Program, ProgramData, check_program,
                      fine_grid, plan_bound, rollout)
from .result import PiecewiseConstant, fail
from .sets import Disc

__all__ = []


def _node_poly(mode, cell, delta):
    """The node (mode j, cell c) as a polyhedron in x_2-space, with the
    obstacle rows shrunk by ``delta``."""
    Eo, fo, Eb, fb, _ = cell
    H = mode.H
    E = np.vstack([mode.Ex, Eo @ H, Eb @ H])
    f = np.concatenate([mode.fx, fo + delta, fb])
    return Polyhedron(E, f)


def _target_inner(target, delta, k):
    """An inner polyhedral approximation (output space) of the target
    shrunk by delta, for the goal test of the graph search."""
    if isinstance(target, Disc):
        r = target.radius - delta
        if r <= 0:
            return None
        w = r / math.sqrt(k)
        return unit_rows(np.vstack([np.eye(k), -np.eye(k)]),
                         np.concatenate([target.center - w,
                                         -target.center - w]))
    E, f = unit_rows(target.E, target.f)
    return E, f + delta


def _recheck(modes, cells, path, x0, target, delta, dT, k):
    """Waypoints of a previous corridor if it is still open with the new
    margins (every node has interior, consecutive nodes meet, the start is
    in the first and the shrunk target meets the last), else None."""
    inner = _target_inner(target, dT, k)
    if inner is None:
        return None
    polys = [_node_poly(modes[j], cells[c], delta) for j, c in path]
    if not polys[0].contains(x0):
        return None
    pts = [np.asarray(x0, float)]
    for P in polys:
        if P.chebyshev_center()[0] is None:
            return None
    for A, B in zip(polys[:-1], polys[1:]):
        w, _ = A.intersect(B).chebyshev_center()
        if w is None:
            return None
        pts.append(w)
    j = path[-1][0]
    g, _ = polys[-1].intersect(
        Polyhedron(inner[0] @ modes[j].H, inner[1])).chebyshev_center()
    if g is None:
        return None
    pts.append(g)
    return pts


def _corridor(modes, adj, cells, x0, target, delta, dT, k):
    """Dijkstra over nodes (j, c) from the node(s) containing x0 to a node
    meeting the shrunk target.  Returns (nodes, waypoints, why_not)."""
    nodes, polys = [], {}
    for j, mode in enumerate(modes):
        for c, cell in enumerate(cells):
            P = _node_poly(mode, cell, delta)
            ctr, r = P.chebyshev_center()
            if ctr is not None and r > 0:
                nodes.append((j, c))
                polys[(j, c)] = P
    inner = _target_inner(target, dT, k)
    if inner is None:
        return None, None, "target"
    start = [nd for nd in nodes if polys[nd].contains(x0)]
    if not start:
        return None, None, "start"

    met = {}

    def meet(a, b):
        key = (a, b) if a <= b else (b, a)
        if key not in met:
            met[key] = polys[a].intersect(polys[b]).chebyshev_center()[0]
        return met[key]

    def neighbours(a, b):
        # change the abstraction region (to an adjacent one) or the outer
        # facet of one obstacle, one at a time
        ca, cb = cells[a[1]][4], cells[b[1]][4]
        if a[0] != b[0]:
            return adj[a[0]][b[0]] and ca == cb
        return sum(x != y for x, y in zip(ca, cb)) == 1

    goal_pt = {}
    for nd in nodes:
        j = nd[0]
        Pt = polys[nd].intersect(Polyhedron(inner[0] @ modes[j].H, inner[1]))
        c, _ = Pt.chebyshev_center()
        if c is not None:
            goal_pt[nd] = c
    if not goal_pt:
        return None, None, "blocked"
    dist = {nd: 0.0 for nd in start}
    pos = {nd: np.asarray(x0, float) for nd in start}
    prev = {nd: None for nd in start}
    heap = [(0.0, i, nd) for i, nd in enumerate(start)]
    heapq.heapify(heap)
    counter = len(heap)
    best, best_cost = None, np.inf
    done = set()
    while heap:
        d, _, nd = heapq.heappop(heap)
        if nd in done or d > dist.get(nd, np.inf):
            continue
        done.add(nd)
        if nd in goal_pt:
            cost = d + float(np.linalg.norm(goal_pt[nd] - pos[nd]))
            if cost < best_cost:
                best, best_cost = nd, cost
        if d >= best_cost:
            continue
        for other in nodes:
            if other in done or other == nd:
                continue
            if not neighbours(nd, other):
                continue
            w = meet(nd, other)
            if w is None:
                continue
            nd_cost = d + float(np.linalg.norm(w - pos[nd]))
            if nd_cost < dist.get(other, np.inf):
                dist[other], pos[other], prev[other] = nd_cost, w, nd
                counter += 1
                heapq.heappush(heap, (nd_cost, counter, other))
    if best is None:
        return None, None, "blocked"
    path, pts = [], [goal_pt[best]]
    nd = best
    while nd is not None:
        path.append(nd)
        pts.append(pos[nd])
        nd = prev[nd]
    return path[::-1], pts[::-1], None


def _allocate(path, pts, N, settle):
    """Intervals per corridor node, proportional to the length of the
    waypoint path in each node; the last node also gets ``settle * N``."""
    L = len(path)
    if N < L + 1:
        raise PlanningError(
            f"the corridor has {L} cells but the plan only {N} steps; give "
            f"steps >= {2 * L}.", reason="infeasible_program")
    lengths = np.array([np.linalg.norm(pts[i + 1] - pts[i])
                        for i in range(L)])
    if lengths.sum() <= 0:
        lengths = np.ones(L)
    n_settle = int(round(settle * N))
    n_move = max(N - n_settle, L)
    share = lengths / lengths.sum() * (n_move - L)
    counts = 1 + np.floor(share).astype(int)
    rest = n_move - counts.sum()
    order = np.argsort(-(share - np.floor(share)))
    counts[order[:rest]] += 1
    counts[-1] += N - counts.sum()
    return np.repeat(np.arange(L), counts)


def _box_culprit(hyp, data, dk, dT, solver):
    """The box row an infeasible program cannot meet: the same program with
    every box row allowed to exceed its limit, the least total excess (in
    units of the certified bound); (excess, key) of the largest, or None
    when that program fails too (then a box row is not the cause)."""
    prog = Program(data, elastic=True)
    hyp.prime(prog)
    u, _ = prog.solve(dk, dT, solver)
    if u is None or prog.box_excess is None:
        return None
    ex = np.asarray(prog.box_excess.value, dtype=float)
    q = int(np.argmax(ex))
    return float(ex[q]), prog.box_keys[q]


def _box_failure(hyp, err, culprit=None):
    """The message of `PlanningError` with reason ``"outside_error_box"``
    (an extension beyond the paper, issue 21).  ``culprit``: (excess, key)
    of the row an infeasible program cannot meet (`_box_culprit`)."""
    if err and culprit is not None:
        # the slacks of the last plan do not say which limit binds the
        # infeasible program; the elastic program does
        worst = (f" The row it cannot meet: {hyp.describe(culprit[1])}, "
                 f"short by {culprit[0]:.4g} times the certified bound "
                 "(the least excess over all box rows).")
    elif err:
        worst = ""
    else:
        worst = "" if hyp.worst is None else (
            f" The tightest row: {hyp.describe(hyp.worst[1])}, slack "
            f"{hyp.worst[0]:.4g}.")
    why = ("the program with the box constraints is infeasible "
           f"({err})" if err else
           "the box constraints are still violated after the last round")
    return (f"the plan cannot keep the concrete state within x_range and "
            "the interface's input u_1 = K_i x~ + ... within the u_range of "
            "every cell it may visit, with the certified error bound as "
            f"margin: {why}.{worst} These boxes are where the model's "
            "linearisation bound holds. Allow more time (a slower plan), "
            "move the target, widen u_range/x_range when building the "
            "model, or use gentler gains K_i.")


def _rest_floor(pdata, center, modes, a, sqrt_m, x2_0):
    """The trajectory bound's limit at rest at the target centre
    (sqrt(m) + d_rest / a), for the error message; None if the centre is
    not an equilibrium output of mode 0."""
    md, jc = modes[0], 0
    for j, cand in enumerate(modes):
        x = np.linalg.lstsq(cand.H, center, rcond=None)[0]
        if cand.Ex.shape[0] == 0 or np.all(cand.Ex @ x >= cand.fx):
            md, jc = cand, j
            break
    try:
        # x = pinv(H) center, u with A x + G u = 0
        x = np.linalg.lstsq(md.H, center, rcond=None)[0]
        u = np.linalg.lstsq(md.G, -md.A @ x, rcond=None)[0]
    except np.linalg.LinAlgError:
        return None
    d = max(float(np.linalg.norm(F1 @ x + F2 @ u)) + c
            for p, (F1, F2, c, _) in pdata.items() if p[1] == jc)
    return sqrt_m + d / a


@dataclass
class Outcome:
    """What the corridor loop leaves for the assembly of the `Plan`: the
    rounds, the corridor and its interval assignment, the plan u~_2 and
    its run, the plan's own bound and the margins it certifies."""

    it: object
    path: object
    assign: object
    jk: object
    u: object
    tf: object
    xf: object
    beta: object
    bk: object
    bT: object
    dk: object
    dT: object
    ok_guar: object
    rm: object
    counts: object = None


def corridor_loop(task):
    """The rounds of `plan` on a `Task` (``ctrl_pwa.hierarchy.planning.task``):
    search a corridor, solve its program, bound the planned run, grow the
    margins until the bound fits; the `Outcome`, or the failed `Plan`
    (``raise_on_failure=False``; otherwise `PlanningError` is raised)."""
    asim, x2_0, x1_0, T, N = task.asim, task.x2_0, task.x1_0, task.T, task.N
    h, k, target, obs, kind = task.h, task.k, task.target, task.obs, task.kind
    nsub, settle, max_iter = task.nsub, task.settle, task.max_iter
    rtol, growth, solver = task.rtol, task.growth, task.solver
    raise_on_failure, reach_options = task.raise_on_failure, task.reach_options
    modes, adj, cert, hyp = task.modes, task.adj, task.cert, task.hyp
    S0, ctx, pdata, gains = task.S0, task.ctx, task.pdata, task.gains
    own, proj, a, sqrt_m = task.own, task.proj, task.a, task.sqrt_m
    cells, dk, dT = task.cells, task.dk, task.dT

    programs = {}
    it = 0
    retry_max = False
    last_path = None
    allocs = []
    while True:
        it += 1
        ctx["it"] = it
        # the search shrinks the cells by the smallest interval margin (the
        # program then imposes each interval's own margin); if that
        # corridor is infeasible it is searched again with the largest.
        dsearch = float(dk.max() if retry_max else dk.min()) \
            if obs else 0.0
        if isinstance(target, Disc) and dT >= target.radius:
            floor = (None if kind == "reach" else _rest_floor(
                pdata, target.center, modes, a, sqrt_m, x2_0))
            return fail(
                f"the margin {dT:.4g} ("
                + ("the certified error bound at T" if kind != "number"
                   else "given") + ") is "
                f"at least the target radius {target.radius:.4g}: no plan "
                "can certify reaching the target. "
                + (f"At rest at the target centre the trajectory bound cannot "
                   f"drop below about {floor:.4g}. " if floor else "")
                + "Enlarge the target, allow more time, or tighten the "
                "certificate (a larger lambda, faster K).",
                "target_smaller_than_margin", dT, raise_on_failure, ctx)
        wps = None
        if last_path is not None:
            wps = _recheck(modes, cells, last_path, x2_0, target, dsearch,
                           dT, k)
            path, why = last_path, None
        if wps is None:
            path, wps, why = _corridor(modes, adj, cells, x2_0, target,
                                       dsearch, dT, k)
        last_path = path
        if path is None:
            if why == "target":
                return fail(
                    f"the margin {dT:.4g} is larger than the target; "
                    "enlarge the target or tighten the certificate.",
                    "target_smaller_than_margin", dT, raise_on_failure, ctx)
            if why == "start":
                return fail(
                    f"the start y_2(0) is within the margin {dsearch:.4g} "
                    "of an obstacle (or outside the workspace): no free "
                    "cell contains it. Move the start or the obstacle.",
                    "start_in_obstacle", dsearch, raise_on_failure, ctx)
            return fail(
                f"blocked corridor: with the obstacles grown by the margin "
                f"{dsearch:.4g}, no sequence of free cells"
                + (" and abstraction regions" if not asim.is_linear else "")
                + " leads from the start to the target. Shrink or move "
                "the obstacles, or tighten the certificate.",
                "blocked_corridor", dsearch, raise_on_failure, ctx)
        # keep the time allocation of a corridor once made: the program is
        # then only re-solved with new margins (cvxpy Parameters)
        if path not in [q for q, _ in allocs]:
            allocs.append((path, _allocate(path, wps, N, settle)))
        assign = next(al for q, al in allocs if q == path)
        jk = np.array([path[q][0] for q in assign])
        key = (tuple(path), tuple(assign))
        if hyp is not None:
            key = key + hyp.signature()
        if key not in programs:
            cand, pairs_k = {}, {}
            for p in cert.pairs:
                mask = (jk == p[1]) if own else np.ones(N, bool)
                cand[p] = np.concatenate([mask, mask[-1:]])
            # deduplicate pairs with equal data for the objective
            seen = []
            for p in cert.pairs:
                F1, F2, c, _ = pdata[p]
                idx = np.flatnonzero(cand[p][:N])
                if idx.size == 0:
                    continue
                dup = any(np.array_equal(F1, pdata[s][0])
                          and np.array_equal(F2, pdata[s][1])
                          and np.array_equal(idx, np.flatnonzero(
                              cand[s][:N])) for s in seen)
                if not dup:
                    seen.append(p)
                    pairs_k[p] = (F1, F2, idx)
            tk = np.arange(1, N + 1) * h
            weights = (np.exp(-a * (T - tk)) * (-math.expm1(-a * h)) / a
                       + h / T)
            corr = Corrected(gains=[gains[p] for p in cert.pairs],
                             sqrt_m=sqrt_m, lam=float(cert.lam), S0=S0,
                             rtol=rtol)
            data = ProgramData(
                modes=modes, cells=cells, path=path, assign=assign,
                x0=x2_0, target=target, pairs_k=pairs_k, weights=weights,
                kind=kind, corr=corr, h=h,
                peak_weight=(1.0 / a if obs else 0.0), hyp=hyp)
            programs[key] = (Program(data), cand, data)
        prog, cand, data = programs[key]
        if hyp is not None:
            hyp.prime(prog)
        u, err = prog.solve(dk, dT, solver)
        if u is None and not retry_max and obs and dk.max() > dk.min():
            retry_max, last_path = True, None
            continue
        retry_max = False
        if u is None and hyp is not None and hyp.rows:
            culprit = _box_culprit(hyp, data, dk, dT, solver)
            return fail(_box_failure(hyp, err, culprit), "outside_error_box",
                         max(dT, float(dk.max())), raise_on_failure, ctx)
        if u is None:
            return fail(
                f"no plan through the corridor {path} meets the task with "
                f"the target shrunk by {dT:.4g} and the obstacles grown by "
                f"up to {float(dk.max()):.4g}: {err}. The corridor is too "
                "narrow for the margin or T is too short; allow more time, "
                "more steps, or shrink the obstacles.",
                "infeasible_program", max(dT, float(dk.max())),
                raise_on_failure, ctx)
        x = rollout(modes, jk, x2_0, u)
        vel = np.array([np.linalg.norm(modes[jk[q]].A @ x[q]
                                        + modes[jk[q]].G @ u[q])
                         for q in range(N)])
        if kind == "corrected":
            # the corrected bound from the recomputed sups (numpy)
            xs = np.linalg.norm(x, axis=1)
            epsx = np.array([modes[jq].eps_x for jq in jk])
            x_sup = float(max(xs.max(), (np.maximum(xs[:-1], xs[1:])
                                         + epsx * vel).max()))
            u_sup = float(np.linalg.norm(u, axis=1).max())
            delta = float(cert.precision(S0, u_sup, x_sup))
            dk, dT = np.full(N, delta), delta
            tf, xf, _, _ = fine_grid(modes, jk, x, u, h, nsub)
            beta = np.full(tf.size, delta)
            bk, bT = np.full(N, delta), delta
            d_eff = float(prog.delta.value) * (1.0 + rtol) + rtol
            prog_dk, prog_dT = np.full(N, d_eff), d_eff
        else:
            tf, xf, beta, bk, counts = plan_bound(
                (a, sqrt_m, pdata, cand), modes, jk, x, u, h, nsub, S0,
                proj=proj, cells=(None if task.tube is None
                                  else (task.tube, growth)))
            bT = float(beta[-1])
            if kind == "reach":
                rm = reach_margins(asim, T, x1_0, x2_0, PiecewiseConstant(
                    np.arange(N + 1) * h, u), N, tf, certificate=cert,
                    **(reach_options or {}))
                beta, bk, bT = rm.at_times, rm.per_interval, rm.at_T
            prog_dk, prog_dT = dk, dT
        ok_prog, ok_guar, gT, gO, where = check_program(
            modes, cells, path, assign, jk, x, vel, target, prog_dk, prog_dT,
            bk if obs else np.zeros(N), bT, rtol)
        if not ok_prog:
            return fail(
                "the solver's plan fails the numpy re-check of its "
                "constraints (recomputed from u~_2 by the exact "
                f"discretisation); target slack {gT:.3g}. Try another "
                "solver.", "infeasible_program", dT, raise_on_failure, ctx)
        if kind in ("trajectory", "reach") and not ok_guar:
            if it >= max_iter:
                return fail(
                    f"the margin iteration did not converge in {max_iter} "
                    f"rounds: the plan's own bound still exceeds the margin "
                    f"used (target by {max(-gT, 0):.3g}, obstacles by "
                    f"{max(-gO, 0):.3g} at {where or '-'}). Allow more "
                    "time, a larger target or max_iter.", "not_converged",
                    max(dT, float(dk.max())), raise_on_failure, ctx)
            dT = max(dT, bT * (1.0 + growth))
            if obs:
                dk = np.maximum(dk, bk * (1.0 + growth))
            continue
        if hyp is not None:
            # the error boxes with the certified bound as margin (issue 21)
            bad = hyp.check(modes, jk, x, u, vel, bk)
            if bad:
                if it >= max_iter:
                    return fail(_box_failure(hyp, None), "outside_error_box",
                                 float(bk.max()), raise_on_failure, ctx)
                hyp.add(bad, bk, growth)
                last_path = path
                continue
        break
    return Outcome(it=it, path=path, assign=assign, jk=jk, u=u, tf=tf, xf=xf,
                   beta=beta, bk=bk, bT=bT, dk=dk, dT=dT, ok_guar=ok_guar,
                   rm=rm if kind == "reach" else None,
                   counts=(counts if kind in ("trajectory", "number")
                           else None))
