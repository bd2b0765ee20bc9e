"""One start of the falsification search, as it runs in a worker: a run
under a disturbance (restarted off a cell boundary when it stops early),
the adjoint iteration from one start (t*, z) until the sequence of pairs
settles, a random run, and the starts a reach bound suggests (an
extension beyond the paper; docs page "Tightness of the bounds").
"""

import math
from dataclasses import dataclass

import numpy as np

from ...errors import FalsificationError, PWAError, is_count
from ...geometry.rows import unit_rows
from .adjoint import adjoint_disturbance, schedule_of
from .disturbances import GridDisturbance, wrap_scaled

__all__ = ["reach_starts"]


def count_option(name, value, minimum=1):
    """A count argument of `falsify` as an int, or FalsificationError."""
    if not is_count(value, minimum):
        raise FalsificationError(f"falsify: {name} must be an integer >= "
                                 f"{minimum}, got {value!r}.")
    return int(value)


# ---------------------------------------------------------------------------
# one start of the search (runs in a worker)
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Runner:
    """What every start of the search shares, built once by `falsify`:
    the approximate simulation, the certificate its runs use, and the
    keywords of `ApproximateSimulation.simulate` that ``falsify`` was
    given (``simulate_options``, (name, value) pairs in their order), so
    that they travel as one frozen record (pickled to the workers) instead
    of three arguments through `map_jobs`, the start and `run_checked`."""

    asim: object
    cert: object
    simulate_options: tuple = ()

    def run(self, job):
        """Simulate with ``job``'s disturbance; return the response."""
        asim = self.asim
        n = asim.concrete.nstates
        w = wrap_scaled(asim, job, job["w"])
        return asim.simulate(job["grid"], job["x1_0"], job["x2_0"],
                             job["ubar"], disturbance=w.as_signal(n),
                             certificate=self.cert,
                             **dict(self.simulate_options))


#: Relative sizes (times max(1, ||x1_0||)) of the nudges off the boundary
#: that `run_checked` tries, smallest first (issue 21, item 7).
NUDGES = (1e-6, 1e-4, 1e-2)


def stopped_early(resp):
    """Whether a run ended before its final time (status ``"chattering"``,
    ``"sliding_stop"``, ``"outside"`` or ``"max_switches"``; an extension
    beyond the paper, issue 21)."""
    return resp.status != "completed"


def nudge_direction(asim, x1_0, x2_0):
    """Unit direction from x1_0 into the interior of its start cell (the
    sum of the inward unit normals of the cell's facets x1_0 lies on), or
    None when x1_0 is on none of them (an extension beyond the paper,
    issue 21)."""
    x = np.asarray(x1_0, dtype=float)
    try:
        i = asim.active_pair(x, x2_0)[0]
    except PWAError:
        return None
    R = asim.concrete.regions[i]
    if np.size(R.E) == 0:
        return None
    E, f = unit_rows(R.E, R.f)
    on = E @ x - f <= 1e-9 * max(1.0, float(np.linalg.norm(x)))
    if not on.any():
        return None
    d = E[on].sum(axis=0)
    dn = float(np.linalg.norm(d))
    return None if dn == 0 else d / dn


def run_checked(runner, job):
    """`Runner.run`, but a run that stopped early (chattering, sliding_stop,
    outside, max_switches) is not taken as it is: it is restarted from
    x1_0 nudged off the boundary into its start cell (`NUDGES`), and the
    first restart that completes is used (an extension beyond the paper,
    issue 21, item 7).

    Returns
    -------
    resp : ApproximateSimulationResponse
    note : str
        ``"completed"``, ``"restarted: ..."`` (what stopped, the nudge)
        or ``"stopped: ..."`` (no restart completed; not a search result).
    x1_0 : ndarray
        The initial concrete state of ``resp``.
    """
    asim = runner.asim
    resp = runner.run(job)
    x1 = np.asarray(job["x1_0"], dtype=float)
    if not stopped_early(resp):
        return resp, "completed", x1
    why = f"{resp.status} at t = {float(resp.time[-1]):.3g}"
    d = nudge_direction(asim, x1, job["x2_0"])
    if d is not None:
        scale = max(1.0, float(np.linalg.norm(x1)))
        for rel in NUDGES:
            xn = x1 + rel * scale * d
            again = runner.run(dict(job, x1_0=xn))
            if not stopped_early(again):
                return again, (f"restarted: {why}; x1_0 nudged by "
                               f"{rel * scale:.1e} off the cell boundary"), xn
    return resp, (f"stopped: {why}" + ("" if d is not None else
                  " (x1_0 is not on a cell boundary; no restart)")
                  + "; not counted as a search result"), x1


def _settled(seq_a, seq_b, sw_a, sw_b, tol):
    if seq_a != seq_b or len(sw_a) != len(sw_b):
        return False
    return all(abs(a - b) <= tol for a, b in zip(sw_a, sw_b))


def pair_sequence(resp):
    seq = [tuple(resp.active_pairs[0])]
    times = []
    for k in range(1, resp.active_pairs.shape[0]):
        p = tuple(resp.active_pairs[k])
        if p != seq[-1]:
            seq.append(p)
            times.append(float(resp.time[k]))
    return seq, times


def adjoint_start(runner, job):
    """One start (t*, z) of the adjoint search: iterate until the sequence
    of pairs settles.  Returns plain data (values, best grid signal)."""
    asim = runner.asim
    grid = job["grid"]
    cbar = job["cbar"]
    schedule = job["schedule"]
    z, t_star = np.asarray(job["z"], float), float(job["t_star"])
    seq_old, sw_old = job["sequence"]
    values, best, notes = [], None, []
    stopped_best = None
    rtol = job["rtol"]
    settle_tol = job["settle_tol"]
    for _ in range(job["max_iter"]):
        W, _ = adjoint_disturbance(asim, schedule, z, t_star, grid,
                                   cbar=cbar)
        w = GridDisturbance(grid, W, kind="linear")
        resp, note, x1u = run_checked(runner, dict(job, w=w))
        notes.append(note)
        job = dict(job, x1_0=x1u)
        en = resp.error_norm
        k = int(np.argmax(en))
        val = float(en[k])
        if note.startswith("stopped"):
            # a run that ended early is not a search result
            values.append(-math.inf)
            if stopped_best is None or val > stopped_best[0]:
                stopped_best = (val, W, t_star, z.copy(),
                                resp if job.get("keep_response") else None,
                                x1u, False)
            if best is None and len(values) == job["max_iter"]:
                break
            # the next round starts from this (partial) schedule
            schedule = schedule_of(resp)
            new_z = resp.error[:, k] / val if val > 0 else z
            z, t_star = new_z, float(resp.time[k])
            continue
        values.append(val)
        if best is None or val > best[0]:
            best = (val, W, t_star, z.copy(),
                    resp if job.get("keep_response") else None, x1u, True)
        seq, sw = pair_sequence(resp)
        new_t = float(resp.time[k])
        ek = resp.error[:, k]
        new_z = ek / val if val > 0 else z
        done = (len(values) > 1
                and _settled(seq, seq_old, sw, sw_old, settle_tol)
                and abs(values[-1] - values[-2]) <= rtol * values[-1])
        schedule = schedule_of(resp)
        seq_old, sw_old = seq, sw
        z, t_star = new_z, new_t
        if done:
            break
    return {"values": values, "best": best if best is not None
            else stopped_best, "notes": notes}


def reach_starts(rb, n_starts, *, T=None):
    """Adjoint starts ``(t*, z)`` from a reach bound: the times of the
    ``n_starts`` largest local maxima of its node bound (at least
    ``T / (4 n_starts)`` apart) with the output direction of largest support
    there (`ReachBound.worst_direction`).  Along the bound's nominal pairs
    the adjoint disturbance of such a start, ``w = cbar lambda_1 /
    ||lambda_1||`` (Proposition F1 on the docs page "Tightness of the
    bounds"), attains the support that gives the bound; an extension beyond
    the paper.

    Parameters
    ----------
    rb : ReachBound
        Any object with ``time``, ``node_bound`` and ``worst_direction``.
    n_starts : int
    T : float, optional
        Only times up to T are used (default the bound's horizon).

    Returns
    -------
    list of (float, ndarray)
        At most ``n_starts`` starts (fewer when the bound has fewer peaks
        that far apart).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.reach import ReachBound
    >>> from ctrl_pwa.hierarchy.falsification import reach_starts
    >>> t = np.linspace(0.0, 4.0, 9)
    >>> nb = np.array([0, 1, 3, 1, 0, 2, 0, 1, 0.5])
    >>> rb = ReachBound(t, nb, nb[:-1], nb, np.ones(9, bool), [], {},
    ...                 np.eye(2), 1.0, None, {}, worst_index=np.arange(9) % 2)
    >>> [(ts, z.tolist()) for ts, z in reach_starts(rb, 2)]
    [(1.0, [1.0, 0.0]), (2.5, [0.0, 1.0])]
    """
    missing = [a for a in ("time", "node_bound", "worst_direction")
               if not hasattr(rb, a)]
    if missing:
        raise FalsificationError(
            f"seed_from must be a ReachBound (asim.reach_bound(...)); the "
            f"object given has no {', '.join(missing)}.")
    n_starts = count_option("n_starts", n_starts)
    t = np.asarray(rb.time, dtype=float)
    v = np.asarray(rb.node_bound, dtype=float)
    T = float(t[-1]) if T is None else float(T)
    keep = t <= T * (1 + 1e-12)
    t, v = t[keep], v[keep]
    if t.size == 0:
        raise FalsificationError(
            "seed_from: the reach bound has no node in [0, T]; compute it "
            "for the horizon of the falsification.")
    left = np.concatenate([[-np.inf], v[:-1]])
    right = np.concatenate([v[1:], [-np.inf]])
    peak = (v >= left) & (v >= right) & (v > 0)
    cand = np.flatnonzero(peak)
    if cand.size == 0:
        cand = np.array([int(np.argmax(v))])
    cand = cand[np.argsort(-v[cand], kind="stable")]
    gap = T / (4.0 * n_starts)
    chosen = []
    for k in cand:
        if all(abs(t[k] - t[j]) >= gap for j in chosen):
            chosen.append(int(k))
        if len(chosen) == n_starts:
            break
    return [(float(t[k]), np.asarray(rb.worst_direction(t[k]), float))
            for k in chosen]


def random_job(runner, job):
    resp, note, x1u = run_checked(runner, job)
    val = float(np.max(resp.error_norm))
    return {"values": [-math.inf if note.startswith("stopped") else val],
            "raw": val, "notes": [note], "x1_0": x1u,
            "error_norm": np.interp(job["grid"], resp.time, resp.error_norm)}


