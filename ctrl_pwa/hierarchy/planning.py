"""Guaranteed planning on the abstraction, with the certified margin.

An extension beyond the paper (see the docs' page "Planning with a
guarantee", ``docs/theory/planning.md``, for the method and the proofs).
The point of the hierarchy is to plan on the simple abstraction and let
the certified error bound carry the result over to the concrete system:
if the abstraction's output y_2 reaches the target shrunk by delta and
stays delta away from every obstacle, and ||y_1(t) - y_2(t)|| <= delta is
certified, then the concrete output y_1 reaches the target and avoids the
obstacles.

`plan` turns a task (start x_2(0), target, obstacles, horizon T) into a
piecewise-constant plan u~_2 on ``steps`` intervals:

* the abstraction is discretised exactly (zero-order hold) per mode;
* the motion between samples is bounded soundly: with v_k = x_2'(t_k^+),
  x_2(t) lies within ``eps_h ||v_k||`` of the chord [x_2(t_k), x_2(t_{k+1})]
  (``eps_h = 0`` when F_j + G_j L_j is a multiple of the identity, as in both
  paper cases), so constraints at both ends of every interval hold at all
  times;
* non-convex free space is handled by a *corridor*: the free cells are the
  intersections of one outer half-space per obstacle facet (discs are
  replaced by a circumscribed polygon), and a graph search (Dijkstra) over
  the cells -- and, for a PWA abstraction, over its regions and their
  adjacency -- picks a sequence; every interval is then assigned one cell
  and the plan is one convex program (cvxpy, an SOCP);
* for a PWA abstraction every interval is kept in its abstraction region,
  so the abstraction's own modes are known in advance.

The margin is a number, ``"corrected"`` (the program also bounds
sup ||u~_2|| and sup ||x_2||, so the constant bound of decision D9 is known
while planning and is minimised) or ``"trajectory"`` (plan, evaluate the
certified comparison bound beta of D9 along the planned run, re-plan with
the larger margins until the plan's own bound fits), or ``"reach"`` (the
same iteration with the reach bound of `ctrl_pwa.hierarchy.reach`).
"""

import heapq
import itertools
import math
import numbers
import time as _time
from dataclasses import dataclass, field

import numpy as np
import control as ct
from scipy.linalg import expm

from ..certification import bounds as _bounds
from ..config import get_default
from ..errors import (DimensionError, ModelError, PlanningError,
                     count_arg, real_vector, reject_unknown_keywords)
from ..geometry.polyhedron import Polyhedron
from ..present.plotting import place_legend, tube_path
from .reach import reach_guarantee, reach_margins
from .hypotheses import box_hypothesis, hypotheses_text

__all__ = ["Plan", "plan"]

_MARGIN_KINDS = ("trajectory", "corrected", "reach")

#: Objective weights of the convex program (not tolerances): a tiny input
#: energy term that makes the optimum unique, and, for "corrected", the
#: weight of the bound's plan terms next to the margin being minimised.
_EFFORT_WEIGHT = 1e-6
_TIE_BREAK = 1e-3


# ---------------------------------------------------------------------------
# Task sets
# ---------------------------------------------------------------------------
@dataclass
class _Disc:
    center: np.ndarray
    radius: float


def _as_set(obj, k, what):
    """A `Polyhedron` of dimension k, or a disc ``(center, radius)``."""
    if isinstance(obj, Polyhedron):
        if obj.dim != k:
            raise DimensionError(
                f"{what} is a Polyhedron of dimension {obj.dim}, but the "
                f"outputs have {k} entries; give it in output space.")
        return obj
    try:
        center, radius = obj
        center = np.asarray(center, dtype=float).reshape(-1)
        radius = float(radius)
    except (TypeError, ValueError):
        raise ModelError(
            f"{what} must be a Polyhedron in output space or a disc "
            f"(center, radius), got {obj!r}.") from None
    if center.shape != (k,):
        raise DimensionError(f"{what} has a centre with {center.size} "
                             f"entries, expected {k} (output space).")
    if not (np.all(np.isfinite(center)) and np.isfinite(radius)
            and radius > 0):
        raise ModelError(f"{what} needs a finite centre and a radius > 0, "
                         f"got radius {radius!r}.")
    return _Disc(center, radius)


def _normalised(E, f):
    E = np.atleast_2d(np.asarray(E, dtype=float))
    f = np.asarray(f, dtype=float).reshape(-1)
    nrm = np.linalg.norm(E, axis=1)
    keep = nrm > 0
    return E[keep] / nrm[keep, None], f[keep] / nrm[keep]


def _obstacle_hull(obs, sides, what):
    """Normalised rows (E, f) of a polyhedron {E y >= f} containing the
    obstacle: the obstacle itself, or a regular polygon circumscribing a
    disc (its apothem is the radius, so the disc is inside)."""
    if isinstance(obs, Polyhedron):
        return _normalised(obs.E, obs.f)
    if obs.center.size != 2:
        raise ModelError(
            f"{what}: disc obstacles are supported in 2-D output spaces; "
            "give a Polyhedron for other dimensions.")
    th = 2 * np.pi * np.arange(sides) / sides
    N = np.column_stack([np.cos(th), np.sin(th)])
    # obstacle polygon: n_s . (y - c) <= r  <=>  -n_s y >= -(r + n_s c)
    return -N, -(obs.radius + N @ obs.center)


# ---------------------------------------------------------------------------
# Abstraction data
# ---------------------------------------------------------------------------
def _E_int(a, h):
    """int_0^h e^{a t} dt (expm1 keeps it accurate for small a h)."""
    if a == 0.0:
        return h
    return math.expm1(a * h) / a


class _Mode:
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
            self.Ex, self.fx = _normalised(region.E, region.f)


# ---------------------------------------------------------------------------
# The plan
# ---------------------------------------------------------------------------
class _PiecewiseConstant:
    """u~_2(t) = values[k] on [t_k, t_{k+1}); the last value after T."""

    def __init__(self, times, values):
        self.times = np.asarray(times, dtype=float)
        self.values = np.asarray(values, dtype=float)
        self.breakpoints = self.times[1:-1]

    def __call__(self, t):
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        k = min(max(k, 0), self.values.shape[0] - 1)
        return self.values[k].copy()

    def __repr__(self):
        return (f"<piecewise-constant plan: {self.values.shape[0]} steps on "
                f"[0, {self.times[-1]:g}]>")


@dataclass
class Plan:
    """Result of `plan` / `ApproximateSimulation.plan`: a plan u~_2 and
    what it guarantees (an extension beyond the paper; see the docs' page
    "Planning with a guarantee").

    Attributes
    ----------
    ubar : callable
        t -> u~_2(t), piecewise constant on ``steps`` intervals (pass it to
        `ApproximateSimulation.simulate`).
    samples : tuple
        ``(timepts, values)``, the same plan as samples (values of shape
        (steps, q)), which `simulate` also accepts.
    margin : float
        The margin the target was shrunk by (the bound at T that the plan
        relies on).
    obstacle_margin : ndarray, shape (steps,)
        The margin the obstacles were grown by on each interval.
    kind : str
        "number", "corrected", "trajectory" or "reach".
    guarantee : str
        What is guaranteed, in one sentence (or why nothing is).
    response : control.TimeResponseData
        The abstraction's planned run on a fine grid (``states`` x_2,
        ``outputs`` y_2, ``inputs`` u~_2).
    feasible : bool
        A plan that meets the task with the margin used was found.
    certified : bool
        Its certified error bound fits the margin (always true for
        "corrected" and "trajectory"; for a number, whether the trajectory
        bound along the plan fits it).
    bound : ndarray
        The plan's own certified bound on ||y_1 - y_2|| at
        ``response.time`` (beta of D9 along the planned run; constant for
        "corrected").
    S0 : float
        S(0) the bound assumes; the guarantee holds for every initial
        concrete state with S(x1_0, x2_0) <= S0.
    x1_0 : ndarray
        The initial concrete state the plan assumes (default P x2_0).
    corridor : list of tuple
        The cells (abstraction mode j, free cell c) in the order visited.
    interval_modes, interval_cells : ndarray, shape (steps,)
        The abstraction mode j and the free cell of every interval.
    iterations : int
        Plan -> bound -> re-plan rounds.
    cbar : float
        The disturbance bound of the concrete system (largest over pairs).
    solve_time : float
        Wall-clock seconds spent in `plan`.
    reason : str or None
        Why there is no plan (``PlanningError.reason``) when not feasible.
    reach : ReachBound or None
        For ``margin="reach"``: the reach bound along the final plan.
    linearization_method : str or None
        ``"rigorous"`` or ``"sampled"``: the status of the concrete model's
        linearisation bound (`PWASystem.linearization_method`), which the
        guarantee rests on; None for a PWA model given as such.
    error_box_slack : float or None
        For a model with error boxes (`PWASystem.error_box`): the smallest
        slack, over the plan's intervals, of the state and input boxes
        after the certified margin (> 0: every reachable (x_1, u_1) stays
        in its cell's box); None without boxes.
    T : float
        The horizon.
    steps : int
        Number of piecewise-constant intervals of the plan.
    target : Polyhedron or disc
        The target set in output space, as given.
    obstacles : tuple
        The obstacles in output space, as given.
    obstacle_hulls : list of (ndarray, ndarray)
        Normalised rows (E, f) of a polyhedron {E y >= f} containing each
        obstacle (the obstacle itself, or a regular polygon around a
        disc), as the planner used them.
    """

    ubar: object
    samples: tuple
    margin: float
    obstacle_margin: np.ndarray
    kind: str
    guarantee: str
    response: object
    feasible: bool
    certified: bool
    bound: np.ndarray
    S0: float
    x1_0: np.ndarray
    corridor: list
    iterations: int
    cbar: float
    T: float
    steps: int
    interval_modes: np.ndarray = None
    interval_cells: np.ndarray = None
    target: object = None
    obstacles: tuple = ()
    obstacle_hulls: list = field(default_factory=list)
    solve_time: float = 0.0
    reason: str = None
    reach: object = None
    linearization_method: str = None
    error_box_slack: float = None

    def plot(self, ax=None, response=None, bounds=None, partition=None,
             dims=(0, 1)):
        """Draw the task and the plan in output space, like the paper's
        Figs. 2 and 5: the target (gold) and the target shrunk by
        ``margin`` (dashed), the obstacles (red), the band of half-width
        ``obstacle_margin[k]`` around the planned y_2 on each interval k
        (the margin in force along the plan, which keeps clear of the
        obstacles), the start, the planned abstraction output y_2 and, if
        given, the closed-loop y_2 and the concrete output y_1 of a
        ``response``.  The axes carry the outputs' signal names and the
        legend is placed where it covers no data.

        Parameters
        ----------
        ax : matplotlib Axes, optional
        response : ApproximateSimulationResponse, optional
            A simulation of the plan; its y_1 and y_2 are drawn.
        bounds : ((xlo, xhi), (ylo, yhi)), optional
            Window.
        partition : PWASystem, optional
            Drawn underneath (e.g. ``asim.concrete``, whose regions live on
            the output coordinates in the paper's cases).
        dims : (int, int)

        Returns
        -------
        matplotlib Axes

        Examples
        --------
        >>> import matplotlib; matplotlib.use("Agg")
        >>> import matplotlib.pyplot as plt, ctrl_pwa as cp
        >>> case = cp.cases.case1()
        >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
        ...                                 K=case.K, L=case.L)
        >>> cert = asim.certify(lam=1.9)
        >>> p = asim.plan(case.x2_0, ([3.0, 0.5], 1.0), 20.0, steps=40,
        ...               obstacles=[([0.0, 1.5], 0.4)])
        >>> fig, ax = plt.subplots()
        >>> ax = p.plot(ax=ax, bounds=case.bounds)
        >>> "planned $y_2$" in [ln.get_label() for ln in ax.lines]
        True
        >>> ax.get_xlabel().startswith("output")
        True
        >>> plt.close(fig)
        """
        import matplotlib.pyplot as plt
        import matplotlib.patches as mpatches
        if ax is None:
            ax = plt.gca()
        d = list(dims)
        if bounds is None:
            y = self.response.outputs[d]
            bounds = ((y[0].min() - 1.0, y[0].max() + 1.0),
                      (y[1].min() - 1.0, y[1].max() + 1.0))
        if partition is not None:
            partition.plot_partition(ax=ax, dims=dims, bounds=bounds)
        lo = np.array([bounds[0][0], bounds[1][0]]) - 1.0
        hi = np.array([bounds[0][1], bounds[1][1]]) + 1.0
        grow = float(np.max(self.obstacle_margin)) if \
            self.obstacle_margin.size else 0.0

        def draw(obj, grow_by, **kw):
            if isinstance(obj, _Disc):
                r = obj.radius + grow_by
                if r > 0:
                    ax.add_patch(mpatches.Circle(obj.center[d], r, **kw))
            else:
                E, f = _normalised(obj.E, obj.f)
                Polyhedron(E, f - grow_by).plot(ax=ax, dims=(0, 1),
                                                box=(lo, hi), **kw)

        tgt = self.target
        draw(tgt, 0.0, color="gold", alpha=0.5, label="target")
        draw(tgt, -self.margin, fill=False, edgecolor="darkgoldenrod",
             linestyle="--", lw=1.2,
             label=f"target shrunk by {self.margin:.3g}")
        y = np.asarray(self.response.outputs, dtype=float).reshape(
            -1, np.size(self.response.time))
        for q, o in enumerate(self.obstacles):
            ob = o if isinstance(o, Polyhedron) else _Disc(
                np.asarray(o[0], float), float(o[1]))
            draw(ob, 0.0, facecolor="tab:red", alpha=0.6, edgecolor="k",
                 label="obstacle" if q == 0 else None)
        if self.obstacles and self.obstacle_margin.size:
            # the margin in force along the plan: y_1 stays within
            # obstacle_margin[k] of the planned y_2 on interval k, and this
            # band keeps clear of every obstacle
            t = np.asarray(self.response.time, dtype=float)
            k = np.clip((t / (self.T / self.steps)).astype(int), 0,
                        self.steps - 1)
            band = tube_path(y[d[0]], y[d[1]], self.obstacle_margin[k])
            if band is not None:
                ax.add_patch(mpatches.PathPatch(
                    band, facecolor="tab:red", alpha=0.15, lw=0,
                    label=f"obstacle margin along the plan "
                          f"(up to {grow:.3g})"))
        ax.plot(y[d[0]], y[d[1]], color="k", lw=3.0, alpha=0.35,
                label="planned $y_2$")
        if response is not None:
            ax.plot(response.y2[d[0]], response.y2[d[1]], color="tab:orange",
                    lw=1.2, label="abstraction $y_2$ (closed loop)")
            ax.plot(response.y1[d[0]], response.y1[d[1]], color="tab:blue",
                    lw=1.2, ls="--", label="concrete $y_1$")
        ax.plot(y[d[0], 0], y[d[1], 0], "o", color="k", mfc="w",
                label="start")
        ax.set_xlim(bounds[0])
        ax.set_ylim(bounds[1])
        names = getattr(self.response, "output_labels", None) or []
        for setter, k in ((ax.set_xlabel, d[0]), (ax.set_ylabel, d[1])):
            name = names[k] if k < len(names) else f"y[{k}]"
            setter(f"output {name}")
        ax.set_aspect("equal", adjustable="box")
        place_legend(ax)
        return ax

    def __repr__(self):
        return (f"Plan(kind={self.kind!r}, margin={self.margin:.4g}, "
                f"feasible={self.feasible}, certified={self.certified}, "
                f"steps={self.steps})")


# ---------------------------------------------------------------------------
# Free cells and the corridor search
# ---------------------------------------------------------------------------
def _workspace(bounds, points, k):
    if bounds is not None:
        b = np.asarray(bounds, dtype=float)
        if b.shape != (k, 2) or np.any(b[:, 1] <= b[:, 0]):
            raise ModelError(f"bounds must be ((lo, hi),) * {k} with lo < hi, "
                             f"got {bounds!r}.")
        lo, hi = b[:, 0], b[:, 1]
    else:
        P = np.array(points)
        lo, hi = P.min(axis=0), P.max(axis=0)
        pad = max(1.0, 0.5 * float(np.max(hi - lo)))
        lo, hi = lo - pad, hi + pad
    E = np.vstack([np.eye(k), -np.eye(k)])
    return E, np.concatenate([lo, -hi]), (lo, hi)


def _cells(hulls, box):
    """Free cells: one outer half-space per obstacle, intersected with the
    workspace box.  Cell c is (obstacle rows E, f; box rows E, f, choice)."""
    Eb, fb, _ = box
    if not hulls:
        return [(np.zeros((0, Eb.shape[1])), np.zeros(0), Eb, fb, ())]
    out = []
    choices = itertools.product(*[range(len(f)) for _, f in hulls])
    for choice in choices:
        # outside facet s of hull (E_s y >= f_s inside): -E_s y >= -f_s
        Eo = np.array([-hulls[o][0][s] for o, s in enumerate(choice)])
        fo = np.array([-hulls[o][1][s] for o, s in enumerate(choice)])
        out.append((Eo, fo, Eb, fb, tuple(choice)))
    return out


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
    if isinstance(target, _Disc):
        r = target.radius - delta
        if r <= 0:
            return None
        w = r / math.sqrt(k)
        return _normalised(np.vstack([np.eye(k), -np.eye(k)]),
                           np.concatenate([target.center - w,
                                           -target.center - w]))
    E, f = _normalised(target.E, target.f)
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


def _region_adjacency(modes):
    J = len(modes)
    adj = [[False] * J for _ in range(J)]
    for a in range(J):
        for b in range(J):
            if a == b:
                adj[a][b] = True
            elif b > a:
                Pa = Polyhedron(modes[a].Ex, modes[a].fx)
                Pb = Polyhedron(modes[b].Ex, modes[b].fx)
                ok = not Pa.intersect(Pb).is_empty()
                adj[a][b] = adj[b][a] = ok
    return adj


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


# ---------------------------------------------------------------------------
# The convex program
# ---------------------------------------------------------------------------
class _Program:
    """One SOCP for a fixed assignment of intervals to corridor nodes;
    the margins are cvxpy Parameters so the iteration re-solves fast."""

    def __init__(self, modes, cells, path, assign, x0, target, pairs_k,
                 weights, kind, corr, h, peak_weight=0.0, hyp=None):
        import cvxpy as cvx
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
            g_, sqrt_m_, lam_, S0_, rtol_ = corr
            dk_all = self.delta * (1.0 + rtol_) + rtol_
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
        if isinstance(target, _Disc):
            cons.append(cvx.norm(yN - target.center) <= target.radius - dT)
        else:
            E, f = _normalised(target.E, target.f)
            cons.append(E @ yN >= f + dT)
        # objective: the plan terms of the trajectory bound (D9),
        # t_k >= ||Mbar^½ (B1 x_k + B2 u_k)|| for every candidate pair
        t = cvx.Variable(N)
        for key, (F1, F2, idx) in pairs_k.items():
            cons.append(cvx.norm(F1 @ X[:, idx] + F2 @ U[:, idx], axis=0)
                        <= t[idx])
        obj = weights @ t + _EFFORT_WEIGHT * h * cvx.sum_squares(U)
        if peak_weight:
            # the obstacle margins follow the peak of the bound: keep the
            # largest plan term small too (beta ~ d / (lam/2))
            obj = obj + peak_weight * cvx.max(t)
        if self.corrected:
            g, sqrt_m, lam, S0, _ = corr
            cons.append(cvx.norm(U, axis=0) <= self.Ubar)
            cons.append(cvx.norm(X[:, N]) <= self.Xbar)
            for g1, g2c, g3 in g:
                cons.append(self.delta >= sqrt_m + 2.0 / lam
                            * (g1 * self.Ubar + g2c + g3 * self.Xbar))
            cons.append(self.delta >= S0)
            obj = self.delta + _TIE_BREAK * obj
        if hyp is not None:
            # the error boxes of a model from pwa_from_nonlinear (issue 21)
            cons += hyp.constraints(self, cvx, X, U, modes, jk,
                                    dk_all if self.corrected else None)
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
def _rollout(modes, jk, x0, u):
    N = jk.size
    x = np.empty((N + 1, x0.size))
    x[0] = x0
    for k in range(N):
        md = modes[jk[k]]
        x[k + 1] = md.Ad @ x[k] + md.Bd @ u[k]
    return x


def _fine(modes, jk, x, u, h, nsub):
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


def _beta(data, modes, jk, x, u, h, nsub, S0, proj=None):
    """Rigorous upper bound of the comparison bound beta of D9 along the
    planned run (module docs and theory page): on each sub-interval the
    plan term is bounded by its value at the left end plus
    ||Mbar^½ B1|| times the motion bound, then the linear ODE is solved
    exactly.  Returns (times, x2, beta, beta_max per interval).

    ``proj = (rho, growth)`` (PWA abstraction, projected switching): the
    abstraction mode j of the closed loop is the region of
    pinv(P) x_1 = x_2 + pinv(P) x~, and ||pinv(P) x~|| <= rho S; so on a
    sub-interval where beta <= B only the pairs whose region j lies within
    rho B (+ the motion) of x_2 can be active.  B is guessed, checked
    (beta cannot reach B on the sub-interval) and enlarged if needed."""
    t, xf, vf, kf = _fine(modes, jk, x, u, h, nsub)
    a, sqrt_m, pair_data, cand = data
    hs = h / nsub
    e = math.exp(-a * hs)
    phi = -math.expm1(-a * hs) / a
    M = t.size
    uf = u[kf]                                           # (M, q)
    psi = np.array([modes[jk[k]].psi_sub for k in kf])
    vn = np.linalg.norm(vf, axis=0)
    keys = list(pair_data)
    D = np.full((len(keys), M), -np.inf)
    for r, key in enumerate(keys):
        F1, F2, c, n1 = pair_data[key]
        ok = cand[key][kf]
        val = np.linalg.norm(F1 @ xf + F2 @ uf.T, axis=0) + c + n1 * psi * vn
        D[r] = np.where(ok, val, -np.inf)
    dall = np.maximum(D.max(axis=0), 0.0)
    beta = np.empty(M)
    beta[0] = S0
    if proj is None:
        for i in range(M - 1):
            beta[i + 1] = e * beta[i] + phi * (a * sqrt_m + dall[i])
    else:
        rho, growth = proj
        # necessary distance from x_2 to each abstraction region j
        gap = np.array([np.max(md.fx[:, None] - md.Ex @ xf, axis=0)
                        if md.Ex.shape[0] else np.full(M, -np.inf)
                        for md in modes])                 # (J, M)
        jkey = np.array([key[1] for key in keys])
        reach = psi * vn
        for i in range(M - 1):
            B = beta[i] * (1.0 + growth)
            d = dall[i]
            for _ in range(8):
                near = gap[:, i] <= rho * B + reach[i]
                rows = near[jkey]
                di = max(float(D[rows, i].max()) if rows.any() else 0.0, 0.0)
                top = max(beta[i], sqrt_m + di / a)
                if top < B:
                    d = di
                    break
                B = top * (1.0 + growth)
            beta[i + 1] = e * beta[i] + phi * (a * sqrt_m + d)
    bk = np.maximum(beta[:-1], beta[1:]).reshape(-1, nsub).max(axis=1)
    return t, xf, beta, bk


def _check_program(modes, cells, path, assign, jk, x, vel, target, dk, dT,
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
    if isinstance(target, _Disc):
        dist = float(np.linalg.norm(yN - target.center))
        sT = target.radius - dist
    else:
        E, f = _normalised(target.E, target.f)
        sT = float((E @ yN - f).min())
    worst_prog = min(worst_prog, (sT - dT) / max(1.0, float(np.linalg.norm(yN))))
    gT = sT - bound_T
    ok_prog = worst_prog >= -rtol
    return ok_prog, min(worst_guar, gT) >= 0, gT, worst_guar, where


# ---------------------------------------------------------------------------
# plan
# ---------------------------------------------------------------------------
def _pair_data(asim, cert):
    """Per pair: (F1 = Mbar^½ B1bar, F2 = Mbar^½ B2bar, g2 c_bound,
    ||F1||) and the corrected-bound gains (g1, g2 c_bound, g3).  The
    scalars are the certificate's PROVEN, rounded-up gains (the
    certificate is proven on first use, issue 19); F1 and F2 are float
    products for the along-the-plan evaluation."""
    out, gains = {}, {}
    for p in cert.pairs:
        J = cert.joints[p]
        R = cert.Mhalf(p)
        F1 = R @ np.asarray(J.B1, dtype=float)
        F2 = R @ np.asarray(J.B2, dtype=float)
        g1, _, g3 = cert.gains(p)
        dist = cert.disturbance_term(p)   # g2 c_bound (+ the remainder)
        out[p] = (F1, F2, dist, g3)
        gains[p] = (g1, dist, g3)
    return out, gains


def _structure_text(cert):
    """How the guarantee names a structured disturbance ("" for none)."""
    if not any(getattr(cert.joints[p], "D", None) is not None
               for p in cert.pairs):
        return ""
    cperp = max(float(getattr(cert.joints[p], "c_perp", 0.0))
                for p in cert.pairs)
    return (" along the disturbance directions D (w = D c, plus a "
            f"remainder outside range D of at most c_perp = {cperp:.4g})")


def _box_failure(hyp, err):
    """The message of `PlanningError` with reason ``"outside_error_box"``
    (an extension beyond the paper, issue 21)."""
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


def _fail(msg, reason, margin, raise_on_failure, ctx):
    if raise_on_failure:
        raise PlanningError(msg, reason=reason, margin=margin)
    return Plan(ubar=None, samples=None, margin=float(margin or 0.0),
                obstacle_margin=np.zeros(ctx["N"]), kind=ctx["kind"],
                guarantee="No guaranteed plan: " + msg, response=None,
                feasible=False, certified=False, bound=np.zeros(0),
                S0=ctx["S0"], x1_0=ctx["x1_0"], corridor=[], iterations=
                ctx.get("it", 0), cbar=ctx["cbar"], T=ctx["T"],
                steps=ctx["N"], target=ctx["target"],
                obstacles=ctx["obstacles"], solve_time=_time.perf_counter()
                - ctx["t0"], reason=reason)


@reject_unknown_keywords
def plan(asim, x2_0, target, T, *, obstacles=(), margin="trajectory",
         steps=None, x1_0=None, certificate=None, bounds=None,
         disc_sides=8, settle=0.3, max_iter=20, nsub=10, solver=None,
         raise_on_failure=True, reach_options=None):
    """Plan u~_2 on the abstraction so that the concrete output provably
    reaches ``target`` at T and avoids ``obstacles`` (an extension beyond
    the paper; method and proofs on the docs' page "Planning with a
    guarantee").

    The abstraction's output reaches the target shrunk by the margin and
    stays the margin away from every obstacle at all times (not only at
    the samples); with the certified bound ||y_1 - y_2|| <= margin
    (Theorems 1/2 as corrected by decision D9) the concrete output meets
    the task for every disturbance within the certified bound.

    For a concrete model with error boxes (`PWASystem.error_box`, set by
    `pwa_from_nonlinear`) the disturbance bound holds only while the
    state stays in ``x_range`` and the interface's input
    u_1 = K_i x~ + R_ij u~_2 + (Q_ij + R_ij L_j) x_2 + u_c,i in the
    ``u_range`` of the active cell: the plan then keeps both, for every
    cell the certified tube can enter, with the certified bound as
    margin, or raises ``PlanningError(reason="outside_error_box")``
    (docs' page "Planning with a guarantee", section "Hypotheses").
    `Plan.guarantee` names every hypothesis: the disturbance set, the
    initial set, the boxes and whether the linearisation bound is
    rigorous or sampled.

    Parameters
    ----------
    asim : ApproximateSimulation
    x2_0 : array_like
        Initial abstraction state.
    target : Polyhedron or (center, radius)
        Target set in output space, to be reached at time T.
    T : float
        Horizon.
    obstacles : sequence of Polyhedron or (center, radius)
        Sets in output space whose interior y_1 must never enter.  Disc
        obstacles (2-D outputs) are replaced by a circumscribed regular
        polygon with ``disc_sides`` sides.
    margin : float, "corrected", "trajectory" or "reach"
        A number: shrink/grow by it (the guarantee then says whether the
        certified bound fits it).  "corrected": constrain sup ||u~_2|| and
        sup ||x_2|| in the program and minimise the constant corrected
        bound of D9 (it depends on the plan only through those sups).
        "trajectory" (default): iterate plan -> certified trajectory bound
        beta along the plan -> re-plan with the larger margins (per
        interval for the obstacles, beta(T) for the target) until the
        plan's own bound fits.  "reach": the same iteration with the reach
        bound (`ctrl_pwa.hierarchy.reach.reach_margins`, docs page
        "Reachable tubes") along the plan from the point ``x1_0``, exact
        where the switching is known and sound across it (an extension);
        ``Plan.reach`` keeps the last bound.
    steps : int, optional
        Number of piecewise-constant intervals (default 100).
    x1_0 : array_like, optional
        Initial concrete state the bound assumes (default P x2_0; the
        guarantee holds for every x1_0 with S(x1_0, x2_0) <= ``Plan.S0``).
    certificate : Certificate, optional
        Defaults to ``asim.certificate`` (certified on first use).
    bounds : sequence of (lo, hi), optional
        Workspace box in output space the plan stays in (default: a box
        around the start, target and obstacles).
    disc_sides : int
    settle : float
        Fraction of the steps given to the last corridor cell (time for the
        error to settle before T).
    max_iter : int
        Rounds of the "trajectory" iteration.
    nsub : int
        Sub-steps per interval for the rigorous bound evaluation.
    solver : str, optional
        cvxpy solver (default CLARABEL).
    raise_on_failure : bool
        Raise `PlanningError` (default) or return a `Plan` with
        ``feasible=False`` and the reason.
    reach_options : dict, optional
        For ``margin="reach"``: passed to `reach_margins` (``dt``,
        ``n_dirs``, ``covers``, ``decay``, ``max_window``, solver options).

    Returns
    -------
    Plan

    Raises
    ------
    PlanningError
        No guaranteed plan: the margin is larger than the target, the
        corridor is blocked, the program is infeasible, the trajectory
        iteration did not converge, or the plan cannot keep the error
        boxes (``.reason`` says which).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.9)
    >>> p = cp.plan(asim, case.x2_0, ([3.0, 0.5], 1.0), 20.0, steps=40)
    >>> p.feasible, p.certified, bool(p.bound[-1] <= p.margin < 1.0)
    (True, True, True)
    """
    t0 = _time.perf_counter()
    modes_ab = asim.abstraction_modes
    k = modes_ab.Cs[0].shape[0]
    m = asim.P.shape[1]
    x2_0 = real_vector("x2_0", x2_0, m)
    x1_0 = (asim.P @ x2_0 if x1_0 is None
            else real_vector("x1_0", x1_0, asim.concrete.nstates))
    T_given = T
    T = (float(T) if isinstance(T, numbers.Real) and not isinstance(T, bool)
         else np.nan)
    if not (np.isfinite(T) and T > 0):
        raise ModelError(f"plan: T must be a finite real number > 0, got "
                         f"{T_given!r}.")
    N = 100 if steps is None else count_arg("plan", "steps", steps)
    target = _as_set(target, k, "target")
    if isinstance(target, Polyhedron) and target.is_empty():
        raise ModelError(
            "plan: the target Polyhedron is empty (no output satisfies "
            "E y >= f); give a non-empty target set in output space.")
    if obstacles is None or isinstance(obstacles, (str, Polyhedron)):
        raise ModelError(
            f"plan: obstacles must be a sequence of Polyhedron or "
            f"(center, radius) discs, got {obstacles!r}; give () for no "
            f"obstacles and [obstacle] for one.")
    try:
        obstacles = tuple(obstacles)
    except TypeError:
        raise ModelError(
            f"plan: obstacles must be a sequence of Polyhedron or "
            f"(center, radius) discs, got {obstacles!r}; give () for no "
            f"obstacles.") from None
    obs = [_as_set(o, k, f"obstacle {i}") for i, o in enumerate(obstacles)]
    if isinstance(margin, str):
        if margin not in _MARGIN_KINDS:
            raise ModelError(f"margin must be a number or one of "
                             f"{_MARGIN_KINDS}, got {margin!r}.")
        kind = margin
    else:
        kind = "number"
        fixed = (float(margin) if isinstance(margin, numbers.Real)
                 and not isinstance(margin, bool) else np.nan)
        if not (np.isfinite(fixed) and fixed >= 0):
            raise ModelError(f"a numeric margin must be finite and >= 0, "
                             f"got {margin!r}.")
    nsub = count_arg("plan", "nsub", nsub)
    if reach_options is not None and not isinstance(reach_options, dict):
        raise ModelError(f"plan: reach_options must be a dict of options "
                         f"of reach_margins, got {reach_options!r}.")
    disc_sides = count_arg("plan", "disc_sides", disc_sides, 3)
    max_iter = count_arg("plan", "max_iter", max_iter)
    if isinstance(settle, bool) or not isinstance(settle, numbers.Real) \
            or not 0 <= settle < 1:
        raise ModelError(f"plan: settle must be a real number in [0, 1), "
                         f"got {settle!r}.")
    rtol = get_default("planning.check_rtol")
    growth = get_default("planning.margin_growth")
    solver = "CLARABEL" if solver is None else solver

    # abstraction modes with their closed-loop fields
    h = T / N
    modes = []
    for j in range(len(modes_ab.As)):
        F, G, H = modes_ab.As[j], modes_ab.Bs[j], modes_ab.Cs[j]
        A = F + G @ asim.L[j]
        region = None if asim.is_linear else modes_ab.regions[j]
        modes.append(_Mode(A, G, H, region, h, nsub))
    if not asim.is_linear and asim.abstraction_switching == "projected":
        ref = modes[0]
        # exactly equal: only then is the planned run the closed-loop run
        same = all(np.array_equal(md.A, ref.A) and np.array_equal(md.G, ref.G)
                   and np.array_equal(md.H, ref.H) for md in modes)
        if not same:
            return _fail(
                "with projected switching (decision D5) the abstraction's "
                "mode follows pinv(P) x_1, which is not known in advance, "
                "and its closed-loop fields F_j + G_j L_j (or G_j, H_j) "
                "differ between modes, so the abstraction's run under a "
                "plan is not known in advance. Choose L_j so that every "
                "F_j + G_j L_j is the same (as the paper does in Case 2), "
                "or build the ApproximateSimulation with "
                "abstraction_switching='own'.", "unsupported", None,
                raise_on_failure, dict(N=N, kind=kind, S0=float("nan"),
                                       x1_0=x1_0, cbar=float("nan"), T=T,
                                       target=target, obstacles=obstacles,
                                       t0=t0))
    cert = asim.resolve_certificate(certificate)
    hyp = box_hypothesis(asim, cert)        # None: no error boxes

    pair0 = asim.active_pair(x1_0, x2_0)
    S0 = float(_bounds.storage(cert, pair0, asim.joint_state(x1_0, x2_0)))
    cbar = max(float(cert.joints[p].c_bound) for p in cert.pairs)
    ctx = dict(N=N, kind=kind, S0=S0, x1_0=x1_0, cbar=cbar, T=T,
               target=target, obstacles=obstacles, t0=t0)

    adj = _region_adjacency(modes)

    # pairs, the trajectory-bound data, and the candidates per mode j
    pdata, gains = _pair_data(asim, cert)
    own = (not asim.is_linear) and asim.abstraction_switching == "own"
    proj = None
    if not asim.is_linear and not own:
        # ||pinv(P) x~|| <= rho S (S^2 >= omega' M omega)
        rho = 0.0
        for p in cert.pairs:
            Mb = np.asarray(cert.Mbar(p), dtype=float)
            Nw = asim.concrete.nstates + m
            Pi = np.hstack([np.linalg.pinv(asim.P), np.zeros((m, m))])
            try:
                Z = Pi @ np.linalg.solve(Mb[:Nw, :Nw], Pi.T)
                rho = max(rho, math.sqrt(max(float(
                    np.linalg.eigvalsh(0.5 * (Z + Z.T)).max()), 0.0)))
            except np.linalg.LinAlgError:
                rho = np.inf                # then every pair is a candidate
        proj = (rho, get_default("planning.margin_growth"))
    a = 0.5 * float(cert.lam)
    sqrt_m = math.sqrt(cert.m_max)

    # task geometry
    hulls = [_obstacle_hull(o, int(disc_sides), f"obstacle {i}")
             for i, o in enumerate(obs)]
    pts = [modes[0].H @ x2_0]
    pts.append(target.center if isinstance(target, _Disc)
               else target.chebyshev_center()[0])
    for o in obs:
        if isinstance(o, _Disc):
            pts += [o.center - o.radius, o.center + o.radius]
        elif o.is_bounded():
            pts += list(o.vertices())
    box = _workspace(bounds, pts, k)
    cells = _cells(hulls, box)
    if len(cells) > 4096:
        raise ModelError(
            f"{len(cells)} free cells ({len(obs)} obstacles); use fewer "
            "obstacles or smaller disc_sides.")

    # margins: fixed, or grown from zero ("trajectory"); "corrected" makes
    # the margin a variable of the program
    if kind == "number":
        dk, dT = np.full(N, fixed), fixed
    else:
        dk, dT = np.zeros(N), 0.0

    if kind == "corrected":
        # sup ||x_2|| >= ||x2_0||, so the corrected bound is at least this
        lb = float(cert.precision(S0, 0.0, float(np.linalg.norm(x2_0))))
        tgt = (target.radius if isinstance(target, _Disc)
               else target.chebyshev_center()[1])
        if lb >= tgt:
            return _fail(
                f"the corrected bound is at least {lb:.4g} here (from "
                f"sup ||x_2|| >= ||x2_0|| = {np.linalg.norm(x2_0):.4g} "
                "alone), which is not smaller than the target's inner "
                f"radius {tgt:.4g}: no plan can certify reaching the "
                "target with this bound. Use margin='trajectory', enlarge "
                "the target or tighten the certificate.",
                "target_smaller_than_margin", lb, raise_on_failure, ctx)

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
        if isinstance(target, _Disc) and dT >= target.radius:
            floor = (None if kind == "reach" else _rest_floor(
                pdata, target.center, modes, a, sqrt_m, x2_0))
            return _fail(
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
                return _fail(
                    f"the margin {dT:.4g} is larger than the target; "
                    "enlarge the target or tighten the certificate.",
                    "target_smaller_than_margin", dT, raise_on_failure, ctx)
            if why == "start":
                return _fail(
                    f"the start y_2(0) is within the margin {dsearch:.4g} "
                    "of an obstacle (or outside the workspace): no free "
                    "cell contains it. Move the start or the obstacle.",
                    "start_in_obstacle", dsearch, raise_on_failure, ctx)
            return _fail(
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
            corr = ([gains[p] for p in cert.pairs], sqrt_m,
                    float(cert.lam), S0, rtol)
            programs[key] = (_Program(modes, cells, path, assign, x2_0,
                                      target, pairs_k, weights, kind, corr,
                                      h, peak_weight=(1.0 / a if obs
                                                      else 0.0), hyp=hyp),
                             cand)
        prog, cand = programs[key]
        if hyp is not None:
            hyp.prime(prog)
        u, err = prog.solve(dk, dT, solver)
        if u is None and not retry_max and obs and dk.max() > dk.min():
            retry_max, last_path = True, None
            continue
        retry_max = False
        if u is None and hyp is not None and hyp.rows:
            return _fail(_box_failure(hyp, err), "outside_error_box",
                         max(dT, float(dk.max())), raise_on_failure, ctx)
        if u is None:
            return _fail(
                f"no plan through the corridor {path} meets the task with "
                f"the target shrunk by {dT:.4g} and the obstacles grown by "
                f"up to {float(dk.max()):.4g}: {err}. The corridor is too "
                "narrow for the margin or T is too short; allow more time, "
                "more steps, or shrink the obstacles.",
                "infeasible_program", max(dT, float(dk.max())),
                raise_on_failure, ctx)
        x = _rollout(modes, jk, x2_0, u)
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
            tf, xf, _, _ = _fine(modes, jk, x, u, h, nsub)
            beta = np.full(tf.size, delta)
            bk, bT = np.full(N, delta), delta
            d_eff = float(prog.delta.value) * (1.0 + rtol) + rtol
            prog_dk, prog_dT = np.full(N, d_eff), d_eff
        else:
            tf, xf, beta, bk = _beta((a, sqrt_m, pdata, cand), modes, jk, x,
                                     u, h, nsub, S0, proj=proj)
            bT = float(beta[-1])
            if kind == "reach":
                rm = reach_margins(asim, T, x1_0, x2_0, _PiecewiseConstant(
                    np.arange(N + 1) * h, u), N, tf, certificate=cert,
                    **(reach_options or {}))
                beta, bk, bT = rm.at_times, rm.per_interval, rm.at_T
            prog_dk, prog_dT = dk, dT
        ok_prog, ok_guar, gT, gO, where = _check_program(
            modes, cells, path, assign, jk, x, vel, target, prog_dk, prog_dT,
            bk if obs else np.zeros(N), bT, rtol)
        if not ok_prog:
            return _fail(
                "the solver's plan fails the numpy re-check of its "
                "constraints (recomputed from u~_2 by the exact "
                f"discretisation); target slack {gT:.3g}. Try another "
                "solver.", "infeasible_program", dT, raise_on_failure, ctx)
        if kind in ("trajectory", "reach") and not ok_guar:
            if it >= max_iter:
                return _fail(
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
                    return _fail(_box_failure(hyp, None), "outside_error_box",
                                 float(bk.max()), raise_on_failure, ctx)
                hyp.add(bad, bk, growth)
                last_path = path
                continue
        break

    certified = bool(ok_guar)
    if not certified and kind == "corrected":
        return _fail(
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
    ub = _PiecewiseConstant(np.arange(N + 1) * h, u)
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
            f"For every disturbance with ||c(t)|| <= cbar = {cbar:.4g}"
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
        guarantee = (reach_guarantee(rm, cbar, x1_0, dT, dk, bool(obs))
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
                                 else float(hyp.worst[0])))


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
