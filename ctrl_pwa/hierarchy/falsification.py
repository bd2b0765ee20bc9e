"""Falsification: the worst disturbance for a run, and how tight the bounds are.

A bound is only useful to a planner if it is close to the error that can
really happen.  `falsify` searches the disturbances ``||w(t)|| <= cbar``
(the concrete system's ``disturbance_bound``) for the one that makes
``max_t ||e(t)||`` largest along a given run (plan u~_2, initial states),
and reports the bounds of decision D9 along that run, so that
``tightness = max trajectory bound / max ||e||`` is measured against the
worst case found instead of one chosen signal.  This is an extension beyond
the paper (which names tighter bounds as future work); the method is
explained on the docs page "Tightness of the bounds" (``theory/tightness``).

Adjoint method (``method="adjoint"``)
    For a fixed sequence of pairs the closed loop is linear time-varying,
    z' = A_p(t) z + b(t) + [I; 0] w, with z = [x_1; x_2] and
    e = C_p z, so e(t*) is affine in w::

        z' e(t*) = z' e_0(t*) + int_0^t* lambda_1(s)' w(s) ds,

    where lambda = Phi(t*, s)' C_p' z solves the adjoint ODE
    lambda' = -A_p(s)' lambda backwards from lambda(t*) = C_p(t*)' z.  Only
    its x_1 block lambda_1 matters, and it obeys
    lambda_1' = -(A_i + B_i K_i)' lambda_1 on its own.  The maximiser over
    ``||w(s)|| <= cbar`` is ``w(s) = cbar lambda_1(s) / ||lambda_1(s)||``
    and the maximum is the support function
    ``z' e_0(t*) + cbar int ||lambda_1(s)|| ds`` (for one mode and no
    switching, exactly the support function of the reachable set).
    Re-simulating with that w can change the sequence of pairs, so the
    search iterates: t* becomes the time of the largest ||e|| of the new run
    and z the direction of e(t*) (this never decreases ||e(t*)|| for a fixed
    sequence), until the sequence of pairs and the value settle.  Several
    starts (t*, z) are run, the best is kept.

Random baseline (``method="random"``)
    Piecewise-constant disturbances with values on the sphere of radius
    cbar, alternating with sign patterns ``cbar * s / sqrt(n)``,
    ``s in {-1, 1}^n``.

Starts run serially, in parallel with joblib (``n_jobs=``), or on a Dask
cluster (``backend="dask"`` with a ``dask.distributed.Client``, or
``backend=<client or scheduler address>``).  All random numbers are drawn
in the calling process before the starts are dispatched, so every backend
gives the same result for the same ``seed``.
"""

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from ..config import get_default
from ..errors import FalsificationError, ModelError, PWAError, is_count
from ..present.plotting import place_legend
from ..progress import bar as progress_bar
from ..simulation.signals import Signal

__all__ = ["FalsificationResult", "falsify", "adjoint_disturbance",
           "support_value", "GridDisturbance", "plot_falsification",
           "FALSIFY_METHODS", "reach_starts"]

#: Search methods of `falsify` (``cp.FALSIFY_METHODS``; `certify`'s are
#: `~ctrl_pwa.certification.constraint_generation.CERTIFY_METHODS`).
FALSIFY_METHODS = ("adjoint", "random")


def _count(name, value, minimum=1):
    """A count argument of `falsify` as an int, or FalsificationError."""
    if not is_count(value, minimum):
        raise FalsificationError(f"falsify: {name} must be an integer >= "
                                 f"{minimum}, got {value!r}.")
    return int(value)


# ---------------------------------------------------------------------------
# disturbance signals that pickle (they travel to joblib / Dask workers)
# ---------------------------------------------------------------------------
class GridDisturbance:
    """A disturbance w(t) given on a time grid, picklable.

    ``kind="linear"``: values interpolated linearly between the grid times
    and rescaled to the norm the two neighbours have (so a signal of
    constant norm cbar keeps norm cbar between the nodes, and never exceeds
    it); ``kind="hold"``: zero-order hold, value ``values[k]`` on
    ``[times[k], times[k+1])``.  Outside the grid the end values are held.
    Used by `falsify` (an extension beyond the paper; see the docs page
    "Tightness of the bounds").

    Parameters
    ----------
    times : array_like (G,)
        Increasing grid times.
    values : array_like (G, n)
    kind : {"linear", "hold"}

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.falsification import GridDisturbance
    >>> w = GridDisturbance([0.0, 1.0], [[1.0, 0.0], [0.0, 1.0]])
    >>> v = w(0.5)
    >>> round(float(np.linalg.norm(v)), 12), v.round(6).tolist()
    (1.0, [0.707107, 0.707107])
    >>> GridDisturbance([0.0, 1.0], [[1.0], [2.0]], kind="hold")(0.99)
    array([1.])
    """

    def __init__(self, times, values, kind="linear"):
        self.times = np.asarray(times, dtype=float).reshape(-1)
        self.values = np.asarray(values, dtype=float).reshape(
            self.times.size, -1)
        if kind not in ("linear", "hold"):
            raise FalsificationError(
                f"GridDisturbance kind must be 'linear' or 'hold', got "
                f"{kind!r}.")
        self.kind = kind
        self._norms = np.linalg.norm(self.values, axis=1)
        self._t0 = float(self.times[0])
        self._t1 = float(self.times[-1])
        G = self.times.size
        self._uniform = G > 2 and np.allclose(
            np.diff(self.times), (self._t1 - self._t0) / (G - 1),
            rtol=1e-12, atol=0.0)
        self._h = (self._t1 - self._t0) / (G - 1) if G > 1 else 1.0
        self._inv_h = 1.0 / self._h if self._h > 0 else 0.0
        self._last = max(G - 2, 0)
        self._tl = self.times.tolist()
        self._nl = self._norms.tolist()
        self._diff = np.diff(self.values, axis=0) if G > 1 else self.values

    def _index(self, t):
        if self._uniform:
            k = int((t - self._t0) * self._inv_h)
            if k > self._last:
                k = self._last
            # guard against rounding at the nodes
            if t < self._tl[k]:
                k -= 1
            elif k < self._last and t >= self._tl[k + 1]:
                k += 1
            return max(k, 0)
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        return min(max(k, 0), self._last)

    def __call__(self, t, x=None):
        if self.times.size == 1 or t <= self._t0:
            return self.values[0].copy()
        if t >= self._t1:
            return self.values[-1].copy()
        k = self._index(t)
        if self.kind == "hold":
            return self.values[k].copy()
        t0, t1 = self._tl[k], self._tl[k + 1]
        a = (t - t0) / (t1 - t0)
        v = self.values[k] + a * self._diff[k]
        nv = math.sqrt(float(v @ v))
        n0, n1 = self._nl[k], self._nl[k + 1]
        target = n0 + a * (n1 - n0)
        if nv > 0.0 and target > 0.0:
            v = v * (target / nv)
        return v

    @property
    def breakpoints(self):
        """Times where the value may jump (``hold`` only)."""
        return self.times[1:].copy() if self.kind == "hold" else np.zeros(0)

    def as_signal(self, n):
        """The `~ctrl_pwa.simulation.signals.Signal` to pass to ``simulate`` (with the
        jump times of a ``hold`` signal as breakpoints): the disturbance
        c_i(t) of paper eq. (1) that `falsify` searches (an extension
        beyond the paper; docs page "Tightness of the bounds").

        Parameters
        ----------
        n : int
            Size of the signal (the concrete state dimension).

        Returns
        -------
        Signal

        Examples
        --------
        >>> from ctrl_pwa.hierarchy.falsification import GridDisturbance
        >>> s = GridDisturbance([0.0, 1.0, 2.0], [[1.0], [2.0], [3.0]],
        ...                     kind="hold").as_signal(1)
        >>> s.breakpoints.tolist()
        [1.0, 2.0]
        """
        if self.kind == "hold":
            return Signal((self.times, self.values), n, "disturbance",
                          hold="zoh")
        return Signal(self, n, "disturbance", allow_state=True)


class ModeScaledDisturbance:
    """A searched disturbance rescaled, in each concrete mode, to that
    mode's own radius: ``w(t, x) = base(t)`` with its part in range D_i
    (all of it for the paper's unstructured model) multiplied by
    ``scale[i]`` = disturbance_bound_i / min_k disturbance_bound_k, for
    the mode i whose region contains x.  Admissible in every mode (the
    model's hypothesis is ||c|| <= cbar_i in mode i), so `falsify` with
    ``radius="per_mode"`` searches the whole admissible set, not only the
    ball of the smallest radius (an extension beyond the paper).

    Parameters
    ----------
    base : GridDisturbance
        The disturbance of norm <= min_k cbar_k.
    concrete : PWASystem
        Its ``mode`` picks i (outside every region: no rescaling).
    scale : array_like (nmodes,)
        The factors, each >= 1.
    """

    def __init__(self, base, concrete, scale):
        self.base = base
        self.concrete = concrete
        self.scale = np.asarray(scale, dtype=float)
        Ds = getattr(concrete, "disturbance_matrix", None)
        self.Ds = None if Ds is None else [np.asarray(D, float) for D in Ds]

    def __call__(self, t, x):
        # x is required: the simulator passes the state only to a
        # disturbance whose signature asks for it (f(t, x))
        v = self.base(t)
        if x is None:
            return v
        x = np.asarray(x, dtype=float)
        try:
            i = self.concrete.mode(x)
        except PWAError:
            return v
        f = float(self.scale[i])
        R = self.concrete.regions[i]
        E, fr = np.asarray(R.E, float), np.asarray(R.f, float)
        if E.shape[0] and float(np.min(E @ x - fr)) <= 1e-7 * (
                1.0 + float(np.max(np.abs(fr), initial=0.0))):
            # on (or at rounding distance from) a shared boundary: the
            # smallest factor of the regions there, admissible for either
            f = min(float(self.scale[k]) for k in
                    (self.concrete.modes_of(x, tol=1e-6) or [i]))
        if f == 1.0:
            return v
        if self.Ds is None:
            return v * f
        D = self.Ds[i]
        return v + (f - 1.0) * (D @ (D.T @ v))

    def as_signal(self, n):
        """The state-dependent `~ctrl_pwa.simulation.signals.Signal` to
        pass to ``simulate``."""
        return Signal(self, n, "disturbance", allow_state=True)


def _mode_scale(asim, radius):
    """Per-mode factors of ``radius="per_mode"`` (None for "min")."""
    if radius == "min":
        return None
    if radius != "per_mode":
        raise FalsificationError(f"radius must be 'min' or 'per_mode', got "
                                 f"{radius!r}.")
    b = np.asarray(asim.concrete.disturbance_bound, dtype=float)
    lo = float(np.min(b))
    if not lo > 0:
        return None
    return b / lo


def _wrap(asim, job, w):
    """``w`` rescaled per mode when the job asks for it."""
    scale = job.get("mode_scale")
    if scale is None or isinstance(w, ModeScaledDisturbance):
        return w
    return ModeScaledDisturbance(w, asim.concrete, scale)


# ---------------------------------------------------------------------------
# the adjoint step
# ---------------------------------------------------------------------------
def _acl(asim):
    """A_i + B_i K_i per concrete mode (the x_1 block of the closed loop)."""
    con = asim.concrete
    return [np.asarray(con.As[i] + con.Bs[i] @ asim.K[i], dtype=float)
            for i in range(con.nmodes)]


def _cbar(asim):
    """The radius of the disturbance ball searched: min_i
    disturbance_bound_i (with the offsets on top, ||offset_i + w|| <=
    c_bound_i holds in every mode)."""
    return float(np.min(np.asarray(asim.concrete.disturbance_bound,
                                   dtype=float)))


def _structure(asim):
    """(D_i per mode, c_perp) of a structured disturbance, or None for
    the paper's w in the ball (D_i = I).  The searched set of mode i is
    {D_i c + r : ||c|| <= cbar, ||r|| <= c_perp} (docs/theory/structured.md),
    with c_perp = min_i disturbance_remainder_i."""
    con = asim.concrete
    Ds = getattr(con, "disturbance_matrix", None)
    if Ds is None:
        return None
    cperp = float(np.min(np.asarray(con.disturbance_remainder, float)))
    return [np.asarray(D, dtype=float) for D in Ds], cperp


def _worst_push(lam, D, cbar, cperp):
    """argmax of lam' w over {D c + r : ||c|| <= cbar, ||r|| <= cperp},
    and the value lam' w (= cbar ||D' lam|| + cperp ||lam||)."""
    a = D.T @ lam
    na, nl = float(np.linalg.norm(a)), float(np.linalg.norm(lam))
    w = np.zeros(lam.size)
    if na > 0:
        w += cbar * (D @ a) / na
    if nl > 0 and cperp > 0:
        w += cperp * lam / nl
    return w, cbar * na + cperp * nl


def _schedule(resp):
    """(times, concrete modes) of a response, for the adjoint."""
    return (np.asarray(resp.time, dtype=float),
            np.asarray(resp.active_pairs[:, 0], dtype=int))


def adjoint_disturbance(asim, schedule, z, t_star, grid, cbar=None):
    """The disturbance that maximises z' e(t*) for a fixed sequence of
    pairs (Proposition F1 on the docs page "Tightness of the bounds"; an
    extension beyond the paper).

    ``w(s) = cbar lambda_1(s) / ||lambda_1(s)||`` on ``[0, t*]`` with
    lambda_1' = -(A_i + B_i K_i)' lambda_1 backwards from
    ``lambda_1(t*) = C_i(t*)' z`` along the concrete modes of
    ``schedule``; after t* the value at t* is held.

    Parameters
    ----------
    asim : ApproximateSimulation
    schedule : (times, modes)
        Concrete mode ``modes[k]`` active from ``times[k]`` (a response's
        samples, `_schedule`).
    z : array_like (k,)
        Output direction.
    t_star : float
    grid : array_like (G,)
        Uniform time grid of the returned signal, starting at 0.
    cbar : float, optional
        Radius; default min_i disturbance_bound_i.

    Returns
    -------
    values : ndarray (G, n)
        w on the grid (use `GridDisturbance`).
    lam1_norm : ndarray (G,)
        ||lambda_1|| on the grid (zero after t*), for the support value.

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.falsification import adjoint_disturbance
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> grid = np.linspace(0.0, 1.0, 11)
    >>> W, nl = adjoint_disturbance(asim, ([0.0], [0]), [1.0, 0.0], 1.0,
    ...                             grid)
    >>> W.shape, bool(np.allclose(np.linalg.norm(W, axis=1), 0.15 * 6**0.5))
    ((11, 6), True)
    """
    cbar = _cbar(asim) if cbar is None else float(cbar)
    grid = np.asarray(grid, dtype=float).reshape(-1)
    st, sm = schedule
    st = np.asarray(st, dtype=float).reshape(-1)
    sm = np.asarray(sm, dtype=int).reshape(-1)
    z = np.asarray(z, dtype=float).reshape(-1)
    n = asim.concrete.nstates
    G = grid.size
    acl = _acl(asim)

    def mode_at(t):
        k = int(np.searchsorted(st, t, side="right") - 1)
        return int(sm[min(max(k, 0), sm.size - 1)])

    t_star = float(min(max(t_star, grid[0]), grid[-1]))
    ks = int(np.searchsorted(grid, t_star, side="right") - 1)
    ks = min(max(ks, 0), G - 1)
    lam = np.zeros((G, n))
    i_star = mode_at(t_star)
    lam_star = asim.concrete.Cs[i_star].T @ z
    # from t* back to grid[ks] (t* need not be a node)
    cache = {}

    def step(i, h):
        key = (i, round(h / max(grid[-1], 1.0), 14))
        E = cache.get(key)
        if E is None:
            E = expm(acl[i].T * h)
            cache[key] = E
        return E

    h0 = t_star - grid[ks]
    lam[ks] = step(mode_at(0.5 * (grid[ks] + t_star)), h0) @ lam_star \
        if h0 > 0 else lam_star
    for k in range(ks - 1, -1, -1):
        h = grid[k + 1] - grid[k]
        lam[k] = step(mode_at(0.5 * (grid[k] + grid[k + 1])), h) @ lam[k + 1]
    struct = _structure(asim)
    if struct is not None:
        # structured: w(s) = argmax lam_1' w over D_i c + r in the mode of
        # the schedule; nl is the support density per unit cbar
        Ds, cperp = struct
        W = np.zeros((G, n))
        nl = np.zeros(G)
        for k in range(ks + 1):
            W[k], v = _worst_push(lam[k], Ds[mode_at(grid[k])], cbar, cperp)
            nl[k] = v / cbar if cbar > 0 else 0.0
        W[ks + 1:] = _worst_push(lam_star, Ds[i_star], cbar, cperp)[0]
        return W, nl
    nl = np.linalg.norm(lam, axis=1)
    W = np.zeros((G, n))
    good = nl > 0
    W[good] = cbar * lam[good] / nl[good, None]
    # after t*: keep pushing along C' z (the direction at t*)
    nstar = float(np.linalg.norm(lam_star))
    tail = cbar * lam_star / nstar if nstar > 0 else np.zeros(n)
    W[ks + 1:] = tail
    nl[ks + 1:] = 0.0
    return W, nl


def support_value(asim, resp0, z, t_star, grid, cbar=None):
    """The predicted maximum of z' e(t*) over ``||w|| <= cbar`` for the
    sequence of pairs of ``resp0`` (a run with w = 0):
    ``z' e_0(t*) + cbar int_0^t* ||lambda_1(s)|| ds`` (trapezoidal rule on
    ``grid``).  Exact for one mode and no switching (the support function
    of the reachable set); an extension beyond the paper (Proposition F1
    on the docs page "Tightness of the bounds").

    Parameters
    ----------
    asim : ApproximateSimulation
        The hierarchical system; its concrete modes give the adjoint.
    resp0 : ApproximateSimulationResponse
        A run with w = 0; its pairs fix the schedule and its error
        e_0(t*) the offset.
    z : array_like (k,)
        Output direction.
    t_star : float
        The time of the error maximised.
    grid : array_like (G,)
        Uniform time grid starting at 0 (the trapezoidal rule's nodes).
    cbar : float, optional
        Radius of the disturbance ball; default min_i
        disturbance_bound_i.

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.falsification import support_value
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> r0 = asim.simulate(np.linspace(0, 1, 101), case.x1_0, case.x2_0,
    ...                    case.ubar)
    >>> v = support_value(asim, r0, [1.0, 0.0], 1.0, np.linspace(0, 1, 101))
    >>> bool(v > r0.error[0, -1])
    True
    """
    cbar = _cbar(asim) if cbar is None else float(cbar)
    _, nl = adjoint_disturbance(asim, _schedule(resp0), z, t_star, grid, cbar)
    grid = np.asarray(grid, dtype=float)
    k = np.searchsorted(grid, t_star, side="right")
    integral = float(np.trapezoid(nl[:k], grid[:k])) if k > 1 else 0.0
    e0 = np.array([np.interp(t_star, resp0.time, row) for row in resp0.error])
    return float(np.asarray(z, dtype=float) @ e0) + cbar * integral


# ---------------------------------------------------------------------------
# one start of the search (runs in a worker)
# ---------------------------------------------------------------------------
def _run(asim, cert, job, solver_opts):
    """Simulate with ``job``'s disturbance; return the response."""
    n = asim.concrete.nstates
    w = _wrap(asim, job, job["w"])
    return asim.simulate(job["grid"], job["x1_0"], job["x2_0"], job["ubar"],
                         disturbance=w.as_signal(n), certificate=cert,
                         **solver_opts)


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
    E, f = np.atleast_2d(np.asarray(R.E, float)), np.asarray(R.f, float)
    if E.shape[0] == 0:
        return None
    nrm = np.linalg.norm(E, axis=1)
    ok = nrm > 0
    E, f, nrm = E[ok], f[ok], nrm[ok]
    gap = (E @ x - f) / nrm
    on = gap <= 1e-9 * max(1.0, float(np.linalg.norm(x)))
    if not on.any():
        return None
    d = (E[on] / nrm[on, None]).sum(axis=0)
    dn = float(np.linalg.norm(d))
    return None if dn == 0 else d / dn


def run_checked(asim, cert, job, solver_opts):
    """`_run`, but a run that stopped early (chattering, sliding_stop,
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
    resp = _run(asim, cert, job, solver_opts)
    x1 = np.asarray(job["x1_0"], dtype=float)
    if not stopped_early(resp):
        return resp, "completed", x1
    why = f"{resp.status} at t = {float(resp.time[-1]):.3g}"
    d = nudge_direction(asim, x1, job["x2_0"])
    if d is not None:
        scale = max(1.0, float(np.linalg.norm(x1)))
        for rel in NUDGES:
            xn = x1 + rel * scale * d
            again = _run(asim, cert, dict(job, x1_0=xn), solver_opts)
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


def _pair_sequence(resp):
    seq = [tuple(resp.active_pairs[0])]
    times = []
    for k in range(1, resp.active_pairs.shape[0]):
        p = tuple(resp.active_pairs[k])
        if p != seq[-1]:
            seq.append(p)
            times.append(float(resp.time[k]))
    return seq, times


def _adjoint_start(asim, cert, job, solver_opts):
    """One start (t*, z) of the adjoint search: iterate until the sequence
    of pairs settles.  Returns plain data (values, best grid signal)."""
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
        W, _ = adjoint_disturbance(asim, schedule, z, t_star, grid, cbar)
        w = GridDisturbance(grid, W, "linear")
        resp, note, x1u = run_checked(asim, cert, dict(job, w=w), solver_opts)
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
            schedule = _schedule(resp)
            new_z = resp.error[:, k] / val if val > 0 else z
            z, t_star = new_z, float(resp.time[k])
            continue
        values.append(val)
        if best is None or val > best[0]:
            best = (val, W, t_star, z.copy(),
                    resp if job.get("keep_response") else None, x1u, True)
        seq, sw = _pair_sequence(resp)
        new_t = float(resp.time[k])
        ek = resp.error[:, k]
        new_z = ek / val if val > 0 else z
        done = (len(values) > 1
                and _settled(seq, seq_old, sw, sw_old, settle_tol)
                and abs(values[-1] - values[-2]) <= rtol * values[-1])
        schedule = _schedule(resp)
        seq_old, sw_old = seq, sw
        z, t_star = new_z, new_t
        if done:
            break
    return {"values": values, "best": best if best is not None
            else stopped_best, "notes": notes}


def reach_starts(rb, n_starts, T=None):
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
    n_starts = _count("n_starts", n_starts)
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


def _random_job(asim, cert, job, solver_opts):
    resp, note, x1u = run_checked(asim, cert, job, solver_opts)
    val = float(np.max(resp.error_norm))
    return {"values": [-math.inf if note.startswith("stopped") else val],
            "raw": val, "notes": [note], "x1_0": x1u,
            "error_norm": np.interp(job["grid"], resp.time, resp.error_norm)}


# ---------------------------------------------------------------------------
# execution backends
# ---------------------------------------------------------------------------
def _is_dask_client(obj):
    return type(obj).__name__ == "Client" and hasattr(obj, "submit")


def _map(fn, asim, cert, jobs, solver_opts, n_jobs, backend, client,
         progress, desc):
    """Run ``fn(asim, cert, job, solver_opts)`` for every job, in order."""
    bar = progress_bar(len(jobs), desc, unit="run", enabled=progress)
    out = [None] * len(jobs)
    try:
        if backend is not None and (backend == "dask" or _is_dask_client(backend)
                                    or (isinstance(backend, str)
                                        and "://" in backend)):
            out = _map_dask(fn, asim, cert, jobs, solver_opts, backend,
                            client, bar)
        elif backend not in (None, "loky", "joblib", "threading",
                             "multiprocessing", "sequential"):
            raise FalsificationError(
                f"backend must be None, 'loky', 'threading', 'dask', a "
                f"dask.distributed Client or a scheduler address, got "
                f"{backend!r}.")
        elif (n_jobs in (None, 1) and backend in (None, "sequential")) \
                or len(jobs) <= 1:
            for k, job in enumerate(jobs):
                out[k] = fn(asim, cert, job, solver_opts)
                if bar is not None:
                    bar.update(1)
        else:
            try:
                from joblib import Parallel, delayed
            except ImportError as exc:  # pragma: no cover
                raise FalsificationError(
                    "n_jobs > 1 needs joblib: pip install "
                    "'ctrl-pwa[parallel]'.") from exc
            jb = None if backend in (None, "joblib") else backend
            par = Parallel(n_jobs=n_jobs, backend=jb, return_as="generator")
            gen = par(delayed(fn)(asim, cert, job, solver_opts)
                      for job in jobs)
            for k, res in enumerate(gen):
                out[k] = res
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out


def _map_dask(fn, asim, cert, jobs, solver_opts, backend, client, bar):
    try:
        import distributed
    except ImportError as exc:
        raise FalsificationError(
            "backend='dask' needs dask.distributed: pip install "
            "'ctrl-pwa[parallel]'.") from exc
    own = None
    if _is_dask_client(backend):
        client = backend
    elif isinstance(backend, str) and backend != "dask":
        client = own = distributed.Client(backend)
    elif client is None:
        try:
            client = distributed.get_client()
        except ValueError as exc:
            raise FalsificationError(
                "backend='dask' found no dask.distributed Client: pass "
                "client=Client(...) or backend=<scheduler address>, or "
                "create a Client first.") from exc
    elif isinstance(client, str):
        client = own = distributed.Client(client)
    try:
        fa = client.scatter(asim, broadcast=True)
        fc = client.scatter(cert, broadcast=True)
        futures = [client.submit(fn, fa, fc, job, solver_opts, pure=False)
                   for job in jobs]
        index = {f.key: k for k, f in enumerate(futures)}
        out = [None] * len(jobs)
        for fut in distributed.as_completed(futures):
            out[index[fut.key]] = fut.result()
            if bar is not None:
                bar.update(1)
        return out
    finally:
        if own is not None:
            own.close()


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
    n_starts = _count("n_starts", n_starts)
    max_iter = _count("max_iter", max_iter)
    T_given = T
    T = (float(T) if isinstance(T, numbers.Real) and not isinstance(T, bool)
         else np.nan)
    if not (np.isfinite(T) and T > 0):
        raise FalsificationError(f"falsify: T must be a finite final time "
                                 f"> 0, got {T_given!r}.")
    if n_grid is not None:
        # two samples at least: the grid's step sets the settling scale
        n_grid = _count("n_grid", n_grid, 2)
    n_pieces = _count("n_pieces", n_pieces)
    if budget is not None:
        budget = _count("budget", budget)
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
    cbar = _cbar(asim)
    base = dict(grid=grid, x1_0=np.asarray(x1_0, float),
                x2_0=np.asarray(x2_0, float), ubar=ubar, cbar=cbar,
                mode_scale=_mode_scale(asim, radius))
    common = dict(n_jobs=n_jobs, backend=backend, client=client,
                  progress=progress)

    if method == "random":
        nsim = (1 + n_starts * max_iter) if budget is None else budget
        tp = np.linspace(0.0, T, n_pieces + 1)[:-1]
        jobs = []
        struct = _structure(asim)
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
            jobs.append(dict(base, w=GridDisturbance(tp, v, "hold")))
        outs = _map(_random_job, asim, cert, jobs, solver_opts,
                    desc="falsify (random)", **common)
        vals = [o["values"][0] for o in outs]
        notes = [o["notes"][0] for o in outs]
        complete = any(np.isfinite(vals))
        kbest = int(np.argmax(vals if complete else [o["raw"] for o in outs]))
        w = jobs[kbest]["w"]
        x1_used = outs[kbest]["x1_0"]
        en_all = np.array([o["error_norm"] for o in outs])
        n_sims = nsim
        history = np.maximum.accumulate(np.array(vals))
        t_star = None
        resp = None
    else:
        resp0, note0, x1u = run_checked(asim, cert, dict(base, w=GridDisturbance(
            grid[:1], np.zeros((1, n)))), solver_opts)
        # every run of the search starts where the undisturbed one could
        # (nudged off the boundary if it had to be)
        base["x1_0"] = x1u
        en0 = resp0.error_norm
        k0 = int(np.argmax(en0))
        seq0 = _pair_sequence(resp0)
        starts = []
        e0 = resp0.error[:, k0]
        if seed_from is not None:
            # the bound's peaks; the undisturbed start too; and the random
            # starts only if the bound has windows (where it is not the
            # support along the nominal pairs, so its directions say
            # nothing); the random draws are the unseeded search's
            starts = reach_starts(seed_from, n_starts, T)
        z0 = e0 / en0[k0] if en0[k0] > 0 else _unit(rng, e0.size)
        starts.append((float(resp0.time[k0]), z0))
        if seed_from is None or getattr(seed_from, "windows", None):
            for _ in range(n_starts - 1):
                starts.append((float(rng.uniform(0.1 * T, T)),
                               _unit(rng, e0.size)))
        sched0 = _schedule(resp0)
        settle = max(10 * (grid[1] - grid[0]), 1e-9)
        jobs = [dict(base, z=z, t_star=ts, schedule=sched0, sequence=seq0,
                     max_iter=max_iter, rtol=settle_rtol,
                     settle_tol=settle)
                for ts, z in starts]
        serial = (n_jobs in (None, 1) and backend in (None, "sequential"))
        for job in jobs:
            job["keep_response"] = serial
        outs = _map(_adjoint_start, asim, cert, jobs, solver_opts,
                    desc="falsify (adjoint)", **common)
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
        w = GridDisturbance(grid, bests[kb][1], "linear")
        x1_used = bests[kb][5]
        en_all = None
        resp = bests[kb][4]
    if resp is None:
        resp, _, _ = run_checked(asim, cert, dict(base, w=w, x1_0=x1_used),
                                 solver_opts)
    mb, holds = _summarise(resp, kappa)
    emax = float(np.max(resp.error_norm))
    k = int(np.argmax(resp.error_norm))
    w = _wrap(asim, base, w)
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


# ---------------------------------------------------------------------------
# figure
# ---------------------------------------------------------------------------
def plot_falsification(result, random=None, ax=None, kinds=("trajectory",
                                                            "corrected")):
    """||e(t)|| under the worst disturbance found, the random runs as a
    band, and the bounds along the worst run (an extension beyond the
    paper; docs page "Tightness of the bounds").

    Parameters
    ----------
    result : FalsificationResult
        Usually ``method="adjoint"``.
    random : FalsificationResult, optional
        A ``method="random"`` result; its runs are drawn as a min-max band.
    ax : matplotlib Axes, optional
    kinds : sequence of str
        Bound kinds to draw.

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> import matplotlib; matplotlib.use("Agg")
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.falsification import plot_falsification
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> res = asim.falsify(1.0, case.x1_0, case.x2_0, case.ubar,
    ...                    n_starts=1, max_iter=1)
    >>> ax = plot_falsification(res)
    >>> len(ax.lines) >= 3
    True
    """
    import matplotlib.pyplot as plt
    if ax is None:
        _, ax = plt.subplots()
    resp = result.response
    if random is not None and random.error_norms is not None:
        en = np.asarray(random.error_norms)
        ax.fill_between(random.grid, en.min(axis=0), en.max(axis=0),
                        color="0.8", label=f"random disturbances "
                        f"({en.shape[0]} runs)")
    ax.plot(resp.time, resp.error_norm, "k-", lw=2,
            label=f"||e(t)||, worst found ({result.method})")
    styles = {"trajectory": "C0-", "corrected": "C1--", "paper": "C3:"}
    for kind in kinds:
        ax.plot(resp.time, resp.bound(kind, kappa=result.kappa),
                styles.get(kind, "-"), label=f"bound: {kind}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"$\|e(t)\|$")
    place_legend(ax)
    ax.set_title(f"tightness {result.tightness:.2f} "
                 f"(trajectory bound / worst max ||e||)")
    return ax
