"""The assembly of a plan (the last stage of `plan`; an extension beyond
the paper, docs page "Planning with a guarantee"): the margins the
guarantee uses, the planned abstraction run as a `control.TimeResponseData`,
the text of the guarantee and its hypotheses, and the `Plan`.
"""

import time as _time

import numpy as np
import control as ct

from ..hypotheses import hypotheses_text
from ..reach import reach_guarantee
from .result import PiecewiseConstant, Plan, fail

__all__ = []


def _structure_text(cert):
    """How the guarantee names a structured disturbance ("" for none)."""
    if not any(getattr(cert.joints[p], "D", None) is not None
               for p in cert.pairs):
        return ""
    cperp = max(float(getattr(cert.joints[p], "c_perp", 0.0))
                for p in cert.pairs)
    return (" along the disturbance directions D (w = D c, plus a "
            f"remainder outside range D of at most c_perp = {cperp:.4g})")


def _cbar_text(cert, cbar):
    """The disturbance bound as the guarantee states it: one cbar, or the
    bound of the active concrete cell when the pairs' bounds differ (the
    trajectory bound charges each pair its own c_bound)."""
    cb = [float(cert.joints[p].c_bound) for p in cert.pairs]
    if min(cb) == max(cb):
        return f"cbar = {cbar:.4g}"
    lo, hi = min(cb), max(cb)
    digits = next(d for d in range(4, 18)
                  if f"{lo:.{d}g}" != f"{hi:.{d}g}")
    return (f"cbar_i, the bound of the active concrete cell i "
            f"({lo:.{digits}g} to cbar = {cbar:.{digits}g})")


def assemble(task, outcome):
    """The `Plan` of a `Task` and the `Outcome` of its corridor loop, or
    the failed `Plan` of a corrected margin that does not fit
    (``raise_on_failure=False``; otherwise `PlanningError` is raised)."""
    asim, t0, x1_0, T, N = task.asim, task.t0, task.x1_0, task.T, task.N
    h, target, obstacles, obs = task.h, task.target, task.obstacles, task.obs
    kind, fixed = task.kind, task.fixed
    raise_on_failure, modes = task.raise_on_failure, task.modes
    cert, hyp, S0, cbar = task.cert, task.hyp, task.S0, task.cbar
    ctx, hulls = task.ctx, task.hulls
    it, path, assign, jk = outcome.it, outcome.path, outcome.assign, outcome.jk
    u, tf, xf, beta = outcome.u, outcome.tf, outcome.xf, outcome.beta
    bk, bT, dk, dT = outcome.bk, outcome.bT, outcome.dk, outcome.dT
    ok_guar, rm = outcome.ok_guar, outcome.rm

    certified = bool(ok_guar)
    if not certified and kind == "corrected":
        return fail(
            "the corrected margin recomputed in numpy from the plan's sups "
            f"({dT:.6g}) does not fit the program's constraints (solver "
            "accuracy); try another solver.", "infeasible_program", dT,
            raise_on_failure, ctx)
    if certified and kind in ("trajectory", "reach"):
        # the check above held against the bound itself: report the
        # margins the guarantee uses (at least the plan's own bound)
        dT = max(dT, bT)
        if obs:
            dk = np.maximum(dk, bk)
    ub = PiecewiseConstant(np.arange(N + 1) * h, u)
    yf = np.column_stack([modes[jk[min(q, N - 1)]].H @ xf[:, i]
                          for i, q in enumerate(
                              np.minimum((tf / h).astype(int), N - 1))])
    uf = np.column_stack([ub(ti) for ti in tf])
    resp = ct.TimeResponseData(tf, yf, states=xf, inputs=uf,
                               title="planned abstraction run",
                               return_x=True)
    corridor = [(int(j), int(c)) for j, c in path]
    bound_name = {"number": "trajectory", "trajectory": "trajectory",
                  "corrected": "corrected", "reach": "reach"}[kind]
    obs_txt = " and y_1(t) avoids the obstacles for all t in [0, T]" \
        if obs else ""
    if certified:
        guarantee = (
            "For every disturbance with ||c(t)|| <= "
            + _cbar_text(cert, cbar)
            + _structure_text(cert) + " and "
            f"every initial concrete state with S(x1_0, x2_0) <= "
            f"{S0:.4g}, y_1(T) is in the target{obs_txt}: the abstraction "
            f"reaches the target shrunk by {dT:.4g}"
            + (f" and stays {float(dk.min()):.4g} to {float(dk.max()):.4g} "
               "away from every obstacle" if obs else "")
            + f", and the certified {bound_name} bound keeps "
            f"||y_1 - y_2|| within those margins (at most {bT:.4g} at T)."
            + hypotheses_text(asim, hyp))
    else:
        guarantee = (
            f"Not guaranteed: the plan meets the task with margin "
            f"{fixed:.4g}, but the certified trajectory bound along it "
            f"(up to {float(beta.max()):.4g}, {bT:.4g} at T) does not fit "
            "the margin; only if ||y_1 - y_2|| <= margin does y_1(T) reach "
            f"the target{obs_txt}." + hypotheses_text(asim, hyp))
    if certified and kind == "reach":
        guarantee = (reach_guarantee(rm, cbar, x1_0, dT, dk,
                                      obstacles=bool(obs))
                     + hypotheses_text(asim, hyp))
    return Plan(ubar=ub, samples=(ub.times[:-1].copy(), u.copy()),
                margin=float(dT), obstacle_margin=np.asarray(dk, float),
                kind=kind, guarantee=guarantee, response=resp,
                feasible=True, certified=certified, bound=beta, S0=S0,
                x1_0=x1_0, corridor=corridor, iterations=it, cbar=cbar,
                T=T, steps=N, interval_modes=jk.copy(),
                interval_cells=np.array([path[q][1] for q in assign]),
                target=target, obstacles=obstacles,
                obstacle_hulls=hulls, solve_time=_time.perf_counter() - t0,
                reach=rm.reach if kind == "reach" else None,
                linearization_method=asim.concrete.linearization_method,
                error_box_slack=(None if hyp is None or hyp.worst is None
                                 else float(hyp.worst[0])),
                candidate_pairs=outcome.counts)

