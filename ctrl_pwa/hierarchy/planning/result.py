"""The result of planning: `Plan`, its piecewise-constant plan u~_2 and
the failed plan (or `PlanningError`) of a task that has no guaranteed plan
(an extension beyond the paper; docs page "Planning with a guarantee").
"""

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ...errors import PlanningError
from ...geometry.polyhedron import Polyhedron
from ...geometry.rows import unit_rows
from ...present.plotting import place_legend, tube_path
from .sets import Disc

__all__ = ["Plan"]


# ---------------------------------------------------------------------------
# The plan
# ---------------------------------------------------------------------------
class PiecewiseConstant:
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
    candidate_pairs : ndarray of int, shape (steps, 2), or None
        Which pairs (concrete cell i, abstraction mode j) the trajectory
        bound along the plan maximises over, per interval: column 0 the
        most that the abstraction mode alone allows on a sub-step, column
        1 the most it used, only those whose cell meets the certified tube
        around the plan (docs' page "Planning with a guarantee", section
        "Only the cells the tube meets").  None for "corrected" and
        "reach", whose margins are not this bound.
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
    candidate_pairs: np.ndarray = None

    def plot(self, ax=None, *, response=None, bounds=None, partition=None,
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
            if isinstance(obj, Disc):
                r = obj.radius + grow_by
                if r > 0:
                    ax.add_patch(mpatches.Circle(obj.center[d], r, **kw))
            else:
                E, f = unit_rows(obj.E, obj.f)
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
            ob = o if isinstance(o, Polyhedron) else Disc(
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


def fail(msg, reason, margin, raise_on_failure, ctx):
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


