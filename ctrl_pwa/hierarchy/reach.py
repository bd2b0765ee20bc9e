"""Reachable tubes of the output error: exact along the nominal pairs,
sound across switching (an extension beyond the paper).

For a fixed sequence of pairs the closed loop is linear time-varying and
the error is affine in the disturbance, so its reachable set has the
support function of Proposition F1 (docs page "Tightness of the bounds")::

    h(zeta, t) = zeta' e_0(t) + cbar int_0^t ||Phi_11(t, s)' C' zeta|| ds .

`reach_bound` evaluates it on a time grid for a covering set of output
directions, with a rigorous quadrature error and a between-sample margin,
and checks with the tube itself which pairs any admissible run can be in.
While only pairs with the nominal dynamics are reachable the tube is exact
(a first-exit argument); where other pairs become reachable (a "window")
it is replaced by sound covers: a support-function enclosure of the
differential inclusion with the mode mismatch as a bounded input
(``"mismatch"``), the comparison bound of D9 restarted from the tube
(``"trajectory"``), the comparison bound from t = 0 over the pairs the
tube and the covers proved reachable (``"trajectory_t0"``) and, when asked
for, a template-polytope enclosure of the deviation set with guard
splitting (``"polytope"``, `ctrl_pwa.hierarchy.reach_sets`); each step
takes the smallest sound one (``rb.step_cover``).  Proofs: docs page "Reachable
tubes" (theory/reach).

All pair sequences, matrix exponentials and supports are vectorised over
the directions; within a stretch of constant dynamics on a uniform grid the
supports of every node come from one backward sweep (a Toeplitz sum).

The parts live in their own modules: `ctrl_pwa.hierarchy.reach_result`
(`ReachBound`, `ReachWindow`), `ctrl_pwa.hierarchy.reach_tube` (directions,
pair fields, the exact stretch) and `ctrl_pwa.hierarchy.reach_windows` (the
window covers); this module assembles them and turns the bound into
planning margins.
"""

import inspect
import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ..certification.pair_decay import PairTrajectoryBound
from ..errors import ReachError
from .reach_result import ReachBound, ReachWindow
from .reach_tube import (ReachRun, covering_directions, exact_stretch,
                         initial_entry)
from .reach_sets import polytope_window
from .reach_windows import (comparison_run, cover_window, entry_storage,
                            x2_fixed_until)

# ReachBound, ReachWindow (reach_result) and covering_directions
# (reach_tube) are imported here for the users of this module; their owners
# export them.
__all__ = ["reach_bound", "COVERS", "DEFAULT_COVERS", "ReachMargins",
           "reach_margins", "reach_guarantee"]

#: Names this module shows for its users although other modules own them.
REEXPORTED = (ReachBound, ReachWindow, covering_directions)

#: Window covers of `reach_bound`: the mismatch cover (Lemma R6), the
#: comparison bound restarted at each window's entry (Lemma R7) and the
#: comparison bound from t = 0 over the reachable pairs (Lemma R8) and the
#: template-polytope enclosure with guard splitting (Lemma R9).
COVERS = ("mismatch", "trajectory", "trajectory_t0", "polytope")
#: The covers `reach_bound` uses by default: the polytope cover is asked
#: for by name (measured on Case 2 it grows past the others within 0.1 s
#: of the window and costs 10-20 s; docs page "Reachable tubes").
DEFAULT_COVERS = ("mismatch", "trajectory", "trajectory_t0")


def reach_bound(asim, T, x1_0, x2_0, ubar, *, dt=None, n_dirs=64,
                initial_set=None, certificate=None, decay=None,
                covers=DEFAULT_COVERS, max_window=None, **solver_opts):
    """A bound on ||e(t)|| for every admissible disturbance, exact along
    the nominal pairs and sound across switching (an extension beyond the
    paper; docs page "Reachable tubes").  Usually called as
    `ApproximateSimulation.reach_bound`.

    Parameters
    ----------
    asim : ApproximateSimulation
    T : float
        Final time.
    x1_0, x2_0 : array_like
        Initial states (x1_0 the centre of ``initial_set``).
    ubar : callable, array_like or (timepts, values)
        The plan u~_2.
    dt : float, optional
        Grid step (default 0.005, or T / 400 if smaller); the grid is
        uniform with ``ceil(T / dt)`` steps.
    n_dirs : int
        Output directions (`covering_directions`).
    initial_set : None, ("box", radii) or ("ellipsoid", Q)
        Set of x1_0 around the given point: ``x1_0 + [-r, r]`` or
        ``{x1_0 + Q^½ u : ||u|| <= 1}``; default the point.
    certificate : Certificate, optional
        For the nominal run and the trajectory cover; default the object's.
    decay : PairDecay, optional
        Per-pair rates for the comparison covers (`pair_decay_rates`).
    covers : sequence of str
        Window covers to use, from `COVERS` (default `DEFAULT_COVERS`:
        all but ``"polytope"``, the enclosure with guard splitting of
        Lemma R9, which is asked for by name); ``()`` leaves the windows
        uncovered (``sound`` False there, the bound there is the tube along
        the nominal pairs).
    max_window : float, optional
        Longest window (seconds) the mismatch cover follows before it
        gives up (default: no limit).
    **solver_opts
        Options of `ApproximateSimulation.simulate` for the nominal run
        (``asim.simulate_options``); an unknown keyword raises `ReachError`
        before any certify or simulation work.

    Returns
    -------
    ReachBound

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> rb = asim.reach_bound(2.0, case.x1_0, case.x2_0, case.ubar, dt=0.01)
    >>> rb.kind, rb.sound_everywhere, rb.windows
    ('reach', True, [])
    >>> r = asim.simulate(rb.time, case.x1_0, case.x2_0, case.ubar,
    ...                   disturbance=case.disturbance)
    >>> bool(np.all(r.error_norm <= rb.at(r.time)))
    True
    """
    t_all = _time.perf_counter()
    check_keywords(asim, solver_opts)
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ReachError(f"T must be a final time > 0, got {T!r}.") from None
    if not (np.isfinite(T) and T > 0):
        raise ReachError(f"T must be a final time > 0, got {T!r}.")
    if dt is None:
        dt = min(0.005, T / 400.0)
    dt = float(dt)
    if not (np.isfinite(dt) and 0 < dt <= T):
        raise ReachError(f"dt must be in (0, T], got {dt!r}.")
    n_dirs = int(n_dirs)
    unknown = [c for c in covers if c not in COVERS]
    if unknown:
        raise ReachError(f"covers must be taken from {COVERS}, got "
                         f"{unknown}.")
    n = asim.concrete.nstates
    entry = initial_entry(initial_set, n)
    cert = asim.resolve_certificate(certificate)
    K = int(math.ceil(T / dt - 1e-12))
    grid = np.linspace(0.0, T, K + 1)
    t0 = _time.perf_counter()
    resp = asim.simulate(grid, x1_0, x2_0, ubar, certificate=cert,
                         **solver_opts)
    t_run = _time.perf_counter() - t0
    if float(resp.time[-1]) < T * (1 - 1e-12):
        raise ReachError(f"the nominal run stopped at t = {resp.time[-1]:.6g} "
                         f"< T = {T:.6g} ({resp.status}).")
    run = ReachRun(asim, resp, grid, n_dirs)
    tb = None
    if "trajectory" in covers or "trajectory_t0" in covers:
        if decay is not None:
            tb = decay.trajectory_bound()
        elif getattr(cert, "pair_lam", None) is not None:
            tb = PairTrajectoryBound(cert)
        else:
            tb = asim.trajectory_bound_of(cert)
    use_mismatch = "mismatch" in covers
    use_poly = "polytope" in covers
    max_steps = (K + 1 if max_window is None
                 else max(int(math.ceil(float(max_window) / run.h)), 1))
    nan = np.full(K, np.nan)
    out = dict(tube=nan.copy(), mismatch=nan.copy(), trajectory=nan.copy(),
               trajectory_t0=nan.copy(), polytope=nan.copy(),
               node=np.zeros(K + 1), worst=np.zeros(K + 1, int),
               support=np.zeros(K + 1, bool),
               sound=np.zeros(K, bool),
               inwin=np.zeros(K, bool),
               reach=np.ones((K, len(run.pairs)), bool))
    tb_win = tb if "trajectory" in covers else None
    start = entry
    taint = None
    windows = []
    t_tube = t_win = t_poly = 0.0
    k = 0
    while k < K:
        ts = _time.perf_counter()
        c0 = int(run.cnode[k])
        kend, box, h_end, sl_end = exact_stretch(run, k, entry, out)
        t_tube += _time.perf_counter() - ts
        if kend >= K:
            break
        ts = _time.perf_counter()
        k, entry, win = cover_window(run, kend, box, out, use_mismatch,
                                     tb_win, cert, max_steps)
        t_win += _time.perf_counter() - ts
        handed = False
        if use_poly:
            ts = _time.perf_counter()
            kz, ez = polytope_window(run, kend, run.directions([c0]),
                                     sl_end, h_end, out, max_steps)
            t_poly += _time.perf_counter() - ts
            if ez is not None:
                # the polytope cover hands back to the exact tube: the
                # tube restarts from its enclosure (Lemma R9)
                k, entry, handed = kz, ez, True
                win["t1"] = run.grid[kz]
                out["inwin"][kz:] = False
        if k < K and not handed and not out["support"][k] and taint is None:
            # the window ended on supports no cover vouched for (the tube
            # went on along the nominal pairs, unsound): the box it hands
            # on, and every stretch that starts from it, is no bound
            taint = k
        windows.append(win)
    if taint is not None:
        out["sound"][taint:] = False
        out["support"][taint:] = False
    ts = _time.perf_counter()
    if tb is not None and "trajectory_t0" in covers:
        # the comparison bound from t = 0 over the pairs the tube and the
        # window covers found reachable (Lemma R8)
        if start.kind == "ellipsoid":
            bc0, br0 = np.zeros(n), np.sqrt(np.clip(np.diag(start.Q), 0, None))
        elif start.kind == "box":
            bc0, br0 = start.c, start.r
        else:
            bc0, br0 = np.zeros(n), np.zeros(n)
        beta0 = max(entry_storage(run, cert, 0, bc0, br0), float(tb.sqrt_m))
        bstep, mask = comparison_run(run, tb, cert, 0, beta0, out["reach"])
        out["trajectory_t0"][:] = bstep
    t_win += _time.perf_counter() - ts
    # the comparison covers need x_2 to be the nominal one: every pair a
    # run can be in has the nominal pair's x_2 field (Lemma R7)
    kf = x2_fixed_until(run, out["reach"])
    s_ok = np.arange(K) < kf
    inwin = out["inwin"]
    sound_c = {"tube": ~inwin & out["sound"] & np.isfinite(out["tube"]),
               "polytope": np.isfinite(out["polytope"]),
               "mismatch": np.isfinite(out["mismatch"]),
               "trajectory": np.isfinite(out["trajectory"]) & s_ok,
               "trajectory_t0": np.isfinite(out["trajectory_t0"]) & s_ok}
    # combine the covers on each step: the smallest sound one, else (an
    # uncovered window) the smallest computed one, flagged unsound
    names = ("tube",) + COVERS
    vals_c = np.vstack([out[c] for c in names])
    sound_step = np.any(np.vstack([sound_c[c] for c in names]), axis=0)
    use = np.vstack([np.where(sound_step, sound_c[c], np.isfinite(out[c]))
                     for c in names])
    masked = np.where(use, vals_c, np.inf)
    which_i = np.argmin(masked, axis=0)
    step = masked[which_i, np.arange(K)]
    which = np.array(names, dtype=object)[which_i]
    bad = ~np.isfinite(step)
    if np.any(bad):
        raise ReachError("internal: a step got no bound.")  # pragma: no cover
    bound = np.empty(K + 1)
    bound[0], bound[-1] = step[0], step[-1]
    bound[1:-1] = np.maximum(step[:-1], step[1:])
    sound = np.ones(K + 1, bool)
    sound[:-1] &= sound_step
    sound[1:] &= sound_step
    # nodes without a sound support (inside a window covered by the
    # restarted comparison bound): the bound at the node is the smaller
    # neighbouring step bound, the direction that of the nominal error
    node, worst = out["node"], out["worst"]
    at_node = np.empty(K + 1)
    at_node[0], at_node[-1] = step[0], step[-1]
    at_node[1:-1] = np.minimum(step[:-1], step[1:])
    fill = ~out["support"]
    node[fill] = at_node[fill]
    # the polytope cover's node values are sound but may exceed the
    # smaller neighbouring step bound (another cover's): both hold there
    pn = np.zeros(K + 1, bool)
    pn[:-1] |= np.isfinite(out["polytope"])
    pn[1:] |= np.isfinite(out["polytope"])
    node[pn] = np.minimum(node[pn], at_node[pn])
    worst[fill] = np.argmax(run.Z @ run.e0[:, fill], axis=0)
    wins = []
    for w in windows:
        ka = int(round(w["t0"] / run.h))
        kb = max(int(round(w["t1"] / run.h)), ka + 1)
        mb = {c: (float(np.nanmax(out[c][ka:kb]))
                  if np.any(np.isfinite(out[c][ka:kb])) else math.nan)
              for c in COVERS + ("tube",)}
        best = None
        if np.all(sound_step[ka:kb]):
            kp = ka + int(np.argmax(step[ka:kb]))
            best = str(which[kp]) if which[kp] in COVERS else None
        segs = []
        for k in range(ka, kb):
            c = str(which[k]) if sound_step[k] else None
            if segs and segs[-1][2] == c:
                segs[-1][1] = run.grid[k + 1]
            else:
                segs.append([run.grid[k], run.grid[k + 1], c])
        reason = w["reason"]
        if kf < kb:
            reason = (reason + "; " if reason else "") + (
                "x_2 of some run may leave the nominal one (pairs with "
                "another x_2 field are reachable): the comparison covers "
                f"are not sound from t = {run.grid[kf]:.4g}")
        wins.append(ReachWindow(w["t0"], w["t1"], w["pairs"], cover=best,
                                max_bound=mb, reason=reason,
                                segments=[tuple(g) for g in segs]))
    cost = dict(nominal_run=t_run, tube=t_tube, windows=t_win,
                polytope=t_poly,
                total=_time.perf_counter() - t_all)
    covers_out = {c: out[c] for c in ("tube",) + COVERS}
    return ReachBound(time=grid, bound=bound, step_bound=step,
                      node_bound=out["node"], sound=sound, windows=wins,
                      covers=covers_out, directions=run.Z, factor=run.cos,
                      nominal=resp, cost=cost, worst_index=out["worst"],
                      step_cover=which, reach_pairs=out["reach"])


# ---------------------------------------------------------------------------
# the reach bound as planning margins
# ---------------------------------------------------------------------------
@dataclass
class ReachMargins:
    """The reach bound along a piecewise-constant plan, as the margins of
    ``plan(..., margin="reach")`` (`reach_margins`; an extension beyond the
    paper, docs page "Planning with a guarantee").

    Attributes
    ----------
    reach : ReachBound
        The bound itself, on a grid that refines the plan's intervals.
    at_times : ndarray
        The bound at the requested times (``inf`` where it is not sound;
        ``at_T`` at T).
    per_interval : ndarray (steps,)
        The largest step bound over each plan interval (``inf`` on an
        interval with an unsound step): ||e(t)|| stays below it for every t
        of the interval and every admissible disturbance.
    at_T : float
        The bound at T itself: the node bound there (no between-sample
        margin) when the last step lies in an exact stretch, the step bound
        when it lies in a covered window, ``inf`` when it is not sound.
    sound : bool
        The reach bound is sound on the whole horizon.
    """

    reach: ReachBound
    at_times: np.ndarray
    per_interval: np.ndarray
    at_T: float
    sound: bool


#: The keywords of `reach_bound` itself, read from its signature.
OWN_KEYWORDS = tuple(
    name for name, par in inspect.signature(reach_bound).parameters.items()
    if par.kind is par.KEYWORD_ONLY)


def check_keywords(asim, options):
    """Refuse a keyword that `reach_bound` (called with ``options`` beyond
    its own) does not take, before any certify or simulation work: the
    message lists its own keywords and the options of ``asim.simulate``
    it passes on (an extension beyond the paper)."""
    own = set(OWN_KEYWORDS)
    passed = [o for o in asim.simulate_options if o not in own]
    bad = sorted(set(options) - set(passed))
    if bad:
        raise ReachError(
            f"reach_bound: unknown keyword(s) {bad}; valid keywords are "
            f"{', '.join(OWN_KEYWORDS)} and the options of simulate "
            f"{', '.join(passed)}.")


def reach_margins(asim, T, x1_0, x2_0, ubar, steps, times=None, *, dt=None,
                  **options):
    """The reach bound along a plan of ``steps`` equal intervals on [0, T],
    reduced to the margins the planner needs: per interval, at T and at
    given times (an extension beyond the paper: the planning iteration of
    the docs page "Planning with a guarantee" with the bound of the page
    "Reachable tubes" in place of the comparison bound of D9).

    The grid of `reach_bound` is the plan's grid refined ``r`` times, with
    ``r`` the smallest integer for which the step ``T / (steps r)`` is at
    most ``dt`` (default 0.005), so every plan interval is a union of whole
    steps and its margin is the largest step bound in it (Lemma R3).
    Unsound steps (windows no cover reached) give ``inf``.

    Parameters
    ----------
    asim : ApproximateSimulation
    T : float
        Horizon of the plan.
    x1_0, x2_0 : array_like
        Initial states.
    ubar : callable or (timepts, values)
        The plan u~_2.
    steps : int
        Number of plan intervals.
    times : array_like, optional
        Times at which the bound is also wanted (``at_times``).
    dt : float, optional
        Largest grid step (default 0.005).
    **options
        Passed to `reach_bound` (``n_dirs``, ``initial_set``,
        ``certificate``, ``decay``, ``covers``, ``max_window``, solver
        options).

    Returns
    -------
    ReachMargins

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.reach import reach_margins
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> m = reach_margins(asim, 2.0, case.x1_0, case.x2_0, case.ubar, 4,
    ...                   dt=0.02)
    >>> m.per_interval.shape, m.sound, m.reach.step_bound.size
    ((4,), True, 100)
    >>> bool(m.at_T <= m.per_interval[-1])
    True
    """
    try:
        steps = int(steps)
    except (TypeError, ValueError):
        raise ReachError(f"steps must be a number of plan intervals >= 1, "
                         f"got {steps!r}.") from None
    if steps < 1:
        raise ReachError(f"steps must be a number of plan intervals >= 1, "
                         f"got {steps}.")
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ReachError(f"T must be a final time > 0, got {T!r}.") from None
    if not (np.isfinite(T) and T > 0):
        raise ReachError(f"T must be a final time > 0, got {T!r}.")
    dmax = 0.005 if dt is None else float(dt)
    if not (np.isfinite(dmax) and dmax > 0):
        raise ReachError(f"dt must be a step > 0, got {dt!r}.")
    h = T / steps
    r = max(int(math.ceil(h / dmax - 1e-9)), 1)
    rb = reach_bound(asim, T, x1_0, x2_0, ubar, dt=h / r, **options)
    K = rb.step_bound.size
    if K != steps * r:                                  # pragma: no cover
        raise ReachError(f"internal: the grid has {K} steps, expected "
                         f"{steps * r}.")
    ok = rb.sound[:-1] | rb.sound[1:]        # node k sound => step k sound
    sb = np.where(ok, rb.step_bound, np.inf)
    per = sb.reshape(steps, r).max(axis=1)
    tube_last = bool(np.isfinite(rb.covers["tube"][-1]))
    if not ok[-1]:
        at_T = math.inf
    elif tube_last and bool(rb.sound[-1]):
        at_T = float(rb.node_bound[-1])
    else:
        at_T = float(rb.step_bound[-1])
    at = np.zeros(0)
    if times is not None:
        t = np.asarray(times, dtype=float).reshape(-1)
        at = rb.at(t)
        hs = T / K
        s = t / hs
        k = np.clip(np.floor(s).astype(int), 0, K - 1)
        good = ok[k].copy()
        node = np.isclose(s, np.round(s), rtol=0, atol=1e-9)
        kn = np.clip(np.round(s).astype(int), 0, K)
        good[node] = (ok[np.clip(kn[node] - 1, 0, K - 1)]
                      & ok[np.clip(kn[node], 0, K - 1)])
        at = np.where(good, at, np.inf)
        # at T itself the node bound holds (no between-sample margin)
        at = np.where(np.isclose(t, T, rtol=0, atol=1e-9 * T),
                      np.minimum(at, at_T), at)
    return ReachMargins(reach=rb, at_times=at, per_interval=per,
                        at_T=at_T, sound=bool(rb.sound_everywhere))


def reach_guarantee(margins, cbar, x1_0, target_margin, obstacle_margins,
                    *, obstacles=False):
    """The sentence `Plan.guarantee` gives for ``margin="reach"`` (an
    extension beyond the paper): which bound, from which initial state, and
    whether it is sound everywhere or relies on covered windows.

    Parameters
    ----------
    margins : ReachMargins
    cbar : float
        The disturbance bound.
    x1_0 : array_like
        The initial concrete state the reach bound starts from.
    target_margin : float
        The margin the target was shrunk by.
    obstacle_margins : array_like
        The margins the obstacles were grown by.
    obstacles : bool
        The task has obstacles.

    Returns
    -------
    str

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.reach import (ReachBound, ReachMargins,
    ...                                       reach_guarantee)
    >>> rb = ReachBound(np.array([0.0, 1.0]), np.ones(2), np.ones(1),
    ...                 np.ones(2), np.ones(2, bool), [], {}, np.eye(2), 1.0,
    ...                 None, {})
    >>> m = ReachMargins(rb, np.ones(2), np.ones(1), 0.5, True)
    >>> "reach bound" in reach_guarantee(m, 0.1, [0, 0], 0.6, [])
    True
    """
    rb = margins.reach
    x = np.asarray(x1_0, dtype=float).reshape(-1)
    where = ("sound everywhere, exact along the nominal pairs"
             if not rb.windows else
             f"sound everywhere, exact along the nominal pairs outside "
             f"{len(rb.windows)} window(s) covered by "
             + ", ".join(sorted({str(w.cover) for w in rb.windows})))
    om = np.asarray(obstacle_margins, dtype=float).reshape(-1)
    obs = (f" and stays {float(om.min()):.4g} to {float(om.max()):.4g} away "
           "from every obstacle" if obstacles and om.size else "")
    avoid = (" and y_1(t) avoids the obstacles for all t in [0, T]"
             if obstacles else "")
    return (f"For every disturbance with ||c(t)|| <= cbar = {cbar:.4g} and "
            f"the initial concrete state x1_0 = "
            f"{np.array2string(x, precision=4, separator=', ')}, y_1(T) is "
            f"in the target{avoid}: the abstraction reaches the target "
            f"shrunk by {target_margin:.4g}{obs}, and the reach bound ("
            f"{where}) keeps ||y_1 - y_2|| within those margins (at most "
            f"{margins.at_T:.4g} at T).")
