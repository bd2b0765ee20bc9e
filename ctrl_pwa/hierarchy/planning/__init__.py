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

The subpackage, by concept: `plan` (``planner``) runs three stages, the
task (``task``: the arguments checked, the abstraction's modes
discretised, the certificate's data and the free cells), then the
corridor loop (``corridor``: the corridor search, its convex program and
the margin iteration), then the assembly of the `Plan` (``assemble``);
``sets`` holds the task's sets in output space, ``program`` the convex
program, the plan's own bound and the numpy checks, ``result`` the `Plan`.
"""

from .result import Plan
from .planner import plan

__all__ = ["Plan", "plan"]
