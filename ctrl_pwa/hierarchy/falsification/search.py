"""`falsify`: the search for the worst disturbance along a run and the
bounds of decision D9 measured against it, and its result
`FalsificationResult` (an extension beyond the paper; docs page
"Tightness of the bounds").
"""

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from ...config import get_default
from ...errors import FalsificationError
from .adjoint import cbar_of, schedule_of, structure_of
from .backends import Execution, map_jobs
from .disturbances import GridDisturbance, mode_scale, wrap_scaled
from .starts import (Runner, adjoint_start, count_option, pair_sequence,
                     random_job, reach_starts, run_checked, stopped_early)

__all__ = ["FalsificationResult", "falsify", "FALSIFY_METHODS"]


#: Search methods of `falsify` (``cp.FALSIFY_METHODS``; `certify`'s are
#: `~ctrl_pwa.certification.constraint_generation.CERTIFY_METHODS`).
FALSIFY_METHODS = ("adjoint", "random")


# ---------------------------------------------------------------------------
# result and the search
# ---------------------------------------------------------------------------
@dataclass
class FalsificationResult:
    """What `falsify` found (an extension beyond the paper; docs page
    "Tightness of the bounds").

    Attributes
    ----------
    disturbance : Signal
        The worst disturbance found, a callable ``w(t, x)`` that
        ``simulate(..., disturbance=...)`` accepts (piecewise-constant
        ones keep their jump times).
    response : ApproximateSimulationResponse
        The run under that disturbance.
    max_error : float
        max_t ||e(t)|| of that run.
    max_bound : dict
        Largest value of each bound kind ("trajectory", "corrected",
        "paper" with ``kappa``) along that run.
    holds : dict
        Whether ||e(t)|| <= bound(t) at every sample, per kind.
    tightness : float
        ``max_bound["trajectory"] / max_error``.
    history : ndarray
        The best max ||e|| after each simulation, in the order of the
        starts (the same for every backend).  A run that stopped early
        (chattering, sliding_stop, outside, max_switches) and could not be
        restarted is not a search result: it counts as ``-inf`` here.
    history_status : tuple of str
        One entry per simulation, aligned with ``history``:
        ``"completed"``, ``"restarted: <status> at t = ...; x1_0 nudged
        by ... off the cell boundary"`` (the run stopped early and was
        run again from a start nudged into its cell, which completed), or
        ``"stopped: <status> at t = ...; not counted as a search
        result"`` (an extension beyond the paper, issue 21).
    complete : bool
        The reported run ran to T (False only when every run stopped
        early; ``response`` is then the stopped run that went furthest in
        error).
    x1_0 : ndarray or None
        The initial concrete state of ``response`` (``x1_0`` as given, or
        nudged off a cell boundary, see ``history_status``).
    method : str
    n_simulations : int
        Simulations the search used (the budget to compare methods at).
    t_star : float or None
        Time of the worst error.
    error_norms : ndarray or None
        For ``method="random"``: ||e(t)|| of every run on ``grid`` (rows),
        for the band of `plot_falsification`.
    grid : ndarray
        Output times of the runs.
    cbar : float
        Radius of the disturbance ball searched.
    kappa : float
        The paper's kappa of paper eq. (27) used for the bound kind
        "paper" in ``max_bound`` and ``holds`` (default 1).
    """

    disturbance: object
    response: object
    max_error: float
    max_bound: dict
    holds: dict
    tightness: float
    history: np.ndarray
    method: str
    n_simulations: int
    t_star: object = None
    error_norms: object = None
    grid: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cbar: float = 0.0
    kappa: float = 1.0
    history_status: tuple = ()
    complete: bool = True
    x1_0: np.ndarray = None

    def __repr__(self):
        return (f"FalsificationResult(method={self.method!r}, max_error="
                f"{self.max_error:.6g}, tightness={self.tightness:.4g}, "
                f"n_simulations={self.n_simulations})")


def _summarise(resp, kappa):
    en = resp.error_norm
    mb, holds = {}, {}
    for kind in ("trajectory", "corrected", "paper"):
        b = resp.bound(kind, kappa=kappa)
        mb[kind] = float(np.max(b))
        holds[kind] = bool(np.all(en <= b))
    return mb, holds


def falsify(asim, T, x1_0, x2_0, ubar, *, method="adjoint", n_starts=4,
            max_iter=4, budget=None, n_jobs=None, backend=None, client=None,
            seed=None, kappa=1.0, n_grid=None, n_pieces=20, progress=None,
            certificate=None, settle_rtol=None, radius="min",
            seed_from=None, **solver_opts):
    """Search the disturbances ``||w(t)|| <= cbar`` (for a structured
    disturbance, ``w = D_i c + r`` with ``||c|| <= cbar`` and
    ``||r|| <= c_perp``: only D xi and the remainder channel are searched)
    for the one that makes
    max ||e(t)|| largest along a run, and measure the bounds against it.

    An extension beyond the paper (the paper names tighter bounds as future
    work); the method and its proof are on the docs page "Tightness of the
    bounds".  Usually called as `ApproximateSimulation.falsify`.

    Parameters
    ----------
    asim : ApproximateSimulation
    T : float
        Final time.
    x1_0, x2_0 : array_like
        Initial states.
    ubar : callable, array_like or (timepts, values)
        The plan u~_2.
    method : {"adjoint", "random"}
        Worst-case search along the adjoint, or the random baseline.
    n_starts : int
        Starts (t*, z) of the adjoint search; the first uses the largest
        error of the undisturbed run.
    max_iter : int
        Simulations per adjoint start at most (it stops earlier once the
        sequence of pairs and the value settle).
    budget : int, optional
        Number of random disturbances (``method="random"``); default
        ``1 + n_starts * max_iter``, the adjoint search's largest budget.
    n_jobs : int, optional
        joblib workers over the starts (None or 1: serial).
    backend : None, str or dask.distributed.Client, optional
        A joblib backend ("loky", "threading"), or "dask" (with
        ``client=``, or the current default client), a Client, or a
        scheduler address.
    client : dask.distributed.Client or str, optional
        The Dask client (or address) for ``backend="dask"``.
    seed : int or numpy Generator, optional
        Seeds the starts and the random disturbances.
    kappa : float
        kappa for the "paper" bound kind (>= 1).
    n_grid : int, optional
        Output samples of each run (and grid of the disturbance); default
        ``max(401, 100 T + 1)``.
    n_pieces : int
        Pieces of each random piecewise-constant disturbance.
    progress : bool, optional
        Show a tqdm bar of the runs (True or False); default (None) as
        `ctrl_pwa.set_progress`: only when standard error is a terminal.
    certificate : Certificate, optional
        Defaults to the object's certificate.
    settle_rtol : float, optional
        Relative change of max ||e|| under which an adjoint start has
        settled (``defaults["falsification.settle_rtol"]``,
        `~ctrl_pwa.tolerances.FALSIFY_SETTLE_RTOL`).
    radius : {"min", "per_mode"}
        "min" (default): the searched disturbances have norm
        ``cbar = min_i disturbance_bound_i`` everywhere.  "per_mode": in
        mode i the (range-D part of the) disturbance is rescaled to
        ``disturbance_bound_i`` (`ModeScaledDisturbance`), still admissible
        and closer to the worst case when the bounds differ between modes
        (cells of a gridded nonlinear model).
    seed_from : ReachBound, optional
        For ``method="adjoint"``: add starts from a reach bound along the
        same run (`reach_starts`: up to ``n_starts`` of its largest peaks
        and their worst output directions) before the start at the
        largest undisturbed error.  The random starts are kept only if the
        bound has windows; without windows the bound is the support along
        the nominal pairs, which its peak starts attain up to its margins
        (an extension; docs page "Reachable tubes").
    **solver_opts
        Passed to `ApproximateSimulation.simulate` (``rtol``, ``atol``,
        ``max_step``, ``event_tol``, ...).

    Returns
    -------
    FalsificationResult

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> res = asim.falsify(3.0, case.x1_0, case.x2_0, case.ubar,
    ...                    n_starts=1, max_iter=2, seed=0)
    >>> bool(res.max_error <= res.max_bound["trajectory"])
    True
    >>> res.tightness == res.max_bound["trajectory"] / res.max_error
    True
    """
    if method not in FALSIFY_METHODS:
        raise FalsificationError(f"method must be one of "
                                 f"{FALSIFY_METHODS}, got {method!r}.")
    if seed_from is not None and method != "adjoint":
        raise FalsificationError(
            f"seed_from seeds the adjoint starts; use method='adjoint' "
            f"(got method={method!r}) or leave seed_from out.")
    n_starts = count_option("n_starts", n_starts)
    max_iter = count_option("max_iter", max_iter)
    T_given = T
    T = (float(T) if isinstance(T, numbers.Real) and not isinstance(T, bool)
         else np.nan)
    if not (np.isfinite(T) and T > 0):
        raise FalsificationError(f"falsify: T must be a finite final time "
                                 f"> 0, got {T_given!r}.")
    if n_grid is not None:
        # two samples at least: the grid's step sets the settling scale
        n_grid = count_option("n_grid", n_grid, 2)
    n_pieces = count_option("n_pieces", n_pieces)
    if budget is not None:
        budget = count_option("budget", budget)
    if not (seed is None or isinstance(seed, (np.random.Generator,
                                              np.random.BitGenerator,
                                              np.random.SeedSequence))
            or (isinstance(seed, numbers.Integral)
                and not isinstance(seed, bool) and seed >= 0)):
        raise FalsificationError(
            f"falsify: seed must be None, an integer >= 0 or a "
            f"numpy.random.Generator, got {seed!r}.")
    settle_rtol = get_default("falsification.settle_rtol", settle_rtol)
    cert = asim.resolve_certificate(certificate)
    rng = np.random.default_rng(seed)
    if n_grid is None:
        n_grid = max(401, int(math.ceil(100 * T)) + 1)
    grid = np.linspace(0.0, T, n_grid)
    n = asim.concrete.nstates
    cbar = cbar_of(asim)
    base = dict(grid=grid, x1_0=np.asarray(x1_0, float),
                x2_0=np.asarray(x2_0, float), ubar=ubar, cbar=cbar,
                mode_scale=mode_scale(asim, radius))
    runner = Runner(asim, cert, tuple(solver_opts.items()))
    execution = Execution(n_jobs=n_jobs, backend=backend, client=client,
                          progress=progress)

    if method == "random":
        nsim = (1 + n_starts * max_iter) if budget is None else budget
        tp = np.linspace(0.0, T, n_pieces + 1)[:-1]
        jobs = []
        struct = structure_of(asim)
        if struct is not None:
            Ds, cperp = struct
            if any(D.shape != Ds[0].shape or not np.allclose(D, Ds[0])
                   for D in Ds):
                raise FalsificationError(
                    "method='random' needs one disturbance_matrix for "
                    "every mode (the random signal does not know the "
                    "mode); use method='adjoint', which follows the "
                    "schedule's modes.")
            D0 = Ds[0]
        q = n if struct is None else D0.shape[1]
        for k in range(nsim):
            if k % 2 == 0:
                v = rng.standard_normal((tp.size, q))
                v = cbar * v / np.linalg.norm(v, axis=1, keepdims=True)
            else:
                v = cbar * rng.choice([-1.0, 1.0], size=(tp.size, q)) \
                    / math.sqrt(q)
            if struct is not None:
                # only D xi, plus a random remainder of size c_perp
                v = v @ D0.T
                if cperp > 0:
                    r = rng.standard_normal((tp.size, n))
                    v = v + cperp * r / np.linalg.norm(r, axis=1,
                                                       keepdims=True)
            jobs.append(dict(base, w=GridDisturbance(tp, v, kind="hold")))
        outs = map_jobs(random_job, runner, jobs, execution,
                        desc="falsify (random)")
        vals = [o["values"][0] for o in outs]
        notes = [o["notes"][0] for o in outs]
        complete = any(np.isfinite(vals))
        kbest = int(np.argmax(vals if complete else [o["raw"] for o in outs]))
        w = jobs[kbest]["w"]
        x1_used = outs[kbest]["x1_0"]
        en_all = np.array([o["error_norm"] for o in outs])
        n_sims = nsim
        history = np.maximum.accumulate(np.array(vals))
        resp = None
    else:
        resp0, note0, x1u = run_checked(runner, dict(base, w=GridDisturbance(
            grid[:1], np.zeros((1, n)))))
        # every run of the search starts where the undisturbed one could
        # (nudged off the boundary if it had to be)
        base["x1_0"] = x1u
        en0 = resp0.error_norm
        k0 = int(np.argmax(en0))
        seq0 = pair_sequence(resp0)
        starts = []
        e0 = resp0.error[:, k0]
        if seed_from is not None:
            # the bound's peaks; the undisturbed start too; and the random
            # starts only if the bound has windows (where it is not the
            # support along the nominal pairs, so its directions say
            # nothing); the random draws are the unseeded search's
            starts = reach_starts(seed_from, n_starts, T=T)
        z0 = e0 / en0[k0] if en0[k0] > 0 else _unit(rng, e0.size)
        starts.append((float(resp0.time[k0]), z0))
        if seed_from is None or getattr(seed_from, "windows", None):
            for _ in range(n_starts - 1):
                starts.append((float(rng.uniform(0.1 * T, T)),
                               _unit(rng, e0.size)))
        sched0 = schedule_of(resp0)
        settle = max(10 * (grid[1] - grid[0]), 1e-9)
        jobs = [dict(base, z=z, t_star=ts, schedule=sched0, sequence=seq0,
                     max_iter=max_iter, rtol=settle_rtol,
                     settle_tol=settle)
                for ts, z in starts]
        serial = (n_jobs in (None, 1) and backend in (None, "sequential"))
        for job in jobs:
            job["keep_response"] = serial
        outs = map_jobs(adjoint_start, runner, jobs, execution,
                        desc="falsify (adjoint)")
        v0 = -math.inf if note0.startswith("stopped") else float(en0[k0])
        vals = [v0] + [v for o in outs for v in o["values"]]
        notes = ["undisturbed run: " + note0] + [
            v for o in outs for v in o["notes"]]
        history = np.maximum.accumulate(np.array(vals))
        n_sims = len(vals)
        bests = [o["best"] for o in outs]
        # a run that ended early is a search result only if no run
        # completed (then the result says so: complete=False)
        complete = any(b[6] for b in bests)
        kb = int(np.argmax([b[0] if (b[6] or not complete) else -math.inf
                            for b in bests]))
        w = GridDisturbance(grid, bests[kb][1], kind="linear")
        x1_used = bests[kb][5]
        en_all = None
        resp = bests[kb][4]
    if resp is None:
        resp, _, _ = run_checked(runner, dict(base, w=w, x1_0=x1_used))
    mb, holds = _summarise(resp, kappa)
    emax = float(np.max(resp.error_norm))
    k = int(np.argmax(resp.error_norm))
    w = wrap_scaled(asim, base, w)
    return FalsificationResult(
        disturbance=w.as_signal(n), response=resp, max_error=emax,
        max_bound=mb, holds=holds,
        tightness=(mb["trajectory"] / emax if emax > 0 else math.inf),
        history=history, method=method, n_simulations=n_sims,
        t_star=float(resp.time[k]), error_norms=en_all, grid=grid,
        cbar=cbar, kappa=float(kappa), history_status=tuple(notes),
        complete=bool(complete and not stopped_early(resp)),
        x1_0=np.asarray(x1_used, dtype=float).copy())


def _unit(rng, k):
    v = rng.standard_normal(k)
    return v / np.linalg.norm(v)


