"""`plan`: guaranteed planning on the abstraction, in three stages (an
extension beyond the paper, docs page "Planning with a guarantee"): the
task (`ctrl_pwa.hierarchy.planning.task`), then the corridor loop
(`ctrl_pwa.hierarchy.planning.corridor`), then the assembly of the `Plan`
(`ctrl_pwa.hierarchy.planning.assemble`).
"""

from ...errors import reject_unknown_keywords
from .assemble import assemble
from .corridor import corridor_loop
from .result import Plan
from .task import make_task

__all__ = ["plan"]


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
        plan's own bound fits; beta charges at each time only the pairs
        whose concrete cell the certified tube around the plan can meet
        (``Plan.candidate_pairs``; docs' page "Planning with a guarantee",
        section "Only the cells the tube meets").  "reach": the same
        iteration with the reach bound
        (`ctrl_pwa.hierarchy.reach.reach_margins`, docs page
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
    task = make_task(asim, x2_0, target, T, obstacles=obstacles, margin=margin,
                     steps=steps, x1_0=x1_0, certificate=certificate,
                     bounds=bounds, disc_sides=disc_sides, settle=settle,
                     max_iter=max_iter, nsub=nsub, solver=solver,
                     raise_on_failure=raise_on_failure,
                     reach_options=reach_options)
    if isinstance(task, Plan):          # no guaranteed plan from the start
        return task
    outcome = corridor_loop(task)
    if isinstance(outcome, Plan):       # no guaranteed plan in the loop
        return outcome
    return assemble(task, outcome)
