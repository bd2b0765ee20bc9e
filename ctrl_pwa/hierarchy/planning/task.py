"""The task of a plan (the first stage of `plan`; an extension beyond the
paper, docs page "Planning with a guarantee"): the arguments checked, the
abstraction's closed-loop modes discretised, the certificate with the
data of its trajectory bound, the free cells of the workspace, and the
margins the corridor loop starts from.
"""

import math
import numbers
import time as _time
from dataclasses import dataclass

import numpy as np

from ...certification import bounds as _bounds
from ...config import get_default
from ...errors import ModelError, count_arg, real_vector
from ...geometry.polyhedron import Polyhedron
from ..hypotheses import box_hypothesis
from .cells import tube_cells
from .program import Mode
from .result import fail
from .sets import (Disc, as_set, free_cells, obstacle_hull,
                   region_adjacency, workspace)

__all__ = []

_MARGIN_KINDS = ("trajectory", "corrected", "reach")


@dataclass
class Task:
    """A checked planning task, as `make_task` leaves it for the corridor
    loop (`ctrl_pwa.hierarchy.planning.corridor.corridor_loop`) and the
    assembly of the `Plan` (`ctrl_pwa.hierarchy.planning.assemble`): the
    names and meanings of the variables of `plan` that those stages read.
    """

    asim: object
    t0: object
    x2_0: object
    x1_0: object
    T: object
    N: object
    h: object
    k: object
    target: object
    obstacles: object
    obs: object
    kind: object
    fixed: object
    nsub: object
    settle: object
    max_iter: object
    rtol: object
    growth: object
    solver: object
    raise_on_failure: object
    reach_options: object
    modes: object
    adj: object
    cert: object
    hyp: object
    S0: object
    cbar: object
    ctx: object
    pdata: object
    gains: object
    own: object
    proj: object
    a: object
    sqrt_m: object
    hulls: object
    cells: object
    dk: object
    dT: object
    tube: object = None


def pair_data(asim, cert):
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


def make_task(asim, x2_0, target, T, *, obstacles, margin, steps, x1_0,
              certificate, bounds, disc_sides, settle, max_iter, nsub,
              solver, raise_on_failure, reach_options):
    """The `Task` of `plan`'s arguments (their meanings are on `plan`), or
    the failed `Plan` of a task that has no guaranteed plan from the start
    (``raise_on_failure=False``; otherwise `PlanningError` is raised)."""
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
    target = as_set(target, k, "target")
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
    obs = [as_set(o, k, f"obstacle {i}") for i, o in enumerate(obstacles)]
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
        modes.append(Mode(A, G, H, region, h, nsub))
    if not asim.is_linear and asim.abstraction_switching == "projected":
        ref = modes[0]
        # exactly equal: only then is the planned run the closed-loop run
        same = all(np.array_equal(md.A, ref.A) and np.array_equal(md.G, ref.G)
                   and np.array_equal(md.H, ref.H) for md in modes)
        if not same:
            return fail(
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

    adj = region_adjacency(modes)

    # pairs, the trajectory-bound data, and the candidates per mode j
    pdata, gains = pair_data(asim, cert)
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
    # the concrete cells the certified tube can meet (issue 21)
    tube = tube_cells(asim, cert)

    # task geometry
    hulls = [obstacle_hull(o, int(disc_sides), f"obstacle {i}")
             for i, o in enumerate(obs)]
    pts = [modes[0].H @ x2_0]
    pts.append(target.center if isinstance(target, Disc)
               else target.chebyshev_center()[0])
    for o in obs:
        if isinstance(o, Disc):
            pts += [o.center - o.radius, o.center + o.radius]
        elif o.is_bounded():
            pts += list(o.vertices())
    box = workspace(bounds, pts, k)
    cells = free_cells(hulls, box)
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
        tgt = (target.radius if isinstance(target, Disc)
               else target.chebyshev_center()[1])
        if lb >= tgt:
            return fail(
                f"the corrected bound is at least {lb:.4g} here (from "
                f"sup ||x_2|| >= ||x2_0|| = {np.linalg.norm(x2_0):.4g} "
                "alone), which is not smaller than the target's inner "
                f"radius {tgt:.4g}: no plan can certify reaching the "
                "target with this bound. Use margin='trajectory', enlarge "
                "the target or tighten the certificate.",
                "target_smaller_than_margin", lb, raise_on_failure, ctx)

    return Task(asim=asim, t0=t0, x2_0=x2_0, x1_0=x1_0, T=T, N=N, h=h, k=k,
                target=target, obstacles=obstacles, obs=obs, kind=kind,
                fixed=fixed if kind == "number" else None, nsub=nsub,
                settle=settle, max_iter=max_iter, rtol=rtol, growth=growth,
                solver=solver, raise_on_failure=raise_on_failure,
                reach_options=reach_options, modes=modes, adj=adj, cert=cert,
                hyp=hyp, S0=S0, cbar=cbar, ctx=ctx, pdata=pdata, gains=gains,
                own=own, proj=proj, a=a, sqrt_m=sqrt_m, hulls=hulls,
                cells=cells, dk=dk, dT=dT, tube=tube)
