"""Benchmark: planning with the reach bound (``plan(..., margin="reach")``)
on Case 1, with the paper's gains and with co-designed gains.

Not a test.  Run with ``python benchmarks/bench_reach_planning.py`` from the
repository root (a few minutes on 2 shared cores; ``--skip-lmi`` leaves the
co-design out, ``--tol`` sets the radius resolution, default 0.005).

It prints, for the paper's gains (``case.K``) and for ``K="lmi"`` with the
gain bound twice the norms of the paper's gains (``gain_bound = 2 ||K_i||``
per mode, the co-design's defaults otherwise):

- the physical floor for those gains: the steady-state output error under
  the worst constant admissible push at the target centre,
  ``cbar ||C_i (A_i + B_i K_i)^{-1}||`` (no guarantee can be smaller);
- the smallest target radius (Case 1's start, centre and horizon, 100
  steps) that ``plan(margin="reach")`` certifies, by bisection, and its
  ratio to the floor; the margin, the bound at T and the cost of one plan;
- whether the certified plan's y_1(T) stays in the target under the
  adjoint disturbance that maximises the error at T along the bound's
  worst direction (the worst case for reaching the target).
"""

import argparse
import sys
import time

import numpy as np

sys.path.insert(0, ".")
import ctrl_pwa as cp  # noqa: E402
from ctrl_pwa.hierarchy.falsification import (GridDisturbance,  # noqa: E402
                                              adjoint_disturbance)


def floor_push(case, asim):
    """cbar ||C (A + B K)^{-1}|| in the concrete mode at the target."""
    c = np.asarray(case.target[0], float)
    n = case.concrete.nstates
    i = case.concrete.mode(np.concatenate([c, np.zeros(n - c.size)]))
    A, B, C = case.concrete.As[i], case.concrete.Bs[i], case.concrete.Cs[i]
    return float(case.disturbance_bound * np.linalg.norm(
        C @ np.linalg.inv(A + B @ asim.K[i]), 2))


def try_plan(asim, case, r, steps):
    try:
        return asim.plan(case.x2_0, (case.target[0], r), case.T,
                         x1_0=case.x1_0, steps=steps, margin="reach")
    except cp.PlanningError:
        return None


def smallest_radius(asim, case, lo, hi, steps, tol):
    """Bisection on the radius; returns (radius, plan at it, plans tried)."""
    tried = 0
    best = try_plan(asim, case, hi, steps)
    tried += 1
    while best is None:
        lo, hi = hi, 2 * hi
        best = try_plan(asim, case, hi, steps)
        tried += 1
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        p = try_plan(asim, case, mid, steps)
        tried += 1
        if p is None:
            lo = mid
        else:
            hi, best = mid, p
    return hi, best, tried


def worst_at_T(asim, case, p):
    rb = p.reach
    T = case.T
    z = rb.worst_direction(T)
    sched = (rb.nominal.time, rb.nominal.active_pairs[:, 0])
    W, _ = adjoint_disturbance(asim, sched, z, T, rb.time)
    r = asim.simulate(rb.time, p.x1_0, case.x2_0, p.ubar,
                      disturbance=GridDisturbance(rb.time, W, kind="linear")
                      .as_signal(W.shape[1]))
    return (float(z @ r.error[:, -1]),
            float(np.linalg.norm(r.y1[:, -1] - case.target[0])))


def report(name, asim, case, steps, tol):
    fl = floor_push(case, asim)
    t0 = time.perf_counter()
    r, p, tried = smallest_radius(asim, case, fl, max(0.8, 1.5 * fl), steps,
                                  tol)
    dt = time.perf_counter() - t0
    eT, dist = worst_at_T(asim, case, p)
    print(f"{name}: floor {fl:.4f}; smallest certified radius {r:.4f} "
          f"(x{r / fl:.3f} the floor; {tried} plans, {dt:.0f} s, "
          f"{dt / tried:.1f} s per plan); margin {p.margin:.4f}, reach "
          f"bound at T {float(p.bound[-1]):.4f}, sound everywhere "
          f"{p.reach.sound_everywhere}, {p.iterations} rounds")
    print(f"  adjoint worst at T: z'e(T) = {eT:.4f}; ||y_1(T) - centre|| = "
          f"{dist:.4f} <= {r:.4f}: {dist <= r}")
    print(f"  guarantee: {p.guarantee}")
    return r, fl


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--tol", type=float, default=0.005)
    ap.add_argument("--skip-lmi", action="store_true")
    args = ap.parse_args(argv)
    print(f"ctrl_pwa from {cp.__file__}")
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.9)
    report("case1, paper gains", asim, case, args.steps, args.tol)
    if args.skip_lmi:
        return
    bound = [2.0 * float(np.linalg.norm(K, 2)) for K in case.K]
    t0 = time.perf_counter()
    lmi = cp.ApproximateSimulation(case.concrete, case.abstraction, K="lmi",
                                   L=case.L, gain_bound=bound)
    cert = lmi.certificate if lmi.certificate is not None else lmi.certify()
    print(f"\nK='lmi', gain bound {np.round(bound, 3).tolist()} "
          f"(2x the paper's ||K_i||): co-design + certificate "
          f"{time.perf_counter() - t0:.0f} s, lambda {cert.lam:.4g}, "
          f"||K_i|| = "
          f"{[round(float(np.linalg.norm(K, 2)), 3) for K in lmi.K]}")
    report("case1, K='lmi' (2x)", lmi, case, args.steps, args.tol)


if __name__ == "__main__":
    main()
